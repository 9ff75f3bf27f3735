"""Every FMI function called in every state of every exported kind (FMI 2.0 and 3.0, model
exchange and co-simulation) answers with the status the standard prescribes.

The table is data (`fmi_state_machine.TABLE_2`, `TABLE_3`, with the sections of the
standards it comes from); the calls run in forked children of a separate process
(`fmi_state_machine.measure`), so that a call that crashes the wrapper costs one cell.
Where the wrapper deviates from the standard today, the deviation is listed in `DEVIATIONS`
with the reason and checked by a strict expected failure, so that it is seen when it is
fixed.
"""

from __future__ import annotations

import ctypes
import json
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import fmpy
import pytest

from . import fmi_state_machine as fsm

KINDS = [("2.0", "me"), ("2.0", "cs"), ("3.0", "me"), ("3.0", "cs")]

ME, CS, BOTH = ("me",), ("cs",), ("me", "cs")
_ALL_ME = ("instantiated", "initialization", "event", "continuous", "terminated", "error")
_NO_VARIABLE_SETTERS_3 = tuple(f"fmi3Set{t}" for t in (
    "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64", "Boolean",
    "String", "Binary"))
_CLOCKS_3 = ("fmi3GetClock", "fmi3SetClock", "fmi3GetIntervalDecimal",
             "fmi3GetIntervalFraction", "fmi3SetIntervalDecimal", "fmi3SetIntervalFraction",
             "fmi3GetShiftDecimal", "fmi3GetShiftFraction", "fmi3SetShiftDecimal",
             "fmi3SetShiftFraction")

#: Where the wrapper answers otherwise today: (version, interfaces, functions, states, why).
#: A group covers the cells among these where the standard prescribes an error (the wrapper
#: accepts the call), or, for the groups whose reason starts with "no FMU state", where it
#: prescribes success (the wrapper refuses). Each group is a strict expected failure below
#: and its cells are left out of the table test.
KNOWN_DEVIATIONS: list[tuple[str, tuple[str, ...], tuple[str, ...], tuple[str, ...], str]] = [
    ("2.0", BOTH, ("fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString"),
     ("instantiated",),
     "the getters answer in Instantiated (start values); the FMI 2.0 table allows fmi2Get* "
     "only from Initialization Mode on"),
    ("2.0", BOTH, ("fmi2SetInteger", "fmi2SetBoolean", "fmi2SetString"),
     ("continuous", "terminated", "error"),
     "the setters of types the FMU has no variables of check only that the instance is "
     "live, not its state"),
    ("2.0", ME, ("fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus",
                 "fmi2GetBooleanStatus", "fmi2GetStringStatus"), _ALL_ME,
     "the co-simulation status queries answer a model-exchange instance"),
    ("2.0", CS, ("fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus",
                 "fmi2GetBooleanStatus", "fmi2GetStringStatus"),
     ("instantiated", "initialization", "error"),
     "the status queries answer in every state; section 4.2.4 allows them from the first "
     "step on"),
    ("2.0", BOTH, ("fmi2GetFMUstate",), ("error",),
     "no FMU state can be taken in the Error state, which the FMI 2.0 tables allow"),
    ("2.0", ME, ("fmi2SetContinuousStates",), ("event",),
     "states can be set in Event Mode; FMI 2.0 allows it in Continuous-Time Mode only"),
    ("2.0", ME, ("fmi2GetDerivatives", "fmi2GetNominalsOfContinuousStates"),
     ("initialization",),
     "answered in Initialization Mode, which the FMI 2.0 table excludes for these two"),
    ("3.0", ME, ("fmi3EnterEventMode",), ("event",),
     "fmi3EnterEventMode is accepted in Event Mode; FMI 3.0 enters it from Continuous-Time "
     "or Step Mode only"),
    ("3.0", BOTH, ("fmi3EvaluateDiscreteStates",), ("event", "continuous", "step"),
     "answered although the model description does not declare "
     "providesEvaluateDiscreteStates"),
    ("3.0", BOTH, ("fmi3GetFMUState",), ("error",),
     "no FMU state can be taken after an error; FMI 3.0 keeps the instance in the FMU State "
     "Setable super state"),
    ("3.0", ME, ("fmi3GetNominalsOfContinuousStates",), ("instantiated",),
     "answered in Instantiated (the FMI 2.0 rule); FMI 3.0 allows it from Initialization "
     "Mode on"),
    ("3.0", BOTH, ("fmi3GetNumberOfContinuousStates", "fmi3GetNumberOfEventIndicators"),
     ("instantiated", "initialization", "event", "continuous", "step", "terminated",
      "error"),
     "answered in every state and for co-simulation; FMI 3.0 lists them for model exchange "
     "in Instantiated and Event Mode"),
    ("3.0", BOTH, _NO_VARIABLE_SETTERS_3 + ("fmi3SetFloat32",),
     ("continuous", "terminated", "error"),
     "the setters of types the FMU has no variables of check only that the instance is "
     "live, not its state"),
    ("3.0", BOTH, _CLOCKS_3,
     ("instantiated", "initialization", "event", "continuous", "step", "terminated",
      "error"),
     "the clock calls (the FMU has none) answer every state; FMI 3.0 restricts each to the "
     "states of section 2.3"),
    ("3.0", ME, ("fmi3SetContinuousStates", "fmi3SetTime"), ("event",),
     "accepted in Event Mode (the FMI 2.0 rule); FMI 3.0 allows them in Continuous-Time "
     "Mode only"),
]


