"""One regression test per fault class the differential suite had not reached (the issue
"Correctness, round two"), each against a number from a formula written here:

a. a differentiated variable eliminated as the negative alias of another (a gear of ratio
   -1 between two inertias, a reversed sensor);
b. index reduction of a constraint that contains time: a prescribed motion w = f(t) of an
   inertia takes the torque J f'(t);
c. `linearize` of a model with an algebraic loop (a junction between two orifices): the
   algebraic contributions to A, B, C and D;
d. a check valve at a few hundredths of a MPa: the flow follows the pressure drop, the loss
   power is not negative;
e. an exported FMU: fmi2GetReal on the value references of the derivatives returns what
   fmi2GetDerivatives returns, at the current states.
"""

from __future__ import annotations

import ctypes
import math
import warnings

import numpy as np
import pytest
import scipy.optimize

import hydrocomp.components as lib
from hydrocomp import System, compile, linearize, simulate
from hydrocomp.flatten import flatten

from .naive import NaiveRoute
from .parts import ReversingGear, SignedGear, SineSpeed

# ------------------------------------------------------------------ a. negative aliases
J1, J2, LOAD, DAMPING, W0 = 2.0, 3.0, 10.0, 0.5, 4.0  # kg m^2, kg m^2, N m, N m s/rad, rad/s


def _reversed_shaft(reverser) -> System:
    """Fixed - damper - inertia 1 - reverser - inertia 2 - torque sensor (wired b to a) -
    load. With w2 = -w1 the torques balance as (J1 + J2) w1' = LOAD - DAMPING w1 (the load
    acts against inertia 2's rotation, which is inertia 1's reversed)."""
    s = System("reversed_shaft")
    s.add(lib.Fixed("ground"))
    s.add(lib.Damper("damper", d=DAMPING))
    s.add(lib.Inertia("i1", J=J1, w_start=W0))
    s.add(reverser)
    # Consistent start values on both sides: behind a gear (not an alias) index reduction
    # may keep either speed as the state, and the other's start value is then unused.
    s.add(lib.Inertia("i2", J=J2, w_start=-W0))
    s.add(lib.TorqueSensor("sensor"))
    s.add(lib.SpeedSensor("tacho"))
    s.add(lib.TorqueSource("load", torque=LOAD))
    s.connect(s.ground.flange, s.damper.flange_b)
    s.connect(s.damper.flange_a, s.i1.flange_a)
    s.connect(s.i1.flange_b, s.rev.flange_a)
    s.connect(s.rev.flange_b, s.i2.flange_a, s.tacho.flange)
    s.connect(s.i2.flange_b, s.sensor.flange_b)  # reversed: flange_b on the driving side
    s.connect(s.sensor.flange_a, s.load.flange)
    return s


@pytest.mark.parametrize("reverser", [lambda: ReversingGear("rev"),
                                      lambda: SignedGear("rev", ratio=-1.0)],
                         ids=["alias w_b = -w_a", "gear ratio -1"])
def test_a_reversed_inertia_follows_the_reversed_speed(reverser):
    model = compile(_reversed_shaft(reverser()))
    assert model.nx == 1  # one rigid body: the reversed inertia's speed is no state
    t = np.linspace(0.0, 4.0, 9)
    res = simulate(model, t=t, rtol=1e-10, atol=1e-10)
    # (J1 + J2) w1' = LOAD - DAMPING w1 from w1(0) = W0: w1 -> LOAD / DAMPING = 20 rad/s.
    final, rate = LOAD / DAMPING, DAMPING / (J1 + J2)
    w1 = final + (W0 - final) * np.exp(-rate * t)
    assert np.allclose(res["i1.w"], w1, rtol=1e-7, atol=0)
    assert np.allclose(res["i2.w"], -w1, rtol=1e-7, atol=0)
    assert np.allclose(res["tacho.w"], -w1, rtol=1e-7, atol=0)
    # Inertia 2's torque balance, J2 w2' = tau_a + tau_b, holds with w2' = -w1'
    # = -rate (final - w1): the sensor, wired backwards, reads minus the load's torque.
    w1_dot = rate * (final - w1)
    assert np.allclose(res["sensor.torque"], -LOAD, rtol=1e-12, atol=0)
    assert np.allclose(res["i2.flange_a.tau"] + res["i2.flange_b.tau"], -J2 * w1_dot,
                       rtol=1e-7, atol=1e-9)


# --------------------------------------------------- b. index reduction of an equation in time
J, W_MEAN, AMPLITUDE, OMEGA = 5.0, 10.0, 3.0, 2.0  # kg m^2, rad/s, rad/s, rad/s


