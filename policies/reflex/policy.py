"""The paper's reflex controller as a policy for the Grasp envs, acting on the observation alone.

Per observation: the mode (:class:`~policies.reflex.modes.ReflexModes`), the desired fingertip
twists of that mode (:func:`closing_twists`, :func:`adjusting_twists`), joint velocities from
the joint-space QP of eq. (6) (:class:`~reflex_envs.control.FingertipController`), and the
action ``clip(qdot / v_max, -1, 1)`` with the lift flag set once the lift is requested
(:func:`~reflex_envs.envs.grasp_interface.encode_action`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np

from policies.reflex.adjustment import FIELD_ROWS, M_CONTACT_VARIANTS, METHODS, Field
from policies.reflex.fields import reference_directions
from policies.reflex.grip import HoldForce
from policies.reflex.hand import (
    DEFAULT_FINGERTIPS,
    OBSERVATION_KEYS,
    PolicyHand,
    default_controller,
    fingertips_in,
)
from policies.reflex.modes import Mode, ModeDecision, ReflexModes, as_lists
from policies.reflex.params import ReflexParams
from reflex_envs.checks import check_choice
from reflex_envs.control import FingertipController
from reflex_envs.envs.grasp_interface import encode_action, encode_velocities
from reflex_envs.geometry.vec3 import dot3, sum_rows, total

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


def normal_force(force: np.ndarray | list, point: np.ndarray | list) -> np.ndarray:
    """Sensed normal force [N] per fingertip, positive when pressed; 0 without a contact point.

    Args:
        force: Force on each fingertip, fingertip frame [N], (m, 3) (an array or m lists of 3).
        point: Contact point on each sphere, fingertip frame [m], (m, 3).
    """
    return np.array(normal_forces(as_lists(force), as_lists(point)))


def normal_forces(force: list, point: list) -> list[float]:
    """:func:`normal_force` on m rows of 3 Python floats, as a list (the arithmetic of
    ``-dot(force, point) / norm(point)``, numpy's row sums from +0.0)."""
    out = []
    for (fx, fy, fz), (px, py, pz) in zip(force, point, strict=True):
        length = math.sqrt(0.0 + px * px + py * py + pz * pz)
        out.append(-(0.0 + fx * px + fy * py + fz * pz) / length if length > 0.0 else 0.0)
    return out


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
    return np.array(
        rolling_rows(as_lists(tangential), as_lists(normals), fingertip_rot, radius)
    )


def rolling_rows(
    tangential: list, normals: list | tuple, fingertip_rot: np.ndarray, radius: float
) -> list[list[float]]:
    """:func:`rolling_velocity` of m rows of 3 Python floats, as m lists [rad/s]."""
    rot = fingertip_rot.tolist()
    roll_rows = [  # (v x n) / r, vec3's cross written out
        [(vy * nz - vz * ny) / radius, (vz * nx - vx * nz) / radius, (vx * ny - vy * nx) / radius]
        for (vx, vy, vz), (nx, ny, nz) in zip(tangential, normals, strict=True)
    ]
    # The matrix products stay numpy's (BLAS: its summation order is not a loop's, and it
    # depends on the operands' memory order: roll has the Fortran order numpy's cross gives).
    roll = np.array(roll_rows, order="F")
    axis_sum = np.array(sum_rows([(r[0][0], r[1][0], r[2][0]) for r in rot]))  # R_i's x axes
    length = math.sqrt(axis_sum @ axis_sum)
    fx, fy, fz = finger_axis = [a / length for a in axis_sum.tolist()]
    shared = total((roll @ np.array(finger_axis)).tolist()) / len(roll_rows)
    hx, hy, hz = shared * fx, shared * fy, shared * fz
    rows = []
    for (wx, wy, wz), ((_, fx, _), (_, fy, _), (_, fz, _)) in zip(roll_rows, rot, strict=True):
        along = 0.0 + wx * fx + wy * fy + wz * fz  # roll . flexion (column 1 of R_i)
        rows.append([along * fx + hx, along * fy + hy, along * fz + hz])
    return rows


def holding_speed(
    force: np.ndarray | list, params: ReflexParams, target: float | None = None
) -> np.ndarray:
    """Speed [m/s] along n_i, inward positive, that regulates each contact's normal force to
    ``target`` [N] (None: ``squeeze_force``; see :class:`~policies.reflex.grip.HoldForce`):
    ``clip(squeeze_gain (target - F_i), +-squeeze_speed_max)``."""
    return np.array(holding_speeds(as_lists(force), params, target))


def holding_speeds(force: list, params: ReflexParams, target: float | None = None) -> list[float]:
    """:func:`holding_speed` of m Python floats, as a list."""
    p = params
    limit = p.squeeze_speed_max
    gain = p.squeeze_gain
    target = p.squeeze_force if target is None else target
    return [max(-limit, min(limit, gain * (target - f))) for f in force]


def closing_twists(
    decision: ModeDecision,
    fingertip_pos: np.ndarray | list,
    force: np.ndarray | list,
    params: ReflexParams,
    hold_force: float | None = None,
) -> np.ndarray:
    """Fingertip linear velocities [m/s, world] (m, 3) of gripper closing.

    A fingertip that has never touched follows eq. (2) toward the centroid at
    ``closing_speed``; one that has touched closes along its retained normal, eq. (3), at
    ``reclosing_speed``; one that touches now holds ``hold_force`` [N] (None:
    ``squeeze_force``) along its normal. Plain Python floats per fingertip, the arithmetic of
    :func:`~policies.reflex.fields.closing_velocity` and
    :func:`~policies.reflex.fields.normal_closing_velocity`.

    Args:
        decision: This step's contacts (touching, touched, retained normals).
        fingertip_pos: Sphere centres x_i [m], (m, 3) (an array or m lists of 3).
        force: Sensed normal force per fingertip [N], (m,).
        params: Speeds.
    """
    pos = as_lists(fingertip_pos)
    touching, touched = decision.touching_flags, decision.touched_flags
    hold = holding_speeds(as_lists(force), params, hold_force) if any(touching) else None
    m = len(pos)
    cx, cy, cz = sum_rows(pos)
    cx, cy, cz = cx / m, cy / m, cz / m
    speed, reclose = params.closing_speed, params.reclosing_speed
    linear = []
    for i, ((x, y, z), (nx, ny, nz)) in enumerate(zip(pos, decision.normal_rows, strict=True)):
        if touching[i]:
            h = hold[i]
            linear.append([h * nx, h * ny, h * nz])
        elif touched[i]:
            linear.append([reclose * nx, reclose * ny, reclose * nz])
        else:  # eq. (2): (cbar - x) / |cbar - x| (0 where it vanishes) times V_c
            tx, ty, tz = cx - x, cy - y, cz - z
            dist = math.sqrt(0.0 + tx * tx + ty * ty + tz * tz)
            if dist > 0.0:
                linear.append([speed * (tx / dist), speed * (ty / dist), speed * (tz / dist)])
            else:
                linear.append([speed * 0.0] * 3)
    return np.array(linear)


def adjusting_twists(
    decision: ModeDecision,
    fingertip_pos: np.ndarray | list,
    fingertip_rot: np.ndarray,
    force: np.ndarray | list,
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
    in surface speed [m/s] like the linear one. Plain Python floats per fingertip, the
    arithmetic of :func:`~policies.reflex.fields.with_normal_push`,
    :func:`~policies.reflex.fields.contact_offset_angle` and
    :func:`~policies.reflex.fields.orientation_velocity`.

    Args:
        decision: This step's retained contacts c_i, n_i.
        fingertip_pos: Sphere centres x_i [m], (m, 3) (an array or m lists of 3).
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
    points, normals = decision.point_rows, decision.normal_rows
    field_rows = FIELD_ROWS.get(field)
    if field_rows is None:
        rows = field(decision.points, decision.normals, p.adjust_speed).tolist()
    else:
        rows = field_rows(points, normals, p.adjust_speed)
    peak = max([math.sqrt(dot3(v, v)) for v in rows])
    if peak > p.adjust_speed_max:
        scale = p.adjust_speed_max / peak
        rows = [[x * scale for x in v] for v in rows]
    hold = holding_speeds(as_lists(force), p, hold_force)
    push = p.normal_speed
    linear = np.array(
        [
            [(tx + h * nx) - push * nx, (ty + h * ny) - push * ny, (tz + h * nz) - push * nz]
            for (tx, ty, tz), h, (nx, ny, nz) in zip(rows, hold, normals, strict=True)
        ]
    )

    # u = R_i r_i, w = c_i - x_i, u x w and u . w per fingertip (the vec3 arithmetic, written out)
    u = reference_directions(fingertip_rot, reference_local).tolist()
    w, axes, sines, cosines = [], [], [], []
    for (ux, uy, uz), (cx, cy, cz), (x, y, z) in zip(
        u, points, as_lists(fingertip_pos), strict=True
    ):
        wx, wy, wz = cx - x, cy - y, cz - z
        ax, ay, az = uy * wz - uz * wy, uz * wx - ux * wz, ux * wy - uy * wx
        w.append((wx, wy, wz))
        axes.append((ax, ay, az))
        sines.append(math.sqrt(0.0 + ax * ax + ay * ay + az * az))
        cosines.append(0.0 + ux * wx + uy * wy + uz * wz)
    theta = np.arctan2(sines, cosines).tolist()
    rotate = [t > p.valid_angle for t in theta]
    rolling_alpha = p.rolling_weight if p.rolling > 0.0 else 0.0
    alpha = [1.0 if r else rolling_alpha for r in rotate]
    if not any(alpha):
        return linear, None, (0.0,) * len(alpha)
    if p.rolling > 0.0:  # the field is tangent already (eq. 4 and 8 project it)
        rolling = rolling_rows(rows, normals, fingertip_rot, radius)
        angular = [[p.rolling * x for x in row] for row in rolling]
    else:
        angular = [[0.0, 0.0, 0.0] for _ in rows]
    for i, r in enumerate(rotate):
        if r:  # eq. (5), orientation_velocity's arithmetic
            scale = math.sqrt(dot3(u[i], u[i])) * math.sqrt(dot3(w[i], w[i]))
            big = sines[i] > 1e-12 * scale
            angular[i] = [p.rotation_speed * (a / sines[i] if big else 0.0) for a in axes[i]]
    return linear, np.array(angular), tuple(a * radius * radius for a in alpha)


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
        hand = self._hand(self._m)
        flat = hand.check.flat(observation)  # one float observation: the fast path
        if flat is None:
            hand, flats, batched = self._checked(observation)
        else:
            flats, batched = [flat], False
        n = len(flats)
        if episode_start is not None and np.size(episode_start) != n:
            raise ValueError(
                f"episode_start must have one entry per observation ({n}), "
                f"got shape {np.shape(episode_start)}"
            )
        m = hand.n_fingertips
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
        an error is raised before any state changes."""
        m = self._m if self._fixed else fingertips_in(observation, self._m)
        hand = self._hand(m)
        obs, batch = hand.check(observation)
        self._m = m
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
            angular, weights = None, (0.0,) * len(pos)
        result = hand.controller.track(obs.qpos, linear, angular, weights)
        return encode_velocities(result.qdot, hand.v_max, lift=False)
