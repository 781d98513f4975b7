"""Aggregate benchmark episodes per (policy, env) and object family: numbers, JSON, table.

Statistics are NaN-safe. An episode without a lift request counts as a failure and is left out
of the angle and time medians; so is an episode whose lift came without both fingertips
touching (its angle is undefined) from the angle statistics. Displacement counts every episode
(at the lift request, or at the episode's end without one). Undefined numbers are NaN here and
``null`` in JSON.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from reflex_envs.benchmarking.episodes import OUTCOMES, EpisodeRecord
from reflex_envs.sim.objects import FAMILIES

ALL_FAMILIES = "all"
"""The ``family`` of a summary over every object family."""


@dataclass(frozen=True)
class Summary:
    """The statistics of a group of episodes (one policy, one env, one or all families)."""

    policy: str
    env: str
    family: str
    episodes: int
    successes: int
    lifts: int
    """Episodes with a lift request."""
    success_rate: float
    angle_at_lift_deg_median: float
    """Median true mean angle at the lift request [deg], over the lifted episodes."""
    angle_at_lift_deg_iqr: float
    """Its interquartile range, q75 - q25 [deg]."""
    time_to_lift_s_median: float
    """Median time of the lift request [s], over the lifted episodes."""
    displacement_m_median: float
    """Median object displacement before the lift [m], over every episode."""

    def to_json(self, with_family: bool) -> dict[str, Any]:
        """A JSON-ready dict (NaN as None), with or without the ``family`` key."""
        out = {k: _nan_to_none(v) for k, v in asdict(self).items()}
        if not with_family:
            del out["family"]
        return out


def median(values: Iterable[float]) -> float:
    """Median of the finite values; NaN if there are none."""
    finite = _finite(values)
    return float(np.median(finite)) if finite.size else math.nan


def iqr(values: Iterable[float]) -> float:
    """Interquartile range q75 - q25 of the finite values (linear interpolation); NaN if none."""
    finite = _finite(values)
    if not finite.size:
        return math.nan
    q25, q75 = np.percentile(finite, [25.0, 75.0])
    return float(q75 - q25)


def summarize_group(records: Sequence[EpisodeRecord], family: str = ALL_FAMILIES) -> Summary:
    """Statistics of ``records``, which share one policy and env (ValueError if empty)."""
    if not records:
        raise ValueError("no episodes to summarize")
    lifted = [r for r in records if r.lifted]
    successes = sum(r.is_success for r in records)
    return Summary(
        policy=records[0].policy,
        env=records[0].env,
        family=family,
        episodes=len(records),
        successes=successes,
        lifts=len(lifted),
        success_rate=successes / len(records),
        angle_at_lift_deg_median=median(r.angle_at_lift_deg for r in lifted),
        angle_at_lift_deg_iqr=iqr(r.angle_at_lift_deg for r in lifted),
        time_to_lift_s_median=median(r.time_to_lift_s for r in lifted),
        displacement_m_median=median(r.displacement_m for r in records),
    )


def summarize(records: Sequence[EpisodeRecord], by_family: bool = False) -> list[Summary]:
    """One summary per (policy, env), in first-seen order; with ``by_family``, one per family
    present (in :data:`FAMILIES` order) followed by the all-families one."""
    groups: dict[tuple[str, str], list[EpisodeRecord]] = {}
    for r in records:
        groups.setdefault((r.policy, r.env), []).append(r)
    out = []
    for group in groups.values():
        if by_family:
            for family in families_of(group):
                members = [r for r in group if r.object_family == family]
                out.append(summarize_group(members, family))
        out.append(summarize_group(group))
    return out


def families_of(records: Iterable[EpisodeRecord]) -> list[str]:
    """The object families present, in :data:`FAMILIES` order (unknown ones last)."""
    present = {r.object_family for r in records}
    order = {f: i for i, f in enumerate(FAMILIES)}
    return sorted(present, key=lambda f: (order.get(f, len(order)), f))


def results_json(records: Sequence[EpisodeRecord], settings: dict[str, Any]) -> dict[str, Any]:
    """The benchmark's JSON document: ``records`` (one per (policy, env)), ``by_family``,
    ``episodes`` (every episode's metrics) and the run's ``settings``."""
    per_family = [s for s in summarize(records, by_family=True) if s.family != ALL_FAMILIES]
    return {
        "records": [s.to_json(with_family=False) for s in summarize(records)],
        "by_family": [s.to_json(with_family=True) for s in per_family],
        "episodes": [r.metrics() for r in records],
        "settings": settings,
    }


_COLUMNS = (
    ("policy", "{}"),
    ("family", "{}"),
    ("episodes", "{}"),
    ("success", "{:.0%}"),
    ("angle@lift med [deg]", "{:.1f}"),
    ("angle IQR [deg]", "{:.1f}"),
    ("t_lift med [s]", "{:.2f}"),
    ("disp med [m]", "{:.4f}"),
)


def format_table(summaries: Sequence[Summary]) -> str:
    """Plain-text tables of ``summaries``, one per env (undefined numbers as "-")."""
    header = [name for name, _ in _COLUMNS]
    return "\n\n".join(
        _block(env, header, [_cells(s) for s in summaries if s.env == env])
        for env in dict.fromkeys(s.env for s in summaries)
    )


def format_outcomes(records: Sequence[EpisodeRecord]) -> str:
    """How the episodes ended, per env and policy: the lift test held or dropped the object, or
    the episode ended without one (time limit, knocked away, physics diverged)."""
    header = ["policy", "episodes", "held", "dropped", *OUTCOMES[1:]]
    blocks = []
    for env in dict.fromkeys(r.env for r in records):
        rows = []
        for policy in dict.fromkeys(r.policy for r in records if r.env == env):
            group = [r for r in records if r.env == env and r.policy == policy]
            tested = [r for r in group if r.outcome == OUTCOMES[0]]
            held = sum(r.is_success for r in tested)
            ended = [sum(r.outcome == o for r in group) for o in OUTCOMES[1:]]
            rows.append([policy, *map(str, (len(group), held, len(tested) - held, *ended))])
        blocks.append(_block(env, header, rows))
    return "\n\n".join(blocks)


def _block(title: str, header: list[str], rows: list[list[str]]) -> str:
    """A titled plain-text table: right-aligned columns, a dashed rule under the header."""
    widths = [max(map(len, column)) for column in zip(header, *rows, strict=True)]
    rule = ["-" * w for w in widths]
    return "\n".join([title, *(_join(row, widths) for row in (header, rule, *rows))])


def _cells(s: Summary) -> list[str]:
    values = (
        s.policy,
        s.family,
        s.episodes,
        s.success_rate,
        s.angle_at_lift_deg_median,
        s.angle_at_lift_deg_iqr,
        s.time_to_lift_s_median,
        s.displacement_m_median,
    )
    return [_format(fmt, v) for (_, fmt), v in zip(_COLUMNS, values, strict=True)]


def _join(cells: Sequence[str], widths: Sequence[int]) -> str:
    return "  ".join(c.rjust(w) for c, w in zip(cells, widths, strict=True))


def _format(fmt: str, value: Any) -> str:
    if isinstance(value, float) and math.isnan(value):
        return "-"
    return fmt.format(value)


def _finite(values: Iterable[float]) -> np.ndarray:
    array = np.asarray(list(values), dtype=float)
    return array[np.isfinite(array)]


def _nan_to_none(value: Any) -> Any:
    return None if isinstance(value, float) and math.isnan(value) else value
