"""Extension points of the in-place QP assembly: subclasses that override ``compute_*`` take
effect, backends with only the evaluating methods solve bit for bit as the fast paths, and
buffers of any layout are filled."""

from __future__ import annotations

import inspect
from collections.abc import Callable, Sequence
from types import ModuleType

import numpy as np
import pytest

from reflex_envs import control
from reflex_envs.control import (
    DEFAULT_COLLISION_PAIRS,
    AngularVelocityTask,
    CollisionLimit,
    Constraint,
    FingertipController,
    GeomPair,
    JointPositionLimit,
    JointVelocityLimit,
    Kinematics,
    Limit,
    LinearVelocityTask,
    MujocoKinematics,
    PairDistances,
    PostureTask,
    ReflexQP,
    Residual,
    SiteVelocityTask,
    Task,
    default_limits,
)
from reflex_envs.sim.robot import JOINTS, RobotInfo
from reflex_envs.sim.scene import build_controller_model
from tests.test_control_in_place import built_bytes

Q_PALM_DOWN = np.concatenate(([0.223, 0.508, 2.814, -1.727, 0.198, -0.931, 2.955], np.zeros(8)))
"""Palm pointing down at about (0.45, 0, 0.30), fingertips ~5 cm above the table."""

MODEL = build_controller_model()
ROBOT = RobotInfo.from_model(MODEL)


class PlanarVelocityTask(SiteVelocityTask):
    """The site's world x and y velocity only (two rows)."""

    rows = slice(0, 2)


def doubled(residual: Residual) -> Residual:
    return Residual(2.0 * residual.A, 2.0 * residual.b)


def first_row(residual: Residual) -> Residual:
    """The first row alone: a residual of another row count than the shipped task's."""
    return Residual(residual.A[:1].copy(), residual.b[:1].copy())


def tightened(constraint: Constraint) -> Constraint:
    """A hundredth of the bounds: the boxes then bind at Q_PALM_DOWN (the position box as well)."""
    G, lower, upper, soft = constraint
    return Constraint(G, 0.01 * lower, 0.01 * upper, soft)


def overriding_residual(shipped: type, transform: Callable[[Residual], Residual]) -> type:
    """A subclass of a shipped task whose own ``compute_residual`` is ``transform`` of the
    shipped one (and that overrides nothing else)."""

    def compute_residual(self: Task, kinematics: Kinematics) -> Residual:
        return transform(super(cls, self).compute_residual(kinematics))

    name = f"{transform.__name__.title().replace('_', '')}{shipped.__name__}"
    cls = type(name, (shipped,), {"compute_residual": compute_residual})
    return cls


class Tightened:
    """Mixed in before a shipped limit: its own constraint, tightened."""

    def compute_constraint(self, kinematics: Kinematics) -> Constraint:
        return tightened(super().compute_constraint(kinematics))


class TransformedTask(Task):
    """No shipped task (so always evaluated): ``transform`` of ``inner``'s residual."""

    def __init__(self, inner: Task, transform: Callable[[Residual], Residual]):
        self.inner = inner
        self.transform = transform

    def compute_residual(self, kinematics: Kinematics) -> Residual:
        return self.transform(self.inner.compute_residual(kinematics))


class TightenedLimit(Limit):
    """No shipped limit (so always evaluated): ``tightened`` of ``inner``'s rows or box."""

    def __init__(self, inner: Limit):
        self.inner = inner

    def compute_constraint(self, kinematics: Kinematics) -> Constraint:
        return tightened(self.inner.compute_constraint(kinematics))


