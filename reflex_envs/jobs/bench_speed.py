"""Speed of the environments and controllers, each figure beside its denominator, from one run.

Every timed figure is divided by the figure it is read against, measured in the same run: the
physics floor of the same control steps (5 full mj_step + mj_forward on a copy of the env's
state just before each step; the env's own first substep starts at mj_step2 on its forwarded
state), one mj_step of the same scene, mink on the same QP, Pusher-v5, one env.
Timings on a shared machine are noisy: read the ratios, not the absolute figures across runs.

    reflex-bench-speed
    reflex-bench-speed --hardware-seconds 10 --json docs/data/bench_speed.json
"""

from __future__ import annotations

import json
import os
import platform
from pathlib import Path

import gymnasium as gym
import mink
import mujoco
import numpy as np

import reflex_envs  # noqa: F401  (registers the environments)
from reflex_envs.benchmarking import resolve_policy
from reflex_envs.benchmarking.speed import (
    CLOCK,
    Figures,
    FloorTimer,
    call_times_ns,
    env_step_us,
    integration_state,
    median_us,
    p99_us,
)
from reflex_envs.cli import check_extra, check_output, docstring_parser
from reflex_envs.control import DEFAULT_COLLISION_PAIRS, FingertipController
from reflex_envs.control.kinematics.mujoco_backend import MAX_DISTANCE
from reflex_envs.envs.grasp import HOME_ARM
from reflex_envs.envs.grasp_config import GraspTaskConfig
from reflex_envs.envs.grasp_interface import decode_action, encode_action
from reflex_envs.jobs.bench_speed_training import recipe_run, recipe_stack, training, vector_envs
from reflex_envs.sim.robot import FINGERTIPS, JOINTS
from reflex_envs.sim.scene import build_controller_model

TARGETS = {
    "grasp_step_no_lift_us": 1.5,
    "grasp_lift_step_us": 2.0,
    "reflex_predict_median_us": 7.0,
    "reflex_predict_p99_us": 25.0,
    "reflex_qp_median_us": 1 / 3,
    "grasp_async2_step_us": 1 / 1.6,
}
"""Aims as the largest ratio to each figure's denominator."""

SOLVER_CANDIDATES: dict[str, dict[str, object]] = {
    "shipped": {},
    "iterations=20": {"iterations": 20},
    "tolerance=1e-6": {"tolerance": 1e-6},
    "cone=pyramidal": {"cone": mujoco.mjtCone.mjCONE_PYRAMIDAL},
    "solver=CG": {"solver": mujoco.mjtSolver.mjSOL_CG},
    "noslip_iterations=0": {"noslip_iterations": 0},
    "noslip_iterations=1": {"noslip_iterations": 1},
    "noslip_iterations=5": {"noslip_iterations": 5},
    "noslip_iterations=10": {"noslip_iterations": 10},
    "jacobian=dense": {"jacobian": mujoco.mjtJacobian.mjJAC_DENSE},
    "jacobian=sparse": {"jacobian": mujoco.mjtJacobian.mjJAC_SPARSE},
}
"""Simulator settings timed on a copy of the Grasp scene (the shipped MJCF is unchanged: Newton,
100 iterations, tolerance 1e-8, elliptic cone, 3 noslip iterations, jacobian auto)."""


