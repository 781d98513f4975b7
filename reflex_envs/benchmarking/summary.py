"""Aggregate benchmark episodes per (policy, env, regime) and object family: numbers, JSON, table.

Episodes are grouped by (policy, env, regime), the regime being the records' ``env_kwargs``.
Success rates come with exact (Clopper-Pearson) 95 % binomial intervals. Statistics are
NaN-safe. An episode without a lift request counts as a failure and is left out of the angle
and time medians; so is an episode whose lift came without both fingertips touching (its angle
is undefined) from the angle statistics. Displacement counts every episode (at the lift
request, or at the episode's end without one); hold slip the successful lifts. Undefined
numbers are NaN here and ``null`` in JSON.
"""

from __future__ import annotations

import json
import math
from collections.abc import Container, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from reflex_envs.benchmarking.episodes import OUTCOMES, EpisodeRecord, plain_kwargs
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
    env_kwargs: dict[str, Any]
    """The regime: the env kwargs of the group's episodes."""
    success_ci95: tuple[float, float]
    """Exact 95 % binomial interval of ``success_rate``."""
    hold_slip_mm_median: float
    """Median object slip relative to the fingertips over the hold [mm], successful lifts."""
    disturbance_success_rate: float
    """Episodes still holding the object after the disturbance (NaN without a disturbance)."""
    disturbance_ci95: tuple[float, float]
    """Its exact 95 % binomial interval (NaN without a disturbance)."""
    resisted_force_n_median: float
    """With "wrench": median downward force withstood [N], over every episode (0: lift failed)."""
    resisted_torque_nm_median: float
    """With "wrench": median torque about the pinch axis withstood [N m], every episode."""

    def to_json(self, with_family: bool) -> dict[str, Any]:
        """A JSON-ready dict (NaN as None), with or without the ``family`` key."""
        out = {k: _nan_to_none(v) for k, v in asdict(self).items()}
        for key in ("success_ci95", "disturbance_ci95"):
            out[key] = [_nan_to_none(v) for v in out[key]]
        out["env_kwargs"] = plain_kwargs(self.env_kwargs)
        if math.isnan(self.disturbance_success_rate):
            del out["disturbance_success_rate"], out["disturbance_ci95"]
        if math.isnan(self.resisted_force_n_median):
            del out["resisted_force_n_median"], out["resisted_torque_nm_median"]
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


def binomial_ci95(successes: int, trials: int) -> tuple[float, float]:
    """Exact (Clopper-Pearson) 95 % interval of a success rate; NaNs for no trials."""
    if trials == 0:
        return (math.nan, math.nan)
    from scipy.stats import binomtest  # heavy: imported only when an interval is computed

    ci = binomtest(successes, trials).proportion_ci(confidence_level=0.95, method="exact")
    return (float(ci.low), float(ci.high))


def regime_key(kwargs: Mapping[str, Any]) -> str:
    """A hashable, order-free key of a regime (env kwargs)."""
    return json.dumps(plain_kwargs(kwargs), sort_keys=True)


def summarize_group(records: Sequence[EpisodeRecord], family: str = ALL_FAMILIES) -> Summary:
    """Statistics of ``records``, which share one policy and env (ValueError if empty)."""
    if not records:
        raise ValueError("no episodes to summarize")
    lifted = [r for r in records if r.lifted]
    successes = sum(r.is_success for r in records)
    disturbed = [r for r in records if r.disturbance_survived is not None]
    survived = sum(bool(r.disturbance_survived) for r in disturbed)
    nan_pair = (math.nan, math.nan)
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
        env_kwargs=dict(records[0].env_kwargs),
        success_ci95=binomial_ci95(successes, len(records)),
        hold_slip_mm_median=median(r.hold_slip_mm for r in records if r.is_success),
        disturbance_success_rate=survived / len(disturbed) if disturbed else math.nan,
        disturbance_ci95=binomial_ci95(survived, len(disturbed)) if disturbed else nan_pair,
        resisted_force_n_median=median(r.resisted_force_n for r in records),
        resisted_torque_nm_median=median(r.resisted_torque_nm for r in records),
    )


