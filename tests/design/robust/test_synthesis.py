"""Weights, generalized plants, synthesis and reduction."""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

from hydrocomp.design.robust.analysis import closed_loop_poles, is_stable
from hydrocomp.design.robust.synthesis import (
    ANALYSIS_SPEC,
    DESIGN_SPEC,
    REDUCTION_CUTOFF,
    generalized_plant,
    reduce_controller,
)

CASES = ["velocity_multiplicative", "velocity_additive", "position_multiplicative",
         "position_additive"]


def _resp(sys, w):
    return np.asarray(ct.frequency_response(sys, w).complex)


def test_performance_weights_of_table5():
    for spec, (fb, M, A) in ((DESIGN_SPEC, (3.0, 2.0, 0.01)), (ANALYSIS_SPEC, (1.0, 3.0, 0.1))):
        assert spec.bandwidth == pytest.approx(2 * math.pi * fb)
        wp = spec.weight()
        assert abs(_resp(wp, [1e-8]).ravel()[0]) == pytest.approx(1 / A, rel=1e-6)
        assert abs(_resp(wp, [1e9]).ravel()[0]) == pytest.approx(1 / M, rel=1e-6)


@pytest.mark.parametrize("uncertainty", ["multiplicative", "additive"])
def test_generalized_plant_blocks(uncertainty):
    G = ct.tf([12.0], [0.1, 0.6, 1.0])
    wd = ct.tf([0.3, 0.1], [1.0, 1.0])
    wp = DESIGN_SPEC.weight()
    P = generalized_plant(G, wd, wp, uncertainty, control_weight=1 / 12)
    w = np.array([0.05, 2.0, 40.0])
    R = _resp(P, w)  # outputs y_delta, z1, z2, v; inputs u_delta, w, u
    g, d, p = (_resp(s, w).ravel() for s in (G, wd, wp))
    zero = np.zeros_like(g)
    if uncertainty == "multiplicative":
        expected = [[zero, zero, d], [p * g, p, p * g], [zero, zero, zero + 1 / 12],
                    [-g, -1 + zero, -g]]
    else:
        expected = [[zero, zero, d], [p, p, p * g], [zero, zero, zero + 1 / 12],
                    [-1 + zero, -1 + zero, -g]]
    np.testing.assert_allclose(R, np.array(expected), atol=1e-9, rtol=1e-9)


@pytest.mark.parametrize("name", CASES)
def test_controller_stabilizes_the_nominal_plant(designs, name):
    d = designs[name]
    for K in (d.controller, d.synthesis.controller):
        assert is_stable(closed_loop_poles(d.design_plant, K))
        assert is_stable(closed_loop_poles(d.plants.nominal, K))  # unshifted, too
    # lft(P, K) has no unstable pole either (the weights' states included)
    P = generalized_plant(d.design_plant, d.bound.weight, ANALYSIS_SPEC.weight(),
                          d.uncertainty)
    assert np.all(np.real(P.lft(d.controller).poles()) < 0)


@pytest.mark.parametrize("name", CASES)
def test_reduction_removes_only_fast_poles_and_keeps_the_dc_gain(designs, name):
    red = designs[name].reduction
    assert red.orders[1] < red.orders[0]
    assert np.all(np.abs(red.removed_poles) > REDUCTION_CUTOFF)
    assert np.all(np.abs(red.controller.poles()) < REDUCTION_CUTOFF)
    assert ct.dcgain(red.controller) == pytest.approx(ct.dcgain(red.original), rel=1e-6)
    # below the removed poles the responses differ by about (w/|p|) times the controller's
    # gain (first order in w: the DC gains are equal)
    w = np.logspace(-2, 2, 50)
    full, reduced = _resp(red.original, w).ravel(), _resp(red.controller, w).ravel()
    scale = np.max(np.abs(_resp(red.original, np.logspace(-2, 8, 200))))
    allowed = 10 * w / np.min(np.abs(red.removed_poles)) * scale
    assert np.all(np.abs(reduced - full) <= allowed)


@pytest.mark.parametrize("name", CASES)
def test_achieved_norm_is_the_norm_of_the_closed_loop(designs, name):
    """The closed loop's peak singular value on a grid against the reported norm. The
    full-order controller's pole far beyond the others (1e5-1e10 rad/s) limits the
    accuracy of its closed-loop responses to about 1e-3."""
    syn = designs[name].synthesis
    loop = syn.plant.lft(syn.controller)

    def peak_on(w: np.ndarray) -> tuple[float, float]:
        N = _resp(loop, w)
        values = [np.linalg.norm(N[:, :, k], 2) for k in range(w.size)]
        k = int(np.argmax(values))
        return values[k], w[k]

    # The peak may sit near DC (the shifted position integrator, 1/(s + 0.001)) or be sharp:
    # search a wide grid, then refine around its maximum.
    _, w_peak = peak_on(np.logspace(-5, 8, 800))
    peak, _ = peak_on(np.logspace(np.log10(w_peak) - 0.05, np.log10(w_peak) + 0.05, 2001))
    assert peak == pytest.approx(syn.achieved_norm, rel=2e-3)
    assert syn.achieved_norm >= syn.gamma * (1 - 1e-3)


def test_reduce_controller_on_a_known_system():
    K = ct.tf([1.0, 2.0], [1.0, 0.5]) * ct.tf([5000.0], [1.0, 5000.0])
    red = reduce_controller(ct.ss(K), cutoff=1000.0)
    assert red.orders == (2, 1)
    np.testing.assert_allclose(np.abs(red.removed_poles), [5000.0], rtol=1e-9)
    assert ct.dcgain(red.controller) == pytest.approx(4.0)
