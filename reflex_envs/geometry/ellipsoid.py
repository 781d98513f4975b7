"""Axis-aligned ellipsoid (x/a)^2 + (y/b)^2 + (z/c)^2 = 1 with an exact closest-point projection."""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from reflex_envs.geometry.solid import Solid
from reflex_envs.geometry.surface import Array, Surface, rejection_sample, unit_vectors

_NEWTON_MAX_ITER = 100


class Ellipsoid(Surface, Solid):
    """Ellipsoid with semi-axes ``axes`` = (a, b, c) [m] along the frame's x, y, z.

    The projection is exact (D. Eberly, "Distance from a point to an ellipse, an ellipsoid, or a
    hyperellipsoid"): the closest point is x_i = a_i^2 p_i / (a_i^2 + t) with t the unique root
    of a monotone convex secular equation, found by Newton iterations to machine precision.
    """

    family: ClassVar[str] = "ellipsoid"
    SIZE_NAMES: ClassVar[tuple[str, ...]] = ("a", "b", "c")
    AXES_RANGE: ClassVar[tuple[float, float]] = (0.02, 0.06)
    """Semi-axis lengths [m] drawn by :meth:`random`, each uniform in this range."""

    def __init__(self, axes: tuple[float, float, float] | Array) -> None:
        axes = np.asarray(axes, dtype=float)
        if axes.shape != (3,) or not np.all(np.isfinite(axes)) or np.any(axes <= 0):
            raise ValueError(f"Ellipsoid axes must be three positive lengths [m], got {axes!r}")
        self.axes = axes
        self._inv_sq = 1.0 / axes**2
        # Axes sorted longest first: the secular equation is solved in this order.
        self._order = np.argsort(-axes, kind="stable")
        self._sorted = axes[self._order]
        self._sq = axes**2

    @classmethod
    def random(cls, rng: np.random.Generator) -> Ellipsoid:
        """An ellipsoid with semi-axes uniform in :attr:`AXES_RANGE`."""
        return cls(rng.uniform(*cls.AXES_RANGE, size=3))

    @classmethod
    def max_extent(cls) -> float:
        """Largest distance [m] from the centre that any :meth:`random` ellipsoid reaches."""
        return cls.AXES_RANGE[1]

    @classmethod
    def from_size(cls, size: tuple[float, ...], exponents: tuple[float, float] | None) -> Ellipsoid:
        return cls(size)

    @property
    def size(self) -> tuple[float, ...]:
        return tuple(float(a) for a in self.axes)

    def support(self, directions: Array) -> Array:
        return np.linalg.norm(directions * self.axes, axis=1)

    @property
    def volume(self) -> float:
        a, b, c = self.size
        return 4.0 / 3.0 * math.pi * a * b * c

    def implicit(self, points: Array) -> Array:
        p = np.asarray(points, dtype=float)
        return (p * p) @ self._inv_sq - 1.0

    def implicit_gradient(self, points: Array) -> Array:
        return 2.0 * np.asarray(points, dtype=float) * self._inv_sq

    def project(self, points: Array) -> Array:
        p = np.asarray(points, dtype=float)
        flat = p.reshape(-1, 3)
        s = self._order[2]  # the shortest axis carries the pole of the secular equation
        regular = flat[:, s] != 0.0
        if np.all(regular):
            t = _secular_root(self._sq, flat, s)
            return (flat * (self._sq / (t[:, None] + self._sq))).reshape(p.shape)
        out = np.empty_like(flat)
        if np.any(regular):
            t = _secular_root(self._sq, flat[regular], s)
            out[regular] = flat[regular] * (self._sq / (t[:, None] + self._sq))
        # Points on the plane through the two longer axes: Eberly's case analysis, one by one.
        for k in np.flatnonzero(~regular):
            y = np.abs(flat[k, self._order])
            x = np.array(_closest_point_degenerate(list(self._sorted), list(y)))
            out[k, self._order] = np.copysign(x, flat[k, self._order])
        return out.reshape(p.shape)

    def project_with_normal(self, points: Array) -> tuple[Array, Array]:
        x = self.project(points)
        g = x * self._inv_sq
        return x, g / np.sqrt((g * g).sum(axis=-1, keepdims=True))

    def sample(self, rng: np.random.Generator, n: int) -> Array:
        # Map uniform sphere directions u through diag(axes); the area element scales by
        # abc * |u / axes|, bounded by abc / min(axes): accept with that ratio (exact).
        a_min = self.axes.min()

        def propose(rng: np.random.Generator, k: int) -> tuple[Array, Array]:
            u = unit_vectors(rng, k)
            ratio = a_min * np.linalg.norm(u / self.axes, axis=1)
            return u * self.axes, rng.random(k) < ratio

        return rejection_sample(rng, n, propose)

    def mesh(self, resolution: int = 40) -> tuple[Array, Array, Array]:
        u = np.linspace(0.0, 2.0 * np.pi, resolution)
        v = np.linspace(-np.pi / 2, np.pi / 2, resolution)
        uu, vv = np.meshgrid(u, v)
        a, b, c = self.axes
        return a * np.cos(vv) * np.cos(uu), b * np.cos(vv) * np.sin(uu), c * np.sin(vv)

    def params(self) -> dict[str, float]:
        a, b, c = self.axes
        return {"a": float(a), "b": float(b), "c": float(c)}

    @property
    def bounding_radius(self) -> float:
        return float(self.axes.max())


