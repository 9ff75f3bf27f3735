"""Imported model-exchange FMUs with events: hydrocomp's event loop against FMPy's own
simulation of the same FMU.

    python benchmarks/fmu_events.py [--quick] [--markdown]

The FMUs:

- the suite's test FMUs (tests/fmu/testfmus): Van der Pol (mu = 1, 5 s) and the bouncing
  ball (h0 = 1 m, e = 0.7, 2 s), built for FMI 2.0 and 3.0 as FMUs that ask for
  completedIntegratorStep (FMI 2.0 without ``completedIntegratorStepNotNeeded``, whose
  default is false; FMI 3.0 with ``needsCompletedIntegratorStep``), so that both take
  hydrocomp's event route (`hydrocomp.events`): Van der Pol for its step events only, the
  ball for its state events too;
- the excavator swing plant (`hydrocomp.library.excavator.swing_plant("fixed")`, 3 states)
  exported by `hydrocomp.fmu.export_fmu` as a model-exchange FMU for FMI 2.0 and 3.0, with
  the pump's swash fraction at 0.8 and a load torque of 500 N m as inputs for 10 s: once
  made to ask for completedIntegratorStep the same way (the event route), once as exported
  (no events: `simulate`'s ordinary route).

Each is imported with ``FMUComponent`` into a `System` (once) and simulated by
``hydrocomp.simulate`` (CVODES), and by ``fmpy.simulate_fmu`` (CVode), on the same output
grid (10 ms) at rtol 1e-6 and 1e-8. FMPy scales its absolute tolerance by the states'
nominal values itself; hydrocomp's atol is per nominal value too: 1e-2 rtol for the test
FMUs, rtol for the swing plant (the same absolute tolerance as FMPy's).

Printed per case: the wall times (median of the repetitions, the two taken alternately, at
least 7 and as many as make 1 s of each, at most 60; FMPy's includes loading its
FMU, hydrocomp's compiling the system's model), their ratio, and the errors:

- Van der Pol: the largest state error on the grid against scipy's DOP853 at rtol 1e-13 on
  the same equations, written here;
- ball: the largest bounce-time error [s] against the analytic bounce times
  (t1 = sqrt(2 h0 / g), t_{k+1} = t_k + 2 e^k sqrt(2 g h0) / g), FMPy's bounces read from
  its recorded events;
- swing plant: the largest relative state error, max_t |x - x_ref| / max_t |x_ref| over the
  states, x_ref from `simulate` of the native model by CVODES at rtol 1e-12.

Target: hydrocomp within 1.5x of FMPy with an error no larger than FMPy's. `rows(quick)`
returns the figures for another benchmark to print, `markdown(quick)` them as a Markdown
section (benchmarks/engine.py appends it to docs/performance.md). No assertion: a
measurement.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import fmpy  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

from hydrocomp import System, compile, simulate  # noqa: E402
from hydrocomp.fmu import FMUComponent, export_fmu  # noqa: E402
from hydrocomp.library.excavator import swing_plant  # noqa: E402
from tests.fmu.testfmus import MODELS, build, needing_completed_step  # noqa: E402

#: (stop time [s], output interval [s]) per model
RUNS = {"vanderpol": (5.0, 0.01), "ball": (2.0, 0.01), "swing": (10.0, 0.01)}
G, E, H0 = 9.81, 0.7, 1.0
#: the swing plant's inputs [SI units], by their names in the exported FMU
SWING_INPUTS = {"pump.swash_fraction": 0.8, "load.torque_input": 500.0}
#: how each model is named in the table, and what its error is
LABELS = {"vanderpol": ("Van der Pol", "state"), "ball": ("bouncing ball", "bounce time [s]"),
          "swing": ("swing plant", "relative state")}


def bounce_times(t_end: float) -> np.ndarray:
    """The analytic bounce times before `t_end` [s]."""
    v1 = math.sqrt(2 * G * H0)
    times = [math.sqrt(2 * H0 / G)]
    while True:
        k = len(times)
        nxt = times[-1] + 2 * E**k * v1 / G
        if nxt >= t_end:
            return np.array(times)
        times.append(nxt)


def vanderpol_reference(t: np.ndarray) -> np.ndarray:
    """(x0, x1) on `t` by DOP853 at rtol 1e-13: der(x0) = x1, der(x1) = (1 - x0^2) x1 - x0."""
    sol = solve_ivp(lambda _, x: [x[1], (1 - x[0] ** 2) * x[1] - x[0]], (t[0], t[-1]),
                    [2.0, 0.0], method="DOP853", t_eval=t, rtol=1e-13, atol=1e-15)
    return sol.y


def _bounces_of(events: list[tuple[float, str]]) -> np.ndarray:
    """hydrocomp's bounces: its falling crossings (a rising one follows each at once)."""
    out: list[float] = []
    for t, kind in events:
        if kind == "state" and (not out or t - out[-1] > 1e-3):
            out.append(t)
    return np.array(out)


