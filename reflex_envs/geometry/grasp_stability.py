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

The per-contact arithmetic runs on Python floats (numpy's per-call cost dominates on a few
contacts), operation for operation that of the numpy expressions it replaced: row sums in order
from +0.0 (as numpy sums a row of 3, and any column), np.arctan2 kept.
"""

from __future__ import annotations

import math

import numpy as np

from reflex_envs.geometry.vec3 import Vec3, mean_row

Array = np.ndarray

_MIN_LEVER = 1e-12  # [m] below this |cbar - c_i| the angle is undefined


def _levers(points: list) -> list[tuple[float, float, float]]:
    """cbar - c_i for each contact [m], m rows of 3 (Python floats)."""
    cx, cy, cz = mean_row(points)
    return [(cx - x, cy - y, cz - z) for x, y, z in points]


def grasp_angles(points: Array, normals: Array) -> Array:
    """phi_i = angle(n_i, cbar - c_i) [rad] for each contact, shape ``(m,)``.

    Args:
        points: contact points c_i, world frame [m], shape ``(m, 3)``.
        normals: contact normals n_i (into the object), world frame, shape ``(m, 3)``; they need
            not be unit length.
    """
    points, normals = contact_arrays(points, normals)
    return grasp_angle_rows(points.tolist(), normals.tolist())


def grasp_angle_rows(points: list[list[float]], normals: list[list[float]]) -> Array:
    """phi_i [rad] for each contact, shape ``(m,)``: :func:`grasp_angles`' values from m >= 2
    contact points c_i [m] and normals n_i (into the object, not necessarily unit length), both
    world frame, as m rows of 3 plain floats each (unchecked)."""
    sines, cosines, defined = [], [], []
    for (bx, by, bz), (nx, ny, nz) in zip(_levers(points), normals, strict=True):
        cx, cy, cz = ny * bz - nz * by, nz * bx - nx * bz, nx * by - ny * bx  # n x b
        sines.append(math.sqrt(0.0 + cx * cx + cy * cy + cz * cz))
        cosines.append(0.0 + nx * bx + ny * by + nz * bz)
        defined.append(math.sqrt(0.0 + bx * bx + by * by + bz * bz) > _MIN_LEVER)
    phi = np.arctan2(sines, cosines)  # accurate near 0 and pi
    return phi if all(defined) else np.where(defined, phi, 0.5 * np.pi)


def grasp_stability(points: Array, normals: Array) -> float:
    """f = sum_i phi_i [rad], eq. (1) with (7); 0 for an antipodal grasp."""
    return float(np.sum(grasp_angles(points, normals)))


def grasp_angle_gradients(points: Array, normals: Array) -> Array:
    """d phi_j / d c_i [rad/m] as an array ``G`` of shape ``(m, m, 3)`` with ``G[j, i]``.

    With b_j = cbar - c_j and u_j the unit vector perpendicular to b_j in the plane of (n_j, b_j),
    pointing toward n_j: d phi_j / d b_j = -u_j / |b_j| and d b_j / d c_i = (1/m - [i = j]) I.
    """
    points, normals = contact_arrays(points, normals)
    return np.array(_gradient_terms(points.tolist(), normals.tolist()))


def stability_gradient(points: Array, normals: Array) -> Array:
    """grad_{c_i} f = sum_j d phi_j / d c_i [rad/m], shape ``(m, 3)``: PGD's direction, eq. (4)."""
    points, normals = contact_arrays(points, normals)
    return np.array(stability_gradient_rows(points.tolist(), normals.tolist()))


def cross_finger_gradient(points: Array, normals: Array) -> Array:
    """sum_{j != i} d phi_j / d c_i [rad/m], shape ``(m, 3)``: the CFGD direction, eq. (8).

    Each contact descends the angles of the other fingers; for m = 2 this is
    grad_{c_1} phi_2 and grad_{c_2} phi_1 exactly as in eq. (8).
    """
    points, normals = contact_arrays(points, normals)
    return np.array(cross_finger_gradient_rows(points.tolist(), normals.tolist()))


