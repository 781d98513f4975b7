#!/usr/bin/env python
"""Speed of the environments and controllers, side by side with anchors in the same run.

Timings on a shared machine are noisy: read the ratios between rows of one run, not the absolute
figures across runs.

    python scripts/bench_speed.py
    python scripts/bench_speed.py --steps 20000 --json results/bench_speed.json
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np

import reflex_envs  # noqa: F401  (registers the environments)
from policies import AntipodalPolicy
from policies.reflex.fields import cfgd_velocity


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=10_000, help="env steps per measurement")
    parser.add_argument("--calls", type=int, default=20_000, help="calls per function timing")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, help="write the figures here")
    return parser.parse_args(argv)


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


def main(argv: list[str] | None = None) -> dict[str, object]:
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
    field = call_times_us(lambda: cfgd_velocity(c, n, 0.05), args.calls)
    results["cfgd_field_us"] = field
    rows.append(
        (
            "CFGD field eq. (8), one evaluation [us]",
            f"median {field['median_us']:.1f}, p99 {field['p99_us']:.1f}",
        )
    )
    policy = AntipodalPolicy("cfgd")
    pred = call_times_us(lambda: policy.predict(obs), args.calls)
    results["antipodal_policy_predict_us"] = pred
    rows.append(
        (
            "AntipodalPolicy.predict [us]",
            f"median {pred['median_us']:.1f}, p99 {pred['p99_us']:.1f}",
        )
    )

    if "pusher_v5_steps_per_s" in results:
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
    return results


if __name__ == "__main__":
    main()
