"""Minari datasets of benchmark episodes: recording, metadata, faithful replay, the CLI.

Every dataset is written under a temporary MINARI_DATASETS_PATH (nothing lands in ~/.minari).
Episodes are short (a 0.4 s time limit) so the recordings take seconds.
"""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from reflex_envs.benchmarking import benchmark_jobs
from reflex_envs.benchmarking.backends import LocalBackend
from reflex_envs.datasets import (
    StepRecorder,
    episode_record,
    record_dataset,
    record_job,
    replay_episode,
)
from reflex_envs.datasets.metadata import VERSIONED_PACKAGES
from reflex_envs.datasets.replay import compare, replay_steps
from reflex_envs.datasets.writer import DatasetWriter, dataset_path
from reflex_envs.jobs import record_dataset as job

minari = pytest.importorskip("minari")

ENV = "ReflexEnvs/GraspSlippery-v0"
SHORT = {"max_episode_seconds": 0.4}
"""80 steps: the fingertips close and touch; enough to exercise every observation key."""


@pytest.fixture(scope="module")
def root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("minari")


@pytest.fixture(autouse=True)
def local_datasets(root: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    return root


@pytest.fixture(scope="module")
def small(root: Path):
    """Three short cfgd episodes (seeds 7-9) of the slippery regime, recorded in-process."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MINARI_DATASETS_PATH", str(root))
        return record_dataset("cfgd", ENV, 3, "tests/small-v0", seed=7, env_kwargs=SHORT)


def _arrays(dataset) -> list[dict[str, np.ndarray]]:
    out = []
    for ep in dataset.iterate_episodes():
        out.append({**{f"obs/{k}": v for k, v in ep.observations.items()},
                    "actions": ep.actions, "rewards": ep.rewards,
                    "terminations": ep.terminations, "truncations": ep.truncations})  # fmt: skip
    return out


def test_minari_reads_the_dataset_with_the_env_spaces_and_no_privileged_state(small) -> None:
    dataset = minari.load_dataset("tests/small-v0")
    env = gym.make(ENV, **SHORT)
    assert dataset.total_episodes == 3
    assert dataset.observation_space == env.observation_space
    assert dataset.action_space == env.action_space
    for ep in dataset.iterate_episodes():
        assert set(ep.observations) == set(env.observation_space.spaces)  # no object pose
        assert len(ep.actions) == len(ep.rewards) == len(ep.observations["qpos"]) - 1 == 80
        assert ep.actions.dtype == np.float32 and ep.observations["qpos"].dtype == np.float32
        assert ep.truncations[-1] and not ep.terminations.any()  # the 0.4 s limit
    recovered = dataset.recover_environment()
    assert recovered.spec.id == ENV and recovered.spec.kwargs["friction"] == 0.4
    assert recovered.unwrapped.max_episode_seconds == 0.4


def test_metadata_records_versions_the_recording_and_each_outcome(small) -> None:
    meta = small.storage.metadata
    recording = meta["recording"]
    assert set(recording["versions"]) == set(VERSIONED_PACKAGES)
    assert recording["versions"]["minari"] == minari.__version__
    assert f"mujoco=={recording['versions']['mujoco']}" in meta["requirements"]
    assert recording["policy"] == "cfgd" and recording["seeds"] == "7-9"
    assert meta["algorithm_name"] == "cfgd"
    episodes = list(small.storage.get_episode_metadata(range(3)))
    assert [m["seed"] for m in episodes] == [7, 8, 9]
    for m in episodes:
        record = episode_record(m)
        assert record["seed"] == m["seed"] and record["policy"] == m["policy"] == "cfgd"
        assert record["outcome"] == m["outcome"] == "time limit"
        assert json.loads(m["regime"]) == record["env_kwargs"]
        assert record["env_kwargs"]["friction"] == 0.4


def test_replaying_the_actions_from_the_seed_gives_the_same_observations(small) -> None:
    for i in range(small.total_episodes):
        check = replay_episode(small, i)
        assert check.identical and check.first_mismatch is None, (i, check)


def test_replay_finds_a_changed_action() -> None:
    env = gym.make(ENV, **SHORT)
    recorded = record_job(benchmark_jobs(["cfgd"], [ENV], 1, 3, SHORT)[0]).steps
    actions = recorded.actions.copy()
    actions[40, 8] = -actions[40, 8] if actions[40, 8] else 0.5  # a finger joint, step 40
    check = compare(recorded, replay_steps(env, 3, actions))
    assert not check.observations_equal and check.first_mismatch == 41


def test_a_recorded_episode_is_the_benchmark_episode() -> None:
    jobs = benchmark_jobs(["vanilla"], [ENV], 2, 11, SHORT)
    from reflex_envs.benchmarking.episodes import run_job

    for j in jobs:
        assert record_job(j).record.metrics() == run_job(j).metrics()  # NaN as None


def test_the_dataset_does_not_depend_on_the_worker_count(small) -> None:
    two = record_dataset("cfgd", ENV, 3, "tests/two-workers-v0", seed=7, env_kwargs=SHORT,
                         workers=2)  # fmt: skip
    one, other = _arrays(small), _arrays(two)
    assert len(one) == len(other) == 3
    for a, b in zip(one, other, strict=True):
        assert a.keys() == b.keys()
        for key in a:
            assert np.array_equal(a[key], b[key]), key
    metas = [list(d.storage.get_episode_metadata(range(3))) for d in (small, two)]
    assert [episode_record(m) for m in metas[0]] == [episode_record(m) for m in metas[1]]


def test_the_writer_puts_episodes_in_order_whatever_order_they_arrive() -> None:
    jobs = benchmark_jobs(["vanilla"], [ENV], 3, 20, SHORT)
    episodes = [record_job(j) for j in jobs]
    env = gym.make(ENV, **SHORT)
    writer = DatasetWriter("tests/order-v0", env, "vanilla", 20, 3)
    writer.add(2, episodes[2])
    assert writer.written == 0
    writer.add(0, episodes[0])
    assert writer.written == 1
    with pytest.raises(ValueError, match="given twice"):
        writer.add(0, episodes[0])
    with pytest.raises(RuntimeError, match="1 of 3"):
        writer.close()
    writer.add(1, episodes[1])
    dataset = writer.close()
    seeds = [m["seed"] for m in dataset.storage.get_episode_metadata(range(3))]
    assert seeds == [20, 21, 22]
    assert np.array_equal(dataset[2].actions, episodes[2].steps.actions)


def test_the_recorder_sends_and_keeps_the_action_in_the_space_dtype() -> None:
    env = StepRecorder(gym.make(ENV, **SHORT))
    env.reset(seed=0)
    action = np.full(16, 0.1, dtype=np.float64)  # 0.1 is not a float32
    action[15] = -1.0
    env.step(action)
    steps = env.steps()
    assert steps.actions.dtype == np.float32 and steps.actions[0, 0] == np.float32(0.1)
    assert len(steps) == 1 and steps.observations["qpos"].shape == (2, 15)


class _StopAfterOneCell(LocalBackend):
    def run(self, cells, workers, task=None):
        iterator = super().run(cells, workers, task)
        yield next(iterator)
        raise KeyboardInterrupt


def test_an_interrupted_recording_leaves_no_dataset() -> None:
    with pytest.raises(KeyboardInterrupt):
        record_dataset("vanilla", ENV, 4, "tests/stopped-v0", env_kwargs=SHORT,
                       backend=_StopAfterOneCell())  # fmt: skip
    assert not dataset_path("tests/stopped-v0").exists()


def test_bad_input_fails_before_any_episode_and_writes_nothing(small, capsys) -> None:
    with pytest.raises(ValueError, match="exists already"):
        record_dataset("cfgd", ENV, 1, "tests/small-v0", env_kwargs=SHORT)
    assert minari.load_dataset("tests/small-v0").total_episodes == 3  # untouched
    with pytest.raises(ValueError, match="Malformed dataset ID"):
        record_dataset("cfgd", ENV, 1, "no version", env_kwargs=SHORT)
    with pytest.raises(ValueError, match="friction"):
        record_dataset("cfgd", ENV, 1, "tests/bad-regime-v0", env_kwargs={"friction": -1.0})
    assert not dataset_path("tests/bad-regime-v0").exists()
    assert job.main(["--policy", "nope", "--episodes", "1", "--dataset-id", "tests/x-v0"]) == 2
    assert "unknown policy 'nope'" in capsys.readouterr().err
    assert not dataset_path("tests/x-v0").exists()
    with pytest.raises(SystemExit):
        job.parse_args(["--episodes", "0"])


def test_the_command_records_a_dataset(capsys) -> None:
    argv = ["--policy", "vanilla", "--env", ENV, "--episodes", "2", "--seed", "5",
            "--dataset-id", "tests/cli-v0", "--friction", "0.5", "--no-progress"]  # fmt: skip
    assert job.main(argv) == 0
    out = capsys.readouterr().out
    assert "tests/cli-v0: 2 episodes" in out and "seeds 5-6" in out
    dataset = minari.load_dataset("tests/cli-v0")
    assert dataset.recover_environment().spec.kwargs["friction"] == 0.5
    assert dataset.storage.metadata["recording"]["command"].startswith("reflex-record-dataset")
    assert replay_episode(dataset, 1).identical


def test_default_dataset_id_names_env_and_policy() -> None:
    assert job.default_dataset_id("cfgd", ENV) == "reflex-envs/graspslippery-cfgd-v0"
    spec_id = job.default_dataset_id("models/x.zip", ENV)
    assert spec_id == "reflex-envs/graspslippery-models-x-zip-v0"
