"""SimDriver: the Grasp envs' simulation as a robot, stepped in real time by a RobotServer."""

from __future__ import annotations

import threading
import time
from dataclasses import replace
from typing import Any

import numpy as np

from reflex_envs.envs.grasp import GraspEnv, home_configuration
from reflex_envs.envs.grasp_interface import (
    EPISODE_METRIC_KEYS,
    N_JOINTS,
    encode_action,
    encode_velocities,
)
from reflex_envs.hardware.driver import EpisodeOutcome, JointLimits, RobotDriver, RobotState
from reflex_envs.sensors import TactileNoise, TactileReading
from reflex_envs.sim.objects import PAPER_FAMILIES
from reflex_envs.sim.physics import hold_configuration


def _plain(value: Any) -> Any:
    """A numpy scalar as the Python scalar msgpack can carry."""
    return value.item() if isinstance(value, np.generic) else value


def _reading(obs: dict[str, np.ndarray]) -> TactileReading:
    """The tactile reading (fingertip frames) a Grasp env observation carries, in float64."""
    return TactileReading(
        prob=obs["tactile_prob"].astype(np.float64),
        point=obs["tactile_point"].astype(np.float64),
        force=obs["tactile_force"].astype(np.float64),
    )


class SimDriver(RobotDriver):
    """The MuJoCo scene of the Grasp envs behind the protocol, in real time.

    One source of truth: the driver owns a :class:`~reflex_envs.envs.grasp.GraspEnv` and drives
    it through ``reset`` and ``step`` only, so the scene, the 1 kHz physics (5 substeps per 5 ms
    cycle), the tactile noise pipeline (on the server side, seeded by the env's ``np_random``),
    the lift test and the episode metrics are the env's own. The server calls
    :meth:`read_state` at 200 Hz; each call advances the simulation one control period with the
    latest command, so simulated time follows wall time.

    Behaviour as a robot:

    * ``command(qdot, lift)``: the env action of ``qdot / v_max`` and the lift request;
      once the lift test runs, the env runs it to the end and ignores joint commands (a watchdog
      hold does not interrupt it; an e-stop does).
    * ``estop``: the simulation stops (the robot's joint velocities are zeroed and physics
      pauses, like brakes) until ``enable``.
    * After ``reset`` the simulation waits, reporting the reset state, for the first command:
      the episode starts with the policy's first action, as in Grasp-v0 (then it runs in real
      time whatever the client does; a late command finds the previous one applied).
    * When the episode ends (termination or truncation) the simulation pauses and every state
      carries the outcome (the entries of the final ``info`` named in
      :data:`~reflex_envs.envs.grasp_interface.EPISODE_METRIC_KEYS`).
    * ``home``: the episode ends and the arm-hand is parked at the Grasp env's home
      configuration (a simulator teleports); ``reset(seed)``: ``GraspEnv.reset(seed=seed)`` draws
      a new object and reaches the pre-grasp, so equal seeds give the episodes of Grasp-v0.

    Args:
        objects, sizes, tactile_noise, pregrasp_error, max_episode_seconds: as for
            ``ReflexEnvs/Grasp-v0``.
        seed: Seed of the first episode when the first :meth:`reset` passes none.
    """

    name = "sim"

    def __init__(
        self,
        objects: tuple[str, ...] | list[str] | str = PAPER_FAMILIES,
        sizes: tuple[int, ...] | list[int] | None = None,
        tactile_noise: str | TactileNoise = "paper",
        pregrasp_error: float = 1.0,
        max_episode_seconds: float = 8.0,
        seed: int | None = None,
    ) -> None:
        self.env = GraspEnv(
            objects=objects,
            sizes=sizes,
            tactile_noise=tactile_noise,
            pregrasp_error=pregrasp_error,
            max_episode_seconds=max_episode_seconds,
        )
        self._limits = JointLimits.from_robot(self.env.robot)
        self._first_seed = seed
        self._action = np.zeros(self.env.action_space.shape, np.float32)
        self._estop = threading.Event()
        self._braked = False
        self._running = False
        self._started = False
        self._state = self._parked()

    @property
    def limits(self) -> JointLimits:
        return self._limits

    @property
    def rate_hz(self) -> float:
        return 1.0 / self.env.dt

    def read_state(self) -> RobotState:
        if self._estop.is_set() and self._running and not self._braked:
            hold_configuration(self.env.model, self.env.data, self.env.robot)
            self._braked = True
            self._state = self._sample(self._state.tactile, self._state.lifting, None)
        if self._estop.is_set() or not (self._running and self._started):
            return replace(self._state, stamp_ns=time.monotonic_ns())
        obs, _, terminated, truncated, info = self.env.step(self._action)
        outcome = None
        if terminated or truncated:
            metrics = {k: _plain(info[k]) for k in EPISODE_METRIC_KEYS if k in info}
            outcome = EpisodeOutcome(bool(terminated), bool(truncated), metrics)
            self._running = False
        self._state = self._sample(
            _reading(obs), bool(info.get("lifting", self._state.lifting)), outcome, obs
        )
        return self._state

    def command(self, qdot: np.ndarray, lift: bool) -> None:
        self._started = True
        self._action = encode_velocities(qdot, self._limits.v_max, lift)

    def hold(self) -> None:
        self._action = encode_action(np.zeros(N_JOINTS), lift=False)

    def estop(self) -> None:
        self._estop.set()

    def enable(self) -> None:
        self._estop.clear()
        self._braked = False
        self.hold()

    def home(self) -> None:
        self._running = False
        self._state = self._parked()

    def reset(self, seed: int | None) -> dict[str, Any]:
        if seed is None:
            seed, self._first_seed = self._first_seed, None
        obs, _ = self.env.reset(seed=seed)
        self.hold()
        self._braked = False
        self._state = self._sample(_reading(obs), False, None, obs)
        self._running = True
        self._started = False
        setup = self.env.setup
        return {"object_family": setup.obj.family, "object_size": int(setup.size_index)}

    def close(self) -> None:
        self.env.close()

    # ------------------------------------------------------------------ samples
    def _sample(
        self,
        reading: TactileReading,
        lifting: bool,
        outcome: EpisodeOutcome | None,
        obs: dict[str, np.ndarray] | None = None,
    ) -> RobotState:
        """A state from the simulation (float64 joints), or from ``obs`` once it has diverged."""
        robot, data = self.env.robot, self.env.data
        if data is not None:
            qpos, qvel = data.qpos[robot.qpos_adr].copy(), data.qvel[robot.dof_adr].copy()
        else:
            qpos, qvel = obs["qpos"].astype(np.float64), obs["qvel"].astype(np.float64)
        return RobotState(qpos, qvel, reading, time.monotonic_ns(), lifting, outcome)

    def _parked(self) -> RobotState:
        """At the home configuration, at rest, touching nothing."""
        q = home_configuration(self.env.config)
        return RobotState(q, np.zeros_like(q), TactileReading.no_contact(), time.monotonic_ns())