def summarize(records: Sequence[EpisodeRecord], by_family: bool = False) -> list[Summary]:
    """One summary per (policy, env, regime), in first-seen order; with ``by_family``, one per
    family present (in :data:`FAMILIES` order) followed by the all-families one."""
    groups: dict[tuple[str, str, str], list[EpisodeRecord]] = {}
    for r in records:
        groups.setdefault((r.policy, r.env, regime_key(r.env_kwargs)), []).append(r)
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


def json_episodes(paths: Iterable[Path], seeds: Container[int] | None = None) -> list[dict]:
    """The ``episodes`` of benchmark JSON files (:func:`results_json`), file by file in order;
    only those whose seed is in ``seeds`` (None: all)."""
    return [
        e
        for path in paths
        for e in json.loads(Path(path).read_text())["episodes"]
        if seeds is None or e["seed"] in seeds
    ]


def results_json(records: Sequence[EpisodeRecord], settings: dict[str, Any]) -> dict[str, Any]:
    """The benchmark's JSON document: ``records`` (one per (policy, env, regime)), ``by_family``,
    ``episodes`` (every episode's metrics) and the run's ``settings``."""
    per_family = [s for s in summarize(records, by_family=True) if s.family != ALL_FAMILIES]
    return {
        "records": [s.to_json(with_family=False) for s in summarize(records)],
        "by_family": [s.to_json(with_family=True) for s in per_family],
        "episodes": [{**r.metrics(), "env_kwargs": plain_kwargs(r.env_kwargs)} for r in records],
        "settings": settings,
    }


_COLUMNS = (
    ("policy", "{}"),
    ("family", "{}"),
    ("episodes", "{}"),
    ("success", "{:.0%}"),
    ("95% CI", "{}"),
    ("after dist.", "{:.0%}"),
    ("F_res med [N]", "{:.1f}"),
    ("slip med [mm]", "{:.2f}"),
    ("angle@lift med [deg]", "{:.1f}"),
    ("angle IQR [deg]", "{:.1f}"),
    ("t_lift med [s]", "{:.2f}"),
    ("disp med [m]", "{:.4f}"),
)


def regime_title(env: str, kwargs: Mapping[str, Any]) -> str:
    """A table's title: the env id and its regime, ``key=value`` each."""
    return "  ".join([env, *(f"{k}={v}" for k, v in plain_kwargs(kwargs).items())])


def format_table(summaries: Sequence[Summary]) -> str:
    """Plain-text tables of ``summaries``, one per env and regime (undefined numbers as "-")."""
    header = [name for name, _ in _COLUMNS]
    titles = dict.fromkeys(regime_title(s.env, s.env_kwargs) for s in summaries)
    return "\n\n".join(
        _block(title, header,
               [_cells(s) for s in summaries if regime_title(s.env, s.env_kwargs) == title])
        for title in titles
    )  # fmt: skip


def format_outcomes(records: Sequence[EpisodeRecord]) -> str:
    """How the episodes ended, per env and policy: the lift test held or dropped the object, or
    the episode ended without one (time limit, knocked away, physics diverged)."""
    header = ["policy", "episodes", "held", "dropped", *OUTCOMES[1:]]
    blocks = []
    titles = [regime_title(r.env, r.env_kwargs) for r in records]
    for title in dict.fromkeys(titles):
        rows = []
        in_block = [r for r, t in zip(records, titles, strict=True) if t == title]
        for policy in dict.fromkeys(r.policy for r in in_block):
            group = [r for r in in_block if r.policy == policy]
            tested = [r for r in group if r.outcome == OUTCOMES[0]]
            held = sum(r.is_success for r in tested)
            ended = [sum(r.outcome == o for r in group) for o in OUTCOMES[1:]]
            rows.append([policy, *map(str, (len(group), held, len(tested) - held, *ended))])
        blocks.append(_block(title, header, rows))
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
        _interval(s.success_ci95),
        s.disturbance_success_rate,
        s.resisted_force_n_median,
        s.hold_slip_mm_median,
        s.angle_at_lift_deg_median,
        s.angle_at_lift_deg_iqr,
        s.time_to_lift_s_median,
        s.displacement_m_median,
    )
    return [_format(fmt, v) for (_, fmt), v in zip(_COLUMNS, values, strict=True)]


def _interval(ci: tuple[float, float]) -> str:
    return f"{ci[0]:.0%}-{ci[1]:.0%}"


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
