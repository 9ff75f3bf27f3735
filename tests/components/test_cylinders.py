"""The double-acting cylinder against closed forms: the steady force balance at fixed
pressures, the pressure built in a blocked chamber, the end stop, leakage and the energy
balance of a cylinder driving a mass."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from hydrocomp import ParameterError, System, der, simulate
from hydrocomp.components import (
    DoubleActingCylinder,
    FixedPosition,
    ForceSensor,
    ForceSource,
    LaminarLeakage,
    Mass,
    Plug,
    PressureSource,
    Spring,
    Tank,
)

#: The cylinder's defaults: bore 100 mm, rod 70 mm, 1 m stroke, 0.1 L dead volumes.
A_A = math.pi / 4 * 0.100**2            # 7.854e-3 m^2
A_B = A_A - math.pi / 4 * 0.070**2      # 4.006e-3 m^2
B_VISCOUS, F_COULOMB, V_S = 1.0e3, 200.0, 1.0e-3
K0, M_SLOPE = 1.56e9, 5.6


def friction(v: float) -> float:
    """Viscous plus smooth Coulomb friction, as the cylinder's docstring writes it [N]."""
    return B_VISCOUS * v + F_COULOMB * v / math.sqrt(v * v + V_S * V_S)


def test_steady_rod_force_is_p_a_area_a_minus_p_b_area_b_minus_friction():
    # 10 MPa on the piston side, 2 MPa on the rod side, a 70 kN load against the rod
    # through a 20 kg mass: the rod settles at the speed where the friction takes the
    # difference, and its force (measured) is the load.
    p_a, p_b, load = 10.0e6, 2.0e6, 70.0e3
    s = System("press")
    s.add(PressureSource("supply_a", pressure=p_a), PressureSource("supply_b", pressure=p_b),
          DoubleActingCylinder("cylinder", p_a_start=p_a, p_b_start=p_b),
          ForceSensor("load_cell"), Mass("rod", m=20.0, s_start=0.3),
          ForceSource("load", force=-load))
    s.connect(s.supply_a.port, s.cylinder.port_a)
    s.connect(s.supply_b.port, s.cylinder.port_b)
    s.connect(s.cylinder.flange, s.load_cell.flange_a)
    s.connect(s.load_cell.flange_b, s.rod.flange_a)
    s.connect(s.rod.flange_b, s.load.flange)
    res = simulate(s, 0.5, dt=0.01, rtol=1e-9, atol=1e-10)
    hydraulic = p_a * A_A - p_b * A_B                                   # 70,529 N
    v = brentq(lambda v: hydraulic - friction(v) - load, 0.0, 10.0)    # 0.3288 m/s
    # The mass's time constant is m / b = 20 ms: after 25 of them it is at its speed.
    assert res.final("rod.v") == pytest.approx(v, rel=1e-8)
    force = hydraulic - friction(v)
    assert res.final("cylinder.force") == pytest.approx(force, rel=1e-10)
    assert res.final("load_cell.force") == pytest.approx(load, rel=1e-10)
    # The ports draw the swept flows: A_A v into chamber A, A_B v out of chamber B.
    assert res.final("cylinder.port_a.q") == pytest.approx(A_A * v, rel=1e-8)
    assert res.final("cylinder.port_b.q") == pytest.approx(-A_B * v, rel=1e-8)
    assert 0.3 < res.final("rod.s") < 0.5      # inside the stroke, far from the stops


