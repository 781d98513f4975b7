"""ReflexPolicy: observation-only inputs, action format, mode logic, fields, closed loop, errors."""

from __future__ import annotations

import copy
import math

import gymnasium as gym
import numpy as np
import pytest

import reflex_envs  # noqa: F401
from policies import ReflexParams, ReflexPolicy
from policies.reflex.fields import cfgd_velocity, pgd_velocity, tangent_projection
from policies.reflex.modes import Mode, ModeDecision
from policies.reflex.policy import OBSERVATION_KEYS, adjusting_twists, quat_to_rotation
from reflex_envs.envs.grasp_interface import LIFT_INDEX
from reflex_envs.evaluation import run_episode
from reflex_envs.geometry import grasp_angles

RADIUS = 0.01  # fingertip sphere radius [m]


@pytest.fixture(scope="module")
def base_obs() -> dict[str, np.ndarray]:
    """A real pre-grasp observation (no contact) of GraspCylinder-v0."""
    env = gym.make("ReflexEnvs/GraspCylinder-v0", tactile_noise="none")
    obs, _ = env.reset(seed=0)
    env.close()
    return obs


@pytest.fixture(scope="module")
def shared_controller():
    return ReflexPolicy().controller


def make_policy(method: str, controller, **params) -> ReflexPolicy:
    return ReflexPolicy(method, ReflexParams(**params), controller=controller)


def touch(
    base: dict[str, np.ndarray],
    touching: tuple[bool, bool],
    tilt_deg: float | tuple[float, float] = 0.0,
    force: float = 1.0,
) -> dict[str, np.ndarray]:
    """``base`` with synthetic contacts: each touching fingertip senses ``force`` [N] at the
    point of its sphere facing the other fingertip, the normal turned by ``tilt_deg`` (one
    angle, or one per fingertip) about world z."""
    obs = {k: v.copy() for k, v in base.items() if k in OBSERVATION_KEYS}
    x = base["fingertip_pos"].astype(float)
    rot = quat_to_rotation(base["fingertip_quat"].astype(float))
    tilts = np.broadcast_to(np.radians(tilt_deg), (2,))
    for key in ("tactile_prob", "tactile_point", "tactile_force", "contact_point"):
        obs[key] = np.zeros_like(obs[key])
    obs["contact_normal"] = np.zeros_like(obs["contact_normal"])
    for i, j in ((0, 1), (1, 0)):
        if not touching[i]:
            continue
        toward = (x[j] - x[i]) / np.linalg.norm(x[j] - x[i])
        c, s = math.cos(tilts[i]), math.sin(tilts[i])
        n = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ toward
        local = rot[i].T @ n
        obs["tactile_prob"][i] = 1.0
        obs["tactile_point"][i] = RADIUS * local
        obs["tactile_force"][i] = -force * local
        obs["contact_point"][i] = x[i] + RADIUS * n
        obs["contact_normal"][i] = n
    return {k: v.astype(np.float32) for k, v in obs.items()}


def fingertip_velocity(policy: ReflexPolicy, obs: dict, action: np.ndarray) -> np.ndarray:
    """World fingertip velocities [m/s] (2, 3) that the action's joint velocities produce."""
    kin = policy.controller.kinematics
    kin.update(obs["qpos"].astype(float))
    qdot = action[:15].astype(float) * policy.controller.robot.v_max
    return np.stack([kin.site_jacobian(f"fingertip{i}")[:3] @ qdot for i in (1, 2)])


def cosine(a: np.ndarray, b: np.ndarray) -> float:
    return float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)))


def step_n(policy: ReflexPolicy, obs: dict, n: int) -> np.ndarray:
    for _ in range(n):
        action, _ = policy.predict(obs)
    return action


