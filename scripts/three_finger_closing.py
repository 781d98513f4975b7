#!/usr/bin/env python
"""The three-finger hand beside the two-finger one, without a policy: pre-grasps, a scripted
joint-velocity closing with the lift test, and a picture (docs/environments.md).

The closing curls every finger (MCP and PIP at --speed of their velocity limits) until every
fingertip truly touches and asks for the lift --lift-after steps later; it never adjusts the
grasp. Prints, per env id and disturbance, each seed's outcome; with --pregrasp N, the reach
error and contacts at reset over N seeds; with --figure PATH, the picture (offscreen rendering:
MUJOCO_GL=egl or osmesa, and the ``plots`` extra).

    python scripts/three_finger_closing.py --seeds 4 --disturbance none,shake,wrench
    python scripts/three_finger_closing.py --pregrasp 20 --envs ReflexEnvs/Grasp3F-v0
    MUJOCO_GL=egl python scripts/three_finger_closing.py --seeds 0 \\
        --figure docs/figures/three_finger_hand.png
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

import reflex_envs  # noqa: F401  (registers the ids)
from reflex_envs.envs.grasp_interface import encode_action

MAX_STEPS = 2000
"""Control steps (10 s) after which an episode is cut whatever happened."""


def closing_action(env: gym.Env, speed: float, lift: bool) -> np.ndarray:
    """Every finger's MCP and PIP at ``speed`` of their velocity limits, and the lift flag."""
    hand = env.unwrapped.arm_hand
    fractions = np.zeros(hand.n_joints)
    for finger in hand.fingers:
        for joint in ("mcp", "pip"):
            fractions[hand.joints.index(f"finger{finger}_{joint}")] = speed
    return encode_action(fractions, lift)


def run(env: gym.Env, seed: int, speed: float, lift_after: int, frames: dict | None = None) -> dict:
    """One closing episode; its final ``info``. ``frames`` (rgb_array envs) collects the
    "pre-grasp", "closed" (every fingertip first truly touches) and "raised" frames."""
    _, info = env.reset(seed=seed)
    if frames is not None:
        frames["pre-grasp"] = env.render()
    touched = None
    for step in range(MAX_STEPS):
        lift = touched is not None and step >= touched + lift_after
        _, _, terminated, truncated, info = env.step(closing_action(env, speed, lift))
        if touched is None and info["true_contact"].all():
            touched = step
            if frames is not None:
                frames["closed"] = env.render()
        if frames is not None and info.get("lift_phase") == "raise":
            frames["raised"] = env.render()
        if terminated or truncated:
            break
    return info


def outcome_line(seed: int, env: gym.Env, info: dict) -> str:
    keys = ("is_success", "hold_slip_mm", "disturbance_survived", "resisted_force_n",
            "resisted_torque_nm", "physics_diverged")  # fmt: skip
    shown = ", ".join(f"{k} {info[k]:.3g}" if isinstance(info.get(k), float) else f"{k} {info[k]}"
                      for k in keys if k in info)  # fmt: skip
    return f"  seed {seed} {env.unwrapped.setup.obj.name}: {shown}"


def pregrasp_report(env_id: str, seeds: int) -> str:
    """Contacts at reset and the grasp centre's distance from the reach target [mm]."""
    env = gym.make(env_id)
    hand = env.unwrapped.arm_hand
    touching, errors = 0, []
    for seed in range(seeds):
        obs, info = env.reset(seed=seed)
        touching += bool(info["true_contact"].any() or (obs["tactile_prob"] > 0.5).any())
        centre = np.array(hand.centre_weights) @ obs["fingertip_pos"]
        errors.append(1e3 * np.linalg.norm(centre - env.unwrapped.setup.reach_target))
    env.close()
    return (f"{env_id}: touching at reset {touching}/{seeds}; grasp centre to reach target "
            f"median {np.median(errors):.2f} mm, max {np.max(errors):.2f} mm")  # fmt: skip


def figure(path: Path, seed: int, speed: float, lift_after: int) -> None:
    from matplotlib.figure import Figure

    panels = []
    shown = {"ReflexEnvs/Grasp-v0": ("pre-grasp",),
             "ReflexEnvs/Grasp3F-v0": ("pre-grasp", "closed", "raised")}  # fmt: skip
    for env_id, moments in shown.items():
        env = gym.make(env_id, render_mode="rgb_array", width=480, height=360)
        frames: dict = {}
        run(env, seed, speed, lift_after, frames)
        env.close()
        name = "two" if env.unwrapped.arm_hand.n_fingertips == 2 else "three"
        panels += [(f"{name} fingers: {m}", frames[m]) for m in moments]
    fig = Figure(figsize=(8.0, 6.2), layout="constrained")
    for ax, (title, image) in zip(fig.subplots(2, 2).ravel(), panels, strict=True):
        ax.imshow(image)
        ax.set_title(title, fontsize=10)
        ax.axis("off")
    fig.suptitle(f"Grasp-v0 and Grasp3F-v0, seed {seed}; joint-velocity closing", fontsize=10)
    fig.savefig(path, dpi=100)
    print(f"{path}: {len(panels)} panels")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--envs", default="ReflexEnvs/Grasp3F-v0,ReflexEnvs/Grasp-v0")
    parser.add_argument("--disturbance", default="none", help="comma-separated: none,shake,wrench")
    parser.add_argument("--seeds", type=int, default=4, help="closing episodes: seeds 0..N-1")
    parser.add_argument("--speed", type=float, default=0.15, help="closing speed [fraction]")
    parser.add_argument("--lift-after", type=int, default=20, help="steps after the touch")
    parser.add_argument("--pregrasp", type=int, default=0, help="seeds of the reset check")
    parser.add_argument("--figure", type=Path, help="write the picture (seed --figure-seed)")
    parser.add_argument("--figure-seed", type=int, default=0)
    args = parser.parse_args(argv)
    envs = args.envs.split(",")
    for env_id in envs if args.pregrasp else ():
        print(pregrasp_report(env_id, args.pregrasp))
    for env_id in envs if args.seeds else ():
        for disturbance in args.disturbance.split(","):
            env = gym.make(env_id, disturbance=disturbance)
            print(f"{env_id}, disturbance {disturbance}:")
            for seed in range(args.seeds):
                info = run(env, seed, args.speed, args.lift_after)
                print(outcome_line(seed, env, info), flush=True)
            env.close()
    if args.figure is not None:
        figure(args.figure, args.figure_seed, args.speed, args.lift_after)
    return 0


if __name__ == "__main__":
    sys.exit(main())
