"""The noiseless tactile reading, computed from MuJoCo's contacts."""

from __future__ import annotations

import math
from typing import Protocol

import mujoco
import numpy as np

from reflex_envs.sensors.reading import TactileReading


class Fingertips(Protocol):
    """The fingertip fields :func:`ideal_reading` needs; ``RobotInfo`` provides them."""

    fingertip_geom_ids: np.ndarray
    """Ids of the m fingertip sphere geoms, shape (m,)."""
    fingertip_site_ids: np.ndarray
    """Ids of the m fingertip sites (sphere centre, fingertip frame), shape (m,)."""
    fingertip_radius: float
    """Sphere radius [m]."""


def ideal_reading(model: mujoco.MjModel, data: mujoco.MjData, info: Fingertips) -> TactileReading:
    """Noiseless reading of every fingertip from the contacts in ``data`` (after mj_forward/step).

    For each fingertip, every active contact of its sphere geom with any other geom counts (the
    other fingertips included). The force is the sum of the contacts' forces acting on the
    fingertip. The contact point is the direction from the sphere centre to the contact
    positions, averaged with the normal-force magnitudes as weights, scaled to the radius: it
    lies on the sphere even with several contacts. Point [m] and force [N] are in the fingertip
    frame (the site's orientation); ``prob`` is 1 where the summed normal force is positive,
    else 0. The work is proportional to the number of contacts.
    """
    tip_geoms = info.fingertip_geom_ids.tolist()
    n = len(tip_geoms)
    if data.ncon == 0:
        return TactileReading.no_contact(n)
    contacts = data.contact
    # Plain ints: for the few contacts of a step, faster than numpy's comparisons.
    pairs = contacts.geom.tolist()
    touching = [i for i, (g1, g2) in enumerate(pairs) if g1 in tip_geoms or g2 in tip_geoms]
    reading = TactileReading.no_contact(n)
    if not touching:  # no contact involves a fingertip
        return reading
    frames = contacts.frame
    positions = contacts.pos
    force_world = np.zeros((n, 3))
    direction_world = np.zeros((n, 3))
    normal_total = [0.0] * n
    wrench = np.zeros(6)
    for i in touching:
        geom1, geom2 = pairs[i]
        mujoco.mj_contactForce(model, data, i, wrench)
        normal = float(wrench[0])
        if normal <= 0.0:
            continue
        # Contact frame rows: normal (geom1 -> geom2), two tangents; the force acts on geom2.
        force_on_geom2 = wrench[:3] @ frames[i].reshape(3, 3)
        for tip, geom_id in enumerate(tip_geoms):
            if geom_id == geom2:
                force_world[tip] += force_on_geom2
            elif geom_id == geom1:
                force_world[tip] -= force_on_geom2
            else:
                continue
            offset = positions[i] - data.geom_xpos[geom_id]
            dist = math.sqrt(offset @ offset)
            if dist > 0.0:
                direction_world[tip] += (normal / dist) * offset
            normal_total[tip] += normal
    for tip in range(n):
        length = math.sqrt(direction_world[tip] @ direction_world[tip])
        if normal_total[tip] <= 0.0 or length == 0.0:
            continue
        rot = data.site_xmat[info.fingertip_site_ids[tip]].reshape(3, 3)
        reading.point[tip] = (info.fingertip_radius / length) * direction_world[tip] @ rot
        reading.force[tip] = force_world[tip] @ rot
        reading.prob[tip] = 1.0
    return reading
