"""Virtual fingers: the two sides of a hand's opposition as the two contacts of the paper.

A hand whose fingertips oppose in two groups (the three-finger hand: fingertips 1 and 3 side by
side against fingertip 2) can be read as a two-finger hand of *virtual fingers* (Arbib, Iberall
and Lyons' term): side k has the contact point C_k = mean of its contact points and the normal
N_k = the direction of the sum of its unit normals. The paper's two-contact criterion and
fields then apply unchanged to (C_1, N_1), (C_2, N_2): :class:`SideAngles` gives the two angles
phi_1, phi_2 of eq. (7) (their mean is the lift criterion), :class:`SideField` moves every
fingertip of side k with its side's eq. (8) or (4) velocity, projected on its own tangent
plane. With one fingertip a side this is the paper's method exactly (up to rounding of the
normalised normals).

The direct m-contact criterion (phi_i to the centroid of all m contacts) has its minimum on a
flat face where the two side-by-side fingertips coincide, which fingertips of finite size
cannot reach; the virtual fingers' criterion is zero whenever the two sides' centres face each
other along their normals, e.g. a thumb centred opposite the two fingers on a box.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from policies.reflex.adjustment import Field, field_rows
from policies.reflex.fields import Rows, tangent_rows
from reflex_envs.envs.grasp_axis import Opposition
from reflex_envs.geometry import grasp_angles
from reflex_envs.geometry.vec3 import mean_row, sum_rows

Angles = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""``(points (m, 3) [m], normals (m, 3)) -> angles [rad]`` whose mean the lift criterion tests."""


def side_contacts(
    points: np.ndarray, normals: np.ndarray, opposition: Opposition
) -> tuple[np.ndarray, np.ndarray]:
    """The virtual contacts (2, 3) [m] and unit normals (2, 3) of the two sides (world frame).

    A side whose unit normals cancel keeps a zero normal (its angle is then pi/2, no gradient).
    """
    centres, side_normals = side_contact_rows(points.tolist(), normals.tolist(), opposition)
    return np.array(centres), np.array(side_normals)


def side_contact_rows(
    points: Rows, normals: Rows, opposition: Opposition
) -> tuple[list[list[float]], list[list[float]]]:
    """:func:`side_contacts` on m rows of 3 Python floats, as two lists of two rows: the
    arithmetic of :func:`~reflex_envs.envs.grasp_axis.side_centre` (the mean of a side's
    rows) and of the unit normals' normalised sum, written out."""
    unit = []
    for nx, ny, nz in normals:
        length = max(math.sqrt(0.0 + nx * nx + ny * ny + nz * nz), 1e-12)
        unit.append((nx / length, ny / length, nz / length))
    centres, side_normals = [], []
    for side in opposition:
        if len(side) == 1:
            centres.append(list(points[side[0]]))
        else:
            centres.append(mean_row([points[i] for i in side]))
        sx, sy, sz = sum_rows([unit[i] for i in side])
        length = math.sqrt(0.0 + sx * sx + sy * sy + sz * sz)
        big = length > 1e-12
        side_normals.append([sx / length, sy / length, sz / length] if big else [0.0] * 3)
    return centres, side_normals


@dataclass(frozen=True)
class SideAngles:
    """phi_1, phi_2 [rad] of the two virtual fingers (eq. 7 on the sides' contacts); a side
    whose normals cancel counts pi/2 (picklable, unlike a closure)."""

    opposition: Opposition

    def __call__(self, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
        opposition = self.opposition
        centres, side_normals = side_contact_rows(points.tolist(), normals.tolist(), opposition)
        angles = grasp_angles(np.array(centres), np.array(side_normals))
        if all(any(n) for n in side_normals):  # no side's normals cancel
            return angles
        return np.where([any(n) for n in side_normals], angles, np.pi / 2)


@dataclass(frozen=True)
class SideField:
    """``field`` (a two-contact field, eq. 8 or 4) on the virtual fingers; every fingertip of a
    side follows its side's velocity in its own tangent plane [m/s], shape (m, 3); zero where a
    side's normals cancel."""

    field: Field
    opposition: Opposition

    def __call__(self, points: np.ndarray, normals: np.ndarray, speed: float) -> np.ndarray:
        return np.array(self.rows(points.tolist(), normals.tolist(), speed))

    def rows(self, points: Rows, normals: Rows, speed: float) -> list[list[float]]:
        """The field on m rows of 3 Python floats (points [m], normals), as m lists [m/s]."""
        centres, side_normals = side_contact_rows(points, normals, self.opposition)
        if not all(any(n) for n in side_normals):
            return [[0.0, 0.0, 0.0] for _ in points]
        side_velocity = field_rows(self.field, centres, side_normals, speed)
        velocity = [None] * len(normals)
        for side, v in zip(self.opposition, side_velocity, strict=True):
            for i in side:
                velocity[i] = v
        return tangent_rows(velocity, normals)
