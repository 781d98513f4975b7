"""The benchmark's figures, after the paper's Fig. 9, 10 and 12 (matplotlib, no pyplot state)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure

from reflex_envs.benchmarking.episodes import EpisodeRecord
from reflex_envs.benchmarking.frames import KEY_MOMENTS, KeyFrames
from reflex_envs.benchmarking.summary import families_of

ANGLE_LABEL = r"mean angle $0.5(\phi_1 + \phi_2)$ [deg]"


def _colours(n: int) -> list[tuple[float, float, float, float]]:
    return [colormaps["tab10"](i % 10) for i in range(n)]


def plot_angle_at_lift(records: Sequence[EpisodeRecord], path: Path) -> Path:
    """Fig. 9: the true mean angle at the lift request per object family, one box and strip per
    policy side by side (lifted episodes with both contacts only; n under each box)."""
    families = families_of(records)
    policies = list(dict.fromkeys(r.policy for r in records))
    width = 0.8 / len(policies)
    rng = np.random.default_rng(0)  # strip jitter only
    fig = Figure(figsize=(2.2 + 1.1 * len(families) * len(policies), 4.2), layout="constrained")
    ax = fig.add_subplot()
    for j, (policy, colour) in enumerate(zip(policies, _colours(len(policies)), strict=True)):
        for i, family in enumerate(families):
            angles = np.array(
                [r.angle_at_lift_deg for r in records
                 if r.policy == policy and r.object_family == family and r.lifted]
            )  # fmt: skip
            angles = angles[np.isfinite(angles)]
            x = i + (j - 0.5 * (len(policies) - 1)) * width
            if angles.size:
                ax.boxplot(angles, positions=[x], widths=0.8 * width, showfliers=False,
                           patch_artist=True, boxprops={"facecolor": (*colour[:3], 0.35)},
                           medianprops={"color": colour})  # fmt: skip
                jitter = rng.uniform(-0.25, 0.25, angles.size) * width
                ax.scatter(x + jitter, angles, s=10, color=colour, zorder=3)
            ax.annotate(f"n={angles.size}", (x, 0), xytext=(0, -14), textcoords="offset points",
                        xycoords=("data", "axes fraction"), ha="center", fontsize=7)  # fmt: skip
        ax.scatter([], [], color=colour, label=policy)
    ax.set_xticks(range(len(families)), families)
    ax.set_xlim(-0.5, len(families) - 0.5)
    ax.tick_params(axis="x", pad=14)
    ax.set_ylabel(ANGLE_LABEL + " at lift")
    ax.set_ylim(0, 1.08 * max(ax.get_ylim()[1], 10.0))
    ax.grid(axis="y", alpha=0.3)
    fig.legend(loc="outside upper center", ncols=len(policies), frameon=False)
    return _save(fig, path)


def plot_angle_traces(
    records: Sequence[EpisodeRecord], path: Path, after_lift_s: float = 0.3
) -> Path:
    """Fig. 12: the true mean angle over time of the traced episodes, a panel per (env, policy);
    red dots where both fingertips truly touch, the measured angle faint, a dashed line at the
    lift request, and the lift test cut ``after_lift_s`` [s] after it. ValueError if no record
    has a trace."""
    traced = [r for r in records if r.trace is not None]
    if not traced:
        raise ValueError("no record has an angle trace (run with trace_episodes > 0)")
    envs = list(dict.fromkeys(r.env for r in traced))
    policies = list(dict.fromkeys(r.policy for r in traced))
    fig = Figure(figsize=(4.2 * len(policies), 3.2 * len(envs)), layout="constrained")
    axes = fig.subplots(len(envs), len(policies), squeeze=False, sharey=True)
    for (row, env), (col, policy) in ((e, p) for e in enumerate(envs) for p in enumerate(policies)):
        ax = axes[row, col]
        episodes = [r for r in traced if r.env == env and r.policy == policy]
        for r, colour in zip(episodes, _colours(len(episodes)), strict=True):
            shown = r.trace.t_s <= (r.time_to_lift_s + after_lift_s if r.lifted else np.inf)
            t, true = r.trace.t_s[shown], r.trace.true_angle_deg[shown]
            ax.plot(t, r.trace.measured_angle_deg[shown], color=colour, lw=0.6, alpha=0.35)
            ax.plot(t, true, color=colour, lw=1.2,
                    label=f"seed {r.seed}: {r.object_family} {r.object_size}")  # fmt: skip
            both = r.trace.both_contact[shown]
            ax.scatter(t[both], true[both], s=1, color="red", zorder=3)
            if r.lifted:
                ax.axvline(r.time_to_lift_s, color=colour, ls="--", lw=1.0)
        ax.set_title(f"{policy}  ({env.split('/')[-1]})", fontsize=10)
        ax.set_xlabel("time [s]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, frameon=False)
    for ax in axes[:, 0]:
        ax.set_ylabel(ANGLE_LABEL)
    return _save(fig, path)


def plot_key_frames(strips: Sequence[KeyFrames], path: Path, title: str) -> Path:
    """Fig. 10: a row of :data:`KEY_MOMENTS` frames per episode (object family), with times;
    the last frame is titled "end (no lift)" in an episode without a lift request."""
    if not strips:
        raise ValueError("no key frames to plot")
    height, width = next(iter(strips[0].frames.values())).shape[:2]
    scale = 3.0 / width
    fig = Figure(
        figsize=(len(KEY_MOMENTS) * width * scale, len(strips) * height * scale + 0.4),
        layout="constrained",
    )
    fig.suptitle(title)
    axes = fig.subplots(len(strips), len(KEY_MOMENTS), squeeze=False)
    for row, strip in enumerate(strips):
        for col, moment in enumerate(KEY_MOMENTS):
            ax = axes[row, col]
            ax.set_xticks([])
            ax.set_yticks([])
            lifted = KEY_MOMENTS[2] in strip.frames
            label = moment if lifted or moment != KEY_MOMENTS[3] else "end (no lift)"
            if moment in strip.frames:
                ax.imshow(strip.frames[moment])
                ax.set_title(f"{label}, t = {strip.times_s[moment]:.2f} s", fontsize=9)
            else:
                ax.set_title(f"{label}: none", fontsize=9)
        axes[row, 0].set_ylabel(strip.object_family)
    return _save(fig, path)


def _save(fig: Figure, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    return path
