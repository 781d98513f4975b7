"""A site's angular velocity in the world frame: the alpha_i term of eq. (6)."""

from __future__ import annotations

from reflex_envs.control.tasks.site_velocity_task import SiteVelocityTask


class AngularVelocityTask(SiteVelocityTask):
    """Cost ``weight * ||J_R(q) qdot - omega_target||^2``: the site's world angular velocity.

    ``J_R`` is the angular part of the world-aligned site Jacobian [rad/rad]; the target is in
    rad/s. ``weight`` is the paper's alpha_i: 1 while the contact point must be rotated back
    into the fingertip's valid region, else 0.
    """

    rows = slice(3, 6)
