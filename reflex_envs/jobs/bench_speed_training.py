"""bench_speed's vector-env and training figures: make_vec against one process, and the shipped
recipe's env stack and training run (see :mod:`reflex_envs.jobs.bench_speed`)."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np

import reflex_envs  # noqa: F401  (registers the environments)
from reflex_envs.benchmarking import resolve_policy
from reflex_envs.benchmarking.speed import (
    CLOCK,
    Figures,
    StepTimer,
    env_step_us,
    median_us,
    pipe_round_trip_ns,
)


def vector_envs(figures: Figures, steps: int, seed: int, rounds: int = 3) -> None:
    """Agent steps through gym.make_vec (sync and async, 2 envs) against the same two episodes
    stepped in turn by one env each in this process, random joint actions, interleaved in
    ``rounds`` blocks (medians). Beside them what explains the async figure: the env step inside
    the async workers against the same step here, a pipe round trip, async with one env (the
    cost of a worker process without parallel work), and one async vector step against the
    slower worker's env call in it."""
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, (steps, 2, 16)).astype(np.float32)
    actions[:, :, 15] = -1.0
    pair = [StepTimer(gym.make("ReflexEnvs/Grasp-v0")) for _ in range(2)]
    for k, env in enumerate(pair):
        env.reset(seed=seed + k)
    vecs = {mode: gym.make_vec("ReflexEnvs/Grasp-v0", 2, vectorization_mode=mode,
                               wrappers=[StepTimer]) for mode in ("sync", "async")}  # fmt: skip
    vecs["async1"] = gym.make_vec("ReflexEnvs/Grasp-v0", 1, vectorization_mode="async")
    for vec in vecs.values():
        vec.reset(seed=seed)
    per_step: dict[str, list[float]] = {"pair": [], "sync": [], "async": [], "async1": []}
    async_ns: list[int] = []  # each async vector step on its own
    block = max(1, steps // rounds)
    for r in range(rounds):
        start = CLOCK()
        for i in range(r * block, (r + 1) * block):
            for k, env in enumerate(pair):
                *_, terminated, truncated, _ = env.step(actions[i, k])
                if terminated or truncated:
                    env.reset()
        per_step["pair"].append((CLOCK() - start) / (2 * block) / 1e3)
        for mode, vec in vecs.items():
            start = CLOCK()
            for i in range(r * block, (r + 1) * block):
                t0 = CLOCK()
                vec.step(actions[i, : vec.num_envs])
                if mode == "async":
                    async_ns.append(CLOCK() - t0)
            per_step[mode].append((CLOCK() - start) / (vec.num_envs * block) / 1e3)
    in_worker = np.concatenate(vecs["async"].get_attr("step_ns"))
    # per vector step (after the first reset), the slower worker's step or autoreset
    slowest = np.max([calls[1:] for calls in vecs["async"].get_attr("call_ns")], axis=0)
    here = np.concatenate([env.step_ns for env in pair])
    for env in (*vecs.values(), *pair):
        env.close()
    in_turn = "grasp_two_envs_in_turn_step_us"
    figures.add(in_turn, "Grasp-v0, two envs in turn in one process, per step",
                float(np.median(per_step["pair"])), "us")  # fmt: skip
    figures.add("grasp_sync2_step_us", "Grasp-v0, make_vec sync x2, per agent step",
                float(np.median(per_step["sync"])), "us", in_turn)  # fmt: skip
    figures.add("grasp_async2_step_us", "Grasp-v0, make_vec async x2, per agent step",
                float(np.median(per_step["async"])), "us", in_turn)  # fmt: skip
    figures.add("grasp_env_step_here_us", "Grasp-v0 env.step in this process, median",
                median_us(here), "us")  # fmt: skip
    figures.add("grasp_async2_worker_step_us", "Grasp-v0 env.step in an async worker, median",
                median_us(in_worker), "us", "grasp_env_step_here_us")  # fmt: skip
    figures.add("pipe_round_trip_us", "multiprocessing Pipe round trip, 1 byte, median",
                median_us(pipe_round_trip_ns(2000)), "us", "grasp_env_step_here_us")  # fmt: skip
    figures.add("grasp_async1_step_us", "make_vec async x1 (no parallel work), per step",
                float(np.median(per_step["async1"])), "us", in_turn)  # fmt: skip
    figures.add("grasp_async2_vec_step_us", "make_vec async x2, one vector step, median",
                median_us(async_ns), "us", "grasp_env_step_here_us")  # fmt: skip
    figures.add("grasp_async2_slowest_us", "the slower async worker's env call per vector step",
                median_us(slowest), "us", "grasp_async2_vec_step_us")  # fmt: skip


RECIPE = "ppo_grasp"
"""The shipped model whose training command the throughput figures rerun."""


def recipe_run() -> dict:
    """The training-run JSON of the shipped :data:`RECIPE` model (its command and wrappers)."""
    return resolve_policy(RECIPE).info


def recipe_stack(figures: Figures, run: dict, steps: int, seed: int) -> None:
    """The recipe's env stack (its wrappers on Grasp-v0) in one process: random agent actions,
    fast-forwarded lifts and resets included."""
    from reflex_envs.envs.wrappers import WrapperSpec, wrap

    specs = [WrapperSpec(w["name"], w["kwargs"]) for w in run["wrappers"]]
    env = wrap(gym.make(run["env_id"], **run["env_kwargs"]), specs)
    figures.add("recipe_stack_step_us", f"{RECIPE} env stack, one process, per agent step",
                env_step_us(env, steps, seed), "us")  # fmt: skip
    env.close()


def training(figures: Figures, checks: dict, run: dict, timesteps: int) -> None:
    """The shipped recipe's training command (its envs, wrappers and PPO settings) for
    ``timesteps`` agent steps, evaluations and checkpoints off: with train_rl's default
    ``--vec-env dummy`` and with the recipe's recorded ``--vec-env``, which train the same model
    bit for bit. Checked: the policy's parameters and the frozen observation normaliser's per-key
    mean and variance (what is saved with the model), not the normaliser's sample count or its
    return statistics."""
    import shlex
    import tempfile

    import torch

    from reflex_envs.training.cli import COMMAND, parse_args
    from reflex_envs.training.run import configure_torch, train

    argv = shlex.split(run["command"])[len(COMMAND.split()) :]
    drop = {"--timesteps", "--time-limit", "--eval-freq", "--checkpoint-freq", "--final-episodes",
            "--baselines", "--out", "--json", "--plot", "--verbose", "--vec-env"}  # fmt: skip
    kept = [a for i, a in enumerate(argv) if a not in drop and (i == 0 or argv[i - 1] not in drop)]
    off = str(10 * timesteps)  # beyond the run: no evaluation, no checkpoint
    configure_torch()  # as train_rl.py does
    recorded = run["budget"]["vec_env"]
    trained_values, per_step = {}, {}
    for kind in dict.fromkeys(("dummy", recorded)):
        with tempfile.TemporaryDirectory(prefix="bench_speed_train_") as out:
            args = parse_args([*kept, "--vec-env", kind, "--timesteps", str(timesteps),
                               "--eval-freq", off, "--checkpoint-freq", off,
                               "--final-episodes", "0", "--out", out])  # fmt: skip
            policy, trained = train(args, Path(out), "bench_speed")
        normalizer = policy.normalizer.to_json() if policy.normalizer else None
        trained_values[kind] = (policy.model.policy.state_dict(), normalizer)
        per_step[kind] = 1e6 * trained["wall_time_s"] / trained["budget"]["timesteps"]
    figures.add("train_dummy_step_us",
                f"train_rl {RECIPE} recipe ({args.n_envs} dummy envs, the default), per agent step",
                per_step["dummy"], "us", "recipe_stack_step_us")  # fmt: skip
    if recorded != "dummy":
        figures.add(f"train_{recorded}_step_us",
                    f"train_rl {RECIPE} recipe ({args.n_envs} {recorded} envs, as recorded)",
                    per_step[recorded], "us", "train_dummy_step_us")  # fmt: skip
        (a, norm_a), (b, norm_b) = trained_values["dummy"], trained_values[recorded]
        checks[f"train_dummy_{recorded}_same_parameters"] = float(
            a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
        )
        checks[f"train_dummy_{recorded}_same_normalizer"] = float(norm_a == norm_b)
