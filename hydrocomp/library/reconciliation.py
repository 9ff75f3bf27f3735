"""The reconstruction's unknowns as factors: which readings of the thesis can reach its
Tables 10 and 11.

The work cycle, the load and parts of the loss law are reconstructions (see
``data/cat320d_work_cycle.csv`` and docs/explanation/thesis_study.md). Each unknown becomes a
`Factor` with its range and the passage its range rests on (`FACTORS`); one point of the study
runs the four cases of the thesis's chapter 5 (velocity and position control, fixed and
variable motor) on the cycle that point describes and returns the five published figures:
Table 11's four cycle efficiencies and Table 10's input-energy saving of the variable motor.

- `sensitivity`: global sensitivity of the five figures to each factor, Sobol's first-order
  and total indices by Saltelli's estimator (`scipy.stats.sobol_indices`), every
  evaluation a point of a `Study`, so it runs on a process pool or Dask and resumes.
- `calibrate`: least squares over the continuous factors' ranges
  (`scipy.optimize.least_squares`, bounded) against the five figures together, started from
  the best sampled point.
- `reach`: per figure, the range the sampled readings span and whether the thesis's value
  lies in it.

CLI: ``hydrocomp reconcile --n 16 --workers 2 --out DIR`` writes the factor table, the
indices, the calibrated tables beside the thesis's, and a Markdown report.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..component import TimeTable
from ..components.efficiency import DEFAULT_REGULARIZATION
from ..studies.design import Factor, from_points
from ..studies.executors import Executor, SerialExecutor, make_executor
from ..studies.study import Study, run_study
from .excavator import (
    RPM,
    PositionTask,
    SwingCase,
    SwingParameters,
    WorkCycle,
    initial_conditions,
    position_task,
    swing_circuit,
)
from .swing_study import OUTPUT_STEP, THESIS_TABLE10_SAVING, THESIS_TABLE11

# ----------------------------------------------------------------------------- the cycle


def phased_cycle(slow_speed_rpm: float = 500.0, fast_speed_rpm: float = 2000.0,
                 slow_s: float = 24.0, fast_s: float = 16.0, ramp_s: float = 4.0,
                 carry_load_Nm: float = 200.0, empty_load_Nm: float = 25.0,
                 load_lead_s: float = 20.0, rounds: int = 2) -> WorkCycle:
    """The work cycle of ``data/cat320d_work_cycle.csv`` built from its phases, so that a
    study can vary them: each round is dig (slow), loaded swing (fast), dump (slow) and empty
    return (fast); the speed ramps linearly over `ramp_s` centred on each phase boundary; the
    load torque is `carry_load_Nm` while digging and carrying and `empty_load_Nm` otherwise,
    its windows moved `load_lead_s` earlier, periodically. With the defaults it is the
    shipped cycle row for row (a test checks it).

    Args:
        slow_speed_rpm, fast_speed_rpm: desired motor speed of the slow and fast phases [rpm].
        slow_s, fast_s: duration of one slow and one fast phase [s].
        ramp_s: duration of a speed change [s], at most the shorter phase.
        carry_load_Nm, empty_load_Nm: load torque at the motor shaft [N m].
        load_lead_s: how much earlier than the dig/carry windows the load steps [s], in
            [0, slow_s + fast_s).
        rounds: dig-swing-dump-return rounds.
    """
    half = slow_s + fast_s
    if not (0 < ramp_s <= min(slow_s, fast_s)):
        raise ValueError(f"phased_cycle: ramp_s = {ramp_s!r} s must be in (0, min(slow_s, "
                         f"fast_s)] = (0, {min(slow_s, fast_s)}]")
    if not (0 <= load_lead_s < half):
        raise ValueError(f"phased_cycle: load_lead_s = {load_lead_s!r} s must be in [0, "
                         f"{half}) (one slow and one fast phase)")
    if rounds < 1:
        raise ValueError(f"phased_cycle: rounds = {rounds!r} must be at least 1")
    duration = 2 * rounds * half
    # Speed corners: slow from 0, then a ramp centred on every boundary.
    times, speeds = [0.0], [slow_speed_rpm]
    boundary, slow = slow_s, True
    while boundary < duration - 1e-9:
        new = fast_speed_rpm if slow else slow_speed_rpm
        old = slow_speed_rpm if slow else fast_speed_rpm
        times += [boundary - ramp_s / 2, boundary + ramp_s / 2]
        speeds += [old, new]
        slow = not slow
        boundary += fast_s if not slow else slow_s
    times.append(duration)
    speeds.append(speeds[-1])
    # Load: carried over [k 2 half, k 2 half + half), shifted earlier by load_lead_s.
    edges = {0.0, duration}
    for k in range(rounds + 1):
        for edge in (2 * k * half - load_lead_s, 2 * k * half + half - load_lead_s):
            if 0.0 < edge < duration:
                edges.add(edge)

    def load_at(t: float) -> float:
        phase = (t + load_lead_s) % (2 * half)
        return carry_load_Nm if phase < half else empty_load_Nm

    speed = TimeTable(np.array(times), np.array(speeds) * RPM, "linear")
    load_times = np.array(sorted(edges))
    load = TimeTable(load_times, np.array([load_at(t) for t in load_times]), "hold")
    return WorkCycle(speed=speed, angle=None, load_torque=load, duration=float(duration))


# ---------------------------------------------------------------------------- factors
@dataclass(frozen=True)
class Unknown:
    """One unknown of the reconstruction: its factor (range or levels, unit, what it is),
    its default (the library's reading), and the thesis passage its range rests on or the
    words "the library's assumption"."""

    factor: Factor
    default: Any
    basis: str


#: What E_out counts: eq 2.20's motor shaft work (the default; negative shaft power, the
#: motor braking, counts against it), only the motor's positive shaft work, or the work
#: done on the load.
E_OUT_READINGS = ("motor_shaft", "motor_shaft_positive", "load_work")

FACTORS: tuple[Unknown, ...] = (
    Unknown(Factor("slow_speed_rpm", low=300.0, high=800.0, unit="rpm",
                   description="desired motor speed while digging and dumping"), 500.0,
            "\"operate at low speeds when digging and dumping\" (sec 5.1); the level is the "
            "library's assumption (500 rpm, the lowest speed ratio of Tables 2-3)"),
    Unknown(Factor("fast_speed_rpm", low=1500.0, high=2000.0, unit="rpm",
                   description="desired motor speed while swinging loaded and empty"),
            2000.0, "\"high speeds when transferring the load or when the bucket is empty\" "
            "(sec 5.1); the range is the library's assumption, capped by Fig 6's axis"),
    Unknown(Factor("slow_share", low=0.4, high=0.7, unit="1",
                   description="share of each dig-swing half round spent slow"), 0.6,
            "the library's assumption: the thesis gives no phase durations"),
    Unknown(Factor("carry_load_Nm", low=100.0, high=200.0, unit="N.m",
                   description="load torque at the motor shaft while digging and carrying"),
            200.0, "\"A disturbance torque is added every time the excavator performs the "
            "operation of digging and transferring the load\" (sec 5.1); the level is the "
            "library's assumption, capped by Fig 7's axis"),
    Unknown(Factor("empty_load_Nm", low=0.0, high=50.0, unit="N.m",
                   description="load torque at the motor shaft with the bucket empty"), 25.0,
            "the library's assumption (Table 9's 25 N m is an initial condition)"),
    Unknown(Factor("load_lead_s", low=0.0, high=20.0, unit="s",
                   description="how much earlier than the dig windows the load steps"), 20.0,
            "\"the load torque was initiated twenty seconds sooner than shown in Figure 7\" "
            "(sec 5.5)"),
    Unknown(Factor("loss_limit", low=0.3, high=0.95, unit="1",
                   description="loss fraction up to which a dividing efficiency follows the "
                               "law (Regularization.loss_limit)"),
            DEFAULT_REGULARIZATION.loss_limit,
            "the library's assumption: the thesis's laws are fitted to its measured "
            "operating points and it says nothing of where they stop holding"),
    Unknown(Factor("drag_cutoff", levels=(0.0, 1.0 / 140.0), unit="1",
                   description="swash fraction below which the zero-swash drag vanishes "
                               "(Regularization.drag_cutoff)"),
            DEFAULT_REGULARIZATION.drag_cutoff,
            "the library's assumption; 1/140 is the smallest displacement the thesis "
            "evaluates its equations at"),
    Unknown(Factor("position_task", levels=("point_to_point", "moving_target"), unit="",
                   description="what the position cases track: moves between predefined "
                               "locations, or the velocity cycle's angle"),
            "point_to_point",
            "\"Position control allows the machine to move accurately to predefined "
            "locations\" (sec 2.7); the moving target is the library's assumption, kept as "
            "the earlier reading"),
    Unknown(Factor("move_speed_rpm", low=150.0, high=800.0, unit="rpm",
                   description="motor speed of the point-to-point task's moves"), 311.25,
            "\"typically carried out under slow moving conditions\" (sec 2.7); the range is "
            "the library's assumption, 311.25 rpm fits both moves into 80 s"),
    Unknown(Factor("e_out", levels=E_OUT_READINGS, unit="",
                   description="what the cycle's output energy E_out counts"), "motor_shaft",
            "eq 2.20 names the motor's output energy; whether braking counts is the "
            "library's assumption"),
)

#: Table 11's four figures and Table 10's saving, the study's results.
RESULTS = ("velocity_fixed", "velocity_variable", "position_fixed", "position_variable",
           "table10_saving_kJ")
RESULT_UNITS = {**{r: "%" for r in RESULTS[:4]}, "table10_saving_kJ": "kJ"}
THESIS = {**{f"{c}_{m}": v for (c, m), v in THESIS_TABLE11.items()},
          "table10_saving_kJ": THESIS_TABLE10_SAVING / 1e3}
#: Weights of the calibration's residuals: one percentage point of Table 11 counts as much
#: as 10 kJ of Table 10 (the library's choice: Table 10's saving is 360.6 kJ, so 10 kJ is
#: about 3 % of it, the order of Table 11's differences between cases).
RESIDUAL_SCALE = {**{r: 1.0 for r in RESULTS[:4]}, "table10_saving_kJ": 10.0}


def defaults() -> dict[str, Any]:
    """The library's reading: every factor at its default."""
    return {u.factor.name: u.default for u in FACTORS}


def factor_table() -> pd.DataFrame:
    """One row per factor: range or levels, unit, default, what it is and its basis."""
    rows = []
    for u in FACTORS:
        f = u.factor
        span = (" / ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in f.levels)
                if f.levels is not None
                else f"{f.low:g} .. {f.high:g}")
        default = f"{u.default:g}" if isinstance(u.default, float) else str(u.default)
        rows.append({"factor": f.name, "range": span, "unit": f.unit, "default": default,
                     "description": f.description, "basis": u.basis})
    return pd.DataFrame(rows)


# ------------------------------------------------------------------------- one point
def cycle_of(point: Mapping[str, Any]) -> WorkCycle:
    """The work cycle a point describes (two rounds of 80 s, as the shipped cycle)."""
    half = 40.0
    slow = float(point["slow_share"]) * half
    return phased_cycle(slow_speed_rpm=float(point["slow_speed_rpm"]),
                        fast_speed_rpm=float(point["fast_speed_rpm"]), slow_s=slow,
                        fast_s=half - slow, ramp_s=min(4.0, slow, half - slow),
                        carry_load_Nm=float(point["carry_load_Nm"]),
                        empty_load_Nm=float(point["empty_load_Nm"]),
                        load_lead_s=float(point["load_lead_s"]))


#: Length of a position run [s], the velocity cycle's (Figs 36-39's time axes).
POSITION_RUN = 160.0


def task_of(point: Mapping[str, Any]) -> PositionTask:
    """The point-to-point task a point describes: the shipped task's locations and dwells,
    its moves at ``move_speed_rpm``, the loaded swing at ``carry_load_Nm`` and every other
    phase at ``empty_load_Nm``, and the final hold lengthened or shortened so that the run
    stays `POSITION_RUN` long."""
    base = position_task()
    speeds = tuple(float(point["move_speed_rpm"]) for _ in base.targets)
    carry, empty = float(point["carry_load_Nm"]), float(point["empty_load_Nm"])
    move_loads = tuple(carry if load == max(base.move_loads) else empty
                       for load in base.move_loads)
    task = replace(base, move_speeds_rpm=speeds, move_loads=move_loads,
                   dwell_loads=tuple(empty for _ in base.dwell_loads))
    hold = POSITION_RUN - (task.duration() - task.dwells[-1])
    if hold < 0:
        raise ValueError(f"task_of: moves at {speeds[0]} rpm do not fit into "
                         f"{POSITION_RUN} s")
    return replace(task, dwells=(*task.dwells[:-1], hold))


def _e_out(res: Any, reading: str) -> float:
    if reading == "motor_shaft":
        return float(res.final("energy.motor_shaft"))
    if reading == "load_work":
        return float(res.final("energy.load"))
    if reading == "motor_shaft_positive":
        # Trapezoids of the positive part on the output grid (0.02 s): the sampled power
        # is smooth between samples except where it changes sign, so the error is of the
        # order of one sample's energy at each sign change.
        power = np.maximum(res["motor.shaft_power"], 0.0)
        return float(np.sum(np.diff(res.t) * (power[1:] + power[:-1]) / 2))
    raise ValueError(f"e_out must be one of {E_OUT_READINGS}, got {reading!r}")


def evaluate_point(context: Any, point: Mapping[str, Any], rtol: float = 1e-7
                   ) -> dict[str, float]:
    """Run the four cases on the reading `point` describes; return Table 11's four
    cumulative efficiencies [%] and Table 10's input-energy saving of the variable motor
    under velocity control [kJ] (E_in fixed - E_in variable)."""
    from ..simulate import simulate

    cycle = cycle_of(point)
    regularization = replace(DEFAULT_REGULARIZATION, loss_limit=float(point["loss_limit"]),
                             drag_cutoff=float(point["drag_cutoff"]))
    params = SwingParameters(regularization=regularization)
    out: dict[str, float] = {}
    e_in: dict[str, float] = {}
    position_cycle = (cycle if point["position_task"] == "moving_target"
                      else task_of(point).work_cycle(params.gear_ratio))
    for control in ("velocity", "position"):
        for motor in ("fixed", "variable"):
            case = SwingCase(control, motor, params=params,
                             cycle=cycle if control == "velocity" else position_cycle)
            model = swing_circuit(case).compile()
            res = simulate(model, case.cycle.duration, dt=OUTPUT_STEP,
                           initial=initial_conditions(params), rtol=rtol, atol=rtol)
            key = f"{control}_{motor}"
            e_in[key] = float(res.final("energy.pump_shaft"))
            out[key] = 100.0 * _e_out(res, str(point["e_out"])) / e_in[key]
    out["table10_saving_kJ"] = (e_in["velocity_fixed"] - e_in["velocity_variable"]) / 1e3
    return out


# ------------------------------------------------------------------- the study's parts
def _study(name: str, rows: list[dict[str, Any]], factors: Sequence[Unknown]) -> Study:
    return Study(name, from_points([u.factor for u in factors], rows), evaluate_point,
                 result_units=RESULT_UNITS,
                 description="the thesis's four work-cycle cases on one reading of the "
                             "reconstruction (hydrocomp.library.reconciliation)")


def _run(name: str, rows: list[dict[str, Any]], factors: Sequence[Unknown],
         executor: Executor, out_dir: Path | None) -> pd.DataFrame:
    result = run_study(_study(name, rows, factors), executor,
                       out_dir=None if out_dir is None else out_dir / name)
    if len(result.failed):
        first = result.failed.iloc[0]
        raise RuntimeError(f"reconcile: {len(result.failed)} point(s) of {name} failed, "
                           f"the first ({dict(first[[u.factor.name for u in factors]])}): "
                           f"{first['error']}")
    return result.table


def _to_point(u: np.ndarray, factors: Sequence[Unknown]) -> dict[str, Any]:
    """A point from uniform samples in [0, 1): a range scaled, a level chosen by its slot."""
    point = {}
    for value, unknown in zip(u, factors):
        f = unknown.factor
        if f.levels is not None:
            point[f.name] = f.levels[min(int(value * len(f.levels)), len(f.levels) - 1)]
        else:
            point[f.name] = float(f.low + value * (f.high - f.low))
    return point


@dataclass
class Sensitivity:
    """Sobol indices of each result to each factor, and every evaluated point."""

    first_order: pd.DataFrame  # rows: factors, columns: results
    total_order: pd.DataFrame
    points: pd.DataFrame


def saltelli_samples(factors: Sequence[Unknown], n: int, seed: int = 0
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Saltelli's two independent sample matrices A and B (d x n, uniform in [0, 1)): the
    continuous factors' columns from one scrambled Sobol' sequence of 2 d dimensions (A the
    first d, B the last d), as `scipy.stats.sobol_indices` draws them; the categorical
    factors' columns drawn independently at random. A two-level factor is read from the
    leading digit of its sample, and with a few dozen points two Sobol' dimensions can
    share their leading digits point for point: A and B then take the same level everywhere
    and the factor's indices come out as exactly 0 whatever it does (measured at n = 16 on
    this study's 11 factors; tests/library/test_reconciliation.py)."""
    from scipy.stats import qmc

    d = len(factors)
    rng = np.random.default_rng(seed)
    base = qmc.Sobol(2 * d, scramble=True, seed=rng).random(n)
    a, b = base[:, :d].T.copy(), base[:, d:].T.copy()
    for i, u in enumerate(factors):
        if u.factor.levels is not None:
            a[i], b[i] = rng.random(n), rng.random(n)
    return a, b


def sobol_sensitivity(evaluate_batch: Any, factors: Sequence[Unknown], n: int,
                      results: Sequence[str], seed: int = 0) -> tuple[Any, list]:
    """Sobol indices by Saltelli's estimator (`scipy.stats.sobol_indices` on the
    evaluations) over `factors`, sampled uniformly by `saltelli_samples` (a categorical
    factor by equal slots of [0, 1)). `evaluate_batch(points)` returns one mapping of
    `results` per point. Returns scipy's result and the evaluated batches (A, B, and the d
    matrices AB_i, A with column i from B, as one batch)."""
    from scipy.stats import sobol_indices

    d = len(factors)
    a, b = saltelli_samples(factors, n, seed)
    ab = np.stack([np.where(np.arange(d)[:, None] == i, b, a) for i in range(d)])
    batches: list = []

    def run(x: np.ndarray) -> np.ndarray:
        rows = [_to_point(x[:, k], factors) for k in range(x.shape[1])]
        values = evaluate_batch(rows)
        batches.append((rows, values))
        return np.array([[v[r] for v in values] for r in results])

    f_a, f_b = run(a), run(b)
    f_ab = run(np.concatenate(list(ab), axis=1))  # (s, d n), A B_1 ... A B_d side by side
    f_ab = np.stack([f_ab[:, i * n:(i + 1) * n] for i in range(d)])
    res = sobol_indices(func={"f_A": f_a, "f_B": f_b, "f_AB": f_ab}, n=n)
    return res, batches


def sensitivity(n: int = 16, executor: Executor | None = None, out_dir: Path | None = None,
                factors: Sequence[Unknown] = FACTORS, seed: int = 0) -> Sensitivity:
    """Sobol indices of the five figures to `factors`: n (d + 2) readings, each four
    simulated cycles. `n` must be a power of 2."""
    executor = executor or SerialExecutor()
    counter = iter(range(1000))

    def batch(rows: list[dict[str, Any]]) -> list[dict[str, float]]:
        table = _run(f"sobol_{next(counter)}", rows, factors, executor, out_dir)
        return [dict(table.loc[k, list(RESULTS)]) for k in table.index]

    res, batches = sobol_sensitivity(batch, factors, n, RESULTS, seed)
    names = [u.factor.name for u in factors]
    first = pd.DataFrame(np.atleast_2d(res.first_order).T, index=names, columns=RESULTS)
    total = pd.DataFrame(np.atleast_2d(res.total_order).T, index=names, columns=RESULTS)
    points = pd.DataFrame([{**row, **values} for rows, vals in batches
                           for row, values in zip(rows, vals)])
    return Sensitivity(first, total, points)


def reach(points: pd.DataFrame) -> pd.DataFrame:
    """Per result: the range over the evaluated readings and whether the thesis's value is
    inside it."""
    rows = []
    for r in RESULTS:
        lo, hi = float(points[r].min()), float(points[r].max())
        rows.append({"result": r, "unit": RESULT_UNITS[r], "thesis": THESIS[r],
                     "lowest": lo, "highest": hi, "reached": lo <= THESIS[r] <= hi})
    return pd.DataFrame(rows)


def residuals(values: Mapping[str, float]) -> np.ndarray:
    """The calibration's weighted residuals against the thesis (see `RESIDUAL_SCALE`)."""
    return np.array([(values[r] - THESIS[r]) / RESIDUAL_SCALE[r] for r in RESULTS])


@dataclass
class Calibration:
    point: dict[str, Any]
    values: dict[str, float]
    cost: float
    evaluations: int
    message: str


def calibrate(start: Mapping[str, Any], executor: Executor | None = None,
              factors: Sequence[Unknown] = FACTORS, max_nfev: int = 30,
              step: float = 0.02) -> Calibration:
    """Bounded least squares (`scipy.optimize.least_squares`, trust-region reflective) over
    the continuous factors, the categorical ones held at `start`'s levels, against the five
    figures together, from `start`. The Jacobian is by forward differences of `step` of each
    range (2 %, well above the noise of the figures simulated at rtol 1e-7), its columns one
    batch of readings on `executor`."""
    from scipy.optimize import least_squares

    executor = executor or SerialExecutor()
    free = [u for u in factors if u.factor.levels is None]
    lo = np.array([u.factor.low for u in free])
    hi = np.array([u.factor.high for u in free])
    count = {"batches": 0, "readings": 0}

    def point_of(z: np.ndarray) -> dict[str, Any]:
        scaled = lo + np.clip(z, 0.0, 1.0) * (hi - lo)
        return {**dict(start), **{u.factor.name: float(v) for u, v in zip(free, scaled)}}

    def batch(zs: list[np.ndarray]) -> list[np.ndarray]:
        count["batches"] += 1
        count["readings"] += len(zs)
        table = _run(f"calibration_{count['batches']}", [point_of(z) for z in zs], factors,
                     executor, None)
        return [residuals(dict(table.loc[k, list(RESULTS)])) for k in table.index]

    known: dict[bytes, np.ndarray] = {}

    def fun(z: np.ndarray) -> np.ndarray:
        key = z.tobytes()
        if key not in known:
            known[key] = batch([z])[0]
        return known[key]

    def jac(z: np.ndarray) -> np.ndarray:
        # Step inwards at an upper bound, so every reading stays inside the ranges.
        h = np.where(z + step <= 1.0, step, -step)
        base = fun(z)  # least_squares evaluates z before asking for its Jacobian
        rows = batch([z + h[k] * np.eye(z.size)[k] for k in range(z.size)])
        return np.column_stack([(r - base) / h[k] for k, r in enumerate(rows)])

    z0 = np.clip((np.array([float(start[u.factor.name]) for u in free]) - lo) / (hi - lo),
                 0.0, 1.0)
    sol = least_squares(fun, z0, jac=jac, bounds=(0.0, 1.0), max_nfev=max_nfev)
    best = point_of(sol.x)
    values = evaluate_point(None, best)
    return Calibration(best, values, float(0.5 * np.sum(residuals(values) ** 2)),
                       count["readings"], str(sol.message))


# --------------------------------------------------------------------------- report
def tables_beside_thesis(readings: Mapping[str, Mapping[str, float]]) -> pd.DataFrame:
    """The five figures of each named reading beside the thesis's."""
    frame = pd.DataFrame({"thesis": THESIS, **{k: dict(v) for k, v in readings.items()}})
    frame = frame.reindex(list(RESULTS))
    frame.index.name = "figure"
    frame.insert(0, "unit", [RESULT_UNITS[r] for r in frame.index])
    return frame


def plot_indices(sens: Sensitivity, path: Path) -> None:
    """Total Sobol index of each factor (bars) for each of the five figures (groups)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    total = sens.total_order.clip(lower=0.0)
    fig, ax = plt.subplots(figsize=(9, 4.5))
    width = 0.8 / len(total.index)
    x = np.arange(len(total.columns))
    for k, factor in enumerate(total.index):
        ax.bar(x + (k - (len(total.index) - 1) / 2) * width, total.loc[factor], width,
               label=factor)
    ax.set_xticks(x, [c.replace("_", " ") for c in total.columns])
    ax.set_ylabel("total Sobol index [1]")
    ax.set_title("Which unknown of the reconstruction moves each of Tables 10-11")
    ax.legend(fontsize=7, ncol=3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def markdown(factors: pd.DataFrame, first: pd.DataFrame, total: pd.DataFrame,
             readings: pd.DataFrame, beside: pd.DataFrame, calibration: Mapping[str, Any],
             n: int) -> str:
    """The study's report: method, factor table, indices, reach, calibrated tables."""
    def table(frame: pd.DataFrame, digits: int = 3) -> str:
        cols = list(frame.columns)
        lines = ["| " + " | ".join([frame.index.name or "", *map(str, cols)]) + " |",
                 "|" + "---|" * (len(cols) + 1)]
        for idx, row in frame.iterrows():
            cells = [f"{v:.{digits}g}" if isinstance(v, (float, np.floating)) else str(v)
                     for v in row]
            lines.append("| " + " | ".join([str(idx), *cells]) + " |")
        return "\n".join(lines)

    reached = reach(readings)
    unreached = [f"{r['result']} ({r['thesis']:.4g} {r['unit']}; the readings span "
                 f"{r['lowest']:.4g} to {r['highest']:.4g})"
                 for _, r in reached.iterrows() if not r["reached"]]
    statement = ("Every figure of the thesis lies inside the range the sampled readings span."
                 if not unreached else
                 "No reading in the factors' ranges reaches the thesis's "
                 + "; ".join(unreached) + ".")
    return "\n".join([
        "# Which readings reach Tables 10 and 11",
        "",
        f"Written by `hydrocomp reconcile --n {n}` (do not edit by hand). The work cycle, the "
        "position task, the load and parts of the loss law are reconstructions "
        "([the thesis study](thesis_study.md)). Each unknown below is a factor with a range "
        "and the passage the range rests on, or the words *the library's assumption*. A "
        f"reading is one point of the factors' space; each of the {len(readings)} readings "
        "ran the four work-cycle cases and gave Table 11's four cumulative efficiencies and "
        "Table 10's input-energy saving of the variable motor (velocity control). The "
        "indices are Sobol's, by Saltelli's estimator (`scipy.stats.sobol_indices`) on "
        f"n = {n} base samples, n (d + 2) readings; the calibration is bounded least squares "
        "(`scipy.optimize.least_squares`) over the continuous factors against both tables "
        "together, one percentage point of Table 11 weighted as 10 kJ of Table 10, started "
        "from the best sampled reading.",
        "",
        "## Factors", "", table(factors.set_index("factor")), "",
        "## Total Sobol indices", "",
        "The share of each figure's variance over the factor ranges that involves the factor. "
        "Saltelli's estimator converges as 1 / sqrt(n): at this n the indices tell the "
        "factors that dominate a figure from those that do not move it, and a value slightly "
        "below 0 or above 1 is sampling error.", "",
        table(total.rename_axis("factor"), 2), "",
        "## First-order Sobol indices", "", table(first.rename_axis("factor"), 2), "",
        "## What the readings reach", "", table(reached.set_index("result")), "",
        statement, "",
        "## Calibrated reading", "",
        f"{calibration['evaluations']} readings ({calibration['message']}); half the sum of "
        f"squared weighted residuals: {calibration['cost']:.3g}.", "",
        table(pd.DataFrame([calibration["point"]]).T.rename(columns={0: "value"})
              .rename_axis("factor")), "",
        table(beside), "",
    ])


def render(out: Path, n: int) -> str:
    """The report of a finished run in `out` (its CSV and JSON files)."""
    return markdown(pd.read_csv(out / "factors.csv"),
                    pd.read_csv(out / "sobol_first_order.csv", index_col=0),
                    pd.read_csv(out / "sobol_total_order.csv", index_col=0),
                    pd.read_csv(out / "readings.csv"),
                    pd.read_csv(out / "tables.csv", index_col=0),
                    json.loads((out / "calibration.json").read_text()), n)


def run(args: argparse.Namespace) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if not args.render_only:
        _compute(args, out)
    text = render(out, args.n)
    (out / "reconciliation.md").write_text(text)
    if args.report:
        Path(args.report).write_text(text)
    print(text)
    return 0


def _compute(args: argparse.Namespace, out: Path) -> None:
    executor = make_executor(args.executor, args.workers)
    try:
        factor_table().to_csv(out / "factors.csv", index=False)
        sens = sensitivity(args.n, executor, out / "points", seed=args.seed)
        sens.first_order.to_csv(out / "sobol_first_order.csv")
        sens.total_order.to_csv(out / "sobol_total_order.csv")
        sens.points.to_csv(out / "readings.csv", index=False)
        plot_indices(sens, out / "sobol_total_order.png")
        cost = sens.points.apply(lambda row: float(np.sum(residuals(row) ** 2)), axis=1)
        best = sens.points.loc[int(np.argmin(cost.to_numpy()))]
        start = {u.factor.name: _plain(best[u.factor.name]) for u in FACTORS}
        calibration = calibrate(start, executor, max_nfev=args.max_nfev)
        beside = tables_beside_thesis({
            "library default": evaluate_point(None, defaults()),
            "best sampled": {r: float(best[r]) for r in RESULTS},
            "calibrated": calibration.values})
        beside.to_csv(out / "tables.csv")
        (out / "calibration.json").write_text(json.dumps(
            {"point": calibration.point, "values": calibration.values,
             "cost": calibration.cost, "evaluations": calibration.evaluations,
             "message": calibration.message}, indent=2, default=float))
    finally:
        executor.close()


def _plain(value: Any) -> Any:
    return value.item() if isinstance(value, np.generic) else value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--n", type=int, default=16,
                        help="base sample size of Saltelli's estimator, a power of 2 "
                             "(n (d + 2) readings, each four simulated cycles)")
    parser.add_argument("--executor", choices=("serial", "process", "dask"),
                        default="process", help="where the readings run")
    parser.add_argument("--workers", type=int, default=2, help="worker processes")
    parser.add_argument("--seed", type=int, default=0, help="random seed of the sample")
    parser.add_argument("--max-nfev", type=int, default=30,
                        help="most residual evaluations of the calibration's least squares "
                             "(each Jacobian is one more batch of readings)")
    parser.add_argument("--out", default="reconciliation",
                        help="output folder (factor table, indices, tables, report)")
    parser.add_argument("--report", default=None,
                        help="also write the Markdown report to this file")
    parser.add_argument("--render-only", action="store_true",
                        help="only write the report again from the files of a finished run "
                             "in --out")


__all__ = ["E_OUT_READINGS", "FACTORS", "POSITION_RUN", "RESULTS", "THESIS", "Calibration",
           "Sensitivity", "Unknown", "calibrate", "cycle_of", "defaults", "evaluate_point",
           "factor_table", "phased_cycle", "reach", "residuals", "sensitivity",
           "saltelli_samples", "sobol_sensitivity", "tables_beside_thesis", "task_of"]
