"""The FMI calling-sequence rules as data, and a crash-safe driver that measures them.

`TABLE_2` and `TABLE_3` give, for every function of the FMI 2.0 and FMI 3.0 C APIs and every
state an instance can be in, the status the standard prescribes for a call with valid
arguments. The sources are the standards' own state descriptions:

- FMI 2.0.4, section 3.2.3 (model exchange: the table of functions against the states
  Instantiated, Initialization Mode, Event Mode, Continuous-Time Mode, Terminated, Error)
  and section 4.2.4 (co-simulation: the same with slaveStepComplete, which is ``step``
  here). A call that the table does not allow in the current state is an error
  (``fmi2Error``).
- FMI 3.0.2, section 2.3 (common states: the "Allowed Function Calls" of Instantiated,
  Initialization Mode, Event Mode, Terminated and of the super states FMU State Setable and
  Initialized), 3.2 (Continuous-Time Mode) and 4.2 (Step Mode). FMI 3.0 has no Error state:
  after ``fmi3Error`` the instance is in Terminated (section 2.3, super state FMU State
  Setable), so the ``error`` column of `TABLE_3` is the Terminated column.

Functions for features the exported FMUs declare absent (FMI 2.0 ``canInterpolateInputs``,
``maxOutputDerivativeOrder = 0``, asynchronous steps; FMI 3.0 clocks, structural parameters,
``providesEvaluateDiscreteStates``, adjoint derivatives, scheduled execution) must not be
called at all, so their row is ``Error`` in every state; where the call passes zero variables
(``nvr = 0``) of a type the FMU has none of, it is a legal no-op in the states the standard
allows the function, which gives ``OK``.

Run as a script (``python fmi_state_machine.py SPEC_JSON``), it calls every function in
every state, each call in a forked child process that first drives a fresh instance into
the state, so that a crash or a hang costs one cell, not the run. It prints a JSON object
``{state: {function: status}}`` where a status is ``OK``, ``Warning``, ``Discard``,
``Error``, ``Fatal``, ``crash`` (a signal), ``hang`` or ``unreachable`` (the calls that lead
to the state did not answer as the standard prescribes).
"""

from __future__ import annotations

import ctypes
import json
import os
import signal
import sys
from ctypes import POINTER, byref, c_bool, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p

STATES = ("instantiated", "initialization", "event", "continuous", "step", "terminated",
          "error")
STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")

#: the states of each interface's state machine (FMI 3.0 co-simulation with eventModeUsed)
INTERFACE_STATES = {
    ("2.0", "me"): ("instantiated", "initialization", "event", "continuous", "terminated",
                    "error"),
    ("2.0", "cs"): ("instantiated", "initialization", "step", "terminated", "error"),
    ("3.0", "me"): ("instantiated", "initialization", "event", "continuous", "terminated",
                    "error"),
    ("3.0", "cs"): ("instantiated", "initialization", "event", "step", "terminated", "error"),
}

ALL = frozenset(STATES)
NONE: frozenset[str] = frozenset()


def _s(*states: str) -> frozenset[str]:
    assert set(states) <= ALL, states
    return frozenset(states)


# ------------------------------------------------------------------------------------------
# FMI 2.0: function -> (interfaces, states where the call is allowed, status when allowed)

