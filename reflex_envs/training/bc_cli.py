"""Behaviour cloning of a recorded policy, optionally with DAgger rounds: ``reflex-train-bc``.

Reads a local Minari dataset of reflex-record-dataset (``--dataset``, found under
``MINARI_DATASETS_PATH`` or ``~/.minari/datasets``), fits SB3's ``MultiInputActorCriticPolicy``
to the recorded actions on the raw Grasp action space (:mod:`reflex_envs.training.bc`; steps up
to each episode's lift request, lift successes only unless ``--all-episodes``) and writes
``OUT/round0.zip`` with its ``.json``. Each of ``--dagger-rounds`` then runs the latest model on
``--dagger-episodes`` new seeds with the expert (``--expert``, default cfgd) labelling every
observation it visits (:mod:`reflex_envs.training.dagger`), adds those steps to the data, fits
again for ``--dagger-epochs`` and writes ``OUT/roundR.zip``. Every model file pair loads as a
benchmark policy (``reflex-benchmark --policies OUT/round0.zip``); its JSON keeps the command,
the data sizes, the fit losses, the rounds' learner success on their seeds and the wall time.

    reflex-train-bc --dataset reflex-envs/graspslippery-cfgd-v0 --out runs/bc
    reflex-train-bc --dataset reflex-envs/graspslippery-cfgd-v0 --dagger-rounds 3 \\
        --dagger-episodes 100 --workers 2 --out runs/bc_dagger
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
import time
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

from reflex_envs.cli import check_extra, check_output, docstring_parser
from reflex_envs.training.bc_config import BCConfig


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = docstring_parser(__doc__)
    p.add_argument("--dataset", required=True, help="Minari dataset id (local)")
    p.add_argument("--all-episodes", action="store_true", help="learn from failed episodes too")
    p.add_argument("--out", type=Path, default=Path("runs/bc"), help="folder of the model files")
    p.add_argument("--epochs", type=int, default=BCConfig.epochs, help="epochs of the first fit")
    p.add_argument("--batch-size", type=int, default=BCConfig.batch_size)
    p.add_argument("--learning-rate", type=float, default=BCConfig.learning_rate)
    p.add_argument("--net-arch", default=",".join(map(str, BCConfig.net_arch)),
                   help="hidden layer sizes")  # fmt: skip
    p.add_argument("--lift-weight", type=float, default=BCConfig.lift_weight,
                   help="loss weight of the lift entry on lift-request steps")  # fmt: skip
    p.add_argument("--seed", type=int, default=0, help="seed of the fit (init, batches)")
    g = p.add_argument_group("DAgger")
    g.add_argument("--dagger-rounds", type=int, default=0, help="relabelling rounds")
    g.add_argument("--dagger-episodes", type=int, default=100, help="learner episodes per round")
    g.add_argument("--dagger-seed", type=int, default=5000,
                   help="seed of round 1's first episode; round r starts r-1 blocks later")
    g.add_argument("--dagger-epochs", type=int, default=10, help="epochs of each round's fit")
    g.add_argument("--expert", default="cfgd", help="the labelling policy (a benchmark spec)")
    g.add_argument("--workers", type=int, default=1, help="relabelling episodes at a time")
    p.add_argument("--time-limit", type=float, metavar="MIN",
                   help="start no DAgger round after MIN minutes of wall time")  # fmt: skip
    args = p.parse_args(argv)
    check_extra(p, "datasets", "minari", "h5py", purpose="reflex-train-bc")
    check_extra(p, "rl", "stable_baselines3", "torch", purpose="reflex-train-bc")
    check_output(p, "--out", args.out, directory=True)
    try:
        args.net_arch = tuple(int(n) for n in args.net_arch.split(","))
    except ValueError:
        p.error(f"--net-arch must be comma-separated integers, got {args.net_arch!r}")
    if min(args.epochs, args.batch_size, args.dagger_episodes, args.workers, *args.net_arch) < 1:
        p.error("--epochs, --batch-size, --dagger-episodes, --workers, --net-arch must be >= 1")
    if args.dagger_rounds < 0 or args.dagger_epochs < 1:
        p.error("--dagger-rounds must be >= 0 and --dagger-epochs >= 1")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    import torch

    from reflex_envs.datasets.writer import import_minari
    from reflex_envs.learned import BC_ALGO, save
    from reflex_envs.training.bc import POLICY_CLASS, fit, make_policy
    from reflex_envs.training.bc_data import from_dataset
    from reflex_envs.training.dagger import relabel, summary

    torch.set_num_threads(1)
    start = time.perf_counter()
    try:
        dataset = import_minari().load_dataset(args.dataset)
    except (FileNotFoundError, ValueError) as exc:
        print(f"error: dataset {args.dataset!r}: {exc}", file=sys.stderr)
        return 2
    recording = dataset.storage.metadata.get("recording", {})
    env = dataset.recover_environment()
    env_id, env_kwargs = env.spec.id, dict(env.spec.kwargs)
    demos = from_dataset(dataset, successful_only=not args.all_episodes)
    config = BCConfig(args.net_arch, args.epochs, args.batch_size, args.learning_rate,
                      args.lift_weight, seed=args.seed)  # fmt: skip
    policy = make_policy(env.observation_space, env.action_space, config)
    env.close()
    normalizer = demos.normalizer()
    command = shlex.join(["reflex-train-bc", *(sys.argv[1:] if argv is None else argv)])
    run: dict[str, Any] = {
        "algo": BC_ALGO, "policy_class": POLICY_CLASS, "env_id": env_id,
        "env_kwargs": env_kwargs, "wrappers": [], "normalizer": normalizer.to_json(),
        "command": command, "config": asdict(config),
        "dataset": {"id": args.dataset, "episodes": dataset.total_episodes,
                    "steps": dataset.total_steps, "successful_only": not args.all_episodes,
                    "policy": recording.get("policy"), "seeds": recording.get("seeds")},
        "machine": f"{os.cpu_count()} CPU cores, torch threads 1", "rounds": [],
    }  # fmt: skip
    for r in range(args.dagger_rounds + 1):
        if r:
            if args.time_limit and time.perf_counter() - start > 60 * args.time_limit:
                print(f"time limit: no round {r}")
                break
            seeds = range(args.dagger_seed + (r - 1) * args.dagger_episodes,
                          args.dagger_seed + r * args.dagger_episodes)  # fmt: skip
            new, episodes = relabel(str(args.out / f"round{r - 1}.zip"), args.expert, env_id,
                                    env_kwargs, seeds, args.workers)  # fmt: skip
            run["rounds"][-1]["learner_on_next_seeds"] = summary(episodes)
            demos = demos + new
            config = replace(config, epochs=args.dagger_epochs, seed=args.seed + r)
        report = fit(policy, demos, normalizer, config)
        run["rounds"].append({"round": r, "episodes": demos.episodes, "steps": len(demos),
                              "lift_labels": demos.lift_requests, "fit": report.to_json()})
        run["wall_time_s"] = round(time.perf_counter() - start, 1)
        path = save(policy, args.out / f"round{r}.zip", run)
        print(f"round {r}: {demos.episodes} episodes, {len(demos)} steps, {config.epochs} "
              f"epochs in {report.wall_time_s:.0f} s, loss {report.train_loss[-1]:.4f} / "
              f"validation {report.validation_loss[-1] if report.validation_loss else '-'}; "
              f"{path} at {run['wall_time_s']:.0f} s")  # fmt: skip
        if r:
            print("  the previous model on this round's seeds: "
                  + json.dumps(run["rounds"][-2]["learner_on_next_seeds"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
