"""Volumes joined at one node merge into one pressure state: the derivative and the steady
state must follow from the mass balance of the merged volume, whatever the topology."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hydrocomp import System, compile, simulate
from hydrocomp.components import (
    Constant,
    Damper,
    Fixed,
    FixedDisplacementMotor,
    FlowSource,
    Hose,
    Inertia,
    LaminarLeakage,
    SpeedSource,
    Tank,
    VariableDisplacementPump,
    Volume,
)
from hydrocomp.components.fluids import effective_bulk_modulus, hose_wall_bulk_modulus

FLOW = 1e-3  # m^3/s delivered by the source


def tee(n: int, far: bool) -> System:
    """A flow source feeding n hoses joined at one node; a laminar leak to tank sits on the
    node (far=False) or on the far end of the first hose (far=True)."""
    s = System(f"tee{n}{'_far' if far else ''}")
    s.add(FlowSource("src", flow=FLOW), Tank("tank"), LaminarLeakage("leak"))
    hoses = [Hose(f"h{i}") for i in range(n)]
    s.add(*hoses)
    s.connect(s.src.port, *[h.port_a for h in hoses])
    s.connect(hoses[0].port_b if far else hoses[0].port_a, s.leak.port_a)
    s.connect(s.leak.port_b, s.tank.port)
    return s


def hose_capacitance(hose: Hose, p: float) -> float:
    """C = V / beta(p) [m^3/Pa] of one hose (thesis eqs 2.10, 2.11)."""
    v = lambda name: hose.parameter_value(name)  # noqa: E731
    volume = math.pi / 4 * v("di") ** 2 * v("length")
    beta = effective_bulk_modulus(p, v("K0"), v("m"),
                                  hose_wall_bulk_modulus(v("E"), v("nu"), v("Do"), v("di")))
    return volume / float(beta)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 6])
@pytest.mark.parametrize("far", [False, True])
def test_hoses_at_one_node_obey_the_merged_mass_balance(n, far):
    system = tee(n, far)
    model = compile(system)
    assert model.state_names == ["h0.p"]
    p = 1.0e6
    K = system.leak.parameter_value("K")
    # All hoses share the node pressure: sum_i C_i(p) der(p) = Q - K p.
    capacitance = sum(hose_capacitance(getattr(system, f"h{i}"), p) for i in range(n))
    expected = (FLOW - K * p) / capacitance
    got = float(model.dae_function(0.0, [p], model.z0, model.u0, [], model.p0)[0])
    assert got == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("far", [False, True])
def test_three_hose_node_settles_at_flow_over_leak_coefficient(far):
    system = tee(3, far)
    K = system.leak.parameter_value("K")
    p_rest = FLOW / K  # der(p) = 0 in the mass balance above
    # Time constant C/K with C = 3 V/beta ~ 1e-11 m^3/Pa: about 1 s; 40 s is 40 of them.
    res = simulate(system, 40.0, dt=1.0, rtol=1e-9, atol=1e-10)
    assert res.final("h0.p") == pytest.approx(p_rest, rel=1e-7)
    assert res.final("leak.q") == pytest.approx(FLOW, rel=1e-7)


def manifold() -> System:
    """A pump feeding a manifold volume and two hoses from it to two motors, each on an
    inertia with a damper to ground."""
    s = System("manifold")
    s.add(SpeedSource("engine", speed=200.0), VariableDisplacementPump("pump"),
          Constant("swash", k=0.5), Tank("tank"), Volume("block", V=0.5e-3),
          Hose("h1"), Hose("h2"))
    s.connect(s.engine.flange, s.pump.flange)
    s.connect(s.swash.y, s.pump.swash_fraction)
    s.connect(s.tank.port, s.pump.port_a)
    s.connect(s.pump.port_b, s.block.port, s.h1.port_a, s.h2.port_a)
    for k in (1, 2):
        motor, load = FixedDisplacementMotor(f"m{k}"), Inertia(f"load{k}", J=0.5 * k)
        damper, ground, tank = Damper(f"d{k}", d=0.4 * k), Fixed(f"ground{k}"), Tank(f"t{k}")
        s.add(motor, load, damper, ground, tank)
        s.connect(getattr(s, f"h{k}").port_b, motor.port_a)
        s.connect(motor.port_b, tank.port)
        s.connect(motor.flange, load.flange_a)
        s.connect(load.flange_b, damper.flange_a)
        s.connect(damper.flange_b, ground.flange)
    return s


def volume_capacitance(volume: Volume, p: float) -> float:
    """C = V / beta_l(p) [m^3/Pa] of a rigid volume (thesis eq 2.11 without wall)."""
    v = volume.parameter_value
    return v("V") / float(effective_bulk_modulus(p, v("K0"), v("m")))


def test_manifold_derivative_is_the_net_flow_over_the_merged_capacitance():
    system = manifold()
    model = compile(system)
    rng = np.random.default_rng(3)
    for _ in range(5):
        x = model.x0.copy()
        for k, name in enumerate(model.state_names):
            x[k] = rng.uniform(1e6, 30e6) if name.endswith(".p") else rng.uniform(-50, 150)
        values = dict(zip(model.observable_names, np.array(model.observe_function(
            0.0, x, model.z0, model.u0, [], model.p0)).ravel()))
        p = values["block.p"]
        capacitance = (volume_capacitance(system.block, p) + hose_capacitance(system.h1, p)
                       + hose_capacitance(system.h2, p))
        # Mass balance of the node: pump delivery minus what the two motors draw.
        net = values["pump.q"] - values["m1.q"] - values["m2.q"]
        assert values["der(block.p)"] == pytest.approx(net / capacitance, rel=1e-10)


def test_manifold_runs_to_its_steady_state():
    res = simulate(manifold(), 60.0, dt=1.0, rtol=1e-8, atol=1e-10)
    # At rest the node stores nothing: the pump delivers what the motors draw, and each
    # motor's torque holds its damper (tau = d w).
    assert res.final("pump.q") == pytest.approx(res.final("m1.q") + res.final("m2.q"),
                                                rel=1e-6)
    for k in (1, 2):
        assert res.final(f"m{k}.torque") == pytest.approx(
            0.4 * k * res.final(f"load{k}.w"), rel=1e-6)
