"""The reach of eq. (9): the fingertip centre converges in closed loop, the hand keeps its shape."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from reflex_envs.control import (
    MujocoKinematics,
    Reach,
    default_limits,
    reach_velocity,
    rotation_error_world,
)
from reflex_envs.sim.robot import RobotInfo
from reflex_envs.sim.scene import build_controller_model

Q_PALM_DOWN = np.concatenate(([0.223, 0.508, 2.814, -1.727, 0.198, -0.931, 2.955], np.zeros(8)))
DT = 0.005


def test_reach_velocity_is_eq9_with_gain_and_cap() -> None:
    centre = np.array([0.4, 0.0, 0.1])
    near = reach_velocity(centre + [0.01, 0.0, -0.02], centre, gain=3.0, max_speed=0.3)
    np.testing.assert_allclose(near, [0.03, 0.0, -0.06])
    far = reach_velocity(centre + [1.0, 2.0, 0.0], centre, gain=3.0, max_speed=0.3)
    assert np.linalg.norm(far) == pytest.approx(0.3)
    np.testing.assert_allclose(far / np.linalg.norm(far), np.array([1.0, 2.0, 0.0]) / np.sqrt(5))


def test_rotation_error_is_the_world_rotation_vector() -> None:
    quat, rotation = np.zeros(4), np.zeros(9)
    mujoco.mju_axisAngle2Quat(quat, np.array([0.0, 0.0, 1.0]), 0.2)
    mujoco.mju_quat2Mat(rotation, quat)
    base = np.diag([1.0, -1.0, -1.0])  # palm-down-like
    target = rotation.reshape(3, 3) @ base
    np.testing.assert_allclose(rotation_error_world(target, base), [0.0, 0.0, 0.2], atol=1e-12)


def test_reach_converges_keeping_finger_separation_and_palm_orientation() -> None:
    model = build_controller_model()
    kinematics = MujocoKinematics(model)
    reach = Reach(kinematics, default_limits(RobotInfo.from_model(model)))
    q = Q_PALM_DOWN.copy()
    kinematics.update(q)
    palm_rotation = kinematics.site_rotation("palm_site")
    separation = np.linalg.norm(
        kinematics.site_position("fingertip1") - kinematics.site_position("fingertip2")
    )
    target = reach.fingertip_centre(q) + np.array([0.08, -0.10, 0.05])
    errors = []
    for _ in range(500):  # 2.5 s at 200 Hz
        result = reach.step(q, target, palm_rotation)
        assert result.success
        q = q + result.qdot * DT
        errors.append(np.linalg.norm(reach.fingertip_centre(q) - target))
        kinematics.update(q)
        tip_gap = kinematics.site_position("fingertip1") - kinematics.site_position("fingertip2")
        assert abs(np.linalg.norm(tip_gap) - separation) < 1e-3
        turned = rotation_error_world(palm_rotation, kinematics.site_rotation("palm_site"))
        assert np.linalg.norm(turned) < 0.02
    assert errors[0] > 0.1
    assert errors[-1] < 1e-3
    assert np.all(np.diff(errors) < 1e-9)  # monotone approach


def test_reach_needs_two_fingertips() -> None:
    model = build_controller_model()
    limits = default_limits(RobotInfo.from_model(model))
    with pytest.raises(ValueError, match="two or more fingertip sites"):
        Reach(MujocoKinematics(model), limits, fingertips=("fingertip1",))
