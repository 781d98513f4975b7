"""The antipodal grasp-stability function of the paper, eq. (1) and (7), and its gradients.

For m contact points c_i with contact normals n_i (pointing out of the fingertip, into the
object), the stability angle of contact i is

    phi_i = angle(n_i, cbar - c_i),     cbar = (1/m) sum_j c_j,

and f = sum_i phi_i. For two fingers cbar - c_1 = (c_2 - c_1) / 2, so phi_1 = angle(n_1, c_2 - c_1)
and phi_2 = angle(n_2, c_1 - c_2): exactly eq. (7). f = 0 is an antipodal grasp.

Gradients are taken with respect to the contact points with the normals held fixed, as in the
paper's eq. (4) and (8). Everything is in the world frame: points [m], angles [rad], gradients
[rad/m]. When cbar - c_i vanishes the angle is undefined; it is then reported as pi/2 (the limit
of two contacts that slide together on a smooth surface) with a zero gradient.
"""

from __future__ import annotations

import numpy as np

from reflex_envs.geometry.vec3 import cross, dot, norm

Array = np.ndarray

_MIN_LEVER = 1e-12  # [m] below this |cbar - c_i| the angle is undefined


def _levers(points: Array) -> Array:
    """cbar - c_i for each contact, shape ``(m, 3)`` [m]."""
    return points.sum(axis=0) / len(points) - points


def grasp_angles(points: Array, normals: Array) -> Array:
    """phi_i = angle(n_i, cbar - c_i) [rad] for each contact, shape ``(m,)``.

    Args:
        points: contact points c_i, world frame [m], shape ``(m, 3)``.
        normals: contact normals n_i (into the object), world frame, shape ``(m, 3)``; they need
            not be unit length.
    """
    points, normals = _check(points, normals)
    b = _levers(points)
    phi = np.arctan2(norm(cross(normals, b)), dot(normals, b))  # accurate near 0 and pi
    return np.where(norm(b) > _MIN_LEVER, phi, 0.5 * np.pi)


def grasp_stability(points: Array, normals: Array) -> float:
    """f = sum_i phi_i [rad], eq. (1) with (7); 0 for an antipodal grasp."""
    return float(np.sum(grasp_angles(points, normals)))


def grasp_angle_gradients(points: Array, normals: Array) -> Array:
    """d phi_j / d c_i [rad/m] as an array ``G`` of shape ``(m, m, 3)`` with ``G[j, i]``.

    With b_j = cbar - c_j and u_j the unit vector perpendicular to b_j in the plane of (n_j, b_j),
    pointing toward n_j: d phi_j / d b_j = -u_j / |b_j| and d b_j / d c_i = (1/m - [i = j]) I.
    """
    points, normals = _check(points, normals)
    m = len(points)
    b = _levers(points)
    b_len = norm(b)
    safe_len = np.where(b_len > _MIN_LEVER, b_len, 1.0)
    b_hat = b / safe_len[:, None]
    n_hat = normals / norm(normals)[:, None]
    perp = n_hat - dot(n_hat, b_hat)[:, None] * b_hat
    sin = norm(perp)
    # At phi = 0 or pi the gradient direction is undefined (a minimum or maximum): use zero.
    ok = (sin > 1e-12) & (b_len > _MIN_LEVER)
    d_phi_d_b = np.where(ok[:, None], -perp / np.where(ok, sin * safe_len, 1.0)[:, None], 0.0)
    weights = np.full((m, m), 1.0 / m) - np.eye(m)  # d b_j / d c_i, indexed [j, i]
    return weights[:, :, None] * d_phi_d_b[:, None, :]


def stability_gradient(points: Array, normals: Array) -> Array:
    """grad_{c_i} f = sum_j d phi_j / d c_i [rad/m], shape ``(m, 3)``: PGD's direction, eq. (4)."""
    return grasp_angle_gradients(points, normals).sum(axis=0)


def cross_finger_gradient(points: Array, normals: Array) -> Array:
    """sum_{j != i} d phi_j / d c_i [rad/m], shape ``(m, 3)``: the CFGD direction, eq. (8).

    Each contact descends the angles of the other fingers; for m = 2 this is
    grad_{c_1} phi_2 and grad_{c_2} phi_1 exactly as in eq. (8).
    """
    g = grasp_angle_gradients(points, normals)
    m = g.shape[0]
    return g.sum(axis=0) - g[np.arange(m), np.arange(m)]


def _check(points: Array, normals: Array) -> tuple[Array, Array]:
    points = np.asarray(points, dtype=float)
    normals = np.asarray(normals, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] < 2:
        raise ValueError(f"points must have shape (m, 3) with m >= 2, got {points.shape}")
    if normals.shape != points.shape:
        raise ValueError(
            f"normals must have the shape of points {points.shape}, got {normals.shape}"
        )
    return points, normals
