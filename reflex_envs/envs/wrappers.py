"""Wrappers that learning needs, each usable on the env and, without one, on a deployed policy.

The envs stay unchanged, so every policy is scored on the same task; a learning agent may see a
different action space through these wrappers:

* :class:`FingertipVelocityAction` (Grasp envs): the agent commands both fingertips' linear
  velocities (world axes, or each fingertip's closing / lateral / up axes), mapped to joint
  velocities by the same eq. (6) QP the reflex controller and the lift test use
  (:class:`~reflex_envs.control.FingertipController`).
* :class:`AutoLift` (Grasp envs): the lift test is requested by the measured criterion (both
  fingertips sense contact and their mean grasp angle is small) instead of by the agent.
* :class:`FastForwardLift` (Grasp envs, training only): the scripted lift test, which ignores
  the agent's commands, runs to the end of the episode inside one agent step.
* :class:`SuccessBonus` (any env with ``info["is_success"]``) and :class:`ClosingReward`
  (Grasp envs): training-only reward shaping.

An action wrapper here is a thin shell around an :class:`ActionMap`: a stateless function of the
inner env's latest observation and the agent's action that gives the inner env's action. The
same maps run a trained agent on the raw env (``policies.learned``), so training and deployment
share one code path. :func:`wrap` builds a stack from JSON-friendly :class:`WrapperSpec` entries.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from reflex_envs.checks import check_choice, check_number, check_positive
from reflex_envs.control import SOLVED, FingertipController
from reflex_envs.envs.grasp_interface import (
    CONTACT_THRESHOLD,
    LIFT_INDEX,
    N_JOINTS,
    measured_mean_angle,
)
from reflex_envs.sim.scene import build_controller_model

Observation = Mapping[str, np.ndarray]
"""One (unbatched) observation of a Grasp env."""


class ActionMap(Protocol):
    """Agent action -> inner env action, given the inner env's latest observation."""

    def space(self, inner: spaces.Box) -> spaces.Box:
        """The action space the agent sees, for an inner env with action space ``inner``."""
        ...

    def __call__(self, observation: Observation, action: np.ndarray) -> np.ndarray:
        """The inner env's action for the agent's ``action`` (float32)."""
        ...


FRAMES = ("world", "pinch")
"""Frames of :class:`FingertipVelocityMap`'s action."""


def pinch_frames(fingertip_pos: np.ndarray) -> np.ndarray:
    """Per fingertip, the rows (closing, lateral, up) of its pinch frame, shape (2, 3, 3).

    closing: unit vector toward the other fingertip centre; up: world z made orthogonal to the
    pinch axis (world x if the axis is vertical); lateral = up x closing of fingertip 1, shared
    by both fingertips (so equal lateral or up actions move the hand's pinch sideways or up).
    """
    tips = np.asarray(fingertip_pos, dtype=float)
    axis = tips[1] - tips[0]
    axis /= _norm(axis)
    up = np.array([0.0, 0.0, 1.0]) - axis[2] * axis
    if _norm(up) < 1e-6:
        up = np.array([1.0, 0.0, 0.0]) - axis[0] * axis
    up /= _norm(up)
    (ux, uy, uz), (ax, ay, az) = up.tolist(), axis.tolist()
    lateral = [uy * az - uz * ay, uz * ax - ux * az, ux * ay - uy * ax]  # np.cross(up, axis)
    return np.array([[axis, lateral, up], [-axis, lateral, up]])


def _norm(v: np.ndarray) -> float:
    """np.linalg.norm of a vector (its arithmetic: sqrt of v.dot(v)), without its dispatch."""
    return math.sqrt(v.dot(v))


def _clip_unit(x: np.ndarray) -> np.ndarray:
    """np.clip(x, -1, 1) (the same values), without its Python dispatch."""
    return np.minimum(np.maximum(x, -1.0), 1.0)


