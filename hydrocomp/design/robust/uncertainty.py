"""Uncertainty of a set of perturbed linear plants and the weights bounding it (thesis
section 4.2, eqs 4.1-4.4).

Error magnitudes over a frequency grid (rad/s)::

    l_I(w) = max_p |G_p(jw) - G(jw)| / |G(jw)|      multiplicative (relative) error, eq 4.1
    l_A(w) = max_p |G_p(jw) - G(jw)|                additive (absolute) error, eq 4.3

and `fit_magnitude_bound` finds a stable, minimum-phase third-order w(s) with
``|w(jw)| >= l(w)`` at every grid frequency (eqs 4.2, 4.4), the role of MATLAB's fitmag.
The plant set of the swing drive is built in `hydrocomp.library.swing_plants`.
"""
from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.optimize import minimize

from . import require_control

if TYPE_CHECKING:
    import control


#: Default frequency grid [rad/s] of the error magnitudes and the analysis (thesis Figs
#: 17-20 and 29-31 span 1e-2 to 1e5 rad/s).
DEFAULT_FREQUENCIES = np.logspace(-2, 5, 561)


# ---------------------------------------------------------------------- plant families
@dataclass
class PlantSet:
    """Perturbed plants and the nominal plant of one control objective.

    Attributes:
        objective: "velocity" or "position".
        motor: "fixed" or "variable".
        points: operating points, one per plant (objects with `as_dict()`).
        states: the steady state of each point.
        plants: the linearized plants (python-control StateSpace), in the order of `points`.
        nominal_index: which of them is the nominal plant.
        nominal_rule: how the nominal was chosen.
        output_unit: unit of the plants' output (see `OUTPUT_UNITS`).
        pump_max_swash_angle: pump swash angle at full displacement [rad] (the plants'
            input is this angle in degrees).
    """

    objective: str
    motor: str
    points: list[Any]
    states: list[Any]
    plants: list[Any]
    nominal_index: int
    nominal_rule: str
    output_unit: str = "rad/s"
    pump_max_swash_angle: float = math.radians(17.0)

    @property
    def nominal(self) -> control.StateSpace:
        return self.plants[self.nominal_index]

    @property
    def nominal_point(self) -> Any:
        return self.points[self.nominal_index]

    def responses(self, omega: np.ndarray) -> np.ndarray:
        """Frequency responses G_p(j w), one row per plant."""
        return np.array([frequency_response(g, omega) for g in self.plants])


def frequency_response(sys: Any, omega: np.ndarray) -> np.ndarray:
    """SISO frequency response at `omega` [rad/s] as a complex vector."""
    ct = require_control()
    return np.asarray(ct.frequency_response(sys, omega).complex).reshape(-1)


def shift_integrators(sys: Any, shift: float = 1e-3, tol: float = 1e-9) -> control.StateSpace:
    """Replace each factor 1/s of `sys` by 1/(s + `shift`) [rad/s]: ``G(s) s/(s + shift)``
    per pole at the origin, the cancelling pole and zero at s = 0 then removed by
    `control.minreal` (the thesis: "a constant of 0.001 was added to the nominal plant"
    (sec 4.4) for position control, whose integrator otherwise puts a pole on the jw-axis of the
    generalized plant). Above the shift the response is unchanged to within shift/w.

    Raises:
        ValueError: if the cancellation does not leave a realization of the same order.
    """
    ct = require_control()
    poles = np.asarray(sys.poles())
    scale = max(1.0, float(np.max(np.abs(poles)))) if poles.size else 1.0
    n_integrators = int(np.sum(np.abs(poles) < tol * scale))
    out = ct.ss(sys)
    for _ in range(n_integrators):
        out = ct.minreal(ct.series(ct.ss(ct.tf([1.0, 0.0], [1.0, shift])), out), tol=tol,
                         verbose=False)
    if out.nstates != sys.nstates:
        raise ValueError(f"shifting {n_integrators} integrator(s) changed the order from "
                         f"{sys.nstates} to {out.nstates}")
    return out


# ------------------------------------------------------------------- error magnitudes
def _errors(plants: PlantSet, omega: np.ndarray,
            nominal: Any | None) -> tuple[np.ndarray, np.ndarray]:
    resp = plants.responses(omega)
    ref = resp[plants.nominal_index] if nominal is None else frequency_response(nominal, omega)
    return np.max(np.abs(resp - ref), axis=0), ref


def multiplicative_error(plants: PlantSet, omega: np.ndarray,
                         nominal: Any | None = None) -> np.ndarray:
    """l_I(w) = max_p |G_p(jw) - G(jw)| / |G(jw)| (eq 4.1) on `omega` [rad/s]; G is the
    set's nominal plant unless `nominal` is given (the position plant with its integrator
    shifted, so that the weight covers the true plants around the plant actually used)."""
    error, ref = _errors(plants, omega, nominal)
    return error / np.abs(ref)