def parse_args(argv: list[str] | None = None):
    parser = docstring_parser(__doc__)
    parser.add_argument("--steps", type=int, default=10_000, help="Pusher/Antipodal env steps")
    parser.add_argument("--calls", type=int, default=20_000, help="calls per function timing")
    parser.add_argument("--grasp-steps", type=int, default=3000, help="timed Grasp-v0 steps")
    parser.add_argument("--lift-episodes", type=int, default=4, help="lift tests timed")
    parser.add_argument("--resets", type=int, default=30, help="Grasp-v0 resets timed")
    parser.add_argument("--policy-steps", type=int, default=2000, help="ReflexPolicy calls timed")
    parser.add_argument("--qp-calls", type=int, default=3000, help="QP / mink calls per round")
    parser.add_argument(
        "--vector-steps", type=int, default=1000,
        help="vector env steps, and agent steps of the recipe's env stack",
    )  # fmt: skip
    parser.add_argument(
        "--train-timesteps", type=int, default=4096,
        help="agent steps of the shipped ppo_grasp recipe's training run; 0 skips it",
    )  # fmt: skip
    parser.add_argument(
        "--hardware-seconds", type=float, default=60.0,
        help="loopback run of the hardware protocol at 200 Hz [s]; 0 skips it",
    )  # fmt: skip
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, help="write the figures here")
    args = parser.parse_args(argv)
    check_output(parser, "--json", args.json)
    if args.hardware_seconds > 0:
        check_extra(parser, "hardware", "zmq", "msgspec", purpose="--hardware-seconds > 0")
    if args.train_timesteps > 0:
        check_extra(parser, "rl", "stable_baselines3", purpose="--train-timesteps > 0")
    return args


def no_lift(action: np.ndarray) -> np.ndarray:
    """The action with the lift request off."""
    return encode_action(decode_action(action)[0], lift=False)


def grasp_steps(figures: Figures, env: gym.Env, steps: int, seed: int) -> None:
    """Grasp-v0 steps with random joint actions and no lift, each beside its physics floor."""
    unwrapped = env.unwrapped
    env.action_space.seed(seed)
    floor = FloorTimer.new(unwrapped.config.substeps)
    step_ns = []
    env.reset(seed=seed)
    while len(step_ns) < steps:
        action = no_lift(env.action_space.sample())
        ctrl = unwrapped.data.ctrl.copy()
        ctrl[unwrapped.robot.actuator_ids] = decode_action(action)[0] * unwrapped.robot.v_max
        floor.time(unwrapped.model, unwrapped.data, ctrl)
        t0 = CLOCK()
        *_, terminated, truncated, _ = env.step(action)
        step_ns.append(CLOCK() - t0)
        if terminated or truncated:
            env.reset()
    figures.add("mj_step_us", "mj_step, Grasp scene (random joint actions)",
                median_us(floor.mj_step_ns), "us")  # fmt: skip
    figures.add("grasp_floor_us", "physics floor, 5 mj_step + mj_forward",
                median_us(floor.floor_ns), "us", "mj_step_us")  # fmt: skip
    figures.add("grasp_step_no_lift_us", "Grasp-v0 step, random joint actions, no lift",
                median_us(step_ns), "us", "grasp_floor_us")  # fmt: skip


def lift_steps(figures: Figures, env: gym.Env, episodes: int, seed: int) -> None:
    """Steps of the scripted lift test (a QP per step) beside their physics floor."""
    unwrapped = env.unwrapped
    env.action_space.seed(seed)
    floor = FloorTimer.new(unwrapped.config.substeps)
    step_ns = []
    for k in range(episodes):
        env.reset(seed=seed + k)
        for _ in range(20):  # close a little first
            env.step(no_lift(env.action_space.sample()))
        action = encode_action(decode_action(env.action_space.sample())[0], lift=True)
        done = False
        while not done:
            floor.time(unwrapped.model, unwrapped.data, None)
            t0 = CLOCK()
            *_, terminated, truncated, _ = env.step(action)
            step_ns.append(CLOCK() - t0)
            done = terminated or truncated
    figures.add("grasp_lift_floor_us", "physics floor of the lift-test steps",
                median_us(floor.floor_ns), "us", "mj_step_us")  # fmt: skip
    figures.add("grasp_lift_step_us", "Grasp-v0 lift-test step (QP each step)",
                median_us(step_ns), "us", "grasp_lift_floor_us")  # fmt: skip


