"""The final evaluation of a training run: the learned policy and baselines on the raw env.

Every episode runs through :func:`reflex_envs.evaluation.run_episode`, the loop the benchmark
runs, and every policy, the learned one included, is a benchmark policy spec
(:func:`reflex_envs.benchmarking.resolve_policy`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

from reflex_envs.benchmarking import PolicySpecError, named_policies, resolve_policy
from reflex_envs.evaluation import Policy, run_episode
from reflex_envs.learned import LearnedPolicy


def baseline(env_id: str, spec: str) -> Policy:
    """``spec`` as a policy for ``env_id``: the registered name ``<env name>_<spec>`` (lower
    case; ``antipodal_cfgd`` on ReflexEnvs/Antipodal-v0) if there is one, else ``spec`` itself,
    anything the benchmark takes."""
    variant = f"{gym.spec(env_id).name.lower()}_{spec}"
    return resolve_policy(variant if variant in named_policies() else spec)


def load_model(spec: str) -> LearnedPolicy:
    """The learned policy ``spec`` names (a registered model name or ``PATH.zip`` with its
    ``PATH.json``); ValueError for anything else."""
    try:
        policy = resolve_policy(spec)
    except PolicySpecError as exc:
        raise ValueError(str(exc)) from exc
    if not isinstance(policy, LearnedPolicy):
        raise ValueError(f"{spec!r} is not a learned model with its training run (PATH.json)")
    return policy


def evaluate(
    policy: Policy, env_id: str, env_kwargs: dict, seeds: list[int], label: str, progress: bool
) -> dict[str, Any]:
    """Success rate, median steps of the successful episodes and mean return on ``seeds``."""
    env = gym.make(env_id, **env_kwargs)
    bar = tqdm(seeds, desc=label, leave=False, disable=not progress)
    episodes = [run_episode(env, policy, seed) for seed in bar]
    env.close()
    success = [e.is_success for e in episodes]
    steps = [e.steps for e in episodes if e.is_success]
    return {
        "episodes": len(seeds),
        "first_seed": seeds[0],
        "success_rate": float(np.mean(success)),
        "median_steps_success": float(np.median(steps)) if steps else None,
        "mean_return": float(np.mean([e.episode_return for e in episodes])),
    }


def format_results(results: dict[str, dict[str, Any]]) -> str:
    """The final evaluation as a text table, one row per policy."""
    lines = [f"{'policy':>12} | success | median steps (successes) | mean return"]
    for name, r in results.items():
        med = "-" if r["median_steps_success"] is None else f"{r['median_steps_success']:.0f}"
        lines.append(
            f"{name:>12} | {100 * r['success_rate']:6.1f}% | {med:>24} | {r['mean_return']:.3f}"
        )
    return "\n".join(lines)


def plot_curve(run: dict[str, Any], path: Path) -> None:
    """Success rate and mean return against training steps, side by side (``plots`` extra)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter

    curve = run["eval_curve"]
    t = [row["timesteps"] for row in curve]
    fig, (ax_s, ax_r) = plt.subplots(1, 2, figsize=(9, 3.2), constrained_layout=True)
    ax_s.plot(t, [100 * row["success_rate"] for row in curve], "o-")
    ax_s.set(xlabel="training steps", ylabel="success [%]", ylim=(-3, 103))
    ret = np.array([row["mean_return"] for row in curve])
    std = np.array([row["std_return"] for row in curve])
    ax_r.plot(t, ret, "o-")
    ax_r.fill_between(t, ret - std, ret + std, alpha=0.25)
    ax_r.set(xlabel="training steps", ylabel="mean return (raw env)")
    for ax in (ax_s, ax_r):
        ax.grid(alpha=0.3)
        ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x / 1e3:g}k"))
    fig.suptitle(f"{run['algo'].upper()} on {run['env_id']}", fontsize=10)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
