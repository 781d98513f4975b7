"""Measurement-noise stages: Gaussian errors of the contact location and of the force."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from reflex_envs.checks import check_non_negative
from reflex_envs.geometry.vec3 import divide
from reflex_envs.sensors.reading import FORCE_RANGE, TactileReading, has_contact_rows
from reflex_envs.sensors.stage import Stage


@dataclass(frozen=True)
class LocationNoise:
    """Angular error of the contact location on the sphere, std ``std_rad`` [rad].

    The point is rotated about the sphere centre by an angle a ~ N(0, std_rad^2) toward a
    uniformly random tangent direction (a rotation about a random axis perpendicular to it), so
    it stays on the sphere and the angle between the true and the reported point is |a|. The
    force is measured separately and is left as it is.
    """

    std_rad: float

    def __post_init__(self) -> None:
        check_non_negative("LocationNoise.std_rad", self.std_rad, high=math.pi)

    def build(self, radius: float) -> Stage:
        return _LocationNoiseStage(self.std_rad)


class _LocationNoiseStage:
    def __init__(self, std_rad: float) -> None:
        self._std_rad = std_rad
        self._rng: np.random.Generator | None = None

    def reset(self, rng: np.random.Generator) -> None:
        self._rng = rng

    def __call__(self, reading: TactileReading, t: float) -> TactileReading:
        # One draw of 4 x m normals is the stream of standard_normal((m, 3)), normal(0, std, m);
        # loc + scale * z is how Generator.normal maps each one.
        point = reading.point
        n = len(point)
        z = self._rng.standard_normal(4 * n)
        rows = point.tolist()
        if not any(has_contact_rows(rows)):  # no contact point: nothing to move
            return reading
        normals = z.tolist()
        std = self._std_rad
        angle = np.array([0.0 + std * x for x in normals[3 * n :]])
        cos, sin = np.cos(angle).tolist(), np.sin(angle).tolist()
        # Plain floats between the reductions (elementwise IEEE arithmetic: numpy's values);
        # the dot products stay np.einsum calls for their summation order.
        radius = [math.sqrt(x) for x in np.einsum("ij,ij->i", point, point).tolist()]
        u = []
        for (x, y, w), r in zip(rows, radius, strict=True):
            d = r if r > 0.0 else 1.0  # zero rows stay zero
            u.append((x / d, y / d, w / d))
        # An isotropic vector projected on the tangent plane gives a uniform tangent direction.
        along = np.einsum("ij,ij->i", z[: 3 * n].reshape(n, 3), np.array(u)).tolist()
        tangent = [
            (normals[3 * k] - a * ux, normals[3 * k + 1] - a * uy, normals[3 * k + 2] - a * uz)
            for k, (a, (ux, uy, uz)) in enumerate(zip(along, u, strict=True))
        ]
        t_array = np.array(tangent)
        tangent_norm2 = np.einsum("ij,ij->i", t_array, t_array).tolist()
        rotated = []
        for r, c, s, t2, (ux, uy, uz), (tx, ty, tz) in zip(
            radius, cos, sin, tangent_norm2, u, tangent, strict=True
        ):
            a, b = r * c, divide(r * s, math.sqrt(t2))  # the rotated point along u and t
            rotated.append((a * ux + b * tx, a * uy + b * ty, a * uz + b * tz))
        return TactileReading(reading.prob, np.array(rotated), reading.force)


@dataclass(frozen=True)
class ForceNoise:
    """Gaussian noise, std ``std_newton`` [N], on each force component (fingertip frame).

    It is the force channel's noise floor, so it also shows on a fingertip without contact.
    """

    std_newton: float

    def __post_init__(self) -> None:
        check_non_negative("ForceNoise.std_newton", self.std_newton, high=FORCE_RANGE)

    def build(self, radius: float) -> Stage:
        return _ForceNoiseStage(self.std_newton)


class _ForceNoiseStage:
    def __init__(self, std_newton: float) -> None:
        self._std_newton = std_newton
        self._rng: np.random.Generator | None = None

    def reset(self, rng: np.random.Generator) -> None:
        self._rng = rng

    def __call__(self, reading: TactileReading, t: float) -> TactileReading:
        noise = self._rng.normal(0.0, self._std_newton, (reading.n_fingertips, 3))
        return TactileReading(reading.prob, reading.point, reading.force + noise)
