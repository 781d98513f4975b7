"""Grasp-v0 observations from measured joints and tactile readings, with GraspEnv's own code."""

from __future__ import annotations

import mujoco
import numpy as np

from reflex_envs.envs.grasp_interface import grasp_observation_space
from reflex_envs.envs.grasp_observation import grasp_observation
from reflex_envs.sensors import TactileReading
from reflex_envs.sim.robot import RobotInfo
from reflex_envs.sim.scene import build_controller_model


class MeasuredObservation:
    """Builds the Grasp observation on the client from what a robot measures.

    The observation depends on the simulation only through the fingertip poses, forward
    kinematics of ``qpos``. This class keeps a kinematic ``MjData`` of the controller model
    (robot and table, no object) and builds the observation with the same functions as
    GraspEnv (:mod:`reflex_envs.envs.grasp_observation`), so sim and hardware stay identical.
    """

    def __init__(self) -> None:
        self.model = build_controller_model()
        self.data = mujoco.MjData(self.model)
        self.robot = RobotInfo.from_model(self.model)
        self.observation_space = grasp_observation_space(self.robot)

    def __call__(
        self, qpos: np.ndarray, qvel: np.ndarray, reading: TactileReading
    ) -> dict[str, np.ndarray]:
        """The observation for joint positions [rad] and velocities [rad/s], (15,) each, and a
        tactile reading in the fingertip frames."""
        self.data.qpos[self.robot.qpos_adr] = qpos
        self.data.qvel[self.robot.dof_adr] = qvel
        mujoco.mj_kinematics(self.model, self.data)
        return grasp_observation(self.data, self.robot, reading)