class FingertipVelocityMap:
    """Fingertip linear velocities -> the Grasp env's joint-velocity action, through eq. (6).

    Agent action ``Box(-1, 1, (7,))``: ``a[:6]`` reshaped to (2, 3) times ``speed`` is each
    fingertip's desired linear velocity [m/s] (fingertip 1 first), with components along the
    world axes (``frame="world"``) or along the fingertip's :func:`pinch_frames` axes (closing,
    lateral, up; ``frame="pinch"``, so ``a[0] = a[3] = 1`` closes the hand); ``a[6]`` is passed
    through as the lift request (> 0 asks for the lift test). The QP tracks the velocities as well
    as the joint position, velocity and collision limits allow, from the observed ``qpos``
    (and, for the pinch frame, ``fingertip_pos``); the env action is qdot / v_max, in [-1, 1] by
    the velocity limits. If the QP fails, the fingertips hold (zero joint velocity), as the
    env's own lift does.

    Args:
        speed: Fingertip speed per axis at unit action [m/s].
        frame: ``"world"`` or ``"pinch"``.
        controller: The eq. (6) QP; None builds one on the shipped robot model.
    """

    def __init__(
        self,
        speed: float = 0.1,
        frame: str = "world",
        controller: FingertipController | None = None,
    ) -> None:
        self.speed = check_positive("speed", speed)
        self.frame = check_choice("frame", frame, FRAMES)
        self.controller = controller or FingertipController(build_controller_model())
        self._v_max = self.controller.robot.v_max
        self.last_status = SOLVED
        """Status of the latest QP solve (for info and tests)."""

    def space(self, inner: spaces.Box) -> spaces.Box:
        n = len(self._v_max) + 1
        if not isinstance(inner, spaces.Box) or inner.shape != (n,):
            raise ValueError(f"FingertipVelocityMap needs a Grasp action space ({n},), got {inner}")
        return spaces.Box(-1.0, 1.0, (7,), np.float32)

    def fingertip_velocity(self, observation: Observation, action: np.ndarray) -> np.ndarray:
        """Desired fingertip linear velocities [m/s], world frame, shape (2, 3)."""
        a = _clip_unit(np.asarray(action, dtype=float)[:6]).reshape(2, 3) * self.speed
        if self.frame == "world":
            return a
        return np.einsum("kij,ki->kj", pinch_frames(observation["fingertip_pos"]), a)

    def __call__(self, observation: Observation, action: np.ndarray) -> np.ndarray:
        a = np.asarray(action, dtype=float).reshape(7)
        result = self.controller.track(
            np.asarray(observation["qpos"], dtype=float), self.fingertip_velocity(observation, a)
        )
        self.last_status = result.status
        inner = np.empty(N_JOINTS + 1, dtype=np.float32)
        inner[:LIFT_INDEX] = _clip_unit(result.qdot / self._v_max)
        inner[LIFT_INDEX] = a[6]
        return inner


def lift_criterion(
    observation: Observation, max_angle_deg: float = 10.0, min_prob: float = CONTACT_THRESHOLD
) -> bool:
    """Both ``tactile_prob`` > ``min_prob`` and the :func:`measured_mean_angle` below
    ``max_angle_deg``."""
    return bool(np.rad2deg(measured_mean_angle(observation, min_prob)) < max_angle_deg)


class AutoLiftMap:
    """Appends the lift request to the agent's action: +1 when :func:`lift_criterion` holds on
    the latest observation, else -1. The inner action's last entry must be the lift request
    (the Grasp action, or :class:`FingertipVelocityMap`'s)."""

    def __init__(self, max_angle_deg: float = 10.0, min_prob: float = CONTACT_THRESHOLD) -> None:
        self.max_angle_deg = check_number(
            "max_angle_deg", max_angle_deg, low=0.0, high=180.0, low_open=True, high_open=True
        )
        self.min_prob = check_number("min_prob", min_prob, low=0.0, high=1.0, high_open=True)

    def space(self, inner: spaces.Box) -> spaces.Box:
        if not isinstance(inner, spaces.Box) or len(inner.shape) != 1 or inner.shape[0] < 2:
            raise ValueError(f"AutoLiftMap needs a flat Box action with a lift entry, got {inner}")
        return spaces.Box(inner.low[:-1], inner.high[:-1], dtype=np.float32)

    def __call__(self, observation: Observation, action: np.ndarray) -> np.ndarray:
        lift = lift_criterion(observation, self.max_angle_deg, self.min_prob)
        action = np.asarray(action, dtype=np.float32)
        inner = np.empty(action.size + 1, dtype=np.float32)  # np.append, without its dispatch
        inner[:-1] = action.ravel()
        inner[-1] = 1.0 if lift else -1.0
        return inner


class ActionMapWrapper(gym.Wrapper):
    """Applies an :class:`ActionMap` with the inner env's latest observation (kept from reset and
    step); observations pass through unchanged."""

    map_class: ClassVar[type]
    """The map a subclass builds from its keyword arguments (see :func:`action_maps`)."""

    def __init__(self, env: gym.Env, action_map: ActionMap) -> None:
        super().__init__(env)
        self.action_map = action_map
        self.action_space = action_map.space(env.action_space)
        self._last_obs: Observation | None = None

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._last_obs = obs
        return obs, info

    def step(self, action: np.ndarray) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        if self._last_obs is None:
            raise RuntimeError("call reset() before step()")
        obs, reward, terminated, truncated, info = self.env.step(
            self.action_map(self._last_obs, action)
        )
        self._last_obs = obs
        return obs, reward, terminated, truncated, info


class FingertipVelocityAction(ActionMapWrapper):
    """Grasp envs with fingertip-velocity actions (:class:`FingertipVelocityMap`); adds
    ``info["action_qp_status"]``."""

    map_class = FingertipVelocityMap

    def __init__(self, env: gym.Env, speed: float = 0.1, frame: str = "world") -> None:
        super().__init__(env, FingertipVelocityMap(speed, frame))

    def step(self, action: np.ndarray) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = super().step(action)
        info["action_qp_status"] = self.action_map.last_status
        return obs, reward, terminated, truncated, info


