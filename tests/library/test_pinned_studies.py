"""The studies' figures pinned to recorded values, the thesis's beside them.

The recorded values are this library's own results (the default work cycle of
`hydrocomp/library/data/cat320d_work_cycle.csv` for velocity control, the point-to-point task
of `cat320d_position_task.csv` for position control and, beside it, the moving target, the
integral of the velocity cycle; the default gains and laws, simulated at rtol = atol = 1e-7);
a change of the model, the cycle or the integration moves them, and then this test fails and
the figures are recorded again on purpose, with the README and docs/explanation/
thesis_study.md (whose figures are checked against these pins below). The thesis's figures
(docs/model.md §7, Table 11) stand beside each, with the gap written down: the gap is data,
not something the test asserts away.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

from hydrocomp.library.excavator import SwingCase
from hydrocomp.library.swing_study import run_case

from ..model_doc import table_10_saving_kj, table_11_percent

ROOT = Path(__file__).resolve().parents[2]

#: (control, motor, position task) -> (recorded: input energy [J], cumulative efficiency
#: E_out/E_in [1], peak line pressure [Pa], final swing angle [rad]; Table 11 [%]; the gap
#: in points, ours - thesis). The velocity cases ignore the task.
SWING = {
    ("velocity", "fixed", "point_to_point"): (
        (4430491.484, 0.507754941, 35762288.36, 119.1122648), 49.53, +1.25),
    ("velocity", "variable", "point_to_point"): (
        (4660087.476, 0.4900637723, 35768124.74, 120.2768003), 50.83, -1.82),
    ("position", "fixed", "point_to_point"): (
        (1316221.967, 0.02056919748, 10000000.0, 7.970442272), 74.08, -72.02),
    ("position", "variable", "point_to_point"): (
        (1843386.071, 0.01069105317, 33144414.72, 5.275098021), 71.65, -70.58),
    ("position", "fixed", "moving_target"): (
        (3743320.395, 0.5221826678, 11995626.52, 107.7850917), 74.08, -21.86),
    ("position", "variable", "moving_target"): (
        (3694896.662, 0.5021368039, 35114397.94, 109.8654295), 71.65, -21.44),
}
#: Relative tolerance of the pins. The figures' own precision is the integration's: between
#: rtol = atol = 1e-7 (the study's) and 1e-9 they move by at most 9e-6 relative (measured on
#: these six cases: the peak pressures, sampled on the 20 ms output grid, and the variable
#: motor's point-to-point figures, most; the energies by 1e-6 at most). A pin tighter than
#: that would fail on any change of the integrator's step sequence that leaves the model
#: alone; ten times it lets such changes and other BLAS and CasADi builds pass, while a
#: change of the model by 1e-4 fails.
PIN = 1e-4
GEAR_RATIO = 166.0  # docs/model.md §5


def _ids(cases):
    return ["-".join(c) for c in cases]


@pytest.fixture(scope="module")
def swing_runs():
    return {case: run_case(SwingCase(case[0], case[1], position_task=case[2]))
            for case in SWING}


@pytest.mark.parametrize("case", list(SWING), ids=_ids(SWING))
def test_swing_case_figures_are_the_recorded_ones(swing_runs, case):
    summary, res = swing_runs[case]
    (e_in, efficiency, peak, angle), _, _ = SWING[case]
    assert summary["completed"]
    assert summary["E_in_J"] == pytest.approx(e_in, rel=PIN)
    assert summary["cumulative_efficiency"] == pytest.approx(efficiency, rel=PIN)
    assert summary["peak_pressure_Pa"] == pytest.approx(peak, rel=PIN)
    assert res["swing_angle.angle"][-1] == pytest.approx(angle, rel=PIN)


@pytest.mark.parametrize("case", list(SWING), ids=_ids(SWING))
def test_the_gear_turns_the_swing_angle_by_the_motor_angle_over_the_ratio(swing_runs, case):
    """theta = (integral of w_m dt) / N (docs/model.md §5), the motor angle integrated here
    from the recorded motor speed (trapezoids on the 20 ms output grid). The tolerance is
    the trapezoids' own error, estimated by Richardson from the same sum on every other
    sample (the error falls with the step squared: e(h) ~ (T(h) - T(2h)) / 3), three times
    over, plus 1e-7 of the travel for the integration's tolerance."""
    _, res = swing_runs[case]
    w, t = res["motor_speed.w"], res.t
    motor_angle = cumulative_trapezoid(w, t, initial=0.0)
    assert motor_angle[-1] > 2 * 2 * math.pi  # the motor turned several times
    coarse = cumulative_trapezoid(w[::2], t[::2], initial=0.0)
    trapezoid_error = np.max(np.abs(motor_angle[::2] - coarse)) / 3
    travel = cumulative_trapezoid(np.abs(w), t)[-1]
    np.testing.assert_allclose(res["swing_angle.angle"], motor_angle / GEAR_RATIO, rtol=0,
                               atol=(3 * trapezoid_error + 1e-7 * travel) / GEAR_RATIO)


