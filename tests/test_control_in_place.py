"""The QP's in-place assembly: bit for bit the problem of the general evaluate-and-stack path,
the touching-pair normal fallback, and copies of a controller that solve as the original."""

from __future__ import annotations

import copy
import pickle

import mujoco
import numpy as np
import pytest

from reflex_envs.control import (
    AngularVelocityTask,
    Constraint,
    FingertipController,
    Kinematics,
    Limit,
    LinearVelocityTask,
    MujocoKinematics,
    PostureTask,
    ReflexQP,
    Residual,
    Task,
    default_limits,
)
from reflex_envs.control.kinematics import mujoco_backend
from reflex_envs.control.limits.collision_pairs import collision_pairs
from reflex_envs.sim.robot import THREE_FINGER, TWO_FINGER, ArmHand, RobotInfo
from reflex_envs.sim.scene import build_controller_model

Q_PALM_DOWN = np.concatenate(([0.223, 0.508, 2.814, -1.727, 0.198, -0.931, 2.955], np.zeros(8)))
"""Palm pointing down at about (0.45, 0, 0.30), fingertips ~5 cm above the table."""


class EvaluatedTask(Task):
    """A task known only through compute_residual (the general path)."""

    def __init__(self, inner: Task):
        self.inner = inner

    def compute_residual(self, kinematics: Kinematics) -> Residual:
        return self.inner.compute_residual(kinematics)


class EvaluatedLimit(Limit):
    """A limit known only through compute_constraint (the general path)."""

    def __init__(self, inner: Limit):
        self.inner = inner

    def compute_constraint(self, kinematics: Kinematics) -> Constraint:
        return self.inner.compute_constraint(kinematics)


def stacked_problem(qp: ReflexQP, q: np.ndarray) -> tuple[np.ndarray, ...]:
    """P, c, G and the bounds at q as the evaluate-and-concatenate assembly forms them."""
    kinematics = qp.kinematics
    kinematics.update(q)
    nv = kinematics.nv
    residuals = [task.compute_residual(kinematics) for task in qp.tasks]
    A = np.concatenate([r.A for r in residuals])
    b = np.concatenate([r.b for r in residuals])
    constraints = [limit.compute_constraint(kinematics) for limit in qp.limits]
    boxes = [c for c in constraints if c.G is None]
    rows = [c for c in constraints if c.G is not None]
    lower, upper = boxes[0].lower, boxes[0].upper
    for box in boxes[1:]:
        lower_next = np.minimum(np.maximum(box.lower, lower), upper)
        upper = np.maximum(np.minimum(box.upper, upper), lower_next)
        lower = lower_next
    n = nv + 1  # one shared slack for the soft collision rows
    P, c = np.zeros((n, n)), np.zeros(n)
    P[:nv, :nv], c[:nv] = 2.0 * (A.T @ A), -2.0 * (b @ A)
    P[nv, nv] = c[nv] = qp.slack_weight
    G = np.hstack((np.vstack([r.G for r in rows]), np.ones((sum(len(r.lower) for r in rows), 1))))
    row_lower = np.concatenate([r.lower for r in rows])
    row_upper = np.concatenate([r.upper for r in rows])
    return P, c, G, row_lower, row_upper, np.append(lower, 0.0), np.append(upper, np.inf)


def problem_bytes(arrays: tuple[np.ndarray, ...]) -> list[bytes]:
    return [np.ascontiguousarray(a).tobytes() for a in arrays]


def built_bytes(qp: ReflexQP, q: np.ndarray) -> list[bytes]:
    p = qp.build(q)
    return problem_bytes((p.P, p.c, p.G, p.row_lower, p.row_upper, p.x_lower, p.x_upper))


def qp_pair(hand: ArmHand, angular_weight: float, palm: bool) -> tuple[ReflexQP, ReflexQP]:
    """The controller's (or, with ``palm``, the reach's) task set, built twice: in place, and
    with every task and limit evaluated (the general path), on separate kinematics."""
    model = build_controller_model(hand)
    robot = RobotInfo.from_model(model, hand)
    pairs = collision_pairs(hand)

    def tasks() -> list[Task]:
        tips = hand.fingertips
        angular = ["palm_site"] if palm else tips
        return [
            *(LinearVelocityTask(tip) for tip in tips),
            *(AngularVelocityTask(site, weight=angular_weight) for site in angular),
            PostureTask(1e-3 if palm else 1e-6),
        ]

    def build(wrap_task, wrap_limit) -> ReflexQP:
        kinematics = MujocoKinematics(model, hand.joints)
        limits = default_limits(robot, collision_pairs=pairs)
        return ReflexQP(kinematics, [wrap_task(t) for t in tasks()],
                        [wrap_limit(lim) for lim in limits])  # fmt: skip

    return build(lambda t: t, lambda lim: lim), build(EvaluatedTask, EvaluatedLimit)


