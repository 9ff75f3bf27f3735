"""An exported FMU carries each input's declared range and refuses values outside it, as it
does for parameters; its unit definitions give every unit in SI base units."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
import zipfile

import pytest

from hydrocomp.library.excavator import initial_conditions, swing_plant

from .conftest import Instance


@pytest.fixture(scope="module")
def swing():
    return swing_plant().compile()


@pytest.mark.parametrize("fmi_version, kind", [("2.0", "me"), ("3.0", "cs")])
def test_an_input_outside_its_range_or_not_finite_is_refused(swing, export_cache, fmi_version,
                                                               kind):
    path = export_cache(swing, "swing", fmi_version, kind, start_values=initial_conditions())
    inst = Instance(path, kind)
    variable = next(v for v in inst.md.modelVariables if v.name == "pump.swash_fraction")
    assert (float(variable.min), float(variable.max)) == (0.0, 1.0)  # declared in machines.py
    setter = inst.fmu.setFloat64 if inst.fmi3 else inst.fmu.setReal
    ref = [inst.vr["pump.swash_fraction"]]
    for value, message in ((1.5, "input pump.swash_fraction = 1.5 is outside its valid "
                                 "range [0, 1]"),
                           (-1e300, "input pump.swash_fraction = -1e+300 is outside"),
                           (math.nan, "pump.swash_fraction = nan rejected")):
        inst.initialize()
        inst.expect_error(setter, ref, [value], match=message)
    inst.initialize()
    setter(ref, [0.5])
    assert inst.get("pump.swash_fraction") == [0.5]
    inst.free()


def test_unit_definitions_are_in_si_base_units(swing, export_cache):
    path = export_cache(swing, "swing", "2.0", "me", start_values=initial_conditions())
    with zipfile.ZipFile(path) as archive:
        root = ET.fromstring(archive.read("modelDescription.xml"))
    units = {u.get("name"): u.find("BaseUnit") for u in root.iter("Unit")}
    declared = {v.get("unit") for v in root.iter("Real") if v.get("unit")}
    assert declared <= set(units)
    # Pa = kg m^-1 s^-2, N m = kg m^2 s^-2, m^3/s, rad/s = rad s^-1 (FMI 2.0 section 2.2.2)
    assert units["Pa"].attrib == {"kg": "1", "m": "-1", "s": "-2"}
    assert units["N.m"].attrib == {"kg": "1", "m": "2", "s": "-2"}
    assert units["m3/s"].attrib == {"m": "3", "s": "-1"}
    assert units["rad/s"].attrib == {"s": "-1", "rad": "1"}


@pytest.mark.parametrize("option, value, words", [
    ("stop_time", -5.0, ["stop_time [s]", "after start_time = 0 s", "-5"]),
    ("stop_time", math.inf, ["stop_time [s]", "inf"]),
    ("step_size", 0.0, ["step_size [s]", "> 0", "0"]),
])
def test_export_refuses_a_bad_default_experiment(oscillator, tmp_path, option, value, words):
    from hydrocomp.fmu import export_fmu
    from hydrocomp.fmu.codegen import FmuExportError

    with pytest.raises(FmuExportError) as info:
        export_fmu(oscillator, tmp_path / "x.fmu", compile=False, **{option: value})
    for word in words:
        assert word in str(info.value)
    assert list(tmp_path.iterdir()) == []