def _secular_root(e_sq: Array, p: Array, s: int) -> Array:
    """Root t > -e_s^2 of G(t) = sum_i (e_i p_i / (t + e_i^2))^2 - 1 for each row of ``p``.

    ``e_sq`` holds the squared semi-axes and ``s`` indexes the shortest one (p_s != 0). G is
    convex and strictly decreasing on (-e_s^2, inf), and G(-e_s^2 + e_s |p_s|) >= 0 (Eberly's lower
    bound). Newton's method from the left of the root therefore never overshoots; a start on the
    right lands left of the root after one step (clipped at the lower bound). Convergence is
    monotone and quadratic near the root.
    """
    es_sq = e_sq[s]
    lo = -es_sq + np.sqrt(es_sq) * np.abs(p[:, s])
    ep_sq = e_sq * p * p  # (e_i p_i)^2
    # First-order start t ~ 2F / |grad F|^2, exact for points on the surface.
    p_sq = p * p
    f = (p_sq / e_sq).sum(axis=1) - 1.0
    t = np.maximum(0.5 * f / (p_sq / (e_sq * e_sq)).sum(axis=1), lo)
    tol = 1e-15 * e_sq.max()
    for _ in range(_NEWTON_MAX_ITER):
        inv = 1.0 / (t[:, None] + e_sq)
        terms = ep_sq * inv * inv
        step = (terms.sum(axis=1) - 1.0) / (-2.0 * (terms * inv).sum(axis=1))
        t = np.maximum(t - step, lo)
        if abs(step).max() <= tol:
            break
    return t


def _closest_point_degenerate(e: list[float], y: list[float]) -> list[float]:
    """Eberly's case for y_last == 0 in any dimension (plain floats, recursive)."""
    k = len(e)
    if k == 1:
        return [e[0]]
    if y[-1] > 0.0:
        e_sq = np.array(e) ** 2
        t = _secular_root(e_sq, np.array([y]), k - 1)[0]
        return [ei * ei * yi / (t + ei * ei) for ei, yi in zip(e, y, strict=True)]
    es2 = e[-1] ** 2
    num = [e[i] * y[i] for i in range(k - 1)]
    den = [e[i] ** 2 - es2 for i in range(k - 1)]
    if all(nu < de for nu, de in zip(num, den, strict=True)):
        xde = [nu / de for nu, de in zip(num, den, strict=True)]
        discr = 1.0 - sum(v * v for v in xde)
        if discr > 0.0:
            return [e[i] * xde[i] for i in range(k - 1)] + [e[-1] * math.sqrt(discr)]
    return _closest_point_degenerate(e[:-1], y[:-1]) + [0.0]
