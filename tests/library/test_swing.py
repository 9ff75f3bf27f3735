"""The swing-drive study: energy balance, completion and tracking of the four cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hydrocomp.design.lookup import DisplacementTable
from hydrocomp.library.excavator import (
    SwingCase,
    swing_plant,
    work_cycle,
)
from hydrocomp.library.swing_study import run_case

CASES = [(c, m) for c in ("velocity", "position") for m in ("fixed", "variable")]


@pytest.fixture(scope="module")
def results():
    return {(c, m): run_case(SwingCase(c, m)) for c, m in CASES}


@pytest.mark.parametrize("control,motor", CASES)
def test_energy_balance_closes(results, control, motor):
    summary, _ = results[(control, motor)]
    assert summary["completed"]
    assert summary["duration_s"] == pytest.approx(160.0)
    # E_in - E_load - losses - change of stored energy, relative to E_in: below 0.5 %.
    assert abs(summary["energy_balance_residual_J"]) < 5e-3 * summary["E_in_J"]
    assert all(v >= -1e-6 * summary["E_in_J"] for v in summary["losses_J"].values())
    assert 0.0 < summary["cumulative_efficiency"] < 1.0


@pytest.mark.parametrize("motor", ["fixed", "variable"])
def test_velocity_control_tracks_where_the_pump_is_not_saturated(results, motor):
    summary, res = results[("velocity", motor)]
    assert summary["rms_error_unsaturated"] < 40.0  # rpm, against speeds of 200-1800 rpm
    # In the constant-speed phases (20-24 s loaded swing at 1800 rpm) the speed holds.
    window = (res.t > 20.0) & (res.t < 24.0)
    np.testing.assert_allclose(res["motor_speed.w"][window] * 30 / math.pi, 1800.0, atol=40.0)


@pytest.mark.parametrize("motor", ["fixed", "variable"])
def test_position_control_reaches_each_target(results, motor):
    _, res = results[("position", motor)]
    angle = np.degrees(res["swing_angle.angle"])
    assert angle[np.searchsorted(res.t, 79.0)] == pytest.approx(180.0, abs=15.0)
    assert angle[-1] == pytest.approx(360.0, abs=15.0)


def test_variable_motor_follows_the_table_and_the_pressure_override(results):
    _, res = results[("velocity", "variable")]
    x_m = np.degrees(res["motor.swash_angle"]) / 17.0
    assert np.all((x_m >= 0.05 - 1e-9) & (x_m <= 1.0 + 1e-9))
    high = res["hose.p"] > 32.5e6
    assert np.any(high), "the cycle should reach the override pressure"
    # At high pressure the override adds 6.5 deg on top of the table value.
    assert np.min(x_m[high]) > 6.0 / 17.0


def test_work_cycle_is_data():
    cycle = work_cycle()
    assert cycle.duration == 160.0
    assert cycle.load_torque(0.0) == pytest.approx(25.0)  # Table 9
    assert cycle.load_torque.values.min() >= 0.0 and cycle.load_torque.values.max() <= 200.0
    assert cycle.speed.values.max() * 30 / math.pi <= 2000.0
    restricted = cycle.restricted_speed(600, 1400)
    assert restricted.speed.values.min() * 30 / math.pi == pytest.approx(600.0)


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


def test_table_fed_by_motor_torque_avoids_the_relief_valve(results):
    summary_load, _ = results[("velocity", "variable")]
    summary_motor, _ = run_case(SwingCase("velocity", "variable", schedule_torque="motor"))
    # The load-torque table undersizes the motor while it accelerates the inertia.
    assert summary_load["losses_J"]["relief_loss"] > 10 * summary_motor["losses_J"]["relief_loss"]
    assert summary_motor["E_in_J"] < summary_load["E_in_J"]


@pytest.mark.parametrize("control,motor", CASES)
def test_make_up_valve_keeps_the_line_above_vacuum(results, control, motor):
    _, res = results[(control, motor)]
    # Without the make-up valve the motor overrunning the pump pulled the line to -29 MPa;
    # with it the line stays above vacuum (-0.1 MPa gauge).
    assert res["hose.p"].min() > -0.1e6
