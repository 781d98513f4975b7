"""The env-facing bundle: eq. (6) on every fingertip and the eq. (9) reach, on one model."""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from reflex_envs.control.kinematics.interface import GeomPair
from reflex_envs.control.kinematics.mujoco_backend import MujocoKinematics
from reflex_envs.control.limits.collision_pairs import collision_pairs as default_pairs
from reflex_envs.control.limits.default_limits import default_limits
from reflex_envs.control.qp import PIQP, QPResult, ReflexQP
from reflex_envs.control.reach import Reach
from reflex_envs.control.tasks.angular_velocity_task import AngularVelocityTask
from reflex_envs.control.tasks.linear_velocity_task import LinearVelocityTask
from reflex_envs.control.tasks.posture_task import PostureTask
from reflex_envs.control.tasks.site_velocity_task import TaskTargets
from reflex_envs.sim.robot import ArmHand, RobotInfo


class FingertipController:
    """Joint velocities [rad/s] for desired fingertip twists (eq. 6) and for the reach (eq. 9).

    One linear and one angular velocity task per fingertip of the model's arm-hand (m of them,
    in ``arm_hand.fingertips`` order).

    Args:
        model: The controller model (robot + table, no object), e.g.
            :func:`reflex_envs.sim.scene.build_controller_model`.
        arm_hand: The arm-hand in ``model``; None finds it from the model's fingertip sites.
        horizon: Planning horizon H [s] of the position and collision limits.
        min_distance: Collision safety margin eps_Gamma [m].
        collision_pairs: Geom name pairs kept apart; None for the arm-hand's
            (:func:`~reflex_envs.control.limits.collision_pairs.collision_pairs`).
        damping: Weight of the joint velocity damping (keeps the QP strictly convex).
        solver: QP solver name (see :class:`~reflex_envs.control.ReflexQP`).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        arm_hand: ArmHand | None = None,
        *,
        horizon: float = 0.05,
        min_distance: float = 0.003,
        collision_pairs: Sequence[GeomPair] | None = None,
        damping: float = 1e-6,
        solver: str = PIQP,
    ):
        self.model = model
        self.robot = RobotInfo.from_model(model, arm_hand)
        hand = self.robot.arm_hand
        self.kinematics = MujocoKinematics(model, hand.joints)
        pairs = default_pairs(hand) if collision_pairs is None else collision_pairs
        limits = default_limits(
            self.robot, horizon=horizon, min_distance=min_distance, collision_pairs=pairs
        )
        tips = hand.fingertips
        self.linear_tasks = tuple(LinearVelocityTask(tip) for tip in tips)
        self.angular_tasks = tuple(AngularVelocityTask(tip, weight=0.0) for tip in tips)
        self._linear_targets = TaskTargets(self.linear_tasks)
        self._angular_targets = TaskTargets(self.angular_tasks)
        self._no_weights = (0.0,) * len(tips)
        self.qp = ReflexQP(
            self.kinematics,
            [*self.linear_tasks, *self.angular_tasks, PostureTask(damping)],
            limits,
            solver=solver,
        )
        self.reach = Reach(
            self.kinematics, limits, fingertips=tips, centre_weights=hand.centre_weights,
            solver=solver,
        )  # fmt: skip

    def track(
        self,
        q: np.ndarray,
        linear_world: np.ndarray,
        angular_world: np.ndarray | None = None,
        angular_weights: Sequence[float] | None = None,
    ) -> QPResult:
        """One step of eq. (6): track every fingertip's world-frame velocities (m fingertips).

        Args:
            q: Joint positions [rad], shape (n_joints,) (15 for two fingers, 19 for three).
            linear_world: Fingertip linear velocities [m/s], world frame, shape (m, 3).
            angular_world: Fingertip angular velocities [rad/s], world frame, shape (m, 3);
                None for zeros.
            angular_weights: The paper's alpha_i per fingertip (1 while the contact must be
                rotated back into the valid region, else 0); None for zeros.
        """
        m = len(self.linear_tasks)
        linear = np.asarray(linear_world, dtype=float)
        angular = None if angular_world is None else np.asarray(angular_world, dtype=float)
        if angular_weights is None:
            angular_weights = self._no_weights
        if (
            linear.shape != (m, 3)
            or (angular is not None and angular.shape != (m, 3))
            or len(angular_weights) != m
        ):
            shape = (m, 3) if angular is None else angular.shape
            raise ValueError(
                f"track needs ({m}, 3) velocities and {m} angular weights (one per fingertip), "
                f"got {linear.shape}, {shape} and {len(angular_weights)}"
            )
        self._linear_targets.set(linear)
        if angular is None:
            self._angular_targets.clear()
        else:
            self._angular_targets.set(angular)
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
