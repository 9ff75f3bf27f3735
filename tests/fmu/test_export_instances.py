"""The exported FMI wrapper as a citizen: independent instances, calling-sequence and value
errors answered with an error status and a log message, FMU states, directional
derivatives, and memory released on free."""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
from ctypes import byref
from pathlib import Path

import casadi as ca
import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi3 import FMU3Slave

from .conftest import Instance, reference_solution, relative_error

# ------------------------------------------------------------------------------------------
# independent instances

def _cosimulate(instances: list[Instance], steps: int, h: float) -> list[np.ndarray]:
    """Step the instances alternately; returns each one's (position, energy) history."""
    history: list[list[list[float]]] = [[] for _ in instances]
    for k in range(steps):
        for i, inst in enumerate(instances):
            inst.set(force=np.sin(0.3 * k))
            inst.fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
            history[i].append(inst.get("mass.position", "sensor.energy"))
    return [np.array(h_) for h_ in history]


SETTINGS = [
    {"spring__stiffness": 4.0, "damper__damping": 0.5},
    {"spring__stiffness": 9.0, "damper__damping": 0.1, "mass__position": -0.5},
]


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_co_simulation_instances_are_independent(oscillator, export_cache, fmi_version):
    path = export_cache(oscillator, "osc", fmi_version, "cs")
    alone = []
    for settings in SETTINGS:
        inst = Instance(path, "cs")
        inst.set(**settings)
        inst.initialize()
        alone.append(_cosimulate([inst], 200, 0.02)[0])
        inst.free()
    pair = [Instance(path, "cs", f"instance{i}") for i in range(2)]
    for inst, settings in zip(pair, SETTINGS, strict=True):
        inst.set(**settings)
        inst.initialize()
    together = _cosimulate(pair, 200, 0.02)
    for inst in pair:
        inst.free()
    assert not np.allclose(alone[0], alone[1])
    for a, b in zip(alone, together, strict=True):
        assert np.array_equal(a, b)


def _rk4(instances: list[Instance], steps: int, h: float) -> list[np.ndarray]:
    """Classic RK4 on model-exchange instances, interleaving their evaluations."""
    n = 2
    arrays = [((ctypes.c_double * n)(), (ctypes.c_double * n)()) for _ in instances]

    def derivative(inst, t, x, buffers):
        xs, dx = buffers
        xs[:] = list(x)
        inst.fmu.setTime(t)
        inst.fmu.setContinuousStates(xs, n)
        if inst.fmi3:
            inst.fmu.getContinuousStateDerivatives(dx, n)
        else:
            inst.fmu.getDerivatives(dx, n)
        return np.array(dx[:])

    states = []
    for inst, buffers in zip(instances, arrays, strict=True):
        inst.fmu.getContinuousStates(buffers[0], n)
        states.append(np.array(buffers[0][:]))
    history: list[list[np.ndarray]] = [[] for _ in instances]
    for k in range(steps):
        t = k * h
        stages = [[] for _ in instances]
        for stage, (dt, weight) in enumerate(((0.0, 0.0), (0.5, 0.5), (0.5, 0.5), (1.0, 1.0))):
            for i, inst in enumerate(instances):
                x = states[i] if stage == 0 else states[i] + weight * h * stages[i][-1]
                stages[i].append(derivative(inst, t + dt * h, x, arrays[i]))
        for i in range(len(instances)):
            k1, k2, k3, k4 = stages[i]
            states[i] = states[i] + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            history[i].append(states[i].copy())
    return [np.array(h_) for h_ in history]


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_model_exchange_instances_are_independent(oscillator, export_cache, fmi_version):
    path = export_cache(oscillator, "osc", fmi_version, "me")

    def start(inst, settings):
        inst.set(**settings)
        inst.initialize()
        if inst.fmi3:
            inst.fmu.updateDiscreteStates()
        else:
            inst.fmu.newDiscreteStates()
        inst.fmu.enterContinuousTimeMode()

    alone = []
    for settings in SETTINGS:
        inst = Instance(path, "me")
        start(inst, settings)
        alone.append(_rk4([inst], 300, 0.01))
        inst.free()
    pair = [Instance(path, "me", f"instance{i}") for i in range(2)]
    for inst, settings in zip(pair, SETTINGS, strict=True):
        start(inst, settings)
    together = _rk4(pair, 300, 0.01)
    for inst in pair:
        inst.free()
    assert not np.allclose(alone[0][0], alone[1][0])
    for a, b in zip(alone, together, strict=True):
        assert np.array_equal(a[0], b)


