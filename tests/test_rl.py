"""RL plumbing: env checks, the learning wrappers, tiny training runs and the shipped models."""

from __future__ import annotations

import importlib.util
import json
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium import spaces
from stable_baselines3.common.env_checker import check_env
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

import reflex_envs  # noqa: F401  (registers the environments)
from policies import LearnedPolicy, PinchClosePolicy, learned
from reflex_envs.control import SOLVED
from reflex_envs.envs.grasp_interface import LIFT_INDEX, grasp_action_space
from reflex_envs.envs.wrappers import (
    AutoLift,
    AutoLiftMap,
    ClosingReward,
    FastForwardLift,
    FingertipVelocityAction,
    FingertipVelocityMap,
    SuccessBonus,
    WrapperSpec,
    action_maps,
    lift_criterion,
    pinch_frames,
    wrap,
)
from reflex_envs.evaluation import run_episode
from reflex_envs.registration import ENV_SPECS
from reflex_envs.training import cli
from reflex_envs.training.run import train

ROOT = Path(__file__).resolve().parents[1]
SIM_IDS = [env_id for env_id in ENV_SPECS if env_id != "ReflexEnvs/GraspHardware-v0"]
ALLOWED_WARNING = "unconventional shape"
"""SB3's note on (2, 3) observation boxes, which MultiInputPolicy flattens itself."""


def _check_quietly(env: gym.Env) -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, warn=True)
    other = [str(w.message) for w in caught if ALLOWED_WARNING not in str(w.message)]
    assert not other, other


@pytest.mark.parametrize("env_id", SIM_IDS)
def test_check_env(env_id: str) -> None:
    _check_quietly(gym.make(env_id))


def test_check_env_hardware_id_against_the_sim_server() -> None:
    from reflex_envs.hardware import RobotServer, SimDriver

    driver = SimDriver(tactile_noise="paper")
    with RobotServer(driver, port=0) as server:
        env = gym.make("ReflexEnvs/GraspHardware-v0", endpoint=server.endpoint)
        try:
            _check_quietly(env)
        finally:
            env.close()
    driver.close()


def test_check_env_wrapped_grasp() -> None:
    env = AutoLift(FingertipVelocityAction(FastForwardLift(gym.make("ReflexEnvs/Grasp-v0"))))
    assert env.action_space.shape == (6,)
    _check_quietly(env)


# ---------------------------------------------------------------- fingertip velocity actions
def _fingertip_positions(model: mujoco.MjModel, q: np.ndarray, site_ids: np.ndarray) -> np.ndarray:
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    return data.site_xpos[site_ids].copy()


def test_fingertip_velocity_tracks_a_feasible_velocity_through_the_qp() -> None:
    env = gym.make("ReflexEnvs/Grasp-v0")
    obs, _ = env.reset(seed=3)
    action_map = FingertipVelocityMap(speed=0.1)
    robot, model = action_map.controller.robot, action_map.controller.model
    # Fingertips toward each other at 2 cm/s: well inside every limit at the pre-grasp.
    gap = obs["fingertip_pos"][1] - obs["fingertip_pos"][0]
    v = 0.02 * np.stack([gap, -gap]) / np.linalg.norm(gap)
    action = np.append(v.reshape(-1) / 0.1, -1.0).astype(np.float32)
    inner = action_map(obs, action)
    assert inner.shape == (16,) and inner[LIFT_INDEX] == -1.0 and action_map.last_status == SOLVED
    assert np.all(np.abs(inner[:15]) <= 1.0)
    qdot = inner[:15] * robot.v_max
    q = obs["qpos"].astype(float)
    dt = 1e-5
    x0 = _fingertip_positions(model, q, robot.fingertip_site_ids)
    x1 = _fingertip_positions(model, q + dt * qdot, robot.fingertip_site_ids)
    np.testing.assert_allclose((x1 - x0) / dt, v, atol=1e-3)  # m/s


def test_fingertip_velocity_wrapper_sends_the_maps_action() -> None:
    class Recorder(gym.Wrapper):
        def step(self, action: np.ndarray) -> Any:
            self.last_action = np.array(action)
            return self.env.step(action)

    recorder = Recorder(gym.make("ReflexEnvs/Grasp-v0"))
    env = FingertipVelocityAction(recorder, speed=0.05)
    obs, _ = env.reset(seed=0)
    action = np.array([0.0, 0.3, 0.0, 0.0, -0.3, 0.0, -1.0], dtype=np.float32)
    expected = FingertipVelocityMap(speed=0.05)(obs, action)
    _, _, _, _, info = env.step(action)
    np.testing.assert_allclose(recorder.last_action, expected, atol=1e-6)
    assert info["action_qp_status"] == SOLVED


