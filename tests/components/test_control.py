"""Controllers against their closed-form responses."""

from __future__ import annotations

import numpy as np
import pytest

from hydrocomp import ParameterError, System, TimeTable, simulate
from hydrocomp.components.control import PID, FirstOrder, Saturation, StateSpaceController


def alone(block) -> System:
    s = System("loop")
    s.add(block)
    return s


def test_pi_response_to_constant_error_is_a_ramp():
    s = alone(PID("pid", k=0.4, Ti=2.0))
    res = simulate(s, 3.0, dt=0.1, inputs={"pid.setpoint": 1.5, "pid.measurement": 0.5},
                   rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(res["pid.y"], 0.4 * (1.0 + res.t / 2.0), rtol=1e-8)


def test_filtered_derivative_of_a_ramp():
    k, Td, Nd, slope = 2.0, 0.5, 8.0, 3.0
    s = alone(PID("pid", k=k, Ti=1e9, Td=Td, Nd=Nd))
    res = simulate(s, 1.0, dt=0.01, inputs={"pid.setpoint": TimeTable([0, 1], [0, slope]),
                                            "pid.measurement": 0.0}, rtol=1e-10, atol=1e-12)
    e = slope * res.t
    derivative = k * Td * slope * (1.0 - np.exp(-res.t * Nd / Td))
    np.testing.assert_allclose(res["pid.y"], k * e + derivative, rtol=1e-6, atol=1e-9)


def test_back_calculation_holds_the_integral_at_saturation():
    k, Ti, Tt, e, y_max = 1.0, 0.5, 0.2, 2.0, 1.0
    s = alone(PID("pid", k=k, Ti=Ti, Tt=Tt, y_min=0.0, y_max=y_max))
    res = simulate(s, 5.0, dt=0.05, inputs={"pid.setpoint": e, "pid.measurement": 0.0},
                   rtol=1e-10, atol=1e-12)
    # Steady state of dI/dt = e/Ti + (y - v)/(k Tt): the excess v - y settles at k Tt e / Ti.
    assert res.final("pid.y") == pytest.approx(y_max)
    assert res.final("pid.unlimited") == pytest.approx(y_max + k * Tt * e / Ti, rel=1e-6)
    # Without effective anti-windup (huge Tt) the integral keeps growing.
    res_wind = simulate(s, 5.0, dt=0.05, inputs={"pid.setpoint": e, "pid.measurement": 0.0},
                        parameters={"pid.Tt": 1e9}, rtol=1e-10, atol=1e-12)
    assert res_wind.final("pid.I") == pytest.approx(e * 5.0 / Ti, rel=1e-6)


def test_parallel_gains_convert_to_ideal_form():
    pid = PID.from_parallel("pid", kp=2.0, ki=4.0, kd=0.5)
    assert pid.parameter_value("Ti") == pytest.approx(0.5)
    assert pid.parameter_value("Td") == pytest.approx(0.25)
    with pytest.raises(ParameterError, match="kp = -1"):
        PID.from_parallel("bad", kp=-1.0, ki=1.0)


# The defaults the PID docstring states: k = 1, Ti = 1 s, Td = 0, Nd = 10, Tt = 1 s, no
# limits. Each test below leaves all but one or two of them at their default and checks the
# closed form of the docstring's equations with those values.
def test_pid_defaults_make_a_pi_controller_with_unit_gain_and_integral_time():
    e = 0.5
    res = simulate(alone(PID("pid")), 3.0, dt=0.1,
                   inputs={"pid.setpoint": 1.5, "pid.measurement": 1.5 - e},
                   rtol=1e-10, atol=1e-12)
    # y = k (e + e t / Ti) with k = 1, Ti = 1 s; Td = 0 leaves no derivative kick at t = 0.
    np.testing.assert_allclose(res["pid.y"], e * (1.0 + res.t), rtol=1e-8)


def test_pid_default_derivative_filter_ratio():
    Td, slope = 0.5, 3.0
    res = simulate(alone(PID("pid", Td=Td)), 1.0, dt=0.01,
                   inputs={"pid.setpoint": TimeTable([0, 1], [0, slope]),
                           "pid.measurement": 0.0}, rtol=1e-10, atol=1e-12)
    # e = slope t: P = e, I = slope t^2 / (2 Ti), D = Td slope (1 - exp(-t Nd / Td)), Nd = 10.
    expected = (slope * res.t + slope * res.t**2 / 2.0
                + Td * slope * (1.0 - np.exp(-res.t * 10.0 / Td)))
    np.testing.assert_allclose(res["pid.y"], expected, rtol=1e-6, atol=1e-9)


def test_pid_default_tracking_time_of_the_anti_windup():
    e, y_max = 2.0, 1.0
    res = simulate(alone(PID("pid", y_min=0.0, y_max=y_max)), 6.0, dt=0.1,
                   inputs={"pid.setpoint": e, "pid.measurement": 0.0},
                   rtol=1e-10, atol=1e-12)
    # Saturated from t = 0 (v(0) = k e = 2 > 1): dI/dt = e/Ti + (y_max - k (e + I))/(k Tt)
    # = 1 - I with k = Ti = Tt = 1, so I = 1 - exp(-t) and v = k (e + I) = 3 - exp(-t).
    assert np.all(res["pid.y"] == pytest.approx(y_max))
    np.testing.assert_allclose(res["pid.unlimited"], 3.0 - np.exp(-res.t), rtol=1e-7)


def test_parallel_gains_without_kd_make_a_pi_controller():
    kp, ki, e = 2.0, 4.0, 0.5
    pid = PID.from_parallel("pid", kp=kp, ki=ki)
    assert pid.parameter_value("Td") == 0.0
    res = simulate(alone(pid), 2.0, dt=0.05,
                   inputs={"pid.setpoint": e, "pid.measurement": 0.0},
                   rtol=1e-10, atol=1e-12)
    # u = kp e + ki int(e) = kp e + ki e t: no derivative kick from the step of e at t = 0.
    np.testing.assert_allclose(res["pid.y"], kp * e + ki * e * res.t, rtol=1e-8)


def test_limits_must_be_ordered():
    with pytest.raises(ParameterError, match=r"Saturation 'sat'.*y_min = 2"):
        Saturation("sat", y_min=2.0, y_max=1.0)


def test_state_space_controller_first_order_lag():
    a = 3.0
    s = alone(StateSpaceController("ctrl", A=[[-a]], B=[[1.0]], C=[[a]], D=0.0))
    res = simulate(s, 2.0, dt=0.05, inputs={"ctrl.setpoint": 1.0, "ctrl.measurement": 0.0},
                   rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(res["ctrl.y"], 1.0 - np.exp(-a * res.t), atol=1e-8)


def test_state_space_anti_windup_settles_the_integral_at_the_limit():
    # An integrating controller dx/dt = e, y = k x, limited to 1, with a constant error 2.
    k, e, y_max, L = 0.5, 2.0, 1.0, 4.0
    s = alone(StateSpaceController("ctrl", A=[[0.0]], B=[[1.0]], C=[[k]], anti_windup=[L],
                                   y_min=0.0, y_max=y_max))
    res = simulate(s, 10.0, dt=0.5, inputs={"ctrl.setpoint": e, "ctrl.measurement": 0.0},
                   rtol=1e-10, atol=1e-12)
    # Steady state of dx/dt = e + L (y - v): the excess v - y settles at e / L.
    assert res.final("ctrl.y") == pytest.approx(y_max)
    assert k * res.final("ctrl.x0") == pytest.approx(y_max + e / L, rel=1e-6)
    # Without it the state integrates the error for ever.
    plain = alone(StateSpaceController("ctrl", A=[[0.0]], B=[[1.0]], C=[[k]],
                                       y_min=0.0, y_max=y_max))
    wound = simulate(plain, 10.0, dt=0.5, inputs={"ctrl.setpoint": e,
                                                  "ctrl.measurement": 0.0})
    assert wound.final("ctrl.x0") == pytest.approx(e * 10.0, rel=1e-6)


def test_first_order_lag_step_response_with_its_defaults():
    # FirstOrder's docstring: T dy/dt = k u - y, defaults T = 0.1 s, k = 1, y(0) = 0; a unit
    # step gives y = k (1 - exp(-t/T)).
    res = simulate(alone(FirstOrder("lag")), 0.5, dt=0.01, inputs={"lag.u": 1.0},
                   rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(res["lag.y"], 1.0 - np.exp(-res.t / 0.1), atol=1e-8)
