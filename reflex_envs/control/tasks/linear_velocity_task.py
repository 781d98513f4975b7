"""A site's linear velocity in the world frame: the fingertip term of eq. (6)."""

from __future__ import annotations

from reflex_envs.control.tasks.site_velocity_task import SiteVelocityTask


class LinearVelocityTask(SiteVelocityTask):
    """Cost ``weight * ||J_x(q) qdot - xdot_target||^2``: the site origin's world velocity.

    ``J_x`` is the linear part of the world-aligned site Jacobian [m/rad]; the target is in m/s.
    """

    rows = slice(0, 3)
