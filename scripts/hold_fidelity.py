#!/usr/bin/env python
"""Hold fidelity of the Grasp scene's contact settings: static-hold creep, contact flicker, speed.

For each setting (``--noslip`` x ``--impratio``), CFGD runs ``--episodes`` seeds of Grasp-v0 to
the end of its lift test; every held object is then kept for ``--hold-s`` seconds more at a
constant grip (the joint targets frozen), and its creep is the speed [mm/s] of the object's
centre relative to the fingertip midpoint over that time. Flicker: over the episodes' physics
substeps before the lift, how often a fingertip's contact force on the object vanishes for
exactly one substep (pressing at the substeps before and after), per second of contact; also
counted between substeps pressing harder than the paper sensor's 0.5 N detection threshold, and
at the 5 ms control steps (what the sensor samples). Speed: env steps per second of the
episodes (policy time excluded) and control steps per second of the static holds (both
fingertips pressing), side by side in one run; last, one static hold timed from the same state
for every noslip value alternately (the fair cost figure).

    python scripts/hold_fidelity.py --noslip 0,5,10 --episodes 10
"""

from __future__ import annotations

import argparse
import copy
import json
import time
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np

import reflex_envs  # noqa: F401  (registers the environments)
from reflex_envs.benchmarking import resolve_policy
from reflex_envs.envs import grasp as grasp_module
from reflex_envs.sim import scene
from reflex_envs.sim.objects import OBJECT_BODY
from reflex_envs.sim.physics import step_joint_velocity

DETECTABLE_N = 0.5
"""[N] the paper noise model's detection threshold: a loss between substeps pressing harder
than this is one the sensor could report."""


class SubstepContacts:
    """Wraps ``mujoco.mj_step`` to record, per substep, each fingertip's normal force on the
    object [N]."""

    def __init__(self) -> None:
        self.rows: list[tuple[float, float]] = []
        self.active = False
        self._step = mujoco.mj_step
        self.tip_geoms: tuple[int, int] = (-1, -1)
        self.object_body = -1

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self._step(model, data)
        if not self.active:
            return
        touching = [0.0, 0.0]
        force = np.zeros(6)
        for i in range(data.ncon):
            c = data.contact[i]
            if self.object_body not in (model.geom_bodyid[c.geom1], model.geom_bodyid[c.geom2]):
                continue
            mujoco.mj_contactForce(model, data, i, force)
            for tip, geom in enumerate(self.tip_geoms):
                if geom in (c.geom1, c.geom2):
                    touching[tip] += max(force[0], 0.0)
        self.rows.append((touching[0], touching[1]))

    def flicker(self, above: float = 0.0, every: int = 1) -> tuple[int, int]:
        """(single-sample losses, samples in contact) over every ``every``-th recorded row (5:
        the last substep of each control step), counting only losses between samples pressing
        harder than ``above`` [N]."""
        force = np.array(self.rows, dtype=float).reshape(-1, 2)[every - 1 :: every]
        rows = force > 0.0
        if len(rows) < 3:
            return 0, int(rows.sum())
        gaps = (force[:-2] > above) & ~rows[1:-1] & (force[2:] > above)
        return int(gaps.sum()), int(rows.sum())


def configure(noslip: int, impratio: float) -> None:
    """Make new Grasp scenes compile with these solver settings."""
    physics = scene.PhysicsConfig(impratio=impratio, noslip_iterations=noslip)
    grasp_module.robot_scene_spec = lambda: scene.robot_scene_spec(physics)
    grasp_module._scene_model.cache_clear()


def relative_position(u) -> np.ndarray:
    """Object centre minus the fingertip midpoint, world frame [m]."""
    tips = u.data.site_xpos[u.robot.fingertip_site_ids]
    return u.data.xpos[u.model.body(OBJECT_BODY).id] - tips.mean(axis=0)


