"""The robust velocity controller in the nonlinear work cycle, and the study's summary."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("control")
pytest.importorskip("slycot")

from hydrocomp.library.robust_study import add_arguments, run, run_robust_study


def test_robust_controllers_run_the_restricted_cycle(cycle_runs):
    summaries, results = cycle_runs
    assert set(summaries) == {"PID", "velocity_additive", "velocity_multiplicative"}
    for name, s in summaries.items():
        assert s["completed"], name
        assert abs(s["energy_balance_residual_J"]) < 5e-3 * s["E_in_J"]
        assert 0.2 < s["cumulative_efficiency"] < 0.8
        # the speed follows the 600-1400 rpm cycle once the start from rest is over
        assert s["rms_error_after_start_rpm"] < 40.0, name  # 30-34 rpm measured
        res = results[name]
        swash = res["pump.swash_fraction"]
        assert np.all(swash >= -1e-9) and np.all(swash <= 1 + 1e-9)


def test_summary_json(designs, cycle_runs, tmp_path, monkeypatch):
    import hydrocomp.library.robust_study as study

    monkeypatch.setattr(study, "cycle_comparison", lambda d: cycle_runs)
    summary = run_robust_study(tmp_path, designs=designs, plots=False)
    written = json.loads((tmp_path / "summary.json").read_text())
    assert written["cases"].keys() == summary["cases"].keys()
    for case in written["cases"].values():
        assert case["gamma_achieved"] > 0
        assert case["controller_order_reduced"] < case["controller_order_full"]
        assert case["nominal_stability"]
        assert case["route_difference"] < 1e-6
        assert set(case["meets"]) == {"NS", "NP", "RS", "RP"}
    runs = written["cycle"]["runs"]
    assert 0 < runs["velocity_additive"]["cumulative_efficiency"] < 1
    assert written["cycle"]["thesis_cumulative_efficiency_percent"] == {"robust": 64.38,
                                                                       "PID": 64.06}


@pytest.mark.slow
def test_cli_job_writes_summary_and_plots(tmp_path):
    import argparse

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    assert run(parser.parse_args(["--out", str(tmp_path)])) == 0
    assert (tmp_path / "summary.json").exists()
    for name in ("uncertainty_weights", "controller_reduction", "robustness_analysis",
                 "cycle_pid_vs_robust"):
        assert (tmp_path / f"{name}.png").exists()
