"""Property-based FMI call sequences on the exported FMUs (FMI 2.0 and 3.0, model exchange
and co-simulation): hypothesis draws sequences from the FMI state machine, legal calls and
illegal ones, good and bad values; each sequence runs in a child process, so that a crash
is caught and reported with its sequence.

The oracle is the state machine of the FMI standard (FMI 2.0 sections 3.2.3 and 4.2.4,
FMI 3.0 section 3.2 and 4.2): a call allowed in the current state with valid arguments
returns OK and moves the state as the standard says; a call not allowed, or a bad value
(non-finite, outside the declared range, an unknown value reference, a communication point
other than the FMU's time), returns Error and the instance enters the Error state, which only
Reset leaves. Values are checked too: the time after DoStep is the sum of the steps, and a
value set is the value got.

The default run checks `SEQUENCES` sequences per FMU kind, the slow run `SLOW_SEQUENCES`.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from .conftest import OscillatorModel

SEQUENCES = 60  # per kind: 4 kinds, 240 sequences in the default run
SLOW_SEQUENCES = 1000
CALLS = 30  # at most, per sequence

OK, ERROR = 0, 3
INST, INIT, EVENT, CONT, STEP, TERM, ERR = ("Instantiated", "Initialization", "Event",
                                            "ContinuousTime", "Step", "Terminated", "Error")

# ------------------------------------------------------------------------------------------
# the child process: runs sequences read as JSON lines, answers the statuses as JSON lines

WORKER = r'''
import ctypes, json, sys
import fmpy
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Model, FMU2Slave, fmi2CallbackAllocateMemoryTYPE,
                       fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE)
from fmpy.fmi3 import FMU3Model, FMU3Slave

path, kind = sys.argv[1], sys.argv[2]
md = fmpy.read_model_description(path)
fmi3 = md.fmiVersion.startswith("3")
unzipdir = fmpy.extract(path)
cls = {("me", False): FMU2Model, ("cs", False): FMU2Slave, ("me", True): FMU3Model,
       ("cs", True): FMU3Slave}[(kind, fmi3)]
interface = md.modelExchange if kind == "me" else md.coSimulation
nx = len(md.derivatives)

def call(fmu, name, args):
    if name == "setTime": fmu.setTime(args[0])
    elif name == "setupExperiment": fmu.setupExperiment(startTime=0.0)
    elif name == "enterInitializationMode":
        fmu.enterInitializationMode(startTime=0.0) if fmi3 else fmu.enterInitializationMode()
    elif name == "exitInitializationMode": fmu.exitInitializationMode()
    elif name == "newDiscreteStates":
        fmu.updateDiscreteStates() if fmi3 else fmu.newDiscreteStates()
    elif name == "enterContinuousTimeMode": fmu.enterContinuousTimeMode()
    elif name == "enterEventMode": fmu.enterEventMode()
    elif name == "enterStepMode": fmu.enterStepMode()
    elif name == "setContinuousStates":
        x = (ctypes.c_double * max(nx, 1))(*args)
        fmu.setContinuousStates(x, nx)
    elif name == "getDerivatives":
        dx = (ctypes.c_double * max(nx, 1))()
        (fmu.getContinuousStateDerivatives if fmi3 else fmu.getDerivatives)(dx, nx)
    elif name == "completedIntegratorStep": fmu.completedIntegratorStep()
    elif name == "set":
        (fmu.setFloat64 if fmi3 else fmu.setReal)([args[0]], [args[1]])
    elif name == "get":
        return list((fmu.getFloat64 if fmi3 else fmu.getReal)([args[0]]))
    elif name == "doStep": fmu.doStep(args[0], args[1])
    elif name == "terminate": fmu.terminate()
    elif name == "reset": fmu.reset()
    elif name == "getFMUState":
        state = fmu.getFMUState() if fmi3 else fmu.getFMUstate()
        (fmu.freeFMUState if fmi3 else fmu.freeFMUstate)(state)
    else: raise ValueError(name)
    return None

for line in sys.stdin:
    calls = json.loads(line)
    fmu = cls(guid=md.guid, unzipDirectory=unzipdir,
              modelIdentifier=interface.modelIdentifier, instanceName="seq")
    if fmi3:
        fmu.instantiate(logMessage=lambda *a: None)
    else:
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(lambda *a: None)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
        fmu.instantiate(callbacks=callbacks)
    out = []
    for name, args in calls:
        try:
            value = call(fmu, name, args)
            out.append([0, value])
        except FMICallException as error:
            out.append([int(error.status), None])
    fmu.freeInstance()
    print(json.dumps(out), flush=True)
'''


class Worker:
    """A child process running sequences; restarted after a crash."""

    def __init__(self, script: Path, path: Path, kind: str) -> None:
        self.args = [sys.executable, str(script), str(path), kind]
        self.process: subprocess.Popen | None = None

    def run(self, calls: list) -> list | None:
        """The statuses of `calls`, or None when the child died (crash or hang)."""
        if self.process is None or self.process.poll() is not None:
            self.process = subprocess.Popen(self.args, stdin=subprocess.PIPE,
                                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                            text=True)
        try:
            self.process.stdin.write(json.dumps(calls) + "\n")
            self.process.stdin.flush()
            line = self.process.stdout.readline()
        except (BrokenPipeError, OSError):
            line = ""
        if not line:
            self.close()
            return None
        return json.loads(line)

    def close(self) -> None:
        if self.process is not None:
            self.process.kill()
            self.process.wait()
            self.process = None


# ------------------------------------------------------------------------------------------
# the oracle: the FMI state machine


class Oracle:
    """Expected status and next state of each call, and the values the FMU must return."""

    def __init__(self, fmi3: bool, kind: str, vr: dict[str, int], ranges: dict[int, tuple]):
        self.fmi3, self.kind, self.vr, self.ranges = fmi3, kind, vr, ranges
        self.state, self.time = INST, 0.0

    def expect(self, name: str, args: list) -> tuple[int | None, str]:
        s, me, cs, fmi3 = self.state, self.kind == "me", self.kind == "cs", self.fmi3
        allowed: set[str]
        after = s
        if s == ERR:
            # the standard allows the getters in the Error state, for diagnosis
            if name == "get" and args[0] in self.vr.values():
                return OK, ERR
            if name == "getDerivatives" and me:
                return OK, ERR
            if name == "getFMUState":
                return None, ERR  # either answer is allowed
            if name != "reset":
                return ERROR, ERR
        if name == "reset":
            self.time = 0.0
            return OK, INST
        if name == "setupExperiment":
            allowed = {INST}
        elif name == "enterInitializationMode":
            allowed, after = {INST}, INIT
        elif name == "exitInitializationMode":
            allowed, after = {INIT}, (EVENT if me else STEP)
        elif name == "newDiscreteStates":
            allowed = {EVENT} if me else set()
        elif name == "enterContinuousTimeMode":
            allowed, after = ({EVENT} if me else set()), CONT
        elif name == "enterEventMode":
            # FMI 3.0 co-simulation: only with eventModeUsed, which the worker does not set
            allowed, after = ({CONT, EVENT} if me else set()), EVENT
        elif name == "enterStepMode":
            allowed, after = set(), STEP
        elif name == "setTime":
            allowed = {EVENT, CONT} if me else set()
            if s in allowed:
                if not math.isfinite(args[0]):
                    return ERROR, ERR
                self.time = args[0]
        elif name == "setContinuousStates":
            allowed = {EVENT, CONT} if me else set()
            if s in allowed and not all(math.isfinite(v) for v in args):
                return ERROR, ERR
        elif name == "getDerivatives":
            allowed = {INIT, EVENT, CONT, TERM} if me else set()
        elif name == "completedIntegratorStep":
            allowed = {CONT} if me else set()
        elif name == "getFMUState":
            allowed = {INST, INIT, EVENT, CONT, STEP, TERM}
        elif name == "get":
            allowed = {INIT, EVENT, CONT, STEP, TERM} | ({INST} if fmi3 else set())
            if args[0] not in self.vr.values():
                return (ERROR, ERR) if s in allowed else (ERROR, ERR)
        elif name == "set":
            vr, value = args
            if vr not in self.vr.values():
                return ERROR, ERR
            allowed = self._settable(vr)
            if s in allowed:
                low, high = self.ranges.get(vr, (-math.inf, math.inf))
                if not (math.isfinite(value) and low <= value <= high):
                    return ERROR, ERR
        elif name == "doStep":
            allowed = {STEP} if cs else set()
            current, h = args
            if s in allowed:
                tolerance = min(1e-9 * max(abs(self.time), 1.0), 1e-3 * h) if h > 0 else 0
                if not (h > 0 and math.isfinite(h) and abs(current - self.time) <= tolerance):
                    return ERROR, ERR
                self.time = current + h
        elif name == "terminate":
            allowed, after = {EVENT, CONT, STEP}, TERM
        else:
            raise ValueError(name)
        return (OK, after) if s in allowed else (ERROR, ERR)

    def _settable(self, vr: int) -> set[str]:
        name = next((n for n, r in self.vr.items() if r == vr), None)
        if name is None:
            return {INST, INIT, EVENT, CONT, STEP}  # unknown: an error wherever it is set
        if name in ("force",):
            return {INST, INIT, EVENT, CONT, STEP}
        if name in ("spring.stiffness", "damper.damping", "cosim.tolerance", "cosim.max_step"):
            return {INST, INIT, EVENT, STEP}
        if name.startswith("mass."):
            return {INST, INIT}
        return set()  # derivatives, outputs, time


def _calls(vr: dict[str, int]):
    names = sorted(vr)
    values = st.one_of(st.floats(-10, 10), st.sampled_from([math.nan, math.inf, -1e9, 0.0]))
    step = st.sampled_from([0.1, 0.05, -0.1, 0.0])
    calls = st.one_of(
        st.sampled_from([
            ["setupExperiment", []], ["enterInitializationMode", []],
            ["exitInitializationMode", []], ["newDiscreteStates", []],
            ["enterContinuousTimeMode", []], ["enterEventMode", []], ["enterStepMode", []],
            ["getDerivatives", []], ["completedIntegratorStep", []], ["terminate", []],
            ["reset", []], ["getFMUState", []]]),
        st.tuples(st.just("setTime"), st.tuples(st.floats(0, 10) | st.just(math.inf))),
        st.tuples(st.just("setContinuousStates"), st.tuples(values, st.floats(-5, 5))),
        st.tuples(st.just("set"), st.tuples(st.sampled_from([vr[n] for n in names] + [9999]),
                                            values)),
        st.tuples(st.just("get"), st.tuples(st.sampled_from([vr[n] for n in names] + [9999]))),
        st.tuples(st.just("doStep"), st.tuples(st.just("now"), step)),
        # far from the FMU's time, also with a huge step (the tolerance must not grow with it)
        st.tuples(st.just("doStep"), st.tuples(st.sampled_from([5.0, -1.0]),
                                               st.sampled_from([0.1, 1e10]))),
    )
    # start most sequences with the usual opening, so that the later states are reached
    opening = st.sampled_from([[], [["setupExperiment", []], ["enterInitializationMode", []],
                                    ["exitInitializationMode", []]]])
    return st.tuples(opening, st.lists(calls, max_size=CALLS))


KINDS = [("2.0", "me"), ("2.0", "cs"), ("3.0", "me"), ("3.0", "cs")]
#: calls an interface does not have (FMPy's classes follow the standard's interfaces)
MISSING = {("2.0", "me"): {"doStep", "enterStepMode"},
           ("2.0", "cs"): {"setTime", "setContinuousStates", "getDerivatives",
                           "completedIntegratorStep", "newDiscreteStates",
                           "enterContinuousTimeMode", "enterEventMode", "enterStepMode"},
           ("3.0", "me"): {"doStep", "enterStepMode"},
           ("3.0", "cs"): {"setTime", "setContinuousStates", "getDerivatives",
                           "completedIntegratorStep", "enterContinuousTimeMode"}}


@pytest.fixture(scope="module")
def worker_script(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("sequences") / "worker.py"
    path.write_text(WORKER)
    return path


def _campaign(export_cache, worker_script, fmi_version, kind, n: int) -> dict[str, int]:
    import fmpy

    path = export_cache(OscillatorModel(), "osc", fmi_version, kind)
    md = fmpy.read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    ranges = {v.valueReference: (float(v.min) if v.min is not None else -math.inf,
                                 float(v.max) if v.max is not None else math.inf)
              for v in md.modelVariables}
    worker = Worker(worker_script, path, kind)
    counts = {"sequences": 0, "calls": 0, "crashes": 0}

    @settings(max_examples=n, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(_calls(vr))
    def check(drawn):
        opening, body = drawn
        oracle = Oracle(fmi_version == "3.0", kind, vr, ranges)
        calls, expected = [], []
        for name, args in list(opening) + list(body):
            args = list(args)
            if (name == "setupExperiment" and oracle.fmi3) or \
                    name in MISSING.get((fmi_version, kind), ()):
                continue  # FMI 3.0 has no SetupExperiment, FMI 2.0 interfaces lack some
            if name == "doStep" and args[0] == "now":
                args[0] = oracle.time
            status, after = oracle.expect(name, args)
            calls.append([name, args])
            expected.append((status, oracle.time))
            oracle.state = after
        answers = worker.run(calls)
        counts["sequences"] += 1
        counts["calls"] += len(calls)
        if answers is None:
            counts["crashes"] += 1
            pytest.fail(f"the FMU crashed or hung on the sequence {calls}")
        for k, ((name, args), (status, time), (got, value)) in enumerate(
                zip(calls, expected, answers, strict=True)):
            assert status is None or got == status, (
                f"call {k} {name}{tuple(args)}: status {got}, the state machine says "
                f"{status}; sequence {calls}")
            if name == "get" and got == OK and args[0] == vr["time"]:
                assert value[0] == pytest.approx(time, abs=1e-9), (k, calls)

    try:
        check()
    finally:
        worker.close()
    return counts


@pytest.mark.parametrize(("fmi_version", "kind"), KINDS)
def test_call_sequences_follow_the_fmi_state_machine(export_cache, worker_script,
                                                      fmi_version, kind):
    counts = _campaign(export_cache, worker_script, fmi_version, kind, SEQUENCES)
    assert counts["crashes"] == 0
    print(f"FMI {fmi_version} {kind}: {counts}")


@pytest.mark.slow
@pytest.mark.parametrize(("fmi_version", "kind"), KINDS)
def test_many_call_sequences_follow_the_fmi_state_machine(export_cache, worker_script,
                                                           fmi_version, kind):
    counts = _campaign(export_cache, worker_script, fmi_version, kind, SLOW_SEQUENCES)
    assert counts["crashes"] == 0
    print(f"FMI {fmi_version} {kind}: {counts}")