def measure(noslip: int, impratio: float, seeds: range, hold_s: float) -> dict:
    configure(noslip, impratio)
    recorder = SubstepContacts()
    mujoco.mj_step = recorder
    creep, held, step_time, steps, hold_time, hold_steps = [], 0, 0.0, 0, 0.0, 0
    try:
        for seed in seeds:
            env = gym.make("ReflexEnvs/Grasp-v0")
            u = env.unwrapped
            policy = resolve_policy("cfgd")
            obs, _ = env.reset(seed=seed)
            recorder.tip_geoms = tuple(int(g) for g in u.robot.fingertip_geom_ids)
            recorder.object_body = u.model.body(OBJECT_BODY).id
            recorder.rows.extend([(0.0, 0.0)] * (-len(recorder.rows) % 5))  # align control steps
            recorder.rows.extend([(0.0, 0.0)] * 5)  # episodes do not join
            info: dict = {}
            while True:
                action, _ = policy.predict(obs)
                recorder.active = u._lift is None
                start = time.perf_counter()
                obs, _, terminated, truncated, info = env.step(action)
                step_time += time.perf_counter() - start
                steps += 1
                if terminated or truncated:
                    break
            recorder.active = False
            if info.get("is_success") and u.data is not None:
                held += 1
                before = relative_position(u).copy()
                zero = np.zeros(len(u.robot.qpos_adr))
                n = int(round(hold_s / u.dt))
                start = time.perf_counter()
                for _ in range(n):
                    step_joint_velocity(u.model, u.data, u.robot, zero, u.config.substeps)
                hold_time += time.perf_counter() - start
                hold_steps += n
                creep.append(1e3 * np.linalg.norm(relative_position(u) - before) / (n * u.dt))
            env.close()
    finally:
        mujoco.mj_step = recorder._step
    gaps, contact_substeps = recorder.flicker()
    detectable, _ = recorder.flicker(above=DETECTABLE_N)
    control_step, _ = recorder.flicker(above=DETECTABLE_N, every=5)
    return {
        "noslip_iterations": noslip,
        "impratio": impratio,
        "episodes": len(seeds),
        "held": held,
        "creep_mm_per_s_median": float(np.median(creep)) if creep else None,
        "creep_mm_per_s_max": float(np.max(creep)) if creep else None,
        "flicker_per_contact_s": gaps / max(contact_substeps * 1e-3, 1e-9),
        "flicker_events": gaps,
        "flicker_events_above_detection": detectable,
        "control_step_flicker_events": control_step,
        "contact_s": contact_substeps * 1e-3,
        "env_steps_per_s": steps / step_time,
        "hold_steps_per_s": hold_steps / hold_time if hold_time else float("nan"),
    }


def interleaved_speed(noslips: list[int], impratio: float, seed: int, repeats: int = 5) -> dict:
    """Control steps per second of one static hold, the same state for every ``noslip`` value,
    timed alternately (``repeats`` rounds of 200 steps each): a fair cost comparison."""
    configure(0, impratio)
    env = gym.make("ReflexEnvs/Grasp-v0")
    u = env.unwrapped
    policy = resolve_policy("cfgd")
    obs, _ = env.reset(seed=seed)
    while True:
        obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
        if terminated or truncated:
            break
    if not info.get("is_success"):
        raise RuntimeError(f"seed {seed}: CFGD did not hold the object; pick another --seed")
    zero = np.zeros(len(u.robot.qpos_adr))
    seconds = dict.fromkeys(noslips, 0.0)
    for _ in range(repeats):
        for noslip in noslips:
            data = copy.copy(u.data)
            u.model.opt.noslip_iterations = noslip
            start = time.perf_counter()
            for _ in range(200):
                step_joint_velocity(u.model, data, u.robot, zero, u.config.substeps)
            seconds[noslip] += time.perf_counter() - start
    env.close()
    return {noslip: 200 * repeats / t for noslip, t in seconds.items()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--noslip", default="0,10", help="noslip_iterations values")
    parser.add_argument("--impratio", default="10", help="impratio values")
    parser.add_argument("--episodes", type=int, default=10, help="CFGD seeds per setting")
    parser.add_argument("--seed", type=int, default=0, help="first seed")
    parser.add_argument("--hold-s", type=float, default=2.0, help="static hold after the lift [s]")
    parser.add_argument("--json", type=Path, help="write the rows here")
    args = parser.parse_args(argv)
    rows = []
    seeds = range(args.seed, args.seed + args.episodes)
    for noslip in (int(v) for v in args.noslip.split(",")):
        for impratio in (float(v) for v in args.impratio.split(",")):
            row = measure(noslip, impratio, seeds, args.hold_s)
            rows.append(row)
            print(
                f"noslip {noslip:3d} impratio {impratio:5.1f}: held {row['held']}/{row['episodes']}"
                f"  creep median {row['creep_mm_per_s_median']:.3f} mm/s"
                f" max {row['creep_mm_per_s_max']:.3f} mm/s"
                f"  flicker {row['flicker_events']} (>{DETECTABLE_N} N:"
                f" {row['flicker_events_above_detection']}; control steps:"
                f" {row['control_step_flicker_events']}) in {row['contact_s']:.1f} s of contact"
                f"  {row['env_steps_per_s']:.0f} env steps/s"
                f"  {row['hold_steps_per_s']:.0f} hold steps/s",
                flush=True,
            )
    noslips = [int(v) for v in args.noslip.split(",")]
    speed = interleaved_speed(noslips, float(args.impratio.split(",")[0]), args.seed)
    print("static hold, same state, interleaved: "
          + ", ".join(f"noslip {n}: {v:.0f} control steps/s" for n, v in speed.items()))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"rows": rows, "hold_steps_per_s_interleaved": speed},
                                        indent=1) + "\n")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
