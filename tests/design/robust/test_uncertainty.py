"""Perturbed plants and uncertainty weights: steady states, linearization, l_I and l_A, and
the weights bounding them."""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

from hydrocomp.design.robust.uncertainty import (
    DEFAULT_FREQUENCIES,
    additive_error,
    fit_magnitude_bound,
    multiplicative_error,
    shift_integrators,
)
from hydrocomp.library.excavator import swing_plant
from hydrocomp.library.swing_plants import RPM, OperatingRange, linear_plant, steady_state
from hydrocomp.simulate import simulate

CASES = ["velocity_multiplicative", "velocity_additive", "position_multiplicative",
         "position_additive"]


@pytest.fixture(scope="module")
def model():
    return swing_plant("variable").compile()


def test_steady_state_holds_in_simulation(model):
    point = OperatingRange().point(1000.0, 150.0, 60.0, 0.95)
    st = steady_state(model, point)
    res = simulate(model, 5.0, dt=0.5, initial={"hose.p": st.pressure,
                                                  "inertia.w": point.motor_speed},
                   inputs={"pump.swash_fraction": st.pump_fraction,
                           "motor.swash_fraction": 0.95, "load.torque_input": 150.0},
                   parameters={"pump.viscosity": point.viscosity,
                               "motor.viscosity": point.viscosity})
    assert np.max(np.abs(res["inertia.w"] - point.motor_speed)) < 1e-6 * point.motor_speed
    assert np.max(np.abs(res["hose.p"] - st.pressure)) < 1e-6 * st.pressure
    # the torque balance: about T / (x_m D_m) plus the motor's friction
    ideal = 150.0 / (0.95 * 140e-6 / (2 * math.pi))
    assert ideal < st.pressure < 1.2 * ideal


def test_linear_plant_dc_gain_matches_steady_states(model):
    """The DC gain of the linearization (deg of pump swash -> rad/s) against the slope of
    the steady-state speed over the pump swash angle between two nearby steady states."""
    rng = OperatingRange()
    low, high = rng.point(990.0, 100.0, 60.0, 1.0), rng.point(1010.0, 100.0, 60.0, 1.0)
    dx = steady_state(model, high).pump_fraction - steady_state(model, low).pump_fraction
    slope = (high.motor_speed - low.motor_speed) / (dx * 17.0)
    G = linear_plant(model, rng.point(1000.0, 100.0, 60.0, 1.0))
    assert float(np.real(ct.dcgain(G))) == pytest.approx(slope, rel=1e-3)
    assert G.nstates == 2  # the swing angle is not observable from the speed
    P = linear_plant(model, rng.point(1000.0, 100.0, 60.0, 1.0), "position")
    assert np.min(np.abs(P.poles())) < 1e-9  # the swing angle integrates the speed


def test_nominal_is_minimax(designs):
    plants = designs["velocity_multiplicative"].plants
    omega = DEFAULT_FREQUENCIES[::8]
    resp = plants.responses(omega)
    worst = [np.max(np.abs(resp - r) / np.abs(r)) for r in resp]
    assert worst[plants.nominal_index] == pytest.approx(min(worst))
    assert len(plants.plants) == 81
    speeds = {round(p.motor_speed / RPM) for p in plants.points}
    assert speeds == {600, 1000, 1400}


@pytest.mark.parametrize("name", CASES)
def test_weight_bounds_error_at_every_grid_frequency(designs, name):
    d = designs[name]
    omega = d.bound.omega
    # the error magnitude recomputed from the plants' frequency responses
    G = np.array([np.asarray(ct.frequency_response(g, omega).complex).ravel()
                  for g in d.plants.plants])
    G0 = np.asarray(ct.frequency_response(d.design_plant, omega).complex).ravel()
    error = np.max(np.abs(G - G0), axis=0)
    if d.uncertainty == "multiplicative":
        error = error / np.abs(G0)
    np.testing.assert_allclose(error, d.bound.magnitude, rtol=1e-9)
    weight = np.abs(np.asarray(ct.frequency_response(d.bound.weight, omega).complex).ravel())
    assert np.all(weight >= error)
    assert d.bound.margin >= 1.0


@pytest.mark.parametrize("name", CASES)
def test_weight_is_stable_minimum_phase_third_order(designs, name):
    w = designs[name].bound.weight
    assert w.nstates == 3
    assert np.all(np.real(w.poles()) < 0)
    k, a1, a0, b, c1, c0, d = (designs[name].bound.coefficients[c]
                               for c in ("k", "a1", "a0", "b", "c1", "c0", "d"))
    zeros = np.r_[np.roots([1.0, a1, a0]), -b]
    assert np.all(np.real(zeros) < 0)
    assert k > 0
    # the realization has these zeros
    num = k * np.polymul([1.0, a1, a0], [1.0, b])
    den = np.polymul([1.0, c1, c0], [1.0, d])
    s = 1j * np.array([0.1, 3.0, 100.0])
    direct = np.polyval(num, s) / np.polyval(den, s)
    realized = np.asarray(ct.frequency_response(w, s.imag).complex).ravel()
    np.testing.assert_allclose(realized, direct, rtol=1e-6)


def test_fit_recovers_a_known_magnitude():
    omega = np.logspace(-2, 3, 300)
    true = ct.tf([0.5, 2.0, 0.3], [1.0, 0.8, 4.0]) * ct.tf([1.0, 0.5], [1.0, 5.0])
    mag = np.abs(np.asarray(ct.frequency_response(true, omega).complex).ravel())
    bound = fit_magnitude_bound(omega, mag)
    assert np.all(bound.weight_magnitude() >= mag)
    assert bound.rms_log_error < 0.02  # within 5 % on average
    assert np.all(np.real(bound.weight.poles()) < 0)


def test_shift_integrators_replaces_1_over_s_by_1_over_s_plus_shift(model):
    P = linear_plant(model, OperatingRange().point(1000.0, 100.0, 60.0, 1.0), "position")
    shifted = shift_integrators(P, 1e-3)
    before, after = np.sort_complex(P.poles()), np.sort_complex(shifted.poles())
    assert shifted.nstates == P.nstates
    assert np.min(np.abs(after + 1e-3)) < 1e-9
    assert np.max(np.real(after)) < 0
    np.testing.assert_allclose(np.sort_complex(before[np.abs(before) > 1e-9]),
                               np.sort_complex(after[np.abs(after + 1e-3) > 1e-9]), rtol=1e-6)
    w = np.logspace(-2, 4, 13)
    r0 = np.asarray(ct.frequency_response(P, w).complex).ravel()
    r1 = np.asarray(ct.frequency_response(shifted, w).complex).ravel()
    np.testing.assert_allclose(r1, r0 * 1j * w / (1j * w + 1e-3), rtol=1e-7)


def test_errors_of_a_single_plant_are_zero(model):
    from hydrocomp.library.swing_plants import perturbed_plants

    rng = OperatingRange(motor_speeds_rpm=(1000.0,), load_torques=(100.0,),
                         oil_temperatures=(60.0,), motor_fractions=(1.0,))
    plants = perturbed_plants("velocity", operating_range=rng)
    omega = np.logspace(-1, 2, 5)
    assert np.all(multiplicative_error(plants, omega) == 0)
    assert np.all(additive_error(plants, omega) == 0)
