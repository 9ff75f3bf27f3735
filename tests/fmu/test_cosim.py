"""The co-simulation master: the excavator swing drive with its plant as a co-simulation FMU
and its PID controller native, against the monolithic simulation of the closed loop.

Deviation measure: max over the common output points of |cosim - monolithic| divided by
max |monolithic|, for motor speed and hose pressure. The monolithic reference is
`simulate(swing_circuit(...))` at rtol = atol = 1e-9.
"""

from __future__ import annotations

import numpy as np
import pytest

from hydrocomp.component import System
from hydrocomp.components.control import PID
from hydrocomp.components.sources import TableSource
from hydrocomp.errors import SimulationError
from hydrocomp.fmu import FMUImportError, cosimulate
from hydrocomp.library.excavator import (
    DEFAULT_GAINS,
    SwingCase,
    initial_conditions,
    swing_circuit,
    swing_plant,
    work_cycle,
)
from hydrocomp.simulate import SimulationResult, simulate

from .conftest import OscillatorModel, reference_solution

#: The first 20 s of the held-targets cycle include a fast swing; the default cycle digs at
#: 500 rpm until 22 s. Tuned PI gains on both sides.
CYCLE = work_cycle("held_targets")

CONNECTIONS = [("plant.motor_speed.w", "controller.measurement"),
               ("controller.y", "plant.pump.swash_fraction")]
SIGNALS = {"motor speed": ("plant.motor_speed.w", "motor_speed.w"),
           "hose pressure": ("plant.hose.p", "hose.p")}


def controller_side() -> System:
    """The swing circuit's controller and desired speed, without the plant."""
    gains = DEFAULT_GAINS["velocity"]
    s = System("controller_side")
    s.add(PID("controller", k=gains.k, Ti=gains.Ti, Td=gains.Td, Nd=gains.Nd, Tt=gains.Tt,
              y_min=0.0, y_max=1.0, error_nominal=10.0),
          TableSource("desired", table=CYCLE.speed, unit="rad/s"))
    s.connect(s.desired.y, s.controller.setpoint)
    return s


@pytest.fixture(scope="module")
def plant_fmu(export_cache):
    def export(fmi_version: str = "2.0"):
        return export_cache(swing_plant().compile(), "swing_plant", fmi_version, "cs",
                            start_values=initial_conditions(), tolerance=1e-8)
    return export


@pytest.fixture(scope="module")
def controller():
    return controller_side().compile()


def monolithic(t_end: float) -> SimulationResult:
    case = SwingCase("velocity", "fixed", gains=DEFAULT_GAINS["velocity"], cycle=CYCLE)
    return simulate(swing_circuit(case), t_end, dt=0.01,
                    initial=initial_conditions(), rtol=1e-9, atol=1e-9)


def deviations(result: SimulationResult, reference: SimulationResult) -> dict[str, float]:
    """Relative deviation of each signal on the reference's output points."""
    index = np.searchsorted(result.t, reference.t - 1e-9)
    assert np.allclose(result.t[index], reference.t)
    out = {}
    for label, (cosim_name, name) in SIGNALS.items():
        error = np.max(np.abs(result[cosim_name][index] - reference[name]))
        out[label] = float(error / np.max(np.abs(reference[name])))
    return out


def cosimulate_swing(plant, controller, t_end: float, step: float,
                     extrapolation: str = "hold") -> SimulationResult:
    return cosimulate(controller, {"plant": plant}, CONNECTIONS, t_end=t_end, step=step,
                      extrapolation=extrapolation,
                      inputs={"plant.load.torque_input": CYCLE.load_torque})


def convergence_table(plant, controller, t_end: float, steps: tuple[float, ...],
                      extrapolation: str = "hold") -> dict[float, dict[str, float]]:
    reference = monolithic(t_end)
    return {h: deviations(cosimulate_swing(plant, controller, t_end, h, extrapolation),
                          reference) for h in steps}


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_swing_cosimulation_converges_to_the_monolithic_simulation(plant_fmu, controller,
                                                                   fmi_version):
    table = convergence_table(plant_fmu(fmi_version), controller, 4.0, (0.01, 0.005))
    coarse, fine = table[0.01], table[0.005]
    for label in SIGNALS:
        assert fine[label] < 0.7 * coarse[label], table  # first order: about half
    assert coarse["motor speed"] < 5e-2 and coarse["hose pressure"] < 8e-2, table