# ------------------------------------------------------------------------------------------
# errors are statuses, not crashes

def test_co_simulation_calling_sequence_and_value_errors(oscillator, export_cache):
    inst = Instance(export_cache(oscillator, "osc", "2.0", "cs"), "cs")
    fmu, vr = inst.fmu, inst.vr
    inst.expect_error(fmu.doStep, 0.0, 0.1, match="fmi2DoStep must not be called in state "
                                                   "Instantiated")
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    inst.expect_error(fmu.doStep, 0.0, 0.1, match="must not be called in state "
                                                   "Initialization Mode")
    inst.expect_error(fmu.exitInitializationMode, match="fmi2ExitInitializationMode must not "
                                                        "be called in state Instantiated")

    def ready() -> None:
        inst.initialize()

    ready()
    inst.expect_error(fmu.setReal, [vr["der(mass.velocity)"]], [1.0],
                      match="der(mass.velocity) is computed by the FMU")
    ready()
    inst.expect_error(fmu.setReal, [vr["sensor.energy"]], [1.0],
                      match="sensor.energy is computed by the FMU")
    ready()
    inst.expect_error(fmu.setReal, [vr["time"]], [1.0], match="time is the independent")
    ready()
    inst.expect_error(fmu.setReal, [vr["force"]], [float("nan")], match="force = nan rejected")
    ready()
    inst.expect_error(fmu.setReal, [vr["spring.stiffness"]], [float("inf")],
                      match="spring.stiffness = inf rejected")
    ready()
    inst.expect_error(fmu.setReal, [vr["spring.stiffness"]], [-2.0],
                      match="spring.stiffness = -2 is outside its valid range [0, 1000]")
    ready()
    inst.expect_error(fmu.setReal, [vr["mass.position"]], [0.3],
                      match="mass.position can only be set before initialization ends")
    ready()
    inst.expect_error(fmu.getReal, [9999], match="no Float64/Real variable with value "
                                                 "reference 9999")
    ready()
    inst.expect_error(fmu.doStep, 0.5, 0.1, match="communication point 0.5")
    ready()
    inst.expect_error(fmu.doStep, 0.0, -0.1, match="step positive")
    # a rejected call changes nothing: the force is still its old value
    ready()
    fmu.setReal([vr["force"]], [2.0])
    with pytest.raises(FMICallException):
        fmu.setReal([vr["force"], vr["spring.stiffness"]], [3.0, float("nan")])
    assert fmu.getReal([vr["force"]]) == [2.0]
    # and an instance in the error state refuses to go on until reset
    with pytest.raises(FMICallException):
        fmu.doStep(0.0, 0.1)
    fmu.reset()
    ready()
    fmu.doStep(0.0, 0.1)
    inst.free()


