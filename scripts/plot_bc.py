#!/usr/bin/env python
"""Figures of the behaviour-cloning comparison, from benchmark JSON and the BC model's JSON.

``--bench`` takes ``scripts/benchmark.py --json`` files (their ``records`` and ``episodes``);
for each env id, one panel per figure, the policies of ``--policies`` in that order:

    OUT/bc_success.png          lift success and success after the disturbance (where one ran),
                                with the records' exact 95 % intervals as error bars
    OUT/bc_angle_at_lift.png    the true mean angle at the lift request, one box per policy
                                (episodes that asked for the lift)

``--table [FIRST-LAST]`` prints Markdown rows from the episodes instead (of those seeds only).
``--model`` (a ``reflex-train-bc`` JSON with DAgger rounds) adds

    OUT/bc_dagger_rounds.png    each round's model on the next round's relabelling seeds: lift
                                success and median angle at lift, against the round

    python scripts/plot_bc.py --bench docs/data/bc_grasp_default.json \\
        docs/data/rl_grasp_benchmark.json --policies vanilla,cfgd,ppo_grasp,bc_grasp \\
        --model policies/models/bc_grasp_dagger.json --out docs/figures
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from reflex_envs.benchmarking.summary import binomial_ci95, iqr, median


def load(paths: list[Path], policies: list[str]) -> dict[str, dict[str, dict]]:
    """env id -> policy -> {"record": record, "angles": [...]}: the first file with a policy
    on an env wins (files are read in order)."""
    out: dict[str, dict[str, dict]] = {}
    for path in paths:
        doc = json.loads(path.read_text())
        for record in doc["records"]:
            env, policy = record["env"], record["policy"]
            if policy not in policies or policy in out.get(env, {}):
                continue
            angles = [e["angle_at_lift_deg"] for e in doc["episodes"]
                      if e["env"] == env and e["policy"] == policy
                      and e["angle_at_lift_deg"] is not None]  # fmt: skip
            out.setdefault(env, {})[policy] = {"record": record, "angles": angles}
    return out


def _interval(record: dict, key: str) -> tuple[float, float]:
    """The record's 95 % interval; the lift success's from its counts where an older record
    lacks the key."""
    if record.get(key) is not None:
        return tuple(record[key])
    if key != "success_ci95":
        raise KeyError(f"record of {record['policy']} lacks {key}")
    return binomial_ci95(record["successes"], record["episodes"])


def _short(env: str) -> str:
    return env.split("/")[-1]


def plot_success(data: dict[str, dict[str, dict]], policies: list[str], path: Path) -> None:
    fig = Figure(figsize=(4.2 * len(data), 3.4), layout="constrained")
    for ax, (env, by_policy) in zip(fig.subplots(1, len(data), squeeze=False)[0], data.items(),
                                    strict=True):  # fmt: skip
        names = [p for p in policies if p in by_policy]
        x = np.arange(len(names))
        for offset, (rate, ci, label) in zip((-0.18, 0.18), (
                ("success_rate", "success_ci95", "lift"),
                ("disturbance_success_rate", "disturbance_ci95", "after the shake")),
                strict=True):  # fmt: skip
            recs = [by_policy[p]["record"] for p in names]
            if any(r.get(rate) is None for r in recs):
                continue
            y = np.array([100 * r[rate] for r in recs])
            intervals = np.array([_interval(r, ci) for r in recs])
            lo, hi = 100 * intervals[:, 0], 100 * intervals[:, 1]
            ax.bar(x + offset, y, 0.34, label=label, yerr=[y - lo, hi - y], capsize=3)
        ax.set_xticks(x, names, rotation=20)
        episodes = {by_policy[p]["record"]["episodes"] for p in names}
        ax.set(ylim=(0, 105), ylabel="success [%]",
               title=f"{_short(env)}, {'/'.join(map(str, sorted(episodes)))} episodes")
        ax.grid(axis="y", alpha=0.3)
        ax.legend(loc="lower left", fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def plot_angles(data: dict[str, dict[str, dict]], policies: list[str], path: Path) -> None:
    fig = Figure(figsize=(4.2 * len(data), 3.4), layout="constrained")
    for ax, (env, by_policy) in zip(fig.subplots(1, len(data), squeeze=False)[0], data.items(),
                                    strict=True):  # fmt: skip
        names = [p for p in policies if p in by_policy]
        ax.boxplot([by_policy[p]["angles"] for p in names], tick_labels=names)
        ax.tick_params(axis="x", rotation=20)
        ax.set(ylabel="true mean angle at lift [deg]", title=_short(env))
        ax.grid(axis="y", alpha=0.3)
    fig.savefig(path, dpi=110)


def plot_rounds(run: dict, path: Path) -> None:
    rounds = [r for r in run["rounds"] if "learner_on_next_seeds" in r]
    if not rounds:
        raise SystemExit("--model: the JSON has no DAgger rounds")
    r = [row["round"] for row in rounds]
    seen = [row["learner_on_next_seeds"] for row in rounds]
    fig = Figure(figsize=(7.5, 3.0), layout="constrained")
    ax_s, ax_a = fig.subplots(1, 2)
    ax_s.plot(r, [100 * s["success_rate"] for s in seen], "o-")
    ax_s.set(xlabel="round (0: plain BC)", ylabel="lift success [%]", ylim=(-3, 103))
    ax_a.plot(r, [s["angle_at_lift_deg_median"] or np.nan for s in seen], "o-")
    ax_a.set(xlabel="round (0: plain BC)", ylabel="median angle at lift [deg]")
    for ax in (ax_s, ax_a):
        ax.set_xticks(r)
        ax.grid(alpha=0.3)
    n = seen[0]["episodes"]
    fig.suptitle(f"each round's model on the next {n} relabelling seeds ({run['env_id']})",
                 fontsize=9)  # fmt: skip
    fig.savefig(path, dpi=110)


def table(paths: list[Path], policies: list[str], seeds: range | None) -> str:
    """Markdown rows per env and policy from the files' episodes (on ``seeds`` only, if
    given): lift success and success after the shake with exact 95 % intervals, the median
    (IQR) angle at lift, and how the episodes ended."""
    episodes: dict[tuple[str, str], list[dict]] = {}
    for path in paths:
        for e in json.loads(path.read_text())["episodes"]:
            key = (e["env"], e["policy"])
            if e["policy"] in policies and (seeds is None or e["seed"] in seeds):
                episodes.setdefault(key, []).append(e)
    lines = ["| env | policy | seeds | lift success (95 % interval) | after the shake (95 % "
             "interval) | angle at lift, median (IQR) [deg] | held / dropped / time limit / "
             "knocked away | lifts without both fingertips touching |",
             "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for (env, policy), eps in sorted(episodes.items(), key=lambda kv: (
            kv[0][0], policies.index(kv[0][1]))):  # fmt: skip
        eps = list({e["seed"]: e for e in eps}.values())  # the first file's episode per seed
        n, held = len(eps), sum(e["is_success"] for e in eps)
        survived = [e.get("disturbance_survived") for e in eps]
        angles = [e["angle_at_lift_deg"] for e in eps if e["angle_at_lift_deg"] is not None]
        ends = [sum(e["outcome"] == o for e in eps) for o in ("time limit", "knocked away")]
        lifted = sum(e["outcome"] == "lift test" for e in eps)
        blind = sum(e["lifted"] and e["angle_at_lift_deg"] is None for e in eps)
        shake = "-"
        if any(s is not None for s in survived):
            k = sum(bool(s) for s in survived)
            shake = f"{100 * k / n:.0f} % ({_pct(binomial_ci95(k, n))})"
        angle = f"{median(angles):.1f} ({iqr(angles):.1f})" if angles else "-"
        seeds_text = f"{min(e['seed'] for e in eps)}-{max(e['seed'] for e in eps)}"
        lines.append(f"| {_short(env)} | {policy} | {seeds_text} | {100 * held / n:.0f} % "
                     f"({_pct(binomial_ci95(held, n))}) | {shake} | {angle} | {held} / "
                     f"{lifted - held} / {ends[0]} / {ends[1]} | {blind} |")  # fmt: skip
    return "\n".join(lines)


def _pct(interval: tuple[float, float]) -> str:
    return f"{100 * interval[0]:.1f}-{100 * interval[1]:.1f}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bench", type=Path, nargs="+", required=True)
    parser.add_argument("--policies", required=True, help="comma-separated, in plot order")
    parser.add_argument("--model", type=Path, help="a reflex-train-bc JSON with DAgger rounds")
    parser.add_argument("--out", type=Path, default=Path("docs/figures"))
    parser.add_argument("--table", metavar="FIRST-LAST", nargs="?", const="",
                        help="print Markdown rows from the episodes (of seeds FIRST-LAST)")
    args = parser.parse_args(argv)
    policies = [p.strip() for p in args.policies.split(",") if p.strip()]
    if args.table is not None:
        first, _, last = args.table.partition("-")
        seeds = range(int(first), int(last) + 1) if args.table else None
        print(table(args.bench, policies, seeds))
        return 0
    data = load(args.bench, policies)
    plot_success(data, policies, args.out / "bc_success.png")
    plot_angles(data, policies, args.out / "bc_angle_at_lift.png")
    written = ["bc_success.png", "bc_angle_at_lift.png"]
    if args.model:
        plot_rounds(json.loads(args.model.read_text()), args.out / "bc_dagger_rounds.png")
        written.append("bc_dagger_rounds.png")
    print(f"figures in {args.out}: {', '.join(written)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
