#!/usr/bin/env python
"""Figures and table of the behaviour-cloning comparison, from benchmark JSON episodes.

``--bench`` takes ``scripts/benchmark.py --json`` files; their ``episodes`` (the first file's
episode wins a seed given twice), optionally of ``--seeds FIRST-LAST,...`` only, give per env id and
policy (``--policies``, in that order) the lift success and the success after the shake with
exact 95 % intervals, the angle at lift and how the episodes ended:

    OUT/bc_success.png          lift success and success after the shake (where one ran), one
                                panel per env id, exact 95 % intervals as error bars
    OUT/bc_angle_at_lift.png    the true mean angle at the lift request, one box per policy
                                (episodes that asked for the lift with both fingertips touching)

``--table`` prints the Markdown table instead.

    python scripts/plot_bc.py --bench docs/data/bc_grasp_default.json \\
        docs/data/bc_reference_default.json --policies vanilla,cfgd,ppo_grasp,bc_grasp \\
        --seeds 1000-1049,10000-10049 --out docs/figures
"""

from __future__ import annotations

import argparse
from collections.abc import Container
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from reflex_envs.benchmarking.summary import binomial_ci95, iqr, json_episodes, median
from reflex_envs.cli import SEED_RANGES, seed_ranges


@dataclass(frozen=True)
class Row:
    """One policy on one env id over its episodes."""

    env: str
    policy: str
    episodes: list[dict]

    @property
    def n(self) -> int:
        return len(self.episodes)

    def count(self, outcome: str) -> int:
        return sum(e["outcome"] == outcome for e in self.episodes)

    @property
    def held(self) -> int:
        return sum(bool(e["is_success"]) for e in self.episodes)

    @property
    def survived(self) -> int | None:
        """Episodes still held after the disturbance; None without one."""
        flags = [e.get("disturbance_survived") for e in self.episodes]
        return None if all(f is None for f in flags) else sum(bool(f) for f in flags)

    @property
    def angles(self) -> list[float]:
        return [e["angle_at_lift_deg"] for e in self.episodes
                if e["angle_at_lift_deg"] is not None]  # fmt: skip

    @property
    def blind_lifts(self) -> int:
        """Lift requests without both fingertips truly touching (no angle at lift)."""
        return sum(bool(e["lifted"]) and e["angle_at_lift_deg"] is None for e in self.episodes)


def rows(paths: list[Path], policies: list[str], seeds: Container[int] | None) -> list[Row]:
    """Per env id (in first-seen order) and policy (in ``policies`` order)."""
    found: dict[tuple[str, str], dict[int, dict]] = {}
    for e in json_episodes(paths, seeds):
        if e["policy"] in policies:
            found.setdefault((e["env"], e["policy"]), {}).setdefault(e["seed"], e)
    envs = list(dict.fromkeys(env for env, _ in found))
    return [Row(env, p, sorted(found[env, p].values(), key=lambda e: e["seed"]))
            for env in envs for p in policies if (env, p) in found]  # fmt: skip


def _rate(k: int, n: int) -> str:
    low, high = binomial_ci95(k, n)
    return f"{100 * k / n:.0f} % ({100 * low:.1f}-{100 * high:.1f})"


def table(all_rows: list[Row]) -> str:
    lines = ["| env | policy | seeds | lift success (95 % interval) | after the shake (95 % "
             "interval) | angle at lift, median (IQR) [deg] | held / dropped / time limit / "
             "knocked away | lifts without both fingertips touching |",
             "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in all_rows:
        shake = "-" if r.survived is None else _rate(r.survived, r.n)
        angle = f"{median(r.angles):.1f} ({iqr(r.angles):.1f})" if r.angles else "-"
        seeds = f"{r.episodes[0]['seed']}-{r.episodes[-1]['seed']}"
        ends = f"{r.held} / {r.count('lift test') - r.held} / {r.count('time limit')} / " \
               f"{r.count('knocked away')}"  # fmt: skip
        lines.append(f"| {r.env.split('/')[-1]} | {r.policy} | {seeds} | {_rate(r.held, r.n)} | "
                     f"{shake} | {angle} | {ends} | {r.blind_lifts} |")  # fmt: skip
    return "\n".join(lines)


def _panels(all_rows: list[Row]) -> tuple[Figure, dict[str, object], dict[str, list[Row]]]:
    by_env: dict[str, list[Row]] = {}
    for r in all_rows:
        by_env.setdefault(r.env, []).append(r)
    fig = Figure(figsize=(4.4 * len(by_env), 3.5), layout="constrained")
    axes = dict(zip(by_env, fig.subplots(1, len(by_env), squeeze=False)[0], strict=True))
    return fig, axes, by_env


def plot_success(all_rows: list[Row], path: Path) -> None:
    fig, axes, by_env = _panels(all_rows)
    for env, env_rows in by_env.items():
        ax, x = axes[env], np.arange(len(env_rows))
        measures = [("lift", [r.held for r in env_rows])]
        if all(r.survived is not None for r in env_rows):
            measures.append(("after the shake", [r.survived for r in env_rows]))
        width = 0.8 / len(measures)
        for i, (label, counts) in enumerate(measures):
            n = [r.n for r in env_rows]
            y = np.array([100 * k / m for k, m in zip(counts, n, strict=True)])
            ci = 100 * np.array([binomial_ci95(k, m) for k, m in zip(counts, n, strict=True)])
            ax.bar(x + (i - (len(measures) - 1) / 2) * width, y, width, label=label,
                   yerr=[y - ci[:, 0], ci[:, 1] - y], capsize=3)  # fmt: skip
        ax.set_xticks(x, [r.policy for r in env_rows], rotation=20)
        seeds = f"{env_rows[0].episodes[0]['seed']}-{env_rows[0].episodes[-1]['seed']}"
        ax.set(ylim=(0, 105), ylabel="success [%]", title=f"{env.split('/')[-1]}, seeds {seeds}")
        ax.grid(axis="y", alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def plot_angles(all_rows: list[Row], path: Path) -> None:
    fig, axes, by_env = _panels(all_rows)
    for env, env_rows in by_env.items():
        ax = axes[env]
        ax.boxplot([r.angles or [np.nan] for r in env_rows],
                   tick_labels=[f"{r.policy}\n({len(r.angles)})" for r in env_rows])  # fmt: skip
        ax.tick_params(axis="x", labelsize=8)
        ax.set(ylabel="true mean angle at lift [deg]", title=env.split("/")[-1])
        ax.grid(axis="y", alpha=0.3)
    fig.savefig(path, dpi=110)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bench", type=Path, nargs="+", required=True)
    parser.add_argument("--policies", required=True, help="comma-separated, in plot order")
    parser.add_argument("--seeds", type=seed_ranges, metavar=SEED_RANGES,
                        help="only these seeds (each range inclusive)")  # fmt: skip
    parser.add_argument("--table", action="store_true", help="print the Markdown table only")
    parser.add_argument("--out", type=Path, default=Path("docs/figures"))
    args = parser.parse_args(argv)
    policies = [p.strip() for p in args.policies.split(",") if p.strip()]
    found = rows(args.bench, policies, args.seeds)
    if not found:
        parser.error("no episodes of these policies (and seeds) in the files")
    if args.table:
        print(table(found))
        return 0
    plot_success(found, args.out / "bc_success.png")
    plot_angles(found, args.out / "bc_angle_at_lift.png")
    print(f"figures in {args.out}: bc_success.png, bc_angle_at_lift.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