# ---------------------------------------------------------------- observation only, action format
def test_policy_acts_on_the_observation_alone_and_outputs_valid_actions(shared_controller) -> None:
    env = gym.make("ReflexEnvs/GraspCylinder-v0", tactile_noise="paper")
    policy = make_policy("cfgd", shared_controller)
    obs, _ = env.reset(seed=1)
    observations, actions, modes = [], [], set()
    for _ in range(150):
        plain = {k: np.array(obs[k]) for k in OBSERVATION_KEYS}  # no qvel, no info, no env
        frozen = copy.deepcopy(plain)
        action, state = policy.predict(plain)
        modes.update(d.mode for d in policy.last_decisions if d is not None)
        for k in plain:  # the observation is not modified
            np.testing.assert_array_equal(plain[k], frozen[k])
        assert state is None
        assert action.dtype == np.float32 and action.shape == (16,)
        assert np.all(np.abs(action) <= 1.0) and env.action_space.contains(action)
        observations.append(frozen)
        actions.append(action)
        obs, _, terminated, truncated, _ = env.step(action)
        assert not (terminated or truncated)
    env.close()
    assert Mode.ADJUSTING in modes or any(a[LIFT_INDEX] > 0 for a in actions)
    # A fresh policy fed deep copies of the same observation history acts identically.
    replay = make_policy("cfgd", shared_controller)
    for observation, action in zip(observations, actions, strict=True):
        np.testing.assert_array_equal(replay.predict(copy.deepcopy(observation))[0], action)


def test_missing_observation_entries_raise(shared_controller, base_obs) -> None:
    policy = make_policy("cfgd", shared_controller)
    with pytest.raises(ValueError, match="tactile_prob"):
        policy.predict({k: v for k, v in base_obs.items() if k != "tactile_prob"})


def test_batch_matches_single_and_episode_start_resets(shared_controller, base_obs) -> None:
    far, near = touch(base_obs, (False, False)), touch(base_obs, (True, True), tilt_deg=40.0)
    batch = {k: np.stack([far[k], near[k]]) for k in far}
    policy = make_policy("cfgd", shared_controller)
    for _ in range(3):
        actions, _ = policy.predict(batch)
    assert actions.shape == (2, 16) and actions.dtype == np.float32
    assert [d.mode for d in policy.last_decisions] == [Mode.CLOSING, Mode.ADJUSTING]
    single = make_policy("cfgd", shared_controller)
    np.testing.assert_allclose(step_n(single, near, 3), actions[1], atol=1e-6)
    policy.predict(batch, episode_start=np.array([False, True]))
    assert policy.last_decisions[1].mode is Mode.CLOSING  # reset, then one sample of contact


def test_a_mode_decision_is_built_by_its_documented_names_from_arrays() -> None:
    decision = ModeDecision(
        mode=Mode.CLOSING,
        touching=np.array([True, False]),
        touched=np.array([True, False]),
        points=np.arange(6.0).reshape(2, 3),
        normals=np.eye(3)[:2],
        sensed=np.array([False, False]),
        mean_angle=math.nan,
    )
    assert decision.touching_flags == (True, False) and decision.point_rows[1] == (3.0, 4.0, 5.0)
    assert decision.touching.dtype == bool and decision.touched.tolist() == [True, False]
    np.testing.assert_array_equal(decision.points, np.arange(6.0).reshape(2, 3))
    np.testing.assert_array_equal(decision.normals, np.eye(3)[:2])
    assert not decision.sensed.any() and math.isnan(decision.lift_angle)
    assert not isinstance(decision, tuple)


# ---------------------------------------------------------------- mode logic on synthetic input
def test_no_contact_closes_each_fingertip_toward_the_centroid(shared_controller, base_obs) -> None:
    policy = make_policy("cfgd", shared_controller)
    obs = touch(base_obs, (False, False))
    action = step_n(policy, obs, 1)
    assert policy.last_decisions[0].mode is Mode.CLOSING and action[LIFT_INDEX] < 0
    x = obs["fingertip_pos"].astype(float)
    v = fingertip_velocity(policy, obs, action)
    for i in range(2):
        assert cosine(v[i], x.mean(axis=0) - x[i]) > 0.99
        assert np.linalg.norm(v[i]) == pytest.approx(policy.params.closing_speed, rel=0.05)


