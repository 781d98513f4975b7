"""Per-substep traces of the fingertip-object contacts, and the single-substep flicker in them.

A flicker is a physics substep at which a fingertip exerts no normal force on the object while
it pressed at the substeps just before and after. :class:`ContactTrace` records, at every 1 ms
substep, each fingertip's normal force on the object, its contact count and deepest contact
distance, the fingertip-object distance when no contact was generated, and the sliding speed
at the contact; :func:`single_substep_gaps` and :func:`flicker_summary` are plain numpy on
those arrays. Frames: world; units SI (N, m, m/s).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

SLIDING_SPEED = 1e-3
"""[m/s] above this relative speed at the contact a fingertip counts as sliding on the object."""
WINDOW = 5
"""[substeps] half width of the window over which :func:`flicker_summary` sums the normal
impulse around a flicker (11 substeps: the flicker, 5 before and 5 after)."""


def single_substep_gaps(force: np.ndarray, above: float = 0.0) -> np.ndarray:
    """Bool mask, shape of ``force`` (substeps, fingertips): True at each substep where a
    fingertip's normal force [N] is zero (or below zero) between two substeps pressing harder
    than ``above`` [N]. The first and last substeps are never gaps."""
    force = np.asarray(force, dtype=float)
    if force.ndim != 2:
        raise ValueError(f"force must be (substeps, fingertips), got shape {force.shape}")
    gaps = np.zeros(force.shape, dtype=bool)
    if len(force) >= 3:
        gaps[1:-1] = (force[:-2] > above) & (force[1:-1] <= 0.0) & (force[2:] > above)
    return gaps


@dataclass
class ContactTrace:
    """Substep rows of one or more episodes; :meth:`record` appends the state ``data`` holds.

    Call :meth:`record` right after ``mj_step``: ``data.contact`` and the constraint forces are
    then those of the substep just taken (computed at its start), ``data.geom_xpos`` and
    ``data.cvel`` those of the same state. ``episode`` labels the rows (a name per episode).
    """

    tip_geoms: tuple[int, int] = (-1, -1)
    object_body: int = -1
    episode: str = ""
    force: list[tuple[float, float]] = field(default_factory=list)
    contacts: list[tuple[int, int]] = field(default_factory=list)
    depth: list[tuple[float, float]] = field(default_factory=list)
    separation: list[tuple[float, float]] = field(default_factory=list)
    sliding: list[tuple[float, float]] = field(default_factory=list)
    labels: list[str] = field(default_factory=list)

    def start_episode(self, model: mujoco.MjModel, tip_geoms, object_body: int, name: str) -> None:
        """Rows from now on belong to a new episode ``name`` (gaps never span episodes)."""
        self.tip_geoms = tuple(int(g) for g in tip_geoms)
        self.object_body = int(object_body)
        self._object_geoms = np.flatnonzero(model.geom_bodyid == object_body)
        self.episode = name

    def record(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Append one substep row from ``data``."""
        force, count = [0.0, 0.0], [0, 0]
        depth, speed = [np.inf, np.inf], [np.nan, np.nan]
        wrench, velocity = np.zeros(6), np.zeros(6)
        for i in range(data.ncon):
            contact = data.contact[i]
            bodies = (model.geom_bodyid[contact.geom1], model.geom_bodyid[contact.geom2])
            if self.object_body not in bodies:
                continue
            for tip, geom in enumerate(self.tip_geoms):
                if geom not in (contact.geom1, contact.geom2):
                    continue
                mujoco.mj_contactForce(model, data, i, wrench)
                force[tip] += max(float(wrench[0]), 0.0)
                count[tip] += 1
                depth[tip] = min(depth[tip], float(contact.dist))
                speed[tip] = _sliding_speed(model, data, contact, velocity)
        separation = [np.nan, np.nan]
        for tip, geom in enumerate(self.tip_geoms):
            if count[tip] == 0:
                separation[tip] = self._distance(model, data, geom)
        self.force.append((force[0], force[1]))
        self.contacts.append((count[0], count[1]))
        self.depth.append(tuple(d if np.isfinite(d) else np.nan for d in depth))
        self.separation.append((separation[0], separation[1]))
        self.sliding.append((speed[0], speed[1]))
        self.labels.append(self.episode)

    def _distance(self, model: mujoco.MjModel, data: mujoco.MjData, geom: int) -> float:
        """Smallest fingertip-object distance [m] (up to 1 cm; NaN beyond)."""
        fromto = np.zeros(6)
        best = np.nan
        for other in self._object_geoms:
            d = mujoco.mj_geomDistance(model, data, geom, int(other), 0.01, fromto)
            if d < 0.01 and not best <= d:
                best = d
        return float(best)

    def arrays(self) -> dict[str, np.ndarray]:
        """The rows as arrays (substeps, 2), plus ``episode`` (substeps,) of labels."""
        return {
            "force": np.array(self.force, dtype=float).reshape(-1, 2),
            "contacts": np.array(self.contacts, dtype=int).reshape(-1, 2),
            "depth": np.array(self.depth, dtype=float).reshape(-1, 2),
            "separation": np.array(self.separation, dtype=float).reshape(-1, 2),
            "sliding": np.array(self.sliding, dtype=float).reshape(-1, 2),
            "episode": np.array(self.labels),
        }


