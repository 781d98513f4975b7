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
    frames, positions, geom_xpos = contacts.frame, contacts.pos, data.geom_xpos
    # Per fingertip, plain-float sums (numpy's elementwise IEEE arithmetic, in the same order).
    force_world = [[0.0, 0.0, 0.0] for _ in range(n)]
    direction_world = [[0.0, 0.0, 0.0] for _ in range(n)]
    normal_total = [0.0] * n
    wrench = np.zeros(6)
    for i in touching:
        geom1, geom2 = pairs[i]
        mujoco.mj_contactForce(model, data, i, wrench)
        normal = float(wrench[0])
        if normal <= 0.0:
            continue
        # Contact frame rows: normal (geom1 -> geom2), two tangents; the force acts on geom2.
        fx, fy, fz = (wrench[:3] @ frames[i].reshape(3, 3)).tolist()
        for tip, geom_id in enumerate(tip_geoms):
            force = force_world[tip]
            if geom_id == geom2:
                force[0] += fx
                force[1] += fy
                force[2] += fz
            elif geom_id == geom1:
                force[0] -= fx
                force[1] -= fy
                force[2] -= fz
            else:
                continue
            offset = positions[i] - geom_xpos[geom_id]
            dist = math.sqrt(offset @ offset)
            if dist > 0.0:
                weight = normal / dist
                ox, oy, oz = offset.tolist()
                direction = direction_world[tip]
                direction[0] += weight * ox
                direction[1] += weight * oy
                direction[2] += weight * oz
            normal_total[tip] += normal
    for tip, site in enumerate(info.fingertip_site_ids.tolist()):
        if normal_total[tip] <= 0.0:
            continue
        direction = np.array(direction_world[tip])
        length = math.sqrt(direction @ direction)
        if length == 0.0:
            continue
        rot = data.site_xmat[site].reshape(3, 3)
        reading.point[tip] = ((info.fingertip_radius / length) * direction) @ rot
        reading.force[tip] = np.array(force_world[tip]) @ rot
        reading.prob[tip] = 1.0
    return reading