def test_result_is_a_simulation_result_with_both_sides(plant_fmu, controller):
    res = cosimulate_swing(plant_fmu(), controller, 0.1, 0.01)
    assert isinstance(res, SimulationResult)
    assert np.allclose(res.t, np.linspace(0.0, 0.1, 11))
    for name in ("controller.y", "controller.I", "desired.y", "plant.hose.p",
                 "plant.motor_speed.w", "plant.swing_angle.phi"):
        assert name in res.names, name
    assert res.units["plant.hose.p"] == "Pa"
    assert res["plant.hose.p"][0] == initial_conditions()["hose.p"]
    # the model sees the FMU's output at each communication point
    assert np.allclose(res["controller.measurement"], res["plant.motor_speed.w"])
    assert res.stats["fmu_steps"] == 10 and res.stats["communication_step"] == 0.01


def test_linear_extrapolation_is_no_worse_than_hold(plant_fmu, controller):
    hold = convergence_table(plant_fmu(), controller, 2.0, (0.01,))[0.01]
    linear = convergence_table(plant_fmu(), controller, 2.0, (0.01,), "linear")[0.01]
    assert linear["motor speed"] <= hold["motor speed"] * 1.05, (hold, linear)


def test_fmus_alone_match_a_tight_reference(export_cache):
    """Without a model: the oscillator FMU driven by a given input, against CVODES at 1e-12
    with the input held over each step."""
    model = OscillatorModel()
    path = export_cache(model, "osc", "2.0", "cs", tolerance=1e-10)
    res = cosimulate(None, {"osc": path}, [], t_end=2.0, step=0.05,
                     inputs={"osc.force": lambda t: 0.5 * np.sin(t)})
    reference = reference_solution(model, res.t, lambda t: [0.5 * np.sin(t)], model.p0,
                                   model.x0, outputs_use="previous")
    for name in model.state_names:
        error = np.max(np.abs(res[f"osc.{name}"] - reference[name]))
        assert error < 1e-7, (name, error)


def test_wrong_names_and_steps_are_reported(plant_fmu, controller):
    plant = plant_fmu()
    with pytest.raises(KeyError, match="'controller.setpoint2' is neither an FMU input"):
        cosimulate(controller, {"plant": plant}, [("plant.motor_speed.w",
                                                   "controller.setpoint2")], 1.0, 0.01)
    with pytest.raises(ValueError, match="whole number of communication steps"):
        cosimulate(controller, {"plant": plant}, CONNECTIONS, 1.0, 0.3)
    with pytest.raises(ValueError, match="extrapolation must be 'hold' or 'linear'"):
        cosimulate(controller, {"plant": plant}, CONNECTIONS, 1.0, 0.1,
                   extrapolation="cubic")
    with pytest.raises(ValueError, match="is driven twice"):
        cosimulate(controller, {"plant": plant}, CONNECTIONS + [CONNECTIONS[1]], 1.0, 0.1)


def test_a_failing_step_keeps_the_result_so_far(plant_fmu, controller):
    """An out-of-range parameter value makes the FMU refuse; a step that the FMU rejects (a
    load torque so large that the derivatives overflow) stops the run with the trajectory up
    to the last communication point."""
    with pytest.raises(FMUImportError, match=r"initialization failed: .* parameter "
                                             r"inertia.J = -1 is outside its valid range"):
        cosimulate(controller, {"plant": plant_fmu()}, CONNECTIONS, 1.0, 0.1,
                   start_values={"plant.inertia.J": -1.0})
    with pytest.raises(SimulationError) as caught:
        cosimulate(controller, {"plant": plant_fmu()}, CONNECTIONS, 1.0, 0.1,
                   inputs={"plant.load.torque_input": lambda t: 0.0 if t < 0.5
                           else 1e308})
    assert caught.value.result.t[-1] == pytest.approx(0.5)
    assert "doStep from t = 0.5 s failed" in str(caught.value)
    assert "non-finite values" in str(caught.value)


@pytest.mark.slow
def test_swing_cosimulation_convergence_table(plant_fmu, controller):
    """The table of the README: the first 20 s of the work cycle."""
    steps = (0.01, 0.005, 0.002, 0.001)
    table = convergence_table(plant_fmu(), controller, 20.0, steps)
    for label in SIGNALS:
        values = [table[h][label] for h in steps]
        assert all(b < a for a, b in zip(values, values[1:])), (label, values)
        assert values[-1] < values[0] / 5, (label, values)
    assert table[0.001]["motor speed"] < 1e-3 and table[0.001]["hose pressure"] < 1e-2
