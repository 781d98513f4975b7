"""ReflexEnvs/GraspHardware-v0: the Grasp task's spaces over a robot connection."""

from __future__ import annotations

import math
import time
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import EzPickle

from reflex_envs.checks import check_positive
from reflex_envs.envs.grasp_interface import decode_action, grasp_action_space
from reflex_envs.envs.validation import validate_action
from reflex_envs.hardware.client import RobotClient
from reflex_envs.hardware.errors import RobotConnectionError
from reflex_envs.hardware.observation import MeasuredObservation
from reflex_envs.hardware.protocol import StateMessage
from reflex_envs.hardware.transport import DEFAULT_ENDPOINT


class HardwareGraspEnv(gym.Env[dict[str, np.ndarray], np.ndarray], EzPickle):
    """The Grasp task on a robot behind a :class:`~reflex_envs.hardware.server.RobotServer`.

    Same observation and action spaces as ``ReflexEnvs/Grasp-v0``, so the same policy object
    runs on either. The observation is built here, from the state message, by GraspEnv's own
    code (:class:`~reflex_envs.hardware.observation.MeasuredObservation`): fingertip poses by
    forward kinematics of the measured ``qpos`` on the robot model, ``contact_point`` /
    ``contact_normal`` from the sensor's tactile point and the fingertip pose.

    Step: ``a[:15] * v_max`` [rad/s] is sent as the joint velocity command (the server clamps
    it to its limits), ``a[15] > 0`` forwards the lift request; then the env waits for the next
    fresh state (the sensor rate paces the loop: 200 Hz). Finite values outside [-1, 1] are
    clipped; NaN, inf or a wrong shape raise ValueError.

    Reset: hello (adopts a restarted server), home, the driver's reset with ``seed`` (the sim
    server draws the episode of Grasp-v0 with that seed), enable, first state.

    Termination and metrics are whatever the driver reports: ``terminated`` / ``truncated``
    from its episode outcome (the sim server: the lift test and the Grasp time limit), merged
    with its metrics (the sim server: ``is_success`` and the lift metrics; a real robot may
    report none). The env also truncates after ``max_episode_seconds`` of steps, when the
    server stops accepting commands (e-stop, disabled; ``info["robot_mode"]``) and, at the first
    state that names another controller, when another client's hello has taken control
    (``info["robot_error"]`` says so; a further step raises it as
    :class:`~reflex_envs.hardware.errors.RobotConnectionError`). Reward is 0:
    the privileged state that shapes the sim reward does not exist on a robot.

    ``info`` each step: ``seq``, ``stamp_ns`` (the state's), ``missed_cycles`` (states skipped
    since the previous observation: the step came late), ``late`` (the returned state was sampled
    before this step's command was applied), ``missed_cycles_total`` and ``late_cycles_total``
    over the episode, ``lifting``, ``holding`` (the server's watchdog or a hold), ``robot_mode``.

    Errors: :class:`~reflex_envs.hardware.errors.RobotConnectionError` within ``timeout_s``
    when the server dies or restarts, :class:`~reflex_envs.hardware.errors.RobotCommandError`
    when it refuses a request (e.g. reset while e-stopped: call ``env.unwrapped.client.enable()``
    once the robot is safe).

    Args:
        endpoint: ``tcp://HOST:N`` of the robot server.
        key: The server's shared key, if any.
        timeout_s: Longest wait for a state or a reply [s] (< 1 s, so a dead server is noticed).
        max_episode_seconds: Truncate after this many seconds of steps; None: the driver decides.
        busy_timeout_s: Longest wait for the robot's home and reset [s].
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        endpoint: str = DEFAULT_ENDPOINT,
        key: bytes | str | None = None,
        timeout_s: float = 0.5,
        max_episode_seconds: float | None = 8.0,
        busy_timeout_s: float = 60.0,
    ) -> None:
        EzPickle.__init__(self, endpoint, key, timeout_s, max_episode_seconds, busy_timeout_s)
        if max_episode_seconds is not None:
            max_episode_seconds = check_positive("max_episode_seconds", max_episode_seconds)
        self.max_episode_seconds = max_episode_seconds
        self._observe = MeasuredObservation()
        self.robot = self._observe.robot
        self.observation_space = self._observe.observation_space
        self.action_space = grasp_action_space()
        self.client = RobotClient(endpoint, key, timeout_s, busy_timeout_s)
        self._state: StateMessage | None = None
        self._displaced: str | None = None
        self._max_steps: int | None = None
        self._steps = self._missed_total = self._late_total = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        if options:
            raise ValueError(f"HardwareGraspEnv.reset takes no options, got {sorted(options)}")
        client = self.client
        self._state = None
        self._displaced = None
        server = client.hello()
        client.home()
        metadata = client.reset(seed=seed)
        client.enable()
        state = self._first_state(client.episode)
        self._state = state
        self._steps = self._missed_total = self._late_total = 0
        if self.max_episode_seconds is not None:
            self._max_steps = math.ceil(self.max_episode_seconds * server["rate_hz"] - 1e-9)
        info = {"episode": state.episode, "seq": state.seq, "stamp_ns": state.robot.stamp_ns}
        info.update(metadata)
        return self._observation(state), info

    def _first_state(self, episode: int) -> StateMessage:
        """The first state of ``episode`` (bounded by the client's timeout per state)."""
        deadline = time.monotonic() + self.client.busy_timeout_s
        state = self.client.wait_state()
        while state.episode < episode:
            if time.monotonic() > deadline:
                raise RobotConnectionError(f"no state of episode {episode} from the server")
            state = self.client.wait_state(after_seq=state.seq)
        return state

    def step(
        self, action: np.ndarray
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        if self._displaced is not None:
            raise RobotConnectionError(self._displaced)
        qdot_fraction, lift = decode_action(validate_action(action, self.action_space))
        previous = self._state
        self.client.send_command(qdot_fraction * self.robot.v_max, previous.seq, lift=lift)
        state = self.client.wait_state(after_seq=previous.seq)
        self._state = state
        self._steps += 1
        missed = state.seq - previous.seq - 1
        late = state.cmd_state_seq < previous.seq
        self._missed_total += missed
        self._late_total += late
        outcome = state.robot.outcome
        terminated = outcome is not None and outcome.terminated
        self._displaced = self.client.displaced(state)
        truncated = (
            (outcome is not None and outcome.truncated)
            or self._displaced is not None
            or state.mode != "enabled"
            or (self._max_steps is not None and self._steps >= self._max_steps)
        )
        info: dict[str, Any] = {
            "seq": state.seq,
            "stamp_ns": state.robot.stamp_ns,
            "missed_cycles": missed,
            "late": late,
            "missed_cycles_total": self._missed_total,
            "late_cycles_total": self._late_total,
            "lifting": state.robot.lifting,
            "holding": state.holding,
            "robot_mode": state.mode,
        }
        if self._displaced is not None:
            info["robot_error"] = self._displaced
        if outcome is not None:
            info.update(outcome.metrics)
        return self._observation(state), 0.0, terminated, truncated and not terminated, info

    def _observation(self, state: StateMessage) -> dict[str, np.ndarray]:
        return self._observe(state.robot.qpos, state.robot.qvel, state.robot.tactile)

    def close(self) -> None:
        self.client.close()
