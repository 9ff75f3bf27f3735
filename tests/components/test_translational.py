"""Translational mechanics against closed forms: oscillation period and damped decay, a
mass under a force and under gravity, the position filter, sensors and energy accounts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hydrocomp import ConnectError, ParameterError, System, der, simulate
from hydrocomp.components import (
    FixedPosition,
    ForceSensor,
    ForceSource,
    Mass,
    PositionSensor,
    PositionSource,
    SpeedSource,
    Spring,
    SpringDamper,
    TranslationalDamper,
    VelocitySensor,
)


def oscillator(m: float, c: float, d: float = 0.0) -> System:
    """A mass on a spring (and a damper) to a wall."""
    s = System("oscillator")
    s.add(Mass("mass", m=m), Spring("spring", c=c), TranslationalDamper("damper", d=d),
          FixedPosition("wall"), PositionSensor("position"), VelocitySensor("speedometer"))
    s.connect(s.wall.flange, s.spring.flange_a, s.damper.flange_a)
    s.connect(s.spring.flange_b, s.damper.flange_b, s.mass.flange_a, s.position.flange,
              s.speedometer.flange)
    return s


def test_mass_spring_oscillates_with_the_period_2_pi_sqrt_m_over_k():
    m, k, x0 = 2.0, 800.0, 0.1
    period = 2 * math.pi * math.sqrt(m / k)  # 0.3142 s
    res = simulate(oscillator(m, k), 1.0, dt=1e-3, rtol=1e-11, atol=1e-12,
                   initial={"mass.s": x0})
    x = res["mass.s"]
    # Upward zero crossings, located by linear interpolation between samples.
    k_up = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    crossings = res.t[k_up] - x[k_up] * (res.t[k_up + 1] - res.t[k_up]) / (x[k_up + 1] - x[k_up])
    assert len(crossings) == 3
    # Interpolating a sine linearly over 1 ms moves a zero crossing by far less than 1e-6 s.
    np.testing.assert_allclose(np.diff(crossings), period, rtol=1e-6)
    # The whole trajectory: x0 cos(w t), v = -x0 w sin(w t), w = sqrt(k/m).
    w = math.sqrt(k / m)
    np.testing.assert_allclose(x, x0 * np.cos(w * res.t), atol=1e-8)
    np.testing.assert_allclose(res["speedometer.v"], -x0 * w * np.sin(w * res.t), atol=1e-7)
    np.testing.assert_allclose(res["position.s"], x, atol=1e-15)
    # Energy: kinetic + elastic = k x0^2 / 2 throughout (no damper).
    total = res["mass.kinetic_energy"] + res["spring.stored_energy"]
    np.testing.assert_allclose(total, 0.5 * k * x0**2, rtol=1e-7)


@pytest.mark.parametrize("parts", ["spring_and_damper", "spring_damper"])
def test_damped_oscillation_decays_as_the_underdamped_closed_form(parts):
    m, k, d, x0 = 2.0, 800.0, 8.0, 0.1
    if parts == "spring_and_damper":
        s = oscillator(m, k, d)
        dissipated, stored = "damper.loss_power", "spring.stored_energy"
    else:
        s = System("oscillator")
        s.add(Mass("mass", m=m), SpringDamper("spring", c=k, d=d), FixedPosition("wall"))
        s.connect(s.wall.flange, s.spring.flange_a)
        s.connect(s.spring.flange_b, s.mass.flange_a)
        dissipated, stored = "spring.loss_power", "spring.stored_energy"
    # The dissipated energy as a quadrature of the same DAE, as the studies' energy accounts.
    lost = s.variable("lost", unit="J", description="energy dissipated")
    s.equation(der(lost) == getattr(s, dissipated.split(".")[0]).symbol("loss_power"))
    res = simulate(s, 1.0, dt=1e-3, rtol=1e-11, atol=1e-12, initial={"mass.s": x0})
    w0 = math.sqrt(k / m)
    zeta = d / (2 * math.sqrt(k * m))            # 0.1
    wd = w0 * math.sqrt(1 - zeta**2)
    t = res.t
    x = x0 * np.exp(-zeta * w0 * t) * (np.cos(wd * t) + zeta * w0 / wd * np.sin(wd * t))
    np.testing.assert_allclose(res["mass.s"], x, atol=1e-8)
    # Energy: what kinetic + elastic lose is the integral of the loss power.
    energy = res["mass.kinetic_energy"] + res[stored]
    np.testing.assert_allclose(energy + res["lost"], 0.5 * k * x0**2, rtol=1e-8)
    assert res.final("lost") > 0.9 * 0.5 * k * x0**2   # e^(-2 zeta w0 t) = 0.3 % left
    assert res[dissipated].min() >= 0.0


def test_force_on_a_mass_accelerates_it_and_gravity_pulls_it_down():
    # F = 30 N on 1.5 kg for 2 s: s = F t^2 / (2 m); the sensor passes F through.
    s = System("push")
    s.add(ForceSource("push", force=30.0), ForceSensor("load_cell"), Mass("mass", m=1.5))
    s.connect(s.push.flange, s.load_cell.flange_a)
    s.connect(s.load_cell.flange_b, s.mass.flange_a)
    res = simulate(s, 2.0, dt=0.1, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(res["mass.s"], 30.0 * res.t**2 / (2 * 1.5), rtol=1e-9,
                               atol=1e-12)
    np.testing.assert_allclose(res["load_cell.force"], 30.0, rtol=1e-12)

    # Vertical motion, s upwards, free fall from 10 m at 2 m/s up: s = 10 + 2 t - g t^2 / 2,
    # and the potential energy m g s trades against the kinetic.
    g = 9.80665
    fall = System("fall")
    fall.add(Mass("mass", m=3.0, g=g, s_start=10.0, v_start=2.0),
             ForceSource("nothing", force=0.0))
    fall.connect(fall.mass.flange_a, fall.nothing.flange)
    res = simulate(fall, 1.0, dt=0.1, rtol=1e-10, atol=1e-12)
    # Global error of an integration at a local tolerance of 1e-10.
    np.testing.assert_allclose(res["mass.s"], 10.0 + 2.0 * res.t - g * res.t**2 / 2,
                               rtol=1e-8)
    total = res["mass.kinetic_energy"] + res["mass.potential_energy"]
    np.testing.assert_allclose(total, 0.5 * 3.0 * 2.0**2 + 3.0 * g * 10.0, rtol=1e-9)


def test_position_source_drives_a_mass_through_its_filter():
    # The reference steps to 0.2 m at t = 0; the filter's states obey
    # s'' = ((r - s) w_c - af s') w_c / bf, a linear ODE whose steady state is s = r.
    # Its step response is solved here by the matrix exponential.
    f_crit, m, r = 5.0, 40.0, 0.2
    s = System("actuator")
    s.add(PositionSource("drive", position=r, f_crit=f_crit), ForceSensor("load_cell"),
          Mass("mass", m=m))
    s.connect(s.drive.flange, s.load_cell.flange_a)
    s.connect(s.load_cell.flange_b, s.mass.flange_a)
    res = simulate(s, 1.0, dt=0.01, rtol=1e-10, atol=1e-12)
    from scipy.linalg import expm

    wc, af, bf = 2 * math.pi * f_crit, 1.3617, 0.6180    # Modelica's Bessel coefficients
    A = np.array([[0.0, 1.0], [-wc**2 / bf, -af * wc / bf]])
    b = np.array([0.0, wc**2 / bf * r])
    expected = [np.linalg.solve(A, (expm(A * t) - np.eye(2)) @ b)[0] for t in res.t]
    np.testing.assert_allclose(res["mass.s"], expected, atol=1e-9)
    # The force the source pushes with is m a.
    np.testing.assert_allclose(res["load_cell.force"], m * res["drive.a"], rtol=1e-6,
                               atol=1e-8)
    assert res.final("mass.s") == pytest.approx(r, rel=1e-6)


def test_exact_position_source_stretches_a_spring():
    # exact=True puts the flange at the reference: a spring to a wall pulls with c s.
    s = System("stretch")
    s.add(PositionSource("drive", position=0.03, exact=True), Spring("spring", c=2.0e4),
          FixedPosition("wall", s0=-0.01))
    s.connect(s.drive.flange, s.spring.flange_b)
    s.connect(s.spring.flange_a, s.wall.flange)
    res = simulate(s, 0.1, dt=0.05)
    assert res.final("spring.f") == pytest.approx(2.0e4 * 0.04, rel=1e-12)   # 800 N
    assert res.final("drive.flange.f") == pytest.approx(-800.0, rel=1e-12)


@pytest.mark.parametrize("factory, name, value", [
    (Mass, "m", 0.0), (Spring, "c", -1.0), (TranslationalDamper, "d", -0.5),
    (SpringDamper, "d", -1.0), (PositionSource, "f_crit", 0.0),
])
def test_parameter_validation_names_the_part_the_parameter_and_the_value(factory, name,
                                                                           value):
    with pytest.raises(ParameterError) as err:
        factory("part", **{name: value})
    assert f"{name!r} = {value!r}" in str(err.value) and "'part'" in str(err.value)


def test_a_translational_flange_does_not_connect_to_a_shaft():
    s = System("mixed")
    s.add(Mass("mass"), SpeedSource("motor"))
    with pytest.raises(ConnectError, match="translational"):
        s.connect(s.mass.flange_a, s.motor.flange)