def test_blocked_chamber_builds_pressure_as_dp_equals_k_dv_over_v():
    # Chamber A plugged, chamber B at the tank; a 50 kN force pushes the rod in. At rest
    # the trapped oil holds p_a = F / A_A, and its volume has shrunk by the oil's law:
    # dp / beta(p) = -dV / V with beta = K0 (1 + (m - 1) p/K0)(1 + m p/K0) integrates to
    #     (1 + m p/K0) / (1 + (m - 1) p/K0) = V0 / V
    # (linear in p for small p: dp = K0 dV / V).
    force, s0 = 50.0e3, 0.5
    s = System("blocked")
    s.add(DoubleActingCylinder("cylinder"), Plug("plug"), Tank("tank"),
          Mass("rod", m=100.0, s_start=s0), ForceSource("push", force=-force))
    s.connect(s.plug.port, s.cylinder.port_a)
    s.connect(s.tank.port, s.cylinder.port_b)
    s.connect(s.cylinder.flange, s.rod.flange_a)
    s.connect(s.rod.flange_b, s.push.flange)
    res = simulate(s, 1.0, dt=0.01, rtol=1e-10, atol=1e-12)
    p = force / A_A                                                     # 6.366 MPa
    assert res.final("cylinder.p_a") == pytest.approx(p, rel=1e-7)
    V0 = 1.0e-4 + A_A * s0                                              # 4.027 L
    ratio = (1 + M_SLOPE * p / K0) / (1 + (M_SLOPE - 1) * p / K0)
    s_rest = s0 - V0 * (1 - 1 / ratio) / A_A                            # 2.1 mm in
    assert res.final("rod.s") == pytest.approx(s_rest, abs=1e-9)
    # The linear estimate differs in the second order of p / K0 only.
    assert s0 - res.final("rod.s") == pytest.approx(V0 * p / K0 / A_A, rel=3 * M_SLOPE * p
                                                    / K0)
    # On the way, the pressure follows the volume at every sample (no flow in or out).
    V = 1.0e-4 + A_A * res["rod.s"]
    r = V0 / V
    np.testing.assert_allclose(res["cylinder.p_a"], K0 * (r - 1) / (M_SLOPE - (M_SLOPE - 1)
                                                                      * r), rtol=1e-6)


def test_end_stop_holds_the_rod_near_full_extension():
    # 5 MPa on the piston side against an empty rod side: the rod runs out and rests on the
    # stop, whose spring takes the hydraulic force at a penetration of a few widths:
    # c_s w ln(1 + exp(x / w)) = p A_A (rest: no damping, no friction).
    p, c_s, w = 5.0e6, 1.0e9, 1.0e-4
    s = System("stop")
    s.add(PressureSource("supply", pressure=p), Tank("tank"),
          DoubleActingCylinder("cylinder", p_a_start=p), Mass("rod", m=50.0, s_start=0.9))
    s.connect(s.supply.port, s.cylinder.port_a)
    s.connect(s.tank.port, s.cylinder.port_b)
    s.connect(s.cylinder.flange, s.rod.flange_a)
    res = simulate(s, 1.0, dt=0.01, rtol=1e-9, atol=1e-10)
    x = w * math.log(math.expm1(p * A_A / (c_s * w)))
    assert res.final("rod.s") == pytest.approx(1.0 + x, abs=1e-8)     # 1 m + 0.33 mm
    assert res.final("cylinder.stop_force") == pytest.approx(p * A_A, rel=1e-6)
    assert abs(res.final("rod.v")) < 1e-6


def test_internal_leakage_equalizes_the_trapped_chambers():
    # Both ports plugged, leakage K from A to B, a load pressing the rod in. At rest neither
    # chamber's oil changes: -A_A v - q_L = 0 and A_B v + q_L = 0, so (A_A - A_B) v = 0:
    # v = 0, q_L = K (p_a - p_b) = 0, p_a = p_b = p, and the force balance
    # p (A_A - A_B) = F leaves the load on the rod's area. The leakage's time constant is
    # about V / (K beta) = 4 L / (1e-9 * 1560 MPa) = 2.6 s; 40 s is 15 of them.
    force, K = 20.0e3, 1.0e-9
    s = System("creep")
    s.add(DoubleActingCylinder("cylinder", leakage=K, p_a_start=1e6, p_b_start=1e6),
          Plug("plug_a"), Plug("plug_b"), Mass("rod", m=100.0, s_start=0.5),
          ForceSource("push", force=-force))
    s.connect(s.plug_a.port, s.cylinder.port_a)
    s.connect(s.plug_b.port, s.cylinder.port_b)
    s.connect(s.cylinder.flange, s.rod.flange_a)
    s.connect(s.rod.flange_b, s.push.flange)
    res = simulate(s, 40.0, dt=0.1, rtol=1e-9, atol=1e-10)
    p = force / (A_A - A_B)                                             # 5.19 MPa
    assert res.final("cylinder.p_a") == pytest.approx(p, rel=1e-5)
    assert res.final("cylinder.p_b") == pytest.approx(p, rel=1e-5)
    assert res.final("cylinder.leakage_flow") == pytest.approx(0.0, abs=1e-9)