def test_the_thesis_column_is_table_11_and_the_gap_is_written_down():
    thesis = table_11_percent()
    for (control, motor, _), ((_, efficiency, _, _), table_11, gap) in SWING.items():
        assert table_11 == thesis[f"{control} PID, {motor} motor"]
        assert gap == pytest.approx(round(100 * efficiency - table_11, 2), abs=1e-9)


def _efficiency(control: str, motor: str, task: str = "point_to_point") -> str:
    return f"{100 * SWING[(control, motor, task)][0][1]:.2f}"


def test_the_readme_states_the_pinned_table_11():
    """The README's study paragraph gives ours against the thesis's Table 11 for the four
    default cases, and the moving-target variant's position figures: the pins, rounded."""
    text = " ".join(ROOT.joinpath("README.md").read_text().split())
    thesis = table_11_percent()
    for control, motor, where in (("velocity", "fixed", "velocity control, fixed motor"),
                                  ("velocity", "variable", "velocity, variable motor"),
                                  ("position", "fixed", "position, fixed"),
                                  ("position", "variable", "position, variable")):
        phrase = (f"{_efficiency(control, motor)} against "
                  f"{thesis[f'{control} PID, {motor} motor']:.2f} % ({where}")
        assert phrase in text, phrase
    moving = (f"{_efficiency('position', 'fixed', 'moving_target')} / "
              f"{_efficiency('position', 'variable', 'moving_target')} %")
    assert moving in text, moving
    # Table 10: E_in of the fixed minus the variable motor under velocity control.
    saving = (SWING[("velocity", "fixed", "point_to_point")][0][0]
              - SWING[("velocity", "variable", "point_to_point")][0][0]) / 1e3
    assert saving < 0
    phrase = (f"the variable motor takes {-saving:.1f} kJ more input than the fixed one, where "
              f"the thesis saves {table_10_saving_kj():.1f} kJ")
    assert phrase in text, phrase


def test_the_thesis_study_page_states_the_pinned_tables_10_and_11():
    """docs/explanation/thesis_study.md's Table 11 rows (default column) and Table 10 row are
    the pins, rounded as the page prints them."""
    text = ROOT.joinpath("docs", "explanation", "thesis_study.md").read_text()
    rows = {
        ("velocity", "fixed", "point_to_point"): "velocity PID, fixed motor",
        ("velocity", "variable", "point_to_point"): "velocity PID, variable motor",
        ("position", "fixed", "point_to_point"): "position PID, fixed motor",
        ("position", "variable", "point_to_point"): "position PID, variable motor",
        ("position", "fixed", "moving_target"): "position PID, fixed motor, moving target",
        ("position", "variable", "moving_target"):
            "position PID, variable motor, moving target",
    }
    for case, label in rows.items():
        (e_in, efficiency, _, _), table_11, _ = SWING[case]
        row = re.search(rf"^\| {re.escape(label)} \| ([^|]+) \|[^|]*\| ([^|]+) \| ([^|]+) \|",
                        text, flags=re.M)
        assert row, label
        assert row.group(1).strip() == f"{100 * efficiency:.2f} %", label
        assert row.group(2).strip() == f"{table_11:.2f} %", label
        assert row.group(3).strip() == f"{e_in / 1e3:.0f}", label
    saving = (SWING[("velocity", "fixed", "point_to_point")][0][0]
              - SWING[("velocity", "variable", "point_to_point")][0][0])
    row = re.search(r"^\| input energy saved \| ([^|]+) \|[^|]*\| ([^|]+) \|", text,
                    flags=re.M)
    assert row.group(1).strip() == f"{saving / 1e3:+.1f} kJ"
    assert row.group(2).strip() == f"+{table_10_saving_kj():.1f} kJ"


