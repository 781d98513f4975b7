"""The Grasp environments: spaces, determinism, validation, physics, lift test, memory."""

from __future__ import annotations

import pickle
import resource

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import reflex_envs  # noqa: F401
from reflex_envs.envs.grasp_interface import (
    CONTACT_THRESHOLD,
    EPISODE_METRIC_KEYS,
    LIFT_INDEX,
    N_JOINTS,
    decode_action,
    encode_action,
    grasp_action_space,
    measured_mean_angle,
)
from reflex_envs.registration import ENV_SPECS
from reflex_envs.sim.robot import JOINTS

GRASP_IDS = [i for i in ENV_SPECS if i.startswith("ReflexEnvs/Grasp") and "Hardware" not in i]
FLEX = [JOINTS.index(f"finger{f}_{j}") for f in (1, 2) for j in ("mcp", "pip")]


def close_fingers(speed: float = 0.15, lift: bool = False) -> np.ndarray:
    """A joint-space action that curls both fingers (MCP and PIP) at ``speed`` of their limit."""
    fractions = np.zeros(N_JOINTS)
    fractions[FLEX] = speed
    return encode_action(fractions, lift)


@pytest.mark.parametrize("env_id", GRASP_IDS)
def test_env_checker_passes(env_id: str) -> None:
    env = gym.make(env_id, tactile_noise="paper")
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("env_id", ["ReflexEnvs/Grasp-v0", "ReflexEnvs/Grasp3F-v0"])
def test_same_seed_same_episode_bit_for_bit(env_id: str) -> None:
    def rollout(seed: int) -> list:
        env = gym.make(env_id)
        env.action_space.seed(seed)
        obs, info = env.reset(seed=seed)
        out = [obs, info["object_pos"]]
        for _ in range(30):
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            out += [obs, reward, info["object_pos"]]
        env.close()
        return out

    a, b, c = rollout(3), rollout(3), rollout(4)
    for x, y in zip(a, b, strict=True):
        if isinstance(x, dict):
            for k in x:
                np.testing.assert_array_equal(x[k], y[k], err_msg=k)
        else:
            np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[1], c[1])


def test_observations_are_float32_inside_the_space_and_carry_no_object_state() -> None:
    env = gym.make("ReflexEnvs/Grasp-v0")
    obs, info = env.reset(seed=0)
    assert set(obs) == set(env.observation_space.spaces)
    for _ in range(60):
        assert env.observation_space.contains(obs), {k: v for k, v in obs.items()}
        assert all(v.dtype == np.float32 for v in obs.values())
        obs, *_, info = env.step(close_fingers())
    assert "object_pos" in info and "object_pos" not in obs
    env.close()


def test_reset_reaches_an_open_pregrasp_and_closing_makes_contact() -> None:
    env = gym.make("ReflexEnvs/Grasp-v0", tactile_noise="none")
    for seed in range(6):
        obs, info = env.reset(seed=seed)
        assert not info["true_contact"].any(), f"seed {seed}: touching at reset"
        centre = obs["fingertip_pos"].mean(axis=0)
        assert np.linalg.norm(centre[:2] - info["object_pos"][:2]) < 0.06
        for _ in range(300):
            obs, _, terminated, truncated, info = env.step(close_fingers())
            if info["true_contact"].all():
                break
        assert info["true_contact"].all(), f"seed {seed}: closing did not touch both fingertips"
        assert (obs["tactile_prob"] > 0.5).all()
    env.close()


def test_a_grasped_object_stays_grasped() -> None:
    """Regression against creep: squeeze, lift, and the object must not slip out."""
    env = gym.make("ReflexEnvs/GraspCylinder-v0", tactile_noise="none", pregrasp_error=0.0)
    env.reset(seed=1)
    for _ in range(300):
        *_, info = env.step(close_fingers())
        if info["true_contact"].all():
            break
    for _ in range(40):
        env.step(close_fingers(0.05))
    terminated = False
    height_in_hand = []  # object centre above the fingertip centre [m], per step
    while not terminated:
        obs, _, terminated, truncated, info = env.step(close_fingers(lift=True))
        assert not truncated
        height_in_hand.append(info["object_pos"][2] - obs["fingertip_pos"][:, 2].mean())
    assert info["is_success"]
    hold = env.unwrapped.config.hold_time / env.unwrapped.dt
    # During the 1 s hold the object stays put in the hand instead of creeping down.
    assert abs(height_in_hand[-1] - height_in_hand[-int(hold)]) < 0.002
    env.close()


def test_lift_reports_the_episode_metrics() -> None:
    env = gym.make("ReflexEnvs/GraspBox-v0")
    env.reset(seed=2)
    terminated = truncated = False
    while not (terminated or truncated):
        *_, terminated, truncated, info = env.step(close_fingers(lift=True))
    assert terminated
    for key in EPISODE_METRIC_KEYS:
        assert key in info or key == "physics_diverged", key
    assert info["object_family"] == "box"
    assert info["time_to_lift_s"] == 0.0  # asked for at the very first step


def test_reward_is_the_sum_of_its_terms() -> None:
    env = gym.make("ReflexEnvs/Grasp-v0")
    env.reset(seed=5)
    for _ in range(80):
        _, reward, terminated, truncated, info = env.step(close_fingers())
        terms = [v for k, v in info.items() if k.startswith("reward_")]
        assert reward == pytest.approx(sum(terms))
        if terminated or truncated:
            break


