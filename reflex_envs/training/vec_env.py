"""SB3's DummyVecEnv and VecNormalize with the same values for less work per training step.

Both give the same numbers bit for bit as SB3's classes (tests/test_env_vec_training.py steps
and trains with each and compares the values and the parameters); they only drop work that
Grasp-v0's Dict observations (nine keys) and infos (numpy arrays, a dozen keys) make expensive.
They mirror the internals of stable-baselines3 2.9.2 (``DummyVecEnv.step_wait``,
``_obs_from_buf``, ``VecNormalize.step_wait``, ``normalize_obs``, ``RunningMeanStd.update``):
if a later SB3 changes those, tests/test_env_vec_training.py fails.

* :class:`ShallowDummyVecEnv`: SB3's ``DummyVecEnv.step_wait`` returns ``deepcopy`` of its
  observation buffers and of every env's ``info``. This one copies each buffer
  (``ndarray.copy``, what ``deepcopy`` does to an array) and each ``info`` dict shallowly, so a
  later change to the env's dict does not reach the returned one; the arrays inside an ``info``
  are the env's own (reflex-envs envs return new ones every step).
* :class:`FlatVecNormalize`: SB3's ``VecNormalize`` updates one running mean and variance per
  key (``np.mean`` and ``np.var`` over the batch axis, then elementwise moments) and normalises
  key by key after a ``deepcopy``. This one does the same arithmetic once on all keys side by side
  (their flattened entries concatenated): every reduction runs over the batch axis only and every
  other operation is elementwise, so each entry gets the same operations on the same values. The
  per-key ``obs_rms`` stay the statistics that are saved, synced and read. A Dict with a
  one-entry key takes SB3's path: numpy sums that key's (batch,) column pairwise but the fused
  (batch, entries) array row by row, which rounds differently from 8 samples on.
"""

from __future__ import annotations

import math

import numpy as np
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize
from stable_baselines3.common.vec_env.base_vec_env import VecEnvObs, VecEnvStepReturn
from stable_baselines3.common.vec_env.util import dict_to_obs


class ShallowDummyVecEnv(DummyVecEnv):
    """``DummyVecEnv`` whose steps and resets copy observations and infos without ``deepcopy``
    (the same values; see the module docstring)."""

    def step_wait(self) -> VecEnvStepReturn:
        for i, env in enumerate(self.envs):
            obs, self.buf_rews[i], terminated, truncated, info = env.step(self.actions[i])
            self.buf_dones[i] = terminated or truncated
            info["TimeLimit.truncated"] = truncated and not terminated  # SB3's VecEnv API
            if self.buf_dones[i]:
                info["terminal_observation"] = obs  # the final observation, then reset
                obs, self.reset_infos[i] = env.reset()
            self.buf_infos[i] = info
            self._save_obs(i, obs)
        infos = [dict(info) for info in self.buf_infos]
        return self._obs_from_buf(), self.buf_rews.copy(), self.buf_dones.copy(), infos

    def _obs_from_buf(self) -> VecEnvObs:
        return dict_to_obs(self.observation_space, {k: np.copy(v) for k, v in self.buf_obs.items()})


