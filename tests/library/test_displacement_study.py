"""The displacement-table job: its files, its summary and the command line."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from hydrocomp import cli
from hydrocomp.design.lookup import DisplacementTable
from hydrocomp.library.displacement_study import THESIS_TABLE_3, run_displacement_table


@pytest.fixture(scope="module")
def study(tmp_path_factory, optimizer):
    out = tmp_path_factory.mktemp("displacement")
    summary = run_displacement_table(out, figures=True, temperatures_c=(50.0, 60.0, 70.0),
                                     optimizer=optimizer)
    return out, summary


def test_files_are_written(study):
    out, summary = study
    from matplotlib.image import imread

    for name in ("fig25_optimal_swash_angle.png", "fig26_efficiency_r0.25_T50.png",
                 "fig27_efficiency_r0.5_T25.png", "fig28_efficiency_r1_T400.png",
                 "temperature_sweep.png"):
        image = imread(out / name)  # a decodable picture with something drawn on it
        assert image.shape[0] > 200 and image.shape[1] > 200, name
        assert image[..., :3].std() > 0.05, name
    assert json.loads((out / "summary.json").read_text())["points"] == 40
    with (out / "temperature_sweep.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert {float(r["temperature_C"]) for r in rows} == {50.0, 60.0, 70.0}
    assert len(summary["figures"]) == 5


def test_table_and_comparison(study):
    out, summary = study
    table = DisplacementTable.from_csv(out / "table.csv")
    assert table.motor_fraction.shape == (4, 10)
    with (out / "comparison.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 40
    thesis = np.array([float(r["thesis_motor_swash_fraction"]) for r in rows]).reshape(4, 10)
    assert np.allclose(thesis, THESIS_TABLE_3)
    ours = np.array([float(r["nlp_motor_swash_fraction"]) for r in rows]).reshape(4, 10)
    assert np.allclose(ours, table.motor_fraction, atol=1e-6)


def test_summary_figures(study):
    _, summary = study
    assert summary["infeasible_points"] == 0
    sweep = summary["sweep_1_140_vs_table3"]
    assert sweep["cells_equal"] == 31
    assert sweep["mean_abs_difference"] == pytest.approx(0.022, abs=5e-4)
    assert summary["nlp_minus_sweep_efficiency"]["min"] >= -1e-6
    assert summary["r1_row_flow_limited"]
    # Where ours and Table 3 differ the optima are flat: the thesis's settings cost our model
    # under 2 % efficiency anywhere, under 0.01 % at r = 0.75.
    cost = np.array(summary["efficiency_cost_of_table3_settings_in_our_model"]["per_cell"])
    assert np.all(cost >= -1e-6) and cost.max() < 0.02 and cost[2].max() < 1e-4
    fig28 = summary["figure_checks"]["fig28"]
    assert fig28["nlp_efficiency"] == pytest.approx(0.856, abs=1e-3)
    temperatures = {row["temperature_C"]: row for row in
                    summary["temperature_sweep"]["temperatures"]}
    assert temperatures[60.0]["max_abs_change_vs_60C"] == 0.0
    assert temperatures[50.0]["infeasible_points"] == 0


def test_command_line(tmp_path, capsys):
    status = cli.main(["displacement-table", "--out", str(tmp_path), "--no-figures",
                       "--no-temperature-sweep"])
    assert status == 0
    assert "31 cells equal" in capsys.readouterr().out
    assert (tmp_path / "table.csv").exists()
    assert not (tmp_path / "temperature_sweep.csv").exists()
