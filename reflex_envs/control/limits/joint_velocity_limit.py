"""Joint velocity limits of eq. (6): qdot_min <= qdot <= qdot_max."""

from __future__ import annotations

import numpy as np

from reflex_envs.control.kinematics.interface import Kinematics
from reflex_envs.control.limits.limit import Constraint, Limit
from reflex_envs.sim.robot import RobotInfo


class JointVelocityLimit(Limit):
    """The box ``v_min <= qdot <= v_max`` [rad/s].

    Args:
        v_max: Upper joint velocities [rad/s], shape (nv,), > 0.
        v_min: Lower joint velocities [rad/s], shape (nv,), < 0; default ``-v_max``.
    """

    def __init__(self, v_max: np.ndarray, v_min: np.ndarray | None = None):
        upper = np.array(v_max, dtype=float)
        lower = -upper if v_min is None else np.array(v_min, dtype=float)
        if upper.ndim != 1 or lower.shape != upper.shape:
            raise ValueError(f"v_min and v_max must be vectors of one length, got {lower.shape}")
        if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
            raise ValueError("joint velocity limits must be finite")
        if np.any(lower >= 0.0) or np.any(upper <= 0.0):
            raise ValueError("joint velocity limits need v_min < 0 < v_max (holding still)")
        self.v_min = lower
        self.v_max = upper

    @classmethod
    def from_robot(cls, robot: RobotInfo) -> JointVelocityLimit:
        """The robot's symmetric limits +-v_max from its MJCF."""
        return cls(robot.v_max)

    def compute_constraint(self, kinematics: Kinematics) -> Constraint:
        if self.v_max.shape != (kinematics.nv,):
            raise ValueError(f"{self.v_max.size} velocity limits for {kinematics.nv} joints")
        return Constraint(None, self.v_min, self.v_max)
