"""The joint-space QP of eq. (6) in velocity units: assembled once, solved every control step.

The decision variable is the joint velocity qdot [rad/s] itself, not a displacement
``qdot * dt`` (tiny numbers against a solver's absolute tolerances lose accuracy). Soft rows
(the collision rows by default) share one slack ``s >= 0`` (same unit as the rows, m/s for
collisions): ``G_soft qdot + s >= lower``, penalised by ``slack_weight * (s + s^2 / 2)``. The
linear part is an exact penalty: while the hard problem is feasible (and ``slack_weight``
exceeds the rows' multipliers, i.e. the task weights times the speeds asked for) the solution
is the hard one with ``s = 0``; otherwise every soft row is relaxed by the smallest common
amount. Boxes (joint position and velocity limits) are always hard and are intersected in the
order the limits are given, each clipped into the ones before it, so lower <= upper always
holds: put the velocity limit first.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import piqp

from reflex_envs.control.kinematics.interface import Kinematics
from reflex_envs.control.limits.limit import Constraint, Limit
from reflex_envs.control.tasks.task import Task

if TYPE_CHECKING:
    import qpsolvers

PIQP = "piqp"
"""The default solver: a persistent ``piqp.DenseSolver``, updated in place every step."""

SOLVED = "solved"
"""QPResult.status of a successful solve; any other status means the QP holds (qdot = 0)."""

_STATUS_NAMES: dict[Any, str] = {}
"""piqp status -> QPResult.status name (filled on first use)."""

_PIQP_DEFAULTS: Mapping[str, Any] = {"preconditioner_iter": 0, "eps_abs": 1e-10, "eps_rel": 1e-11}


@dataclass(frozen=True)
class QPProblem:
    """``min 0.5 x^T P x + c^T x`` s.t. ``row_lower <= G x <= row_upper``,
    ``x_lower <= x <= x_upper``, with ``x = [qdot (nv, rad/s), slack (n_slack)]``.

    Infinite bounds are absent sides. ``G`` has shape (0, n) when there are no rows.
    """

    P: np.ndarray
    c: np.ndarray
    G: np.ndarray
    row_lower: np.ndarray
    row_upper: np.ndarray
    x_lower: np.ndarray
    x_upper: np.ndarray
    nv: int

    @property
    def n_slack(self) -> int:
        """Number of slack variables after qdot (0 or 1)."""
        return self.c.size - self.nv

    def to_qpsolvers(self) -> qpsolvers.Problem:
        """The same problem in qpsolvers' one-sided form ``G x <= h``, ``lb <= x <= ub``."""
        import qpsolvers  # imported on use: it pulls in scipy (~0.2 s)

        has_upper = np.isfinite(self.row_upper)
        has_lower = np.isfinite(self.row_lower)
        G = np.vstack((self.G[has_upper], -self.G[has_lower]))
        h = np.concatenate((self.row_upper[has_upper], -self.row_lower[has_lower]))
        return qpsolvers.Problem(
            self.P,
            self.c,
            G if h.size else None,
            h if h.size else None,
            lb=self.x_lower,
            ub=self.x_upper,
        )


@dataclass(frozen=True)
class QPResult:
    """One step's joint velocity, and how the solve went."""

    qdot: np.ndarray
    """Joint velocity [rad/s], shape (nv,); zeros (hold) unless ``status == "solved"``."""
    status: str
    """``"solved"``, else why the QP holds: a solver status (e.g. ``"max_iter_reached"``,
    ``"primal_infeasible"``), ``"non_finite_input"`` (q), ``"non_finite_problem"``,
    ``"non_finite_solution"`` or ``"solver_error: ..."``."""
    slack: float
    """Relaxation of the soft rows (row units, m/s for collisions); 0 when they hold."""
    iterations: int | None
    """Solver iterations, where the solver reports them."""

    @property
    def success(self) -> bool:
        return self.status == SOLVED


def _row_slices(sizes: Sequence[int]) -> list[slice]:
    """The consecutive row ranges of blocks of ``sizes`` rows stacked in order."""
    stops = np.cumsum(sizes, dtype=int).tolist()
    return [slice(start, stop) for start, stop in zip([0, *stops][:-1], stops, strict=True)]