_INIT_ON = _s("initialization", "event", "continuous", "step", "terminated", "error")
_FMU_STATE_2 = ALL  # section 3.2.3 / 4.2.4: every state between instantiation and free
TABLE_2: dict[str, tuple[frozenset[str], frozenset[str], str]] = {
    "fmi2SetDebugLogging": (frozenset({"me", "cs"}), ALL, "OK"),
    "fmi2SetupExperiment": (frozenset({"me", "cs"}), _s("instantiated"), "OK"),
    "fmi2EnterInitializationMode": (frozenset({"me", "cs"}), _s("instantiated"), "OK"),
    "fmi2ExitInitializationMode": (frozenset({"me", "cs"}), _s("initialization"), "OK"),
    "fmi2Terminate": (frozenset({"me", "cs"}), _s("event", "continuous", "step"), "OK"),
    "fmi2Reset": (frozenset({"me", "cs"}), ALL, "OK"),
    "fmi2GetReal": (frozenset({"me", "cs"}), _INIT_ON, "OK"),
    "fmi2GetInteger": (frozenset({"me", "cs"}), _INIT_ON, "OK"),
    "fmi2GetBoolean": (frozenset({"me", "cs"}), _INIT_ON, "OK"),
    "fmi2GetString": (frozenset({"me", "cs"}), _INIT_ON, "OK"),
    "fmi2SetReal": (frozenset({"me", "cs"}),
                    _s("instantiated", "initialization", "event", "continuous", "step"), "OK"),
    "fmi2SetInteger": (frozenset({"me", "cs"}),
                       _s("instantiated", "initialization", "event", "step"), "OK"),
    "fmi2SetBoolean": (frozenset({"me", "cs"}),
                       _s("instantiated", "initialization", "event", "step"), "OK"),
    "fmi2SetString": (frozenset({"me", "cs"}),
                      _s("instantiated", "initialization", "event", "step"), "OK"),
    "fmi2GetFMUstate": (frozenset({"me", "cs"}), _FMU_STATE_2, "OK"),
    "fmi2SetFMUstate": (frozenset({"me", "cs"}), _FMU_STATE_2, "OK"),
    "fmi2FreeFMUstate": (frozenset({"me", "cs"}), _FMU_STATE_2, "OK"),
    "fmi2SerializedFMUstateSize": (frozenset({"me", "cs"}), _FMU_STATE_2, "OK"),
    "fmi2SerializeFMUstate": (frozenset({"me", "cs"}), _FMU_STATE_2, "OK"),
    "fmi2DeSerializeFMUstate": (frozenset({"me", "cs"}), _FMU_STATE_2, "OK"),
    "fmi2GetDirectionalDerivative": (frozenset({"me", "cs"}), _INIT_ON, "OK"),
    # model exchange, section 3.2.3
    "fmi2EnterEventMode": (frozenset({"me"}), _s("event", "continuous"), "OK"),
    "fmi2NewDiscreteStates": (frozenset({"me"}), _s("event"), "OK"),
    "fmi2EnterContinuousTimeMode": (frozenset({"me"}), _s("event"), "OK"),
    "fmi2CompletedIntegratorStep": (frozenset({"me"}), _s("continuous"), "OK"),
    "fmi2SetTime": (frozenset({"me"}), _s("event", "continuous"), "OK"),
    "fmi2SetContinuousStates": (frozenset({"me"}), _s("continuous"), "OK"),
    "fmi2GetEventIndicators": (frozenset({"me"}),
                               _s("initialization", "event", "continuous", "terminated",
                                  "error"), "OK"),
    "fmi2GetContinuousStates": (frozenset({"me"}),
                                _s("initialization", "event", "continuous", "terminated",
                                   "error"), "OK"),
    "fmi2GetDerivatives": (frozenset({"me"}),
                           _s("event", "continuous", "terminated", "error"), "OK"),
    "fmi2GetNominalsOfContinuousStates": (frozenset({"me"}),
                                          _s("instantiated", "event", "continuous",
                                             "terminated", "error"), "OK"),
    # co-simulation, section 4.2.4; the FMUs declare canInterpolateInputs = false and
    # maxOutputDerivativeOrder = 0 (section 4.3.1), so the two derivative calls are never
    # allowed; steps are synchronous, so there is never a pending step to cancel.
    "fmi2SetRealInputDerivatives": (frozenset({"cs"}), NONE, "OK"),
    "fmi2GetRealOutputDerivatives": (frozenset({"cs"}), NONE, "OK"),
    "fmi2DoStep": (frozenset({"cs"}), _s("step"), "OK"),
    "fmi2CancelStep": (frozenset({"cs"}), NONE, "OK"),
    # fmi2GetStatus(fmi2DoStepStatus) and the other kinds without a pending step: the
    # status is not available, which section 4.2.3 answers with fmi2Discard.
    "fmi2GetStatus": (frozenset({"cs"}), _s("step", "terminated"), "Discard"),
    "fmi2GetRealStatus": (frozenset({"cs"}), _s("step", "terminated"), "OK"),
    "fmi2GetIntegerStatus": (frozenset({"cs"}), _s("step", "terminated"), "Discard"),
    "fmi2GetBooleanStatus": (frozenset({"cs"}), _s("step", "terminated"), "OK"),
    "fmi2GetStringStatus": (frozenset({"cs"}), _s("step", "terminated"), "Discard"),
}

