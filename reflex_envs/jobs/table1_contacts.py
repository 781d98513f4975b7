"""Table I for m >= 3 contacts: the direct generalisation of PGD and CFGD and the m-contact
variants on ReflexEnvs/Antipodal-v0, with every non-converged episode classified.

Trial k draws its surface and its m contact points from seed k, as in the two-contact table; all
methods start from the same surface and points. Only the env's success counts as convergence: f
below the tolerance with every pair of contacts at least the separation apart
(:class:`~reflex_envs.envs.antipodal.AntipodalEnv`).
"""

from __future__ import annotations

from contextlib import closing
from pathlib import Path

import gymnasium as gym
import numpy as np
from tqdm import tqdm

from reflex_envs.benchmarking import resolve_policy
from reflex_envs.benchmarking.backends import LocalBackend
from reflex_envs.benchmarking.contact_outcomes import OUTCOMES, classify_outcome
from reflex_envs.benchmarking.summary import binomial_ci95
from reflex_envs.evaluation import EpisodeResult, Policy, run_episode

ENV_ID = "ReflexEnvs/Antipodal-v0"
VARIANTS = ("cfgd_spread", "cfgd_nullspread", "cfgd_barrier")
"""The m-contact variants of CFGD (policies/reflex/fields.py), reported beside PGD and CFGD."""
CHUNK = 10
"""Seeds per job (progress shows per chunk)."""


def contact_policy(method: str) -> Policy:
    """The Antipodal-v0 policy running ``method``: the registered ``antipodal_<method>``
    (``antipodal_pgd``, ``antipodal_cfgd`` or a variant's, e.g. ``antipodal_cfgd_barrier``)."""
    return resolve_policy(f"antipodal_{method}")


def run_contact_trial(
    shape: str, method: str, n_contacts: int, seed: int, record: bool = True
) -> EpisodeResult:
    """One episode of ``method`` with ``n_contacts`` contacts on a ``shape`` drawn from ``seed``."""
    env = gym.make(ENV_ID, shape=shape, n_contacts=n_contacts)
    try:
        return run_episode(env, contact_policy(method), seed=seed, record=record)
    finally:
        env.close()


ChunkJob = tuple[str, str, int, list[int]]
"""(shape, method, contacts, seeds) of a chunk of episodes."""


def _run_chunk(job: ChunkJob) -> list[tuple[str, float]]:
    """(outcome, closest pair distance at the end / bounding radius) for each seed."""
    shape, method, n_contacts, seeds = job
    env = gym.make(ENV_ID, shape=shape, n_contacts=n_contacts)
    policy = contact_policy(method)
    step = env.unwrapped.step_length
    out = []
    for seed in seeds:
        result = run_episode(env, policy, seed=seed, record=True)
        gap = result.final_info["min_pair_distance"] / env.unwrapped.surface.bounding_radius
        out.append((classify_outcome(result, step), gap))
    env.close()
    return out


def run_chunks(jobs: list[ChunkJob], workers: int, desc: str) -> list[list[tuple[str, float]]]:
    """:func:`_run_chunk` of every job, in their order, on the benchmark's local backend (this
    process, or ``workers`` spawned processes), with progress per chunk."""
    outcomes: dict[int, list[tuple[str, float]]] = {}
    with tqdm(total=len(jobs), unit="chunk", desc=desc) as bar:
        with closing(LocalBackend().run(jobs, workers, task=_run_chunk)) as finished:
            for index, outcome in finished:
                outcomes[index] = outcome
                bar.update()
    return [outcomes[i] for i in range(len(jobs))]


def contact_outcomes(
    n_contacts: int,
    shapes: tuple[str, ...],
    methods: tuple[str, ...],
    seeds: list[int],
    workers: int,
) -> tuple[dict[str, dict[str, list[str]]], dict[str, dict[str, list[float]]]]:
    """The outcome (one of ``OUTCOMES``) of every (shape, method, seed) with m contacts, and the
    closest pair's distance at the end over the surface's bounding radius."""
    jobs = [
        (shape, method, n_contacts, seeds[i : i + CHUNK])
        for shape in shapes
        for method in methods
        for i in range(0, len(seeds), CHUNK)
    ]
    outcomes = run_chunks(jobs, workers, desc=f"Table I, m = {n_contacts}")
    results: dict[str, dict[str, list[str]]] = {s: {m: [] for m in methods} for s in shapes}
    gaps: dict[str, dict[str, list[float]]] = {s: {m: [] for m in methods} for s in shapes}
    for (shape, method, _, _), outcome in zip(jobs, outcomes, strict=True):
        results[shape][method].extend(o for o, _ in outcome)
        gaps[shape][method].extend(g for _, g in outcome)
    return results, gaps