def additive_error(plants: PlantSet, omega: np.ndarray,
                   nominal: Any | None = None) -> np.ndarray:
    """l_A(w) = max_p |G_p(jw) - G(jw)| (eq 4.3) on `omega` [rad/s], in the plant's units
    (rad/s or rad per degree of pump swash); `nominal` as in `multiplicative_error`."""
    return _errors(plants, omega, nominal)[0]


# ----------------------------------------------------------------------- weight fitting
@dataclass
class MagnitudeBound:
    """A stable minimum-phase weight ``w(s) = k (s^2 + a1 s + a0)(s + b) /
    ((s^2 + c1 s + c0)(s + d))`` fitted above an error magnitude.

    Attributes:
        weight: the weight as a python-control TransferFunction.
        omega: the grid [rad/s]; magnitude: the bounded error magnitude on it.
        margin: min over the grid of |w(jw)| / l(w) (>= 1).
        rms_log_error: RMS of log10 |w| - log10 l over the grid [decades].
        coefficients: k, a1, a0, b, c1, c0, d (all > 0).
    """

    weight: Any
    omega: np.ndarray
    magnitude: np.ndarray
    margin: float
    rms_log_error: float
    coefficients: dict[str, float]

    def weight_magnitude(self, omega: np.ndarray | None = None) -> np.ndarray:
        return np.abs(frequency_response(self.weight, self.omega if omega is None else omega))


