"""Speed of the environments and controllers, side by side with anchors in the same run.

Timings on a shared machine are noisy: read the ratios between rows of one run, not the absolute
figures across runs.

    reflex-bench-speed
    reflex-bench-speed --steps 20000 --json results/bench_speed.json
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import mink
import numpy as np

from reflex_envs.benchmarking import resolve_policy
from reflex_envs.cli import check_extra, check_output
from reflex_envs.control import DEFAULT_COLLISION_PAIRS, FingertipController
from reflex_envs.envs.grasp import HOME_ARM
from reflex_envs.sim.robot import FINGERTIPS, JOINTS
from reflex_envs.sim.scene import build_controller_model


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=10_000, help="env steps per measurement")
    parser.add_argument("--calls", type=int, default=20_000, help="calls per function timing")
    parser.add_argument("--grasp-steps", type=int, default=3000, help="Grasp-v0 steps per rate")
    parser.add_argument("--resets", type=int, default=30, help="Grasp-v0 resets timed")
    parser.add_argument("--policy-steps", type=int, default=2000, help="ReflexPolicy calls timed")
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
    return args


def env_steps_per_second(env: gym.Env, steps: int, seed: int) -> float:
    """Random-action steps per second, resets included when an episode ends."""
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(min(steps, 5000))]
    env.reset(seed=seed)
    start = time.perf_counter()
    for i in range(steps):
        *_, terminated, truncated, _ = env.step(actions[i % len(actions)])
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def call_times_us(fn: Callable[[], object], calls: int) -> dict[str, float]:
    """Median and p99 of single calls [us] (each call timed on its own)."""
    for _ in range(min(calls, 1000)):
        fn()
    times = np.empty(calls)
    clock = time.perf_counter_ns
    for i in range(calls):
        t0 = clock()
        fn()
        times[i] = clock() - t0
    return {
        "median_us": float(np.median(times) / 1e3),
        "p99_us": float(np.percentile(times, 99) / 1e3),
    }


def qp_step_times_us(calls: int) -> dict[str, dict[str, float]]:
    """One eq. (6) step (kinematics, 18 collision rows, piqp) vs mink.solve_ik on the same task.

    Both track the same two fingertip velocities from the same configuration with joint
    position, velocity and collision limits; mink's variable is dq = v dt (its own formulation).
    The two are timed interleaved, three rounds, best median each (the machine is shared).
    """
    dt = 0.005
    q = np.concatenate([HOME_ARM, np.zeros(8)])
    v = np.array([[0.05, 0.0, -0.1], [-0.05, 0.0, -0.1]])  # fingertip velocities [m/s], world
    model = build_controller_model()
    ours = FingertipController(model)
    conf = mink.Configuration(model)
    tasks = [mink.FrameTask(t, "site", position_cost=1.0, orientation_cost=0.0) for t in FINGERTIPS]
    limits = [
        mink.ConfigurationLimit(model),
        mink.VelocityLimit(model, dict(zip(JOINTS, ours.robot.v_max, strict=True))),
        mink.CollisionAvoidanceLimit(
            model,
            [([a], [b]) for a, b in DEFAULT_COLLISION_PAIRS],
            minimum_distance_from_collisions=0.003,
            collision_detection_distance=0.05,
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

    rounds = {"reflex_qp": [], "mink_solve_ik": []}
    for _ in range(3):
        rounds["reflex_qp"].append(call_times_us(lambda: ours.track(q, v), calls))
        rounds["mink_solve_ik"].append(call_times_us(mink_step, calls))
    return {k: min(r, key=lambda t: t["median_us"]) for k, r in rounds.items()}


def grasp_reset_times_s(env: gym.Env, resets: int, seed: int) -> dict[str, float]:
    """Median and max of ``env.reset`` [s] (object draw, scene, reach to the pre-grasp)."""
    times = []
    for k in range(resets):
        start = time.perf_counter()
        env.reset(seed=seed + k)
        times.append(time.perf_counter() - start)
    return {"median_s": float(np.median(times)), "max_s": float(np.max(times))}


def reflex_predict_times_us(steps: int, seed: int) -> dict[str, float]:
    """ReflexPolicy("cfgd").predict [us] (estimation, mode logic, fields, QP) on real episodes.

    The env runs the "paper" sensor on the paper objects; only predict is timed, every call of a
    closing or adjusting step (lift-phase calls, which skip the QP, are left out).
    """
    env = gym.make("ReflexEnvs/Grasp-v0")
    policy = resolve_policy("cfgd")
    times: list[float] = []
    episode = 0
    while len(times) < steps:
        obs, _ = env.reset(seed=seed + episode)
        policy.reset()
        episode += 1
        done = False
        while not done and len(times) < steps:
            t0 = time.perf_counter_ns()
            action, _ = policy.predict(obs)
            elapsed = time.perf_counter_ns() - t0
            if action[15] <= 0:
                times.append(elapsed)
            obs, _, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
    arr = np.array(times) / 1e3
    return {"median_us": float(np.median(arr)), "p99_us": float(np.percentile(arr, 99))}


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    results: dict[str, object] = {
        "machine": f"{platform.processor() or platform.machine()}, "
        f"python {platform.python_version()}"
    }
    rows: list[tuple[str, str]] = []

    try:
        pusher = gym.make("Pusher-v5")
    except Exception as exc:  # noqa: BLE001 - the anchor is optional (gymnasium[mujoco] extras)
        rows.append(("Pusher-v5 (anchor)", f"unavailable: {exc}"))
    else:
        rate = env_steps_per_second(pusher, args.steps, args.seed)
        results["pusher_v5_steps_per_s"] = rate
        rows.append(("Pusher-v5 (anchor) steps/s", f"{rate:,.0f}"))

    for shape in ("mixed", "ellipsoid", "superquadric", "torus"):
        env = gym.make("ReflexEnvs/Antipodal-v0", shape=shape)
        rate = env_steps_per_second(env, args.steps, args.seed)
        results[f"antipodal_{shape}_steps_per_s"] = rate
        rows.append((f"Antipodal-v0 ({shape}) steps/s", f"{rate:,.0f}"))
    # The same ellipsoid episodes without Gymnasium's wrappers (TimeLimit, order and env checks).
    raw = gym.make("ReflexEnvs/Antipodal-v0", shape="ellipsoid")
    rate = env_steps_per_second(gym.wrappers.TimeLimit(raw.unwrapped, 1000), args.steps, args.seed)
    results["antipodal_ellipsoid_bare_steps_per_s"] = rate
    rows.append(("Antipodal-v0 (ellipsoid, TimeLimit only) steps/s", f"{rate:,.0f}"))

    env = gym.make("ReflexEnvs/Antipodal-v0")
    obs, _ = env.reset(seed=args.seed)
    c = obs["contact_point"].astype(float)
    n = obs["contact_normal"].astype(float)
    policy = resolve_policy("antipodal_cfgd")  # the CFGD field at its default speed 0.05
    field = call_times_us(lambda: policy.field(c, n), args.calls)
    results["cfgd_field_us"] = field
    rows.append(
        (
            "CFGD field eq. (8), one evaluation [us]",
            f"median {field['median_us']:.1f}, p99 {field['p99_us']:.1f}",
        )
    )
    pred = call_times_us(lambda: policy.predict(obs), args.calls)
    results["antipodal_policy_predict_us"] = pred
    rows.append(
        (
            "AntipodalPolicy.predict [us]",
            f"median {pred['median_us']:.1f}, p99 {pred['p99_us']:.1f}",
        )
    )

    grasp = gym.make("ReflexEnvs/Grasp-v0")
    rate = env_steps_per_second(grasp, args.grasp_steps, args.seed)
    results["grasp_random_steps_per_s"] = rate
    rows.append(("Grasp-v0 random actions steps/s", f"{rate:,.0f}"))
    # The same without lift requests: the policy phase alone (no scripted lift, no resets).
    no_lift = gym.wrappers.TransformAction(
        grasp, lambda a: np.concatenate([a[:15], [-1.0]]).astype(np.float32), grasp.action_space
    )
    rate = env_steps_per_second(no_lift, args.grasp_steps, args.seed)
    results["grasp_no_lift_steps_per_s"] = rate
    rows.append(("Grasp-v0 random joint actions, no lift, steps/s", f"{rate:,.0f}"))
    reset = grasp_reset_times_s(grasp, args.resets, args.seed)
    results["grasp_reset_s"] = reset
    rows.append(("Grasp-v0 reset [s]", f"median {reset['median_s']:.3f}, max {reset['max_s']:.3f}"))

    qp = qp_step_times_us(min(args.calls, 3000))
    results["qp_step_us"] = qp
    for name, label in (
        ("reflex_qp", "ReflexQP step, eq. (6)"),
        ("mink_solve_ik", "mink.solve_ik"),
    ):
        rows.append(
            (f"{label} [us]", f"median {qp[name]['median_us']:.0f}, p99 {qp[name]['p99_us']:.0f}")
        )
    speedup = qp["mink_solve_ik"]["median_us"] / qp["reflex_qp"]["median_us"]
    results["qp_speedup_over_mink"] = speedup
    rows.append(("mink.solve_ik / ReflexQP", f"{speedup:.1f}x"))

    pred = reflex_predict_times_us(args.policy_steps, args.seed)
    results["reflex_policy_predict_us"] = pred
    rows.append(("ReflexPolicy('cfgd').predict [us]",
                 f"median {pred['median_us']:.0f}, p99 {pred['p99_us']:.0f}"))  # fmt: skip

    if args.hardware_seconds > 0:
        from reflex_envs.hardware.latency import measure_loopback_latency

        lat = measure_loopback_latency(args.hardware_seconds)
        results["hardware_loopback"] = lat
        rows.append(
            (
                f"Hardware loopback state->command [ms] ({args.hardware_seconds:.0f} s)",
                f"p50 {lat['latency_p50_ms']:.2f}, p99 {lat['latency_p99_ms']:.2f}",
            )
        )
        rows.append(("Hardware loopback missed cycles", f"{100 * lat['missed_share']:.2f} %"))

    if "pusher_v5_steps_per_s" in results:
        ratio = results["grasp_random_steps_per_s"] / results["pusher_v5_steps_per_s"]
        results["grasp_over_pusher"] = ratio
        rows.append(("Grasp-v0 (random actions) / Pusher-v5", f"{ratio:.2f}x"))
        ratio = results["antipodal_mixed_steps_per_s"] / results["pusher_v5_steps_per_s"]
        results["antipodal_over_pusher"] = ratio
        rows.append(("Antipodal-v0 (mixed) / Pusher-v5", f"{ratio:.2f}x"))

    width = max(len(name) for name, _ in rows) + 2
    print(f"bench_speed on {results['machine']}")
    for name, value in rows:
        print(f"  {name.ljust(width)}{value}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