def _sliding_speed(model, data, contact, velocity: np.ndarray) -> float:
    """Tangential speed [m/s] of geom2's material point at the contact relative to geom1's."""
    rel = np.zeros(3)
    for sign, geom in ((-1.0, contact.geom1), (1.0, contact.geom2)):
        body = model.geom_bodyid[geom]
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_XBODY, body, velocity, 0)
        rel += sign * (velocity[3:] + np.cross(velocity[:3], contact.pos - data.xpos[body]))
    normal = contact.frame[:3]
    return float(np.linalg.norm(rel - (rel @ normal) * normal))


def gap_lengths(force: np.ndarray, longest: int = 10) -> np.ndarray:
    """Counts of contact losses by length: entry k - 1 counts the runs of exactly k substeps
    without normal force between pressing substeps (``force``: (substeps, fingertips) [N]),
    for k = 1 .. ``longest``."""
    counts = np.zeros(longest, dtype=int)
    for column in np.asarray(force, dtype=float).T:
        pressing = np.flatnonzero(column > 0.0)
        lengths = np.diff(pressing) - 1
        lengths = lengths[(lengths >= 1) & (lengths <= longest)]
        counts += np.bincount(lengths - 1, minlength=longest)[:longest]
    return counts


def _episodes(episode: np.ndarray) -> list[slice]:
    """The row ranges of each episode (rows of one label are contiguous)."""
    starts = np.flatnonzero(np.r_[True, episode[1:] != episode[:-1]]).tolist()
    return [slice(a, b) for a, b in zip(starts, [*starts[1:], len(episode)], strict=True)]


def _quantiles(values: np.ndarray, scale: float = 1.0) -> list[float] | None:
    """[10th, 50th, 90th] percentiles times ``scale``, or None without values."""
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return None
    return [float(q) * scale for q in np.percentile(values, [10, 50, 90])]


def flicker_summary(trace: dict[str, np.ndarray], dt: float, above: float = 0.0) -> dict:
    """What the flickers in ``trace`` (:meth:`ContactTrace.arrays`) are, as JSON-ready numbers.

    ``dt``: the substep [s]. Counts flickers between substeps pressing harder than ``above``
    [N]; splits them and the pressing substeps into sliding and static (the substep before,
    :data:`SLIDING_SPEED`) and by episode label prefix (the part before ``:``, e.g. the object
    family); the contact distance of static pressing substeps [um] (how deep a contact rests).
    Per flicker: whether any contact was generated at it, the deepest contact
    distance before it [um], the fingertip-object distance at it [um], the normal impulse it
    lacks (the force of the substep before times ``dt``) [mN s] and the ratio of the normal
    impulse over the :data:`WINDOW` window around it to that of the force before held (1: the
    impulse is made up within the window).
    """
    force, episode = trace["force"], trace["episode"]
    gaps = np.zeros(force.shape, dtype=bool)
    for rows in _episodes(episode):
        gaps[rows] = single_substep_gaps(force[rows], above)
    pressing = force > 0.0
    before = np.zeros_like(gaps)
    before[:-1] = gaps[1:]  # the substep before each gap
    slide_before = np.roll(trace["sliding"], 1, axis=0)
    sliding = slide_before > SLIDING_SPEED
    rows, tips = np.nonzero(gaps)
    held = force[rows - 1, tips]
    ratios = []
    for row, tip, mean in zip(rows, tips, held, strict=True):
        lo, hi = row - WINDOW, row + WINDOW + 1
        if lo < 0 or hi > len(force) or episode[lo] != episode[hi - 1]:
            continue
        ratios.append(force[lo:hi, tip].sum() / ((hi - lo) * mean))
    lengths = sum(gap_lengths(force[rows]) for rows in _episodes(episode))
    families = np.array([label.split(":")[0] for label in episode])
    by_family = {
        str(name): {
            "flickers": int(gaps[families == name].sum()),
            "pressing_substeps": int(pressing[families == name].sum()),
        }
        for name in np.unique(families)
    }
    moving = pressing & np.isfinite(trace["sliding"])
    return {
        "flickers": int(gaps.sum()),
        "pressing_substeps": int(pressing.sum()),
        "pressing_s": float(pressing.sum() * dt),
        "flickers_sliding": int((gaps & sliding).sum()),
        "flickers_static": int((gaps & ~sliding).sum()),
        "pressing_substeps_sliding": int((moving & (trace["sliding"] > SLIDING_SPEED)).sum()),
        "pressing_substeps_static": int((moving & (trace["sliding"] <= SLIDING_SPEED)).sum()),
        "losses_by_length_1_to_10_substeps": [int(n) for n in lengths],
        "flickers_with_a_contact": int((gaps & (trace["contacts"] > 0)).sum()),
        "depth_before_um_p10_50_90": _quantiles(trace["depth"][before], 1e6),
        "depth_static_um_p10_50_90": _quantiles(
            trace["depth"][moving & (trace["sliding"] <= SLIDING_SPEED)], 1e6),
        "separation_um_p10_50_90": _quantiles(trace["separation"][gaps], 1e6),
        "sliding_before_mm_s_p10_50_90": _quantiles(slide_before[gaps], 1e3),
        "impulse_lost_mNs_p10_50_90": _quantiles(held * dt, 1e3),
        "window_impulse_ratio_p10_50_90": _quantiles(np.array(ratios)),
        "by_family": by_family,
    }
