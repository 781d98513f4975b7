"""sha256 digests of whole seeded episodes, to show that a change keeps every episode bit for bit.

Each digest covers every observation, action, reward, flag and info of one episode (reset to the
end of its lift test or its time limit): the reflex policies with lift tests, shakes and 4x
tactile noise on Grasp-v0 and GraspSlippery-v0, CFGD under the wrench ramps (twist, release,
pull) on Grasp-v0, random actions with a lift request, the three-finger hand with CFGD (also under
the wrench ramps) and its virtual-finger and barrier variants, and Antipodal-v0 with two and
three contacts. Record the digests on the code before a change, check them after it.
Floating point differs across library versions and CPUs, so digests hold for the versions (and
machine) they were recorded with; ``--check`` says when the versions differ.

    python scripts/episode_digests.py --record digests.json
    python scripts/episode_digests.py --check digests.json
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

import reflex_envs  # noqa: F401  (registers the ids)
from reflex_envs.benchmarking.policy_specs import resolve_policy

CASES: tuple[tuple[str, int, str, dict[str, Any]], ...] = (
    ("ReflexEnvs/Grasp-v0", 0, "cfgd", {}),
    ("ReflexEnvs/Grasp-v0", 1, "pgd", {}),
    ("ReflexEnvs/Grasp-v0", 2, "vanilla", {}),
    ("ReflexEnvs/Grasp-v0", 3, "cfgd", {"disturbance": "shake"}),
    ("ReflexEnvs/Grasp-v0", 4, "cfgd", {"tactile_noise_scale": 4.0, "disturbance": "shake"}),
    ("ReflexEnvs/Grasp-v0", 7, "cfgd", {"disturbance": "wrench"}),
    ("ReflexEnvs/GraspSlippery-v0", 1000, "cfgd", {}),
    ("ReflexEnvs/GraspSlippery-v0", 1001, "pgd", {}),
    ("ReflexEnvs/GraspSlippery-v0", 1002, "vanilla", {}),
    ("ReflexEnvs/Grasp-v0", 5, "random", {}),
    ("ReflexEnvs/Grasp3F-v0", 0, "cfgd", {}),
    ("ReflexEnvs/Grasp3FSlippery-v0", 1, "policies.reflex.variants:cfgd_virtual_fingers", {}),
    ("ReflexEnvs/Grasp3F-v0", 2, "policies.reflex.variants:cfgd_barrier", {}),
    ("ReflexEnvs/Grasp3F-v0", 3, "random", {}),
    ("ReflexEnvs/Grasp3F-v0", 8, "cfgd", {"disturbance": "wrench"}),
    ("ReflexEnvs/Antipodal-v0", 0, "antipodal_cfgd", {}),
    ("ReflexEnvs/Antipodal-v0", 1, "antipodal_pgd", {"n_contacts": 3}),
)
"""(env id, seed, policy spec or "random", env kwargs) of each digested episode."""

RANDOM_LIFT_STEP = 300
"""The control step at which random Grasp actions request the lift test."""

MAX_STEPS = 4000


def versions() -> dict[str, str]:
    """The library versions the floating point depends on."""
    return {"mujoco": mujoco.__version__, "numpy": np.__version__}


def episode_digest(env_id: str, seed: int, policy_spec: str, kwargs: dict[str, Any]) -> dict:
    """The digest and length of one seeded episode."""
    env = gym.make(env_id, **kwargs)
    digest = hashlib.sha256()

    def feed(obs: Any, *rest: object) -> None:
        entries = [obs[key] for key in sorted(obs)] if isinstance(obs, dict) else [obs]
        for entry in entries:
            digest.update(np.ascontiguousarray(entry).tobytes())
        digest.update(repr(rest).encode())

    obs, info = env.reset(seed=seed)
    policy = None if policy_spec == "random" else resolve_policy(policy_spec)
    rng = np.random.default_rng(seed)
    feed(obs, sorted((k, repr(v)) for k, v in info.items()))
    steps = 0
    for t in range(MAX_STEPS):
        if policy is None:
            action = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
            if env_id.startswith("ReflexEnvs/Grasp"):
                action[-1] = 1.0 if t == RANDOM_LIFT_STEP else -1.0
        else:
            action, _ = policy.predict(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        digest.update(np.asarray(action).tobytes())
        feed(obs, reward, terminated, truncated, sorted((k, repr(v)) for k, v in info.items()))
        steps += 1
        if terminated or truncated:
            break
    env.close()
    return {"sha256": digest.hexdigest(), "steps": steps}


def case_name(case: tuple[str, int, str, dict[str, Any]]) -> str:
    env_id, seed, policy, kwargs = case
    extra = "".join(f" {k}={v}" for k, v in kwargs.items())
    return f"{env_id} seed {seed} {policy}{extra}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--record", type=Path, help="write the digests to this JSON file")
    mode.add_argument("--check", type=Path, help="compare with the digests in this JSON file")
    args = parser.parse_args(argv)
    reference = json.loads(args.check.read_text()) if args.check else None
    if reference is not None and reference["versions"] != versions():
        print(f"note: recorded with {reference['versions']}, running {versions()}")
    digests, different = {}, 0
    for case in CASES:
        name = case_name(case)
        t0 = time.perf_counter()
        digests[name] = episode_digest(*case)
        seconds = time.perf_counter() - t0
        if reference is None:
            print(f"{seconds:6.1f} s  {digests[name]['steps']:5d} steps  {name}")
            continue
        same = reference["episodes"].get(name) == digests[name]
        different += not same
        print(f"{'same' if same else 'DIFFERENT':9s} {seconds:6.1f} s  {name}")
    if reference is None:
        args.record.write_text(json.dumps({"versions": versions(), "episodes": digests}, indent=1))
        print(f"wrote {len(digests)} digests to {args.record}")
        return 0
    print(f"{len(CASES) - different} of {len(CASES)} episodes the same bit for bit")
    return int(different > 0)


if __name__ == "__main__":
    sys.exit(main())
