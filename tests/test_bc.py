"""Behaviour cloning and DAgger relabelling on recorded demonstrations; the shipped bc models."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from policies import learned
from policies.registry import cfgd
from reflex_envs.benchmarking import resolve_policy
from reflex_envs.envs.grasp_interface import LIFT_INDEX
from reflex_envs.learned import load_file, save
from reflex_envs.training import bc_cli
from reflex_envs.training.bc import BCConfig, as_learned_policy, fit, make_policy
from reflex_envs.training.bc_data import Demonstrations, from_dataset, from_episodes, until_lift
from reflex_envs.training.dagger import RelabelJob, relabel, relabel_episode

minari = pytest.importorskip("minari")

ENV = "ReflexEnvs/GraspSlippery-v0"
SHORT = {"max_episode_seconds": 0.4}
BC_MODELS = [n for n in learned.available() if learned.model_info(n)["algo"] == "bc"]


@pytest.fixture(scope="module")
def demo_dataset(tmp_path_factory: pytest.TempPathFactory):
    """Two short cfgd episodes in a temporary Minari root (kept set for the module)."""
    from reflex_envs.datasets import record_dataset

    root = tmp_path_factory.mktemp("minari")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MINARI_DATASETS_PATH", str(root))
        dataset = record_dataset("cfgd", ENV, 2, "tests/bc-v0", seed=3, env_kwargs=SHORT)
        yield root, dataset


def _episode(n: int, lift_at: int | None) -> tuple[dict, np.ndarray]:
    obs = {"qpos": np.arange(n + 1, dtype=np.float32)[:, None] * np.ones((1, 15), np.float32)}
    actions = np.full((n, 16), 0.2, np.float32)
    actions[:, LIFT_INDEX] = -1.0
    if lift_at is not None:
        actions[lift_at:, LIFT_INDEX] = 1.0
    return obs, actions


def test_demonstrations_stop_at_the_lift_request() -> None:
    assert until_lift(_episode(10, 4)[1]) == 5 and until_lift(_episode(10, None)[1]) == 10
    demos = from_episodes([_episode(10, 4), _episode(6, None)])
    assert len(demos) == 11 and demos.episodes == 2 and demos.lift_requests == 1
    assert demos.observations["qpos"][4, 0] == 4.0  # the observation the lift answered
    whole = from_episodes([_episode(10, 4)], cut_at_lift=False)
    assert len(whole) == 10 and whole.lift_requests == 6
    assert len(demos + whole) == 21 and (demos + whole).episodes == 3
    with pytest.raises(ValueError, match="no episodes"):
        from_episodes([])


def test_from_dataset_keeps_the_recorded_steps(demo_dataset) -> None:
    _, dataset = demo_dataset
    demos = from_dataset(dataset, successful_only=False)
    first = dataset[0]
    n0 = until_lift(first.actions)
    assert np.array_equal(demos.actions[:n0], first.actions[:n0])
    assert np.array_equal(demos.observations["tactile_force"][:n0],
                          first.observations["tactile_force"][:n0])  # fmt: skip
    with pytest.raises(ValueError, match="no episodes"):  # 0.4 s: no lift, no success
        from_dataset(dataset, successful_only=True)


def _fitted(demos: Demonstrations, epochs: int = 40):
    env = gym.make(ENV)
    config = BCConfig(net_arch=(64, 64), epochs=epochs, batch_size=64, validation_fraction=0.2)
    policy = make_policy(env.observation_space, env.action_space, config)
    normalizer = demos.normalizer()
    return policy, normalizer, fit(policy, demos, normalizer, config)


def test_fit_lowers_the_loss_and_predicts_raw_actions(demo_dataset) -> None:
    _, dataset = demo_dataset
    demos = from_dataset(dataset, successful_only=False)
    policy, normalizer, report = _fitted(demos)
    assert report.train_loss[-1] < 0.5 * report.train_loss[0]
    assert report.validation_loss[-1] < report.validation_loss[0]
    assert report.train_steps + report.validation_steps == len(demos)
    bc = as_learned_policy(policy, normalizer)
    obs = {k: v[10] for k, v in demos.observations.items()}
    action, _ = bc.predict(obs)
    assert action.shape == (16,) and action.dtype == np.float32
    assert np.abs(action - demos.actions[10]).max() < 0.5  # it follows the expert's command
    batch, _ = bc.predict({k: v[:4] for k, v in demos.observations.items()})
    assert batch.shape == (4, 16)


def test_a_saved_model_loads_as_a_benchmark_policy(demo_dataset, tmp_path: Path) -> None:
    _, dataset = demo_dataset
    demos = from_dataset(dataset, successful_only=False)
    policy, normalizer, _ = _fitted(demos, epochs=2)
    path = save(policy, tmp_path / "bc.zip", {
        "algo": "bc", "env_id": ENV, "env_kwargs": {}, "wrappers": [],
        "normalizer": normalizer.to_json()})  # fmt: skip
    loaded = resolve_policy(str(path))
    obs = {k: v[:8] for k, v in demos.observations.items()}
    expected, _ = as_learned_policy(policy, normalizer).predict(obs)
    assert np.array_equal(loaded.predict(obs)[0], expected)
    assert np.array_equal(load_file(path).predict(obs)[0], expected)


def test_dagger_labels_are_the_experts_answers_along_the_learners_episode(
    demo_dataset, tmp_path: Path
) -> None:
    _, dataset = demo_dataset
    demos = from_dataset(dataset, successful_only=False)
    policy, normalizer, _ = _fitted(demos, epochs=2)
    path = save(policy, tmp_path / "learner.zip", {
        "algo": "bc", "env_id": ENV, "env_kwargs": SHORT, "wrappers": [],
        "normalizer": normalizer.to_json()})  # fmt: skip
    episode = relabel_episode(RelabelJob(str(path), "cfgd", ENV, SHORT, 12))
    n = len(episode.expert_actions)
    assert episode.observations["qpos"].shape == (n + 1, 15)
    shadow = cfgd()  # the expert fed the same observations in order gives the same labels
    shadow.reset()
    for t in range(n):
        label, _ = shadow.predict({k: v[t] for k, v in episode.observations.items()})
        assert np.array_equal(label, episode.expert_actions[t]), t
    learner = load_file(path)  # and the observations are the learner's episode
    env = gym.make(ENV, **SHORT)
    obs, _ = env.reset(seed=12)
    for t in range(n):
        for k in obs:
            assert np.array_equal(obs[k], episode.observations[k][t]), (t, k)
        obs, *_ = env.step(learner.predict(obs)[0])
    one, _ = relabel(str(path), "cfgd", ENV, SHORT, [12, 13], workers=1)
    assert np.array_equal(one.actions[:n], episode.expert_actions) and one.episodes == 2


def test_the_training_command_writes_loadable_rounds(demo_dataset, tmp_path: Path, capsys,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    root, _ = demo_dataset
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    out = tmp_path / "bc"
    argv = ["--dataset", "tests/bc-v0", "--all-episodes", "--epochs", "2", "--net-arch", "32",
            "--dagger-rounds", "1", "--dagger-episodes", "1", "--dagger-epochs", "1",
            "--out", str(out)]  # fmt: skip
    assert bc_cli.main(argv) == 0
    assert "round 1:" in capsys.readouterr().out
    run = json.loads((out / "round1.json").read_text())
    assert run["algo"] == "bc" and run["dataset"]["id"] == "tests/bc-v0"
    assert [r["round"] for r in run["rounds"]] == [0, 1]
    assert run["rounds"][0]["learner_on_next_seeds"]["first_seed"] == 5000
    assert run["rounds"][1]["steps"] > run["rounds"][0]["steps"]
    assert run["env_kwargs"]["max_episode_seconds"] == 0.4
    assert isinstance(resolve_policy(str(out / "round1.zip")), learned.LearnedPolicy)
    assert bc_cli.main(["--dataset", "tests/none-v0", "--out", str(out)]) == 2
    with pytest.raises(SystemExit):
        bc_cli.parse_args(["--dataset", "x-v0", "--net-arch", "a,b"])


@pytest.mark.parametrize("name", BC_MODELS)
def test_shipped_bc_models_load_by_name_and_record_their_training(name: str) -> None:
    info = learned.model_info(name)
    assert (learned.MODELS_DIR / f"{name}.zip").stat().st_size < 5_000_000
    assert info["command"].startswith("reflex-train-bc --dataset")
    assert info["wall_time_s"] <= 30 * 60
    assert info["dataset"]["episodes"] >= 100 and info["rounds"][0]["steps"] > 10_000
    policy = resolve_policy(name)
    env = gym.make(info["env_id"], **info["env_kwargs"])
    obs, _ = env.reset(seed=0)
    for _ in range(10):
        action, _ = policy.predict(obs)
        assert env.action_space.contains(action)
        obs, *_ = env.step(action)


def test_bc_grasp_is_shipped() -> None:
    assert "bc_grasp" in BC_MODELS
