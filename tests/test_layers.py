"""One-way layers: ``reflex_envs`` never imports ``policies``; named policies, ours and a third
party's, reach the benchmark through the ``reflex_envs.policies`` entry-point group."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from reflex_envs.benchmarking import PolicySpecError, policy_specs, resolve_policy
from reflex_envs.benchmarking.policy_specs import ENTRY_POINT_GROUP, named_policies

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ["vanilla", "pgd", "cfgd", "close25", "close10", "antipodal_pgd", "antipodal_cfgd",
           "antipodal_cfgd_spread", "antipodal_cfgd_nullspread", "antipodal_cfgd_barrier"]

PLUGIN = '''
import numpy as np


class HoldPolicy:
    """Holds the hand still and requests the lift at once."""

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        action = np.zeros(16, dtype=np.float32)
        action[15] = 1.0
        return action, state


def make_hold_policy():
    return HoldPolicy()
'''


def _run(code: str, extra_path: Path | None = None) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    if extra_path is not None:
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(extra_path), env.get("PYTHONPATH")]))
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True, text=True, env=env, check=False, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    return done


def test_core_imports_and_make_load_no_policies() -> None:
    done = _run(
        """
        import sys
        import gymnasium as gym
        import reflex_envs
        import reflex_envs.benchmarking
        gym.make("ReflexEnvs/Grasp-v0").reset(seed=0)
        print(sorted(m for m in sys.modules if m == "policies" or m.startswith("policies.")))
        """
    )
    assert done.stdout.strip() == "[]"


def _module_names(node: ast.AST) -> list[str]:
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names]
    if isinstance(node, ast.ImportFrom):
        return [node.module or ""]
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return [node.value.split(":")[0]] if ":" in node.value else [node.value]
    return []


def test_no_import_or_string_in_reflex_envs_names_policies() -> None:
    """No import statement and no string literal (an import string, a module name) in
    reflex_envs/ names the ``policies`` package or one of its modules (a dict key such as the
    benchmark JSON's "policies" names a field, not a module)."""
    offenders = []
    for path in sorted((ROOT / "reflex_envs").rglob("*.py")):
        tree = ast.parse(path.read_text())
        keys = {id(k) for d in ast.walk(tree) if isinstance(d, ast.Dict) for k in d.keys}
        for node in ast.walk(tree):
            if id(node) in keys:
                continue
            for name in _module_names(node):
                if name == "policies" or name.startswith("policies."):
                    offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}: {name!r}")
    assert not offenders, offenders


CORE = ("envs", "sim", "control", "sensors", "geometry", "hardware")
"""Subpackages below the benchmark and training layers."""


def test_core_never_imports_the_benchmark_or_training_layer() -> None:
    upper = ("reflex_envs.benchmarking", "reflex_envs.training")
    offenders = []
    for sub in CORE:
        for path in sorted((ROOT / "reflex_envs" / sub).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text())):
                for name in _module_names(node):
                    if name.startswith(upper):
                        offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}: {name!r}")
    assert not offenders, offenders


def test_our_named_policies_are_entry_points() -> None:
    from policies import learned

    named = named_policies()
    for name in [*SHIPPED, *learned.available()]:
        assert named[name].entry_point == f"policies.registry:{name}", name
    for name in SHIPPED:
        policy = resolve_policy(name)
        assert hasattr(policy, "predict"), name


def test_unknown_name_lists_the_entry_points() -> None:
    with pytest.raises(PolicySpecError, match=r"valid: .*cfgd.*close25.*vanilla.*MODULE:ATTR"):
        resolve_policy("no_such_policy")


def test_without_installed_metadata_the_error_says_what_to_install(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(policy_specs, "entry_points", lambda group: [])
    with pytest.raises(PolicySpecError, match=r"valid: PATH.zip.*install reflex-envs"):
        resolve_policy("cfgd")


def test_third_party_entry_point_runs_in_the_benchmark_by_name(tmp_path: Path) -> None:
    """A package installed beside reflex-envs (its module and its ``*.dist-info`` with
    ``entry_points.txt`` on sys.path, as pip leaves them) adds a policy name."""
    (tmp_path / "hold_plugin").mkdir()
    (tmp_path / "hold_plugin" / "__init__.py").write_text(PLUGIN)
    dist = tmp_path / "hold_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: hold-plugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(
        f"[{ENTRY_POINT_GROUP}]\nhold = hold_plugin:make_hold_policy\n"
    )
    done = _run(
        """
        from reflex_envs.benchmarking import run_benchmark, valid_specs
        assert "hold" in valid_specs(), valid_specs()
        (record,) = run_benchmark(["hold"], ["ReflexEnvs/GraspBox-v0"], 1)
        print(record.policy, record.lifted, record.steps)
        """,
        extra_path=tmp_path,
    )
    policy, lifted, steps = done.stdout.split()
    assert (policy, lifted) == ("hold", "True") and int(steps) >= 1


def test_training_cli_imports_without_torch_and_baselines_come_from_the_registry() -> None:
    done = _run(
        """
        import sys
        from reflex_envs.training import cli, evaluate
        print(any(m in sys.modules for m in ("torch", "stable_baselines3", "policies")))
        print(type(evaluate.baseline("ReflexEnvs/Antipodal-v0", "cfgd")).__name__)
        print(type(evaluate.baseline("ReflexEnvs/Grasp-v0", "cfgd")).__name__)
        """
    )
    assert done.stdout.split() == ["False", "AntipodalPolicy", "ReflexPolicy"]
