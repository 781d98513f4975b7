"""The arm-hand's default collision pairs for the QP's distance rows."""

from __future__ import annotations

from reflex_envs.control.kinematics.interface import GeomPair
from reflex_envs.sim.robot import FINGERTIPS

TABLE_GEOM = "table"
"""The static table geom of :func:`reflex_envs.sim.scene.build_controller_model`."""

PALM_GEOM = "palm_geom"

FINGER_LINK_GEOMS = tuple(
    f"finger{finger}_{link}_geom"
    for finger in (1, 2)
    for link in ("base", "proximal", "middle", "distal")
)

ARM_LINK_GEOMS = tuple(f"link{i}_geom" for i in range(4, 8))
"""The arm links that can reach the table (links 1-3 stand on it near the base)."""

DEFAULT_COLLISION_PAIRS: tuple[GeomPair, ...] = (
    (FINGERTIPS[0], FINGERTIPS[1]),
    *((tip, PALM_GEOM) for tip in FINGERTIPS),
    *((geom, TABLE_GEOM) for geom in (*FINGERTIPS, *FINGER_LINK_GEOMS, PALM_GEOM)),
    *((geom, TABLE_GEOM) for geom in ARM_LINK_GEOMS),
)
"""Fingertip-fingertip, fingertip-palm, hand-table (fingertips, finger links, palm) and
arm-table (links 4-7): 18 pairs."""
