"""The adjustment fields of the reflex controller, eq. (4) and (8), and their m-contact variants.

Pure functions of contact geometry, world frame, SI units: positions [m], linear speeds [m/s].
Arrays of m contacts have shape ``(m, 3)``; fingertip orientations have shape ``(m, 3, 3)``
(rotation matrices, fingertip frame -> world). Contact normals n_i point out of the fingertip,
into the object, as in the paper. The per-fingertip fields of closing, eq. (2) and (3), the
normal push, eq. (10), and the orientation field, eq. (5), are written out on Python floats in
:mod:`policies.reflex.twists` (their numpy forms are the reference of
``tests/test_reflex_bit_identity.py``).

The adjustment fields descend the stability angles phi_i, whose gradients have units [rad/m]:
their speed parameter V_a then has units [m^2/s] (a speed times a length scale), and the field
speed is V_a |grad| = V_a / |c_2 - c_1| for two fingers.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from reflex_envs.geometry import (
    contact_arrays,
    cross_finger_gradient,
    cross_finger_gradient_rows,
    grasp_angle_gradients,
    separation_barrier_gradient,
    spread_gradient,
    stability_gradient_rows,
)
from reflex_envs.geometry.vec3 import dot

Array = np.ndarray
Rows = Sequence[Sequence[float]]
"""m rows of 3 Python floats (lists or tuples), world frame."""

SPREAD_WEIGHT = 0.3
"""w of :func:`spread_cfgd_velocity` (dimensionless: S's gradient and the angles' gradients
share the units 1/m)."""
NULL_SPREAD_WEIGHT = 1.0
"""w of :func:`null_space_spread_cfgd_velocity`."""
BARRIER_RATIO = 0.5
"""kappa of :func:`barrier_cfgd_velocity`: pairs closer than kappa times the largest pair
distance are pushed apart."""


def tangent_projection(vectors: Array, normals: Array) -> Array:
    """(I - n_i n_i^T) v_i for unit normals n_i, shape ``(m, 3)``."""
    return vectors - dot(vectors, normals)[..., None] * normals


def pgd_velocity(points: Array, normals: Array, speed: float) -> Array:
    """Eq. (4): projected gradient descent -V_a (I - n_i n_i^T) grad_{c_i} f [m/s].

    Args:
        points: contact points c_i [m], shape ``(m, 3)``.
        normals: unit contact normals n_i (into the object), shape ``(m, 3)``.
        speed: V_a [m^2/s].
    """
    points, normals = contact_arrays(points, normals)
    return np.array(pgd_rows(points.tolist(), normals.tolist(), speed))


def cfgd_velocity(points: Array, normals: Array, speed: float) -> Array:
    """Eq. (8): cross-finger gradient descent [m/s].

    Contact i descends the angles of the other fingers, -V_a (I - n_i n_i^T) sum_{j != i}
    grad_{c_i} phi_j; for two fingers x1 follows -grad_{c_1} phi_2, x2 follows -grad_{c_2} phi_1.
    Arguments as in :func:`pgd_velocity`.
    """
    points, normals = contact_arrays(points, normals)
    return np.array(cfgd_rows(points.tolist(), normals.tolist(), speed))


def pgd_rows(points: Rows, normals: Rows, speed: float) -> list[list[float]]:
    """:func:`pgd_velocity` on m rows of 3 Python floats (unchecked), as m lists [m/s]."""
    return _tangent_descent(stability_gradient_rows(points, normals), normals, speed)


def cfgd_rows(points: Rows, normals: Rows, speed: float) -> list[list[float]]:
    """:func:`cfgd_velocity` on m rows of 3 Python floats (unchecked), as m lists [m/s]."""
    return _tangent_descent(cross_finger_gradient_rows(points, normals), normals, speed)


pgd_velocity.rows = pgd_rows  # type: ignore[attr-defined]
cfgd_velocity.rows = cfgd_rows  # type: ignore[attr-defined]
# The row form travels with the field (policies.reflex.adjustment.field_rows reads it).


def _tangent_descent(gradient: Rows, normals: Rows, speed: float) -> list[list[float]]:
    """-speed (I - n_i n_i^T) g_i [m/s] per row, as the numpy expression
    ``-speed * tangent_projection(g, n)``."""
    s = -speed
    return [[s * x, s * y, s * z] for x, y, z in tangent_rows(gradient, normals)]


def tangent_rows(vectors: Rows, normals: Rows) -> list[list[float]]:
    """:func:`tangent_projection` on m rows of 3 Python floats, as m lists (its arithmetic
    written out: numpy's per-call cost dominates on a few rows)."""
    out = []
    for (vx, vy, vz), (nx, ny, nz) in zip(vectors, normals, strict=True):
        along = 0.0 + vx * nx + vy * ny + vz * nz  # vec3.dot3, written out
        out.append([vx - along * nx, vy - along * ny, vz - along * nz])
    return out


def spread_cfgd_velocity(
    points: Array, normals: Array, speed: float, weight: float = SPREAD_WEIGHT
) -> Array:
    """CFGD on f plus descent of the contacts' spread energy S, for m >= 3 contacts [m/s].

    v_i = -V_a (I - n_i n_i^T) (sum_{j != i} grad_{c_i} phi_j + w grad_{c_i} S), with
    S = -sum_{i<j} ln |c_i - c_j| (:func:`~reflex_envs.geometry.spread_energy`): the cross-finger
    descent of eq. (8) and a logarithmic repulsion that makes merged contacts infinitely costly.
    For two contacts it is :func:`cfgd_velocity` exactly (the paper's method). Arguments as in
    :func:`pgd_velocity`; ``weight`` w is dimensionless.
    """
    if len(points) == 2:
        return cfgd_velocity(points, normals, speed)
    grad = cross_finger_gradient(points, normals) + weight * spread_gradient(points)
    return -speed * tangent_projection(grad, normals)


def null_space_spread_cfgd_velocity(
    points: Array, normals: Array, speed: float, weight: float = NULL_SPREAD_WEIGHT
) -> Array:
    """CFGD with the spread descent confined to the null space of grad f, for m >= 3 [m/s].

    v = v_CFGD + N (-V_a w T grad S), where T stacks the tangent projections and N removes the
    component along the stacked tangent gradient g = T grad f (a 3m vector): to first order the
    spreading moves the contacts along the level set of f, so it never undoes the descent of f,
    and f alone decides where the contacts meet. Two contacts: :func:`cfgd_velocity` exactly.
    Arguments as in :func:`spread_cfgd_velocity`.
    """
    if len(points) == 2:
        return cfgd_velocity(points, normals, speed)
    spread = -speed * weight * tangent_projection(spread_gradient(points), normals)
    cfgd, g = _cfgd_and_tangent_grad_f(points, normals, speed)
    return cfgd + _without_component(spread, g)


def barrier_cfgd_velocity(
    points: Array, normals: Array, speed: float, ratio: float = BARRIER_RATIO
) -> Array:
    """CFGD with a separation barrier in the null space of grad f, for m >= 3 [m/s].

    As :func:`null_space_spread_cfgd_velocity` with S replaced by the barrier
    B = sum_{i<j} max(0, ln(d / |c_i - c_j|)) (:func:`~reflex_envs.geometry.separation_barrier`),
    d = ``ratio`` times the largest pair distance of the current contacts (re-evaluated every
    call, so the field needs no object size): it acts only on pairs that come closer than a fixed
    fraction of the grasp's size, and a grasp whose pairs are all farther apart sees plain CFGD.
    Two contacts: :func:`cfgd_velocity` exactly.
    """
    if len(points) == 2:
        return cfgd_velocity(points, normals, speed)
    gap = ratio * np.sqrt(np.max(np.sum((points[:, None] - points[None]) ** 2, axis=-1)))
    push = -speed * tangent_projection(separation_barrier_gradient(points, gap), normals)
    cfgd, g = _cfgd_and_tangent_grad_f(points, normals, speed)
    return cfgd + _without_component(push, g)


def m_contact_adjustment_velocity(points: Array, normals: Array, speed: float) -> Array:
    """The adjustment field adopted for m contacts [m/s]: eq. (8) for two, and for m >= 3 the
    separation-barrier variant :func:`barrier_cfgd_velocity`, the one variant of eq. (8) that
    converges to non-degenerate grasps no less often than eq. (8) on every Table I family with
    three and four contacts (docs/results.md; with three on ellipsoids only level, 17 against 16
    of 100).

    Args:
        points: contact points c_i [m], world frame, shape ``(m, 3)``, m >= 2.
        normals: unit contact normals n_i (into the object), world frame, shape ``(m, 3)``.
        speed: V_a [m^2/s].

    Returns:
        Tangential contact velocities [m/s], world frame, shape ``(m, 3)``.
    """
    return barrier_cfgd_velocity(points, normals, speed)


def _cfgd_and_tangent_grad_f(points: Array, normals: Array, speed: float) -> tuple[Array, Array]:
    """(:func:`cfgd_velocity` [m/s], the tangent-projected grad f [rad/m]), both ``(m, 3)``,
    from one evaluation of the angle gradients (the sums of
    :func:`~reflex_envs.geometry.stability_gradient` and
    :func:`~reflex_envs.geometry.cross_finger_gradient`)."""
    g = grasp_angle_gradients(points, normals)
    m = len(g)
    grad_f = g.sum(axis=0)
    cross_grad = grad_f - g[np.arange(m), np.arange(m)]
    return -speed * tangent_projection(cross_grad, normals), tangent_projection(grad_f, normals)


def _without_component(v: Array, g: Array) -> Array:
    """v minus its projection on g, both ``(m, 3)`` read as one 3m vector."""
    gg = float(np.sum(g * g))
    return v if gg <= 1e-24 else v - (np.sum(v * g) / gg) * g


def reference_directions(fingertip_rot: Array, reference_local: Array) -> Array:
    """u_i = R_i (x_{i,r} - x_i) [m], world frame, shape ``(m, 3)``: the reference points as
    seen from the sphere centres (``reference_local`` of shape ``(3,)`` or ``(m, 3)``)."""
    shape = (len(fingertip_rot), 3)
    local = reference_local
    if np.shape(local) != shape:
        local = np.broadcast_to(local, shape)
    return np.einsum("mij,mj->mi", fingertip_rot, local)
