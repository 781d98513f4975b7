"""One tactile reading of both fingertips, each in its own fingertip frame."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

N_FINGERTIPS = 2

FORCE_RANGE = 30.0
"""Range of each measured force component [N] (the sensor's normal range): observations are
clipped to it, and no force parameter of the noise model may exceed it."""


@dataclass
class TactileReading:
    """What the two fingertip sensors report at one instant.

    Row i is fingertip i+1, in its fingertip frame (the ``fingertipN`` site at the sphere centre,
    z axis toward the pinching side).

    Sign convention: ``force`` is the force acting ON the fingertip. When an object presses on
    the sphere at ``point`` (outward direction ``u = point / |point|``), the force points into the
    sphere, so its normal component ``-force . u`` (:attr:`normal_force`) is positive.

    A row without a contact has ``point == 0`` and ``prob == 0``; its ``force`` may still carry
    the force channel's noise.
    """

    prob: np.ndarray
    """Contact probability in [0, 1] as the sensor reports it, shape (2,)."""
    point: np.ndarray
    """Contact point on the sphere surface (norm = radius) or zeros, fingertip frame [m], (2, 3)."""
    force: np.ndarray
    """Contact force acting on the fingertip, fingertip frame [N], shape (2, 3)."""

    @classmethod
    def no_contact(cls) -> TactileReading:
        """A reading with no contact on either fingertip (all zeros)."""
        return cls(
            prob=np.zeros(N_FINGERTIPS),
            point=np.zeros((N_FINGERTIPS, 3)),
            force=np.zeros((N_FINGERTIPS, 3)),
        )

    @property
    def has_contact(self) -> np.ndarray:
        """Whether each fingertip reports a contact location, bool (2,)."""
        return np.array(self.contact_rows())

    def contact_rows(self) -> list[bool]:
        """:attr:`has_contact` as plain bools (row != 0 anywhere; NaN counts as nonzero)."""
        return [any(row) for row in self.point.tolist()]

    @property
    def normal_force(self) -> np.ndarray:
        """Force component along the inward surface normal at ``point`` [N], (2,).

        Positive when the fingertip is pressed; 0 where there is no contact point.
        """
        return np.array(self.normal_forces())

    def normal_forces(self) -> list[float]:
        """:attr:`normal_force` as plain floats [N]."""
        # Plain floats: for two 3-vectors this is several times faster than numpy calls.
        values = []
        for (fx, fy, fz), (px, py, pz) in zip(
            self.force.tolist(), self.point.tolist(), strict=True
        ):
            norm = math.sqrt(px * px + py * py + pz * pz)
            values.append(-(fx * px + fy * py + fz * pz) / norm if norm > 0.0 else 0.0)
        return values

    def copy(self) -> TactileReading:
        """A deep copy (new arrays)."""
        return TactileReading(self.prob.copy(), self.point.copy(), self.force.copy())
