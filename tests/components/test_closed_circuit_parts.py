"""Parts of closed-circuit (reversible) transmissions against closed forms written here:
the four-quadrant loss law and machines, the cross-port reliefs, the flushing shuttle, the
proportional 4/3 valve, the gas accumulator and the charge pump."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import brentq

from hydrocomp import ParameterError, System, simulate
from hydrocomp.components import (
    THESIS_DISPLACEMENT,
    THESIS_MOTOR_LAW,
    THESIS_PUMP_LAW,
    ChargePump,
    Constant,
    CrossPortRelief,
    FlowSource,
    FlushingValve,
    FourQuadrantLossLaw,
    FourQuadrantMotor,
    GasAccumulator,
    Orifice,
    OverCenterMotor,
    OverCenterPump,
    PressureSource,
    ProportionalDirectionalValve,
    SpeedSource,
    Tank,
    VariableDisplacementPump,
)
from hydrocomp.errors import ArgumentError
from hydrocomp.monitors import PhysicalRangeWarning

D = THESIS_DISPLACEMENT
MU = 0.018
RPM = math.pi / 30
ATM = 101325.0
# Thesis pump coefficients (Appendix), the four-quadrant law's defaults.
CL, CT, CS, CC, CH = 4.1990e-9, 1.6867e-6, 9.5492e-4, 2.2229e5, 22.4496


def evaluate(model, **grid):
    """All observables of a state-free model at the parameter values in `grid` (arrays of
    one shape, keyed by parameter path with '__' for '.')."""
    values = {k.replace("__", "."): np.asarray(v, dtype=float) for k, v in grid.items()}
    shape = np.broadcast_shapes(*(v.shape for v in values.values()))
    n = int(np.prod(shape))
    P = np.repeat(model.p0[:, None], n, axis=1)
    for name, v in values.items():
        P[model.parameter_names.index(name)] = np.broadcast_to(v, shape).ravel()
    assert model.nx == 0 and model.nz == 0
    f = model.observe_function.map(n)
    out = np.array(f(0.0, ca.DM(0, n), ca.DM(0, n), ca.DM(0, n), ca.DM(0, n), P))
    return {name: out[k].reshape(shape) for k, name in enumerate(model.observable_names)}


def machine_rig(machine):
    """The machine between two pressure sources, its shaft at a prescribed speed and its
    swash fraction (if an input) from a constant."""
    s = System("rig")
    s.add(SpeedSource("shaft"), machine, PressureSource("supply_a"),
          PressureSource("supply_b"), Constant("fraction"))
    s.connect(s.shaft.flange, machine.flange)
    s.connect(s.supply_a.port, machine.port_a)
    s.connect(s.supply_b.port, machine.port_b)
    if "swash_fraction" in machine.ports:
        s.connect(s.fraction.y, machine.swash_fraction)
    return s.compile()


def sources_rig(part, ports):
    """`part` with a pressure source at each of `ports` (source names = port names)."""
    s = System("rig")
    s.add(part)
    for port in ports:
        s.add(PressureSource(port))
        s.connect(getattr(s, port).port, getattr(part, port))
    return s


# ------------------------------------------------------------------ the four-quadrant law
def test_four_quadrant_loss_power_is_never_negative_on_a_grid():
    law = FourQuadrantLossLaw()
    dp = np.concatenate([-np.geomspace(40e6, 1.0, 25), [0.0], np.geomspace(1.0, 40e6, 25)])
    w = np.concatenate([-np.geomspace(400.0, 1e-4, 15), [0.0], np.geomspace(1e-4, 400.0, 15)])
    x = np.linspace(-1.0, 1.0, 21)
    DP, W, X = np.meshgrid(dp, w, x, indexing="ij")
    leak = law.leakage(DP, W, MU, X, D)
    fric = law.friction(DP, W, MU, X, D)
    # Each loss term in its own direction: leakage with dp, friction with w, so that each
    # product is >= 0 separately (not only their sum).
    assert np.all(leak * DP >= 0) and np.all(fric * W >= 0)
    assert np.all(law.loss_power(DP, W, MU, X, D) >= 0)
    # Strictly positive wherever the machine is pressurized or turning.
    moving = (np.abs(DP) > 0) | (np.abs(W) > 0)
    assert np.all(law.loss_power(DP, W, MU, X, D)[moving] > 0)


def test_four_quadrant_law_is_the_thesis_volumetric_loss_in_the_first_quadrant():
    # Away from the floors the leakage is (1 - eta_v) x D w with the thesis's pump law
    # (eq 2.5, default swash exponents) and the friction L_t x D P with its eq 2.6.
    # With the floors made negligible the two agree to round-off; with the default floors
    # to their relative size (pressure_scale / P)^2 / 2 = 2e-4 at 5 MPa.
    exact = FourQuadrantLossLaw(pressure_scale=1e-3, speed_scale=1e-9, fraction_floor=1e-12)
    P, w, x = np.array([5e6, 20e6, 35e6]), 2000 * RPM, 0.6
    eta_v = THESIS_PUMP_LAW.volumetric(P, w, MU, x)
    eta_t = THESIS_PUMP_LAW.torque(P, w, MU, x)
    for law, rtol in ((exact, 1e-12), (FourQuadrantLossLaw(), 2e-4)):
        np.testing.assert_allclose(law.leakage(P, w, MU, x, D), (1 - eta_v) * x * D * w,
                                   rtol=rtol)
        np.testing.assert_allclose(law.friction(P, w, MU, x, D), (1 - eta_t) * x * D * P,
                                   rtol=rtol)
    law = FourQuadrantLossLaw()
    # Mirror images: every sign flipped flips the loss, the loss power stays.
    np.testing.assert_allclose(law.leakage(-P, -w, MU, -x, D), -law.leakage(P, w, MU, x, D))
    np.testing.assert_allclose(law.friction(-P, -w, MU, -x, D), -law.friction(P, w, MU, x, D))


def test_four_quadrant_law_refuses_negative_coefficients():
    with pytest.raises(ValueError, match=r"coefficient Ct = -4.2887e-06"):
        FourQuadrantLossLaw.from_law(THESIS_MOTOR_LAW)
    assert FourQuadrantLossLaw.from_law(THESIS_PUMP_LAW) == FourQuadrantLossLaw()


# ------------------------------------------------------------------ four-quadrant machines
@pytest.fixture(scope="module")
def over_center_rig():
    return machine_rig(OverCenterPump("machine"))


def test_over_center_pump_flow_reverses_with_the_swash_sign(over_center_rig):
    # Q = x D w - D [Cl dp / mu + Ct sqrt(|x| |w| / (mu |dp|)) dp]  (floors negligible).
    w, dp = 2000 * RPM, 20e6
    x = np.array([0.5, -0.5, 1.0, -1.0])
    r = evaluate(over_center_rig, shaft__speed=w, supply_b__pressure=dp, fraction__k=x)
    leak = D * (CL * dp / MU + CT * np.sqrt(np.abs(x) * w / (MU * dp)) * dp)
    q = x * D * w - leak
    np.testing.assert_allclose(r["machine.q"], q, rtol=1e-5)
    assert r["machine.q"][0] > 0 > r["machine.q"][1]
    # Torque x D dp + D [Cc mu w + Cs |x| dp + Ch sqrt(mu |x| w dp)].
    torque = x * D * dp + D * (CC * MU * w + CS * np.abs(x) * dp
                               + CH * np.sqrt(MU * np.abs(x) * w * dp))
    np.testing.assert_allclose(r["machine.torque"], torque, rtol=1e-5)
    # With x < 0 the pump delivers into port_a: against the pressure at port_b it motors,
    # and its shaft power is negative (energy back to the shaft).
    assert r["machine.shaft_power"][1] < 0 and r["machine.shaft_power"][3] < 0
    np.testing.assert_allclose(r["machine.shaft_power"] - r["machine.hydraulic_power"],
                               r["machine.loss_power"], rtol=1e-9)


def test_over_center_pump_losses_on_four_quadrants(over_center_rig):
    dp = np.array([-30e6, -1e6, -1e3, 0.0, 1e3, 1e6, 30e6])
    w = np.array([-3000, -100, -1e-3, 0.0, 1e-3, 100, 3000]) * RPM
    x = np.array([-1.0, -0.3, 0.0, 0.3, 1.0])
    DP, W, X = np.meshgrid(dp, w, x, indexing="ij")
    r = evaluate(over_center_rig, supply_b__pressure=DP, shaft__speed=W, fraction__k=X)
    assert np.all(r["machine.loss_power"] >= 0)
    np.testing.assert_allclose(r["machine.shaft_power"] - r["machine.hydraulic_power"],
                               r["machine.loss_power"], rtol=1e-9, atol=1e-9)
    # All four quadrants occur: pumping and motoring in both directions.
    hyd, shaft = r["machine.hydraulic_power"], r["machine.shaft_power"]
    assert np.any((hyd > 0) & (W > 0)) and np.any((hyd > 0) & (W < 0))
    assert np.any((shaft < 0) & (W > 0)) and np.any((shaft < 0) & (W < 0))


@pytest.mark.parametrize("motor", [FourQuadrantMotor("machine", swash_fraction=1.0),
                                   OverCenterMotor("machine")])
def test_four_quadrant_motor_runs_both_ways_and_brakes_as_a_pump(motor):
    # Motor conventions: q = x D w + leakage, torque = x D dp - friction (dp = p_a - p_b).
    model = machine_rig(motor)
    w = np.array([1000.0, -1000.0, 1000.0, -1000.0]) * RPM
    dp = np.array([20e6, -20e6, -20e6, 20e6])
    r = evaluate(model, shaft__speed=w, supply_a__pressure=dp, fraction__k=1.0)
    leak = D * (CL * dp / MU + CT * np.sqrt(np.abs(w) / (MU * np.abs(dp))) * dp)
    fric = D * (CC * MU * w + (CS * np.abs(dp) + CH * np.sqrt(MU * np.abs(w * dp))) * np.sign(w))
    np.testing.assert_allclose(r["machine.q"], D * w + leak, rtol=1e-5)
    np.testing.assert_allclose(r["machine.torque"], D * dp - fric, rtol=1e-5)
    # Motoring forwards and backwards, braking (pumping) forwards and backwards.
    shaft = r["machine.shaft_power"]
    assert shaft[0] > 0 and shaft[1] > 0 and shaft[2] < 0 and shaft[3] < 0
    assert np.all(r["machine.loss_power"] > 0)


def test_swash_minus_one_half_on_the_over_center_and_the_one_quadrant_pump():
    def run(pump):
        s = System("rig")
        s.add(SpeedSource("shaft"), pump, PressureSource("a"), PressureSource("b", pressure=1e6))
        s.connect(s.shaft.flange, pump.flange)
        s.connect(s.a.port, pump.port_a)
        s.connect(s.b.port, pump.port_b)
        return simulate(s, 0.1, dt=0.05, inputs={"pump.swash_fraction": -0.5})

    res = run(OverCenterPump("pump"))
    # Q = -0.5 D w - leakage at dp = 1 MPa (formula of the flow test).
    w, dp = 2000 * RPM, 1e6
    q = -0.5 * D * w - D * (CL * dp / MU + CT * math.sqrt(0.5 * w / (MU * dp)) * dp)
    assert res.final("pump.q") == pytest.approx(q, rel=1e-5)
    with pytest.raises(ArgumentError, match=r"input 'pump.swash_fraction' = -0.5 \[1\].*"
                                            r"outside its valid range \[0, 1\]"):
        run(VariableDisplacementPump("pump"))


# ------------------------------------------------------------------ valves
def relief(dp, cracking=35e6, rated=140e-6 * 2000 / 60, override=1e6, width=1e5):
    """ReliefValve's characteristic (docs/model.md): rated/override * w ln(1 + e^((dp -
    cracking)/w)) * dp / sqrt(dp^2 + (w/10)^2)."""
    z = (dp - cracking) / width
    ramp = width * (np.maximum(z, 0) + np.log1p(np.exp(-np.abs(z))))
    return rated / override * ramp * dp / np.sqrt(dp**2 + (0.1 * width) ** 2)


def test_cross_port_reliefs_are_symmetric():
    model = sources_rig(CrossPortRelief("valves"), ("port_a", "port_b")).compile()
    dp = np.linspace(-40e6, 40e6, 161)
    r = evaluate(model, port_a__pressure=dp, port_b__pressure=0.0)
    q = r["valves.q"]
    np.testing.assert_allclose(q, -q[::-1], rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(q, relief(dp) - relief(-dp), rtol=1e-9, atol=1e-15)
    # 1 MPa above cracking either way the rated flow passes (280 L/min), plus the ramp's
    # tail 0.1 MPa ln(1 + e^-10) over the 1 MPa override, times the sign factor
    # dp / sqrt(dp^2 + (0.01 MPa)^2).
    r = evaluate(model, port_a__pressure=np.array([36e6, 0.0]),
                 port_b__pressure=np.array([0.0, 36e6]))
    rated = (280 / 60000 * (1 + 0.1 * math.log1p(math.exp(-10)))
             * 36e6 / math.hypot(36e6, 1e4))
    np.testing.assert_allclose(r["valves.q"], [rated, -rated], rtol=1e-9)
    assert np.all(r["valves.loss_power"] > 0)


def orifice(area, dp, cd=0.61, rho=870.0, laminar=1e4):
    return cd * area * np.sqrt(2 / rho) * dp / (dp**2 + laminar**2) ** 0.25


def test_flushing_valve_drains_the_low_pressure_side():
    model = sources_rig(FlushingValve("flushing"), ("port_a", "port_b", "port_t")).compile()
    high, low = 25e6, 2.5e6
    r = evaluate(model, port_a__pressure=np.array([high, low, low]),
                 port_b__pressure=np.array([low, high, low]), port_t__pressure=0.0)
    area = 3.14e-6
    # Line B low: all of the orifice on B, none on A (tanh tail e^-225); then swapped.
    np.testing.assert_allclose(r["flushing.q_b"][0], orifice(area, low), rtol=1e-12)
    np.testing.assert_allclose(r["flushing.q_a"][1], orifice(area, low), rtol=1e-12)
    assert abs(r["flushing.q_a"][0]) < 1e-15 and abs(r["flushing.q_b"][1]) < 1e-15
    # Equal pressures: the shuttle centred, half of the orifice to each line.
    np.testing.assert_allclose(r["flushing.q_a"][2], 0.5 * orifice(area, low), rtol=1e-12)
    np.testing.assert_allclose(r["flushing.flow"][2], orifice(area, low), rtol=1e-12)
    assert orifice(area, low) * 60000 == pytest.approx(8.7, abs=0.05)  # L/min, the docstring's
    np.testing.assert_allclose(r["port_t.port.q"], r["flushing.flow"])
    assert np.all(r["flushing.loss_power"] > 0)


def test_directional_valve_paths_follow_the_orifice_equation():
    model = sources_rig(ProportionalDirectionalValve("valve"),
                        ("port_p", "port_t", "port_a", "port_b"))
    model.add(Constant("spool"))
    model.connect(model.spool.y, model.valve.spool)
    model = model.compile()
    p = dict(port_p__pressure=20e6, port_t__pressure=0.0, port_a__pressure=12e6,
             port_b__pressure=3e6)
    s = np.array([0.6, -0.6, 0.0, 1.0])
    r = evaluate(model, spool__k=s, **p)
    a_max, overlap, leak, width = 5e-5, 0.05, 1e-9, 0.005

    def u(z):  # the opening: smooth_ramp(z - overlap, width) / (1 - overlap)
        return width * np.log1p(np.exp((z - overlap) / width)) / (1 - overlap)

    opening, reverse = u(s), u(-s)
    # At 0.6 the opening is (0.6 - 0.05) / 0.95 to e^-110; centred, 2e-7 (the tail).
    assert opening[0] == pytest.approx(0.55 / 0.95, rel=1e-15)
    assert a_max * opening[2] < 0.02 * leak
    q_pa = orifice(a_max * opening + leak, 20e6 - 12e6)
    q_bt = orifice(a_max * opening + leak, 3e6)
    q_pb = orifice(a_max * reverse + leak, 20e6 - 3e6)
    q_at = orifice(a_max * reverse + leak, 12e6)
    for name, q in (("PA", q_pa), ("BT", q_bt), ("PB", q_pb), ("AT", q_at)):
        np.testing.assert_allclose(r[f"valve.q_{name}"], q, rtol=1e-9)
    # At s = 0.6: P -> A about 0.61 * 2.89e-5 m^2 * sqrt(2 * 8 MPa / 870) = 2.4e-3 m^3/s.
    assert r["valve.q_PA"][0] == pytest.approx(2.39e-3, rel=1e-2)
    np.testing.assert_allclose(r["valve.port_a.q"], q_at - q_pa, rtol=1e-9)
    np.testing.assert_allclose(r["valve.port_p.q"] + r["valve.port_t.q"] + r["valve.port_a.q"]
                               + r["valve.port_b.q"], 0.0, atol=1e-15)
    # Centred (inside the overlap): the leak areas pass, within 2 %.
    assert r["valve.q_PA"][2] == pytest.approx(orifice(leak, 8e6), rel=0.02)
    assert np.all(r["valve.loss_power"] > 0)


# ------------------------------------------------------------------ accumulator
def accumulator_run(flow, t_end, p_start, n=1.4, **options):
    s = System("rig")
    s.add(FlowSource("supply", flow=flow),
          GasAccumulator("acc", polytropic_exponent=n, transition_width=1e3, **options))
    s.connect(s.supply.port, s.acc.port)
    return simulate(s, t_end, dt=t_end / 20, rtol=1e-10, atol=1e-12,
                    initial={"acc.p": p_start})


@pytest.mark.parametrize("n", [1.0, 1.2, 1.4])
def test_accumulator_compression_keeps_p_v_to_the_n(n):
    p0, V0, Vd, K = 2e6, 1e-3, 1e-5, 1.56e9
    P0 = p0 + ATM
    q, t_end, p_start = 1e-4, 4.0, 3e6

    def stored(p):  # oil in the shell (gas law) and in the dead volume
        return V0 * (1 - (P0 / (p + ATM)) ** (1 / n)) + Vd * p / K

    res = accumulator_run(q, t_end, p_start, n=n)
    p_end = brentq(lambda p: stored(p) - stored(p_start) - q * t_end, p0, 100e6)
    # The smooth switch at the precharge puts the gas width^2 / (4 (p - p0)) = 0.25 Pa
    # above the port at the start (1 kPa width, 1 MPa above p0), which moves the end by
    # some 1.5 Pa (2e-7).
    assert res.final("acc.p") == pytest.approx(p_end, rel=5e-7)
    assert np.all(np.abs(res["acc.gas_pressure"] - res["acc.p"]) < 0.3)
    # p0 V0^n = p V^n through the compression, absolute pressures.
    P, V_gas = res["acc.gas_pressure"] + ATM, V0 - res["acc.fluid_volume"]
    np.testing.assert_allclose(P * V_gas**n, P0 * V0**n, rtol=1e-12)
    assert res["acc.fluid_volume"][-1] - res["acc.fluid_volume"][0] == pytest.approx(
        q * t_end - Vd * (p_end - p_start) / K, rel=1e-6)
    assert not [w for w in res.warnings if "fluid fraction" in w.rating]


def test_accumulator_below_precharge_holds_no_oil():
    # Charged to 3 MPa (the gas law's fluid volume), then discharged through an orifice to
    # the tank: the port falls to the tank pressure, below the precharge, the fluid volume
    # goes to zero and never below it, and the run-empty rating is reported.
    n, V0, P0 = 1.4, 1e-3, 2e6 + ATM
    vf0 = V0 * (1 - (P0 / (3e6 + ATM)) ** (1 / n))       # 0.2427 L
    s = System("rig")
    s.add(GasAccumulator("acc", transition_width=1e3), Orifice("orifice", area=1e-6),
          Tank("tank"))
    s.connect(s.acc.port, s.orifice.port_a)
    s.connect(s.orifice.port_b, s.tank.port)
    with pytest.warns(PhysicalRangeWarning, match="run empty"):
        res = simulate(s, 20.0, dt=0.1, rtol=1e-8, atol=1e-12, initial={"acc.p": 3e6})
    assert res["acc.fluid_volume"][0] == pytest.approx(vf0, rel=1e-6)
    assert np.all(res["acc.fluid_volume"] >= 0)
    # At the tank pressure the gas is at P0 + width^2 / (4 (P0 - P)) = P0 + 0.125 Pa:
    # V_f = V0 (1 - (P0 / (P0 + 0.125))^(1/n)) = 4e-11 m^3.
    assert abs(res.final("acc.p")) < 1.0
    tail = V0 * (1 - (P0 / (P0 + 1e3**2 / (4 * (P0 - ATM)))) ** (1 / n))
    assert res.final("acc.fluid_volume") == pytest.approx(tail, rel=1e-3)
    (empty,) = [w for w in res.warnings if "run empty" in w.rating]
    assert empty.bound == "min" and empty.limit == 0.02
    assert empty.variable == "acc.fluid_fraction"
    assert not [w for w in res.warnings if not w.rating]   # no pressure below vacuum


def test_accumulator_bottoming_out_is_reported():
    # Filled to 80 % of the gas volume: above the 0.75 of the compression-ratio rating.
    n, V0, P0 = 1.4, 1e-3, 2e6 + ATM
    vf0 = V0 * (1 - (P0 / (3e6 + ATM)) ** (1 / n))
    with pytest.warns(PhysicalRangeWarning, match="bottomed out"):
        res = accumulator_run(1e-4, (0.8 * V0 - vf0) / 1e-4, 3e6)
    assert res.final("acc.fluid_fraction") == pytest.approx(0.8, rel=1e-3)
    (full,) = [w for w in res.warnings if "bottomed out" in w.rating]
    assert full.bound == "max" and full.limit == 0.75


# ------------------------------------------------------------------ charge pump
def test_charge_pump_holds_the_charge_pressure():
    # Below cracking (1 MPa) the line takes the displaced flow D w - leakage; at 3.2 MPa
    # the relief passes 0.7/0.5 of its 40 L/min, more than the pump's 40 L/min, so that
    # the line would feed the tank: the relief law holds the charge pressure below.
    model = machine_rig(ChargePump("machine"))
    w = 2000 * RPM
    Dc = 20e-6 / (2 * math.pi)
    r = evaluate(model, shaft__speed=w, supply_b__pressure=np.array([1e6, 3.2e6]))
    dp = np.array([1e6, 3.2e6])
    P_floor = np.hypot(dp, 1e5)       # the law's pressure floor, 0.5 % at 1 MPa
    leak = Dc * (CL * dp / MU + CT * np.sqrt(w / (MU * P_floor)) * dp)
    q_relief = relief(dp, cracking=2.5e6, rated=40 / 60000, override=0.5e6, width=0.5e5)
    np.testing.assert_allclose(r["machine.q"], Dc * w - leak - q_relief, rtol=1e-6)
    assert q_relief[0] < 1e-9 and r["machine.q"][1] < 0   # above cracking + override
    np.testing.assert_allclose(r["machine.shaft_power"] - r["machine.hydraulic_power"],
                               r["machine.loss_power"], rtol=1e-9)


def test_bad_settings_are_refused_by_name():
    with pytest.raises(ParameterError, match=r"GasAccumulator 'acc': parameter "
                                             r"'polytropic_exponent' = 1.67 .* \[1, 1.4\]"):
        GasAccumulator("acc", polytropic_exponent=1.67)
    with pytest.raises(ParameterError, match=r"GasAccumulator 'acc': rating "
                                             r"'min_fluid_fraction' = 0.8 \[1\] must be below "
                                             r"'max_fluid_fraction' = 0.75"):
        GasAccumulator("acc", min_fluid_fraction=0.8)
    with pytest.raises(TypeError, match=r"OverCenterPump 'pump': losses must be a "
                                        r"MachineLossLaw, got FiveCoefficientLaw"):
        OverCenterPump("pump", losses=THESIS_PUMP_LAW)
    with pytest.raises(ParameterError, match=r"ProportionalDirectionalValve 'valve': parameter "
                                             r"'overlap' = 1.0"):
        ProportionalDirectionalValve("valve", overlap=1.0)
    with pytest.raises(ParameterError, match=r"FourQuadrantMotor 'motor': parameter "
                                             r"'swash_fraction' = -1.5"):
        FourQuadrantMotor("motor", swash_fraction=-1.5)