# ------------------------------------------------------------------------------------------
# FMI 3.0 (error = Terminated, see the module docstring)

_ANY3 = ALL
# Instantiated: "get variable start values" (the state's table in section 2.3)
_GET3 = ALL
_DERIVATIVES3 = _s("initialization", "event", "continuous", "step", "terminated", "error")
_SET3 = _s("instantiated", "initialization", "event", "continuous", "step")
_SET3_DISCRETE = _s("instantiated", "initialization", "event", "step")
_ME_EVAL3 = _s("initialization", "event", "continuous", "terminated", "error")
_BOTH = frozenset({"me", "cs"})
TABLE_3: dict[str, tuple[frozenset[str], frozenset[str], str]] = {
    "fmi3SetDebugLogging": (_BOTH, _ANY3, "OK"),
    "fmi3EnterInitializationMode": (_BOTH, _s("instantiated"), "OK"),
    "fmi3ExitInitializationMode": (_BOTH, _s("initialization"), "OK"),
    "fmi3EnterEventMode": (_BOTH, _s("continuous", "step"), "OK"),
    "fmi3Terminate": (_BOTH, _s("event", "continuous", "step"), "OK"),
    "fmi3Reset": (_BOTH, _ANY3, "OK"),
    "fmi3GetFloat64": (_BOTH, _GET3, "OK"),
    "fmi3SetFloat64": (_BOTH, _SET3, "OK"),
    **{f"fmi3Get{t}": (_BOTH, _GET3, "OK") for t in (
        "Float32", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64",
        "Boolean", "String", "Binary")},
    # only continuous-time Float64 inputs and states may be set in Continuous-Time Mode
    "fmi3SetFloat32": (_BOTH, _SET3, "OK"),
    **{f"fmi3Set{t}": (_BOTH, _SET3_DISCRETE, "OK") for t in (
        "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64", "Boolean",
        "String", "Binary")},
    "fmi3GetNumberOfVariableDependencies": (_BOTH, _DERIVATIVES3, "OK"),
    "fmi3GetVariableDependencies": (_BOTH, _DERIVATIVES3, "OK"),
    "fmi3GetFMUState": (_BOTH, _ANY3, "OK"),
    "fmi3SetFMUState": (_BOTH, _ANY3, "OK"),
    "fmi3FreeFMUState": (_BOTH, _ANY3, "OK"),
    "fmi3SerializedFMUStateSize": (_BOTH, _ANY3, "OK"),
    "fmi3SerializeFMUState": (_BOTH, _ANY3, "OK"),
    "fmi3DeserializeFMUState": (_BOTH, _ANY3, "OK"),
    "fmi3GetDirectionalDerivative": (_BOTH, _DERIVATIVES3, "OK"),
    # declared absent: adjoint derivatives (providesAdjointDerivatives = false), structural
    # parameters (Configuration Mode must not be entered without them), evaluate-discrete-
    # states (providesEvaluateDiscreteStates = false), scheduled execution
    "fmi3GetAdjointDerivative": (_BOTH, NONE, "OK"),
    "fmi3EnterConfigurationMode": (_BOTH, NONE, "OK"),
    "fmi3ExitConfigurationMode": (_BOTH, NONE, "OK"),
    "fmi3EvaluateDiscreteStates": (_BOTH, NONE, "OK"),
    "fmi3ActivateModelPartition": (_BOTH, NONE, "OK"),
    # clocks, with zero clock references (the FMUs have no clocks)
    "fmi3GetClock": (_BOTH, _s("event"), "OK"),
    "fmi3SetClock": (_BOTH, _s("event"), "OK"),
    "fmi3GetIntervalDecimal": (_BOTH, _s("initialization", "event"), "OK"),
    "fmi3GetIntervalFraction": (_BOTH, _s("initialization", "event"), "OK"),
    "fmi3SetIntervalDecimal": (_BOTH, _s("initialization"), "OK"),
    "fmi3SetIntervalFraction": (_BOTH, _s("initialization"), "OK"),
    "fmi3GetShiftDecimal": (_BOTH, _s("initialization"), "OK"),
    "fmi3GetShiftFraction": (_BOTH, _s("initialization"), "OK"),
    "fmi3SetShiftDecimal": (_BOTH, _s("initialization"), "OK"),
    "fmi3SetShiftFraction": (_BOTH, _s("initialization"), "OK"),
    "fmi3UpdateDiscreteStates": (_BOTH, _s("event"), "OK"),
    # model exchange, section 3.2 and the common states
    "fmi3EnterContinuousTimeMode": (frozenset({"me"}), _s("event"), "OK"),
    "fmi3CompletedIntegratorStep": (frozenset({"me"}), _s("continuous"), "OK"),
    "fmi3SetTime": (frozenset({"me"}), _s("continuous"), "OK"),
    "fmi3SetContinuousStates": (frozenset({"me"}), _s("continuous"), "OK"),
    "fmi3GetContinuousStateDerivatives": (frozenset({"me"}), _ME_EVAL3, "OK"),
    "fmi3GetEventIndicators": (frozenset({"me"}), _ME_EVAL3, "OK"),
    "fmi3GetContinuousStates": (frozenset({"me"}), _ME_EVAL3, "OK"),
    "fmi3GetNominalsOfContinuousStates": (frozenset({"me"}), _ME_EVAL3, "OK"),
    "fmi3GetNumberOfEventIndicators": (frozenset({"me"}), _s("instantiated", "event"), "OK"),
    "fmi3GetNumberOfContinuousStates": (frozenset({"me"}), _s("instantiated", "event"), "OK"),
    # co-simulation, section 4.2; maxOutputDerivativeOrder = 0
    "fmi3EnterStepMode": (frozenset({"cs"}), _s("event"), "OK"),
    "fmi3GetOutputDerivatives": (frozenset({"cs"}), NONE, "OK"),
    "fmi3DoStep": (frozenset({"cs"}), _s("step"), "OK"),
}


