"""The lift test's phases and regulated grip, and the disturbances after its hold."""

from __future__ import annotations

import copy
import inspect
from collections import Counter

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import reflex_envs  # noqa: F401  (registers the environments)
from reflex_envs.envs.disturbance import ShakeScript, WrenchRamp
from reflex_envs.envs.grasp_config import GraspTaskConfig
from reflex_envs.envs.lift_test import LiftTest, lift_phases
from reflex_envs.sensors import ideal_reading
from reflex_envs.sim.objects import OBJECT_JOINT
from tests.test_grasp_regimes import close_then_lift

DT = 0.005


def test_default_phases_are_exact_whole_steps() -> None:
    c = GraspTaskConfig()
    assert lift_phases(c, DT, "none") == (("squeeze", 50), ("raise", 200), ("hold", 200))
    assert lift_phases(c, DT, "shake")[3:] == (("shake", 400), ("settle", 50))
    assert lift_phases(c, DT, "wrench")[3:] == (("twist", 200), ("release", 20), ("pull", 200))
    test = LiftTest(c, DT, "none")
    seen = Counter()
    tips = np.array([[0.0, 0.03, 0.1], [0.0, -0.03, 0.1]])
    while not test.done:
        seen[test.phase()] += 1
        test.fingertip_twists(tips, np.zeros(2))
    assert seen == {"squeeze": 50, "raise": 200, "hold": 200}


def test_phase_times_must_be_whole_control_steps() -> None:
    with pytest.raises(ValueError, match="hold_time must be a positive multiple"):
        lift_phases(GraspTaskConfig(hold_time=1.0025), DT, "none")


def test_grip_closes_without_contact_and_backs_off_above_the_grip_force() -> None:
    c = GraspTaskConfig()
    tips = np.array([[0.0, 0.03, 0.1], [0.0, -0.03, 0.1]])
    linear, *_ = LiftTest(c, DT).fingertip_twists(tips, np.array([0.0, 2.0 * c.lift_grip_force]))
    assert linear[0, 1] == pytest.approx(-c.squeeze_speed)  # toward fingertip 2, full speed
    assert linear[1, 1] < 0.0  # pressed too hard: fingertip 2 backs away from fingertip 1


def episode_phases(env: gym.Env, seed: int) -> tuple[Counter, dict, list[float]]:
    """Steps per lift phase, the final info, and the true mean normal force in the hold [N]."""
    u = env.unwrapped
    obs, _ = env.reset(seed=seed)
    phases, hold_force = Counter(), []
    while True:
        obs, _, terminated, truncated, info = env.step(close_then_lift(obs))
        if info["lift_phase"]:
            phases[info["lift_phase"]] += 1
        if info["lift_phase"] == "hold":
            hold_force.append(float(ideal_reading(u.model, u.data, u.robot).normal_force.mean()))
        if terminated or truncated:
            return phases, info, hold_force


def test_env_runs_the_phases_exactly_and_regulates_the_grip() -> None:
    env = gym.make("ReflexEnvs/GraspCylinder-v0", disturbance="shake")
    phases, info, hold_force = episode_phases(env, seed=2)
    assert info["is_success"] and info["disturbance_survived"] is True
    assert phases == {"squeeze": 50, "raise": 200, "hold": 200, "shake": 400, "settle": 50}
    grip = GraspTaskConfig().lift_grip_force
    assert np.median(hold_force) == pytest.approx(grip, abs=0.5)  # not an arbitrary squeeze
    assert 0.0 <= info["hold_slip_mm"] < 2.0


def test_a_good_grasp_resists_more_than_a_bad_one() -> None:
    """A centred antipodal box grasp (perfect pre-grasp) against one closed on a box rotated
    by 38 deg: the same wrench ramps, ordered resisted force and torque."""
    resisted = {}
    for error in (0.0, 1.0):
        env = gym.make("ReflexEnvs/GraspBox-v0", tactile_noise="none", pregrasp_error=error,
                       disturbance="wrench", sizes=(2,))  # fmt: skip
        _, info, _ = episode_phases(env, seed=0)
        assert info["is_success"]
        resisted[error] = (info["grasp_angle_at_lift_deg"], info["resisted_force_n"],
                           info["resisted_torque_nm"])  # fmt: skip
    (good_angle, good_f, good_t), (bad_angle, bad_f, bad_t) = resisted[0.0], resisted[1.0]
    assert good_angle < 5.0 < 30.0 < bad_angle
    assert good_f > 5.0 > bad_f and good_t > bad_t > 0.0


def test_disturbance_scripts_take_no_object_state() -> None:
    for method in (ShakeScript.twist, WrenchRamp.wrench):
        assert set(inspect.signature(method).parameters) <= {"self", "k", "phase", "fingertip_pos"}


@pytest.mark.parametrize(("disturbance", "phase"), [("shake", "shake"), ("wrench", "twist"),
                                                    ("wrench", "pull")])  # fmt: skip
def test_lift_commands_are_blind_to_the_object(disturbance: str, phase: str) -> None:
    """Mid-disturbance, moving and turning the object leaves the commanded joint velocities
    and the external wrench unchanged: the script acts on proprioception and touch only."""
    env = gym.make("ReflexEnvs/GraspBox-v0", tactile_noise="none", pregrasp_error=0.0,
                   disturbance=disturbance)  # fmt: skip
    u = env.unwrapped
    obs, _ = env.reset(seed=0)
    while u._lift is None or u._lift.test.phase() != phase or u._lift.test.phase_step() < 10:
        obs, *_ = env.step(close_then_lift(obs))
    saved = copy.deepcopy(u._lift)
    qdot, wrench = u._lift_command(), u.data.xfrc_applied.copy()
    u._lift = saved
    adr = u.model.joint(OBJECT_JOINT).qposadr[0]
    u.data.qpos[adr : adr + 3] += [0.05, -0.03, 0.2]
    u.data.qpos[adr + 3 : adr + 7] = [0.0, 1.0, 0.0, 0.0]
    mujoco.mj_forward(u.model, u.data)
    np.testing.assert_array_equal(u._lift_command(), qdot)
    np.testing.assert_array_equal(u.data.xfrc_applied, wrench)
    assert np.any(wrench != 0.0) == (phase != "shake")
