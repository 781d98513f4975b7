"""The mode logic of Sec. III-A: gripper closing <-> grasp adjustment -> lift, per observation.

A small state machine over the sensed contacts only (probabilities, world-frame contact points
and normals); it knows nothing of the robot or of the velocity fields. Each fingertip's contact
is debounced (:class:`ReflexParams` ``contact_steps``, ``loss_steps``), and the latest sensed
contact point and normal of each fingertip are retained, as eq. (3) needs.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import Enum

import numpy as np

from policies.reflex.params import ReflexParams
from reflex_envs.geometry import grasp_angles
from reflex_envs.geometry.vec3 import total


class Mode(str, Enum):
    """What the controller does this step."""

    CLOSING = "closing"
    """Eq. (2) toward the fingertip centroid; eq. (3) along the retained normal once a fingertip
    has touched (one that touches now holds its contact force)."""
    ADJUSTING = "adjusting"
    """All fingertips touch and the grasp is not yet stable: eq. (4) or (8), (10) and (5)."""
    LIFTING = "lifting"
    """The lift has been requested; it stays requested until the episode ends."""


def _as_array(field: str, shape: str) -> property:
    """A property giving the tuple ``field`` as a new array."""
    return property(lambda self: np.array(getattr(self, field)), doc=f":attr:`{field}`, {shape}.")


def _flags(values: np.ndarray | Sequence[bool]) -> tuple[bool, ...]:
    return tuple(values.tolist()) if isinstance(values, np.ndarray) else tuple(values)


def _rows(values: np.ndarray | Sequence[Sequence[float]]) -> tuple[tuple[float, ...], ...]:
    return tuple(map(tuple, as_lists(values)))


@dataclass(init=False, slots=True)
class ModeDecision:
    """One step's mode and the contacts it acts on (world frame).

    Built as ``ModeDecision(mode, touching, touched, points, normals, sensed, mean_angle,
    lift_angle=nan)`` (by position or by these names) from arrays or sequences.
    The per-fingertip values are kept as Python tuples (:attr:`touching_flags`,
    :attr:`point_rows`, ...: the policy's per-step math on two or three fingertips is plain
    Python floats); :attr:`touching`, :attr:`touched`, :attr:`points`, :attr:`normals` and
    :attr:`sensed` give them as new arrays on each access. Treat a decision as read-only.
    """

    mode: Mode
    touching_flags: tuple[bool, ...]
    """Debounced contact per fingertip (m,)."""
    touched_flags: tuple[bool, ...]
    """Whether each fingertip has ever touched this episode (a normal is retained) (m,)."""
    point_rows: tuple[tuple[float, ...], ...]
    """Latest sensed contact point c_i per fingertip [m], m rows of 3 (zeros before any)."""
    normal_rows: tuple[tuple[float, ...], ...]
    """Latest sensed unit contact normal n_i per fingertip (into the object), m rows of 3."""
    sensed_flags: tuple[bool, ...]
    """Whether each fingertip senses a contact in this sample (before debouncing) (m,)."""
    mean_angle: float
    """Measured mean grasp angle (1/m) sum_i phi_i [rad] of this sample (0.5 (phi_1 + phi_2) for
    two fingertips); NaN unless every fingertip senses contact in it and counts as touching,
    and once lifting."""
    lift_angle: float
    """The mean grasp angle [rad] the lift criterion tests: that of the contact points and
    normals averaged over the latest ``lift_window`` samples in which every fingertip senses
    contact; NaN until the window is full (it empties when a contact is lost) and once
    lifting."""

    def __init__(
        self,
        mode: Mode,
        touching: np.ndarray | Sequence[bool],
        touched: np.ndarray | Sequence[bool],
        points: np.ndarray | Sequence[Sequence[float]],
        normals: np.ndarray | Sequence[Sequence[float]],
        sensed: np.ndarray | Sequence[bool],
        mean_angle: float,
        lift_angle: float = math.nan,
    ) -> None:
        self.mode = mode
        self.touching_flags = _flags(touching)
        self.touched_flags = _flags(touched)
        self.point_rows = _rows(points)
        self.normal_rows = _rows(normals)
        self.sensed_flags = _flags(sensed)
        self.mean_angle = mean_angle
        self.lift_angle = lift_angle

    touching = _as_array("touching_flags", "bool (m,)")
    touched = _as_array("touched_flags", "bool (m,)")
    points = _as_array("point_rows", "[m], (m, 3)")
    normals = _as_array("normal_rows", "(m, 3)")
    sensed = _as_array("sensed_flags", "bool (m,)")


class ReflexModes:
    """Closing, adjusting and the lift request, from one observation after another.

    Closing until every fingertip touches; then adjusting (or, with ``adjust=False``, the
    vanilla controller, the lift at once); back to closing when any contact is lost; the lift
    once the measured mean angle (of the contacts averaged over ``lift_window`` samples) stays
    below ``lift_angle`` for ``lift_steps`` samples with every fingertip sensing contact, or
    once adjusting has lasted ``adjust_timeout``, or at the first sample from
    ``lift_deadline`` on in which every fingertip touches.

    Args:
        params: Thresholds and debouncing.
        adjust: False for the vanilla controller (no grasp adjustment).
        n_fingertips: m.
        angles: The stability angles whose mean is the measured angle, ``(points (m, 3),
            normals (m, 3)) -> angles [rad]``; None for phi_i to the contacts' centroid
            (:func:`~reflex_envs.geometry.grasp_angles`, eq. (7) for two fingertips).
    """

    def __init__(
        self,
        params: ReflexParams,
        adjust: bool = True,
        n_fingertips: int = 2,
        angles: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    ) -> None:
        self.params = params
        self.adjust = adjust
        self.n_fingertips = n_fingertips
        self._angles = grasp_angles if angles is None else angles
        self.reset()

    def reset(self) -> None:
        """Forget the episode: closing, no contacts retained."""
        m = self.n_fingertips
        self.mode = Mode.CLOSING
        self._on = [0] * m
        self._off = [0] * m
        self._touching = [False] * m
        self._touched = [False] * m
        self._points = [(0.0, 0.0, 0.0)] * m
        self._normals = [(0.0, 0.0, 0.0)] * m
        self._sensed = [False] * m
        self._stable_steps = 0
        self._adjust_steps = 0
        self._samples = 0
        self._window: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=self.params.lift_window)

    def update(
        self, prob: np.ndarray | list, points: np.ndarray | list, normals: np.ndarray | list
    ) -> ModeDecision:
        """Advance by one sample.

        Args:
            prob: Reported contact probability per fingertip, (m,) (an array or a list).
            points: Sensed contact points, world frame [m], (m, 3) (an array or m lists of 3).
            normals: Sensed unit contact normals (into the object), world frame, (m, 3); a zero
                normal means no contact whatever ``prob`` says.
        """
        p = self.params
        if self.mode is Mode.LIFTING:  # final: nothing left to decide
            return self._decision(math.nan)
        self._samples += 1
        # Plain Python per fingertip: for two fingertips numpy's per-call cost dominates.
        probs, points, normals = as_lists(prob), as_lists(points), as_lists(normals)
        # |n|^2 > 0.25 with |n|^2 as numpy's row sum of n * n (the same order, from +0.0)
        threshold = p.contact_prob
        sensed = [
            q > threshold and 0.0 + x * x + y * y + z * z > 0.25
            for q, (x, y, z) in zip(probs, normals, strict=True)
        ]
        self._sensed = sensed
        on, off, touching, touched = self._on, self._off, self._touching, self._touched
        for i, now in enumerate(sensed):
            if now:
                on[i] += 1
                off[i] = 0
                self._points[i] = tuple(points[i])
                self._normals[i] = tuple(normals[i])
            else:
                on[i] = 0
                off[i] += 1
            touching[i] = (touching[i] or on[i] >= p.contact_steps) and off[i] < p.loss_steps
            touched[i] = touched[i] or touching[i]
        mean_angle = lift_angle = math.nan
        if all(sensed) and all(self._touching):
            points, normals = np.array(points), np.array(normals)
            mean_angle = _mean(self._angles(points, normals))
            lift_angle = mean_angle if p.lift_window == 1 else self._windowed_angle(points, normals)
        elif not all(self._touching):
            self._window.clear()
        self.mode = self._next_mode(lift_angle)
        return self._decision(mean_angle, lift_angle)

    def _windowed_angle(self, points: np.ndarray, normals: np.ndarray) -> float:
        """Add a sample to the window; the mean angle of its averaged contacts [rad] once full
        (the normals' sum need not be unit: the angles only use its direction)."""
        self._window.append((np.array(points, dtype=float), np.array(normals, dtype=float)))
        n = len(self._window)
        if n < self.params.lift_window:
            return math.nan
        window_points, window_normals = zip(*self._window, strict=True)
        mean_points = np.sum(window_points, axis=0) / n
        return _mean(self._angles(mean_points, np.sum(window_normals, axis=0)))

    def _decision(self, mean_angle: float, lift_angle: float = math.nan) -> ModeDecision:
        return ModeDecision(
            self.mode,
            self._touching,
            self._touched,
            self._points,
            self._normals,
            self._sensed,
            mean_angle,
            lift_angle,
        )

    def _next_mode(self, lift_angle: float) -> Mode:
        p = self.params
        if not all(self._touching):
            self._stable_steps = 0
            return Mode.CLOSING
        if not self.adjust:
            return Mode.LIFTING
        self._stable_steps = self._stable_steps + 1 if lift_angle < p.lift_angle else 0
        timed_out = self._adjust_steps * p.control_period >= p.adjust_timeout - 1e-9
        late = (self._samples - 1) * p.control_period >= p.lift_deadline - 1e-9
        if self._stable_steps >= p.lift_steps or timed_out or late:
            return Mode.LIFTING
        self._adjust_steps += 1
        return Mode.ADJUSTING


def as_lists(values: np.ndarray | list) -> list:
    """``values`` as (nested) Python lists of floats: an array's ``tolist``, a list as it is."""
    return values.tolist() if isinstance(values, np.ndarray) else values


def _mean(angles: np.ndarray) -> float:
    """The mean of m angles [rad], as numpy's ``mean`` (:func:`~reflex_envs.geometry.vec3.total`
    over m)."""
    return total(angles.tolist()) / len(angles)