def expected(fmi_version: str, interface: str) -> dict[str, dict[str, str]]:
    """{state: {function: status}} the standard prescribes for one interface."""
    table = TABLE_2 if fmi_version == "2.0" else TABLE_3
    result: dict[str, dict[str, str]] = {}
    for state in INTERFACE_STATES[(fmi_version, interface)]:
        result[state] = {}
        for function, (interfaces, allowed, status) in table.items():
            ok = interface in interfaces and state in allowed
            result[state][function] = status if ok else "Error"
    return result


# ------------------------------------------------------------------------------------------
# the driver (runs in a child process of the test)

LOG2 = ctypes.CFUNCTYPE(None, c_void_p, c_char_p, c_int, c_char_p, c_char_p)
ALLOC2 = ctypes.CFUNCTYPE(c_void_p, c_size_t, c_size_t)
FREE2 = ctypes.CFUNCTYPE(None, c_void_p)
STEP_FINISHED2 = ctypes.CFUNCTYPE(None, c_void_p, c_int)
LOG3 = ctypes.CFUNCTYPE(None, c_void_p, c_int, c_char_p, c_char_p)


class Callbacks2(ctypes.Structure):
    _fields_ = [("logger", LOG2), ("allocateMemory", ALLOC2), ("freeMemory", FREE2),
                ("stepFinished", STEP_FINISHED2), ("componentEnvironment", c_void_p)]


_libc = ctypes.CDLL(None)
_libc.calloc.restype = c_void_p
_libc.calloc.argtypes = [c_size_t, c_size_t]
_libc.free.argtypes = [c_void_p]
_log2 = LOG2(lambda *args: None)
_log3 = LOG3(lambda *args: None)
_alloc2 = ALLOC2(lambda n, size: _libc.calloc(n, size))
_free2 = FREE2(lambda p: _libc.free(p))
_callbacks2 = Callbacks2(_log2, _alloc2, _free2, STEP_FINISHED2(), None)


