"""Benchmark policies x Grasp envs x seeds: lift success and the grasp angle at lift.

Episode k of every env uses seed ``--seed + k`` for every policy, in a fresh env with a fresh
policy, so results are identical whatever ``--workers`` and ``--backend``. Each env draws its
object (family, size, pose, pre-grasp error) at random from the seed, so families are not exactly
balanced. Per policy and object family the table gives the episodes, the lift success rate, the
median and IQR of the true mean angle 0.5(phi_1 + phi_2) at the lift request [deg], the median
time of the lift request [s] and the median object displacement before it [m]. Episodes without
a lift request count as failures and are left out of the angle and time medians ("-":
undefined; JSON null).

Policies (``--policies``, comma-separated specs): vanilla, pgd, cfgd (the paper's reflex
controller), close25, close10 (the scripted pinch closer, ``policies.PinchClosePolicy``, lifting
below 25 or 10 deg), PATH.zip or ALGO:PATH.zip (Stable-Baselines3; with the PATH.json of
reflex-train, its wrappers), MODULE:ATTR (a policy object or a callable returning one),
or a model name of ``policies.learned``. After the table, the episodes' outcomes: lift test
(held or dropped), time limit without a lift request, knocked away, physics diverged.

``--plots DIR`` writes
    fig9_angle_at_lift.png     true mean angle at lift per object family, one box per policy
    fig12_angle_over_time.png  true mean angle over time of the first --trace-episodes episodes
                               per policy and env; red dots: both fingertips touch; dashed: lift
    fig10_key_frames.png       frames of the cfgd policy (else the first policy), re-run on
                               its first successful (else first) episode of each family:
                               before closing, first contact, lift request, after the lift

    reflex-benchmark                                   # vanilla, pgd, cfgd; Grasp-v0
    reflex-benchmark --workers 2 --json results/benchmark.json --plots docs/figures
    reflex-benchmark --backend ray --ray-address auto --workers 64 \\
        --json results/sweep.json                      # on a Ray cluster (docs/scaling.md)
    reflex-benchmark --backend ray --ray-address auto --workers 64 \\
        --resume results/sweep.jsonl --json results/sweep.json   # continue after a stop
    reflex-benchmark --policies cfgd,ppo:models/ppo.zip \\
        --envs ReflexEnvs/GraspTorus-v0,ReflexEnvs/GraspSuperquadric-v0 --episodes 10

The physical regime (env kwargs; unset, each env id keeps its own; every record's
``env_kwargs`` holds the id's registered kwargs updated by these): ``--friction`` (the
fingertip-object sliding friction, a number or LOW:HIGH drawn per episode), ``--mass-scale``
(object mass factor, number or LOW:HIGH), ``--tactile-noise-scale`` (factor on the noise
preset's magnitudes), ``--disturbance`` (none, shake, wrench: after the lift test's hold).
``--sweep AXIS=V1,V2,...`` runs every policy x env x value x seed for one of friction,
mass_scale, tactile_noise_scale, disturbance or pregrasp_error (values as for the flag). The
table then adds the 95 % interval of the success rate, the success after the disturbance, the
median resisted force (wrench) and the median hold slip of the successful lifts.

    reflex-benchmark --policies vanilla,cfgd --friction 0.4 --disturbance shake
    reflex-benchmark --policies vanilla,cfgd --sweep friction=0.3,0.5,0.7,1.0
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import gymnasium as gym

import reflex_envs
from reflex_envs.benchmarking import (
    EpisodeRecord,
    Interrupted,
    PolicySpecError,
    benchmark_jobs,
    episode_env_kwargs,
    format_outcomes,
    format_table,
    results_json,
    run_jobs,
    summarize,
    sweep_jobs,
    valid_specs,
)
from reflex_envs.benchmarking.backends import make_backend
from reflex_envs.benchmarking.regime_args import (
    SWEEP_AXES,
    add_backend_arguments,
    add_regime_arguments,
    check_backend_arguments,
    parse_sweep,
    regime_kwargs,
)
from reflex_envs.cli import check_env_ids, check_extra, check_output, docstring_parser
from reflex_envs.extras import MissingExtraError
from reflex_envs.registration import grasp_env_ids
from reflex_envs.rendering import RenderingUnavailableError, check_offscreen_rendering

DEFAULT_POLICIES = "vanilla,pgd,cfgd"
DEFAULT_ENVS = "ReflexEnvs/Grasp-v0"
FIG9, FIG12, FIG10 = "fig9_angle_at_lift.png", "fig12_angle_over_time.png", "fig10_key_frames.png"
FRAME_POLICY = "cfgd"
"""The policy of Fig. 10 when it is benchmarked (else the first one)."""


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = docstring_parser(__doc__)
    parser.add_argument(
        "--policies", default=DEFAULT_POLICIES, help=f"comma-separated: {', '.join(valid_specs())}"
    )
    parser.add_argument(
        "--envs", default=DEFAULT_ENVS, help=f"comma-separated: {', '.join(grasp_env_ids())}"
    )
    parser.add_argument("--episodes", type=int, default=45, help="episodes (seeds) per env")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    add_backend_arguments(parser)
    parser.add_argument(
        "--resume", type=Path, metavar="PATH",
        help="results file (JSON lines) to continue: its cells are skipped, new ones appended; "
        "unset: JSON.jsonl beside --json, written afresh",
    )  # fmt: skip
    add_regime_arguments(parser)
    parser.add_argument("--sweep", type=parse_sweep, metavar="AXIS=V1,V2,...",
                        help=f"one run per value of AXIS ({', '.join(SWEEP_AXES)})")
    parser.add_argument("--trace-episodes", type=int, default=3, help="episodes in Fig. 12")
    parser.add_argument("--json", type=Path, help="write the results here")
    parser.add_argument("--plots", type=Path, help="write Fig. 9, 10, 12-like figures here")
    parser.add_argument(
        "--balance-sizes", action="store_true",
        help="episode k uses paper size k %% 5 only: equal episodes per object size",
    )  # fmt: skip
    parser.add_argument("--smoke", action="store_true", help="tiny run: 1 episode, small frames")
    args = parser.parse_args(argv)
    args.policies = [p.strip() for p in args.policies.split(",") if p.strip()]
    args.envs = [e.strip() for e in args.envs.split(",") if e.strip()]
    if args.smoke:
        args.episodes, args.trace_episodes = 1, 1
    if args.episodes < 1 or args.workers < 1:
        parser.error("--episodes and --workers must be at least 1")
    if args.plots and args.trace_episodes < 1:
        parser.error("--plots needs --trace-episodes of at least 1 (Fig. 12)")
    check_env_ids(parser, "--envs", args.envs, grasp_env_ids())
    check_backend_arguments(parser, args)
    check_output(parser, "--json", args.json)
    check_output(parser, "--resume", args.resume)
    check_output(parser, "--plots", args.plots, directory=True)
    if args.plots:
        check_extra(parser, "plots", "matplotlib", "imageio", purpose="--plots")
        try:
            check_offscreen_rendering()  # Fig. 10 renders frames
        except RenderingUnavailableError as exc:
            parser.error(f"--plots: {exc}")
    return args


def write_plots(records: list[EpisodeRecord], args: argparse.Namespace, env_kwargs: dict) -> None:
    """Fig. 9, 12 and 10 into ``args.plots`` (Fig. 10 re-runs one episode per family)."""
    from reflex_envs.benchmarking.figures import (
        plot_angle_at_lift,
        plot_angle_traces,
        plot_key_frames,
    )
    from reflex_envs.benchmarking.frames import capture_key_frames, representative_episodes

    plot_angle_at_lift(records, args.plots / FIG9)
    plot_angle_traces(records, args.plots / FIG12)
    policy = FRAME_POLICY if FRAME_POLICY in args.policies else args.policies[0]
    size = (160, 120) if args.smoke else (320, 240)
    episodes = representative_episodes([r for r in records if r.policy == policy])
    strips = [
        capture_key_frames(
            r.env, policy, r.seed,
            episode_env_kwargs(env_kwargs, r.seed - args.seed, args.balance_sizes), *size,
        )  # fmt: skip
        for r in episodes
    ]
    plot_key_frames(strips, args.plots / FIG10, f"{policy}: one episode per object family")
    print(f"figures in {args.plots}: {FIG9}, {FIG12}, {FIG10}")


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    env_kwargs = regime_kwargs(args)  # regime flags unset: the id's own
    try:
        if args.sweep:
            axis, values = args.sweep
            jobs = sweep_jobs(args.policies, args.envs, args.episodes, axis, values, args.seed,
                              env_kwargs, args.trace_episodes, args.balance_sizes)  # fmt: skip
        else:
            jobs = benchmark_jobs(args.policies, args.envs, args.episodes, args.seed,
                                  env_kwargs, args.trace_episodes, args.balance_sizes)  # fmt: skip
        regimes = {json.dumps([j.env, j.regime], default=repr): j for j in jobs}.values()
        for job in regimes:  # a bad regime fails here, before any episode runs
            if str(gym.spec(job.env).entry_point).endswith(":GraspEnv"):
                gym.make(job.env, **job.env_kwargs).close()
        backend = make_backend(args.backend, args.ray_address)
    except (PolicySpecError, MissingExtraError, ValueError, TypeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    results = args.resume or (args.json.with_suffix(".jsonl") if args.json else None)
    start = time.perf_counter()
    try:
        records = run_jobs(jobs, args.workers, progress=True, backend=backend, results=results,
                           resume=args.resume is not None)  # fmt: skip
    except Interrupted as stop:
        kept = f"kept in {results}; continue with --resume {results}" if results else (
            "not kept (--json or --resume keep finished cells)")  # fmt: skip
        print(f"\ninterrupted: {stop.done} of {stop.total} episodes done, {kept}", file=sys.stderr)
        return 130
    wall = time.perf_counter() - start
    print(format_table(summarize(records, by_family=True)))
    print("\nHow the episodes ended (held / dropped: the lift test ran)\n")
    print(format_outcomes(records))
    print(f"\n{len(records)} episodes in {wall:.1f} s ({args.backend}, {args.workers} worker(s)); "
          "angle and time medians over episodes with a lift request; '-': undefined")  # fmt: skip
    if args.json:
        settings = {
            "policies": args.policies, "envs": args.envs, "episodes": args.episodes,
            "balance_sizes": args.balance_sizes,
            "seed": args.seed, **env_kwargs, "reflex_envs_version": reflex_envs.__version__,
            "sweep": None if not args.sweep else {"axis": args.sweep[0],
                                                  "values": list(args.sweep[1])},
        }  # fmt: skip
        args.json.parent.mkdir(parents=True, exist_ok=True)
        document = results_json(records, settings)
        args.json.write_text(json.dumps(document, indent=1, allow_nan=False) + "\n")
        print(f"results in {args.json}, cells in {results}")
    if args.plots:
        write_plots(records, args, env_kwargs)
    return 0


if __name__ == "__main__":
    sys.exit(main())
