"""The joint-space QP of eq. (6): tracking, limits in closed loop, and holding on failure."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from reflex_envs.control import (
    PIQP,
    SOLVED,
    AngularVelocityTask,
    CollisionLimit,
    Kinematics,
    LinearVelocityTask,
    MujocoKinematics,
    PinocchioKinematics,
    PostureTask,
    ReflexQP,
    default_limits,
)
from reflex_envs.sim.robot import RobotInfo
from reflex_envs.sim.scene import build_controller_model

Q_PALM_DOWN = np.concatenate(([0.223, 0.508, 2.814, -1.727, 0.198, -0.931, 2.955], np.zeros(8)))
"""Palm pointing down at about (0.45, 0, 0.30), fingertips ~5 cm above the table."""
DT = 0.005
"""Control period [s] (200 Hz)."""
HORIZON = 0.05
MIN_DISTANCE = 0.003


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return build_controller_model()


@pytest.fixture(scope="module")
def robot(model: mujoco.MjModel) -> RobotInfo:
    return RobotInfo.from_model(model)


@pytest.fixture
def kinematics(model: mujoco.MjModel) -> MujocoKinematics:
    return MujocoKinematics(model)


def fingertip_qp(kinematics: Kinematics, robot: RobotInfo, **kwargs) -> ReflexQP:
    """Both fingertips' linear and angular velocity tasks, damping, the default limits."""
    tasks = [
        LinearVelocityTask("fingertip1"),
        LinearVelocityTask("fingertip2"),
        AngularVelocityTask("fingertip1", weight=0.0),
        AngularVelocityTask("fingertip2", weight=0.0),
        PostureTask(),
    ]
    limits = kwargs.pop("limits", None) or default_limits(
        robot, horizon=HORIZON, min_distance=MIN_DISTANCE
    )
    return ReflexQP(kinematics, tasks, limits, **kwargs)


def distance(kinematics: Kinematics, q: np.ndarray, pair: tuple[str, str]) -> float:
    kinematics.update(q)
    return float(kinematics.distances([pair]).distance[0])


def test_problem_is_built_in_velocity_units_with_one_slack(
    kinematics: MujocoKinematics, robot: RobotInfo
) -> None:
    qp = fingertip_qp(kinematics, robot)
    problem = qp.build(Q_PALM_DOWN)
    assert problem.nv == 15 and problem.n_slack == 1
    assert problem.P.shape == (16, 16) and problem.G.shape == (18, 16)
    np.testing.assert_array_equal(problem.G[:, 15], np.ones(18))
    assert problem.P[15, 15] == problem.c[15] == qp.slack_weight
    np.testing.assert_allclose(problem.P, problem.P.T)
    assert np.linalg.eigvalsh(problem.P[:15, :15]).min() > 0.0  # strictly convex
    assert problem.x_lower[15] == 0.0 and problem.x_upper[15] == np.inf
    np.testing.assert_array_equal(problem.x_upper[:15], robot.v_max)  # far from any limit


def test_feasible_fingertip_twist_is_tracked_exactly(
    kinematics: MujocoKinematics, robot: RobotInfo
) -> None:
    qp = fingertip_qp(kinematics, robot)
    linear1, linear2, angular1, _, _ = qp.tasks
    angular1.weight = 1.0  # fingertip 1: full twist; fingertip 2: linear velocity
    rng = np.random.default_rng(11)
    kinematics.update(Q_PALM_DOWN)
    for _ in range(3):
        qdot0 = rng.uniform(-0.2, 0.2, 15)
        for task in (linear1, linear2, angular1):
            task.set_target(task.compute_jacobian(kinematics) @ qdot0)
        result = qp.solve(Q_PALM_DOWN)
        assert result.success and result.slack == 0.0
        for task in (linear1, linear2, angular1):
            achieved = task.compute_jacobian(kinematics) @ result.qdot
            np.testing.assert_allclose(achieved, task.target_world, atol=5e-6)