class Driver:
    """Calls into one FMU binary; `spec` names the library, token and value references."""

    def __init__(self, spec: dict) -> None:
        self.spec = spec
        self.version = spec["fmi_version"]
        self.interface = spec["interface"]
        self.lib = ctypes.CDLL(spec["library"])
        for name in ("fmi2Instantiate", "fmi3InstantiateModelExchange",
                     "fmi3InstantiateCoSimulation"):
            if hasattr(self.lib, name):
                getattr(self.lib, name).restype = c_void_p
        self.nx = spec["nx"]
        self.i = None

    # -- helpers
    def f(self, name: str, *args, argtypes=None) -> int:
        function = getattr(self.lib, name)
        function.restype = c_int
        if argtypes is not None:
            function.argtypes = argtypes
        return function(self.i, *args)

    def vrs(self, *refs: int):
        return (c_uint * max(len(refs), 1))(*refs)

    def reals(self, *values: float, n: int | None = None):
        return (c_double * max(n or len(values), 1))(*values)

    # -- instantiation and driving into a state
    def instantiate(self) -> None:
        token = self.spec["token"].encode()
        resources = self.spec["resources"].encode()
        if self.version == "2.0":
            kind = 0 if self.interface == "me" else 1
            self.lib.fmi2Instantiate.argtypes = [c_char_p, c_int, c_char_p, c_char_p,
                                                 POINTER(Callbacks2), c_int, c_int]
            self.i = self.lib.fmi2Instantiate(b"table", kind, token, resources,
                                              byref(_callbacks2), 0, 0)
        elif self.interface == "me":
            self.lib.fmi3InstantiateModelExchange.argtypes = [
                c_char_p, c_char_p, c_char_p, c_bool, c_bool, c_void_p, LOG3]
            self.i = self.lib.fmi3InstantiateModelExchange(b"table", token, resources, False,
                                                           False, None, _log3)
        else:
            self.lib.fmi3InstantiateCoSimulation.argtypes = [
                c_char_p, c_char_p, c_char_p, c_bool, c_bool, c_bool, c_bool, c_void_p,
                c_size_t, c_void_p, LOG3, c_void_p]
            self.i = self.lib.fmi3InstantiateCoSimulation(b"table", token, resources, False,
                                                          False, True, False, None, 0, None,
                                                          _log3, None)
        if not self.i:
            raise RuntimeError("instantiation failed")
        self.i = c_void_p(self.i)  # a pointer, not a C int, when passed on

    def expect(self, status: int, wanted: int = 0) -> None:
        if status != wanted:
            raise _UnreachableError

    def enter_initialization(self) -> None:
        if self.version == "2.0":
            self.expect(self.f("fmi2SetupExperiment", 0, c_double(0.0), c_double(0.0), 0,
                               c_double(0.0)))
            self.expect(self.f("fmi2EnterInitializationMode"))
        else:
            self.expect(self.f("fmi3EnterInitializationMode", c_bool(False), c_double(0.0),
                               c_double(0.0), c_bool(False), c_double(0.0)))

    def drive(self, state: str) -> None:
        v2 = self.version == "2.0"
        p = "fmi2" if v2 else "fmi3"
        if state == "instantiated":
            return
        if state == "error":
            # an out-of-range value is an error (the value check, not the state check)
            self.enter_initialization()
            status = self.set_real(self.spec["vr_parameter"], float("nan"))
            self.expect(status, 3)
            return
        self.enter_initialization()
        if state == "initialization":
            return
        self.expect(self.f(f"{p}ExitInitializationMode"))
        # now Event Mode (ME, and FMI 3.0 CS with eventModeUsed) or Step Mode (FMI 2.0 CS)
        if state == "event":
            return
        if state == "continuous":
            self.new_discrete_states()
            self.expect(self.f(f"{p}EnterContinuousTimeMode"))
            return
        if state == "step":
            if not v2:
                self.new_discrete_states()
                self.expect(self.f("fmi3EnterStepMode"))
            return
        if state == "terminated":
            if not v2 and self.interface == "cs":
                self.expect(self.f("fmi3EnterStepMode"))
            self.expect(self.f(f"{p}Terminate"))
            return
        raise ValueError(state)

    def new_discrete_states(self) -> int:
        if self.version == "2.0":
            info = (ctypes.c_byte * 64)()
            return self.f("fmi2NewDiscreteStates", info)
        flags = [c_bool() for _ in range(5)]
        t = c_double()
        return self.f("fmi3UpdateDiscreteStates", *(byref(x) for x in flags[:5]), byref(t))

    def set_real(self, vr: int, value: float) -> int:
        name = "fmi2SetReal" if self.version == "2.0" else "fmi3SetFloat64"
        if self.version == "2.0":
            return self.f(name, self.vrs(vr), c_size_t(1), self.reals(value))
        return self.f(name, self.vrs(vr), c_size_t(1), self.reals(value), c_size_t(1))

    # -- one call with valid arguments
    def call(self, function: str, state: str, saved: c_void_p, blob: bytes) -> int:
        s = self.spec
        nx = self.nx
        # the variable that may be set in this state: a tunable parameter before the
        # simulation runs, an input afterwards
        settable = s["vr_parameter"] if state in ("instantiated", "initialization") \
            else s["vr_input"]
        size = c_size_t()
        if function.startswith("fmi2"):
            return self.call2(function, settable, saved, blob, nx, size)
        return self.call3(function, settable, saved, blob, nx, size)

    def call2(self, function, settable, saved, blob, nx, size) -> int:
        s = self.spec
        f = self.f
        zero = c_size_t(0)
        dummy = self.reals(0.0)
        calls = {
            "fmi2SetDebugLogging": lambda: f(function, 0, zero, None),
            "fmi2SetupExperiment": lambda: f(function, 0, c_double(0.0), c_double(0.0), 0,
                                             c_double(0.0)),
            "fmi2EnterInitializationMode": lambda: f(function),
            "fmi2ExitInitializationMode": lambda: f(function),
            "fmi2Terminate": lambda: f(function),
            "fmi2Reset": lambda: f(function),
            "fmi2GetReal": lambda: f(function, self.vrs(s["vr_state"]), c_size_t(1), dummy),
            "fmi2GetInteger": lambda: f(function, self.vrs(), zero, (c_int * 1)()),
            "fmi2GetBoolean": lambda: f(function, self.vrs(), zero, (c_int * 1)()),
            "fmi2GetString": lambda: f(function, self.vrs(), zero, (c_char_p * 1)()),
            "fmi2SetReal": lambda: f(function, self.vrs(settable), c_size_t(1),
                                     self.reals(s["value"][str(settable)])),
            "fmi2SetInteger": lambda: f(function, self.vrs(), zero, (c_int * 1)()),
            "fmi2SetBoolean": lambda: f(function, self.vrs(), zero, (c_int * 1)()),
            "fmi2SetString": lambda: f(function, self.vrs(), zero, (c_char_p * 1)()),
            "fmi2GetFMUstate": lambda: f(function, byref(c_void_p())),
            "fmi2SetFMUstate": lambda: f(function, saved),
            "fmi2FreeFMUstate": lambda: f(function, byref(saved)),
            "fmi2SerializedFMUstateSize": lambda: f(function, saved, byref(size)),
            "fmi2SerializeFMUstate": lambda: f(function, saved,
                                               ctypes.create_string_buffer(len(blob)),
                                               c_size_t(len(blob))),
            "fmi2DeSerializeFMUstate": lambda: f(function, blob, c_size_t(len(blob)),
                                                 byref(c_void_p())),
            "fmi2GetDirectionalDerivative": lambda: f(
                function, self.vrs(s["vr_derivative"]), c_size_t(1), self.vrs(s["vr_state"]),
                c_size_t(1), self.reals(1.0), self.reals(0.0)),
            "fmi2EnterEventMode": lambda: f(function),
            "fmi2NewDiscreteStates": lambda: self.new_discrete_states(),
            "fmi2EnterContinuousTimeMode": lambda: f(function),
            "fmi2CompletedIntegratorStep": lambda: f(function, 1, byref(c_int()),
                                                     byref(c_int())),
            "fmi2SetTime": lambda: f(function, c_double(0.0)),
            "fmi2SetContinuousStates": lambda: f(function, self.reals(*s["x0"]),
                                                 c_size_t(nx)),
            "fmi2GetEventIndicators": lambda: f(function, dummy, zero),
            "fmi2GetContinuousStates": lambda: f(function, self.reals(n=nx), c_size_t(nx)),
            "fmi2GetDerivatives": lambda: f(function, self.reals(n=nx), c_size_t(nx)),
            "fmi2GetNominalsOfContinuousStates": lambda: f(function, self.reals(n=nx),
                                                           c_size_t(nx)),
            "fmi2SetRealInputDerivatives": lambda: f(function, self.vrs(s["vr_input"]),
                                                     c_size_t(1), (c_int * 1)(1),
                                                     self.reals(0.0)),
            "fmi2GetRealOutputDerivatives": lambda: f(function, self.vrs(s["vr_output"]),
                                                      c_size_t(1), (c_int * 1)(1), dummy),
            "fmi2DoStep": lambda: f(function, c_double(0.0), c_double(0.01), 1),
            "fmi2CancelStep": lambda: f(function),
            "fmi2GetStatus": lambda: f(function, 0, byref(c_int())),  # fmi2DoStepStatus
            "fmi2GetRealStatus": lambda: f(function, 2, byref(c_double())),  # LastSuccessful
            "fmi2GetIntegerStatus": lambda: f(function, 0, byref(c_int())),
            "fmi2GetBooleanStatus": lambda: f(function, 3, byref(c_int())),  # fmi2Terminated
            "fmi2GetStringStatus": lambda: f(function, 1, byref(c_char_p())),  # Pending
        }
        return calls[function]()

    def call3(self, function, settable, saved, blob, nx, size) -> int:
        s = self.spec
        f = self.f
        zero = c_size_t(0)
        one = c_size_t(1)
        dummy = self.reals(0.0)
        empty = self.vrs()
        buffer = (ctypes.c_byte * 64)()
        calls = {
            "fmi3SetDebugLogging": lambda: f(function, c_bool(False), zero, None),
            "fmi3EnterInitializationMode": lambda: f(function, c_bool(False), c_double(0.0),
                                                     c_double(0.0), c_bool(False),
                                                     c_double(0.0)),
            "fmi3GetFloat64": lambda: f(function, self.vrs(s["vr_state"]), one, dummy, one),
            "fmi3SetFloat64": lambda: f(function, self.vrs(settable), one,
                                        self.reals(s["value"][str(settable)]), one),
            "fmi3GetBinary": lambda: f(function, empty, zero, buffer, buffer, zero),
            "fmi3SetBinary": lambda: f(function, empty, zero, buffer, buffer, zero),
            "fmi3GetNumberOfVariableDependencies": lambda: f(
                function, c_uint(s["vr_derivative"]), byref(size)),
            "fmi3GetVariableDependencies": lambda: self.variable_dependencies(),
            "fmi3GetFMUState": lambda: f(function, byref(c_void_p())),
            "fmi3SetFMUState": lambda: f(function, saved),
            "fmi3FreeFMUState": lambda: f(function, byref(saved)),
            "fmi3SerializedFMUStateSize": lambda: f(function, saved, byref(size)),
            "fmi3SerializeFMUState": lambda: f(function, saved,
                                               ctypes.create_string_buffer(len(blob)),
                                               c_size_t(len(blob))),
            "fmi3DeserializeFMUState": lambda: f(function, blob, c_size_t(len(blob)),
                                                 byref(c_void_p())),
            "fmi3GetDirectionalDerivative": lambda: f(
                function, self.vrs(s["vr_derivative"]), one, self.vrs(s["vr_state"]), one,
                self.reals(1.0), one, self.reals(0.0), one),
            "fmi3GetAdjointDerivative": lambda: f(
                function, self.vrs(s["vr_derivative"]), one, self.vrs(s["vr_state"]), one,
                self.reals(1.0), one, self.reals(0.0), one),
            "fmi3GetClock": lambda: f(function, empty, zero, buffer),
            "fmi3SetClock": lambda: f(function, empty, zero, buffer),
            "fmi3GetIntervalDecimal": lambda: f(function, empty, zero, buffer, buffer),
            "fmi3GetIntervalFraction": lambda: f(function, empty, zero, buffer, buffer,
                                                 buffer),
            "fmi3SetIntervalDecimal": lambda: f(function, empty, zero, buffer),
            "fmi3SetIntervalFraction": lambda: f(function, empty, zero, buffer, buffer),
            "fmi3GetShiftDecimal": lambda: f(function, empty, zero, buffer),
            "fmi3GetShiftFraction": lambda: f(function, empty, zero, buffer, buffer),
            "fmi3SetShiftDecimal": lambda: f(function, empty, zero, buffer),
            "fmi3SetShiftFraction": lambda: f(function, empty, zero, buffer, buffer),
            "fmi3UpdateDiscreteStates": lambda: self.new_discrete_states(),
            "fmi3ActivateModelPartition": lambda: f(function, c_uint(0), c_double(0.0)),
            "fmi3CompletedIntegratorStep": lambda: f(function, c_bool(True),
                                                     byref(c_bool()), byref(c_bool())),
            "fmi3SetTime": lambda: f(function, c_double(0.0)),
            "fmi3SetContinuousStates": lambda: f(function, self.reals(*s["x0"]),
                                                 c_size_t(nx)),
            "fmi3GetContinuousStateDerivatives": lambda: f(function, self.reals(n=nx),
                                                           c_size_t(nx)),
            "fmi3GetEventIndicators": lambda: f(function, dummy, zero),
            "fmi3GetContinuousStates": lambda: f(function, self.reals(n=nx), c_size_t(nx)),
            "fmi3GetNominalsOfContinuousStates": lambda: f(function, self.reals(n=nx),
                                                           c_size_t(nx)),
            "fmi3GetNumberOfEventIndicators": lambda: f(function, byref(size)),
            "fmi3GetNumberOfContinuousStates": lambda: f(function, byref(size)),
            "fmi3GetOutputDerivatives": lambda: f(function, self.vrs(s["vr_output"]), one,
                                                  (c_int * 1)(1), dummy, one),
            "fmi3DoStep": lambda: f(function, c_double(0.0), c_double(0.01), c_bool(True),
                                    byref(c_bool()), byref(c_bool()), byref(c_bool()),
                                    byref(c_double())),
        }
        if function in calls:
            return calls[function]()
        for kind in ("Get", "Set"):
            if function.startswith(f"fmi3{kind}"):  # a typed getter or setter, zero values
                return f(function, empty, zero, buffer, zero)
        return f(function)  # the functions without arguments

    def variable_dependencies(self) -> int:
        size = c_size_t()
        self.f("fmi3GetNumberOfVariableDependencies", c_uint(self.spec["vr_derivative"]),
               byref(size))
        n = max(size.value, 1)
        return self.f("fmi3GetVariableDependencies", c_uint(self.spec["vr_derivative"]),
                      (c_size_t * n)(), (c_uint * n)(), (c_size_t * n)(), (c_int * n)(),
                      c_size_t(size.value))

    def saved_state(self) -> tuple[c_void_p, bytes]:
        """An FMU state and its serialization, taken right after instantiation."""
        p = "fmi2" if self.version == "2.0" else "fmi3"
        suffix = "FMUstate" if self.version == "2.0" else "FMUState"
        state = c_void_p()
        self.expect(self.f(f"{p}Get{suffix}", byref(state)))
        size = c_size_t()
        self.expect(self.f(f"{p}Serialized{suffix}Size", state, byref(size)))
        data = ctypes.create_string_buffer(size.value)
        self.expect(self.f(f"{p}Serialize{suffix}", state, data, size))
        return state, data.raw


