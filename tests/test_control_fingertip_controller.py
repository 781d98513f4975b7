"""FingertipController: the env-facing bundle of the eq. (6) QP and the eq. (9) reach."""

from __future__ import annotations

import numpy as np
import pytest

from reflex_envs.control import FingertipController
from reflex_envs.sim.robot import JOINTS
from reflex_envs.sim.scene import build_controller_model

Q_PALM_DOWN = np.concatenate(([0.223, 0.508, 2.814, -1.727, 0.198, -0.931, 2.955], np.zeros(8)))


@pytest.fixture(scope="module")
def controller() -> FingertipController:
    return FingertipController(build_controller_model())


def test_track_follows_feasible_fingertip_twists(controller: FingertipController) -> None:
    kinematics = controller.kinematics
    kinematics.update(Q_PALM_DOWN)
    qdot0 = np.random.default_rng(2).uniform(-0.1, 0.1, len(JOINTS))
    jacobians = [kinematics.site_jacobian(tip) for tip in ("fingertip1", "fingertip2")]
    linear = np.array([j[:3] @ qdot0 for j in jacobians])
    angular = np.array([j[3:] @ qdot0 for j in jacobians])
    result = controller.track(Q_PALM_DOWN, linear, angular, angular_weights=(1.0, 0.0))
    assert result.success
    np.testing.assert_allclose(jacobians[0] @ result.qdot, [*linear[0], *angular[0]], atol=5e-6)
    np.testing.assert_allclose(jacobians[1][:3] @ result.qdot, linear[1], atol=5e-6)
    assert controller.robot.nq == len(JOINTS) and controller.model.nv == len(JOINTS)



def test_track_without_angular_velocities_tracks_zero_rotation(
    controller: FingertipController,
) -> None:
    """None clears the angular targets of an earlier call: with weight 1 the fingertip's
    rotation is held, not the earlier twist repeated."""
    kinematics = controller.kinematics
    kinematics.update(Q_PALM_DOWN)
    linear = np.array([[0.02, 0.0, 0.0], [0.02, 0.0, 0.0]])
    controller.track(Q_PALM_DOWN, linear, np.full((2, 3), 0.3), angular_weights=(1.0, 1.0))
    for weights in ((0.0, 0.0), (1.0, 1.0)):
        result = controller.track(Q_PALM_DOWN, linear, None, angular_weights=weights)
        assert result.success
        for task in controller.angular_tasks:
            np.testing.assert_array_equal(task.target_world, np.zeros(3))
    jacobian = kinematics.site_jacobian("fingertip1")
    np.testing.assert_allclose(jacobian[3:] @ result.qdot, np.zeros(3), atol=1e-4)

def test_reach_step_moves_the_fingertip_centre_toward_the_target(
    controller: FingertipController,
) -> None:
    centre = controller.reach.fingertip_centre(Q_PALM_DOWN)
    target = centre + np.array([0.0, 0.05, 0.0])
    result = controller.reach_step(Q_PALM_DOWN, target)
    assert result.success
    kinematics = controller.kinematics
    kinematics.update(Q_PALM_DOWN)
    velocity = sum(
        kinematics.site_jacobian(t)[:3] @ result.qdot for t in ("fingertip1", "fingertip2")
    )
    np.testing.assert_allclose(velocity / 2, [0.0, 0.15, 0.0], atol=1e-3)


def test_track_rejects_badly_shaped_velocities(controller: FingertipController) -> None:
    with pytest.raises(ValueError, match=r"\(2, 3\)"):
        controller.track(Q_PALM_DOWN, np.zeros(3))
