"""Pumps and motors: closed forms of docs/model.md §2-§3, power balances, circuits with
analytic steady states, and the thesis's swing circuit."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import brentq, fsolve

from hydrocomp import ParameterError, System, TimeTable, simulate
from hydrocomp.components import (
    THESIS_DISPLACEMENT,
    THESIS_MOTOR_LAW,
    THESIS_PUMP_LAW,
    Constant,
    ConstantEfficiency,
    FixedDisplacementMotor,
    Hose,
    IdealEfficiency,
    Inertia,
    Integrator,
    LaminarLeakage,
    PressureSource,
    ReliefValve,
    SpeedSource,
    TabulatedEfficiency,
    Tank,
    TorqueSource,
    VariableDisplacementMotor,
    VariableDisplacementPump,
)
from hydrocomp.monitors import PhysicalRangeWarning

D = THESIS_DISPLACEMENT
MU = 0.018
RPM = math.pi / 30
K_LEAK = 0.10 * (140e-6 * 2000 / 60) / 35e6


# ------------------------------------------------------------------ machine on a test rig
def rig(machine):
    """The machine between two pressure sources, its shaft at a prescribed speed and its
    swash fraction from a constant: every operating point is a parameter set."""
    s = System("rig")
    s.add(SpeedSource("shaft"), machine, PressureSource("supply_a"),
          PressureSource("supply_b"), Constant("fraction"))
    s.connect(s.shaft.flange, machine.flange)
    s.connect(s.supply_a.port, machine.port_a)
    s.connect(s.supply_b.port, machine.port_b)
    if "swash_fraction" in machine.ports:
        s.connect(s.fraction.y, machine.swash_fraction)
    return s.compile()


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


@pytest.fixture(scope="module")
def pump_rig():
    return rig(VariableDisplacementPump("machine"))


@pytest.fixture(scope="module")
def motor_rig():
    return rig(VariableDisplacementMotor("machine"))


def test_pump_closed_form(pump_rig):
    P = np.array([1e6, 5e6, 10e6, 35e6, 45e6])
    w, x = 2000 * RPM, 12 / 17
    r = evaluate(pump_rig, supply_b__pressure=P, shaft__speed=w, fraction__k=x)
    eta_v = THESIS_PUMP_LAW.volumetric(P, w, MU, x)
    eta_t = THESIS_PUMP_LAW.torque(P, w, MU, x)
    valid = eta_t > 0.5     # where the law is inside its range (all but 1 MPa)
    np.testing.assert_allclose(r["machine.q"], eta_v * x * D * w, rtol=2e-5)
    np.testing.assert_allclose(r["machine.torque"][valid], (x * D * P / eta_t)[valid], rtol=3e-4)
    np.testing.assert_allclose(r["machine.flange.tau"], r["machine.torque"])
    np.testing.assert_allclose(r["machine.port_b.q"], -r["machine.q"])
    np.testing.assert_allclose(r["machine.swash_angle"], x * math.radians(17.0))
    # Fig 13 check values through the component.
    np.testing.assert_allclose(r["machine.volumetric_efficiency"][[0, 2, 3]],
                               [0.997, 0.981, 0.938], atol=1e-3)
    eta_t = r["machine.torque_efficiency"]
    assert eta_t[1] == pytest.approx(0.74, abs=1e-2)
    assert eta_t[2] == pytest.approx(0.87, abs=1e-2)
    assert eta_t[4] == pytest.approx(0.965, abs=1e-3)


def test_motor_closed_form(motor_rig):
    rpm = np.array([500.0, 1000.0, 1700.0, 3000.0])
    w, P, x = rpm * RPM, 25e6, 1.0
    r = evaluate(motor_rig, supply_a__pressure=P, shaft__speed=w, fraction__k=x)
    eta_v = THESIS_MOTOR_LAW.volumetric(P, w, MU, x)
    eta_t = THESIS_MOTOR_LAW.torque(P, w, MU, x)
    np.testing.assert_allclose(r["machine.q"], x * D * w / eta_v, rtol=5e-4)
    np.testing.assert_allclose(r["machine.torque"], eta_t * x * D * P, rtol=2e-5)
    np.testing.assert_allclose(r["machine.flange.tau"], -r["machine.torque"])
    np.testing.assert_allclose(r["machine.volumetric_efficiency"][[0, 1, 3]],
                               [0.90, 0.96, 0.99], atol=5e-3)
    assert r["machine.torque_efficiency"][2] == pytest.approx(0.954, abs=1e-3)


def test_motor_torque_is_the_closed_form_root_in_sqrt_p(motor_rig):
    # T = eta_t x D P = (1 - Cs) x D P - Cc D mu w - Ch D sqrt(x mu w P): quadratic in sqrt(P).
    c, x, w, T = THESIS_MOTOR_LAW, 0.8, 1200 * RPM, 300.0
    a, b, k = (1 - c.Cs) * x * D, -c.Ch * D * math.sqrt(x * MU * w), -(c.Cc * D * MU * w + T)
    root = (-b + math.sqrt(b * b - 4 * a * k)) / (2 * a)
    r = evaluate(motor_rig, supply_a__pressure=root ** 2, shaft__speed=w, fraction__k=x)
    assert float(r["machine.torque"]) == pytest.approx(T, rel=1e-4)


@pytest.mark.parametrize("kind", ["pump", "motor"])
def test_power_balance_and_nonnegative_loss_over_a_grid(kind, pump_rig, motor_rig):
    model = pump_rig if kind == "pump" else motor_rig
    side = "supply_b__pressure" if kind == "pump" else "supply_a__pressure"
    P = np.concatenate([[-2e5, -1e3, 0.0], np.logspace(0, np.log10(45e6), 14)])
    w = np.concatenate([[-1.0, -1e-3, 0.0], np.logspace(-4, np.log10(350.0), 14)])
    x = np.array([0.0, 1e-3, 0.05, 0.5, 1.0])
    PP, WW, XX = np.meshgrid(P, w, x, indexing="ij")
    r = evaluate(model, **{side: PP}, shaft__speed=WW, fraction__k=XX)
    shaft, hydraulic, loss = (r[f"machine.{n}"] for n in ("shaft_power", "hydraulic_power",
                                                        "loss_power"))
    for v in (shaft, hydraulic, loss, r["machine.q"], r["machine.torque"]):
        assert np.all(np.isfinite(v))
    assert loss.min() >= 0.0
    scale = np.abs(shaft) + np.abs(hydraulic) + 1e-9
    balance = (shaft - hydraulic - loss) if kind == "pump" else (hydraulic - shaft - loss)
    assert np.max(np.abs(balance) / scale) < 1e-10
    # Normal operation: losses are a fraction of the power handled.
    normal = (PP > 1e7) & (WW > 50.0) & (WW < 260.0) & (XX >= 0.5)
    efficiency = (hydraulic[normal] / shaft[normal] if kind == "pump"
                  else shaft[normal] / hydraulic[normal])
    assert efficiency.min() > 0.5 and efficiency.max() < 1.0
    # Bounded losses at zero pressure and zero speed (no division by zero).
    assert np.max(np.abs(r["machine.torque"])) < 2e3
    assert np.max(np.abs(r["machine.q"])) < 0.02


@pytest.mark.parametrize("factory, name, value", [
    (VariableDisplacementPump, "displacement", -1e-5),
    (VariableDisplacementMotor, "displacement", 0.0),
    (VariableDisplacementPump, "viscosity", 0.0),
    (FixedDisplacementMotor, "viscosity", -0.01),
    (FixedDisplacementMotor, "swash_fraction", 1.2),
    (FixedDisplacementMotor, "swash_fraction", -0.1),
    (VariableDisplacementMotor, "max_swash_angle", 2.0),
])
def test_parameter_validation_names_parameter_and_value(factory, name, value):
    with pytest.raises(ParameterError) as err:
        factory("machine", **{name: value})
    message = str(err.value)
    assert repr(name) in message and repr(value) in message and "'machine'" in message


def test_efficiency_keyword_must_be_a_law():
    with pytest.raises(TypeError, match="EfficiencyLaw"):
        VariableDisplacementPump("pump", efficiency={"Cl": 1.0})


# ------------------------------------------------------------------ circuits
def transmission(pump_law, motor_law, *, motor_drive="speed", pump_fraction=0.7,
                 motor_fraction=1.0, leakage=True, relief=False, J=0.5):
    """Pump (2000 rpm) - hose - [leakage] - [relief] - fixed motor - (speed source or
    inertia with load torque), return line at 0 Pa."""
    s = System("transmission")
    s.add(SpeedSource("prime_mover", speed=2000 * RPM),
          VariableDisplacementPump("pump", efficiency=pump_law),
          Constant("pump_fraction", k=pump_fraction),
          Hose("hose"),
          FixedDisplacementMotor("motor", efficiency=motor_law, swash_fraction=motor_fraction),
          Tank("tank"))
    s.connect(s.prime_mover.flange, s.pump.flange)
    s.connect(s.pump_fraction.y, s.pump.swash_fraction)
    s.connect(s.pump.port_b, s.hose.port_a)
    high = [s.hose.port_b, s.motor.port_a]
    low = [s.tank.port, s.pump.port_a, s.motor.port_b]
    if leakage:
        s.add(LaminarLeakage("leakage"))
        high.append(s.leakage.port_a)
        low.append(s.leakage.port_b)
    if relief:
        s.add(ReliefValve("relief"))
        high.append(s.relief.port_a)
        low.append(s.relief.port_b)
    s.connect(*high)
    s.connect(*low)
    if motor_drive == "speed":
        s.add(SpeedSource("motor_shaft", speed=1000 * RPM))
        s.connect(s.motor_shaft.flange, s.motor.flange)
    else:
        s.add(Inertia("inertia", J=J), TorqueSource("load", torque=150.0))
        s.connect(s.motor.flange, s.inertia.flange_a)
        s.connect(s.inertia.flange_b, s.load.flange)
    return s


def test_steady_pressure_from_flow_balance_with_constant_efficiencies():
    pump_law, motor_law = ConstantEfficiency(0.95, 0.9), ConstantEfficiency(0.92, 0.93)
    s = transmission(pump_law, motor_law)
    res = simulate(s, 6.0, rtol=1e-9, atol=1e-9)
    # eta_vp x_p D w_p = K P + x_m D w_m / eta_vm
    expected = (0.95 * 0.7 * D * 2000 * RPM - D * 1000 * RPM / 0.92) / K_LEAK
    assert res.final("hose.p") == pytest.approx(expected, rel=1e-5)
    assert res.final("motor.torque") == pytest.approx(0.93 * D * expected, rel=1e-5)
    assert res.final("pump.torque") == pytest.approx(0.7 * D * expected / 0.9, rel=1e-5)


def test_steady_speed_from_torque_balance_with_ideal_machines():
    s = transmission(IdealEfficiency(), IdealEfficiency(), motor_drive="inertia")
    # Lossless machines and no relief or make-up valve: the inertia overshoots on the way
    # up and the line swings below vacuum once before it settles. The equations stay linear;
    # the monitor says the oil would cavitate there.
    with pytest.warns(PhysicalRangeWarning, match="hose.p reaches -"):
        res = simulate(s, 30.0, rtol=1e-9, atol=1e-9, initial={"hose.p": 10e6})
    P = 150.0 / D                                      # x_m D P = T_load
    w = (0.7 * D * 2000 * RPM - K_LEAK * P) / D        # flow balance
    assert res.final("hose.p") == pytest.approx(P, rel=1e-5)
    assert res.final("inertia.w") == pytest.approx(w, rel=1e-5)


def test_steady_state_with_the_thesis_laws():
    s = transmission(THESIS_PUMP_LAW, THESIS_MOTOR_LAW, motor_drive="inertia")
    res = simulate(s, 40.0, rtol=1e-9, atol=1e-9, initial={"hose.p": 10e6,
                                                            "inertia.w": 100.0})
    wp, xp = 2000 * RPM, 0.7
    pl, ml = THESIS_PUMP_LAW, THESIS_MOTOR_LAW

    def balance(z):
        P, w = z[0] * 1e7, z[1] * 100.0
        flow = pl.volumetric(P, wp, MU, xp) * xp * D * wp - K_LEAK * P \
            - D * w / ml.volumetric(P, w, MU, 1.0)
        torque = ml.torque(P, w, MU, 1.0) * D * P - 150.0
        return [flow * 1e3, torque / 100.0]

    P, w = fsolve(balance, [1.0, 1.0], xtol=1e-13)
    assert res.final("hose.p") == pytest.approx(P * 1e7, rel=2e-4)
    assert res.final("inertia.w") == pytest.approx(w * 100.0, rel=2e-4)


@pytest.mark.parametrize("method", ["linear", "bspline"])
def test_pump_with_a_tabulated_map_matches_the_law(method):
    table = TabulatedEfficiency.from_law(THESIS_PUMP_LAW, np.linspace(50.0, 300.0, 11),
                                         np.linspace(0.5e6, 45e6, 20), MU, 0.7, method=method)
    start = {"hose.p": 10e6, "inertia.w": 100.0}
    mapped = simulate(transmission(table, THESIS_MOTOR_LAW, motor_drive="inertia"), 10.0,
                      rtol=1e-8, atol=1e-8, initial=start)
    exact = simulate(transmission(THESIS_PUMP_LAW, THESIS_MOTOR_LAW, motor_drive="inertia"),
                     10.0, rtol=1e-8, atol=1e-8, initial=start)
    tol = 1e-4 if method == "linear" else 1e-6
    assert mapped.final("hose.p") == pytest.approx(exact.final("hose.p"), rel=tol)
    assert mapped.final("inertia.w") == pytest.approx(exact.final("inertia.w"), rel=tol)


def test_viscosity_is_tunable_without_rebuilding():
    model = transmission(THESIS_PUMP_LAW, THESIS_MOTOR_LAW).compile()
    cold, warm = (simulate(model, 3.0, rtol=1e-8, atol=1e-8,
                           parameters={"pump.viscosity": mu, "motor.viscosity": mu})
                  for mu in (0.05, 0.01))
    # Thicker oil: less leakage, so more flow reaches the motor side and the pressure rises;
    # more drag on the pump shaft.
    assert cold.final("hose.p") > warm.final("hose.p")
    assert cold.final("pump.friction_torque") > warm.final("pump.friction_torque")


def test_relief_valve_limits_the_pressure():
    # Motor held almost still: the pump's flow has to go over the relief valve.
    s = transmission(THESIS_PUMP_LAW, THESIS_MOTOR_LAW, pump_fraction=1.0, relief=True,
                     leakage=False)
    res = simulate(s, 1.0, rtol=1e-8, atol=1e-8, parameters={"motor_shaft.speed": 0.0},
                   initial={"hose.p": 30e6})
    pressure = res.final("hose.p")
    q_pump = res.final("pump.q")
    q_relief = res.final("relief.q")
    assert q_relief == pytest.approx(q_pump - res.final("motor.q"), rel=1e-6)
    over = brentq(lambda p: 4.6667e-3 / 1e6 * 1e5 * math.log1p(math.exp(p / 1e5)) - q_relief,
                  -1e6, 2e6)
    assert pressure == pytest.approx(35e6 + over, rel=1e-4)
    assert 35e6 < pressure < 36e6


# ------------------------------------------------------------------ the thesis's swing circuit
def swing_circuit() -> System:
    """Pump at 2000 rpm, hose, leakage, relief valve, fixed motor (x = 1), inertia
    J_eq = 7.2579 kg m^2 and a 25 N m load (thesis Table 9), with energy integrators."""
    s = System("swing")
    s.add(SpeedSource("prime_mover", speed=2000 * RPM), VariableDisplacementPump("pump"),
          Hose("hose"), LaminarLeakage("leakage"), ReliefValve("relief"),
          FixedDisplacementMotor("motor"), Inertia("inertia", J=7.2579),
          TorqueSource("load", torque=25.0), Tank("tank"),
          Integrator("pump_energy", unit="J", nominal=1e6),
          Integrator("motor_energy", unit="J", nominal=1e6),
          Integrator("pump_loss", unit="J", nominal=1e6),
          Integrator("motor_loss", unit="J", nominal=1e6))
    s.connect(s.prime_mover.flange, s.pump.flange)
    s.connect(s.pump.port_b, s.hose.port_a)
    s.connect(s.hose.port_b, s.motor.port_a, s.leakage.port_a, s.relief.port_a)
    s.connect(s.tank.port, s.pump.port_a, s.motor.port_b, s.leakage.port_b, s.relief.port_b)
    s.connect(s.motor.flange, s.inertia.flange_a)
    s.connect(s.inertia.flange_b, s.load.flange)
    s.connect(s.pump.shaft_power, s.pump_energy.u)
    s.connect(s.motor.shaft_power, s.motor_energy.u)
    s.connect(s.pump.loss_power, s.pump_loss.u)
    s.connect(s.motor.loss_power, s.motor_loss.u)
    return s


def run_swing(step: TimeTable):
    return simulate(swing_circuit(), 10.0, dt=0.01, rtol=1e-7, atol=1e-8,
                    inputs={"pump.swash_fraction": step},
                    initial={"hose.p": 10e6, "inertia.w": 0.01 * RPM})


def test_swing_circuit_runs_from_the_thesis_initial_conditions():
    # Swash fraction 0.3 -> 0.8 at t = 4 s, over 1 ms (see the held-step test below).
    res = run_swing(TimeTable([0.0, 4.0, 4.001], [0.3, 0.3, 0.8]))
    assert res.t[-1] == pytest.approx(10.0)
    w, pressure = res["inertia.w"], res["hose.p"]
    assert np.all(np.isfinite(w)) and np.all(np.isfinite(pressure))
    assert pressure.min() > 0.0 and pressure.max() < 36e6
    assert w.min() > -1.0
    # Speed rises after the step and settles where flow and torque balance.
    before = w[np.searchsorted(res.t, 3.9)]
    assert res.final("inertia.w") > 2.0 * before > 0
    assert abs(w[-1] - w[-50]) < 1e-3 * w[-1]
    # Energies: the motor delivers less than the pump takes; losses are positive.
    eta = res.final("motor_energy.y") / res.final("pump_energy.y")
    assert 0.0 < eta < 1.0
    assert res.final("pump_loss.y") > 0 and res.final("motor_loss.y") > 0
    assert np.all(res["pump.loss_power"] >= 0) and np.all(res["motor.loss_power"] >= 0)


def test_swing_circuit_with_a_held_step():
    res = run_swing(TimeTable([0.0, 4.0], [0.3, 0.8], "hold"))
    assert res.final("inertia.w") > 100.0
