"""The swing cycle's least-input-energy solve: Radau collocation against single shooting on
the same problem.

    python benchmarks/optimal_cycle.py [--t-end 5] [--dt 0.1] [--motor fixed]
        [--whole-cycle] [--windows 20]

Both transcriptions of `hydrocomp.library.optimal_cycle.solve_cycle` (velocity control,
tracking band widened to contain the PID trajectory, started from the PID's controls held
on the grid): collocation (degree 3, exact Hessian, with the make-up valve continuation)
and single shooting (CVODES over each interval, the controls the only NLP variables,
limited-memory Hessian, no continuation: the integrator resolves the valve). Prints per
method the grid size, the NLP size, IPOPT's iterations and status, the wall time and the
optimal E_in, and the time ratio measured in the same run. ``--whole-cycle`` adds the
collocation solve of the whole 160 s cycle (target: under 2 minutes on a 0.1 s grid).
``--windows W`` adds the cycle cut into windows of W seconds, each solved alone from the
held PID's state (`solve_windows`): where in the cycle IPOPT needs its iterations. No
assertion: a measurement.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hydrocomp.library.excavator import SwingCase  # noqa: E402
from hydrocomp.library.optimal_cycle import (  # noqa: E402
    MAKEUP_CONTINUATION,
    solve_cycle,
    solve_windows,
)
from hydrocomp.library.swing_study import run_case  # noqa: E402


def measure(method: str, motor: str, t_end: float | None, dt: float, pid) -> dict:
    wall = time.perf_counter()
    continuation = () if method == "single_shooting" else MAKEUP_CONTINUATION
    bound = solve_cycle("velocity", motor, t_end=t_end, dt=dt, method=method, pid=pid,
                        solver_options={"max_iter": 3000}, continuation=continuation)
    opt = bound.optimal
    return {"method": method, "horizon": opt.t[-1], "intervals": bound.problem.N,
            "variables": opt.stats["n_variables"],
            "iterations": opt.stats["iterations"],
            "status": opt.status, "time": time.perf_counter() - wall,
            "E_in": opt.final("energy.pump_shaft")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-end", type=float, default=5.0)
    parser.add_argument("--dt", type=float, default=0.1)
    parser.add_argument("--motor", choices=["fixed", "variable"], default="fixed")
    parser.add_argument("--whole-cycle", action="store_true")
    parser.add_argument("--windows", type=float, default=0.0,
                        help="also solve the cycle in independent windows of this width [s]")
    args = parser.parse_args()
    _, pid = run_case(SwingCase("velocity", args.motor))
    if args.windows:
        print(f"{'window [s]':>12}{'iter':>6}{'time [s]':>10}{'E_in [kJ]':>11}"
              f"{'held PID [kJ]':>15}  status")
        for w in solve_windows("velocity", args.motor, width=args.windows, dt=args.dt,
                               pid=pid):
            opt = w.optimal
            print(f"{w.t_start:>5.0f}-{w.t_start + args.windows:<6.0f}"
                  f"{opt.stats['iterations']:>6}{opt.stats['solve_time_s']:>10.1f}"
                  f"{w.energy / 1e3:>11.1f}{w.pid_held_energy / 1e3:>15.1f}  {opt.status}")
    rows = [measure("collocation", args.motor, args.t_end, args.dt, pid),
            measure("single_shooting", args.motor, args.t_end, args.dt, pid)]
    if args.whole_cycle:
        rows.append(measure("collocation", args.motor, None, args.dt, pid))
    print(f"{'method':<16}{'horizon':>8}{'N':>6}{'NLP vars':>10}{'iter':>6}{'time [s]':>10}"
          f"{'E_in [kJ]':>12}  status")
    for r in rows:
        print(f"{r['method']:<16}{r['horizon']:>8.1f}{r['intervals']:>6}{r['variables']:>10}"
              f"{r['iterations']:>6}{r['time']:>10.1f}{r['E_in'] / 1e3:>12.3f}  {r['status']}")
    print(f"single shooting / collocation time on the same problem: "
          f"{rows[1]['time'] / rows[0]['time']:.1f}x; E_in differs by "
          f"{rows[1]['E_in'] / rows[0]['E_in'] - 1:+.2e}")


if __name__ == "__main__":
    main()