def test_solution_respects_velocity_and_position_boxes(
    kinematics: MujocoKinematics, robot: RobotInfo
) -> None:
    qp = fingertip_qp(kinematics, robot)
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = Q_PALM_DOWN + rng.uniform(-0.3, 0.3, 15)
        for task in qp.tasks[:2]:
            task.set_target(rng.normal(scale=3.0, size=3))  # far beyond what the joints allow
        result = qp.solve(q)
        assert result.success
        assert np.all(np.abs(result.qdot) <= robot.v_max + 1e-7)
        assert np.any(np.abs(result.qdot) > 0.9 * robot.v_max)  # the box is active
        future = q + result.qdot * HORIZON
        assert np.all(future <= robot.q_max + 1e-7) and np.all(future >= robot.q_min - 1e-7)


def test_joint_limit_is_approached_but_never_crossed(
    kinematics: MujocoKinematics, robot: RobotInfo
) -> None:
    joint = 3
    posture = Q_PALM_DOWN.copy()
    posture[joint] = robot.q_max[joint] + 1.0  # pulls joint 4 past its upper limit
    qp = ReflexQP(
        kinematics,
        [PostureTask(weight=1.0, posture=posture, gain=20.0)],
        default_limits(robot, horizon=HORIZON),
    )
    q = Q_PALM_DOWN.copy()
    q[joint] = robot.q_max[joint] - 0.01
    result = qp.solve(q)
    assert result.success
    assert result.qdot[joint] == pytest.approx(0.01 / HORIZON, abs=1e-6)
    for _ in range(100):
        result = qp.solve(q)
        q = q + result.qdot * DT
        assert q[joint] <= robot.q_max[joint] + 1e-9
    assert q[joint] > robot.q_max[joint] - 1e-4


def test_a_joint_outside_its_range_returns_at_the_velocity_limit(
    kinematics: MujocoKinematics, robot: RobotInfo
) -> None:
    joint = 3
    qp = ReflexQP(kinematics, [PostureTask()], default_limits(robot, horizon=HORIZON))
    q = Q_PALM_DOWN.copy()
    q[joint] = robot.q_max[joint] + 0.3  # far outside: (q_max - q) / H < -v_max
    result = qp.solve(q)
    assert result.success
    assert result.qdot[joint] == pytest.approx(-robot.v_max[joint], abs=1e-6)


def test_fingertip_driven_into_the_table_stays_above_it(
    kinematics: MujocoKinematics, robot: RobotInfo
) -> None:
    qp = fingertip_qp(kinematics, robot)
    qp.tasks[0].set_target(np.array([0.0, 0.0, -2.0]))  # 2 m/s straight down
    q = Q_PALM_DOWN.copy()
    start = distance(kinematics, q, ("fingertip1", "table"))
    closest = start
    for _ in range(200):  # 1 s at 200 Hz
        result = qp.solve(q)
        assert result.success
        q = q + result.qdot * DT
        closest = min(closest, distance(kinematics, q, ("fingertip1", "table")))
    assert start > 0.04
    assert closest >= MIN_DISTANCE - 0.001
    assert closest < MIN_DISTANCE + 0.001  # it did go down to the margin


def test_fingertips_driven_into_each_other_stay_apart(
    kinematics: MujocoKinematics, robot: RobotInfo
) -> None:
    qp = fingertip_qp(kinematics, robot)
    tip1, tip2 = qp.tasks[:2]
    q = Q_PALM_DOWN.copy()
    closest = distance(kinematics, q, ("fingertip1", "fingertip2"))
    for _ in range(200):
        kinematics.update(q)
        gap = kinematics.site_position("fingertip2") - kinematics.site_position("fingertip1")
        direction = gap / np.linalg.norm(gap)
        tip1.set_target(0.5 * direction)
        tip2.set_target(-0.5 * direction)
        result = qp.solve(q)
        assert result.success
        q = q + result.qdot * DT
        closest = min(closest, distance(kinematics, q, ("fingertip1", "fingertip2")))
    assert MIN_DISTANCE - 0.001 <= closest < MIN_DISTANCE + 0.001


