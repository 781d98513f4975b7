"""Rendered frames of an episode: the key moments of a grasp (Fig. 10) and videos.

Rendering needs an OpenGL backend; headless, set ``MUJOCO_GL=egl`` before MuJoCo is imported.
"""

from __future__ import annotations

import importlib.util
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import imageio.v3 as iio
import numpy as np

from reflex_envs.benchmarking.episodes import EpisodeRecord, PolicySource, make_policy
from reflex_envs.benchmarking.summary import families_of
from reflex_envs.evaluation import run_episode

KEY_MOMENTS = ("before closing", "first contact", "lift request", "after lift")
"""The moments of Fig. 10: the reset, the first step either fingertip truly touches, the step the
lift test starts, and the end of the episode."""
VIDEO_FORMATS = (".mp4", ".gif")
"""Extensions :func:`write_video` writes; MP4 needs imageio-ffmpeg."""


@dataclass(frozen=True)
class KeyFrames:
    """RGB frames (H, W, 3) of the :data:`KEY_MOMENTS` that happened, with their times [s]."""

    frames: dict[str, np.ndarray]
    times_s: dict[str, float]
    object_family: str


def representative_episodes(records: Sequence[EpisodeRecord]) -> list[EpisodeRecord]:
    """Per object family (in :data:`~reflex_envs.sim.objects.FAMILIES` order), the first
    successful episode of ``records``, or the first episode if none succeeded."""
    chosen = []
    for family in families_of(records):
        members = [r for r in records if r.object_family == family]
        chosen.append(next((r for r in members if r.is_success), members[0]))
    return chosen


def _make_env(
    env_id: str, env_kwargs: Mapping[str, Any] | None, width: int, height: int
) -> gym.Env:
    kwargs = {**(env_kwargs or {}), "render_mode": "rgb_array", "width": width, "height": height}
    return gym.make(env_id, **kwargs)


def capture_key_frames(
    env_id: str,
    source: PolicySource,
    seed: int,
    env_kwargs: Mapping[str, Any] | None = None,
    width: int = 320,
    height: int = 240,
) -> KeyFrames:
    """Run one episode of ``source`` on ``env_id`` and render its key moments."""
    env = _make_env(env_id, env_kwargs, width, height)
    dt = float(env.unwrapped.dt)
    frames: dict[str, np.ndarray] = {}
    times: dict[str, float] = {}
    step = 0  # index of the observation on_step sees (0: the reset)

    def keep(moment: str, frame: np.ndarray | None) -> None:
        if moment not in frames and frame is not None:
            frames[moment], times[moment] = frame, step * dt

    def on_step(obs: dict[str, np.ndarray], info: dict[str, Any]) -> None:
        nonlocal step
        if step == 0:
            keep(KEY_MOMENTS[0], env.render())
        if KEY_MOMENTS[1] not in frames and np.any(info.get("true_contact", False)):
            keep(KEY_MOMENTS[1], env.render())
        if KEY_MOMENTS[2] not in frames and info.get("lifting", False):
            keep(KEY_MOMENTS[2], env.render())
        step += 1

    try:
        result = run_episode(env, make_policy(source), seed=seed, on_step=on_step)
        step -= 1
        keep(KEY_MOMENTS[3], env.render())  # None after a physics blow-up
    finally:
        env.close()
    family = str(result.final_info.get("object_family", "unknown"))
    return KeyFrames(frames, times, family)


def record_frames(
    env_id: str,
    source: PolicySource,
    seed: int,
    fps: float,
    env_kwargs: Mapping[str, Any] | None = None,
    width: int = 320,
    height: int = 240,
) -> list[np.ndarray]:
    """One episode rendered every ``1 / fps`` s of simulated time (rounded to whole control
    steps; real-time playback at ``fps``), the reset and the last step included."""
    env = _make_env(env_id, env_kwargs, width, height)
    every = max(1, round(1.0 / (fps * float(env.unwrapped.dt))))
    frames: list[np.ndarray | None] = []
    step = 0

    def on_step(obs: dict[str, np.ndarray], info: dict[str, Any]) -> None:
        nonlocal step
        if step % every == 0:
            frames.append(env.render())
        step += 1

    try:
        run_episode(env, make_policy(source), seed=seed, on_step=on_step)
        if (step - 1) % every:
            frames.append(env.render())
    finally:
        env.close()
    return [f for f in frames if f is not None]


def ffmpeg_available() -> bool:
    """Whether imageio can write MP4 (the imageio-ffmpeg package is installed)."""
    return importlib.util.find_spec("imageio_ffmpeg") is not None


def write_video(frames: list[np.ndarray], path: Path, fps: float) -> Path:
    """Write ``frames`` to ``path`` (.mp4 or .gif) at ``fps``; returns the path written.

    Without imageio-ffmpeg an .mp4 request falls back, with a warning, to a GIF beside it.
    """
    path = Path(path)
    if path.suffix.lower() not in VIDEO_FORMATS:
        raise ValueError(f"video format {path.suffix!r} not supported; valid: {VIDEO_FORMATS}")
    if not frames:
        raise ValueError("no frames to write")
    if path.suffix.lower() == ".mp4" and not ffmpeg_available():
        path = path.with_suffix(".gif")
        warnings.warn(f"imageio-ffmpeg is not installed; writing {path} instead", stacklevel=2)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".gif":
        duration_ms = max(10, 10 * math.floor(100.0 / fps))  # GIF delays are centiseconds
        iio.imwrite(path, np.stack(frames), extension=".gif", duration=duration_ms, loop=0)
    else:
        iio.imwrite(path, np.stack(frames), extension=".mp4", fps=fps)
    return path
