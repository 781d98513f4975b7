"""HardwareGraspEnv against the simulator behind the protocol (SimDriver on 127.0.0.1)."""

from __future__ import annotations

import gc
import pickle
import time
from collections.abc import Iterator

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.passive_env_checker import (
    env_reset_passive_checker,
    env_step_passive_checker,
)

import reflex_envs  # noqa: F401
from reflex_envs.envs.grasp import GraspEnv
from reflex_envs.envs.grasp_interface import N_JOINTS, encode_action
from reflex_envs.hardware import (
    HardwareGraspEnv,
    KinematicDriver,
    RobotConnectionError,
    RobotServer,
    SimDriver,
)

HARDWARE_ID = "ReflexEnvs/GraspHardware-v0"


@pytest.fixture(scope="module")
def sim_server() -> Iterator[RobotServer]:
    driver = SimDriver(tactile_noise="paper")
    with RobotServer(driver, port=0) as server:
        yield server
    driver.close()


@pytest.fixture
def env(sim_server: RobotServer) -> Iterator[HardwareGraspEnv]:
    env = HardwareGraspEnv(sim_server.endpoint)
    yield env
    env.close()


def test_spaces_equal_grasp_v0() -> None:
    sim = gym.make("ReflexEnvs/Grasp-v0")
    hardware = HardwareGraspEnv()  # no server needed to build it
    assert hardware.observation_space == sim.observation_space
    assert hardware.action_space == sim.action_space
    hardware.close()
    sim.close()


@pytest.mark.skipif(HARDWARE_ID not in gym.registry, reason="id not registered yet")
def test_registered_id_makes_the_hardware_env() -> None:
    env = gym.make(HARDWARE_ID, endpoint="tcp://127.0.0.1:5999")
    assert isinstance(env.unwrapped, HardwareGraspEnv)
    assert env.unwrapped.client.endpoints.port == 5999
    env.close()


def test_observations_are_grasp_v0_observations(env: HardwareGraspEnv) -> None:
    """Same seed, same actions: the sim server's episode is Grasp-v0's, observed on the client."""
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.3, 0.3, (30, 16)).astype(np.float32)
    actions[:, 15] = -1.0
    sim = GraspEnv(tactile_noise="paper")
    expected = [sim.reset(seed=5)[0]] + [sim.step(a)[0] for a in actions]
    sim.close()
    # The in-process server shares this interpreter: step without other work (no garbage
    # collection either), compare after. A late command (the machine was busy) makes the
    # real-time episode differ from then on, so a few tries are allowed for a clean prefix.
    best = 0
    for _ in range(5):
        gc.collect()
        gc.disable()
        try:
            observed = [env.reset(seed=5)]
            observed += [env.step(a) for a in actions]
        finally:
            gc.enable()
        assert observed[0][1]["object_family"] == sim.setup.obj.family
        assert all(r[1] == 0.0 and not (r[2] or r[3]) for r in observed[1:])
        compared = 0
        for (obs, *rest), want in zip(observed, expected, strict=True):
            info = rest[-1]
            if info.get("late_cycles_total") or info.get("missed_cycles_total"):
                break
            for key in want:
                np.testing.assert_allclose(obs[key], want[key], atol=1e-5, err_msg=key)
            compared += 1
        best = max(best, compared)
        if best >= 3:
            break
    assert best >= 3


def test_reset_and_step_pass_gymnasiums_checks(env: HardwareGraspEnv) -> None:
    """The passive checker's reset and step checks (step info carries timing, so the full
    checker's determinism test does not apply to a real-time env); reset is seeded."""
    obs, _ = env_reset_passive_checker(env, seed=11)
    again, _ = env.reset(seed=11)
    for key in obs:
        assert obs[key].dtype == np.float32
        np.testing.assert_array_equal(obs[key], again[key])
    for _ in range(5):
        env_step_passive_checker(env, env.action_space.sample())


def test_lift_request_is_forwarded_and_the_drivers_metrics_returned(
    env: HardwareGraspEnv,
) -> None:
    env.reset(seed=2)
    action = encode_action(np.zeros(N_JOINTS), lift=True)
    for steps in range(1, 2000):
        _, _, terminated, truncated, info = env.step(action)
        assert info["lifting"] or steps == 1
        if terminated or truncated:
            break
    assert terminated and not truncated
    assert isinstance(info["is_success"], bool)
    assert info["time_to_lift_s"] == pytest.approx(0.0, abs=0.02)
    assert info["object_family"] in ("box", "cylinder", "ellipsoid")


def test_late_steps_are_counted(env: HardwareGraspEnv) -> None:
    env.reset(seed=1)
    action = np.zeros(16, np.float32)
    env.step(action)
    time.sleep(0.03)  # the policy takes 6 periods
    *_, info = env.step(action)
    assert info["missed_cycles"] >= 4 and info["late"]
    assert info["missed_cycles_total"] >= 4 and info["late_cycles_total"] >= 1
    _, _, _, truncated, info = env.step(action)
    assert info["robot_mode"] == "enabled" and not truncated


def test_pickle_round_trip_rebuilds_the_connection(env: HardwareGraspEnv) -> None:
    copy = pickle.loads(pickle.dumps(env))
    assert copy.client.endpoints == env.client.endpoints
    copy.close()


def test_dead_server_makes_step_raise_within_one_second() -> None:
    driver = KinematicDriver()
    server = RobotServer(driver, port=0).start()
    env = HardwareGraspEnv(server.endpoint)
    try:
        env.reset(seed=0)
        server.close()
        start = time.monotonic()
        with pytest.raises(RobotConnectionError):
            for _ in range(1000):  # states still queued are taken first
                env.step(env.action_space.sample())
        assert time.monotonic() - start < 1.0
    finally:
        env.close()
        server.close()
