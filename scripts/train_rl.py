#!/usr/bin/env python
"""Train Stable-Baselines3 PPO or SAC on any reflex-envs id, evaluate it, save it.

The agent (``MultiInputPolicy``, Dict observations) trains inside the wrappers asked for
(reflex_envs.envs.wrappers; the env itself is unchanged) and, by default, behind SB3's
VecNormalize observation normalisation. An EvalCallback records the success rate
(info["is_success"]) and the mean return of the raw env every --eval-freq steps.

--out DIR receives
    model.zip, model.json   the final model and its training run (command, budget, wall time,
                            wrappers, frozen normalisation, eval curve, final evaluation);
                            policies.learned.load_file("DIR/model.zip") runs it on the raw env
    checkpoints/            every --checkpoint-freq steps (with the VecNormalize statistics)
    eval/evaluations.npz    the EvalCallback's log
The final evaluation runs the saved policy through policies.learned on the raw env, on seeds
--final-seed + k, next to any --baselines (reflex policies on the same seeds; on Antipodal-v0
"cfgd" and "pgd" mean policies.AntipodalPolicy).

    python scripts/train_rl.py --env ReflexEnvs/Antipodal-v0 --timesteps 300000 --out runs/ap
    python scripts/train_rl.py --env ReflexEnvs/Grasp-v0 --fingertip-velocity --auto-lift \\
        --n-envs 2 --vec-env subproc --env-kwargs '{"tactile_noise": "paper"}' --out runs/grasp
    python scripts/train_rl.py --env ReflexEnvs/Antipodal-v0 --evaluate ppo_antipodal \\
        --baselines cfgd,pgd --final-episodes 100 --json docs/data/rl_antipodal_comparison.json
    python scripts/train_rl.py --smoke   # a few hundred steps end to end
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering; must precede importing mujoco

import argparse  # noqa: E402
import importlib.util  # noqa: E402
import json  # noqa: E402
import shlex  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from stable_baselines3 import PPO, SAC  # noqa: E402
from stable_baselines3.common.base_class import BaseAlgorithm  # noqa: E402
from stable_baselines3.common.callbacks import (  # noqa: E402
    BaseCallback,
    CheckpointCallback,
    EvalCallback,
)
from stable_baselines3.common.monitor import Monitor  # noqa: E402
from stable_baselines3.common.vec_env import (  # noqa: E402
    DummyVecEnv,
    SubprocVecEnv,
    VecEnv,
    VecNormalize,
)
from tqdm import tqdm  # noqa: E402

import reflex_envs  # noqa: E402, F401  (registers the environments)
from policies import learned  # noqa: E402
from reflex_envs.cli import docstring_parser  # noqa: E402
from reflex_envs.envs.wrappers import FRAMES, WrapperSpec, action_maps, wrap  # noqa: E402
from reflex_envs.evaluation import Policy, run_episode  # noqa: E402

ALGOS: dict[str, type[BaseAlgorithm]] = {"ppo": PPO, "sac": SAC}
DEFAULT_NET = {"ppo": "64,64", "sac": "128,128"}
DEFAULT_ENV = "ReflexEnvs/Antipodal-v0"


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = docstring_parser(__doc__)
    p.add_argument("--algo", choices=sorted(ALGOS), default="ppo")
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
    e.add_argument("--evaluate", metavar="MODEL", help="no training: evaluate a model name "
                   "(policies.learned) or PATH.zip with its PATH.json")  # fmt: skip
    e.add_argument("--out", type=Path, help="output directory (a temporary one if omitted)")
    e.add_argument("--json", type=Path, help="also write the run's JSON here")
    e.add_argument("--plot", type=Path, help="write the eval curve (success, return) PNG here")
    e.add_argument("--tensorboard", type=Path, metavar="DIR", help="TensorBoard logs here")
    e.add_argument("--progress", action=argparse.BooleanOptionalAction, default=True)
    e.add_argument("--verbose", type=int, default=0, help="SB3 verbosity (1: training stats)")
    e.add_argument("--smoke", action="store_true", help="tiny budget end to end (a test)")
    args = p.parse_args(argv)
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


class StopAfter(BaseCallback):
    """Ends training once ``seconds`` of wall time have passed since training began."""

    def __init__(self, seconds: float) -> None:
        super().__init__()
        self.seconds = seconds

    def _on_training_start(self) -> None:
        self._start = time.perf_counter()

    def _on_step(self) -> bool:
        return time.perf_counter() - self._start < self.seconds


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


def env_factory(env_id: str, env_kwargs: dict, specs: list[WrapperSpec]) -> Callable[[], gym.Env]:
    """A picklable constructor: the env, a Monitor on the raw env (raw returns), the wrappers."""

    def make() -> gym.Env:
        return wrap(Monitor(gym.make(env_id, **env_kwargs)), specs)

    return make


def vec_env(args: argparse.Namespace, specs: list[WrapperSpec], n: int, kind: str) -> VecEnv:
    make = env_factory(args.env, args.env_kwargs, specs)
    venv = (SubprocVecEnv if kind == "subproc" and n > 1 else DummyVecEnv)([make] * n)
    if not args.normalize:
        return venv
    return VecNormalize(venv, norm_obs=True, norm_reward=args.norm_reward, gamma=args.gamma)


def build_model(args: argparse.Namespace, venv: VecEnv) -> BaseAlgorithm:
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
    return ALGOS[args.algo]("MultiInputPolicy", venv, **kwargs)


def train(args: argparse.Namespace, out: Path) -> tuple[learned.LearnedPolicy, dict[str, Any]]:
    """Train, save ``out/model.zip`` + ``.json``; the policy and the run's JSON."""
    specs = wrapper_specs(args)
    venv = vec_env(args, specs, args.n_envs, args.vec_env)
    eval_env = vec_env(args, specs, 1, "dummy")
    if isinstance(eval_env, VecNormalize):
        eval_env.training = eval_env.norm_reward = False
    eval_env.seed(args.seed + 1000)
    model = build_model(args, venv)
    per_env = max(1, args.n_envs)
    evaluator = EvalCallback(
        eval_env, n_eval_episodes=args.eval_episodes, eval_freq=max(1, args.eval_freq // per_env),
        log_path=str(out / "eval"), deterministic=True, verbose=0,
    )  # fmt: skip
    checkpoints = CheckpointCallback(
        max(1, args.checkpoint_freq // per_env), str(out / "checkpoints"), "model",
        save_vecnormalize=args.normalize,
    )  # fmt: skip
    callbacks: list[BaseCallback] = [evaluator, checkpoints]
    if args.time_limit:
        callbacks.append(StopAfter(60 * args.time_limit))
    start = time.perf_counter()
    model.learn(args.timesteps, callback=callbacks, progress_bar=args.progress)
    wall = time.perf_counter() - start
    normalizer = (
        learned.ObservationNormalizer.from_vec_normalize(venv)
        if isinstance(venv, VecNormalize)
        else None
    )
    venv.close()
    eval_env.close()
    run = {
        "algo": args.algo,
        "env_id": args.env,
        "env_kwargs": args.env_kwargs,
        "wrappers": [{"name": s.name, "kwargs": s.kwargs} for s in specs],
        "normalizer": normalizer.to_json() if normalizer else None,
        "command": command_line(),
        "budget": {
            "timesteps": int(model.num_timesteps),
            "timesteps_asked": args.timesteps,
            "time_limit_min": args.time_limit,
            "n_envs": args.n_envs,
            "vec_env": args.vec_env,
            "seed": args.seed,
            "net_arch": args.net_arch,
        },  # fmt: skip
        "wall_time_s": round(wall, 1),
        "machine": f"{os.cpu_count()} CPU cores, torch threads {torch.get_num_threads()}",
        "eval_curve": eval_curve(evaluator),
    }
    learned.save(model, out / "model.zip", run)
    policy = learned.LearnedPolicy(model, action_maps(specs), normalizer, run)
    return policy, run


def eval_curve(evaluator: EvalCallback) -> list[dict[str, float]]:
    """Timesteps vs success rate and mean (raw-env) return of every evaluation."""
    rows = zip(evaluator.evaluations_timesteps, evaluator.evaluations_results,
               evaluator.evaluations_successes or [[]] * len(evaluator.evaluations_timesteps),
               strict=True)  # fmt: skip
    return [
        {"timesteps": int(t), "success_rate": float(np.mean(s)) if s else float("nan"),
         "mean_return": float(np.mean(r)), "std_return": float(np.std(r))}
        for t, r, s in rows
    ]  # fmt: skip


def command_line() -> str:
    return shlex.join(["python", "scripts/train_rl.py", *sys.argv[1:]])


def baseline(env_id: str, spec: str) -> Policy:
    """``spec`` as a policy; "cfgd" and "pgd" mean :class:`policies.AntipodalPolicy` on
    Antipodal envs, else anything ``scripts/benchmark.py`` takes."""
    from reflex_envs.benchmarking import resolve_policy

    if "Antipodal" in env_id and spec in ("cfgd", "pgd"):
        from policies import AntipodalPolicy

        return AntipodalPolicy(spec)
    return resolve_policy(spec)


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
    """Success rate and mean return against training steps, side by side."""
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


def load_policy(spec: str) -> learned.LearnedPolicy:
    return learned.load_file(spec) if spec.endswith(".zip") else learned.load(spec)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    torch.set_num_threads(1)
    out = args.out or Path(tempfile.mkdtemp(prefix="train_rl_"))
    if args.evaluate:
        try:
            policy = load_policy(args.evaluate)
        except (FileNotFoundError, ValueError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        summary = {k: policy.info.get(k) for k in ("command", "budget", "wall_time_s", "final")}
        run = {"model": args.evaluate, "env_id": args.env or policy.info["env_id"],
               "command": command_line(), "training": summary}  # fmt: skip
    else:
        policy, run = train(args, out)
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
        learned.save(policy.model, out / "model.zip", run)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(run, indent=2) + "\n")
    if args.plot:
        plot_curve(policy.info, args.plot)
        print(f"figure in {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
