"""Hoses, volumes, leakage, relief valve, pressure sources and hydraulic sensors against
closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from hydrocomp import ParameterError, System, simulate, steady_state
from hydrocomp.components import (
    FlowSensor,
    FlowSource,
    Hose,
    LaminarLeakage,
    Orifice,
    PressureSensor,
    PressureSource,
    ReliefValve,
    Tank,
    Volume,
)
from hydrocomp.components.fluids import liquid_density

K0, M = 1.56e9, 5.6
Q_MAX = 140e-6 * 2000 / 60


def filled(volume, q):
    """A constant flow `q` [m^3/s] into `volume`."""
    s = System("filling")
    s.add(FlowSource("pump", flow=q), volume)
    port = volume.port if "port" in volume.ports else volume.port_a
    s.connect(s.pump.port, port)
    return s


def test_volume_fills_along_the_secant_law():
    # Mass balance V drho/dt = rho q with rho = rho0/(1 - P/(K0 + m P)) gives
    # P/(K0 + m P) = 1 - exp(-q t / V), i.e. P = a K0 / (1 - m a).
    V, q = 2e-3, 1e-4
    res = simulate(filled(Volume("volume", V=V), q), 0.5, dt=0.05, rtol=1e-10, atol=1e-10)
    a = 1 - np.exp(-q * res.t / V)
    np.testing.assert_allclose(res["volume.p"], a * K0 / (1 - M * a), rtol=1e-6, atol=1.0)
    assert res.final("volume.p") > 30e6


def test_hose_fills_with_liquid_and_wall_compliance():
    # int dP / beta = ln(rho(P)/rho0) + P/beta_c = q t / V, V = pi/4 di^2 L.
    q = 1e-3
    hose = Hose("hose")
    volume = math.pi / 4 * 0.0318 ** 2 * 2.7432
    assert volume == pytest.approx(2.18e-3, rel=5e-3)
    # eq 2.13 by hand (docs/model.md §1): 1/beta_c = (2/E) ((Do^2 + di^2)/(Do^2 - di^2) + nu)
    Do, di = 0.0498, 0.0318
    beta_c = 5.9e9 / (2 * ((Do**2 + di**2) / (Do**2 - di**2) + 0.47))
    assert beta_c == pytest.approx(1036.19e6, rel=1e-5)
    res = simulate(filled(hose, q), 1.0, dt=0.1, rtol=1e-10, atol=1e-10)
    for t, p in zip(res.t[1:], res["hose.p"][1:]):
        exact = brentq(lambda P, t=t: math.log(liquid_density(P, 1.0, K0, M)) + P / beta_c
                       - q * t / volume, 0.0, 1e9)
        assert p == pytest.approx(exact, rel=1e-6)
    assert res["hose.port_b.p"][-1] == res["hose.p"][-1]


def test_entrained_air_softens_the_hose():
    q = 1e-4
    stiff = simulate(filled(Hose("hose"), q), 0.05, dt=0.01, rtol=1e-10, atol=1e-10)
    soft = simulate(filled(Hose("hose", air_fraction=0.01), q), 0.05, dt=0.01,
                    rtol=1e-10, atol=1e-10)
    assert soft.final("hose.p") < 0.2 * stiff.final("hose.p")
    # Same law as a parameter override, without rebuilding.
    model = filled(Hose("hose"), q).compile()
    again = simulate(model, 0.05, dt=0.01, rtol=1e-10, atol=1e-10,
                     parameters={"hose.air_fraction": 0.01})
    assert again.final("hose.p") == pytest.approx(soft.final("hose.p"), rel=1e-8)


def test_hose_diameters_are_checked():
    with pytest.raises(ParameterError) as err:
        Hose("hose", Do=0.03, di=0.0318)
    message = str(err.value)
    assert "'Do' = 0.03" in message and "'di' = 0.0318" in message and "'hose'" in message
    with pytest.raises(ParameterError, match="'length' = -1.0"):
        Hose("hose", length=-1.0)
    with pytest.raises(ParameterError, match="'air_fraction' = 1.0"):
        Hose("hose", air_fraction=1.0)


def static(system, **parameters):
    """Values of a state-free system (the simulator needs a state): its observables at the
    parameter values, by name."""
    model = system.compile()
    assert model.nx == 0 and model.nz == 0
    p = model.parameter_vector(parameters)
    values = np.array(model.observe_function(0.0, [], [], [], [], p)).ravel()
    return dict(zip(model.observable_names, values))


def between(element, p_a, p_b):
    s = System("bench")
    s.add(PressureSource("a", pressure=p_a), element, PressureSource("b", pressure=p_b))
    s.connect(s.a.port, element.port_a)
    s.connect(element.port_b, s.b.port)
    return s


def test_laminar_leakage():
    r = static(between(LaminarLeakage("leak"), 20e6, 1e6))
    k = 0.10 * Q_MAX / 35e6
    assert k == pytest.approx(1.33e-11, rel=5e-3)
    assert r["leak.q"] == pytest.approx(k * 19e6, rel=1e-12)
    assert r["leak.port_b.q"] == pytest.approx(-k * 19e6, rel=1e-12)
    assert r["leak.dp"] == pytest.approx(19e6)


def orifice_flow(dp: float, area: float, cd: float = 0.61, rho: float = 870.0,
                 laminar_drop: float = 1e4) -> float:
    """The orifice equation of lines.py: q = Cd A sqrt(2/rho) dp / (dp^2 + d^2)^(1/4)."""
    return cd * area * math.sqrt(2 / rho) * dp / (dp**2 + laminar_drop**2) ** 0.25


@pytest.mark.parametrize("dp", [-20e6, -1e4, 0.0, 3e3, 1e6, 35e6])
def test_orifice_characteristic(dp):
    area = 1e-5
    r = static(between(Orifice("orifice", area=area), dp, 0.0))
    assert r["orifice.q"] == pytest.approx(orifice_flow(dp, area), rel=1e-12, abs=1e-18)
    if abs(dp) >= 1e6:
        # Turbulent limit: Bernoulli's q = Cd A sqrt(2 |dp| / rho) sign(dp), within
        # (d/dp)^2 / 4 = 2.5e-5 at 1 MPa.
        turbulent = 0.61 * area * math.sqrt(2 * abs(dp) / 870.0) * math.copysign(1, dp)
        assert r["orifice.q"] == pytest.approx(turbulent, rel=3e-5)


def test_two_orifices_in_series_share_the_drop_as_the_inverse_squares_of_their_areas():
    # Junction without storage: one nonlinear algebraic equation. In the turbulent limit
    # dp_i = rho/2 (q / (Cd A_i))^2, so dp_1 / dp_2 = (A_2 / A_1)^2 and the pair passes
    # Cd A_eq sqrt(2 dp / rho) with 1/A_eq^2 = 1/A_1^2 + 1/A_2^2.
    a1, a2 = 2e-5, 1e-5
    s = System("series")
    s.add(PressureSource("a", pressure=21e6), Orifice("o1", area=a1), Orifice("o2", area=a2),
          Tank("b"))
    s.connect(s.a.port, s.o1.port_a)
    s.connect(s.o1.port_b, s.o2.port_a)
    s.connect(s.o2.port_b, s.b.port)
    model = s.compile()
    assert model.nx == 0 and model.nz >= 1
    point = steady_state(model)  # the algebraic loop solved from the start values
    z = [point[n] for n in model.algebraic_names]
    r = dict(zip(model.observable_names, np.array(model.observe_function(
        0.0, [], z, [], [], model.p0)).ravel()))
    assert r["o1.dp"] / r["o2.dp"] == pytest.approx((a2 / a1) ** 2, rel=1e-4)
    a_eq = 1 / math.sqrt(1 / a1**2 + 1 / a2**2)
    assert r["o1.q"] == pytest.approx(0.61 * a_eq * math.sqrt(2 * 21e6 / 870), rel=1e-4)
    # Exactly, each flow is the orifice equation of its own drop.
    assert r["o1.q"] == pytest.approx(orifice_flow(r["o1.dp"], a1), rel=1e-10)
    assert r["o2.q"] == pytest.approx(orifice_flow(r["o2.dp"], a2), rel=1e-10)


def test_orifice_defaults_are_a_5_mm_sharp_edged_bore_in_mineral_oil():
    # Docstring of lines.Orifice: A = pi (5 mm)^2 / 4, Cd = 0.61, rho = 870 kg/m^3, d = 1e4 Pa.
    r = static(between(Orifice("orifice"), 2e6, 0.0))
    assert r["orifice.q"] == pytest.approx(
        orifice_flow(2e6, math.pi * 0.005**2 / 4, 0.61, 870.0, 1e4), rel=1e-12)


def test_orifice_parameters_are_checked():
    with pytest.raises(ParameterError, match="area"):
        Orifice("o", area=0.0)
    with pytest.raises(ParameterError, match="discharge_coefficient"):
        Orifice("o", discharge_coefficient=1.5)


@pytest.mark.parametrize("dp, expected", [
    (-10e6, 0.0), (20e6, 0.0), (34e6, 0.0),
    (36e6, Q_MAX), (37e6, 2 * Q_MAX),
])
def test_relief_valve_characteristic(dp, expected):
    r = static(between(ReliefValve("relief"), dp, 0.0))
    # The rounded opening leaks rated_flow * 0.1 * exp(-10) = 4.5e-6 rated flow 1 MPa off.
    assert r["relief.q"] == pytest.approx(expected, abs=5e-6 * Q_MAX)


def test_relief_valve_opening_is_smooth_at_cracking():
    bench = between(ReliefValve("relief"), 35e6, 0.0)
    # smooth_ramp(0, w) = w ln 2, times the sign factor dp / hypot(dp, w / 10) of lines.py.
    r = static(bench)
    sign = 35e6 / math.hypot(35e6, 1e4)
    assert r["relief.q"] == pytest.approx(Q_MAX / 1e6 * 1e5 * math.log(2) * sign, rel=1e-12)
    moved = static(bench, **{"relief.cracking_pressure": 20e6, "relief.pressure_override": 2e6})
    assert moved["relief.q"] == pytest.approx(Q_MAX * 15e6 / 2e6 * sign, rel=1e-9)


def test_tank_and_sensors():
    s = System("sensed")
    s.add(Tank("tank", pressure=2e5), FlowSensor("flow"), PressureSensor("gauge"),
          LaminarLeakage("leak", K=1e-11), PressureSource("supply", pressure=12e6))
    s.connect(s.supply.port, s.flow.port_a)
    s.connect(s.flow.port_b, s.leak.port_a, s.gauge.port)
    s.connect(s.leak.port_b, s.tank.port)
    r = static(s)
    q = 1e-11 * (12e6 - 2e5)
    assert r["flow.flow"] == pytest.approx(q, rel=1e-12)
    assert r["flow.power"] == pytest.approx(12e6 * q, rel=1e-12)
    assert r["gauge.p"] == pytest.approx(12e6)
    assert r["tank.port.q"] == pytest.approx(q, rel=1e-12)    # into the tank
    assert Tank("t").parameter_value("pressure") == 0.0
