"""The contract of a QP limit: linear bounds on the joint velocity qdot [rad/s]."""

from __future__ import annotations

import abc
from typing import Any, ClassVar, NamedTuple

import numpy as np

from reflex_envs.control.in_place import writes_in_place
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
    """A constraint of the QP, evaluated at the kinematics' current configuration.

    Rows whose layout is known ahead (:meth:`row_layout`) are written straight into the QP's
    row buffers (:meth:`write_rows`), boxes of limits with :attr:`writes_box` into its box
    buffers (:meth:`write_box`); any other limit is evaluated and copied there. A subclass of a
    shipped limit that overrides :meth:`compute_constraint` alone is evaluated
    (:attr:`writes_in_place` is then False), so its override takes effect.
    """

    writes_box: bool = False
    """Whether this limit is a box that :meth:`write_box` writes in place; the QP reads it every
    step (where :attr:`writes_in_place`), and with it True never calls
    :meth:`compute_constraint`."""

    writes_in_place: ClassVar[bool] = False
    """Whether the QP may use :attr:`writes_box`, :meth:`row_layout` and the ``write_*``
    methods: set per class, True unless a subclass overrides :meth:`compute_constraint` below
    the class that defines them (then the QP evaluates the limit)."""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        writers = ("writes_box", "row_layout", "write_box", "write_rows")
        cls.writes_in_place = writes_in_place(cls, "compute_constraint", writers, Limit)

    @abc.abstractmethod
    def compute_constraint(self, kinematics: Kinematics) -> Constraint:
        """This limit's rows or box at the configuration of the last ``kinematics.update``."""
        raise NotImplementedError

    def row_layout(self) -> tuple[int, bool] | None:
        """(rows, soft) of a row limit written by :meth:`write_rows`, or None where only
        :meth:`compute_constraint` tells (the default, and every box). The QP asks every step:
        with a layout it calls :meth:`write_rows` and never :meth:`compute_constraint`."""
        return None

    def write_box(self, kinematics: Kinematics, lower: np.ndarray, upper: np.ndarray) -> None:
        """:meth:`compute_constraint`'s box written into ``lower`` and ``upper`` (nv,); the QP
        calls it each step for a limit with :attr:`writes_box`. The default copies
        :meth:`compute_constraint`'s box; a ValueError if it is no box of that shape."""
        G, box_lower, box_upper, _ = self.compute_constraint(kinematics)
        shapes = (np.shape(box_lower), np.shape(box_upper))
        if G is not None or shapes != (lower.shape, upper.shape):
            raise ValueError(
                f"{type(self).__name__}.compute_constraint gave no box of shape {lower.shape}"
            )
        lower[...], upper[...] = box_lower, box_upper

    def write_rows(
        self, kinematics: Kinematics, G: np.ndarray, lower: np.ndarray, upper: np.ndarray
    ) -> None:
        """:meth:`compute_constraint`'s rows written into ``G`` (rows, nv) and the bounds (rows,);
        the QP calls it each step for a limit with a :meth:`row_layout`. The default copies
        :meth:`compute_constraint`'s rows; a ValueError if their shapes differ."""
        rows_G, rows_lower, rows_upper, _ = self.compute_constraint(kinematics)
        shapes = tuple(np.shape(a) for a in (rows_G, rows_lower, rows_upper))
        if rows_G is None or shapes != (G.shape, lower.shape, upper.shape):
            raise ValueError(
                f"{type(self).__name__}.compute_constraint gave rows of shapes {shapes}, but its "
                f"row_layout needs {G.shape}, {lower.shape} and {upper.shape}"
            )
        G[...], lower[...], upper[...] = rows_G, rows_lower, rows_upper
