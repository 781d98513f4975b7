"""Scene composition with mujoco.MjSpec: robot + table (+ object), and the simulator settings."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from reflex_envs.sim.robot import TWO_FINGER, ArmHand

TABLE_HALF_SIZE = (0.6, 0.6, 0.02)
"""Table top half extents [m]; its top surface is the plane z = TABLE_TOP_Z."""
TABLE_CENTRE_XY = (0.5, 0.0)
TABLE_TOP_Z = 0.0
"""Height of the table surface in the world frame [m]; the arm base stands on it."""


@dataclass(frozen=True)
class PhysicsConfig:
    """Simulator settings (the lab's, see docs): 1 kHz physics, elliptic cone, Newton."""

    timestep: float = 0.001
    """Physics step [s]."""
    impratio: float = 10.0
    noslip_iterations: int = 3
    """Noslip post-solver iterations: a static hold at 5 N creeps 0.006 mm/s median (0.14 max)
    instead of 0.13 (0.55) without, at 0.6x the physics speed of a held object
    (scripts/hold_fidelity.py)."""
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)


def _apply_physics(spec: mujoco.MjSpec, physics: PhysicsConfig) -> None:
    opt = spec.option
    opt.timestep = physics.timestep
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.impratio = physics.impratio
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
    opt.noslip_iterations = physics.noslip_iterations
    opt.gravity = np.array(physics.gravity)
    # A blow-up must surface as non-finite state (reported by the env), not as MuJoCo's silent
    # reset of the simulation to its initial state.
    opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET


def _limit_integrated_targets(spec: mujoco.MjSpec, joints: tuple[str, ...]) -> None:
    """Clamp each intvelocity actuator's integrated target to its joint's range."""
    for name in joints:
        joint = spec.joint(name)
        actuator = spec.actuator(name)
        actuator.actlimited = mujoco.mjtLimited.mjLIMITED_TRUE
        actuator.actrange = np.array(joint.range)


def add_table(spec: mujoco.MjSpec) -> None:
    """The table top as a static box whose surface is z = TABLE_TOP_Z."""
    hx, hy, hz = TABLE_HALF_SIZE
    spec.worldbody.add_geom(
        name="table",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[hx, hy, hz],
        pos=[TABLE_CENTRE_XY[0], TABLE_CENTRE_XY[1], TABLE_TOP_Z - hz],
        friction=[0.7, 0.005, 0.0001],
        contype=1,
        conaffinity=3,
        rgba=[0.45, 0.35, 0.27, 1.0],
    )


def robot_scene_spec(
    physics: PhysicsConfig | None = None, arm_hand: ArmHand = TWO_FINGER
) -> mujoco.MjSpec:
    """``arm_hand`` on the table, with the simulator settings: the base every scene adds to."""
    spec = arm_hand.spec()
    _apply_physics(spec, physics or PhysicsConfig())
    _limit_integrated_targets(spec, arm_hand.joints)
    add_table(spec)
    spec.worldbody.add_light(pos=[0.5, 0.0, 2.0], dir=[0.0, 0.0, -1.0], diffuse=[0.8, 0.8, 0.8])
    return spec


def build_controller_model(arm_hand: ArmHand = TWO_FINGER) -> mujoco.MjModel:
    """The controller's model: ``arm_hand`` and the (known, static) table, no object."""
    return robot_scene_spec(arm_hand=arm_hand).compile()
