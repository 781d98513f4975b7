"""The scripted lift test: the same squeeze, raise and hold for every policy."""

from __future__ import annotations

import numpy as np

from reflex_envs.envs.grasp_config import GraspTaskConfig


class LiftTest:
    """Desired fingertip velocities [m/s, world frame] of the lift test, step by step.

    Phases: squeeze (fingertips toward each other at ``squeeze_speed``), raise (squeeze plus
    ``raise_height / raise_time`` upward), hold (squeeze only). It reads fingertip positions only
    (proprioception), never the object.
    """

    def __init__(self, config: GraspTaskConfig, dt: float) -> None:
        self.config = config
        self.dt = dt
        self.elapsed = 0.0

    @property
    def duration(self) -> float:
        c = self.config
        return c.squeeze_time + c.raise_time + c.hold_time

    @property
    def done(self) -> bool:
        return self.elapsed >= self.duration - 1e-9

    def phase(self) -> str:
        c = self.config
        if self.elapsed < c.squeeze_time:
            return "squeeze"
        if self.elapsed < c.squeeze_time + c.raise_time:
            return "raise"
        return "hold"

    def fingertip_velocities(self, fingertip_pos: np.ndarray) -> np.ndarray:
        """Velocities (2, 3) for the coming control step; advances the script by one step."""
        c = self.config
        centre = fingertip_pos.mean(axis=0)
        inward = centre - fingertip_pos
        inward /= np.linalg.norm(inward, axis=1, keepdims=True)
        v = c.squeeze_speed * inward
        if self.phase() == "raise":
            v[:, 2] += c.raise_height / c.raise_time
        self.elapsed += self.dt
        return v
