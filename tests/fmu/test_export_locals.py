"""Chosen internal variables as FMI locals, and display units in the model description.

The locals are checked two ways: against `hydrocomp.simulate` (CVODES at rtol = atol =
1e-10) at the FMU's own output times, and against the laminar leakage law
q = K (p_a - p_b) evaluated on the FMU's own recorded manifold pressure. The display-unit
factors are checked against a pint registry of the test's own (not hydrocomp's).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
import zipfile

import fmpy
import numpy as np
import pint
import pytest
from fmpy.validation import validate_fmu

from hydrocomp.cli import main as cli_main
from hydrocomp.fmu import FmuExportError, export_fmu
from hydrocomp.library.excavator import swing_plant
from hydrocomp.simulate import simulate

from .test_export_hydraulic import relief_circuit

LOCALS = ["relief.q", "leakage.q", "manifold.port.q"]
SUPPLY = 1e-3  # m3/s into the manifold


@pytest.fixture(scope="module")
def relief():
    return relief_circuit().compile()


def _description(path) -> ET.Element:
    with zipfile.ZipFile(path) as archive:
        return ET.fromstring(archive.read("modelDescription.xml"))


def _unique_times(result: np.ndarray) -> np.ndarray:
    """The rows at times that occur once: FMPy records a time event (the pilot's step at
    50 ms) twice, before and after, and simulate gives one value there."""
    times, counts = np.unique(result["time"], return_counts=True)
    return result[np.isin(result["time"], times[counts == 1])]


@pytest.mark.parametrize(("fmi_version", "kind"), [
    ("2.0", "me"), ("2.0", "cs"), ("3.0", "me"), ("3.0", "cs")])
def test_chosen_locals_recorded_by_fmpy_equal_simulate(relief, tmp_path, fmi_version, kind):
    path = export_fmu(relief, tmp_path / f"relief_{kind}.fmu", fmi_version, kind,
                      variables=LOCALS, start_values={"supply.flow_input": SUPPLY})
    assert validate_fmu(str(path)) == []
    names = {v.name: v for v in fmpy.read_model_description(str(path)).modelVariables}
    for name in LOCALS:
        assert (names[name].causality, names[name].variability) == ("local", "continuous")
    # not outputs: the ModelStructure lists the one output, gauge.p
    root = _description(path)
    outputs = (root.findall("ModelStructure/Output") if fmi_version == "3.0"
               else root.findall("ModelStructure/Outputs/Unknown"))
    assert len(outputs) == 1
    options = ({"relative_tolerance": 1e-10} if kind == "me"
               else {"start_values": {"cosim.tolerance": 1e-10}})
    start = {"supply.flow_input": SUPPLY, **options.pop("start_values", {})}
    result = _unique_times(fmpy.simulate_fmu(
        str(path), stop_time=0.1, output_interval=0.005, output=["manifold.p", *LOCALS],
        start_values=start, **options))
    native = simulate(relief, t=result["time"], inputs={"supply.flow_input": SUPPLY},
                      rtol=1e-10, atol=1e-10)
    for name in ["manifold.p", *LOCALS]:
        scale = np.max(np.abs(native[name]))
        assert scale > 0, name
        assert np.max(np.abs(result[name] - native[name])) <= 1e-6 * scale, name
    # the leakage law on the FMU's own pressure, to round-off (the tank is at 0 Pa gauge)
    K = relief.p0[relief.parameter_names.index("leakage.K")]
    np.testing.assert_allclose(result["leakage.q"], K * result["manifold.p"], rtol=1e-12,
                               atol=1e-18)
    # the pilot's 0.2 L/s from 50 ms on is part of the manifold port's flow balance
    late = result["time"] > 0.06
    np.testing.assert_allclose(
        result["manifold.port.q"][late],
        -(SUPPLY + 2e-4 - result["relief.q"][late] - result["leakage.q"][late]),
        rtol=1e-9, atol=1e-12 * SUPPLY)


def test_unknown_or_already_exposed_variables_are_refused(relief, tmp_path):
    with pytest.raises(FmuExportError, match=r"no variable 'relief.qq'.*did you mean 'relief.q'"):
        export_fmu(relief, tmp_path / "a.fmu", variables=["relief.qq"], compile=False)
    with pytest.raises(FmuExportError, match=r"'manifold.p' is a state .* exposes anyway"):
        export_fmu(relief, tmp_path / "b.fmu", variables=["manifold.p"], compile=False)
    with pytest.raises(FmuExportError, match=r"'relief.q' of model .* is chosen twice"):
        export_fmu(relief, tmp_path / "c.fmu", variables=["relief.q", "relief.q"],
                   compile=False)


def test_the_cli_exposes_variables(tmp_path, capsys):
    path = tmp_path / "relief.fmu"
    code = cli_main(["export-fmu", "tests.fmu.test_export_hydraulic:relief_circuit", str(path),
                     "--variable", "relief.q", "--variable", "leakage.q", "--no-compile"])
    assert code == 0, capsys.readouterr().err
    names = {v.name: v.causality for v in fmpy.read_model_description(str(path)).modelVariables}
    assert names["relief.q"] == names["leakage.q"] == "local"


#: a registry of the test's own, not hydrocomp's: "rev" is pint's revolution (2 pi rad)
UREG = pint.UnitRegistry()


def _pint_factor(unit: str, display: str) -> float:
    return float(UREG.Quantity(1.0, unit).to(display).magnitude)


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_display_units_in_the_model_description(tmp_path, fmi_version):
    model = swing_plant().compile()
    path = export_fmu(model, tmp_path / "swing.fmu", fmi_version, "me", compile=False,
                      variables=["pump.dp"])
    root = _description(path)
    if fmi_version == "3.0":
        attributes = {v.get("name"): v.attrib for v in root.iter("Float64")}
    else:
        attributes = {v.get("name"): v.find("Real").attrib for v in root.iter("ScalarVariable")}
    expected = {"pump.displacement": ("m3/rad", "cm3/rev"), "hose.p": ("Pa", "bar"),
                "inertia.w": ("rad/s", "rpm"), "pump.dp": ("Pa", "bar")}
    for name, (unit, display) in expected.items():
        assert attributes[name]["unit"] == unit, name
        assert attributes[name]["displayUnit"] == display, name
    units = {u.get("name"): u for u in root.iter("Unit")}
    checks = {("m3/rad", "cm3/rev"): ("m**3/radian", "cm**3/revolution"),
              ("Pa", "bar"): ("Pa", "bar"), ("rad/s", "rpm"): ("radian/s", "rpm"),
              ("rad", "deg"): ("radian", "degree")}
    for (unit, display), (pint_unit, pint_display) in checks.items():
        shown = {d.get("name"): d for d in units[unit].findall("DisplayUnit")}
        factor = float(shown[display].get("factor"))
        # value[display] = factor * value[unit] + offset (no offset for these)
        assert factor == pytest.approx(_pint_factor(pint_unit, pint_display), rel=1e-14)
        assert shown[display].get("offset") is None
    # 1 m3/rad = 2 pi 1e6 cm3/rev, 1 rad/s = 60 / (2 pi) rpm
    assert float(units["m3/rad"].find("DisplayUnit").get("factor")) == pytest.approx(
        2 * math.pi * 1e6, rel=1e-14)
    # FMPy reads the conversion too
    md = fmpy.read_model_description(str(path))
    rpm = next(d for u in md.unitDefinitions if u.name == "rad/s" for d in u.displayUnits
               if d.name == "rpm")
    assert float(rpm.factor) == pytest.approx(60 / (2 * math.pi), rel=1e-14)
