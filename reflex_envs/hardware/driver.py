"""What a lab implements for its robot: the :class:`RobotDriver` contract and its data types."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from reflex_envs.sensors import TactileReading
from reflex_envs.sim.robot import RobotInfo


@dataclass(frozen=True)
class JointLimits:
    """Joint limits the server enforces, in :data:`~reflex_envs.sim.robot.JOINTS` order, (15,)
    each: ``q_min``, ``q_max`` [rad] and ``v_max`` [rad/s] (> 0)."""

    q_min: np.ndarray
    q_max: np.ndarray
    v_max: np.ndarray

    @classmethod
    def from_robot(cls, robot: RobotInfo) -> JointLimits:
        """The limits of the shipped robot model (its MJCF, the single source of the numbers)."""
        return cls(robot.q_min.copy(), robot.q_max.copy(), robot.v_max.copy())


@dataclass(frozen=True)
class EpisodeOutcome:
    """How an episode ended, as far as the driver knows.

    ``metrics`` holds whatever the driver can report (scalars or short strings: the simulator
    reports ``is_success`` and the lift metrics of the Grasp envs; a real robot may report
    nothing). It is merged into the final ``info`` of
    :class:`~reflex_envs.hardware.env.HardwareGraspEnv`.
    """

    terminated: bool
    truncated: bool
    metrics: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class RobotState:
    """One sample of the robot, as the driver reads it.

    Attributes:
        qpos: Joint positions [rad], (15,), :data:`~reflex_envs.sim.robot.JOINTS` order.
        qvel: Joint velocities [rad/s], (15,).
        tactile: The fingertip sensors' reading, each row in its own fingertip frame (what the
            sensor reports: contact probability, point on the sphere [m], force on the tip [N]).
        stamp_ns: When the sample was taken, ``time.monotonic_ns()`` of the server host [ns].
        lifting: The driver is running the lift test.
        outcome: Set once the episode is over (until the next :meth:`RobotDriver.reset`).
    """

    qpos: np.ndarray
    qvel: np.ndarray
    tactile: TactileReading
    stamp_ns: int
    lifting: bool = False
    outcome: EpisodeOutcome | None = None


class RobotDriver(ABC):
    """The robot behind a :class:`~reflex_envs.hardware.server.RobotServer`.

    The server owns the clock and the safety logic (limits, watchdog, e-stop latch); the driver
    only talks to the robot. Threading: the server calls every method from its loop thread,
    except :meth:`home` and :meth:`reset`, which it runs on a worker thread; while one of those
    runs, the loop calls nothing but :meth:`estop`, which must therefore be thread-safe and
    return promptly (it may also be called while the robot is moving on its own).
    """

    name: str = "driver"
    """A short name reported to clients in the hello reply."""

    @property
    @abstractmethod
    def limits(self) -> JointLimits:
        """The joint limits the server clamps every command to."""

    @property
    @abstractmethod
    def rate_hz(self) -> float:
        """State rate [Hz]: the server calls :meth:`read_state` this often (200 Hz)."""

    @abstractmethod
    def read_state(self) -> RobotState:
        """The robot's state now; called once per cycle. A simulator advances one period here."""

    @abstractmethod
    def command(self, qdot: np.ndarray, lift: bool) -> None:
        """Track joint velocities ``qdot`` [rad/s], (15,), already clamped by the server.

        ``lift`` asks for the lift test; a driver that runs it ignores ``qdot`` until it ends.
        """

    @abstractmethod
    def hold(self) -> None:
        """Hold the current position (zero velocity) until the next :meth:`command`."""

    @abstractmethod
    def estop(self) -> None:
        """Emergency stop: stop all motion now. Thread-safe; the server latches the e-stop."""

    def enable(self) -> None:  # noqa: B027  (optional hook; no-op by default)
        """Leave the e-stopped or disabled state: ready for commands (the robot still holds)."""

    @abstractmethod
    def home(self) -> None:
        """Move to the home configuration and hold there; blocks until done."""

    @abstractmethod
    def reset(self, seed: int | None) -> dict[str, Any]:
        """Start a new episode (a simulator samples a new object); blocks until ready.

        Returns metadata for the reset ``info`` (scalars or short strings; may be empty).
        """

    def close(self) -> None:  # noqa: B027  (optional hook; no-op by default)
        """Release the robot's resources."""