def test_b_prescribed_motion_of_an_inertia_takes_j_times_its_acceleration():
    s = System("prescribed_motion")
    s.add(lib.Inertia("inertia", J=J))
    s.add(SineSpeed("drive", w0=W_MEAN, amplitude=AMPLITUDE, omega=OMEGA))
    s.add(lib.TorqueSensor("sensor"))
    s.connect(s.drive.flange, s.sensor.flange_a)
    s.connect(s.sensor.flange_b, s.inertia.flange_a)
    model = compile(s)
    assert model.report.differentiated_equations  # the motion was differentiated
    t = np.linspace(0.0, 3.0, 13)
    res = simulate(model, t=t)
    # w = W_MEAN + AMPLITUDE sin(OMEGA t): the drive passes J w' = J AMPLITUDE OMEGA
    # cos(OMEGA t) through the sensor (30 N m at t = 0, -29.7 N m at t = 1.5 s), not 0.
    torque = J * AMPLITUDE * OMEGA * np.cos(OMEGA * t)
    assert np.allclose(res["inertia.w"], W_MEAN + AMPLITUDE * np.sin(OMEGA * t),
                       rtol=1e-12, atol=0)
    assert np.allclose(res["sensor.torque"], torque, rtol=1e-10, atol=1e-10)
    assert res["sensor.torque"][6] == pytest.approx(-29.699774898013, rel=1e-10, abs=0)


# ------------------------------------------------------- c. linearize with an algebraic loop
AREA_1, AREA_2, CD, RHO, DELTA = 5e-6, 1e-5, 0.61, 870.0, 1e4  # the library's Orifice law
P_VOLUME, Q_IN = 10e6, 1e-4  # Pa, m^3/s


def _orifice(dp: float, area: float) -> tuple[float, float]:
    """q and dq/d(dp) of `Orifice`: q = Cd A sqrt(2/rho) dp / (dp^2 + delta^2)^(1/4)."""
    k = CD * area * math.sqrt(2 / RHO)
    r = dp * dp + DELTA * DELTA
    return k * dp / r**0.25, k * r**-0.25 * (1 - dp * dp / (2 * r))


def _junction_circuit() -> System:
    """A volume - orifice 1 - junction (fed by an input flow) - orifice 2 - tank: the
    junction pressure is the root of q1 + Q_IN = q2, an algebraic loop of the DAE."""
    s = System("junction")
    s.add(lib.Volume("vol", V=1e-3))
    s.add(lib.Orifice("o1", area=AREA_1))
    s.add(lib.Orifice("o2", area=AREA_2))
    s.add(lib.Tank("tank"))
    s.add(lib.FlowSource("feed", use_input=True))
    s.connect(s.vol.port, s.o1.port_a)
    s.connect(s.o1.port_b, s.o2.port_a, s.feed.port)
    s.connect(s.o2.port_b, s.tank.port)
    return s


def test_c_linearization_through_an_algebraic_loop():
    system = _junction_circuit()
    model = compile(system)
    assert model.nz > 0 and model.input_names == ["feed.flow_input"]
    outputs = ["o1.port_b.p", "o2.q"]
    lin = linearize(model, {"vol.p": P_VOLUME, "feed.flow_input": Q_IN}, outputs=outputs)

    # Closed form: the junction pressure pj solves q1(P - pj) + Q_IN = q2(pj); with the
    # slopes g1, g2 there, dpj = (g1 dP + dQ) / (g1 + g2), dq2 = g2 dpj.
    pj = scipy.optimize.brentq(lambda p: _orifice(P_VOLUME - p, AREA_1)[0] + Q_IN
                               - _orifice(p, AREA_2)[0], -1e8, 1e8, xtol=1e-9, rtol=1e-15)
    g1, g2 = _orifice(P_VOLUME - pj, AREA_1)[1], _orifice(pj, AREA_2)[1]
    assert np.allclose(lin.C, [[g1 / (g1 + g2)], [g2 * g1 / (g1 + g2)]], rtol=1e-8, atol=0)
    assert np.allclose(lin.D, [[1 / (g1 + g2)], [g2 / (g1 + g2)]], rtol=1e-8, atol=0)

    # A and B (and C, D again) against central differences of the naive route (the
    # flattened equations solved numerically at each perturbed point).
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        naive = NaiveRoute(flatten(system), given=model.state_names)

    def evaluate(p: float, q: float) -> np.ndarray:
        sol = naive.solve({"vol.p": p}, {"feed.flow_input": q})
        return np.array([sol.derivatives["vol.p"]] + [sol.algebraic[n] for n in outputs])

    hp, hq = 1e-4 * P_VOLUME, 1e-4 * Q_IN
    by_p = (evaluate(P_VOLUME + hp, Q_IN) - evaluate(P_VOLUME - hp, Q_IN)) / (2 * hp)
    by_q = (evaluate(P_VOLUME, Q_IN + hq) - evaluate(P_VOLUME, Q_IN - hq)) / (2 * hq)
    assert lin.A[0, 0] == pytest.approx(by_p[0], rel=1e-6, abs=0)
    assert lin.B[0, 0] == pytest.approx(by_q[0], rel=1e-6, abs=0)
    assert np.allclose(lin.C[:, 0], by_p[1:], rtol=1e-6, atol=0)
    assert np.allclose(lin.D[:, 0], by_q[1:], rtol=1e-6, atol=0)


