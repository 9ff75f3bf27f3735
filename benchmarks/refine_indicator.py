"""Which states' local errors the point-to-point bound's mesh refinement should follow.

    python benchmarks/refine_indicator.py [--motor variable] [--states inertia.w hose.p]
        [--rounds 3]

Solves the whole-cycle point-to-point problem (`solve_cycle`, position control, the 0.05 s
grid), then per round prints the SUNDIALS replay's largest excess over the bound, each
state's largest local error (`OptimalControlProblem.local_errors`, in units of its nominal
value) with where it occurs and on how many intervals it exceeds `REFINE_THRESHOLD`, and
refines the intervals where any of `--states` exceeds it (`refine_grid`, by
`REFINE_FACTOR`), solving again from the previous optimum. `refine_cycle` (the CLI's
`--refine`) follows the swing speed alone (`REFINE_STATE`); this compares that with other
indicators. Tens of minutes per motor on a 2-core machine. No assertion: a measurement.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hydrocomp.library import optimal_cycle as oc  # noqa: E402
from hydrocomp.optimal_control import refine_grid  # noqa: E402


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--motor", choices=["fixed", "variable"], default="variable")
    parser.add_argument("--states", nargs="+", default=["inertia.w", "hose.p",
                                                         "swing_angle.phi"],
                        help="the states whose local errors flag an interval")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")
    start = time.perf_counter()
    task = oc.task_of("position", "point_to_point")
    bound = oc.solve_cycle("position", args.motor, dt=oc.POINT_TO_POINT_DT,
                           position_task="point_to_point")
    horizon = float(bound.optimal.t[-1])
    allowed = math.degrees(oc.REPLAY_TOLERANCE * oc.DEFAULT_ANGLE_TOLERANCE)
    for round_ in range(args.rounds + 1):
        problem, opt = bound.problem, bound.optimal
        replayed = problem.replay(opt.controls)
        excess = max(r["max_excess_deg"] for r in oc.bound_excess_by_phase(
            task, replayed, horizon, oc.DEFAULT_ANGLE_TOLERANCE, oc.MOVE_LAG_TIME))
        print(f"round {round_}: {opt.t.size - 1} intervals, {opt.stats.get('iterations')} "
              f"IPOPT iterations, E_in {opt.final('energy.pump_shaft') / 1e3:.2f} kJ, "
              f"replay's largest excess {excess:.4f} deg (allowed {allowed:.3f}), "
              f"{time.perf_counter() - start:.0f} s", flush=True)
        errors = np.abs(problem.local_errors(opt))
        names = problem.model.state_names
        for i, name in enumerate(names):
            k = int(np.argmax(errors[i]))
            print(f"  {name:22s} largest local error {errors[i, k]:.2e} at {opt.t[k]:.2f} s, "
                  f"above {oc.REFINE_THRESHOLD:g} on "
                  f"{int(np.sum(errors[i] > oc.REFINE_THRESHOLD))} intervals")
        if excess <= allowed or round_ == args.rounds:
            break
        indicator = np.max(errors[[names.index(n) for n in args.states]], axis=0)
        grid = refine_grid(opt.t, indicator, oc.REFINE_THRESHOLD, factor=oc.REFINE_FACTOR)
        print(f"  cut {(grid.size - opt.t.size) // (oc.REFINE_FACTOR - 1)} intervals "
              f"(indicator: {', '.join(args.states)})", flush=True)
        if grid.size == opt.t.size:
            break
        bound = oc.solve_cycle("position", args.motor, dt=oc.POINT_TO_POINT_DT, t_end=horizon,
                               pid=bound.pid, start=opt, grid=grid, position_task=task)


if __name__ == "__main__":
    main()
