"""NS, NP, RS, RP: the closed forms against the lower LFT of the generalized plant."""

from __future__ import annotations

import numpy as np
import pytest

from hydrocomp.design.robust.analysis import closed_form_measures, lft_measures, mu_upper_bound
from hydrocomp.design.robust.synthesis import (
    ANALYSIS_SPEC,
    MAX_SWASH_COMMAND_DEG,
    generalized_plant,
)

CASES = ["velocity_multiplicative", "velocity_additive", "position_multiplicative",
         "position_additive"]


def _response(sys, omega: np.ndarray) -> np.ndarray:
    """C (j w I - A)^-1 B + D of a SISO system, straight from its state-space matrices (a
    route independent of python-control's feedback and frequency-response code)."""
    import control as ct

    A, B, C, D = (np.asarray(m, dtype=complex) for m in ct.ssdata(ct.ss(sys)))
    eye = np.eye(A.shape[0])
    return np.array([(C @ np.linalg.solve(1j * w * eye - A, B) + D)[0, 0] if A.size
                     else D[0, 0] for w in omega])


@pytest.mark.parametrize("name", CASES)
def test_reported_peaks_agree_with_the_lft_route_and_the_loop_by_hand(designs, name):
    """Three routes to NP, RS and RP: the design's reported measures, the lower LFT of the
    generalized plant (mu of N22, N11, N) and the loop closed by hand from the frequency
    responses, S = 1/(1 + G K), T = G K S, with NP = |w_P S|, RS = |w_I T| (multiplicative)
    or |w_A K S| (additive), RP = NP + RS (Skogestad and Postlethwaite's SISO conditions,
    docs/robust.md)."""
    d = designs[name]
    omega = d.measures.omega
    P = generalized_plant(d.design_plant, d.bound.weight, ANALYSIS_SPEC.weight(),
                          d.uncertainty, control_weight=None)
    lft = lft_measures(P, d.controller, omega)
    G, K = _response(d.design_plant, omega), _response(d.controller, omega)
    S = 1 / (1 + G * K)
    wp = np.abs(_response(ANALYSIS_SPEC.weight(), omega))
    wd = np.abs(_response(d.bound.weight, omega))
    by_hand = {"nominal_performance": wp * np.abs(S)}
    by_hand["robust_stability"] = wd * np.abs(G * K * S if d.uncertainty == "multiplicative"
                                              else K * S)
    by_hand["robust_performance"] = (by_hand["nominal_performance"]
                                     + by_hand["robust_stability"])
    for field, curve in by_hand.items():
        np.testing.assert_allclose(getattr(d.measures, field), curve, rtol=1e-8, atol=1e-12)
        np.testing.assert_allclose(getattr(lft, field), curve, atol=1e-6)
    reported, check = d.measures.peaks(), lft.peaks()
    for key in ("NP", "RS", "RP"):
        assert abs(reported[key] - check[key]) < 1e-6


@pytest.mark.parametrize("name", CASES)
def test_with_the_control_weight_too(designs, name):
    d = designs[name]
    omega = d.measures.omega[::10]
    P = generalized_plant(d.design_plant, d.bound.weight, ANALYSIS_SPEC.weight(),
                          d.uncertainty, control_weight=1 / MAX_SWASH_COMMAND_DEG)
    lft = lft_measures(P, d.controller, omega)
    closed = closed_form_measures(d.design_plant, d.controller, ANALYSIS_SPEC.weight(),
                                  d.bound.weight, d.uncertainty, omega,
                                  control_weight=1 / MAX_SWASH_COMMAND_DEG)
    np.testing.assert_allclose(lft.robust_performance, closed.robust_performance, atol=1e-6)
    np.testing.assert_allclose(lft.nominal_performance, closed.nominal_performance, atol=1e-6)


def test_mu_bound_of_known_matrices():
    a = np.array([0.3 + 0.1j, -0.7])
    b = np.array([2.0, 1.0 - 1.0j])
    N = np.outer(a, b)  # rank one: mu = sum |a_i b_i|
    assert mu_upper_bound(N) == pytest.approx(np.sum(np.abs(a * b)), rel=1e-9)
    D = np.diag([0.4, 0.9j])
    assert mu_upper_bound(D) == pytest.approx(0.9, rel=1e-9)


def test_robust_stability_is_borne_out_by_the_plant_set(designs):
    """Where RS < 1 the perturbed plants lie inside the uncertainty disc: every loop is
    stable, and each plant's weighted sensitivity obeys the bound the structure implies,
    |w_P S_p| <= |w_P S| / (1 - RS) at every frequency."""
    import control as ct

    from hydrocomp.design.robust.analysis import loop_responses, perturbed_stability

    checked = 0
    for d in designs.values():
        m = d.measures
        if np.max(m.robust_stability) >= 1:
            continue
        checked += 1
        assert perturbed_stability(d.plants.plants, d.controller)["n_stable"] == 81
        bound = m.nominal_performance / (1 - m.robust_stability)
        wp = np.abs(np.asarray(ct.frequency_response(ANALYSIS_SPEC.weight(),
                                                     m.omega).complex).ravel())
        for g in d.plants.plants[::4]:
            sp = np.abs(loop_responses(g, d.controller, m.omega)["S"])
            assert np.all(wp * sp <= bound * (1 + 1e-9))
    assert checked >= 2