def test_model_exchange_errors(oscillator, export_cache):
    inst = Instance(export_cache(oscillator, "osc", "2.0", "me"), "me")
    fmu, vr = inst.fmu, inst.vr
    x = (ctypes.c_double * 2)(0.1, float("nan"))
    inst.expect_error(fmu.setTime, 0.5, match="fmi2SetTime must not be called in state "
                                              "Instantiated")

    def continuous() -> None:
        inst.initialize()
        fmu.newDiscreteStates()
        fmu.enterContinuousTimeMode()

    continuous()
    inst.expect_error(fmu.setContinuousStates, x, 2, match="mass.velocity = nan rejected")
    continuous()
    inst.expect_error(fmu.setContinuousStates, x, 1, match="expected 2 states, got 1")
    continuous()
    inst.expect_error(fmu.setReal, [vr["mass.position"]], [0.3],
                      match="use SetContinuousStates")
    continuous()
    inst.expect_error(fmu.setReal, [vr["spring.stiffness"]], [3.0],
                      match="only be changed in Event Mode")
    continuous()
    inst.expect_error(fmu.setTime, float("inf"), match="time inf is not finite")
    inst.free()
    md = fmpy.read_model_description(str(export_cache(oscillator, "osc", "2.0", "me")))
    wrong = FMU2Model(guid="{00000000-0000-0000-0000-000000000000}",
                      unzipDirectory=fmpy.extract(str(export_cache(oscillator, "osc", "2.0",
                                                                   "me"))),
                      modelIdentifier=md.modelExchange.modelIdentifier)
    with pytest.raises(Exception, match="Failed to instantiate"):
        wrong.instantiate()


def test_fmi3_errors(oscillator, export_cache):
    inst = Instance(export_cache(oscillator, "osc", "3.0", "cs"), "cs")
    fmu, vr = inst.fmu, inst.vr
    inst.expect_error(fmu.doStep, 0.0, 0.1, match="fmi3DoStep must not be called in state "
                                                   "Instantiated")
    inst.initialize()
    inst.expect_error(fmu.setFloat64, [vr["force"]], [float("nan")],
                      match="force = nan rejected")
    inst.initialize()
    inst.expect_error(fmu.setFloat64, [vr["der(mass.position)"]], [1.0],
                      match="computed by the FMU")
    inst.initialize()
    inst.expect_error(fmu.getInt32, [0], match="no Int32 variables")
    inst.free()


def test_fmi3_co_simulation_with_event_mode(oscillator, export_cache):
    """With eventModeUsed the instance leaves initialization in Event Mode."""
    path = export_cache(oscillator, "osc", "3.0", "cs")
    md = fmpy.read_model_description(str(path))
    messages = []
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(path)),
                    modelIdentifier=md.coSimulation.modelIdentifier)
    fmu.instantiate(eventModeUsed=True,
                    logMessage=lambda env, status, category, message: messages.append(
                        message.decode()))
    fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()
    with pytest.raises(FMICallException):
        fmu.doStep(0.0, 0.1)
    assert "fmi3DoStep must not be called in state Event Mode" in messages[-1]
    fmu.reset()
    fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()
    assert fmu.updateDiscreteStates()[0] is False
    fmu.enterStepMode()
    for k in range(10):
        fmu.doStep(k * 0.1, 0.1)
    fmu.enterEventMode()
    fmu.enterStepMode()
    assert fmu.doStep(1.0, 0.1)[3] == pytest.approx(1.1)
    fmu.terminate()
    fmu.freeInstance()


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_declared_ranges_include_their_bounds(oscillator, export_cache, fmi_version):
    # FMI 2.0 section 2.2.7 and FMI 3.0's variable attributes: a value is valid when
    # min <= value <= max. spring.stiffness is declared in [0, 1000] (its range in the model,
    # the error message of `test_co_simulation_calling_sequence_and_value_errors`),
    # cosim.tolerance in [1e-12, 1] (`export_fmu` refuses a default tolerance outside it).
    path = export_cache(oscillator, "osc", fmi_version, "cs")
    declared = {v.name: (float(v.min), float(v.max))
                for v in fmpy.read_model_description(str(path)).modelVariables
                if v.name in ("spring.stiffness", "cosim.tolerance")}
    assert declared == {"spring.stiffness": (0.0, 1000.0), "cosim.tolerance": (1e-12, 1.0)}
    for tolerance in (1e-12, 1.0):
        inst = Instance(path, "cs")
        inst.set(spring__stiffness=0.0)  # an error status would raise FMICallException
        inst.set(spring__stiffness=1000.0)
        if inst.fmi3:
            inst.fmu.enterInitializationMode(tolerance=tolerance, startTime=0.0)
        else:
            inst.fmu.setupExperiment(tolerance=tolerance, startTime=0.0)
            inst.fmu.enterInitializationMode()
        inst.fmu.exitInitializationMode()
        assert inst.get("spring.stiffness", "cosim.tolerance") == [1000.0, tolerance]
        inst.free()


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_model_exchange_fmu_refuses_a_co_simulation_instance(oscillator, export_cache,
                                                             fmi_version):
    # An FMU exported for model exchange only has no co-simulation interface to instantiate
    # (FMI 2.0 fmi2Instantiate / FMI 3.0 fmi3InstantiateCoSimulation return NULL).
    path = export_cache(oscillator, "osc", fmi_version, "me")
    md = fmpy.read_model_description(str(path))
    assert md.coSimulation is None
    slave = (FMU3Slave if fmi_version == "3.0" else FMU2Slave)(
        guid=md.guid, unzipDirectory=fmpy.extract(str(path)),
        modelIdentifier=md.modelExchange.modelIdentifier, instanceName="slave")
    with pytest.raises(Exception, match="Failed to instantiate"):
        slave.instantiate()


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_a_step_of_exactly_the_internal_step_limit_is_taken(oscillator, export_cache,
                                                             fmi_version):
    # A step that needs more than 10^6 internal steps of cosim.max_step fails at once
    # (README, co-simulation wrapper edges); one of exactly 10^6 is taken. max_step = 2^-20 s
    # makes both the step and their ratio exact in binary.
    limit, max_step = 1_000_000, 2.0**-20
    inst = Instance(export_cache(oscillator, "osc", fmi_version, "cs"), "cs")
    inst.set(cosim__max_step=max_step)
    inst.initialize()
    inst.fmu.doStep(0.0, limit * max_step)
    assert inst.get("time") == [limit * max_step]
    inst.expect_error(inst.fmu.doStep, limit * max_step,
                      np.nextafter(limit * max_step, np.inf),
                      match="needs more than 1000000 internal steps")
    inst.free()


