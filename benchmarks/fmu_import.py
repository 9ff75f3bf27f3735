"""Speed of an imported model-exchange FMU against FMPy's own simulation of the same FMU.

    python benchmarks/fmu_import.py [--plant line|swing] [--segments 4] [--t-end 2]
                                    [--fmi 2.0|3.0] [--repeat 3]

The FMU is exported as model exchange from

- ``line``: the hydraulic line plant of `export_fmu.py` (pump, `--segments` hoses, motor,
  inertia), with a load torque of 200 N m as input;
- ``swing``: the excavator swing plant (`hydrocomp.library.excavator.swing_plant`), with
  the pump's swash fraction at 0.8 and a load torque of 500 N m as inputs.

It is simulated by FMPy's ``simulate_fmu`` (CVode, rtol 1e-6, output every 10 ms), and,
imported with ``FMUComponent`` into a `System`, by ``hydrocomp.simulate`` (CVODES, same
tolerance and grid), with the same constant inputs. Prints the wall times (median of
`--repeat`), their ratio (target: hydrocomp within 3x of FMPy), the FMU evaluations, the
Jacobian directions the compiled route (`hydrocomp.fmu.compiled`) computed in C and those
it handed to Python, and the largest difference of the states between the two runs.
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
from hydrocomp.library.excavator import swing_plant  # noqa: E402

#: Constant inputs per plant, by the end of their names [SI units].
INPUTS = {"line": {"torque_input": 200.0},
          "swing": {"swash_fraction": 0.8, "torque_input": 500.0}}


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
    parser.add_argument("--plant", choices=sorted(INPUTS), default="line")
    parser.add_argument("--segments", type=int, default=4)
    parser.add_argument("--t-end", type=float, default=2.0)
    parser.add_argument("--fmi", choices=["2.0", "3.0"], default="2.0")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    plant = line_plant(args.segments) if args.plant == "line" else swing_plant()
    model = plant.compile()
    inputs = {name: value for name in model.input_names
              for end, value in INPUTS[args.plant].items() if name.endswith(end)}
    with tempfile.TemporaryDirectory() as tmp:
        path = export_fmu(model, Path(tmp) / f"{args.plant}_plant.fmu", args.fmi, "me")
        md = fmpy.read_model_description(str(path))
        states = [d.variable.derivative.name for d in md.derivatives]
        signal = np.array([(0.0, *inputs.values()), (args.t_end, *inputs.values())],
                          dtype=[("time", float)] + [(n, float) for n in inputs])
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
        compiled = component.function.compiled
        ours = []
        for _ in range(args.repeat):
            counter.reset()
            before = compiled.calls() if compiled is not None else (0, 0)
            t0 = time.perf_counter()
            res = simulate(system, args.t_end, dt=0.01, rtol=1e-6,
                           inputs={f"plant.{n}": v for n, v in inputs.items()})
            ours.append(time.perf_counter() - t0)
            after = compiled.calls() if compiled is not None else (0, 0)
        component.close()
    t_fmpy, t_ours = statistics.median(fmpy_times), statistics.median(ours)
    deviation = max(
        float(np.max(np.abs(np.interp(res.t, reference["time"], reference[n])
                            - res[f"plant.{n}"]))) / max(float(np.max(np.abs(reference[n]))),
                                                         1e-300)
        for n in states)
    print(f"{args.plant} plant, {len(states)} states, {args.t_end:g} s, FMI {args.fmi} ME, "
          f"median of {args.repeat}")
    print(f"FMPy simulate_fmu:          {t_fmpy:8.3f} s")
    print(f"hydrocomp (FMUComponent):   {t_ours:8.3f} s   ratio {t_ours / t_fmpy:.2f}")
    for name in counter.calls:
        print(f"  {name}: {counter.calls[name]} calls, {counter.seconds[name]:.3f} s "
              f"({1e6 * counter.seconds[name] / max(counter.calls[name], 1):.0f} us each)")
    print(f"  compiled route: {after[0] - before[0]} Jacobian directions in C, "
          f"{after[1] - before[1]} handed to Python"
          + ("" if compiled is not None else " (not available: Python route)"))
    print(f"  integrator: {res.stats.get('nsteps')} steps, {res.stats.get('nfevals')} "
          f"right-hand sides, {res.stats.get('n_call_jacF')} Jacobians")
    print(f"largest relative deviation of the states from FMPy: {deviation:.2e}")


if __name__ == "__main__":
    main()
