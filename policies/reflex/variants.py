"""Named variants of the reflex controller for comparisons (``module:attr`` benchmark specs).

    python scripts/benchmark.py --policies cfgd,policies.reflex.variants:cfgd_sliding
"""

from __future__ import annotations

import math

from policies.reflex.params import ReflexParams
from policies.reflex.policy import ReflexPolicy


def cfgd_sliding() -> ReflexPolicy:
    """CFGD with pure sliding contacts while adjusting (``rolling = 0``, as in the paper)."""
    return ReflexPolicy("cfgd", ReflexParams(rolling=0.0))


def cfgd_paper_grip() -> ReflexPolicy:
    """CFGD as before the noise changes: a fixed 1 N hold, each sample's angle, no deadline."""
    params = ReflexParams(squeeze_detect_margin=0.0, lift_window=1, lift_deadline=math.inf)
    return ReflexPolicy("cfgd", params)


def cfgd_grip() -> ReflexPolicy:
    """CFGD with the hold force raised above the detection edge, each sample's angle."""
    return ReflexPolicy("cfgd", ReflexParams(squeeze_detect_margin=2.0, lift_window=1))


def cfgd_grip_window() -> ReflexPolicy:
    """CFGD with the raised hold force and the 16-sample averaged lift angle."""
    return ReflexPolicy("cfgd", ReflexParams(squeeze_detect_margin=2.0, lift_window=16))
