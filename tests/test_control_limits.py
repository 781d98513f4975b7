"""QP limits: the rows and boxes of eq. (6), and their validation."""

from __future__ import annotations

import numpy as np
import pytest

from reflex_envs.control import (
    DEFAULT_COLLISION_PAIRS,
    CollisionLimit,
    JointPositionLimit,
    JointVelocityLimit,
    MujocoKinematics,
    PostureTask,
    ReflexQP,
    default_limits,
)
from reflex_envs.sim.robot import FINGERTIPS, RobotInfo
from reflex_envs.sim.scene import build_controller_model

Q_PALM_DOWN = np.concatenate(([0.223, 0.508, 2.814, -1.727, 0.198, -0.931, 2.955], np.zeros(8)))


@pytest.fixture(scope="module")
def robot() -> RobotInfo:
    return RobotInfo.from_model(build_controller_model())


@pytest.fixture(scope="module")
def kinematics() -> MujocoKinematics:
    return MujocoKinematics(build_controller_model())


def test_position_limit_is_the_horizon_box(kinematics: MujocoKinematics, robot: RobotInfo) -> None:
    kinematics.update(Q_PALM_DOWN)
    G, lower, upper, soft = JointPositionLimit.from_robot(robot, 0.1).compute_constraint(kinematics)
    assert G is None and not soft
    np.testing.assert_allclose(lower, (robot.q_min - Q_PALM_DOWN) / 0.1)
    np.testing.assert_allclose(upper, (robot.q_max - Q_PALM_DOWN) / 0.1)


def test_velocity_limit_is_the_robot_box(kinematics: MujocoKinematics, robot: RobotInfo) -> None:
    G, lower, upper, _ = JointVelocityLimit.from_robot(robot).compute_constraint(kinematics)
    assert G is None
    np.testing.assert_array_equal(upper, robot.v_max)
    np.testing.assert_array_equal(lower, -robot.v_max)


def test_collision_rows_are_the_linearised_horizon_constraint(
    kinematics: MujocoKinematics,
) -> None:
    kinematics.update(Q_PALM_DOWN)
    limit = CollisionLimit(horizon=0.04, min_distance=0.002)
    G, lower, upper, soft = limit.compute_constraint(kinematics)
    distance, jacobian = kinematics.distances(DEFAULT_COLLISION_PAIRS)
    np.testing.assert_array_equal(G, jacobian)
    np.testing.assert_allclose(lower, (0.002 - distance) / 0.04)
    assert np.all(upper == np.inf) and soft


def test_default_pairs_cover_the_hand_arm_and_table(robot: RobotInfo) -> None:
    pairs = set(DEFAULT_COLLISION_PAIRS)
    assert len(pairs) == len(DEFAULT_COLLISION_PAIRS) == 18
    assert tuple(FINGERTIPS) in pairs
    assert {("fingertip1", "palm_geom"), ("palm_geom", "table"), ("link4_geom", "table")} <= pairs
    assert ("link3_geom", "table") not in pairs
    limits = default_limits(robot)
    assert [type(limit) for limit in limits] == [
        JointVelocityLimit,
        JointPositionLimit,
        CollisionLimit,
    ]


@pytest.mark.parametrize("offset", [0.0, 0.01, 0.3, 5.0])
def test_boxes_never_cross_even_outside_the_joint_range(
    kinematics: MujocoKinematics, robot: RobotInfo, offset: float
) -> None:
    """Position-derived bounds are clipped into the velocity bounds: lower <= upper always."""
    qp = ReflexQP(kinematics, [PostureTask()], default_limits(robot, horizon=0.05))
    q = Q_PALM_DOWN.copy()
    q[3] = robot.q_max[3] + offset
    q[9] = robot.q_min[9] - offset
    problem = qp.build(q)
    lower, upper = problem.x_lower[:15], problem.x_upper[:15]
    assert np.all(lower <= upper)
    assert np.all(lower >= -robot.v_max) and np.all(upper <= robot.v_max)
    assert upper[3] == pytest.approx(max(-offset / 0.05, -robot.v_max[3]))
    assert lower[9] == pytest.approx(min(offset / 0.05, robot.v_max[9]))


def test_bad_limit_configuration_raises(robot: RobotInfo) -> None:
    with pytest.raises(ValueError, match="horizon"):
        JointPositionLimit.from_robot(robot, 0.0)
    with pytest.raises(ValueError, match="q_min < q_max"):
        JointPositionLimit(robot.q_max, robot.q_min, 0.05)
    with pytest.raises(ValueError, match="v_min < 0 < v_max"):
        JointVelocityLimit(np.zeros(15))
    with pytest.raises(ValueError, match="min_distance"):
        CollisionLimit(min_distance=-0.001)
    with pytest.raises(ValueError, match="at least one"):
        CollisionLimit(pairs=())
    with pytest.raises(ValueError, match="paired with itself"):
        CollisionLimit(pairs=[("table", "table")])
