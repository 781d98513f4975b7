"""The paper's reflex controller as a policy for the Grasp envs, acting on the observation alone.

Per observation: the mode (:class:`~policies.reflex.modes.ReflexModes`), the desired fingertip
twists of that mode (:mod:`policies.reflex.twists`), joint velocities from
the joint-space QP of eq. (6) (:class:`~reflex_envs.control.FingertipController`), and the
action ``clip(qdot / v_max, -1, 1)`` with the lift flag set once the lift is requested
(:func:`~reflex_envs.envs.grasp_interface.encode_action`). One observation of float32 entries,
as the envs give it, takes a fast path: checked as one float64 vector
(:meth:`~reflex_envs.envs.validation.ObservationCheck.flat`) and read as Python floats.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from policies.reflex.adjustment import M_CONTACT_VARIANTS, METHODS
from policies.reflex.grip import HoldForce
from policies.reflex.hand import (
    DEFAULT_FINGERTIPS,
    OBSERVATION_KEYS,
    PolicyHand,
    default_controller,
    fingertips_in,
)
from policies.reflex.modes import Mode, ModeDecision, ReflexModes
from policies.reflex.params import ReflexParams
from policies.reflex.twists import (
    adjusting_twists,
    closing_twists,
    holding_speed,
    normal_force,
    normal_forces,
    quat_to_rotation,
    rolling_velocity,
)
from reflex_envs.checks import check_choice
from reflex_envs.control import FingertipController
from reflex_envs.envs.grasp_interface import encode_action, encode_velocities

__all__ = [
    "OBSERVATION_KEYS",
    "ReflexPolicy",
    "adjusting_twists",
    "closing_twists",
    "holding_speed",
    "normal_force",
    "quat_to_rotation",
    "rolling_velocity",
]


class ReflexPolicy:
    """Lee et al.'s reflex grasp controller with SB3's ``predict`` interface.

    It reads only the observation entries in :data:`OBSERVATION_KEYS` (what a robot with
    fingertip tactile sensors reports), so the same object drives the simulated and the hardware
    Grasp envs. It keeps each env's mode and retained contacts between calls: call
    :meth:`reset`, or pass ``episode_start``, when a new episode begins.

    The number of fingertips m comes from the observation (``fingertip_pos`` of shape (m, 3)):
    the controller of the shipped arm-hand with m fingertips is built on first use
    (:func:`~policies.reflex.hand.default_controller`), and closing, the modes, the hold, the
    adjustment field (:func:`~policies.reflex.adjustment.adjustment_field`) and the QP act on
    all m. A given ``controller`` fixes m to its hand's.

    Args:
        method: ``"cfgd"`` (eq. 8), ``"pgd"`` (eq. 4) or ``"vanilla"`` (closing only; the lift is
            requested as soon as every fingertip touches).
        params: Speeds, thresholds and debouncing; None for the defaults.
        controller: The eq. (6) QP; None builds one on the shipped robot model with the params'
            horizon, safety margin and damping (a given controller keeps its own).
        virtual_fingers: Adjust and test the lift on the two sides of the hand's opposition
            as two virtual fingertips (:mod:`policies.reflex.virtual_fingers`) instead of on
            each contact; the same as False on the two-finger hand.
        m_contact_field: The field set for three or more fingertips
            (:data:`~policies.reflex.adjustment.M_CONTACT_VARIANTS`): ``"direct"`` (eq. 8 and 4
            on m contacts) or ``"barrier"`` (CFGD with the separation barrier); no effect on two.
    """

    def __init__(
        self,
        method: str = "cfgd",
        params: ReflexParams | None = None,
        controller: FingertipController | None = None,
        virtual_fingers: bool = False,
        m_contact_field: str = "direct",
    ) -> None:
        check_choice("method", method, METHODS)
        check_choice("m_contact_field", m_contact_field, tuple(M_CONTACT_VARIANTS))
        if params is not None and not isinstance(params, ReflexParams):
            raise TypeError(f"params must be a ReflexParams or None, got {type(params).__name__}")
        if not isinstance(virtual_fingers, bool):
            raise TypeError(f"virtual_fingers must be a bool, got {virtual_fingers!r}")
        self.method = method
        self.params = params or ReflexParams()
        self.virtual_fingers = virtual_fingers
        self.m_contact_field = m_contact_field
        if controller is not None and not isinstance(controller, FingertipController):
            raise TypeError(f"controller must be a FingertipController or None, got {controller!r}")
        self._hands: dict[int, PolicyHand] = {}
        self._fixed = controller is not None
        self._m = DEFAULT_FINGERTIPS
        if controller is not None:
            hand = PolicyHand.of(controller, method, virtual_fingers, m_contact_field)
            self._m = hand.n_fingertips
            self._hands[self._m] = hand
        self._modes: list[ReflexModes] = []
        self._grips: list[HoldForce] = []
        self.last_decisions: list[ModeDecision | None] = []
        """Each env's mode decision of the latest call (for inspection and logging)."""

    @property
    def controller(self) -> FingertipController:
        """The eq. (6) QP of the hand the policy drives now (the latest observation's m
        fingertips; two before any observation)."""
        return self._hand(self._m).controller

    def _hand(self, n_fingertips: int) -> PolicyHand:
        """The hand with ``n_fingertips`` fingertips, built (:meth:`_new_hand`) and kept on
        first use."""
        hand = self._hands.get(n_fingertips)
        if hand is None:
            hand = self._hands[n_fingertips] = self._new_hand(n_fingertips)
        return hand

    def _new_hand(self, n_fingertips: int) -> PolicyHand:
        """A hand with ``n_fingertips`` fingertips on its default controller (the params'
        horizon, safety margin and damping), not kept."""
        p = self.params
        controller = default_controller(n_fingertips, p.horizon, p.min_distance, p.damping)
        return PolicyHand.of(controller, self.method, self.virtual_fingers, self.m_contact_field)

    def reset(self) -> None:
        """Start a new episode in every env: closing, nothing retained."""
        for modes, grip in zip(self._modes, self._grips, strict=True):
            modes.reset()
            grip.reset()

    def predict(
        self,
        observation: Mapping[str, np.ndarray],
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Action float32 for one observation, or a batch of them (leading axis): (16,) for the
        two-finger hand, (20,) for the three-finger one (m from ``fingertip_pos``, see the
        class docstring).

        ``episode_start`` (bool, one per env) resets that env's mode first; ``state`` is passed
        through unchanged (the policy keeps its own); ``deterministic`` has no effect.

        Every entry of :data:`OBSERVATION_KEYS` is checked first (:class:`ObservationCheck`):
        a missing entry, a wrong shape, a batch of 0, a non-numeric, NaN or inf entry raises a
        ValueError (TypeError for a non-numeric one) naming it, and the policy's state is left
        as it was.
        """
        hand = self._hands.get(self._m)  # None before the first observation (not fixed)
        flat = None if hand is None else hand.check.flat(observation)
        if flat is None:  # the general path: a batch, another type or m, or an error
            hand, flats, batched = self._checked(observation)
        else:  # one float observation of the current hand: the fast path
            flats, batched = [flat], False
        n = len(flats)
        if episode_start is not None and np.size(episode_start) != n:
            raise ValueError(
                f"episode_start must have one entry per observation ({n}), "
                f"got shape {np.shape(episode_start)}"
            )
        m = self._m = hand.n_fingertips  # every check passed: the state may change
        self._hands[m] = hand
        adjust = hand.field is not None
        for k in range(n):
            if k == len(self._modes):
                self._modes.append(ReflexModes(self.params, adjust, m, hand.angles))
                self._grips.append(HoldForce(self.params, m))
                self.last_decisions.append(None)
            elif self._modes[k].n_fingertips != m:  # another hand: a new episode
                self._modes[k] = ReflexModes(self.params, adjust, m, hand.angles)
                self._grips[k] = HoldForce(self.params, m)
        if episode_start is not None:
            for k, start in enumerate(np.asarray(episode_start, dtype=bool).reshape(-1)):
                if start:
                    self._modes[k].reset()
                    self._grips[k].reset()
        if not batched:
            return self._act(hand, flats[0], 0), state
        return np.stack([self._act(hand, f, i) for i, f in enumerate(flats)]), state

    def _checked(self, observation: Any) -> tuple[PolicyHand, list[np.ndarray], bool]:
        """The general path of :meth:`predict`: the hand of the observation's m, its checked
        observations (one, or each of the batch) as the flat float64 vectors of
        :meth:`~reflex_envs.envs.validation.ObservationCheck.flat`, and whether it is a batch;
        the state is not changed (a new hand is not kept yet)."""
        m = self._m if self._fixed else fingertips_in(observation, self._m)
        hand = self._hands.get(m) or self._new_hand(m)
        obs, batch = hand.check(observation)
        arrays = [obs[key] for key in OBSERVATION_KEYS]
        if batch is None:
            return hand, [np.concatenate(arrays, axis=None)], False
        flats = [np.concatenate([a[i] for a in arrays], axis=None) for i in range(batch)]
        return hand, flats, True

    def _act(self, hand: PolicyHand, flat: np.ndarray, env: int) -> np.ndarray:
        obs = hand.read(flat)
        decision = self._modes[env].update(obs.tactile_prob, obs.contact_point, obs.contact_normal)
        self.last_decisions[env] = decision
        if decision.mode is Mode.LIFTING:
            return encode_action(np.zeros(hand.n_joints), lift=True)
        pos = obs.fingertip_pos
        force = normal_forces(obs.tactile_force, obs.tactile_point)
        hold_force = None  # squeeze_force; vanilla never raises it
        if hand.field is not None and self.params.squeeze_detect_margin > 0.0:
            hold_force = self._grips[env].update(decision.sensed_flags, force)
        if decision.mode is Mode.ADJUSTING:
            linear, angular, weights = adjusting_twists(
                decision,
                pos,
                quat_to_rotation(obs.fingertip_quat),
                force,
                hand.reference_local,
                hand.radius,
                hand.field,
                self.params,
                hold_force,
            )
        else:
            linear = closing_twists(decision, pos, force, self.params, hold_force)
            angular, weights = None, None  # no angular terms
        result = hand.controller.track(obs.qpos, linear, angular, weights)
        return encode_velocities(result.qdot, hand.v_max, lift=False)
