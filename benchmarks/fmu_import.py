"""Speed of an imported model-exchange FMU against FMPy's own simulation of the same FMU.

    python benchmarks/fmu_import.py [--segments 4] [--t-end 2] [--repeat 3]

The FMU is the hydraulic line plant of `export_fmu.py` (pump, `--segments` hoses, motor,
inertia, load torque as input), exported as FMI 2.0 model exchange. It is simulated

- by FMPy's ``simulate_fmu`` (CVode, rtol 1e-6, output every 10 ms), and
- imported with ``FMUComponent`` into a `System`, by ``hydrocomp.simulate`` (CVODES, same
  tolerance and grid),

with the same constant load torque. Prints the wall times, their ratio (target: hydrocomp
within 3x of FMPy), the number of FMU evaluations and directional derivatives of each run,
the time spent inside them, and the largest difference of the states between the two runs.
No assertion: a measurement.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import fmpy  # noqa: E402
from export_fmu import line_plant  # noqa: E402

from hydrocomp import System, simulate  # noqa: E402
from hydrocomp.fmu import FMUComponent, export_fmu  # noqa: E402
from hydrocomp.fmu.callback import _ForwardCallback  # noqa: E402
from hydrocomp.fmu.instance import ModelExchange  # noqa: E402

LOAD = 200.0  # N m


class _Counter:
    """Counts and times calls of the methods that reach the FMU from CasADi: the FMU
    evaluations, its directional derivatives, and the forward-derivative callbacks CasADi
    calls while building each Jacobian."""

    TARGETS = ((ModelExchange, "evaluate"), (ModelExchange, "directional_derivative"),
               (_ForwardCallback, "eval"))

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.calls = {f"{c.__name__}.{n}": 0 for c, n in self.TARGETS}
        self.seconds = dict.fromkeys(self.calls, 0.0)

    def install(self) -> None:
        for owner, name in self.TARGETS:
            original, key = getattr(owner, name), f"{owner.__name__}.{name}"

            def wrapped(this, *args, _original=original, _key=key):
                t0 = time.perf_counter()
                try:
                    return _original(this, *args)
                finally:
                    self.calls[_key] += 1
                    self.seconds[_key] += time.perf_counter() - t0

            setattr(owner, name, wrapped)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--segments", type=int, default=4)
    parser.add_argument("--t-end", type=float, default=2.0)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    plant = line_plant(args.segments)
    model = plant.compile()
    load = next(n for n in model.input_names if "load" in n)
    with tempfile.TemporaryDirectory() as tmp:
        path = export_fmu(model, Path(tmp) / "line_plant.fmu", "2.0", "me")
        md = fmpy.read_model_description(str(path))
        states = [d.variable.derivative.name for d in md.derivatives]
        signal = np.array([(0.0, LOAD), (args.t_end, LOAD)],
                          dtype=[("time", float), (load, float)])
        fmpy_times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            reference = fmpy.simulate_fmu(str(path), stop_time=args.t_end, input=signal,
                                          output_interval=0.01, relative_tolerance=1e-6,
                                          fmi_type="ModelExchange", output=states)
            fmpy_times.append(time.perf_counter() - t0)
        counter = _Counter()
        counter.install()
        system = System("bench")
        component = system.add(FMUComponent("plant", path))
        ours = []
        for _ in range(args.repeat):
            counter.reset()
            t0 = time.perf_counter()
            res = simulate(system, args.t_end, dt=0.01, rtol=1e-6,
                           inputs={f"plant.{load}": LOAD})
            ours.append(time.perf_counter() - t0)
        component.close()
    t_fmpy, t_ours = statistics.median(fmpy_times), statistics.median(ours)
    deviation = max(
        float(np.max(np.abs(np.interp(res.t, reference["time"], reference[n])
                            - res[f"plant.{n}"]))) / max(float(np.max(np.abs(reference[n]))),
                                                         1e-300)
        for n in states)
    print(f"line plant, {len(states)} states, {args.t_end:g} s, FMI 2.0 ME, median of "
          f"{args.repeat}")
    print(f"FMPy simulate_fmu:          {t_fmpy:8.3f} s")
    print(f"hydrocomp (FMUComponent):   {t_ours:8.3f} s   ratio {t_ours / t_fmpy:.2f}")
    for name in counter.calls:
        print(f"  {name}: {counter.calls[name]} calls, {counter.seconds[name]:.3f} s "
              f"({1e6 * counter.seconds[name] / max(counter.calls[name], 1):.0f} us each)")
    print(f"  integrator: {res.stats.get('nsteps')} steps, {res.stats.get('nfevals')} "
          f"right-hand sides, {res.stats.get('n_call_jacF')} Jacobians")
    print(f"largest relative deviation of the states from FMPy: {deviation:.2e}")


if __name__ == "__main__":
    main()