# ------------------------------------------------------------------------------------------
# FMU state, directional derivatives, tunable parameters

def _wrapper_modes() -> dict[str, int]:
    """The wrapper's modes by name and number, read from enum Mode of hc_instance.h."""
    import re

    from hydrocomp.fmu import templates

    header = (Path(templates.__file__).parent / "hc_instance.h").read_text()
    body = re.search(r"typedef enum \{(.*?)\} Mode;", header, re.S).group(1)
    names = [re.sub(r"\s*=.*", "", n.strip()) for n in body.split(",") if n.strip()]
    assert names[0] == "MODE_INSTANTIATED" and "= 0" in body  # numbered from 0 in order
    return {name: number for number, name in enumerate(names)}


_MODES = _wrapper_modes()
MODE_STEP, MODE_ERROR = _MODES["MODE_STEP"], _MODES["MODE_ERROR"]

@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_fmu_state_is_saved_restored_and_serialized(oscillator, export_cache, fmi_version):
    inst = Instance(export_cache(oscillator, "osc", fmi_version, "cs"), "cs")
    fmu = inst.fmu
    inst.initialize()
    for k in range(10):
        fmu.doStep(k * 0.1, 0.1)
    get_state = fmu.getFMUState if inst.fmi3 else fmu.getFMUstate
    set_state = fmu.setFMUState if inst.fmi3 else fmu.setFMUstate
    serialize = fmu.serializeFMUState if inst.fmi3 else fmu.serializeFMUstate
    deserialize = fmu.deserializeFMUState if inst.fmi3 else fmu.deSerializeFMUstate
    saved = get_state()
    data = serialize(saved)
    at_save = inst.get("mass.position", "mass.velocity", "time")
    inst.set(force=1.0)
    for k in range(10, 20):
        fmu.doStep(k * 0.1, 0.1)
    first = inst.get("mass.position", "mass.velocity", "time")
    set_state(saved)
    assert inst.get("time") == [pytest.approx(1.0)]
    inst.set(force=1.0)
    for k in range(10, 20):
        fmu.doStep(k * 0.1, 0.1)
    assert inst.get("mass.position", "mass.velocity", "time") == first
    restored = deserialize(bytes(data))
    set_state(restored)
    # the deserialized state is the saved one: states and time exactly, and it goes on
    # the same way
    assert inst.get("mass.position", "mass.velocity", "time") == at_save
    assert at_save != first
    inst.set(force=1.0)
    for k in range(10, 20):
        fmu.doStep(k * 0.1, 0.1)
    assert inst.get("mass.position", "mass.velocity", "time") == first
    # Bytes of the right size that the FMU did not write are refused: all zeros (what a
    # freed state's tag is reset to), or small integers where the state's tag is kept.
    for forged in (b"\0" * len(data), (1).to_bytes(4, "little") + b"\0" * (len(data) - 4)):
        with pytest.raises(FMICallException):
            deserialize(forged)
    # The mode follows the tag (hc_instance.h: Values, Mode): Step Mode when saved. The last
    # mode, Error, is a mode a state can hold; one past it is not.
    data = bytes(data)
    assert int.from_bytes(data[4:8], "little") == MODE_STEP
    for mode, accepted in ((MODE_ERROR, True), (MODE_ERROR + 1, False)):
        forged = data[:4] + mode.to_bytes(4, "little") + data[8:]
        if accepted:
            set_state(deserialize(forged))
            with pytest.raises(FMICallException):  # the instance is in Error now
                fmu.doStep(1.0, 0.1)
        else:
            with pytest.raises(FMICallException):
                deserialize(forged)
    inst.free()