def reflex_predict(
    figures: Figures, steps: int, seed: int
) -> tuple[mujoco.MjModel, list[np.ndarray]]:
    """ReflexPolicy("cfgd").predict in its QP modes (closing, adjusting) on real episodes.

    Beside each call, one mj_step of a copy of the scene's state is timed: with the object in
    the hand it costs about twice the mj_step of random joint actions, which is the
    denominator (the stricter ratio).
    Returns the first episode's scene and its integration states (for the solver candidates).
    """
    env = gym.make("ReflexEnvs/Grasp-v0")
    unwrapped = env.unwrapped
    policy = resolve_policy("cfgd")
    floor = FloorTimer.new(1)
    times: list[float] = []
    states: list[np.ndarray] = []
    episode = 0
    while len(times) < steps:
        obs, _ = env.reset(seed=seed + episode)
        policy.reset()
        done = False
        while not done and len(times) < steps:
            floor.time(unwrapped.model, unwrapped.data, None)
            if episode == 0:
                scene = unwrapped.model
                states.append(integration_state(unwrapped.model, unwrapped.data))
            t0 = CLOCK()
            action, _ = policy.predict(obs)
            elapsed = CLOCK() - t0
            if action[15] <= 0:  # lift-phase calls skip the QP
                times.append(elapsed)
            obs, _, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
        episode += 1
    figures.add("mj_step_reflex_us", "mj_step, Grasp scene (reflex episodes, in contact)",
                median_us(floor.mj_step_ns), "us", "mj_step_us")  # fmt: skip
    # Against the scene's mj_step without grasp contacts (the cheaper one): the stricter ratio.
    figures.add("reflex_predict_median_us", "ReflexPolicy('cfgd').predict, QP modes, median",
                median_us(times), "us", "mj_step_us")  # fmt: skip
    figures.add("reflex_predict_p99_us", "ReflexPolicy('cfgd').predict, QP modes, p99",
                p99_us(times), "us", "mj_step_us")  # fmt: skip
    env.close()
    return scene, states


def qp_against_mink(figures: Figures, checks: dict, calls: int) -> None:
    """One eq. (6) step vs mink.solve_ik (piqp) on the same tasks and limits.

    Both track two fingertip velocities from one configuration under the joint velocity box,
    the joint position box over the horizon H and all 18 collision rows over H. mink's variable
    is dq = qdot dt: its position gain dt / H bounds dq by (q_lim - q) dt / H and its collision
    gain dt^2 / H bounds n.J dq by (d - eps) dt / H, the same bounds as ours; its collision
    detection distance covers every pair (a finite bound on every row, as ours). Timed
    interleaved, three rounds, best median each (the machine is shared). The checks give each
    solution's fingertip velocity error: both track the task; their joint velocities differ in
    the damping-only directions, which mink's dq variable leaves below piqp's tolerances.
    """
    dt, horizon, margin = 0.005, 0.05, 0.003
    q = np.concatenate([HOME_ARM, np.zeros(8)])
    v = np.array([[0.05, 0.0, -0.1], [-0.05, 0.0, -0.1]])  # fingertip velocities [m/s], world
    model = build_controller_model()
    ours = FingertipController(model, horizon=horizon, min_distance=margin)
    conf = mink.Configuration(model)
    tasks = [mink.FrameTask(t, "site", position_cost=1.0, orientation_cost=0.0) for t in FINGERTIPS]
    limits = [
        mink.ConfigurationLimit(model, gain=dt / horizon),
        mink.VelocityLimit(model, dict(zip(JOINTS, ours.robot.v_max, strict=True))),
        mink.CollisionAvoidanceLimit(
            model,
            [([a], [b]) for a, b in DEFAULT_COLLISION_PAIRS],
            gain=dt * dt / horizon,
            minimum_distance_from_collisions=margin,
            collision_detection_distance=MAX_DISTANCE,
        ),
    ]

    def mink_step() -> np.ndarray:
        conf.update(q)
        for task, tip, vel in zip(tasks, FINGERTIPS, v, strict=True):
            pose = conf.get_transform_frame_to_world(tip, "site")
            task.set_target(
                mink.SE3.from_rotation_and_translation(
                    pose.rotation(), pose.translation() + vel * dt
                )
            )
        return mink.solve_ik(conf, tasks, dt, "piqp", damping=1e-6, limits=limits)

    solutions = {"ours": ours.track(q, v).qdot, "mink": mink_step()}  # ours updates q
    jacobian = np.vstack([ours.kinematics.site_jacobian(tip)[:3] for tip in FINGERTIPS])
    for name, qdot in solutions.items():
        error = np.abs(jacobian @ qdot - v.reshape(-1)).max()
        checks[f"qp_{name}_fingertip_velocity_error_m_s"] = float(error)
    rounds: dict[str, list[np.ndarray]] = {"ours": [], "mink": []}
    for _ in range(3):
        rounds["ours"].append(call_times_ns(lambda: ours.track(q, v), calls))
        rounds["mink"].append(call_times_ns(mink_step, calls))
    best = {k: min(r, key=np.median) for k, r in rounds.items()}
    figures.add("mink_median_us", "mink.solve_ik (piqp), same QP, median",
                median_us(best["mink"]), "us")  # fmt: skip
    figures.add("mink_p99_us", "mink.solve_ik (piqp), same QP, p99",
                p99_us(best["mink"]), "us")  # fmt: skip
    figures.add("reflex_qp_median_us", "ReflexQP step eq. (6), median",
                median_us(best["ours"]), "us", "mink_median_us")  # fmt: skip
    figures.add("reflex_qp_p99_us", "ReflexQP step eq. (6), p99",
                p99_us(best["ours"]), "us", "mink_p99_us")  # fmt: skip


