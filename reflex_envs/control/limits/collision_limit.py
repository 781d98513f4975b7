"""Collision avoidance over the horizon of eq. (6): Gamma + dGamma/dq qdot H >= eps."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from reflex_envs.control.kinematics.interface import (
    GeomPair,
    Kinematics,
    validate_pairs,
    write_distances,
)
from reflex_envs.control.limits.collision_pairs import DEFAULT_COLLISION_PAIRS
from reflex_envs.control.limits.limit import Constraint, Limit, check_horizon


class CollisionLimit(Limit):
    """Rows ``dGamma/dq qdot >= (eps - Gamma) / H`` [m/s], one per geom pair.

    Gamma is the pair's signed distance [m] from the kinematics backend. Each row lets a pair
    close at most at the speed that brings it to ``eps`` after the horizon ``H``, and asks a
    pair already closer than ``eps`` to separate. The rows are soft by default (the QP's
    penalised slack), so an unavoidable approach relaxes them instead of failing the solve.

    Args:
        pairs: Geom name pairs (default: :data:`DEFAULT_COLLISION_PAIRS`).
        horizon: Planning horizon H [s], > 0.
        min_distance: Safety margin eps_Gamma [m], >= 0.
        soft: Whether the rows may be relaxed by the QP's slack.
    """

    def __init__(
        self,
        pairs: Sequence[GeomPair] = DEFAULT_COLLISION_PAIRS,
        horizon: float = 0.05,
        min_distance: float = 0.003,
        soft: bool = True,
    ):
        if not np.isfinite(min_distance) or min_distance < 0.0:
            raise ValueError(f"min_distance must be finite and >= 0 m, got {min_distance}")
        self.pairs = validate_pairs(pairs)
        self.horizon = check_horizon(horizon)
        self.min_distance = float(min_distance)
        self.soft = soft
        self._upper = np.full(len(self.pairs), np.inf)

    def compute_constraint(self, kinematics: Kinematics) -> Constraint:
        k = len(self.pairs)
        G, lower = np.empty((k, kinematics.nv)), np.empty(k)
        self._write_lower(kinematics, G, lower)
        return Constraint(G, lower, self._upper, self.soft)

    def row_layout(self) -> tuple[int, bool]:
        return len(self.pairs), self.soft

    def write_rows(
        self, kinematics: Kinematics, G: np.ndarray, lower: np.ndarray, upper: np.ndarray
    ) -> None:
        self._write_lower(kinematics, G, lower)
        upper[:] = self._upper

    def _write_lower(self, kinematics: Kinematics, G: np.ndarray, lower: np.ndarray) -> None:
        """The rows into ``G`` (k, nv) and their lower bounds into ``lower``, C-contiguous
        (k,), which first receives the signed distances [m]."""
        write_distances(kinematics, self.pairs, lower, G)
        np.divide(np.subtract(self.min_distance, lower, out=lower), self.horizon, out=lower)