def test_pinch_frame_closes_along_the_fingertip_axis() -> None:
    tips = np.array([[0.45, 0.05, 0.03], [0.44, -0.09, 0.05]])
    frames = pinch_frames(tips)
    for frame in frames:
        np.testing.assert_allclose(frame @ frame.T, np.eye(3), atol=1e-12)
        assert frame[2, 2] > 0.9  # "up" is nearly world z
    action_map = FingertipVelocityMap(speed=0.1, frame="pinch")
    close = np.array([1.0, 0, 0, 1.0, 0, 0, -1.0])
    v = action_map.fingertip_velocity({"fingertip_pos": tips}, close)
    axis = (tips[1] - tips[0]) / np.linalg.norm(tips[1] - tips[0])
    np.testing.assert_allclose(v, 0.1 * np.stack([axis, -axis]), atol=1e-12)


def test_fingertip_velocity_rejects_bad_arguments() -> None:
    with pytest.raises(ValueError, match="speed"):
        FingertipVelocityMap(speed=0.0)
    with pytest.raises(ValueError, match="valid: world, pinch"):
        FingertipVelocityMap(frame="palm")
    with pytest.raises(ValueError, match="Grasp action space"):
        FingertipVelocityAction(gym.make("ReflexEnvs/Antipodal-v0"))


# ---------------------------------------------------------------- auto lift
def _contacts(mean_angle_deg: float, prob: tuple[float, float]) -> dict[str, np.ndarray]:
    """Two contacts 4 cm apart along y whose normals tilt by the angle: phi_1 = phi_2."""
    t = np.deg2rad(mean_angle_deg)
    return {
        "tactile_prob": np.array(prob, dtype=np.float32),
        "contact_point": np.array([[0, -0.02, 0], [0, 0.02, 0]], dtype=np.float32),
        "contact_normal": np.array(
            [[0, np.cos(t), np.sin(t)], [0, -np.cos(t), np.sin(t)]], dtype=np.float32
        ),
    }


class ReplayEnv(gym.Env):
    """Serves scripted Grasp-like observations and records the actions it receives."""

    def __init__(self, observations: list[dict[str, np.ndarray]]) -> None:
        self.observations = observations
        self.observation_space = spaces.Dict(
            {k: spaces.Box(-1.0, 1.0, v.shape, np.float32) for k, v in observations[0].items()}
        )
        self.action_space = grasp_action_space()
        self.actions: list[np.ndarray] = []

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> Any:
        self.actions.clear()
        return self.observations[0], {}

    def step(self, action: np.ndarray) -> Any:
        self.actions.append(np.array(action))
        done = len(self.actions) == len(self.observations) - 1
        return self.observations[len(self.actions)], 0.0, done, False, {"is_success": done}


def test_auto_lift_fires_exactly_when_the_criterion_holds() -> None:
    script = [
        _contacts(0.0, (0.0, 0.0)),  # no contact
        _contacts(3.0, (0.9, 0.4)),  # one fingertip only
        _contacts(10.5, (0.9, 0.9)),  # both, just above 10 degrees
        _contacts(9.5, (0.9, 0.9)),  # both, just below
        _contacts(9.5, (0.6, 0.9)),
        _contacts(40.0, (0.9, 0.9)),
    ]
    inner = ReplayEnv(script)
    env = AutoLift(inner, max_angle_deg=10.0)
    assert env.action_space.shape == (15,)
    env.reset()
    for _ in range(len(script) - 1):
        env.step(np.zeros(15, dtype=np.float32))
    lifts = [float(a[LIFT_INDEX]) for a in inner.actions]
    assert lifts == [-1.0, -1.0, -1.0, 1.0, 1.0]  # decided on the observation before each step
    assert [lift_criterion(o) for o in script[:-1]] == [a > 0 for a in lifts]


def test_auto_lift_keeps_the_agents_action_and_validates() -> None:
    out = AutoLiftMap()(_contacts(0.0, (1.0, 1.0)), np.arange(6, dtype=np.float32))
    np.testing.assert_array_equal(out, [0, 1, 2, 3, 4, 5, 1])
    with pytest.raises(ValueError, match="max_angle_deg"):
        AutoLiftMap(max_angle_deg=0.0)


def test_fast_forward_lift_runs_the_lift_test_in_one_step() -> None:
    env = FastForwardLift(gym.make("ReflexEnvs/Grasp-v0", tactile_noise="none"))
    env.reset(seed=1)
    lift = np.zeros(16, dtype=np.float32)
    lift[LIFT_INDEX] = 1.0
    _, _, terminated, truncated, info = env.step(lift)
    assert terminated and not truncated
    assert info["lift_steps"] > 100 and "is_success" in info


def test_success_bonus_and_step_cost() -> None:
    env = SuccessBonus(ReplayEnv([_contacts(0.0, (0.0, 0.0))] * 3), bonus=2.0, step_cost=0.5)
    env.reset()
    assert env.step(np.zeros(16))[1] == -0.5
    assert env.step(np.zeros(16))[1] == 1.5