def _fmpy_bounces(res: Any) -> np.ndarray:
    """FMPy's bounces: the recorded event instants where the speed turns upwards."""
    t, v = res["time"], res["v"]
    same = np.flatnonzero((np.diff(t) == 0) & (v[:-1] < 0) & (v[1:] > 0))
    return t[same]


def _error(name: str, t: np.ndarray, states: dict[str, np.ndarray],
           bounces: np.ndarray) -> float:
    if name == "vanderpol":
        ref = vanderpol_reference(t)
        return float(max(np.max(np.abs(states["x0"] - ref[0])),
                         np.max(np.abs(states["x1"] - ref[1]))))
    expected = bounce_times(t[-1])
    if bounces.size != expected.size:
        return math.inf
    return float(np.max(np.abs(bounces - expected)))


#: Each side runs at least this long in all [s]: a run of some 30 ms timed 7 times is at
#: the mercy of a scheduler's hiccup, which then decides a ratio.
MIN_SECONDS = 1.0
#: ... but at most this many times.
MAX_REPEAT = 60


def _paired_times(ours: Any, theirs: Any, repeat: int, min_seconds: float
                  ) -> tuple[float, Any, float, Any]:
    """Median wall times [s] of `ours` and `theirs` run alternately (so that a slow spell of
    the machine falls on both), at least `repeat` times each and until each has run
    `min_seconds` in all (at most `MAX_REPEAT` times); with the last result of each."""
    times: tuple[list[float], list[float]] = ([], [])
    results: list[Any] = [None, None]
    while (len(times[0]) < repeat or min(sum(times[0]), sum(times[1])) < min_seconds) \
            and len(times[0]) < MAX_REPEAT:
        for k, run in enumerate((ours, theirs)):
            start = time.perf_counter()
            results[k] = run()
            times[k].append(time.perf_counter() - start)
    return (statistics.median(times[0]), results[0], statistics.median(times[1]),
            results[1])


def _row(name: str, version: str, path: Path, system: System, rtol: float,
         repeat: int, min_seconds: float) -> dict[str, Any]:
    t_end, dt = RUNS[name]

    def ours() -> Any:
        return simulate(system, t_end, dt=dt, rtol=rtol, atol=1e-2 * rtol)

    def theirs() -> Any:
        return fmpy.simulate_fmu(str(path), stop_time=t_end, output_interval=dt,
                                 fmi_type="ModelExchange", relative_tolerance=rtol,
                                 record_events=name == "ball")

    ours()  # the first run builds the integrators
    t_ours, res, t_theirs, ref = _paired_times(ours, theirs, repeat, min_seconds)
    grid = res.t
    if name == "vanderpol":
        fmpy_t = ref["time"]
        keep = np.concatenate([[True], np.diff(fmpy_t) > 0])  # an event is recorded twice
        mine = _error(name, grid, {n: res[f"f.{n}"] for n in ("x0", "x1")}, np.zeros(0))
        other = _error(name, grid, {n: np.interp(grid, fmpy_t[keep], ref[n][keep])
                                    for n in ("x0", "x1")}, np.zeros(0))
    else:
        mine = _error(name, grid, {}, _bounces_of(res.stats["events"]))
        other = _error(name, grid, {}, _fmpy_bounces(ref))
    return {"model": name, "fmi": version, "rtol": rtol, "hydrocomp_s": t_ours,
            "fmpy_s": t_theirs, "ratio": t_ours / t_theirs,
            "error": "state" if name == "vanderpol" else "bounce time [s]",
            "hydrocomp_error": mine, "fmpy_error": other,
            "events": len(res.stats["events"]), "segments": res.stats["segments"]}


