"""The optimal motor displacement by IPOPT (thesis section 3, Table 3): one nonlinear
program per operating point on the steady circuit of `hydrocomp.design.transmission`.

The problem, its starts and its statuses are described in `hydrocomp.design.transmission`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np

from ..components.efficiency import (
    THESIS_MOTOR_LAW,
    THESIS_PUMP_LAW,
    EfficiencyLaw,
)
from ..components.fluids import MINERAL_OIL_10W
from .lookup import DisplacementTable
from .transmission import (
    POINT_OUTPUTS,
    RAW_EFFICIENCIES,
    THESIS_MAX_PRESSURE,
    THESIS_PUMP_SPEED,
    THESIS_VISCOSITY,
    OperatingStatus,
    OptimalDisplacement,
    SteadyTransmission,
    map_of,
)


# ------------------------------------------------------------------------- optimization
@dataclass
class SolveStatistics:
    """Timing of the last batch [s] and counts: operating points, IPOPT starts, and starts
    solved (again) with the efficiency constraints."""

    points: int = 0
    starts: int = 0
    constrained_starts: int = 0
    seconds_seeding: float = 0.0
    seconds_solving: float = 0.0
    seconds_total: float = 0.0


class DisplacementOptimizer:
    """The optimal motor displacement by IPOPT, one NLP built once and reused for every
    operating point (its parameters are r, T, mu and w_p).

    Args:
        transmission: the steady circuit (`SteadyTransmission()` by default).
        min_fraction: lower bound of both swash fractions [1] (1e-3; the law is singular at
            0).
        min_pressure: lower bound of the line pressure [Pa] (10 kPa).
        min_efficiency: lower bound of each machine efficiency [1] (1e-6): "all efficiencies
            positive", and it keeps IPOPT away from where two negative efficiencies multiply
            to a positive product.
        coarse_fractions: motor fractions of the seeding sweep [1] (14, geometric, 1/140 to 1).
        seed_bisection_steps: bisection steps of the seeding sweep (14: P to 6e-4, x_p to
            6e-5, enough to start from).
        boundary_samples: fractions sampled between a coarse maximum and an infeasible
            neighbour, to start a maximum on a feasibility boundary (the pump's flow limit)
            close to it (16).
        max_starts: IPOPT starts per point, from the best local maxima of the coarse sweep.
        feasibility_tolerance: accepted scaled residual of the balances [1].
        screening: solve first without the efficiency constraints and keep an answer that
            satisfies them with room (see `_solve_starts`); the rest is solved with them.
        ipopt_options: extra options for `casadi.nlpsol` (``"ipopt.tol"`` etc.).
    """

    def __init__(self, transmission: SteadyTransmission | None = None, *,
                 min_fraction: float = 1.0e-3, min_pressure: float = 1.0e4,
                 min_efficiency: float = 1.0e-6,
                 coarse_fractions: Sequence[float] | None = None, max_starts: int = 3,
                 seed_bisection_steps: int = 14, boundary_samples: int = 16,
                 feasibility_tolerance: float = 1.0e-8, screening: bool = True,
                 ipopt_options: dict[str, Any] | None = None) -> None:
        self.transmission = transmission if transmission is not None else SteadyTransmission()
        tr = self.transmission
        if not 0 < min_fraction < 1:
            raise ValueError(f"min_fraction = {min_fraction!r} must lie in (0, 1)")
        if not 0 < min_pressure < tr.max_pressure:
            raise ValueError(f"min_pressure = {min_pressure!r} Pa must lie in "
                             f"(0, max_pressure = {tr.max_pressure!r} Pa)")
        self.min_fraction = float(min_fraction)
        self.min_pressure = float(min_pressure)
        self.min_efficiency = float(min_efficiency)
        self.coarse_fractions = np.asarray(
            coarse_fractions if coarse_fractions is not None
            else np.geomspace(1.0 / 140.0, 1.0, 14), dtype=float)
        self.max_starts = int(max_starts)
        self.seed_bisection_steps = int(seed_bisection_steps)
        self.boundary_samples = int(boundary_samples)
        self.feasibility_tolerance = float(feasibility_tolerance)
        self.screening = bool(screening)
        self._screened = 0
        self.statistics = SolveStatistics()
        # Starts come from a sweep and lie close to an optimum: start the barrier small, do
        # not push them far from the bounds, and keep IPOPT's per-iteration work low.
        options = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                   "calc_lam_p": False, "ipopt.tol": 1e-9, "ipopt.bound_relax_factor": 0.0,
                   "ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-10,
                   "ipopt.barrier_tol_factor": 1000.0, "ipopt.min_refinement_steps": 0,
                   "ipopt.warm_start_bound_push": 1e-6, "ipopt.warm_start_bound_frac": 1e-6}
        options.update(ipopt_options or {})
        self._build(options)

    def _build(self, options: dict[str, Any]) -> None:
        tr = self.transmission
        x = ca.SX.sym("w", 3)              # x_m, x_p, P / P_max
        p = ca.SX.sym("p", 4)              # r, T, mu, w_p
        x_m, x_p, P = x[0], x[1], x[2] * tr.max_pressure
        r, T, mu, w_p = p[0], p[1], p[2], p[3]
        out = tr.point(x_m, x_p, P, r, mu, w_p)
        values = dict(zip(POINT_OUTPUTS, out))
        torque_scale = tr.motor_displacement * tr.max_pressure
        flow_scale = tr.pump_displacement * w_p
        balances = ca.vertcat(values["line_inflow"] / flow_scale,
                              (values["motor_torque"] - T) / torque_scale)
        efficiencies = ca.vertcat(*[values[k] for k in RAW_EFFICIENCIES])
        f = -values["efficiency"]
        nlp = {"x": x, "p": p, "f": f, "g": ca.vertcat(balances, efficiencies)}
        self.solver = ca.nlpsol("optimal_displacement", "ipopt", nlp, options)
        # The same NLP without the efficiency constraints, tried first: where its solution
        # has every efficiency above the bound, the constraints are inactive and it solves
        # the full NLP too. (They are never active at an optimum on the Table 3 grid; they
        # matter where IPOPT would otherwise stray.)
        self.screening_solver = ca.nlpsol(
            "optimal_displacement_screening", "ipopt",
            {"x": x, "p": p, "f": f, "g": balances}, options)
        lam = ca.SX.sym("lam_g", 2)
        lam_x = ca.SX.sym("lam_x", 3)
        stationarity = ca.gradient(f, x) + ca.jtimes(balances, x, lam, True) + lam_x
        self._stationarity = ca.Function("stationarity", [x, p, lam, lam_x],
                                         [ca.norm_inf(stationarity)])
        self._lbx = np.array([self.min_fraction, self.min_fraction,
                              self.min_pressure / tr.max_pressure])
        self._ubx = np.ones(3)
        self._lbg = np.r_[0.0, 0.0, np.full(4, self.min_efficiency)]
        self._ubg = np.r_[0.0, 0.0, np.full(4, np.inf)]
        self._check = ca.Function("check", [x, p], [balances, ca.vertcat(*out)])

    # ------------------------------------------------------------------- seeding
    def _seeds(self, r: np.ndarray, T: np.ndarray, mu: np.ndarray, w_p: np.ndarray
               ) -> list[list[np.ndarray]]:
        """Starting points (x_m, x_p, P/P_max) per operating point.

        The best local maxima of the coarse sweep (up to `max_starts`). A maximum next to an
        infeasible fraction (the pump's flow limit, say) is moved close to that boundary when
        the efficiency rises towards it. Where nothing in the coarse sweep is
        feasible, two plain guesses (x_m = 0.25 and 1).
        """
        tr = self.transmission
        xc = self.coarse_fractions
        steps = self.seed_bisection_steps
        st = tr.at_motor_fraction(xc[None, :], r[:, None], T[:, None], mu[:, None],
                                  w_p[:, None], bisection_steps=steps)
        e = st.feasible_efficiency
        padded = np.pad(e, ((0, 0), (1, 1)), constant_values=-np.inf)
        peak = np.isfinite(e) & (e >= padded[:, :-2]) & (e >= padded[:, 2:])
        chosen: list[np.ndarray] = []
        for k in range(r.size):
            idx = np.flatnonzero(peak[k])
            chosen.append(idx[np.argsort(-e[k, idx])][: self.max_starts])

        # Peaks beside an infeasible neighbour: (point, peak index, neighbour index). The
        # interval towards the neighbour is sampled at `boundary_samples` fractions in one
        # evaluation; the last feasible sample is the seed if it is more efficient.
        edges = [(k, j, j + d) for k in range(r.size) for j in chosen[k] for d in (-1, 1)
                 if 0 <= j + d < xc.size and not st.feasible[k, j + d]]
        refined: dict[tuple[int, int], np.ndarray] = {}
        if edges:
            K = np.array([k for k, _, _ in edges])
            lo = xc[[j for _, j, _ in edges]][:, None]
            hi = xc[[n for _, _, n in edges]][:, None]
            t = np.arange(1, self.boundary_samples + 1)[None, :] / (self.boundary_samples + 1)
            x = lo + (hi - lo) * t
            at = tr.at_motor_fraction(x, r[K, None], T[K, None], mu[K, None], w_p[K, None],
                                      bisection_steps=steps)
            for n, (k, j, _) in enumerate(edges):
                run = int(np.cumprod(at.feasible[n]).sum())  # feasible from the peak on
                if run == 0:
                    continue
                last = run - 1
                if at.efficiency[n, last] > e[k, j]:
                    refined[(k, j)] = np.array([x[n, last], at.pump_fraction[n, last],
                                                at.pressure[n, last] / tr.max_pressure])

        seeds: list[list[np.ndarray]] = []
        for k in range(r.size):
            if chosen[k].size:
                seeds.append([refined.get((k, j), np.array([
                    xc[j], st.pump_fraction[k, j], st.pressure[k, j] / tr.max_pressure]))
                    for j in chosen[k]])
                continue
            guesses = []
            for x_m in (0.25, 1.0):
                P = np.clip(T[k] / (x_m * tr.motor_displacement), self.min_pressure,
                            tr.max_pressure)
                x_p = np.clip(x_m * r[k] * tr.motor_displacement / tr.pump_displacement,
                              self.min_fraction, 1.0)
                guesses.append(np.array([x_m, x_p, P / tr.max_pressure]))
            seeds.append(guesses)
        return seeds

    # ------------------------------------------------------------------- solving
    def solve(self, speed_ratio: float, torque: float, *,
              viscosity: float = THESIS_VISCOSITY,
              pump_speed: float = THESIS_PUMP_SPEED) -> OptimalDisplacement:
        """The optimal displacement at one operating point (see `solve_points`)."""
        return self.solve_points([speed_ratio], [torque], viscosity=viscosity,
                                 pump_speed=pump_speed)[0]

    def solve_points(self, speed_ratios: Sequence[float], torques: Sequence[float], *,
                     viscosity: float | Sequence[float] = THESIS_VISCOSITY,
                     pump_speed: float | Sequence[float] = THESIS_PUMP_SPEED
                     ) -> list[OptimalDisplacement]:
        """Optimal displacements at many operating points in one batch.

        All starts of all points go to IPOPT in one mapped call of the same solver.

        Args:
            speed_ratios: r = w_m / w_p [1], > 0.
            torques: motor output torques T [N m], > 0.
            viscosity: mu [Pa s], one value or one per point.
            pump_speed: w_p [rad/s], one value or one per point.
        """
        t0 = time.perf_counter()
        r, T, mu, w_p = (np.atleast_1d(np.asarray(a, dtype=float)) for a in
                         (speed_ratios, torques, viscosity, pump_speed))
        r, T, mu, w_p = (np.ascontiguousarray(a) for a in np.broadcast_arrays(r, T, mu, w_p))
        for name, a in (("speed ratio", r), ("torque", T), ("viscosity", mu),
                        ("pump speed", w_p)):
            if not np.all(np.isfinite(a) & (a > 0)):
                raise ValueError(f"every {name} must be positive and finite, got {a}")
        seeds = self._seeds(r, T, mu, w_p)
        t1 = time.perf_counter()
        owner = np.concatenate([[k] * len(s) for k, s in enumerate(seeds)]).astype(int)
        X0 = np.column_stack([s for group in seeds for s in group])
        Pm = np.vstack([r, T, mu, w_p])[:, owner]
        n = owner.size
        X, values, feasible = self._solve_starts(X0, Pm, screening=self.screening)
        t2 = time.perf_counter()
        results = []
        for k in range(r.size):
            mine = np.flatnonzero(owner == k)
            good = mine[feasible[mine]]
            results.append(self._result(k, r, T, mu, w_p, X, values, good, len(mine)))
        t3 = time.perf_counter()
        self.statistics = SolveStatistics(points=r.size, starts=n,
                                          constrained_starts=n - self._screened,
                                          seconds_seeding=t1 - t0,
                                          seconds_solving=t2 - t1, seconds_total=t3 - t0)
        return results

    def _solve_starts(self, X0: np.ndarray, Pm: np.ndarray, screening: bool
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """IPOPT from every start (columns of X0, parameters Pm) in one mapped call.

        With `screening`, the NLP without efficiency constraints goes first; a start whose
        answer is not a feasible stationary point with every efficiency above the bound is
        solved again with the full NLP. Returns the solutions, the point outputs there and
        whether each is feasible.
        """
        n = X0.shape[1]

        def run(solver: ca.Function, X0: np.ndarray, Pm: np.ndarray, m: int, lbg: np.ndarray,
                ubg: np.ndarray) -> dict[str, np.ndarray]:
            sol = map_of(solver, X0.shape[1])(
                x0=X0, p=Pm, lbx=np.repeat(self._lbx[:, None], X0.shape[1], axis=1),
                ubx=np.repeat(self._ubx[:, None], X0.shape[1], axis=1),
                lbg=np.repeat(lbg[:m, None], X0.shape[1], axis=1),
                ubg=np.repeat(ubg[:m, None], X0.shape[1], axis=1))
            return {k: np.asarray(v) for k, v in sol.items()}

        def check(X: np.ndarray, Pm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            balances, values = (np.asarray(a) for a in
                                map_of(self._check, X.shape[1])(X, Pm))
            ok = (np.all(np.abs(balances) <= self.feasibility_tolerance, axis=0)
                  & np.all(values[8:12] > 0, axis=0) & np.isfinite(values[6]))
            return values, ok

        if not screening:
            sol = run(self.solver, X0, Pm, 6, self._lbg, self._ubg)
            X = np.clip(sol["x"], self._lbx[:, None], self._ubx[:, None])
            values, ok = check(X, Pm)
            self._screened = 0
            return X, values, ok
        sol = run(self.screening_solver, X0, Pm, 2, self._lbg, self._ubg)
        X = np.clip(sol["x"], self._lbx[:, None], self._ubx[:, None])
        values, ok = check(X, Pm)
        stationary = np.asarray(map_of(self._stationarity, n)(
            X, Pm, sol["lam_g"], sol["lam_x"])).ravel() <= 1e-6
        accepted = ok & stationary & np.all(values[8:12] > self.min_efficiency, axis=0)
        again = np.flatnonzero(~accepted)
        self._screened = n - again.size
        if again.size:
            sol = run(self.solver, X0[:, again], Pm[:, again], 6, self._lbg, self._ubg)
            X[:, again] = np.clip(sol["x"], self._lbx[:, None], self._ubx[:, None])
            values[:, again], ok[again] = check(X[:, again], Pm[:, again])
        return X, values, ok

    def _result(self, k: int, r: np.ndarray, T: np.ndarray, mu: np.ndarray,
                w_p: np.ndarray, X: np.ndarray, values: np.ndarray, good: np.ndarray,
                starts: int) -> OptimalDisplacement:
        tr = self.transmission
        common = {"speed_ratio": float(r[k]), "torque": float(T[k]),
                  "viscosity": float(mu[k]), "pump_speed": float(w_p[k]), "starts": starts}
        if good.size == 0:
            nan = math.nan
            return OptimalDisplacement(
                **common, motor_fraction=nan, pump_fraction=nan, pressure=nan,
                efficiency=nan, pump_volumetric_efficiency=nan, pump_torque_efficiency=nan,
                motor_volumetric_efficiency=nan, motor_torque_efficiency=nan,
                status=OperatingStatus.INFEASIBLE)
        eta = values[POINT_OUTPUTS.index("efficiency")]
        order = good[np.argsort(-eta[good])]
        optima: list[tuple[float, float]] = []
        for j in order:
            if all(abs(X[0, j] - x) > 1e-4 for x, _ in optima):
                optima.append((float(X[0, j]), float(eta[j])))
        j = order[0]
        x_m, x_p, P = float(X[0, j]), float(X[1, j]), float(X[2, j] * tr.max_pressure)
        at = dict(zip(POINT_OUTPUTS, values[:, j].tolist()))
        if x_p >= 1.0 - 1e-5:
            status = OperatingStatus.FLOW_LIMITED
        elif P / tr.max_pressure >= 1.0 - 1e-5:
            status = OperatingStatus.PRESSURE_LIMITED
        else:
            status = OperatingStatus.OPTIMAL
        return OptimalDisplacement(
            **common, motor_fraction=x_m, pump_fraction=x_p, pressure=P,
            efficiency=at["efficiency"],
            pump_volumetric_efficiency=at["pump_volumetric_efficiency"],
            pump_torque_efficiency=at["pump_torque_efficiency"],
            motor_volumetric_efficiency=at["motor_volumetric_efficiency"],
            motor_torque_efficiency=at["motor_torque_efficiency"],
            status=status, local_optima=tuple(optima))

    def table(self, speed_ratios: Sequence[float], torques: Sequence[float], *,
              viscosity: float = THESIS_VISCOSITY,
              pump_speed: float = THESIS_PUMP_SPEED) -> DisplacementTable:
        """The optimum on the grid ``speed_ratios x torques`` as a `DisplacementTable`."""

        r = np.asarray(speed_ratios, dtype=float)
        T = np.asarray(torques, dtype=float)
        R, TT = np.meshgrid(r, T, indexing="ij")
        results = self.solve_points(R.ravel(), TT.ravel(), viscosity=viscosity,
                                    pump_speed=pump_speed)
        return DisplacementTable.from_results(r, T, results)


@lru_cache(maxsize=8)
def _default_optimizer(pump_law: EfficiencyLaw, motor_law: EfficiencyLaw,
                       leakage_coefficient: float, max_pressure: float
                       ) -> DisplacementOptimizer:
    return DisplacementOptimizer(SteadyTransmission(
        pump_law, motor_law, leakage_coefficient=leakage_coefficient,
        max_pressure=max_pressure))


def optimal_displacement(speed_ratio: float, torque: float, *,
                         pump_speed: float = THESIS_PUMP_SPEED,
                         viscosity: float | None = None, temperature: float | None = None,
                         pump_law: EfficiencyLaw = THESIS_PUMP_LAW,
                         motor_law: EfficiencyLaw = THESIS_MOTOR_LAW,
                         leakage_coefficient: float = 0.0,
                         max_pressure: float = THESIS_MAX_PRESSURE) -> OptimalDisplacement:
    """The most efficient motor displacement for one operating point.

    Args:
        speed_ratio: r = w_m / w_p [1], > 0.
        torque: motor output torque T [N m], > 0.
        pump_speed: w_p [rad/s] (2000 rpm).
        viscosity: dynamic viscosity mu [Pa s]; default 0.018 (10W oil at 60 C), or the
            viscosity of 10W oil at `temperature`.
        temperature: oil temperature [K], used (with `MINERAL_OIL_10W`) when `viscosity` is
            not given.
        pump_law, motor_law: efficiency laws (the thesis's).
        leakage_coefficient: laminar leakage K from the line [m^3/(s Pa)] (none).
        max_pressure: P_max [Pa] (35 MPa).

    The optimizer (circuit, NLP and solver) is built once per combination of laws, leakage
    and P_max and reused.
    """
    if viscosity is None:
        if temperature is None:
            viscosity = THESIS_VISCOSITY
        else:

            viscosity = float(MINERAL_OIL_10W.viscosity(temperature))
    elif temperature is not None:
        raise ValueError("give the viscosity or the temperature, not both")
    optimizer = _default_optimizer(pump_law, motor_law, float(leakage_coefficient),
                                   float(max_pressure))
    return optimizer.solve(speed_ratio, torque, viscosity=viscosity, pump_speed=pump_speed)


