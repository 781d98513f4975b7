"""Torus about the z axis: a tube of radius r swept around a circle of radius R (R > r)."""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from reflex_envs.geometry.solid import Solid
from reflex_envs.geometry.surface import Array, Surface, rejection_sample


class Torus(Surface, Solid):
    """Torus with major radius ``R`` (centre of the tube) and minor radius ``r`` (tube) [m].

    The hole is real: the inner radius R - r and outer radius R + r bound the surface in the xy
    plane. The closest point is exact: project onto the tube's core circle, then step out by r.
    """

    family: ClassVar[str] = "torus"
    SIZE_NAMES: ClassVar[tuple[str, ...]] = ("major_radius", "minor_radius")
    MAJOR_RANGE: ClassVar[tuple[float, float]] = (0.03, 0.06)
    """Major radius R [m] drawn by :meth:`random`."""
    MINOR_RATIO_RANGE: ClassVar[tuple[float, float]] = (0.3, 0.7)
    """Minor radius r as a fraction of R drawn by :meth:`random`."""

    def __init__(self, major_radius: float, minor_radius: float) -> None:
        if not (np.isfinite(major_radius) and np.isfinite(minor_radius)):
            raise ValueError("Torus radii must be finite")
        if not 0.0 < minor_radius < major_radius:
            raise ValueError(
                f"Torus needs 0 < minor_radius < major_radius [m], got r={minor_radius!r}, "
                f"R={major_radius!r}"
            )
        self.major_radius = float(major_radius)
        self.minor_radius = float(minor_radius)

    @classmethod
    def random(cls, rng: np.random.Generator) -> Torus:
        """A torus with R in :attr:`MAJOR_RANGE` and r / R in :attr:`MINOR_RATIO_RANGE`."""
        major = rng.uniform(*cls.MAJOR_RANGE)
        return cls(major, major * rng.uniform(*cls.MINOR_RATIO_RANGE))

    @classmethod
    def max_extent(cls) -> float:
        """Largest distance [m] from the centre that any :meth:`random` torus reaches."""
        return cls.MAJOR_RANGE[1] * (1.0 + cls.MINOR_RATIO_RANGE[1])

    @classmethod
    def from_size(cls, size: tuple[float, ...], exponents: tuple[float, float] | None) -> Torus:
        return cls(*size)

    @property
    def size(self) -> tuple[float, ...]:
        return (self.major_radius, self.minor_radius)

    def support(self, directions: Array) -> Array:
        return self.major_radius * np.hypot(directions[:, 0], directions[:, 1]) + self.minor_radius

    @property
    def volume(self) -> float:
        return 2.0 * math.pi**2 * self.major_radius * self.minor_radius**2

    def width_culprit(self, widest: bool) -> str:
        outer = self.major_radius + self.minor_radius
        return f"major_radius + minor_radius = {outer:.4g} m (outer radius)"

    def point(self, u: Array, v: Array) -> Array:
        """The surface point [m] at ring angle ``u`` and tube angle ``v`` [rad] (broadcast),
        shape ``(..., 3)``: ((R + r cos v) cos u, (R + r cos v) sin u, r sin v)."""
        ring = self.major_radius + self.minor_radius * np.cos(v)
        height = np.broadcast_to(self.minor_radius * np.sin(v), np.broadcast(u, v).shape)
        return np.stack([ring * np.cos(u), ring * np.sin(u), height], axis=-1)

    def _core_offset(self, p: Array) -> Array:
        """p minus its closest point on the core circle (radius R in the xy plane)."""
        rho = np.hypot(p[..., 0], p[..., 1])
        offset = p.copy()
        if rho.all():
            scale = self.major_radius / rho
            offset[..., 0] -= p[..., 0] * scale
            offset[..., 1] -= p[..., 1] * scale
            return offset
        # On the axis every core point is equally close: take the one along +x.
        safe = np.where(rho > 0.0, rho, 1.0)
        offset[..., 0] -= np.where(rho > 0.0, p[..., 0] / safe, 1.0) * self.major_radius
        offset[..., 1] -= np.where(rho > 0.0, p[..., 1] / safe, 0.0) * self.major_radius
        return offset

    def implicit(self, points: Array) -> Array:
        p = np.asarray(points, dtype=float)
        rho = np.hypot(p[..., 0], p[..., 1])
        r = self.minor_radius
        return ((rho - self.major_radius) ** 2 + p[..., 2] ** 2 - r * r) / (r * r)

    def implicit_gradient(self, points: Array) -> Array:
        p = np.asarray(points, dtype=float)
        return 2.0 * self._core_offset(p) / self.minor_radius**2

    def project(self, points: Array) -> Array:
        return self.project_with_normal(points)[0]

    def project_with_normal(self, points: Array) -> tuple[Array, Array]:
        p = np.asarray(points, dtype=float)
        d = self._core_offset(p)
        dist = np.sqrt((d * d).sum(axis=-1, keepdims=True))
        core = p - d
        if dist.all():
            normal = d / dist
        else:  # on the core circle every tube point is equally close: step radially outward
            normal = np.where(
                dist > 0.0, d / np.where(dist > 0.0, dist, 1.0), core / self.major_radius
            )
        return core + self.minor_radius * normal, normal

    def sample(self, rng: np.random.Generator, n: int) -> Array:
        big, small = self.major_radius, self.minor_radius

        def propose(rng: np.random.Generator, k: int) -> tuple[Array, Array]:
            u, v = rng.uniform(0.0, 2.0 * np.pi, size=(2, k))
            ring = big + small * np.cos(v)
            # Area element r (R + r cos v) du dv, bounded by r (R + r).
            return self.point(u, v), rng.random(k) * (big + small) < ring

        return rejection_sample(rng, n, propose)

    def mesh(self, resolution: int = 40) -> tuple[Array, Array, Array]:
        u = np.linspace(0.0, 2.0 * np.pi, resolution)
        v = np.linspace(0.0, 2.0 * np.pi, resolution)
        x = self.point(*np.meshgrid(u, v))
        return x[..., 0], x[..., 1], x[..., 2]

    def params(self) -> dict[str, float]:
        return {"major_radius": self.major_radius, "minor_radius": self.minor_radius}

    @property
    def bounding_radius(self) -> float:
        return self.major_radius + self.minor_radius