class SwingCase:
    """The swing plant: the native model, its reference trajectory, and its exported FMUs
    (as exported, and asking for completedIntegratorStep) for one FMI version."""

    def __init__(self) -> None:
        self.model = compile(swing_plant("fixed"))
        self.states = list(self.model.state_names)
        t_end, dt = RUNS["swing"]
        self.reference = simulate(self.model, t_end, dt=dt, inputs=SWING_INPUTS, rtol=1e-12,
                                  atol=1e-12, solver="cvodes")

    def fmus(self, version: str, folder: Path) -> dict[str, Path]:
        path = export_fmu(self.model, folder / f"swing_plant_{version[0]}.fmu", version, "me")
        names = {v.name for v in fmpy.read_model_description(str(path)).modelVariables
                 if v.causality == "input"}
        if names != set(SWING_INPUTS):
            raise RuntimeError(f"the exported swing plant's inputs are {sorted(names)}, "
                               f"expected {sorted(SWING_INPUTS)}")
        return {"completedIntegratorStep": needing_completed_step(path), "as exported": path}

    def error(self, t: np.ndarray, columns: dict[str, np.ndarray]) -> float:
        """max over the states of max_t |x - x_ref| / max_t |x_ref| on the reference grid."""
        return relative_error(self.reference, self.states, t, columns)


def relative_error(ref: Any, states: list[str], t: np.ndarray,
                   columns: dict[str, np.ndarray]) -> float:
    """max over `states` of max_t |x - x_ref| / max_t |x_ref| on the reference's grid."""
    return max(float(np.max(np.abs(np.interp(ref.t, t, columns[n]) - ref[n]))
                     / np.max(np.abs(ref[n]))) for n in states)


def _swing_row(case: SwingCase, variant: str, version: str, path: Path, rtol: float,
               repeat: int, min_seconds: float) -> dict[str, Any]:
    t_end, dt = RUNS["swing"]
    system = System("s")
    component = system.add(FMUComponent("f", path))
    inputs = {f"f.{n}": v for n, v in SWING_INPUTS.items()}
    signal = np.array([(0.0, *SWING_INPUTS.values()), (t_end, *SWING_INPUTS.values())],
                      dtype=[("time", float)] + [(n, float) for n in SWING_INPUTS])

    def ours() -> Any:
        return simulate(system, t_end, dt=dt, rtol=rtol, atol=rtol, inputs=inputs)

    def theirs() -> Any:
        return fmpy.simulate_fmu(str(path), stop_time=t_end, output_interval=dt,
                                 fmi_type="ModelExchange", relative_tolerance=rtol,
                                 input=signal, output=case.states)

    try:
        ours()  # the first run builds the integrators
        t_ours, res, t_theirs, ref = _paired_times(ours, theirs, repeat, min_seconds)
    finally:
        component.close()
    return {"model": "swing", "variant": variant, "fmi": version, "rtol": rtol,
            "hydrocomp_s": t_ours, "fmpy_s": t_theirs, "ratio": t_ours / t_theirs,
            "error": LABELS["swing"][1],
            "hydrocomp_error": case.error(res.t, {n: res[f"f.{n}"] for n in case.states}),
            "fmpy_error": case.error(ref["time"], {n: ref[n] for n in case.states}),
            "events": len(res.stats.get("events", [])),
            "segments": res.stats.get("segments", 0)}


