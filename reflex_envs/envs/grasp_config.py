"""The numbers of the Grasp task, in one frozen dataclass (the robot's own numbers are in MJCF)."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from reflex_envs.checks import check_int, check_number, check_sequence

MAX_PHASE_SECONDS = 60.0
"""Longest lift-test phase (squeeze, raise, hold) a config accepts [s], so every lift ends."""

_INTEGERS: dict[str, tuple[int, int]] = {
    "substeps": (1, 100),
    "reach_max_steps": (1, 10_000),
    "settle_steps": (0, 10_000),
}
"""Allowed range of each integer field (substeps: 10 Hz to 1 kHz control)."""

_NUMBERS: dict[str, dict[str, float | bool]] = {
    "object_xy_jitter": {"low": 0.0, "high": 0.1},
    "box_yaw_max": {"low": 0.0, "high": math.pi},
    "cylinder_offset_max": {"low": 0.0, "high": 2.0},
    "ellipsoid_offset_max": {"low": 0.0, "high": 2.0},
    "other_yaw_max": {"low": 0.0, "high": math.pi},
    "other_offset_max": {"low": 0.0, "high": 2.0},
    "finger_opening": {"low": -math.pi / 2, "high": math.pi / 2},
    "reach_tolerance": {"low": 0.0, "low_open": True, "high": 0.1},
    "reach_step": {"low": 0.0, "low_open": True, "high": 0.05},
    "palm_clearance": {"low": 0.0, "high": 0.5},
    "lift_angle_window": {"low": 0.0, "high": 1.0},
    "squeeze_speed": {"low": 0.0, "high": 1.0},
    "squeeze_time": {"low": 0.0, "low_open": True, "high": MAX_PHASE_SECONDS},
    "raise_height": {"low": 0.0, "low_open": True, "high": 0.5},
    "raise_time": {"low": 0.0, "low_open": True, "high": MAX_PHASE_SECONDS},
    "hold_time": {"low": 0.0, "low_open": True, "high": MAX_PHASE_SECONDS},
    "success_height": {"low": 0.0, "high": 0.5},
    "success_between_tips": {"low": 0.0, "low_open": True, "high": 1.0},
    "knocked_distance": {"low": 0.0, "low_open": True, "high": 3.0},
    "lift_grip_force": {"low": 0.0, "low_open": True, "high": 30.0},
    "lift_grip_gain": {"low": 0.0, "low_open": True, "high": 1.0},
    "shake_rotation_rad": {"low": 0.0, "high": math.pi / 2},
    "shake_rotation_hz": {"low": 0.0, "high": 20.0},
    "shake_time": {"low": 0.0, "low_open": True, "high": MAX_PHASE_SECONDS},
    "shake_settle_time": {"low": 0.0, "low_open": True, "high": MAX_PHASE_SECONDS},
    "wrench_torque_rate": {"low": 0.0, "low_open": True, "high": 100.0},
    "wrench_torque_max": {"low": 0.0, "low_open": True, "high": 10.0},
    "wrench_release_time": {"low": 0.0, "low_open": True, "high": MAX_PHASE_SECONDS},
    "wrench_force_rate": {"low": 0.0, "low_open": True, "high": 1000.0},
    "wrench_force_max": {"low": 0.0, "low_open": True, "high": 200.0},
    "slip_distance": {"low": 0.0, "low_open": True, "high": 0.1},
    "slip_angle": {"low": 0.0, "low_open": True, "high": math.pi},
}
"""Allowed range of each number field (SI units); fields not listed must be finite. The wrench
ramps take at most max / rate <= 60 s each (checked in ``__post_init__``)."""

_TRIPLES: dict[str, dict[str, float | bool]] = {
    "shake_amplitude_m": {"low": 0.0, "high": 0.1},
    "shake_frequency_hz": {"low": 0.0, "high": 20.0},
}
"""Allowed range of each entry of the (x, y, z) fields."""


@dataclass(frozen=True)
class GraspTaskConfig:
    """Timing, pre-grasp, lift-test, termination and reward constants of the Grasp envs.

    Units: s, m, rad, m/s. Frames: world (z up, table surface at z = 0, the pinch axis of the
    pre-grasp along world y, the approach along -z). Every field is checked on construction
    (TypeError for a non-number, ValueError outside its range; ranges in ``_INTEGERS`` and
    ``_NUMBERS``): every time is finite and > 0, each lift phase at most
    :data:`MAX_PHASE_SECONDS`, so no episode can run forever.
    """

    # Timing.
    substeps: int = 5
    """Physics steps (1 ms each) per control step: 200 Hz control, the tactile sensor's rate."""

    # Object placement and the pre-grasp.
    object_xy: tuple[float, float] = (0.45, 0.0)
    """Nominal object position on the table [m]."""
    object_xy_jitter: float = 0.02
    """Uniform jitter of the object position on the table [m] (the reach follows it)."""
    box_yaw_max: float = 0.6
    """Box rotation about the vertical, uniform in +-this x pregrasp_error [rad]."""
    cylinder_offset_max: float = 0.7
    """Reach target offset along world x for cylinders, +-this x radius x pregrasp_error."""
    ellipsoid_offset_max: float = 0.6
    """Reach target offset along world z for ellipsoids, +-this x semi-axis c x pregrasp_error."""
    other_yaw_max: float = 0.6
    """Superquadric and torus: yaw error [rad], as for boxes."""
    other_offset_max: float = 0.3
    """Superquadric and torus: horizontal and vertical offset, x half-extent x pregrasp_error."""
    finger_opening: float = 0.35
    """Pre-shape: MCP = -opening, PIP = +opening [rad], so the fingertips face each other."""
    reach_tolerance: float = 0.002
    """The reach stops when the fingertip centre is this close to its target [m]."""
    reach_step: float = 0.02
    """Integration step of the kinematic reach [s] (shorter than the QP's 0.05 s horizon)."""
    reach_max_steps: int = 150
    """Reach iterations per waypoint before giving up (3 s of motion)."""
    palm_clearance: float = 0.03
    """Minimum height of the palm above the object's top during the reach [m]."""
    settle_steps: int = 20
    """Control steps of physics after placing the robot, with zero command, before the episode."""

    # The lift test, identical for every policy.
    lift_angle_window: float = 0.025
    """[s] the true angle at the lift request falls back to the last one with both true
    contacts within this window (sliding contacts flicker for single physics steps)."""
    squeeze_speed: float = 0.02
    """Largest fingertip speed toward (or away from) the other fingertip in the lift test [m/s]."""
    lift_grip_force: float = 5.0
    """Normal force [N] per fingertip that the lift test regulates from the tactile force
    reading, the same for every policy: a firm human precision pinch on a 20-220 g object."""
    lift_grip_gain: float = 0.01
    """[m/(s N)] closing speed per newton of grip-force error, clipped to ``squeeze_speed``."""
    squeeze_time: float = 0.25
    """[s] closing to the grip force before the raise."""
    raise_height: float = 0.10
    """[m] the raise, at constant speed over ``raise_time`` [s]."""
    raise_time: float = 1.0
    hold_time: float = 1.0
    """[s] holding still at the grip force; ``info["hold_slip_mm"]`` is measured over it."""
    success_height: float = 0.05
    """Success: the object's centre ends at least this much above its resting height [m] ..."""
    success_between_tips: float = 0.03
    """... and within this distance of the segment between the fingertip centres [m]."""

    # Disturbances after the hold (GraspEnv's ``disturbance``), the same for every policy.
    shake_amplitude_m: tuple[float, float, float] = (0.02, 0.02, 0.02)
    """"shake": hand translation amplitudes along world x, y, z [m] (sinusoids) ..."""
    shake_frequency_hz: tuple[float, float, float] = (2.0, 1.5, 2.5)
    """... and their frequencies [Hz]."""
    shake_rotation_rad: float = 0.15
    """"shake": amplitude of the hand's rotation about the pinch axis [rad] ..."""
    shake_rotation_hz: float = 1.0
    """... and its frequency [Hz]."""
    shake_time: float = 2.0
    """[s] of shaking; then ``shake_settle_time`` [s] of holding still before the verdict."""
    shake_settle_time: float = 0.25
    wrench_torque_rate: float = 0.5
    """"wrench": first a torque about the pinch axis on the object grows at this rate [N m/s]..."""
    wrench_torque_max: float = 0.5
    """... up to this torque [N m] (``resisted_torque_nm`` is censored at it); then ..."""
    wrench_release_time: float = 0.1
    """... [s] without external wrench, then ..."""
    wrench_force_rate: float = 20.0
    """... a downward force on the object's centre of mass grows at this rate [N/s] ..."""
    wrench_force_max: float = 20.0
    """... up to this force [N] (``resisted_force_n`` is censored at it)."""
    slip_distance: float = 0.005
    """[m] a ramp ends when the object has moved this far relative to the fingertip midpoint
    since the ramp began ..."""
    slip_angle: float = 0.1
    """... or (torque ramp) rotated this far [rad]."""

    # Truncation.
    knocked_distance: float = 0.10
    """Truncate when the object's centre has moved this far from where it started [m]."""

    # Reward shaping (see GraspEnv's docstring); reward == sum of info["reward_*"].
    reward_contact: float = 0.01
    """Per step and fingertip in (true) contact."""
    reward_angle: float = 1.0
    """Times the decrease of the true mean grasp angle [rad] while both fingertips touch."""
    reward_success: float = 10.0
    """At the end of a successful lift test."""
    reward_knocked: float = -5.0
    """When the object is knocked away."""

    def __post_init__(self) -> None:
        for f in fields(self):
            name, value = f"GraspTaskConfig.{f.name}", getattr(self, f.name)
            if f.name in _INTEGERS:
                low, high = _INTEGERS[f.name]
                check_int(name, value, low=low, high=high)
            elif f.name == "object_xy":
                xy = check_sequence(name, value)
                if len(xy) != 2:
                    raise ValueError(f"{name} must be two numbers (x, y) [m], got {value!r}")
                for i, v in enumerate(xy):
                    check_number(f"{name}[{i}]", v, low=-1.0, high=1.0)
            elif f.name in _TRIPLES:
                xyz = check_sequence(name, value)
                if len(xyz) != 3:
                    raise ValueError(f"{name} must be three numbers (x, y, z), got {value!r}")
                for i, v in enumerate(xyz):
                    check_number(f"{name}[{i}]", v, **_TRIPLES[f.name])
            elif f.type in ("float", float):
                check_number(name, value, **_NUMBERS.get(f.name, {}))
        for ramp in ("torque", "force"):
            seconds = getattr(self, f"wrench_{ramp}_max") / getattr(self, f"wrench_{ramp}_rate")
            if seconds > MAX_PHASE_SECONDS:
                raise ValueError(
                    f"GraspTaskConfig.wrench_{ramp}_max / wrench_{ramp}_rate must be at most "
                    f"{MAX_PHASE_SECONDS:g} s (the ramp's length), got {seconds:g} s"
                )
