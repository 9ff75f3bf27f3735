"""The default work cycle against the thesis's evidence (its CSV header cites each passage),
the held-targets alternative, and Tables 10-11 under both zero-swash drag settings."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

from hydrocomp import TimeTable, simulate
from hydrocomp.components.efficiency import (
    DEFAULT_REGULARIZATION,
    RAW_ZERO_SWASH,
    THESIS_PUMP_LAW,
    Regularization,
)
from hydrocomp.design.lookup import TABLE_3_SPEED_RATIOS
from hydrocomp.library.excavator import (
    SwingCase,
    SwingParameters,
    initial_conditions,
    position_task,
    swing_circuit,
    swing_plant,
    work_cycle,
)
from hydrocomp.library.swing_study import (
    THESIS_TABLE10_SAVING,
    THESIS_TABLE11,
    format_table,
    run_all,
)

RPM = math.pi / 30
PARAMS = SwingParameters()


def full_swash_speed(load_torque: float) -> float:
    """Steady motor speed [rad/s] of the fixed-motor plant with the pump at full swash."""
    model = swing_plant("fixed").compile()
    res = simulate(model, 30.0, dt=0.1, initial=initial_conditions(),
                   inputs={"pump.swash_fraction": 1.0, "load.torque_input": load_torque})
    w = res["motor_speed.w"]
    assert abs(w[-1] - w[-11]) < 1e-3 * w[-1], "not settled"
    return float(w[-1])


def test_top_speed_is_beyond_what_the_pump_delivers():
    # The drives "fail to reach the upper limits of this desired velocity" (sec 5.5) because
    # "the pump reaches the maximum flow limit" (sec 6.1): the cycle's top speed must be out
    # of reach.
    cycle = work_cycle()
    top = cycle.speed.values.max()
    assert top == pytest.approx(2000 * RPM)  # the top of Fig 6's axis
    for load in np.unique(cycle.load_torque.values):
        assert full_swash_speed(load) < top, load


def test_no_slow_phase_below_the_lowest_table_3_speed_ratio():
    cycle = work_cycle()
    ratios = cycle.speed.values / PARAMS.pump_speed
    assert ratios.min() >= TABLE_3_SPEED_RATIOS[0] - 1e-12  # 0.25, Tables 2-3
    assert TABLE_3_SPEED_RATIOS[0] == 0.25


def test_load_torque_within_fig7_and_shifted_twenty_seconds():
    cycle = work_cycle()
    values = cycle.load_torque.values
    assert values.min() >= 0.0 and values.max() <= 200.0  # Fig 7's axis
    # Sec 5.1: the disturbance while digging and carrying, i.e. on [0, 40) and [80, 120) s of
    # the speed cycle; sec 5.5: started twenty seconds sooner, so on [-20, 20), [60, 100),
    # [140, 180) s.
    t = np.arange(0.0, 160.0, 0.5)
    expected = np.where(((t + 20.0) % 80.0) < 40.0, 200.0, 25.0)
    np.testing.assert_array_equal(cycle.load_torque(t), expected)
    # The slow (dig, dump) and fast (loaded swing, empty return) phases it is shifted from.
    for t0 in (0.0, 80.0):
        assert cycle.speed(t0 + 12.0) == pytest.approx(500 * RPM)   # dig
        assert cycle.speed(t0 + 32.0) == pytest.approx(2000 * RPM)  # loaded swing
        assert cycle.speed(t0 + 52.0) == pytest.approx(500 * RPM)   # dump
        assert cycle.speed(t0 + 72.0) == pytest.approx(2000 * RPM)  # empty return


def test_position_target_is_the_continuous_integral_of_the_speed():
    cycle = work_cycle()
    assert cycle.angle is None
    t = np.linspace(0.0, 160.0, 160_001)
    reference = cumulative_trapezoid(cycle.speed(t), t, initial=0.0) / PARAMS.gear_ratio
    np.testing.assert_allclose(cycle.target_angle(t), reference, atol=1e-6)
    # The axis of "Excavator Position (rad)" (Fig 36), 0-120: the target ends between 100
    # and 120.
    assert 100.0 < cycle.target_angle(160.0) <= 120.0
    # The circuit integrates the same target as a state: continuous, and equal to it.
    model = swing_circuit(SwingCase("position", "fixed",
                                    position_task="moving_target")).compile()
    res = simulate(model, 160.0, dt=0.05, initial=initial_conditions())
    desired = res["desired.y"]
    np.testing.assert_allclose(desired, cycle.target_angle(res.t), atol=1e-4)
    # No jump: between samples it moves at most (top speed / gear) x sample time.
    assert np.max(np.abs(np.diff(desired))) <= 2000 * RPM / 166.0 * 0.05 * (1 + 1e-3)


def test_position_task_rests_on_the_thesis_passages_its_header_cites():
    task = position_task()
    # Table 9's initial motor position (0 rad) and load torque (25 N m); sec 2.6: the dump
    # site a quarter turn on, the dig site a full turn (360 deg) on; sec 5.5: the final
    # location at 80 s; Figs 36-39: 160 s.
    assert task.start_angle == 0.0 and task.dwell_loads[0] == 25.0
    assert task.targets == pytest.approx((math.pi / 2, 2 * math.pi))
    assert task.arrival_time(PARAMS.gear_ratio) == pytest.approx(80.0)
    assert task.duration(PARAMS.gear_ratio) == pytest.approx(160.0)
    # Slow: below the velocity cycle's slow phases (500 rpm, its header); the disturbance
    # (200 N m, Fig 7's axis top) on the loaded swing only, 25 N m elsewhere.
    assert max(task.move_speeds_rpm) < work_cycle().speed.values.min() / RPM
    assert task.move_loads == (200.0, 25.0)
    assert set(task.dwell_loads) == {25.0}
    assert task.names == ("dig", "loaded_swing", "dump", "empty_return", "hold")


def test_position_task_tables_are_its_phases():
    task = position_task()
    cycle = task.work_cycle(PARAMS.gear_ratio)
    # By hand: dwell 24 s; pi/2 rad at 311.25 rpm through 166:1 takes
    # (pi/2) 166 / (311.25 pi/30) = 8.0 s; dwell 24 s; 3 pi/2 rad takes 24.0 s; hold 80 s.
    np.testing.assert_allclose(cycle.angle.times, [0, 24, 32, 56, 80, 160], atol=1e-9)
    np.testing.assert_allclose(cycle.angle.values, [0, 0, math.pi / 2, math.pi / 2,
                                                    2 * math.pi, 2 * math.pi], atol=1e-12)
    assert cycle.angle.interpolation == "linear" and cycle.duration == pytest.approx(160.0)
    assert cycle.target_angle(28.0) == pytest.approx(math.pi / 4)  # mid loaded swing
    # The load, held from each phase's start.
    np.testing.assert_array_equal(cycle.load_torque([0.0, 23.9, 24.0, 31.9, 32.0, 70.0, 159.0]),
                                  [25, 25, 200, 200, 25, 25, 25])
    # The desired motor speed during the moves, 0 in the dwells.
    np.testing.assert_allclose(cycle.speed([10.0, 28.0, 40.0, 60.0, 100.0]) / RPM,
                               [0, 311.25, 0, 311.25, 0], atol=1e-9)


def test_a_study_varies_the_task_through_its_dataclass():
    task = dataclasses.replace(position_task(), targets=(math.pi, 2 * math.pi),
                               move_speeds_rpm=(622.5, 622.5), dwells=(10.0, 5.0, 20.0))
    # pi rad at 622.5 rpm through 166:1 takes pi 166 / (622.5 pi / 30) = 8 s, twice.
    assert task.arrival_time(PARAMS.gear_ratio) == pytest.approx(10 + 8 + 5 + 8)
    case = SwingCase("position", "fixed", position_task=task)
    res = simulate(swing_circuit(case).compile(), task.duration(), dt=0.5,
                   initial=initial_conditions())
    np.testing.assert_allclose(res["desired.y"], task.work_cycle().angle(res.t), atol=1e-9)
    # The load torque at the motor shaft is the task's, held from each phase's start.
    np.testing.assert_allclose(res["load.flange.tau"], task.work_cycle().load_torque(res.t),
                               rtol=1e-12)


@pytest.mark.parametrize("change,message", [
    ({"dwells": (1.0, 2.0)}, r"dwells has 2 values, expected 3 for 2 move\(s\)"),
    ({"move_speeds_rpm": (311.25, 0.0)}, r"move_speeds_rpm\[1\] = 0.0 rpm must be positive"),
    ({"dwells": (24.0, -1.0, 80.0)}, r"dwells\[1\] = -1.0 s must be >= 0"),
    ({"targets": (), "move_speeds_rpm": (), "move_loads": (), "dwells": (1.0,),
      "dwell_loads": (25.0,), "names": ()}, "targets is empty"),
])
def test_position_task_refuses_bad_parameters(change, message):
    with pytest.raises(ValueError, match=message):
        dataclasses.replace(position_task(), **change)


def test_position_task_names_and_files(tmp_path):
    with pytest.raises(ValueError, match="position_task must be one of"):
        swing_circuit(SwingCase("position", "fixed", position_task="somewhere"))
    with pytest.raises(FileNotFoundError, match="neither a named task"):
        position_task(tmp_path / "none.csv")
    bad = tmp_path / "bad.csv"
    bad.write_text("phase,target_rad,motor_speed_rpm,dwell_s,load_torque_Nm\n"
                   "dig,1.0,300,,25\n")
    with pytest.raises(ValueError, match=r"row 1 \('dig'\) must be a dwell"):
        position_task(bad)
    # The velocity cases ignore the task.
    assert swing_circuit(SwingCase("velocity", "fixed", position_task="moving_target")).name \
        == "swing_velocity_fixed"


def test_held_targets_cycle_is_kept_as_an_alternative():
    old = work_cycle("held_targets")
    assert old.angle is not None and old.duration == 160.0
    assert np.degrees(old.angle.values.max()) == pytest.approx(360.0)
    assert old.speed.values.min() / PARAMS.pump_speed == pytest.approx(0.1)
    with pytest.raises(FileNotFoundError, match="neither a named cycle"):
        work_cycle("no_such_cycle")


def test_rescaled_cycle_keeps_the_shape():
    cycle = work_cycle()
    robust = cycle.rescaled_speed(600.0, 1400.0)
    assert robust.speed.values.min() == pytest.approx(600 * RPM)
    assert robust.speed.values.max() == pytest.approx(1400 * RPM)
    np.testing.assert_array_equal(robust.speed.times, cycle.speed.times)
    np.testing.assert_array_equal(robust.load_torque.values, cycle.load_torque.values)


def test_rescaling_needs_a_speed_range():
    cycle = work_cycle()
    flat = dataclasses.replace(cycle, speed=TimeTable(cycle.speed.times,
                                                      np.full(cycle.speed.times.size, 1.0)))
    with pytest.raises(ValueError, match=r"constant \(9.5 rpm\), there is no range"):
        flat.rescaled_speed(600.0, 1400.0)
    with pytest.raises(ValueError, match="need 0 <= low_rpm < high_rpm, got 1400.0, 600.0"):
        cycle.rescaled_speed(1400.0, 600.0)


def test_zero_swash_drag_is_an_explicit_parameter():
    w, mu = PARAMS.pump_speed, PARAMS.viscosity
    D = PARAMS.pump_displacement
    own_term = THESIS_PUMP_LAW.Cc * mu * w * D  # the law's viscous drag, 18.7 N m
    reg = DEFAULT_REGULARIZATION
    # Default: the own term divided by 1 - loss_limit (step 6 of Regularization's docs).
    drag = reg.zero_swash_drag(THESIS_PUMP_LAW, 10e6, w, mu, D)
    assert drag == pytest.approx(own_term / (1 - reg.loss_limit), rel=0.01)
    # Raw form T = x D P / eta_t: nothing at x = 0.
    assert RAW_ZERO_SWASH.zero_swash_drag(THESIS_PUMP_LAW, 10e6, w, mu, D) == 0.0
    # Above the cutoff the two settings agree: at x = 0.14 (the pump in the slow phases)
    # the fade factor x^2/(x^2 + (1/140)^2) is 0.9974.
    ratio_default = reg.divided_loss_ratio(0.6, 0.14)
    ratio_raw = RAW_ZERO_SWASH.divided_loss_ratio(0.6, 0.14)
    assert ratio_raw == pytest.approx(ratio_default * 0.14**2 / (0.14**2 + (1 / 140) ** 2))
    with pytest.raises(ValueError, match="drag_cutoff"):
        Regularization(drag_cutoff=-0.1)


def test_tables_10_and_11_beside_the_thesis_under_both_drag_settings(tmp_path):
    report = run_all(tmp_path)
    assert set(report["settings"]) == {"default", "raw_zero_swash"}
    text = format_table(report)
    for setting in report["settings"].values():
        for summary in setting["cases"].values():
            assert summary["completed"]
            assert abs(summary["energy_balance_residual_J"]) < 1e-6 * summary["E_in_J"]
    default = report["settings"]["default"]["cases"]
    raw = report["settings"]["raw_zero_swash"]["cases"]
    for key in default:
        # Without the zero-swash drag the pump takes less: E_in falls, E_out is the same
        # motion (within 0.5 %).
        assert raw[key]["E_in_J"] < default[key]["E_in_J"], key
        assert raw[key]["E_out_J"] == pytest.approx(default[key]["E_out_J"], rel=5e-3)
    for value in THESIS_TABLE11.values():
        assert f"{value:.2f}%" in text
    assert f"{THESIS_TABLE10_SAVING / 1e3:.1f}" in text
    assert "rpm" in text and "rad" in text and "MPa" in text
    assert (tmp_path / "velocity_variable" / "summary.json").exists()
    for control in ("velocity", "position"):
        assert (tmp_path / f"{control}_fixed_vs_variable.png").exists()


@pytest.mark.parametrize("regularization", [DEFAULT_REGULARIZATION, RAW_ZERO_SWASH])
def test_pump_at_zero_swash_drags_what_the_regularization_states(regularization):
    params = SwingParameters(regularization=regularization)
    model = swing_plant("fixed", params).compile()
    res = simulate(model, 1.0, dt=0.1, initial=initial_conditions(params),
                   inputs={"pump.swash_fraction": 0.0, "load.torque_input": 25.0})
    expected = [regularization.zero_swash_drag(THESIS_PUMP_LAW, p, params.pump_speed,
                                               params.viscosity, params.pump_displacement)
                for p in res["pump.dp"]]
    np.testing.assert_allclose(res["pump.torque"], expected, rtol=1e-9, atol=1e-12)
    if regularization.drag_cutoff == 0:
        assert np.min(res["pump.torque"]) > 37.0  # Cc mu w D / (1 - 0.5) at 2000 rpm


def test_the_swing_command_takes_the_position_task():
    import argparse

    from hydrocomp.library import swing_study

    parser = argparse.ArgumentParser()
    swing_study.add_arguments(parser)
    assert parser.parse_args([]).position_task == "point_to_point"
    args = parser.parse_args(["--control", "position", "--position-task", "moving_target"])
    assert args.position_task == "moving_target"
    with pytest.raises(SystemExit):
        parser.parse_args(["--position-task", "nowhere"])
