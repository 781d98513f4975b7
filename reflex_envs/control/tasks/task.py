"""The contract of a QP task: a least-squares cost in the joint velocity qdot [rad/s]."""

from __future__ import annotations

import abc
import math
from typing import Any, ClassVar, NamedTuple

import numpy as np

from reflex_envs.control.in_place import writes_in_place
from reflex_envs.control.kinematics.interface import Kinematics


class Objective(NamedTuple):
    """Cost ``0.5 qdot^T H qdot + c^T qdot`` (constant dropped), qdot in rad/s."""

    H: np.ndarray
    """Hessian, shape (nv, nv)."""
    c: np.ndarray
    """Linear term, shape (nv,)."""

    def value(self, qdot: np.ndarray) -> float:
        """The cost at qdot [rad/s] (without the dropped constant)."""
        return float(0.5 * qdot @ self.H @ qdot + self.c @ qdot)


class Residual(NamedTuple):
    """Cost ``||A qdot - b||^2``, weights folded into A and b, qdot in rad/s."""

    A: np.ndarray
    """Shape (r, nv); r = 0 for a task that is switched off."""
    b: np.ndarray
    """Shape (r,)."""


def check_weight(weight: float) -> float:
    """A task weight as a float; a ValueError unless it is finite and >= 0."""
    try:
        value = float(weight)
    except (TypeError, ValueError):
        value = math.nan  # not one number
    if not math.isfinite(value) or value < 0.0:
        raise ValueError(f"a task weight must be one finite number >= 0, got {weight!r}")
    return value


class Task(abc.ABC):
    """A least-squares term of the QP's cost at the kinematics' current configuration.

    Subclasses give the residual; the QP stacks all residuals and forms ``H = 2 W^T W`` once.
    A task that knows its row count ahead (:meth:`residual_size`) is written straight into the
    QP's stacked rows (:meth:`write_residual`); any other is evaluated and copied there. A
    subclass of a shipped task that overrides :meth:`compute_residual` alone is evaluated
    (:attr:`writes_in_place` is then False), so its override takes effect.
    """

    writes_in_place: ClassVar[bool] = False
    """Whether the QP may use :meth:`residual_size` and :meth:`write_residual`: set per class,
    True unless a subclass overrides :meth:`compute_residual` below the class that defines
    them (then the QP evaluates the task)."""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        cls.writes_in_place = writes_in_place(
            cls, "compute_residual", ("residual_size", "write_residual"), Task
        )

    @abc.abstractmethod
    def compute_residual(self, kinematics: Kinematics) -> Residual:
        """This task's (A, b) at the configuration of the last ``kinematics.update``."""
        raise NotImplementedError

    def residual_size(self, nv: int) -> int | None:
        """Rows of the residual at the current settings, or None where only
        :meth:`compute_residual` tells (the default). The QP asks every step (where
        :attr:`writes_in_place`): when every task tells, it calls :meth:`write_residual` for each
        task with rows and never :meth:`compute_residual`; else it evaluates them all."""
        return None

    def write_residual(self, kinematics: Kinematics, A: np.ndarray, b: np.ndarray) -> None:
        """:meth:`compute_residual` written into ``A`` (residual_size, nv) and ``b``
        (residual_size,); the QP calls it each step for a task with a :meth:`residual_size`.
        The default copies :meth:`compute_residual`; a ValueError if its shapes differ."""
        residual_A, residual_b = self.compute_residual(kinematics)
        if np.shape(residual_A) != A.shape or np.shape(residual_b) != b.shape:
            raise ValueError(
                f"{type(self).__name__}.compute_residual gave A {np.shape(residual_A)} and b "
                f"{np.shape(residual_b)}, but its residual_size needs {A.shape} and {b.shape}"
            )
        A[...], b[...] = residual_A, residual_b

    def compute_objective(self, kinematics: Kinematics) -> Objective:
        """This task's (H, c) = (2 A^T A, -2 A^T b): its contribution to the QP's cost."""
        A, b = self.compute_residual(kinematics)
        return Objective(2.0 * (A.T @ A), -2.0 * (b @ A))
