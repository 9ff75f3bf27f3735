"""hydrocomp against the alternatives a user would pick, measured in one run.

    python benchmarks/run.py [--quick] [--out benchmarks/results.md]

1. Work cycle: the swing circuit under velocity PID over 160 s by hydrocomp's native route
   (CasADi + CVODES, with and without JIT-compiled functions), by scipy's solve_ivp (BDF and
   LSODA) on a hand-written NumPy right-hand side (`swing_numpy.py`, checked against the
   native route first), and by the exported model-exchange FMU in FMPy (CVode).
2. Optimal-displacement table: the NLP route against the thesis-style sweep (when the
   optimization module is installed).
3. Scaling: a line of N hose segments between pump and motor, and N motors on one hose:
   time to flatten and build, time to simulate 1 s, and the fitted exponent of each.
4. FMU export and compile time.

Every figure is the median of several repetitions; ratios compare runs of the same model at
the same tolerances in the same process. Nothing here asserts a time.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from swing_numpy import NOMINAL, STATES, SwingVelocityFixed  # noqa: E402

from hydrocomp import System, simulate  # noqa: E402
from hydrocomp.components import (  # noqa: E402
    FixedDisplacementMotor,
    Hose,
    Inertia,
    LaminarLeakage,
    SpeedSource,
    Tank,
    TorqueSource,
    VariableDisplacementPump,
)
from hydrocomp.library.excavator import (  # noqa: E402
    DEFAULT_GAINS,
    SwingCase,
    initial_conditions,
    swing_circuit,
    work_cycle,
)

RTOL, ATOL = 1e-6, 1e-6  # relative, and absolute per unit of each state's nominal value
T_END, DT = 160.0, 0.02


def median_time(fn: Callable[[], object], repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def max_rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


# ------------------------------------------------------------------------- 1. work cycle
def scipy_cycle(method: str, grid: np.ndarray, rtol: float, atol: float):
    from scipy.integrate import solve_ivp

    f = SwingVelocityFixed()
    # Restart at the cycle's breakpoints, as hydrocomp does, so both see the same problem.
    bps = np.unique(np.concatenate([f.cycle.speed.times, f.cycle.load_torque.times]))
    edges = np.unique(np.concatenate([[grid[0]], bps[(bps > grid[0]) & (bps < grid[-1])],
                                      [grid[-1]]]))
    y = f.initial_state()
    ts, ys = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        sol = solve_ivp(f, (a, b), y, method=method, t_eval=grid[(grid >= a) & (grid <= b)],
                        rtol=rtol, atol=atol * NOMINAL)
        if not sol.success:
            raise RuntimeError(f"solve_ivp {method} failed at t = {sol.t[-1]}: {sol.message}")
        y = sol.y[:, -1]
        ts.append(sol.t)
        ys.append(sol.y)
    t = np.concatenate(ts)
    Y = np.hstack(ys)
    _, keep = np.unique(t, return_index=True)
    return t[keep], Y[:, keep], f.n_rhs


def work_cycle_benchmark(repeat: int, rows: list[str]) -> dict:
    grid = np.linspace(0.0, T_END, int(T_END / DT) + 1)
    # The workload `swing_numpy.py` mirrors: held-targets cycle, tuned PI gains.
    model = swing_circuit(SwingCase("velocity", "fixed", gains=DEFAULT_GAINS["velocity"],
                                    cycle=work_cycle("held_targets"))).compile()
    init = initial_conditions()

    # Honesty first: at tight tolerances the baseline and the native route agree.
    ref = simulate(model, t=grid, initial=init, rtol=1e-10, atol=1e-10)
    _, Yb, _ = scipy_cycle("BDF", grid, 1e-10, 1e-10)
    agreement = {n: max_rel(Yb[k], ref[n]) for k, n in enumerate(STATES[:2])}
    if max(agreement.values()) > 1e-4:
        raise RuntimeError(f"the NumPy baseline does not match the model: {agreement}")

    native = lambda jit=False: simulate(model, t=grid, initial=init, rtol=RTOL, atol=ATOL,  # noqa: E731
                                        jit=jit)
    native()  # build (and cache) the integrator: the first call includes its construction
    t_native, res = median_time(native, repeat)
    nfev = int(res.stats.get("nfevals", 0))
    out = {"native": (t_native, nfev)}
    # The states are returned at once; every other variable on first access. Time that too,
    # so that the comparison covers a result with all ~200 named trajectories.
    t_all, _ = median_time(lambda: native().values, repeat)
    out["native_all_variables"] = (t_all, nfev)
    try:
        native(True)
        t_jit, _ = median_time(lambda: native(True), repeat)
        out["native_jit"] = (t_jit, nfev)
    except Exception as exc:  # noqa: BLE001 - a missing compiler only skips the variant
        print(f"  JIT variant skipped: {exc}")
    for method in ("BDF", "LSODA"):
        t_m, (_, Y, n_rhs) = median_time(lambda m=method: scipy_cycle(m, grid, RTOL, ATOL),
                                         max(1, repeat // 2))
        out[f"scipy_{method}"] = (t_m, n_rhs)
        out[f"scipy_{method}_deviation"] = max_rel(Y[0], res["hose.p"])
    fmu_time = fmu_cycle(model, grid, init, repeat, res, ref)
    if fmu_time is not None:
        out["fmu_me_fmpy"] = fmu_time[:2]
        out["fmu_deviation"] = fmu_time[2]
        agreement["FMU hose.p"] = fmu_time[3]

    rows.append("## 1. Work cycle: swing circuit, velocity PID, fixed motor, 160 s\n")
    rows.append(f"Tolerances rtol = {RTOL:g}, atol = {ATOL:g} x nominal; output every {DT} s. "
                "Baselines checked against the native route at rtol = 1e-10 on both sides: "
                "max relative deviation (NumPy RHS) "
                + ", ".join(f"{k} {v:.1e}" for k, v in agreement.items()) + ".\n")
    rows.append("| route | wall time [s] | RHS evaluations | real-time factor | vs native |")
    rows.append("|---|---|---|---|---|")
    for key in ("native", "native_all_variables", "native_jit", "scipy_BDF", "scipy_LSODA",
                "fmu_me_fmpy"):
        if key in out:
            t, n = out[key]
            rows.append(f"| {key} | {t:.3f} | {n} | {T_END / t:.0f} | {t / t_native:.2f} |")
    deviations = ", ".join(f"{k.removesuffix('_deviation')} {v:.1e}" for k, v in out.items()
                           if k.endswith("_deviation"))
    rows.append(f"\nMax relative deviation of the hose pressure from the native route at "
                f"these tolerances: {deviations}.\n")
    return out


def fmu_cycle(model, grid, init, repeat, res, ref):
    """Median time of the exported ME FMU in FMPy (CVode) at the benchmark tolerance; the
    FMU is first checked against the native route at rtol = 1e-10 on both sides."""
    try:
        from fmpy import simulate_fmu

        from hydrocomp.fmu import export_fmu
    except ImportError as exc:
        print(f"  FMU route skipped: {exc}")
        return None
    with tempfile.TemporaryDirectory() as tmp:
        path = export_fmu(model, Path(tmp) / "swing.fmu", "2.0", "me", start_values=init)

        def run(rtol: float):
            return simulate_fmu(str(path), stop_time=T_END, solver="CVode",
                                relative_tolerance=rtol, output_interval=DT,
                                output=["hose.p", "inertia.w"])

        tight = run(1e-10)
        agreement = max_rel(np.interp(grid, tight["time"], tight["hose.p"]), ref["hose.p"])
        if agreement > 1e-4:
            raise RuntimeError(f"the FMU deviates from the native route by {agreement}")
        run(RTOL)
        t, out = median_time(lambda: run(RTOL), repeat)
        deviation = max_rel(np.interp(grid, out["time"], out["hose.p"]), res["hose.p"])
    return t, -1, deviation, agreement


# --------------------------------------------------------------------------- 3. scaling
def line_of_segments(n: int) -> System:
    """Pump -> n hose segments joined by laminar resistances -> motor with inertia."""
    s = System(f"line{n}")
    s.add(SpeedSource("prime_mover"), VariableDisplacementPump("pump"), Tank("tank"),
          FixedDisplacementMotor("motor"), Inertia("shaft", J=7.2579),
          TorqueSource("load", torque=50.0))
    s.connect(s.prime_mover.flange, s.pump.flange)
    s.connect(s.motor.flange, s.shaft.flange_a)
    s.connect(s.shaft.flange_b, s.load.flange)
    s.connect(s.tank.port, s.pump.port_a, s.motor.port_b)
    previous = s.pump.port_b
    for k in range(n):
        seg = s.add(Hose(f"segment{k}", length=2.7432 / n))
        s.connect(previous, seg.port_a)
        if k < n - 1:
            res = s.add(LaminarLeakage(f"resistance{k}", K=1e-8 * n))
            s.connect(seg.port_b, res.port_a)
            previous = res.port_b
        else:
            s.connect(seg.port_b, s.motor.port_a)
    return s


def parallel_motors(n: int) -> System:
    """Pump -> one hose -> n motors, each with its inertia and load."""
    s = System(f"motors{n}")
    s.add(SpeedSource("prime_mover"), VariableDisplacementPump("pump"), Tank("tank"),
          Hose("hose"))
    s.connect(s.prime_mover.flange, s.pump.flange)
    s.connect(s.pump.port_b, s.hose.port_a)
    tank_ports = [s.tank.port, s.pump.port_a]
    for k in range(n):
        m = s.add(FixedDisplacementMotor(f"motor{k}", displacement=2.2e-5 / n))
        j = s.add(Inertia(f"shaft{k}", J=7.2579 / n))
        ld = s.add(TorqueSource(f"load{k}", torque=50.0 / n))
        s.connect(s.hose.port_b if k == 0 else s.motor0.port_a, m.port_a)
        tank_ports.append(m.port_b)
        s.connect(m.flange, j.flange_a)
        s.connect(j.flange_b, ld.flange)
    s.connect(*tank_ports)
    return s


def scaling_benchmark(sizes: dict[str, list[int]], rows: list[str]) -> dict:
    out: dict[str, list[tuple[int, float, float, int]]] = {}
    for label, factory in (("line", line_of_segments), ("motors", parallel_motors)):
        results = []
        for n in sizes[label]:
            system = factory(n)
            t0 = time.perf_counter()
            model = system.compile()
            _ = model.dae_function
            t_build = time.perf_counter() - t0
            init = {name: 10e6 for name in model.state_names if name.endswith(".p")}
            inputs = {"pump.swash_fraction": 0.5}
            simulate(model, 1.0, dt=0.01, initial=init, inputs=inputs)
            t_sim, _ = median_time(lambda m=model, i=init, u=inputs: simulate(
                m, 1.0, dt=0.01, initial=i, inputs=u), 3)
            results.append((n, t_build, t_sim, model.nx))
        out[label] = results
    rows.append("## 3. Scaling\n")
    rows.append("| system | N | states | flatten + build [s] | simulate 1 s [s] |")
    rows.append("|---|---|---|---|---|")
    for label, results in out.items():
        for n, tb, ts, nx in results:
            rows.append(f"| {label} | {n} | {nx} | {tb:.3f} | {ts:.3f} |")
    for label, results in out.items():
        ns = np.array([r[0] for r in results], dtype=float)
        if ns.size >= 2:
            build_exp = np.polyfit(np.log(ns), np.log([r[1] for r in results]), 1)[0]
            sim_exp = np.polyfit(np.log(ns), np.log([r[2] for r in results]), 1)[0]
            rows.append(f"\n{label}: flatten + build grows as N^{build_exp:.2f}, simulation "
                        f"as N^{sim_exp:.2f} (least-squares fit in log-log).")
    rows.append("")
    return out


# ----------------------------------------------------------------- 2. and 4. the others
def table_benchmark(rows: list[str], quick: bool) -> None:
    try:
        from displacement_table import compare  # type: ignore[import-not-found]
    except ImportError as exc:
        rows.append(f"## 2. Optimal-displacement table\n\nskipped: {exc}\n")
        return
    from hydrocomp.design.lookup import TABLE_3_SPEED_RATIOS, TABLE_3_TORQUES
    from hydrocomp.design.transmission import SteadyTransmission

    result = compare(quick=quick)
    # Same work: the NLP optimum is at least as efficient as the sweep's, on the same model.
    R, T = np.meshgrid(TABLE_3_SPEED_RATIOS, TABLE_3_TORQUES, indexing="ij")
    model = SteadyTransmission()
    eff_nlp = model.at_motor_fraction(result["nlp_table"], R, T).efficiency
    eff_sweep = model.at_motor_fraction(result["sweep_table"], R, T).efficiency
    shortfall = float(np.max(eff_sweep - eff_nlp))
    if shortfall > 1e-6:
        raise RuntimeError(f"the NLP table is less efficient than the sweep by {shortfall}")
    rows.append("## 2. Optimal-displacement table (40 points)\n")
    rows.append(f"NLP route {result['nlp_s']:.3f} s, thesis-style sweep {result['sweep_s']:.3f}"
                f" s (medians; median of per-round ratios {result['ratio']:.1f}): the NLP is "
                f"{result['ratio']:.0f} times faster. Checked: at every point the NLP optimum "
                f"is at least as efficient as the sweep's (largest shortfall "
                f"{max(shortfall, 0.0):.1e}). IPOPT's own solve time is "
                f"{result['ipopt_s']:.3f} s of the NLP route, seeding {result['seeding_s']:.3f}"
                f" s.\n")


def export_benchmark(rows: list[str], repeat: int) -> None:
    try:
        from hydrocomp.fmu import export_fmu
        from hydrocomp.library.excavator import swing_plant
    except ImportError as exc:
        rows.append(f"## 4. FMU export\n\nskipped: {exc}\n")
        return
    model = swing_plant("fixed").compile()
    with tempfile.TemporaryDirectory() as tmp:
        t, _ = median_time(lambda: export_fmu(model, Path(tmp) / "plant.fmu", "2.0", "both"),
                           repeat)
    rows.append("## 4. FMU export\n")
    rows.append(f"Swing plant ({model.nx} states), FMI 2.0 ME + CS, generate + compile + zip: "
                f"{t:.2f} s (median of {repeat}).\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions and sizes")
    parser.add_argument("--out", type=Path, default=HERE / "results.md")
    args = parser.parse_args()
    repeat = 3 if args.quick else 7
    sizes = ({"line": [10, 100], "motors": [1, 10]} if args.quick
             else {"line": [10, 100, 1000], "motors": [1, 10, 100]})
    import platform

    rows = [f"# hydrocomp benchmarks\n\n{time.strftime('%Y-%m-%d')}, {platform.machine()}, "
            f"{platform.python_version()}, {_cpu()}\n"]
    work_cycle_benchmark(repeat, rows)
    table_benchmark(rows, args.quick)
    scaling_benchmark(sizes, rows)
    export_benchmark(rows, max(1, repeat // 2))
    text = "\n".join(rows)
    print(text)
    args.out.write_text(text)
    print(f"\nwrote {args.out}")


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return f"{line.split(':', 1)[1].strip()} ({math.floor(_cores())} cores)"
    except OSError:
        pass
    return "unknown CPU"


def _cores() -> int:
    import os

    return os.cpu_count() or 1


if __name__ == "__main__":
    main()
