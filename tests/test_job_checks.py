"""The jobs check extras, output paths, env ids and rendering before their first episode."""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest

import reflex_envs  # noqa: F401  (registers the environments)
from reflex_envs import extras
from reflex_envs.cli import seed_ranges, unwritable_reason
from reflex_envs.jobs import (
    bench_speed,
    benchmark,
    deploy_hardware,
    record_video,
    reproduce_table1,
    sim_robot_server,
)
from reflex_envs.registration import HARDWARE_ENDPOINT, grasp_env_ids
from reflex_envs.training import cli as training_cli

ROOT = Path(__file__).resolve().parents[1]
JOBS = (benchmark, reproduce_table1, sim_robot_server, deploy_hardware, bench_speed, record_video)
EXTRA_DISTRIBUTIONS = {
    "zmq": "pyzmq",
    "msgspec": "msgspec",
    "matplotlib": "matplotlib",
    "imageio": "imageio",
    "stable_baselines3": "stable-baselines3",
    "ray": "ray",
}
"""Import name -> distribution name, for the modules the jobs check."""


RENDER_VARIABLES = ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY", "PYOPENGL_PLATFORM")


def _python(
    code: str, cwd: Path, unset: tuple[str, ...] = (), **env: str
) -> subprocess.CompletedProcess:
    """``code`` in a fresh interpreter in ``cwd``, without the variables ``unset``, plus ``env``."""
    base = {k: v for k, v in os.environ.items() if k not in unset}
    return subprocess.run(
        [sys.executable, "-c", code], cwd=cwd, env={**base, **env}, capture_output=True,
        text=True, timeout=120, check=False,
    )  # fmt: skip


def _exit(main, *argv: str) -> int | str | None:
    """The exit status of ``main(argv)`` when it stops in argument checking."""
    with pytest.raises(SystemExit) as stopped:
        main(list(argv))
    return stopped.value.code


def _error(capsys: pytest.CaptureFixture[str], main, *argv: str) -> str:
    assert _exit(main, *argv) == 2
    return capsys.readouterr().err


@pytest.fixture
def without(monkeypatch: pytest.MonkeyPatch):
    """``without("zmq", ...)``: those modules look uninstalled to the extras check."""

    def hide(*modules: str) -> None:
        real = extras.importlib.util.find_spec
        monkeypatch.setattr(
            extras.importlib.util, "find_spec", lambda m: None if m in modules else real(m)
        )

    return hide


def test_every_checked_module_belongs_to_the_extra_it_names() -> None:
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    optional = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]
    pattern = re.compile(r'check_extra\(\s*parser,\s*"(\w+)",((?:\s*"\w+",)+)')
    calls = [m for job in JOBS for m in pattern.finditer(Path(job.__file__).read_text())]
    assert len(calls) >= 6
    for call in calls:
        extra, modules = call.group(1), re.findall(r'"(\w+)"', call.group(2))
        listed = {re.split(r"[<>=\[; ]", r)[0] for r in optional[extra]}
        assert {EXTRA_DISTRIBUTIONS[m] for m in modules} <= listed, call.group(0)


def test_install_hint_names_the_extra_for_wheel_and_checkout() -> None:
    with pytest.raises(extras.MissingExtraError) as caught:
        extras.require_extra("plots", "surely_not_installed_module", purpose="--plots")
    message = str(caught.value)
    assert 'pip install "reflex-envs[plots]"' in message
    assert 'pip install -e ".[plots]"' in message
    assert "surely_not_installed_module" in message