class AutoLift(ActionMapWrapper):
    """Grasp envs whose lift test the criterion requests (:class:`AutoLiftMap`); the agent's
    action loses its last entry."""

    map_class = AutoLiftMap

    def __init__(
        self, env: gym.Env, max_angle_deg: float = 10.0, min_prob: float = CONTACT_THRESHOLD
    ) -> None:
        super().__init__(env, AutoLiftMap(max_angle_deg, min_prob))


class SuccessBonus(gym.RewardWrapper):
    """Training-only shaping: ``+bonus`` on the step that ends an episode with
    ``info["is_success"]``, and ``-step_cost`` on every step (both in the env's reward units).
    A deployed policy ignores it (it changes no observation or action)."""

    def __init__(self, env: gym.Env, bonus: float = 1.0, step_cost: float = 0.0) -> None:
        super().__init__(env)
        self.bonus = check_number("bonus", bonus)
        self.step_cost = check_number("step_cost", step_cost)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        success = terminated and bool(info.get("is_success", False))
        reward = float(reward) + self.bonus * success - self.step_cost
        return obs, reward, terminated, truncated, info


class FastForwardLift(gym.Wrapper):
    """Training only: once the Grasp env's lift test runs (``info["lifting"]``), steps the env
    with zero actions to the end of the episode and returns one transition: the last
    observation, the summed reward, the final ``info`` (plus ``info["lift_steps"]``, the env
    steps skipped). The lift ignores the policy's commands, so the task is unchanged; the
    success reward simply arrives on the step after the lift request instead of ~450 steps
    (2.25 s) later, where discounting would erase it. Innermost, right on the env.
    A deployed policy ignores it (it changes no observation or action)."""

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        total, skipped = float(reward), 0
        idle = np.zeros(self.action_space.shape, self.action_space.dtype)
        while info.get("lifting", False) and not (terminated or truncated):
            obs, reward, terminated, truncated, info = self.env.step(idle)
            total += float(reward)
            skipped += 1
        info["lift_steps"] = skipped
        return obs, total, terminated, truncated, info


class ClosingReward(gym.Wrapper):
    """Training-only shaping: ``+weight`` times the decrease of the fingertip gap
    |p_2 - p_1| [m] over the step (``fingertip_pos``, world frame), so closing the hand pays
    before the first contact does; over an episode it sums to weight x (gap at reset - gap at
    the end), bounded by the pre-grasp opening. A deployed policy ignores it."""

    def __init__(self, env: gym.Env, weight: float = 25.0) -> None:
        super().__init__(env)
        self.weight = check_number("weight", weight)
        self._gap = 0.0

    @staticmethod
    def gap(observation: Observation) -> float:
        """Distance between the fingertip centres [m]."""
        tips = np.asarray(observation["fingertip_pos"], dtype=float)
        return _norm(tips[1] - tips[0])

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._gap = self.gap(obs)
        return obs, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        gap = self.gap(obs)
        reward = float(reward) + self.weight * (self._gap - gap)
        self._gap = gap
        return obs, reward, terminated, truncated, info


WRAPPERS: dict[str, type[gym.Wrapper]] = {
    "fast_forward_lift": FastForwardLift,
    "fingertip_velocity": FingertipVelocityAction,
    "auto_lift": AutoLift,
    "success_bonus": SuccessBonus,
    "closing_reward": ClosingReward,
}
"""Wrapper names of :class:`WrapperSpec` (the JSON of a trained model stores these)."""


@dataclass(frozen=True)
class WrapperSpec:
    """One wrapper by name (:data:`WRAPPERS`) with its keyword arguments (JSON values)."""

    name: str
    kwargs: dict[str, Any] = field(default_factory=dict)


def _check(spec: WrapperSpec) -> type[gym.Wrapper]:
    if spec.name not in WRAPPERS:
        raise ValueError(f"unknown wrapper {spec.name!r}; valid: {', '.join(WRAPPERS)}")
    return WRAPPERS[spec.name]


def wrap(env: gym.Env, specs: Sequence[WrapperSpec]) -> gym.Env:
    """``env`` inside the wrappers of ``specs``, the first innermost."""
    for spec in specs:
        env = _check(spec)(env, **spec.kwargs)
    return env


def action_maps(specs: Sequence[WrapperSpec]) -> list[ActionMap]:
    """The action maps of the action wrappers in ``specs`` (innermost first); reward-only
    wrappers give none. Apply them outermost first to turn an agent's action into the raw env's
    (none of these wrappers changes the observation, so each map sees the raw observation)."""
    return [
        cls.map_class(**spec.kwargs)
        for spec in specs
        if issubclass(cls := _check(spec), ActionMapWrapper)
    ]
