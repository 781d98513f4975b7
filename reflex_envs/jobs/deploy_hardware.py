"""Run a policy on a robot through GraspHardware-v0, optionally beside Grasp-v0 in-process.

    reflex-robot-server --port 5555 &
    reflex-deploy --endpoint tcp://127.0.0.1:5555 --policy cfgd \\
        --episodes 20 --compare-sim --json results/deploy_hardware.json

--policy is any policy spec of reflex-benchmark (a ReflexPolicy method cfgd, pgd, vanilla;
the scripted closer close25, close10; a shipped learned model such as ppo_grasp; PATH.zip;
MODULE:ATTR of a policy, class or factory), or "hold-lift" (scripted: hold still, then ask for
the lift; checks the deployment path without a grasping policy).
--compare-sim runs the same policy on the same seeds in-process on ReflexEnvs/Grasp-v0 (give
it the server's --tactile-noise and --objects): the deployment check compares success rates and
per-episode agreement. Episode i uses seed --seed + i on both.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

from reflex_envs.benchmarking import PolicySpecError, resolve_policy
from reflex_envs.cli import check_extra, check_output
from reflex_envs.envs.grasp_interface import N_JOINTS, encode_action
from reflex_envs.evaluation import Policy, run_episode
from reflex_envs.registration import HARDWARE_ENDPOINT
from reflex_envs.sensors import PRESETS
from reflex_envs.sim.objects import FAMILIES, PAPER_FAMILIES

RECORDED = ("is_success", "time_to_lift_s", "grasp_angle_at_lift_deg", "object_family")
"""Final-info entries kept per episode (when the env reports them)."""


class HoldThenLift:
    """Scripted check of the deployment path: zero joint velocities, then the lift request."""

    def __init__(self, hold_steps: int = 20) -> None:
        self.hold_steps = hold_steps
        self._steps = 0

    def reset(self) -> None:
        self._steps = 0

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        self._steps += 1
        return encode_action(np.zeros(N_JOINTS), lift=self._steps > self.hold_steps), state


def make_policy(name: str) -> Policy:
    """The policy called ``name``: "hold-lift" or a benchmark policy spec; ValueError lists
    the choices."""
    if name == "hold-lift":
        return HoldThenLift()
    try:
        return resolve_policy(name)
    except PolicySpecError as exc:
        raise ValueError(f"{exc} (or hold-lift, the scripted deployment check)") from exc


def _plain(value: Any) -> Any:
    """JSON-friendly: numpy scalars to Python, NaN and inf to None."""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def run(env: gym.Env, policy: Policy, episodes: int, seed: int, label: str) -> list[dict]:
    """One record per episode: seed, steps, outcome, the recorded metrics, cycle counts."""
    from reflex_envs.hardware import RobotConnectionError

    records = []
    for i in tqdm(range(episodes), desc=label, unit="episode"):
        result = run_episode(env, policy, seed=seed + i)
        info = result.final_info
        if "robot_error" in info:  # displaced by another client: stop, do not fight over control
            raise RobotConnectionError(info["robot_error"])
        record = {"seed": seed + i, "steps": result.steps, "terminated": result.terminated}
        record.update({k: _plain(info[k]) for k in RECORDED if k in info})
        for key in ("missed_cycles_total", "late_cycles_total"):
            if key in info:
                record[key] = int(info[key])
        records.append(record)
    return records


def summary(records: list[dict]) -> dict[str, Any]:
    """Success rate over the episodes whose env reported success, and cycle statistics."""
    reported = [r["is_success"] for r in records if r.get("is_success") is not None]
    steps = sum(r["steps"] for r in records)
    out: dict[str, Any] = {
        "episodes": len(records),
        "success_rate": sum(reported) / len(reported) if reported else None,
        "steps": steps,
    }
    if records and "missed_cycles_total" in records[0]:
        missed = sum(r["missed_cycles_total"] for r in records)
        out["missed_share"] = missed / max(steps + missed, 1)
        out["late_share"] = sum(r["late_cycles_total"] for r in records) / max(steps, 1)
    return out


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--endpoint", default=HARDWARE_ENDPOINT, help="robot server (%(default)s)")
    parser.add_argument("--key", help="the server's shared key, if it has one")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--policy", default="cfgd", help="see above (default %(default)s)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    parser.add_argument("--compare-sim", action="store_true", help="also run Grasp-v0 in-process")
    parser.add_argument("--tactile-noise", default="paper", choices=sorted(PRESETS))
    parser.add_argument("--objects", nargs="+", default=list(PAPER_FAMILIES), choices=FAMILIES)
    parser.add_argument("--json", type=Path, help="write per-episode results and summaries here")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be >= 1")
    check_extra(parser, "hardware", "zmq", "msgspec", purpose="reflex-deploy")
    check_output(parser, "--json", args.json)
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    from reflex_envs.hardware import HardwareGraspEnv, RobotCommandError, RobotConnectionError

    try:
        policy = make_policy(args.policy)
    except (ValueError, ImportError, AttributeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    results: dict[str, Any] = {"policy": args.policy, "endpoint": args.endpoint}
    env = HardwareGraspEnv(endpoint=args.endpoint, key=args.key)
    try:
        hardware = run(env, policy, args.episodes, args.seed, "hardware")
    except (RobotConnectionError, RobotCommandError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    finally:
        env.close()
    results["hardware"] = {"summary": summary(hardware), "episodes": hardware}
    print(f"hardware ({args.endpoint}): {json.dumps(results['hardware']['summary'])}")
    if args.compare_sim:
        sim_env = gym.make(
            "ReflexEnvs/Grasp-v0", tactile_noise=args.tactile_noise, objects=tuple(args.objects)
        )
        sim = run(sim_env, policy, args.episodes, args.seed, "Grasp-v0")
        sim_env.close()
        pairs = [
            (h.get("is_success"), s.get("is_success")) for h, s in zip(hardware, sim, strict=True)
        ]
        results["sim"] = {"summary": summary(sim), "episodes": sim}
        results["agreement"] = sum(h == s for h, s in pairs) / len(pairs)
        print(f"Grasp-v0 in-process: {json.dumps(results['sim']['summary'])}")
        print(f"per-episode success agreement: {results['agreement']:.2f}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
