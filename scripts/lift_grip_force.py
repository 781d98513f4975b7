#!/usr/bin/env python
"""The true normal force the lift test applies, per phase: the grip every policy is tested with.

For each policy, ``--episodes`` seeds of Grasp-v0 (paper noise): in every lift step with both
fingertips truly touching, the mean of the two fingertips' true normal forces [N]; per episode
the median over each phase; printed as the 10th, 50th and 90th percentile over episodes.

    python scripts/lift_grip_force.py --policies vanilla,cfgd --episodes 15
"""

from __future__ import annotations

import argparse
import json

import gymnasium as gym
import numpy as np

import reflex_envs  # noqa: F401  (registers the environments)
from reflex_envs.benchmarking import resolve_policy
from reflex_envs.sensors import ideal_reading


def phase_forces(policy_name: str, seeds: range, env_id: str) -> dict[str, list[float]]:
    """Per lift phase, each episode's median true normal force [N]."""
    per_phase: dict[str, list[float]] = {}
    for seed in seeds:
        env = gym.make(env_id)
        u = env.unwrapped
        policy = resolve_policy(policy_name)
        obs, _ = env.reset(seed=seed)
        episode: dict[str, list[float]] = {}
        while True:
            obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
            phase = info.get("lift_phase")
            if phase and u.data is not None:
                ideal = ideal_reading(u.model, u.data, u.robot)
                if np.all(ideal.prob > 0.5):
                    episode.setdefault(phase, []).append(float(ideal.normal_force.mean()))
            if terminated or truncated:
                break
        env.close()
        for phase, values in episode.items():
            per_phase.setdefault(phase, []).append(float(np.median(values)))
    return per_phase


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--policies", default="vanilla,cfgd", help="comma-separated specs")
    parser.add_argument("--episodes", type=int, default=15, help="seeds 0.. per policy")
    parser.add_argument("--env", default="ReflexEnvs/Grasp-v0", help="env id")
    args = parser.parse_args(argv)
    for name in args.policies.split(","):
        forces = phase_forces(name, range(args.episodes), args.env)
        summary = {p: np.percentile(v, [10, 50, 90]).round(2).tolist() for p, v in forces.items()}
        print(json.dumps({"policy": name, "normal_force_n_p10_p50_p90": summary}), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
