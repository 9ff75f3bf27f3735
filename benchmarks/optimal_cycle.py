"""The swing cycle's least-input-energy solve: Radau collocation against single shooting on
the same problem, and the interval Hessian against CasADi's whole-NLP Hessian.

    python benchmarks/optimal_cycle.py [--t-end 5] [--dt 0.1] [--control velocity]
        [--motor fixed] [--position-task point_to_point] [--whole-cycle] [--casadi-hessian]
        [--windows 20]

Every route solves `hydrocomp.library.optimal_cycle.solve_cycle`'s problem (tracking band
widened to contain the PID trajectory, started from the PID's controls held on the grid,
no continuation): collocation (degree 3) with the default Hessian
(`hydrocomp.optimal_control.DEFAULT_HESSIAN`: interval blocks projected, then exact),
collocation with CasADi's Hessian of the whole expanded NLP (``"hessian": "casadi"``, the
route before the interval Hessian), and single shooting (CVODES over each interval, the
controls the only NLP variables, limited-memory Hessian). Prints per route the grid size,
the NLP size, IPOPT's iterations and status, the wall time and the optimal E_in, and the
time ratios measured in the same run. ``--whole-cycle`` adds the default collocation solve
of the whole 160 s cycle (target: under 2 minutes on a 0.1 s grid), ``--casadi-hessian``
the whole cycle with CasADi's Hessian beside it (minutes). ``--windows W`` adds the cycle
cut into windows of W seconds, each solved alone from the held PID's state
(`solve_windows`, on the moving target for position control). Position control solves
``--position-task``: the point-to-point task within its bound (`position_bound`, not
widened around the PID) or the moving target. No assertion: a measurement.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hydrocomp.library.excavator import SwingCase  # noqa: E402
from hydrocomp.library.optimal_cycle import solve_cycle, solve_windows  # noqa: E402
from hydrocomp.library.swing_study import run_case  # noqa: E402


def measure(control: str, method: str, motor: str, t_end: float | None, dt: float, pid,
            hessian: str | None = None, task: str = "point_to_point") -> dict:
    wall = time.perf_counter()
    options = {"max_iter": 3000, **({"hessian": hessian} if hessian else {})}
    bound = solve_cycle(control, motor, t_end=t_end, dt=dt, method=method, pid=pid,
                        solver_options=options, position_task=task)
    opt = bound.optimal
    label = method if method == "single_shooting" else f"collocation/{hessian or 'default'}"
    return {"method": label, "horizon": opt.t[-1], "intervals": bound.problem.N,
            "variables": opt.stats["n_variables"],
            "iterations": opt.stats["iterations"],
            "status": opt.status, "time": time.perf_counter() - wall,
            "E_in": opt.final("energy.pump_shaft")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-end", type=float, default=5.0)
    parser.add_argument("--dt", type=float, default=0.1)
    parser.add_argument("--motor", choices=["fixed", "variable"], default="fixed")
    parser.add_argument("--control", choices=["velocity", "position"], default="velocity")
    parser.add_argument("--position-task", choices=["point_to_point", "moving_target"],
                        default="point_to_point")
    parser.add_argument("--whole-cycle", action="store_true")
    parser.add_argument("--casadi-hessian", action="store_true",
                        help="with --whole-cycle: also CasADi's whole-NLP Hessian")
    parser.add_argument("--windows", type=float, default=0.0,
                        help="also solve the cycle in independent windows of this width [s]")
    args = parser.parse_args()
    # The PID reference runs the task the optimum is solved on.
    task = args.position_task
    _, pid = run_case(SwingCase(args.control, args.motor, position_task=task))
    if args.windows:
        print(f"{'window [s]':>12}{'iter':>6}{'time [s]':>10}{'E_in [kJ]':>11}"
              f"{'held PID [kJ]':>15}  status")
        # The windows follow work_cycle() (the moving target for position control).
        windows_pid = pid if args.control == "velocity" or task == "moving_target" else None
        for w in solve_windows(args.control, args.motor, width=args.windows, dt=args.dt,
                               pid=windows_pid):
            opt = w.optimal
            print(f"{w.t_start:>5.0f}-{w.t_start + args.windows:<6.0f}"
                  f"{opt.stats['iterations']:>6}{opt.stats['solve_time_s']:>10.1f}"
                  f"{w.energy / 1e3:>11.1f}{w.pid_held_energy / 1e3:>15.1f}  {opt.status}")
    case = (args.control, args.motor)
    rows = [measure(case[0], "collocation", case[1], args.t_end, args.dt, pid, task=task),
            measure(case[0], "collocation", case[1], args.t_end, args.dt, pid, "casadi",
                    task=task),
            measure(case[0], "single_shooting", case[1], args.t_end, args.dt, pid,
                    task=task)]
    if args.whole_cycle:
        rows.append(measure(case[0], "collocation", case[1], None, args.dt, pid, task=task))
        if args.casadi_hessian:
            rows.append(measure(case[0], "collocation", case[1], None, args.dt, pid,
                                "casadi", task=task))
    print(f"{'route':<22}{'horizon':>8}{'N':>6}{'NLP vars':>10}{'iter':>6}{'time [s]':>10}"
          f"{'E_in [kJ]':>12}  status")
    for r in rows:
        print(f"{r['method']:<22}{r['horizon']:>8.1f}{r['intervals']:>6}{r['variables']:>10}"
              f"{r['iterations']:>6}{r['time']:>10.1f}{r['E_in'] / 1e3:>12.3f}  {r['status']}")
    for i in (1, 2):
        print(f"{rows[i]['method']} / collocation/default time on the same problem: "
              f"{rows[i]['time'] / rows[0]['time']:.1f}x; E_in differs by "
              f"{rows[i]['E_in'] / rows[0]['E_in'] - 1:+.2e}")
    if len(rows) == 5:
        ratio = rows[4]["time"] / rows[3]["time"]
        print(f"whole cycle, CasADi's Hessian / the default: {ratio:.1f}x; E_in differs by "
              f"{rows[4]['E_in'] / rows[3]['E_in'] - 1:+.2e}")


if __name__ == "__main__":
    main()
