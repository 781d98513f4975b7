"""Train Stable-Baselines3 PPO or SAC on any reflex-envs id, evaluate it, save it.

The agent (``MultiInputPolicy``, Dict observations) trains inside the wrappers asked for
(reflex_envs.envs.wrappers; the env itself is unchanged) and, by default, behind SB3's
VecNormalize observation normalisation. An EvalCallback records the success rate
(info["is_success"]) and the mean return of the raw env every --eval-freq steps.

--out DIR receives
    model.zip, model.json   the final model and its training run (command, budget, wall time,
                            wrappers, frozen normalisation, eval curve, final evaluation);
                            reflex_envs.learned.load_file("DIR/model.zip") runs it on the raw
                            env, and the benchmark takes DIR/model.zip as a policy
    checkpoints/            every --checkpoint-freq steps (with the VecNormalize statistics)
    eval/evaluations.npz    the EvalCallback's log
The final evaluation runs the saved policy on the raw env, on seeds --final-seed + k, next to
any --baselines (benchmark policy specs on the same seeds; a name registered for the env is
preferred: on Antipodal-v0 "cfgd" and "pgd" mean "antipodal_cfgd" and "antipodal_pgd").

    python scripts/train_rl.py --env ReflexEnvs/Antipodal-v0 --timesteps 300000 --out runs/ap
    python scripts/train_rl.py --env ReflexEnvs/Grasp-v0 --fingertip-velocity --auto-lift \\
        --n-envs 2 --vec-env subproc --env-kwargs '{"tactile_noise": "paper"}' --out runs/grasp
    python scripts/train_rl.py --env ReflexEnvs/Antipodal-v0 --evaluate ppo_antipodal \\
        --baselines cfgd,pgd --final-episodes 100 --json docs/data/rl_antipodal_comparison.json
    python scripts/train_rl.py --smoke   # a few hundred steps end to end
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import tempfile
from pathlib import Path

from reflex_envs.learned import save
from reflex_envs.training.config import parse_args as _parse_args
from reflex_envs.training.evaluate import baseline, evaluate, format_results, load_model, plot_curve

COMMAND = "python scripts/train_rl.py"
"""How the run's JSON records the command (the script and ``reflex-train`` share this CLI)."""


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """The flags of ``argv`` (``sys.argv[1:]`` if None); see the module docstring."""
    return _parse_args(__doc__, argv)


def command_line(argv: list[str] | None = None) -> str:
    """The command line of this run, as it is recorded in the run's JSON."""
    return shlex.join([*COMMAND.split(), *(sys.argv[1:] if argv is None else argv)])


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    from reflex_envs.training.run import configure_torch, train

    configure_torch()
    out = args.out or Path(tempfile.mkdtemp(prefix="train_rl_"))
    if args.evaluate:
        try:
            policy = load_model(args.evaluate)
        except ValueError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        summary = {k: policy.info.get(k) for k in ("command", "budget", "wall_time_s", "final")}
        run = {"model": args.evaluate, "env_id": args.env or policy.info["env_id"],
               "command": command_line(argv), "training": summary}  # fmt: skip
    else:
        policy, run = train(args, out, command_line(argv))
        print(f"trained {run['budget']['timesteps']} steps in {run['wall_time_s']:.0f} s; "
              f"model in {out / 'model.zip'}")  # fmt: skip
    env_id = args.env or policy.info["env_id"]
    env_kwargs = policy.info["env_kwargs"] if args.env_kwargs is None else args.env_kwargs
    if args.final_episodes:
        seeds = list(range(args.final_seed, args.final_seed + args.final_episodes))
        policies = {"learned": policy} | {s: baseline(env_id, s) for s in args.baselines}
        run["final"] = {
            name: evaluate(p, env_id, env_kwargs, seeds, name, args.progress)
            for name, p in policies.items()
        }
        print(format_results(run["final"]))
    if not args.evaluate:
        save(policy.model, out / "model.zip", run)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(run, indent=2) + "\n")
    if args.plot:
        plot_curve(policy.info, args.plot)
        print(f"figure in {args.plot}")
    return 0
