"""The swing-drive study: energy balance, completion, tracking and the controller settings of
the four cases on the default work cycle."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from hydrocomp import System, simulate
from hydrocomp.components.efficiency import DEFAULT_REGULARIZATION
from hydrocomp.design.lookup import DisplacementTable
from hydrocomp.library import swing_study
from hydrocomp.library.excavator import (
    DEFAULT_GAINS,
    TABLE8,
    MotorDisplacementSchedule,
    SwingCase,
    computed_table,
    initial_conditions,
    study_gains,
    swing_circuit,
    swing_plant,
    table8_gains,
    work_cycle,
)
from hydrocomp.library.swing_study import THESIS_TABLE11, format_table, plot_case, run_case

CASES = [(c, m) for c in ("velocity", "position") for m in ("fixed", "variable")]
RPM = math.pi / 30


@pytest.fixture(scope="module")
def results():
    return {(c, m): run_case(SwingCase(c, m)) for c, m in CASES}


@pytest.fixture(scope="module")
def moving_target():
    """The position cases on the moving target, the integral of the velocity cycle."""
    return {m: run_case(SwingCase("position", m, position_task="moving_target"))
            for m in ("fixed", "variable")}


@pytest.mark.parametrize("control,motor", CASES)
def test_energy_balance_closes(results, control, motor):
    summary, _ = results[(control, motor)]
    assert summary["completed"]
    assert summary["duration_s"] == pytest.approx(160.0)
    # E_in - E_load - losses - change of stored energy (kinetic, compression), all
    # quadratures of the same DAE: below 1e-6 of E_in.
    assert abs(summary["energy_balance_residual_J"]) < 1e-6 * summary["E_in_J"]
    assert all(v >= -1e-6 * summary["E_in_J"] for v in summary["losses_J"].values())
    assert 0.0 < summary["cumulative_efficiency"] < 1.0


def test_table8_reading_in_ideal_form():
    # Degrees of pump swash per unit of error, parallel form K_P + K_I/s + K_D s, as the
    # ideal form k (1 + 1/(Ti s) + Td s) on the swash fraction (x = alpha / 17 deg).
    for (control, motor), (KP, KI, KD) in TABLE8.items():
        g = table8_gains(control, motor)
        unit = 1.0 if control == "position" else RPM  # rad (Fig 36), rpm (Fig 40)
        assert g.k == pytest.approx(KP / 17.0 / unit)
        assert g.k / g.Ti == pytest.approx(KI / 17.0 / unit)
        assert g.k * g.Td == pytest.approx(KD / 17.0 / unit)
        assert g.Tt == pytest.approx(math.sqrt(g.Ti * g.Td))
        assert study_gains(control, motor) == g
    with pytest.raises(ValueError, match="error_unit"):
        table8_gains("velocity", "fixed", "furlongs")


@pytest.mark.parametrize("motor", ["fixed", "variable"])
def test_velocity_drive_saturates_in_the_fast_phases(results, motor):
    # Both drives "fail to reach the upper limits of this desired velocity" (sec 5.5), "most
    # likely because the pump reaches the maximum flow limit and each controller reaches its
    # saturation limit" (sec 6.1).
    summary, res = results[("velocity", motor)]
    fast = res["desired.y"] > 1999 * RPM
    assert np.mean(res["pump.swash_fraction"][fast] > 1 - 1e-3) > 0.5
    assert np.max(res["motor_speed.w"][fast]) < 2000 * RPM + 40 * RPM
    # In the slow phases (500 rpm) the speed is held.
    window = (res.t > 10.0) & (res.t < 20.0)
    np.testing.assert_allclose(res["motor_speed.w"][window] / RPM, 500.0, atol=40.0)


@pytest.mark.parametrize("motor", ["fixed", "variable"])
def test_position_pid_follows_the_moving_target_without_saturating(moving_target, motor):
    summary, res = moving_target[motor]
    # Figs 32-33, sec 5.4: the position PIDs do not reach the pump's saturation limit.
    assert np.max(res["pump.swash_fraction"]) < 1 - 1e-3
    # The target ends at 111 rad (integral of the cycle through the gear, its header). The
    # slow integral (Ti = 38 s, 22 s) lets the position fall behind in the first half
    # (measured: 10.4 rad on average up to 80 s) and catch up in the second (1.6-1.8 rad on
    # average from 100 s on, 1.2-3.2 rad at 160 s).
    lag = res["desired.y"] - res["swing_angle.angle"]
    early, late = res.t < 80.0, res.t > 100.0
    assert np.mean(lag[late]) < 0.3 * np.mean(lag[early])
    assert abs(lag[-1]) < 0.05 * res["desired.y"][-1]


def test_variable_motor_at_full_swash_within_seconds_on_the_moving_target(moving_target):
    # "In approximately 3.5 seconds, the motor swash plate angle of the variable
    # displacement motor model reaches its maximum limit of 17 degrees" (sec 5.5).
    _, res = moving_target["variable"]
    angle = np.degrees(res["motor.swash_angle"])
    assert res.t[np.argmax(angle > 16.9)] < 5.0


def test_variable_motor_stays_small_until_the_loaded_swing_on_the_point_to_point_task(
        results):
    # On the point-to-point task the slow, lightly loaded dig dwell keeps the schedule on
    # Table 3's small displacements (0.25 row: 0.07857 at 10 N m, 0.1071 at 25 N m, sec
    # 3.6), so the motor does not reach 17 deg "In approximately 3.5 seconds" (sec 5.5) as
    # the thesis's does; it reaches it in the loaded swing (200 N m, Table 3: 1 from 150 N m
    # on), which starts at 24 s (data/cat320d_position_task.csv).
    _, res = results[("position", "variable")]
    angle = np.degrees(res["motor.swash_angle"])
    first = res.t[np.argmax(angle > 16.9)]
    assert np.max(angle[res.t < 20.0]) < 0.5 * 17.0
    assert 24.0 <= first < 32.0


@pytest.mark.parametrize("motor", ["fixed", "variable"])
def test_position_pid_on_the_point_to_point_task_is_slow_and_unsaturated(results, motor):
    summary, res = results[("position", motor)]
    # Figs 32-33, sec 5.4: the position PIDs do not reach the pump's saturation limit.
    assert np.max(res["pump.swash_fraction"]) < 1 - 1e-3
    # "typically carried out under slow moving conditions" (sec 2.7): the motor stays below
    # the velocity cycle's slow phases (500 rpm) throughout, and its mean speed below a
    # fifth of the velocity case's on the same motor.
    velocity = results[("velocity", motor)][1]
    assert np.max(np.abs(res["motor_speed.w"])) < 500 * RPM
    assert (np.mean(np.abs(res["motor_speed.w"]))
            < 0.2 * np.mean(np.abs(velocity["motor_speed.w"])))
    # The desired angle ends at the dig site, 2 pi (a full turn, sec 2.6); the drive comes
    # within 5 % of the travel of it after the target arrives there at 80 s.
    assert res["desired.y"][-1] == pytest.approx(2 * math.pi)
    assert summary["final_location_reached_s"] > 80.0


def test_variable_motor_follows_the_table_and_the_pressure_override(results):
    _, res = results[("velocity", "variable")]
    x_m = np.degrees(res["motor.swash_angle"]) / 17.0
    assert np.all((x_m >= 0.05 - 1e-9) & (x_m <= 1.0 + 1e-9))
    high = res["hose.p"] > 32.5e6
    assert np.any(high), "the cycle should reach the override pressure"
    # At high pressure the override adds 6.5 deg on top of the table value.
    assert np.min(x_m[high]) > 6.0 / 17.0


def test_open_loop_plant_inputs():
    model = swing_plant("variable").compile()
    assert set(model.input_names) == {"pump.swash_fraction", "motor.swash_fraction",
                                      "load.torque_input"}
    assert model.is_ode


def test_thesis_table_interpolates_its_own_values():
    table = DisplacementTable.thesis()
    f = table.interpolant()
    assert float(f([0.5, 50.0])) == pytest.approx(0.9143)
    assert float(f([1.0, 400.0])) == pytest.approx(0.9571)


@pytest.mark.parametrize("pressure", [10e6, 31.5e6, 40e6])
def test_schedule_pressure_override_with_its_defaults(pressure):
    # MotorDisplacementSchedule's equations with its defaults: override angle 6.5 deg (the
    # thesis's, velocity control) over the 17 deg swash range, raised smoothly around 31.5 MPa
    # with width 0.5 MPa, on top of Table 3's 0.1714 at speed ratio 0.25 and 50 N m (a grid
    # point, where the table is exact and far enough below 1 that nothing is clamped).
    s = System("schedule_alone")
    s.add(MotorDisplacementSchedule("schedule", table=DisplacementTable.thesis()))
    res = simulate(s, 1.0, dt=0.5, inputs={"schedule.speed": 0.25 * 2000 * RPM,
                                           "schedule.torque": 50.0,
                                           "schedule.pressure": pressure})
    override = 6.5 / 17.0 * 0.5 * (1.0 + math.tanh((pressure - 31.5e6) / 0.5e6))
    np.testing.assert_allclose(res["schedule.y"], 0.1714 + override, rtol=1e-12)


def test_computed_table_on_a_requested_grid():
    table = computed_table(speed_ratios=[0.5, 1.0], torques=[100.0, 300.0])
    np.testing.assert_array_equal(table.speed_ratios, [0.5, 1.0])
    np.testing.assert_array_equal(table.torques, [100.0, 300.0])
    # Table 3 (DisplacementTable.thesis) has the motor at full displacement at half speed;
    # the optimum agrees. At the top speed ratio the pump is at full swash, its flow the
    # limit (the thesis reads 0.9857 and 0.9643 there, the computed optimum 0.969 and 0.923).
    thesis = DisplacementTable.thesis().interpolant()
    assert [float(thesis([0.5, T])) for T in (100.0, 300.0)] == [1.0, 1.0]
    # (an interior-point optimum: at its bound to 1e-6)
    np.testing.assert_allclose(table.motor_fraction[0], 1.0, rtol=1e-6)
    assert list(table.status[1]) == ["flow-limited", "flow-limited"]
    np.testing.assert_allclose(table.pump_fraction[1], 1.0, rtol=1e-6)


def test_schedule_is_indexed_by_the_filtered_motor_torque(results):
    # The table is "based on motor speed and torque" (sec 3.6); its torque is the motor's
    # (Fig 25's axis).
    _, res = results[("velocity", "variable")]
    f = DisplacementTable.thesis().interpolant()
    ratio = np.clip(res["motor_speed.w"] / (2000 * RPM), 0.25, 1.0)
    torque = np.clip(res["torque_filter.y"], 10.0, 400.0)
    optimum = np.array([float(f([r, T])) for r, T in zip(ratio, torque)])
    override = 6.5 / 17.0 * 0.5 * (1 + np.tanh((res["hose.p"] - 31.5e6) / 0.5e6))
    expected = np.clip(optimum + override, 0.05, 1.0)
    np.testing.assert_allclose(np.degrees(res["motor.swash_angle"]) / 17.0, expected,
                               atol=1e-6)
    # The filter follows the motor's torque (0.2 s lag), not the load's.
    assert np.max(np.abs(res["torque_filter.y"] - res["load_sensor.torque"])) > 100.0
    summary_load, _ = run_case(SwingCase("velocity", "variable", schedule_torque="load"))
    assert summary_load["completed"]
    with pytest.raises(ValueError, match="schedule_torque"):
        run_case(SwingCase("velocity", "variable", schedule_torque="pump"))


@pytest.mark.parametrize("control,motor", CASES)
def test_make_up_valve_keeps_the_line_above_vacuum(results, control, motor):
    summary, res = results[(control, motor)]
    # Without the make-up valve the motor overrunning the pump pulled the line to -29 MPa;
    # with it the line stays above vacuum (-0.1 MPa gauge).
    assert res["hose.p"].min() > -0.1e6
    assert res.warnings == []  # no value outside its physical range (hydrocomp.monitors)
    assert summary["losses_J"]["makeup_loss"] >= 0  # a valve dissipates (lines.py)


@pytest.mark.parametrize("control,motor", CASES)
def test_the_cycle_stays_inside_the_rated_envelope(results, control, motor):
    """No warnings above means no rating was left: the ratings are monitored (the thesis's
    "Max Pressure 35 MPa" (appendix) as rated, 40 MPa peak and 3000 rpm assumed). The velocity cases
    exceed the rated 35 MPa at the relief valve (its 1 MPa override at full flow, a
    reconstruction), 35.8 MPa at most, short of the peak."""
    _, res = results[(control, motor)]
    model = swing_circuit(SwingCase(control, motor)).compile()
    assert model.info("hose.p").rated_max == 40e6
    assert model.info("motor.flange.w").rated_max == pytest.approx(3000 * RPM)
    assert res["hose.p"].max() < 40e6 and res["motor.flange.w"].max() < 3000 * RPM
    if control == "velocity":
        assert 35e6 < res["hose.p"].max() < 35.8e6
    assert res["pump.displacing_volumetric_efficiency"].min() >= 0
    if (control, motor) != ("velocity", "fixed"):
        # Near zero swash the pump leaks back from the line (eta_v far below zero), which
        # is what a destroked pump does: not counted.
        assert res["pump.volumetric_efficiency"].min() < -1


@pytest.mark.parametrize("control,motor", CASES)
def test_summary_figures_are_those_of_the_trajectories(results, control, motor):
    summary, res = results[(control, motor)]
    # The tracking error in the units of the thesis's figures: rpm of motor speed (Fig 40)
    # under velocity control, rad of swing angle (Fig 36) under position control.
    if control == "velocity":
        error, unit = (res["desired.y"] - res["motor_speed.w"]) / RPM, "rpm"
    else:
        error, unit = res["desired.y"] - res["swing_angle.angle"], "rad"
    assert summary["tracking_unit"] == unit
    assert summary["rms_error"] == pytest.approx(np.sqrt(np.mean(error**2)), rel=1e-12)
    assert summary["max_abs_error"] == pytest.approx(np.max(np.abs(error)), rel=1e-12)
    assert summary["final_error"] == pytest.approx(error[-1], rel=1e-12, abs=1e-12)
    # Eq 2.21 over the whole cycle: E_out / E_in, the shaft energies of motor and pump.
    e_in, e_out = res.final("energy.pump_shaft"), res.final("energy.motor_shaft")
    assert (summary["E_in_J"], summary["E_out_J"]) == (e_in, e_out)
    assert summary["cumulative_efficiency"] == pytest.approx(e_out / e_in, rel=1e-12)
    assert res.final("cumulative_efficiency") == pytest.approx(e_out / e_in, rel=1e-12)


def test_cumulative_efficiency_from_the_first_joule():
    # The first millisecond on a grid fine enough to see E_in pass 1 J and 2 J (the pump
    # delivers about 8 kW at the start of the position case).
    case = SwingCase("position", "fixed")
    res = simulate(swing_circuit(case).compile(), 1e-3, dt=1e-4,
                   initial=initial_conditions(case.params), rtol=1e-10, atol=1e-10)
    e_in, e_out = res["energy.pump_shaft"], res["energy.motor_shaft"]
    started = e_in >= 1.0
    assert np.any(started & (e_in < 2.0)) and np.any(~started)
    # Eq 2.21 from the first joule of input on; before it the ratio is taken over 1 J, so
    # that it starts at 0 instead of 0/0.
    np.testing.assert_allclose(res["cumulative_efficiency"][started],
                               e_out[started] / e_in[started], rtol=1e-12)
    np.testing.assert_allclose(res["cumulative_efficiency"][~started], e_out[~started] / 1.0,
                               rtol=1e-12, atol=1e-300)


def test_case_plots_draw_the_trajectories_in_the_units_of_their_axes(results, tmp_path,
                                                                    monkeypatch):
    import matplotlib.pyplot as plt

    figures = []
    monkeypatch.setattr(plt, "close", figures.append)  # keep each figure to read it back
    for (control, motor), (_, res) in results.items():
        plot_case(SwingCase(control, motor), res, tmp_path)
        png = (tmp_path / f"{control}_{motor}.png").read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n"
        axes = figures[-1].axes
        drawn = [[line.get_ydata() for line in ax.get_lines()] for ax in axes]
        # The units of the axis labels: rpm or rad, MPa, degrees (pump swash x = alpha / 17
        # deg, as in `test_table8_reading_in_ideal_form`), percent.
        if control == "velocity":
            tracked = [res["desired.y"] / RPM, res["motor_speed.w"] / RPM]
        else:
            tracked = [res["desired.y"], res["swing_angle.angle"]]
        expected = [tracked, [res["hose.p"] / 1e6],
                    [res["pump.swash_fraction"] * 17.0, np.degrees(res["motor.swash_angle"])],
                    [res["cumulative_efficiency"] * 100.0]]
        for ax, lines, wanted in zip(axes, drawn, expected, strict=True):
            assert len(lines) == len(wanted), ax.get_ylabel()
            for line, values in zip(lines, wanted, strict=True):
                np.testing.assert_allclose(line, values, rtol=1e-12, err_msg=ax.get_ylabel())
    monkeypatch.undo()
    for figure in figures:
        plt.close(figure)


def test_study_report_tables_10_and_11(results, tmp_path, monkeypatch):
    # The four cases are those of the fixture (both drag settings get the same ones here):
    # what is checked is the bookkeeping of `run_all` and the text of `format_table`.
    calls, plotted = [], []

    def case_of_the_fixture(case, folder=None):
        calls.append((case.params.regularization, case.control, case.motor, folder))
        summary, res = results[(case.control, case.motor)]
        return dict(summary), res

    def comparison(control, runs, out_dir):
        plotted.append((control, calls[-1][0], sorted(runs), out_dir))

    monkeypatch.setattr(swing_study, "run_case", case_of_the_fixture)
    monkeypatch.setattr(swing_study, "plot_comparison", comparison)
    report = swing_study.run_all(tmp_path)
    # Trajectories and figures for the default zero-swash drag setting only (its docstring).
    # Per setting: the four cases, then the position cases on the moving target.
    assert [c[3] for c in calls] == ([tmp_path / f"{c}_{m}" for c, m in CASES] + [None] * 2
                                     + [None] * 6)
    variants = report["settings"]["default"]["variants"]
    assert sorted(variants) == ["position_fixed_moving_target",
                                "position_variable_moving_target"]
    assert {v["position_task"] for v in variants.values()} == {"moving_target"}
    assert plotted == [(control, DEFAULT_REGULARIZATION, ["fixed", "variable"], tmp_path)
                       for control in ("velocity", "position")]
    assert report == json.loads((tmp_path / "summary.json").read_text())
    # Table 10: what the variable motor saves against the fixed one under velocity control.
    fixed, variable = results[("velocity", "fixed")][0], results[("velocity", "variable")][0]
    saving = fixed["E_in_J"] - variable["E_in_J"]
    output_difference = fixed["E_out_J"] - variable["E_out_J"]
    setting = report["settings"]["default"]
    assert setting["velocity_input_energy_saving_J"] == saving
    assert setting["velocity_output_energy_difference_J"] == output_difference
    text = format_table(report).splitlines()
    # Table 11: one row per case, the efficiency in % under both settings, the thesis beside.
    for control, motor in CASES:
        summary = results[(control, motor)][0]
        row = next(line for line in text if line.startswith(f"{control} PID, {motor} motor"))
        percent = f"{100 * summary['cumulative_efficiency']:.2f}%"
        assert row.split()[4:7] == [percent, percent, f"{THESIS_TABLE11[(control, motor)]:.2f}%"]
    # Table 10 in kJ.
    assert (f"default          input saved {saving / 1e3:8.1f}, "
            f"output difference {output_difference / 1e3:8.1f}") in text[-3]


def test_default_velocity_gains_hold_the_held_targets():
    # The tuned PI of the co-simulation and benchmark checks on the held-targets cycle
    # (200 rpm from 0 to 12 s, a ramp to 1800 rpm from 12 to 16 s, held to 28 s): its
    # integral action removes the steady error of a held target, and the swash is not
    # saturated there, so the speed sits on the target at the end of each hold.
    cycle = work_cycle("held_targets")
    case = SwingCase("velocity", "fixed", gains=DEFAULT_GAINS["velocity"], cycle=cycle)
    res = simulate(swing_circuit(case), 28.0, dt=0.01, initial=initial_conditions())
    for t_end, target_rpm in ((12.0, 200.0), (28.0, 1800.0)):
        k = int(np.argmin(np.abs(res.t - t_end)))
        assert res["inertia.w"][k] == pytest.approx(target_rpm * RPM, rel=1e-3), t_end
        assert 0.0 < res["controller.y"][k] < 1.0
