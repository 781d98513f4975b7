"""The package installs as a wheel with its assets, and registers its envs on import."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import gymnasium as gym
import pytest

import reflex_envs
from reflex_envs.registration import ENV_SPECS

ROOT = Path(__file__).resolve().parents[1]


def test_every_registered_id_makes_an_env() -> None:
    """Every id builds; every simulated one also resets (the hardware one needs a server,
    which tests/test_hardware_env.py starts)."""
    for env_id in ENV_SPECS:
        env = gym.make(env_id)
        if "Hardware" not in env_id:
            env.reset(seed=0)
        env.close()


def test_make_from_a_bare_interpreter_elsewhere(tmp_path: Path) -> None:
    code = (
        "import gymnasium as gym; "
        "env = gym.make('reflex_envs:ReflexEnvs/Antipodal-v0'); "
        "obs, info = env.reset(seed=0); print(sorted(obs))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=False
    )
    assert done.returncode == 0, done.stderr
    assert "contact_point" in done.stdout


def test_import_and_make_load_neither_pinocchio_nor_policies(tmp_path: Path) -> None:
    """Pinocchio (and coal) load only when their kinematics backend is asked for."""
    code = (
        "import sys, gymnasium as gym, reflex_envs; "
        "gym.make('ReflexEnvs/Grasp-v0').reset(seed=0); "
        "print(sorted(m for m in ('pinocchio', 'coal', 'policies') if m in sys.modules)); "
        "from reflex_envs.control import PinocchioKinematics; "
        "print(PinocchioKinematics.__module__, 'pinocchio' in sys.modules)"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=False
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == [
        "[]",
        "reflex_envs.control.kinematics.pinocchio_backend True",
    ]


def test_assets_are_found_through_the_package() -> None:
    from importlib.resources import files

    assert files("reflex_envs.assets").joinpath("README.md").is_file()
    assert reflex_envs.__version__


@pytest.mark.slow
def test_wheel_ships_packages_and_assets(tmp_path: Path) -> None:
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-w",
            str(tmp_path),
            str(ROOT),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    (wheel,) = tmp_path.glob("reflex_envs-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    required = {"reflex_envs/py.typed", "reflex_envs/assets/arm_hand.xml"}
    # Every module of both packages, wherever it lives in the source tree.
    for top in ("reflex_envs", "policies"):
        required |= {p.relative_to(ROOT).as_posix() for p in (ROOT / top).rglob("*.py")}
    required |= {f"reflex_envs/assets/{p.name}" for p in (ROOT / "assets").iterdir() if p.is_file()}
    missing = sorted(required - names)
    assert not missing, f"missing from {wheel.name}: {missing}"
    assert not any(n.startswith(("tests/", "scripts/")) for n in names)
    (entry_points,) = [n for n in names if n.endswith(".dist-info/entry_points.txt")]
    declared = zipfile.ZipFile(wheel).read(entry_points).decode()
    assert "[reflex_envs.policies]" in declared and "cfgd = policies.registry:cfgd" in declared
