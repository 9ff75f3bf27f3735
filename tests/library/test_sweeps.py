"""The swing studies on hydrocomp.studies: ``hydrocomp sweep``, the robust study's plant set,
the displacement table over temperatures, and the progress of the long commands."""

from __future__ import annotations

import io
import json
import re

import pytest

from hydrocomp import cli
from hydrocomp.library.excavator import SwingCase
from hydrocomp.library.sweeps import perturbation_study
from hydrocomp.library.swing_study import run_case
from hydrocomp.studies import progress_settings, run_study

STUDY = """
[study]
name = "swing_small"
factory = "hydrocomp.library.sweeps:swing_sweep"

[design]
method = "grid"
[design.factors]
oil_temperature_C = { levels = [60.0], unit = "degC" }
leakage_scale = { levels = [1.0, 2.0] }
motor = { levels = ["fixed"] }

[run]
executor = "serial"

[summary]
result = "cumulative_efficiency"
"""


def counts(text: str, name: str) -> list[int]:
    return [int(m) for m in re.findall(rf"^{re.escape(name)}: (\d+)/", text, flags=re.M)]


def test_sweep_command_writes_the_table_and_resumes(tmp_path, capsys):
    path = tmp_path / "study.toml"
    path.write_text(STUDY)
    out = tmp_path / "out"
    with progress_settings(interval=0.0):
        assert cli.main(["sweep", str(path), "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert counts(captured.err, "swing_small") == [0, 1, 2]
    assert "2 points (2 computed now, 0 failed)" in captured.out
    for name in ("results.csv", "study.json", "points.jsonl", "tornado.png"):
        assert (out / name).exists(), name
    description = json.loads((out / "study.json").read_text())
    assert description["columns"]["oil_temperature_C"] == "degC"
    assert description["columns"]["cumulative_efficiency"] == "1"

    from hydrocomp.studies import load_results

    table = load_results(out).table
    # Cross-check: the sweep's point at 60 C and nominal leakage is the swing study's
    # velocity/fixed case (README, Table 11 beside the thesis), computed by another route
    # (run_case compiles its own circuit and takes no parameter overrides). The Walther law
    # gives 0.018 Pa s to 3e-15, and that alone moves CVODES's steps enough to change the
    # efficiency by 1e-7 relative at run_case's rtol 1e-7 (measured), hence the tolerance.
    reference, _ = run_case(SwingCase("velocity", "fixed"))
    assert table.loc[0, "cumulative_efficiency"] == pytest.approx(
        reference["cumulative_efficiency"], rel=1e-5)
    assert table.loc[0, "E_in_J"] == pytest.approx(reference["E_in_J"], rel=1e-5)
    # Twice the leakage loses more of the pump's flow: less efficient.
    assert table.loc[1, "cumulative_efficiency"] < table.loc[0, "cumulative_efficiency"]
    # The energy accounts close at every point (E_in = load + losses + stored).
    assert (table["energy_balance_residual_J"].abs() < 1e-6 * table["E_in_J"]).all()

    assert cli.main(["sweep", str(path), "--out", str(out), "--quiet"]) == 0
    captured = capsys.readouterr()
    assert "(0 computed now" in captured.out and captured.err == ""


def test_a_study_file_with_an_unknown_factor_names_it(tmp_path):
    from hydrocomp.studies.cli import StudyFileError, load_study

    path = tmp_path / "bad.toml"
    path.write_text(STUDY.replace("leakage_scale", "leak_scale"))
    with pytest.raises(StudyFileError, match="leak_scale"):
        load_study(path)


def test_perturbed_plant_set_as_a_study_matches_the_robust_study_route():
    from hydrocomp.library.excavator import swing_plant
    from hydrocomp.library.swing_plants import OperatingRange, steady_state

    rng = OperatingRange(motor_speeds_rpm=(600.0, 1400.0), load_torques=(100.0,),
                         oil_temperatures=(40.0, 80.0), motor_fractions=(0.9,))
    table = run_study(perturbation_study(rng)).table
    assert (table["status"] == "ok").all() and len(table) == 4
    model = swing_plant("variable").compile()
    for k, point in enumerate(rng.points()):
        state = steady_state(model, point, "variable")
        assert table.loc[k, "oil_temperature_C"] == point.oil_temperature
        assert table.loc[k, "pressure_Pa"] == pytest.approx(state.pressure, rel=1e-12)
        assert table.loc[k, "pump_fraction"] == pytest.approx(state.pump_fraction, rel=1e-12)


def test_temperature_sweep_on_the_study_api_reports_progress(optimizer):
    from hydrocomp.library.displacement_study import temperature_sweep

    stream = io.StringIO()
    with progress_settings(stream=stream, interval=0.0, terminal=False):
        tables = temperature_sweep(optimizer, (50.0, 60.0))
    assert counts(stream.getvalue(), "displacement table over temperature") == [0, 1, 2]
    # 10W oil at 60 C is the thesis's 0.018 Pa s (README, reconstructions table).
    assert tables[60.0].viscosity == pytest.approx(0.018, rel=1e-9)
    assert tables[50.0].viscosity > tables[60.0].viscosity


def test_robust_cycle_comparison_reports_progress():
    pytest.importorskip("control")
    from hydrocomp.library.robust_study import cycle_comparison

    stream = io.StringIO()
    with progress_settings(stream=stream, interval=0.0, terminal=False):
        summaries, _ = cycle_comparison({})  # the PID run alone: no designs needed
    assert counts(stream.getvalue(), "robust: work cycles") == [0, 1]
    assert list(summaries) == ["PID"]


@pytest.mark.slow
def test_robust_command_reports_each_plant_set_and_design(tmp_path, capsys):
    pytest.importorskip("control")
    pytest.importorskip("slycot")
    with progress_settings(interval=0.0):
        assert cli.main(["robust", "--no-cycle", "--out", str(tmp_path)]) == 0
    err = capsys.readouterr().err
    # two plant sets (velocity, position), each followed by its two designs
    assert counts(err, "robust: plant sets and designs") == list(range(7))
