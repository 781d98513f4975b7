"""The Grasp envs' physical regimes: friction, mass scale, tactile noise scale, disturbance."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import reflex_envs  # noqa: F401  (registers the environments)
from reflex_envs.envs.grasp import _scene_model
from reflex_envs.sensors import (
    PRESETS,
    ContactProbability,
    ForceNoise,
    Latency,
    MinForce,
    SampleHold,
    TactileNoise,
    scale_noise,
)
from reflex_envs.sim.objects import OBJECT_BODY


def close_then_lift(obs: dict[str, np.ndarray]) -> np.ndarray:
    """Curl both fingers until both fingertips sense contact, then ask for the lift test."""
    a = np.zeros(16, dtype=np.float32)
    if np.all(obs["tactile_prob"] > 0.5):
        a[15] = 1.0
    else:
        a[[8, 9, 12, 13]] = 0.15
    return a


def run(env: gym.Env, seed: int, max_steps: int = 2000) -> tuple[list, dict]:
    obs, info = env.reset(seed=seed)
    trace = [obs["tactile_force"].copy()]
    for _ in range(max_steps):
        obs, _, terminated, truncated, info = env.step(close_then_lift(obs))
        trace.append(obs["tactile_force"].copy())
        if terminated or truncated:
            break
    return trace, info


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"friction": -0.1}, ValueError, "friction must be a number in"),
        ({"friction": math.nan}, ValueError, "friction"),
        ({"friction": "high"}, TypeError, "friction must be"),
        ({"friction": (0.6, 0.3)}, ValueError, "friction range must satisfy"),
        ({"friction": (0.3,)}, ValueError, "friction range must be two numbers"),
        ({"mass_scale": 0.0}, ValueError, "mass_scale must be"),
        ({"mass_scale": (1.0, 1e9)}, ValueError, "mass_scale range"),
        ({"tactile_noise_scale": -1.0}, ValueError, "tactile_noise_scale must be a finite"),
        ({"tactile_noise_scale": "x"}, TypeError, "tactile_noise_scale"),
        ({"disturbance": "earthquake"}, ValueError, "disturbance must be one of 'none'"),
    ],
)
def test_bad_regime_kwargs_raise_naming_the_argument(kwargs, error, match) -> None:
    with pytest.raises(error, match=match):
        gym.make("ReflexEnvs/Grasp-v0", **kwargs)


def test_numbers_draw_nothing_and_ranges_draw_from_np_random() -> None:
    default = gym.make("ReflexEnvs/Grasp-v0").unwrapped
    explicit = gym.make("ReflexEnvs/Grasp-v0", friction=1.0, mass_scale=1.0).unwrapped
    ranged = gym.make("ReflexEnvs/Grasp-v0", friction=(0.3, 0.6), mass_scale=(0.5, 2.0)).unwrapped
    for env in (default, explicit, ranged):
        env.reset(seed=5)
    state = default.np_random.bit_generator.state
    assert explicit.np_random.bit_generator.state == state
    assert ranged.np_random.bit_generator.state != state
    assert explicit.model is _scene_model(explicit.setup.obj, explicit.arm_hand)  # the shared one
    frictions = set()
    for seed in range(3):
        ranged.reset(seed=seed)
        frictions.add(ranged._friction)
        assert 0.3 <= ranged._friction <= 0.6 and 0.5 <= ranged._mass_scale <= 2.0
    assert len(frictions) == 3


def test_regime_is_set_on_a_private_model_copy() -> None:
    env = gym.make("ReflexEnvs/GraspBox-v0", friction=0.3, mass_scale=2.0).unwrapped
    env.reset(seed=0)
    shared = _scene_model(env.setup.obj, env.arm_hand)
    assert env.model is not shared
    tips = env.robot.fingertip_geom_ids
    body = shared.body(OBJECT_BODY).id
    np.testing.assert_array_equal(env.model.geom_friction[tips, 0], 0.3)
    np.testing.assert_array_equal(shared.geom_friction[tips, 0], 1.0)
    assert env.model.body_mass[body] == pytest.approx(2.0 * shared.body_mass[body])
    np.testing.assert_allclose(env.model.body_inertia[body], 2.0 * shared.body_inertia[body])
    other = gym.make("ReflexEnvs/GraspBox-v0").unwrapped
    other.reset(seed=0)
    assert other.model is shared


@pytest.mark.parametrize(
    "kwargs",
    [
        {"friction": (0.3, 0.9), "mass_scale": (0.5, 2.0)},
        {"tactile_noise_scale": 2.0, "disturbance": "shake"},
        {"disturbance": "wrench"},
    ],
)
def test_same_seed_same_episode_with_every_regime_kwarg(kwargs) -> None:
    a_trace, a_info = run(gym.make("ReflexEnvs/GraspCylinder-v0", **kwargs), seed=3)
    b_trace, b_info = run(gym.make("ReflexEnvs/GraspCylinder-v0", **kwargs), seed=3)
    assert len(a_trace) == len(b_trace)
    for a, b in zip(a_trace, b_trace, strict=True):
        np.testing.assert_array_equal(a, b)
    for key in ("is_success", "hold_slip_mm", "disturbance_survived", "resisted_force_n",
                "resisted_torque_nm", "friction", "mass_scale"):  # fmt: skip
        assert a_info[key] == b_info[key] or (
            isinstance(a_info[key], float) and math.isnan(a_info[key]) and math.isnan(b_info[key])
        ), key


def test_lower_friction_slips_more_under_the_same_script() -> None:
    """The regime reaches the physics: at friction 0.2 the same grasp cannot hold."""
    _, high = run(gym.make("ReflexEnvs/GraspBox-v0", tactile_noise="none", friction=1.0), 1)
    _, low = run(gym.make("ReflexEnvs/GraspBox-v0", tactile_noise="none", friction=0.05), 1)
    assert high["is_success"] and not low["is_success"]


def test_noise_scale_scales_magnitudes_and_keeps_timing() -> None:
    paper = PRESETS["paper"]
    assert scale_noise(paper, 1.0) is paper
    ideal = scale_noise(paper, 0.0)
    assert all(isinstance(s, SampleHold | Latency) for s in ideal.stages)
    assert len(ideal.stages) == 2
    double = scale_noise(paper, 2.0)
    by_type = {type(s): s for s in double.stages}
    assert by_type[ForceNoise].std_newton == pytest.approx(0.2)
    assert by_type[MinForce].newtons == pytest.approx(1.0)
    assert by_type[ContactProbability].force_50_newton == pytest.approx(1.2)
    assert by_type[SampleHold] == next(s for s in paper.stages if isinstance(s, SampleHold))

    class Custom:
        def build(self, radius):  # pragma: no cover - never built
            raise AssertionError

    with pytest.raises(ValueError, match="cannot scale the stage"):
        scale_noise(TactileNoise((Custom(),)), 2.0)
