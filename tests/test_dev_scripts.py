"""The development tools: episode digests that catch a changed episode, and the step profile."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _script(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_episode_digests_are_reproducible_and_catch_a_changed_episode(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    digests = _script("episode_digests")
    monkeypatch.setattr(digests, "CASES", digests.CASES[-2:])  # the two Antipodal episodes
    path = tmp_path / "digests.json"
    assert digests.main(["--record", str(path)]) == 0
    assert digests.main(["--check", str(path)]) == 0
    assert "2 of 2 episodes the same bit for bit" in capsys.readouterr().out
    recorded = json.loads(path.read_text())
    name = next(iter(recorded["episodes"]))
    recorded["episodes"][name]["sha256"] = "0" * 64
    path.write_text(json.dumps(recorded))
    assert digests.main(["--check", str(path)]) == 1
    assert "1 of 2 episodes the same bit for bit" in capsys.readouterr().out


def test_step_profile_times_every_stage(tmp_path: Path) -> None:
    profile = _script("profile_reflex_step")
    path = tmp_path / "profile.json"
    assert profile.main(["--episodes", "1", "--json", str(path)]) == 0
    record = json.loads(path.read_text())
    assert record["predict_calls"] > 100 and record["lift_steps"] > 100
    for column in record["predict"].values():
        assert column["predict"] > column["QP step (track)"] > column["piqp update + solve"] > 0
    lift = record["lift_step"]
    parts = sum(us for stage, us in lift.items() if stage != "env step")
    assert lift["env step"] > lift["physics (5 substeps + mj_forward)"] > 0
    assert 0.5 * lift["env step"] < parts < 1.2 * lift["env step"]


def test_step_profile_restores_what_it_patches() -> None:
    import reflex_envs.envs.grasp as grasp_module
    from reflex_envs.envs.lift_outcome import LiftRun

    before = (grasp_module.step_joint_velocity, grasp_module.ideal_reading, LiftRun.command)
    _script("profile_reflex_step").lift_profile(episodes=1, seed=0)
    assert (grasp_module.step_joint_velocity, grasp_module.ideal_reading, LiftRun.command) == before
