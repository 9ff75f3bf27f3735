"""Nominal stability, nominal performance, robust stability and robust performance (thesis
section 4.5, eqs 4.11-4.15, Figs 29-31).

The uncertainty block is a complex scalar and the performance block a full block from the
disturbance w to the performance outputs z. N = lft(P, K) is then rank one,
``N = c r^T`` with ``r = [G, 1]`` (multiplicative) or ``[1, 1]`` (additive), and the
structured singular values have closed forms (Skogestad and Postlethwaite, section 7.6 and
8.10):

    NP:  ||N22|| = |w_P S|                               (with w_u: sqrt(|w_P S|^2 + |w_u K S|^2))
    RS:  mu(N11) = |w_I T|  (multiplicative),  |w_A K S|  (additive)
    RP:  mu(N)   = RS + NP

`closed_form_measures` evaluates these from the frequency responses of S = 1/(1 + G K),
T = 1 - S and K S. `lft_measures` computes the same quantities a second way, without the
closed forms: the frequency response of the generalized plant P and of K, the lower LFT
``N = P11 + P12 K (1 - P22 K)^-1 P21`` at each frequency, and mu of N with respect to
``diag(delta, Delta_P)`` as the D-scaled upper bound ``min_d sigma(D N D^-1)``, which equals
mu for two full blocks.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.optimize import minimize_scalar

from . import require_control
from .uncertainty import frequency_response

if TYPE_CHECKING:
    import control


@dataclass
class Measures:
    """NP, RS and RP over frequency [1], and their peaks.

    Attributes:
        omega: frequency grid [rad/s].
        nominal_performance, robust_stability, robust_performance: curves on the grid.
    """

    omega: np.ndarray
    nominal_performance: np.ndarray
    robust_stability: np.ndarray
    robust_performance: np.ndarray

    def peaks(self) -> dict[str, float]:
        """Peak of each curve over the grid and the frequency [rad/s] where it occurs."""
        out: dict[str, float] = {}
        for key, curve in (("NP", self.nominal_performance), ("RS", self.robust_stability),
                           ("RP", self.robust_performance)):
            k = int(np.argmax(curve))
            out[key] = float(curve[k])
            out[f"{key}_frequency_rad_s"] = float(self.omega[k])
        return out


def loop_responses(plant: Any, controller: Any, omega: np.ndarray) -> dict[str, np.ndarray]:
    """S, T and K S of the negative-feedback loop of `plant` and `controller` on `omega`,
    from `control.feedback` and `control.frequency_response`."""
    ct = require_control()
    loop = ct.series(controller, plant)
    S = ct.feedback(ct.ss([], [], [], [[1.0]]), loop)
    T = ct.feedback(loop, 1)
    KS = ct.feedback(controller, plant)
    return {"S": frequency_response(S, omega), "T": frequency_response(T, omega),
            "KS": frequency_response(KS, omega)}


def closed_form_measures(plant: Any, controller: Any, performance_weight: Any,
                         uncertainty_weight: Any, uncertainty: str, omega: np.ndarray,
                         control_weight: float | None = None) -> Measures:
    """NP, RS, RP from the closed forms of the module docstring."""
    loop = loop_responses(plant, controller, omega)
    wp = np.abs(frequency_response(performance_weight, omega))
    wd = np.abs(frequency_response(uncertainty_weight, omega))
    perf = wp * np.abs(loop["S"])
    if control_weight is not None:
        perf = np.hypot(perf, control_weight * np.abs(loop["KS"]))
    if uncertainty == "multiplicative":
        rs = wd * np.abs(loop["T"])
    elif uncertainty == "additive":
        rs = wd * np.abs(loop["KS"])
    else:
        raise ValueError(f"unknown uncertainty {uncertainty!r}")
    return Measures(np.asarray(omega, dtype=float), perf, rs, rs + perf)


def lower_lft_response(P: Any, controller: Any, omega: np.ndarray) -> np.ndarray:
    """N(jw) = P11 + P12 K (I - P22 K)^-1 P21 at each frequency, from the frequency
    responses of P (last input and output are u and v) and K. Shape (n_z, n_w, n_freq)."""
    ct = require_control()
    Pr = np.asarray(ct.frequency_response(P, omega).complex)  # (outputs, inputs, freq)
    Kr = frequency_response(controller, omega)
    P11, P12 = Pr[:-1, :-1, :], Pr[:-1, -1:, :]
    P21, P22 = Pr[-1:, :-1, :], Pr[-1, -1, :]
    gain = Kr / (1.0 - P22 * Kr)  # K (1 - P22 K)^-1, scalar loop
    return P11 + P12 * gain[None, None, :] * P21


def mu_upper_bound(N: np.ndarray, n_delta: int = 1) -> float:
    """min over d > 0 of sigma_max(D N D^-1), D = diag(d I, I) on the uncertainty rows and
    columns (`n_delta` of each) and identity on the performance ones: mu of N for a
    complex uncertainty block and a full performance block (exact for two blocks)."""
    rows, cols = N.shape

    def scaled(log_d: float) -> float:
        dl = np.r_[np.full(n_delta, np.exp(log_d)), np.ones(rows - n_delta)]
        dr = np.r_[np.full(n_delta, np.exp(-log_d)), np.ones(cols - n_delta)]
        return float(np.linalg.norm(dl[:, None] * N * dr[None, :], 2))

    sol = minimize_scalar(scaled, bounds=(-40.0, 40.0), method="bounded",
                          options={"xatol": 1e-12, "maxiter": 500})
    return min(float(sol.fun), scaled(-40.0), scaled(40.0))


def lft_measures(P: Any, controller: Any, omega: np.ndarray) -> Measures:
    """NP = sigma(N22), RS = |N11|, RP = mu(N) from the lower LFT of the generalized plant
    (first input and output: the uncertainty channel) and the controller."""
    N = lower_lft_response(P, controller, omega)
    np_curve = np.array([np.linalg.norm(N[1:, 1:, k], 2) for k in range(len(omega))])
    rs_curve = np.abs(N[0, 0, :])
    rp_curve = np.array([mu_upper_bound(N[:, :, k]) for k in range(len(omega))])
    return Measures(np.asarray(omega, dtype=float), np_curve, rs_curve, rp_curve)


def closed_loop(P: Any, controller: Any) -> control.StateSpace:
    """lft(P, K) as a state space (the interconnection N, with the weights' states)."""
    require_control()
    return P.lft(controller)


def closed_loop_poles(plant: Any, controller: Any) -> np.ndarray:
    """Poles of the negative-feedback loop of `plant` and `controller` in state space (all
    states of both, so that hidden unstable modes would show)."""
    ct = require_control()
    loop = ct.feedback(ct.series(controller, plant), 1)
    return np.asarray(loop.poles())


def is_stable(poles: np.ndarray, margin: float = 0.0) -> bool:
    """All poles with real part below -`margin` [rad/s]."""
    return bool(np.all(np.real(poles) < -margin))


def perturbed_stability(plants: list[Any], controller: Any) -> dict[str, Any]:
    """The controller with every perturbed plant: how many loops are stable, and the
    largest real part of a closed-loop pole [rad/s]."""
    worst = -np.inf
    stable = 0
    for g in plants:
        poles = closed_loop_poles(g, controller)
        worst = max(worst, float(np.max(np.real(poles))))
        stable += is_stable(poles)
    return {"n_plants": len(plants), "n_stable": stable, "max_pole_real_part": worst}


def perturbed_performance(plants: list[Any], controller: Any, performance_weight: Any,
                          omega: np.ndarray) -> float:
    """max over the plant set and the grid of |w_P S_p|: the performance actually reached
    by the perturbed plants (bounded above by the RP measure)."""
    wp = np.abs(frequency_response(performance_weight, omega))
    return float(max(np.max(wp * np.abs(loop_responses(g, controller, omega)["S"]))
                     for g in plants))
