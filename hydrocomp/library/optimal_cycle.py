"""The swing cycle's efficiency upper bound: the least input energy with which the circuit can
follow the work cycle, independent of any controller.

The open-loop swing circuit (`excavator.swing_plant`'s parts, the cycle's load torque, the
energy accounts of `swing_circuit`) is optimized directly by `hydrocomp.optimal_control`:
pump swash fraction (and, for the variable motor, motor swash fraction) on a control grid,
minimizing the pump shaft energy E_in (a quadrature state of the DAE), subject to

- **velocity control**: the motor speed within a band of the desired speed. The circuit has
  no way to brake but the load torque and its own friction (one-way flow, no back pressure),
  so the band's upper edge follows the fastest coast-down under the load torque alone, and
  wherever the PID's own trajectory leaves the band the band is widened to include it: the
  optimum tracks at every instant at least as well as the PID does (or within the band);
- **position control, point-to-point task** (the default, `PositionTask`): the swing angle
  within `DEFAULT_ANGLE_TOLERANCE` of the location during each dwell and at the end of each
  move, and during a move no more than `MOVE_LAG_TIME` seconds of the move behind the
  desired angle and never past the location (`position_bound`). The bound is not widened:
  where the PID leaves it the summary says so, phase by phase (`bound_excess_by_phase`),
  and the optimum is compared with the best controller found that keeps the bound
  (`comparison_controller`). Where the SUNDIALS replay of the optimum leaves the bound,
  `refine_cycle` cuts the intervals of large local error and solves again (mesh
  refinement), so that the bound the optimum keeps is the circuit's, not the grid's;
- **position control, moving target** (``position_task="moving_target"``, or a `cycle`):
  the swing angle within a tolerance of the target (held, or the desired speed integrated
  through the gear), widened like the speed band to contain the PID's trajectory.

Where the band is widened, the PID + table trajectory is feasible for the same problem, and
the optimum's E_in is a lower bound on it: `summary["pid"]` stands beside
`summary["optimal"]`.

CLI: ``hydrocomp optimal-cycle --control velocity --motor variable --out DIR`` writes
``summary.json``, ``trajectories.csv`` and plots.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

import casadi as ca
import numpy as np

from ..component import Component, TimeTable
from ..components.control import PID
from ..components.sources import TableSource
from ..errors import ArgumentError
from ..model import Model
from ..mpc import ClosedLoopResult, ModelPredictiveController, closed_loop
from ..optimal_control import (
    Control,
    Final,
    OptimalControlError,
    OptimalControlProblem,
    OptimalControlResult,
    control_nodes,
    refine_grid,
    replay,
)
from ..optimal_control import Path as PathConstraint
from ..simulate import SimulationResult, simulate
from ..studies.progress import progress_settings
from ..validation import number_type
from .excavator import (
    ENERGY_TERMS,
    RPM,
    ControllerSettings,
    PositionTask,
    SwingCase,
    SwingParameters,
    WorkCycle,
    _assemble,
    _energy_accounts,
    case_cycle,
    initial_conditions,
    position_task,
    study_gains,
    work_cycle,
)
from .solver_progress import IpoptProgress
from .swing_study import THESIS_TABLE11, run_case

#: Half-width of the velocity tracking band [rad/s] (about 30 rpm, the PID's unsaturated
#: RMS error in the README's Table 11).
DEFAULT_BAND = 30 * RPM
#: Half-width of the swing-angle band around the held target [rad]; on the point-to-point
#: task, how far from the location the swing may stand during a dwell and at the end of a
#: move. The library's assumption, stated nowhere in the thesis, whose aim is
#: "to accurately place the load at a specified location" (sec 5.5).
DEFAULT_ANGLE_TOLERANCE = math.radians(1.0)
#: How far the swing may trail the desired angle during a move of the point-to-point task,
#: as the time [s] the move takes to cover that angle: one second of the move (at the
#: task's 311.25 rpm through the 166:1 gear, 11.25 deg). The library's assumption, chosen
#: from the task's own numbers: the circuit spins the swing up to the move speed within a
#: fraction of a second at the relief pressure, so one second of the move leaves room for
#: the spin-up where the desired speed steps, and is a tenth of the first move (8 s).
#: Ahead of the desired angle the swing may run up to the location (plus the tolerance):
#: the circuit brakes only through the load torque (one-way flow), and coasting down from
#: the move speed under the return's 25 N m covers (32.59 rad/s)^2 / (2 * 25 / 7.2579 N m
#: per kg m^2) / 166 = 0.93 rad (53 deg) of swing, so to stop at the location any controller
#: of this circuit must lead the desired angle by up to that much before the move ends.
MOVE_LAG_TIME = 1.0
#: Control grid [s] of the point-to-point task by default (the CLI's ``--dt``). While the
#: swing dwells the optimum lets the load turn it back with the pump near zero and the line
#: near zero pressure, where the circuit is sharp on the 0.1 s grid: there the SUNDIALS
#: replay of the first 56 s drifts 0.032 deg from the collocated angle, above
#: REPLAY_TOLERANCE (0.030 deg); on 0.05 s it keeps the bound to 0.009 deg, and E_in moves
#: by 6e-4. Not enough on the whole cycle: in the return's coast-down (pump near zero, line
#: near zero pressure) the collocated swing brakes more than the circuit, and the replay
#: leaves the bound by 0.94 deg after it on 0.05 s, 0.078 deg on 0.025 s. `refine_cycle`
#: cuts the intervals of large local error there instead: three rounds keep the fixed
#: motor's bound to 0.0046 deg on 4464 intervals (the optimal-control guide).
POINT_TO_POINT_DT = 0.05
#: Gains of the position PID searched by `retune_pid` under the point-to-point bound: k
#: [1/rad] and Ti [s] around the study's (`study_gains`: k = 0.022 and 0.013 1/rad, Ti = 38
#: and 22 s for the fixed and the variable motor), up to gains 45 times the study's.
RETUNE_K = (0.01, 0.03, 0.1, 0.3, 1.0)
RETUNE_TI = (5.0, 40.0, 400.0)
#: Smallest motor swash fraction commanded (the schedule's floor, `MotorDisplacementSchedule`).
MOTOR_MIN_FRACTION = 0.05
#: Room left between a widened band edge and the trajectory it was widened to contain, as a
#: fraction of the band (or angle tolerance): an interior-point solver started on a bound
#: edge has no interior to move in.
WIDENING_MARGIN = 0.02
#: Make-up valve opening widths [Pa] that `solve_cycle(continuation=...)` can solve first,
#: each from the previous solution, before the circuit's own
#: (`CheckValve.transition_width`, 0.01 MPa). Where the pump leaves the line to the make-up
#: valve (coasting) and takes it back, the line pressure crosses the valve's opening and
#: the machines' low-pressure roundings, sharp on the scale of the 0.1 s grid. With the
#: exact Hessian this continuation was needed on the first 60 s (1,500 iterations without
#: converging directly, 99 + 239 through it); with the projected-then-exact Hessian
#: (`hydrocomp.optimal_control.DEFAULT_HESSIAN`) the circuit converges directly, so the
#: default is none (README). A step that fails (the rounder valve brakes less, so a tight
#: coast-down band can be out of its reach) is skipped.
MAKEUP_CONTINUATION = (1.0e5,)
#: Grid [s] on which the PID's controls are held to widen the band (`_setup`): the band is
#: the same on every control grid that divides it.
BAND_GRID = 0.1
#: The first control interval is halved this many times towards t = 0 (points at dt/16,
#: dt/8, dt/4, dt/2). The circuit starts from the study's initial line pressure (10 MPa,
#: `initial_conditions`) and the swash commanded full: the line pressure reaches the relief
#: setting within milliseconds, a transient that one Radau interval of 0.1 s cannot
#: resolve. Measured against the SUNDIALS replay of the same controls (README): without
#: the grading the first interval's collocated speed is 5.5 rpm ahead of the circuit's, the
#: optimizer uses that error, and halving the grid moves E_in by 9 %.
FIRST_INTERVAL_SPLITS = 4
#: How far (a fraction of the band or angle tolerance) the SUNDIALS replay of an optimum
#: may leave the band before the CLI warns that the transcription's error was used.
REPLAY_TOLERANCE = 1.5 * WIDENING_MARGIN
#: Band samples per `BAND_GRID` interval (every 5 ms), so that the band is exact at the
#: points of grids 2, 4, 5, 10 and 20 times finer.
BAND_SAMPLING = 20
#: Mesh refinement of the point-to-point optimum (`refine_cycle`): the state whose local
#: error (`OptimalControlProblem.local_errors`, in units of its nominal value, 100 rad/s)
#: flags an interval. The bounded angle is the integral of the swing's speed, so an error
#: in the speed that a coast-down carries on becomes angle drift, while the angle's own
#: local error is a second-order term.
REFINE_STATE = "inertia.w"
#: The flag: a speed error of 1e-6 of nominal (1e-4 rad/s at the motor) carried through a
#: 12 s coast-down (the return's, 70-82 s) moves the swing 1e-4 * 12 / 166 = 7.2e-6 rad
#: (4.1e-4 deg), so the 0.030 deg of REPLAY_TOLERANCE holds about 70 such intervals.
REFINE_THRESHOLD = 1.0e-6
#: Each flagged interval is cut into this many parts (halving would need twice the rounds
#: for the same local error: Radau's local error falls as h^(2d), d = 3 points).
REFINE_FACTOR = 4
#: Refinement rounds at most (each a solve from the previous optimum).
REFINE_ROUNDS = 3
#: `back_off`'s margin: the bound is tightened by this multiple of the replay's largest
#: excess. A tighter bound moves the trajectory the transcription misjudges only a little
#: (the drift is the braking the collocation credits and the circuit cannot give), so the
#: drift stays about the same size; half as much again covers that change.
BACK_OFF_FACTOR = 1.5


def open_loop_model(motor: str, cycle: WorkCycle, params: SwingParameters | None = None
                    ) -> Model:
    """The swing circuit without a controller, fed the cycle's load torque, with the energy
    accounts as quadrature states. Inputs: ``pump.swash_fraction`` (and
    ``motor.swash_fraction``)."""
    s = _assemble(motor, params or SwingParameters(), f"swing_open_loop_{motor}",
                  cycle.load_torque)
    _energy_accounts(s)
    return s.compile()


def _widen(lower: np.ndarray, upper: np.ndarray, grid: np.ndarray, name: str,
           trajectories: Sequence[SimulationResult], margin: float
           ) -> tuple[np.ndarray, np.ndarray]:
    for traj in trajectories:
        v = np.interp(grid, traj.t, traj[name])
        lower, upper = np.minimum(lower, v - margin), np.maximum(upper, v + margin)
    return lower, upper


def velocity_band(cycle: WorkCycle, grid: np.ndarray, band: float, inertia: float,
                  *contained: SimulationResult, margin: float = 0.0
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper motor-speed bounds [rad/s] on the grid: desired +- band, the upper
    edge relaxed to the coast-down under the load torque alone (dw/dt = -T_load/J, which
    friction only makes faster), and widened to contain each `contained` trajectory with
    `margin` [rad/s] to spare."""
    desired = cycle.speed(grid)
    load = cycle.load_torque(grid)
    lower = desired - band
    # upper_k = max(desired_k + band, upper_{k-1} - drop_k), with drop_k the speed the
    # load takes off over (t_{k-1}, t_k]: with the cumulative drop c, upper + c is the
    # running maximum of desired + band + c.
    drop = np.concatenate([[0.0], np.cumsum(np.diff(grid) * np.maximum(load[:-1], 0.0)
                                            / inertia)])
    upper = np.maximum.accumulate(desired + band + drop) - drop
    return _widen(lower, upper, grid, "inertia.w", contained, margin)


