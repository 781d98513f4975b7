"""Where a reflex control step's time goes: stage medians of ReflexPolicy.predict and of the
env's lift-test steps, timed inside real CFGD episodes on Grasp-v0.

``predict`` (QP modes) is timed three ways on the same observations: between env steps (as
``bench_speed`` times it), replayed back to back, and replayed after reading 12 MB of other
memory before each call (what the env step does to the caches). Lift-test steps are split into
the physics, the QP, the tactile pipeline, the observation, the privileged true angle and the
lift test's own work. Timings are wall-clock medians per call (per step for the lift stages,
summed over the calls inside the step) [us].

    python scripts/profile_reflex_step.py
    python scripts/profile_reflex_step.py --episodes 6 --json profile.json
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import reflex_envs  # noqa: F401  (registers the ids)
import reflex_envs.envs.grasp as grasp_module
from reflex_envs.benchmarking.policy_specs import resolve_policy
from reflex_envs.benchmarking.speed import CLOCK, median_us
from reflex_envs.envs.grasp_interface import LIFT_INDEX
from reflex_envs.envs.lift_outcome import LiftRun


class StageTimer:
    """Nanoseconds per named stage, summed over the calls since the last :meth:`flush`."""

    def __init__(self) -> None:
        self.pending: dict[str, int] = defaultdict(int)
        self.samples: dict[str, list[int]] = defaultdict(list)

    def timed(self, name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def call(*args: Any, **kwargs: Any) -> Any:
            t0 = CLOCK()
            result = fn(*args, **kwargs)
            self.pending[name] += CLOCK() - t0
            return result

        return call

    def flush(self, keep: bool) -> None:
        """End one step: keep its stage sums as samples, or drop them."""
        if keep:
            for name, ns in self.pending.items():
                self.samples[name].append(ns)
        self.pending.clear()

    def medians_us(self) -> dict[str, float]:
        return {name: median_us(ns) for name, ns in self.samples.items()}


def instrument_policy(policy: Any, timer: StageTimer) -> None:
    """Time the QP stages of the policy's two-finger controller."""
    controller = policy.controller
    qp, kinematics = controller.qp, controller.kinematics
    for owner, attr, name in (
        (controller, "track", "QP step (track)"),
        (qp, "_assemble", "assembly (incl. kinematics rows and distances)"),
        (qp, "_solve_piqp", "piqp update + solve"),
        (kinematics, "update", "kinematics update"),
        (kinematics, "write_distances", "distances and their gradient rows"),
    ):
        object.__setattr__(owner, attr, timer.timed(name, getattr(owner, attr)))


@contextmanager
def instrumented_env(env: Any, timer: StageTimer) -> Iterator[None]:
    """Time the env step's stages (module functions, the sensor, the controller, the lift run)
    while the block runs; everything patched is restored after it."""
    sensor_class = type(env.sensor)
    patches = [
        (grasp_module, "step_joint_velocity", "physics (5 substeps + mj_forward)"),
        (grasp_module, "ideal_reading", "ideal tactile reading"),
        (grasp_module, "grasp_observation", "observation"),
        (grasp_module, "validate_action", "action check"),
        (sensor_class, "__call__", "noisy sensor"),
        (LiftRun, "command", "lift test command"),
        (LiftRun, "observe", "lift test verdicts"),
    ]
    originals = [(owner, attr, getattr(owner, attr)) for owner, attr, _ in patches]
    for owner, attr, name in patches:
        setattr(owner, attr, timer.timed(name, getattr(owner, attr)))
    env.controller.track = timer.timed("QP step (track)", env.controller.track)
    env._true_mean_angle = timer.timed("true angle for info", env._true_mean_angle)
    try:
        yield
    finally:
        for owner, attr, original in originals:
            setattr(owner, attr, original)
        del env.controller.track, env._true_mean_angle


def predict_profile(episodes: int, seed: int) -> tuple[dict[str, dict[str, float]], int]:
    """predict's stage medians between env steps and replayed three ways."""
    env = gym.make("ReflexEnvs/Grasp-v0")
    policy = resolve_policy("cfgd")
    obs, _ = env.reset(seed=seed)
    policy.predict(obs)  # builds the controller
    timer = StageTimer()
    instrument_policy(policy, timer)
    recorded = []
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k)
        policy.reset()
        done = False
        while not done:
            t0 = CLOCK()
            action, _ = policy.predict(obs)
            timer.pending["predict"] += CLOCK() - t0
            qp_mode = action[LIFT_INDEX] <= 0
            timer.flush(keep=qp_mode)
            if qp_mode:
                recorded.append(obs)
            obs, _, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
    columns = {"between env steps": timer.medians_us()}
    memory = np.ones(12 * 2**20 // 8)
    for label, before in (
        ("replayed back to back", lambda: None),
        ("replayed, 12 MB read before each call", memory.sum),
    ):
        timer.samples.clear()
        policy.reset()
        for observation in recorded:
            before()
            timer.flush(keep=False)
            t0 = CLOCK()
            policy.predict(observation)
            timer.pending["predict"] += CLOCK() - t0
            timer.flush(keep=True)
        columns[label] = timer.medians_us()
    env.close()
    return columns, len(recorded)


def lift_profile(episodes: int, seed: int) -> tuple[dict[str, float], int]:
    """Stage medians of the env's lift-test steps in CFGD episodes."""
    env = gym.make("ReflexEnvs/Grasp-v0")
    policy = resolve_policy("cfgd")
    timer = StageTimer()
    steps = 0
    with instrumented_env(env.unwrapped, timer):
        for k in range(episodes):
            obs, _ = env.reset(seed=seed + k)
            policy.reset()
            done = False
            while not done:
                action, _ = policy.predict(obs)
                timer.flush(keep=False)
                lifting = env.unwrapped._lift is not None
                t0 = CLOCK()
                obs, _, terminated, truncated, _ = env.step(action)
                timer.pending["env step"] += CLOCK() - t0
                timer.flush(keep=lifting)
                steps += lifting
                done = terminated or truncated
    env.close()
    return timer.medians_us(), steps


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=6, help="CFGD episodes per part")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, help="write the medians here")
    args = parser.parse_args(argv)
    columns, calls = predict_profile(args.episodes, args.seed)
    print(f"ReflexPolicy('cfgd').predict in QP modes, {calls} calls, medians [us]")
    labels = list(columns)
    print(f"  {'stage':48s}" + "".join(f"{label:>40s}" for label in labels))
    for stage in columns[labels[0]]:
        print(f"  {stage:48s}" + "".join(f"{columns[c][stage]:40.1f}" for c in labels))
    lift, steps = lift_profile(args.episodes, args.seed)
    print(f"Grasp-v0 lift-test steps, {steps} steps, medians per step [us]")
    for stage, us in sorted(lift.items(), key=lambda item: -item[1]):
        print(f"  {stage:48s}{us:10.1f}")
    if args.json:
        record = {
            "predict": columns,
            "predict_calls": calls,
            "lift_step": lift,
            "lift_steps": steps,
        }
        args.json.write_text(json.dumps(record, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
