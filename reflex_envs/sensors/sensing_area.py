"""The sensor's valid sensing area and its contact-location angles (theta, phi).

The sensor reports a contact location as two angles on the sphere. Mapping to the fingertip
frame (z toward the pinching side, x along the finger toward its tip, y = z cross x):
with psi = phi - PHI_CENTRE_RAD,

    u = (cos(theta) sin(psi), sin(theta), cos(theta) cos(psi)),   point = radius * u.

The centre of the area, theta = 0 and phi = -45 deg, is +z; phi sweeps the plane of the finger
(x-z) from -x (phi = -135 deg, toward the finger's last joint) through +z to +x (phi = 45 deg,
the very tip); theta tilts sideways toward +-y.
"""

from __future__ import annotations

import numpy as np

THETA_RANGE_RAD = (-np.pi / 4, np.pi / 4)
"""Valid theta (sideways tilt) [rad]: +-45 deg."""
PHI_RANGE_RAD = (-3 * np.pi / 4, np.pi / 4)
"""Valid phi (angle in the finger's plane) [rad]: -135..45 deg."""
PHI_CENTRE_RAD = -np.pi / 4
"""phi of the area's centre, the fingertip frame's +z [rad]."""


def point_from_angles(theta: np.ndarray, phi: np.ndarray, radius: float) -> np.ndarray:
    """Points on the sphere, fingertip frame [m], shape (..., 3), from angles [rad]."""
    psi = np.asarray(phi) - PHI_CENTRE_RAD
    cos_theta = np.cos(theta)
    u = np.stack([cos_theta * np.sin(psi), np.sin(theta), cos_theta * np.cos(psi)], axis=-1)
    return radius * u


def angles_from_point(point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(theta, phi) [rad] of points (..., 3) in the fingertip frame (any nonzero norm)."""
    u = point / np.linalg.norm(point, axis=-1, keepdims=True)
    theta = np.arcsin(np.clip(u[..., 1], -1.0, 1.0))
    # psi in (-pi, pi]: phi is one interval around the centre that contains the sensing area.
    phi = np.arctan2(u[..., 0], u[..., 2]) + PHI_CENTRE_RAD
    return theta, phi
