"""The package installs as a wheel with its assets, and registers its envs on import."""

from __future__ import annotations

import configparser
import json
import os
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path
from typing import NamedTuple

import gymnasium as gym
import pytest

import reflex_envs
from reflex_envs.registration import ENV_SPECS

ROOT = Path(__file__).resolve().parents[1]


VECTORS = ("fingertip_pos", "tactile_point", "tactile_force", "contact_point", "contact_normal")
GRASP_KEYS = {
    **dict.fromkeys(("qpos", "qvel"), (15,)),
    **dict.fromkeys(VECTORS, (2, 3)),
    "fingertip_quat": (2, 4),
    "tactile_prob": (2,),
}
"""The documented Grasp observation (docs/environments.md), written out independently."""
GRASP3F_KEYS = {
    **dict.fromkeys(("qpos", "qvel"), (19,)),
    **dict.fromkeys(VECTORS, (3, 3)),
    "fingertip_quat": (3, 4),
    "tactile_prob": (3,),
}
"""The three-finger hand's (docs/environments.md, "Three-finger hand")."""
ANTIPODAL_KEYS = {"contact_point": (2, 3), "contact_normal": (2, 3), "grasp_angle": (2,)}


def test_every_registered_id_makes_the_documented_env() -> None:
    """Every id builds the documented spaces with its registered kwargs; every simulated one
    resets into its observation space and draws only its own object families (the hardware
    one needs a server, which tests/test_hardware_env.py starts; its spaces are Grasp-v0's)."""
    grasp = gym.make("ReflexEnvs/Grasp-v0")
    for env_id, spec in ENV_SPECS.items():
        env = gym.make(env_id)
        assert env.spec.id == env_id
        antipodal = env_id == "ReflexEnvs/Antipodal-v0"
        three = spec["kwargs"].get("hand") == "three_finger"
        keys = ANTIPODAL_KEYS if antipodal else GRASP3F_KEYS if three else GRASP_KEYS
        assert {k: s.shape for k, s in env.observation_space.spaces.items()} == keys, env_id
        action = (2, 3) if antipodal else (20,) if three else (16,)
        assert env.action_space.shape == action, env_id
        assert (env.action_space.low == -1).all() and (env.action_space.high == 1).all()
        if "Hardware" in env_id:
            assert env.observation_space == grasp.observation_space
        else:
            obs, _ = env.reset(seed=0)
            assert env.observation_space.contains(obs), env_id
        if "objects" in spec["kwargs"]:
            families = spec["kwargs"]["objects"]
            assert env.unwrapped.families == families
            for seed in range(2):
                env.reset(seed=seed)
                assert env.unwrapped.setup.obj.family in families
        env.close()


def _python(code: str, cwd: Path) -> subprocess.CompletedProcess:
    """``code`` in a fresh interpreter, in ``cwd``."""
    return subprocess.run(
        [sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True, check=False
    )


def test_make_from_a_bare_interpreter_elsewhere(tmp_path: Path) -> None:
    code = (
        "import gymnasium as gym; "
        "env = gym.make('reflex_envs:ReflexEnvs/Antipodal-v0'); "
        "obs, info = env.reset(seed=0); print(sorted(obs))"
    )
    done = _python(code, tmp_path)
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
    done = _python(code, tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == [
        "[]",
        "reflex_envs.control.kinematics.pinocchio_backend True",
    ]


def test_assets_are_found_through_the_package() -> None:
    from importlib.resources import files

    assert files("reflex_envs.assets").joinpath("README.md").is_file()
    assert reflex_envs.__version__


CONSOLE_SCRIPTS = {
    "reflex-benchmark": "reflex_envs.jobs.benchmark:main",
    "reflex-table1": "reflex_envs.jobs.reproduce_table1:main",
    "reflex-train": "reflex_envs.training.cli:main",
    "reflex-robot-server": "reflex_envs.jobs.sim_robot_server:main",
    "reflex-deploy": "reflex_envs.jobs.deploy_hardware:main",
    "reflex-bench-speed": "reflex_envs.jobs.bench_speed:main",
    "reflex-record-video": "reflex_envs.jobs.record_video:main",
    "reflex-record-dataset": "reflex_envs.jobs.record_dataset:main",
    "reflex-train-bc": "reflex_envs.training.bc_cli:main",
    "reflex-check-robot-server": "reflex_envs.hardware.conformance:main",
}


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The wheel of this checkout, built without build isolation (offline)."""
    out = tmp_path_factory.mktemp("wheel")
    done = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-w", str(out),
         str(ROOT)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    (built,) = out.glob("reflex_envs-*.whl")
    return built


@pytest.mark.slow
def test_wheel_ships_packages_and_assets(wheel: Path) -> None:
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


class WheelInstall(NamedTuple):
    """A venv holding only the wheel (dependencies from this interpreter's site-packages)."""

    bin_dir: Path
    work: Path
    env: dict[str, str]

    def run(self, script: str, *args: str) -> subprocess.CompletedProcess:
        """``script`` (a console script of the wheel) with ``args``, in the folder ``work``."""
        return subprocess.run(
            [str(self.bin_dir / script), *args], cwd=self.work, env=self.env,
            capture_output=True, text=True, timeout=120, check=False,
        )  # fmt: skip


@pytest.fixture(scope="module")
def wheel_install(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> WheelInstall:
    """The wheel installed (no dependencies) into a fresh venv, the checkout off the path."""
    root = tmp_path_factory.mktemp("wheel_install")
    venv.create(root / "venv", with_pip=False)
    bin_dir = root / "venv" / ("Scripts" if sys.platform == "win32" else "bin")
    purelib = subprocess.run(
        [bin_dir / "python", "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True, text=True, check=True,
    ).stdout.strip()  # fmt: skip
    # A plain path entry: the dependencies, without running the .pth hooks of an editable install.
    Path(purelib, "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    done = subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(bin_dir / "python"), "install",
         "--no-deps", "--no-index", "--quiet", str(wheel)],
        env=env, capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    (root / "elsewhere").mkdir()
    where = subprocess.run(
        [bin_dir / "python", "-c", "import reflex_envs; print(reflex_envs.__file__)"],
        cwd=root / "elsewhere", env=env, capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert where.stdout.startswith(str(root / "venv")), where.stderr
    return WheelInstall(bin_dir, root / "elsewhere", env)


@pytest.mark.slow
def test_wheel_lists_every_console_script(wheel: Path) -> None:
    entry_points = configparser.ConfigParser()
    entry_points.read_string(
        zipfile.ZipFile(wheel).read(f"{wheel.name.split('-py3')[0]}.dist-info/entry_points.txt")
        .decode()
    )  # fmt: skip
    assert dict(entry_points["console_scripts"]) == CONSOLE_SCRIPTS


@pytest.mark.slow
def test_wheel_console_scripts_run_from_another_folder(wheel_install: WheelInstall) -> None:
    """Every console script of the installed wheel answers --help, and Table I runs."""
    for name in CONSOLE_SCRIPTS:
        done = wheel_install.run(name, "--help")
        assert done.returncode == 0, f"{name}: {done.stderr}"
        assert done.stdout.startswith(f"usage: {name}"), done.stdout
    done = wheel_install.run("reflex-table1", "--trials", "3", "--json", "t.json")
    assert done.returncode == 0, done.stderr
    assert json.loads((wheel_install.work / "t.json").read_text())["torus"]["cfgd"] == 1.0
