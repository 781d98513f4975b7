"""How far apart m contact points are: pair distances, the smallest one, degeneracy.

Points are in any one frame [m], shape ``(m, 3)``. A grasp of m contacts is degenerate when two of
them are closer than a separation d (the analogue of the fingertips' size): a criterion met with
two contacts merged is a grasp of fewer fingertips.
"""

from __future__ import annotations

import numpy as np

Array = np.ndarray


def pair_differences(points: Array) -> tuple[Array, Array, Array]:
    """Indices ``(i, j)`` of every pair i < j and c_i - c_j [m], shape ``(m (m - 1) / 2, 3)``."""
    i, j = np.triu_indices(len(points), k=1)
    return i, j, points[i] - points[j]


def pair_distances(points: Array) -> Array:
    """|c_i - c_j| [m] for every pair i < j, in ``np.triu_indices`` order."""
    _, _, d = pair_differences(np.asarray(points, dtype=float))
    return np.sqrt(np.einsum("ij,ij->i", d, d))


def min_pair_distance(points: Array) -> float:
    """The smallest distance [m] between two of the contact points (``(m, 3)``, m >= 2)."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] < 2:
        raise ValueError(f"points must have shape (m, 3) with m >= 2, got {points.shape}")
    return float(pair_distances(points).min())