class OldProtocol:
    """A backend with only the evaluating methods (no ``write_*`` fast paths)."""

    def __init__(self, inner: MujocoKinematics):
        self._inner = inner

    joints = property(lambda self: self._inner.joints)
    nv = property(lambda self: self._inner.nv)
    q = property(lambda self: self._inner.q)

    def update(self, q: np.ndarray) -> None:
        self._inner.update(q)

    def site_position(self, name: str) -> np.ndarray:
        return self._inner.site_position(name)

    def site_rotation(self, name: str) -> np.ndarray:
        return self._inner.site_rotation(name)

    def site_jacobian(self, name: str) -> np.ndarray:
        return self._inner.site_jacobian(name)

    def distances(self, pairs: Sequence[GeomPair]) -> PairDistances:
        return self._inner.distances(pairs)


def fingertip_qp(kinematics: Kinematics, tasks: list, limits: Sequence | None = None) -> ReflexQP:
    return ReflexQP(kinematics, [*tasks, PostureTask(1e-6)], limits or default_limits(ROBOT))


SHIPPED_TASKS = {
    LinearVelocityTask: lambda cls: cls("fingertip1", weight=0.7),
    AngularVelocityTask: lambda cls: cls("fingertip1", weight=0.3),
    PostureTask: lambda cls: cls(1e-3, posture=Q_PALM_DOWN + 0.1, gain=2.0),
}
"""Every shipped task class, and how to build one (targets are set by the test)."""

SHIPPED_LIMITS = {
    JointVelocityLimit: lambda cls: cls.from_robot(ROBOT),
    JointPositionLimit: lambda cls: cls.from_robot(ROBOT, 0.05),
    CollisionLimit: lambda cls: cls(DEFAULT_COLLISION_PAIRS, 0.05, 0.003, True),
}
"""Every shipped limit class, and how to build one as :func:`default_limits` does."""


def _shipped(package: ModuleType, base: type) -> set[type]:
    """The concrete subclasses of ``base`` a package exports (SiteVelocityTask, which picks no
    rows, is the base of the two site tasks)."""
    exported = (getattr(package, name) for name in package.__all__)
    return {c for c in exported if isinstance(c, type) and issubclass(c, base)
            and not inspect.isabstract(c) and c is not SiteVelocityTask}  # fmt: skip


def test_every_shipped_task_and_limit_is_tested_here() -> None:
    assert _shipped(control.tasks, Task) == set(SHIPPED_TASKS)
    assert _shipped(control.limits, Limit) == set(SHIPPED_LIMITS)


def _targeted(task: Task) -> Task:
    if isinstance(task, SiteVelocityTask):
        task.set_target([0.01, -0.02, 0.03])
    return task


@pytest.mark.parametrize("transform", [doubled, first_row], ids=lambda f: f.__name__)
@pytest.mark.parametrize("shipped", list(SHIPPED_TASKS), ids=lambda c: c.__name__)
def test_an_overridden_task_residual_is_the_one_solved(
    shipped: type, transform: Callable[[Residual], Residual]
) -> None:
    """A subclass of a shipped task that overrides ``compute_residual`` solves the problem of
    its own residual (of its own row count too), not of the shipped fast path."""
    make = SHIPPED_TASKS[shipped]
    override = _targeted(make(overriding_residual(shipped, transform)))
    reference = TransformedTask(_targeted(make(shipped)), transform)
    plain = _targeted(make(shipped))
    built = [
        built_bytes(fingertip_qp(MujocoKinematics(MODEL), [task]), Q_PALM_DOWN)
        for task in (override, reference, plain)
    ]
    assert built[0] == built[1] != built[2]


@pytest.mark.parametrize("shipped", list(SHIPPED_LIMITS), ids=lambda c: c.__name__)
def test_an_overridden_limit_constraint_is_the_one_solved(shipped: type) -> None:
    """A subclass of a shipped limit that overrides ``compute_constraint`` bounds the problem
    by its own rows or box, not by the shipped fast path."""
    make = SHIPPED_LIMITS[shipped]
    others = [limit for limit in default_limits(ROBOT) if type(limit) is not shipped]
    override = make(type(f"Tightened{shipped.__name__}", (Tightened, shipped), {}))
    reference = TightenedLimit(make(shipped))
    built = [
        built_bytes(fingertip_qp(MujocoKinematics(MODEL), [], [*others, limit]), Q_PALM_DOWN)
        for limit in (override, reference, make(shipped))
    ]
    assert built[0] == built[1] != built[2]