def angle_band(cycle: WorkCycle, grid: np.ndarray, tolerance: float,
               *contained: SimulationResult, gear_ratio: float = 166.0, margin: float = 0.0
               ) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper swing-angle bounds [rad] on the grid: the target (held, or the
    integral of the desired speed through the `gear_ratio`) +- tolerance, widened to contain
    each `contained` trajectory with `margin` [rad] to spare."""
    target = cycle.target_angle(grid, gear_ratio)
    return _widen(target - tolerance, target + tolerance, grid, "swing_angle.angle",
                  contained, margin)


def position_bound(task: PositionTask, t: np.ndarray | float,
                   tolerance: float = DEFAULT_ANGLE_TOLERANCE,
                   lag_time: float = MOVE_LAG_TIME, gear_ratio: float = 166.0
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper swing-angle bounds [rad] of the point-to-point `task` at the times
    `t` [s]: during each dwell and at the end of each move the location +- `tolerance`
    [rad]; during a move (start included, end excluded) no more than the angle the move
    covers in `lag_time` [s] behind the desired angle (and never more than `tolerance`
    back past the move's start), and never more than `tolerance` past its location (the
    swing may lead the desired angle: `MOVE_LAG_TIME`). After the task, its last dwell."""
    if not (math.isfinite(tolerance) and tolerance > 0):
        raise ArgumentError(f"position bound: the angle tolerance {tolerance!r} rad must be "
                            f"positive")
    if not (math.isfinite(lag_time) and lag_time > 0):
        raise ArgumentError(f"position bound: the move lag time {lag_time!r} s must be "
                            f"positive")
    t = np.atleast_1d(np.asarray(t, dtype=float))
    lower, upper = np.full(t.shape, np.nan), np.full(t.shape, np.nan)
    phases = task.phases(gear_ratio)
    for _, a, b, x0, x1, _ in phases:
        if b <= a or x0 == x1:
            continue
        inside = (t >= a) & (t < b)
        rate = (x1 - x0) / (b - a)
        desired = x0 + rate * (t[inside] - a)
        trail = desired - rate * lag_time
        if x1 > x0:
            lower[inside] = np.maximum(trail, x0 - tolerance)
            upper[inside] = x1 + tolerance
        else:
            lower[inside] = x1 - tolerance
            upper[inside] = np.minimum(trail, x0 + tolerance)
    for _, a, b, x0, x1, _ in phases:
        if x0 != x1:
            continue
        # Dwells are closed intervals: the end of the move before holds them to the location.
        inside = (t >= a) & (t <= b)
        lower[inside], upper[inside] = x1 - tolerance, x1 + tolerance
    after = t > phases[-1][2]
    lower[after], upper[after] = phases[-1][4] - tolerance, phases[-1][4] + tolerance
    return lower, upper


def task_of(control: str, position_task: str | PositionTask | None) -> PositionTask | None:
    """The point-to-point task a case's bound follows, or None (velocity control, or the
    moving target: a band widened around the PID)."""
    if control != "position" or position_task is None or position_task == "moving_target":
        return None
    return position_task if isinstance(position_task, PositionTask) else \
        position_task_named(position_task)


def position_task_named(name: str) -> PositionTask:
    """`position_task(name)`, with the bad name reported as the optimal cycle's."""
    try:
        return position_task(name)
    except (ValueError, FileNotFoundError) as err:
        raise ArgumentError(f"optimal cycle: position task {name!r}: {err}") from err


def bound_excess_by_phase(task: PositionTask, trajectory: SimulationResult, horizon: float,
                          tolerance: float = DEFAULT_ANGLE_TOLERANCE,
                          lag_time: float = MOVE_LAG_TIME, gear_ratio: float = 166.0
                          ) -> list[dict[str, Any]]:
    """Per phase of `task` up to `horizon` [s]: how far [deg] and for how long [s] the
    `trajectory`'s swing angle (at its own output times) lies outside `position_bound`."""
    t = trajectory.t
    keep = t <= horizon + 1e-9
    t, angle = t[keep], np.asarray(trajectory["swing_angle.angle"])[keep]
    lower, upper = position_bound(task, t, tolerance, lag_time, gear_ratio)
    outside = np.maximum(np.maximum(lower - angle, angle - upper), 0.0)
    step = np.diff(t, append=t[-1])
    rows = []
    for name, a, b, _, _, _ in task.phases(gear_ratio):
        if a >= horizon or b <= a:
            continue
        inside = (t >= a) & (t <= min(b, horizon))
        rows.append({"phase": name, "start_s": a, "end_s": min(b, horizon),
                     "max_excess_deg": math.degrees(float(np.max(outside[inside]))),
                     "time_outside_s": float(np.sum(step[inside & (outside > 0)]))})
    return rows