def test_one_contact_closes_that_fingertip_along_its_normal(shared_controller, base_obs) -> None:
    policy = make_policy("cfgd", shared_controller)
    obs = touch(base_obs, (True, False), tilt_deg=25.0, force=0.3)
    action = step_n(policy, obs, policy.params.contact_steps)
    decision = policy.last_decisions[0]
    assert decision.mode is Mode.CLOSING and decision.touching.tolist() == [True, False]
    v = fingertip_velocity(policy, obs, action)
    assert cosine(v[0], obs["contact_normal"][0].astype(float)) > 0.99  # eq. (3) direction
    p = policy.params  # a touching fingertip closes until it holds squeeze_force
    speed = p.squeeze_gain * (p.squeeze_force - 0.3)
    assert np.linalg.norm(v[0]) == pytest.approx(speed, rel=0.05)
    pressed = touch(base_obs, (True, False), tilt_deg=25.0, force=3.0)
    assert cosine(fingertip_velocity(policy, pressed, step_n(policy, pressed, 1))[0], v[0]) < -0.99
    x = obs["fingertip_pos"].astype(float)
    assert cosine(v[1], x.mean(axis=0) - x[1]) > 0.99  # eq. (2) for the other one


@pytest.mark.parametrize("method, field", [("pgd", pgd_velocity), ("cfgd", cfgd_velocity)])
def test_two_contacts_at_a_large_angle_adjust_along_the_field(
    shared_controller, base_obs, method, field
) -> None:
    policy = make_policy(method, shared_controller)
    obs = touch(base_obs, (True, True), tilt_deg=(35.0, -10.0))
    step_n(policy, obs, policy.params.contact_steps)
    decision = policy.last_decisions[0]
    assert decision.mode is Mode.ADJUSTING
    assert np.degrees(decision.mean_angle) > 20.0
    linear, _, _ = adjusting_twists(
        decision,
        obs["fingertip_pos"].astype(float),
        quat_to_rotation(obs["fingertip_quat"].astype(float)),
        np.ones(2),
        policy.controller.robot.reference_local,
        RADIUS,
        field,
        policy.params,
    )
    points = obs["contact_point"].astype(float)
    normals = obs["contact_normal"].astype(float)
    tangential = tangent_projection(linear, normals)
    expected = field(points, normals, policy.params.adjust_speed)
    for i in range(2):
        assert cosine(tangential[i], expected[i]) > 0.999
    other = cfgd_velocity if field is pgd_velocity else pgd_velocity
    assert cosine(tangential.ravel(), other(points, normals, 1.0).ravel()) < 0.99


def test_lost_contact_returns_to_closing(shared_controller, base_obs) -> None:
    policy = make_policy("cfgd", shared_controller)
    step_n(policy, touch(base_obs, (True, True), tilt_deg=30.0), 3)
    assert policy.last_decisions[0].mode is Mode.ADJUSTING
    one = touch(base_obs, (True, False), tilt_deg=30.0)
    step_n(policy, one, policy.params.loss_steps - 1)
    assert policy.last_decisions[0].mode is Mode.ADJUSTING  # debounced
    step_n(policy, one, 1)
    assert policy.last_decisions[0].mode is Mode.CLOSING


def test_small_angle_requests_the_lift_and_keeps_requesting(shared_controller, base_obs) -> None:
    policy = make_policy("cfgd", shared_controller)
    stable = touch(base_obs, (True, True), tilt_deg=3.0)
    p = policy.params
    # Touching from the contact_steps-th sample on, stable for lift_steps samples from then.
    actions = [policy.predict(stable)[0] for _ in range(p.contact_steps + p.lift_steps - 2)]
    assert all(a[LIFT_INDEX] < 0 for a in actions)
    assert step_n(policy, stable, 1)[LIFT_INDEX] == 1.0
    released = step_n(policy, touch(base_obs, (False, False)), 5)
    assert released[LIFT_INDEX] == 1.0 and policy.last_decisions[0].mode is Mode.LIFTING


