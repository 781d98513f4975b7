"""Outcome classes of Antipodal-v0 episodes (converged, degenerate, stationary, cycle, drifting)."""

from __future__ import annotations

import numpy as np
import pytest

from reflex_envs.benchmarking.contact_outcomes import classify_outcome
from reflex_envs.evaluation import EpisodeResult

STEP = 1e-3


def _episode(path: np.ndarray, terminated=False, success=False, degenerate=False) -> EpisodeResult:
    """An episode whose contact 0 follows ``path`` (k, 3) and contacts 1, 2 stay put."""
    obs = []
    for p in path:
        c = np.array([p, [0.05, 0, 0], [-0.05, 0, 0]], np.float32)
        obs.append({"contact_point": c})
    info = {"is_success": success, "is_degenerate": degenerate}
    return EpisodeResult(0, len(path) - 1, 0.0, terminated, not terminated, info, obs)


def _line(k: int, speed: float) -> np.ndarray:
    return np.outer(np.arange(k), [speed * STEP, 0, 0])


def test_success_and_degenerate_termination() -> None:
    assert classify_outcome(_episode(_line(5, 1), True, success=True), STEP) == "converged"
    assert classify_outcome(_episode(_line(5, 1), True, degenerate=True), STEP) == "degenerate"


def test_time_limit_outcomes() -> None:
    assert classify_outcome(_episode(_line(300, 0.05)), STEP) == "stationary"
    assert classify_outcome(_episode(_line(300, 0.8)), STEP) == "drifting"
    zigzag = np.outer(np.arange(300) % 2, [STEP, 0, 0])  # back and forth at full step
    assert classify_outcome(_episode(zigzag), STEP) == "cycle"
    circle = 0.01 * np.stack(
        [np.cos(np.arange(300) / 5), np.sin(np.arange(300) / 5), 0 * np.ones(300)], 1
    )
    assert classify_outcome(_episode(circle), STEP) == "cycle"


def test_needs_a_recorded_episode() -> None:
    bare = EpisodeResult(0, 1000, 0.0, False, True, {"is_success": False}, [])
    with pytest.raises(ValueError, match="record=True"):
        classify_outcome(bare, STEP)