#: robust study (docs/model.md §6, docs/robust.md): design -> recorded gamma of SB10AD's
#: bisection, achieved H-infinity norm ||lft(P, K)||_inf and the analysis peaks NP, RS, RP
#: over frequency (mu of N22, N11, N)
ROBUST_DESIGNS = {
    "velocity_multiplicative": (1.898780083, 1.898782929, 0.588885386, 0.661967848,
                                1.149213330),
    "velocity_additive": (1.258889978, 1.595799797, 0.419583612, 1.107451756, 1.189509890),
    "position_multiplicative": (13.53676760, 13.53702737, 3.736091213, 0.371479421,
                                4.081056266),
    "position_additive": (10.39992517, 10.40004396, 2.287055075, 1.002683230, 3.124047577),
}
#: the synthesis and the mu bounds are iterative (bisection, D-scale search): a looser pin
ROBUST_PIN = 1e-4
#: A controller returned at the singular edge of SB10AD's gamma bisection (a Riccati
#: equation's reciprocal condition estimate below SINGULAR_RCOND) is the limit of
#: controllers whose gain grows without bound: rounding moves its closed-loop norm far more
#: than the bisection's tolerance. The position/additive design is such (rcond 0 to 2e-12):
#: its achieved norm was 10.40004 where it was recorded and 10.40494 on a fresh install of
#: constraints.txt (4.7e-4 apart), while SB10AD's gamma, pinned beside it, was 10.399925170
#: on both to ten digits and its peaks NP, RS, RP agree to 1e-4. So at the singular edge the
#: achieved norm is pinned to SINGULAR_PIN.
SINGULAR_RCOND, SINGULAR_PIN = 1e-9, 1e-3


#: 600-1400 rpm velocity cycle, variable motor: recorded cumulative efficiency [1]; the
#: thesis's Table 11 entry for the same range [%]; the gap in points, ours - thesis
ROBUST_CYCLE = {
    "PID": (0.478633136, "velocity PID 600-1400 rpm", -16.20),
    "velocity_additive": (0.479575896, "velocity robust 600-1400 rpm", -16.42),
    "velocity_multiplicative": (0.472194504, "velocity robust 600-1400 rpm", -17.16),
}


@pytest.mark.parametrize("name", list(ROBUST_DESIGNS))
def test_robust_design_figures_are_the_recorded_ones(designs, name):
    d = designs[name]
    gamma, achieved, np_peak, rs_peak, rp_peak = ROBUST_DESIGNS[name]
    peaks = d.measures.peaks()
    singular = float(np.min(d.synthesis.rcond[2:])) < SINGULAR_RCOND
    assert d.synthesis.gamma == pytest.approx(gamma, rel=ROBUST_PIN)
    assert d.synthesis.achieved_norm == pytest.approx(
        achieved, rel=SINGULAR_PIN if singular else ROBUST_PIN)
    # Whatever the edge, no controller does better than the bisection's optimum.
    assert d.synthesis.achieved_norm >= d.synthesis.gamma * (1 - 1e-6)
    assert [peaks["NP"], peaks["RS"], peaks["RP"]] == pytest.approx(
        [np_peak, rs_peak, rp_peak], rel=ROBUST_PIN)


def _robust_rows(path: str, header: str) -> dict[str, list[str]]:
    """The cells of the page's table whose header row starts with `header`, by design name
    ("position_additive")."""
    lines = (ROOT / path).read_text().split("\n" + header, 1)[1].splitlines()[2:]
    rows = {}
    for line in lines:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        rows[cells[0].replace(", ", "_")] = cells[1:]
    return rows


def test_the_robust_pages_quote_the_pinned_designs():
    # docs/robust.md (gamma of SB10AD, achieved) and docs/guide/robust_control.md
    # (achieved, NP, RS, RP) are written by hand: checked here against the pins.
    study = _robust_rows("docs/robust.md", "| case | gamma (SB10AD) | gamma achieved |")
    analysis = _robust_rows("docs/robust.md", "| case | NS |")
    guide = _robust_rows("docs/guide/robust_control.md", "| case | gamma | order |")
    assert set(study) == set(analysis) == set(guide) == set(ROBUST_DESIGNS)
    for name, (gamma, achieved, np_peak, rs_peak, rp_peak) in ROBUST_DESIGNS.items():
        assert study[name][0] == f"{gamma:#.4g}", name
        assert study[name][1] == guide[name][0] == f"{achieved:#.4g}", name
        peaks = [f"{v:.3f}" for v in (np_peak, rs_peak, rp_peak)]
        assert guide[name][2:5] == peaks, name
        assert [c.split(" (")[0] for c in analysis[name][1:4]] == peaks, name


def test_robust_cycle_figures_are_the_recorded_ones_the_thesis_beside(cycle_runs):
    summaries, _ = cycle_runs
    thesis = table_11_percent()
    for name, (efficiency, row, gap) in ROBUST_CYCLE.items():
        assert summaries[name]["cumulative_efficiency"] == pytest.approx(efficiency, rel=PIN)
        assert gap == pytest.approx(round(100 * efficiency - thesis[row], 2), abs=1e-9)
