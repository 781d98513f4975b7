"""Trained Stable-Baselines3 models as raw-env policies: the model file pair and its loader.

A trained model is two files side by side: ``NAME.zip`` (SB3's own format) and ``NAME.json``
(the training run: algorithm, env id and kwargs, the wrappers of
:mod:`reflex_envs.envs.wrappers` it was trained inside, the frozen observation normalisation,
the command, budget and results), as :mod:`reflex_envs.training` writes them. :func:`load_file`
reads both and returns a :class:`LearnedPolicy`, whose ``predict`` takes the *raw* env's
observation and returns the *raw* env's action: it normalises the observation as in training,
asks the model, then maps the action through the same wrappers' action maps (e.g. fingertip
velocities through the eq. (6) QP, the lift request from the measured criterion). So a learned
policy runs on the unwrapped env, next to the reflex policies, in the benchmark and on hardware.

Stable-Baselines3 is imported only when a model is loaded.
"""

from __future__ import annotations

import importlib
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from reflex_envs.envs.validation import ObservationCheck
from reflex_envs.envs.wrappers import ActionMap, WrapperSpec, action_maps
from reflex_envs.extras import MissingExtraError, install_hint


@dataclass(frozen=True)
class ObservationNormalizer:
    """SB3 ``VecNormalize``'s observation normalisation with its statistics frozen:
    ``clip((obs[k] - mean[k]) / sqrt(var[k] + epsilon), -clip_obs, clip_obs)`` per key."""

    mean: dict[str, np.ndarray]
    var: dict[str, np.ndarray]
    clip_obs: float
    epsilon: float

    @classmethod
    def from_vec_normalize(cls, vec_normalize: Any) -> ObservationNormalizer:
        """The current statistics of a ``VecNormalize`` over a ``Dict`` observation space."""
        rms = vec_normalize.obs_rms
        keys = vec_normalize.norm_obs_keys
        return cls(
            {k: np.array(rms[k].mean) for k in keys},
            {k: np.array(rms[k].var) for k in keys},
            float(vec_normalize.clip_obs),
            float(vec_normalize.epsilon),
        )

    def to_json(self) -> dict[str, Any]:
        return {
            "mean": {k: v.tolist() for k, v in self.mean.items()},
            "var": {k: v.tolist() for k, v in self.var.items()},
            "clip_obs": self.clip_obs,
            "epsilon": self.epsilon,
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> ObservationNormalizer:
        return cls(
            {k: np.array(v) for k, v in data["mean"].items()},
            {k: np.array(v) for k, v in data["var"].items()},
            float(data["clip_obs"]),
            float(data["epsilon"]),
        )

    def __call__(self, obs: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        out = {k: np.asarray(v, dtype=np.float32) for k, v in obs.items()}
        for k, mean in self.mean.items():
            z = (np.asarray(obs[k], dtype=float) - mean) / np.sqrt(self.var[k] + self.epsilon)
            out[k] = np.clip(z, -self.clip_obs, self.clip_obs).astype(np.float32)
        return out


class LearnedPolicy:
    """A trained SB3 model as a policy of the raw env (SB3's ``predict`` interface).

    Args:
        model: The SB3 model (any algorithm), trained on a ``Dict`` observation space.
        maps: The training wrappers' action maps, innermost first (:func:`action_maps`).
        normalizer: The training run's frozen observation normalisation; None for none.
        info: The training run's JSON (name, command, budget, results), for reference.
    """

    def __init__(
        self,
        model: Any,
        maps: list[ActionMap],
        normalizer: ObservationNormalizer | None = None,
        info: dict[str, Any] | None = None,
    ) -> None:
        self.model = model
        self.maps = maps
        self.normalizer = normalizer
        self.info = dict(info or {})
        self._check = ObservationCheck(model.observation_space, owner="LearnedPolicy")

    def reset(self) -> None:
        """No state between steps (the model is feed-forward, the maps are stateless)."""

    def predict(
        self,
        observation: Mapping[str, np.ndarray],
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """The raw env's action for one raw observation, or a batch (leading axis) of them.

        Every entry of the model's observation space is checked first, as by the reflex policy
        (a clear ValueError or TypeError naming the entry).
        """
        batched = self._check(observation)[1] is not None
        model_obs = self.normalizer(observation) if self.normalizer else observation
        action, state = self.model.predict(model_obs, state, episode_start, deterministic)
        if not self.maps:
            return action, state
        if not batched:
            return self._to_raw(observation, action), state
        rows = [
            self._to_raw({k: v[i] for k, v in observation.items()}, a) for i, a in enumerate(action)
        ]
        return np.stack(rows), state

    def _to_raw(self, observation: Mapping[str, np.ndarray], action: np.ndarray) -> np.ndarray:
        for action_map in reversed(self.maps):
            action = action_map(observation, action)
        return action


def _sb3_class(algo: str) -> Any:
    try:
        sb3 = importlib.import_module("stable_baselines3")
    except ImportError as exc:
        raise MissingExtraError(
            f"learned policies need stable-baselines3, of the 'rl' extra: {install_hint('rl')}"
        ) from exc
    return getattr(sb3, algo.upper())


BC_ALGO = "bc"
"""The ``algo`` of a behaviour-cloning model: its zip is an SB3 policy (``policy.save``), not
an algorithm, of the class ``MultiInputActorCriticPolicy`` (:mod:`reflex_envs.training.bc`)."""


def _load_model(algo: str, path: Path) -> Any:
    """The SB3 algorithm (or, for :data:`BC_ALGO`, the bare policy) saved at ``path``."""
    if algo != BC_ALGO:
        return _sb3_class(algo).load(path, device="cpu")
    _sb3_class("ppo")  # MissingExtraError without stable-baselines3
    from stable_baselines3.common.policies import MultiInputActorCriticPolicy

    return MultiInputActorCriticPolicy.load(path, device="cpu")


def save(model: Any, path: str | Path, run: Mapping[str, Any]) -> Path:
    """Write ``model`` to ``path`` (``.zip``) and ``run`` (JSON-able; must hold ``algo``,
    ``env_id``, ``env_kwargs``, ``wrappers``, ``normalizer``) next to it as ``.json``."""
    path = Path(path).with_suffix(".zip")
    missing = {"algo", "env_id", "env_kwargs", "wrappers", "normalizer"} - set(run)
    if missing:
        raise ValueError(f"run metadata lacks {sorted(missing)}")
    path.parent.mkdir(parents=True, exist_ok=True)
    model.save(path)
    path.with_suffix(".json").write_text(json.dumps(run, indent=2) + "\n")
    return path


def load_file(path: str | Path) -> LearnedPolicy:
    """The :class:`LearnedPolicy` of ``PATH.zip`` and its sibling ``PATH.json``."""
    path = Path(path)
    meta_path = path.with_suffix(".json")
    if not path.is_file() or not meta_path.is_file():
        raise FileNotFoundError(f"a learned policy needs {path} and {meta_path}")
    run = json.loads(meta_path.read_text())
    model = _load_model(run["algo"], path)
    specs = [WrapperSpec(w["name"], w.get("kwargs", {})) for w in run["wrappers"]]
    norm = run["normalizer"]
    return LearnedPolicy(
        model, action_maps(specs), ObservationNormalizer.from_json(norm) if norm else None, run
    )