def set_targets(qp: ReflexQP, rng: np.random.Generator) -> None:
    for task in qp.tasks:
        inner = getattr(task, "inner", task)
        if isinstance(inner, LinearVelocityTask | AngularVelocityTask):
            inner.set_target(rng.uniform(-0.2, 0.2, 3))


@pytest.mark.parametrize("hand", [TWO_FINGER, THREE_FINGER], ids=["two", "three"])
@pytest.mark.parametrize(("angular_weight", "palm"), [(0.0, False), (1.0, False), (0.37, True)])
def test_in_place_problem_is_bit_identical_to_the_general_path(
    hand: ArmHand, angular_weight: float, palm: bool
) -> None:
    in_place, evaluated = qp_pair(hand, angular_weight, palm)
    nv = in_place.kinematics.nv
    q0 = np.concatenate((Q_PALM_DOWN[:7], np.zeros(nv - 7)))
    rng = np.random.default_rng(7)
    for _ in range(25):
        q = q0 + rng.normal(0.0, 0.3, nv)
        seed = int(rng.integers(1 << 30))
        set_targets(in_place, np.random.default_rng(seed))
        set_targets(evaluated, np.random.default_rng(seed))
        reference = problem_bytes(stacked_problem(evaluated, q))
        assert built_bytes(in_place, q) == reference
        assert built_bytes(evaluated, q) == reference
        a, b = in_place.solve(q), evaluated.solve(q)
        assert a.status == b.status and a.qdot.tobytes() == b.qdot.tobytes()


def test_touching_pairs_take_the_centre_line_on_both_witness_points(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """With every witness gap counted as touching (the floor raised to 10 m), each pair's
    gradient is n . (J(p2) - J(p1)) with n the line between the geom centres over the floor,
    on both witness points (mj_jac there)."""
    model = build_controller_model()
    kinematics = MujocoKinematics(model)
    pairs = collision_pairs(TWO_FINGER)
    monkeypatch.setattr(mujoco_backend, "_MIN_WITNESS_GAP", 10.0)
    kinematics.update(Q_PALM_DOWN + 0.1)
    distance, jacobian = kinematics.distances(pairs)
    data = kinematics._data
    for (name1, name2), row, d in zip(pairs, jacobian, distance, strict=True):
        g1, g2 = model.geom(name1).id, model.geom(name2).id
        fromto = np.zeros(6)
        assert mujoco.mj_geomDistance(model, data, g1, g2, 10.0, fromto) == d
        centre_gap = data.geom_xpos[g2] - data.geom_xpos[g1]
        normal = centre_gap / max(np.linalg.norm(centre_gap), 10.0)
        rates = []
        for point, geom in ((fromto[3:], g2), (fromto[:3], g1)):
            jacp = np.zeros((3, model.nv))
            mujoco.mj_jac(model, data, jacp, None, point, model.geom_bodyid[geom])
            rates.append(normal @ jacp)
        np.testing.assert_allclose(row, rates[0] - rates[1], atol=1e-12)


def test_a_copied_controller_tracks_bit_for_bit_as_the_original() -> None:
    """Pickled and deep-copied controllers (their witness buffers and shared targets rebuilt)
    give the original's joint velocities, step after step."""
    controller = FingertipController(build_controller_model())
    rng = np.random.default_rng(3)
    controller.track(Q_PALM_DOWN, rng.uniform(-0.1, 0.1, (2, 3)))
    copies = [copy.deepcopy(controller), pickle.loads(pickle.dumps(controller))]
    for _ in range(5):
        q = Q_PALM_DOWN + rng.normal(0.0, 0.1, 15)
        linear, angular = rng.uniform(-0.1, 0.1, (2, 3)), rng.uniform(-1.0, 1.0, (2, 3))
        expected = controller.track(q, linear, angular, (1.0, 0.0)).qdot.tobytes()
        for other in copies:
            assert other.track(q, linear, angular, (1.0, 0.0)).qdot.tobytes() == expected
    for other in copies:
        for task, original in zip(other.linear_tasks, controller.linear_tasks, strict=True):
            np.testing.assert_array_equal(task.target_world, original.target_world)
