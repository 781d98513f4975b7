"""The training flags and what they make: the wrappers, the algorithm's keyword arguments."""

from __future__ import annotations

import argparse
import importlib.util
import json
from pathlib import Path
from typing import Any

import gymnasium as gym

from reflex_envs.cli import check_extra, check_output, docstring_parser
from reflex_envs.envs.wrappers import FRAMES, WrapperSpec

ALGORITHMS = ("ppo", "sac")
"""Stable-Baselines3 algorithms the trainer builds."""
DEFAULT_NET = {"ppo": "64,64", "sac": "128,128"}
"""Hidden layer sizes per algorithm when ``--net-arch`` is not given."""
DEFAULT_ENV = "ReflexEnvs/Antipodal-v0"


def parse_args(doc: str, argv: list[str] | None = None) -> argparse.Namespace:
    """The flags of ``argv`` (``sys.argv[1:]`` if None); ``doc`` is the ``--help`` text."""
    p = docstring_parser(doc)
    p.add_argument("--algo", choices=ALGORITHMS, default="ppo")
    p.add_argument("--env", help=f"any registered env id (default {DEFAULT_ENV}, or the model's "
                   "with --evaluate)")  # fmt: skip
    p.add_argument("--env-kwargs", type=json.loads, help="JSON dict for gym.make (default {}, "
                   "or the model's with --evaluate)")  # fmt: skip
    p.add_argument("--n-envs", type=int, default=4, help="parallel training envs")
    p.add_argument("--vec-env", choices=("dummy", "subproc"), default="dummy",
                   help="one process, or one per env (keep <= 2 on a 2-core machine)")  # fmt: skip
    p.add_argument("--timesteps", type=int, default=300_000, help="training env steps, total")
    p.add_argument(
        "--time-limit",
        type=float,
        metavar="MIN",
        help="stop training after MIN minutes of wall time (then save as usual)",
    )
    p.add_argument("--seed", type=int, default=0)
    g = p.add_argument_group("wrappers (reflex_envs.envs.wrappers), innermost first")
    g.add_argument(
        "--fingertip-velocity",
        type=float,
        nargs="?",
        const=0.1,
        metavar="SPEED",
        help="Grasp: fingertip-velocity actions [m/s per unit] through the eq. 6 QP",
    )
    g.add_argument("--fingertip-frame", choices=FRAMES, default="world",
                   help="fingertip velocity axes: world, or (closing, lateral, up)")  # fmt: skip
    g.add_argument(
        "--auto-lift",
        type=float,
        nargs="?",
        const=10.0,
        metavar="DEG",
        help="Grasp: lift when both contacts are sensed and the measured mean angle is below DEG",
    )
    g.add_argument(
        "--fast-forward-lift",
        action="store_true",
        help="Grasp, training only: the scripted lift test inside one agent step",
    )
    g.add_argument(
        "--closing-reward", type=float, default=0.0, metavar="W",
        help="Grasp, training only: W x decrease of the fingertip gap [1/m]",
    )  # fmt: skip
    g.add_argument("--success-bonus", type=float, default=0.0, help="reward at a success")
    g.add_argument("--step-cost", type=float, default=0.0, help="reward subtracted per step")
    g.add_argument(
        "--normalize",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="VecNormalize observations (frozen into model.json)",
    )
    g.add_argument("--norm-reward", action="store_true", help="VecNormalize rewards in training")
    h = p.add_argument_group("algorithm")
    h.add_argument("--learning-rate", type=float, default=3e-4)
    h.add_argument("--gamma", type=float, default=0.99)
    h.add_argument("--batch-size", type=int, default=256)
    h.add_argument("--n-steps", type=int, default=1024, help="PPO: rollout steps per env")
    h.add_argument("--ent-coef", type=float, default=0.0, help="PPO entropy coefficient")
    h.add_argument("--learning-starts", type=int, default=1000, help="SAC: random steps first")
    h.add_argument("--buffer-size", type=int, default=300_000, help="SAC replay buffer")
    h.add_argument("--net-arch", help="hidden layer sizes, e.g. 64,64 (default per algo)")
    h.add_argument("--algo-kwargs", type=json.loads, default={}, help="JSON: more SB3 kwargs")
    e = p.add_argument_group("evaluation and output")
    e.add_argument("--eval-freq", type=int, default=20_000, help="env steps between evals")
    e.add_argument("--eval-episodes", type=int, default=20)
    e.add_argument("--checkpoint-freq", type=int, default=100_000, help="env steps")
    e.add_argument("--final-episodes", type=int, default=100,
                   help="raw-env episodes at the end (0: none)")  # fmt: skip
    e.add_argument("--final-seed", type=int, default=10_000, help="seed of the first of them")
    e.add_argument("--baselines", default="", help="comma-separated policy specs to compare")
    e.add_argument("--evaluate", metavar="MODEL", help="no training: evaluate a learned model "
                   "name (policy registry) or PATH.zip with its PATH.json")  # fmt: skip
    e.add_argument("--out", type=Path, help="output directory (a temporary one if omitted)")
    e.add_argument("--json", type=Path, help="also write the run's JSON here")
    e.add_argument("--plot", type=Path, help="write the eval curve (success, return) PNG here")
    e.add_argument("--tensorboard", type=Path, metavar="DIR", help="TensorBoard logs here")
    e.add_argument("--progress", action=argparse.BooleanOptionalAction, default=True)
    e.add_argument("--verbose", type=int, default=0, help="SB3 verbosity (1: training stats)")
    e.add_argument("--smoke", action="store_true", help="tiny budget end to end (a test)")
    args = p.parse_args(argv)
    check_extra(p, "rl", "stable_baselines3", "torch", purpose="reflex-train")
    for option, path in (("--json", args.json), ("--plot", args.plot)):
        check_output(p, option, path)
    check_output(p, "--out", args.out, directory=True)
    if args.plot:
        check_extra(p, "plots", "matplotlib", purpose="--plot")
    if args.smoke:
        args.timesteps, args.n_steps, args.batch_size = 256, 64, 64
        args.learning_starts, args.eval_freq, args.eval_episodes = 64, 128, 2
        args.checkpoint_freq, args.final_episodes, args.n_envs = 128, 2, min(args.n_envs, 2)
    if min(args.n_envs, args.timesteps, args.eval_episodes) < 1 or args.final_episodes < 0:
        p.error("--n-envs, --timesteps, --eval-episodes must be >= 1, --final-episodes >= 0")
    if not args.evaluate:
        args.env = args.env or DEFAULT_ENV
        args.env_kwargs = args.env_kwargs or {}
    if args.env is not None and args.env not in gym.registry:
        p.error(f"unknown env {args.env!r}; registered: {', '.join(sorted(gym.registry))}")
    if args.tensorboard and importlib.util.find_spec("tensorboard") is None:
        p.error("--tensorboard needs the tensorboard package (pip install tensorboard)")
    args.net_arch = [int(n) for n in (args.net_arch or DEFAULT_NET[args.algo]).split(",")]
    args.baselines = [b.strip() for b in args.baselines.split(",") if b.strip()]
    return args