def _group_cells(group) -> list[tuple[str, str, str, str]]:
    version, interfaces, functions, states, reason = group
    refuses = reason.startswith("no FMU state")
    cells = []
    for interface in interfaces:
        wanted = fsm.expected(version, interface)
        for state in states:
            for function in functions:
                if state in wanted and (wanted[state][function] == "Error") != refuses:
                    cells.append((version, interface, function, state))
    return cells


DEVIATIONS = {cell: group[4] for group in KNOWN_DEVIATIONS for cell in _group_cells(group)}


def _spec(path: Path, fmi_version: str, interface: str, workdir: Path) -> dict:
    unzipdir = Path(fmpy.extract(str(path), str(workdir / f"unzipped_{fmi_version}")))
    md = fmpy.read_model_description(str(unzipdir))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    identifier = (md.modelExchange or md.coSimulation).modelIdentifier
    platform = "linux64" if fmi_version == "2.0" else "x86_64-linux"
    root = ET.parse(unzipdir / "modelDescription.xml").getroot()
    assert root.get("fmiVersion") == fmi_version
    return {
        "fmi_version": fmi_version,
        "interface": interface,
        "library": str(unzipdir / "binaries" / platform / f"{identifier}.so"),
        "token": md.guid,
        "resources": (unzipdir / "resources").as_uri(),
        "nx": 2,
        "x0": [1.0, 0.0],
        "vr_state": vr["mass.position"],
        "vr_derivative": vr["der(mass.position)"],
        "vr_input": vr["force"],
        "vr_output": vr["sensor.position"],
        "vr_parameter": vr["spring.stiffness"],
        # values legal for each settable variable (inside the parameter's range [0, 1000])
        "value": {str(vr["force"]): 0.5, str(vr["spring.stiffness"]): 5.0},
    }


@pytest.fixture(scope="module")
def observed(oscillator, export_cache, tmp_path_factory):
    """{(version, interface): {state: {function: status}}}, measured once per kind."""
    results = {}
    workdir = tmp_path_factory.mktemp("state_machine")
    for fmi_version in ("2.0", "3.0"):
        path = export_cache(oscillator, "osc", fmi_version, "both")
        for interface in ("me", "cs"):
            spec = _spec(path, fmi_version, interface, workdir)
            spec_path = workdir / f"spec_{fmi_version}_{interface}.json"
            spec_path.write_text(json.dumps(spec))
            run = subprocess.run([sys.executable, fsm.__file__, str(spec_path)],
                                 capture_output=True, text=True, timeout=600)
            assert run.returncode == 0, run.stderr[-3000:]
            results[(fmi_version, interface)] = json.loads(run.stdout)
    return results


def _mismatches(kind, observed_table):
    wanted = fsm.expected(*kind)
    return {(state, function): (status, observed_table[state][function])
            for state, row in wanted.items() for function, status in row.items()
            if observed_table[state][function] != status}


@pytest.mark.parametrize("kind", KINDS, ids=[f"{v}-{i}" for v, i in KINDS])
def test_every_function_in_every_state_answers_as_the_standard_prescribes(observed, kind):
    table = fsm.TABLE_2 if kind[0] == "2.0" else fsm.TABLE_3
    states = fsm.INTERFACE_STATES[kind]
    assert set(observed[kind]) == set(states)
    assert all(set(row) == set(table) for row in observed[kind].values())
    wrong = {cell: statuses for cell, statuses in _mismatches(kind, observed[kind]).items()
             if (*kind, cell[1], cell[0]) not in DEVIATIONS}
    lines = [f"{function} in {state}: standard {want}, FMU {got}"
             for (state, function), (want, got) in sorted(wrong.items())]
    assert not lines, "\n".join(lines)


@pytest.mark.parametrize("group", KNOWN_DEVIATIONS,
                         ids=[f"{g[0]}-{g[2][0]}" for g in KNOWN_DEVIATIONS])
