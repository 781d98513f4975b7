"""Stepping the arm-hand scene: joint-velocity tracking at 1 kHz and blow-up detection."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from reflex_envs.sim.robot import RobotInfo

_MAX_SPEED = 100.0
"""[rad/s or m/s] any generalised velocity above this is treated as a blow-up."""


_BADQACC = int(mujoco.mjtWarning.mjWARN_BADQACC)
_RK4 = int(mujoco.mjtIntegrator.mjINT_RK4)


class PhysicsDiverged(RuntimeError):
    """The simulation produced non-finite or absurd state; the episode cannot go on."""


def hold_configuration(model: mujoco.MjModel, data: mujoco.MjData, robot: RobotInfo) -> None:
    """Zero the joint velocities and set each actuator's integrated target to the current q."""
    data.qvel[robot.dof_adr] = 0.0
    data.act[robot.actuator_ids] = data.qpos[robot.qpos_adr]
    data.ctrl[robot.actuator_ids] = 0.0
    mujoco.mj_forward(model, data)


def state_key(data: mujoco.MjData) -> bytes:
    """``qpos`` and ``qvel`` as bytes: a changed key means the state was changed (for
    :func:`step_joint_velocity`'s ``forwarded``)."""
    return data.qpos.tobytes() + data.qvel.tobytes()


def step_joint_velocity(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    robot: RobotInfo,
    qdot: np.ndarray,
    substeps: int,
    forwarded: bool = False,
) -> None:
    """Track ``qdot`` [rad/s] for ``substeps`` physics steps, then recompute the final state.

    Each joint's intvelocity actuator integrates the command into a position target (clamped to
    the joint range) and tracks it with PD gains and effort limits from the MJCF; gravity is
    compensated. Raises :class:`PhysicsDiverged` instead of returning NaN state.

    ``forwarded``: ``data`` holds ``mj_forward``'s results for its current state on ``model``
    (nothing changed since, as after this function or :func:`hold_configuration`). The first
    substep then starts at ``mj_step2``, skipping the position and velocity stages (collision,
    kinematics, inertia) that ``mj_step`` would recompute from the same state: the same
    operations on the same values, so the same result bit for bit, in less time. ``mj_step2``
    integrates as ``mj_step`` does with Euler, implicit and implicitfast (the scene's
    integrator), not with RK4 (it falls back to Euler), and a control callback would not run
    (``mj_step1`` and ``mj_forward`` call it): with either, every substep is a full ``mj_step``.
    The first substep also skips ``mj_checkPos`` and ``mj_checkVel``, and no MuJoCo call has
    checked this state (each ``mj_step`` checks the state it starts from, not the one it ends
    at). What covers it after this function is the check at its end (finite ``qpos``, finite
    ``qvel`` of at most ``_MAX_SPEED``, else :class:`PhysicsDiverged`): stricter than
    ``mj_checkVel`` (NaN or above 1e10), as strict as ``mj_checkPos`` but that a finite
    ``|qpos|`` above 1e10 passes. So after any change to ``model`` or to ``data`` (state,
    mocap, ``eq_active``, other inputs) since that ``mj_forward``, call ``mujoco.mj_forward``
    before passing ``forwarded=True``, or pass False.
    """
    data.ctrl[robot.actuator_ids] = qdot
    bad_qacc = data.warning[_BADQACC]
    bad_before = bad_qacc.number
    step = mujoco.mj_step
    if (forwarded and substeps > 0 and model.opt.integrator != _RK4
            and mujoco.get_mjcb_control() is None):  # fmt: skip
        mujoco.mj_step2(model, data)
        substeps -= 1
    for _ in range(substeps):
        step(model, data)
    mujoco.mj_forward(model, data)  # positions, contacts and forces of the final state
    if bad_qacc.number != bad_before:
        raise PhysicsDiverged(f"unstable simulation (bad acceleration) at t = {data.time:.3f} s")
    # The ufuncs' reductions: ndarray.max() and .all() without their Python dispatch.
    speed = float(np.maximum.reduce(np.abs(data.qvel)))  # NaN or inf when any velocity is
    if not (np.logical_and.reduce(np.isfinite(data.qpos)) and math.isfinite(speed)):
        raise PhysicsDiverged(f"non-finite state at t = {data.time:.3f} s")
    if speed > _MAX_SPEED:
        raise PhysicsDiverged(f"velocity {speed:.3g} above {_MAX_SPEED} at t = {data.time:.3f} s")
