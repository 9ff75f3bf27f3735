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
    # On an instance, describe() stays the one-line label used in messages.
    assert VariableDisplacementPump("pump").describe() == "VariableDisplacementPump 'pump'"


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
