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

#: (fmi version, interface, function, state) -> why the wrapper answers otherwise today.
DEVIATIONS: dict[tuple[str, str, str, str], str] = {}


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


@pytest.mark.parametrize("deviation", sorted(DEVIATIONS), ids=["-".join(d) for d in
                                                               sorted(DEVIATIONS)])
def test_known_deviations_from_the_standard(observed, deviation):
    version, interface, function, state = deviation
    want = fsm.expected(version, interface)[state][function]
    got = observed[(version, interface)][state][function]
    if got != want:
        pytest.xfail(DEVIATIONS[deviation])
    pytest.fail(f"{function} in {state} now answers {got} as the standard prescribes: "
                f"remove it from DEVIATIONS")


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