def test_missing_extras_are_named_before_any_work(capsys, without, tmp_path: Path) -> None:
    without("matplotlib", "imageio", "zmq", "msgspec")
    err = _error(capsys, benchmark.main, "--plots", str(tmp_path))
    assert "--plots needs the 'plots' extra" in err and "reflex-envs[plots]" in err
    err = _error(capsys, reproduce_table1.main, "--plots", str(tmp_path))
    assert "reflex-envs[plots]" in err
    err = _error(capsys, record_video.main, "--out", str(tmp_path / "a.mp4"))
    assert "reflex-record-video needs the 'plots' extra (imageio not installed)" in err
    for job in (sim_robot_server, deploy_hardware):
        err = _error(capsys, job.main)
        assert "needs the 'hardware' extra (zmq, msgspec not installed)" in err
        assert 'pip install "reflex-envs[hardware]"' in err
    assert "reflex-envs[hardware]" in _error(capsys, bench_speed.main)
    assert bench_speed.parse_args(["--hardware-seconds", "0"]).hardware_seconds == 0


def test_help_works_without_any_extra(tmp_path: Path) -> None:
    """--help imports no extra: each job's --help in an interpreter where none can import."""
    blocked = ("zmq", "msgpack", "msgspec", "matplotlib", "imageio", "stable_baselines3", "torch")
    code = (
        "import sys\n"
        f"for m in {blocked!r}: sys.modules[m] = None\n"
        "import importlib\n"
        f"for job in {[j.__name__ for j in JOBS]!r}:\n"
        "    try:\n"
        "        importlib.import_module(job).main(['--help'])\n"
        "    except SystemExit as stop:\n"
        "        print('EXIT', job, stop.code)\n"
    )
    done = _python(code, tmp_path)
    assert done.returncode == 0, done.stderr
    exits = [line.split()[1:] for line in done.stdout.splitlines() if line.startswith("EXIT ")]
    assert exits == [[job.__name__, "0"] for job in JOBS]


def test_learned_policies_and_training_without_the_rl_extra(tmp_path: Path) -> None:
    code = (
        "import sys\n"
        "sys.modules['stable_baselines3'] = sys.modules['torch'] = None\n"
        "from reflex_envs.jobs import benchmark\n"
        "print('EXIT', benchmark.main(['--policies', 'ppo_grasp', '--episodes', '1']))\n"
        "from reflex_envs.training import cli\n"
        "try:\n"
        "    cli.main(['--smoke'])\n"
        "except SystemExit as stop:\n"
        "    print('EXIT', stop.code)\n"
    )
    done = _python(code, tmp_path)
    assert done.returncode == 0, done.stderr
    assert [line for line in done.stdout.splitlines() if line.startswith("EXIT")] == [
        "EXIT 2",
        "EXIT 2",
    ]
    first, second = done.stderr.strip().splitlines()[0], done.stderr.strip().splitlines()[-1]
    assert "stable-baselines3" in first and 'pip install "reflex-envs[rl]"' in first
    assert "reflex-train needs the 'rl' extra" in second


def test_unwritable_outputs_are_rejected_before_any_episode(capsys, tmp_path: Path) -> None:
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    err = _error(capsys, benchmark.main, "--json", str(a_file / "out.json"))
    assert f"--json {a_file / 'out.json'}: {a_file} is not a folder" in err
    err = _error(capsys, benchmark.main, "--plots", str(a_file))
    assert "exists and is not a folder" in err
    err = _error(capsys, reproduce_table1.main, "--json", str(tmp_path))
    assert "exists and is a folder" in err
    err = _error(capsys, bench_speed.main, "--json", str(a_file / "b.json"))
    assert "is not a folder" in err
    err = _error(capsys, record_video.main, "--out", str(a_file / "v.mp4"))
    assert "--out" in err and "is not a folder" in err
    for job in (sim_robot_server, deploy_hardware):
        assert "is not a folder" in _error(capsys, job.main, "--json", str(a_file / "s.json"))
    err = _error(capsys, training_cli.main, "--smoke", "--out", str(a_file))
    assert "--out" in err and "exists and is not a folder" in err
    assert unwritable_reason(tmp_path / "new" / "deeper" / "out.json") is None
    assert not (tmp_path / "new").exists()  # checking creates nothing


