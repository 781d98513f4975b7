"""Fuzzing the entry points: random, extreme and malformed actions on every simulated id, and a
table of bad constructor inputs with the error each must give.

Seeded and bounded: a fixed number of steps per id (about 20 s for the whole module on a 2-core
machine), so it runs in CI like any other test.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from policies import AntipodalPolicy, PinchClosePolicy, ReflexParams, ReflexPolicy
from reflex_envs import sensors
from reflex_envs.envs.grasp import GraspEnv
from reflex_envs.envs.grasp_config import MAX_PHASE_SECONDS, GraspTaskConfig
from reflex_envs.envs.lift_test import LiftTest
from reflex_envs.envs.wrappers import FingertipVelocityMap, SuccessBonus
from reflex_envs.registration import ENV_SPECS

_SAME_AS = ("Box-v0", "Cylinder-v0", "Ellipsoid-v0", "Superquadric-v0")

SIM_IDS = [
    i for i in ENV_SPECS
    if "Hardware" not in i and not (i.startswith("ReflexEnvs/Grasp3F") and i.endswith(_SAME_AS))
]  # fmt: skip
"""Every simulated id, but of the three-finger ids only those with their own objects or regime
(the paper's set, the torus's convex pieces, the slippery regime): the one-family ones add
objects the others already fuzz."""
FUZZ_STEPS = 200
"""Control steps per fuzzed episode (a lift asked for runs to its end on top of these)."""


def _assert_valid(env: gym.Env, obs: dict[str, np.ndarray], where: str) -> None:
    for key, value in obs.items():
        assert np.isfinite(value).all(), f"{where}: non-finite {key}"
    assert env.observation_space.contains(obs), f"{where}: observation outside its space"


def _actions(space: gym.spaces.Box, rng: np.random.Generator, kind: str) -> np.ndarray:
    """One action of a fuzzing regime; the lift request (Grasp's last entry) stays off unless
    the regime asks for it."""
    shape = space.shape
    if kind == "uniform":
        a = rng.uniform(-1.0, 1.0, shape)
    elif kind == "bang_bang":
        a = rng.choice([-1.0, 1.0], shape)
    else:  # "extreme": finite values far outside the bounds, clipped by the env
        a = rng.choice([-1e30, -1e3, 1e3, 1e30, 0.0], shape) * rng.uniform(0.5, 1.0, shape)
    if len(shape) == 1:
        a[-1] = -1.0
    return a


@pytest.mark.parametrize("env_id", SIM_IDS)
def test_random_bang_bang_and_extreme_actions_keep_observations_valid(env_id: str) -> None:
    env = gym.make(env_id)
    rng = np.random.default_rng(7)
    space = env.action_space
    can_lift = len(space.shape) == 1  # Grasp: a[15] > 0 asks for the lift test
    regimes = [("uniform", True), ("uniform", False), ("bang_bang", True), ("extreme", False)]
    lifts = 0
    for episode, (kind, lift) in enumerate(regimes):
        obs, _ = env.reset(seed=100 + episode)
        _assert_valid(env, obs, f"{env_id} reset {episode}")
        lift_at = int(rng.integers(FUZZ_STEPS)) if lift and can_lift else None
        for step in range(10_000):  # bounded: a lift ends within 450 steps
            action = _actions(space, rng, kind)
            if step == lift_at:
                action[-1] = 1.0
            obs, reward, terminated, truncated, info = env.step(action)
            _assert_valid(env, obs, f"{env_id} {kind} step {step}")
            assert math.isfinite(reward)
            assert not info.get("physics_diverged", False), info.get("error")
            if terminated or truncated or (lift_at is None and step >= FUZZ_STEPS):
                break
        if info.get("lifting"):  # asked for before the object was knocked away: it ends
            assert terminated and "is_success" in info, f"{env_id}: the lift did not end"
            lifts += 1
    assert lifts >= 1 or not can_lift, f"{env_id}: no fuzzed episode reached its lift test"
    env.close()


def _malformed(shape: tuple[int, ...]) -> list[tuple[Any, type[Exception], str]]:
    n = int(np.prod(shape))
    zeros = np.zeros(shape)
    overflow = [10**400] + [0] * (n - 1)
    return [
        (np.reshape(np.array(overflow, dtype=object), shape).tolist(), ValueError, "float64"),
        (zeros.astype(complex), TypeError, "complex"),
        (np.full(shape, "0.5"), TypeError, "string"),
        (zeros.astype(bool), TypeError, "bool"),
        (np.full(shape, None), TypeError, "object"),
        ("go", TypeError, "string"),
        (np.full(shape, np.nan), ValueError, "NaN or inf"),
        (np.full(shape, -np.inf), ValueError, "NaN or inf"),
        (np.zeros(n + 1), ValueError, "shape"),
        (zeros[None], ValueError, "shape"),
        (0.0, ValueError, "shape"),
        ([[0.0] * n, [0.0]], ValueError, "rectangular"),
    ]


@pytest.mark.parametrize("env_id", SIM_IDS)
def test_malformed_actions_raise_and_change_nothing(env_id: str) -> None:
    """Each malformed action raises its error; the env's state and every random stream are
    untouched: it then runs exactly like a twin that never saw the bad actions."""
    env, twin = gym.make(env_id), gym.make(env_id)
    env.reset(seed=3)
    twin.reset(seed=3)
    rng = np.random.default_rng(0)
    good = [_actions(env.action_space, rng, "uniform") for _ in range(4)]
    for action, error, fragment in _malformed(env.action_space.shape):
        rng_state = env.unwrapped.np_random.bit_generator.state
        with pytest.raises(error, match=fragment):
            env.step(action)
        assert env.unwrapped.np_random.bit_generator.state == rng_state
    for action in good:
        obs, reward, *_ = env.step(action)
        obs_twin, reward_twin, *_ = twin.step(action)
        assert reward == reward_twin
        for key in obs:
            np.testing.assert_array_equal(obs[key], obs_twin[key], err_msg=key)


# ---------------------------------------------------------------- constructor inputs
GRASP, ANTIPODAL = "ReflexEnvs/Grasp-v0", "ReflexEnvs/Antipodal-v0"
HARDWARE = "ReflexEnvs/GraspHardware-v0"
NAN, INF = float("nan"), float("inf")

BAD_INPUTS: list[tuple[str, Callable[[], object], type[Exception], str]] = [
    # GraspTaskConfig: every time finite and > 0, substeps an integer >= 1.
    ("hold_time=nan", lambda: GraspTaskConfig(hold_time=NAN), ValueError, r"hold_time .*\(0, 60\]"),
    ("raise_time=inf", lambda: GraspTaskConfig(raise_time=INF), ValueError, "raise_time"),
    ("substeps=0", lambda: GraspTaskConfig(substeps=0), ValueError, r"substeps .*\[1, 100\]"),
    ("substeps=2.5", lambda: GraspTaskConfig(substeps=2.5), TypeError, "substeps must be an int"),
    ("squeeze_speed=nan", lambda: GraspTaskConfig(squeeze_speed=NAN), ValueError, "squeeze_speed"),
    ("squeeze_time=0", lambda: GraspTaskConfig(squeeze_time=0.0), ValueError, "squeeze_time"),
    ("reward as str", lambda: GraspTaskConfig(reward_success="10"), TypeError, "reward_success"),
    ("object_xy 1 number", lambda: GraspTaskConfig(object_xy=(0.4,)), ValueError, "object_xy"),
    ("config='bogus'", lambda: gym.make(GRASP, config="bogus"), TypeError, "GraspTaskConfig"),
    # Sizes: integer indices only, no coercion; only where paper sizes exist.
    ("sizes=(1.9,)", lambda: gym.make(GRASP, sizes=(1.9,)), TypeError, r"sizes\[0\] .*integer"),
    ("sizes='01'", lambda: gym.make(GRASP, sizes="01"), TypeError, "sizes must be a list"),
    ("sizes=(True,)", lambda: gym.make(GRASP, sizes=(True,)), TypeError, "got bool True"),
    ("sizes=(inf,)", lambda: gym.make(GRASP, sizes=(INF,)), TypeError, "got float inf"),
    ("sizes=('a',)", lambda: gym.make(GRASP, sizes=("a",)), TypeError, "got str 'a'"),
    ("sizes=(5,)", lambda: gym.make(GRASP, sizes=(5,)), ValueError, r"\[0, 4\], got 5"),
    ("sizes=()", lambda: gym.make(GRASP, sizes=()), ValueError, "sizes must not be empty"),
    ("sizes=(1, 1)", lambda: gym.make(GRASP, sizes=(1, 1)), ValueError, "repeat"),
    (
        "sizes for torus",
        lambda: gym.make("ReflexEnvs/GraspTorus-v0", sizes=(0,)),
        ValueError,
        "sizes=None",
    ),
    (
        "sizes for superquadric",
        lambda: gym.make(GRASP, objects="superquadric", sizes=(2,)),
        ValueError,
        "paper sizes",
    ),
    # objects, pregrasp_error, max_episode_seconds, frame size.
    ("objects=None", lambda: gym.make(GRASP, objects=None), TypeError, "family name or a list"),
    ("objects=5", lambda: gym.make(GRASP, objects=5), TypeError, "got int 5"),
    ("objects=[]", lambda: gym.make(GRASP, objects=[]), ValueError, "objects must not be empty"),
    ("objects=('cube',)", lambda: gym.make(GRASP, objects=("cube",)), ValueError, "valid: box"),
    ("pregrasp '1.0'", lambda: gym.make(GRASP, pregrasp_error="1.0"), TypeError, "pregrasp_error"),
    ("pregrasp None", lambda: gym.make(GRASP, pregrasp_error=None), TypeError, "got NoneType"),
    ("pregrasp 100", lambda: gym.make(GRASP, pregrasp_error=100), ValueError, r"\[0, 3\]"),
    ("pregrasp 1e6", lambda: gym.make(GRASP, pregrasp_error=1e6), ValueError, "pregrasp_error"),
    ("pregrasp -0.1", lambda: gym.make(GRASP, pregrasp_error=-0.1), ValueError, "pregrasp_error"),
    (
        "max_episode_seconds=None",
        lambda: gym.make(GRASP, max_episode_seconds=None),
        TypeError,
        "max_episode_seconds must be a real number",
    ),
    (
        "max_episode_seconds=1e9",
        lambda: gym.make(GRASP, max_episode_seconds=1e9),
        ValueError,
        r"\(0, 3600\]",
    ),
    ("width=0", lambda: gym.make(GRASP, width=0), ValueError, r"width .*\[1, 4096\], got 0"),
    ("height=10**5", lambda: gym.make(GRASP, height=10**5), ValueError, "height"),
    ("width=320.5", lambda: gym.make(GRASP, width=320.5), TypeError, "width must be an integer"),
    ("render_mode", lambda: gym.make(GRASP, render_mode="ascii"), ValueError, "valid: None"),
    ("tactile_noise=3", lambda: gym.make(GRASP, tactile_noise=3), TypeError, "tactile noise"),
    # Antipodal-v0.
    ("step_length='a'", lambda: gym.make(ANTIPODAL, step_length="a"), TypeError, "step_length"),
    ("step_length=1", lambda: gym.make(ANTIPODAL, step_length=1.0), ValueError, r"\(0, 0.01\]"),
    ("tolerance_deg=nan", lambda: gym.make(ANTIPODAL, tolerance_deg=NAN), ValueError, "tolerance"),
    ("shape=3", lambda: gym.make(ANTIPODAL, shape=3), TypeError, "shape must be"),
    # Sensor stages: rates a 1 kHz simulation can express, forces within the sensor's range.
    (
        "SampleHold(1e308)",
        lambda: sensors.SampleHold(1e308),
        ValueError,
        r"rate_hz .*\[1, 1000\]",
    ),
    (
        "SampleHold(2000)",
        lambda: sensors.SampleHold(2000.0),
        ValueError,
        "SampleHold.rate_hz",
    ),
    (
        "SampleHold('200')",
        lambda: sensors.SampleHold("200"),
        TypeError,
        "rate_hz must be a real",
    ),
    ("Latency(300)", lambda: sensors.Latency(300), ValueError, r"samples .*\[0, 200\]"),
    ("MinForce(1e9)", lambda: sensors.MinForce(1e9), ValueError, r"newtons .*\[0, 30\]"),
    ("ForceNoise(1e308)", lambda: sensors.ForceNoise(1e308), ValueError, "std_newton"),
    ("LocationNoise(10)", lambda: sensors.LocationNoise(10.0), ValueError, "std_rad"),
    ("logit_std 1e9", lambda: sensors.ContactProbability(0.6, 0.1, 1e9), ValueError, "logit_std"),
    ("TactileNoise(5)", lambda: sensors.TactileNoise(5), TypeError, "TactileNoise.stages"),
    ("Dropout('0.1')", lambda: sensors.Dropout("0.1"), TypeError, "Dropout.p"),
    # The hardware env (checked before any socket opens).
    ("hardware timeout '1'", lambda: gym.make(HARDWARE, timeout_s="1"), TypeError, "timeout_s"),
    ("hardware busy 0", lambda: gym.make(HARDWARE, busy_timeout_s=0), ValueError, "busy_timeout"),
    ("hardware limit -1", lambda: gym.make(HARDWARE, max_episode_seconds=-1), ValueError, "> 0"),
    ("hardware endpoint", lambda: gym.make(HARDWARE, endpoint=None), TypeError, "endpoint"),
    # Policies and the learning wrappers' maps (their kwargs come from JSON files, too).
    ("ReflexPolicy(['cfgd'])", lambda: ReflexPolicy(["cfgd"]), ValueError, "valid: cfgd, pgd"),
    ("ReflexPolicy controller", lambda: ReflexPolicy(controller="qp"), TypeError, "controller"),
    ("ReflexParams(horizon='1')", lambda: ReflexParams(horizon="1"), TypeError, "horizon"),
    ("AntipodalPolicy speed", lambda: AntipodalPolicy(speed=None), TypeError, "speed"),
    ("pinch speed '0.1'", lambda: PinchClosePolicy(speed="0.1"), TypeError, "speed must be a"),
    ("pinch lift angle 180", lambda: PinchClosePolicy(lift_angle_deg=180), ValueError, "max_angle"),
    ("frame='body'", lambda: FingertipVelocityMap(frame="body"), ValueError, "valid: world"),
    ("SuccessBonus('1')", lambda: SuccessBonus(gym.make(ANTIPODAL), "1"), TypeError, "bonus"),
]


@pytest.mark.parametrize(
    "make, error, fragment", [c[1:] for c in BAD_INPUTS], ids=[c[0] for c in BAD_INPUTS]
)
def test_bad_constructor_inputs_give_clear_errors(
    make: Callable[[], object], error: type[Exception], fragment: str
) -> None:
    with pytest.raises(error, match=fragment):
        make()


def test_legal_edge_inputs_work() -> None:
    """Inputs at the edges of what is allowed build and run."""
    env = gym.make(GRASP, objects=["box", "torus"], sizes=(np.int64(0),), pregrasp_error=3)
    drawn = set()
    for seed in range(6):
        env.reset(seed=seed)
        drawn.add((env.unwrapped.setup.obj.family, env.unwrapped.setup.size_index))
    assert drawn == {("box", 0), ("torus", -1)}
    assert env.unwrapped.sizes == (0,) and env.unwrapped.pregrasp_error == 3.0
    assert gym.make(GRASP, max_episode_seconds=3600, width=1, height=1).unwrapped.width == 1
    assert gym.make(ANTIPODAL, step_length=0.01, tolerance_deg=359.0).unwrapped.step_length == 0.01
    assert (
        sensors.Latency(200, 200.0).seconds == 1.0 and sensors.SampleHold(1000.0).rate_hz == 1000.0
    )


def test_frames_of_any_allowed_size_render() -> None:
    """The offscreen buffer is sized to the request: 1 x 1 and frames beyond MuJoCo's default
    640 x 480 buffer render at the asked size."""
    for width, height in ((1, 1), (800, 600)):
        env = gym.make(GRASP, render_mode="rgb_array", width=width, height=height)
        env.reset(seed=0)
        frame = env.render()
        assert frame.shape == (height, width, 3) and frame.dtype == np.uint8
        env.close()


# ---------------------------------------------------------------- no episode runs forever
@pytest.mark.parametrize("disturbance", ["none", "shake", "wrench"])
@pytest.mark.parametrize("substeps", [1, 100])
def test_the_longest_accepted_lift_test_ends(substeps: int, disturbance: str) -> None:
    """Every phase at its longest accepted length: the script still ends, in whole steps."""
    longest = MAX_PHASE_SECONDS
    config = GraspTaskConfig(
        substeps=substeps, squeeze_time=longest, raise_time=longest, hold_time=longest,
        shake_time=longest, shake_settle_time=longest, wrench_release_time=longest,
        wrench_torque_max=0.5, wrench_torque_rate=0.5 / longest,
        wrench_force_max=20.0, wrench_force_rate=20.0 / longest,
    )  # fmt: skip
    dt = substeps * 1e-3
    lift = LiftTest(config, dt, disturbance)
    tips = np.array([[0.0, -0.03, 0.1], [0.0, 0.03, 0.1]])
    phases = {"none": 3, "shake": 5, "wrench": 6}[disturbance]
    assert lift.total_steps == round(phases * longest / dt)
    steps = 0
    while not lift.done:
        lift.fingertip_twists(tips, np.zeros(2))
        steps += 1
        assert steps <= lift.total_steps, "the lift test does not end"
    assert steps == lift.total_steps


def test_lift_phase_times_off_the_control_step_fail_at_construction() -> None:
    with pytest.raises(ValueError, match="hold_time must be a positive multiple of the control"):
        GraspEnv(config=GraspTaskConfig(hold_time=1.0021))


def test_extreme_accepted_sensor_models_keep_observations_valid() -> None:
    """The harshest sensor every stage accepts, and the fastest and slowest rates, run whole
    episodes of random closing with valid observations (sensors.SampleHold(1e308) used to crash)."""
    harshest = sensors.TactileNoise(
        (
            sensors.MinForce(30.0),
            sensors.FalsePositive(1.0, force_newton=30.0),
            sensors.LocationNoise(math.pi),
            sensors.ForceNoise(30.0),
            sensors.ContactProbability(30.0, 30.0, logit_std=10.0),
            sensors.Dropout(1.0),
            sensors.SampleHold(1.0),
            sensors.Latency(1, 1.0),
        )
    )
    fastest = sensors.TactileNoise(
        (sensors.ForceNoise(0.0), sensors.SampleHold(1000.0), sensors.Latency(1000, 1000.0))
    )
    for noise in (harshest, fastest):
        env = gym.make(GRASP, tactile_noise=noise, max_episode_seconds=2.0)
        env.reset(seed=1)
        rng = np.random.default_rng(1)
        truncated = False
        while not truncated:
            obs, _, terminated, truncated, info = env.step(
                _actions(env.action_space, rng, "uniform")
            )
            _assert_valid(env, obs, repr(noise))
            assert not terminated
        env.close()
