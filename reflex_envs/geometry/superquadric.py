"""Superquadric (superellipsoid) ((|x/a|^(2/e2) + |y/b|^(2/e2))^(e2/e1) + |z/c|^(2/e1)) = 1."""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from reflex_envs.geometry.solid import Solid
from reflex_envs.geometry.surface import Array, Surface, rejection_sample, unit_vectors

_PROJECT_MAX_ITER = 100
_PROJECT_TOL = 1e-10  # [m] tangential offset left at the closest point
_BOUND_DIRECTIONS = 4096
_BOUND_MARGIN = 1.25


class Superquadric(Surface, Solid):
    """Superquadric with semi-axes (a, b, c) [m] and shape exponents e1 (z), e2 (xy).

    e = 1 gives an ellipsoid, e < 1 a box-like shape, e > 1 a pinched one; the exponents are kept
    in (0, 2) so the surface is convex and smooth away from its axes.

    The implicit function is F = G(p) - 1 with G = (inside-outside function)^(e1 / 2), which is
    homogeneous of degree 1: p / G(p) lies exactly on the surface (the radial projection). The
    closest point is found by moving along the tangent plane toward p and pulling back radially,
    until the offset p - x is normal to the surface (to 1e-10 m).
    """

    family: ClassVar[str] = "superquadric"
    SIZE_NAMES: ClassVar[tuple[str, ...]] = ("a", "b", "c")
    AXES_RANGE: ClassVar[tuple[float, float]] = (0.02, 0.06)
    """Semi-axis lengths [m] drawn by :meth:`random`."""
    EXPONENT_RANGE: ClassVar[tuple[float, float]] = (0.4, 1.4)
    """Shape exponents e1, e2 drawn by :meth:`random`."""

    def __init__(self, axes: tuple[float, float, float] | Array, e1: float, e2: float) -> None:
        axes = np.asarray(axes, dtype=float)
        if axes.shape != (3,) or not np.all(np.isfinite(axes)) or np.any(axes <= 0):
            raise ValueError(f"Superquadric axes must be three positive lengths [m], got {axes!r}")
        for name, e in (("e1", e1), ("e2", e2)):
            if not (np.isfinite(e) and 0.0 < e < 2.0):
                raise ValueError(f"Superquadric exponent {name} must lie in (0, 2), got {e!r}")
        self.axes = axes
        self.e1 = float(e1)
        self.e2 = float(e2)
        self._weight_bound: float | None = None

    @classmethod
    def random(cls, rng: np.random.Generator) -> Superquadric:
        """A superquadric with axes in :attr:`AXES_RANGE`, exponents in :attr:`EXPONENT_RANGE`."""
        axes = rng.uniform(*cls.AXES_RANGE, size=3)
        e1, e2 = rng.uniform(*cls.EXPONENT_RANGE, size=2)
        return cls(axes, e1, e2)

    @classmethod
    def max_extent(cls) -> float:
        """Largest distance [m] from the centre that any :meth:`random` superquadric reaches."""
        return float(np.sqrt(3.0) * cls.AXES_RANGE[1])

    @classmethod
    def from_size(
        cls, size: tuple[float, ...], exponents: tuple[float, float] | None
    ) -> Superquadric:
        if exponents is None:
            raise ValueError("a superquadric needs exponents (e1, e2) in (0, 2)")
        return cls(size, *exponents)

    @property
    def size(self) -> tuple[float, ...]:
        return tuple(float(a) for a in self.axes)

    def support(self, directions: Array) -> Array:
        # The gauge is a nested norm ||(||(x/a, y/b)||_p, z/c)||_q with p = 2/e2 and q = 2/e1;
        # its support function is the dual nested norm with the conjugate exponents.
        scaled = directions * self.axes
        xy = _lp_norm(scaled[:, :2], 2.0 / (2.0 - self.e2))
        return _lp_norm(np.stack([xy, scaled[:, 2]], axis=1), 2.0 / (2.0 - self.e1))

    @property
    def volume(self) -> float:
        # Jaklic et al., "Segmentation and Recovery of Superquadrics" (2000):
        # V = 2 a b c e1 e2 B(e1/2 + 1, e1) B(e2/2, e2/2).
        a, b, c = self.size
        e1, e2 = self.e1, self.e2
        return 2.0 * a * b * c * e1 * e2 * _beta(e1 / 2 + 1, e1) * _beta(e2 / 2, e2 / 2)

    def width_culprit(self, widest: bool) -> str:
        return f"{super().width_culprit(widest)} with e2 = {self.e2}"

    def point(self, eta: Array, omega: Array) -> Array:
        """The surface point [m] at latitude ``eta`` and longitude ``omega`` [rad] (broadcast),
        shape ``(..., 3)``: (a cos^e1(eta) cos^e2(omega), b cos^e1(eta) sin^e2(omega),
        c sin^e1(eta)), powers keeping the sign."""
        a, b, c = self.axes
        ring = _signed_power(np.cos(eta), self.e1)
        x = a * ring * _signed_power(np.cos(omega), self.e2)
        y = b * ring * _signed_power(np.sin(omega), self.e2)
        z = np.broadcast_to(c * _signed_power(np.sin(eta), self.e1), x.shape)
        return np.stack([x, y, z], axis=-1)

    def _gauge(self, p: Array) -> Array:
        """G(p), homogeneous of degree 1, equal to 1 on the surface."""
        q = np.abs(p) / self.axes
        a = q[..., 0] ** (2.0 / self.e2) + q[..., 1] ** (2.0 / self.e2)
        inside_outside = a ** (self.e2 / self.e1) + q[..., 2] ** (2.0 / self.e1)
        return inside_outside ** (self.e1 / 2.0)

    def implicit(self, points: Array) -> Array:
        return self._gauge(np.asarray(points, dtype=float)) - 1.0

    def _gauge_and_direction(self, p: Array) -> tuple[Array, Array]:
        """G(p) and a vector parallel to grad G(p) (the outward normal direction), sharing work.

        grad G is homogeneous of degree 0, so it is the same at p and at the surface point p / G(p).
        """
        e1, e2 = self.e1, self.e2
        q = np.abs(p) / self.axes
        qxy = q[..., :2] ** (2.0 / e2)
        a = qxy[..., 0] + qxy[..., 1]
        a_pow = a ** (e2 / e1)
        inside_outside = a_pow + q[..., 2] ** (2.0 / e1)
        # d(inside_outside)/dq up to the common factor 2 / e1. On the z axis a = 0 and the xy terms
        # vanish, while a ** (e2 / e1 - 1) may be infinite there.
        with np.errstate(divide="ignore", invalid="ignore"):
            a_term = np.where(a > 0.0, a_pow / a, 0.0)
        d_io = np.empty_like(q)
        d_io[..., :2] = a_term[..., None] * q[..., :2] ** (2.0 / e2 - 1.0)
        d_io[..., 2] = q[..., 2] ** (2.0 / e1 - 1.0)
        return inside_outside ** (e1 / 2.0), d_io * np.sign(p) / self.axes

    def implicit_gradient(self, points: Array) -> Array:
        p = np.asarray(points, dtype=float)
        gauge, direction = self._gauge_and_direction(p)
        # dG/dp = (e1/2) IO^(e1/2 - 1) (2/e1) d_io/dp = (G / IO) d_io/dp, with IO = G^(2/e1).
        return (gauge / gauge ** (2.0 / self.e1))[..., None] * direction

    def _radial(self, p: Array) -> Array:
        return p / self._gauge(p)[..., None]

    def project(self, points: Array) -> Array:
        return self.project_with_normal(points)[0]

    def project_with_normal(self, points: Array) -> tuple[Array, Array]:
        p = np.asarray(points, dtype=float)
        flat = p.reshape(-1, 3)
        # p / G(p) is undefined at the centre: start from the end of the shortest axis instead.
        at_centre = ~flat.any(axis=1)
        if at_centre.any():
            flat = flat.copy()
            flat[at_centre, np.argmin(self.axes)] = 1e-12
        # Fixed point: slide along the tangent plane toward p, pull back radially onto the
        # surface. A slide that does not bring the point closer to p is retried at half length.
        x, n = self._radial_with_normal(flat)
        dist = ((flat - x) ** 2).sum(axis=1)
        step = np.ones((len(flat), 1))
        for _ in range(_PROJECT_MAX_ITER):
            offset = flat - x
            tangent = offset - (offset * n).sum(axis=1, keepdims=True) * n
            if abs(tangent).max() <= _PROJECT_TOL:
                break
            x_try, n_try = self._radial_with_normal(x + step * tangent)
            dist_try = ((flat - x_try) ** 2).sum(axis=1)
            better = dist_try <= dist
            if np.all(better):
                x, n, dist = x_try, n_try, dist_try
            else:
                x = np.where(better[:, None], x_try, x)
                n = np.where(better[:, None], n_try, n)
                dist = np.where(better, dist_try, dist)
                step = np.where(better[:, None], np.minimum(1.0, 2.0 * step), 0.5 * step)
        return x.reshape(p.shape), n.reshape(p.shape)

    def _radial_with_normal(self, p: Array) -> tuple[Array, Array]:
        """p / G(p) on the surface and the outward unit normal there."""
        gauge, direction = self._gauge_and_direction(p)
        norm = np.sqrt((direction * direction).sum(axis=1, keepdims=True))
        return p / gauge[:, None], direction / norm

    def _area_weight(self, directions: Array) -> Array:
        """dA / d(solid angle) of the radial map, rho^2 / cos(angle between ray and normal)."""
        rho = 1.0 / self._gauge(directions)
        x = directions * rho[:, None]
        cos = np.sum(directions * self.outward_normal(x), axis=1)
        return rho**2 / cos

    def sample(self, rng: np.random.Generator, n: int) -> Array:
        # Rejection from uniform ray directions, weighted by the area element of the radial map;
        # its maximum comes from a fixed dense set of directions, with a margin.
        if self._weight_bound is None:
            self._weight_bound = _BOUND_MARGIN * float(
                np.max(self._area_weight(_fibonacci_sphere(_BOUND_DIRECTIONS)))
            )
        bound = self._weight_bound

        def propose(rng: np.random.Generator, k: int) -> tuple[Array, Array]:
            d = unit_vectors(rng, k)
            return self._radial(d), rng.random(k) * bound < self._area_weight(d)

        return rejection_sample(rng, n, propose)

    def mesh(self, resolution: int = 40) -> tuple[Array, Array, Array]:
        eta = np.linspace(-np.pi / 2, np.pi / 2, resolution)
        omega = np.linspace(-np.pi, np.pi, resolution)
        x = self.point(*np.meshgrid(eta, omega))
        return x[..., 0], x[..., 1], x[..., 2]

    def params(self) -> dict[str, float]:
        a, b, c = self.axes
        return {"a": float(a), "b": float(b), "c": float(c), "e1": self.e1, "e2": self.e2}

    @property
    def bounding_radius(self) -> float:
        return float(np.linalg.norm(self.axes))


def _signed_power(v: Array, e: float) -> Array:
    return np.sign(v) * np.abs(v) ** e


def _lp_norm(x: Array, p: float) -> Array:
    """L_p norm along the last axis, scaled by the largest entry so large p cannot underflow."""
    x = np.abs(x)
    top = x.max(axis=-1)
    safe = np.where(top > 0.0, top, 1.0)
    return top * (((x / safe[..., None]) ** p).sum(axis=-1)) ** (1.0 / p)


def _beta(x: float, y: float) -> float:
    return math.gamma(x) * math.gamma(y) / math.gamma(x + y)


def _fibonacci_sphere(n: int) -> Array:
    """``n`` nearly evenly spread unit vectors (deterministic), shape ``(n, 3)``."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    phi = np.pi * (1.0 + 5.0**0.5) * i
    r = np.sqrt(1.0 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
