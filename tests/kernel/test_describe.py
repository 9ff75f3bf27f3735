"""Discoverability: describe() tables, the describe command, Parameter repr, result units."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from hydrocomp import cli, simulate
from hydrocomp.components import CheckValve, VariableDisplacementPump
from hydrocomp.errors import UnitError

from .test_monitors import overrunning_drive


def test_describe_lists_ports_parameters_signals_and_variables():
    text = VariableDisplacementPump.describe()
    for line in ("displacement", "m3/rad", "(0, inf]", "port_a  hydraulic   p [Pa], q [m3/s]",
                 "flange  rotational  w [rad/s], tau [N.m]",
                 "swash_fraction  1     [0, 1]", "loss_power       W     [0, inf]",
                 "volumetric_efficiency"):
        assert line in text, line
    # On an instance, the one-line label used in messages is label().
    assert VariableDisplacementPump("pump").label() == "VariableDisplacementPump 'pump'"


def _row(text: str, section: str, name: str) -> list[str]:
    """The cells (split on blanks) of the row `name` in the `section` of a describe table."""
    lines = text.splitlines()
    start = lines.index(section)
    return next(line.split() for line in lines[start + 3:] if line.split()[0] == name)


def test_describe_shows_display_units_beside_si():
    # 140 cm3/rev given in SI: 140e-6 m3 per revolution of 2 pi rad.
    pump = VariableDisplacementPump("pump", displacement=140e-6 / (2 * math.pi))
    row = _row(pump.describe(), "parameters", "displacement")
    assert row[:3] == ["displacement", "140", "cm3/rev"]
    assert float(row[3]) == pytest.approx(140e-6 / (2 * math.pi), rel=1e-5)
    assert row[4] == "m3/rad"
    # The swash angle's range (0, pi/2) rad is shown in degrees: (0, 90).
    assert "(0, 90)" in pump.describe()
    # The rated pressure 35 MPa is 350 bar (1 bar = 1e5 Pa).
    assert _row(pump.describe(), "ratings (monitored, not parameters)",
                "rated_pressure")[1:3] == ["350", "bar"]


def test_describe_on_an_instance_shows_its_values():
    default = _row(VariableDisplacementPump.describe(), "parameters", "viscosity")
    assert default[:3] == ["viscosity", "18", "mPa.s"]  # the default 0.018 Pa.s
    pump = VariableDisplacementPump("pump", displacement="100 cm3/rev", viscosity=0.046)
    text = pump.describe()
    assert text.splitlines()[0].startswith("VariableDisplacementPump 'pump': ")
    assert _row(text, "parameters", "viscosity")[:3] == ["viscosity", "46", "mPa.s"]
    assert _row(text, "parameters", "displacement")[:3] == ["displacement", "100", "cm3/rev"]
    assert _row(text, "parameters", "displacement")[0:2] != default[0:2]
    assert "<pre>" in pump._repr_html_() and "46" in pump._repr_html_()


def test_a_composite_lists_its_parts_and_values():
    from hydrocomp import System
    from hydrocomp.components import SpeedSource

    system = System("rig", [SpeedSource("drive", speed="1500 rpm"),
                            VariableDisplacementPump("pump")])
    text = system.describe()
    assert text.splitlines()[0].startswith("System 'rig': A composition of components")
    assert _row(text, "parts", "drive")[1] == "SpeedSource"
    assert _row(system.drive.describe(), "parameters", "speed")[1:3] == ["1500", "rpm"]


def test_a_display_unit_of_another_dimension_is_refused():
    from hydrocomp import Parameter

    with pytest.raises(UnitError, match=r"display unit \[rpm\] cannot show \[Pa\]"):
        Parameter(1.0, "Pa", "gauge pressure", display_unit="rpm")


def test_parameter_repr_is_readable():
    assert repr(CheckValve.cracking_pressure) == (
        "Parameter cracking_pressure = 30000 [Pa] in [0, inf] 'cracking pressure'")


def test_the_describe_command_and_list(capsys):
    assert cli.main(["describe", "VariableDisplacementPump"]) == 0
    assert capsys.readouterr().out.strip() == VariableDisplacementPump.describe()
    assert cli.main(["describe", "--list"]) == 0
    listed = capsys.readouterr().out
    assert "VariableDisplacementPump" in listed and "CheckValve" in listed
    assert cli.main(["describe", "VariableDisplacmentPump"]) == 2
    assert "did you mean VariableDisplacementPump" in capsys.readouterr().err


def test_csv_headers_carry_units_and_display_units_convert(tmp_path):
    res = simulate(overrunning_drive(makeup=True), 0.5, dt=0.1,
                   inputs={"pump.swash_fraction": 0.1},
                   initial={"hose.p": 1e6, "shaft.w": 150.0})
    path = res.to_csv(tmp_path / "r.csv", ["shaft.w", "hose.p", "pump.swash_fraction"],
                      units={"shaft.w": "rpm", "hose.p": "MPa"})
    with path.open() as fh:
        header, *rows = list(csv.reader(fh))
    assert header == ["time [s]", "shaft.w [rpm]", "hose.p [MPa]", "pump.swash_fraction [1]"]
    table = np.array(rows, dtype=float)
    # 1 rpm = 2 pi / 60 rad/s, 1 MPa = 1e6 Pa.
    np.testing.assert_allclose(table[:, 1], res["shaft.w"] * 60 / (2 * math.pi), rtol=1e-12)
    np.testing.assert_allclose(table[:, 2], res["hose.p"] / 1e6, rtol=1e-12)
    fig = res.plot(["shaft.w"], tmp_path / "w.png", units={"shaft.w": "rpm"})
    assert fig.axes[0].get_ylabel() == "shaft.w\n[rpm]"
    with pytest.raises(UnitError, match=r"units\['hose.p'\]: \[Pa\] cannot be shown in \[rpm\]"):
        res.to_csv(tmp_path / "bad.csv", ["hose.p"], units={"hose.p": "rpm"})


def test_results_in_the_components_display_units(tmp_path):
    res = simulate(overrunning_drive(makeup=True), 0.5, dt=0.1,
                   inputs={"pump.swash_fraction": 0.1},
                   initial={"hose.p": 1e6, "shaft.w": 150.0})
    assert res.display_units["shaft.w"] == "rpm" and res.display_units["hose.p"] == "bar"
    # port variables too: pressures in bar, flows in L/min, speeds in rpm
    assert (res.display_units["pump.port_b.p"], res.display_units["pump.port_b.q"],
            res.display_units["pump.flange.w"]) == ("bar", "L/min", "rpm")
    path = res.to_csv(tmp_path / "r.csv", ["shaft.w", "hose.p", "pump.swash_fraction"],
                      units="display")
    with path.open() as fh:
        header, *rows = list(csv.reader(fh))
    # the swash fraction declares no display unit: SI
    assert header == ["time [s]", "shaft.w [rpm]", "hose.p [bar]", "pump.swash_fraction [1]"]
    table = np.array(rows, dtype=float)
    # 1 rpm = 2 pi / 60 rad/s, 1 bar = 1e5 Pa.
    np.testing.assert_allclose(table[:, 1], res["shaft.w"] * 60 / (2 * math.pi), rtol=1e-12)
    np.testing.assert_allclose(table[:, 2], res["hose.p"] / 1e5, rtol=1e-12)
    # a parameter in its display unit: the thesis's 140 cm3/rev
    values, unit = res.in_units("pump.displacement", "display")
    assert unit == "cm3/rev" and values[0] == pytest.approx(140.0, rel=1e-12)
    fig = res.plot(["hose.p"], tmp_path / "p.png", units="display")
    assert fig.axes[0].get_ylabel() == "hose.p\n[bar]"
    table_html = res._repr_html_()
    assert "<td>hose.p</td><td>bar</td>" in table_html
    assert f"<td>{res['hose.p'][-1] / 1e5:.6g}</td>" in table_html
    with pytest.raises(ValueError, match="units must be a mapping of names to units or "
                                         "'display', got 'SI'"):
        res.in_units("hose.p", "SI")


def test_messages_name_components_by_their_label():
    """describe() on an instance is its whole table; a message that embeds it (an error, a
    rating's text) would print pages. Messages use label()."""
    import re
    from pathlib import Path

    package = Path(__file__).resolve().parents[2] / "hydrocomp"
    receivers = r"(?:self|component|comp|owner|system|root|block|instance|part)"
    embedded = re.compile(rf"\{{{receivers}(?:\.\w+)*\.describe\(\)\}}"
                          rf"|label = {receivers}\.describe\(\)$")
    found = [f"{path.relative_to(package.parent)}:{k}" for path in sorted(package.rglob("*.py"))
             for k, line in enumerate(path.read_text().splitlines(), start=1)
             if embedded.search(line) and "cls.describe()" not in line]
    assert not found, f"use label() for the one-line name in messages: {found}"
