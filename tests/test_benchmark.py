"""The benchmark library and its scripts: statistics, JSON, determinism, specs, smoke runs."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from reflex_envs.benchmarking import (
    ALL_FAMILIES,
    EpisodeRecord,
    PolicySpecError,
    format_outcomes,
    format_table,
    iqr,
    median,
    policy_specs,
    register_policy,
    resolve_policy,
    results_json,
    run_benchmark,
    summarize,
)
from reflex_envs.benchmarking import frames as frames_module
from reflex_envs.envs.grasp_interface import N_JOINTS, encode_action, in_contact

ROOT = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent
SCRIPTED = f"{Path(__file__).stem}:CurlPolicy"
"""This module's scripted policy as a MODULE:ATTR spec (importable with tests/ on the path)."""
RECORD_KEYS = {
    "policy",
    "env",
    "episodes",
    "successes",
    "lifts",
    "success_rate",
    "angle_at_lift_deg_median",
    "angle_at_lift_deg_iqr",
    "time_to_lift_s_median",
    "displacement_m_median",
    "env_kwargs",
    "success_ci95",
    "hold_slip_mm_median",
}


class CurlPolicy:
    """Curl both fingers (MCP and PIP at 15 % of their speed limit); lift once both sense touch."""

    def reset(self) -> None:
        """Stateless; here for the Policy contract."""

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        if np.all(in_contact(observation["tactile_prob"])):
            return encode_action(np.zeros(N_JOINTS), lift=True), state
        fractions = np.zeros(N_JOINTS)
        fractions[[8, 9, 12, 13]] = 0.15
        return encode_action(fractions, lift=False), state


def _record(policy="p", family="box", success=True, angle=10.0, time_s=1.0, disp=0.01):
    lifted = math.isfinite(time_s)
    return EpisodeRecord(
        policy=policy, env="ReflexEnvs/Grasp-v0", seed=0, object_family=family, object_size=0,
        is_success=success, lifted=lifted, angle_at_lift_deg=angle,
        measured_angle_at_lift_deg=angle, time_to_lift_s=time_s, displacement_m=disp, steps=10,
        outcome="lift test" if lifted else "time limit",
    )  # fmt: skip


# ------------------------------------------------------------------ statistics
def test_median_and_iqr_ignore_nan_and_are_nan_when_empty() -> None:
    assert median([3.0, math.nan, 1.0, 2.0]) == 2.0
    assert iqr([1.0, 2.0, 3.0, 4.0, 5.0, math.nan]) == pytest.approx(2.0)  # q75 4 - q25 2
    assert math.isnan(median([math.nan])) and math.isnan(iqr([]))


def test_summary_counts_no_lift_as_failure_and_excludes_it_from_medians() -> None:
    nan = math.nan
    records = [
        _record(angle=10.0, time_s=1.0, disp=0.01),
        _record(angle=30.0, time_s=3.0, disp=0.03, success=False),
        _record(angle=nan, time_s=2.0, disp=0.02, success=False),  # lifted, no two contacts
        _record(angle=nan, time_s=nan, disp=0.5, success=False),  # never lifted
        _record(family="cylinder", angle=5.0, time_s=0.5, disp=0.0),
    ]
    (box, cylinder, everything) = summarize(records, by_family=True)
    assert (box.family, cylinder.family, everything.family) == ("box", "cylinder", ALL_FAMILIES)
    assert (box.episodes, box.successes, box.lifts) == (4, 1, 3)
    assert box.success_rate == 0.25
    assert box.angle_at_lift_deg_median == 20.0  # of 10 and 30
    assert box.angle_at_lift_deg_iqr == pytest.approx(10.0)  # q75 25 - q25 15
    assert box.time_to_lift_s_median == 2.0  # of 1, 3, 2
    assert box.displacement_m_median == pytest.approx(0.025)  # every episode
    assert everything.episodes == 5 and everything.success_rate == pytest.approx(0.4)
    assert everything.angle_at_lift_deg_median == 10.0
    assert summarize(records) == [everything]


def test_summary_of_no_lift_is_undefined_not_zero() -> None:
    (summary,) = summarize([_record(angle=math.nan, time_s=math.nan, success=False)])
    assert summary.success_rate == 0.0 and summary.lifts == 0
    assert math.isnan(summary.angle_at_lift_deg_median)
    assert math.isnan(summary.time_to_lift_s_median)
    assert " - " in format_table([summary]) + " "


