#!/usr/bin/env python
"""Robustness curves from benchmark JSON: success against one regime axis, one line per policy.

Reads the ``records`` of one or more ``scripts/benchmark.py --json`` files (typically runs with
``--sweep AXIS=...``) and plots, against the records' ``env_kwargs[AXIS]``, the lift success rate
(solid) and, where a disturbance ran, the success after it (dashed), each with its exact 95 %
binomial interval as error bars. ``--split`` draws lift and after-disturbance success in two
panels side by side (clearer with many policies); ``--table`` also prints the points as a
Markdown table. Each policy keeps one colour in every figure; points are spread slightly
along the axis so that equal rates stay readable.

    python scripts/plot_robustness.py docs/data/robustness_friction.json --axis friction \\
        --out docs/figures/robustness_friction.png
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure

POLICY_ORDER = ("vanilla", "pgd", "cfgd", "close25", "ppo_grasp", "ppo_grasp_22min")
"""Policies in legend order; each keeps the colour of its index (others follow)."""
MEASURES = (
    ("success_rate", "success_ci95", "lift"),
    ("disturbance_success_rate", "disturbance_ci95", "after disturbance"),
)
"""(rate key, interval key, label) of the two success measures in a benchmark record."""


def curves(
    records: list[dict], axis: str, default: float | None = None
) -> dict[str, list[tuple[float, dict]]]:
    """Per policy, (axis value, record) sorted by value, policies in :data:`POLICY_ORDER`;
    records that leave the axis unset take ``default`` (the env's own value), and records
    without a number on the axis are skipped."""
    out: dict[str, list[tuple[float, dict]]] = {}
    for record in records:
        value = record["env_kwargs"].get(axis, default)
        if isinstance(value, int | float):
            out.setdefault(record["policy"], []).append((float(value), record))
    rank = {name: i for i, name in enumerate(POLICY_ORDER)}
    order = sorted(out, key=lambda p: (rank.get(p, len(rank)), p))
    return {policy: sorted(out[policy], key=lambda p: p[0]) for policy in order}


def colour_of(policy: str, others: list[str]) -> tuple:
    """The policy's fixed tab10 colour; unknown policies take the next free ones in order."""
    if policy in POLICY_ORDER:
        index = POLICY_ORDER.index(policy)
    else:
        index = len(POLICY_ORDER) + others.index(policy)
    return colormaps["tab10"](index % 10)


def plot(
    records: list[dict], axis: str, path: Path, title: str, split: bool = False,
    default: float | None = None,
) -> None:
    lines = curves(records, axis, default)
    fig = Figure(figsize=(10.5, 4.2) if split else (6.4, 4.2), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True) if split else [fig.add_subplot()]
    values = sorted({v for points in lines.values() for v, _ in points})
    span = (values[-1] - values[0]) if len(values) > 1 else 1.0
    dodge = 0.012 * span
    others = [p for p in lines if p not in POLICY_ORDER]
    for i, (policy, points) in enumerate(lines.items()):
        colour = colour_of(policy, others)
        x = np.array([v for v, _ in points]) + dodge * (i - (len(lines) - 1) / 2)
        for m, (key, ci_key, label) in enumerate(MEASURES):
            if not all(key in r for _, r in points):
                continue
            y = np.array([r[key] for _, r in points])
            ci = np.array([r[ci_key] for _, r in points]).T
            ax = axes[m] if split else axes[0]
            style = "-o" if m == 0 else "--s"
            ax.errorbar(x, 100 * y, yerr=100 * np.abs(ci - y), fmt=style, color=colour,
                        capsize=3, label=policy if split else f"{policy}: {label}")  # fmt: skip
    for m, ax in enumerate(axes):
        ax.set_xlabel(axis)
        ax.set_xticks(values)
        ax.set_ylim(-2, 102)
        ax.grid(alpha=0.3)
        if split:
            ax.set_title(f"success: {MEASURES[m][2]}", fontsize=9)
    axes[0].set_ylabel("success [%] (95 % interval)")
    axes[-1].legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=9)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def _percent(rate: float, ci: list[float]) -> str:
    return f"{100 * rate:.0f} % ({100 * ci[0]:.0f}-{100 * ci[1]:.0f})"


def table(records: list[dict], axis: str, default: float | None = None) -> str:
    """Markdown rows: axis value, policy, episodes, lift and after-disturbance success with
    their 95 % intervals, median angle at lift [deg]."""
    rows = [f"| {axis} | policy | episodes | lift success | after the disturbance "
            "| angle at lift, median [deg] |", "|---|---|---|---|---|---|"]  # fmt: skip
    lines = curves(records, axis, default)
    for value in sorted({v for points in lines.values() for v, _ in points}):
        for policy, points in lines.items():
            for v, r in points:
                if v != value:
                    continue
                after = (_percent(r["disturbance_success_rate"], r["disturbance_ci95"])
                         if "disturbance_success_rate" in r else "-")  # fmt: skip
                angle = r.get("angle_at_lift_deg_median")
                angle_text = "-" if angle is None else f"{angle:.1f}"
                rows.append(f"| {value:g} | {policy} | {r['episodes']} | "
                            f"{_percent(r['success_rate'], r['success_ci95'])} | {after} | "
                            f"{angle_text} |")  # fmt: skip
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("json", nargs="+", type=Path, help="benchmark JSON files")
    parser.add_argument("--axis", required=True, help="env kwarg on the x axis, e.g. friction")
    parser.add_argument("--out", type=Path, required=True, help="PNG to write")
    parser.add_argument("--title", default="", help="figure title (e.g. the regime)")
    parser.add_argument("--where", action="append", default=[], metavar="KEY=VALUE",
                        help="keep records whose env_kwargs[KEY] is VALUE or unset (repeatable)")
    parser.add_argument("--split", action="store_true",
                        help="lift and after-disturbance success in two panels")
    parser.add_argument("--table", action="store_true", help="also print a Markdown table")
    parser.add_argument("--default", type=float, metavar="VALUE",
                        help="axis value of records that leave it unset (the env's default, "
                        "e.g. 1 for mass_scale)")
    args = parser.parse_args(argv)
    records = [r for path in args.json for r in json.loads(path.read_text())["records"]]
    for condition in args.where:
        key, _, text = condition.partition("=")
        records = [r for r in records if str(r["env_kwargs"].get(key, text)) == text]
    if not curves(records, args.axis, args.default):
        parser.error(f"no record has a number for {args.axis!r} (after --where)")
    plot(records, args.axis, args.out, args.title, args.split, args.default)
    if args.table:
        print(table(records, args.axis, args.default))
    print(f"figure in {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
