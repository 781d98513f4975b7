"""Benchmark policies on the Grasp envs: episodes, statistics, JSON and tables.

Episodes run on a backend (:mod:`reflex_envs.benchmarking.backends`: this process, a local
process pool or Ray tasks) through :func:`run_jobs`.

The figures (:mod:`reflex_envs.benchmarking.figures`) and rendered frames and videos
(:mod:`reflex_envs.benchmarking.frames`) need the ``plots`` extra and are imported on their own.
"""

from reflex_envs.benchmarking.episodes import (
    OUTCOMES,
    AngleTrace,
    EpisodeJob,
    EpisodeRecord,
    PolicySource,
    benchmark_jobs,
    episode_env_kwargs,
    make_policy,
    run_job,
    sweep_jobs,
)
from reflex_envs.benchmarking.policy_specs import (
    POLICY_REGISTRY,
    PolicySpecError,
    named_policies,
    register_policy,
    resolve_policy,
    valid_specs,
)
from reflex_envs.benchmarking.runner import Interrupted, run_benchmark, run_jobs
from reflex_envs.benchmarking.summary import (
    ALL_FAMILIES,
    Summary,
    format_outcomes,
    format_table,
    iqr,
    median,
    results_json,
    summarize,
)

__all__ = [
    "ALL_FAMILIES",
    "OUTCOMES",
    "POLICY_REGISTRY",
    "AngleTrace",
    "EpisodeJob",
    "EpisodeRecord",
    "Interrupted",
    "PolicySource",
    "PolicySpecError",
    "Summary",
    "benchmark_jobs",
    "episode_env_kwargs",
    "format_outcomes",
    "format_table",
    "iqr",
    "make_policy",
    "median",
    "named_policies",
    "register_policy",
    "resolve_policy",
    "results_json",
    "run_benchmark",
    "run_job",
    "run_jobs",
    "summarize",
    "sweep_jobs",
    "valid_specs",
]