def _outside(angle: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """How far [rad] `angle` leaves [lower, upper] at worst (0 inside)."""
    return float(max(np.max(np.maximum(lower - angle, angle - upper)), 0.0))


class RetunedPid(NamedTuple):
    """`retune_pid`'s answer: the gains, the run, its largest excess over the bound [rad]
    and every gain pair tried with its excess."""

    gains: ControllerSettings
    trajectory: SimulationResult
    max_excess: float
    tried: list[dict[str, float]]


def retune_pid(motor: str, task: PositionTask, horizon: float, *,
               params: SwingParameters | None = None,
               tolerance: float = DEFAULT_ANGLE_TOLERANCE, lag_time: float = MOVE_LAG_TIME,
               ks: Sequence[float] = RETUNE_K, tis: Sequence[float] = RETUNE_TI
               ) -> RetunedPid:
    """The position PID's k [1/rad] and Ti [s] on the grid `ks` x `tis` (the study's Td and
    anti-windup otherwise) that leaves `position_bound` least over the first `horizon`
    seconds (ties: the least E_in): the best PID for the bound, feasible when its excess
    is 0."""
    params = params or SwingParameters()
    base = study_gains("position", motor)
    best, tried = None, []
    for k in ks:
        for ti in tis:
            gains = ControllerSettings(k=k, Ti=ti, Td=base.Td, Nd=base.Nd, Tt=base.Tt)
            _, traj = run_case(SwingCase("position", motor, gains=gains, params=params,
                                         position_task=task))
            cut = traj.t <= horizon + 1e-9
            lower, upper = position_bound(task, traj.t[cut], tolerance, lag_time,
                                          params.gear_ratio)
            angle = traj["swing_angle.angle"][cut]
            excess = _outside(angle, lower, upper)
            e_in = float(np.interp(horizon, traj.t, traj["energy.pump_shaft"]))
            tried.append({"k": k, "Ti_s": ti, "max_excess_deg": math.degrees(excess),
                          "E_in_J": e_in})
            if best is None or (excess, e_in) < (best[2], best[3]):
                best = (gains, traj, excess, e_in)
    assert best is not None
    return RetunedPid(best[0], best[1], best[2], tried)


#: Proportional gains [1/rad] and integral times [s] of `track_optimum`'s PI on the swing
#: angle's deviation from the optimum's angle, tried on this grid (the least excess wins;
#: ties: the least E_in): k from about 5 to 770 times the study's position gains (0.013-0.022
#: 1/rad; a deviation, not a whole move, is corrected), Ti from the move's scale (10 s)
#: to the slow drift's (100 s).
TRACKING_K = (0.1, 0.3, 1.0, 3.0, 10.0)
TRACKING_TI = (10.0, 100.0)


class _Feedforward(Component):
    """The pump swash fraction of `track_optimum`: the optimum's own value (fed forward)
    plus a feedback correction, limited to the pump's [0, 1].

    # Ports
    - `feedforward`, `correction`: RealInputs; `y`: RealOutput, the swash fraction.
    """

    def build(self) -> None:
        ff = self.input("feedforward", description="the optimum's swash fraction")
        correction = self.input("correction", description="feedback correction")
        self.output("y", ca.fmin(ca.fmax(ff + correction, 0.0), 1.0),
                    description="swash fraction, limited to [0, 1]")


class TrackedOptimum(NamedTuple):
    """`track_optimum`'s answer: the gains, the run, its largest excess over the bound [rad]
    and every gain pair tried with its excess."""

    k: float
    Ti: float
    trajectory: SimulationResult
    max_excess: float
    tried: list[dict[str, float]]


def track_optimum(bound: CycleBound, task: PositionTask, motor: str, *,
                  params: SwingParameters | None = None,
                  tolerance: float = DEFAULT_ANGLE_TOLERANCE,
                  lag_time: float = MOVE_LAG_TIME, ks: Sequence[float] = TRACKING_K,
                  tis: Sequence[float] = TRACKING_TI) -> TrackedOptimum:
    """The optimum realized in closed loop: its controls fed forward (the motor's too) and
    a PI on the swing angle's deviation from the optimum's angle added to the pump's, on
    the circuit the optimum was solved on. An open-loop replay drifts wherever the
    transcription is inexact, and nothing brings it back; this feedback does, at the cost of
    the E_in its corrections take. Each pair of `ks` [1/rad] x `tis` [s] is simulated over
    the optimum's horizon on its grid; the one leaving `position_bound` least (ties: the
    least E_in) is returned: a feasible controller where its excess is within what the
    replay is allowed (`REPLAY_TOLERANCE`), as `summarize_position_bound` judges it."""
    params = params or SwingParameters()
    opt, problem = bound.optimal, bound.problem
    grid = opt.t
    interpolation = "linear" if problem.linear_controls else "hold"

    def table(values: np.ndarray) -> TimeTable:
        values = np.asarray(values, dtype=float).ravel()
        return TimeTable(grid, values, "linear") if values.size == grid.size \
            else TimeTable(grid[:-1], values, interpolation)

    cycle = task.work_cycle(params.gear_ratio)
    s = _assemble(motor, params, f"swing_tracking_{motor}", cycle.load_torque)
    s.add(TableSource("reference", table=table(opt["swing_angle.angle"]), unit="rad"),
          TableSource("feedforward", table=table(opt.controls["pump.swash_fraction"])),
          PID("controller", k=ks[0], Ti=tis[0], y_min=-1.0, y_max=1.0, error_nominal=0.01),
          _Feedforward("swash"))
    s.connect(s.reference.y, s.controller.setpoint)
    s.connect(s.swing_angle.angle, s.controller.measurement)
    s.connect(s.controller.y, s.swash.correction)
    s.connect(s.feedforward.y, s.swash.feedforward)
    s.connect(s.swash.y, s.pump.swash_fraction)
    if motor == "variable":
        s.add(TableSource("motor_feedforward", table=table(opt.controls["motor.swash_fraction"])))
        s.connect(s.motor_feedforward.y, s.motor.swash_fraction)
    _energy_accounts(s)
    model = s.compile()
    initial = {n: float(v) for n, v in zip(problem.model.state_names, problem.x_start)
               if n in model.state_names}
    initial.update({n: v for n, v in problem.initial.items() if n in model.state_names})
    lower, upper = position_bound(task, grid, tolerance, lag_time, params.gear_ratio)
    best, tried = None, []
    for k in ks:
        for ti in tis:
            traj = simulate(model, t=grid, initial=initial,
                            parameters={**problem.parameters, "controller.k": k,
                                        "controller.Ti": ti}, rtol=1e-8, atol=1e-8)
            angle = traj["swing_angle.angle"]
            excess = _outside(angle, lower, upper)
            e_in = float(traj["energy.pump_shaft"][-1])
            tried.append({"k": k, "Ti_s": ti, "max_excess_deg": math.degrees(excess),
                          "E_in_J": e_in})
            if best is None or (excess, e_in) < (best[2], best[3]):
                best = (k, ti, excess, e_in, traj)
    assert best is not None
    return TrackedOptimum(best[0], best[1], best[4], best[2], tried)


class CycleBound(NamedTuple):
    """`solve_cycle`'s answer: the optimum; the PID + table simulation; the PID's controls
    held on the control grid and simulated on the open-loop circuit (`replay`), the
    feasible point the optimum is compared with and started from; and the problem."""

    optimal: OptimalControlResult
    pid: SimulationResult
    pid_held: SimulationResult
    problem: OptimalControlProblem


def bound_cycle(control: str, params: SwingParameters | None = None,
                position_task: str | PositionTask = "point_to_point") -> WorkCycle:
    """The work cycle `solve_cycle` follows when given no `cycle`: velocity control's
    default cycle, position control's `position_task` (the moving target: `work_cycle()`)."""
    task = task_of(control, position_task)
    if task is not None:
        return task.work_cycle((params or SwingParameters()).gear_ratio)
    return case_cycle(SwingCase(control, cycle=work_cycle() if control == "position"
                                else None, params=params or SwingParameters()))


def solve_cycle(control: str = "velocity", motor: str = "fixed", *, dt: float = 0.1,
                degree: int = 3, band: float = DEFAULT_BAND,
                angle_tolerance: float = DEFAULT_ANGLE_TOLERANCE,
                cycle: WorkCycle | None = None, t_end: float | None = None,
                method: str = "collocation", solver_options: dict[str, Any] | None = None,
                pid: SimulationResult | None = None, margin: float = WIDENING_MARGIN,
                params: SwingParameters | None = None,
                continuation: Sequence[float] = (),
                start: OptimalControlResult | None = None,
                band_dt: float = BAND_GRID,
                first_interval_splits: int = FIRST_INTERVAL_SPLITS,
                position_task: str | PositionTask = "point_to_point",
                move_lag_time: float = MOVE_LAG_TIME,
                grid: np.ndarray | None = None) -> CycleBound:
    """The least-E_in trajectory of one case on a `dt` [s] grid over the cycle (or its first
    `t_end` seconds), started from the PID's controls held on the `band_dt` [s] grid
    (which `dt` must divide). Where the PID (or its held replay) leaves the tracking band,
    the band is widened to contain it with `margin` (a fraction of the band or angle
    tolerance) to spare; the band does not depend on `dt`. The first interval is graded
    (`FIRST_INTERVAL_SPLITS`). `continuation` lists
    make-up valve opening widths [Pa] solved first (e.g. `MAKEUP_CONTINUATION`); the
    result is always the circuit's own. `start` (an earlier optimum, e.g. on a coarser
    grid) replaces the PID's held controls as the start point. `grid` [s] replaces the
    graded `dt` grid (a mesh refined by `refine_cycle`); it must start at 0, end at the
    horizon and hold every point of the `dt` grid.

    Position control without a `cycle` follows `position_task`: a point-to-point task (the
    default) within `position_bound` (`angle_tolerance`, `move_lag_time` [s]), not widened,
    the solve started from the held PID whether or not it keeps the bound (on
    `POINT_TO_POINT_DT` by the CLI's default); or
    ``"moving_target"``, the band around `work_cycle()`'s target widened as above."""
    task = None if cycle is not None else task_of(control, position_task)
    cycle = cycle or bound_cycle(control, params, position_task)
    # The grid is checked before the PID run, so that a bad option costs nothing.
    horizon = cycle.duration if t_end is None else float(t_end)
    if not 0 < horizon <= cycle.duration:
        raise ArgumentError(f"optimal cycle: the horizon t_end = {horizon:g} s must lie in "
                            f"(0, {cycle.duration:g}] s, the work cycle")
    if not dt > 0:
        raise ArgumentError(f"optimal cycle: dt = {dt:g} s must be > 0")
    n = int(round(horizon / dt))
    if n < 1 or abs(n * dt - horizon) > 1e-9 * horizon:
        raise ArgumentError(f"optimal cycle: dt = {dt:g} s does not divide the horizon "
                            f"t_end = {horizon:g} s")
    if abs(band_dt / dt - round(band_dt / dt)) > 1e-9 * band_dt / dt:
        raise ArgumentError(f"optimal cycle: dt = {dt:g} s does not divide the band grid "
                            f"{band_dt:g} s on which the PID's controls are held (the start "
                            f"point); choose a dt that does, or band_dt = dt")
    case = SwingCase(control, motor, cycle=cycle, params=params or SwingParameters())
    if pid is None:
        _, pid = run_case(case)
    if grid is None:
        grid = _graded_grid(horizon, n, dt, first_interval_splits)
    else:
        grid = np.asarray(grid, dtype=float).ravel()
        base = np.linspace(0.0, horizon, n + 1)
        missing = base[np.min(np.abs(base[:, None] - grid[None, :]), axis=1)
                       > 1e-9 * horizon]
        if grid[0] != 0.0 or abs(grid[-1] - horizon) > 1e-9 * horizon or missing.size \
                or not np.all(np.diff(grid) > 0):
            raise ArgumentError(f"optimal cycle: the grid must increase from 0 to the "
                                f"horizon {horizon:g} s through every point of the dt = "
                                f"{dt:g} s grid ({missing.size} missing)")
    params = case.params
    setup = _setup(control, motor, cycle, params, horizon, dt, pid, band, angle_tolerance,
                   margin, band_dt, task=task, move_lag_time=move_lag_time)
    problem = _least_input_energy(setup, grid, params, degree,
                                  setup.pid_held if start is None else start,
                                  solver_options, method)
    if continuation:
        steps = [{"makeup.transition_width": float(w)} for w in continuation] + [{}]
        optimal = problem.continuation(steps)
    else:
        optimal = problem.solve()
    return CycleBound(optimal, pid, setup.pid_held, problem)


class RefinedCycle(NamedTuple):
    """`refine_cycle`'s answer: the optimum on the last grid, its SUNDIALS replay, and per
    round (the first is the given optimum) the grid size, E_in, the replay's largest excess
    over the bound [deg], the largest flagged local error and the intervals cut."""

    bound: CycleBound
    replayed: SimulationResult
    rounds: list[dict[str, Any]]


def refine_cycle(bound: CycleBound, task: PositionTask, *, rounds: int = REFINE_ROUNDS,
                 threshold: float = REFINE_THRESHOLD, factor: int = REFINE_FACTOR,
                 tolerance: float = DEFAULT_ANGLE_TOLERANCE,
                 lag_time: float = MOVE_LAG_TIME, solver_options: dict[str, Any] | None = None,
                 motor: str | None = None, replay_tolerance: float = REPLAY_TOLERANCE
                 ) -> RefinedCycle:
    """The point-to-point optimum refined until its SUNDIALS replay keeps `position_bound`
    to `replay_tolerance` (a fraction of `tolerance`): while it does not, the intervals
    whose local error in `REFINE_STATE` exceeds `threshold` are cut into `factor` parts
    (`refine_grid`) and the problem is solved again from the previous optimum, at most
    `rounds` times. Stops early
    when the replay keeps the bound, no interval is flagged or a solve fails; the last
    optimum is returned either way (its `success` says which), with the account of each
    round."""
    problem, opt = bound.problem, bound.optimal
    if motor is None:
        motor = "variable" if any(c.name == "motor.swash_fraction"
                                  for c in problem.controls) else "fixed"
    horizon = float(opt.t[-1])
    allowed = math.degrees(replay_tolerance * tolerance)
    index = problem.model.state_names.index(REFINE_STATE)
    history: list[dict[str, Any]] = []
    while True:
        replayed = problem.replay(opt.controls)
        excess = max((r["max_excess_deg"] for r in bound_excess_by_phase(
            task, replayed, horizon, tolerance, lag_time)), default=0.0)
        row: dict[str, Any] = {"intervals": int(opt.t.size - 1),
                               "E_in_J": opt.final("energy.pump_shaft"),
                               "replay_E_in_J": replayed.final("energy.pump_shaft"),
                               "replay_max_excess_deg": excess,
                               "iterations": opt.stats.get("iterations"),
                               "success": opt.success}
        history.append(row)
        # A failed solve is reported (its row says so), not refined further.
        if excess <= allowed or len(history) > rounds or not opt.success:
            break
        errors = np.abs(problem.local_errors(opt)[index])
        row["max_local_error"] = float(errors.max())
        grid = refine_grid(opt.t, errors, threshold, factor=factor)
        row["intervals_cut"] = int((grid.size - opt.t.size) // (factor - 1))
        if grid.size == opt.t.size:
            break
        bound = solve_cycle("position", motor, dt=POINT_TO_POINT_DT, t_end=horizon,
                            angle_tolerance=tolerance, move_lag_time=lag_time, pid=bound.pid,
                            start=opt, grid=grid, solver_options=solver_options,
                            position_task=task)
        problem, opt = bound.problem, bound.optimal
    return RefinedCycle(bound, replayed, history)


class BackedOff(NamedTuple):
    """`back_off`'s answer: the margin [rad] the bound was tightened by, the optimum within
    the tightened bound, its SUNDIALS replay, and the replay's largest excess over the
    stated (untightened) bound [rad]."""

    margin: float
    bound: CycleBound
    replayed: SimulationResult
    max_excess: float


def back_off(bound: CycleBound, task: PositionTask, motor: str, excess: float, *,
             factor: float = BACK_OFF_FACTOR, tolerance: float = DEFAULT_ANGLE_TOLERANCE,
             lag_time: float = MOVE_LAG_TIME,
             solver_options: dict[str, Any] | None = None) -> BackedOff:
    """The point-to-point problem solved again within a bound tightened by `factor` times
    the replay's largest `excess` [rad] (constraint back-off), from `bound`'s optimum on its
    grid, and its SUNDIALS replay judged against the stated bound (`tolerance`,
    `lag_time`). Where the transcription credits the swing with braking the circuit cannot
    give, no refinement or feedback brings the replay back (a one-quadrant pump brakes
    only through the load); the tightened optimum is then a feasible controller, its
    replay inside the stated bound, at the E_in the margin costs."""
    opt = bound.optimal
    horizon = float(opt.t[-1])
    margin = factor * excess
    if not 0 < margin < tolerance:
        raise ValueError(f"back_off: the margin {math.degrees(margin):.4g} deg must lie in "
                         f"(0, {math.degrees(tolerance):g}) deg, the bound's tolerance")
    tighter = solve_cycle("position", motor, dt=POINT_TO_POINT_DT, t_end=horizon,
                          angle_tolerance=tolerance - margin, move_lag_time=lag_time,
                          pid=bound.pid, start=opt, grid=opt.t, solver_options=solver_options,
                          position_task=task)
    replayed = tighter.problem.replay(tighter.optimal.controls)
    rows = bound_excess_by_phase(task, replayed, horizon, tolerance, lag_time)
    worst = math.radians(max((r["max_excess_deg"] for r in rows), default=0.0))
    return BackedOff(margin, tighter, replayed, worst)


def _least_input_energy(setup: _Setup, grid: np.ndarray, params: SwingParameters,
                        degree: int, warm_start: SimulationResult | OptimalControlResult,
                        solver_options: dict[str, Any] | None, method: str = "collocation"
                        ) -> OptimalControlProblem:
    """The least-E_in problem on `grid` within `setup`'s band, from the study's initial
    state."""
    return OptimalControlProblem(
        setup.model, grid, controls=setup.controls, objective=Final("energy.pump_shaft"),
        constraints=[setup.constraint], initial=initial_conditions(params), degree=degree,
        method=method, warm_start=warm_start,
        solver_options={"expand": True, **(solver_options or {})})


def _graded_grid(horizon: float, n: int, dt: float, splits: int) -> np.ndarray:
    """`n` intervals of `dt` [s] over `horizon`, the first halved `splits` times towards
    its start (`FIRST_INTERVAL_SPLITS`)."""
    grid = np.linspace(0.0, horizon, n + 1)
    if not splits:
        return grid
    return np.concatenate([[0.0], dt * 0.5 ** np.arange(splits, 0, -1), grid[1:]])


class _Setup(NamedTuple):
    model: Model
    controls: list[Control]
    pid_held: SimulationResult
    constraint: PathConstraint


def _setup(control: str, motor: str, cycle: WorkCycle, params: SwingParameters,
           horizon: float, dt: float, pid: SimulationResult, band: float,
           angle_tolerance: float, margin: float, band_dt: float,
           task: PositionTask | None = None, move_lag_time: float = MOVE_LAG_TIME) -> _Setup:
    """The open-loop circuit, its controls, the PID's controls held on the `band_dt` grid
    and replayed on it, and the tracking band widened to contain both PID trajectories
    (with a point-to-point `task`: its `position_bound`, not widened).

    The band is a function of time only (sampled every `band_dt` / `BAND_SAMPLING`
    seconds), not of the control grid `dt`: on every grid that refines the `band_dt` one
    the problem is the same and the held replay is one of its feasible points, so halving
    the grid measures the transcription, not a change of band."""
    n_band = int(round(horizon / band_dt))
    steps = band_dt / dt
    if n_band < 1 or abs(n_band * band_dt - horizon) > 1e-9 * horizon:
        raise ValueError(f"optimal cycle: the band grid {band_dt} s does not divide the "
                         f"horizon {horizon} s")
    if abs(steps - round(steps)) > 1e-9 * steps or round(steps) < 1:
        raise ValueError(f"optimal cycle: the control grid dt = {dt} s does not divide the "
                         f"band grid {band_dt} s (the PID's controls held on it must be a "
                         f"feasible point of the problem); pass band_dt = {dt}")
    band_grid = np.linspace(0.0, horizon, n_band + 1)
    sampling = np.linspace(0.0, horizon, n_band * BAND_SAMPLING + 1)
    model = open_loop_model(motor, cycle, params)
    controls = [Control("pump.swash_fraction", 0.0, 1.0)]
    if motor == "variable":
        controls.append(Control("motor.swash_fraction", MOTOR_MIN_FRACTION, 1.0))
    # The PID's controls held over each interval: a trajectory of the open-loop circuit
    # that the transcription represents (the continuous PID's is not one, it moves within
    # an interval), so widening the band around it keeps the problem feasible.
    held = control_nodes(pid, [c.name for c in controls], band_grid)
    for c in controls:
        held[c.name] = np.clip(held[c.name], c.lower, c.upper)
    pid_held = replay(model, band_grid, held, initial=initial_conditions(params),
                      t_out=sampling)
    if control == "velocity":
        lower, upper = velocity_band(cycle, sampling, band, params.inertia, pid, pid_held,
                                     margin=margin * band)
        name = "inertia.w"
    elif control == "position" and task is not None:
        # The task's own tolerance: the PID is not made feasible (the summary reports
        # where it leaves the bound).
        lower, upper = position_bound(task, sampling, angle_tolerance, move_lag_time,
                                      params.gear_ratio)
        name = "swing_angle.angle"
    elif control == "position":
        lower, upper = angle_band(cycle, sampling, angle_tolerance, pid, pid_held,
                                  gear_ratio=params.gear_ratio,
                                  margin=margin * angle_tolerance)
        name = "swing_angle.angle"
    else:
        raise ValueError(f"control must be 'velocity' or 'position', got {control!r}")
    return _Setup(model, controls, pid_held,
                  PathConstraint(name, lower=TimeTable(sampling, lower),
                                 upper=TimeTable(sampling, upper)))


def band_on(constraint: PathConstraint, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A tracking band's lower and upper edges at the times `t` [s]."""
    return np.asarray(constraint.lower(t)), np.asarray(constraint.upper(t))


class Window(NamedTuple):
    """One window of `solve_windows`: its start [s], the optimum over it, and the held
    PID's E_in over the same window [J] (the feasible value it must not exceed)."""

    t_start: float
    optimal: OptimalControlResult
    pid_held_energy: float

    @property
    def energy(self) -> float:
        """The optimum's E_in over the window [J]."""
        e_in = self.optimal["energy.pump_shaft"]
        return float(e_in[-1] - e_in[0])


def solve_windows(control: str = "velocity", motor: str = "fixed", *, width: float = 20.0,
                  dt: float = 0.1, degree: int = 3, band: float = DEFAULT_BAND,
                  angle_tolerance: float = DEFAULT_ANGLE_TOLERANCE,
                  cycle: WorkCycle | None = None, params: SwingParameters | None = None,
                  pid: SimulationResult | None = None, margin: float = WIDENING_MARGIN,
                  solver_options: dict[str, Any] | None = None,
                  first_interval_splits: int = FIRST_INTERVAL_SPLITS) -> list[Window]:
    """The cycle cut into windows of `width` [s], each solved alone on the whole cycle's
    band from the held PID's state at its start (one problem, `shift`ed, its first
    interval graded as `solve_cycle`'s): where in the cycle the least-E_in problem is hard
    for IPOPT, and how much each phase saves. The windows are not chained, so their E_in
    do not add up to the cycle's bound."""
    cycle = cycle or work_cycle()
    params = params or SwingParameters()
    if pid is None:
        _, pid = run_case(SwingCase(control, motor, cycle=cycle, params=params))
    n = int(round(width / dt))
    count = int(round(cycle.duration / width))
    if n < 1 or abs(n * dt - width) > 1e-9 * width or count < 1 \
            or abs(count * width - cycle.duration) > 1e-9 * cycle.duration:
        raise ValueError(f"solve_windows: the window width {width} s must be a multiple of "
                         f"dt = {dt} s and divide the cycle ({cycle.duration} s)")
    setup = _setup(control, motor, cycle, params, cycle.duration, dt, pid, band,
                   angle_tolerance, margin, BAND_GRID)
    held = setup.pid_held
    problem = _least_input_energy(setup, _graded_grid(n * dt, n, dt, first_interval_splits),
                                  params, degree, held, solver_options)
    windows = []
    for k in range(count):
        t0 = k * width
        states = {name: float(np.interp(t0, held.t, held[name]))
                  for name in setup.model.state_names}
        problem.shift(t0, states)
        energy = np.interp([t0, t0 + width], held.t, held["energy.pump_shaft"])
        windows.append(Window(t0, problem.solve(), float(energy[1] - energy[0])))
    return windows


class CycleMpc(NamedTuple):
    """`run_mpc`'s answer: the closed loop, the controller, the PID + table simulation and
    the band the controller kept to."""

    run: ClosedLoopResult
    controller: ModelPredictiveController
    pid: SimulationResult
    band: tuple[np.ndarray, np.ndarray]


def run_mpc(control: str = "velocity", motor: str = "fixed", *, t_end: float = 20.0,
            dt: float = 0.1, horizon: int = 20, degree: int = 3, band: float = DEFAULT_BAND,
            angle_tolerance: float = DEFAULT_ANGLE_TOLERANCE, cycle: WorkCycle | None = None,
            params: SwingParameters | None = None, pid: SimulationResult | None = None,
            margin: float = WIDENING_MARGIN, band_dt: float = BAND_GRID) -> CycleMpc:
    """Model-predictive control of the open-loop circuit over the first `t_end` seconds:
    every `dt` seconds the least E_in over the next `horizon` intervals within the same
    band as `solve_cycle`'s (widened to contain the PID), the first control applied to the
    circuit (simulated by SUNDIALS between samples). It has no terminal condition, so it
    spends less than the whole-cycle optimum near the end of its horizon and pays for it
    later: the bound is what it approaches as the horizon grows."""
    cycle = cycle or work_cycle()
    params = params or SwingParameters()
    if pid is None:
        _, pid = run_case(SwingCase(control, motor, cycle=cycle, params=params))
    n = int(round((min(t_end + horizon * dt, cycle.duration)) / dt))
    grid = np.linspace(0.0, n * dt, n + 1)
    # The band of `solve_cycle` (built on `band_dt`, which `dt` must divide) over the
    # whole band intervals that cover the controller's last prediction.
    band_horizon = min(math.ceil(n * dt / band_dt - 1e-9) * band_dt, cycle.duration)
    setup = _setup(control, motor, cycle, params, band_horizon, dt, pid, band,
                   angle_tolerance, margin, band_dt)
    model = setup.model
    controller = ModelPredictiveController(
        model, dt, horizon, controls=setup.controls, objective=Final("energy.pump_shaft"),
        constraints=[setup.constraint], degree=degree, initial=initial_conditions(params),
        solver_options={"expand": True})
    run = closed_loop(model, controller, t_end, initial=initial_conditions(params))
    return CycleMpc(run, controller, pid, band_on(setup.constraint, grid))


def _energies(get) -> dict[str, float]:
    e_in, e_out = get("energy.pump_shaft"), get("energy.motor_shaft")
    return {"E_in_J": e_in, "E_out_J": e_out, "E_load_J": get("energy.load"),
            "cumulative_efficiency": e_out / e_in if e_in > 0 else float("nan"),
            "losses_J": {k: get(f"energy.{k}") for k in ENERGY_TERMS if k.endswith("_loss")}}


def cycle_phases(cycle: WorkCycle, t_end: float | None = None
                 ) -> list[tuple[float, float, str]]:
    """The cycle's phases up to `t_end` [s]: the spans between consecutive rows of its speed
    and load tables, each labelled as a hold or a ramp with its speeds [rpm] and load
    torque [N m]."""
    end = cycle.duration if t_end is None else min(float(t_end), cycle.duration)
    times = np.union1d(cycle.speed.times, cycle.load_torque.times)
    times = np.union1d(times[(times > 0.0) & (times < end)], [0.0, end])
    phases = []
    for a, b in zip(times[:-1], times[1:]):
        v0, v1 = (float(v) / RPM for v in cycle.speed(np.array([a, b])))
        load = float(cycle.load_torque(0.5 * (a + b)))
        kind = "hold" if abs(v1 - v0) < 1e-6 else ("ramp up" if v1 > v0 else "ramp down")
        speeds = f"{v0:.0f} rpm" if kind == "hold" else f"{v0:.0f} -> {v1:.0f} rpm"
        phases.append((float(a), float(b), f"{kind} {speeds}, {load:.0f} N m"))
    return phases


def motor_schedule_by_phase(cycle: WorkCycle, opt: OptimalControlResult,
                            pid: SimulationResult) -> list[dict[str, Any]]:
    """Per phase of the cycle (`cycle_phases`): the time-mean motor swash fraction of the
    optimum (its per-interval controls) beside the look-up table's (the PID + table run),
    and each one's input energy over the phase [J]: where the table's schedule departs
    from the optimal displacement, and what the phase costs."""
    name = "motor.swash_fraction"
    t, u = opt.t, np.asarray(opt.controls[name])
    rows = []
    for a, b, label in cycle_phases(cycle, float(t[-1])):
        # Each interval's held control weighted by its time inside the phase: exact, and
        # defined for a phase shorter than an interval.
        overlap = np.clip(np.minimum(t[1:], b) - np.maximum(t[:-1], a), 0.0, None)
        # The PID + table run on a uniform 1 ms sampling of the phase.
        sampled = np.interp(np.linspace(a, b, int(round((b - a) * 1000)) + 1), pid.t,
                            pid[name])
        e_opt = np.interp([a, b], t, opt["energy.pump_shaft"])
        e_pid = np.interp([a, b], pid.t, pid["energy.pump_shaft"])
        rows.append({
            "start_s": a, "end_s": b, "phase": label,
            "optimal_motor_fraction": float(np.dot(u, overlap) / np.sum(overlap)),
            "table_motor_fraction": float(np.mean(sampled)),
            "optimal_E_in_J": float(e_opt[1] - e_opt[0]),
            "pid_E_in_J": float(e_pid[1] - e_pid[0])})
    return rows


def summarize(control: str, motor: str, opt: OptimalControlResult, pid: SimulationResult,
              dt: float, degree: int, pid_held: SimulationResult | None = None,
              pid_feasible: bool = True) -> dict[str, Any]:
    """Energies and tracking of the optimum beside the PID + table simulation (and the
    PID's controls held on the grid, the start of the solve, when given). Where the PID
    does not keep the bound (`pid_feasible` False: the point-to-point task) its E_in bounds
    nothing: ``bound_holds`` is None, for `summarize_position_bound` to decide."""
    horizon = float(opt.t[-1])
    cut = pid.t <= horizon + 1e-9

    def pid_at_end(name: str) -> float:
        return float(np.interp(horizon, pid.t, pid[name]))

    desired_name = "inertia.w" if control == "velocity" else "swing_angle.angle"
    factor, unit = (30 / math.pi, "rpm") if control == "velocity" else (180 / math.pi, "deg")
    desired = np.interp(opt.t, pid.t, pid["desired.y"])
    opt_error = (desired - opt[desired_name]) * factor
    pid_error = (pid["desired.y"][cut] - pid[desired_name][cut]) * factor
    optimal = {**_energies(opt.final),
               "rms_tracking_error": float(np.sqrt(np.mean(opt_error**2))),
               "max_abs_tracking_error": float(np.max(np.abs(opt_error))),
               "peak_pressure_Pa": float(np.max(opt["hose.p"]))}
    pid_summary = {**_energies(pid_at_end),
                   "rms_tracking_error": float(np.sqrt(np.mean(pid_error**2))),
                   "max_abs_tracking_error": float(np.max(np.abs(pid_error))),
                   "peak_pressure_Pa": float(np.max(pid["hose.p"][cut]))}
    held = None if pid_held is None else _energies(pid_held.final)
    bound_holds = optimal["E_in_J"] <= pid_summary["E_in_J"] and (
        held is None or optimal["E_in_J"] <= held["E_in_J"])
    if not pid_feasible:
        bound_holds = None
    elif not bound_holds:
        # The PID trajectory is feasible for the same band: IPOPT stopped at a local
        # optimum (or the transcription differs from the simulation by more than the gap).
        warnings.warn(f"optimal cycle ({control}, {motor}): the optimum's E_in "
                      f"{optimal['E_in_J'] / 1e3:.1f} kJ exceeds the PID's "
                      f"{pid_summary['E_in_J'] / 1e3:.1f} kJ on the same band; it is a local "
                      f"optimum, not a bound", stacklevel=2)
    return {
        "control": control, "motor": motor, "horizon_s": horizon, "control_grid_s": dt,
        "bound_holds": bound_holds,
        "collocation_degree": degree, "tracking_unit": unit,
        "optimal": optimal, "pid": pid_summary, "pid_held_on_grid": held,
        "thesis_table11_efficiency": THESIS_TABLE11[(control, motor)] / 100,
        "input_energy_saved_vs_pid_J": pid_summary["E_in_J"] - optimal["E_in_J"],
        "solver": {k: v for k, v in opt.stats.items() if not isinstance(v, dict)},
        "success": opt.success,
    }


def _band_excess(v: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> tuple[float, int]:
    """Largest distance [rad/s or rad] of `v` outside [lower, upper] at the points after
    the first (0 inside), and the index where it is largest."""
    if v.size < 2:
        return 0.0, 0
    outside = np.maximum(lower[1:] - v[1:], v[1:] - upper[1:])
    k = int(np.argmax(outside))
    return float(max(outside[k], 0.0)), k + 1


def summarize_replay(opt: OptimalControlResult, again: SimulationResult, lower: np.ndarray,
                     upper: np.ndarray, name: str, tolerance: float | None = None
                     ) -> dict[str, Any]:
    """The optimum's controls integrated by SUNDIALS (`OptimalControlProblem.replay`)
    beside the transcription: E_in, and how far the tracked variable leaves the band
    [rad/s or rad] at the grid points after the first. Warns when that exceeds
    `tolerance`: the optimizer then used the transcription's error on this grid, and its
    E_in is not the circuit's bound."""
    excess, k = _band_excess(again[name], lower, upper)
    e_in = again.final("energy.pump_shaft")
    if tolerance is not None and excess > tolerance:
        warnings.warn(f"optimal cycle: the SUNDIALS replay of the optimal controls leaves the "
                      f"band by {excess:.4g} (tolerance {tolerance:.4g}) at t = "
                      f"{again.t[k]:g} s: the transcription is not accurate there; refine "
                      f"the grid", stacklevel=2)
    return {"E_in_J": e_in,
            "E_in_relative_difference": e_in / opt.final("energy.pump_shaft") - 1,
            "max_band_excess": excess, "max_band_excess_time_s": float(again.t[k])}


def summarize_position_bound(task: PositionTask, bound: CycleBound,
                             replayed: SimulationResult, retuned: RetunedPid | None = None, *,
                             tracked: TrackedOptimum | None = None,
                             backed_off: BackedOff | None = None,
                             tolerance: float = DEFAULT_ANGLE_TOLERANCE,
                             lag_time: float = MOVE_LAG_TIME, task_name: str = "point_to_point",
                             gear_ratio: float = 166.0) -> dict[str, Any]:
    """The point-to-point bound and who keeps it: the tolerance and lag, the PID's excess
    by phase (does it stay inside?), the SUNDIALS replay of the optimum's controls
    (`replayed`) against `REPLAY_TOLERANCE`, the `retuned` PID and the `tracked` optimum
    (`track_optimum`) when given, and the comparison controller: the retuned PID where it
    keeps the bound, else the optimum's own controls replayed open loop where that keeps
    it, else the tracked optimum where it keeps it to `REPLAY_TOLERANCE`, else the
    `backed_off` optimum's replay where it keeps the stated bound (the best feasible
    controller found). ``bound_holds``: the optimum needs no more E_in than a comparison
    controller that keeps the bound (the replay: it keeps it to `REPLAY_TOLERANCE`)."""
    opt = bound.optimal
    horizon = float(opt.t[-1])
    allowed = REPLAY_TOLERANCE * tolerance

    def rows(traj: SimulationResult) -> list[dict[str, Any]]:
        return bound_excess_by_phase(task, traj, horizon, tolerance, lag_time, gear_ratio)

    def worst(r: list[dict[str, Any]]) -> float:
        return max((row["max_excess_deg"] for row in r), default=0.0)

    pid_rows = rows(bound.pid)
    replay_rows = rows(replayed)
    e_replay = replayed.final("energy.pump_shaft")
    replay_ok = math.radians(worst(replay_rows)) <= allowed
    moves = [p for p in task.phases(gear_ratio) if p[3] != p[4]]
    out: dict[str, Any] = {
        "bound": {
            "task": task_name, "angle_tolerance_deg": math.degrees(tolerance),
            "move_lag_time_s": lag_time,
            "move_lag_deg": {p[0]: math.degrees(abs(p[4] - p[3]) / (p[2] - p[1]) * lag_time)
                             for p in moves},
            "rule": "within the tolerance of the location during each dwell and at the end "
                    "of each move; during a move at most the lag behind the desired angle "
                    "and at most the tolerance past the location",
            "widened_around_pid": False},
        "pid_meets_bound": worst(pid_rows) == 0.0,
        "pid_max_excess_deg": worst(pid_rows),
        "pid_excess_by_phase": pid_rows,
        "optimum_replay": {"E_in_J": e_replay, "max_excess_deg": worst(replay_rows),
                           "allowed_excess_deg": math.degrees(allowed),
                           "meets_bound": replay_ok, "excess_by_phase": replay_rows},
    }
    comparison = {"name": "the optimum's controls replayed open loop by SUNDIALS",
                  "E_in_J": e_replay, "meets_bound": replay_ok}
    bound_holds = replay_ok
    pid_kept = False
    if retuned is not None:
        e_retuned = float(np.interp(horizon, retuned.trajectory.t,
                                    retuned.trajectory["energy.pump_shaft"]))
        retuned_ok = retuned.max_excess == 0.0
        out["retuned_pid"] = {"k": retuned.gains.k, "Ti_s": retuned.gains.Ti,
                              "Td_s": retuned.gains.Td, "meets_bound": retuned_ok,
                              "max_excess_deg": math.degrees(retuned.max_excess),
                              "E_in_J": e_retuned,
                              "excess_by_phase": rows(retuned.trajectory),
                              "tried": retuned.tried}
        if retuned_ok:
            pid_kept = True
            comparison = {"name": f"the position PID retuned to k = {retuned.gains.k:g} 1/rad, "
                                  f"Ti = {retuned.gains.Ti:g} s", "E_in_J": e_retuned,
                          "meets_bound": True}
            bound_holds = opt.final("energy.pump_shaft") <= e_retuned
    if tracked is not None:
        e_tracked = float(np.interp(horizon, tracked.trajectory.t,
                                    tracked.trajectory["energy.pump_shaft"]))
        tracked_ok = tracked.max_excess <= allowed
        out["tracked_optimum"] = {"k": tracked.k, "Ti_s": tracked.Ti,
                                  "meets_bound": tracked_ok,
                                  "max_excess_deg": math.degrees(tracked.max_excess),
                                  "allowed_excess_deg": math.degrees(allowed),
                                  "E_in_J": e_tracked,
                                  "excess_by_phase": rows(tracked.trajectory),
                                  "tried": tracked.tried}
        if tracked_ok and not replay_ok and not pid_kept:
            comparison = {"name": f"the optimum's controls fed forward with a PI on the angle's "
                                  f"deviation from the optimum (k = {tracked.k:g} 1/rad, "
                                  f"Ti = {tracked.Ti:g} s)", "E_in_J": e_tracked,
                          "meets_bound": True}
            bound_holds = opt.final("energy.pump_shaft") <= e_tracked
    if backed_off is not None:
        e_backed = backed_off.replayed.final("energy.pump_shaft")
        backed_ok = backed_off.max_excess <= allowed
        out["backed_off"] = {
            "margin_deg": math.degrees(backed_off.margin),
            "solved_tolerance_deg": math.degrees(tolerance - backed_off.margin),
            "success": backed_off.bound.optimal.success,
            "E_in_J": backed_off.bound.optimal.final("energy.pump_shaft"),
            "replay_E_in_J": e_backed, "meets_bound": backed_ok,
            "max_excess_deg": math.degrees(backed_off.max_excess),
            "allowed_excess_deg": math.degrees(allowed),
            "excess_by_phase": rows(backed_off.replayed)}
        comparison_kept = pid_kept or replay_ok or (
            tracked is not None and out["tracked_optimum"]["meets_bound"])
        if backed_ok and backed_off.bound.optimal.success and not comparison_kept:
            comparison = {"name": f"the optimum within the bound tightened by "
                                  f"{math.degrees(backed_off.margin):.3f} deg, its controls "
                                  f"replayed open loop by SUNDIALS", "E_in_J": e_backed,
                          "meets_bound": True}
            bound_holds = opt.final("energy.pump_shaft") <= e_backed
    out["comparison_controller"] = comparison
    out["bound_holds"] = bound_holds
    out["statement"] = _bound_statement(out)
    return out


def _bound_statement(s: dict[str, Any]) -> str:
    """One sentence per finding of `summarize_position_bound`, for the summary."""
    b = s["bound"]
    text = [f"Bound: the swing angle within {b['angle_tolerance_deg']:g} deg of the location "
            f"during each dwell and at the end of each move, and during a move at most "
            f"{b['move_lag_time_s']:g} s of the move behind the desired angle."]
    if s["pid_meets_bound"]:
        text.append("The PID meets the bound.")
    else:
        out = [r for r in s["pid_excess_by_phase"] if r["max_excess_deg"] > 0]
        text.append("The PID does not meet the bound: " + "; ".join(
            f"{r['phase']} by up to {r['max_excess_deg']:.2f} deg for "
            f"{r['time_outside_s']:.1f} s" for r in out) + ".")
    if "retuned_pid" in s:
        r = s["retuned_pid"]
        text.append(f"The best retuned PID (k = {r['k']:g} 1/rad, Ti = {r['Ti_s']:g} s) "
                    + ("meets it." if r["meets_bound"] else
                       f"leaves it by up to {r['max_excess_deg']:.2f} deg."))
    rep = s["optimum_replay"]
    stays = "stays" if rep["meets_bound"] else "does not stay"
    text.append(f"The SUNDIALS replay of the optimum {stays} within it to "
                f"{rep['allowed_excess_deg']:.3f} deg (largest excess "
                f"{rep['max_excess_deg']:.4f} deg).")
    if "tracked_optimum" in s:
        r = s["tracked_optimum"]
        keeps = "keeps it" if r["meets_bound"] else "does not keep it"
        text.append(f"The optimum fed forward with a PI on the angle's deviation from it "
                    f"(k = {r['k']:g} 1/rad) {keeps} to {r['allowed_excess_deg']:.3f} deg "
                    f"(largest excess {r['max_excess_deg']:.4f} deg).")
    if "backed_off" in s:
        r = s["backed_off"]
        keeps = "keeps the stated bound" if r["meets_bound"] else "does not keep the bound"
        text.append(f"Solved within the bound tightened by {r['margin_deg']:.3f} deg, the "
                    f"optimum's replay {keeps} (largest excess {r['max_excess_deg']:.4f} deg; "
                    f"E_in {r['replay_E_in_J'] / 1e3:.2f} kJ).")
    text.append(f"Comparison controller: {s['comparison_controller']['name']}.")
    return " ".join(text)


def summarize_mpc(mpc: CycleMpc) -> dict[str, Any]:
    """Energies, band keeping and per-step solve times of a `run_mpc` run."""
    run, traj = mpc.run, mpc.run.trajectory
    lower, upper = mpc.band
    name = "inertia.w" if "inertia.w" in mpc.controller.problem.path_labels \
        else "swing_angle.angle"
    grid = mpc.controller.dt * np.arange(lower.size)
    excess, _ = _band_excess(traj[name], np.interp(traj.t, grid, lower),
                             np.interp(traj.t, grid, upper))
    return {**_energies(traj.final), "completed": run.completed, "error": run.error,
            "horizon_intervals": mpc.controller.horizon,
            "samples": run.stats["samples"],
            "max_band_excess": excess,
            "failed_steps": sum(s.status != "Solve_Succeeded" for s in run.steps),
            "solve_time_mean_s": run.stats["solve_time_mean_s"],
            "solve_time_max_s": run.stats["solve_time_max_s"],
            "iterations_mean": run.stats["iterations_mean"],
            "wall_time_s": run.stats["wall_time_s"]}


def write_outputs(summary: dict[str, Any], opt: OptimalControlResult, pid: SimulationResult,
                  out_dir: Path) -> None:
    """summary.json, report.md (`optimal_cycle_report.report_markdown`), trajectories.csv
    (optimum and PID on the control grid) and a plot."""
    from hydrocomp.library.optimal_cycle_report import report_markdown

    out_dir.mkdir(parents=True, exist_ok=True)
    text = json.dumps(summary, indent=2, default=float)
    (out_dir / "summary.json").write_text(text)
    (out_dir / "report.md").write_text(report_markdown(json.loads(text)))
    names = ["inertia.w", "swing_angle.angle", "hose.p", "pump.swash_fraction",
             "motor.swash_fraction", "energy.pump_shaft", "energy.motor_shaft"]
    names = [n for n in names if n in opt]
    with (out_dir / "trajectories.csv").open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["time", "desired"] + [f"optimal.{n}" for n in names]
                        + [f"pid.{n}" for n in names if n in pid])
        columns = [opt.t, np.interp(opt.t, pid.t, pid["desired.y"])]
        columns += [opt[n] for n in names]
        columns += [np.interp(opt.t, pid.t, pid[n]) for n in names if n in pid]
        writer.writerows(np.vstack(columns).T.tolist())
    plot(summary, opt, pid, out_dir)


def plot(summary: dict[str, Any], opt: OptimalControlResult, pid: SimulationResult,
         out_dir: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    control, motor = summary["control"], summary["motor"]
    fig, axes = plt.subplots(4, 1, sharex=True, figsize=(8, 9))
    cut = pid.t <= opt.t[-1] + 1e-9
    if control == "velocity":
        k, name, label = 30 / math.pi, "inertia.w", "motor speed [rpm]"
    else:
        k, name, label = 180 / math.pi, "swing_angle.angle", "swing angle [deg]"
    axes[0].plot(pid.t[cut], pid["desired.y"][cut] * k, "k--", lw=0.8, label="desired")
    axes[0].plot(pid.t[cut], pid[name][cut] * k, label="PID + table")
    axes[0].plot(opt.t, opt[name] * k, label="optimal")
    axes[0].set_ylabel(label)
    axes[1].plot(pid.t[cut], pid["hose.p"][cut] / 1e6)
    axes[1].plot(opt.t, opt["hose.p"] / 1e6)
    axes[1].set_ylabel("hose pressure [MPa]")
    axes[2].plot(pid.t[cut], pid["pump.swash_fraction"][cut], label="pump, PID")
    axes[2].plot(opt.t, opt["pump.swash_fraction"], label="pump, optimal")
    if motor == "variable":
        axes[2].plot(pid.t[cut], pid["motor.swash_fraction"][cut], label="motor, table")
        axes[2].plot(opt.t, opt["motor.swash_fraction"], label="motor, optimal")
    axes[2].set_ylabel("swash fraction [1]")
    axes[3].plot(pid.t[cut], pid["energy.pump_shaft"][cut] / 1e3, label="E_in, PID")
    axes[3].plot(opt.t, opt["energy.pump_shaft"] / 1e3, label="E_in, optimal")
    axes[3].set_ylabel("input energy [kJ]")
    axes[3].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize=7)
    fig.suptitle(f"least input energy, {control} control, {motor} motor")
    fig.tight_layout()
    fig.savefig(out_dir / f"optimal_{control}_{motor}.png", dpi=110)
    plt.close(fig)


# ------------------------------------------------------------------------------ CLI hooks
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--control", choices=["velocity", "position"], default="velocity",
                        help="the case's controller: swing speed or swing angle")
    parser.add_argument("--motor", choices=["fixed", "variable"], default="fixed",
                        help="the case's motor: fixed or variable displacement")
    parser.add_argument("--dt", type=number_type("--dt [s]", positive=True), default=None,
                        help="control grid [s] (default 0.1; the point-to-point task "
                             f"{POINT_TO_POINT_DT:g})")
    parser.add_argument("--degree", type=number_type("--degree", integer=True, positive=True),
                        default=3, help="Radau points per interval")
    parser.add_argument("--band-rpm", type=number_type("--band-rpm", positive=True),
                        default=DEFAULT_BAND / RPM,
                        help="half-width of the speed tracking band [rpm]")
    parser.add_argument("--position-task", choices=["point_to_point", "moving_target"],
                        default="point_to_point",
                        help="position control's task: the point-to-point task within "
                             "position_bound (default), or the moving target within a band "
                             "widened around the PID")
    parser.add_argument("--retune", action=argparse.BooleanOptionalAction, default=True,
                        help="point-to-point task: also search the position PID's k and Ti "
                             "for the one that keeps the bound best (retune_pid)")
    parser.add_argument("--refine", action=argparse.BooleanOptionalAction, default=True,
                        help="point-to-point task: where the SUNDIALS replay leaves the "
                             "bound, cut the intervals of large local error and solve "
                             f"again, up to {REFINE_ROUNDS} times (refine_cycle)")
    parser.add_argument("--t-end", type=number_type("--t-end [s]", positive=True),
                        default=None, help="optimize only the first T seconds of the cycle "
                                           "(default: the whole cycle)")
    parser.add_argument("--continuation", action=argparse.BooleanOptionalAction,
                        default=False,
                        help="solve through the rounder make-up valve first "
                             "(MAKEUP_CONTINUATION); by default the circuit is solved "
                             "directly from the held PID")
    parser.add_argument("--mpc-horizon",
                        type=number_type("--mpc-horizon", integer=True, non_negative=True),
                        default=0,
                        help="also run model-predictive control with this many intervals "
                             "of prediction on the same band (0: not run)")
    parser.add_argument("--out", type=Path, default=Path("out/optimal_cycle"),
                        help="folder for summary.json, the trajectories and the plot")
    parser.add_argument("--quiet", action="store_true",
                        help="no progress output (IPOPT's iterations, objective and "
                             "infeasibility on standard error)")


def run(args: argparse.Namespace) -> int:
    point_to_point = task_of(args.control, args.position_task) is not None
    if point_to_point and args.mpc_horizon:
        # run_mpc keeps the widened band of work_cycle(): not the point-to-point bound.
        raise ArgumentError("optimal-cycle: --mpc-horizon runs on the moving target's band; "
                            "with --control position pass --position-task moving_target")
    if args.dt is None:
        args.dt = POINT_TO_POINT_DT if point_to_point else 0.1
    try:
        with progress_settings(quiet=getattr(args, "quiet", False)), \
                IpoptProgress(f"optimal cycle ({args.control}, {args.motor})") as progress:
            bound = solve_cycle(args.control, args.motor, dt=args.dt, degree=args.degree,
                                band=args.band_rpm * RPM, t_end=args.t_end,
                                continuation=MAKEUP_CONTINUATION if args.continuation else (),
                                solver_options=progress.solver_options(),
                                position_task=args.position_task)
            task = task_of(args.control, args.position_task)
            refined = None
            if task is not None and args.refine and bound.optimal.success:
                refined = refine_cycle(bound, task, motor=args.motor,
                                       solver_options=progress.solver_options())
                bound = refined.bound
    except OptimalControlError as err:
        print(err)
        return 1
    opt, pid = bound.optimal, bound.pid
    summary = summarize(args.control, args.motor, opt, pid, args.dt, args.degree,
                        pid_held=bound.pid_held, pid_feasible=task is None)
    if args.motor == "variable":
        summary["motor_displacement_by_phase"] = motor_schedule_by_phase(
            bound_cycle(args.control, position_task=args.position_task), opt, pid)
    band = bound.problem.constraints[0]
    replayed = bound.problem.replay(opt.controls) if refined is None else refined.replayed
    if refined is not None:
        summary["mesh_refinement"] = refined.rounds
    # The point-to-point replay is judged against the stated bound (the solve's is inside).
    edges = band_on(band, opt.t) if task is None else position_bound(task, opt.t)
    summary["optimal"]["sundials_replay"] = summarize_replay(
        opt, replayed, *edges, band.name,
        tolerance=REPLAY_TOLERANCE * (args.band_rpm * RPM if args.control == "velocity"
                                      else DEFAULT_ANGLE_TOLERANCE))
    if task is not None:
        retuned = retune_pid(args.motor, task, float(opt.t[-1])) if args.retune else None
        replay_excess = max((r["max_excess_deg"] for r in bound_excess_by_phase(
            task, replayed, float(opt.t[-1]), DEFAULT_ANGLE_TOLERANCE, MOVE_LAG_TIME)),
            default=0.0)
        # Where the open-loop replay drifts out, the optimum is realized in closed loop, and
        # solved again within a bound tightened by the drift.
        drifts = math.radians(replay_excess) > REPLAY_TOLERANCE * DEFAULT_ANGLE_TOLERANCE
        tracked = track_optimum(bound, task, args.motor) if drifts else None
        backed = None
        if drifts and math.radians(BACK_OFF_FACTOR * replay_excess) < DEFAULT_ANGLE_TOLERANCE:
            with progress_settings(quiet=getattr(args, "quiet", False)), \
                    IpoptProgress(f"optimal cycle ({args.control}, {args.motor}, back-off)") \
                    as progress:
                backed = back_off(bound, task, args.motor, math.radians(replay_excess),
                                  solver_options=progress.solver_options())
        summary["position_bound"] = summarize_position_bound(task, bound, replayed, retuned,
                                                             tracked=tracked, backed_off=backed,
                                                             task_name=args.position_task)
        summary["bound_holds"] = summary["position_bound"]["bound_holds"]
        print(summary["position_bound"]["statement"])
    if args.mpc_horizon:
        mpc = run_mpc(args.control, args.motor, t_end=float(opt.t[-1]), dt=args.dt,
                      horizon=args.mpc_horizon, degree=args.degree, band=args.band_rpm * RPM,
                      pid=pid)
        summary["mpc"] = summarize_mpc(mpc)
    write_outputs(summary, opt, pid, args.out)
    flat = {"E_in_optimal_J": summary["optimal"]["E_in_J"],
            "E_in_pid_J": summary["pid"]["E_in_J"],
            "efficiency_optimal": summary["optimal"]["cumulative_efficiency"],
            "efficiency_pid": summary["pid"]["cumulative_efficiency"],
            "efficiency_thesis": summary["thesis_table11_efficiency"],
            "ipopt_iterations": summary["solver"]["iterations"],
            "solve_time_s": summary["solver"]["solve_time_s"]}
    if "mpc" in summary:
        flat.update({"E_in_mpc_J": summary["mpc"]["E_in_J"],
                     "mpc_solve_time_mean_s": summary["mpc"]["solve_time_mean_s"]})
    print(json.dumps(flat, indent=2))
    print(f"wrote {args.out}")
    return 0 if opt.success and summary["bound_holds"] else 1
