"""Training itself: vectorised envs inside the wrappers, the SB3 model, callbacks, the run's JSON.

Needs the ``rl`` extra (Stable-Baselines3, torch).
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import SubprocVecEnv, VecEnv, VecNormalize

from reflex_envs.envs.wrappers import WrapperSpec, action_maps, wrap
from reflex_envs.learned import LearnedPolicy, ObservationNormalizer, save
from reflex_envs.training.config import algorithm_kwargs, wrapper_specs
from reflex_envs.training.vec_env import FlatVecNormalize, ShallowDummyVecEnv

ALGOS: dict[str, type[BaseAlgorithm]] = {"ppo": PPO, "sac": SAC}


class StopAfter(BaseCallback):
    """Ends training once ``seconds`` of wall time have passed since training began."""

    def __init__(self, seconds: float) -> None:
        super().__init__()
        self.seconds = seconds

    def _on_training_start(self) -> None:
        self._start = time.perf_counter()

    def _on_step(self) -> bool:
        return time.perf_counter() - self._start < self.seconds


def configure_torch() -> None:
    """torch as training here wants it: one thread (small networks on CPU; more threads only
    contend with the envs) and no argument checks in ``torch.distributions`` (they check each
    action distribution SB3 builds per step and change no value: the same training bit for bit,
    tests/test_env_vec_training.py). A NaN policy output then surfaces where the action is
    checked (a ValueError from the env, or from the action wrapper in front of it) instead of
    in the distribution. The settings are global: they stay for the rest of the process."""
    torch.set_num_threads(1)
    torch.distributions.Distribution.set_default_validate_args(False)


def env_factory(env_id: str, env_kwargs: dict, specs: list[WrapperSpec]) -> Callable[[], gym.Env]:
    """A picklable constructor: the env, a Monitor on the raw env (raw returns), the wrappers."""

    def make() -> gym.Env:
        return wrap(Monitor(gym.make(env_id, **env_kwargs)), specs)

    return make


def vec_env(args: argparse.Namespace, specs: list[WrapperSpec], n: int, kind: str) -> VecEnv:
    """``n`` wrapped envs in one process (``"dummy"``: :class:`ShallowDummyVecEnv`) or one each
    (``"subproc"``), behind VecNormalize (:class:`FlatVecNormalize`) unless ``--no-normalize``.
    Both train the same model bit for bit."""
    make = env_factory(args.env, args.env_kwargs, specs)
    venv = (SubprocVecEnv if kind == "subproc" and n > 1 else ShallowDummyVecEnv)([make] * n)
    if not args.normalize:
        return venv
    return FlatVecNormalize(venv, norm_obs=True, norm_reward=args.norm_reward, gamma=args.gamma)


def build_model(args: argparse.Namespace, venv: VecEnv) -> BaseAlgorithm:
    return ALGOS[args.algo]("MultiInputPolicy", venv, **algorithm_kwargs(args))


def train(
    args: argparse.Namespace, out: Path, command: str
) -> tuple[LearnedPolicy, dict[str, Any]]:
    """Train, save ``out/model.zip`` + ``.json`` (``command`` recorded); the raw-env policy and
    the run's JSON."""
    specs = wrapper_specs(args)
    venv = vec_env(args, specs, args.n_envs, args.vec_env)
    eval_env = vec_env(args, specs, 1, "dummy")
    if isinstance(eval_env, VecNormalize):
        eval_env.training = eval_env.norm_reward = False
    eval_env.seed(args.seed + 1000)
    model = build_model(args, venv)
    per_env = max(1, args.n_envs)
    evaluator = EvalCallback(
        eval_env, n_eval_episodes=args.eval_episodes, eval_freq=max(1, args.eval_freq // per_env),
        log_path=str(out / "eval"), deterministic=True, verbose=0,
    )  # fmt: skip
    checkpoints = CheckpointCallback(
        max(1, args.checkpoint_freq // per_env), str(out / "checkpoints"), "model",
        save_vecnormalize=args.normalize,
    )  # fmt: skip
    callbacks: list[BaseCallback] = [evaluator, checkpoints]
    if args.time_limit:
        callbacks.append(StopAfter(60 * args.time_limit))
    start = time.perf_counter()
    model.learn(args.timesteps, callback=callbacks, progress_bar=args.progress)
    wall = time.perf_counter() - start
    normalizer = (
        ObservationNormalizer.from_vec_normalize(venv) if isinstance(venv, VecNormalize) else None
    )
    venv.close()
    eval_env.close()
    run = {
        "algo": args.algo,
        "env_id": args.env,
        "env_kwargs": args.env_kwargs,
        "wrappers": [{"name": s.name, "kwargs": s.kwargs} for s in specs],
        "normalizer": normalizer.to_json() if normalizer else None,
        "command": command,
        "budget": {
            "timesteps": int(model.num_timesteps),
            "timesteps_asked": args.timesteps,
            "time_limit_min": args.time_limit,
            "n_envs": args.n_envs,
            "vec_env": args.vec_env,
            "seed": args.seed,
            "net_arch": args.net_arch,
        },  # fmt: skip
        "wall_time_s": round(wall, 1),
        "machine": f"{os.cpu_count()} CPU cores, torch threads {torch.get_num_threads()}",
        "eval_curve": eval_curve(evaluator),
    }
    save(model, out / "model.zip", run)
    policy = LearnedPolicy(model, action_maps(specs), normalizer, run)
    return policy, run


def eval_curve(evaluator: EvalCallback) -> list[dict[str, float]]:
    """Timesteps vs success rate and mean (raw-env) return of every evaluation."""
    rows = zip(evaluator.evaluations_timesteps, evaluator.evaluations_results,
               evaluator.evaluations_successes or [[]] * len(evaluator.evaluations_timesteps),
               strict=True)  # fmt: skip
    return [
        {"timesteps": int(t), "success_rate": float(np.mean(s)) if s else float("nan"),
         "mean_return": float(np.mean(r)), "std_return": float(np.std(r))}
        for t, r, s in rows
    ]  # fmt: skip
