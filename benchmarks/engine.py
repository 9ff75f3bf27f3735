"""The core loop against the same model compiled to C as an FMU, measured in one run.

    python benchmarks/engine.py [--quick] [--repeat 3] [--out docs/performance.md]

Two workloads of the excavator swing drive, 160 s each, output every 0.02 s:

- ``closed loop``: the swing circuit under velocity PID with the fixed motor on the held-
  targets work cycle (no inputs; the cycle's tables are inside the model);
- ``dense table``: the open-loop swing plant (fixed motor) with its pump swash fraction
  held for 0.1 s at a time (1,601 steps of a smooth cycle with noise) and a load of
  100 N m.

For rtol in 1e-6, 1e-7, 1e-8 (atol = rtol, per unit of each state's nominal value on every
route) each is run by

- ``native``: `hydrocomp.simulate` end to end (the result with its plausibility monitors),
  interpreted (CasADi's virtual machine) and compiled (``jit=True``; the integrator is
  built once per model and grid length, its compile time is printed apart);
- ``ME FMPy``: the model exported as an FMI 2.0 model-exchange FMU, run by FMPy's CVode;
- ``CS FMPy``: the model exported as an FMI 2.0 co-simulation FMU, stepped by FMPy, the
  FMU integrating on its own Rosenbrock stepper at ``cosim.tolerance`` = rtol.

Which loop won, and why. Three ways to restart only at held steps and events were measured
on these workloads: CVODES restarted at each held step, segment by segment (a multistep
method must be: its history across a jump gives a wrong error estimate, and CV_ERR_FAILURE
at rtol 1e-8, when CasADi's integrator only stops there); the same with segments of one
shape chained in one `mapaccum` call; and CasADi's Rosenbrock-Wanner integrator, a one-step
method with nothing to restart. Compiled, Rosenbrock wins: on the dense table it is several
times faster than restarted CVODES, because each restart costs CVODES a ramp of small low-
order steps, with errors alike; on the smooth closed loop it is about as fast, and at the
same rtol its global error is 25-55 times smaller (BDF's local error control lets the
global error grow over the long cycle). Interpreted, its 8 stages per step cost 3-8 times
BDF's, so `jit=False` keeps BDF (with the chained segments). A C driver of SUNDIALS over
the generated code is what the FMU routes below measure. Rosenbrock's dense output across
output times was measured too and rejected: where a law changes sharply within a step (the
make-up valve near 0 Pa) it is 100 times less exact, so every output interval ends a step.

Time is the median of `--repeat` runs; error is the largest deviation of the states,
max_t |x - x_ref| / max_t |x_ref| over the states, from `simulate` by CVODES at rtol 1e-12.
The native rows also give the method `simulate` chose (``res.stats["solver"]``), its
restarts and events. The FMU rows with events of `fmu_events.py` (imported FMUs against
FMPy) are appended when that benchmark is present. Both workloads are also run by every
route at eight tolerances from 2e-6 to 1e-8 for their errors only (`tolerance_sweep`;
skipped with `--quick` or `--no-sweep`), because at one tolerance an error is one sample.
Nothing here asserts a time: the table is written to `--out` (the README links it), so
that no figure in it is older than a run.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

import fmpy  # noqa: E402

from hydrocomp import TimeTable, compile, simulate  # noqa: E402
from hydrocomp.fmu import export_fmu  # noqa: E402
from hydrocomp.library.excavator import (  # noqa: E402
    DEFAULT_GAINS,
    SwingCase,
    initial_conditions,
    swing_circuit,
    swing_plant,
    work_cycle,
)

STOP, DT, HOLD, LOAD = 160.0, 0.02, 0.1, 100.0
TOLERANCES = (1e-6, 1e-7, 1e-8)


def median_time(fn: Callable[[], object], repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), out


def swash_table() -> tuple[np.ndarray, np.ndarray]:
    """A dense held table: 0.5 + 0.3 sin(t / 7 s) with noise, clipped to [0.05, 1]."""
    t = np.arange(0.0, STOP + HOLD / 2, HOLD)
    rng = np.random.default_rng(1)
    return t, np.clip(0.5 + 0.3 * np.sin(t / 7.0) + 0.05 * rng.standard_normal(t.size),
                      0.05, 1.0)


class Workload:
    """A model, its inputs for `simulate` and for FMPy, and its start values."""

    def __init__(self, name: str) -> None:
        self.name = name
        if name == "closed loop":
            case = SwingCase("velocity", "fixed", gains=DEFAULT_GAINS["velocity"],
                             cycle=work_cycle("held_targets"))
            self.model = swing_circuit(case).compile()
            self.initial = initial_conditions()
            self.inputs: dict = {}
            self.signal = None
        else:
            self.model = compile(swing_plant("fixed"))
            self.initial = {}
            t, swash = swash_table()
            self.inputs = {"pump.swash_fraction": TimeTable(t, swash, interpolation="hold"),
                           "load.torque_input": LOAD}
            # A held signal for FMPy: each step as two samples at the same time.
            signal = np.zeros(2 * t.size - 1, dtype=[("time", float),
                                                      ("pump.swash_fraction", float),
                                                      ("load.torque_input", float)])
            signal["time"] = np.concatenate([[t[0]], np.repeat(t[1:], 2)])
            signal["pump.swash_fraction"] = np.concatenate([np.repeat(swash[:-1], 2),
                                                            [swash[-1]]])
            signal["load.torque_input"] = LOAD
            self.signal = signal
        self.grid = np.linspace(0.0, STOP, int(round(STOP / DT)) + 1)
        self.states = self.model.state_names

    def native(self, rtol: float, **options):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return simulate(self.model, t=self.grid, inputs=self.inputs, initial=self.initial,
                            rtol=rtol, atol=rtol, **options)

    def fmpy(self, path: Path, rtol: float, kind: str):
        starts = dict(self.initial)
        if kind == "cs":
            starts["cosim.tolerance"] = rtol
        return fmpy.simulate_fmu(str(path), stop_time=STOP, solver="CVode",
                                 relative_tolerance=rtol, output_interval=DT,
                                 input=self.signal, output=self.states,
                                 start_values=starts)

    def error(self, reference, t: np.ndarray, columns: dict[str, np.ndarray]) -> float:
        return max(float(np.max(np.abs(np.interp(self.grid, t, columns[n]) - reference[n]))
                         / np.max(np.abs(reference[n]))) for n in self.states)


def run_workload(work: Workload, tolerances: tuple[float, ...], repeat: int,
                 folder: Path) -> list[dict]:
    reference = work.native(1e-12, solver="cvodes")
    # Two independent methods at rtol 1e-12 must agree far below the errors measured.
    other = work.native(1e-12, solver="rosenbrock")
    agreement = work.error(reference, other.t, {n: other[n] for n in work.states})
    print(f"{work.name}: CVODES and Rosenbrock at rtol 1e-12 agree to {agreement:.1e}")
    if agreement > 1e-7:
        raise RuntimeError(f"{work.name}: the two references differ by {agreement:.1e}")
    me = export_fmu(work.model, folder / "me.fmu", "2.0", "me", start_values=work.initial)
    cs = export_fmu(work.model, folder / "cs.fmu", "2.0", "cs", start_values=work.initial)
    rows = []
    for rtol in tolerances:
        row: dict = {"workload": work.name, "rtol": rtol, "reference": agreement}
        for label, options in (("native", {}), ("native jit", {"jit": True})):
            start = time.perf_counter()
            work.native(rtol, **options)  # the first run builds (and compiles) the integrator
            row[f"{label} first"] = time.perf_counter() - start
            seconds, res = median_time(lambda o=options, r=rtol: work.native(r, **o), repeat)
            row[label] = seconds
            row[f"{label} error"] = work.error(reference, res.t,
                                               {n: res[n] for n in work.states})
            row[f"{label} solver"] = res.stats["solver"]
            row[f"{label} restarts"] = res.stats.get("restarts", 0)
            row[f"{label} events"] = len(res.stats.get("events", []))
        for label, path, kind in (("ME FMPy", me, "me"), ("CS FMPy", cs, "cs")):
            work.fmpy(path, rtol, kind)
            seconds, out = median_time(lambda p=path, k=kind, r=rtol: work.fmpy(p, r, k), repeat)
            row[label] = seconds
            row[f"{label} error"] = work.error(reference, out["time"],
                                               {n: out[n] for n in work.states})
        rows.append(row)
        print(_line(row), flush=True)
    return rows


#: the tolerance sweep's relative tolerances: three per decade from 2e-6 to 1e-8
SWEEP_TOLERANCES = (2e-6, 1e-6, 5e-7, 2e-7, 1e-7, 5e-8, 2e-8, 1e-8)


def tolerance_sweep(work: Workload, folder: Path) -> list[dict]:
    """Every route's error at `SWEEP_TOLERANCES` (no timing): one tolerance's comparison
    is a sample of an error that is not monotonic in rtol where a law changes within a
    fraction of a step. Each row also names the worst state and the time of its worst
    error."""
    reference = work.native(1e-12, solver="cvodes")

    def worst(t: np.ndarray, columns: dict[str, np.ndarray]) -> tuple[float, str, float]:
        best = (0.0, "", 0.0)
        for n in work.states:
            dev = np.abs(np.interp(work.grid, t, columns[n]) - reference[n])
            dev = dev / np.max(np.abs(reference[n]))
            k = int(np.argmax(dev))
            if dev[k] > best[0]:
                best = (float(dev[k]), n, float(work.grid[k]))
        return best

    me = export_fmu(work.model, folder / "sweep_me.fmu", "2.0", "me", start_values=work.initial)
    cs = export_fmu(work.model, folder / "sweep_cs.fmu", "2.0", "cs", start_values=work.initial)
    rows = []
    for rtol in SWEEP_TOLERANCES:
        row: dict = {"workload": work.name, "rtol": rtol}
        for label, options in (("native", {}), ("jit", {"jit": True})):
            res = work.native(rtol, **options)
            row[label] = worst(res.t, {n: res[n] for n in work.states})
        for label, path, kind in (("ME", me, "me"), ("CS", cs, "cs")):
            out = work.fmpy(path, rtol, kind)
            row[label] = worst(out["time"], {n: out[n] for n in work.states})
        rows.append(row)
        print(f"{work.name} sweep rtol {rtol:.0e}: " + ", ".join(
            f"{k} {row[k][0]:.1e} ({row[k][1]} at {row[k][2]:.2f} s)"
            for k in ("native", "jit", "ME", "CS")), flush=True)
    return rows


def sweep_table(rows: list[dict]) -> list[str]:
    """`tolerance_sweep` as Markdown: each route's error, and the worst over the sweep."""
    routes = ("native", "jit", "ME", "CS")
    lines = ["", "## Error across tolerances", "",
             "The same error at eight tolerances from 2e-6 to 1e-8, on the same grid and "
             "reference (no timing); the largest of each column, with the state and the time "
             "where it occurs, in the last row. A route whose step crosses a steep part of a "
             "law (the hose pressure passing 0 Pa, where the make-up valve opens over "
             "0.01 MPa: about a millisecond at the dense table's rates) with an error "
             "estimate that misses it leaves an error far above the rest of its column, at a "
             "tolerance no neighbour predicts. The geometric mean over the eight tolerances "
             "is the column's typical error, which one spike does not decide.", "",
             "| workload | rtol | native | jit | ME FMPy | CS FMPy |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['workload']} | {r['rtol']:.0e} | "
                     + " | ".join(f"{r[k][0]:.1e}" for k in routes) + " |")
    for name in dict.fromkeys(r["workload"] for r in rows):
        mine = [r for r in rows if r["workload"] == name]
        cells = []
        for k in routes:
            top = max(mine, key=lambda r, k=k: r[k][0])
            cells.append(f"{top[k][0]:.1e} (rtol {top['rtol']:.0e}, {top[k][1]} at "
                         f"{top[k][2]:.2f} s)")
        lines.append(f"| {name} | largest | " + " | ".join(cells) + " |")
    for name in dict.fromkeys(r["workload"] for r in rows):
        mine = [r for r in rows if r["workload"] == name]
        means = [float(np.exp(np.mean([np.log(r[k][0]) for r in mine]))) for k in routes]
        lines.append(f"| {name} | geometric mean | "
                     + " | ".join(f"{m:.1e}" for m in means) + " |")
    return lines + [""]


