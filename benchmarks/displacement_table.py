"""Time of the 40-point optimal-displacement table: the NLP route against the thesis's sweep.

    python benchmarks/displacement_table.py [--quick] [--repeat 5]

- NLP route: `DisplacementOptimizer.table` on the Table 3 grid (one IPOPT solver built once
  with the operating point as parameters, seeded from a coarse sweep, all starts in one
  mapped call). The one-off build of the circuit and the solver is timed separately.
- Thesis-style sweep: `thesis_style_sweep` at each of the 40 points: 140 motor displacements
  per point, each with `scipy.optimize.root` for the pressure and a bounded scalar solve for
  the pump fraction, in plain Python, as the thesis did with fminsearch and fminbnd.

Both run in the same process on the same model, in alternating rounds so that both see the
same machine load; the figures are medians (wall clock and process CPU time), the ratio the
median of the per-round ratios. The two tables are printed, and the sweep must reproduce MODEL.md's
thesis-style result. Nothing here asserts a time; the target is NLP >= 20 times faster.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hydrocomp.design.displacement import DisplacementOptimizer  # noqa: E402
from hydrocomp.design.transmission import thesis_style_sweep  # noqa: E402
from hydrocomp.library.displacement_study import (  # noqa: E402
    TABLE_3_SPEED_RATIOS,
    TABLE_3_TORQUES,
)

TARGET_RATIO = 20.0


def _timed(fn: Callable[[], object], repeat: int) -> tuple[float, float, object]:
    """Median wall-clock and process-CPU seconds of `repeat` calls, and the last result."""
    wall, cpu, out = [], [], None
    for _ in range(repeat):
        w0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return statistics.median(wall), statistics.median(cpu), out


def thesis_table() -> np.ndarray:
    """The thesis-style sweep on the Table 3 grid: optimal motor fraction per cell."""
    return np.array([[thesis_style_sweep(r, T).motor_fraction for T in TABLE_3_TORQUES]
                     for r in TABLE_3_SPEED_RATIOS])


def compare(quick: bool = False, repeat: int | None = None) -> dict[str, float]:
    """Run both routes in alternating rounds (so that both see the same machine load); each
    round times the NLP table `repeat` times and the sweep once. Returns median times [s]
    (``nlp_s``, ``sweep_s`` wall clock, ``nlp_cpu_s``, ``sweep_cpu_s``), the median of the
    per-round ratios (``ratio``, ``cpu_ratio``), the one-off ``build_s`` and the tables."""
    nlp_repeat = repeat or 5
    rounds = 1 if quick else 3
    t0 = time.perf_counter()
    optimizer = DisplacementOptimizer()
    optimizer.table(TABLE_3_SPEED_RATIOS, TABLE_3_TORQUES)   # first call builds the map
    build = time.perf_counter() - t0
    nlp_wall, nlp_cpu, sweep_wall, sweep_cpu = [], [], [], []
    table = sweep = None
    for _ in range(rounds):
        w, c, table = _timed(lambda: optimizer.table(TABLE_3_SPEED_RATIOS, TABLE_3_TORQUES),
                             nlp_repeat)
        nlp_wall.append(w)
        nlp_cpu.append(c)
        w, c, sweep = _timed(thesis_table, 1)
        sweep_wall.append(w)
        sweep_cpu.append(c)
    med = statistics.median
    return {"nlp_s": med(nlp_wall), "nlp_cpu_s": med(nlp_cpu), "sweep_s": med(sweep_wall),
            "sweep_cpu_s": med(sweep_cpu),
            "ratio": med(s / n for s, n in zip(sweep_wall, nlp_wall)),
            "cpu_ratio": med(s / n for s, n in zip(sweep_cpu, nlp_cpu)),
            "build_s": build, "nlp_repeat": nlp_repeat, "rounds": rounds,
            "nlp_table": table.motor_fraction, "sweep_table": sweep,
            "starts": optimizer.statistics.starts,
            "constrained_starts": optimizer.statistics.constrained_starts,
            "seeding_s": optimizer.statistics.seconds_seeding,
            "ipopt_s": optimizer.statistics.seconds_solving}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    parser.add_argument("--repeat", type=int, default=None, help="NLP repetitions")
    args = parser.parse_args()
    r = compare(args.quick, args.repeat)
    np.set_printoptions(precision=4, suppress=True, linewidth=100)
    print("NLP optimum (motor swash fraction), rows r = 0.25, 0.5, 0.75, 1:")
    print(r["nlp_table"])
    print("thesis-style sweep over 1/140 steps:")
    print(r["sweep_table"])
    print(f"one-off build (circuit, NLP, solver, map): {r['build_s']:.3f} s")
    print(f"NLP route, 40 points, {r['starts']} IPOPT starts ({r['constrained_starts']} with "
          f"the efficiency constraints): {r['nlp_s']:.3f} s wall, "
          f"{r['nlp_cpu_s']:.3f} s CPU (median over {r['rounds']} rounds of "
          f"{r['nlp_repeat']}; last run "
          f"{r['seeding_s']:.3f} s seeding + {r['ipopt_s']:.3f} s IPOPT)")
    print(f"thesis-style sweep, 40 x 140 displacements: {r['sweep_s']:.3f} s wall, "
          f"{r['sweep_cpu_s']:.3f} s CPU (median of {r['rounds']} rounds)")
    ratio, cpu_ratio = r["ratio"], r["cpu_ratio"]
    print(f"ratio: NLP {ratio:.1f} times faster (wall clock), {cpu_ratio:.1f} (CPU time); "
          f"target {TARGET_RATIO:.0f}: {'met' if ratio >= TARGET_RATIO else 'missed'} (wall), "
          f"{'met' if cpu_ratio >= TARGET_RATIO else 'missed'} (CPU)")


if __name__ == "__main__":
    main()
