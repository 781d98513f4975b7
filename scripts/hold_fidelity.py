#!/usr/bin/env python
"""Hold fidelity of the Grasp scene's contact settings: static-hold creep, contact flicker, speed.

For each setting (``--noslip`` x ``--impratio`` x ``--tip-contact``), CFGD runs ``--episodes``
seeds of Grasp-v0 to the end of its lift test; every held object is then kept for ``--hold-s``
seconds more at a constant grip (the joint targets frozen), and its creep is the speed [mm/s]
of the object's centre relative to the fingertip midpoint over that time. Flicker: over the
episodes' physics substeps before the lift, each fingertip's normal force on the object is
traced (``reflex_envs.sim.contact_trace``); a flicker is a substep without force between two
pressing ones. The summary says whether any contact was generated at it, how deep the contact
was before it and how far apart the surfaces were at it, whether the fingertip was sliding,
the normal impulse it lacks, and per object family. Also counted: flickers between substeps
pressing harder than the paper sensor's 0.5 N detection threshold, and single-step losses of
the env's true contact at the 5 ms control steps (what the sensor samples). Speed: control
steps per second of one static hold timed from the same state for every setting alternately.

    python scripts/hold_fidelity.py --noslip 3 --tip-contact default solref=0.02:1 --json out.json
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np

import reflex_envs  # noqa: F401  (registers the environments)
from reflex_envs.benchmarking import resolve_policy
from reflex_envs.benchmarking.summary import binomial_ci95
from reflex_envs.envs import grasp as grasp_module
from reflex_envs.sim import scene
from reflex_envs.sim.contact_trace import ContactTrace, flicker_summary, single_substep_gaps
from reflex_envs.sim.objects import OBJECT_BODY
from reflex_envs.sim.physics import step_joint_velocity
from reflex_envs.sim.robot import FINGERTIPS, TWO_FINGER, ArmHand

DETECTABLE_N = 0.5
"""[N] the paper noise model's detection threshold: a loss between substeps pressing harder
than this is one the sensor could report."""


@dataclass(frozen=True)
class Setting:
    """Solver and fingertip contact settings of one measured variant (None: the MJCF's)."""

    noslip: int
    impratio: float
    solref: tuple[float, float] | None = None
    solimp: tuple[float, float, float] | None = None
    margin: tuple[float] | None = None
    """[m] fingertip geom margin: contacts are made (and push) from this distance on."""

    @property
    def tip_contact(self) -> str:
        values = (("solref", self.solref), ("solimp", self.solimp), ("margin", self.margin))
        parts = [f"{key}={':'.join(f'{v:g}' for v in value)}" for key, value in values if value]
        return ",".join(parts) or "default"

    def apply(self, model: mujoco.MjModel, mjcf: mujoco.MjModel) -> None:
        """Set these values on a compiled model in place, the MJCF's (those of ``mjcf``) where
        None (fingertip geoms have priority: their solref and solimp are those of every
        fingertip contact)."""
        model.opt.noslip_iterations = self.noslip
        model.opt.impratio = self.impratio
        for name in FINGERTIPS:
            geom = model.geom(name).id
            model.geom_solref[geom] = self.solref or mjcf.geom_solref[geom]
            model.geom_solimp[geom, :3] = self.solimp or mjcf.geom_solimp[geom, :3]
            model.geom_margin[geom] = self.margin[0] if self.margin else mjcf.geom_margin[geom]


def parse_tip_contact(text: str) -> tuple[tuple | None, tuple | None, tuple | None]:
    """``default`` or ``solref=TC:DR,solimp=DMIN:DMAX:WIDTH,margin=M`` (any of the three) ->
    (solref, solimp, margin)."""
    values: dict[str, tuple[float, ...]] = {}
    if text != "default":
        for part in text.split(","):
            key, _, numbers = part.partition("=")
            try:
                values[key] = tuple(float(v) for v in numbers.split(":"))
            except ValueError:
                raise ValueError(f"--tip-contact {text!r}: {part!r} is not KEY=N:N") from None
            if (key, len(values[key])) not in (("solref", 2), ("solimp", 3), ("margin", 1)):
                raise ValueError(
                    f"--tip-contact {text!r}: want solref=TC:DR, solimp=DMIN:DMAX:W or margin=M"
                )
    return values.get("solref"), values.get("solimp"), values.get("margin")


def configure(setting: Setting) -> None:
    """Make new Grasp scenes compile with this setting."""
    physics = scene.PhysicsConfig(impratio=setting.impratio, noslip_iterations=setting.noslip)

    def spec(arm_hand: ArmHand = TWO_FINGER) -> mujoco.MjSpec:
        built = scene.robot_scene_spec(physics, arm_hand)
        for name in arm_hand.fingertips:
            if setting.solref:
                built.geom(name).solref = list(setting.solref)
            if setting.solimp:
                built.geom(name).solimp = [*setting.solimp, 0.5, 2.0]
            if setting.margin:
                built.geom(name).margin = setting.margin[0]
        return built

    grasp_module.robot_scene_spec = spec
    grasp_module._scene_model.cache_clear()


def relative_position(u) -> np.ndarray:
    """Object centre minus the fingertip midpoint, world frame [m]."""
    tips = u.data.site_xpos[u.robot.fingertip_site_ids]
    return u.data.xpos[u.model.body(OBJECT_BODY).id] - tips.mean(axis=0)


@dataclass(frozen=True)
class Run:
    """What runs the episodes: env id, policy name, seeds and the static hold [s] after each."""

    env_id: str
    policy: str
    seeds: range
    hold_s: float


def run_episode(run: Run, seed: int, trace: ContactTrace) -> tuple[dict, np.ndarray, float]:
    """One episode traced until the lift; (final info, true contact per control step
    (steps, 2), creep [mm/s] of the static hold after a success or NaN)."""
    env = gym.make(run.env_id)
    u = env.unwrapped
    policy = resolve_policy(run.policy)
    obs, _ = env.reset(seed=seed)
    trace.start_episode(u.model, u.robot.fingertip_geom_ids, u.model.body(OBJECT_BODY).id,
                        f"{u.setup.obj.family}:{seed}")  # fmt: skip
    step = mujoco.mj_step

    def traced(model: mujoco.MjModel, data: mujoco.MjData) -> None:
        step(model, data)
        if u._lift is None:
            trace.record(model, data)

    mujoco.mj_step = traced
    contact = []
    try:
        while True:
            action, _ = policy.predict(obs)
            lifting = u._lift is not None
            obs, _, terminated, truncated, info = env.step(action)
            if not lifting and u._lift is None:
                contact.append(info["true_contact"])
            if terminated or truncated:
                break
    finally:
        mujoco.mj_step = step
    creep = float("nan")
    if info.get("is_success") and u.data is not None:
        before = relative_position(u).copy()
        n = int(round(run.hold_s / u.dt))
        for _ in range(n):
            step_joint_velocity(u.model, u.data, u.robot, np.zeros(u.robot.nq), u.config.substeps)
        creep = 1e3 * np.linalg.norm(relative_position(u) - before) / (n * u.dt)
    env.close()
    return info, np.array(contact, dtype=bool).reshape(-1, 2), creep


def _median(values: list[float]) -> float | None:
    values = [v for v in values if v is not None and np.isfinite(v)]
    return float(np.median(values)) if values else None


def measure(setting: Setting, run: Run) -> dict:
    configure(setting)
    trace = ContactTrace()
    creep, step_gaps, step_contacts, infos = [], 0, 0, []
    for seed in run.seeds:
        info, contact, hold_creep = run_episode(run, seed, trace)
        infos.append(info)
        step_gaps += int(single_substep_gaps(contact.astype(float)).sum())
        step_contacts += int(contact.sum())
        if np.isfinite(hold_creep):
            creep.append(hold_creep)
    arrays = trace.arrays()
    dt = scene.PhysicsConfig().timestep
    held = sum(bool(i.get("is_success")) for i in infos)
    survived = [i.get("disturbance_survived") for i in infos]
    outcome = {"success_rate": held / len(infos), "success_ci95": binomial_ci95(held, len(infos))}
    if any(s is not None for s in survived):
        n = sum(bool(s) for s in survived)
        outcome.update(disturbance_success_rate=n / len(infos),
                       disturbance_ci95=binomial_ci95(n, len(infos)))  # fmt: skip
    outcome["grasp_angle_at_lift_deg_median"] = _median(
        [i.get("grasp_angle_at_lift_deg") for i in infos])
    outcome["hold_slip_mm_median"] = _median([i.get("hold_slip_mm") for i in infos])
    outcome["per_seed"] = [
        [seed, bool(i.get("is_success")), i.get("disturbance_survived"),
         _median([i.get("grasp_angle_at_lift_deg")])]  # None without a lift
        for seed, i in zip(run.seeds, infos, strict=True)
    ]  # fmt: skip
    return {
        "env": run.env_id,
        "policy": run.policy,
        "noslip_iterations": setting.noslip,
        "impratio": setting.impratio,
        "tip_contact": setting.tip_contact,
        "episodes": len(infos),
        "held": held,
        "creep_mm_per_s_median": _median(creep),
        "creep_mm_per_s_max": float(np.max(creep)) if creep else None,
        "outcome": outcome,
        "flicker": flicker_summary(arrays, dt),
        "flickers_above_detection": flicker_summary(arrays, dt, DETECTABLE_N)["flickers"],
        "control_step_losses": step_gaps,
        "control_steps_in_contact": step_contacts,
    }


def interleaved_speed(settings: list[Setting], run: Run, repeats: int = 5) -> list[float]:
    """Control steps per second of one static hold, the same state for every setting, timed
    alternately (``repeats`` rounds of 200 steps each): a fair cost comparison."""
    configure(settings[0])
    env = gym.make(run.env_id)
    u = env.unwrapped
    policy = resolve_policy(run.policy)
    seed = run.seeds[0]
    obs, _ = env.reset(seed=seed)
    while True:
        obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
        if terminated or truncated:
            break
    if not info.get("is_success"):
        raise RuntimeError(f"seed {seed}: CFGD did not hold the object; pick another --seed")
    zero = np.zeros(u.robot.nq)
    mjcf = copy.copy(u.model)
    seconds = [0.0] * len(settings)
    for _ in range(repeats):
        for i, setting in enumerate(settings):
            data = copy.copy(u.data)
            setting.apply(u.model, mjcf)
            start = time.perf_counter()
            for _ in range(200):
                step_joint_velocity(u.model, data, u.robot, zero, u.config.substeps)
            seconds[i] += time.perf_counter() - start
    env.close()
    return [200 * repeats / t for t in seconds]


def _interval(outcome: dict) -> str:
    low, high = outcome["success_ci95"]
    text = f"[{low:.2f}, {high:.2f}]"
    if "disturbance_ci95" in outcome:
        low, high = outcome["disturbance_ci95"]
        rate = outcome["disturbance_success_rate"]
        text += f", after the disturbance {rate:.2f} [{low:.2f}, {high:.2f}]"
    return text + (f", angle at lift {outcome['grasp_angle_at_lift_deg_median']:.1f} deg,"
                   f" hold slip {outcome['hold_slip_mm_median']:.2f} mm")


def describe(row: dict) -> str:
    f = row["flicker"]
    return (
        f"noslip {row['noslip_iterations']} impratio {row['impratio']:g} tip {row['tip_contact']}:"
        f" creep median {row['creep_mm_per_s_median']:.3f}"
        f" max {row['creep_mm_per_s_max']:.3f} mm/s; success {row['held']}/{row['episodes']}"
        f" {_interval(row['outcome'])}; flicker {f['flickers']} in"
        f" {f['pressing_substeps']} pressing substeps ({f['flickers_sliding']} sliding,"
        f" {f['flickers_static']} static; >{DETECTABLE_N} N: {row['flickers_above_detection']});"
        f" losses by length {f['losses_by_length_1_to_10_substeps'][:5]};"
        f" control steps {row['control_step_losses']}/{row['control_steps_in_contact']};"
        f" by family " + ", ".join(f"{k} {v['flickers']}/{v['pressing_substeps']}"
                                   for k, v in f["by_family"].items())  # fmt: skip
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--noslip", default="3", help="noslip_iterations values")
    parser.add_argument("--impratio", default="10", help="impratio values")
    parser.add_argument("--tip-contact", nargs="+", default=["default"],
                        help="fingertip variants: default or solref=T:D,solimp=A:B:W,margin=M")
    parser.add_argument("--env", default="ReflexEnvs/Grasp-v0", help="a Grasp env id")
    parser.add_argument("--policy", default="cfgd", help="a policy name of the benchmark")
    parser.add_argument("--episodes", type=int, default=10, help="seeds per setting")
    parser.add_argument("--seed", type=int, default=0, help="first seed")
    parser.add_argument("--hold-s", type=float, default=2.0, help="static hold after the lift [s]")
    parser.add_argument("--json", type=Path, help="write the rows here")
    args = parser.parse_args(argv)
    try:
        settings = [
            Setting(int(noslip), float(impratio), *parse_tip_contact(tip))
            for noslip in args.noslip.split(",")
            for impratio in args.impratio.split(",")
            for tip in args.tip_contact
        ]
    except ValueError as exc:
        parser.error(str(exc))
    run = Run(args.env, args.policy, range(args.seed, args.seed + args.episodes), args.hold_s)
    rows = []
    for setting in settings:
        rows.append(measure(setting, run))
        print(describe(rows[-1]), flush=True)
    speed = interleaved_speed(settings, run)
    for row, value in zip(rows, speed, strict=True):
        row["hold_steps_per_s_interleaved"] = value
    print("static hold, same state, interleaved: "
          + ", ".join(f"{s.noslip}/{s.impratio:g}/{s.tip_contact}: {v:.0f} control steps/s"
                      for s, v in zip(settings, speed, strict=True)))  # fmt: skip
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        command = sys.argv[1:] if argv is None else argv
        args.json.write_text(json.dumps({"args": command, "rows": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
