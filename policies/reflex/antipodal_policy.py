"""PGD and CFGD as a policy for ReflexEnvs/Antipodal-v0, acting on the observation alone."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import spaces

from policies.reflex.fields import (
    barrier_cfgd_velocity,
    cfgd_velocity,
    null_space_spread_cfgd_velocity,
    pgd_velocity,
    spread_cfgd_velocity,
)
from reflex_envs.checks import check_choice, check_positive
from reflex_envs.envs.validation import ObservationCheck

_FIELDS = {
    "pgd": pgd_velocity,
    "cfgd": cfgd_velocity,
    "cfgd_spread": spread_cfgd_velocity,
    "cfgd_nullspread": null_space_spread_cfgd_velocity,
    "cfgd_barrier": barrier_cfgd_velocity,
}
"""Method name -> field. The ``cfgd_*`` variants are for m >= 3 contacts (docs/geometry.md); for
two contacts each is eq. (8) exactly."""

_KEYS = ("contact_point", "contact_normal")
"""The Antipodal-v0 entries the policy reads (contact points and normals, world frame)."""


def _observation_check(m: int) -> ObservationCheck:
    space = spaces.Dict({k: spaces.Box(-np.inf, np.inf, (m, 3), np.float32) for k in _KEYS})
    return ObservationCheck(space, owner="AntipodalPolicy")


class AntipodalPolicy:
    """Moves the m contact points along eq. (4) (``"pgd"``), eq. (8) (``"cfgd"``) or one of the
    m-contact variants of eq. (8) (``"cfgd_spread"``, ``"cfgd_nullspread"``, ``"cfgd_barrier"``;
    :mod:`policies.reflex.fields`).

    m is read from the observation: ``contact_point`` of shape (m, 3), or (n, m, 3) for a batch;
    two contacts are the paper's method, m >= 3 its direct generalisation (each contact descends
    the other contacts' angles).

    The action of Antipodal-v0 is a velocity in units of the env's step length per step, so the
    field speed V_a is given here in those units times metres: before clipping, a contact's action
    has norm ``speed`` / |c_2 - c_1| times the projected gradient's sine factor. An action whose
    largest entry exceeds 1 is scaled down as a whole, keeping its direction.

    Args:
        method: ``"pgd"``, ``"cfgd"``, ``"cfgd_spread"``, ``"cfgd_nullspread"`` or
            ``"cfgd_barrier"``.
        speed: V_a [m x action units]; the default moves contacts 5 cm apart at full speed.
    """

    def __init__(self, method: str = "cfgd", speed: float = 0.05) -> None:
        self.method = check_choice("method", method, tuple(_FIELDS))
        self.speed = check_positive("speed", speed)
        self._field = _FIELDS[method]
        self._checks: dict[int, ObservationCheck] = {}

    def reset(self) -> None:
        """No internal state between steps; present for the policy interface."""

    def field(self, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
        """The method's field (eq. (4), (8) or a variant of (8)) at (m, 3) contacts and their
        normals (world frame), before the action clipping; in m x action units (see the class
        docstring)."""
        return self._field(points, normals, self.speed)

    def _check_for(self, observation: Any) -> ObservationCheck:
        """The check for the m of the observation: the second-last axis of ``contact_normal``
        (else of ``contact_point``), so that a ``contact_point`` of another m is what the check
        names."""
        m = 2
        if isinstance(observation, Mapping):
            for key in reversed(_KEYS):
                shape = np.shape(observation.get(key))
                if len(shape) in (2, 3) and shape[-1] == 3 and shape[-2] >= 2:
                    m = shape[-2]
                    break
        if m not in self._checks:
            self._checks[m] = _observation_check(m)
        return self._checks[m]

    def _act(self, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
        v = self.field(points, normals)
        peak = np.abs(v).max()
        return (v / peak if peak > 1.0 else v).astype(np.float32)

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Action for one observation, or a batch (leading axis) as from a VecEnv. Both entries
        are checked first: (m, 3) or (n, m, 3) with m >= 2, n >= 1, numeric, finite (else a
        ValueError or TypeError naming the entry)."""
        obs, batch = self._check_for(observation)(observation)
        points, normals = obs["contact_point"], obs["contact_normal"]
        if batch is not None:
            return np.stack([self._act(p, n) for p, n in zip(points, normals, strict=True)]), state
        return self._act(points, normals), state
