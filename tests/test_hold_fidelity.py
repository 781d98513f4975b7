"""The flicker counter and contact trace count what happened; a hold creeps under 0.5 mm/s."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from reflex_envs.sim.contact_trace import (
    ContactTrace,
    flicker_summary,
    gap_lengths,
    single_substep_gaps,
)

ROOT = Path(__file__).resolve().parents[1]

BALL_ON_BOX = """
<mujoco>
  <option timestep="0.001" cone="elliptic" impratio="10"/>
  <worldbody>
    <body name="tip" pos="0 0 0.0099">
      <freejoint/>
      <geom name="tip" type="sphere" size="0.01" mass="0.1" solref="0.004 1"
            solimp="0.95 0.99 0.001" priority="1"/>
    </body>
    <body name="object" pos="0 0 -0.02">
      <geom name="object" type="box" size="0.05 0.05 0.02"/>
    </body>
    <body name="other" pos="0.3 0 0.0099">
      <freejoint/>
      <geom name="other" type="sphere" size="0.01" mass="0.1"/>
    </body>
  </worldbody>
</mujoco>
"""


def test_gaps_mark_single_substep_losses_only() -> None:
    force = np.array([[2.0, 1.0], [0.0, 1.0], [2.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 0.0]])
    gaps = single_substep_gaps(force)
    assert gaps.tolist() == [[False, False], [True, False], [False, False], [False, False],
                             [False, False], [False, False]]  # fmt: skip
    assert gap_lengths(force, longest=3).tolist() == [1, 1, 0]  # one 1-substep, one 2-substep
    assert not single_substep_gaps(force, above=2.5).any()  # neighbours below the threshold
    assert not single_substep_gaps(force[:2]).any()
    with pytest.raises(ValueError, match="substeps, fingertips"):
        single_substep_gaps(np.zeros(5))


def _ball_trace(dropout_at: int, slide: float = 0.0) -> ContactTrace:
    """200 substeps of a 100 g sphere on a fixed box, its contacts switched off for the one
    substep ``dropout_at`` (a made-up dropout); ``slide``: the sphere's horizontal speed [m/s],
    held (without rolling) from the start."""
    model = mujoco.MjModel.from_xml_string(BALL_ON_BOX)
    data = mujoco.MjData(model)
    trace = ContactTrace()
    trace.start_episode(model, (model.geom("tip").id, model.geom("other").id),
                        model.body("object").id, "box:0")  # fmt: skip
    for i in range(-300, 200):  # settle for 300 substeps, then record
        data.qvel[0], data.qvel[4] = slide, 0.0
        if i == dropout_at:
            model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
        mujoco.mj_step(model, data)
        model.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        if i >= 0:
            trace.record(model, data)
    return trace


def test_trace_counts_a_made_up_dropout_and_what_it_lost() -> None:
    trace = _ball_trace(dropout_at=100)
    arrays = trace.arrays()
    assert arrays["force"].shape == (200, 2)
    assert (arrays["force"][:, 1] == 0.0).all()  # the other sphere never touches the object
    assert arrays["force"][99, 0] == pytest.approx(0.981, rel=0.05)  # m g, resting
    summary = flicker_summary(arrays, dt=0.001)
    assert summary["flickers"] == 1
    assert summary["flickers_static"] == 1 and summary["flickers_sliding"] == 0
    assert summary["flickers_with_a_contact"] == 0
    assert summary["losses_by_length_1_to_10_substeps"][0] == 1
    assert summary["impulse_lost_mNs_p10_50_90"][1] == pytest.approx(0.981, rel=0.05)  # m g dt
    assert summary["window_impulse_ratio_p10_50_90"][1] == pytest.approx(1.0, abs=0.05)
    assert summary["separation_um_p10_50_90"][1] < 1.0  # still touching: no contact was made
    assert summary["by_family"] == {"box": {"flickers": 1, "pressing_substeps": 199}}
    assert flicker_summary(_ball_trace(dropout_at=-1).arrays(), dt=0.001)["flickers"] == 0


def test_trace_tells_sliding_from_static() -> None:
    summary = flicker_summary(_ball_trace(dropout_at=100, slide=0.02).arrays(), 0.001)
    assert summary["flickers"] == 1 and summary["flickers_sliding"] == 1
    assert summary["sliding_before_mm_s_p10_50_90"][1] == pytest.approx(20.0, rel=0.05)


def test_script_holds_below_half_a_millimetre_per_second(tmp_path: Path) -> None:
    out = tmp_path / "hold.json"
    done = subprocess.run(
        [sys.executable, "scripts/hold_fidelity.py", "--episodes", "1", "--seed", "0",
         "--hold-s", "0.5", "--json", str(out)],  # fmt: skip
        cwd=ROOT, capture_output=True, text=True, timeout=300, check=False,
    )
    assert done.returncode == 0, done.stderr
    (row,) = json.loads(out.read_text())["rows"]
    assert row["held"] == 1 and row["noslip_iterations"] == 3
    assert row["creep_mm_per_s_max"] < 0.5
    assert row["flicker"]["pressing_substeps"] > 100
    assert row["control_steps_in_contact"] > 20
    assert row["hold_steps_per_s_interleaved"] > 0.0


def test_script_rejects_a_bad_contact_variant() -> None:
    done = subprocess.run(
        [sys.executable, "scripts/hold_fidelity.py", "--tip-contact", "solref=0.02"],
        cwd=ROOT, capture_output=True, text=True, timeout=120, check=False,
    )
    assert done.returncode != 0 and "solref=TC:DR" in done.stderr
