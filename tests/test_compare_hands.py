"""scripts/compare_hands.py: rates per hand and the paired McNemar test on shared seeds."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _episode(policy: str, env: str, seed: int, success: bool, survived: bool | None) -> dict:
    return {
        "policy": policy,
        "env": env,
        "seed": seed,
        "is_success": success,
        "disturbance_survived": survived,
    }


def test_compare_hands_pairs_seeds_and_counts_discordant_pairs(tmp_path: Path) -> None:
    a, b = "ReflexEnvs/GraspSlippery-v0", "ReflexEnvs/Grasp3FSlippery-v0"
    # cfgd: A survives seeds 0-9, B only 0-1 (8 pairs where only A survived); B has a seed
    # (10) that A lacks, which counts in B's rate but not in the pairs.
    episodes = [_episode("cfgd", a, s, True, True) for s in range(10)]
    episodes += [_episode("cfgd", b, s, True, s < 2) for s in range(11)]
    episodes += [_episode("vanilla", a, s, s < 5, None) for s in range(10)]
    path = tmp_path / "runs.json"
    path.write_text(json.dumps({"episodes": episodes}))
    done = subprocess.run(
        [sys.executable, "scripts/compare_hands.py", str(path), "--a", a, "--b", b,
         "--versus", "vanilla"],
        cwd=ROOT, capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert f"| cfgd | {a} | 10 | 100 % (69.2-100.0) | 100 % (69.2-100.0) |" in lines
    assert f"| cfgd | {b} | 11 | 100 % (71.5-100.0) | 18 % (2.3-51.8) |" in lines
    assert f"| vanilla | {a} | 10 | 50 % (18.7-81.3) | 50 % (18.7-81.3) |" in lines
    assert "| cfgd | 10 | 2 | 8 | 0 | 0 | 0.00781 |" in lines  # 2 * 0.5 ** 8
    assert not any(line.startswith("| vanilla | 10 |") for line in lines)  # no B episodes
    assert f"| {a}: cfgd | 10 | 5 | 5 | 0 | 0 | 0.0625 |" in lines  # cfgd vs vanilla on A
    first = subprocess.run(
        [sys.executable, "scripts/compare_hands.py", str(path), "--a", a, "--b", b,
         "--seeds", "0:4"],
        cwd=ROOT, capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert f"| cfgd | {b} | 5 | 100 % (47.8-100.0) | 40 % (5.3-85.3) |" in first.stdout
    missing = subprocess.run(
        [sys.executable, "scripts/compare_hands.py", str(path), "--a", a, "--b", "X-v0"],
        cwd=ROOT, capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert missing.returncode == 2 and "no episodes of ['X-v0']" in missing.stderr