def rates_of(outcomes: dict[str, dict[str, list[str]]]) -> dict[str, dict[str, float]]:
    """Fraction of ``converged`` (non-degenerate) episodes per shape and method."""
    return {
        s: {m: sum(o == "converged" for o in runs) / len(runs) for m, runs in per.items()}
        for s, per in outcomes.items()
    }


def print_contact_table(n_contacts: int, outcomes: dict[str, dict[str, list[str]]]) -> None:
    """Non-degenerate convergence with 95 % intervals, then the outcome counts of each method."""
    shapes = list(outcomes)
    methods = list(outcomes[shapes[0]])
    trials = len(outcomes[shapes[0]][methods[0]])
    print(
        f"\nNon-degenerate convergence (%) with m = {n_contacts} contacts over {trials} random "
        "initialisations [95 % interval]"
    )
    print(" " * 16 + "".join(s.capitalize().rjust(20) for s in shapes))
    for method in methods:
        cells = []
        for shape in shapes:
            runs = outcomes[shape][method]
            k = sum(o == "converged" for o in runs)
            low, high = binomial_ci95(k, len(runs))
            cells.append(f"{100 * k / len(runs):.0f} % [{100 * low:.0f}-{100 * high:.0f}]")
        print(method.upper().ljust(16) + "".join(c.rjust(20) for c in cells))
    print(f"\nOutcomes with m = {n_contacts} (counts of {trials}: " + ", ".join(OUTCOMES) + ")")
    print(" " * 16 + "".join(s.capitalize().rjust(20) for s in shapes))
    for method in methods:
        cells = [
            " ".join(str(outcomes[shape][method].count(o)) for o in OUTCOMES) for shape in shapes
        ]
        print(method.upper().ljust(16) + "".join(c.rjust(20) for c in cells))


def outcome_counts(
    outcomes: dict[str, dict[str, list[str]]], gaps: dict[str, dict[str, list[float]]]
) -> dict[str, dict[str, dict]]:
    """{shape: {method: {outcome: count, ..., "median_gap": {outcome: median}}}}: the counts over
    ``OUTCOMES`` and, per outcome that occurred, the median closest-pair distance at the end over
    the bounding radius."""
    table: dict[str, dict[str, dict]] = {}
    for s, per in outcomes.items():
        table[s] = {}
        for m, runs in per.items():
            cell: dict = {o: runs.count(o) for o in OUTCOMES}
            pairs = list(zip(runs, gaps[s][m], strict=True))
            cell["median_gap"] = {
                o: round(float(np.median([g for r, g in pairs if r == o])), 4)
                for o in OUTCOMES
                if o in runs
            }
            table[s][m] = cell
    return table


def best_variant(outcomes: dict[str, dict[str, list[str]]]) -> str | None:
    """The variant with the highest mean non-degenerate convergence over the families."""
    rates = rates_of(outcomes)
    ran = [v for v in VARIANTS if v in rates[next(iter(rates))]]
    return max(ran, key=lambda v: sum(r[v] for r in rates.values())) if ran else None


def plot_contact_figures(
    n_contacts: int, outcomes: dict[str, dict[str, list[str]]], seeds: list[int], out: Path
) -> None:
    """Fig. 6 for m contacts (direct CFGD vs the best variant) and the failure cases of both."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from reflex_envs.jobs import table1_plots

    out.mkdir(parents=True, exist_ok=True)

    def run(shape: str, method: str, seed: int) -> EpisodeResult:
        return run_contact_trial(shape, method, n_contacts, seed)

    variant = best_variant(outcomes)
    if variant and "cfgd" in outcomes[next(iter(outcomes))]:
        path = table1_plots.plot_direct_vs_variant(
            plt, run, n_contacts, outcomes, variant, seeds, out
        )
        print(f"wrote {path}")
    ran = tuple(outcomes[next(iter(outcomes))])
    rows = tuple(x for x in ("cfgd", variant) if x in ran) or ran[:1]
    path = table1_plots.plot_failures(plt, run, n_contacts, outcomes, rows, seeds, out)
    print(f"wrote {path}")