class FlatVecNormalize(VecNormalize):
    """``VecNormalize`` that updates and applies the statistics of every key of a Dict
    observation at once (the same values; see the module docstring). Other observations, a Dict
    whose normalised keys are not all of its keys and one with a one-entry key take SB3's
    path."""

    def _layout(self) -> tuple[list[str], list[tuple[int, ...]], list[int]] | None:
        """(keys, their shapes, their entry counts) where the fused path can apply (a Dict with
        per-key statistics, every key with more than one entry), else None. It depends only on the
        spaces and the normalised keys: worked out once, again only after ``norm_obs_keys``
        changes (what a call costs is a list comparison)."""
        keys = list(self.norm_obs_keys or ())
        if self.__dict__.get("_layout_keys") != keys:
            layout = None
            if isinstance(self.obs_rms, dict):
                shapes = [tuple(self.obs_spaces[k].shape) for k in keys]
                sizes = [math.prod(shape) for shape in shapes]
                if 1 not in sizes:  # a one-entry key is reduced pairwise (see the module docstring)
                    layout = keys, shapes, sizes
            self._layout_keys, self._layout_cached = keys, layout
        return self._layout_cached

    def _flat(self, obs: object) -> tuple[list[str], np.ndarray] | None:
        """(keys, entries (batch, every key's entries side by side)) when the fused path applies
        to ``obs`` (a batch of Dict observations or one, every key normalised with more than one
        entry, one dtype), else None."""
        layout = self._layout() if isinstance(obs, dict) else None
        if layout is None:
            return None
        keys, shapes, _ = layout
        if keys != list(obs):
            return None
        arrays = [np.asarray(obs[k]) for k in keys]
        lead = arrays[0].shape[: arrays[0].ndim - len(shapes[0])]
        if any(a.shape != (*lead, *shape) or a.dtype != arrays[0].dtype
               for a, shape in zip(arrays, shapes, strict=True)):  # fmt: skip
            return None
        n = math.prod(lead)
        return keys, np.concatenate([a.reshape(n, -1) for a in arrays], axis=1)

    def _stacked(self, keys: list[str], field: str) -> np.ndarray:
        """Every key's ``obs_rms`` ``field`` ("mean" or "var"), flattened side by side."""
        return np.concatenate([getattr(self.obs_rms[k], field).ravel() for k in keys])

    def _update_fused(
        self, fused: tuple[list[str], np.ndarray] | None
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """``obs_rms[k].update(obs[k])`` for every key, computed once on the flattened batch
        ``fused`` (:meth:`_flat` of the observation): the updated means and variances flattened
        side by side (what :meth:`_stacked` would give; the keys' statistics are views of them),
        or None (nothing done) where the fused path does not apply or the keys' sample counts
        differ (statistics set one by one)."""
        if fused is None:
            return None
        keys, flat = fused
        counts = {self.obs_rms[k].count for k in keys}
        if len(counts) != 1:
            return None
        rms = RunningMeanStd()
        (rms.count,) = counts
        rms.mean, rms.var = self._stacked(keys, "mean"), self._stacked(keys, "var")
        rms.update(flat)
        start = 0
        for k in keys:
            stats = self.obs_rms[k]
            stop = start + stats.mean.size
            stats.mean = rms.mean[start:stop].reshape(stats.mean.shape)
            stats.var = rms.var[start:stop].reshape(stats.var.shape)
            stats.count = rms.count
            start = stop
        return rms.mean, rms.var

    def normalize_obs(self, obs: np.ndarray | dict[str, np.ndarray]) -> np.ndarray | dict:
        return self._normalized(obs, self._flat(obs) if self.norm_obs else None)

    def _normalized(
        self,
        obs: np.ndarray | dict[str, np.ndarray],
        fused: tuple[list[str], np.ndarray] | None,
        stats: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> np.ndarray | dict:
        """:meth:`normalize_obs` of ``obs``, whose :meth:`_flat` is ``fused``; ``stats``: the
        keys' means and variances flattened side by side where already at hand (else stacked)."""
        if fused is None:
            return super().normalize_obs(obs)
        keys, flat = fused
        mean, var = stats or (self._stacked(keys, "mean"), self._stacked(keys, "var"))
        scaled = np.clip((flat - mean) / np.sqrt(var + self.epsilon), -self.clip_obs, self.clip_obs)
        scaled = scaled.astype(np.float32)
        out, start = {}, 0
        for k in keys:
            stop = start + self.obs_rms[k].mean.size
            out[k] = np.ascontiguousarray(scaled[:, start:stop]).reshape(np.shape(obs[k]))
            start = stop
        return out

    def step_wait(self) -> VecEnvStepReturn:
        """SB3's ``VecNormalize.step_wait``, with the statistics of a Dict batch updated at once."""
        obs, rewards, dones, infos = self.venv.step_wait()
        self.old_obs, self.old_reward = obs, rewards
        fused = self._flat(obs) if self.norm_obs else None  # flattened once for both uses
        stats = self._update_fused(fused) if self.training and self.norm_obs else None
        if self.training and self.norm_obs and stats is None:
            if isinstance(obs, dict) and isinstance(self.obs_rms, dict):
                for k in self.obs_rms:
                    self.obs_rms[k].update(obs[k])
            else:
                self.obs_rms.update(obs)
        obs = self._normalized(obs, fused, stats)
        if self.training:
            self._update_reward(rewards)
        rewards = self.normalize_reward(rewards)
        for info, done in zip(infos, dones, strict=True):
            if done and "terminal_observation" in info:
                info["terminal_observation"] = self.normalize_obs(info["terminal_observation"])
        self.returns[dones] = 0
        return obs, rewards, dones, infos