class _Buffers:
    """Preallocated problem arrays for one row layout ((size, soft) per row constraint).

    P, c and G are views of one array and the four bounds of another, so that one check
    covers each; P and G are in Fortran order, as piqp takes them. ``rows`` holds each row
    constraint's (G, lower, upper) views.
    """

    def __init__(self, nv: int, n_slack: int, layout: tuple[tuple[int, bool], ...]):
        n, m = nv + n_slack, sum(size for size, _ in layout)
        self.layout = layout
        self.data = np.zeros(n * n + n + m * n)
        self.P = self.data[: n * n].reshape((n, n), order="F")
        self.c = self.data[n * n : n * n + n]
        self.G = self.data[n * n + n :].reshape((m, n), order="F")
        self.bounds = np.zeros(2 * m + 2 * n)
        self.row_lower, self.row_upper = self.bounds[:m], self.bounds[m : 2 * m]
        self.x_lower, self.x_upper = self.bounds[2 * m : 2 * m + n], self.bounds[2 * m + n :]
        self.x_upper[:] = np.inf
        self.P_joints, self.c_joints = self.P[:nv, :nv], self.c[:nv]
        self.x_lower_joints, self.x_upper_joints = self.x_lower[:nv], self.x_upper[:nv]
        self.box_work = (np.zeros(nv), np.zeros(nv))
        """Work arrays for each written box after the first."""
        self.soft_rows_checked = False
        """Whether the soft rows' upper bounds were checked (once, on the first assembly)."""
        self.rows = [
            (self.G[rows, :nv], self.row_lower[rows], self.row_upper[rows])
            for rows in _row_slices([size for size, _ in layout])
        ]

    def is_finite(self) -> bool:
        """Finite P, c, G and no NaN bound (an infinite bound is an absent side)."""
        return bool(np.isfinite(self.data).all()) and not np.isnan(self.bounds).any()


class _Stack:
    """The stacked task residuals ``A`` (r, nv) and ``b`` (r,) for one row count per task,
    with each task's views and the work arrays of ``A^T A`` and ``b^T A``."""

    def __init__(self, nv: int, sizes: tuple[int, ...]):
        self.A, self.b = np.zeros((sum(sizes), nv)), np.zeros(sum(sizes))
        self.A_T = self.A.T
        self.tasks = [(self.A[rows], self.b[rows]) for rows in _row_slices(sizes)]
        self.filled = [i for i, size in enumerate(sizes) if size]
        """Indices of the tasks with rows (a switched-off task writes nothing)."""
        self.gram, self.moment = np.zeros((nv, nv)), np.zeros(nv)


def _checked_rows(row: Constraint, shape: tuple[int, int]) -> Constraint:
    """The rows of a computed constraint, once their shapes fit the buffer rows (k, nv) and
    soft rows bound from below only (checked at every evaluation)."""
    if row.G.shape != shape or len(row.upper) != shape[0]:
        raise ValueError(f"constraint rows of shape {row.G.shape} do not fit {shape[1]} joints")
    _check_soft(row.soft, row.upper)
    return row


def _check_soft(soft: bool, upper: np.ndarray) -> None:
    """Soft rows must bound from below only (their shared slack relaxes lower bounds)."""
    if soft and np.any(np.isfinite(upper)):
        raise ValueError("soft rows must be lower bounds only (upper = inf)")


def _check_soft_rows(b: _Buffers) -> None:
    """:func:`_check_soft` on every row constraint of ``b`` (for the written rows, once per
    layout: the shipped limits write infinite upper bounds)."""
    for (_, soft), (_, _, upper) in zip(b.layout, b.rows, strict=True):
        _check_soft(soft, upper)


def _intersect_boxes(
    kinematics: Kinematics,
    boxes: Sequence[Limit | Constraint],
    lower: np.ndarray,
    upper: np.ndarray,
    work: tuple[np.ndarray, np.ndarray],
) -> None:
    """Intersect boxes (computed, or limits that write theirs) in order into lower and upper,
    clipping each into the ones before it (lower <= upper); no box leaves them unbounded."""
    if not boxes:
        lower[:], upper[:] = -np.inf, np.inf
        return
    first, *rest = boxes
    if isinstance(first, Limit):
        first.write_box(kinematics, lower, upper)
    else:
        lower[:], upper[:] = first.lower, first.upper
    for box in rest:
        if isinstance(box, Limit):
            box.write_box(kinematics, *work)
            box_lower, box_upper = work
        else:
            box_lower, box_upper = box.lower, box.upper
        np.minimum(np.maximum(box_lower, lower, out=lower), upper, out=lower)
        np.maximum(np.minimum(box_upper, upper, out=upper), lower, out=upper)


