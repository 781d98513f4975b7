"""The reflex controller's parameters (Sec. III-IV of Lee et al.), in one frozen dataclass."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from reflex_envs.checks import check_int, check_number
from reflex_envs.envs.grasp_interface import CONTACT_THRESHOLD

_COUNTS = ("contact_steps", "loss_steps", "lift_steps", "lift_window")
"""Integer fields, each in [1, MAX_COUNT]."""
MAX_COUNT = 1000
"""Largest debouncing count [samples] (5 s at 200 Hz)."""
_POSITIVE = {"low": 0.0, "low_open": True}
_BOUNDS: dict[str, dict[str, float | bool]] = {
    **dict.fromkeys(
        (
            "closing_speed",
            "reclosing_speed",
            "adjust_speed",
            "adjust_speed_max",
            "squeeze_speed_max",
            "rotation_speed",
            "horizon",
            "min_distance",
            "damping",
            "control_period",
        ),
        _POSITIVE,
    ),
    **dict.fromkeys(
        (
            "squeeze_force",
            "squeeze_gain",
            "squeeze_detect_margin",
            "squeeze_edge_ratio",
            "rolling",
            "rolling_weight",
        ),
        {"low": 0.0},
    ),
    "squeeze_force_max": _POSITIVE,
    "valid_angle": {"low": 0.0, "high": math.pi, "high_open": True},
    "lift_angle": {**_POSITIVE, "high": math.pi, "high_open": True},
    "contact_prob": {**_POSITIVE, "high": 1.0, "high_open": True},
    **dict.fromkeys(("adjust_timeout", "lift_deadline"), {**_POSITIVE, "allow_inf": True}),
}
"""Allowed range of each number field (SI units); fields not listed must be finite."""


@dataclass(frozen=True)
class ReflexParams:
    """Speeds, thresholds and debouncing of :class:`~policies.ReflexPolicy`.

    SI units, world frame; the paper's symbols are given with each field. Deviations from the
    paper, each needed to make the controller work through the PD-tracked simulated hand and
    the "paper" sensor (detection needs ~0.6 N, and the objects weigh 20-220 g):

    * Contact force regulation (``squeeze_*``). Eq. (4) and (8) are purely tangential, but a
      velocity-commanded fingertip that only slides lets its contact force drift until the
      contact is lost or crushes. A touching fingertip therefore also moves along its normal
      n_i at ``clip(squeeze_gain (squeeze_force - F_i), +-squeeze_speed_max)``, F_i the sensed
      normal force: a closing bias while the contact is light, easing off (the sign of eq. (10)'s
      V_n) while it presses too hard. The same law holds a touching fingertip in closing mode,
      instead of eq. (3)'s V_c push, which shoves the object away from the other finger. Eq.
      (10)'s constant term stays as ``normal_speed`` (0, as in the paper's simulations).
    * Eq. (3) closes at ``reclosing_speed``, slower than eq. (2)'s ``closing_speed``.
    * The adjustment field's speed is capped at ``adjust_speed_max`` (eq. (8) grows as
      1 / |c_2 - c_1| on small objects).
    * Rolling (``rolling``). A fingertip that slides drags light objects along by friction
      (>= 1.2 N of grip against their 0.2-2 N weight), so the contacts never move on them; the
      fingertips are asked to roll along their sliding direction instead (about the finger
      flexion axes and, shared, the hand's finger axis; see ``rolling_velocity``).
    * QP weights: eq. (6)'s angular residuals are weighted alpha_i r^2 (r the fingertip radius,
      alpha_i = 1 for eq. (5) while theta_i > delta, ``rolling_weight`` otherwise), i.e. counted
      in surface speed [m/s] like the linear ones; a unit weight on rad/s would make a
      0.1 rad/s error cost as much as 10 cm/s of fingertip velocity error.
    * Debouncing: a contact counts after ``contact_steps`` consecutive sensed samples and is lost
      after ``loss_steps`` consecutive missing ones; the lift criterion must hold for
      ``lift_steps`` consecutive samples; ``adjust_timeout`` requests the lift of a stalled
      adjustment (the paper does not say when it gives up; its Fig. 9 shows PGD lifting).

    Off by default, for a sensor whose detection needs more than ``squeeze_force`` or whose
    location noise biases the angle (``policies.reflex.variants``): the held force raised above
    the sensor's detection edge (``squeeze_detect_margin``, ``squeeze_edge_ratio``,
    ``squeeze_force_max``; :mod:`policies.reflex.grip`), the lift criterion on contacts
    averaged over ``lift_window`` samples (the paper tests each sample). On by default, and not
    in the paper: ``lift_deadline``, the lift of a grasp still held late in the episode.

    Every field is checked on construction: a TypeError for a non-number (or a non-integer
    count), a ValueError outside its range (``_BOUNDS``; counts in [1, :data:`MAX_COUNT`]).
    """

    closing_speed: float = 0.08
    """V_c of eq. (2) [m/s]: fingertip speed toward the fingertip centroid before any contact."""
    reclosing_speed: float = 0.02
    """V_c of eq. (3) [m/s]: closing along the retained normal after a fingertip has touched
    (the object is then millimetres away: at 8 cm/s the stiff contact spikes to 10-25 N)."""
    adjust_speed: float = 0.003
    """V_a of eq. (4) and (8) [m^2/s]: the angle gradients are in rad/m with norm
    1 / |c_2 - c_1| before the tangent projection, so contacts 6 cm apart slide at up to
    V_a / 0.06 m = 5 cm/s."""
    adjust_speed_max: float = 0.03
    """Cap on the adjustment field's fingertip speed [m/s]: above it every fingertip's field is
    scaled down by one factor."""
    normal_speed: float = 0.0
    """V_n of eq. (10) [m/s]: x_des -> x_des - V_n n_i while adjusting (positive eases off)."""
    squeeze_force: float = 1.0
    """Normal force [N] a touching fingertip holds (the "paper" sensor reports 50 % contact
    probability at 0.6 N)."""
    squeeze_gain: float = 0.01
    """Normal speed per newton of force error [m/s/N] (time constant ~30 ms on the simulated
    hand's ~3 kN/m contact stiffness)."""
    squeeze_speed_max: float = 0.02
    """Bound on the force-regulating normal speed [m/s]."""
    squeeze_detect_margin: float = 0.0
    """Factor [-] on the sensor's detection edge: once a held contact has faded out, the held
    force rises to this times the last normal force sensed before it faded
    (:class:`~policies.reflex.grip.HoldForce`); 0 (default) always holds ``squeeze_force``."""
    squeeze_edge_ratio: float = 0.0
    """A faded contact counts as the detection edge only if its last sensed normal force
    exceeded this times the force then held [-] (0: every faded contact counts)."""
    squeeze_force_max: float = 4.5
    """Bound on that raised hold force [N], below the lift test's 5 N grip."""
    rotation_speed: float = 1.0
    """W of eq. (5) [rad/s]: fingertip rotation speed that brings the contact back toward the
    reference point."""
    valid_angle: float = math.radians(35.0)
    """delta of eq. (5) [rad]: eq. (5) is tracked (alpha_i = 1) only while theta_i, the angle
    at the sphere centre between the contact and the reference point, exceeds it (the sensing
    area reaches 45 deg sideways)."""
    rolling: float = 1.0
    """Fraction [-] of the no-slip rolling angular velocity tracked while adjusting (0: none,
    as in the paper)."""
    rolling_weight: float = 10.0
    """alpha of the rolling term in eq. (6) [-], in the alpha_i r^2 weighting above."""
    horizon: float = 0.05
    """H of eq. (6) [s]: planning horizon of the joint position and collision limits."""
    min_distance: float = 0.003
    """eps_Gamma of eq. (6) [m]: collision safety margin."""
    damping: float = 1e-5
    """Joint-velocity damping weight of the QP [(m/s)^2 per (rad/s)^2]: keeps the joint motion
    small where a twist is expensive to track (the controller's default is 1e-6)."""
    lift_angle: float = math.radians(10.0)
    """Stable-grasp threshold [rad] on the measured mean angle (1/m) sum_i phi_i, as in the
    paper's experiments (10 deg)."""
    contact_prob: float = CONTACT_THRESHOLD
    """A fingertip senses contact when its reported contact probability exceeds this [-]."""
    contact_steps: int = 2
    """Consecutive sensed samples before a contact counts."""
    loss_steps: int = 4
    """Consecutive samples without contact before a contact counts as lost."""
    lift_steps: int = 3
    """Consecutive samples the lift criterion must hold before the lift is requested."""
    lift_window: int = 1
    """Samples [-] whose contact points and normals are averaged before the lift criterion's
    mean angle is computed (1, default: each sample alone, as in the paper). The angle of a noisy
    normal is biased upward (with 10 deg of location noise a converged grasp measures
    ~12 deg); averaging the vectors first removes most of that bias."""
    adjust_timeout: float = 3.0
    """Time in grasp adjustment [s] (summed over the episode) after which the lift is
    requested anyway; ``math.inf`` never gives up."""
    lift_deadline: float = 7.5
    """Episode time [s] from the first observation after which the lift is requested at the
    first sample in which every fingertip touches, whatever the angle and the time spent
    adjusting (``adjust_timeout`` only counts adjusting, which a grasp that keeps losing its
    contacts never accumulates). The Grasp envs end at 8 s without a lift request (their
    ``max_episode_seconds``); a lift requested before that runs to its end, so 7.5 s (default)
    leaves 100 samples to find every contact. ``math.inf``: none (the paper's rule)."""
    control_period: float = 0.005
    """Time between two observations [s] (the sensor's 200 Hz), to count ``adjust_timeout``."""

    def __post_init__(self) -> None:
        for f in fields(self):
            name, value = f"ReflexParams.{f.name}", getattr(self, f.name)
            if f.name in _COUNTS:
                check_int(name, value, low=1, high=MAX_COUNT)
            else:
                check_number(name, value, **_BOUNDS.get(f.name, {}))
        if self.squeeze_force_max < self.squeeze_force:
            raise ValueError(
                f"ReflexParams.squeeze_force_max ({self.squeeze_force_max} N) must be at least "
                f"squeeze_force ({self.squeeze_force} N)"
            )
