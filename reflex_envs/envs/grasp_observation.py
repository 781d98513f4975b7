"""The Grasp observation: its construction from joints, kinematics and touch.

One implementation for the simulated and the hardware env: the observation depends on the
simulator only through the fingertip poses, forward kinematics of ``qpos`` in ``data``.
"""

from __future__ import annotations

import mujoco
import numpy as np

from reflex_envs.envs.grasp_interface import FORCE_RANGE
from reflex_envs.sensors import TactileReading
from reflex_envs.sim.robot import RobotInfo


def contacts_in_world(
    data: mujoco.MjData, robot: RobotInfo, point_local: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World-frame contact points [m] and unit normals (out of the fingertip, into the object).

    ``point_local`` (2, 3) are contact points in the fingertip frames; rows of zeros (no
    contact) give zero points and normals.
    """
    if not point_local.any():  # no contact: what the general path gives, without its work
        return np.zeros((2, 3)), np.zeros((2, 3))
    ids = robot.fingertip_site_ids
    rot = data.site_xmat[ids].reshape(2, 3, 3)
    offset = np.einsum("kij,kj->ki", rot, point_local)
    length = np.sqrt((offset * offset).sum(axis=1, keepdims=True))  # = np.linalg.norm
    normal = np.divide(offset, length, out=np.zeros_like(offset), where=length > 0)
    return np.where(length > 0, data.site_xpos[ids] + offset, 0.0), normal


def grasp_observation(
    data: mujoco.MjData, robot: RobotInfo, reading: TactileReading
) -> dict[str, np.ndarray]:
    """The observation (of :func:`~reflex_envs.envs.grasp_interface.grasp_observation_space`)
    from ``data`` (joints and forward kinematics) and a tactile reading."""
    ids = robot.fingertip_site_ids
    quat = np.empty((2, 4))
    for k, site in enumerate(ids):
        mujoco.mju_mat2Quat(quat[k], data.site_xmat[site])
    point, normal = contacts_in_world(data, robot, reading.point)
    f32 = np.float32
    return {
        "qpos": data.qpos[robot.qpos_adr].astype(f32),
        "qvel": data.qvel[robot.dof_adr].astype(f32),
        "fingertip_pos": data.site_xpos[ids].astype(f32),
        "fingertip_quat": quat.astype(f32),
        "tactile_prob": reading.prob.astype(f32),
        "tactile_point": reading.point.astype(f32),
        # np.minimum/np.maximum: np.clip's values, without its Python dispatch.
        "tactile_force": np.minimum(np.maximum(reading.force, -FORCE_RANGE), FORCE_RANGE).astype(
            f32
        ),
        "contact_point": point.astype(f32),
        "contact_normal": normal.astype(f32),
    }
