"""One tactile reading of every fingertip (m of them), each in its own fingertip frame."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

N_FINGERTIPS = 2
"""Fingertips of the two-finger hand (the hardware's); a reading's own count is its rows."""

FORCE_RANGE = 30.0
"""Range of each measured force component [N] (the sensor's normal range): observations are
clipped to it, and no force parameter of the noise model may exceed it."""


@dataclass
class TactileReading:
    """What the m fingertip sensors report at one instant (m = 2 or 3: the arm-hand's).

    Row i is fingertip i+1, in its fingertip frame (the ``fingertipN`` site at the sphere centre,
    z axis toward the pinching side).

    Sign convention: ``force`` is the force acting ON the fingertip. When an object presses on
    the sphere at ``point`` (outward direction ``u = point / |point|``), the force points into the
    sphere, so its normal component ``-force . u`` (:attr:`normal_force`) is positive.

    A row without a contact has ``point == 0`` and ``prob == 0``; its ``force`` may still carry
    the force channel's noise.
    """

    prob: np.ndarray
    """Contact probability in [0, 1] as the sensor reports it, shape (m,)."""
    point: np.ndarray
    """Contact point on the sphere surface (norm = radius) or zeros, fingertip frame [m], (m, 3)."""
    force: np.ndarray
    """Contact force acting on the fingertip, fingertip frame [N], shape (m, 3)."""

    @classmethod
    def no_contact(cls, n_fingertips: int = N_FINGERTIPS) -> TactileReading:
        """A reading with no contact on any of ``n_fingertips`` fingertips (all zeros)."""
        return cls(
            prob=np.zeros(n_fingertips),
            point=np.zeros((n_fingertips, 3)),
            force=np.zeros((n_fingertips, 3)),
        )

    @property
    def n_fingertips(self) -> int:
        return len(self.prob)

    @property
    def has_contact(self) -> np.ndarray:
        """Whether each fingertip reports a contact location, bool (m,) (:func:`has_contact_rows`
        of ``point``)."""
        return np.array(has_contact_rows(self.point.tolist()))

    @property
    def normal_force(self) -> np.ndarray:
        """Force component along the inward surface normal at ``point`` [N], (m,).

        Positive when the fingertip is pressed; 0 where there is no contact point.
        """
        return np.array(self.normal_forces())

    def normal_forces(self) -> list[float]:
        """:attr:`normal_force` as plain floats [N]."""
        return normal_force_rows(self.force.tolist(), self.point.tolist())

    def copy(self) -> TactileReading:
        """A deep copy (new arrays)."""
        return TactileReading(self.prob.copy(), self.point.copy(), self.force.copy())


def has_contact_rows(point: list[list[float]]) -> list[bool]:
    """Per row of ``point`` (m rows of 3 plain floats, fingertip frame [m]), whether it reports a
    contact: a component != 0 (NaN counts as nonzero, as in ``point.any(axis=1)``)."""
    return [any(row) for row in point]


def normal_force_rows(force: list[list[float]], point: list[list[float]]) -> list[float]:
    """:attr:`TactileReading.normal_force` [N] of the rows of ``force`` and ``point`` (m rows of
    3 plain floats each, as ``tolist()`` gives them)."""
    # Plain floats: for two 3-vectors this is several times faster than numpy calls.
    values = []
    for (fx, fy, fz), (px, py, pz) in zip(force, point, strict=True):
        norm = math.sqrt(px * px + py * py + pz * pz)
        values.append(-(fx * px + fy * py + fz * pz) / norm if norm > 0.0 else 0.0)
    return values
