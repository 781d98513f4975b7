"""The Grasp observation: its construction from joints, kinematics and touch.

One implementation for the simulated and the hardware env: the observation depends on the
simulator only through the fingertip poses, forward kinematics of ``qpos`` in ``data``.
"""

from __future__ import annotations

import mujoco
import numpy as np

from reflex_envs.envs.grasp_interface import FORCE_RANGE, N_JOINTS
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


def _layout(n_joints: int) -> tuple[tuple[str, int, int, tuple[int, ...]], ...]:
    """(key, start, stop, shape) of every observation entry in one flat buffer (the shapes of
    :func:`~reflex_envs.envs.grasp_interface.grasp_observation_space`)."""
    shapes = {
        "qpos": (n_joints,),
        "qvel": (n_joints,),
        "fingertip_pos": (2, 3),
        "fingertip_quat": (2, 4),
        "tactile_prob": (2,),
        "tactile_point": (2, 3),
        "tactile_force": (2, 3),
        "contact_point": (2, 3),
        "contact_normal": (2, 3),
    }
    layout, start = [], 0
    for key, shape in shapes.items():
        stop = start + int(np.prod(shape))
        layout.append((key, start, stop, shape))
        start = stop
    return tuple(layout)


_LAYOUT = _layout(N_JOINTS)
_SLICES = {key: (start, stop, shape) for key, start, stop, shape in _LAYOUT}
_SIZE = _LAYOUT[-1][2]


def grasp_observation(
    data: mujoco.MjData, robot: RobotInfo, reading: TactileReading
) -> dict[str, np.ndarray]:
    """The observation (of :func:`~reflex_envs.envs.grasp_interface.grasp_observation_space`)
    from ``data`` (joints and forward kinematics) and a tactile reading.

    The entries are float32 views of one new array per call (one conversion instead of nine).
    """
    ids = robot.fingertip_site_ids
    flat = np.empty(_SIZE)
    view = {key: flat[a:b].reshape(shape) for key, (a, b, shape) in _SLICES.items()}
    view["qpos"][:] = data.qpos[robot.qpos_adr]
    view["qvel"][:] = data.qvel[robot.dof_adr]
    view["fingertip_pos"][:] = data.site_xpos[ids]
    quat = view["fingertip_quat"]
    for k, site in enumerate(ids):
        mujoco.mju_mat2Quat(quat[k], data.site_xmat[site])
    view["tactile_prob"][:] = reading.prob
    view["tactile_point"][:] = reading.point
    # np.minimum/np.maximum: np.clip's values, without its Python dispatch.
    np.minimum(np.maximum(reading.force, -FORCE_RANGE), FORCE_RANGE, out=view["tactile_force"])
    view["contact_point"][:], view["contact_normal"][:] = contacts_in_world(
        data, robot, reading.point
    )
    flat32 = flat.astype(np.float32)
    return {key: flat32[a:b].reshape(shape) for key, (a, b, shape) in _SLICES.items()}