def test_a_zeroed_buffer_is_no_state_even_for_a_token_hashing_to_zero(oscillator, tmp_path,
                                                                     monkeypatch):
    """The state tag is a hash of the model's token, forced odd: a token whose hash begins
    with 28 zero bits (about one model in 2^28) would otherwise get the tag 0, which a
    zeroed buffer, or a freed state whose tag is reset, carries."""
    import hashlib

    from hydrocomp.fmu import export

    class ZeroHash:
        """sha256 whose hex digest is all zeros (the export's other hashes too)."""

        def __init__(self, data: bytes = b"") -> None:
            self.real = hashlib.sha256(data)

        def update(self, data: bytes) -> None:
            self.real.update(data)

        def hexdigest(self) -> str:
            return "0" * 64

        def digest(self) -> bytes:
            return self.real.digest()

    monkeypatch.setattr(export, "hashlib", type("H", (), {"sha256": ZeroHash}))
    path = export.export_fmu(oscillator, tmp_path / "zero.fmu", "2.0", "cs")
    inst = Instance(path, "cs")
    inst.initialize()
    data = inst.fmu.serializeFMUstate(inst.fmu.getFMUstate())
    assert int.from_bytes(bytes(data)[:4], "little") == 1  # the tag: 0 | 1
    with pytest.raises(FMICallException):
        inst.fmu.deSerializeFMUstate(b"\0" * len(data))
    inst.free()


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_freeing_an_fmu_state_returns_a_null_pointer(oscillator, export_cache, fmi_version):
    # FMI 2.0 section 2.1.8, fmi2FreeFMUstate: "If a null pointer is provided, the call is
    # ignored. The function returns a null pointer in argument FMUstate." (fmi3FreeFMUState
    # alike.) FMPy passes the state by reference, so the caller's pointer is the returned one.
    inst = Instance(export_cache(oscillator, "osc", fmi_version, "cs"), "cs")
    inst.initialize()
    get_state = inst.fmu.getFMUState if inst.fmi3 else inst.fmu.getFMUstate
    free_state = inst.fmu.freeFMUState if inst.fmi3 else inst.fmu.freeFMUstate
    state = get_state()
    assert state.value is not None
    free_state(state)
    assert state.value is None
    free_state(state)  # a null pointer: ignored, no error status
    inst.free()


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_directional_derivatives_are_the_jacobian(oscillator, export_cache, fmi_version):
    inst = Instance(export_cache(oscillator, "osc", fmi_version, "me"), "me")
    inst.set(mass__position=0.7, mass__velocity=-0.3, force=0.4, spring__stiffness=5.0)
    inst.initialize()
    unknowns = ["der(mass.position)", "der(mass.velocity)", "sensor.position", "sensor.energy"]
    knowns = ["mass.position", "mass.velocity", "force"]
    ode, _, y = oscillator.closed_form()
    jacobian = ca.Function("J", [oscillator.t, oscillator.x, oscillator.u, oscillator.p],
                           [ca.jacobian(ca.vertcat(ode, y),
                                        ca.vertcat(oscillator.x, oscillator.u))])
    expected = np.array(jacobian(0.0, [0.7, -0.3], [0.4], [5.0, 0.5]))
    for j, known in enumerate(knowns):
        refs_u = [inst.vr[n] for n in unknowns]
        column = inst.fmu.getDirectionalDerivative(refs_u, [inst.vr[known]], [1.0])
        assert np.allclose(column, expected[:, j], rtol=1e-12, atol=1e-12)
    inst.free()


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_derivatives_of_another_size_than_the_states_are_refused(oscillator, export_cache,
                                                                 fmi_version):
    """The oscillator has 2 states: asking for 1 or 3 derivatives, into a buffer large
    enough, is an error (FMI 2.0 fmi2GetDerivatives: nx must be the number of states)."""
    inst = Instance(export_cache(oscillator, "osc", fmi_version, "me"), "me")
    inst.initialize()
    get = inst.fmu.getContinuousStateDerivatives if inst.fmi3 else inst.fmu.getDerivatives
    buffer = (ctypes.c_double * 3)()
    get(buffer, 2)  # the right size
    for n in (1, 3):
        with pytest.raises(FMICallException):
            get(buffer, n)
    inst.free()


