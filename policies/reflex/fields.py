"""Desired fingertip velocity fields of the reflex controller, eq. (2)-(5), (8) and (10).

Pure functions of contact and fingertip geometry, world frame, SI units: positions [m], linear
speeds [m/s], angular speeds [rad/s]. Arrays of m fingertips have shape ``(m, 3)``; fingertip
orientations have shape ``(m, 3, 3)`` (rotation matrices, fingertip frame -> world). Contact
normals n_i point out of the fingertip, into the object, as in the paper.

The adjustment fields descend the stability angles phi_i, whose gradients have units [rad/m]:
their speed parameter V_a then has units [m^2/s] (a speed times a length scale), and the field
speed is V_a |grad| = V_a / |c_2 - c_1| for two fingers.
"""

from __future__ import annotations

import numpy as np

from reflex_envs.geometry import cross_finger_gradient, stability_gradient
from reflex_envs.geometry.vec3 import cross, dot, norm

Array = np.ndarray


def tangent_projection(vectors: Array, normals: Array) -> Array:
    """(I - n_i n_i^T) v_i for unit normals n_i, shape ``(m, 3)``."""
    return vectors - dot(vectors, normals)[..., None] * normals


def closing_velocity(fingertip_pos: Array, speed: float) -> Array:
    """Eq. (2): each fingertip toward the centroid of the fingertips at ``speed`` [m/s].

    Args:
        fingertip_pos: fingertip sphere centres x_i [m], shape ``(m, 3)``.
        speed: V_c [m/s].
    """
    to_centre = fingertip_pos.mean(axis=0) - fingertip_pos
    dist = norm(to_centre)[:, None]
    return speed * np.divide(to_centre, dist, out=np.zeros_like(to_centre), where=dist > 0)


def normal_closing_velocity(normals: Array, speed: float) -> Array:
    """Eq. (3): each fingertip along its retained contact normal n_i at ``speed`` V_c [m/s]."""
    return speed * normals


def pgd_velocity(points: Array, normals: Array, speed: float) -> Array:
    """Eq. (4): projected gradient descent -V_a (I - n_i n_i^T) grad_{c_i} f [m/s].

    Args:
        points: contact points c_i [m], shape ``(m, 3)``.
        normals: unit contact normals n_i (into the object), shape ``(m, 3)``.
        speed: V_a [m^2/s].
    """
    return -speed * tangent_projection(stability_gradient(points, normals), normals)


def cfgd_velocity(points: Array, normals: Array, speed: float) -> Array:
    """Eq. (8): cross-finger gradient descent [m/s].

    Contact i descends the angles of the other fingers, -V_a (I - n_i n_i^T) sum_{j != i}
    grad_{c_i} phi_j; for two fingers x1 follows -grad_{c_1} phi_2, x2 follows -grad_{c_2} phi_1.
    Arguments as in :func:`pgd_velocity`.
    """
    return -speed * tangent_projection(cross_finger_gradient(points, normals), normals)


def with_normal_push(velocity: Array, normals: Array, speed: float) -> Array:
    """Eq. (10): v_i - V_n n_i, a small normal component [m/s] added to an adjustment field.

    With n_i pointing into the object, a positive V_n eases the fingertip off the surface, which
    the paper needed on hardware against sticky, high-friction fingertip rubber.
    """
    return velocity - speed * normals


def contact_offset_angle(
    fingertip_pos: Array, fingertip_rot: Array, contact_points: Array, reference_local: Array
) -> Array:
    """theta_i [rad]: angle at the sphere centre between the reference point and the contact.

    Args:
        fingertip_pos: sphere centres x_i [m], world frame, shape ``(m, 3)``.
        fingertip_rot: orientations R_i (fingertip -> world), shape ``(m, 3, 3)``.
        contact_points: contact points c_i [m], world frame, shape ``(m, 3)``.
        reference_local: x_{i,r} - x_i in the fingertip frame [m], shape ``(3,)`` or ``(m, 3)``.
    """
    u = np.einsum(
        "mij,mj->mi", fingertip_rot, np.broadcast_to(reference_local, fingertip_pos.shape)
    )
    w = contact_points - fingertip_pos
    return np.arctan2(norm(cross(u, w)), dot(u, w))


def orientation_velocity(
    fingertip_pos: Array,
    fingertip_rot: Array,
    contact_points: Array,
    reference_local: Array,
    speed: float,
) -> Array:
    """Eq. (5): angular velocity [rad/s, world frame] that turns the reference point to the contact.

    With u = R_i r (the reference direction) and w = c_i - x_i, rotating the fingertip at omega
    changes theta_i at d theta / dt = omega . (u x d theta / du), so the (unit-norm) gradient of
    theta_i with respect to the fingertip's angular velocity is -(u x w) / |u x w|. The field
    omega = -W grad = W (u x w) / |u x w| reduces theta_i at exactly W [rad/s]; this is the
    direction of eq. (5)'s -W [d theta / dR R^T]_vec. It is zero where theta_i is 0 or pi.
    Arguments as in :func:`contact_offset_angle`, plus ``speed`` W [rad/s].
    """
    u = np.einsum(
        "mij,mj->mi", fingertip_rot, np.broadcast_to(reference_local, fingertip_pos.shape)
    )
    w = contact_points - fingertip_pos
    axis = cross(u, w)
    length = norm(axis)[:, None]
    scale = (norm(u) * norm(w))[:, None]
    return speed * np.divide(axis, length, out=np.zeros_like(axis), where=length > 1e-12 * scale)