def test_energy_balance_of_a_cylinder_driving_a_mass_on_a_spring_closes():
    # A 5 MPa supply through a laminar restriction into chamber A, chamber B through
    # another to the tank; the rod pushes a 200 kg mass against a spring to the wall.
    # Energy quadratures of the same DAE, as the studies' energy accounts:
    #   supply work = restriction losses + cylinder losses + oil compression + end stops
    #                 + kinetic energy of the mass + elastic energy of the spring
    s = System("drive")
    s.add(PressureSource("supply", pressure=5.0e6), Tank("tank"),
          LaminarLeakage("inlet", K=2.0e-9), LaminarLeakage("outlet", K=2.0e-9),
          DoubleActingCylinder("cylinder", leakage=1.0e-12),
          Mass("load", m=200.0, s_start=0.5), Spring("spring", c=2.0e5, s_rel0=0.5),
          FixedPosition("wall"))
    s.connect(s.supply.port, s.inlet.port_a)
    s.connect(s.inlet.port_b, s.cylinder.port_a)
    s.connect(s.cylinder.port_b, s.outlet.port_a)
    s.connect(s.outlet.port_b, s.tank.port)
    s.connect(s.cylinder.flange, s.load.flange_a)
    s.connect(s.load.flange_b, s.spring.flange_b)
    s.connect(s.spring.flange_a, s.wall.flange)
    powers = {
        "supply": -s.supply.symbol("port.p") * s.supply.symbol("port.q"),
        "restrictions": (s.inlet.symbol("q") * s.inlet.symbol("dp")
                         + s.outlet.symbol("q") * s.outlet.symbol("dp")),
        "cylinder_loss": s.cylinder.symbol("loss_power"),
        "compression": s.cylinder.symbol("compression_power"),
        "stops": s.cylinder.symbol("stop_spring_power"),
        "port_work": s.cylinder.symbol("hydraulic_power"),
        "rod_work": s.cylinder.symbol("mechanical_power"),
    }
    for name, power in powers.items():
        e = s.variable(f"E_{name}", unit="J", nominal=1e3)
        s.equation(der(e) == power)
    res = simulate(s, 1.0, dt=0.01, rtol=1e-10, atol=1e-10)
    E = {name: res.final(f"E_{name}") for name in powers}
    stored = (res.final("load.kinetic_energy") - res["load.kinetic_energy"][0]
              + res.final("spring.stored_energy") - res["spring.stored_energy"][0])
    lost = E["restrictions"] + E["cylinder_loss"]
    assert E["supply"] > 1.0e3                      # the drive did real work
    assert E["supply"] == pytest.approx(lost + E["compression"] + E["stops"] + stored,
                                        rel=1e-7)
    # What the ports took is what passed the restrictions (the tank is at 0 Pa).
    assert E["port_work"] == pytest.approx(E["supply"] - E["restrictions"], rel=1e-7)
    # The rod's work went into the mass and the spring (no other force acts on them).
    assert E["rod_work"] == pytest.approx(stored, rel=1e-7)
    # Each loss is a loss; the rod comes to rest where the spring takes the hydraulic
    # force, to within the Coulomb friction (it creeps the last of the way).
    assert np.all(res["cylinder.loss_power"] >= 0) and E["restrictions"] > 0
    hydraulic = res.final("cylinder.p_a") * A_A - res.final("cylinder.p_b") * A_B
    assert abs(hydraulic - 2.0e5 * (res.final("load.s") - 0.5)) < 1.01 * F_COULOMB
    assert abs(res.final("load.v")) < 1e-2


def test_rod_area_must_be_smaller_than_the_piston_area():
    with pytest.raises(ParameterError, match=r"'rod_area' = 0.01 \[m2\].*'piston_area'"):
        DoubleActingCylinder("cylinder", rod_area=0.01)
