"""The Grasp task's interface, one definition for the simulated and the hardware env, the
policies, the wrappers and the benchmark.

* Observation: :func:`grasp_observation_space` (built by
  :func:`reflex_envs.envs.grasp_observation.grasp_observation`).
* Action: :func:`grasp_action_space`, ``Box(-1, 1, (n + 1,), float32)`` for an arm-hand of n
  joints (16 for the two-finger hand, 20 for the three-finger one): ``a[:n]`` the joint
  velocities as fractions of each joint's velocity limit, ``a[n] > 0`` (the last entry) the lift
  request (:func:`encode_action`, :func:`decode_action`).
* Observation shapes follow the arm-hand: (n,) joints, (m, 3) / (m, 4) / (m,) per fingertip.
* Touch: a fingertip senses contact when its ``tactile_prob`` exceeds
  :data:`CONTACT_THRESHOLD`; :func:`measured_mean_angle` is the grasp angle a policy can see.
* Metrics: the keys of the final ``info`` of an episode (:data:`EPISODE_METRIC_KEYS`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from gymnasium import spaces

from reflex_envs.geometry import grasp_angles
from reflex_envs.sensors.reading import FORCE_RANGE
from reflex_envs.sim.robot import TWO_FINGER, RobotInfo

N_JOINTS = TWO_FINGER.n_joints
"""Commanded joints of the two-finger hand: arm joints 1-7, then (splay, MCP, PIP, DIP) x 2."""
LIFT_INDEX = N_JOINTS
"""Index of the lift request in the two-finger hand's action (its last entry)."""
CONTACT_THRESHOLD = 0.5
"""A fingertip senses (or, for the ideal reading, truly has) contact when its contact
probability exceeds this [-]."""

SPEED_BOUND = 100.0
"""Observation bound of joint velocities [rad/s]; faster is treated as a physics blow-up."""
JOINT_MARGIN = 0.2
"""[rad] beyond the joint range in the qpos bounds: joints overshoot slightly under contact."""
POSITION_BOUND = 3.0
"""Observation bound of world-frame positions [m]."""

LIFT_METRIC_KEYS = (
    "grasp_angle_at_lift_deg",
    "measured_grasp_angle_at_lift_deg",
    "time_to_lift_s",
    "object_displacement_m",
)
"""Metrics of the lift request: true and measured mean angle [deg], its time [s], the object's
displacement before it [m]; NaN when no lift was asked for."""
OUTCOME_METRIC_KEYS = (
    "hold_slip_mm",
    "disturbance_survived",
    "resisted_force_n",
    "resisted_torque_nm",
    "friction",
    "mass_scale",
)
"""Metrics of what happened to the object: its slip in the hold [mm], whether it survived the
disturbance (None without one), the wrench it resisted [N, N m] (None without "wrench"), and
the episode's regime (fingertip friction, mass factor)."""
EPISODE_METRIC_KEYS = (
    "is_success",
    *LIFT_METRIC_KEYS,
    *OUTCOME_METRIC_KEYS,
    "object_family",
    "object_size",
    "knocked_away",
    "physics_diverged",
)
"""Entries of an episode's final ``info`` that describe its outcome (a robot driver reports
those it has)."""


def grasp_observation_space(robot: RobotInfo) -> spaces.Dict:
    """The ``Dict`` of float32 ``Box``es of every Grasp env (sim and hardware), for the
    arm-hand of ``robot``: n joints, m fingertips (15 and 2, or 19 and 3)."""
    q_low = (robot.q_min - JOINT_MARGIN).astype(np.float32)
    q_high = (robot.q_max + JOINT_MARGIN).astype(np.float32)
    radius = np.float32(1.01 * robot.fingertip_radius)
    box, f32, n, m = spaces.Box, np.float32, robot.nq, robot.n_fingertips
    return spaces.Dict(
        {
            "qpos": box(q_low, q_high, dtype=f32),
            "qvel": box(-SPEED_BOUND, SPEED_BOUND, (n,), f32),
            "fingertip_pos": box(-POSITION_BOUND, POSITION_BOUND, (m, 3), f32),
            "fingertip_quat": box(-1.0, 1.0, (m, 4), f32),
            "tactile_prob": box(0.0, 1.0, (m,), f32),
            "tactile_point": box(-radius, radius, (m, 3), f32),
            "tactile_force": box(-FORCE_RANGE, FORCE_RANGE, (m, 3), f32),
            "contact_point": box(-POSITION_BOUND, POSITION_BOUND, (m, 3), f32),
            "contact_normal": box(-1.0, 1.0, (m, 3), f32),
        }
    )


def grasp_action_space(n_joints: int = N_JOINTS) -> spaces.Box:
    """``Box(-1, 1, (n_joints + 1,), float32)``: joint velocity fractions, then the lift request
    (16 entries for the two-finger hand, 20 for the three-finger one)."""
    return spaces.Box(-1.0, 1.0, (n_joints + 1,), np.float32)


def encode_action(qdot_fraction: np.ndarray, lift: bool) -> np.ndarray:
    """The (n + 1,) float32 action: ``qdot_fraction`` (n,) (joint velocity / its limit, in
    [-1, 1]; n = 15 for the two-finger hand, 19 for the three-finger one) and the lift request
    as +1 (lift) or -1."""
    qdot_fraction = np.asarray(qdot_fraction)
    n = qdot_fraction.shape[0] if qdot_fraction.ndim == 1 else -1
    if n < 1:
        raise ValueError(f"qdot_fraction must be a vector of joint velocity fractions, got shape "
                         f"{qdot_fraction.shape}")  # fmt: skip
    action = np.empty(n + 1, dtype=np.float32)
    action[:n] = qdot_fraction
    action[n] = 1.0 if lift else -1.0
    return action


def encode_velocities(qdot: np.ndarray, v_max: np.ndarray, lift: bool) -> np.ndarray:
    """``encode_action(clip(qdot / v_max, -1, 1), lift)`` for finite joint velocities ``qdot``
    [rad/s] (n,) and their limits ``v_max`` [rad/s] (n,): the same float64 arithmetic, stored in
    the float32 action without encode_action's checks."""
    n = len(v_max)
    action = np.empty(n + 1, dtype=np.float32)
    action[:n] = np.minimum(np.maximum(qdot / v_max, -1.0), 1.0)  # np.clip without its dispatch
    action[n] = 1.0 if lift else -1.0
    return action


def decode_action(action: np.ndarray) -> tuple[np.ndarray, bool]:
    """The joint velocity fractions (n,) and the lift request (the last entry) of an (n + 1,)
    action."""
    return action[:-1], bool(action[-1] > 0.0)


def in_contact(prob: np.ndarray, threshold: float = CONTACT_THRESHOLD) -> np.ndarray:
    """Per fingertip: its contact probability exceeds ``threshold`` (bool)."""
    return np.asarray(prob) > threshold


def measured_mean_angle(
    observation: Mapping[str, np.ndarray], threshold: float = CONTACT_THRESHOLD
) -> float:
    """Mean of phi_1 .. phi_m [rad] from the observed ``contact_point`` / ``contact_normal``
    (world frame); NaN unless every fingertip senses contact (``tactile_prob`` >
    ``threshold``)."""
    if not np.all(in_contact(observation["tactile_prob"], threshold)):
        return float("nan")
    return float(grasp_angles(observation["contact_point"], observation["contact_normal"]).mean())
