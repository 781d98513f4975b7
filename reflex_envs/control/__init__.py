"""Joint-space QP control of the arm-hand (eq. (6) of the paper), in velocity units.

mink-style pieces, one per module: kinematics backends (MuJoCo, Pinocchio + coal), tasks that
give a quadratic cost in the joint velocity qdot [rad/s], limits that give linear bounds on it,
:class:`ReflexQP` that assembles them once and solves every step (persistent piqp), and the
reach of eq. (9).
"""

from reflex_envs.control.angular_velocity_task import AngularVelocityTask
from reflex_envs.control.collision_limit import CollisionLimit
from reflex_envs.control.collision_pairs import DEFAULT_COLLISION_PAIRS
from reflex_envs.control.default_limits import default_limits
from reflex_envs.control.fingertip_controller import FingertipController
from reflex_envs.control.joint_position_limit import JointPositionLimit
from reflex_envs.control.joint_velocity_limit import JointVelocityLimit
from reflex_envs.control.kinematics import GeomPair, Kinematics, PairDistances
from reflex_envs.control.limit import Constraint, Limit
from reflex_envs.control.linear_velocity_task import LinearVelocityTask
from reflex_envs.control.mujoco_kinematics import MujocoKinematics
from reflex_envs.control.pinocchio_kinematics import PinocchioKinematics
from reflex_envs.control.posture_task import PostureTask
from reflex_envs.control.qp import PIQP, SOLVED, QPProblem, QPResult, ReflexQP
from reflex_envs.control.reach import Reach, reach_velocity, rotation_error_world
from reflex_envs.control.site_velocity_task import SiteVelocityTask
from reflex_envs.control.task import Objective, Residual, Task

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
