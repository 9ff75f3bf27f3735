"""The displacement table: CSV round trip, the CasADi look-up and the table component."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from hydrocomp import System, simulate
from hydrocomp.components.control_tables import LookupTable2D
from hydrocomp.design.lookup import DisplacementTable


def small_table() -> DisplacementTable:
    motor = np.array([[0.1, 0.3, 1.0], [0.2, np.nan, 1.0]])
    status = np.array([["optimal", "optimal", "optimal"],
                       ["optimal", "infeasible", "flow-limited"]], dtype=object)
    return DisplacementTable([0.25, 0.5], [10.0, 50.0, 100.0], motor,
                             pump_fraction=np.full((2, 3), 0.5),
                             pressure=np.full((2, 3), 1e7), efficiency=np.full((2, 3), 0.8),
                             status=status, viscosity=0.018, pump_speed=209.4)


def test_csv_round_trip(tmp_path):
    table = small_table()
    path = table.to_csv(tmp_path / "sub" / "table.csv")
    back = DisplacementTable.from_csv(path)
    assert np.array_equal(back.speed_ratios, table.speed_ratios)
    assert np.array_equal(back.torques, table.torques)
    assert np.array_equal(back.motor_fraction, table.motor_fraction, equal_nan=True)
    assert np.array_equal(back.pressure, table.pressure)
    assert back.status[1, 1] == "infeasible" and back.status[1, 2] == "flow-limited"
    assert back.viscosity == 0.018 and back.pump_speed == 209.4
    header = path.read_text().splitlines()[0]
    assert header.startswith("speed_ratio,torque,motor_swash_fraction")


def test_csv_of_the_optimizer_round_trips(nlp_table, tmp_path):
    back = DisplacementTable.from_csv(nlp_table.to_csv(tmp_path / "table.csv"))
    assert np.array_equal(back.motor_fraction, nlp_table.motor_fraction)
    assert np.array_equal(back.status, nlp_table.status)
    assert back(0.25, 100.0) == pytest.approx(nlp_table.motor_fraction[0, 3], abs=1e-15)


def test_csv_errors(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("speed_ratio,torque\n0.25,10\n")
    with pytest.raises(ValueError, match="motor_swash_fraction"):
        DisplacementTable.from_csv(path)
    path.write_text("speed_ratio,torque,motor_swash_fraction\n0.25,10,0.5\n0.5,10,0.5\n"
                    "0.25,50,0.5\n")
    with pytest.raises(ValueError, match="full grid"):
        DisplacementTable.from_csv(path)
    with pytest.raises(ValueError, match="strictly increasing"):
        DisplacementTable([0.5, 0.25], [10, 50], np.ones((2, 2)))
    with pytest.raises(ValueError, match="shape"):
        DisplacementTable([0.25, 0.5], [10, 50], np.ones((3, 2)))


def test_interpolant_is_bilinear_and_clamped():
    table = small_table()
    f = table.interpolant()
    assert float(f([0.25, 10.0])) == pytest.approx(0.1)
    assert float(f([0.25, 30.0])) == pytest.approx(0.2)            # halfway 0.1 -> 0.3
    assert float(f([0.5, 50.0])) == pytest.approx(1.0)             # infeasible -> fill 1
    assert table(0.375, 10.0) == pytest.approx(0.15)
    assert table(0.1, 5.0) == pytest.approx(0.1)                   # clamped, no extrapolation
    assert table(2.0, 500.0) == pytest.approx(1.0)
    values = table(np.array([0.25, 0.5]), np.array([10.0, 10.0]))
    assert values.shape == (2,) and np.allclose(values, [0.1, 0.2])
    assert table(0.5, 50.0, fill_value=0.7) == pytest.approx(0.7)


def test_expression_in_an_sx_function():
    table = small_table()
    r, T = ca.SX.sym("r"), ca.SX.sym("T")
    f = ca.Function("schedule", [r, T], [table.expression(r, T)])
    assert float(f(0.25, 30.0)) == pytest.approx(0.2)
    assert float(f(-1.0, 1e4)) == pytest.approx(1.0)


def test_table_component_in_a_circuit(nlp_table):
    circuit = System("schedule")
    circuit.add(nlp_table.component("table"))
    result = simulate(circuit, 1.0, dt=0.5,
                      inputs={"table.speed_ratio": lambda t: 0.25 + 0.25 * t,
                              "table.torque": 100.0})
    expected = [nlp_table(0.25, 100.0), nlp_table(0.375, 100.0), nlp_table(0.5, 100.0)]
    assert np.allclose(result["table.swash_fraction"], expected, atol=1e-12)


def test_lookup_component_checks_its_table():
    with pytest.raises(ValueError, match="finite"):
        LookupTable2D("t", [0, 1], [0, 1], [[0, np.nan], [1, 1]])
    with pytest.raises(ValueError, match="shape"):
        LookupTable2D("t", [0, 1], [0, 1, 2], [[0, 1], [1, 1]])
    with pytest.raises(ValueError, match="distinct"):
        LookupTable2D("t", [0, 1], [0, 1], [[0, 1], [1, 1]], inputs=("a", "a"))
    block = LookupTable2D("t", [0, 1], [0, 2], [[0, 2], [1, 3]])
    assert set(block.ports) == {"u1", "u2", "y"}


def test_format_looks_like_table_3(nlp_table):
    text = nlp_table.format()
    assert text.splitlines()[0].split()[-1] == "400"
    assert len(text.splitlines()) == 5