class OneRowPosture(PostureTask):
    """Claims one row but keeps the shipped nv-row residual."""

    def residual_size(self, nv: int) -> int:
        return 1


class OneRowLimit(Limit):
    """Announces one row but computes two (the default write_rows copies them)."""

    def row_layout(self) -> tuple[int, bool]:
        return 1, False

    def compute_constraint(self, kinematics: Kinematics) -> Constraint:
        return Constraint(np.zeros((2, kinematics.nv)), np.full(2, -1.0), np.full(2, np.inf))


class NoBox(Limit):
    """Announces a written box but computes one of a joint fewer (the default write_box
    copies it)."""

    writes_box = True

    def compute_constraint(self, kinematics: Kinematics) -> Constraint:
        return Constraint(None, np.full(kinematics.nv - 1, -1.0), np.full(kinematics.nv - 1, 1.0))


@pytest.mark.parametrize(
    ("task", "limit", "message"),
    [
        (OneRowPosture(), None, r"OneRowPosture.compute_residual gave A \(15, 15\)"),
        (PostureTask(), OneRowLimit(), r"OneRowLimit.compute_constraint gave rows of shapes"),
        (PostureTask(), NoBox(), r"NoBox.compute_constraint gave no box"),
    ],
    ids=["task", "rows", "box"],
)
def test_written_rows_of_another_shape_than_announced_are_refused(
    task: Task, limit: Limit | None, message: str
) -> None:
    """The default ``write_*`` of a task or limit whose announced rows differ from what its
    ``compute_*`` gives raise a ValueError naming it (never a silent broadcast)."""
    with pytest.raises(ValueError, match=message):
        ReflexQP(MujocoKinematics(MODEL), [task], [] if limit is None else [limit])


def test_a_site_task_of_two_rows_tracks_them() -> None:
    task = PlanarVelocityTask("fingertip1")
    task.set_target([0.02, -0.01])
    kinematics = MujocoKinematics(MODEL)
    result = fingertip_qp(kinematics, [task]).solve(Q_PALM_DOWN)
    assert result.success and task.residual_size(kinematics.nv) == 2
    jacobian = kinematics.site_jacobian("fingertip1")[:2]
    np.testing.assert_allclose(jacobian @ result.qdot, [0.02, -0.01], atol=1e-5)
    with pytest.raises(ValueError, match="2 finite numbers"):
        task.set_target([0.0, 0.0, 0.0])


def test_a_backend_without_write_methods_solves_bit_for_bit_as_the_fast_path() -> None:
    def tasks() -> list:
        tasks = [
            LinearVelocityTask("fingertip1"),
            LinearVelocityTask("fingertip2", 0.3),
            AngularVelocityTask("fingertip1", 0.2),
        ]
        targets = ([0.01, 0.0, -0.02], [0.0, 0.03, 0.01], [0.1, -0.2, 0.05])
        for task, target in zip(tasks, targets, strict=True):
            task.set_target(target)
        return tasks

    old = fingertip_qp(OldProtocol(MujocoKinematics(MODEL)), tasks())
    fast = fingertip_qp(MujocoKinematics(MODEL), tasks())
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = Q_PALM_DOWN + rng.normal(0.0, 0.2, len(JOINTS))
        assert built_bytes(old, q) == built_bytes(fast, q)
        a, b = old.solve(q), fast.solve(q)
        assert a.status == b.status and a.qdot.tobytes() == b.qdot.tobytes()