def test_benchmark_and_recorder_take_only_grasp_ids(capsys) -> None:
    grasp = grasp_env_ids()
    assert "ReflexEnvs/Grasp-v0" in grasp
    assert not {"ReflexEnvs/Antipodal-v0", "ReflexEnvs/GraspHardware-v0"} & set(grasp)
    assert all(gym.spec(e).entry_point == "reflex_envs.envs.grasp:GraspEnv" for e in grasp)
    for env_id in ("ReflexEnvs/Antipodal-v0", "ReflexEnvs/GraspHardware-v0", "Nope-v0"):
        err = _error(capsys, benchmark.main, "--envs", f"ReflexEnvs/Grasp-v0,{env_id}")
        assert f"--envs: unsupported env ids [{env_id!r}]; valid: {', '.join(grasp)}" in err
        err = _error(capsys, record_video.main, "--env", env_id)
        assert f"--env: unsupported env ids [{env_id!r}]" in err
    _exit(benchmark.main, "--help")
    listed = capsys.readouterr().out
    assert "GraspHardware" not in listed and "Antipodal" not in listed.split("--envs")[-1]


def test_hardware_endpoint_default_is_the_transports() -> None:
    from reflex_envs.hardware.transport import DEFAULT_ENDPOINT

    assert HARDWARE_ENDPOINT == DEFAULT_ENDPOINT
    args = sim_robot_server.parse_args([])
    assert f"tcp://{args.host}:{args.port}" == DEFAULT_ENDPOINT


def _headless(code: str, tmp_path: Path, **env: str) -> subprocess.CompletedProcess:
    """``code`` in a fresh interpreter without a display or MUJOCO_GL, plus ``env``."""
    return _python(code, tmp_path, unset=RENDER_VARIABLES, **env)


MAKE = (
    "import gymnasium as gym, reflex_envs\n"
    "from reflex_envs.rendering import RenderingUnavailableError\n"
    "for mode in ('rgb_array', 'human'):\n"
    "    try:\n"
    "        env = gym.make('ReflexEnvs/Grasp-v0', render_mode=mode, width=64, height=48)\n"
    "        env.reset(seed=0)\n"
    "        print(mode, 'rendered', env.render().shape)\n"
    "    except RenderingUnavailableError as exc:\n"
    "        print(mode, 'raised:', exc)\n"
)


def test_rendering_without_a_backend_raises_what_to_set(tmp_path: Path) -> None:
    done = _headless(MAKE, tmp_path)
    assert done.returncode == 0, done.stderr
    rgb, human = done.stdout.splitlines()
    assert rgb.startswith("rgb_array raised:") and "set MUJOCO_GL=egl or osmesa" in rgb
    assert human.startswith("human raised:") and "no display" in human


def test_rendering_with_egl_and_a_late_mujoco_gl(tmp_path: Path) -> None:
    done = _headless(MAKE, tmp_path, MUJOCO_GL="egl")
    assert done.returncode == 0, done.stderr
    rgb, human = done.stdout.splitlines()
    assert rgb == "rgb_array rendered (48, 64, 3)"
    assert human.startswith("human raised:")  # still no display for a window
    late = "import mujoco, os; os.environ['MUJOCO_GL'] = 'egl'\n" + MAKE
    done = _headless(late, tmp_path)
    assert done.returncode == 0, done.stderr
    assert "MUJOCO_GL=egl was set after mujoco was imported" in done.stdout.splitlines()[0]


def test_seed_ranges_read_inclusive_ranges_and_name_a_bad_part() -> None:
    seeds = seed_ranges("3-5,10,20:21")
    assert [s for s in range(30) if s in seeds] == [3, 4, 5, 10, 20, 21]
    assert 3_999_999_999 in seed_ranges("0-4000000000")
    for bad in ("5-3", "a-b", "1-2,", "-1-3", "1.5", "5-", "5:"):
        with pytest.raises(argparse.ArgumentTypeError, match="is no seed range"):
            seed_ranges(bad)
