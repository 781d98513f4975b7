"""QP tasks: each gives a quadratic cost in the joint velocity qdot [rad/s] (mink-style)."""

from reflex_envs.control.tasks.angular_velocity_task import AngularVelocityTask
from reflex_envs.control.tasks.linear_velocity_task import LinearVelocityTask
from reflex_envs.control.tasks.posture_task import PostureTask
from reflex_envs.control.tasks.site_velocity_task import SiteVelocityTask
from reflex_envs.control.tasks.task import Objective, Residual, Task

__all__ = [
    "AngularVelocityTask",
    "LinearVelocityTask",
    "Objective",
    "PostureTask",
    "Residual",
    "SiteVelocityTask",
    "Task",
]