class _UnreachableError(Exception):
    """A call on the way into the state did not answer as the standard prescribes."""


UNREACHABLE = 200
HANG = 201


def _cell(spec: dict, state: str, function: str) -> int:
    driver = Driver(spec)
    driver.instantiate()
    saved, blob = driver.saved_state()
    driver.drive(state)
    return driver.call(function, state, saved, blob)


def measure(spec: dict) -> dict[str, dict[str, str]]:
    """{state: {function: observed}}, each cell in its own forked child."""
    table = TABLE_2 if spec["fmi_version"] == "2.0" else TABLE_3
    observed: dict[str, dict[str, str]] = {}
    for state in INTERFACE_STATES[(spec["fmi_version"], spec["interface"])]:
        observed[state] = {}
        for function in table:
            pid = os.fork()
            if pid == 0:  # the child: one cell, its status as the exit code
                code = UNREACHABLE
                try:
                    signal.alarm(10)
                    code = _cell(spec, state, function)
                except _UnreachableError:
                    code = UNREACHABLE
                except BaseException:  # noqa: BLE001 - any failure of the driver itself
                    code = 202
                finally:
                    os._exit(code)
            _, wait_status = os.waitpid(pid, 0)
            if os.WIFSIGNALED(wait_status):
                sig = os.WTERMSIG(wait_status)
                result = "hang" if sig == signal.SIGALRM else f"crash (signal {sig})"
            else:
                code = os.WEXITSTATUS(wait_status)
                result = (STATUS[code] if code < len(STATUS) else
                          {UNREACHABLE: "unreachable", 202: "driver error"}.get(code,
                                                                              str(code)))
            observed[state][function] = result
    return observed


if __name__ == "__main__":
    with open(sys.argv[1]) as handle:
        specification = json.load(handle)
    print(json.dumps(measure(specification)))