@pytest.mark.parametrize(
    "action, message",
    [
        (np.full(16, np.nan), "NaN or inf"),
        (np.zeros(15), r"shape \(16,\)"),
        (np.zeros((2, 8)), r"shape \(16,\)"),
    ],
)
def test_bad_actions_raise_clear_errors(action, message) -> None:
    env = gym.make("ReflexEnvs/Grasp-v0")
    env.reset(seed=0)
    before = env.unwrapped.data.qpos.copy()
    with pytest.raises(ValueError, match=message):
        env.step(action)
    np.testing.assert_array_equal(env.unwrapped.data.qpos, before)


def test_bad_kwargs_raise_clear_errors() -> None:
    with pytest.raises(TypeError, match="tactile_nosie"):
        gym.make("ReflexEnvs/Grasp-v0", tactile_nosie="paper")
    with pytest.raises(ValueError, match="unknown object families"):
        gym.make("ReflexEnvs/Grasp-v0", objects=("banana",))
    with pytest.raises(ValueError, match="sizes"):
        gym.make("ReflexEnvs/Grasp-v0", sizes=(7,))
    with pytest.raises(ValueError, match="valid"):
        gym.make("ReflexEnvs/Grasp-v0", tactile_noise="loud")
    with pytest.raises(ValueError, match="render_mode"):
        gym.make("ReflexEnvs/Grasp-v0", render_mode="ascii")


def test_time_limit_truncates() -> None:
    env = gym.make("ReflexEnvs/Grasp-v0", max_episode_seconds=0.05)
    env.reset(seed=0)
    steps = 0
    truncated = False
    while not truncated and steps < 20:
        *_, terminated, truncated, _ = env.step(np.zeros(16, np.float32))
        steps += 1
    assert truncated and not terminated and steps == 10  # 10 steps of 5 ms


def test_physics_blowup_is_reported_not_passed_on() -> None:
    env = gym.make("ReflexEnvs/Grasp-v0").unwrapped
    obs, _ = env.reset(seed=0)
    env.data.qvel[:] = 1e6  # what an unstable contact would do
    obs, _, terminated, truncated, info = env.step(np.zeros(16, np.float32))
    assert truncated and info["physics_diverged"]
    assert all(np.isfinite(v).all() for v in obs.values())


def test_pickle_and_async_vector_env() -> None:
    env = gym.make("ReflexEnvs/GraspEllipsoid-v0", pregrasp_error=0.5).unwrapped
    clone = pickle.loads(pickle.dumps(env))
    assert clone.pregrasp_error == 0.5 and clone.families == ("ellipsoid",)
    envs = gym.make_vec("ReflexEnvs/Grasp-v0", num_envs=2, vectorization_mode="async")
    obs, _ = envs.reset(seed=0)
    assert obs["qpos"].shape == (2, 15)
    obs, *_ = envs.step(np.zeros((2, 16), np.float32))
    envs.close()


def test_rgb_array_rendering_works_headless() -> None:
    env = gym.make("ReflexEnvs/Grasp-v0", render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert frame.std() > 5  # not a blank image
    env.close()


@pytest.mark.slow
def test_a_thousand_resets_do_not_leak_memory() -> None:
    """Half on the paper set (cached scenes), half on tori (a new MjSpec scene every reset)."""
    envs = [gym.make("ReflexEnvs/Grasp-v0"), gym.make("ReflexEnvs/GraspTorus-v0")]
    for seed in range(50):  # warm up, filling the compiled-scene cache
        for env in envs:
            env.reset(seed=seed)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    for seed in range(500):
        for env in envs:
            env.reset(seed=1000 + seed)
    grown_mb = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024
    assert grown_mb < 50, f"resident memory grew {grown_mb:.1f} MB over 1000 resets"


def test_record_video_wrapper_writes_an_mp4(tmp_path) -> None:
    env = gym.make("ReflexEnvs/Grasp-v0", render_mode="rgb_array", width=96, height=64,
                   max_episode_seconds=0.1)  # fmt: skip
    env = gym.wrappers.RecordVideo(env, str(tmp_path), episode_trigger=lambda k: True)
    env.reset(seed=0)
    truncated = False
    while not truncated:
        *_, truncated, _ = env.step(close_fingers())
    env.close()
    (video,) = tmp_path.glob("*.mp4")
    assert video.stat().st_size > 1000


def test_action_encoding_round_trips_and_the_measured_angle_needs_both_contacts() -> None:
    fractions = np.linspace(-1.0, 1.0, N_JOINTS)
    for lift in (True, False):
        action = encode_action(fractions, lift)
        assert action.dtype == np.float32 and grasp_action_space().contains(action)
        decoded, lifted = decode_action(action)
        np.testing.assert_array_equal(decoded, fractions.astype(np.float32))
        assert lifted is lift and action[LIFT_INDEX] == (1.0 if lift else -1.0)
    obs = {
        "tactile_prob": np.array([0.9, CONTACT_THRESHOLD], np.float32),
        "contact_point": np.array([[0.0, -0.02, 0.0], [0.0, 0.02, 0.0]], np.float32),
        "contact_normal": np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]], np.float32),
    }
    assert np.isnan(measured_mean_angle(obs))  # at the threshold is not above it
    obs["tactile_prob"][1] = 0.6
    assert measured_mean_angle(obs) == pytest.approx(0.0, abs=1e-9)  # antipodal
