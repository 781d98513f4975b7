"""QP tasks: Jacobians against finite differences, (H, c) against their least-squares form."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from reflex_envs.control import (
    AngularVelocityTask,
    LinearVelocityTask,
    MujocoKinematics,
    PostureTask,
)
from reflex_envs.sim.scene import build_controller_model

Q_PALM_DOWN = np.concatenate(([0.223, 0.508, 2.814, -1.727, 0.198, -0.931, 2.955], np.zeros(8)))
STEP = 1e-6


@pytest.fixture(scope="module")
def kinematics() -> MujocoKinematics:
    kinematics = MujocoKinematics(build_controller_model())
    q = Q_PALM_DOWN + np.random.default_rng(3).uniform(-0.2, 0.2, Q_PALM_DOWN.size)
    kinematics.update(q)
    return kinematics


def rotation_vector(rotation: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rotation.ravel())
    vector = np.zeros(3)
    mujoco.mju_quat2Vel(vector, quat, 1.0)
    return vector


def site_motion(kinematics: MujocoKinematics, site: str, dq: np.ndarray, angular: bool):
    """Change of the site's position (or rotation vector, world frame) over q -> q + dq."""
    q = kinematics.q
    kinematics.update(q - dq)
    x0, r0 = kinematics.site_position(site), kinematics.site_rotation(site)
    kinematics.update(q + dq)
    x1, r1 = kinematics.site_position(site), kinematics.site_rotation(site)
    kinematics.update(q)
    return rotation_vector(r1 @ r0.T) if angular else x1 - x0


@pytest.mark.parametrize("task_class", [LinearVelocityTask, AngularVelocityTask])
@pytest.mark.parametrize("site", ["fingertip1", "fingertip2", "palm_site"])
def test_task_jacobian_matches_finite_differences(
    kinematics: MujocoKinematics, task_class: type, site: str
) -> None:
    task = task_class(site)
    angular = task_class is AngularVelocityTask
    expected = np.column_stack(
        [
            site_motion(kinematics, site, STEP * np.eye(kinematics.nv)[j], angular) / (2 * STEP)
            for j in range(kinematics.nv)
        ]
    )
    np.testing.assert_allclose(task.compute_jacobian(kinematics), expected, atol=1e-8)


def test_velocity_task_objective_is_its_weighted_least_squares(
    kinematics: MujocoKinematics,
) -> None:
    task = LinearVelocityTask("fingertip1", weight=2.5)
    target = np.array([0.1, -0.2, 0.05])
    task.set_target(target)
    jacobian = task.compute_jacobian(kinematics)
    H, c = task.compute_objective(kinematics)
    np.testing.assert_allclose(H, 5.0 * jacobian.T @ jacobian, atol=1e-12)
    np.testing.assert_allclose(c, -5.0 * jacobian.T @ target, atol=1e-12)
    qdot = np.random.default_rng(0).normal(size=kinematics.nv)
    cost = 2.5 * np.sum((jacobian @ qdot - target) ** 2)
    constant = 2.5 * target @ target
    assert task.compute_objective(kinematics).value(qdot) == pytest.approx(cost - constant)



def test_unit_weight_residual_is_the_jacobian_and_a_copy_of_the_target(
    kinematics: MujocoKinematics,
) -> None:
    task = LinearVelocityTask("fingertip1", weight=1.0)
    task.set_target(np.array([0.1, -0.2, 0.05]))
    A, b = task.compute_residual(kinematics)
    np.testing.assert_array_equal(A, task.compute_jacobian(kinematics))
    np.testing.assert_array_equal(b, [0.1, -0.2, 0.05])
    task.set_target(np.zeros(3))  # the residual keeps its own target
    np.testing.assert_array_equal(b, [0.1, -0.2, 0.05])
    task.weight = 4.0
    A4, b4 = task.compute_residual(kinematics)
    np.testing.assert_array_equal(A4, 2.0 * A)

def test_switched_off_task_contributes_nothing(kinematics: MujocoKinematics) -> None:
    task = AngularVelocityTask("fingertip2", weight=0.0)
    task.set_target(np.ones(3))
    A, b = task.compute_residual(kinematics)
    assert A.shape == (0, kinematics.nv) and b.shape == (0,)
    H, c = task.compute_objective(kinematics)
    assert not H.any() and not c.any()
    task.weight = 1.0
    assert task.compute_residual(kinematics).A.shape == (3, kinematics.nv)


def test_posture_task_minimiser_drifts_toward_the_posture(kinematics: MujocoKinematics) -> None:
    posture = kinematics.q + np.linspace(-0.2, 0.2, kinematics.nv)
    task = PostureTask(weight=np.linspace(1.0, 2.0, kinematics.nv), posture=posture, gain=3.0)
    H, c = task.compute_objective(kinematics)
    np.testing.assert_allclose(np.linalg.solve(H, -c), 3.0 * (posture - kinematics.q))
    task.set_posture(None)
    H, c = task.compute_objective(kinematics)
    np.testing.assert_allclose(H, np.diag(2.0 * np.linspace(1.0, 2.0, kinematics.nv)))
    assert not c.any()


def test_bad_task_configuration_raises(kinematics: MujocoKinematics) -> None:
    with pytest.raises(ValueError, match="weight"):
        LinearVelocityTask("fingertip1", weight=-1.0)
    task = LinearVelocityTask("fingertip1")
    with pytest.raises(ValueError, match="weight"):
        task.weight = np.nan
    with pytest.raises(ValueError, match="3 finite numbers"):
        task.set_target(np.array([0.0, np.nan, 0.0]))
    with pytest.raises(ValueError, match="3 finite numbers"):
        task.set_target(np.zeros(6))
    with pytest.raises(ValueError, match="valid site names"):
        LinearVelocityTask("thumb").compute_residual(kinematics)
    with pytest.raises(ValueError, match="> 0"):
        PostureTask(weight=0.0)
    with pytest.raises(ValueError, match="need 1 or 15"):
        PostureTask(weight=np.ones(4)).compute_residual(kinematics)
