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

from reflex_envs.geometry.vec3 import cross3, dot3, sum_rows

Array = np.ndarray

_MIN_LEVER = 1e-12  # [m] below this |cbar - c_i| the angle is undefined


def _levers(points: list) -> list[list[float]]:
    """cbar - c_i for each contact [m], m rows of 3 (Python floats)."""
    m = len(points)
    centre = [c / m for c in sum_rows(points)]
    return [[c - x for c, x in zip(centre, p, strict=True)] for p in points]


def grasp_angles(points: Array, normals: Array) -> Array:
    """phi_i = angle(n_i, cbar - c_i) [rad] for each contact, shape ``(m,)``.

    Args:
        points: contact points c_i, world frame [m], shape ``(m, 3)``.
        normals: contact normals n_i (into the object), world frame, shape ``(m, 3)``; they need
            not be unit length.
    """
    points, normals = contact_arrays(points, normals)
    levers = _levers(points.tolist())
    rows = normals.tolist()
    sines = [math.sqrt(dot3(c, c)) for c in map(cross3, rows, levers)]
    phi = np.arctan2(sines, list(map(dot3, rows, levers)))  # accurate near 0 and pi
    defined = [math.sqrt(dot3(b, b)) > _MIN_LEVER for b in levers]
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
        [s - own * x for s, x in zip(total, d_i, strict=True)]
        for total, d_i in zip(_weighted_sums(d), d, strict=True)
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


def _angle_lever_gradient(b: list[float], n: list[float]) -> list[float]:
    """d phi / d b [rad/m] of phi = angle(n, b): -u / |b|, u the unit vector perpendicular to b
    in the plane of (n, b) toward n; zero at phi = 0 or pi (a minimum or maximum: the
    direction is undefined) and where |b| or |n| vanishes."""
    b_len = math.sqrt(dot3(b, b))
    n_len = math.sqrt(dot3(n, n))
    if not b_len > _MIN_LEVER or n_len == 0.0:
        return [0.0, 0.0, 0.0]
    b_hat = [x / b_len for x in b]
    n_hat = [x / n_len for x in n]
    along = dot3(n_hat, b_hat)
    perp = [x - along * y for x, y in zip(n_hat, b_hat, strict=True)]
    sin = math.sqrt(dot3(perp, perp))
    if not sin > 1e-12:
        return [0.0, 0.0, 0.0]
    scale = sin * b_len
    return [-x / scale for x in perp]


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
