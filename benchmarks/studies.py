"""Design studies at scale: the same swing-cycle study serially and on 2 workers, the
per-point overhead of each executor, and compiling per worker against per point.

    python benchmarks/studies.py [--points 200] [--workers 2] [--quick] [--no-dask] [--quiet]

1. ``--points`` simulations of the 160 s swing work cycle (velocity PID; oil temperature x
   leakage x inertia x motor kind, a grid of 5 x 4 x 5 x 2 = 200 points), serially, on a
   process pool of ``--workers`` and on a Dask LocalCluster of ``--workers``, each wall time
   including the workers' start-up and their compiles, and the speed-up against the serial
   run of the same invocation. The tables are checked equal (no ratio compares different
   work).
2. Per-point overhead: a study whose points do nothing, 200 points, on warm workers.
3. Compile per worker vs per point, for the fixed-motor circuit: building and compiling the
   circuit and the integrator at every point, against shipping the serialized CasADi
   integrator (``Function.serialize``) or the pickled model, against reusing the worker's
   compiled model (what the study API does).

No assertion: a measurement. The machine is shared; the load average is printed with the
figures.
"""

from __future__ import annotations

import argparse
import os
import pickle
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import casadi as ca  # noqa: E402
import pandas as pd  # noqa: E402

from hydrocomp.library.excavator import SwingCase, initial_conditions, swing_circuit  # noqa: E402
from hydrocomp.library.sweeps import swing_sweep  # noqa: E402
from hydrocomp.library.swing_study import OUTPUT_STEP  # noqa: E402
from hydrocomp.simulate import simulate  # noqa: E402
from hydrocomp.studies import (  # noqa: E402
    Factor,
    ProcessExecutor,
    SerialExecutor,
    Study,
    grid,
    latin_hypercube,
    progress_settings,
    run_study,
)


def swing_design(points: int):
    if points == 200:
        return grid(Factor("oil_temperature_C", (40.0, 50.0, 60.0, 70.0, 80.0)),
                    Factor("leakage_scale", (0.5, 1.0, 1.5, 2.0)),
                    Factor("inertia_scale", (0.8, 0.9, 1.0, 1.1, 1.2)),
                    Factor("motor", ("fixed", "variable")))
    return latin_hypercube([Factor("oil_temperature_C", low=40.0, high=80.0),
                            Factor("leakage_scale", low=0.5, high=2.0),
                            Factor("inertia_scale", low=0.8, high=1.2),
                            Factor("motor", ("fixed", "variable"))], points, seed=0)


def nothing(context: object, point: dict) -> dict:
    return {"x": point["x"]}


def executors(workers: int, dask: bool):
    yield "serial", SerialExecutor
    yield f"process pool, {workers} workers", lambda: ProcessExecutor(workers)
    if dask:
        from hydrocomp.studies import DaskExecutor

        yield f"Dask LocalCluster, {workers} workers", lambda: DaskExecutor(workers)


def throughput(points: int, workers: int, dask: bool) -> list[str]:
    study = swing_sweep(swing_design(points))
    rows, reference, serial = [], None, None
    for name, make in executors(workers, dask):
        from hydrocomp.studies import study as study_module

        study_module._CONTEXTS.clear()  # every executor starts cold, compiles included
        start = time.perf_counter()
        with make() as ex:
            result = run_study(study, ex)
        wall = time.perf_counter() - start
        table = result.results()
        if reference is None:
            reference, serial = table, wall
        else:
            pd.testing.assert_frame_equal(table, reference)
        busy = result.table["seconds"].sum()
        rows.append(f"| {name} | {wall:.1f} | {serial / wall:.2f} | {busy:.1f} | "
                    f"{int((result.table['status'] == 'ok').sum())} |")
    return rows


