"""Extension points of the in-place QP assembly: subclasses that override ``compute_*`` take
effect, backends with only the evaluating methods solve bit for bit as the fast paths, and
buffers of any layout are filled."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pytest

from reflex_envs.control import (
    CollisionLimit,
    Constraint,
    FingertipController,
    GeomPair,
    JointPositionLimit,
    JointVelocityLimit,
    Kinematics,
    LinearVelocityTask,
    MujocoKinematics,
    PairDistances,
    PostureTask,
    ReflexQP,
    Residual,
    SiteVelocityTask,
    default_limits,
)
from reflex_envs.sim.robot import JOINTS, RobotInfo
from reflex_envs.sim.scene import build_controller_model

Q_PALM_DOWN = np.concatenate(([0.223, 0.508, 2.814, -1.727, 0.198, -0.931, 2.955], np.zeros(8)))
"""Palm pointing down at about (0.45, 0, 0.30), fingertips ~5 cm above the table."""

MODEL = build_controller_model()
ROBOT = RobotInfo.from_model(MODEL)


class DoubledLinear(LinearVelocityTask):
    """A fingertip task whose own residual is twice the linear one (weight 4)."""

    calls = 0

    def compute_residual(self, kinematics: Kinematics) -> Residual:
        DoubledLinear.calls += 1
        A, b = super().compute_residual(kinematics)
        return Residual(2.0 * A, 2.0 * b)


class PlanarVelocityTask(SiteVelocityTask):
    """The site's world x and y velocity only (two rows)."""

    rows = slice(0, 2)


class ShiftedCollisionLimit(CollisionLimit):
    """Collision rows asking each pair for 0.1 m/s more separation."""

    def compute_constraint(self, kinematics: Kinematics) -> Constraint:
        G, lower, upper, soft = super().compute_constraint(kinematics)
        return Constraint(G, lower + 0.1, upper, soft)


class HalvedVelocityLimit(JointVelocityLimit):
    def compute_constraint(self, kinematics: Kinematics) -> Constraint:
        _, lower, upper, _ = super().compute_constraint(kinematics)
        return Constraint(None, 0.5 * lower, 0.5 * upper)


class FrozenPositionLimit(JointPositionLimit):
    """A position box that holds every joint still."""

    def compute_constraint(self, kinematics: Kinematics) -> Constraint:
        _, lower, upper, _ = super().compute_constraint(kinematics)
        return Constraint(None, 0.0 * lower, 0.0 * upper)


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


def problem_bytes(qp: ReflexQP, q: np.ndarray) -> list[bytes]:
    p = qp.build(q)
    arrays = (p.P, p.c, p.G, p.row_lower, p.row_upper, p.x_lower, p.x_upper)
    return [np.ascontiguousarray(a).tobytes() for a in arrays]


def test_an_overridden_task_residual_is_the_one_solved() -> None:
    doubled = DoubledLinear("fingertip1")
    weighted = LinearVelocityTask("fingertip1", weight=4.0)
    for task in (doubled, weighted):
        task.set_target([0.01, -0.02, 0.03])
    calls = DoubledLinear.calls
    qp = fingertip_qp(MujocoKinematics(MODEL), [doubled])
    reference = fingertip_qp(MujocoKinematics(MODEL), [weighted])
    assert problem_bytes(qp, Q_PALM_DOWN) == problem_bytes(reference, Q_PALM_DOWN)
    assert DoubledLinear.calls > calls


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


def built_box_and_rows(limits: Sequence) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x_lower and x_upper of the joints and the row lower bounds at Q_PALM_DOWN."""
    qp = fingertip_qp(MujocoKinematics(MODEL), [LinearVelocityTask("fingertip1")], limits)
    p = qp.build(Q_PALM_DOWN)
    return p.x_lower[:-1], p.x_upper[:-1], p.row_lower


def test_overridden_limit_constraints_are_the_ones_solved() -> None:
    plain = built_box_and_rows(default_limits(ROBOT))
    shifted = built_box_and_rows([*default_limits(ROBOT)[:2], ShiftedCollisionLimit()])
    assert np.array_equal(shifted[2], plain[2] + 0.1)
    halved = built_box_and_rows([HalvedVelocityLimit(ROBOT.v_max), *default_limits(ROBOT)[1:]])
    assert np.array_equal(halved[1], np.minimum(plain[1], 0.5 * ROBOT.v_max))
    limits = default_limits(ROBOT)
    frozen = FrozenPositionLimit(ROBOT.q_min, ROBOT.q_max, limits[1].horizon)
    held = built_box_and_rows([limits[0], frozen, limits[2]])
    assert not held[0].any() and not held[1].any() and plain[1].all()


def test_a_backend_without_write_methods_solves_bit_for_bit_as_the_fast_path() -> None:
    def tasks() -> list:
        tasks = [LinearVelocityTask("fingertip1"), LinearVelocityTask("fingertip2", 0.3)]
        for task, target in zip(tasks, ([0.01, 0.0, -0.02], [0.0, 0.03, 0.01]), strict=True):
            task.set_target(target)
        return tasks

    old = fingertip_qp(OldProtocol(MujocoKinematics(MODEL)), tasks())
    fast = fingertip_qp(MujocoKinematics(MODEL), tasks())
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = Q_PALM_DOWN + rng.normal(0.0, 0.2, len(JOINTS))
        assert problem_bytes(old, q) == problem_bytes(fast, q)
        a, b = old.solve(q), fast.solve(q)
        assert a.status == b.status and a.qdot.tobytes() == b.qdot.tobytes()


@pytest.mark.parametrize("rows", [slice(0, 3), slice(3, 6)], ids=["linear", "angular"])
@pytest.mark.parametrize("layout", ["fortran", "float32", "strided"])
def test_write_site_jacobian_fills_any_buffer(rows: slice, layout: str) -> None:
    kinematics = MujocoKinematics(MODEL)
    kinematics.update(Q_PALM_DOWN)
    nv = kinematics.nv
    out = {
        "fortran": np.zeros((3, nv), order="F"),
        "float32": np.zeros((3, nv), dtype=np.float32),
        "strided": np.zeros((3, 2 * nv))[:, ::2],
    }[layout]
    kinematics.write_site_jacobian("fingertip1", rows, out)
    expected = kinematics.site_jacobian("fingertip1")[rows].astype(out.dtype)
    assert np.array_equal(out, expected)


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
