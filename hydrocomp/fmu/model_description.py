"""The FMI variable table of an exported model and its ``modelDescription.xml``.

Every exported FMU has the same layout of value references, which the C wrapper relies on:

====================  ============================  =========================================
value references      variables                     causality / variability / initial
====================  ============================  =========================================
0                     ``time``                      independent / continuous / -
1 .. nx               states                        local / continuous / exact
nx+1 .. 2nx           ``der(state)``                local / continuous / calculated
next nu               inputs                        input / continuous / -
next np               parameters                    parameter / tunable / exact
next ns               integrator settings (CS)      parameter / tunable / exact
next ny               outputs                       output / continuous / calculated
next nl               variables chosen by the user  local / continuous / calculated
                      (``export_fmu(variables=)``)
====================  ============================  =========================================

A variable with a display unit (``displayUnit="bar"``) has its conversion in
``UnitDefinitions``: ``<Unit name="Pa"><BaseUnit .../><DisplayUnit name="bar"
factor="1e-05"/></Unit>`` (value in bar = factor * value in Pa + offset), pint's factor.

Variables appear in ``ModelVariables`` in value-reference order, so the FMI 2.0 index of a
variable is its value reference + 1.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field

from ..errors import UnitError
from ..units import base_unit_exponents, display_conversion

#: Names of the co-simulation integrator settings exposed as tunable parameters.
COSIM_TOLERANCE = "cosim.tolerance"
COSIM_MAX_STEP = "cosim.max_step"

_IDENTIFIER = r"(?:[A-Za-z_][A-Za-z0-9_]*|'(?:[^'\\]|\\.)+')(?:\[[0-9]+(?:,[0-9]+)*\])?"
_PATH = rf"{_IDENTIFIER}(?:\.{_IDENTIFIER})*"
_STRUCTURED_NAME = re.compile(rf"^(?:{_PATH}|der\({_PATH}(?:,[0-9]+)?\))$")
_DERIVATIVE = re.compile(r"^der\((.*?)(?:,([0-9]+))?\)$")


def derivative_name(state: str) -> str:
    """FMI name of the time derivative of `state`: ``der(x)``, or ``der(x,2)`` for the
    derivative of a state that is itself ``der(x)`` (as index reduction names them)."""
    match = _DERIVATIVE.match(state)
    if match:
        order = int(match.group(2) or 1) + 1
        return f"der({match.group(1)},{order})"
    return f"der({state})"


@dataclass
class FmuVariable:
    """One scalar variable of the FMU.

    Attributes:
        name: FMI name (``der(x)`` for a derivative).
        value_reference: its value reference (see the module docstring for the layout).
        group: 'time', 'state', 'derivative', 'input', 'parameter', 'setting', 'output' or
            'local' (an internal variable chosen for recording).
        causality, variability, initial: FMI attributes (`initial` None when not given).
        start: start value, None for calculated variables.
        unit, description: documentation; an empty unit is not written.
        nominal, min, max: optional attributes (None or infinite bounds are left out).
        derivative_of: value reference of the state this variable is the derivative of.
        display_unit: the unit values are shown in ("bar", "rpm"), "" for none.
    """

    name: str
    value_reference: int
    group: str
    causality: str
    variability: str
    initial: str | None
    start: float | None = None
    unit: str = ""
    description: str = ""
    nominal: float | None = None
    min: float | None = None
    max: float | None = None
    derivative_of: int | None = None
    display_unit: str = ""


@dataclass
class Dependencies:
    """Structural dependencies of the derivatives and outputs.

    Each entry lists value references the unknown depends on, ascending.
    """

    derivatives: list[list[int]] = field(default_factory=list)
    outputs: list[list[int]] = field(default_factory=list)
    initial_derivatives: list[list[int]] = field(default_factory=list)
    initial_outputs: list[list[int]] = field(default_factory=list)
    #: of the chosen local variables (not in the ModelStructure; the C wrapper's
    #: fmi3GetVariableDependencies answers for them)
    locals: list[list[int]] = field(default_factory=list)


@dataclass
class FmuInterface:
    """What the FMU exposes: variables, dependencies and the FMI capabilities to declare."""

    model_name: str
    model_identifier: str
    token: str
    description: str
    variables: list[FmuVariable]
    dependencies: Dependencies
    model_exchange: bool
    co_simulation: bool
    source_files: list[str]
    generation_tool: str = "hydrocomp"
    start_time: float = 0.0
    stop_time: float | None = None
    tolerance: float | None = None
    step_size: float | None = None

    def group(self, name: str) -> list[FmuVariable]:
        """The variables of one group, in value-reference order."""
        return [v for v in self.variables if v.group == name]

    @property
    def naming_convention(self) -> str:
        """'structured' when every name follows that grammar, else 'flat'."""
        return ("structured" if all(_STRUCTURED_NAME.match(v.name) for v in self.variables)
                else "flat")


def _number(value: float) -> str:
    if math.isinf(value):
        return "INF" if value > 0 else "-INF"
    text = repr(float(value))
    return text[:-2] if text.endswith(".0") else text


def _real_attributes(v: FmuVariable, fmi3: bool) -> dict[str, str]:
    attributes: dict[str, str] = {}
    if v.unit:
        attributes["unit"] = v.unit
        if v.display_unit and v.display_unit != v.unit:
            attributes["displayUnit"] = v.display_unit
    if v.derivative_of is not None:
        # FMI 2.0 refers to the state by its 1-based index, FMI 3.0 by value reference
        attributes["derivative"] = str(v.derivative_of if fmi3 else v.derivative_of + 1)
    if v.min is not None and math.isfinite(v.min):
        attributes["min"] = _number(v.min)
    if v.max is not None and math.isfinite(v.max):
        attributes["max"] = _number(v.max)
    if v.nominal is not None:
        attributes["nominal"] = _number(v.nominal)
    if v.start is not None:
        attributes["start"] = _number(v.start)
    return attributes


def _common_attributes(v: FmuVariable) -> dict[str, str]:
    attributes = {"name": v.name, "valueReference": str(v.value_reference)}
    if v.description:
        attributes["description"] = v.description
    attributes["causality"] = v.causality
    attributes["variability"] = v.variability
    if v.initial is not None:
        attributes["initial"] = v.initial
    return attributes


def _references(refs: Sequence[int], fmi3: bool) -> str:
    return " ".join(str(r if fmi3 else r + 1) for r in refs)


def _units(interface: FmuInterface) -> list[str]:
    return sorted({v.unit for v in interface.variables if v.unit})


def _display_units(interface: FmuInterface, unit: str) -> list[str]:
    """The display units that variables in `unit` are shown in, each defined once."""
    return sorted({v.display_unit for v in interface.variables
                   if v.unit == unit and v.display_unit and v.display_unit != unit})


def _root(interface: FmuInterface, fmi3: bool) -> ET.Element:
    attributes = {
        "fmiVersion": "3.0" if fmi3 else "2.0",
        "modelName": interface.model_name,
        ("instantiationToken" if fmi3 else "guid"): interface.token,
    }
    if interface.description:
        attributes["description"] = interface.description
    attributes["generationTool"] = interface.generation_tool
    attributes["variableNamingConvention"] = interface.naming_convention
    if not fmi3:
        attributes["numberOfEventIndicators"] = "0"
    return ET.Element("fmiModelDescription", attributes)


def _interface_elements(root: ET.Element, interface: FmuInterface, fmi3: bool) -> None:
    common = {
        "modelIdentifier": interface.model_identifier,
        "canGetAndSetFMUState" if fmi3 else "canGetAndSetFMUstate": "true",
        "canSerializeFMUState" if fmi3 else "canSerializeFMUstate": "true",
        "providesDirectionalDerivatives" if fmi3 else "providesDirectionalDerivative": "true",
    }
    if not fmi3:
        common["canNotUseMemoryManagementFunctions"] = "true"
        common["canBeInstantiatedOnlyOncePerProcess"] = "false"
    kinds = []
    if interface.model_exchange:
        me = dict(common)
        if not fmi3:
            me["completedIntegratorStepNotNeeded"] = "true"
        kinds.append(("ModelExchange", me))
    if interface.co_simulation:
        cs = dict(common)
        cs["canHandleVariableCommunicationStepSize"] = "true"
        if not fmi3:
            cs["canInterpolateInputs"] = "false"
            cs["maxOutputDerivativeOrder"] = "0"
        kinds.append(("CoSimulation", cs))
    for tag, attributes in kinds:
        element = ET.SubElement(root, tag, attributes)
        if not fmi3:
            files = ET.SubElement(element, "SourceFiles")
            for name in interface.source_files:
                ET.SubElement(files, "File", {"name": name})


def _header_elements(root: ET.Element, interface: FmuInterface) -> None:
    units = _units(interface)
    if units:
        definitions = ET.SubElement(root, "UnitDefinitions")
        for unit in units:
            element = ET.SubElement(definitions, "Unit", {"name": unit})
            try:
                exponents, factor = base_unit_exponents(unit)
            except UnitError:
                continue  # a unit pint cannot read (from an imported FMU): named only
            base = {key: str(power) for key, power in exponents.items()}
            if factor != 1.0:
                base["factor"] = _number(factor)
            ET.SubElement(element, "BaseUnit", base)
            for display in _display_units(interface, unit):
                scale, offset = display_conversion(unit, display)
                attributes = {"name": display, "factor": _number(scale)}
                if offset != 0.0:
                    attributes["offset"] = _number(offset)
                ET.SubElement(element, "DisplayUnit", attributes)
    categories = ET.SubElement(root, "LogCategories")
    for name, text in (
        ("logStatusError", "errors: calling sequence, invalid values, integration failures"),
        ("logStatusWarning", "warnings"),
        ("logSolver", "statistics of the co-simulation integrator per communication step"),
    ):
        ET.SubElement(categories, "Category", {"name": name, "description": text})
    experiment = {"startTime": _number(interface.start_time)}
    if interface.stop_time is not None:
        experiment["stopTime"] = _number(interface.stop_time)
    if interface.tolerance is not None:
        experiment["tolerance"] = _number(interface.tolerance)
    if interface.step_size is not None:
        experiment["stepSize"] = _number(interface.step_size)
    ET.SubElement(root, "DefaultExperiment", experiment)


def _structure_fmi2(root: ET.Element, interface: FmuInterface) -> None:
    structure = ET.SubElement(root, "ModelStructure")
    deps = interface.dependencies
    outputs = interface.group("output")
    derivatives = interface.group("derivative")
    if outputs:
        element = ET.SubElement(structure, "Outputs")
        for v, d in zip(outputs, deps.outputs, strict=True):
            ET.SubElement(element, "Unknown", {"index": str(v.value_reference + 1),
                                               "dependencies": _references(d, False)})
    if derivatives:
        element = ET.SubElement(structure, "Derivatives")
        for v, d in zip(derivatives, deps.derivatives, strict=True):
            ET.SubElement(element, "Unknown", {"index": str(v.value_reference + 1),
                                               "dependencies": _references(d, False)})
    initial = sorted(
        list(zip(derivatives, deps.initial_derivatives, strict=True))
        + list(zip(outputs, deps.initial_outputs, strict=True)),
        key=lambda item: item[0].value_reference,
    )
    if initial:
        element = ET.SubElement(structure, "InitialUnknowns")
        for v, d in initial:
            ET.SubElement(element, "Unknown", {"index": str(v.value_reference + 1),
                                               "dependencies": _references(d, False)})


def _structure_fmi3(root: ET.Element, interface: FmuInterface) -> None:
    structure = ET.SubElement(root, "ModelStructure")
    deps = interface.dependencies
    outputs = interface.group("output")
    derivatives = interface.group("derivative")
    for v, d in zip(outputs, deps.outputs, strict=True):
        ET.SubElement(structure, "Output", {"valueReference": str(v.value_reference),
                                            "dependencies": _references(d, True)})
    for v, d in zip(derivatives, deps.derivatives, strict=True):
        ET.SubElement(structure, "ContinuousStateDerivative",
                      {"valueReference": str(v.value_reference),
                       "dependencies": _references(d, True)})
    initial = sorted(
        list(zip(derivatives, deps.initial_derivatives, strict=True))
        + list(zip(outputs, deps.initial_outputs, strict=True)),
        key=lambda item: item[0].value_reference,
    )
    for v, d in initial:
        ET.SubElement(structure, "InitialUnknown", {"valueReference": str(v.value_reference),
                                                    "dependencies": _references(d, True)})


def model_description_xml(interface: FmuInterface, fmi_version: str) -> str:
    """The ``modelDescription.xml`` text for FMI `fmi_version` ('2.0' or '3.0')."""
    fmi3 = fmi_version == "3.0"
    root = _root(interface, fmi3)
    _interface_elements(root, interface, fmi3)
    _header_elements(root, interface)
    variables = ET.SubElement(root, "ModelVariables")
    for v in interface.variables:
        if fmi3:
            attributes = _common_attributes(v)
            attributes.update(_real_attributes(v, True))
            ET.SubElement(variables, "Float64", attributes)
        else:
            scalar = ET.SubElement(variables, "ScalarVariable", _common_attributes(v))
            ET.SubElement(scalar, "Real", _real_attributes(v, False))
    if fmi3:
        _structure_fmi3(root, interface)
    else:
        _structure_fmi2(root, interface)
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def build_description_xml(interface: FmuInterface) -> str:
    """``sources/buildDescription.xml`` (FMI 3.0) listing the C sources of the FMU."""
    root = ET.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    configuration = ET.SubElement(root, "BuildConfiguration",
                                  {"modelIdentifier": interface.model_identifier})
    files = ET.SubElement(configuration, "SourceFileSet", {"language": "C99"})
    for name in interface.source_files:
        ET.SubElement(files, "SourceFile", {"name": name})
    ET.SubElement(configuration, "Library", {"name": "m"})
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
