"""The env-facing bundle: eq. (6) on both fingertips and the eq. (9) reach, on one model."""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from reflex_envs.control.kinematics.interface import GeomPair
from reflex_envs.control.kinematics.mujoco_backend import MujocoKinematics
from reflex_envs.control.limits.collision_pairs import DEFAULT_COLLISION_PAIRS
from reflex_envs.control.limits.default_limits import default_limits
from reflex_envs.control.qp import PIQP, QPResult, ReflexQP
from reflex_envs.control.reach import Reach
from reflex_envs.control.tasks.angular_velocity_task import AngularVelocityTask
from reflex_envs.control.tasks.linear_velocity_task import LinearVelocityTask
from reflex_envs.control.tasks.posture_task import PostureTask
from reflex_envs.control.tasks.site_velocity_task import clear_targets, set_targets
from reflex_envs.sim.robot import FINGERTIPS, RobotInfo

_NO_TWIST = np.zeros((2, 3))
_NO_TWIST.flags.writeable = False


class FingertipController:
    """Joint velocities [rad/s] for desired fingertip twists (eq. 6) and for the reach (eq. 9).

    Args:
        model: The controller model (robot + table, no object), e.g.
            :func:`reflex_envs.sim.scene.build_controller_model`.
        horizon: Planning horizon H [s] of the position and collision limits.
        min_distance: Collision safety margin eps_Gamma [m].
        collision_pairs: Geom name pairs kept apart.
        damping: Weight of the joint velocity damping (keeps the QP strictly convex).
        solver: QP solver name (see :class:`~reflex_envs.control.ReflexQP`).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        *,
        horizon: float = 0.05,
        min_distance: float = 0.003,
        collision_pairs: Sequence[GeomPair] = DEFAULT_COLLISION_PAIRS,
        damping: float = 1e-6,
        solver: str = PIQP,
    ):
        self.model = model
        self.robot = RobotInfo.from_model(model)
        self.kinematics = MujocoKinematics(model)
        limits = default_limits(
            self.robot, horizon=horizon, min_distance=min_distance, collision_pairs=collision_pairs
        )
        self.linear_tasks = tuple(LinearVelocityTask(tip) for tip in FINGERTIPS)
        self.angular_tasks = tuple(AngularVelocityTask(tip, weight=0.0) for tip in FINGERTIPS)
        self.qp = ReflexQP(
            self.kinematics,
            [*self.linear_tasks, *self.angular_tasks, PostureTask(damping)],
            limits,
            solver=solver,
        )
        self.reach = Reach(self.kinematics, limits, solver=solver)

    def track(
        self,
        q: np.ndarray,
        linear_world: np.ndarray,
        angular_world: np.ndarray | None = None,
        angular_weights: Sequence[float] = (0.0, 0.0),
    ) -> QPResult:
        """One step of eq. (6): track both fingertips' world-frame velocities.

        Args:
            q: Joint positions [rad], shape (15,).
            linear_world: Fingertip linear velocities [m/s], world frame, shape (2, 3).
            angular_world: Fingertip angular velocities [rad/s], world frame, shape (2, 3);
                None for zeros.
            angular_weights: The paper's alpha_i per fingertip (1 while the contact must be
                rotated back into the valid region, else 0).
        """
        linear = np.asarray(linear_world, dtype=float)
        angular = _NO_TWIST if angular_world is None else np.asarray(angular_world, float)
        if linear.shape != (2, 3) or angular.shape != (2, 3) or len(angular_weights) != 2:
            raise ValueError("track needs (2, 3) velocities and two angular weights")
        set_targets(self.linear_tasks, linear)
        if angular_world is None:
            clear_targets(self.angular_tasks)
        else:
            set_targets(self.angular_tasks, angular)
        for task, weight in zip(self.angular_tasks, angular_weights, strict=True):
            task.weight = weight
        return self.qp.solve(q)

    def reach_step(
        self,
        q: np.ndarray,
        target_world: np.ndarray,
        palm_rotation_world: np.ndarray | None = None,
    ) -> QPResult:
        """One step of the eq. (9) reach toward x* (see :meth:`Reach.step`)."""
        return self.reach.step(q, target_world, palm_rotation_world)