def test_tunable_parameter_changed_between_steps(oscillator, export_cache):
    inst = Instance(export_cache(oscillator, "osc", "2.0", "cs"), "cs")
    inst.initialize()
    h, grid = 0.05, np.linspace(0.0, 2.0, 41)
    positions = [inst.get("mass.position")[0]]
    for k in range(40):
        if k == 20:
            inst.set(spring__stiffness=12.0)
        inst.fmu.doStep(k * h, h)
        positions.append(inst.get("mass.position")[0])
    inst.free()
    first = reference_solution(oscillator, grid[:21], lambda t: [0.0], oscillator.p0,
                               oscillator.x0, outputs_use="previous")
    x1 = np.array([first["mass.position"][-1], first["mass.velocity"][-1]])
    second = reference_solution(oscillator, grid[20:], lambda t: [0.0], np.array([12.0, 0.5]),
                                x1, outputs_use="previous")
    reference = np.concatenate([first["mass.position"], second["mass.position"][1:]])
    assert relative_error(np.array(positions), reference) < 1e-4


# ------------------------------------------------------------------------------------------
# memory

DRIVER = r"""
#include <stdio.h>
#include <string.h>
#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c,
                   fmi2String m, ...) { (void)e; (void)n; (void)s; (void)c; (void)m; }

int main(int argc, char **argv)
{
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference k = (fmi2ValueReference)atoi(argv[2]);
    fmi2ValueReference force = (fmi2ValueReference)atoi(argv[3]);
    fmi2Real value, nan = 0.0 / 0.0;
    fmi2FMUstate state = NULL;
    size_t size;
    fmi2Byte buffer[4096];
    int i, failures = 0;
    fmi2Component a = fmi2Instantiate("a", fmi2CoSimulation, argv[1], "", &cb, 0, 0);
    fmi2Component b = fmi2Instantiate("b", fmi2CoSimulation, argv[1], "", &cb, 0, 0);
    (void)argc;
    failures += fmi2DoStep(a, 0.0, 0.1, 1) != fmi2Error;
    fmi2Reset(a);
    value = 9.0;
    fmi2SetReal(b, &k, 1, &value);
    failures += fmi2SetReal(b, &force, 1, &nan) != fmi2Error;
    fmi2Reset(b);
    fmi2SetReal(b, &k, 1, &value);
    for (i = 0; i < 2; i++) {
        fmi2Component c = i ? b : a;
        fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0);
        fmi2EnterInitializationMode(c);
        fmi2ExitInitializationMode(c);
    }
    for (i = 0; i < 50; i++) {
        failures += fmi2DoStep(a, i * 0.1, 0.1, 1) != fmi2OK;
        failures += fmi2DoStep(b, i * 0.1, 0.1, 1) != fmi2OK;
    }
    fmi2GetFMUstate(a, &state);
    fmi2SerializedFMUstateSize(a, state, &size);
    fmi2SerializeFMUstate(a, state, buffer, size);
    fmi2FreeFMUstate(a, &state);
    fmi2DeSerializeFMUstate(a, buffer, size, &state);
    fmi2SetFMUstate(a, state);
    fmi2FreeFMUstate(a, &state);
    fmi2Terminate(a);
    fmi2Terminate(b);
    fmi2FreeInstance(a);
    fmi2FreeInstance(b);
    printf("failures %d\n", failures);
    return failures;
}
"""