def overhead(workers: int, dask: bool, points: int = 200) -> list[str]:
    study = Study("nothing", grid(Factor("x", tuple(float(k) for k in range(points)))),
                  nothing)
    rows = []
    for name, make in executors(workers, dask):
        with make() as ex:
            run_study(study, ex)  # warm: workers started and importing done
            start = time.perf_counter()
            run_study(study, ex)
            wall = time.perf_counter() - start
        rows.append(f"| {name} | {1e3 * wall / points:.2f} |")
    return rows


def compile_costs(repeat: int) -> list[str]:
    case = SwingCase("velocity", "fixed")

    def run(model):
        return simulate(model, 160.0, dt=OUTPUT_STEP, initial=initial_conditions(),
                        rtol=1e-6, atol=1e-6)

    build, first, warm, deser, unpickle, first_loaded = [], [], [], [], [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        model = swing_circuit(case).compile()
        t1 = time.perf_counter()
        run(model)
        t2 = time.perf_counter()
        run(model)
        t3 = time.perf_counter()
        build.append(t1 - t0)
        first.append(t2 - t1)
        warm.append(t3 - t2)
        integrator = next(iter(model.__dict__["_simulators"].values())).integrator
        blob = integrator.serialize()
        t4 = time.perf_counter()
        ca.Function.deserialize(blob)
        deser.append(time.perf_counter() - t4)
        del model.__dict__["_simulators"]
        with ca.global_pickle_context():
            model_blob = pickle.dumps(model)
        t5 = time.perf_counter()
        with ca.global_unpickle_context():
            loaded = pickle.loads(model_blob)
        t6 = time.perf_counter()
        run(loaded)
        unpickle.append(t6 - t5)
        first_loaded.append(time.perf_counter() - t6)
    med = statistics.median
    integrator_build = med(first) - med(warm)
    rows = [
        f"| rebuild per point: circuit + compile | {1e3 * med(build):.0f} ms | |",
        f"| rebuild per point: integrator (first simulate minus a warm one) | "
        f"{1e3 * integrator_build:.0f} ms | |",
        f"| ship the serialized CVODES integrator: deserialize | {1e3 * med(deser):.0f} ms | "
        f"{len(blob) / 1e6:.1f} MB |",
        f"| ship the pickled model: unpickle, then integrator build | "
        f"{1e3 * med(unpickle):.0f} + {1e3 * (med(first_loaded) - med(warm)):.0f} ms | "
        f"{len(model_blob) / 1e6:.2f} MB |",
        f"| compile once per worker: the warm simulation itself | {1e3 * med(warm):.0f} ms | |",
    ]
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=200)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--quick", action="store_true", help="40 points, 1 repetition")
    parser.add_argument("--no-dask", action="store_true")
    parser.add_argument("--quiet", action="store_true", help="no progress output")
    args = parser.parse_args()
    points = 40 if args.quick else args.points
    dask = not args.no_dask
    if dask:
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            print("dask.distributed not installed (extra hydrocomp[distributed]): skipped")
            dask = False
    load = os.getloadavg()
    print(f"{time.strftime('%Y-%m-%d %H:%M')}, {os.cpu_count()} cores, load average "
          f"{load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f}\n")
    # Progress goes to standard error, the tables to standard output.
    with progress_settings(quiet=args.quiet):
        print(f"{points} swing work cycles (160 s each); wall times include worker start-up "
              f"and compiles\n")
        print("| executor | wall [s] | speed-up vs serial | sum of point times [s] | ok |")
        print("|---|---|---|---|---|")
        for row in throughput(points, args.workers, dask):
            print(row, flush=True)
        print("\nper-point overhead (points that do nothing, warm workers)\n")
        print("| executor | per point [ms] |\n|---|---|")
        for row in overhead(args.workers, dask):
            print(row, flush=True)
        print("\ncompile per point against once per worker (fixed-motor circuit; medians)\n")
        print("| what | time | size |\n|---|---|---|")
        for row in compile_costs(1 if args.quick else 5):
            print(row, flush=True)
    load = os.getloadavg()
    print(f"\nload average at the end {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f}")


if __name__ == "__main__":
    main()
