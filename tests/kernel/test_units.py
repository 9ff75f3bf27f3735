"""Units as data: declared units are parsed, connections are checked dimensionally, values
with units are converted to SI (1 bar = 1e5 Pa, 1 rpm = 2 pi / 60 rad/s by definition)."""

from __future__ import annotations

import math

import numpy as np
import pint
import pytest

from hydrocomp import Component, Parameter, System, TimeTable, simulate
from hydrocomp.components import (
    FixedDisplacementMotor,
    Hose,
    Inertia,
    ReliefValve,
    SpeedSensor,
    SpeedSource,
    Tank,
    VariableDisplacementPump,
)
from hydrocomp.errors import ConnectError, ParameterError, UnitError
from hydrocomp.units import base_unit_exponents, to_si


def test_an_unknown_unit_is_an_error_when_the_class_is_defined():
    with pytest.raises(UnitError, match=r"Valve\.opening: unknown unit 'frob2/s'"):
        class Valve(Component):  # noqa: F841 - the class statement itself must fail
            opening = Parameter(1.0, "frob2/s", "opening")


def test_an_unknown_unit_of_a_variable_is_an_error_when_it_is_declared():
    class Gadget(Component):
        def build(self) -> None:
            self.input("level", unit="m/sx")

    with pytest.raises(UnitError, match=r"Gadget 'g': input 'level': unknown unit 'm/sx'"):
        Gadget("g")


def test_connecting_rad_per_s_to_a_dimensionless_input_names_both_ports_and_units():
    circuit = System("c")
    circuit.add(SpeedSensor("tach"), VariableDisplacementPump("pump"))
    with pytest.raises(ConnectError) as info:
        circuit.connect(circuit.tach.w, circuit.pump.swash_fraction)
    message = str(info.value)
    for text in ("tach.w", "[rad/s]", "pump.swash_fraction", "[1]", "Gain"):
        assert text in message


def drive(prime_mover: SpeedSource, hose: Hose, relief: ReliefValve) -> System:
    circuit = System("drive")
    circuit.add(prime_mover, VariableDisplacementPump("pump"), hose, relief,
                FixedDisplacementMotor("motor"), Inertia("shaft", J=7.2579), Tank("tank"))
    circuit.connect(circuit.prime_mover.flange, circuit.pump.flange)
    circuit.connect(circuit.tank.port, circuit.pump.port_a, circuit.motor.port_b,
                    circuit.relief.port_b)
    circuit.connect(circuit.pump.port_b, circuit.hose.port_a, circuit.motor.port_a,
                    circuit.relief.port_a)
    circuit.connect(circuit.motor.flange, circuit.shaft.flange_a)
    return circuit


def test_quantities_give_the_same_model_as_si_numbers():
    typed = drive(SpeedSource("prime_mover", speed="2000 rpm"), Hose("hose", length="5 m"),
                  ReliefValve("relief", cracking_pressure="350 bar"))
    si = drive(SpeedSource("prime_mover", speed=2000 * 2 * math.pi / 60),
               Hose("hose", length=5.0), ReliefValve("relief", cracking_pressure=350e5))
    m_typed, m_si = typed.compile(), si.compile()
    assert m_typed.parameter_names == m_si.parameter_names
    np.testing.assert_array_equal(m_typed.p0, m_si.p0)
    assert typed.prime_mover.parameter_value("speed") == pytest.approx(2000 * math.pi / 30,
                                                                       rel=1e-15)
    assert typed.relief.parameter_value("cracking_pressure") == pytest.approx(35e6, rel=1e-15)
    runs = [simulate(m, 1.0, inputs={"pump.swash_fraction": 0.5},
                     initial={"hose.p": 10e6}) for m in (m_typed, m_si)]
    np.testing.assert_array_equal(runs[0]["shaft.w"], runs[1]["shaft.w"])


def test_a_pint_quantity_of_another_registry_is_converted():
    other = pint.UnitRegistry()
    assert Hose("h", length=other.Quantity(500, "cm")).parameter_value("length") == 5.0


def test_a_quantity_of_the_wrong_dimension_names_parameter_and_both_units():
    with pytest.raises(ParameterError) as info:
        ReliefValve("relief", cracking_pressure="350 rpm")
    message = str(info.value)
    for text in ("ReliefValve 'relief'", "cracking_pressure", "rpm", "[Pa]"):
        assert text in message


def test_bare_numbers_stay_si_and_booleans_are_refused():
    assert Inertia("shaft", J=2).parameter_value("J") == 2.0
    with pytest.raises(ParameterError, match=r"Inertia 'shaft'.*'J' must be a number.*True"):
        Inertia("shaft", J=True)


def test_inputs_initial_values_overrides_and_tables_accept_quantities():
    circuit = drive(SpeedSource("prime_mover"), Hose("hose"), ReliefValve("relief"))
    model = circuit.compile()
    si = simulate(model, 0.5, inputs={"pump.swash_fraction": 0.5},
                  initial={"hose.p": 10e6, "shaft.w": 2 * math.pi},
                  parameters={"prime_mover.speed": 1500 * math.pi / 30})
    typed = simulate(model, 0.5, inputs={"pump.swash_fraction": "50 %"},
                     initial={"hose.p": "100 bar", "shaft.w": "60 rpm"},
                     parameters={"prime_mover.speed": "1500 rpm"})
    np.testing.assert_allclose(typed["shaft.w"], si["shaft.w"], rtol=1e-12)
    ureg = pint.UnitRegistry()
    table = TimeTable(ureg.Quantity([0.0, 1.0], "s"), ureg.Quantity([1500, 2000], "rpm"))
    np.testing.assert_allclose(table.values, np.array([1500, 2000]) * math.pi / 30)
    assert table.unit == "rad/s"
    with pytest.raises(UnitError, match=r"speed_table.*\[rad/s\].*\[kg/m/s\*\*2\]"):
        SpeedSource("prime_mover", table=TimeTable([0, 1], ureg.Quantity([1, 2], "bar")))


def test_fmi_base_units_of_the_declared_units():
    # N m = kg m^2 s^-2; m^3/(s Pa) = m^4 s kg^-1; cm^3/rev = 1e-6 / (2 pi) m^3/rad.
    assert base_unit_exponents("N.m") == ({"kg": 1, "m": 2, "s": -2}, 1.0)
    assert base_unit_exponents("m3/(s.Pa)") == ({"kg": -1, "m": 4, "s": 1}, 1.0)
    exps, factor = base_unit_exponents("cm3/rev")
    assert exps == {"m": 3, "rad": -1} and factor == pytest.approx(1e-6 / (2 * math.pi))
    assert to_si("2000 rpm", "rad/s", "x") == pytest.approx(2000 * 2 * math.pi / 60)