def test_known_deviations_from_the_standard(observed, group):
    cells = _group_cells(group)
    assert cells
    differing = [cell for cell in cells
                 if observed[cell[:2]][cell[3]][cell[2]]
                 != fsm.expected(*cell[:2])[cell[3]][cell[2]]]
    if differing:
        pytest.xfail(f"{group[4]} ({len(differing)} of {len(cells)} cells)")
    pytest.fail(f"{group[2]} now answer as the standard prescribes in {group[3]}: remove "
                f"the group from KNOWN_DEVIATIONS")


def test_the_table_covers_the_whole_api():
    """Every function the FMI headers declare (minus instantiation, freeing and the
    version queries, which no state governs) has a row."""
    headers = Path(fmpy.__file__).parent / "c-code"
    for version, table, header in (("2", fsm.TABLE_2, "fmi2Functions.h"),
                                   ("3", fsm.TABLE_3, "fmi3Functions.h")):
        text = (headers / header).read_text()
        declared = set(re.findall(rf"FMI{version}_Export (fmi{version}\w+?)TYPE", text))
        untracked = {f"fmi{version}GetVersion", f"fmi{version}GetTypesPlatform",
                     f"fmi{version}Instantiate", f"fmi{version}FreeInstance",
                     "fmi3InstantiateModelExchange", "fmi3InstantiateCoSimulation",
                     "fmi3InstantiateScheduledExecution"}
        assert declared - untracked == set(table), (declared - untracked) ^ set(table)


class _EventInfo2(ctypes.Structure):
    _fields_ = [("newDiscreteStatesNeeded", ctypes.c_int), ("terminateSimulation", ctypes.c_int),
                ("nominalsOfContinuousStatesChanged", ctypes.c_int),
                ("valuesOfContinuousStatesChanged", ctypes.c_int),
                ("nextEventTimeDefined", ctypes.c_int), ("nextEventTime", ctypes.c_double)]


def test_every_output_argument_is_written(oscillator, export_cache, tmp_path):
    """The flags and times a call returns through pointers are set by the FMU, whatever the
    caller's variables held before (here: all true, NaN). The oscillator has no time table,
    so no event is pending and no event time is defined. (Each instance gets its own unzipped
    copy: overwriting a loaded library would crash.)"""
    true, nan = ctypes.c_bool(True), float("nan")
    v3 = export_cache(oscillator, "osc", "3.0", "both")
    cs = fsm.Driver(_spec(v3, "3.0", "cs", tmp_path / "cs"))
    cs.instantiate()
    cs.drive("step")
    flags = [ctypes.c_bool(True) for _ in range(3)]
    reached = ctypes.c_double(nan)
    assert cs.f("fmi3DoStep", ctypes.c_double(0.0), ctypes.c_double(0.1), true,
                *(ctypes.byref(f) for f in flags), ctypes.byref(reached)) == 0
    assert [f.value for f in flags] == [False, False, False]
    assert reached.value == pytest.approx(0.1, rel=1e-12)
    me = fsm.Driver(_spec(v3, "3.0", "me", tmp_path / "me"))
    me.instantiate()
    me.drive("event")
    flags = [ctypes.c_bool(True) for _ in range(5)]
    when = ctypes.c_double(nan)
    assert me.f("fmi3UpdateDiscreteStates", *(ctypes.byref(f) for f in flags),
                ctypes.byref(when)) == 0
    assert [f.value for f in flags] == [False] * 5
    assert me.f("fmi3EnterContinuousTimeMode") == 0
    flags = [ctypes.c_bool(True) for _ in range(2)]
    assert me.f("fmi3CompletedIntegratorStep", true,
                *(ctypes.byref(f) for f in flags)) == 0
    assert [f.value for f in flags] == [False, False]
    v2 = export_cache(oscillator, "osc", "2.0", "both")
    me2 = fsm.Driver(_spec(v2, "2.0", "me", tmp_path))
    me2.instantiate()
    me2.drive("event")
    info = _EventInfo2(1, 1, 1, 1, 1, nan)
    assert me2.f("fmi2NewDiscreteStates", ctypes.byref(info)) == 0
    assert [info.newDiscreteStatesNeeded, info.terminateSimulation,
            info.nominalsOfContinuousStatesChanged, info.valuesOfContinuousStatesChanged,
            info.nextEventTimeDefined] == [0, 0, 0, 0, 0]
    assert me2.f("fmi2EnterContinuousTimeMode") == 0
    flags2 = [ctypes.c_int(1), ctypes.c_int(1)]
    assert me2.f("fmi2CompletedIntegratorStep", 1, *(ctypes.byref(f) for f in flags2)) == 0
    assert [f.value for f in flags2] == [0, 0]
