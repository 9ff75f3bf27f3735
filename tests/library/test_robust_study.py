"""The robust velocity controller in the nonlinear work cycle, and the study's summary."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("control")
pytest.importorskip("slycot")

from hydrocomp.library.robust_study import add_arguments, run, run_robust_study

from ..model_doc import table_11_percent


def test_robust_controllers_run_the_rescaled_cycle(cycle_runs):
    summaries, results = cycle_runs
    assert set(summaries) == {"PID", "velocity_additive", "velocity_multiplicative",
                              "velocity_additive_no_anti_windup",
                              "velocity_multiplicative_no_anti_windup"}
    for name, s in summaries.items():
        assert s["completed"], name
        assert abs(s["energy_balance_residual_J"]) < 1e-6 * s["E_in_J"]
        assert 0.2 < s["cumulative_efficiency"] < 0.8
        # The speed follows the 600-1400 rpm cycle once the start from rest is over, within
        # 80 rpm RMS (55-62 rpm measured): what remains are the 4 s ramps, where the 200 N m
        # load torque and the one-way flow (no braking) make every controller lag.
        assert s["rms_error_after_start_rpm"] < 80.0, name
        res = results[name]
        swash = res["pump.swash_fraction"]
        assert np.all(swash >= -1e-9) and np.all(swash <= 1 + 1e-9)
    for key in ("velocity_additive", "velocity_multiplicative"):
        # Conditioned on the limited output, the states stop winding up: the pump spends less
        # time at a limit than without anti-windup.
        conditioned, free = summaries[key], summaries[f"{key}_no_anti_windup"]
        assert conditioned["pump_saturated_fraction"] < free["pump_saturated_fraction"], key


def test_conditioning_gain_is_hanus_and_refuses_unstable_zeros():
    from hydrocomp.library.robust_study import conditioning_gain

    A, B, C, D, gain = np.array([[-1.0]]), np.array([2.0]), np.array([3.0]), 0.5, 0.1
    L = conditioning_gain(A, B, C, D, gain)
    # e + (y - v)/(gain D) in place of e: L = B/(gain D).
    np.testing.assert_allclose(L, B / (gain * D))
    # Held at a limit the state moves with A - B C/D = -1 - 12 < 0 here; with C = -3 the
    # zero is at +11, and the gain is refused.
    with pytest.raises(ValueError, match="right"):
        conditioning_gain(A, B, -C, D, gain)
    with pytest.raises(ValueError, match="D = 0"):
        conditioning_gain(A, B, C, 0.0, gain)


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
    # the thesis's Table 11 as docs/model.md §7 states it
    thesis = table_11_percent()
    assert written["cycle"]["thesis_cumulative_efficiency_percent"] == {
        "robust": thesis["velocity robust 600-1400 rpm"],
        "PID": thesis["velocity PID 600-1400 rpm"]}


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