# ------------------------------------------------------- d. a check valve near dp = 0
RATED_FLOW, OVERRIDE, CRACKING, WIDTH = 280e-3 / 60, 0.05e6, 0.03e6, 1e4  # CheckValve defaults


@pytest.mark.parametrize("dp", [-0.01e6, -0.1e6, -1e6, 0.01e6, 0.03e6, 0.1e6])
def test_d_check_valve_flow_follows_the_pressure_drop(dp):
    s = System("check_valve")
    s.add(lib.PressureSource("inlet", pressure=10e6 + dp))
    s.add(lib.PressureSource("outlet", pressure=10e6))
    s.add(lib.CheckValve("valve"))
    s.connect(s.inlet.port, s.valve.port_a)
    s.connect(s.valve.port_b, s.outlet.port)
    res = simulate(compile(s), t=[0.0, 1.0])
    # The valve's law (ReliefValve's docstring): q = rated_flow / override
    # * w log(1 + exp((dp - cracking) / w)) * dp / sqrt(dp^2 + (w / 10)^2).
    ramp = WIDTH * math.log1p(math.exp((dp - CRACKING) / WIDTH))
    q = RATED_FLOW / OVERRIDE * ramp * dp / math.sqrt(dp * dp + (WIDTH / 10) ** 2)
    assert res["valve.q"][0] == pytest.approx(q, rel=1e-9, abs=0)
    assert math.copysign(1.0, res["valve.q"][0]) == math.copysign(1.0, dp)  # never uphill
    assert res["valve.loss_power"][0] == pytest.approx(q * dp, rel=1e-9, abs=0)
    assert res["valve.loss_power"][0] > 0


# ------------------------------------------------ e. an FMU's derivatives by value reference
@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_e_fmu_derivatives_by_value_reference_equal_get_derivatives(tmp_path, fmi_version):
    fmpy = pytest.importorskip("fmpy")
    from fmpy.fmi2 import FMU2Model
    from fmpy.fmi3 import FMU3Model

    from hydrocomp.fmu import export_fmu

    model = compile(_reversed_shaft(ReversingGear("rev")))
    path = export_fmu(model, tmp_path / "shaft.fmu", fmi_version, "me")
    md = fmpy.read_model_description(str(path))
    derivatives = [d.variable for d in md.derivatives]
    assert [d.derivative.name for d in derivatives] == ["i1.w"]
    vrs = [d.valueReference for d in derivatives]
    unzipped = fmpy.extract(str(path), str(tmp_path / "unzipped"))
    fmi3 = fmi_version == "3.0"
    fmu = (FMU3Model if fmi3 else FMU2Model)(
        guid=md.guid, unzipDirectory=unzipped,
        modelIdentifier=md.modelExchange.modelIdentifier, instanceName="shaft")
    fmu.instantiate()
    if fmi3:
        fmu.enterInitializationMode(startTime=0.0)
    else:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.updateDiscreteStates() if fmi3 else fmu.newDiscreteStates()
    fmu.enterContinuousTimeMode()
    get_real = fmu.getFloat64 if fmi3 else fmu.getReal
    get_derivatives = fmu.getContinuousStateDerivatives if fmi3 else fmu.getDerivatives
    try:
        for w in (W0, -7.5, 25.0):
            fmu.setContinuousStates((ctypes.c_double * 1)(w), 1)
            # By value reference first (a stale cache would answer from the last state),
            # then through the derivative call.
            by_reference = list(get_real(vrs))
            expected = (LOAD - DAMPING * w) / (J1 + J2)  # from (a): (J1 + J2) w' = ...
            assert by_reference == pytest.approx([expected], rel=1e-12, abs=0)
            dx = (ctypes.c_double * 1)()
            get_derivatives(dx, 1)
            assert list(dx) == by_reference
    finally:
        fmu.terminate()
        fmu.freeInstance()
