"""The kept records of whole-cycle `hydrocomp optimal-cycle` runs (docs/records/) are their
runs' summary.json rendered by `hydrocomp.library.optimal_cycle_report`, so no figure in
them is typed by hand, and they say what the optimal-control guide says of them."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from hydrocomp.library.optimal_cycle import (
    BACK_OFF_FACTOR,
    DEFAULT_ANGLE_TOLERANCE,
    REPLAY_TOLERANCE,
)
from hydrocomp.library.optimal_cycle_report import main, report_markdown

RECORDS = Path(__file__).resolve().parents[2] / "docs" / "records"
NAMES = ["optimal_cycle_position_fixed", "optimal_cycle_position_variable"]
ALLOWED_DEG = math.degrees(REPLAY_TOLERANCE * DEFAULT_ANGLE_TOLERANCE)


def record(name: str) -> tuple[str, dict]:
    return (RECORDS / f"{name}.md").read_text(), json.loads((RECORDS / f"{name}.json").read_text())


@pytest.mark.parametrize("name", NAMES)
def test_each_record_is_its_summary_rendered(name, tmp_path):
    text, summary = record(name)
    lines = text.splitlines()
    title, note = lines[0].removeprefix("# "), lines[2]
    assert note.startswith("Written by `python -m hydrocomp.library.optimal_cycle_report`")
    assert report_markdown(summary, title=title, note=note) == text
    # The command line writes the same file.
    out = tmp_path / "record.md"
    assert main([str(RECORDS / f"{name}.json"), "--out", str(out), "--title", title,
                 "--note", note]) == 0
    assert out.read_text() == text


def test_the_fixed_motor_is_certified_by_refinement():
    # The guide: with the fixed motor the rounds bring the replay within REPLAY_TOLERANCE.
    _, summary = record("optimal_cycle_position_fixed")
    rounds = summary["mesh_refinement"]
    assert [r["replay_max_excess_deg"] <= ALLOWED_DEG for r in rounds] == \
        [False] * (len(rounds) - 1) + [True]
    bound = summary["position_bound"]
    assert bound["optimum_replay"]["meets_bound"] and summary["bound_holds"]
    assert bound["comparison_controller"]["name"] == (
        "the optimum's controls replayed open loop by SUNDIALS")
    assert not bound["pid_meets_bound"] and not bound["retuned_pid"]["meets_bound"]


def test_the_variable_motor_is_backed_off_where_refinement_and_feedback_fail():
    # The guide: refinement does not bring the replay back, nor does the tracking feedback;
    # the optimum within the bound tightened by BACK_OFF_FACTOR times the drift has a replay
    # inside the stated bound, named the comparison controller, at an E_in above the
    # untightened optimum's.
    _, summary = record("optimal_cycle_position_variable")
    rounds = summary["mesh_refinement"]
    assert all(r["replay_max_excess_deg"] > ALLOWED_DEG for r in rounds)
    bound = summary["position_bound"]
    assert not bound["tracked_optimum"]["meets_bound"]
    backed = bound["backed_off"]
    drift = bound["optimum_replay"]["max_excess_deg"]
    assert backed["margin_deg"] == pytest.approx(BACK_OFF_FACTOR * drift, rel=1e-12)
    assert backed["success"] and backed["meets_bound"]
    assert backed["max_excess_deg"] <= ALLOWED_DEG
    assert backed["replay_E_in_J"] >= summary["optimal"]["E_in_J"]
    assert bound["comparison_controller"]["name"].startswith(
        "the optimum within the bound tightened by")
    assert summary["bound_holds"]