class ReflexQP:
    """Joint velocities that track the tasks under the limits: eq. (6) of the paper.

    Args:
        kinematics: The backend the tasks and limits are evaluated with.
        tasks: Cost terms; include a :class:`~reflex_envs.control.PostureTask` (damping) so
            the problem is strictly convex.
        limits: Constraints; boxes are intersected in this order (velocity limit first).
        solver: ``"piqp"`` (persistent dense solver) or any name in
            ``qpsolvers.available_solvers`` (a fresh solve each step, for comparison).
        slack_weight: Penalty of the soft rows' shared slack, ``slack_weight * (s + s^2/2)``.
        solver_settings: piqp settings (``solver.settings.<name>``; defaults
            ``preconditioner_iter=0``, ``eps_abs=1e-10``, ``eps_rel=1e-11``: the damping-only
            directions are flat, so loose tolerances leave them ~1e-4 rad/s off) or keyword
            arguments for ``qpsolvers.solve_problem``.

    Building the problem (:meth:`build`) is separate from solving it (:meth:`solve`). The
    constructor evaluates everything once at the kinematics' current configuration, so bad
    site or geom names raise a ValueError here. Every step writes the problem into buffers
    allocated once: the shipped tasks and limits write their rows there in place
    (:meth:`Task.write_residual`, :meth:`Limit.write_rows`, :meth:`Limit.write_box`), any
    other is evaluated and copied in, the same numbers either way.
    """

    def __init__(
        self,
        kinematics: Kinematics,
        tasks: Sequence[Task],
        limits: Sequence[Limit],
        *,
        solver: str = PIQP,
        slack_weight: float = 1e4,
        solver_settings: Mapping[str, Any] | None = None,
    ):
        if not tasks:
            raise ValueError("the QP needs at least one task")
        if solver != PIQP:
            import qpsolvers

            available = [PIQP, *sorted(s for s in qpsolvers.available_solvers if s != PIQP)]
            if solver not in available:
                names = ", ".join(available)
                raise ValueError(f"unknown QP solver {solver!r}; available: {names}")
        if not np.isfinite(slack_weight) or slack_weight <= 0.0:
            raise ValueError(f"slack_weight must be finite and > 0, got {slack_weight}")
        self.kinematics = kinematics
        self.tasks = tuple(tasks)
        self.limits = tuple(limits)
        self.solver = solver
        self.slack_weight = float(slack_weight)
        self._settings = dict(_PIQP_DEFAULTS if solver == PIQP else {})
        self._settings.update(solver_settings or {})
        if solver == PIQP:
            valid = {n for n in dir(piqp.DenseSolver().settings) if not n.startswith("_")}
            unknown = sorted(set(self._settings) - valid)
            if unknown:
                raise ValueError(f"unknown piqp settings {unknown}; valid: {sorted(valid)}")
        self._piqp: piqp.DenseSolver | None = None
        self._buffers: _Buffers | None = None
        self._stacks: dict[tuple[int, ...], _Stack] = {}
        """Stacked residuals per row count of each task (a switched-off task has none)."""
        self._assemble()

    def __getstate__(self) -> dict[str, Any]:
        """Pickle (and deep-copy) without piqp's solver, which cannot be pickled, and without
        the buffers, whose views a copy would separate: the next :meth:`solve` builds them and
        sets the solver up again (piqp 0.7 keeps no warm start, so the copy solves exactly as
        the original)."""
        state = self.__dict__.copy()
        state.update(_piqp=None, _buffers=None, _stacks={})
        return state

    def build(self, q: np.ndarray) -> QPProblem:
        """The problem at joint positions q [rad] (a copy, safe to keep)."""
        self.kinematics.update(q)
        b = self._assemble()
        return QPProblem(
            b.P.copy(),
            b.c.copy(),
            b.G.copy(),
            b.row_lower.copy(),
            b.row_upper.copy(),
            b.x_lower.copy(),
            b.x_upper.copy(),
            self.kinematics.nv,
        )

    def solve(self, q: np.ndarray) -> QPResult:
        """Joint velocity for one step at joint positions q [rad]; holds (zeros) on failure."""
        if not np.isfinite(q).all():
            return self._hold("non_finite_input")
        self.kinematics.update(q)
        b = self._assemble()
        nv = self.kinematics.nv
        if not b.is_finite():
            return self._hold("non_finite_problem")
        try:
            x, status, iterations = (
                self._solve_piqp(b) if self.solver == PIQP else self._solve_qpsolvers(b)
            )
        except Exception as error:  # any solver failure holds the robot
            return self._hold(f"solver_error: {type(error).__name__}: {error}")
        if status != SOLVED:
            return self._hold(status, iterations)
        if x is None or not np.isfinite(x).all():
            return self._hold("non_finite_solution", iterations)
        slack = float(max(x[nv], 0.0)) if x.size > nv else 0.0
        return QPResult(x[:nv].copy(), SOLVED, slack, iterations)

    def _hold(self, status: str, iterations: int | None = None) -> QPResult:
        return QPResult(np.zeros(self.kinematics.nv), status, 0.0, iterations)

    def _assemble(self) -> _Buffers:
        kinematics = self.kinematics
        nv = kinematics.nv
        stack = self._stack_for(kinematics)
        boxes: list[Limit | Constraint] = []
        rows: list[Limit | Constraint] = []
        layout: list[tuple[int, bool]] = []
        for limit in self.limits:
            in_place = limit.writes_in_place
            if in_place and limit.writes_box:
                boxes.append(limit)
                continue
            row_layout = limit.row_layout() if in_place else None
            if row_layout is None:
                constraint = limit.compute_constraint(kinematics)
                if constraint.G is None:
                    boxes.append(constraint)
                    continue
                row_layout = (len(constraint.lower), constraint.soft)
                rows.append(constraint)
            else:
                rows.append(limit)
            layout.append(row_layout)
        b = self._buffers_for(tuple(layout), nv)
        np.multiply(np.matmul(stack.A_T, stack.A, out=stack.gram), 2.0, out=b.P_joints)
        np.multiply(np.matmul(stack.b, stack.A, out=stack.moment), -2.0, out=b.c_joints)
        for row, (G, lower, upper) in zip(rows, b.rows, strict=True):
            if isinstance(row, Limit):
                row.write_rows(kinematics, G, lower, upper)
            else:
                G[...], lower[...], upper[...], _ = _checked_rows(row, G.shape)
        if not b.soft_rows_checked:
            _check_soft_rows(b)
            b.soft_rows_checked = True
        _intersect_boxes(kinematics, boxes, b.x_lower_joints, b.x_upper_joints, b.box_work)
        return b

    def _stack_for(self, kinematics: Kinematics) -> _Stack:
        """The tasks' residuals, written into the stack for their row counts."""
        nv = kinematics.nv
        sizes = tuple([task.residual_size(nv) if task.writes_in_place else None
                       for task in self.tasks])  # fmt: skip
        residuals = None
        if None in sizes:  # a task that tells its rows only by evaluating it
            residuals = [task.compute_residual(kinematics) for task in self.tasks]
            sizes = tuple([len(residual.b) for residual in residuals])
            for A, b in residuals:
                if A.shape != (len(b), nv):
                    raise ValueError(f"a task residual of shape {A.shape} does not fit {nv} "
                                     f"joints and {len(b)} targets")  # fmt: skip
        stack = self._stacks.get(sizes)
        if stack is None:
            stack = self._stacks[sizes] = _Stack(nv, sizes)
        if residuals is None:
            tasks = self.tasks
            for i in stack.filled:
                tasks[i].write_residual(kinematics, *stack.tasks[i])
        else:
            for residual, (A, b) in zip(residuals, stack.tasks, strict=True):
                A[...], b[...] = residual
        return stack

    def _buffers_for(self, layout: tuple[tuple[int, bool], ...], nv: int) -> _Buffers:
        """The buffers for this row layout, rebuilt (and the solver set up again) if it moved."""
        if self._buffers is not None and self._buffers.layout == layout:
            return self._buffers
        n_slack = int(any(soft for _, soft in layout))
        b = _Buffers(nv, n_slack, layout)
        if n_slack:
            b.P[nv, nv] = self.slack_weight
            b.c[nv] = self.slack_weight
            for rows, (_, soft) in zip(_row_slices([size for size, _ in layout]), layout,
                                       strict=True):  # fmt: skip
                b.G[rows, nv] = float(soft)
        self._buffers = b
        self._piqp = None
        return b

    def _solve_piqp(self, b: _Buffers) -> tuple[np.ndarray, str, int]:
        G = b.G if b.G.shape[0] else None
        h_l = b.row_lower if G is not None else None
        h_u = b.row_upper if G is not None else None
        if self._piqp is None:
            solver = piqp.DenseSolver()
            for name, value in self._settings.items():
                setattr(solver.settings, name, value)
            solver.setup(b.P, b.c, None, None, G, h_l, h_u, b.x_lower, b.x_upper)
            self._piqp = solver
        else:
            # positional (P, c, A, b, G, h_l, h_u, x_l, x_u): cheaper than keywords
            self._piqp.update(b.P, b.c, None, None, G, h_l, h_u, b.x_lower, b.x_upper)
        status = self._piqp.solve()
        name = _STATUS_NAMES.get(status)
        if name is None:
            name = _STATUS_NAMES[status] = status.name.removeprefix("PIQP_").lower()
        result = self._piqp.result
        return result.x, name, int(result.info.iter)

    def _solve_qpsolvers(self, b: _Buffers) -> tuple[np.ndarray | None, str, None]:
        import qpsolvers

        problem = QPProblem(
            b.P, b.c, b.G, b.row_lower, b.row_upper, b.x_lower, b.x_upper, self.kinematics.nv
        )
        result = qpsolvers.solve_problem(
            problem.to_qpsolvers(), solver=self.solver, **self._settings
        )
        return result.x, SOLVED if result.found else "failed", None