def stability_gradient_rows(points: list, normals: list) -> list[list[float]]:
    """:func:`stability_gradient` on m rows of 3 Python floats (unchecked), as m lists."""
    return _weighted_sums(_lever_gradients(points, normals))


def cross_finger_gradient_rows(points: list, normals: list) -> list[list[float]]:
    """:func:`cross_finger_gradient` on m rows of 3 Python floats (unchecked), as m lists."""
    d = _lever_gradients(points, normals)
    own = 1.0 / len(d) - 1.0  # the weight of G[i][i]
    return [
        [x - own * dx, y - own * dy, z - own * dz]
        for (x, y, z), (dx, dy, dz) in zip(_weighted_sums(d), d, strict=True)
    ]


def _lever_gradients(points: list, normals: list) -> list[list[float]]:
    """d phi_j / d b_j [rad/m] per contact j, m lists of 3."""
    return [_angle_lever_gradient(b, n) for b, n in zip(_levers(points), normals, strict=True)]


def _gradient_terms(points: list, normals: list) -> list[list[list[float]]]:
    """``G[j][i]`` of :func:`grasp_angle_gradients` as nested lists: the weight
    1/m - [i = j] times d phi_j / d b_j."""
    d = _lever_gradients(points, normals)
    m = len(d)
    weights = [[1.0 / m - (1.0 if i == j else 0.0) for i in range(m)] for j in range(m)]
    return [[[w * x for x in d_j] for w in w_j] for w_j, d_j in zip(weights, d, strict=True)]


def _weighted_sums(d: list[list[float]]) -> list[list[float]]:
    """sum_j G[j][i] per i [rad/m], as numpy's ``G.sum(axis=0)`` (in order, from +0.0), with
    G[j][i] = (1/m - [i = j]) d[j]."""
    m = len(d)
    share = 1.0 / m
    rows = []
    for i in range(m):
        x = y = z = 0.0
        for j, (dx, dy, dz) in enumerate(d):
            w = share - (1.0 if i == j else 0.0)
            x += w * dx
            y += w * dy
            z += w * dz
        rows.append([x, y, z])
    return rows


def _angle_lever_gradient(b: Vec3, n: Vec3) -> Vec3:
    """d phi / d b [rad/m] of phi = angle(n, b): -u / |b|, u the unit vector perpendicular to b
    in the plane of (n, b) toward n; zero at phi = 0 or pi (a minimum or maximum: the
    direction is undefined) and where |b| or |n| vanishes. Written out per coordinate (the
    arithmetic of the vec3 helpers, without their call cost)."""
    bx, by, bz = b
    nx, ny, nz = n
    b_len = math.sqrt(0.0 + bx * bx + by * by + bz * bz)
    n_len = math.sqrt(0.0 + nx * nx + ny * ny + nz * nz)
    if not b_len > _MIN_LEVER or n_len == 0.0:
        return (0.0, 0.0, 0.0)
    bx, by, bz = bx / b_len, by / b_len, bz / b_len
    nx, ny, nz = nx / n_len, ny / n_len, nz / n_len
    along = 0.0 + nx * bx + ny * by + nz * bz
    px, py, pz = nx - along * bx, ny - along * by, nz - along * bz
    sin = math.sqrt(0.0 + px * px + py * py + pz * pz)
    if not sin > 1e-12:
        return (0.0, 0.0, 0.0)
    scale = sin * b_len
    return (-px / scale, -py / scale, -pz / scale)


def contact_arrays(points: Array, normals: Array) -> tuple[Array, Array]:
    """``points`` and ``normals`` as float64 arrays of the same shape (m, 3), m >= 2, or a
    ValueError naming the shape."""
    points = np.asarray(points, dtype=float)
    normals = np.asarray(normals, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] < 2:
        raise ValueError(f"points must have shape (m, 3) with m >= 2, got {points.shape}")
    if normals.shape != points.shape:
        raise ValueError(
            f"normals must have the shape of points {points.shape}, got {normals.shape}"
        )
    return points, normals