@pytest.mark.slow
def test_no_leaks_or_invalid_accesses_under_valgrind(oscillator, export_cache, tmp_path):
    valgrind, cc = shutil.which("valgrind"), shutil.which("cc") or shutil.which("gcc")
    if valgrind is None or cc is None:
        pytest.skip("needs valgrind and a C compiler")
    path = export_cache(oscillator, "osc", "2.0", "cs")
    unzipdir = Path(fmpy.extract(str(path), str(tmp_path / "fmu")))
    md = fmpy.read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    (tmp_path / "driver.c").write_text(DRIVER)
    library = unzipdir / "binaries" / "linux64" / "oscillator.so"
    subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-o", str(tmp_path / "driver"),
                    str(tmp_path / "driver.c"), "-I", str(unzipdir / "sources"),
                    str(library), f"-Wl,-rpath,{library.parent}"], check=True)
    run = subprocess.run([valgrind, "--leak-check=full", "--errors-for-leak-kinds=all",
                          "--error-exitcode=99", str(tmp_path / "driver"), md.guid,
                          str(vr["spring.stiffness"]), str(vr["force"])],
                         capture_output=True, text=True, env={**os.environ, "LC_ALL": "C"})
    assert run.returncode == 0, run.stderr[-3000:]
    assert "failures 0" in run.stdout
    assert "All heap blocks were freed" in run.stderr


def test_free_instance_releases_memory(oscillator, export_cache):
    """Instantiate and free 20000 instances through ctypes: resident memory stays flat."""
    path = export_cache(oscillator, "osc", "2.0", "cs")
    md = fmpy.read_model_description(str(path))
    unzipdir = fmpy.extract(str(path))
    library = ctypes.CDLL(os.path.join(unzipdir, "binaries", "linux64", "oscillator.so"))
    library.fmi2Instantiate.restype = ctypes.c_void_p
    library.fmi2FreeInstance.argtypes = [ctypes.c_void_p]
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(lambda *args: None)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)

    def resident_pages() -> int:
        return int(Path("/proc/self/statm").read_text().split()[1])

    def cycle(n: int) -> None:
        for _ in range(n):
            c = library.fmi2Instantiate(b"i", 1, md.guid.encode(), b"", byref(callbacks), 0, 0)
            assert c
            library.fmi2FreeInstance(c)

    cycle(1000)
    before = resident_pages()
    cycle(20000)
    assert resident_pages() - before < 2000  # pages; a leak of one instance each is ~25000
