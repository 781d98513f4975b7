"""Detection stages: what the sensor reports as a contact, and with which probability."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reflex_envs.checks import check_non_negative, check_positive, check_probability
from reflex_envs.sensors.reading import (
    FORCE_RANGE,
    TactileReading,
    has_contact_rows,
    normal_force_rows,
)
from reflex_envs.sensors.sensing_area import PHI_RANGE_RAD, THETA_RANGE_RAD, point_from_angles
from reflex_envs.sensors.stage import Stage

MAX_LOGIT_STD = 10.0
"""Largest logit noise of :class:`ContactProbability` [-] (at 10 the reported probability is
already close to a coin flip whatever the force)."""


def _without_rows(reading: TactileReading, lost: list[bool]) -> TactileReading:
    """A new reading with the rows where ``lost`` (a bool per fingertip) set to no contact
    (all zeros)."""
    if not any(lost):
        return reading
    keep = ~np.array(lost)
    return TactileReading(
        prob=reading.prob * keep,
        point=reading.point * keep[:, None],
        force=reading.force * keep[:, None],
    )


@dataclass(frozen=True)
class MinForce:
    """Below ``newtons`` [N] of normal force the sensor cannot tell a contact from its noise.

    Such a fingertip reports no contact at all: prob 0, point 0 and force 0 (a dead band; the
    paper names this minimum force as its sensor's main limitation). Compare with the true
    normal force, so put it before the noise stages.
    """

    newtons: float

    def __post_init__(self) -> None:
        check_non_negative("MinForce.newtons", self.newtons, high=FORCE_RANGE)

    def build(self, radius: float) -> Stage:
        return _MinForceStage(self.newtons)


class _MinForceStage:
    def __init__(self, newtons: float) -> None:
        self._newtons = newtons

    def reset(self, rng: np.random.Generator) -> None:
        pass

    def __call__(self, reading: TactileReading, t: float) -> TactileReading:
        newtons = self._newtons
        point = reading.point.tolist()
        if newtons > 0.0 and not any(has_contact_rows(point)):  # every normal force 0
            return TactileReading(reading.prob * 0.0, reading.point * 0.0, reading.force * 0.0)
        forces = normal_force_rows(reading.force.tolist(), point)
        return _without_rows(reading, [f < newtons for f in forces])


@dataclass(frozen=True)
class ContactProbability:
    """A classifier-like contact probability from the measured normal force F [N].

    Where a contact point is reported, prob = 1 / (1 + exp(-(F - force_50_newton) /
    width_newton + e)) with e ~ N(0, logit_std^2): 50 % at ``force_50_newton``, 27 % and 73 %
    one ``width_newton`` below and above it. Elsewhere prob stays 0. Put it after the force
    noise: the classifier sees what the sensor measures.
    """

    force_50_newton: float
    width_newton: float
    logit_std: float = 0.0

    def __post_init__(self) -> None:
        check_non_negative(
            "ContactProbability.force_50_newton", self.force_50_newton, high=FORCE_RANGE
        )
        check_positive("ContactProbability.width_newton", self.width_newton, high=FORCE_RANGE)
        check_non_negative("ContactProbability.logit_std", self.logit_std, high=MAX_LOGIT_STD)

    def build(self, radius: float) -> Stage:
        return _ContactProbabilityStage(self)


class _ContactProbabilityStage:
    def __init__(self, spec: ContactProbability) -> None:
        self._spec = spec
        self._rng: np.random.Generator | None = None

    def reset(self, rng: np.random.Generator) -> None:
        self._rng = rng

    def __call__(self, reading: TactileReading, t: float) -> TactileReading:
        spec = self._spec
        point = reading.point.tolist()
        has_contact = has_contact_rows(point)
        n = len(has_contact)
        if not any(has_contact):  # prob 0 everywhere; the same draws
            if spec.logit_std > 0.0:
                self._rng.standard_normal(n)
            return TactileReading(np.zeros(n), reading.point, reading.force)
        # Plain floats for the elementwise arithmetic (IEEE: the values numpy gives).
        f50, width = spec.force_50_newton, spec.width_newton
        logit = [(f - f50) / width for f in normal_force_rows(reading.force.tolist(), point)]
        if spec.logit_std > 0.0:  # loc + scale * z: how Generator.normal maps each draw
            std = spec.logit_std
            z = self._rng.standard_normal(n).tolist()
            logit = [a + (0.0 + std * b) for a, b in zip(logit, z, strict=True)]
        tanh = np.tanh([0.5 * a for a in logit]).tolist()
        # the logistic function, overflow-free; 0 without a contact point
        prob = [0.5 * (1.0 + h) * c for h, c in zip(tanh, has_contact, strict=True)]
        return TactileReading(np.array(prob), reading.point, reading.force)


@dataclass(frozen=True)
class FalsePositive:
    """Spurious contacts: a fingertip without contact reports one with probability ``rate``.

    ``rate`` is per fingertip and per sample. The ghost contact sits at a random point of the
    sensing area (theta and phi uniform over their valid ranges, see
    :mod:`~reflex_envs.sensors.sensing_area`), pressed with ``force_newton`` [N] along the
    inward normal, prob 1. Put it before the noise stages and the probability model: the ghost
    then gets noise and a probability like a real contact.
    """

    rate: float
    force_newton: float = 1.0

    def __post_init__(self) -> None:
        check_probability("FalsePositive.rate", self.rate)
        check_non_negative("FalsePositive.force_newton", self.force_newton, high=FORCE_RANGE)

    def build(self, radius: float) -> Stage:
        return _FalsePositiveStage(self, radius)


class _FalsePositiveStage:
    def __init__(self, spec: FalsePositive, radius: float) -> None:
        self._spec = spec
        self._radius = radius
        self._rng: np.random.Generator | None = None

    def reset(self, rng: np.random.Generator) -> None:
        self._rng = rng

    def __call__(self, reading: TactileReading, t: float) -> TactileReading:
        # Draw the same numbers every call: the stream does not depend on the contact state.
        # One draw of 3 x m doubles is the stream of random(m), uniform(m), uniform(m), and
        # low + (high - low) * u is how Generator.uniform maps each double.
        n = reading.n_fingertips
        u = self._rng.random(3 * n)
        rate = self._spec.rate
        candidate = [x < rate for x in u[:n].tolist()]
        if not any(candidate):
            return reading
        ghost = np.array(candidate) & ~reading.has_contact
        if not np.logical_or.reduce(ghost):
            return reading
        (theta_low, theta_high), (phi_low, phi_high) = THETA_RANGE_RAD, PHI_RANGE_RAD
        theta = theta_low + (theta_high - theta_low) * u[n : 2 * n]
        phi = phi_low + (phi_high - phi_low) * u[2 * n :]
        point = point_from_angles(theta, phi, self._radius)
        force = -self._spec.force_newton / self._radius * point
        return TactileReading(
            prob=np.where(ghost, 1.0, reading.prob),
            point=np.where(ghost[:, None], point, reading.point),
            force=np.where(ghost[:, None], force, reading.force),
        )


@dataclass(frozen=True)
class Dropout:
    """A sample is lost with probability ``p`` (per fingertip) and reported as no contact."""

    p: float

    def __post_init__(self) -> None:
        check_probability("Dropout.p", self.p)

    def build(self, radius: float) -> Stage:
        return _DropoutStage(self.p)


class _DropoutStage:
    def __init__(self, p: float) -> None:
        self._p = p
        self._rng: np.random.Generator | None = None

    def reset(self, rng: np.random.Generator) -> None:
        self._rng = rng

    def __call__(self, reading: TactileReading, t: float) -> TactileReading:
        p = self._p
        lost = self._rng.random(reading.n_fingertips).tolist()
        return _without_rows(reading, [x < p for x in lost])
