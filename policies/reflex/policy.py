"""The paper's reflex controller as a policy for the Grasp envs, acting on the observation alone.

Per observation: the mode (:class:`~policies.reflex.modes.ReflexModes`), the desired fingertip
twists of that mode (:func:`closing_twists`, :func:`adjusting_twists`), joint velocities from
the joint-space QP of eq. (6) (:class:`~reflex_envs.control.FingertipController`), and the
action ``clip(qdot / v_max, -1, 1)`` with the lift flag set once the lift is requested
(:func:`~reflex_envs.envs.grasp_interface.encode_action`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np

from policies.reflex.adjustment import M_CONTACT_VARIANTS, METHODS, Field
from policies.reflex.fields import (
    closing_velocity,
    contact_offset_angle,
    normal_closing_velocity,
    orientation_velocity,
    with_normal_push,
)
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
from reflex_envs.checks import check_choice
from reflex_envs.control import FingertipController
from reflex_envs.envs.grasp_interface import encode_action
from reflex_envs.geometry.vec3 import cross, dot, norm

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


def quat_to_rotation(quat: np.ndarray) -> np.ndarray:
    """Rotation matrices (m, 3, 3) from unit quaternions (m, 4), wxyz."""
    quat = np.ascontiguousarray(quat, dtype=float)
    rot = np.empty((len(quat), 9))
    for q, r in zip(quat, rot, strict=True):
        mujoco.mju_quat2Mat(r, q)
    return rot.reshape(-1, 3, 3)


def normal_force(force: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Sensed normal force [N] per fingertip, positive when pressed; 0 without a contact point.

    Args:
        force: Force on each fingertip, fingertip frame [N], (m, 3).
        point: Contact point on each sphere, fingertip frame [m], (m, 3).
    """
    length = norm(point)
    inward = -dot(force, point)
    return np.divide(inward, length, out=np.zeros_like(inward), where=length > 0)


def rolling_velocity(
    tangential: np.ndarray, normals: np.ndarray, fingertip_rot: np.ndarray, radius: float
) -> np.ndarray:
    """Angular velocities [rad/s, world] that roll the fingertips along their sliding motion.

    A sphere of radius r whose centre moves at v (tangential) rolls without slip on a still
    surface of normal n at omega = (v x n) / r. Only what the hand can do without sweeping the
    arm is kept: each finger's own rotation about its flexion axis (fingertip frame y), and one
    rotation of the whole hand about the mean finger axis (fingertip frame x) shared by all m.

    Args:
        tangential: Fingertip velocities in the contact tangent planes [m/s], (m, 3).
        normals: Unit contact normals (into the object), (m, 3).
        fingertip_rot: Orientations R_i (fingertip -> world), (m, 3, 3).
        radius: Fingertip sphere radius r [m].
    """
    roll = cross(tangential, normals) / radius
    flexion = fingertip_rot[:, :, 1]
    finger_axis = fingertip_rot[:, :, 0].sum(axis=0)
    finger_axis /= np.sqrt(finger_axis @ finger_axis)
    own = dot(roll, flexion)[:, None] * flexion
    return own + (roll @ finger_axis).mean() * finger_axis


def holding_speed(
    force: np.ndarray, params: ReflexParams, target: float | None = None
) -> np.ndarray:
    """Speed [m/s] along n_i, inward positive, that regulates each contact's normal force to
    ``target`` [N] (None: ``squeeze_force``; see :class:`~policies.reflex.grip.HoldForce`):
    ``clip(squeeze_gain (target - F_i), +-squeeze_speed_max)``."""
    p = params
    limit = p.squeeze_speed_max
    gain = p.squeeze_gain
    target = p.squeeze_force if target is None else target
    return np.array([max(-limit, min(limit, gain * (target - f))) for f in force.tolist()])


def closing_twists(
    decision: ModeDecision,
    fingertip_pos: np.ndarray,
    force: np.ndarray,
    params: ReflexParams,
    hold_force: float | None = None,
) -> np.ndarray:
    """Fingertip linear velocities [m/s, world] (m, 3) of gripper closing.

    A fingertip that has never touched follows eq. (2) toward the centroid at
    ``closing_speed``; one that has touched closes along its retained normal, eq. (3), at
    ``reclosing_speed``; one that touches now holds ``hold_force`` [N] (None:
    ``squeeze_force``) along its normal.

    Args:
        decision: This step's contacts (touching, touched, retained normals).
        fingertip_pos: Sphere centres x_i [m], (m, 3).
        force: Sensed normal force per fingertip [N], (m,).
        params: Speeds.
    """
    linear = closing_velocity(fingertip_pos, params.closing_speed)
    normals = decision.normals
    if decision.touched.any():
        reclose = normal_closing_velocity(normals, params.reclosing_speed)
        linear = np.where(decision.touched[:, None], reclose, linear)
    if decision.touching.any():
        hold = holding_speed(force, params, hold_force)[:, None] * normals
        linear = np.where(decision.touching[:, None], hold, linear)
    return linear


