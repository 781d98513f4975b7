"""A scripted reference for the learned Grasp baselines: close the pinch, lift on the criterion.

:class:`PinchClosePolicy` is what a learned fingertip-velocity policy gets for free from its
action space: both fingertips move toward each other at a constant speed (the pinch frame of
:func:`reflex_envs.envs.wrappers.pinch_frames`, through the same eq. (6) QP), and the lift is
requested by the same measured criterion as :class:`reflex_envs.envs.wrappers.AutoLift`. It
never adjusts the grasp, so it separates what closing alone achieves from what a policy learned
or the reflex controller adds. Observation only, like every policy here.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from reflex_envs.envs.grasp_interface import grasp_observation_space
from reflex_envs.envs.validation import ObservationCheck
from reflex_envs.envs.wrappers import AutoLiftMap, FingertipVelocityMap

OBSERVATION_KEYS = ("qpos", "fingertip_pos", "tactile_prob", "contact_point", "contact_normal")
"""The observation entries the policy reads."""


class PinchClosePolicy:
    """Close both fingertips along the pinch axis at ``speed`` [m/s] (world frame, each
    fingertip toward the other) and request the lift once both sense contact and the measured
    mean grasp angle is below ``lift_angle_deg`` [deg]; SB3's ``predict`` interface.
    """

    def __init__(self, speed: float = 0.05, lift_angle_deg: float = 25.0) -> None:
        self.velocity_map = FingertipVelocityMap(speed=speed, frame="pinch")
        self.lift_map = AutoLiftMap(max_angle_deg=lift_angle_deg)
        self._close = np.array([1.0, 0.0, 0.0, 1.0, 0.0, 0.0], dtype=np.float32)
        space = grasp_observation_space(self.velocity_map.controller.robot)
        self._check = ObservationCheck(space, OBSERVATION_KEYS, owner="PinchClosePolicy")

    def reset(self) -> None:
        """Stateless: nothing to reset."""

    def predict(
        self,
        observation: Mapping[str, np.ndarray],
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """The Grasp env's (16,) joint-velocity action for one raw observation, or (n, 16) for a
        batch (leading axis). The entries it reads are checked first, as by
        :class:`~policies.ReflexPolicy` (a clear ValueError or TypeError naming the entry)."""
        obs, batch = self._check(observation)
        if batch is None:
            return self._act(obs), state
        return np.stack([self._act({k: v[i] for k, v in obs.items()}) for i in range(batch)]), state

    def _act(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        return self.velocity_map(observation, self.lift_map(observation, self._close))
