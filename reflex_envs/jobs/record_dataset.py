"""Record episodes of any benchmark policy into a local Minari dataset (offline learning data).

Episode k has seed ``--seed + k``, a fresh env and a fresh policy, exactly as in
reflex-benchmark; each step keeps the raw env's ``Dict`` observation (no privileged state), the
action it received, the reward and the termination and truncation flags; each episode's metadata
keeps its seed, policy, regime and benchmark record (outcome, angle at lift, success after the
disturbance). The dataset's metadata keeps the recording and the versions of reflex-envs,
mujoco, gymnasium, minari and numpy. Datasets are local: under ``MINARI_DATASETS_PATH`` if set,
else ``~/.minari/datasets``; the dataset is the same whatever ``--workers`` and ``--backend``.

Policy specs as in reflex-benchmark: vanilla, pgd, cfgd, close25, PATH.zip, MODULE:ATTR, or a
shipped model name. Regime flags as in reflex-benchmark (unset: the env id's own).

    reflex-record-dataset --policy cfgd --env ReflexEnvs/GraspSlippery-v0 --episodes 500 \\
        --seed 0 --dataset-id reflex-envs/graspslippery-cfgd-v0 --workers 2
    MINARI_DATASETS_PATH=data/minari reflex-record-dataset --policy vanilla --episodes 20
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time

import gymnasium as gym

from reflex_envs.benchmarking import PolicySpecError
from reflex_envs.benchmarking.backends import make_backend
from reflex_envs.benchmarking.regime_args import (
    add_backend_arguments,
    add_policy_and_env_arguments,
    add_regime_arguments,
    check_backend_arguments,
    regime_kwargs,
)
from reflex_envs.cli import check_env_ids, check_extra, docstring_parser
from reflex_envs.extras import MissingExtraError
from reflex_envs.registration import grasp_env_ids


def default_dataset_id(policy: str, env_id: str) -> str:
    """``reflex-envs/<env name>-<policy>-v0`` (lower case; non-word characters as dashes)."""
    name = "".join(c if c.isalnum() else "-" for c in f"{gym.spec(env_id).name}-{policy}")
    return f"reflex-envs/{name.lower().strip('-')}-v0"


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = docstring_parser(__doc__)
    add_policy_and_env_arguments(parser, "ReflexEnvs/GraspSlippery-v0")
    parser.add_argument("--episodes", type=int, default=100, help="episodes (seeds) to record")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    parser.add_argument("--dataset-id", help="Minari id, (namespace/)name-vN; default "
                        "reflex-envs/<env name>-<policy>-v0")  # fmt: skip
    add_backend_arguments(parser)
    add_regime_arguments(parser)
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    if args.episodes < 1 or args.workers < 1:
        parser.error("--episodes and --workers must be at least 1")
    check_env_ids(parser, "--env", [args.env], grasp_env_ids())
    check_extra(parser, "datasets", "minari", "h5py", purpose="reflex-record-dataset")
    check_backend_arguments(parser, args)
    args.dataset_id = args.dataset_id or default_dataset_id(args.policy, args.env)
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    from reflex_envs.datasets import record_dataset

    command = shlex.join(["reflex-record-dataset", *(sys.argv[1:] if argv is None else argv)])
    start = time.perf_counter()
    try:
        backend = make_backend(args.backend, args.ray_address)
        dataset = record_dataset(
            args.policy, args.env, args.episodes, args.dataset_id, args.seed,
            regime_kwargs(args), args.workers, backend, progress=not args.no_progress,
            command=command,
        )  # fmt: skip
    except (PolicySpecError, MissingExtraError, ValueError, TypeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\ninterrupted: no dataset written", file=sys.stderr)
        return 130
    wall = time.perf_counter() - start
    successes = sum(bool(m["is_success"]) for m in dataset.storage.get_episode_metadata(
        range(dataset.total_episodes)))  # fmt: skip
    print(f"{dataset.spec.dataset_id}: {dataset.total_episodes} episodes, {dataset.total_steps} "
          f"steps ({args.policy} on {args.env}, seeds {args.seed}-{args.seed + args.episodes - 1}"
          f"; {successes} lift successes) in {wall:.1f} s with {args.workers} worker(s), "
          f"at {dataset.storage.data_path.parent}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
