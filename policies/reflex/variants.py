"""Named variants of the reflex controller for comparisons (``module:attr`` benchmark specs).

    python scripts/benchmark.py --policies cfgd,policies.reflex.variants:cfgd_sliding

The ``*grip*`` variants switch on the noise-robust rules that are off by default (a hold force
above the sensor's detection edge, an averaged lift angle; see
docs/reflex_policy.md, "Where CFGD fails under a noisy sensor").
"""

from __future__ import annotations

import math

from policies.reflex.params import ReflexParams
from policies.reflex.policy import ReflexPolicy

RAISED_HOLD = {"squeeze_detect_margin": 2.0, "squeeze_force_max": 4.5}
"""Hold 2x the sensor's detection edge (at most 4.5 N); the lift deadline is the default's."""


def cfgd_sliding() -> ReflexPolicy:
    """CFGD with pure sliding contacts while adjusting (``rolling = 0``, as in the paper)."""
    return ReflexPolicy("cfgd", ReflexParams(rolling=0.0))


def cfgd_paper_grip() -> ReflexPolicy:
    """CFGD with a fixed 1 N hold, each sample's angle and no deadline (the paper's rules)."""
    params = ReflexParams(squeeze_detect_margin=0.0, lift_window=1, lift_deadline=math.inf)
    return ReflexPolicy("cfgd", params)


def cfgd_grip() -> ReflexPolicy:
    """CFGD with the raised hold force and the deadline, each sample's angle."""
    return ReflexPolicy("cfgd", ReflexParams(**RAISED_HOLD, lift_window=1))


def cfgd_grip_window() -> ReflexPolicy:
    """CFGD with the raised hold force, the deadline and the 16-sample averaged lift angle."""
    return ReflexPolicy("cfgd", ReflexParams(**RAISED_HOLD, lift_window=16))


def cfgd_edge_grip_window() -> ReflexPolicy:
    """:func:`cfgd_grip_window` raising the hold only after a contact faded out while it pressed
    more than 1.5x the force held (``squeeze_edge_ratio = 1.5``)."""
    params = ReflexParams(**RAISED_HOLD, squeeze_edge_ratio=1.5, lift_window=16)
    return ReflexPolicy("cfgd", params)


def pgd_grip_window() -> ReflexPolicy:
    """PGD with :func:`cfgd_grip_window`'s settings."""
    return ReflexPolicy("pgd", ReflexParams(**RAISED_HOLD, lift_window=16))


def pgd_no_deadline() -> ReflexPolicy:
    """The default PGD without the lift deadline (``lift_deadline = inf``: the paper's rules)."""
    return ReflexPolicy("pgd", ReflexParams(lift_deadline=math.inf))


def cfgd_virtual_fingers() -> ReflexPolicy:
    """CFGD on the two sides of the hand's opposition as virtual fingertips (the lift criterion
    on their angles too; :mod:`policies.reflex.virtual_fingers`); CFGD itself on two fingers."""
    return ReflexPolicy("cfgd", virtual_fingers=True)


def pgd_virtual_fingers() -> ReflexPolicy:
    """PGD on the virtual fingertips (:func:`cfgd_virtual_fingers`'s grouping)."""
    return ReflexPolicy("pgd", virtual_fingers=True)


def cfgd_barrier() -> ReflexPolicy:
    """CFGD with the separation-barrier field on three or more fingertips
    (``m_contact_field="barrier"``); CFGD itself on two fingers."""
    return ReflexPolicy("cfgd", m_contact_field="barrier")