@pytest.mark.parametrize("rows", [slice(0, 3), slice(3, 6)], ids=["linear", "angular"])
@pytest.mark.parametrize("layout", ["c_contiguous", "fortran", "float32", "strided"])
def test_write_site_jacobian_fills_any_buffer(rows: slice, layout: str) -> None:
    kinematics = MujocoKinematics(MODEL)
    kinematics.update(Q_PALM_DOWN)
    nv = kinematics.nv
    out = {
        "c_contiguous": np.zeros((3, nv)),  # mj_jacSite writes into it
        "fortran": np.zeros((3, nv), order="F"),
        "float32": np.zeros((3, nv), dtype=np.float32),
        "strided": np.zeros((3, 2 * nv))[:, ::2],
    }[layout]
    kinematics.write_site_jacobian("fingertip1", rows, out)
    expected = kinematics.site_jacobian("fingertip1")[rows].astype(out.dtype)
    assert np.ascontiguousarray(out).tobytes() == expected.tobytes()


def test_track_rejects_a_weight_that_is_not_one_number() -> None:
    controller = FingertipController(MODEL)
    with pytest.raises(ValueError, match="task weight must be one finite number"):
        controller.track(Q_PALM_DOWN, np.zeros((2, 3)), None, np.ones((2, 2)))


class LaterBoundedSoftLimit(CollisionLimit):
    """Soft collision rows that gain a finite upper bound from their second evaluation on."""

    calls = 0

    def compute_constraint(self, kinematics: Kinematics) -> Constraint:
        G, lower, upper, soft = super().compute_constraint(kinematics)
        LaterBoundedSoftLimit.calls += 1
        if LaterBoundedSoftLimit.calls > 1:
            upper = np.full_like(upper, 1.0)
        return Constraint(G, lower, upper, soft)


def test_a_computed_soft_row_is_checked_at_every_evaluation() -> None:
    """A computed soft row with a finite upper bound is refused even after the layout's first
    assembly (the check is not skipped for a layout already seen)."""
    LaterBoundedSoftLimit.calls = 0
    kinematics = MujocoKinematics(MODEL)
    qp = ReflexQP(kinematics, [PostureTask(1e-3)], [LaterBoundedSoftLimit()])  # first: fine
    with pytest.raises(ValueError, match="soft rows must be lower bounds only"):
        qp.build(Q_PALM_DOWN)


@pytest.mark.parametrize("limits", [[], ["velocity"]], ids=["none", "box"])
def test_a_qp_without_row_limits_solves(limits: list[str]) -> None:
    boxes = [JointVelocityLimit.from_robot(ROBOT) for _ in limits]
    task = LinearVelocityTask("fingertip1")
    task.set_target([0.01, 0.0, 0.0])
    result = ReflexQP(MujocoKinematics(MODEL), [task, PostureTask()], boxes).solve(Q_PALM_DOWN)
    assert result.success and result.slack == 0.0 and np.abs(result.qdot).max() > 0.0


class HalvedJacobian(LinearVelocityTask):
    """Its own Jacobian: half the site's."""

    def compute_jacobian(self, kinematics: Kinematics) -> np.ndarray:
        return 0.5 * super().compute_jacobian(kinematics)


def halved_jacobian(residual: Residual) -> Residual:
    return Residual(0.5 * residual.A, residual.b)


def test_an_overridden_site_jacobian_is_the_one_solved() -> None:
    """A site task that overrides ``compute_jacobian`` alone is written in place with its own
    Jacobian, not the one the kinematics writes."""
    assert HalvedJacobian.writes_in_place and not HalvedJacobian.writes_jacobian
    override = _targeted(HalvedJacobian("fingertip1"))
    shipped = _targeted(LinearVelocityTask("fingertip1"))
    built = [
        built_bytes(fingertip_qp(MujocoKinematics(MODEL), [task]), Q_PALM_DOWN)
        for task in (override, TransformedTask(shipped, halved_jacobian), shipped)
    ]
    assert built[0] == built[1] != built[2]
