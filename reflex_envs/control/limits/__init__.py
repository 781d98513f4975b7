"""QP limits: each gives linear bounds on the joint velocity qdot [rad/s] (mink-style)."""

from reflex_envs.control.limits.collision_limit import CollisionLimit
from reflex_envs.control.limits.collision_pairs import DEFAULT_COLLISION_PAIRS
from reflex_envs.control.limits.default_limits import default_limits
from reflex_envs.control.limits.joint_position_limit import JointPositionLimit
from reflex_envs.control.limits.joint_velocity_limit import JointVelocityLimit
from reflex_envs.control.limits.limit import Constraint, Limit

__all__ = [
    "DEFAULT_COLLISION_PAIRS",
    "CollisionLimit",
    "Constraint",
    "JointPositionLimit",
    "JointVelocityLimit",
    "Limit",
    "default_limits",
]