def test_closing_reward_pays_the_decrease_of_the_fingertip_gap() -> None:
    env = ClosingReward(gym.make("ReflexEnvs/Grasp-v0"), weight=25.0)
    obs, _ = env.reset(seed=2)
    close = np.zeros(16, dtype=np.float32)
    close[[9, 13]] = 0.5  # both PIP joints flex: the fingertips approach
    for _ in range(5):
        gap = ClosingReward.gap(obs)
        obs, reward, _, _, info = env.step(close)
        env_reward = sum(v for k, v in info.items() if k.startswith("reward_"))
        assert ClosingReward.gap(obs) < gap
        assert reward == pytest.approx(env_reward + 25.0 * (gap - ClosingReward.gap(obs)))


def test_wrapper_specs_build_the_stack_and_the_deployment_maps() -> None:
    specs = [
        WrapperSpec("fast_forward_lift"),
        WrapperSpec("fingertip_velocity", {"speed": 0.05, "frame": "pinch"}),
        WrapperSpec("auto_lift", {"max_angle_deg": 12.0}),
        WrapperSpec("success_bonus", {"bonus": 1.0}),
    ]
    env = wrap(gym.make("ReflexEnvs/Grasp-v0"), specs)
    assert env.action_space.shape == (6,)
    maps = action_maps(specs)
    assert [type(m) for m in maps] == [FingertipVelocityMap, AutoLiftMap]
    assert maps[0].speed == 0.05 and maps[0].frame == "pinch" and maps[1].max_angle_deg == 12.0
    with pytest.raises(ValueError, match="valid: fast_forward_lift"):
        wrap(env, [WrapperSpec("frame_stack")])


def test_observation_normalizer_matches_vec_normalize() -> None:
    venv = VecNormalize(DummyVecEnv([lambda: gym.make("ReflexEnvs/Antipodal-v0")]))
    venv.seed(0)
    venv.reset()
    for _ in range(50):
        venv.step(np.random.default_rng(0).uniform(-1, 1, (1, 2, 3)))
    raw = venv.get_original_obs()
    frozen = learned.ObservationNormalizer.from_vec_normalize(venv)
    again = learned.ObservationNormalizer.from_json(json.loads(json.dumps(frozen.to_json())))
    for key, value in venv.normalize_obs(raw).items():
        np.testing.assert_allclose(again(raw)[key], value, rtol=1e-6, atol=1e-6)


# ---------------------------------------------------------------- training and models
TINY = {
    "ReflexEnvs/Antipodal-v0": ["--env-kwargs", '{"tolerance_deg": 60}'],  # short episodes
    "ReflexEnvs/Grasp-v0": [
        "--fingertip-velocity", "--fingertip-frame", "pinch", "--auto-lift", "--fast-forward-lift",
        "--closing-reward", "25",
        "--env-kwargs", '{"max_episode_seconds": 0.3}',
    ],
}  # fmt: skip


@pytest.mark.parametrize("algo", ["ppo", "sac"])
@pytest.mark.parametrize("env_id", list(TINY))
def test_tiny_training_run_saves_a_model_that_reloads(
    algo: str, env_id: str, tmp_path: Path
) -> None:
    args = ["--smoke", "--algo", algo, "--env", env_id, "--out", str(tmp_path), "--no-progress"]
    assert cli.main([*args, *TINY[env_id], "--plot", str(tmp_path / "curve.png")]) == 0
    run = json.loads((tmp_path / "model.json").read_text())
    assert run["algo"] == algo and run["env_id"] == env_id
    assert run["budget"]["timesteps"] >= 256 and run["wall_time_s"] > 0
    assert run["eval_curve"] and {"timesteps", "success_rate", "mean_return"} <= set(
        run["eval_curve"][0]
    )
    # The final evaluation is the saved model's own: rerun on its seeds, it gives its figures.
    final = run["final"]["learned"]
    seeds = range(final["first_seed"], final["first_seed"] + final["episodes"])
    saved = learned.load_file(tmp_path / "model.zip")
    episodes = [run_episode(gym.make(env_id, **run["env_kwargs"]), saved, s) for s in seeds]
    assert final["success_rate"] == np.mean([e.is_success for e in episodes])
    assert final["mean_return"] == pytest.approx(np.mean([e.episode_return for e in episodes]))
    assert (tmp_path / "curve.png").stat().st_size > 5_000
    assert list((tmp_path / "checkpoints").glob("*.zip"))

    policy = learned.load_file(tmp_path / "model.zip")
    reloaded = learned.load_file(tmp_path / "model.zip")
    env = gym.make(env_id, **run["env_kwargs"])
    obs, _ = env.reset(seed=5)
    for _ in range(5):
        action, _ = policy.predict(obs)
        np.testing.assert_array_equal(action, reloaded.predict(obs)[0])
        assert env.action_space.contains(np.asarray(action, dtype=np.float32))
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            obs, _ = env.reset()


