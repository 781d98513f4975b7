#!/usr/bin/env python
"""Two hands on the same seeds: success per policy and hand, and the paired difference.

Reads the per-episode ``episodes`` of ``scripts/benchmark.py --json`` files and, for each
policy, pairs the episodes of env A with those of env B that share a seed (the same object,
pose and pre-grasp draw where both envs draw them alike). Prints a Markdown table: per policy
and env the episodes, lift success and success after the disturbance, each with its exact
95 % interval; then per policy the paired episodes, how many only A or only B survived, and the
exact two-sided McNemar p-value (a binomial test on those discordant pairs); ``--versus POLICY``
pairs every policy with POLICY on each env the same way; ``--seeds FIRST-LAST,...`` keeps only
those seeds (e.g. the seeds both runs share). ``--out`` draws the rates with their
intervals as bars, one group per policy.

    python scripts/compare_hands.py docs/data/benchmark_grasp3f_slippery.json \\
        docs/data/benchmark_slippery.json --a ReflexEnvs/GraspSlippery-v0 \\
        --b ReflexEnvs/Grasp3FSlippery-v0 --out docs/figures/grasp3f_slippery.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from scipy.stats import binomtest

from reflex_envs.benchmarking.summary import binomial_ci95, json_episodes
from reflex_envs.cli import SEED_RANGES, seed_ranges

POLICY_ORDER = ("vanilla", "pgd", "cfgd")
"""Policies in table and figure order (others follow in their first order)."""


def survived(episode: dict) -> bool:
    """Success after the disturbance where one ran, else lift success."""
    after = episode.get("disturbance_survived")
    return bool(episode["is_success"] if after is None else after)


def short(policy: str) -> str:
    """A policy spec without its module (``pkg.mod:attr`` -> ``attr``)."""
    return policy.rsplit(":", 1)[-1]


def rate_ci(successes: int, trials: int) -> tuple[float, float, float]:
    """Rate and exact (Clopper-Pearson) 95 % interval."""
    low, high = binomial_ci95(successes, trials)
    return successes / trials, low, high


def policies_of(episodes: list[dict]) -> list[str]:
    names = list(dict.fromkeys(e["policy"] for e in episodes))
    rank = {p: i for i, p in enumerate(POLICY_ORDER)}
    return sorted(names, key=lambda p: (rank.get(p, len(rank)), names.index(p)))


def by_seed(episodes: list[dict], policy: str, env: str) -> dict[int, dict]:
    return {e["seed"]: e for e in episodes if e["policy"] == policy and e["env"] == env}


def paired_row(label: str, a: dict[int, dict], b: dict[int, dict]) -> str | None:
    """``| label | pairs | both | only A | only B | neither | p |`` on the seeds both have
    (None without any), p the exact two-sided McNemar p-value."""
    seeds = sorted(set(a) & set(b))
    if not seeds:
        return None
    x = np.array([survived(a[s]) for s in seeds])
    y = np.array([survived(b[s]) for s in seeds])
    only_a, only_b = int((x & ~y).sum()), int((~x & y).sum())
    p = binomtest(only_a, only_a + only_b).pvalue if only_a + only_b else 1.0
    return (f"| {label} | {len(seeds)} | {int((x & y).sum())} | {only_a} | {only_b} "
            f"| {int((~x & ~y).sum())} | {p:.3g} |")  # fmt: skip


PAIRED_HEADER = ("| {what} | paired seeds | both survived | only A | only B | neither "
                 "| McNemar p (exact) |\n|---|---|---|---|---|---|---|")  # fmt: skip


def _percent(rate: float, low: float, high: float) -> str:
    return f"{100 * rate:.0f} % ({100 * low:.1f}-{100 * high:.1f})"


def table(episodes: list[dict], envs: tuple[str, str]) -> tuple[str, dict]:
    """Markdown tables and, per (policy, env), (lift, after) as (rate, low, high)."""
    rows = ["| policy | env | episodes | lift success (95 % interval) "
            "| after the disturbance (95 % interval) |", "|---|---|---|---|---|"]  # fmt: skip
    paired = [PAIRED_HEADER.format(what="policy")]
    rates: dict[tuple[str, str], tuple] = {}
    for policy in policies_of(episodes):
        runs = {env: by_seed(episodes, policy, env) for env in envs}
        for env, run in runs.items():
            if not run:
                continue
            n = len(run)
            lift = rate_ci(sum(bool(e["is_success"]) for e in run.values()), n)
            after = rate_ci(sum(survived(e) for e in run.values()), n)
            rates[policy, env] = (lift, after)
            rows.append(f"| {short(policy)} | {env} | {n} | {_percent(*lift)} "
                        f"| {_percent(*after)} |")  # fmt: skip
        row = paired_row(short(policy), runs[envs[0]], runs[envs[1]])
        if row is not None:
            paired.append(row)
    return "\n".join(rows) + "\n\nA = " + envs[0] + ", B = " + envs[1] + "\n\n" + (
        "\n".join(paired)
    ), rates


def versus_table(episodes: list[dict], envs: tuple[str, str], baseline: str) -> str:
    """Per env, each policy (A) against ``baseline`` (B) on the seeds both ran."""
    rows = [PAIRED_HEADER.format(what="env: policy (A) vs " + baseline + " (B)")]
    for env in dict.fromkeys(envs):
        base = by_seed(episodes, baseline, env)
        for policy in policies_of(episodes):
            if policy != baseline:
                row = paired_row(f"{env}: {short(policy)}", by_seed(episodes, policy, env), base)
                rows += [row] if row is not None else []
    return "\n".join(rows)


def plot(rates: dict, envs: tuple[str, str], labels: tuple[str, str], path: Path, title: str):
    from matplotlib.figure import Figure

    policies = list(dict.fromkeys(p for p, _ in rates))
    fig = Figure(figsize=(7.5, 3.6), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    width = 0.38
    for m, (ax, measure) in enumerate(zip(axes, ("lift", "after the disturbance"), strict=True)):
        for k, (env, label) in enumerate(zip(envs, labels, strict=True)):
            x = np.arange(len(policies)) + (k - 0.5) * width
            values = [rates.get((p, env)) for p in policies]
            y = np.array([v[m][0] if v else np.nan for v in values])
            low = np.array([v[m][1] if v else np.nan for v in values])
            high = np.array([v[m][2] if v else np.nan for v in values])
            ax.bar(x, 100 * y, width, label=label, color=f"C{k}", alpha=0.8)
            ax.errorbar(x, 100 * y, yerr=100 * np.stack([y - low, high - y]), fmt="none",
                        ecolor="k", capsize=3)  # fmt: skip
        ax.set_xticks(np.arange(len(policies)), [short(p) for p in policies], rotation=20,
                      fontsize=8)  # fmt: skip
        ax.set_title(f"success: {measure}", fontsize=9)
        ax.set_ylim(0, 105)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("success [%] (95 % interval)")
    axes[1].legend(fontsize=8, loc="lower right")
    if title:
        fig.suptitle(title, fontsize=9)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("json", nargs="+", type=Path, help="benchmark JSON files")
    parser.add_argument("--a", required=True, help="env id of hand A")
    parser.add_argument("--b", required=True, help="env id of hand B")
    parser.add_argument("--labels", default="two fingers,three fingers",
                        help="legend names of A and B, comma-separated")  # fmt: skip
    parser.add_argument("--versus", metavar="POLICY",
                        help="also pair each policy with POLICY on every env's seeds")  # fmt: skip
    parser.add_argument("--seeds", type=seed_ranges, metavar=SEED_RANGES,
                        help="only episodes of these seeds (each range inclusive)")  # fmt: skip
    parser.add_argument("--out", type=Path, help="PNG to write (optional)")
    parser.add_argument("--title", default="", help="figure title (e.g. the regime)")
    args = parser.parse_args(argv)
    episodes = json_episodes(args.json, args.seeds)
    envs = (args.a, args.b)
    missing = [env for env in envs if not any(e["env"] == env for e in episodes)]
    if missing:
        parser.error(f"no episodes of {missing} in {[str(p) for p in args.json]}")
    text, rates = table(episodes, envs)
    print(text)
    if args.versus:
        print("\n" + versus_table(episodes, envs, args.versus))
    if args.out:
        labels = tuple(args.labels.split(","))
        if len(labels) != 2:
            parser.error(f"--labels needs two names, got {args.labels!r}")
        plot(rates, envs, labels, args.out, args.title)
        print(f"figure in {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
