"""The arm-hand a reflex policy drives, known from its controller or from an observation's shapes.

:class:`PolicyHand` bundles what :class:`~policies.ReflexPolicy` needs of a hand with m
fingertips: its eq. (6) controller, the joint velocity limits, the fingertip radius and
reference points, the adjustment field for m contacts and the check of the observation entries
the policy reads. :func:`fingertips_in` reads m from an observation (``fingertip_pos`` has shape
(m, 3), or (n, m, 3) for a batch), :func:`default_controller` builds the controller of the
shipped arm-hand with m fingertips.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from policies.reflex.adjustment import Field, adjustment_field
from policies.reflex.virtual_fingers import Angles, SideAngles, SideField
from reflex_envs.control import FingertipController
from reflex_envs.envs.grasp_interface import grasp_observation_space
from reflex_envs.envs.validation import ObservationCheck
from reflex_envs.sim.robot import arm_hand_for
from reflex_envs.sim.scene import build_controller_model

DEFAULT_FINGERTIPS = 2
"""m before any observation has said otherwise: the paper's two-finger hand."""

OBSERVATION_KEYS = (
    "qpos",
    "fingertip_pos",
    "fingertip_quat",
    "tactile_prob",
    "tactile_point",
    "tactile_force",
    "contact_point",
    "contact_normal",
)
"""The observation entries the policy reads (proprioception and the tactile reading)."""


class Reading(NamedTuple):
    """One observation's :data:`OBSERVATION_KEYS` entries as the policy's per-step math reads
    them: float64 arrays for the QP and MuJoCo, Python floats (m rows of 3) for the rest."""

    qpos: np.ndarray
    """Joint positions [rad] in the controller's joint order, float64 (n_joints,)."""
    fingertip_pos: list[list[float]]
    """Fingertip sphere centres x_i, world frame [m], m rows of 3."""
    fingertip_quat: np.ndarray
    """Fingertip orientations (fingertip frame -> world), unit quaternions wxyz, float64
    (m, 4)."""
    tactile_prob: list[float]
    """Contact probability per fingertip as the sensor reports it [0, 1], m floats."""
    tactile_point: list[list[float]]
    """Sensed contact point on each sphere, fingertip frame [m], m rows of 3 (zeros without
    contact)."""
    tactile_force: list[list[float]]
    """Sensed contact force on each fingertip, fingertip frame [N], m rows of 3."""
    contact_point: list[list[float]]
    """Sensed contact points c_i, world frame [m], m rows of 3 (zeros without contact)."""
    contact_normal: list[list[float]]
    """Sensed unit contact normals n_i (out of the fingertip, into the object), world frame,
    m rows of 3 (zeros without contact)."""


@dataclass(frozen=True)
class PolicyHand:
    """One arm-hand as the policy sees it (SI units; arrays follow the controller's joints)."""

    controller: FingertipController
    v_max: np.ndarray
    """Joint velocity limits [rad/s], (n_joints,)."""
    reference_local: np.ndarray
    """x_{i,r} - x_i in each fingertip frame [m], (m, 3)."""
    radius: float
    """Fingertip sphere radius r [m]."""
    field: Field | None
    """The adjustment field for m contacts (None: vanilla)."""
    angles: Angles | None
    """The stability angles of the lift criterion (None: phi_i to the contacts' centroid)."""
    check: ObservationCheck
    """Checks the :data:`OBSERVATION_KEYS` entries against the hand's observation space."""

    @property
    def n_fingertips(self) -> int:
        return len(self.reference_local)

    @property
    def n_joints(self) -> int:
        return len(self.v_max)

    def read(self, flat: np.ndarray) -> Reading:
        """The :class:`Reading` of one observation given as its entries concatenated in
        :data:`OBSERVATION_KEYS` order (:meth:`ObservationCheck.flat`)."""
        n, m = self.n_joints, self.n_fingertips
        quat = n + 3 * m
        prob = quat + 4 * m
        rows = flat[prob + m :].reshape(4 * m, 3).tolist()  # the last four entries, (m, 3) each
        return Reading(
            flat[:n],
            flat[n:quat].reshape(m, 3).tolist(),
            flat[quat:prob].reshape(m, 4),
            flat[prob : prob + m].tolist(),
            rows[:m],
            rows[m : 2 * m],
            rows[2 * m : 3 * m],
            rows[3 * m :],
        )

    @classmethod
    def of(
        cls,
        controller: FingertipController,
        method: str,
        virtual_fingers: bool = False,
        m_contact: str = "direct",
    ) -> PolicyHand:
        """The hand of ``controller``, adjusted with ``method``'s field: on each contact (the
        ``m_contact`` field set for three or more, :mod:`policies.reflex.adjustment`), or with
        ``virtual_fingers`` on the two sides of the hand's opposition
        (:mod:`policies.reflex.virtual_fingers`)."""
        robot = controller.robot
        field = adjustment_field(method, len(robot.reference_local), m_contact)
        angles = None
        if virtual_fingers:
            opposition = robot.arm_hand.opposition
            angles = SideAngles(opposition)
            two = adjustment_field(method, 2)
            field = None if two is None else SideField(two, opposition)
        return cls(
            controller=controller,
            v_max=robot.v_max,
            reference_local=robot.reference_local,
            radius=robot.fingertip_radius,
            field=field,
            angles=angles,
            check=ObservationCheck(
                grasp_observation_space(robot), OBSERVATION_KEYS, owner="ReflexPolicy"
            ),
        )


def fingertips_in(observation: Any, default: int) -> int:
    """m from ``observation["fingertip_pos"]`` ((m, 3) or (n, m, 3)); ``default`` where that
    entry is missing or malformed (the observation check then names what is wrong)."""
    if not isinstance(observation, Mapping) or "fingertip_pos" not in observation:
        return default
    shape = np.shape(observation["fingertip_pos"])
    if len(shape) not in (2, 3) or shape[-1] != 3:
        return default
    return int(shape[-2])


def default_controller(
    n_fingertips: int, horizon: float, min_distance: float, damping: float
) -> FingertipController:
    """The eq. (6) controller of the shipped arm-hand with ``n_fingertips`` fingertips
    (:func:`~reflex_envs.sim.robot.arm_hand_for`: a ValueError naming the counts there are).

    Args:
        n_fingertips: m.
        horizon: Planning horizon H [s] of the position and collision limits.
        min_distance: Collision safety margin eps_Gamma [m].
        damping: Joint-velocity damping weight of the QP.
    """
    arm_hand = arm_hand_for(n_fingertips)
    return FingertipController(
        build_controller_model(arm_hand),
        arm_hand=arm_hand,
        horizon=horizon,
        min_distance=min_distance,
        damping=damping,
    )