def _line(row: dict) -> str:
    best = min(row["ME FMPy"], row["CS FMPy"])
    return (f"{row['workload']:11} rtol {row['rtol']:.0e}: "
            f"native {row['native']:.3f} s ({row['native error']:.1e}, "
            f"{row['native solver']}, {row['native restarts']} restarts), "
            f"jit {row['native jit']:.3f} s ({row['native jit error']:.1e}, "
            f"{row['native jit solver']}), ME {row['ME FMPy']:.3f} s "
            f"({row['ME FMPy error']:.1e}), CS {row['CS FMPy']:.3f} s "
            f"({row['CS FMPy error']:.1e}); jit / faster FMU {row['native jit'] / best:.2f}")


def machine() -> str:
    """When and where the figures were measured."""
    import datetime
    import os
    import platform

    import casadi

    return (f"{datetime.date.today().isoformat()}, {platform.processor() or platform.machine()}"
            f" with {os.cpu_count()} cores, Python {platform.python_version()}, casadi "
            f"{casadi.__version__}, fmpy {fmpy.__version__}")


def table(rows: list[dict], extra: list[str], repeat: int) -> str:
    lines = [
        "# Performance",
        "",
        f"Written by `python benchmarks/engine.py` (do not edit by hand) on {machine()}; "
        f"one process, median of {repeat} runs. Time in seconds; error = max over the states of "
        "max_t |x - x_ref| / max_t |x_ref|, x_ref from `simulate` by CVODES at rtol 1e-12; "
        "atol = rtol per nominal value on every route. Native: `hydrocomp.simulate` end to "
        "end, result and plausibility monitors included; *jit* compiled to C, its one-off "
        "compile time apart. ME: the exported FMI 2.0 model-exchange FMU in FMPy (CVode); "
        "CS: the exported FMI 2.0 co-simulation FMU on its own Rosenbrock stepper, in FMPy. "
        "The reference is checked against Rosenbrock at rtol 1e-12 (agreement: "
        + ", ".join(sorted({f"{r['workload']} {r['reference']:.0e}" for r in rows}))
        + ").",
        "",
        "| workload | rtol | native [s] | error | jit [s] | error | method, restarts | "
        "jit compile [s] | ME FMPy [s] | error | CS FMPy [s] | error | jit / faster FMU |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        best = min(r["ME FMPy"], r["CS FMPy"])
        lines.append(
            f"| {r['workload']} | {r['rtol']:.0e} | {r['native']:.3f} | "
            f"{r['native error']:.1e} | {r['native jit']:.3f} | {r['native jit error']:.1e} | "
            f"{r['native jit solver']}, {r['native jit restarts']} | "
            f"{r['native jit first'] - r['native jit']:.2f} | {r['ME FMPy']:.3f} | "
            f"{r['ME FMPy error']:.1e} | {r['CS FMPy']:.3f} | {r['CS FMPy error']:.1e} | "
            f"{r['native jit'] / best:.2f} |")
    return "\n".join(lines + [""] + extra) + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="rtol 1e-6 only, one repeat")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--out", default=None, help="write the Markdown table here")
    parser.add_argument("--no-sweep", action="store_true",
                        help="skip the error sweep over eight tolerances")
    args = parser.parse_args(argv)
    tolerances = TOLERANCES[:1] if args.quick else TOLERANCES
    repeat = 1 if args.quick else args.repeat
    rows: list[dict] = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("closed loop", "dense table"):
            folder = Path(tmp) / name.replace(" ", "_")
            folder.mkdir()
            rows += run_workload(Workload(name), tolerances, repeat, folder)
        sweep: list[dict] = []
        if not (args.quick or args.no_sweep):
            for name in ("closed loop", "dense table"):
                sweep += tolerance_sweep(Workload(name), Path(tmp))
    extra: list[str] = sweep_table(sweep) if sweep else []
    try:
        import fmu_events
    except ImportError:
        fmu_events = None
    if fmu_events is not None and hasattr(fmu_events, "markdown"):
        extra += fmu_events.markdown(quick=args.quick)
    text = table(rows, extra, repeat)
    print(text)
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(text)


if __name__ == "__main__":
    main()
