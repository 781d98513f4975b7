"""ReflexEnvs/Antipodal-v0: spaces, determinism, dynamics, input validation."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import reflex_envs  # noqa: F401
from policies import AntipodalPolicy
from reflex_envs.envs.antipodal import AntipodalEnv
from reflex_envs.geometry import Ellipsoid, grasp_angles

ENV_ID = "ReflexEnvs/Antipodal-v0"
SHAPES = ["ellipsoid", "superquadric", "torus", "mixed"]


@pytest.mark.parametrize("shape", SHAPES)
def test_env_checker_passes(shape: str) -> None:
    env = gym.make(ENV_ID, shape=shape)
    check_env(env.unwrapped, skip_render_check=True)


def _rollout(seed: int, steps: int = 50) -> list:
    env = gym.make(ENV_ID)
    env.action_space.seed(seed)
    obs, info = env.reset(seed=seed)
    trace = [obs]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        trace.append((obs, reward, terminated, truncated, info["f"], info["shape_params"]))
        if terminated or truncated:
            break
    return trace


def _equal(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, tuple | list):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and np.array_equal(a, b)
    return a == b


def test_same_seed_same_episode_bit_for_bit() -> None:
    assert _equal(_rollout(11), _rollout(11))
    assert not _equal(_rollout(11), _rollout(12))


def test_observations_are_float32_and_inside_the_space() -> None:
    env = gym.make(ENV_ID)
    env.action_space.seed(0)
    for seed in range(10):
        obs, _ = env.reset(seed=seed)
        for _ in range(30):
            assert env.observation_space.contains(obs)
            assert all(v.dtype == np.float32 for v in obs.values())
            obs, *_ = env.step(env.action_space.sample())


def test_contacts_stay_on_the_surface_and_normals_point_inward() -> None:
    env = gym.make(ENV_ID, shape="ellipsoid")
    obs, info = env.reset(seed=3)
    surface = env.unwrapped.surface
    env.action_space.seed(3)
    for _ in range(100):
        obs, *_ = env.step(env.action_space.sample())
        c = env.unwrapped._points
        assert np.max(np.abs(surface.implicit(c))) < 1e-9
        np.testing.assert_allclose(obs["contact_normal"], surface.inward_normal(c), atol=1e-6)


def test_reward_is_the_decrease_of_f_and_info_reports_it() -> None:
    env = gym.make(ENV_ID)
    obs, info = env.reset(seed=5)
    f_prev = info["f"]
    total = 0.0
    env.action_space.seed(5)
    for _ in range(40):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert reward == pytest.approx(f_prev - info["f"], abs=1e-12)
        np.testing.assert_allclose(
            np.deg2rad(info["grasp_angle_deg"]), obs["grasp_angle"], rtol=1e-6
        )
        assert info["f_deg"] == pytest.approx(np.rad2deg(info["f"]))
        assert set(info["shape_params"]) and info["shape"] in ("ellipsoid", "superquadric", "torus")
        total += reward
        f_prev = info["f"]
    assert total == pytest.approx(_rollout_f0(5) - info["f"], abs=1e-9)


def _rollout_f0(seed: int) -> float:
    return gym.make(ENV_ID).reset(seed=seed)[1]["f"]


def test_a_step_moves_contacts_tangentially_by_the_step_length() -> None:
    env = AntipodalEnv(shape=Ellipsoid((0.05, 0.05, 0.05)), step_length=1e-3)
    obs, _ = env.reset(seed=0)
    c0, n0 = obs["contact_point"].astype(float), obs["contact_normal"].astype(float)
    tangent = np.cross(n0, [0.0, 0.0, 1.0])
    tangent /= np.abs(tangent).max(axis=1, keepdims=True)
    obs, *_ = env.step(0.5 * tangent + 0.3 * n0)  # the normal part is discarded
    moved = np.linalg.norm(obs["contact_point"] - c0, axis=1)
    expected = 0.5e-3 * np.linalg.norm(tangent, axis=1)
    np.testing.assert_allclose(moved, expected, rtol=1e-3)


def test_terminates_with_success_below_tolerance() -> None:
    env = gym.make(ENV_ID, shape=Ellipsoid((0.04, 0.04, 0.04)), tolerance_deg=5.0)
    start = np.array([[0.04, 0.0, 0.0], [-0.04, 0.001, 0.0]])
    obs, info = env.reset(seed=0, options={"contact_points": start})
    assert info["f_deg"] < 5.0 and info["is_success"]
    obs, reward, terminated, truncated, info = env.step(np.zeros((2, 3), np.float32))
    assert terminated and info["is_success"]


def test_truncates_at_the_registered_time_limit() -> None:
    env = gym.make(ENV_ID, max_episode_steps=7)
    env.reset(seed=0)
    for _ in range(7):
        *_, terminated, truncated, _ = env.step(np.zeros((2, 3), np.float32))
    assert truncated and not terminated
    assert gym.spec(ENV_ID).max_episode_steps == 1000


def test_reset_from_given_contact_points() -> None:
    env = gym.make(ENV_ID, shape=Ellipsoid((0.05, 0.04, 0.03)))
    start = np.array([[0.1, 0.0, 0.0], [0.0, 0.0, -0.1]])
    obs, _ = env.reset(seed=0, options={"contact_points": start})
    np.testing.assert_allclose(obs["contact_point"], [[0.05, 0, 0], [0, 0, -0.03]], atol=1e-7)
    np.testing.assert_allclose(
        obs["grasp_angle"], grasp_angles(obs["contact_point"], obs["contact_normal"]), atol=1e-6
    )


def test_clips_out_of_range_actions_without_touching_the_input() -> None:
    env_a = gym.make(ENV_ID)
    env_b = gym.make(ENV_ID)
    env_a.reset(seed=2)
    env_b.reset(seed=2)
    big = np.full((2, 3), 5.0, dtype=np.float32)
    obs_a, *_ = env_a.step(big)
    obs_b, *_ = env_b.step(np.ones((2, 3), np.float32))
    np.testing.assert_array_equal(big, 5.0)
    np.testing.assert_array_equal(obs_a["contact_point"], obs_b["contact_point"])


@pytest.mark.parametrize(
    "action, message",
    [
        (np.full((2, 3), np.nan), "NaN or inf"),
        (np.array([[0, 0, np.inf], [0, 0, 0]]), r"NaN or inf at index \(0, 2\)"),
        (np.zeros(6), r"shape \(2, 3\), got \(6,\)"),
        (np.zeros((3, 3)), r"shape \(2, 3\)"),
        ("left", "real numeric array"),
        (np.ones((2, 3), bool), "bool entries"),
        ([[10**400, 0, 0], [0, 0, 0]], "beyond float64's range"),
    ],
)
def test_bad_actions_raise_clear_errors_and_leave_the_state_alone(action, message) -> None:
    env = gym.make(ENV_ID).unwrapped
    env.reset(seed=0)
    before = env._points.copy()
    with pytest.raises((TypeError, ValueError), match=message):
        env.step(action)
    np.testing.assert_array_equal(env._points, before)
    env.step(np.zeros((2, 3), np.float32))  # still usable


def test_unknown_kwargs_and_bad_values_raise_clear_errors() -> None:
    with pytest.raises(TypeError, match="shap"):
        gym.make(ENV_ID, shap="torus")
    with pytest.raises(ValueError, match="unknown shape 'cube'; valid: ellipsoid"):
        gym.make(ENV_ID, shape="cube")
    with pytest.raises(ValueError, match="step_length"):
        gym.make(ENV_ID, step_length=-1.0)
    with pytest.raises(ValueError, match="tolerance_deg"):
        gym.make(ENV_ID, tolerance_deg=float("nan"))
    with pytest.raises(ValueError, match="unknown reset options"):
        gym.make(ENV_ID).reset(seed=0, options={"start": 1})
    with pytest.raises(ValueError, match="contact_points"):
        gym.make(ENV_ID).reset(seed=0, options={"contact_points": np.zeros(3)})


def test_step_before_reset_raises() -> None:
    with pytest.raises(RuntimeError, match="reset"):
        AntipodalEnv().step(np.zeros((2, 3), np.float32))


def test_pickle_round_trip_rebuilds_the_env() -> None:
    env = gym.make(ENV_ID, shape="torus", step_length=2e-3).unwrapped
    clone = pickle.loads(pickle.dumps(env))
    assert clone.step_length == 2e-3
    a, _ = env.reset(seed=4)
    b, _ = clone.reset(seed=4)
    assert _equal(a, b)


def test_shape_kwarg_selects_the_family() -> None:
    for shape in ("ellipsoid", "superquadric", "torus"):
        env = gym.make(ENV_ID, shape=shape)
        assert {env.reset(seed=s)[1]["shape"] for s in range(5)} == {shape}
    mixed = gym.make(ENV_ID)
    assert {mixed.reset(seed=s)[1]["shape"] for s in range(30)} == {
        "ellipsoid",
        "superquadric",
        "torus",
    }


def test_cfgd_policy_converges_on_a_sphere_from_any_start() -> None:
    sphere = Ellipsoid((0.035, 0.035, 0.035))
    env = gym.make(ENV_ID, shape=sphere)
    policy = AntipodalPolicy("cfgd")
    for seed in range(25):
        obs, info = env.reset(seed=seed)
        while True:
            obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
            if terminated or truncated:
                break
        assert terminated and info["is_success"], f"seed {seed}: f = {info['f_deg']:.1f} deg"


def test_vector_env_runs_the_policy_batched() -> None:
    envs = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="sync")
    policy = AntipodalPolicy("cfgd")
    obs, _ = envs.reset(seed=0)
    for _ in range(5):
        actions, _ = policy.predict(obs)
        assert actions.shape == (3, 2, 3)
        obs, *_ = envs.step(actions)
    envs.close()
