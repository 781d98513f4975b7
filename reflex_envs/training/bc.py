"""Behaviour cloning: a Stable-Baselines3 policy fitted to expert actions by supervised loss.

The policy is SB3's own ``MultiInputActorCriticPolicy`` (a ``CombinedExtractor`` over the raw
``Dict`` observation, an MLP, a Gaussian head) on the raw Grasp action space: the 15 joint
velocity fractions and the lift request the expert sent. Its mean action, the one
``predict(deterministic=True)`` returns, is fitted to the expert's by weighted mean squared
error: the lift request (+1 where the expert asks for the lift: one step per recorded
episode, possibly several in DAgger's relabelled ones; -1 on the others) is weighted by
``lift_weight`` on its positive steps so that the rare request is learned at all. Observations
are normalised by frozen dataset statistics (:class:`~reflex_envs.learned.ObservationNormalizer`),
so the model file pair loads as any trained model (:func:`reflex_envs.learned.load_file`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.policies import MultiInputActorCriticPolicy

from reflex_envs.learned import LearnedPolicy, ObservationNormalizer
from reflex_envs.training.bc_config import BCConfig
from reflex_envs.training.bc_data import LIFT, Demonstrations

POLICY_CLASS = "MultiInputActorCriticPolicy"
"""The SB3 policy class of a behaviour-cloning model (its file pair's ``policy_class``)."""


@dataclass
class FitReport:
    """What a fit did: steps, epochs, wall time and the loss per epoch.

    The validation steps are a per-step hold-out: single steps drawn at random from all
    episodes, so the other steps of their episodes (near-identical neighbours) are trained on.
    The validation loss is therefore a fit check (it catches a fit that fails or diverges), not
    a measure of generalisation to unseen episodes; the benchmark on new seeds is that.
    """

    train_steps: int
    """Steps fitted on."""
    validation_steps: int
    """Steps held out of the fit, drawn per step (not per episode) from the same episodes."""
    epochs: int
    wall_time_s: float
    """Wall time of the fit [s]."""
    train_loss: list[float] = field(default_factory=list)
    """Mean weighted squared error over the training steps, per epoch (during its updates)."""
    validation_loss: list[float] = field(default_factory=list)
    """The same loss on the held-out steps after each epoch: a per-step hold-out of the training
    episodes, optimistic for unseen episodes (empty without validation steps)."""

    def to_json(self) -> dict[str, Any]:
        return {
            "train_steps": self.train_steps, "validation_steps": self.validation_steps,
            "epochs": self.epochs, "wall_time_s": round(self.wall_time_s, 1),
            "train_loss": [round(x, 6) for x in self.train_loss],
            "validation_loss": [round(x, 6) for x in self.validation_loss],
        }  # fmt: skip


def make_policy(observation_space: spaces.Dict, action_space: spaces.Box,
                config: BCConfig) -> MultiInputActorCriticPolicy:  # fmt: skip
    """A fresh SB3 policy for the spaces (Adam at ``config.learning_rate``)."""
    torch.manual_seed(config.seed)
    return MultiInputActorCriticPolicy(
        observation_space, action_space, lambda _: config.learning_rate,
        net_arch={"pi": list(config.net_arch), "vf": []},
    )  # fmt: skip


def _tensors(demos: Demonstrations, normalizer: ObservationNormalizer) -> tuple[dict, torch.Tensor]:
    obs = normalizer(demos.observations)
    return {k: torch.as_tensor(v) for k, v in obs.items()}, torch.as_tensor(demos.actions)


def _loss(policy: MultiInputActorCriticPolicy, obs: dict, actions: torch.Tensor,
          lift_weight: float) -> torch.Tensor:  # fmt: skip
    mean = policy.get_distribution(obs).distribution.mean
    weights = torch.ones_like(actions)
    weights[:, LIFT] = torch.where(actions[:, LIFT] > 0, lift_weight, 1.0)
    return (weights * (mean - actions) ** 2).sum(dim=1).mean()


def fit(policy: MultiInputActorCriticPolicy, demos: Demonstrations,
        normalizer: ObservationNormalizer, config: BCConfig) -> FitReport:  # fmt: skip
    """Fit ``policy``'s mean action to ``demos`` for ``config.epochs`` epochs (in place).

    ``config.validation_fraction`` of the steps, drawn at random step by step (so steps of one
    episode fall on both sides), are held out to report the validation loss: a fit check, not a
    held-out-episode measure of generalisation (:class:`FitReport`).
    """
    rng = np.random.default_rng(config.seed)
    order = rng.permutation(len(demos))
    n_val = int(round(config.validation_fraction * len(demos)))
    train_obs, train_act = _tensors(demos.take(order[n_val:]), normalizer)
    val_obs, val_act = _tensors(demos.take(order[:n_val]), normalizer)
    report = FitReport(len(demos) - n_val, n_val, config.epochs, 0.0)
    start = time.perf_counter()
    policy.set_training_mode(True)
    n = len(train_act)
    for _ in range(config.epochs):
        total = 0.0
        for batch in np.array_split(rng.permutation(n), max(1, n // config.batch_size)):
            idx = torch.as_tensor(batch)
            loss = _loss(policy, {k: v[idx] for k, v in train_obs.items()}, train_act[idx],
                         config.lift_weight)  # fmt: skip
            policy.optimizer.zero_grad()
            loss.backward()
            policy.optimizer.step()
            total += float(loss.detach()) * len(batch)
        report.train_loss.append(total / n)
        if n_val:
            with torch.no_grad():
                report.validation_loss.append(
                    float(_loss(policy, val_obs, val_act, config.lift_weight)))  # fmt: skip
    policy.set_training_mode(False)
    report.wall_time_s = time.perf_counter() - start
    return report


def as_learned_policy(policy: MultiInputActorCriticPolicy, normalizer: ObservationNormalizer,
                      info: dict[str, Any] | None = None) -> LearnedPolicy:  # fmt: skip
    """The fitted policy as a raw-env policy (normalisation first; raw action, no maps)."""
    return LearnedPolicy(policy, [], normalizer, info)