def test_results_json_schema_and_null_for_undefined() -> None:
    records = [_record(), _record(policy="q", angle=math.nan, time_s=math.nan, success=False)]
    document = results_json(records, {"seed": 0})
    text = json.dumps(document, allow_nan=False)  # raises on a stray NaN
    loaded = json.loads(text)
    assert set(loaded) == {"records", "by_family", "episodes", "settings"}
    assert [r["policy"] for r in loaded["records"]] == ["p", "q"]
    assert all(set(r) == RECORD_KEYS for r in loaded["records"])
    assert all(set(r) == RECORD_KEYS | {"family"} for r in loaded["by_family"])
    q = loaded["records"][1]
    assert q["angle_at_lift_deg_median"] is None and q["success_rate"] == 0.0
    assert loaded["episodes"][1]["time_to_lift_s"] is None and len(loaded["episodes"]) == 2


def test_format_table_has_a_row_per_policy_and_family() -> None:
    table = format_table(summarize([_record(), _record(family="cylinder")], by_family=True))
    rows = table.splitlines()[3:]
    assert [r.split()[1] for r in rows] == ["box", "cylinder", ALL_FAMILIES]
    assert "100%" in rows[0] and "10.0" in rows[0]


def test_format_outcomes_splits_lift_tests_into_held_and_dropped() -> None:
    nan = math.nan
    records = [
        _record(),
        _record(success=False),
        _record(success=False, angle=nan, time_s=nan),  # time limit
        _record(policy="q"),
    ]
    table = format_outcomes(records).splitlines()
    assert table[0] == "ReflexEnvs/Grasp-v0"
    assert table[1].split() == ["policy", "episodes", "held", "dropped", "time", "limit",
                                "knocked", "away", "physics", "diverged"]  # fmt: skip
    assert table[3].split() == ["p", "3", "1", "1", "1", "0", "0"]
    assert table[4].split() == ["q", "1", "1", "0", "0", "0", "0"]


# ------------------------------------------------------------------ policy specs
def test_unknown_spec_lists_the_valid_ones() -> None:
    with pytest.raises(PolicySpecError, match="valid: .*cfgd.*pgd.*vanilla.*PATH.zip"):
        resolve_policy("not-a-policy")


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("no_such_module_xyz:Policy", "cannot import"),
        (f"{Path(__file__).stem}:_record", "no predict"),
        ("missing/model.zip", "no such file"),
        ("bogus:model.zip", "unknown SB3 algorithm"),
    ],
)
def test_bad_specs_raise_domain_errors(spec: str, message: str) -> None:
    with pytest.raises(PolicySpecError, match=message):
        resolve_policy(spec)


def test_module_attr_spec_and_registered_plugin_resolve(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(HERE))
    assert isinstance(resolve_policy(SCRIPTED), CurlPolicy)
    monkeypatch.setattr(policy_specs, "POLICY_REGISTRY", {})
    register_policy("curl", SCRIPTED)
    assert isinstance(resolve_policy("curl"), CurlPolicy)
    register_policy("cfgd", SCRIPTED)  # shadows the entry point in this process
    assert isinstance(resolve_policy("cfgd"), CurlPolicy)
    with pytest.raises(ValueError, match="module:attr"):
        register_policy("curl", "no-colon")


def test_sb3_zip_resolves_by_trying_algorithms_and_runs(tmp_path: Path) -> None:
    sb3 = pytest.importorskip("stable_baselines3")
    import gymnasium as gym

    env = gym.make("ReflexEnvs/GraspBox-v0")
    model = sb3.SAC("MultiInputPolicy", env, learning_starts=0, buffer_size=10, seed=0)
    path = tmp_path / "sac_box.zip"
    model.save(path)
    env.close()
    assert isinstance(resolve_policy(str(path)), sb3.SAC)  # PPO is tried first and rejects it
    assert isinstance(resolve_policy(f"sac:{path}"), sb3.SAC)
    (record,) = run_benchmark([f"sac:{path}"], ["ReflexEnvs/GraspBox-v0"], 1)
    assert record.object_family == "box" and record.steps > 0


