"""Every closed-circuit part in one circuit, and its energy account.

A governed `DieselEngine` drives an `OverCenterPump`; the closed loop (two hoses) runs a
`FourQuadrantMotor` on an `Inertia` with a viscous `Damper`, guarded by a
`CrossPortRelief`, a `FlushingValve` and two make-up `CheckValve`s. An `ElectricMotor`, on
a shaft of its own, drives the `ChargePump`, whose charge line holds a `GasAccumulator`
and feeds a `ProportionalDirectionalValve`; the valve drives a `DoubleActingCylinder`
pushing a `Mass` against a `Spring` and a `TranslationalDamper` to a `FixedPosition`. The
pump's swash goes to +0.5 and then to -0.5 (the motor reverses and brakes through the
pump, whose shaft power turns negative); the spool goes to +0.5 and then to -0.5 (the rod
extends and retracts).

The energy account is a set of quadratures of the same DAE, as
`hydrocomp.library.excavator._energy_accounts`:

    E_in = int(engine.brake_power + e_motor.electric_power) dt
         = sum_parts int(loss_power) dt + int(d w^2) dt          (dissipated)
           + int(sum_volumes p q_in) dt                          (oil and gas compression)
           + int(cylinder.stop_spring_power) dt                  (end stop springs)
           + delta(sum J w^2 / 2 + m v^2 / 2 + m g s + spring.stored_energy)

and its residual is asserted below 1e-6 of E_in.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hydrocomp import System, TimeTable, der, simulate
from hydrocomp.components import (
    ChargePump,
    CheckValve,
    CrossPortRelief,
    Damper,
    DieselEngine,
    DoubleActingCylinder,
    ElectricMotor,
    Fixed,
    FixedPosition,
    FlushingValve,
    FourQuadrantMotor,
    GasAccumulator,
    Hose,
    Inertia,
    Mass,
    OverCenterPump,
    ProportionalDirectionalValve,
    Spring,
    TableSource,
    Tank,
    TranslationalDamper,
)

RPM = math.pi / 30
CHARGE = 2.5e6          # Pa, the charge relief's cracking pressure (ChargePump's default)
J_MOTOR = 1.0           # kg m^2 on the motor shaft
D_MOTOR = 0.2           # N m s/rad, the motor shaft's viscous damper
J_ENGINE = 1.5          # kg m^2, DieselEngine's default rotor inertia
J_EMOTOR = 0.8          # kg m^2, ElectricMotor's default rotor inertia
M_LOAD = 50.0           # kg on the rod
SPRING_C = 2.0e4        # N/m
S0 = 0.15               # m, the rod's start (mid-stroke of 0.3 m)
T_END = 4.0             # s
#: Cross-port relief setting, below the some 12 MPa the reversal over 1 s asks of the loop
#: (J dw/dt = 1 kg m^2 x 180 rad/s^2 over D = 22.3 cm^3/rad, plus the damper's torque),
#: so that the relief opens while braking and its loss enters the account.
RELIEF = 8.0e6
AREA_A = math.pi / 4 * 0.040**2     # m^2, 40 mm bore
ROD_AREA = math.pi / 4 * 0.025**2   # m^2, 25 mm rod
#: Pump swash: up to +0.5 in 0.5 s, held, reversed to -0.5 over 1.5..2.5 s, held.
SWASH = TimeTable([0.0, 0.5, 1.5, 2.5, 4.0], [0.0, 0.5, 0.5, -0.5, -0.5])
#: Spool: +0.5 (P->A, extend) over 0.2..1.8 s, -0.5 (retract) over 2.2..3.8 s.
SPOOL = TimeTable([0.0, 0.2, 0.3, 1.7, 1.8, 2.2, 2.3, 3.7, 3.8, 4.0],
                  [0.0, 0.0, 0.5, 0.5, 0.0, 0.0, -0.5, -0.5, 0.0, 0.0])

#: The parts with a `loss_power` output or variable.
LOSSES = ("pump", "charge", "motor", "e_motor", "cross_relief", "makeup_a", "makeup_b",
          "flushing", "valve", "cylinder", "load_damper")


def circuit() -> System:
    s = System("all_parts")
    # Cylinder: AREA_A, ROD_AREA, 0.3 m stroke (an assumed small actuator that the
    # charge line can feed); the valve's paths sized to a few L/min.
    area_a = AREA_A
    area_b = AREA_A - ROD_AREA
    p_b0 = 1.0e6
    s.add(DieselEngine("engine", speed_setpoint=1800 * RPM), OverCenterPump("pump"),
          ElectricMotor("e_motor", torque_command=11.0, w_start=1500 * RPM),
          ChargePump("charge", cracking_pressure=CHARGE), Tank("tank"),
          Hose("line_a", p_start=CHARGE), Hose("line_b", p_start=CHARGE),
          GasAccumulator("accumulator", p_start=CHARGE, gas_volume=0.5e-3),
          CheckValve("makeup_a"), CheckValve("makeup_b"),
          CrossPortRelief("cross_relief", cracking_pressure=RELIEF),
          FlushingValve("flushing"), FourQuadrantMotor("motor"),
          Inertia("inertia", J=J_MOTOR), Damper("damper", d=D_MOTOR), Fixed("ground"),
          TableSource("swash", table=SWASH, unit="1"),
          TableSource("spool", table=SPOOL, unit="1"),
          ProportionalDirectionalValve("valve", max_area=2.0e-6),
          # Chamber pressures that balance the rod at rest: p_a A_A = p_b A_B.
          DoubleActingCylinder("cylinder", piston_area=area_a,
                               rod_area=ROD_AREA, stroke=0.3,
                               p_a_start=p_b0 * area_b / area_a, p_b_start=p_b0),
          Mass("load", m=M_LOAD, s_start=S0),
          Spring("spring", c=SPRING_C, s_rel0=1.0 - S0),
          TranslationalDamper("load_damper", d=2.0e3), FixedPosition("wall", s0=1.0))
    # Engine shaft: engine and main pump. Electric shaft: e-motor and charge pump.
    s.connect(s.engine.flange, s.pump.flange)
    s.connect(s.e_motor.flange, s.charge.flange)
    # Loop: line B from the pump outlet (x > 0) to the motor inlet; line A back.
    s.connect(s.pump.port_b, s.line_b.port_a)
    s.connect(s.line_b.port_b, s.motor.port_a, s.makeup_b.port_b, s.cross_relief.port_b,
              s.flushing.port_b)
    s.connect(s.pump.port_a, s.line_a.port_a)
    s.connect(s.line_a.port_b, s.motor.port_b, s.makeup_a.port_b, s.cross_relief.port_a,
              s.flushing.port_a)
    s.connect(s.tank.port, s.charge.port_a, s.flushing.port_t, s.valve.port_t)
    s.connect(s.charge.port_b, s.accumulator.port, s.makeup_a.port_a, s.makeup_b.port_a,
              s.valve.port_p)
    s.connect(s.valve.port_a, s.cylinder.port_a)
    s.connect(s.valve.port_b, s.cylinder.port_b)
    s.connect(s.cylinder.flange, s.load.flange_a)
    s.connect(s.load.flange_b, s.spring.flange_a, s.load_damper.flange_a)
    s.connect(s.spring.flange_b, s.load_damper.flange_b, s.wall.flange)
    s.connect(s.motor.flange, s.inertia.flange_a)
    s.connect(s.inertia.flange_b, s.damper.flange_a)
    s.connect(s.damper.flange_b, s.ground.flange)
    s.connect(s.swash.y, s.pump.swash_fraction)
    s.connect(s.spool.y, s.valve.spool)

    def sym(name: str):
        part, _, variable = name.partition(".")
        return getattr(s, part).symbol(variable)

    powers = {
        "input": sym("engine.brake_power") + sym("e_motor.electric_power"),
        "pump_shaft": sym("pump.shaft_power"),
        "damper": D_MOTOR * sym("inertia.w") ** 2,
        # Compression work stored in the oil and the gas: p times the net inflow.
        "stored": sum(sym(f"{h}.p") * (sym(f"{h}.port_a.q") + sym(f"{h}.port_b.q"))
                      for h in ("line_a", "line_b"))
        + sym("accumulator.p") * sym("accumulator.port.q")
        + sym("cylinder.compression_power"),
        "stops": sym("cylinder.stop_spring_power"),
        **{f"{part}_loss": sym(f"{part}.loss_power") for part in LOSSES},
    }
    for term, power in powers.items():
        e = s.variable(f"energy.{term}", start=0.0, unit="J", nominal=1e4)
        s.equation(der(e) == power, label=f"energy.{term}")
    return s


@pytest.fixture(scope="module")
def run():
    return simulate(circuit(), T_END, dt=0.01, rtol=1e-9, atol=1e-9)


def test_the_motor_reverses_and_brakes_through_the_pump(run):
    res = run
    w = res["inertia.w"]
    k = {t: int(np.searchsorted(res.t, t)) for t in (1.4, 3.9)}
    # Held swash x = +-0.5 into the equal motor (both 140 cm^3/rev): w_m = x w_engine,
    # within 5 %: the leakage of both machines, and at 3.9 s the last of the loop's swing
    # (its compliance against the inertia) after the relief-limited reversal.
    for t, x in ((1.4, 0.5), (3.9, -0.5)):
        assert w[k[t]] == pytest.approx(x * res["engine.w"][k[t]], rel=0.05)
    braking = (res.t > 1.5) & (res.t < 2.5) & (w > 0)
    assert np.any(braking)
    # The inertia slows with line A high: the pump motors, its shaft power < 0.
    assert res["pump.shaft_power"][braking].min() < -1e3
    assert res["line_a.p"][braking].max() > res["line_b.p"][braking].max()
    assert res["energy.pump_shaft"][k[1.4]] > 0
    # The cross-port relief opens both ways: braking (line A high) and accelerating
    # backwards; the difference stays within its 1 MPa override of the setting.
    dp = res["line_a.p"] - res["line_b.p"]
    assert RELIEF < dp.max() < RELIEF + 0.5e6
    assert -RELIEF - 0.5e6 < dp.min() < -RELIEF
    assert res.final("energy.cross_relief_loss") > 100.0


def test_the_cylinder_moves_both_ways(run):
    res = run
    s = res["load.s"]
    k = {t: int(np.searchsorted(res.t, t)) for t in (0.2, 1.8, 2.2, 3.8)}
    assert s[k[1.8]] - s[k[0.2]] > 0.02
    assert s[k[3.8]] - s[k[2.2]] < -0.02
    # Within the stroke, away from the stops.
    assert s.min() > 0.0 and s.max() < 0.3
    # Held spool, steady rod speed: the P->A path's flow fills chamber A, A_A v (the oil's
    # compression takes a fraction of a per cent of it).
    for t in (1.0, 3.0):
        i = int(np.searchsorted(res.t, t))
        flow = res["valve.q_PA"][i] if t < 2 else -res["valve.q_AT"][i]
        assert flow == pytest.approx(AREA_A * res["load.v"][i], rel=2e-2)


def test_energy_balance_closes(run):
    res = run
    e_in = res.final("energy.input")
    dissipated = (sum(res.final(f"energy.{part}_loss") for part in LOSSES)
                  + res.final("energy.damper"))

    def delta(values: np.ndarray) -> float:
        return float(values[-1] - values[0])

    kinetic = (0.5 * J_MOTOR * delta(res["inertia.w"] ** 2)
               + 0.5 * J_ENGINE * delta(res["engine.w"] ** 2)
               + 0.5 * J_EMOTOR * delta(res["e_motor.w"] ** 2)
               + delta(res["load.kinetic_energy"]) + delta(res["load.potential_energy"]))
    stored = (res.final("energy.stored") + res.final("energy.stops")
              + delta(res["spring.stored_energy"]) + kinetic)
    residual = e_in - dissipated - stored
    print(f"E_in = {e_in:.6g} J, residual = {residual:.3g} J "
          f"({residual / e_in:.3g} of E_in)")
    assert e_in > 1e4
    assert abs(residual) < 1e-6 * e_in
    # Every loss is a dissipation.
    for part in LOSSES:
        assert res[f"{part}.loss_power"].min() >= -1e-6 * e_in
