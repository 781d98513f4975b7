"""Joint position limits over the horizon of eq. (6): q_min <= q + qdot H <= q_max."""

from __future__ import annotations

import numpy as np

from reflex_envs.control.kinematics.interface import Kinematics
from reflex_envs.control.limits.limit import Constraint, Limit, check_horizon
from reflex_envs.sim.robot import RobotInfo


class JointPositionLimit(Limit):
    """The box ``(q_min - q) / H <= qdot <= (q_max - q) / H`` [rad/s].

    With ``H`` at least the control period, integrating ``q += qdot dt`` approaches a limit
    geometrically and never crosses it. Outside the range (after a disturbance) the box asks
    for a return at ``|q - q_lim| / H``; the QP clips it into the velocity limits.

    Args:
        q_min: Lower joint positions [rad], shape (nv,).
        q_max: Upper joint positions [rad], shape (nv,), > q_min.
        horizon: Planning horizon H [s], > 0.
    """

    writes_box = True

    def __init__(self, q_min: np.ndarray, q_max: np.ndarray, horizon: float):
        lower = np.array(q_min, dtype=float)
        upper = np.array(q_max, dtype=float)
        if lower.ndim != 1 or lower.shape != upper.shape:
            raise ValueError(f"q_min and q_max must be vectors of one length, got {lower.shape}")
        if not np.all(lower < upper):
            raise ValueError("joint position limits need q_min < q_max")
        self.q_min = lower
        self.q_max = upper
        self.horizon = check_horizon(horizon)

    @classmethod
    def from_robot(cls, robot: RobotInfo, horizon: float) -> JointPositionLimit:
        """The robot's joint ranges from its MJCF."""
        return cls(robot.q_min, robot.q_max, horizon)

    def compute_constraint(self, kinematics: Kinematics) -> Constraint:
        lower, upper = np.empty(self.q_min.shape), np.empty(self.q_max.shape)
        self.write_box(kinematics, lower, upper)
        return Constraint(None, lower, upper)

    def write_box(self, kinematics: Kinematics, lower: np.ndarray, upper: np.ndarray) -> None:
        q = kinematics.q
        if q.shape != self.q_min.shape:
            raise ValueError(f"{self.q_min.size} position limits for {q.size} joints")
        np.divide(np.subtract(self.q_min, q, out=lower), self.horizon, out=lower)
        np.divide(np.subtract(self.q_max, q, out=upper), self.horizon, out=upper)
