"""The reach of eq. (9): move the fingertip centre to a target on the QP of eq. (6).

Every fingertip's linear velocity task gets the same world velocity, so the fingertips keep
their spacing (the fingers do not close while reaching), and an angular velocity task on the
palm holds its orientation.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from reflex_envs.control.kinematics.interface import Kinematics
from reflex_envs.control.limits.limit import Limit
from reflex_envs.control.qp import PIQP, QPResult, ReflexQP
from reflex_envs.control.tasks.angular_velocity_task import AngularVelocityTask
from reflex_envs.control.tasks.linear_velocity_task import LinearVelocityTask
from reflex_envs.control.tasks.posture_task import PostureTask
from reflex_envs.sim.robot import FINGERTIPS


def reach_velocity(
    target_world: np.ndarray, centre_world: np.ndarray, gain: float, max_speed: float
) -> np.ndarray:
    """Eq. (9) with a gain and a speed cap: ``gain (x* - centre)``, at most ``max_speed``.

    Args:
        target_world: x*, world frame [m], shape (3,).
        centre_world: Fingertip centre (x1 + x2) / 2 (a weighted mean for more fingertips),
            world frame [m], shape (3,).
        gain: Convergence rate [1/s].
        max_speed: Speed cap [m/s].

    Returns:
        The fingertip centre's desired velocity, world frame [m/s], shape (3,).
    """
    velocity = gain * (np.asarray(target_world, dtype=float) - centre_world)
    speed = float(np.linalg.norm(velocity))
    return velocity * (max_speed / speed) if speed > max_speed else velocity


def rotation_error_world(target_world: np.ndarray, rotation_world: np.ndarray) -> np.ndarray:
    """Rotation vector [rad], world frame, that turns ``rotation_world`` into ``target_world``.

    Both are world-from-frame rotation matrices, shape (3, 3).
    """
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, (target_world @ rotation_world.T).ravel())
    error = np.zeros(3)
    mujoco.mju_quat2Vel(error, quat, 1.0)
    return error


class Reach:
    """One QP step of the eq. (9) reach per call of :meth:`step`.

    Args:
        kinematics: The controller's kinematics backend.
        limits: The QP's limits (e.g. :func:`~reflex_envs.control.default_limits`).
        fingertips: The fingertip sites (two or more) whose centre reaches the target.
        centre_weights: Each fingertip's weight in that centre (summing to 1); None for the
            plain mean (e.g. :attr:`reflex_envs.sim.robot.ArmHand.centre_weights`).
        palm_site: The site whose orientation is held.
        gain: Reach rate [1/s] of eq. (9).
        max_speed: Cap on the fingertip centre's speed [m/s].
        palm_weight: Weight of the palm angular velocity task.
        palm_gain: Rate [1/s] of the return to ``palm_rotation_world`` in :meth:`step`.
        damping: Weight of the joint velocity damping.
        solver: QP solver name (see :class:`~reflex_envs.control.ReflexQP`).
    """

    def __init__(
        self,
        kinematics: Kinematics,
        limits: Sequence[Limit],
        *,
        fingertips: Sequence[str] = FINGERTIPS,
        centre_weights: Sequence[float] | None = None,
        palm_site: str = "palm_site",
        gain: float = 3.0,
        max_speed: float = 0.3,
        palm_weight: float = 0.1,
        palm_gain: float = 3.0,
        damping: float = 1e-3,
        solver: str = PIQP,
    ):
        if len(fingertips) < 2:
            raise ValueError(f"the reach needs two or more fingertip sites, got {list(fingertips)}")
        m = len(fingertips)
        weights = (1.0 / m,) * m if centre_weights is None else tuple(map(float, centre_weights))
        if len(weights) != m or min(weights) < 0.0 or abs(sum(weights) - 1.0) > 1e-12:
            raise ValueError(f"centre_weights must be {m} weights >= 0 summing to 1, got "
                             f"{centre_weights!r}")  # fmt: skip
        self.centre_weights = weights
        if not (gain > 0.0 and max_speed > 0.0 and palm_gain >= 0.0):
            raise ValueError("the reach needs gain > 0, max_speed > 0 and palm_gain >= 0")
        self.gain = float(gain)
        self.max_speed = float(max_speed)
        self.palm_gain = float(palm_gain)
        self.fingertip_tasks = tuple(LinearVelocityTask(site) for site in fingertips)
        self.palm_task = AngularVelocityTask(palm_site, weight=palm_weight)
        self.qp = ReflexQP(
            kinematics,
            [*self.fingertip_tasks, self.palm_task, PostureTask(damping)],
            limits,
            solver=solver,
        )

    def fingertip_centre(self, q: np.ndarray) -> np.ndarray:
        """sum_i w_i x_i (:attr:`centre_weights`; (x1 + x2) / 2 for two fingertips) at joint
        positions q, world frame [m], shape (3,)."""
        kinematics = self.qp.kinematics
        kinematics.update(q)
        return sum(
            w * kinematics.site_position(t.site)
            for w, t in zip(self.centre_weights, self.fingertip_tasks, strict=True)
        )

    def step(
        self,
        q: np.ndarray,
        target_world: np.ndarray,
        palm_rotation_world: np.ndarray | None = None,
    ) -> QPResult:
        """The joint velocity [rad/s] that moves the fingertip centre toward ``target_world``.

        Args:
            q: Joint positions [rad].
            target_world: x*, world frame [m], shape (3,).
            palm_rotation_world: World-from-palm rotation to hold, shape (3, 3); None holds the
                current orientation (zero angular velocity, which may drift slowly).
        """
        velocity = reach_velocity(target_world, self.fingertip_centre(q), self.gain, self.max_speed)
        for task in self.fingertip_tasks:
            task.set_target(velocity)
        omega = np.zeros(3)
        if palm_rotation_world is not None:
            rotation = self.qp.kinematics.site_rotation(self.palm_task.site)
            omega = self.palm_gain * rotation_error_world(palm_rotation_world, rotation)
        self.palm_task.set_target(omega)
        return self.qp.solve(q)
