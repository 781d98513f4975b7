#!/usr/bin/env python
"""Robustness curves from benchmark JSON: success against one regime axis, one line per policy.

Reads the ``records`` of one or more ``scripts/benchmark.py --json`` files (typically runs with
``--sweep AXIS=...``) and plots, against the records' ``env_kwargs[AXIS]``, the lift success rate
(solid) and, where a disturbance ran, the success after it (dashed), each with its exact 95 %
binomial interval as error bars.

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


def curves(records: list[dict], axis: str) -> dict[str, list[tuple[float, dict]]]:
    """Per policy, (axis value, record) sorted by value; records without a number on the axis
    are skipped."""
    out: dict[str, list[tuple[float, dict]]] = {}
    for record in records:
        value = record["env_kwargs"].get(axis)
        if isinstance(value, int | float):
            out.setdefault(record["policy"], []).append((float(value), record))
    return {policy: sorted(points, key=lambda p: p[0]) for policy, points in out.items()}


def plot(records: list[dict], axis: str, path: Path, title: str) -> None:
    fig = Figure(figsize=(6.4, 4.2), layout="constrained")
    ax = fig.add_subplot()
    for i, (policy, points) in enumerate(curves(records, axis).items()):
        colour = colormaps["tab10"](i % 10)
        x = np.array([v for v, _ in points])
        for key, ci_key, style, label in (
            ("success_rate", "success_ci95", "-o", "lift"),
            ("disturbance_success_rate", "disturbance_ci95", "--s", "after disturbance"),
        ):
            if not all(key in r for _, r in points):
                continue
            y = np.array([r[key] for _, r in points])
            ci = np.array([r[ci_key] for _, r in points]).T
            ax.errorbar(x, 100 * y, yerr=100 * np.abs(ci - y), fmt=style, color=colour,
                        capsize=3, label=f"{policy}: {label}")  # fmt: skip
    ax.set_xlabel(axis)
    ax.set_ylabel("success [%] (95 % interval)")
    ax.set_ylim(-2, 102)
    ax.grid(alpha=0.3)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("json", nargs="+", type=Path, help="benchmark JSON files")
    parser.add_argument("--axis", required=True, help="env kwarg on the x axis, e.g. friction")
    parser.add_argument("--out", type=Path, required=True, help="PNG to write")
    parser.add_argument("--title", default="", help="figure title (e.g. the regime)")
    parser.add_argument("--where", action="append", default=[], metavar="KEY=VALUE",
                        help="keep records whose env_kwargs[KEY] is VALUE or unset (repeatable)")
    args = parser.parse_args(argv)
    records = [r for path in args.json for r in json.loads(path.read_text())["records"]]
    for condition in args.where:
        key, _, text = condition.partition("=")
        records = [r for r in records if str(r["env_kwargs"].get(key, text)) == text]
    plot(records, args.axis, args.out, args.title)
    print(f"figure in {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
