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

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from policies.reflex.adjustment import Field
from policies.reflex.fields import tangent_projection
from reflex_envs.envs.grasp_axis import Opposition, side_centre
from reflex_envs.geometry import grasp_angles
from reflex_envs.geometry.vec3 import norm

Angles = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""``(points (m, 3) [m], normals (m, 3)) -> angles [rad]`` whose mean the lift criterion tests."""


def side_contacts(
    points: np.ndarray, normals: np.ndarray, opposition: Opposition
) -> tuple[np.ndarray, np.ndarray]:
    """The virtual contacts (2, 3) [m] and unit normals (2, 3) of the two sides (world frame).

    A side whose unit normals cancel keeps a zero normal (its angle is then pi/2, no gradient).
    """
    unit = normals / np.maximum(norm(normals), 1e-12)[:, None]
    centres = np.stack([side_centre(points, side) for side in opposition])
    sums = np.stack([unit[list(side)].sum(axis=0) for side in opposition])
    length = norm(sums)[:, None]
    side_normals = np.divide(sums, length, out=np.zeros_like(sums), where=length > 1e-12)
    return centres, side_normals


@dataclass(frozen=True)
class SideAngles:
    """phi_1, phi_2 [rad] of the two virtual fingers (eq. 7 on the sides' contacts); a side
    whose normals cancel counts pi/2 (picklable, unlike a closure)."""

    opposition: Opposition

    def __call__(self, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
        centres, side_normals = side_contacts(points, normals, self.opposition)
        return np.where(norm(side_normals) > 0.0, grasp_angles(centres, side_normals), np.pi / 2)


@dataclass(frozen=True)
class SideField:
    """``field`` (a two-contact field, eq. 8 or 4) on the virtual fingers; every fingertip of a
    side follows its side's velocity in its own tangent plane [m/s], shape (m, 3); zero where a
    side's normals cancel."""

    field: Field
    opposition: Opposition

    def __call__(self, points: np.ndarray, normals: np.ndarray, speed: float) -> np.ndarray:
        centres, side_normals = side_contacts(points, normals, self.opposition)
        if not np.all(norm(side_normals) > 0.0):
            return np.zeros_like(points, dtype=float)
        side_velocity = self.field(centres, side_normals, speed)
        velocity = np.empty_like(points, dtype=float)
        for side, v in zip(self.opposition, side_velocity, strict=True):
            velocity[list(side)] = v
        return tangent_projection(velocity, normals)
