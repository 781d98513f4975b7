"""The arm-hands' default collision pairs for the QP's distance rows."""

from __future__ import annotations

from itertools import combinations

from reflex_envs.control.kinematics.interface import GeomPair
from reflex_envs.sim.robot import FINGER_LINKS, TWO_FINGER, ArmHand

TABLE_GEOM = "table"
"""The static table geom of :func:`reflex_envs.sim.scene.build_controller_model`."""

PALM_GEOM = "palm_geom"

ARM_LINK_GEOMS = tuple(f"link{i}_geom" for i in range(4, 8))
"""The arm links that can reach the table (links 1-3 stand on it near the base)."""


def finger_link_geoms(arm_hand: ArmHand = TWO_FINGER) -> tuple[str, ...]:
    """The finger link geoms of ``arm_hand``, finger by finger."""
    return tuple(f"finger{f}_{link}_geom" for f in arm_hand.fingers for link in FINGER_LINKS)


def collision_pairs(arm_hand: ArmHand = TWO_FINGER) -> tuple[GeomPair, ...]:
    """Fingertip-fingertip (every pair), fingertip-palm, hand-table (fingertips, finger links,
    palm), arm-table (links 4-7), and between side-by-side fingers each fingertip and the
    other's distal link and their distal and middle links: 18 pairs for two fingers, 30 for
    three."""
    tips = arm_hand.fingertips
    neighbours = [
        pair
        for a, b in arm_hand.side_by_side
        for pair in (
            (f"fingertip{a}", f"finger{b}_distal_geom"),
            (f"fingertip{b}", f"finger{a}_distal_geom"),
            (f"finger{a}_distal_geom", f"finger{b}_distal_geom"),
            (f"finger{a}_middle_geom", f"finger{b}_middle_geom"),
        )
    ]
    return (
        *combinations(tips, 2),
        *((tip, PALM_GEOM) for tip in tips),
        *((geom, TABLE_GEOM) for geom in (*tips, *finger_link_geoms(arm_hand), PALM_GEOM)),
        *((geom, TABLE_GEOM) for geom in ARM_LINK_GEOMS),
        *neighbours,
    )


FINGER_LINK_GEOMS = finger_link_geoms(TWO_FINGER)
DEFAULT_COLLISION_PAIRS: tuple[GeomPair, ...] = collision_pairs(TWO_FINGER)
"""The two-finger hand's 18 pairs (:func:`collision_pairs`)."""
