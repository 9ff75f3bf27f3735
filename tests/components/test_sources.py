"""Sources and signal blocks: parameter, table and input modes, and integration."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hydrocomp import ParameterError, System, TimeTable, simulate
from hydrocomp.components import (
    AngleSensor,
    Constant,
    FlowSource,
    Inertia,
    Integrator,
    SpeedSource,
    TableSource,
    TorqueSource,
    Volume,
)


def driven_angle(source):
    s = System("drive")
    s.add(source, AngleSensor("angle"))
    s.connect(source.flange, s.angle.flange)
    return s


def test_speed_source_from_parameter_table_and_input():
    s = driven_angle(SpeedSource("drive"))
    res = simulate(s, 1.0, dt=0.5, rtol=1e-10, atol=1e-10)
    assert res.final("angle.angle") == pytest.approx(2000 * math.pi / 30, rel=1e-9)
    res = simulate(s, 1.0, dt=0.5, rtol=1e-10, atol=1e-10, parameters={"drive.speed": 3.0})
    assert res.final("angle.angle") == pytest.approx(3.0, rel=1e-9)

    ramp = TimeTable([0.0, 2.0], [0.0, 4.0])                 # w = 2 t
    res = simulate(driven_angle(SpeedSource("drive", table=ramp)), 2.0, dt=0.5,
                   rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(res["angle.angle"], res.t ** 2, rtol=1e-8, atol=1e-10)

    s = driven_angle(SpeedSource("drive", use_input=True))
    res = simulate(s, 2.0, dt=0.5, rtol=1e-10, atol=1e-10,
                   inputs={"drive.speed_input": lambda t: 5.0})
    assert res.final("angle.angle") == pytest.approx(10.0, rel=1e-9)


def test_torque_source_held_table_on_an_inertia():
    load = TimeTable([0.0, 1.0], [10.0, -20.0], "hold")
    s = System("rotor")
    s.add(Inertia("inertia", J=2.0), TorqueSource("load", table=load))
    s.connect(s.inertia.flange_b, s.load.flange)
    res = simulate(s, 2.0, dt=0.25, rtol=1e-10, atol=1e-10)
    expected = np.where(res.t <= 1.0, -5.0 * res.t, -5.0 + 10.0 * (res.t - 1.0))
    np.testing.assert_allclose(res["inertia.w"], expected, atol=1e-8)


def test_flow_source_from_input_fills_a_volume():
    s = System("fill")
    s.add(FlowSource("supply", use_input=True), Volume("volume", V=1e-3, m=0.0))
    s.connect(s.supply.port, s.volume.port)
    res = simulate(s, 0.01, dt=0.005, rtol=1e-10, atol=1e-10,
                   inputs={"supply.flow_input": 1e-5})
    # m = 0: constant secant modulus K0, tangent modulus K0 - P: P = K0 (1 - exp(-q t / V)).
    assert res.final("volume.p") == pytest.approx(1.56e9 * -math.expm1(-1e-5 / 1e-3 * 0.01),
                                                  rel=1e-8)


def test_integrator_of_constant_and_table():
    s = System("blocks")
    s.add(Constant("c", k=3.0), Integrator("i", k=0.5),
          TableSource("ramp", table=TimeTable([0.0, 4.0], [0.0, 8.0])), Integrator("j"))
    s.connect(s.c.y, s.i.u)
    s.connect(s.ramp.y, s.j.u)
    res = simulate(s, 4.0, dt=1.0, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(res["i.y"], 1.5 * res.t, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(res["j.y"], res.t ** 2, rtol=1e-8, atol=1e-10)
    res = simulate(s, 1.0, dt=1.0, initial={"i.integral": 2.0})
    assert res.final("i.y") == pytest.approx(3.5, rel=1e-6)


def test_source_configuration_errors():
    with pytest.raises(ValueError, match="not both"):
        SpeedSource("s", table=TimeTable([0.0], [1.0]), use_input=True)
    with pytest.raises(TypeError, match="TimeTable"):
        TorqueSource("t", table=[0.0, 1.0])
    with pytest.raises(TypeError, match="TimeTable"):
        TableSource("t", table=np.ones(3))
    with pytest.raises(ParameterError, match="unknown parameter"):
        SpeedSource("s", w=1.0)


def test_torque_source_default_is_no_load():
    # TorqueSource's docstring: `torque` defaults to 0, so a spinning inertia keeps its speed.
    s = System("coast")
    s.add(Inertia("inertia", J=2.0, w_start=3.0), TorqueSource("load"))
    s.connect(s.inertia.flange_b, s.load.flange)
    res = simulate(s, 1.0, dt=0.1, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(res["inertia.w"], 3.0, rtol=1e-12)