def test_soft_rows_give_way_where_hard_ones_are_infeasible(
    kinematics: MujocoKinematics, robot: RobotInfo
) -> None:
    """A 20 cm margin within 5 ms: the fingertips would have to fly up at ~30 m/s."""

    def limits(soft: bool):
        velocity, position, _ = default_limits(robot)
        return [velocity, position, CollisionLimit(horizon=0.005, min_distance=0.2, soft=soft)]

    hard = fingertip_qp(kinematics, robot, limits=limits(soft=False)).solve(Q_PALM_DOWN)
    assert not hard.success and hard.status == "primal_infeasible"
    assert np.array_equal(hard.qdot, np.zeros(15))

    soft = fingertip_qp(kinematics, robot, limits=limits(soft=True)).solve(Q_PALM_DOWN)
    assert soft.success and soft.slack > 1.0
    assert np.all(np.isfinite(soft.qdot)) and np.all(np.abs(soft.qdot) <= robot.v_max + 1e-7)


def test_solver_failure_holds_with_zero_velocity(
    kinematics: MujocoKinematics, robot: RobotInfo
) -> None:
    qp = fingertip_qp(kinematics, robot, solver_settings={"max_iter": 1})
    qp.tasks[0].set_target(np.array([0.3, 0.0, -0.2]))
    result = qp.solve(Q_PALM_DOWN)
    assert result.status == "max_iter_reached" and not result.success
    assert np.array_equal(result.qdot, np.zeros(15))


def test_non_finite_configuration_holds_without_nan(
    kinematics: MujocoKinematics, robot: RobotInfo
) -> None:
    qp = fingertip_qp(kinematics, robot)
    q = Q_PALM_DOWN.copy()
    q[2] = np.nan
    result = qp.solve(q)
    assert result.status == "non_finite_input"
    assert np.array_equal(result.qdot, np.zeros(15))
    assert qp.solve(Q_PALM_DOWN).success  # and it recovers


@pytest.mark.parametrize("speed", [0.05, 1.0])
def test_qpsolvers_backend_and_pinocchio_backend_solve_the_same_problem(
    model: mujoco.MjModel, robot: RobotInfo, speed: float
) -> None:
    """Same optimum everywhere; the same velocity too while no box is active.

    With boxes active the damping alone picks the solution among near-equal ones, so solvers
    may differ there by their tolerances: compare the cost instead.
    """
    targets = speed * np.array([[0.3, -0.2, -1.0], [0.0, 0.6, 0.3]])
    solutions, costs = {}, {}
    for name, kinematics, solver in (
        ("piqp", MujocoKinematics(model), PIQP),
        ("daqp", MujocoKinematics(model), "daqp"),
        ("pinocchio", PinocchioKinematics(model), PIQP),
    ):
        qp = fingertip_qp(kinematics, robot, solver=solver)
        for task, target in zip(qp.tasks[:2], targets, strict=True):
            task.set_target(target)
        result = qp.solve(Q_PALM_DOWN)
        assert result.status == SOLVED, name
        problem = qp.build(Q_PALM_DOWN)
        x = np.append(result.qdot, result.slack)
        solutions[name] = result.qdot
        costs[name] = 0.5 * x @ problem.P @ x + problem.c @ x
    for name in ("daqp", "pinocchio"):
        assert costs[name] == pytest.approx(costs["piqp"], rel=1e-6, abs=1e-9)
    at_bounds = np.isclose(np.abs(solutions["piqp"]), robot.v_max).any()
    assert at_bounds == (speed > 0.5)
    if not at_bounds:
        for name in ("daqp", "pinocchio"):
            np.testing.assert_allclose(solutions[name], solutions["piqp"], atol=1e-5)


def test_bad_qp_configuration_raises(kinematics: MujocoKinematics, robot: RobotInfo) -> None:
    limits = default_limits(robot)
    with pytest.raises(ValueError, match="available: piqp"):
        ReflexQP(kinematics, [PostureTask()], limits, solver="osqpp")
    with pytest.raises(ValueError, match="valid: .*max_iter"):
        ReflexQP(kinematics, [PostureTask()], limits, solver_settings={"max_iters": 5})
    with pytest.raises(ValueError, match="valid site names"):
        ReflexQP(kinematics, [LinearVelocityTask("fingertip_3")], limits)
    with pytest.raises(ValueError, match="at least one task"):
        ReflexQP(kinematics, [], limits)
