"""The server's command limits: joint velocity and joint position bounds on each command."""

from __future__ import annotations

import numpy as np

from reflex_envs.hardware.driver import JointLimits


def clamp_command(qdot: np.ndarray, q: np.ndarray, limits: JointLimits, dt: float) -> np.ndarray:
    """``qdot`` [rad/s] limited to +-``v_max`` and so that ``q + qdot * dt`` stays in range.

    A joint at or beyond a position limit may only move back toward its range. ``dt`` [s] is
    how long the command acts before the next one (one state period; if none comes, the
    watchdog holds the robot).

    Args:
        qdot: Commanded joint velocities [rad/s], (15,).
        q: Measured joint positions [rad], (15,).
        limits: Joint limits (position [rad], velocity [rad/s]).
        dt: Command period [s], > 0.
    """
    upper = np.minimum(limits.v_max, np.maximum((limits.q_max - q) / dt, 0.0))
    lower = np.maximum(-limits.v_max, np.minimum((limits.q_min - q) / dt, 0.0))
    return np.clip(qdot, lower, upper)
