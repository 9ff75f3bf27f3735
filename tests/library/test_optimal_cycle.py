"""The swing cycle's least-input-energy trajectory against the PID + table simulation on the
same tracking band (`hydrocomp.library.optimal_cycle`)."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from hydrocomp.cli import main
from hydrocomp.library.excavator import (
    ENERGY_TERMS,
    RPM,
    SwingParameters,
    position_task,
    work_cycle,
)
from hydrocomp.library.optimal_cycle import (
    DEFAULT_ANGLE_TOLERANCE,
    DEFAULT_BAND,
    MAKEUP_CONTINUATION,
    MOVE_LAG_TIME,
    POINT_TO_POINT_DT,
    REFINE_FACTOR,
    REFINE_STATE,
    REFINE_THRESHOLD,
    REPLAY_TOLERANCE,
    WIDENING_MARGIN,
    back_off,
    band_on,
    position_bound,
    refine_cycle,
    retune_pid,
    run_mpc,
    solve_cycle,
    solve_windows,
    summarize_position_bound,
    summarize_replay,
    track_optimum,
    velocity_band,
)


def energy_balance_residual(opt) -> float:
    """E_in - (work on the load + losses + stored compression and kinetic energy), relative
    to E_in, from the optimum's own quadratures (the README's energy account)."""
    losses = sum(opt.final(f"energy.{k}") for k in ENERGY_TERMS if k.endswith("_loss"))
    J = SwingParameters().inertia
    kinetic = 0.5 * J * (opt["inertia.w"][-1] ** 2 - opt["inertia.w"][0] ** 2)
    e_in = opt.final("energy.pump_shaft")
    stored = opt.final("energy.hose_stored") + kinetic
    return (e_in - opt.final("energy.load") - losses - stored) / e_in


@pytest.fixture(scope="module")
def window():
    """The first 20 s of the cycle (dig at 200 rpm, then the ramp to 1800 rpm), velocity
    control, fixed motor, 0.1 s grid."""
    return solve_cycle("velocity", "fixed", t_end=20.0)


def test_optimum_needs_no_more_input_energy_than_the_pid_on_the_same_band(window):
    opt, pid, pid_held, problem = window
    assert opt.success
    e_pid = float(np.interp(20.0, pid.t, pid["energy.pump_shaft"]))
    # Both PID trajectories lie in the band: the continuous one and its controls held on
    # the grid (the feasible point the solve starts from).
    assert opt.final("energy.pump_shaft") <= pid_held.final("energy.pump_shaft")
    assert opt.final("energy.pump_shaft") <= e_pid
    # Inside the band at every grid point (IPOPT's tolerance, scaled by 100 rad/s), and the
    # band contains the held replay with the margin to spare at every 5 ms sample.
    lower, upper = band_on(problem.constraints[0], opt.t)
    w = opt["inertia.w"]
    lo, hi = band_on(problem.constraints[0], pid_held.t)
    spare = WIDENING_MARGIN * DEFAULT_BAND
    assert np.all(pid_held["inertia.w"] >= lo + spare * (1 - 1e-9))
    assert np.all(pid_held["inertia.w"] <= hi - spare * (1 - 1e-9))
    assert np.all(w[1:] >= lower[1:] - 1e-5) and np.all(w[1:] <= upper[1:] + 1e-5)
    assert np.all((opt.controls["pump.swash_fraction"] >= -1e-8)
                  & (opt.controls["pump.swash_fraction"] <= 1 + 1e-8))


def test_optimum_conserves_energy(window):
    # The quadratures of the collocated trajectory close the energy account as the
    # simulation's do (tests/library/test_swing.py), to the transcription's accuracy.
    opt = window.optimal
    assert abs(energy_balance_residual(opt)) < 1e-3


def test_optimal_controls_replayed_by_sundials_give_the_same_energy_and_band(window):
    # A second route: the optimal controls, held over each interval, integrated by CVODES
    # at 1e-8 instead of collocated. What the transcription reports must be what the
    # circuit does with those controls (measured: E_in to 2e-5).
    opt, pid, pid_held, problem = window
    again = problem.replay(opt.controls)
    e_opt, e_again = opt.final("energy.pump_shaft"), again.final("energy.pump_shaft")
    assert e_again == pytest.approx(e_opt, rel=1e-3)
    lower, upper = band_on(problem.constraints[0], opt.t)
    w = again["inertia.w"]
    excess = np.max(np.maximum(lower[1:] - w[1:], w[1:] - upper[1:]))
    # The collocated speed is in the band (the first test); SUNDIALS's, with the same
    # controls, leaves it by the transcription's error, within the band's margin
    # (measured 0.6 rpm, at 1.0 s, where the relief-limited spin-up ends).
    assert excess < REPLAY_TOLERANCE * DEFAULT_BAND
    report = summarize_replay(opt, again, lower, upper, "inertia.w",
                              tolerance=REPLAY_TOLERANCE * DEFAULT_BAND)
    assert report["max_band_excess"] == pytest.approx(max(excess, 0.0))


def test_an_ungraded_first_interval_is_caught_by_the_replay(window):
    # Without the graded first interval (FIRST_INTERVAL_SPLITS) one 0.1 s Radau interval
    # spans the pressure's rise from 10 MPa to the relief setting within milliseconds; the
    # optimum uses the transcription's error there (its collocated speed runs 5.5 rpm ahead
    # of the circuit's), so its replay leaves the band and the report says so.
    ungraded = solve_cycle("velocity", "fixed", t_end=20.0, pid=window.pid,
                           first_interval_splits=0)
    opt, problem = ungraded.optimal, ungraded.problem
    again = problem.replay(opt.controls)
    lower, upper = band_on(problem.constraints[0], opt.t)
    with pytest.warns(UserWarning, match="leaves the band by"):
        report = summarize_replay(opt, again, lower, upper, "inertia.w",
                                  tolerance=REPLAY_TOLERANCE * DEFAULT_BAND)
    assert report["max_band_excess"] > 5 * RPM
    # ... and it claims less input energy than the graded optimum of the same band.
    assert opt.final("energy.pump_shaft") < window.optimal.final("energy.pump_shaft")


def test_grid_refinement_moves_the_optimum_by_less_than_half_a_percent(window):
    # The band is a function of time only, so the 0.05 s grid (nested in the 0.1 s one)
    # has every 0.1 s trajectory among its feasible points (measured change: 1.2e-5).
    fine = solve_cycle("velocity", "fixed", t_end=20.0, dt=0.05, pid=window.pid,
                       start=window.optimal, continuation=())
    assert fine.optimal.success
    assert fine.optimal.stats["n_intervals"] == 2 * 200 + 4
    change = fine.optimal.final("energy.pump_shaft") / window.optimal.final(
        "energy.pump_shaft") - 1
    assert math.fabs(change) < 5e-3


def test_band_upper_edge_follows_the_coast_down():
    # With the pump at zero, the load torque alone decelerates J: dw/dt = -T_load / J.
    cycle = work_cycle("held_targets")
    grid = np.linspace(28.0, 32.0, 41)  # its 1800 -> 200 rpm ramp under 60 N m of load
    lower, upper = velocity_band(cycle, grid, 30 * RPM, 7.2579)
    assert upper[-1] == pytest.approx(cycle.speed(28.0) + 30 * RPM - 4.0 * 60 / 7.2579,
                                      rel=1e-9)
    np.testing.assert_allclose(lower, cycle.speed(grid) - 30 * RPM)


def test_cli_writes_summary_and_trajectories(tmp_path):
    out = tmp_path / "opt"
    code = main(["optimal-cycle", "--control", "velocity", "--motor", "variable",
                 "--t-end", "3", "--mpc-horizon", "10", "--out", str(out)])
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["optimal"]["E_in_J"] <= summary["pid"]["E_in_J"]
    # The controller runs the same band: the optimum bounds it (transcription accuracy).
    assert summary["mpc"]["samples"] == 30 and summary["mpc"]["completed"]
    assert summary["mpc"]["E_in_J"] >= summary["optimal"]["E_in_J"] * (1 - 5e-3)
    assert summary["mpc"]["solve_time_mean_s"] > 0
    assert summary["solver"]["n_intervals"] == 30 + 4  # the graded first interval
    header = (out / "trajectories.csv").read_text().splitlines()[0]
    assert "optimal.motor.swash_fraction" in header
    # The first 3 s are one phase of the cycle (its table's first row): the phase's energies
    # are the run's, and both motor fractions lie in the optimizer's range [0.05, 1].
    (phase,) = summary["motor_displacement_by_phase"]
    assert phase["phase"] == "hold 500 rpm, 200 N m"
    assert phase["optimal_E_in_J"] == pytest.approx(summary["optimal"]["E_in_J"], rel=1e-9)
    assert phase["pid_E_in_J"] == pytest.approx(summary["pid"]["E_in_J"], rel=1e-6)
    for key in ("optimal_motor_fraction", "table_motor_fraction"):
        assert 0.05 - 1e-9 <= phase[key] <= 1 + 1e-9
    assert (out / "optimal_velocity_variable.png").exists()


def test_cli_solves_through_the_continuation_on_request(tmp_path):
    # On the moving target (the variant kept beside the point-to-point task), whose band is
    # widened around the PID: the PID's E_in is a feasible value the optimum must not exceed.
    out = tmp_path / "continued"
    code = main(["optimal-cycle", "--control", "position", "--motor", "fixed", "--t-end", "2",
                 "--position-task", "moving_target", "--continuation", "--out", str(out)])
    summary = json.loads((out / "summary.json").read_text())
    assert code == 0 and summary["success"]
    assert len(summary["solver"]["continuation"]) == len(MAKEUP_CONTINUATION) + 1
    assert summary["optimal"]["E_in_J"] <= summary["pid"]["E_in_J"]


@pytest.mark.slow
@pytest.mark.parametrize("control, motor", [("velocity", "fixed"), ("velocity", "variable"),
                                            ("position", "fixed"), ("position", "variable")])
def test_whole_cycle_bound_converges_below_the_pid(control, motor):
    # The whole cycle (README's table): IPOPT converges, the optimum needs less input energy
    # than the PID's held replay on the same band, SUNDIALS replaying its controls gives the
    # same E_in and stays in the band, and the energy accounts balance.
    # Position control on the moving target: the band widened around the PID (the
    # point-to-point task's bound is tested below).
    bound = solve_cycle(control, motor, position_task="moving_target")
    opt = bound.optimal
    assert opt.success, opt.status
    assert opt.final("energy.pump_shaft") <= bound.pid_held.final("energy.pump_shaft")
    constraint = bound.problem.constraints[0]
    report = summarize_replay(opt, bound.problem.replay(opt.controls),
                              *band_on(constraint, opt.t), constraint.name)
    assert math.fabs(report["E_in_relative_difference"]) < 1e-3
    # The CLI warns above REPLAY_TOLERANCE of the band; the position replays exceed that by
    # up to 30 % (README: 0.039 against 0.030 deg), so this bounds them at twice it.
    tolerance = DEFAULT_BAND if control == "velocity" else DEFAULT_ANGLE_TOLERANCE
    assert report["max_band_excess"] < 2 * REPLAY_TOLERANCE * tolerance
    assert abs(energy_balance_residual(opt)) < 1e-3


def test_windows_are_the_cycle_problem_shifted(window):
    # The first 4 s cut into two 2 s windows: the first is the problem solve_cycle builds
    # for t_end = 2 s (without the continuation), the second starts from the held PID's
    # state at 2 s; each needs no more than the held PID over the same window.
    cycle = dataclasses.replace(work_cycle(), duration=4.0)
    windows = solve_windows("velocity", "fixed", width=2.0, cycle=cycle, pid=window.pid)
    assert [w.t_start for w in windows] == [0.0, 2.0]
    direct = solve_cycle("velocity", "fixed", t_end=2.0, pid=window.pid,
                         continuation=()).optimal
    first, second = (w.optimal for w in windows)
    assert first.success and second.success
    assert first.objective == pytest.approx(direct.objective, rel=1e-6)
    assert second.t[0] == pytest.approx(2.0)
    for w in windows:
        spent = w.optimal.final("energy.pump_shaft") - w.optimal["energy.pump_shaft"][0]
        assert w.energy == pytest.approx(spent, rel=1e-12)
        assert spent <= w.pid_held_energy
    # A width that leaves part of the cycle out is refused, not solved in part.
    with pytest.raises(ValueError, match="divide the cycle"):
        solve_windows("velocity", "fixed", width=3.0, cycle=cycle, pid=window.pid)


@pytest.mark.slow
def test_grid_refinement_over_the_first_40_seconds():
    # The first 40 s hold the dig at 500 rpm, the ramp to 1800 rpm and its coast-down
    # (measured: 985.33 / 985.23 kJ on 0.1 / 0.05 s, a change of 1.0e-4).
    coarse = solve_cycle("velocity", "fixed", t_end=40.0, dt=0.1)
    fine = solve_cycle("velocity", "fixed", t_end=40.0, dt=0.05, pid=coarse.pid,
                       start=coarse.optimal, continuation=())
    assert coarse.optimal.success and fine.optimal.success
    change = fine.optimal.final("energy.pump_shaft") / coarse.optimal.final(
        "energy.pump_shaft") - 1
    assert math.fabs(change) < 5e-3


def test_mpc_tracks_the_band_and_needs_at_least_the_bound(window):
    # Receding horizon of 2 s on the same band, the circuit integrated by SUNDIALS between
    # samples: a feasible trajectory of the same problem, so the whole-window optimum is a
    # lower bound on its E_in (to the transcription's accuracy, 0.5 % as above).
    opt, pid, pid_held, problem = window
    mpc = run_mpc("velocity", "fixed", t_end=20.0, horizon=20, pid=pid)
    run = mpc.run
    assert run.completed
    assert all(s.status == "Solve_Succeeded" for s in mpc.controller.steps)
    assert len(mpc.controller.steps) == 200
    e_mpc = run.trajectory.final("energy.pump_shaft")
    assert e_mpc >= opt.final("energy.pump_shaft") * (1 - 5e-3)
    lower, upper = band_on(problem.constraints[0], run.trajectory.t)
    w = run.trajectory["inertia.w"]
    assert np.all(w[1:] >= lower[1:] - RPM) and np.all(w[1:] <= upper[1:] + RPM)
    assert np.all(mpc.controller.solve_times() > 0)


# ---------------------------------------------------------------- point-to-point position
#: The point-to-point task's first move and the start of its dwell: dig 0-24 s, loaded swing
#: to pi/2 rad 24-32 s, dump 32-56 s (the task's data file; checked below from
#: PositionTask.phases), the first 8 s of it.
P2P_HORIZON = 40.0


def expected_bound(t: float) -> tuple[float, float]:
    """The bound at `t` [s] written from PositionTask.phases: the location +- 1 deg in a
    dwell and at the end of a move; in a move from x0 to x1 (upwards on this task) the
    desired angle less the angle the move covers in one second, not below x0 - 1 deg, up to
    x1 + 1 deg."""
    tol = math.radians(1.0)
    for _name, a, b, x0, x1, _ in position_task().phases():
        if x0 == x1 and a <= t <= b:
            return x1 - tol, x1 + tol
        if x0 != x1 and a <= t < b:
            assert x1 > x0
            desired = x0 + (x1 - x0) * (t - a) / (b - a)
            lag = (x1 - x0) / (b - a) * 1.0
            return max(desired - lag, x0 - tol), x1 + tol
    raise AssertionError(t)


def test_position_bound_edges_are_the_stated_tolerance_around_the_task():
    task = position_task()
    phases = task.phases()
    assert [p[1:3] for p in phases[:3]] == [(0.0, 24.0), (24.0, 32.0), (32.0, 56.0)]
    assert math.degrees(DEFAULT_ANGLE_TOLERANCE) == pytest.approx(1.0)
    assert MOVE_LAG_TIME == 1.0
    # Dwell starts, middles and ends, the move's start, middle and last instant before its
    # end, and times in the return and the hold.
    times = np.array([0.0, 12.0, 24.0, 24.05, 28.0, 31.99, 32.0, 44.0, 56.0, 60.0, 79.9, 80.0,
                      120.0, 160.0])
    lower, upper = position_bound(task, times)
    for t, lo, up in zip(times, lower, upper):
        want = expected_bound(float(t))
        assert (lo, up) == pytest.approx(want, abs=1e-12), t
    # In the middle of the loaded swing: the desired angle (pi/4 at 28 s) less one second
    # of the move, 311.25 rpm at the motor over the 166:1 gear = 11.25 deg (the task's own
    # numbers); above it the location plus 1 deg.
    assert math.degrees(lower[4]) == pytest.approx(45.0 - 311.25 * 6 / 166, abs=1e-9)
    assert math.degrees(upper[4]) == pytest.approx(91.0, abs=1e-9)
    # At the end of the move, as in the dwell: 90 +- 1 deg.
    assert np.degrees([lower[6], upper[6]]) == pytest.approx([89.0, 91.0], abs=1e-9)
    with pytest.raises(ValueError, match="tolerance"):
        position_bound(task, times, tolerance=0.0)


@pytest.fixture(scope="module")
def p2p():
    """The point-to-point task's first move and part of the dump, position control, fixed
    motor, on the CLI's grid for the task (POINT_TO_POINT_DT); about 80 s, so the tests
    that use it are marked slow."""
    return solve_cycle("position", "fixed", t_end=P2P_HORIZON, dt=POINT_TO_POINT_DT)


@pytest.mark.slow
def test_point_to_point_problem_uses_the_bound_not_widened(p2p):
    opt, pid, pid_held, problem = p2p
    assert opt.success
    constraint = problem.constraints[0]
    assert constraint.name == "swing_angle.angle"
    # The solve's bound at times away from the 5 ms sampling's ramps at the move's ends:
    # the stated bound, not widened around the PID.
    times = np.array([1.0, 23.9, 24.5, 28.0, 31.9, 32.0, 36.0, 39.9])
    lower, upper = band_on(constraint, times)
    for t, lo, up in zip(times, lower, upper):
        assert (lo, up) == pytest.approx(expected_bound(float(t)), abs=1e-9), t
    # The optimum keeps it at every grid point (IPOPT's tolerance).
    lo, up = band_on(constraint, opt.t)
    angle = opt["swing_angle.angle"]
    assert np.all(angle[1:] >= lo[1:] - 1e-6) and np.all(angle[1:] <= up[1:] + 1e-6)


@pytest.mark.slow
def test_point_to_point_optimum_replayed_by_sundials_keeps_the_bound(p2p):
    opt, pid, pid_held, problem = p2p
    again = problem.replay(opt.controls)
    # Independently of the solve's table: the bound written from the task's phases.
    want = np.array([expected_bound(float(t)) for t in again.t])
    angle = again["swing_angle.angle"]
    excess = float(np.max(np.maximum(want[1:, 0] - angle[1:], angle[1:] - want[1:, 1])))
    assert excess <= REPLAY_TOLERANCE * DEFAULT_ANGLE_TOLERANCE
    # At the end of the move and through the dump: at pi/2 within 1 deg (plus that).
    dump = (again.t >= 32.0) & (again.t <= P2P_HORIZON)
    assert np.max(np.abs(angle[dump] - math.pi / 2)) <= DEFAULT_ANGLE_TOLERANCE * (
        1 + REPLAY_TOLERANCE)
    assert again.final("energy.pump_shaft") == pytest.approx(opt.final("energy.pump_shaft"),
                                                            rel=1e-3)


@pytest.mark.slow
def test_tracking_the_optimum_keeps_the_bound_where_the_open_loop_replay_drifts(p2p):
    # A pump 3 % smaller than the one the optimum was solved for. Open loop (feedback gain
    # 1e-9 1/rad, integral time 1e9 s: none), the swing falls short of the loaded swing's
    # 90 deg move by about 3 % of it, 2.7 deg, of which the bound's 1 deg tolerance takes
    # one; with the PI on the angle's deviation from the optimum's angle it keeps the bound
    # to REPLAY_TOLERANCE.
    task = position_task()
    base = SwingParameters()
    small = dataclasses.replace(base, pump_displacement=0.97 * base.pump_displacement)
    allowed = REPLAY_TOLERANCE * DEFAULT_ANGLE_TOLERANCE
    open_loop = track_optimum(p2p, task, "fixed", params=small, ks=(1e-9,), tis=(1e9,))
    tracked = track_optimum(p2p, task, "fixed", params=small)
    assert open_loop.max_excess > math.radians(0.03 * 90.0 - 1.0)
    assert tracked.max_excess <= allowed
    assert len(tracked.tried) == 10
    # On the plant it was solved for the feedback has next to nothing to correct: the E_in
    # is the optimum's to 1e-4.
    same = track_optimum(p2p, task, "fixed")
    assert same.max_excess <= allowed
    assert same.trajectory.final("energy.pump_shaft") == pytest.approx(
        p2p.optimal.final("energy.pump_shaft"), rel=1e-4)
    # Where the replay (here the open-loop run) leaves the bound and the tracked optimum
    # keeps it, the tracked optimum is the comparison controller.
    summary = summarize_position_bound(task, p2p, open_loop.trajectory, tracked=tracked)
    assert summary["optimum_replay"]["meets_bound"] is False
    assert summary["tracked_optimum"]["meets_bound"] is True
    assert summary["comparison_controller"]["name"].startswith(
        "the optimum's controls fed forward with a PI")
    assert "fed forward with a PI" in summary["statement"]


@pytest.mark.slow
def test_back_off_solves_within_the_tightened_bound_and_judges_the_stated_one(p2p):
    # As if the replay had left the bound by 0.05 deg: the problem is solved within the
    # bound tightened by 1.5 x 0.05 = 0.075 deg. A tighter bound needs no less E_in (to
    # IPOPT's tolerance, 1e-8 relative here), the collocated angle keeps the tightened
    # bound at every grid point, and the replay is judged against the stated 1 deg.
    task = position_task()
    opt = p2p.optimal
    backed = back_off(p2p, task, "fixed", math.radians(0.05))
    assert backed.margin == pytest.approx(math.radians(0.075))
    tight = backed.bound.optimal
    assert tight.success
    assert tight.final("energy.pump_shaft") >= opt.final("energy.pump_shaft") * (1 - 1e-8)
    lower, upper = position_bound(task, tight.t, DEFAULT_ANGLE_TOLERANCE - backed.margin)
    angle = tight["swing_angle.angle"]
    assert np.all(angle >= lower - 1e-6) and np.all(angle <= upper + 1e-6)
    assert backed.max_excess <= REPLAY_TOLERANCE * DEFAULT_ANGLE_TOLERANCE
    summary = summarize_position_bound(task, p2p, p2p.problem.replay(opt.controls),
                                       backed_off=backed)
    assert summary["backed_off"]["margin_deg"] == pytest.approx(0.075)
    assert summary["backed_off"]["meets_bound"] is True
    # The optimum's own replay keeps the bound here: it stays the comparison controller.
    assert summary["comparison_controller"]["name"] == (
        "the optimum's controls replayed open loop by SUNDIALS")
    with pytest.raises(ValueError, match="back_off: the margin 1.5 deg"):
        back_off(p2p, task, "fixed", math.radians(1.0))


@pytest.mark.slow
def test_summary_says_where_the_pid_leaves_the_bound_and_names_the_comparison(p2p):
    opt, pid, pid_held, problem = p2p
    task = position_task()
    again = problem.replay(opt.controls)
    retuned = retune_pid("fixed", task, P2P_HORIZON, ks=(0.03, 1.0), tis=(40.0,))
    summary = summarize_position_bound(task, p2p, again, retuned)
    # The PID's own distance from the location at the end of the loaded swing (32 s),
    # less the tolerance: how far it is outside the bound there, at least.
    at_end = abs(float(np.interp(32.0, pid.t, pid["swing_angle.angle"])) - math.pi / 2)
    rows = {r["phase"]: r for r in summary["pid_excess_by_phase"]}
    assert list(rows) == ["dig", "loaded_swing", "dump"]
    assert at_end > math.radians(1.0)
    assert rows["loaded_swing"]["max_excess_deg"] >= math.degrees(at_end) - 1.0 - 1e-9
    assert summary["pid_meets_bound"] is False
    assert "The PID does not meet the bound: " in summary["statement"]
    assert "loaded_swing by up to" in summary["statement"]
    # Both gain pairs were tried; the retuned PID's excess is its own run's.
    assert [(r["k"], r["Ti_s"]) for r in summary["retuned_pid"]["tried"]] == [(0.03, 40.0),
                                                                             (1.0, 40.0)]
    assert summary["retuned_pid"]["max_excess_deg"] == min(
        r["max_excess_deg"] for r in summary["retuned_pid"]["tried"])
    comparison = summary["comparison_controller"]["name"]
    assert comparison in summary["statement"]
    if summary["retuned_pid"]["meets_bound"]:
        assert comparison.startswith("the position PID retuned")
    else:
        assert comparison == "the optimum's controls replayed open loop by SUNDIALS"
    assert summary["optimum_replay"]["meets_bound"] and summary["bound_holds"]


@pytest.mark.slow
def test_refine_cycle_cuts_the_intervals_of_large_local_error_and_solves_again(p2p):
    # One round forced (no excess allowed): the cut intervals are those whose local speed
    # error exceeds the threshold, each in REFINE_FACTOR parts; the refined optimum is the
    # same problem's on a finer grid, so E_in moves by the transcription's error only.
    task = position_task()
    errors = np.abs(p2p.problem.local_errors(p2p.optimal)[
        p2p.problem.model.state_names.index(REFINE_STATE)])
    flagged = int(np.sum(errors > REFINE_THRESHOLD))
    assert flagged > 0
    refined = refine_cycle(p2p, task, rounds=1, replay_tolerance=0.0)
    first, second = refined.rounds
    assert first["intervals_cut"] == flagged
    assert first["max_local_error"] == pytest.approx(errors.max())
    assert second["intervals"] == first["intervals"] + flagged * (REFINE_FACTOR - 1)
    opt = refined.bound.optimal
    assert opt.success and opt.t.size == second["intervals"] + 1
    # Every point of the old grid is on the new one.
    assert np.all(np.min(np.abs(p2p.optimal.t[:, None] - opt.t[None, :]), axis=1) < 1e-9)
    assert second["E_in_J"] == pytest.approx(first["E_in_J"], rel=1e-3)
    # The replay still keeps the bound (it did on the coarser grid).
    assert second["replay_max_excess_deg"] <= math.degrees(
        REPLAY_TOLERANCE * DEFAULT_ANGLE_TOLERANCE)
    again = refined.bound.problem.local_errors(opt)[
        refined.bound.problem.model.state_names.index(REFINE_STATE)]
    assert np.max(np.abs(again)) < errors.max()


def test_refine_cycle_stops_when_the_replay_keeps_the_bound():
    # The first 2 s of the dig: the replay keeps the bound, so nothing is cut or solved.
    bound = solve_cycle("position", "fixed", t_end=2.0, dt=POINT_TO_POINT_DT)
    refined = refine_cycle(bound, position_task())
    assert len(refined.rounds) == 1 and refined.bound is bound
    assert refined.rounds[0]["replay_max_excess_deg"] <= math.degrees(
        REPLAY_TOLERANCE * DEFAULT_ANGLE_TOLERANCE)
    assert "intervals_cut" not in refined.rounds[0]


def test_cli_point_to_point_reports_the_bound(tmp_path):
    # The first 2 s of the dig: the summary carries the bound and the PID's verdict.
    out = tmp_path / "p2p"
    code = main(["optimal-cycle", "--control", "position", "--motor", "fixed", "--t-end", "2",
                 "--no-retune", "--out", str(out)])
    summary = json.loads((out / "summary.json").read_text())
    assert code == 0 and summary["success"]
    bound = summary["position_bound"]
    assert bound["bound"]["angle_tolerance_deg"] == pytest.approx(1.0)
    assert bound["bound"]["widened_around_pid"] is False
    assert bound["optimum_replay"]["meets_bound"]
    # The replay keeps the bound at once: no mesh refinement round.
    # 2 s on 0.05 s, the first interval graded into five (FIRST_INTERVAL_SPLITS = 4).
    assert [r["intervals"] for r in summary["mesh_refinement"]] == [40 + 4]
    assert bound["comparison_controller"]["name"] == (
        "the optimum's controls replayed open loop by SUNDIALS")
    assert isinstance(bound["pid_meets_bound"], bool)
    # report.md renders the same summary: its energies (kJ, two decimals), the replay's
    # excess and one row per refinement round.
    report = (out / "report.md").read_text()
    assert f"| optimum | {summary['optimal']['E_in_J'] / 1e3:.2f} |" in report
    assert f"| PID | {summary['pid']['E_in_J'] / 1e3:.2f} |" in report
    assert f"largest excess {bound['optimum_replay']['max_excess_deg']:.4f} deg" in report
    assert report.count("\n| 0 | 44 | - |") == 1
    assert f"no less E_in): {'yes' if summary['bound_holds'] else 'no'}." in report


def test_cli_refuses_mpc_on_the_point_to_point_task(capsys):
    # run_mpc keeps the moving target's widened band: on the point-to-point task it would
    # control to another problem than the bound's, so it is refused before any solve.
    code = main(["optimal-cycle", "--control", "position", "--mpc-horizon", "5", "--t-end", "1"])
    assert code == 2
    assert "--position-task moving_target" in capsys.readouterr().err
