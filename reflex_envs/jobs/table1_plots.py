"""Figures of the Table I study: contact trajectories on a surface (Fig. 6 / Fig. 7 of the paper,
and their m-contact versions). Needs matplotlib (the ``plots`` extra); ``ax`` is a 3-D axis."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np

from reflex_envs.benchmarking.contact_outcomes import OUTCOMES
from reflex_envs.evaluation import EpisodeResult

ENV_ID = "ReflexEnvs/Antipodal-v0"
COLORS = ("tab:blue", "tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:olive")
"""Contact i's trajectory colour (cycled beyond six contacts)."""


def f_deg(result: EpisodeResult, index: int) -> float:
    """f = sum_i phi_i [deg] of the recorded observation ``index``."""
    return float(np.rad2deg(result.observations[index]["grasp_angle"].sum()))


def draw_episode(ax, shape: str, seed: int, result: EpisodeResult) -> None:
    """The surface of ``seed``, each contact's path (dot: start), the final contacts joined by a
    dashed line (a closed polygon for m >= 3) and the final normals (green: success)."""
    env = gym.make(ENV_ID, shape=shape).unwrapped
    env.reset(seed=seed)  # the same surface the episode ran on (drawn before the contacts)
    x, y, z = env.surface.mesh(36)
    ax.plot_surface(x, y, z, color="0.85", alpha=0.25, linewidth=0.2, edgecolor="0.6")
    traj = np.array([o["contact_point"] for o in result.observations])
    for i in range(traj.shape[1]):
        color = COLORS[i % len(COLORS)]
        ax.plot(*traj[:, i].T, color=color, lw=1.8)
        ax.scatter(*traj[0, i], color=color, s=18, marker="o")
    last = result.observations[-1]
    c, n = last["contact_point"], last["contact_normal"]
    ok = result.is_success
    ax.plot(*(c if len(c) == 2 else np.vstack([c, c[:1]])).T, ls="--", color="k", lw=1.0)
    scale = 0.35 * env.surface.bounding_radius
    ax.quiver(*c.T, *(scale * n).T, color="tab:green" if ok else "tab:red", lw=1.5)
    r = max(np.abs(x).max(), np.abs(y).max(), np.abs(z).max())
    ax.set_xlim(-r, r)
    ax.set_ylim(-r, r)
    ax.set_zlim(-r, r)
    ax.set_box_aspect((1, 1, 1))
    ax.set_axis_off()


def _title(method: str, shape: str, seed: int, result: EpisodeResult, outcome: str) -> str:
    gap = result.final_info["min_pair_distance"] / result.final_info["separation"]
    return (
        f"{method.upper()} on the {shape} (seed {seed}): {outcome}\n"
        f"f: {f_deg(result, 0):.0f}° → {f_deg(result, -1):.1f}° in {result.steps} steps, "
        f"closest pair {gap:.2f} d"
    )


def plot_direct_vs_variant(
    plt, run, n_contacts: int, outcomes: dict, variant: str, seeds: list[int], out: Path
) -> Path:
    """Fig. 6 for m contacts: per family, the first trial where direct CFGD does not converge and
    ``variant`` does (else the first trial); top CFGD, bottom the variant. ``run(shape, method,
    seed)`` replays a recorded episode."""
    shapes = list(outcomes)
    fig = plt.figure(figsize=(4.4 * len(shapes), 8.8))
    for col, shape in enumerate(shapes):
        direct, better = outcomes[shape]["cfgd"], outcomes[shape][variant]
        pick = next(
            (k for k in range(len(seeds)) if better[k] == "converged" != direct[k]), 0
        )
        for row, method in enumerate(("cfgd", variant)):
            ax = fig.add_subplot(2, len(shapes), row * len(shapes) + col + 1, projection="3d")
            result = run(shape, method, seeds[pick])
            draw_episode(ax, shape, seeds[pick], result)
            outcome = outcomes[shape][method][pick]
            ax.set_title(_title(method, shape, seeds[pick], result, outcome), fontsize=8)
    fig.suptitle(
        f"{n_contacts} contacts: direct CFGD (top) vs {variant.upper()} (bottom); "
        "green normals = non-degenerate equilibrium, d = separation",
        y=0.995,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    path = out / f"fig6_m{n_contacts}_cfgd_vs_{variant}.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_failures(
    plt, run, n_contacts: int, outcomes: dict, methods: tuple[str, ...], seeds: list[int], out: Path
) -> Path:
    """One row per method, one column per failure outcome (degenerate, stationary, cycle,
    drifting): the first trial (over families, then seeds) that ended so; blank where none did."""
    failures = OUTCOMES[1:]
    fig = plt.figure(figsize=(4.2 * len(failures), 4.6 * len(methods)))
    for row, method in enumerate(methods):
        for col, outcome in enumerate(failures):
            hit = next(
                (
                    (shape, k)
                    for shape in outcomes
                    for k, o in enumerate(outcomes[shape][method])
                    if o == outcome
                ),
                None,
            )
            ax = fig.add_subplot(len(methods), len(failures), row * len(failures) + col + 1,
                                 projection="3d")  # fmt: skip
            if hit is None:
                ax.set_axis_off()
                ax.set_title(f"{method.upper()}: no {outcome} episode", fontsize=8)
                continue
            shape, k = hit
            result = run(shape, method, seeds[k])
            draw_episode(ax, shape, seeds[k], result)
            ax.set_title(_title(method, shape, seeds[k], result, outcome), fontsize=8)
    fig.suptitle(f"{n_contacts} contacts: how episodes fail (red normals: no success)", y=0.995)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    path = out / f"fig7_m{n_contacts}_failures.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
