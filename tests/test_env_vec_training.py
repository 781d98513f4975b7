"""The training stack's vectorisation gives SB3's numbers bit for bit, with less work per step."""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

import reflex_envs  # noqa: F401  (registers the environments)
import reflex_envs.training.run as run_module
from reflex_envs.learned import LearnedPolicy
from reflex_envs.training import cli
from reflex_envs.training.vec_env import FlatVecNormalize, ShallowDummyVecEnv


def _make() -> gym.Env:
    return gym.make("ReflexEnvs/Grasp-v0", max_episode_seconds=0.06)  # episodes of 12 steps


def _stacks(n: int) -> tuple[VecNormalize, FlatVecNormalize]:
    stock = VecNormalize(DummyVecEnv([_make] * n), norm_reward=False)
    ours = FlatVecNormalize(ShallowDummyVecEnv([_make] * n), norm_reward=False)
    for venv in (stock, ours):
        venv.seed(3)
    return stock, ours


def _same(a: object, b: object) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    return repr(a) == repr(b)


@pytest.mark.parametrize("n", [2, 3])
def test_flat_vec_normalize_and_shallow_dummy_give_sb3s_values(n: int) -> None:
    stock, ours = _stacks(n)
    assert _same(stock.reset(), ours.reset())
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(30):
        actions = rng.uniform(-1, 1, (n, 16)).astype(np.float32)
        actions[:, 15] = -1.0
        a, b = stock.step(actions), ours.step(actions)
        for x, y in zip(a, b, strict=True):
            assert _same(x, y)
        ends += int(a[2].sum())
        for key, rms in stock.obs_rms.items():
            assert _same(rms.mean, ours.obs_rms[key].mean)
            assert _same(rms.var, ours.obs_rms[key].var)
            assert rms.count == ours.obs_rms[key].count
    assert ends >= n  # terminal observations were normalised on both sides
    one = {k: v[0] for k, v in stock.get_original_obs().items()}  # an unbatched observation
    assert _same(stock.normalize_obs(one), ours.normalize_obs(one))
    stock.close()
    ours.close()


def test_flat_vec_normalize_takes_sb3s_path_for_some_keys() -> None:
    keys = ["qpos", "tactile_force"]
    stock = VecNormalize(DummyVecEnv([_make] * 2), norm_obs_keys=keys)
    ours = FlatVecNormalize(ShallowDummyVecEnv([_make] * 2), norm_obs_keys=keys)
    for venv in (stock, ours):
        venv.seed(1)
    assert _same(stock.reset(), ours.reset())
    actions = np.zeros((2, 16), np.float32)
    for _ in range(3):
        assert _same(stock.step(actions)[0], ours.step(actions)[0])
    stock.close()
    ours.close()


class _OneEntryKeyEnv(gym.Env):
    """Random Dict observations with a one-entry key beside a three-entry one."""

    observation_space = gym.spaces.Dict({
        "one": gym.spaces.Box(-np.inf, np.inf, (1,), np.float32),
        "three": gym.spaces.Box(-np.inf, np.inf, (3,), np.float32),
    })  # fmt: skip
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def _obs(self) -> dict[str, np.ndarray]:
        scale = np.float32(1e3)  # large values: the sums' rounding shows
        draw = self.np_random.standard_normal
        return {"one": (draw(1) * scale + 7).astype(np.float32),
                "three": (draw(3) * scale - 3).astype(np.float32)}  # fmt: skip

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple:
        super().reset(seed=seed)
        return self._obs(), {}

    def step(self, action: np.ndarray) -> tuple:
        return self._obs(), 0.0, False, False, {}


def test_flat_vec_normalize_takes_sb3s_path_with_a_one_entry_key() -> None:
    n = 32  # numpy sums a (32,) column pairwise, a (32, 4) array's columns row by row
    stock = VecNormalize(DummyVecEnv([_OneEntryKeyEnv] * n), norm_reward=False)
    ours = FlatVecNormalize(ShallowDummyVecEnv([_OneEntryKeyEnv] * n), norm_reward=False)
    for venv in (stock, ours):
        venv.seed(5)
    assert _same(stock.reset(), ours.reset())
    actions = np.zeros((n, 1), np.float32)
    for _ in range(5):
        assert _same(stock.step(actions)[0], ours.step(actions)[0])
        for key, rms in stock.obs_rms.items():
            assert _same(rms.mean, ours.obs_rms[key].mean) and _same(rms.var, ours.obs_rms[key].var)


def _smoke_args(*more: str) -> argparse.Namespace:
    """The --smoke recipe run on Grasp-v0, training only (no evaluations, checkpoints, finals)."""
    argv = ["--smoke", "--no-progress", "--env", "ReflexEnvs/Grasp-v0", "--fingertip-velocity",
            "--auto-lift", "25", "--fast-forward-lift", "--final-episodes", "0", *more]  # fmt: skip
    args = cli.parse_args(argv)
    args.eval_freq = args.checkpoint_freq = 10 * args.timesteps
    return args


def _same_model(a: LearnedPolicy, b: LearnedPolicy) -> bool:
    x, y = a.model.policy.state_dict(), b.model.policy.state_dict()
    same_weights = x.keys() == y.keys() and all(torch.equal(x[k], y[k]) for k in x)
    return same_weights and a.normalizer.to_json() == b.normalizer.to_json()


def test_training_with_the_lean_stack_gives_the_same_model(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    args = _smoke_args()
    ours, _ = run_module.train(args, tmp_path / "ours", "test")
    monkeypatch.setattr(run_module, "ShallowDummyVecEnv", DummyVecEnv)
    monkeypatch.setattr(run_module, "FlatVecNormalize", VecNormalize)
    stock, _ = run_module.train(args, tmp_path / "stock", "test")
    assert _same_model(ours, stock)


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_distribution_argument_checks_change_no_trained_value(tmp_path: Path, algo: str) -> None:
    """configure_torch turns torch.distributions' argument checks off: the same model bit for
    bit as with them on."""
    args = _smoke_args("--algo", algo)
    args.timesteps = 128  # PPO: one rollout, 10 epochs on it; SAC: 32 updates after 64 steps
    default = torch.distributions.Distribution._validate_args
    models = {}
    try:
        for checks in (True, False):
            torch.distributions.Distribution.set_default_validate_args(checks)
            models[checks], _ = run_module.train(args, tmp_path / str(checks), "test")
    finally:
        torch.distributions.Distribution.set_default_validate_args(default)
    assert models[False].model._n_updates > 0  # trained, not just initialised
    assert _same_model(models[True], models[False])
