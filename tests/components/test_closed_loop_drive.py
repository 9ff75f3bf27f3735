"""A reversing closed-circuit drive: over-center pump at 2000 rpm, fixed four-quadrant motor
on an inertia, charge pump with its relief, make-up checks, cross-port reliefs and a
flushing shuttle. The swash ramps from +0.5 to -0.5: the motor reverses, and while it
brakes the pump motors and returns energy to its shaft. The energy account (quadratures of
the same DAE, as the swing study's) closes to 1e-6 of the input energy."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hydrocomp import System, TimeTable, der, simulate
from hydrocomp.components import (
    THESIS_DISPLACEMENT,
    ChargePump,
    CheckValve,
    CrossPortRelief,
    Damper,
    Fixed,
    FlushingValve,
    FourQuadrantMotor,
    Hose,
    Inertia,
    OverCenterPump,
    SpeedSource,
    TableSource,
    Tank,
    Volume,
)

RPM = math.pi / 30
MU = 0.018       # Pa s, the machines' default viscosity
# Thesis pump coefficients (Appendix), the four-quadrant law's defaults.
CL, CT = 4.1990e-9, 1.6867e-6
J = 2.0          # kg m^2 on the motor shaft
DAMPING = 0.2    # N m s/rad
CHARGE = 2.5e6   # Pa, the charge relief's cracking pressure
#: Swash fraction: up to +0.5 in 1 s, held, reversed to -0.5 over 3..5 s, held.
SWASH = TimeTable([0.0, 1.0, 3.0, 5.0, 7.0], [0.0, 0.5, 0.5, -0.5, -0.5])

LOSSES = ("pump", "charge", "motor", "cross_relief", "makeup_a", "makeup_b", "flushing")


D = THESIS_DISPLACEMENT


def leak(dp, frac, speed):
    """The loss law's leakage, D [Cl dp / mu + Ct sqrt(|x| |w| / (mu |dp|)) dp] [m^3/s]."""
    return D * (CL * dp / MU + CT * math.sqrt(abs(frac * speed) / (MU * abs(dp))) * dp)


def closed_loop() -> System:
    s = System("loop")
    s.add(SpeedSource("prime_mover", speed=2000 * RPM), OverCenterPump("pump"),
          ChargePump("charge", cracking_pressure=CHARGE), Tank("tank"),
          Hose("line_a", p_start=CHARGE), Hose("line_b", p_start=CHARGE),
          Volume("charge_line", V=1e-4, p_start=CHARGE),
          CheckValve("makeup_a"), CheckValve("makeup_b"), CrossPortRelief("cross_relief"),
          FlushingValve("flushing"), FourQuadrantMotor("motor"),
          Inertia("inertia", J=J), Damper("damper", d=DAMPING), Fixed("ground"),
          TableSource("swash", table=SWASH, unit="1"))
    s.connect(s.prime_mover.flange, s.pump.flange, s.charge.flange)
    # Line B: pump outlet (x > 0) to the motor inlet; line A back.
    s.connect(s.pump.port_b, s.line_b.port_a)
    s.connect(s.line_b.port_b, s.motor.port_a, s.makeup_b.port_b, s.cross_relief.port_b,
              s.flushing.port_b)
    s.connect(s.pump.port_a, s.line_a.port_a)
    s.connect(s.line_a.port_b, s.motor.port_b, s.makeup_a.port_b, s.cross_relief.port_a,
              s.flushing.port_a)
    s.connect(s.tank.port, s.charge.port_a, s.flushing.port_t)
    s.connect(s.charge.port_b, s.charge_line.port, s.makeup_a.port_a, s.makeup_b.port_a)
    s.connect(s.motor.flange, s.inertia.flange_a)
    s.connect(s.inertia.flange_b, s.damper.flange_a)
    s.connect(s.damper.flange_b, s.ground.flange)
    s.connect(s.swash.y, s.pump.swash_fraction)
    w = s.motor.symbol("flange.w")
    powers = {
        "input": s.pump.symbol("shaft_power") + s.charge.symbol("shaft_power"),
        "pump_shaft": s.pump.symbol("shaft_power"),
        "damper": DAMPING * w**2,
        # Compression work stored in the oil of the lines: p times the net inflow.
        "stored": sum(line.symbol("p") * (line.symbol("port_a.q") + line.symbol("port_b.q"))
                      for line in (s.line_a, s.line_b))
        + s.charge_line.symbol("p") * s.charge_line.symbol("port.q"),
        **{f"{part}_loss": getattr(s, part).symbol("loss_power") for part in LOSSES},
    }
    for term, power in powers.items():
        e = s.variable(f"energy.{term}", start=0.0, unit="J", nominal=1e5)
        s.equation(der(e) == power, label=f"energy.{term}")
    return s


@pytest.fixture(scope="module")
def run():
    return simulate(closed_loop(), 7.0, dt=0.01, rtol=1e-9, atol=1e-9)


