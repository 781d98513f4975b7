"""The contract of a QP limit: linear bounds on the joint velocity qdot [rad/s]."""

from __future__ import annotations

import abc
from typing import NamedTuple

import numpy as np

from reflex_envs.control.kinematics.interface import Kinematics


class Constraint(NamedTuple):
    """``lower <= G qdot <= upper``; with ``G`` None, ``lower <= qdot <= upper`` (a box).

    Boxes are always hard. Rows marked ``soft`` may be violated, at a heavily penalised cost, by
    the QP's slack, so that they can never make the problem infeasible. Infinite entries of
    lower/upper are absent sides (use ``np.inf``, never a large finite number).
    """

    G: np.ndarray | None
    """Row matrix, shape (m, nv), or None for a box on qdot."""
    lower: np.ndarray
    """Lower bounds, shape (m,) (or (nv,) for a box)."""
    upper: np.ndarray
    """Upper bounds, shape (m,) (or (nv,) for a box)."""
    soft: bool = False


def check_horizon(horizon: float) -> float:
    """A planning horizon H [s] as a float; a ValueError unless it is finite and > 0."""
    value = float(horizon)
    if not np.isfinite(value) or value <= 0.0:
        raise ValueError(f"the horizon must be finite and > 0 s, got {horizon}")
    return value


class Limit(abc.ABC):
    """A constraint of the QP, evaluated at the kinematics' current configuration."""

    @abc.abstractmethod
    def compute_constraint(self, kinematics: Kinematics) -> Constraint:
        """This limit's rows or box at the configuration of the last ``kinematics.update``."""
        raise NotImplementedError
