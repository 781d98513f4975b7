"""Joint-space QP control of the arm-hand (eq. (6) of the paper), in velocity units.

mink-style pieces, grouped as mink groups them: ``kinematics/`` (the interface the QP needs and
two backends, MuJoCo and Pinocchio + coal), ``tasks/`` (a quadratic cost in the joint velocity
qdot [rad/s] each), ``limits/`` (linear bounds on it), and at this level :class:`ReflexQP` that
assembles them once and solves every step (persistent piqp), the reach of eq. (9) and the
:class:`FingertipController` that bundles them. Pinocchio is imported only when
:class:`PinocchioKinematics` is first asked for.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from reflex_envs.control.fingertip_controller import FingertipController
from reflex_envs.control.kinematics import GeomPair, Kinematics, MujocoKinematics, PairDistances
from reflex_envs.control.limits import (
    DEFAULT_COLLISION_PAIRS,
    CollisionLimit,
    Constraint,
    JointPositionLimit,
    JointVelocityLimit,
    Limit,
    default_limits,
)
from reflex_envs.control.qp import PIQP, SOLVED, QPProblem, QPResult, ReflexQP
from reflex_envs.control.reach import Reach, reach_velocity, rotation_error_world
from reflex_envs.control.tasks import (
    AngularVelocityTask,
    LinearVelocityTask,
    Objective,
    PostureTask,
    Residual,
    SiteVelocityTask,
    Task,
)

if TYPE_CHECKING:
    from reflex_envs.control.kinematics.pinocchio_backend import PinocchioKinematics

__all__ = [
    "DEFAULT_COLLISION_PAIRS",
    "PIQP",
    "SOLVED",
    "AngularVelocityTask",
    "CollisionLimit",
    "Constraint",
    "FingertipController",
    "GeomPair",
    "JointPositionLimit",
    "JointVelocityLimit",
    "Kinematics",
    "LinearVelocityTask",
    "Limit",
    "MujocoKinematics",
    "Objective",
    "PairDistances",
    "PinocchioKinematics",
    "PostureTask",
    "QPProblem",
    "QPResult",
    "Reach",
    "Residual",
    "ReflexQP",
    "SiteVelocityTask",
    "Task",
    "default_limits",
    "reach_velocity",
    "rotation_error_world",
]


def __getattr__(name: str) -> Any:
    """Import the Pinocchio backend (and with it ``pinocchio`` and ``coal``) on first use."""
    if name == "PinocchioKinematics":
        from reflex_envs.control.kinematics import PinocchioKinematics

        return PinocchioKinematics
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