def rows(quick: bool = False) -> list[dict[str, Any]]:
    """One row per model (and variant), FMI version and rtol: times [s], their ratio and
    the errors (Van der Pol: largest state error; ball: largest bounce-time error [s]; swing
    plant: largest relative state error), the events and the integrator calls (segments,
    0 off the event route) of hydrocomp's run."""
    # --quick (the README's command as the tests run it): a look, not a measurement.
    repeat, min_seconds = (3, 0.0) if quick else (7, MIN_SECONDS)
    out = []
    with tempfile.TemporaryDirectory() as folder:
        for name in ("vanderpol", "ball"):
            for version in ("2.0", "3.0"):
                path = needing_completed_step(build(MODELS[name], version, Path(folder)))
                system = System("s")
                component = system.add(FMUComponent("f", path))
                for rtol in (1e-6, 1e-8):
                    out.append({**_row(name, version, path, system, rtol, repeat, min_seconds),
                                "variant": "completedIntegratorStep"})
                component.close()
        case = SwingCase()
        for version in ("2.0", "3.0"):
            for variant, path in case.fmus(version, Path(folder)).items():
                for rtol in (1e-6, 1e-8):
                    out.append(_swing_row(case, variant, version, path, rtol, repeat,
                                               min_seconds))
    return out


SWEEP_DT = (0.005, 0.008, 0.01, 0.0125, 0.02)
SWEEP_RTOL = (1e-6, 5e-7, 2e-7, 1e-7, 5e-8, 2e-8, 1e-8, 5e-9, 2e-9, 1e-9)


def swing_sweep() -> list[dict[str, Any]]:
    """The imported swing plant (FMI 2.0, as exported) against FMPy across output intervals
    and tolerances: the errors only, so that one tolerance's comparison is not read off a
    single grid. Each reference is native CVODES at rtol 1e-12 on the same grid."""
    case = SwingCase()
    t_end = RUNS["swing"][0]
    out = []
    with tempfile.TemporaryDirectory() as folder:
        path = case.fmus("2.0", Path(folder))["as exported"]
        system = System("s")
        component = system.add(FMUComponent("f", path))
        inputs = {f"f.{n}": v for n, v in SWING_INPUTS.items()}
        signal = np.array([(0.0, *SWING_INPUTS.values()), (t_end, *SWING_INPUTS.values())],
                          dtype=[("time", float)] + [(n, float) for n in SWING_INPUTS])
        try:
            for dt in SWEEP_DT:
                ref = simulate(case.model, t_end, dt=dt, inputs=SWING_INPUTS, rtol=1e-12,
                               atol=1e-12, solver="cvodes")

                for rtol in SWEEP_RTOL:
                    res = simulate(system, t_end, dt=dt, rtol=rtol, atol=rtol, inputs=inputs)
                    theirs = fmpy.simulate_fmu(str(path), stop_time=t_end, output_interval=dt,
                                               fmi_type="ModelExchange",
                                               relative_tolerance=rtol, input=signal,
                                               output=case.states)
                    out.append({"dt": dt, "rtol": rtol,
                                "hydrocomp_error": relative_error(
                                    ref, case.states, res.t,
                                    {n: res[f"f.{n}"] for n in case.states}),
                                "fmpy_error": relative_error(
                                    ref, case.states, theirs["time"],
                                    {n: theirs[n] for n in case.states})})
        finally:
            component.close()
    return out