def solver_candidates(figures: Figures, model: mujoco.MjModel, states: list[np.ndarray]) -> None:
    """mj_step of the Grasp scene under candidate simulator settings, round robin, 3 rounds."""
    import copy

    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    runs = {}
    for name, settings in SOLVER_CANDIDATES.items():
        candidate = copy.deepcopy(model)
        for field, value in settings.items():
            setattr(candidate.opt, field, value)
        runs[name] = (candidate, mujoco.MjData(candidate), [])
    for _ in range(3):
        for candidate, data, times in runs.values():
            for state in states:
                mujoco.mj_setState(candidate, data, state, spec)
                t0 = CLOCK()
                mujoco.mj_step(candidate, data)
                times.append(CLOCK() - t0)
    for name, (_, _, times) in runs.items():
        key = "solver_shipped_us" if name == "shipped" else f"solver_{name}_us"
        den = None if name == "shipped" else "solver_shipped_us"
        figures.add(key, f"mj_step, reflex episode states, {name}", median_us(times), "us", den)


def anchors_and_antipodal(figures: Figures, args) -> None:
    try:
        pusher = gym.make("Pusher-v5")
    except Exception as exc:  # noqa: BLE001 - the anchor needs gymnasium[mujoco]
        raise SystemExit(f"the Pusher-v5 anchor is unavailable: {exc}") from exc
    figures.add("pusher_step_us", "Pusher-v5 step (anchor), random actions",
                env_step_us(pusher, args.steps, args.seed), "us")  # fmt: skip
    for shape in ("mixed", "ellipsoid", "superquadric", "torus"):
        env = gym.make("ReflexEnvs/Antipodal-v0", shape=shape)
        figures.add(f"antipodal_{shape}_step_us", f"Antipodal-v0 ({shape}) step",
                    env_step_us(env, args.steps, args.seed), "us", "pusher_step_us")  # fmt: skip