def test_the_motor_reverses_with_the_swash(run):
    res = run
    w = res["inertia.w"]
    at = {t: int(np.searchsorted(res.t, t)) for t in (2.9, 6.9)}
    assert w[at[2.9]] > 0 > w[at[6.9]]
    for t, x in ((2.9, 0.5), (6.9, -0.5)):
        k = at[t]
        # Held swash, steady state: line B passes no other flow, so the pump's flow is the
        # motor's, x D w_p - leak(dp) = D w_m + leak(dp), with the leakage of the loss law
        # (D [Cl dp / mu + Ct sqrt(|x| |w| / (mu |dp|)) dp], pump and motor each at its own
        # |x| and speed) at the simulated pressure difference dp = p_B - p_A.
        dp = res["line_b.p"][k] - res["line_a.p"][k]
        w_p, w_m = 2000 * RPM, w[k]
        assert D * w_m + leak(dp, 1.0, w_m) == pytest.approx(
            x * D * w_p - leak(dp, x, w_p), rel=1e-3)
        # About x D w_p / D_m = +-1000 rpm (both machines 140 cm^3/rev), less the leakage.
        assert abs(w_m) / RPM == pytest.approx(1000.0, rel=0.02)
        # Line A's balance: the make-up checks replace what the flushing valve drains.
        makeup = res["makeup_a.q"][k] + res["makeup_b.q"][k]
        assert makeup == pytest.approx(res["flushing.flow"][k], rel=1e-2)
    # The low-pressure line is the one flushed: line A while x > 0, line B after.
    assert res["flushing.q_a"][at[2.9]] > 10 * abs(res["flushing.q_b"][at[2.9]])
    assert res["flushing.q_b"][at[6.9]] > 10 * abs(res["flushing.q_a"][at[6.9]])
    # The charge pressure holds the low side above the charge relief's setting minus the
    # make-up check's drop.
    low = np.minimum(res["line_a.p"], res["line_b.p"])
    assert low.min() > CHARGE - 0.5e6


def test_braking_returns_energy_to_the_pump_shaft(run):
    res = run
    braking = (res.t > 3.0) & (res.t < 5.0) & (res["inertia.w"] > 0)
    assert np.any(braking)
    # While the inertia slows down (line A high) the pump motors: shaft power < 0.
    shaft = res["pump.shaft_power"]
    assert shaft[braking].min() < -5e3
    assert np.mean(shaft[braking] < 0) > 0.5
    # The braking energy returned between 3 s and the reversal, in the energy account.
    k3 = int(np.searchsorted(res.t, 3.0))
    k0 = k3 + int(np.argmax(res["inertia.w"][k3:] <= 0))
    returned = res["energy.pump_shaft"][k0] - res["energy.pump_shaft"][k3]
    assert returned < 0
    # It is less than the kinetic energy the inertia had at 3 s (J w^2 / 2), by the losses.
    kinetic = 0.5 * J * res["inertia.w"][k3] ** 2
    assert -returned < kinetic
    assert res["line_a.p"][braking].max() > res["line_b.p"][braking].max()


def test_energy_balance_closes(run):
    res = run
    e_in = res.final("energy.input")
    losses = sum(res.final(f"energy.{part}_loss") for part in LOSSES)
    w = res["inertia.w"]
    kinetic = 0.5 * J * (w[-1] ** 2 - w[0] ** 2)
    residual = (e_in - losses - res.final("energy.damper") - res.final("energy.stored")
                - kinetic)
    assert e_in > 0
    assert abs(residual) < 1e-6 * e_in
    # Every loss is a dissipation.
    for part in LOSSES:
        assert np.all(res[f"{part}.loss_power"] >= -1e-9 * np.max(np.abs(res["energy.input"])))


def test_cross_port_relief_limits_the_braking_pressure_and_the_account_still_closes():
    # Set at 8 MPa, below the 12-14 MPa the ramp needs to brake and reverse the inertia
    # (J dw/dt = 2 kg m^2 x 105 rad/s^2 over D = 22.3 cm^3/rad): the relief opens both
    # ways. Its flow is at most the pump's 140 L/min, half its 280 L/min rated flow, so the
    # line-to-line difference stays below 8 MPa + 0.5 x 1 MPa override (plus the ramp's tail).
    res = simulate(closed_loop(), 7.0, dt=0.01, rtol=1e-9, atol=1e-9,
                   parameters={"cross_relief.cracking_pressure": 8e6})
    dp = res["line_b.p"] - res["line_a.p"]
    assert 8e6 < dp.max() < 8.6e6 and -8.6e6 < dp.min() < -8e6
    assert res["cross_relief.q"].max() > 0 > res["cross_relief.q"].min()
    relief = res.final("energy.cross_relief_loss")
    assert relief > 1e3
    e_in = res.final("energy.input")
    w = res["inertia.w"]
    residual = (e_in - sum(res.final(f"energy.{part}_loss") for part in LOSSES)
                - res.final("energy.damper") - res.final("energy.stored")
                - 0.5 * J * (w[-1] ** 2 - w[0] ** 2))
    assert abs(residual) < 1e-6 * e_in
    # The motor still reverses, more slowly than the ramp asks.
    assert res.final("inertia.w") < 0