# ------------------------------------------------------------------ episodes
def test_records_are_identical_with_one_or_two_workers() -> None:
    kwargs = {"policies": {"curl": CurlPolicy()}, "envs": ["ReflexEnvs/GraspCylinder-v0"]}
    kwargs |= {"episodes": 2, "seed": 7, "trace_episodes": 1}
    serial = run_benchmark(**kwargs, workers=1)
    parallel = run_benchmark(**kwargs, workers=2)
    assert [r.seed for r in serial] == [7, 8]
    assert [r.metrics() for r in serial] == [r.metrics() for r in parallel]
    np.testing.assert_array_equal(serial[0].trace.true_angle_deg, parallel[0].trace.true_angle_deg)
    assert serial[1].trace is None
    first = serial[0]
    assert first.lifted and first.outcome == "lift test" and first.object_family == "cylinder"
    assert 0.0 < first.time_to_lift_s < 2.0 and 0.0 < first.angle_at_lift_deg < 90.0
    assert first.trace.both_contact.any() and len(first.trace.t_s) == first.steps + 1
    assert first.angle_at_lift_deg != serial[1].angle_at_lift_deg  # seeds differ


def test_benchmark_rejects_unknown_env_and_spec() -> None:
    with pytest.raises(ValueError, match="unsupported env ids.*valid: ReflexEnvs/Grasp-v0"):
        run_benchmark(["vanilla"], ["ReflexEnvs/Nope-v0"], 1)
    for other in ("ReflexEnvs/Antipodal-v0", "ReflexEnvs/GraspHardware-v0"):  # registered
        with pytest.raises(ValueError, match="unsupported env ids") as caught:
            run_benchmark(["vanilla"], [other], 1)
        assert other not in str(caught.value).partition("valid:")[2]
    with pytest.raises(PolicySpecError):
        run_benchmark(["nope"], ["ReflexEnvs/Grasp-v0"], 1)


def test_mp4_without_ffmpeg_falls_back_to_gif(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(frames_module, "ffmpeg_available", lambda: False)
    frames = [np.full((32, 48, 3), 40 * k, dtype=np.uint8) for k in range(4)]
    with pytest.warns(UserWarning, match="imageio-ffmpeg"):
        path = frames_module.write_video(frames, tmp_path / "clip.mp4", fps=20)
    assert path == tmp_path / "clip.gif"
    assert iio.imread(path, index=None).shape[0] == 4
    assert iio.immeta(path)["duration"] == 50  # [ms]
    with pytest.raises(ValueError, match="not supported"):
        frames_module.write_video(frames, tmp_path / "clip.avi", fps=20)


# ------------------------------------------------------------------ scripts
def _run_script(*args: str) -> subprocess.CompletedProcess:
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]),
    }
    return subprocess.run(
        [sys.executable, *args], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120,
        check=False,
    )  # fmt: skip


def _assert_png(path: Path) -> None:
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert path.stat().st_size > 10_000


def test_benchmark_script_smoke(tmp_path: Path) -> None:
    out = tmp_path / "bench.json"
    done = _run_script("scripts/benchmark.py", "--smoke", "--policies", SCRIPTED,
                       "--json", str(out), "--plots", str(tmp_path))  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "angle@lift med [deg]" in done.stdout and "all" in done.stdout
    (record,) = json.loads(out.read_text())["records"]
    assert set(record) == RECORD_KEYS and record["episodes"] == 1
    for name in ("fig9_angle_at_lift.png", "fig12_angle_over_time.png", "fig10_key_frames.png"):
        _assert_png(tmp_path / name)


def test_benchmark_script_rejects_unknown_policy() -> None:
    done = _run_script("scripts/benchmark.py", "--smoke", "--policies", "nope")
    assert done.returncode == 2 and "valid: " in done.stderr
    assert {"vanilla", "pgd", "cfgd", "close25"} <= set(done.stderr.split("valid: ")[1].split(", "))


def test_record_video_script_smoke(tmp_path: Path) -> None:
    out = tmp_path / "episode.gif"
    done = _run_script("scripts/record_video.py", "--smoke", "--policy", SCRIPTED,
                       "--out", str(out))  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert out.read_bytes()[:6] == b"GIF89a"
    video = iio.imread(out, index=None)
    assert video.shape[0] > 5 and video.shape[1:] == (144, 192, 3)
    assert video.std() > 5  # not a blank frame
