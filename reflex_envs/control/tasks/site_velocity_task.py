"""Tracking of one site's world-frame velocity (linear or angular): the terms of eq. (6)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from typing import Any, ClassVar

import numpy as np

from reflex_envs.control.in_place import writes_in_place
from reflex_envs.control.kinematics.interface import Kinematics, write_site_jacobian
from reflex_envs.control.tasks.task import Residual, Task, check_weight


@lru_cache(maxsize=8)
def _switched_off(nv: int) -> Residual:
    """The empty residual of a task with weight 0 (read-only arrays, shared)."""
    A, b = np.zeros((0, nv)), np.zeros(0)
    A.flags.writeable = b.flags.writeable = False
    return Residual(A, b)


class SiteVelocityTask(Task):
    """Cost ``weight * ||J(q) qdot - v_target||^2`` for rows of one site's Jacobian.

    Subclasses pick the rows: linear (:class:`LinearVelocityTask`) or angular
    (:class:`AngularVelocityTask`). The target is a world-frame vector set each step with
    :meth:`set_target`; it starts at zero.

    Args:
        site: Name of the site (e.g. ``"fingertip1"``, ``"palm_site"``).
        weight: Task weight (>= 0; 0 switches the task off).
    """

    rows: slice
    """Rows of the world-aligned site Jacobian [linear; angular] that this task tracks."""

    writes_jacobian: ClassVar[bool] = True
    """Whether :meth:`write_residual` has the kinematics write the Jacobian in place: set per
    class, False where a subclass overrides :meth:`compute_jacobian` (then it is called)."""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        cls.writes_jacobian = writes_in_place(cls, "compute_jacobian", ("write_residual",), Task)

    def __init__(self, site: str, weight: float = 1.0):
        self.site = site
        self._weight = check_weight(weight)
        self._size = len(range(6)[self.rows])
        """Rows of the residual while switched on (those of ``rows``)."""
        self._target_world = np.zeros(self._size)

    @property
    def weight(self) -> float:
        """Task weight (>= 0), settable per step (the paper's alpha_i)."""
        return self._weight

    @weight.setter
    def weight(self, weight: float) -> None:
        self._weight = check_weight(weight)

    @property
    def target_world(self) -> np.ndarray:
        """The tracked velocity, world frame (a copy), shape (len(rows),): (3,) for the
        linear and angular tasks."""
        return self._target_world.copy()

    def set_target(self, target_world: np.ndarray) -> None:
        """Set the velocity to track, world frame, shape (len(rows),)."""
        target = np.asarray(target_world, dtype=float)
        if target.shape != self._target_world.shape or not all(map(math.isfinite, target.tolist())):
            raise ValueError(
                f"a velocity target must be {self._size} finite numbers, got {target_world}"
            )
        self._target_world[:] = target

    def compute_jacobian(self, kinematics: Kinematics) -> np.ndarray:
        """The tracked rows of the site's world-aligned Jacobian, shape (len(rows), nv)."""
        return kinematics.site_jacobian(self.site)[self.rows]

    def compute_residual(self, kinematics: Kinematics) -> Residual:
        nv = kinematics.nv
        if self._weight == 0.0:  # switched off: skip the Jacobian
            return _switched_off(nv)
        A, b = np.empty((self._size, nv)), np.empty(self._size)
        self.write_residual(kinematics, A, b)
        return Residual(A, b)

    def residual_size(self, nv: int) -> int:
        return 0 if self._weight == 0.0 else self._size

    def write_residual(self, kinematics: Kinematics, A: np.ndarray, b: np.ndarray) -> None:
        if self._weight == 0.0:
            return
        if self.writes_jacobian:
            write_site_jacobian(kinematics, self.site, self.rows, A)
        else:
            A[...] = self.compute_jacobian(kinematics)
        if self._weight == 1.0:  # unweighted: the same numbers without two products
            b[:] = self._target_world
            return
        root_weight = math.sqrt(self._weight)
        np.multiply(A, root_weight, out=A)
        np.multiply(self._target_world, root_weight, out=b)


class TaskTargets:
    """The targets of several site velocity tasks as the rows of one (k, 3) array, world frame,
    so that one checked copy sets them all.

    Args:
        tasks: Site velocity tasks of 3 rows each (linear or angular); their targets keep
            their current values.
    """

    def __init__(self, tasks: Sequence[SiteVelocityTask]):
        self.tasks = tuple(tasks)
        self._bind()

    def _bind(self) -> None:
        """Make each task's target a row of one array (again after a copy separated them)."""
        self._rows = np.zeros((len(self.tasks), 3))
        for task, row in zip(self.tasks, self._rows, strict=True):
            if task._target_world.shape != (3,):
                raise ValueError(f"task targets are 3 rows each, got {task.site!r} with rows "
                                 f"{task.rows}")  # fmt: skip
            row[:] = task._target_world
            task._target_world = row

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._bind()

    def set(self, targets_world: np.ndarray) -> None:
        """``tasks[i].set_target(targets_world[i])`` for every task, checked once for all.

        Args:
            targets_world: The velocities, world frame, shape (len(tasks), 3).
        """
        targets = np.asarray(targets_world, dtype=float)
        if targets.shape != self._rows.shape or not np.isfinite(targets).all():
            raise ValueError(
                f"velocity targets must be {len(self.tasks)} x 3 finite numbers, got "
                f"{targets_world}"
            )
        self._rows[:] = targets

    def clear(self) -> None:
        """Set every task's target to zero velocity."""
        self._rows.fill(0.0)
