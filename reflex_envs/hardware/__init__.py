"""A robot behind the Grasp envs' spaces: protocol, server, drivers, client and env.

A lab implements a :class:`RobotDriver` for its robot and serves it with :class:`RobotServer`;
policies reach it through ``ReflexEnvs/GraspHardware-v0`` (:class:`HardwareGraspEnv`).
:class:`SimDriver` puts the Grasp simulation behind the same protocol; :class:`KinematicDriver`
is the smallest complete driver (a template). Needs the ``hardware``
extra (pyzmq, msgspec). Specification: docs/hardware.md.
"""

from reflex_envs.hardware.client import RobotClient
from reflex_envs.hardware.driver import EpisodeOutcome, JointLimits, RobotDriver, RobotState
from reflex_envs.hardware.env import HardwareGraspEnv
from reflex_envs.hardware.errors import ProtocolError, RobotCommandError, RobotConnectionError
from reflex_envs.hardware.kinematic_driver import KinematicDriver
from reflex_envs.hardware.latency import measure_loopback_latency
from reflex_envs.hardware.server import RobotServer
from reflex_envs.hardware.sim_driver import SimDriver
from reflex_envs.hardware.transport import DEFAULT_ENDPOINT
from reflex_envs.hardware.wire import PROTOCOL_VERSION

__all__ = [
    "DEFAULT_ENDPOINT",
    "PROTOCOL_VERSION",
    "EpisodeOutcome",
    "HardwareGraspEnv",
    "JointLimits",
    "KinematicDriver",
    "ProtocolError",
    "RobotClient",
    "RobotCommandError",
    "RobotConnectionError",
    "RobotDriver",
    "RobotServer",
    "RobotState",
    "SimDriver",
    "measure_loopback_latency",
]
