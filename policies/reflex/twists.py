"""The desired fingertip twists of each reflex mode, and the sensed normal force they hold.

Gripper closing (:func:`closing_twists`: eq. (2), (3) and the hold), grasp adjustment
(:func:`adjusting_twists`: eq. (4) or (8), (10), (5) and rolling), per fingertip in the world
frame. The per-step arithmetic runs on Python floats, m rows of 3 (numpy's per-call cost
dominates on two or three fingertips), operation for operation that of numpy expressions on
:mod:`reflex_envs.geometry.vec3` and :mod:`policies.reflex.fields` (row sums in order from +0.0,
as numpy sums a row of 3); numpy's einsum, arctan2 and matrix products are kept where their
summation order is not a loop's. ``tests/test_reflex_bit_identity.py`` holds the numpy forms.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from policies.reflex.adjustment import Field, field_rows
from policies.reflex.fields import reference_directions
from policies.reflex.modes import ModeDecision, as_lists
from policies.reflex.params import ReflexParams
from reflex_envs.geometry.vec3 import dot3, mean_row, sum_rows, total

__all__ = [
    "adjusting_twists",
    "closing_twists",
    "holding_speed",
    "normal_force",
    "normal_forces",
    "quat_to_rotation",
    "rolling_velocity",
]


def quat_to_rotation(quat: np.ndarray) -> np.ndarray:
    """Rotation matrices (m, 3, 3) from unit quaternions (m, 4), wxyz."""
    quat = np.ascontiguousarray(quat, dtype=float)
    rot = np.empty((len(quat), 9))
    for q, r in zip(quat, rot, strict=True):
        mujoco.mju_quat2Mat(r, q)
    return rot.reshape(-1, 3, 3)


def normal_force(force: np.ndarray | list, point: np.ndarray | list) -> np.ndarray:
    """Sensed normal force [N] per fingertip, positive when pressed; 0 without a contact point.

    Args:
        force: Force on each fingertip, fingertip frame [N], (m, 3) (an array or m lists of 3).
        point: Contact point on each sphere, fingertip frame [m], (m, 3).
    """
    return np.array(normal_forces(as_lists(force), as_lists(point)))


def normal_forces(force: list, point: list) -> list[float]:
    """:func:`normal_force` on m rows of 3 Python floats, as a list (the arithmetic of
    ``-dot(force, point) / norm(point)``, numpy's row sums from +0.0, so -0.0 where the three
    products are -0.0; :func:`reflex_envs.sensors.reading.normal_force_rows` sums without the
    +0.0 and gives +0.0 there, and no sign fix on its results tells that zero from one of an
    underflow)."""
    out = []
    for (fx, fy, fz), (px, py, pz) in zip(force, point, strict=True):
        length = math.sqrt(0.0 + px * px + py * py + pz * pz)
        out.append(-(0.0 + fx * px + fy * py + fz * pz) / length if length > 0.0 else 0.0)
    return out


def rolling_velocity(
    tangential: np.ndarray, normals: np.ndarray, fingertip_rot: np.ndarray, radius: float
) -> np.ndarray:
    """Angular velocities [rad/s, world] that roll the fingertips along their sliding motion.

    A sphere of radius r whose centre moves at v (tangential) rolls without slip on a still
    surface of normal n at omega = (v x n) / r. Only what the hand can do without sweeping the
    arm is kept: each finger's own rotation about its flexion axis (fingertip frame y), and one
    rotation of the whole hand about the mean finger axis (fingertip frame x) shared by all m.

    Args:
        tangential: Fingertip velocities in the contact tangent planes [m/s], (m, 3).
        normals: Unit contact normals (into the object), (m, 3).
        fingertip_rot: Orientations R_i (fingertip -> world), (m, 3, 3).
        radius: Fingertip sphere radius r [m].
    """
    return np.array(
        rolling_rows(as_lists(tangential), as_lists(normals), fingertip_rot, radius)
    )


def rolling_rows(
    tangential: list, normals: list | tuple, fingertip_rot: np.ndarray, radius: float
) -> list[list[float]]:
    """:func:`rolling_velocity` of m rows of 3 Python floats, as m lists [rad/s]."""
    rot = fingertip_rot.tolist()
    roll_rows = [  # (v x n) / r, vec3's cross written out
        [(vy * nz - vz * ny) / radius, (vz * nx - vx * nz) / radius, (vx * ny - vy * nx) / radius]
        for (vx, vy, vz), (nx, ny, nz) in zip(tangential, normals, strict=True)
    ]
    # The matrix products stay numpy's (BLAS: its summation order is not a loop's, and it
    # depends on the operands' memory order: roll has the Fortran order numpy's cross gives).
    roll = np.array(roll_rows, order="F")
    axis_sum = sum_rows([(r[0][0], r[1][0], r[2][0]) for r in rot])  # the R_i's x axes
    summed = np.array(axis_sum)
    length = math.sqrt(summed @ summed)
    finger_axis = [a / length for a in axis_sum]
    shared = total((roll @ np.array(finger_axis)).tolist()) / len(roll_rows)
    hx, hy, hz = (shared * a for a in finger_axis)
    rows = []
    for (wx, wy, wz), ((_, fx, _), (_, fy, _), (_, fz, _)) in zip(roll_rows, rot, strict=True):
        along = 0.0 + wx * fx + wy * fy + wz * fz  # roll . flexion (column 1 of R_i)
        rows.append([along * fx + hx, along * fy + hy, along * fz + hz])
    return rows


def holding_speed(
    force: np.ndarray | list, params: ReflexParams, target: float | None = None
) -> np.ndarray:
    """Speed [m/s] along n_i, inward positive, that regulates each contact's normal force to
    ``target`` [N] (None: ``squeeze_force``; see :class:`~policies.reflex.grip.HoldForce`):
    ``clip(squeeze_gain (target - F_i), +-squeeze_speed_max)``."""
    return np.array(holding_speeds(as_lists(force), params, target))


def holding_speeds(force: list, params: ReflexParams, target: float | None = None) -> list[float]:
    """:func:`holding_speed` of m Python floats, as a list."""
    p = params
    limit = p.squeeze_speed_max
    gain = p.squeeze_gain
    target = p.squeeze_force if target is None else target
    return [max(-limit, min(limit, gain * (target - f))) for f in force]


def closing_twists(
    decision: ModeDecision,
    fingertip_pos: np.ndarray | list,
    force: np.ndarray | list,
    params: ReflexParams,
    hold_force: float | None = None,
) -> np.ndarray:
    """Fingertip linear velocities [m/s, world] (m, 3) of gripper closing.

    A fingertip that has never touched follows eq. (2) toward the centroid at
    ``closing_speed``; one that has touched closes along its retained normal, eq. (3), at
    ``reclosing_speed``; one that touches now holds ``hold_force`` [N] (None:
    ``squeeze_force``) along its normal. Plain Python floats per fingertip: eq. (2),
    V_c (cbar - x_i) / |cbar - x_i| (0 where it vanishes), and eq. (3), V_c n_i.

    Args:
        decision: This step's contacts (touching, touched, retained normals).
        fingertip_pos: Sphere centres x_i [m], (m, 3) (an array or m lists of 3).
        force: Sensed normal force per fingertip [N], (m,).
        params: Speeds.
    """
    pos = as_lists(fingertip_pos)
    touching, touched = decision.touching_flags, decision.touched_flags
    hold = holding_speeds(as_lists(force), params, hold_force) if any(touching) else None
    cx, cy, cz = mean_row(pos)
    speed, reclose = params.closing_speed, params.reclosing_speed
    linear = []
    for i, ((x, y, z), (nx, ny, nz)) in enumerate(zip(pos, decision.normal_rows, strict=True)):
        if touching[i]:
            h = hold[i]
            linear.append([h * nx, h * ny, h * nz])
        elif touched[i]:
            linear.append([reclose * nx, reclose * ny, reclose * nz])
        else:  # eq. (2): (cbar - x) / |cbar - x| (0 where it vanishes) times V_c
            tx, ty, tz = cx - x, cy - y, cz - z
            dist = math.sqrt(0.0 + tx * tx + ty * ty + tz * tz)
            if dist > 0.0:
                linear.append([speed * (tx / dist), speed * (ty / dist), speed * (tz / dist)])
            else:
                linear.append([speed * 0.0] * 3)
    return np.array(linear)


def adjusting_twists(
    decision: ModeDecision,
    fingertip_pos: np.ndarray | list,
    fingertip_rot: np.ndarray,
    force: np.ndarray | list,
    reference_local: np.ndarray,
    radius: float,
    field: Field,
    params: ReflexParams,
    hold_force: float | None = None,
) -> tuple[np.ndarray, np.ndarray | None, tuple[float, ...]]:
    """Desired fingertip twists of grasp adjustment (world frame) and the QP's angular weights.

    Linear: ``field`` (eq. 4 or 8) on the retained contacts, capped at ``adjust_speed_max``,
    plus :func:`holding_speed` and eq. (10) along n_i. Angular: ``rolling`` x
    :func:`rolling_velocity`, replaced by eq. (5) where theta_i > delta (alpha_i = 1). Angular
    residuals are weighted alpha_i r^2 (r the fingertip radius), so that the angular term counts
    in surface speed [m/s] like the linear one. Plain Python floats per fingertip: eq. (10),
    v_i - V_n n_i; theta_i, the angle at x_i between u = R_i r_i and w = c_i - x_i; eq. (5),
    W (u x w) / |u x w| [rad/s] (0 where theta_i is 0 or pi), which lowers theta_i at exactly W
    (docs/geometry.md).

    Args:
        decision: This step's retained contacts c_i, n_i.
        fingertip_pos: Sphere centres x_i [m], (m, 3) (an array or m lists of 3).
        fingertip_rot: Orientations R_i (fingertip -> world), (m, 3, 3).
        force: Sensed normal force per fingertip [N], (m,).
        reference_local: x_{i,r} - x_i in each fingertip frame [m], (m, 3).
        radius: Fingertip sphere radius r [m].
        field: The adjustment field, ``(points, normals, V_a) -> velocities``.
        params: Speeds and thresholds.
        hold_force: Normal force [N] to hold (None: ``squeeze_force``).

    Returns:
        Linear velocities [m/s] (m, 3), angular velocities [rad/s] (m, 3) or None, and the QP
        weights of the angular terms [(m/s)^2 per (rad/s)^2].
    """
    p = params
    points, normals = decision.point_rows, decision.normal_rows
    rows = field_rows(field, points, normals, p.adjust_speed)
    lengths = [math.sqrt(dot3(v, v)) for v in rows]
    # numpy's max: NaN where any length is (Python's max would drop a NaN after the first)
    peak = math.nan if any(map(math.isnan, lengths)) else max(lengths)
    if peak > p.adjust_speed_max:
        scale = p.adjust_speed_max / peak
        rows = [[x * scale for x in v] for v in rows]
    hold = holding_speeds(as_lists(force), p, hold_force)
    push = p.normal_speed
    linear = np.array(
        [
            [(tx + h * nx) - push * nx, (ty + h * ny) - push * ny, (tz + h * nz) - push * nz]
            for (tx, ty, tz), h, (nx, ny, nz) in zip(rows, hold, normals, strict=True)
        ]
    )

    # u = R_i r_i, w = c_i - x_i, u x w and u . w per fingertip (the vec3 arithmetic, written out)
    u = reference_directions(fingertip_rot, reference_local).tolist()
    w, axes, sines, cosines = [], [], [], []
    for (ux, uy, uz), (cx, cy, cz), (x, y, z) in zip(
        u, points, as_lists(fingertip_pos), strict=True
    ):
        wx, wy, wz = cx - x, cy - y, cz - z
        ax, ay, az = uy * wz - uz * wy, uz * wx - ux * wz, ux * wy - uy * wx
        w.append((wx, wy, wz))
        axes.append((ax, ay, az))
        sines.append(math.sqrt(0.0 + ax * ax + ay * ay + az * az))
        cosines.append(0.0 + ux * wx + uy * wy + uz * wz)
    theta = np.arctan2(sines, cosines).tolist()
    rotate = [t > p.valid_angle for t in theta]
    rolling_alpha = p.rolling_weight if p.rolling > 0.0 else 0.0
    alpha = [1.0 if r else rolling_alpha for r in rotate]
    if not any(alpha):
        return linear, None, (0.0,) * len(alpha)
    if p.rolling > 0.0:  # the field is tangent already (eq. 4 and 8 project it)
        rolling = rolling_rows(rows, normals, fingertip_rot, radius)
        angular = [[p.rolling * x for x in row] for row in rolling]
    else:
        angular = [[0.0, 0.0, 0.0] for _ in rows]
    for i, r in enumerate(rotate):
        if r:  # eq. (5): W (u x w) / |u x w|
            scale = math.sqrt(dot3(u[i], u[i])) * math.sqrt(dot3(w[i], w[i]))
            big = sines[i] > 1e-12 * scale
            angular[i] = [p.rotation_speed * (a / sines[i] if big else 0.0) for a in axes[i]]
    return linear, np.array(angular), tuple(a * radius * radius for a in alpha)