def sweep_markdown() -> list[str]:
    """`swing_sweep` as a Markdown table: per rtol, the error ratio on each output grid."""
    rows = swing_sweep()
    lines = ["", "The imported swing plant (FMI 2.0, as exported) on five output grids and ten "
             "tolerances: error of hydrocomp over error of FMPy (below 1: hydrocomp the more "
             "exact), same references as above, and the geometric mean of each column.", "",
             "| rtol | " + " | ".join(f"dt {dt:g} s" for dt in SWEEP_DT) + " |",
             "|---|" + "---|" * len(SWEEP_DT)]
    for rtol in SWEEP_RTOL:
        cells = [r["hydrocomp_error"] / r["fmpy_error"] for dt in SWEEP_DT for r in rows
                 if r["dt"] == dt and r["rtol"] == rtol]
        lines.append(f"| {rtol:.0e} | " + " | ".join(f"{c:.2f}" for c in cells) + " |")
    # One tolerance is one sample of an error that is not monotonic in rtol; the geometric
    # mean over the sweep weighs a factor of 3 either way alike.
    means = [float(np.exp(np.mean([np.log(r["hydrocomp_error"] / r["fmpy_error"])
                                   for r in rows if r["dt"] == dt]))) for dt in SWEEP_DT]
    lines.append("| geometric mean | " + " | ".join(f"{c:.2f}" for c in means) + " |")
    return lines


def markdown(quick: bool = False) -> list[str]:
    """The figures of `rows` as a Markdown section: a heading, what is measured, a table."""
    lines = [
        "## Imported FMUs against FMPy",
        "",
        "Wall time of `hydrocomp.simulate` of a model-exchange FMU imported with "
        "`FMUComponent` (CVODES; FMUs with events, or asking for completedIntegratorStep, "
        "through the event loop of `hydrocomp.events`) against `fmpy.simulate_fmu` (CVode) "
        "on the same FMU, output every 10 ms, median of "
        + ("3 runs taken alternately (--quick), " if quick else
           "at least 7 runs taken alternately, and of as many as make 1 s of each (at most "
           "60), ")
        + "FMPy's including loading its FMU and hydrocomp's "
        "compiling the system; the suite's Van der Pol (5 s) and bouncing-ball (2 s) test "
        "FMUs made to ask for completedIntegratorStep, and the swing plant exported by "
        "`export_fmu` (inputs 0.8 and 500 N m, 10 s) asking for it or as exported. Error: "
        "Van der Pol the largest state error against DOP853 at rtol 1e-13, the ball the "
        "largest bounce-time error [s] against the analytic bounce times, the swing plant "
        "max over the states of max_t |x - x_ref| / max_t |x_ref|, x_ref from `simulate` "
        "of the native model by CVODES at rtol 1e-12.",
        "",
        "| model | FMI | rtol | hydrocomp [s] | FMPy [s] | ratio | error hydrocomp "
        "| error FMPy |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows(quick):
        name = LABELS[r["model"]][0]
        if r["model"] == "swing":
            name += f" ({r['variant']})"
        lines.append(f"| {name} | {r['fmi']} | {r['rtol']:.0e} | {r['hydrocomp_s']:.4f} | "
                     f"{r['fmpy_s']:.4f} | {r['ratio']:.2f} | {r['hydrocomp_error']:.1e} | "
                     f"{r['fmpy_error']:.1e} |")
    return lines + sweep_markdown()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    parser.add_argument("--markdown", action="store_true",
                        help="print the Markdown section of benchmarks/engine.py instead")
    args = parser.parse_args()
    if args.markdown:
        print("\n".join(markdown(args.quick)))
        return
    print(f"{'model':34s} {'FMI':4s} {'rtol':6s} {'hydrocomp':>10s} {'FMPy':>8s} "
          f"{'ratio':>6s} {'error':16s} {'hydrocomp':>10s} {'FMPy':>10s} {'events':>6s} "
          f"{'segments':>8s}")
    for row in rows(args.quick):
        name = f"{row['model']} ({row['variant']})"
        print(f"{name:34s} {row['fmi']:4s} {row['rtol']:<6.0e} "
              f"{row['hydrocomp_s']:9.4f}s {row['fmpy_s']:7.4f}s {row['ratio']:6.2f} "
              f"{row['error']:16s} {row['hydrocomp_error']:10.2e} {row['fmpy_error']:10.2e} "
              f"{row['events']:6d} {row['segments']:8d}")


if __name__ == "__main__":
    main()