def test_saved_model_reloads_with_the_same_actions_single_and_batched(tmp_path: Path) -> None:
    grasp = ["--env", "ReflexEnvs/Grasp-v0", *TINY["ReflexEnvs/Grasp-v0"]]
    args = cli.parse_args(["--smoke", "--no-progress", *grasp])
    trained, _ = train(args, tmp_path, "test")
    reloaded = learned.load_file(tmp_path / "model.zip")
    env = gym.make("ReflexEnvs/Grasp-v0")
    observations = [env.reset(seed=s)[0] for s in (0, 1)]
    for obs in observations:
        np.testing.assert_array_equal(reloaded.predict(obs)[0], trained.predict(obs)[0])
    batch = {k: np.stack([o[k] for o in observations]) for k in observations[0]}
    actions, _ = reloaded.predict(batch)
    assert actions.shape == (2, 16)
    for obs, action in zip(observations, actions, strict=True):
        np.testing.assert_allclose(action, reloaded.predict(obs)[0], atol=1e-6)


def test_benchmark_loads_a_train_rl_model_file_with_its_wrappers(tmp_path: Path) -> None:
    from reflex_envs.benchmarking import resolve_policy

    grasp = ["--env", "ReflexEnvs/Grasp-v0", *TINY["ReflexEnvs/Grasp-v0"]]
    trained, _ = train(cli.parse_args(["--smoke", "--no-progress", *grasp]), tmp_path, "test")
    policy = resolve_policy(str(tmp_path / "model.zip"))
    assert isinstance(policy, LearnedPolicy)
    obs, _ = gym.make("ReflexEnvs/Grasp-v0").reset(seed=3)
    action, _ = policy.predict(obs)
    assert action.shape == (16,)
    np.testing.assert_array_equal(action, trained.predict(obs)[0])


def test_tensorboard_flag_needs_the_package() -> None:
    if importlib.util.find_spec("tensorboard") is not None:
        pytest.skip("tensorboard is installed")
    with pytest.raises(SystemExit):
        cli.parse_args(["--tensorboard", "tb"])


def test_shipped_models_load_by_name_and_run() -> None:
    # the RL models; the behaviour-cloning ones (algo "bc") are tested in test_bc.py
    names = [n for n in learned.available() if learned.model_info(n)["algo"] != "bc"]
    envs = {learned.model_info(name)["env_id"] for name in names}
    assert {"ReflexEnvs/Antipodal-v0", "ReflexEnvs/Grasp-v0"} <= envs
    for name in names:
        info = learned.model_info(name)
        assert (learned.MODELS_DIR / f"{name}.zip").stat().st_size < 2_000_000
        assert info["command"].startswith("python scripts/train_rl.py")
        assert info["budget"]["timesteps"] > 0 and "success_rate" in info["final"]["learned"]
        policy = learned.load(name)
        env = gym.make(info["env_id"], **info["env_kwargs"])
        obs, _ = env.reset(seed=0)
        for _ in range(10):
            action, _ = policy.predict(obs)
            assert env.action_space.contains(np.asarray(action, dtype=np.float32))
            obs, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                break
    with pytest.raises(ValueError, match="available"):
        learned.load("no_such_model")


def test_benchmark_resolves_shipped_models_by_name() -> None:
    from reflex_envs.benchmarking import resolve_policy

    for name in learned.available():
        assert isinstance(resolve_policy(name), learned.LearnedPolicy)


def test_pinch_closer_closes_the_hand_and_lifts_on_the_criterion() -> None:
    from reflex_envs.benchmarking import resolve_policy

    policy = resolve_policy("close25")
    assert isinstance(policy, PinchClosePolicy)
    assert policy.lift_map.max_angle_deg == 25.0
    env = gym.make("ReflexEnvs/Grasp-v0")
    obs, _ = env.reset(seed=1)
    gap0 = np.linalg.norm(np.subtract(*obs["fingertip_pos"]))
    for _ in range(20):
        action, _ = policy.predict(obs)
        assert action.shape == (16,) and action[LIFT_INDEX] == -1.0  # no contact yet: no lift
        obs, *_ = env.step(action)
    assert np.linalg.norm(np.subtract(*obs["fingertip_pos"])) < gap0 - 0.006  # 0.1 s at 2x5 cm/s
    touching = dict(obs, tactile_prob=np.ones(2, np.float32))
    touching["contact_point"] = np.array([[0.0, -0.02, 0.0], [0.0, 0.02, 0.0]])
    touching["contact_normal"] = np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]])  # antipodal
    assert policy.predict(touching)[0][LIFT_INDEX] == 1.0
