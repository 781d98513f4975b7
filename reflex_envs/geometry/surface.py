"""The contract every analytic contact surface fulfils.

A surface lives in its own frame, centred at the origin, lengths in metres. Every method takes
points as an array of shape ``(..., 3)`` and works on the last axis, so one point ``(3,)`` and a
batch ``(N, 3)`` go through the same code.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np

Array = np.ndarray


class Surface(ABC):
    """A closed surface given by an implicit function F: F < 0 inside, F = 0 on it, F > 0 outside.

    F is dimensionless and scaled so that |F| is about (distance to the surface) / (object size)
    near the surface; ``|F| < 1e-9`` therefore means "on the surface" for every family.

    Subclasses implement the implicit function, its gradient, the exact closest-point projection,
    area-uniform sampling and a plotting mesh. Box- and cylinder-like shapes with rounded edges fit
    the same contract through their signed distance function.
    """

    family: ClassVar[str]

    @abstractmethod
    def implicit(self, points: Array) -> Array:
        """F(p), dimensionless, shape ``(...)``."""

    @abstractmethod
    def implicit_gradient(self, points: Array) -> Array:
        """dF/dp [1/m], shape ``(..., 3)``; nonzero on the surface."""

    @abstractmethod
    def project(self, points: Array) -> Array:
        """The closest point on the surface to each point [m], shape ``(..., 3)``."""

    @abstractmethod
    def sample(self, rng: np.random.Generator, n: int) -> Array:
        """``n`` surface points [m], uniform by area, drawn from ``rng``; shape ``(n, 3)``."""

    @abstractmethod
    def mesh(self, resolution: int = 40) -> tuple[Array, Array, Array]:
        """X, Y, Z grids [m] of shape ``(resolution, resolution)`` covering the surface (plots)."""

    @abstractmethod
    def params(self) -> dict[str, float]:
        """The shape parameters (SI units), for ``info`` and logs."""

    @property
    @abstractmethod
    def bounding_radius(self) -> float:
        """Radius [m] of a sphere about the origin that contains the surface."""

    def outward_normal(self, points: Array) -> Array:
        """Unit normal pointing out of the object at surface points, shape ``(..., 3)``."""
        g = self.implicit_gradient(points)
        return g / np.linalg.norm(g, axis=-1, keepdims=True)

    def inward_normal(self, points: Array) -> Array:
        """Unit normal pointing into the object: the paper's contact normal n_i."""
        return -self.outward_normal(points)

    def project_with_normal(self, points: Array) -> tuple[Array, Array]:
        """:meth:`project` and the outward unit normal there, in one call (the env's hot path)."""
        x = self.project(points)
        return x, self.outward_normal(x)

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v:.4g}" for k, v in self.params().items())
        return f"{type(self).__name__}({args})"


def rejection_sample(
    rng: np.random.Generator,
    n: int,
    propose,
    batch: int | None = None,
) -> Array:
    """Collect ``n`` accepted samples from ``propose(rng, k) -> (points (k, 3), accept (k,))``.

    Proposals are drawn in batches until enough are accepted; the first ``n`` accepted are
    returned, so the result depends only on ``rng``'s state.
    """
    batch = batch or max(16, 4 * n)
    chunks: list[Array] = []
    have = 0
    while have < n:
        points, accept = propose(rng, batch)
        kept = points[accept]
        chunks.append(kept)
        have += len(kept)
    return np.concatenate(chunks)[:n]


def unit_vectors(rng: np.random.Generator, n: int) -> Array:
    """``n`` directions uniform on the unit sphere, shape ``(n, 3)``."""
    v = rng.standard_normal((n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)
