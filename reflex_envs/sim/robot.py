"""The arm-hand's description, read from its MJCF (the single source of the robot's numbers)."""

from __future__ import annotations

from dataclasses import dataclass
from importlib.resources import as_file, files
from pathlib import Path

import mujoco
import numpy as np

ROBOT_XML = "arm_hand.xml"
"""The robot's MJCF inside the package ``reflex_envs.assets``."""

ARM_JOINTS = tuple(f"joint{i}" for i in range(1, 8))
FINGER_JOINTS = tuple(f"finger{f}_{j}" for f in (1, 2) for j in ("splay", "mcp", "pip", "dip"))
JOINTS = ARM_JOINTS + FINGER_JOINTS
"""Joint order of qpos, qvel and actions: arm joints 1-7, then (splay, MCP, PIP, DIP) x 2."""

FINGERTIPS = ("fingertip1", "fingertip2")
"""Names of the fingertip sphere geoms and of the sites at their centres (fingertip frames)."""


def robot_xml_path() -> Path:
    """Path of the installed robot MJCF."""
    with as_file(files("reflex_envs.assets").joinpath(ROBOT_XML)) as path:
        return Path(path)


def load_robot_spec() -> mujoco.MjSpec:
    """A fresh, editable MjSpec of the robot alone."""
    return mujoco.MjSpec.from_file(str(robot_xml_path()))


@dataclass(frozen=True)
class RobotInfo:
    """Indices and limits of the arm-hand inside a compiled model (robot alone or a scene).

    All arrays follow :data:`JOINTS`. Angles in rad, velocities in rad/s, efforts in N m, lengths
    in m; fingertip frames are the ``fingertipN`` sites (z axis toward the pinching side).
    """

    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    actuator_ids: np.ndarray
    q_min: np.ndarray
    q_max: np.ndarray
    v_max: np.ndarray
    effort_max: np.ndarray
    fingertip_site_ids: np.ndarray
    fingertip_geom_ids: np.ndarray
    fingertip_body_ids: np.ndarray
    fingertip_radius: float
    reference_local: np.ndarray
    """Reference contact point x_{i,r} - x_i in each fingertip frame [m], shape (2, 3)."""

    @property
    def nq(self) -> int:
        return len(self.qpos_adr)

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> RobotInfo:
        joints = [model.joint(name) for name in JOINTS]
        actuators = [model.actuator(name) for name in JOINTS]
        v_max = np.array([model.numeric(f"velocity_limit/{name}").data[0] for name in JOINTS])
        sites = [model.site(name) for name in FINGERTIPS]
        geoms = [model.geom(name) for name in FINGERTIPS]
        radii = {float(g.size[0]) for g in geoms}
        if len(radii) != 1:
            raise ValueError(f"fingertip spheres must share one radius, got {sorted(radii)}")
        reference = []
        for name, site in zip(FINGERTIPS, sites, strict=True):
            ref = model.site(f"{name}_ref")
            if ref.bodyid[0] != site.bodyid[0]:
                raise ValueError(f"{name}_ref must sit on the fingertip's body")
            # Both sites are fixed in the same body: express the reference in the tip frame.
            rot = np.zeros(9)
            mujoco.mju_quat2Mat(rot, site.quat)
            reference.append(rot.reshape(3, 3).T @ (ref.pos - site.pos))
        return cls(
            qpos_adr=np.array([j.qposadr[0] for j in joints]),
            dof_adr=np.array([j.dofadr[0] for j in joints]),
            actuator_ids=np.array([a.id for a in actuators]),
            q_min=np.array([j.range[0] for j in joints]),
            q_max=np.array([j.range[1] for j in joints]),
            v_max=v_max,
            effort_max=np.array([a.forcerange[1] for a in actuators]),
            fingertip_site_ids=np.array([s.id for s in sites]),
            fingertip_geom_ids=np.array([g.id for g in geoms]),
            fingertip_body_ids=np.array([s.bodyid[0] for s in sites]),
            fingertip_radius=radii.pop(),
            reference_local=np.array(reference),
        )