def test_vanilla_lifts_at_the_first_double_contact(shared_controller, base_obs) -> None:
    policy = make_policy("vanilla", shared_controller)
    wide = touch(base_obs, (True, True), tilt_deg=40.0)
    assert policy.predict(wide)[0][LIFT_INDEX] < 0
    assert policy.predict(wide)[0][LIFT_INDEX] == 1.0
    cfgd = make_policy("cfgd", shared_controller)
    assert step_n(cfgd, wide, 2)[LIFT_INDEX] < 0  # the reflex controller adjusts instead


def test_adjust_timeout_lifts_a_stalled_adjustment(shared_controller, base_obs) -> None:
    policy = make_policy("pgd", shared_controller, adjust_timeout=0.05)
    wide = touch(base_obs, (True, True), tilt_deg=40.0)
    assert step_n(policy, wide, 10)[LIFT_INDEX] < 0
    assert step_n(policy, wide, 2)[LIFT_INDEX] == 1.0


# ---------------------------------------------------------------- closed loop
def test_cfgd_lifts_a_cylinder_at_a_small_angle() -> None:
    env = gym.make("ReflexEnvs/GraspCylinder-v0", tactile_noise="none", sizes=(2,))
    vanilla = run_episode(env, ReflexPolicy("vanilla"), seed=3).final_info
    result = run_episode(env, ReflexPolicy("cfgd"), seed=3)
    env.close()
    info = result.final_info
    assert info["is_success"], info
    assert info["grasp_angle_at_lift_deg"] < 10.0
    assert info["time_to_lift_s"] < 2.0
    assert vanilla["grasp_angle_at_lift_deg"] > 15.0  # the pre-grasp was far from antipodal


def test_the_measured_angle_at_lift_is_below_the_threshold() -> None:
    env = gym.make("ReflexEnvs/GraspBox-v0", tactile_noise="none", sizes=(3,))
    info = run_episode(env, ReflexPolicy("cfgd"), seed=0).final_info
    env.close()
    assert info["measured_grasp_angle_at_lift_deg"] < 10.0


# ---------------------------------------------------------------- errors
def test_bad_method_and_params_raise_clear_errors() -> None:
    with pytest.raises(ValueError, match="cfgd, pgd, vanilla"):
        ReflexPolicy("gradient")
    with pytest.raises(TypeError, match="ReflexParams"):
        ReflexPolicy("cfgd", params={"closing_speed": 0.1})  # type: ignore[arg-type]
    bad = [
        {"closing_speed": -0.1},
        {"adjust_speed": 0.0},
        {"lift_angle": float("nan")},
        {"horizon": float("inf")},
        {"contact_steps": 0},
        {"contact_prob": 1.0},
        {"valid_angle": -0.1},
        {"squeeze_force": -1.0},
    ]
    for kwargs in bad:
        with pytest.raises(ValueError, match=next(iter(kwargs))):
            ReflexParams(**kwargs)
    for kwargs in ({"loss_steps": 2.5}, {"rolling": "yes"}, {"lift_steps": True}):
        with pytest.raises(TypeError, match=next(iter(kwargs))):
            ReflexParams(**kwargs)
    assert ReflexParams(adjust_timeout=math.inf).adjust_timeout == math.inf


def test_default_lift_threshold_is_the_papers_ten_degrees() -> None:
    p = ReflexParams()
    assert math.degrees(p.lift_angle) == pytest.approx(10.0)
    points = np.array([[0.0, 0.03, 0.0], [0.0, -0.03, 0.0]])
    normals = np.array([[0.0, -1.0, 0.0], [0.0, 1.0, 0.0]])
    assert grasp_angles(points, normals).mean() < p.lift_angle