def antipodal_policy(figures: Figures, args) -> None:
    env = gym.make("ReflexEnvs/Antipodal-v0")
    obs, _ = env.reset(seed=args.seed)
    c = obs["contact_point"].astype(float)
    n = obs["contact_normal"].astype(float)
    policy = resolve_policy("antipodal_cfgd")  # the CFGD field at its default speed 0.05
    field = call_times_ns(lambda: policy.field(c, n), args.calls)
    figures.add("cfgd_field_us", "CFGD field eq. (8), one evaluation, median",
                median_us(field), "us", "mj_step_us")  # fmt: skip
    pred = call_times_ns(lambda: policy.predict(obs), args.calls)
    figures.add("antipodal_predict_us", "AntipodalPolicy.predict, median",
                median_us(pred), "us", "mj_step_us")  # fmt: skip


def grasp_rates(figures: Figures, env: gym.Env, args) -> None:
    figures.add("grasp_random_step_us", "Grasp-v0 step, random actions (lifts, resets)",
                env_step_us(env, args.grasp_steps, args.seed), "us", "pusher_step_us")  # fmt: skip
    times = []
    for k in range(args.resets):
        t0 = CLOCK()
        env.reset(seed=args.seed + k)
        times.append(CLOCK() - t0)
    figures.add("grasp_reset_us", "Grasp-v0 reset (object, scene, reach), median",
                median_us(times), "us", "grasp_step_no_lift_us")  # fmt: skip


def hardware(figures: Figures, checks: dict, seconds: float) -> None:
    from reflex_envs.hardware.latency import measure_loopback_latency

    lat = measure_loopback_latency(seconds)
    period_ms = GraspTaskConfig().substeps * build_controller_model().opt.timestep * 1e3
    figures.add("control_period_ms", "control period", period_ms, "ms")
    figures.add("hardware_p50_ms", f"hardware loopback state->command p50 ({seconds:.0f} s)",
                lat["latency_p50_ms"], "ms", "control_period_ms")  # fmt: skip
    figures.add("hardware_p99_ms", f"hardware loopback state->command p99 ({seconds:.0f} s)",
                lat["latency_p99_ms"], "ms", "control_period_ms")  # fmt: skip
    checks["hardware_missed_cycles_share"] = float(lat["missed_share"])


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    figures = Figures()
    checks: dict[str, float] = {}
    anchors_and_antipodal(figures, args)
    grasp = gym.make("ReflexEnvs/Grasp-v0")
    grasp_steps(figures, grasp, args.grasp_steps, args.seed)
    antipodal_policy(figures, args)
    lift_steps(figures, grasp, args.lift_episodes, args.seed)
    grasp_rates(figures, grasp, args)
    solver_candidates(figures, *reflex_predict(figures, args.policy_steps, args.seed))
    qp_against_mink(figures, checks, args.qp_calls)
    checks["load_average_1min_before_vector_envs"] = os.getloadavg()[0]  # other processes
    vector_envs(figures, args.vector_steps, args.seed)
    if args.train_timesteps > 0:
        run = recipe_run()
        recipe_stack(figures, run, args.vector_steps, args.seed)
        training(figures, checks, run, args.train_timesteps)
    if args.hardware_seconds > 0:
        hardware(figures, checks, args.hardware_seconds)

    results = {
        "machine": f"{platform.processor() or platform.machine()}, "
        f"python {platform.python_version()}, mujoco {mujoco.__version__}",
        "figures": figures.as_json(),
        "targets": {k: v for k, v in TARGETS.items() if k in figures.items},
        "checks": checks,
    }
    print(f"bench_speed on {results['machine']}")
    for row in figures.table():
        print(f"  {row}")
    print("aims (ratio to the denominator):")
    for key, limit in results["targets"].items():
        ratio = figures.items[key].ratio
        verdict = "meets" if ratio <= limit else "misses"
        print(f"  {figures.items[key].label}: {ratio:.2f}x, aim <= {limit:.2f}x: {verdict}")
    for key, value in checks.items():
        print(f"  {key}: {value:.3g}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
