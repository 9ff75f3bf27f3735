"""The exported swing plant against the library's own simulation over 20 s of the work cycle.

The plant (no controller) is driven by the cycle's load torque and by the pump swash
fraction that the closed-loop PID commanded in a native run, held every 0.1 s, so that both
routes see exactly the same piecewise-constant inputs. Error measure: per trajectory,
max_t |fmu(t) - simulate(t)| / max_t |simulate(t)|.
"""

from __future__ import annotations

import fmpy
import numpy as np
import pytest

from hydrocomp import TimeTable, simulate
from hydrocomp.library.excavator import (
    DEFAULT_GAINS,
    SwingCase,
    initial_conditions,
    swing_circuit,
    swing_plant,
    work_cycle,
)

from .conftest import worst_relative_error

T_END = 20.0
#: The first 20 s of the held-targets cycle include a fast swing (the default cycle digs at
#: 500 rpm until 22 s); tuned PI gains.
CYCLE = work_cycle("held_targets")
SIGNALS = ["hose.p", "inertia.w"]


@pytest.fixture(scope="module")
def cycle_inputs():
    case = SwingCase("velocity", "fixed", gains=DEFAULT_GAINS["velocity"], cycle=CYCLE)
    closed = simulate(swing_circuit(case), T_END, dt=0.1,
                      rtol=1e-8, atol=1e-8)
    swash = TimeTable(closed.t, closed["pump.swash_fraction"], "hold")
    load = CYCLE.load_torque
    return swash, load


def _held(tables: dict[str, TimeTable], t_end: float) -> np.ndarray:
    """FMPy's input format: a step is two rows at the same time."""
    times = np.unique(np.concatenate([tb.times for tb in tables.values()] + [[t_end]]))
    times = times[times <= t_end]
    rows = []
    for k, t in enumerate(times):
        if k > 0:
            rows.append((t, *[float(tb(times[k - 1])) for tb in tables.values()]))
        rows.append((t, *[float(tb(t)) for tb in tables.values()]))
    return np.array(rows, dtype=[("time", float)] + [(n, float) for n in tables])


@pytest.fixture(scope="module")
def reference(cycle_inputs):
    swash, load = cycle_inputs
    plant = swing_plant().compile()
    res = simulate(plant, T_END, dt=0.01, initial=initial_conditions(), rtol=1e-10,
                   atol=1e-10, inputs={"pump.swash_fraction": swash, "load.torque_input": load})
    return plant, res


@pytest.mark.parametrize(("kind", "limit"), [("me", 1e-4), ("cs", 1e-3)])
def test_swing_plant_fmu_matches_over_the_work_cycle(reference, cycle_inputs, export_cache,
                                                      kind, limit):
    plant, res = reference
    swash, load = cycle_inputs
    assert res["inertia.w"].max() * 30 / np.pi > 1500  # the cycle reaches its fast swing
    path = export_cache(plant, "swing_cycle", "2.0", kind, start_values=initial_conditions())
    signal = _held({"pump.swash_fraction": swash, "load.torque_input": load}, T_END)
    options = {"solver": "CVode", "relative_tolerance": 1e-10} if kind == "me" else {}
    out = fmpy.simulate_fmu(str(path), stop_time=T_END, output_interval=0.01, input=signal,
                            output=SIGNALS, **options)
    # Model exchange records two rows at each input event; the states are continuous there.
    _, first = np.unique(out["time"], return_index=True)
    out = out[first]
    assert np.allclose(out["time"], res.t)
    errors = worst_relative_error(out, {n: res[n] for n in SIGNALS}, SIGNALS)
    assert max(errors.values()) < limit, errors
