"""The disturbances after the lift test's hold: scripted hand shake and a ramped object wrench.

The scripts act on what a robot knows, the step index and the fingertip positions (forward
kinematics of the joint readings), never on the object's state; :class:`SlipMonitor` reads the
object's state for the verdict only. Frames: world, z up; the grasp axis
(:func:`~reflex_envs.envs.grasp_axis.grasp_axis`) runs from fingertip 2's centre to fingertip
1's (two fingers: the pinch axis), or to the midpoint of fingertips 1 and 3 (three fingers).
"""

from __future__ import annotations

import numpy as np

from reflex_envs.envs.grasp_axis import PINCH, Opposition, centroid, grasp_axis, side_centre
from reflex_envs.envs.grasp_config import GraspTaskConfig

DISTURBANCES = ("none", "shake", "wrench")
"""Values of GraspEnv's ``disturbance``."""


def check_disturbance(disturbance: object) -> str:
    """``disturbance`` if it is one of :data:`DISTURBANCES`, else a ValueError naming it."""
    if not isinstance(disturbance, str) or disturbance not in DISTURBANCES:
        raise ValueError(
            f"disturbance must be one of {', '.join(map(repr, DISTURBANCES))}, got {disturbance!r}"
        )
    return disturbance


class ShakeScript:
    """The hand's twist during "shake": sinusoidal translations and a rotation about the grasp axis.

    Displacement along world axis j: ``A_j (1 - cos(2 pi f_j t))`` (amplitudes
    ``shake_amplitude_m``, frequencies ``shake_frequency_hz``); rotation about the grasp axis:
    ``R (1 - cos(2 pi f_r t))`` (``shake_rotation_rad``, ``shake_rotation_hz``). Velocities start
    and, after whole periods, end at zero. The rotation axis passes through both sides' centres:
    two fingertips lie on it and only translate; with three, fingertips 1 and 3 also move with
    the turning hand (the rigid-body velocity omega x r about the axis).
    """

    def __init__(self, config: GraspTaskConfig, dt: float, opposition: Opposition = PINCH) -> None:
        self.dt = dt
        self.opposition = opposition
        self.amplitude = np.asarray(config.shake_amplitude_m, dtype=float)
        self.omega = 2.0 * np.pi * np.asarray(config.shake_frequency_hz, dtype=float)
        self.rotation = float(config.shake_rotation_rad)
        self.rotation_omega = 2.0 * np.pi * float(config.shake_rotation_hz)

    def twist(self, k: int, fingertip_pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(linear (m, 3) [m/s], angular (m, 3) [rad/s]) fingertip velocities, world frame, for
        control step ``k`` of the shake (0 first), from the fingertip positions (m, 3) [m]."""
        t = (k + 0.5) * self.dt  # the middle of the coming step
        linear = self.amplitude * self.omega * np.sin(self.omega * t)
        rate = self.rotation * self.rotation_omega * np.sin(self.rotation_omega * t)
        angular = rate * grasp_axis(fingertip_pos, self.opposition)
        m = len(fingertip_pos)
        linear = np.tile(linear, (m, 1))
        if m > 2:  # fingertips off the axis (two fingertips both lie on it)
            through = side_centre(fingertip_pos, self.opposition[1])
            linear += np.cross(angular, fingertip_pos - through)
        return linear, np.tile(angular, (m, 1))


class WrenchRamp:
    """The external wrench of "wrench": a downward force, then a torque about the grasp axis.

    Each grows linearly with the steps of its ramp (``wrench_force_rate`` [N/s] up to
    ``wrench_force_max`` [N]; ``wrench_torque_rate`` [N m/s] up to ``wrench_torque_max``
    [N m]); it acts at the object's centre of mass (MuJoCo's ``xfrc_applied``).
    """

    def __init__(self, config: GraspTaskConfig, dt: float, opposition: Opposition = PINCH) -> None:
        self.config = config
        self.dt = dt
        self.opposition = opposition

    def force(self, k: int) -> float:
        """Downward force [N] during step ``k`` (0 first) of the force ramp."""
        c = self.config
        return min(c.wrench_force_rate * (k + 1) * self.dt, c.wrench_force_max)

    def torque(self, k: int) -> float:
        """Torque [N m] about the grasp axis during step ``k`` (0 first) of the torque ramp."""
        c = self.config
        return min(c.wrench_torque_rate * (k + 1) * self.dt, c.wrench_torque_max)

    def wrench(self, phase: str, k: int, fingertip_pos: np.ndarray) -> np.ndarray:
        """``xfrc_applied`` row (force [N], torque [N m]; world) for step ``k`` of ``phase``
        ("pull" or "twist"), from the fingertip positions (m, 3) [m]."""
        out = np.zeros(6)
        if phase == "pull":
            out[2] = -self.force(k)
        elif phase == "twist":
            out[3:] = self.torque(k) * grasp_axis(fingertip_pos, self.opposition)
        else:
            raise ValueError(f"no wrench in phase {phase!r}; phases: 'pull', 'twist'")
        return out


def rotation_angle(quat_a: np.ndarray, quat_b: np.ndarray) -> float:
    """Angle [rad] of the rotation between two unit quaternions (wxyz)."""
    dot = abs(float(np.dot(quat_a, quat_b)))
    return 2.0 * float(np.arccos(min(1.0, dot)))


class SlipMonitor:
    """The verdict of a ramp (privileged object state): has the object slipped in the hand?

    Force ramp: the object's centre has moved more than ``distance`` [m] relative to the
    fingertips' centroid since :meth:`start`; torque ramp: the object has rotated more than
    ``angle`` [rad] since then (the hand holds still meanwhile).
    """

    def __init__(self, distance: float, angle: float) -> None:
        self.distance, self.angle = distance, angle
        self._rel = np.zeros(3)
        self._quat = np.array([1.0, 0.0, 0.0, 0.0])

    def start(self, object_pos: np.ndarray, object_quat: np.ndarray, tips: np.ndarray) -> None:
        self._rel = object_pos - centroid(tips)
        self._quat = np.array(object_quat, dtype=float)

    def slipped(
        self, phase: str, object_pos: np.ndarray, object_quat: np.ndarray, tips: np.ndarray
    ) -> bool:
        """In ``phase`` "pull": moved too far; in "twist": rotated too far."""
        if phase == "twist":
            return rotation_angle(object_quat, self._quat) > self.angle
        return bool(np.linalg.norm(object_pos - centroid(tips) - self._rel) > self.distance)
