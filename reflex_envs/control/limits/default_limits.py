"""The limits of eq. (6) for the arm-hand, from its MJCF numbers."""

from __future__ import annotations

from collections.abc import Sequence

from reflex_envs.control.kinematics.interface import GeomPair
from reflex_envs.control.limits.collision_limit import CollisionLimit
from reflex_envs.control.limits.collision_pairs import DEFAULT_COLLISION_PAIRS
from reflex_envs.control.limits.joint_position_limit import JointPositionLimit
from reflex_envs.control.limits.joint_velocity_limit import JointVelocityLimit
from reflex_envs.control.limits.limit import Limit
from reflex_envs.sim.robot import RobotInfo


def default_limits(
    robot: RobotInfo,
    *,
    horizon: float = 0.05,
    min_distance: float = 0.003,
    collision_pairs: Sequence[GeomPair] = DEFAULT_COLLISION_PAIRS,
    soft_collisions: bool = True,
) -> tuple[Limit, ...]:
    """Velocity box, position box over the horizon, collision rows (in the order the QP needs).

    Args:
        robot: Joint limits from :meth:`reflex_envs.sim.robot.RobotInfo.from_model`.
        horizon: Planning horizon H [s] of the position and collision limits.
        min_distance: Collision safety margin eps_Gamma [m].
        collision_pairs: Geom name pairs kept apart.
        soft_collisions: Whether the collision rows may be relaxed (never infeasible).
    """
    return (
        JointVelocityLimit.from_robot(robot),
        JointPositionLimit.from_robot(robot, horizon),
        CollisionLimit(collision_pairs, horizon, min_distance, soft_collisions),
    )
