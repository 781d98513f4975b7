"""How far apart m contact points are, and two spread terms that keep them apart.

Points are in one frame (the world frame in the envs) [m], shape ``(m, 3)``. A grasp of m contacts
is degenerate when two of them are closer than a separation d (the analogue of the fingertips'
size): the stability criterion f = sum_i phi_i is then met by a grasp of fewer fingertips (for
m = 3 typically two contacts merged on one side of a two-contact antipodal grasp).

Two spread terms, both dimensionless energies with gradients in [1/m] (the units of the grasp
angles' gradients [rad/m], so they add to them):

- the logarithmic (Thomson) energy S = -sum_{i<j} ln(|c_i - c_j| / 1 m), which is infinite when
  two contacts meet and whose minimum on a sphere for m = 3 is the equilateral triangle on a great
  circle, exactly the sphere's non-degenerate f = 0 grasps;
- the separation barrier B = sum_{i<j} max(0, ln(d / |c_i - c_j|)), zero once every pair is at
  least d apart, so it leaves the separated f = 0 grasps as they are.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

Array = np.ndarray


@lru_cache(maxsize=32)
def _pairs(m: int) -> tuple[Array, Array]:
    return np.triu_indices(m, k=1)


def pair_distances(points: Array) -> Array:
    """|c_i - c_j| [m] for every pair i < j, in ``np.triu_indices`` order."""
    points = _check(points)
    i, j = _pairs(len(points))
    d = points[i] - points[j]
    return np.sqrt(np.einsum("ij,ij->i", d, d))


def min_pair_distance(points: Array) -> float:
    """The smallest distance [m] between two of the contact points (``(m, 3)``, m >= 2)."""
    return float(pair_distances(points).min())


def spread_energy(points: Array) -> float:
    """S = -sum_{i<j} ln |c_i - c_j| (lengths in metres), dimensionless; inf if two coincide."""
    with np.errstate(divide="ignore"):
        return float(-np.log(pair_distances(points)).sum())


def spread_gradient(points: Array) -> Array:
    """grad_{c_i} S = -sum_{j != i} (c_i - c_j) / |c_i - c_j|^2 [1/m], shape ``(m, 3)``.

    Descending it pushes every pair apart at a rate 1 / distance; coincident pairs contribute
    nothing (the direction is undefined).
    """
    return _pair_gradient(_check(points), threshold=np.inf)


def separation_barrier(points: Array, min_distance: float) -> float:
    """B = sum_{i<j} max(0, ln(d / |c_i - c_j|)), d = ``min_distance`` [m]; dimensionless."""
    with np.errstate(divide="ignore"):
        return float(np.maximum(0.0, np.log(min_distance / pair_distances(points))).sum())


def separation_barrier_gradient(points: Array, min_distance: float) -> Array:
    """grad_{c_i} B [1/m], shape ``(m, 3)``: the spread gradient of the pairs closer than d."""
    return _pair_gradient(_check(points), threshold=min_distance)


def _pair_gradient(points: Array, threshold: float) -> Array:
    """-sum_{j: 0 < |c_i - c_j| < threshold} (c_i - c_j) / |c_i - c_j|^2 for each i."""
    diff = points[:, None, :] - points[None, :, :]  # [i, j] = c_i - c_j
    dist2 = np.einsum("ijk,ijk->ij", diff, diff)
    active = (dist2 > 0.0) & (dist2 < threshold**2)  # excludes i = j
    weight = np.divide(1.0, dist2, out=np.zeros_like(dist2), where=active)
    return -np.einsum("ij,ijk->ik", weight, diff)


def _check(points: Array) -> Array:
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] < 2:
        raise ValueError(f"points must have shape (m, 3) with m >= 2, got {points.shape}")
    return points
