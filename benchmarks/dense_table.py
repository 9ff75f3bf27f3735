"""Native simulation against an FMU in FMPy on a plant driven by a dense held input table.

    python benchmarks/dense_table.py [--out out/benchmark]

The swing plant (fixed motor) with its pump swash fraction held for 0.1 s at a time over
160 s (1,601 steps of a smooth cycle with noise) and a constant load torque. For rtol in
1e-6, 1e-7, 1e-8 (atol equal to rtol: hydrocomp scales the states by their nominal values,
so atol is per nominal value, as FMPy's CVode multiplies its tolerance by the nominals),
it prints the wall time and the error of `hydrocomp.simulate` and of the model-exchange FMU
(`hydrocomp.fmu.export_fmu`) in FMPy's CVode, both against `simulate` at rtol 1e-12 (error:
max over the states of max_t |x - x_ref| / max_t |x_ref|), and whether `simulate` fell back
to restarting at every output point (``res.stats["fallback"]``). No assertion: a
measurement, not a test.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hydrocomp import TimeTable, compile, simulate  # noqa: E402
from hydrocomp.fmu import export_fmu  # noqa: E402
from hydrocomp.library.excavator import swing_plant  # noqa: E402

STOP, HOLD, LOAD = 160.0, 0.1, 100.0


def swash_table() -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(0.0, STOP + HOLD / 2, HOLD)
    rng = np.random.default_rng(1)
    return t, np.clip(0.5 + 0.3 * np.sin(t / 7.0) + 0.05 * rng.standard_normal(t.size),
                      0.05, 1.0)


def main(argv: list[str] | None = None) -> None:
    import fmpy

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/benchmark")
    args = parser.parse_args(argv)
    model = compile(swing_plant("fixed"))
    t, swash = swash_table()
    inputs = {"pump.swash_fraction": TimeTable(t, swash, interpolation="hold"),
              "load.torque_input": LOAD}
    names = model.state_names

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reference = simulate(model, STOP, dt=HOLD, inputs=inputs, rtol=1e-12, atol=1e-12)

    def error(result) -> float:
        return max(float(np.max(np.abs(np.interp(reference.t, result["time"], result[n])
                                       - reference[n])) / np.max(np.abs(reference[n])))
                   for n in names)

    fmu = export_fmu(model, Path(args.out) / "dense_table_swing.fmu", "2.0", "me")
    # A held signal for FMPy: each step as two samples at the same time.
    signal = np.zeros(2 * t.size - 1, dtype=[("time", float), ("pump.swash_fraction", float),
                                             ("load.torque_input", float)])
    signal["time"] = np.concatenate([[t[0]], np.repeat(t[1:], 2)])
    signal["pump.swash_fraction"] = np.concatenate([np.repeat(swash[:-1], 2), [swash[-1]]])
    signal["load.torque_input"] = LOAD

    print(f"swing plant, swash held every {HOLD:g} s over {STOP:g} s ({t.size} steps), "
          f"errors against simulate at rtol 1e-12")
    print("rtol   native time  native error  fallback   FMU (FMPy CVode) time  error  "
          "time ratio FMU/native")
    for rtol in (1e-6, 1e-7, 1e-8):
        start = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = simulate(model, STOP, dt=HOLD, inputs=inputs, rtol=rtol, atol=rtol)
        native_time = time.perf_counter() - start
        native = {"time": res.t, **{n: res[n] for n in names}}
        start = time.perf_counter()
        out = fmpy.simulate_fmu(str(fmu), stop_time=STOP, solver="CVode",
                                relative_tolerance=rtol, output_interval=HOLD, input=signal,
                                output=names)
        fmu_time = time.perf_counter() - start
        print(f"{rtol:.0e}  {native_time:9.2f} s  {error(native):12.2e}  "
              f"{str(res.stats['fallback']):8}   {fmu_time:19.2f} s  {error(out):.2e}  "
              f"{fmu_time / native_time:8.2f}")


if __name__ == "__main__":
    main()