def _log_magnitude(theta: np.ndarray, w2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """log|w(jw)| and its gradient with respect to theta = log(k, a1, a0, b, c1, c0, d)."""
    k, a1, a0, b, c1, c0, d = np.exp(theta)
    w = np.sqrt(w2)
    qa = (a0 - w2) ** 2 + (a1 * w) ** 2
    qc = (c0 - w2) ** 2 + (c1 * w) ** 2
    value = (np.log(k) + 0.5 * np.log(qa) + 0.5 * np.log(w2 + b * b)
             - 0.5 * np.log(qc) - 0.5 * np.log(w2 + d * d))
    grad = np.column_stack([
        np.ones_like(w2),
        (a1 * w) ** 2 / qa, a0 * (a0 - w2) / qa, b * b / (w2 + b * b),
        -(c1 * w) ** 2 / qc, -c0 * (c0 - w2) / qc, -d * d / (w2 + d * d)])
    return value, grad


def _starts(omega: np.ndarray, log_l: np.ndarray) -> list[np.ndarray]:
    """Start points: the quadratics' corners of numerator and denominator spread over the
    grid, the first-order factors either at the same corners or at the ends of the grid
    (for data that keep rising or falling at the grid's ends), the gain making the start
    feasible."""
    corners = np.exp(np.linspace(np.log(omega[0]), np.log(omega[-1]), 5)[1:-1])
    starts = []
    for wz, wp in itertools.product(corners, corners):
        for bz, bp in ((wz, wp), (omega[-1], omega[0]), (omega[0], omega[-1])):
            theta = np.log([1.0, 1.4 * wz, wz * wz, bz, 1.4 * wp, wp * wp, bp])
            value, _ = _log_magnitude(theta, omega**2)
            theta[0] += np.max(log_l - value)
            starts.append(theta)
    return starts


def _weight_system(k: float, a1: float, a0: float, b: float, c1: float, c0: float,
                   d: float) -> control.StateSpace:
    """``k (s^2 + a1 s + a0)/(s^2 + c1 s + c0) * (s + b)/(s + d)`` as a state space in
    balanced coordinates (`control.balred` at full order). The sections' own realizations
    can carry entries decades apart (a tiny gain against far zeros), which stalls the
    H-infinity routine's gamma iteration; the balanced one has comparable B and C."""
    ct = require_control()
    quadratic = ct.ss([[0.0, 1.0], [-c0, -c1]], [[0.0], [1.0]], [[a0 - c0, a1 - c1]], [[1.0]])
    first = ct.ss([[-d]], [[1.0]], [[b - d]], [[1.0]])
    sections = ct.series(first, quadratic) * k
    return ct.balred(sections, sections.nstates, method="truncate")


#: Largest number of grid points the optimizer sees; the bound is then enforced on all.
FIT_POINTS = 120


def fit_magnitude_bound(omega: Sequence[float], magnitude: Sequence[float],
                        max_starts: int | None = None) -> MagnitudeBound:
    """A stable minimum-phase third-order weight bounding `magnitude` from above at every
    grid frequency (the role of MATLAB's fitmag for eqs 4.2 and 4.4).

    The weight is parametrized so that all its poles and zeros lie in the open left half
    plane whatever the parameters: ``k (s^2 + a1 s + a0)(s + b) / ((s^2 + c1 s + c0)(s + d))``
    with every coefficient the exponential of a bounded variable (a quadratic with positive
    coefficients is Hurwitz and may have real or complex roots; corner frequencies stay
    within a decade of the grid). SLSQP minimizes the mean squared log-magnitude error
    subject to ``log|w(jw_i)| >= log l(w_i)`` at up to `FIT_POINTS` grid points, from
    several starting corner frequencies; the best fit is refined against every grid point,
    and finally the gain is raised by the largest remaining violation (at most the solver's
    tolerance) so that the bound holds at every grid frequency.

    Args:
        omega: frequency grid [rad/s], increasing.
        magnitude: error magnitude on the grid (> 0).
        max_starts: limit on the starting points (default all 27).
    """
    require_control()
    w = np.asarray(omega, dtype=float)
    mag = np.asarray(magnitude, dtype=float)
    if w.shape != mag.shape or w.ndim != 1:
        raise ValueError("omega and magnitude must be vectors of the same length")
    floor = np.maximum(mag, 1e-12 * np.max(mag))
    lo, hi = np.log(w[0] / 10), np.log(w[-1] * 10)
    bounds = [(-80.0, 80.0), (lo, hi), (2 * lo, 2 * hi), (lo, hi), (lo, hi), (2 * lo, 2 * hi),
              (lo, hi)]

    def solve(theta0: np.ndarray, grid: np.ndarray, target: np.ndarray) -> np.ndarray:
        w2, log_l = grid**2, np.log(target)

        def objective(theta: np.ndarray) -> tuple[float, np.ndarray]:
            value, grad = _log_magnitude(theta, w2)
            r = value - log_l
            return float(np.mean(r * r)), 2.0 * (r @ grad) / r.size

        constraint = {"type": "ineq", "fun": lambda th: _log_magnitude(th, w2)[0] - log_l,
                      "jac": lambda th: _log_magnitude(th, w2)[1]}
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            sol = minimize(objective, theta0, jac=True, method="SLSQP", bounds=bounds,
                           constraints=[constraint], options={"maxiter": 200, "ftol": 1e-10})
        return _feasible(sol.x, grid, target)

    step = max(1, int(np.ceil(w.size / FIT_POINTS)))
    sub = np.unique(np.r_[np.arange(0, w.size, step), np.argmax(floor), w.size - 1])
    candidates = [solve(theta0, w[sub], floor[sub])
                  for theta0 in _starts(w[sub], np.log(floor[sub]))[:max_starts]]
    best = min((_feasible(th, w, floor) for th in candidates),
               key=lambda th: _mean_square_log(th, w, floor))
    best = solve(best, w, floor)
    best[0] += 1e-6  # strictly above (by 1e-6 relative), against rounding in realizations
    coefficients = np.exp(best)
    value, _ = _log_magnitude(best, w**2)
    log_l = np.log(floor)
    return MagnitudeBound(
        weight=_weight_system(*coefficients), omega=w, magnitude=mag,
        margin=float(np.min(np.exp(value - log_l))),
        rms_log_error=float(np.sqrt(np.mean((value - log_l) ** 2)) / np.log(10.0)),
        coefficients=dict(zip(("k", "a1", "a0", "b", "c1", "c0", "d"),
                              map(float, coefficients))))


def _feasible(theta: np.ndarray, grid: np.ndarray, target: np.ndarray) -> np.ndarray:
    """`theta` with the gain raised so that the weight is on or above `target`."""
    theta = np.array(theta, dtype=float)
    value, _ = _log_magnitude(theta, grid**2)
    theta[0] += max(0.0, float(np.max(np.log(target) - value)))
    return theta


def _mean_square_log(theta: np.ndarray, grid: np.ndarray, target: np.ndarray) -> float:
    value, _ = _log_magnitude(theta, grid**2)
    return float(np.mean((value - np.log(target)) ** 2))


def describe_set(plants: PlantSet) -> Mapping[str, Any]:
    """A JSON-ready description of a plant set."""
    return {"objective": plants.objective, "motor": plants.motor,
            "output_unit": plants.output_unit,
            "n_plants": len(plants.plants), "nominal_rule": plants.nominal_rule,
            "nominal_point": plants.nominal_point.as_dict(),
            "nominal_steady_state": {"pressure_Pa": plants.states[plants.nominal_index].pressure,
                                     "pump_fraction":
                                         plants.states[plants.nominal_index].pump_fraction}}
