"""KinematicDriver: the smallest complete RobotDriver (integrates commands, touches nothing)."""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np

from reflex_envs.hardware.driver import JointLimits, RobotDriver, RobotState
from reflex_envs.sensors import TactileReading
from reflex_envs.sensors.timing import SENSOR_RATE_HZ
from reflex_envs.sim.robot import JOINTS, RobotInfo
from reflex_envs.sim.scene import build_controller_model


class KinematicDriver(RobotDriver):
    """A robot without physics: each cycle integrates the commanded joint velocities.

    A template for a lab's own driver (every method of the contract, nothing else) and a
    stand-in to test clients and deployment plumbing against: no contacts (the tactile reading
    is always empty), no lift test (``lift`` is ignored, no outcome is ever reported). Limits
    are the shipped robot model's.

    Args:
        rate_hz: State rate [Hz].
        home: Home configuration [rad], (15,); zeros when None (clipped into the limits).
    """

    name = "kinematic"

    def __init__(self, rate_hz: float = SENSOR_RATE_HZ, home: np.ndarray | None = None) -> None:
        if not rate_hz > 0:
            raise ValueError(f"rate_hz must be > 0, got {rate_hz!r}")
        self._limits = JointLimits.from_robot(RobotInfo.from_model(build_controller_model()))
        self._rate_hz = float(rate_hz)
        q_home = np.zeros(len(JOINTS)) if home is None else np.asarray(home, dtype=np.float64)
        self._home = np.clip(q_home, self._limits.q_min, self._limits.q_max)
        self.q = self._home.copy()
        """Joint positions [rad]."""
        self.qdot = np.zeros(len(JOINTS))
        """Joint velocities being tracked [rad/s]."""
        self._estop = threading.Event()

    @property
    def limits(self) -> JointLimits:
        return self._limits

    @property
    def rate_hz(self) -> float:
        return self._rate_hz

    def read_state(self) -> RobotState:
        if self._estop.is_set():
            self.qdot = np.zeros(len(JOINTS))
        self.q = np.clip(self.q + self.qdot / self._rate_hz, self._limits.q_min, self._limits.q_max)
        return RobotState(
            self.q.copy(), self.qdot.copy(), TactileReading.no_contact(), time.monotonic_ns()
        )

    def command(self, qdot: np.ndarray, lift: bool) -> None:
        self.qdot = np.array(qdot, dtype=np.float64)

    def hold(self) -> None:
        self.qdot = np.zeros(len(JOINTS))

    def estop(self) -> None:
        self._estop.set()

    def enable(self) -> None:
        self._estop.clear()
        self.hold()

    def home(self) -> None:
        self.q = self._home.copy()
        self.hold()

    def reset(self, seed: int | None) -> dict[str, Any]:
        self.home()
        return {}
