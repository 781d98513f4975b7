"""Reproduce Table I of the paper: PGD vs CFGD antipodal convergence on analytic surfaces.

Each trial draws a random surface and two random contact points from one seed (trial k uses
seed ``--seed + k``); PGD and CFGD start from the very same surface and points. A trial converges
when ReflexEnvs/Antipodal-v0 terminates (f = phi_1 + phi_2 below its tolerance) before the time
limit. ``--plots DIR`` also draws the Fig. 6-like trajectories and, if one is found, a Fig. 7-like
CFGD failure.

``--contacts 2,3,4`` prints one table per number of contacts m; for m >= 3 only non-degenerate
convergence counts, the m-contact variants of CFGD run beside the direct generalisation, and every
episode's outcome is classified (:mod:`reflex_envs.jobs.table1_contacts`).

    reflex-table1                      # 100 trials per shape
    reflex-table1 --trials 20 --json results/table1.json --plots docs/figures
    reflex-table1 --contacts 2,3,4 --workers 2 --json results/table1_contacts.json
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from reflex_envs.cli import check_extra, check_output
from reflex_envs.envs.antipodal import MAX_CONTACTS
from reflex_envs.evaluation import EpisodeResult
from reflex_envs.jobs import table1_contacts
from reflex_envs.jobs.table1_plots import draw_episode, f_deg

SHAPES = ("ellipsoid", "superquadric", "torus")
METHODS = ("pgd", "cfgd")
PAPER = {"pgd": (1, 12, 2), "cfgd": (100, 99, 99)}  # Table I of the paper [%]


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=100, help="random initialisations per shape")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first trial")
    parser.add_argument("--shapes", default=",".join(SHAPES), help="comma-separated families")
    parser.add_argument(
        "--methods",
        help="comma-separated subset of pgd,cfgd and (m >= 3) "
        f"{','.join(table1_contacts.VARIANTS)}; default all (for m = 2 the variants are CFGD "
        "exactly and are not run)",
    )
    parser.add_argument(
        "--contacts",
        default="2",
        help=f"comma-separated numbers of contacts m, each in 2-{MAX_CONTACTS}",
    )
    parser.add_argument(
        "--outcomes",
        type=Path,
        help="with m >= 3: write {m: {shape: {method: {outcome: count, median_gap: {...}}}}}",
    )
    parser.add_argument("--workers", type=int, default=1, help="parallel worker processes")
    parser.add_argument(
        "--json",
        type=Path,
        help="write {shape: {method: rate}} here ({m: {shape: {method: rate}}} with --contacts)",
    )
    parser.add_argument("--plots", type=Path, help="write Fig. 6 / Fig. 7-like figures here")
    args = parser.parse_args(argv)
    args.shapes = tuple(s.strip() for s in args.shapes.split(",") if s.strip())
    unknown = set(args.shapes) - set(SHAPES)
    if unknown:
        parser.error(f"unknown shapes {sorted(unknown)}; valid: {', '.join(SHAPES)}")
    every = (*METHODS, *table1_contacts.VARIANTS)
    text = args.methods if args.methods is not None else ",".join(every)
    args.methods = tuple(m.strip() for m in text.split(",") if m.strip())
    if not args.methods or set(args.methods) - set(every):
        parser.error(f"--methods takes a subset of {', '.join(every)}, got {args.methods}")
    args.contacts = _parse_contacts(parser, args.contacts)
    if 2 in args.contacts and not set(args.methods) & set(METHODS):
        parser.error(f"--contacts 2 needs pgd or cfgd in --methods, got {args.methods}")
    if args.trials < 1:
        parser.error("--trials must be at least 1")
    check_output(parser, "--json", args.json)
    check_output(parser, "--outcomes", args.outcomes)
    if args.outcomes and args.contacts == (2,):
        parser.error("--outcomes needs --contacts with some m >= 3")
    check_output(parser, "--plots", args.plots, directory=True)
    if args.plots:
        check_extra(parser, "plots", "matplotlib", purpose="--plots")
    return args


def _parse_contacts(parser: argparse.ArgumentParser, text: str) -> tuple[int, ...]:
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items or not all(t.isdigit() and 2 <= int(t) <= MAX_CONTACTS for t in items):
        parser.error(
            f"--contacts takes integers in 2-{MAX_CONTACTS}, comma-separated, got {text!r}"
        )
    if len(set(items)) != len(items):
        parser.error(f"--contacts lists a number twice: {text!r}")
    return tuple(int(t) for t in items)


def convergence(
    shapes: tuple[str, ...], methods: tuple[str, ...], seeds: list[int], workers: int
) -> dict[str, dict[str, list[bool]]]:
    """Success of every (shape, method, seed) with two contacts (the m-contact outcomes of
    :mod:`~reflex_envs.jobs.table1_contacts`: "converged" is the env's success)."""
    classes, _ = table1_contacts.contact_outcomes(2, shapes, methods, seeds, workers)
    return {s: {m: [o == "converged" for o in runs] for m, runs in per.items()}
            for s, per in classes.items()}  # fmt: skip


def run_trial(shape: str, method: str, seed: int) -> EpisodeResult:
    """One recorded two-contact episode of ``method`` on a ``shape`` drawn from ``seed``."""
    return table1_contacts.run_contact_trial(shape, method, 2, seed, record=True)


def print_table(rates: dict[str, dict[str, float]], trials: int) -> None:
    """The Table I grid, measured rows first, then the paper's."""
    shapes = list(rates)
    column = {s: i for i, s in enumerate(SHAPES)}
    rows = [(m.upper(), [100 * rates[s][m] for s in shapes]) for m in rates[shapes[0]]]
    rows += [(f"{m.upper()} (paper)", [PAPER[m][column[s]] for s in shapes]) for m in METHODS]
    print(f"\nConvergence rates (%) of PGD and CFGD over {trials} random initialisations")
    print(" " * 14 + "".join(s.capitalize().rjust(14) for s in shapes))
    for name, values in rows:
        print(name.ljust(14) + "".join(f"{_percent(v)} %".rjust(14) for v in values))


def _percent(value: float) -> str:
    """Whole percentages as integers (like the paper), others to two decimals (99.95, not 100)."""
    return f"{value:.0f}" if value == round(value) else f"{value:.2f}".rstrip("0")


def plot_figures(outcomes: dict[str, dict[str, list[bool]]], seeds: list[int], out: Path) -> None:
    """Fig. 6: PGD and CFGD on each shape's first trial where PGD stalls; Fig. 7: a CFGD failure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    shapes = list(outcomes)
    if set(METHODS) <= set(outcomes[shapes[0]]):
        _plot_fig6(plt, outcomes, seeds, out)
    if "cfgd" in outcomes[shapes[0]]:
        _plot_fig7(plt, outcomes, seeds, out)


def _plot_fig6(
    plt, outcomes: dict[str, dict[str, list[bool]]], seeds: list[int], out: Path
) -> None:
    shapes = list(outcomes)
    fig = plt.figure(figsize=(4.2 * len(shapes), 8.4))
    for col, shape in enumerate(shapes):
        pgd, cfgd = outcomes[shape]["pgd"], outcomes[shape]["cfgd"]
        pick = next((k for k in range(len(seeds)) if cfgd[k] and not pgd[k]), 0)
        for row, method in enumerate(METHODS):
            ax = fig.add_subplot(2, len(shapes), row * len(shapes) + col + 1, projection="3d")
            result = run_trial(shape, method, seeds[pick])
            draw_episode(ax, shape, seeds[pick], result)
            ax.set_title(
                f"{method.upper()} on the {shape} (seed {seeds[pick]})\n"
                f"f: {f_deg(result, 0):.0f}° → {f_deg(result, -1):.1f}° in {result.steps} steps",
                fontsize=9,
            )
    fig.suptitle("Contact trajectories (blue: finger 1, orange: finger 2); green = antipodal")
    fig.tight_layout()
    fig.savefig(out / "fig6_pgd_vs_cfgd.png", dpi=110)
    plt.close(fig)
    print(f"wrote {out / 'fig6_pgd_vs_cfgd.png'}")


def _plot_fig7(
    plt, outcomes: dict[str, dict[str, list[bool]]], seeds: list[int], out: Path
) -> None:
    """The CFGD run that ended farthest from antipodal, if any run failed."""
    failures = [
        (s, seeds[k]) for s in outcomes for k, ok in enumerate(outcomes[s]["cfgd"]) if not ok
    ]
    print(f"{len(failures)} CFGD runs did not converge: {failures[:10]}")
    if not failures:
        return
    runs = [
        (shape, seed, run_trial(shape, "cfgd", seed)) for shape, seed in failures[:10]
    ]
    shape, seed, result = max(runs, key=lambda run: run[2].final_info["f"])
    fig = plt.figure(figsize=(5, 5))
    ax = fig.add_subplot(projection="3d")
    draw_episode(ax, shape, seed, result)
    phi = result.final_info["grasp_angle_deg"]
    ax.set_title(
        f"CFGD non-convergence on the {shape} (seed {seed})\n"
        f"after {result.steps} steps: phi = {phi[0]:.1f}°, {phi[1]:.1f}°",
        fontsize=9,
    )
    fig.savefig(out / "fig7_cfgd_failure.png", dpi=110)
    plt.close(fig)
    print(f"wrote {out / 'fig7_cfgd_failure.png'}")


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    seeds = [args.seed + k for k in range(args.trials)]
    tables: dict[str, dict[str, dict[str, float]]] = {}
    counts: dict[str, dict[str, dict[str, dict[str, int]]]] = {}
    for m in args.contacts:
        start = time.perf_counter()
        if m == 2:
            methods = tuple(x for x in args.methods if x in METHODS)
            outcomes = convergence(args.shapes, methods, seeds, args.workers)
            rates = {s: {x: float(np.mean(outcomes[s][x])) for x in methods} for s in args.shapes}
            print_table(rates, args.trials)
        else:
            classes, gaps = table1_contacts.contact_outcomes(
                m, args.shapes, args.methods, seeds, args.workers
            )
            rates = table1_contacts.rates_of(classes)
            counts[str(m)] = table1_contacts.outcome_counts(classes, gaps)
            table1_contacts.print_contact_table(m, classes)
        print(f"({time.perf_counter() - start:.1f} s)")
        tables[str(m)] = rates
        if args.plots and m == 2:
            plot_figures(outcomes, seeds, args.plots)
        elif args.plots:
            table1_contacts.plot_contact_figures(m, classes, seeds, args.plots)
    _write(args.json, tables["2"] if args.contacts == (2,) else tables)
    _write(args.outcomes, counts)
    return 0


def _write(path: Path | None, data: dict) -> None:
    if path:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(data, indent=2) + "\n")
        print(f"wrote {path}")


if __name__ == "__main__":
    raise SystemExit(main())