def adjusting_twists(
    decision: ModeDecision,
    fingertip_pos: np.ndarray,
    fingertip_rot: np.ndarray,
    force: np.ndarray,
    reference_local: np.ndarray,
    radius: float,
    field: Field,
    params: ReflexParams,
    hold_force: float | None = None,
) -> tuple[np.ndarray, np.ndarray | None, tuple[float, ...]]:
    """Desired fingertip twists of grasp adjustment (world frame) and the QP's angular weights.

    Linear: ``field`` (eq. 4 or 8) on the retained contacts, capped at ``adjust_speed_max``,
    plus :func:`holding_speed` and eq. (10) along n_i. Angular: ``rolling`` x
    :func:`rolling_velocity`, replaced by eq. (5) where theta_i > delta (alpha_i = 1). Angular
    residuals are weighted alpha_i r^2 (r the fingertip radius), so that the angular term counts
    in surface speed [m/s] like the linear one.

    Args:
        decision: This step's retained contacts c_i, n_i.
        fingertip_pos: Sphere centres x_i [m], (m, 3).
        fingertip_rot: Orientations R_i (fingertip -> world), (m, 3, 3).
        force: Sensed normal force per fingertip [N], (m,).
        reference_local: x_{i,r} - x_i in each fingertip frame [m], (m, 3).
        radius: Fingertip sphere radius r [m].
        field: The adjustment field, ``(points, normals, V_a) -> velocities``.
        params: Speeds and thresholds.
        hold_force: Normal force [N] to hold (None: ``squeeze_force``).

    Returns:
        Linear velocities [m/s] (m, 3), angular velocities [rad/s] (m, 3) or None, and the QP
        weights of the angular terms [(m/s)^2 per (rad/s)^2].
    """
    p = params
    points, normals = decision.points, decision.normals
    tangential = field(points, normals, p.adjust_speed)
    peak = float(norm(tangential).max())
    if peak > p.adjust_speed_max:
        tangential *= p.adjust_speed_max / peak
    hold = holding_speed(force, p, hold_force)[:, None] * normals
    linear = with_normal_push(tangential + hold, normals, p.normal_speed)

    theta = contact_offset_angle(fingertip_pos, fingertip_rot, points, reference_local)
    rotate = (theta > p.valid_angle).tolist()
    rolling_alpha = p.rolling_weight if p.rolling > 0.0 else 0.0
    alpha = [1.0 if r else rolling_alpha for r in rotate]
    if not any(alpha):
        return linear, None, (0.0,) * len(alpha)
    if p.rolling > 0.0:  # the field is tangent already (eq. 4 and 8 project it)
        angular = p.rolling * rolling_velocity(tangential, normals, fingertip_rot, radius)
    else:
        angular = np.zeros_like(linear)
    if any(rotate):
        eq5 = orientation_velocity(
            fingertip_pos, fingertip_rot, points, reference_local, p.rotation_speed
        )
        angular[rotate] = eq5[rotate]
    return linear, angular, tuple(a * radius * radius for a in alpha)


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
        """The hand with ``n_fingertips`` fingertips, its default controller built on first use
        with the params' horizon, safety margin and damping."""
        hand = self._hands.get(n_fingertips)
        if hand is None:
            p = self.params
            controller = default_controller(n_fingertips, p.horizon, p.min_distance, p.damping)
            hand = PolicyHand.of(
                controller, self.method, self.virtual_fingers, self.m_contact_field
            )
            self._hands[n_fingertips] = hand
        return hand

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
        m = self._m if self._fixed else fingertips_in(observation, self._m)
        hand = self._hand(m)
        obs, batch = hand.check(observation)
        self._m = m
        batched = batch is not None
        n = batch if batched else 1
        if episode_start is not None and np.size(episode_start) != n:
            raise ValueError(
                f"episode_start must have one entry per observation ({n}), "
                f"got shape {np.shape(episode_start)}"
            )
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
            return self._act(hand, obs, 0), state
        batch_obs = ({k: v[i] for k, v in obs.items()} for i in range(n))
        return np.stack([self._act(hand, o, i) for i, o in enumerate(batch_obs)]), state

    def _act(self, hand: PolicyHand, obs: dict[str, np.ndarray], env: int) -> np.ndarray:
        decision = self._modes[env].update(
            obs["tactile_prob"], obs["contact_point"], obs["contact_normal"]
        )
        self.last_decisions[env] = decision
        if decision.mode is Mode.LIFTING:
            return encode_action(np.zeros(hand.n_joints), lift=True)
        pos = obs["fingertip_pos"]
        force = normal_force(obs["tactile_force"], obs["tactile_point"])
        hold_force = None  # squeeze_force; vanilla never raises it
        if hand.field is not None and self.params.squeeze_detect_margin > 0.0:
            hold_force = self._grips[env].update(decision.sensed, force)
        if decision.mode is Mode.ADJUSTING:
            linear, angular, weights = adjusting_twists(
                decision,
                pos,
                quat_to_rotation(obs["fingertip_quat"]),
                force,
                hand.reference_local,
                hand.radius,
                hand.field,
                self.params,
                hold_force,
            )
        else:
            linear = closing_twists(decision, pos, force, self.params, hold_force)
            angular, weights = None, (0.0,) * len(pos)
        result = hand.controller.track(obs["qpos"], linear, angular, weights)
        # min(max(.)) is np.clip's arithmetic without its dispatch (qdot is finite)
        fraction = np.minimum(np.maximum(result.qdot / hand.v_max, -1.0), 1.0)
        return encode_action(fraction, lift=False)