def wrapper_specs(args: argparse.Namespace) -> list[WrapperSpec]:
    """The wrappers the flags ask for, innermost first."""
    specs = [WrapperSpec("fast_forward_lift")] if args.fast_forward_lift else []
    if args.fingertip_velocity is not None:
        kwargs = {"speed": args.fingertip_velocity, "frame": args.fingertip_frame}
        specs.append(WrapperSpec("fingertip_velocity", kwargs))
    if args.auto_lift is not None:
        specs.append(WrapperSpec("auto_lift", {"max_angle_deg": args.auto_lift}))
    if args.closing_reward:
        specs.append(WrapperSpec("closing_reward", {"weight": args.closing_reward}))
    if args.success_bonus or args.step_cost:
        kwargs = {"bonus": args.success_bonus, "step_cost": args.step_cost}
        specs.append(WrapperSpec("success_bonus", kwargs))
    return specs


def algorithm_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """Keyword arguments of the SB3 algorithm the flags ask for (``--algo-kwargs`` last)."""
    kwargs: dict[str, Any] = {
        "learning_rate": args.learning_rate, "gamma": args.gamma, "batch_size": args.batch_size,
        "policy_kwargs": {"net_arch": args.net_arch}, "seed": args.seed, "device": "cpu",
        "verbose": args.verbose,
        "tensorboard_log": str(args.tensorboard) if args.tensorboard else None,
    }  # fmt: skip
    if args.algo == "ppo":
        kwargs.update(n_steps=args.n_steps, ent_coef=args.ent_coef)
    else:
        kwargs.update(learning_starts=args.learning_starts, buffer_size=args.buffer_size)
    extra = dict(args.algo_kwargs)
    kwargs["policy_kwargs"].update(extra.pop("policy_kwargs", {}))
    kwargs.update(extra)
    return kwargs
