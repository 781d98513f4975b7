"""Named variants of the reflex controller for comparisons (``module:attr`` benchmark specs).

    python scripts/benchmark.py --policies cfgd,policies.reflex.variants:cfgd_sliding
"""

from __future__ import annotations

from policies.reflex.params import ReflexParams
from policies.reflex.policy import ReflexPolicy


def cfgd_sliding() -> ReflexPolicy:
    """CFGD with pure sliding contacts while adjusting (``rolling = 0``, as in the paper)."""
    return ReflexPolicy("cfgd", ReflexParams(rolling=0.0))
