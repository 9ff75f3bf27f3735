"""Solving a transcribed problem with IPOPT (`casadi.nlpsol`): the solvers built once
per option set, a ``"hessian"`` sequence of phases each started from the previous one's
primal-dual point, warm starts, the elastic re-solve of an infeasible problem, and the
result with its violated and binding constraints."""

from __future__ import annotations

import time as _time
from collections.abc import Callable
from typing import Any

import casadi as ca
import numpy as np

from .hessian import COMPILE_FROM_INTERVALS, IntervalHessian
from .result import OptimalControlResult, Violation
from .transcription import Transcription

WARM_START = {"warm_start_init_point": "yes", "mu_init": 1e-6,
              "warm_start_bound_push": 1e-8, "warm_start_mult_bound_push": 1e-8,
              "warm_start_slack_bound_push": 1e-8}
"""IPOPT options of a start from a solution of a neighbouring problem: keep its active set
and multipliers instead of pushing every bound inward by the default 1 %."""

PHASE_TOL = 1e-4
"""IPOPT's tolerance for every phase but the last of a ``"hessian"`` sequence."""

HESSIANS = ("mirror", "clip", "exact", "casadi")
DEFAULT_HESSIAN = ("mirror", "exact")
"""Solver option ``"hessian"``: one of these, or a sequence of them solved in turn, each
phase from the previous one's primal-dual point, all but the last to `PHASE_TOL`
(default `DEFAULT_HESSIAN`). "mirror" and "clip" project every interval block onto the
positive semidefinite matrices before summing (negative eigenvalues replaced by their
magnitude, or by zero): robust steps far from a solution, but only linear convergence
near one, and blind to a saddle point. "exact" is the exact interval-assembled Hessian,
"casadi" CasADi's Hessian of the whole expanded NLP (see
`OptimalControlProblem.interval_hessian`). Where the Lagrangian does not separate by
interval, or a Hessian approximation is asked for, CasADi's is used."""


class _Tracker(ca.Callback):
    """IPOPT iteration callback that keeps the iterate of least constraint violation."""

    def __init__(self, nx: int, ng: int, violation: Callable[[np.ndarray, np.ndarray], float]
                 ) -> None:
        ca.Callback.__init__(self)
        self.nx, self.ng = nx, ng
        self.violation = violation
        self.best: tuple[float, float, np.ndarray] | None = None
        self.construct("best_iterate", {})

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        return "ret"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        name = ca.nlpsol_out(i)
        if name == "f":
            return ca.Sparsity.scalar()
        if name in ("x", "lam_x"):
            return ca.Sparsity.dense(self.nx)
        if name in ("g", "lam_g"):
            return ca.Sparsity.dense(self.ng)
        return ca.Sparsity(0, 0)

    def eval(self, arg: list[ca.DM]) -> list[ca.DM]:
        x = np.array(arg[0]).ravel()
        f = float(arg[1])
        g = np.array(arg[2]).ravel()
        v = self.violation(x, g)
        if self.best is None or (v, f) < (self.best[0], self.best[1]) or (
                v <= 1e-6 and f < self.best[1]):
            self.best = (v, f, x.copy())
        return [ca.DM(0)]


class IpoptSolver:
    """IPOPT on one transcribed problem, with the solvers it has built (one per objective
    scale and option set: their setup, the expansion and the derivative graphs, costs as
    much as a short solve) and the statistics of the last IPOPT run (`last_stats`)."""

    def __init__(self, problem: Transcription, hessian: IntervalHessian) -> None:
        self.problem = problem
        self.hessian = hessian
        self._solvers: dict[Any, tuple[ca.Function, _Tracker]] = {}
        self.last_stats: dict[str, Any] = {}

    def solve(self, w0: np.ndarray, p_values: np.ndarray, scale: float, *,
              start: OptimalControlResult | None, wall: float, guess_time: float
              ) -> OptimalControlResult:
        """Solve from `w0` (within the variable bounds) with the model parameters
        `p_values` and the objective divided by `scale`; `start` gives the multipliers of a
        warm start, `wall` is when the solve began and `guess_time` [s] what the start
        point took (both for the statistics). See `OptimalControlProblem.solve`."""
        ocp = self.problem

        def violation(w: np.ndarray, g: np.ndarray) -> float:
            return float(max(np.max(ocp.lbg - g, initial=0.0), np.max(g - ocp.ubg, initial=0.0),
                             np.max(ocp.lbw - w, initial=0.0), np.max(w - ocp.ubw, initial=0.0)))

        ipopt: dict[str, Any] = {"print_level": 0, "max_iter": 3000, "tol": 1e-8,
                                 "acceptable_tol": 1e-6, "mu_strategy": "adaptive"}
        if start is not None:
            ipopt.update(WARM_START)
        nlp_opts: dict[str, Any] = {"print_time": False}
        if ocp.method == "single_shooting":
            ipopt["hessian_approximation"] = "limited-memory"
        for key, value in ocp.solver_options.items():
            (nlp_opts if key in ("expand", "print_time", "jit", "compiler", "jit_options",
                                 "hessian", "compile", "hess_lag") else ipopt)[key] = value
        hessian = nlp_opts.pop("hessian", DEFAULT_HESSIAN)
        sequence = (hessian,) if isinstance(hessian, str) else tuple(hessian)
        if not sequence or any(h not in HESSIANS for h in sequence):
            raise ValueError(f"solver option 'hessian' must be one of {HESSIANS} or a "
                             f"sequence of them, got {hessian!r}")
        if "hess_lag" in nlp_opts or ipopt.get("hessian_approximation", "exact") != "exact" \
                or not self.hessian.separable():
            sequence = ("casadi",)
        data = ocp._data(p_values)
        warm = {} if start is None else {"lam_x0": start._lam_x, "lam_g0": start._lam_g}
        phases: list[dict[str, Any]] = []

        def run(w_start: np.ndarray, warm: dict[str, np.ndarray], hessian: str,
                ipopt: dict[str, Any]) -> tuple[dict[str, np.ndarray], dict[str, Any],
                                                _Tracker]:
            clock = _time.perf_counter()
            solver, tracker = self._solver(scale, {**nlp_opts, "hessian": hessian,
                                                   "ipopt": ipopt}, violation)
            setup = _time.perf_counter() - clock
            sol = solver(x0=w_start, p=data, lbx=ocp.lbw, ubx=ocp.ubw, lbg=ocp.lbg,
                         ubg=ocp.ubg, **warm)
            stats = solver.stats()
            phases.append({"hessian": hessian, "return_status": str(stats.get(
                "return_status", "unknown")), "iterations": int(stats.get("iter_count", -1)),
                "setup_time_s": setup, "time_s": _time.perf_counter() - clock})
            self.last_stats = stats
            return {k: np.array(sol[k]).ravel() for k in ("x", "lam_g", "lam_x")}, stats, \
                tracker

        loose = {"tol": max(ipopt["tol"], PHASE_TOL),
                 "acceptable_tol": max(ipopt["acceptable_tol"], 10 * PHASE_TOL)}
        sol, stats, tracker = run(w0, warm, sequence[0],
                                  {**ipopt, **(loose if len(sequence) > 1 else {})})
        for i, phase in enumerate(sequence[1:], start=2):
            if stats.get("return_status") == "Infeasible_Problem_Detected":
                break
            sol, stats, tracker = run(
                sol["x"], {"lam_x0": sol["lam_x"], "lam_g0": sol["lam_g"]}, phase,
                {**ipopt, **(loose if i < len(sequence) else {}), **WARM_START})
        status = str(stats.get("return_status", "unknown"))
        success = bool(stats.get("success", False))
        w, lam_g, lam_x = sol["x"], sol["lam_g"], sol["lam_x"]
        # An infeasible verdict ends at a minimizer of the constraint violation (IPOPT's
        # restoration phase); other failures keep the least-violating iterate seen.
        diagnosis = None
        if status == "Infeasible_Problem_Detected" and ocp._path_rows() is not None:
            w, diagnosis = self._elastic(w, p_values, ipopt, nlp_opts)
            lam_g, lam_x = np.zeros_like(lam_g), np.zeros_like(lam_x)
        elif not success and tracker.best is not None:
            w = tracker.best[2]
            lam_g, lam_x = np.zeros_like(lam_g), np.zeros_like(lam_x)
        solve_time = _time.perf_counter() - wall - guess_time
        result = self._result(w, lam_g, lam_x, p_values, success, status, {
            "return_status": status,
            "iterations": sum(phase["iterations"] for phase in phases),
            "phases": phases, "solve_time_s": solve_time, "guess_time_s": guess_time,
            "solver_setup_time_s": sum(phase["setup_time_s"] for phase in phases),
            "build_time_s": ocp.build_time, "n_variables": int(ocp.nlp_w.numel()),
            "n_constraints": int(ocp.g.numel()), "n_intervals": ocp.N,
            "degree": ocp.degree if ocp.method == "collocation" else None,
            "method": ocp.method, "objective_scale": scale,
            "t_wall_nlp_f": stats.get("t_wall_nlp_f"),
            "t_wall_total": stats.get("t_wall_total"), "elastic_status": diagnosis})
        return result

    def _solver(self, scale: float, nlp_opts: dict[str, Any],
                violation: Callable[[np.ndarray, np.ndarray], float]
                ) -> tuple[ca.Function, _Tracker]:
        """The IPOPT solver for these options, built once (its setup, the expansion and
        the derivative graphs, costs as much as a short solve)."""
        ocp = self.problem
        key = (scale, repr(sorted((k, repr(v)) for k, v in nlp_opts.items())))
        if key not in self._solvers:
            tracker = _Tracker(ocp.nlp_w.numel(), ocp.g.numel(), violation)
            nlp_opts = dict(nlp_opts)
            hessian = nlp_opts.pop("hessian")
            # Compiling takes about half a second: worth it on long grids only.
            compiled = nlp_opts.pop("compile", ocp.N >= COMPILE_FROM_INTERVALS)
            if hessian != "casadi":
                nlp_opts["hess_lag"] = self.hessian.function(
                    scale, compiled=compiled,
                    projection=None if hessian == "exact" else hessian)
                if nlp_opts.get("expand"):
                    # The expanded first derivatives are shared by this problem's solvers
                    # (the phases of a "hessian" sequence); f and g stay mapped.
                    nlp_opts["grad_f"], nlp_opts["jac_g"] = self.hessian.first_derivatives(scale)
                    nlp_opts["expand"] = False
            solver = ca.nlpsol("ocp", "ipopt", {"x": ocp.nlp_w, "p": ocp.P_all,
                                                "f": ocp.objective_expr / scale,
                                                "g": ocp.g},
                               {**nlp_opts, "iteration_callback": tracker})
            self._solvers[key] = (solver, tracker)
        solver, tracker = self._solvers[key]
        tracker.best = None
        return solver, tracker

    def _elastic(self, w: np.ndarray, p_values: np.ndarray, ipopt: dict[str, Any],
                 nlp_opts: dict[str, Any]) -> tuple[np.ndarray, str]:
        """The least total violation of the path constraints with the model equations
        kept exact: the trajectory that shows where (and by how much) the constraints
        cannot be met."""
        ocp = self.problem
        rows = ocp._path_rows()
        n = rows.stop - rows.start
        e = ca.MX.sym("elastic", n)
        g_path = ocp.g[rows.start:rows.stop]
        others = [ocp.g[:rows.start], ocp.g[rows.stop:]]
        g = ca.vertcat(*others, g_path + e, g_path - e)
        lbg = np.concatenate([ocp.lbg[:rows.start], ocp.lbg[rows.stop:], ocp.lbg[rows],
                              np.full(n, -np.inf)])
        ubg = np.concatenate([ocp.ubg[:rows.start], ocp.ubg[rows.stop:], np.full(n, np.inf),
                              ocp.ubg[rows]])
        opts = {k: v for k, v in nlp_opts.items() if k not in ("iteration_callback",
                                                                "compile")}
        opts["ipopt"] = {**ipopt, "max_iter": ipopt.get("max_iter", 3000)}
        solver = ca.nlpsol("elastic", "ipopt", {"x": ca.vertcat(ocp.nlp_w, e),
                                                "p": ocp.P_all, "f": ca.sum1(e), "g": g},
                           opts)
        data = ocp._data(p_values)
        g0 = np.array(ca.Function("g", [ocp.nlp_w, ocp.P_all], [g_path])(w, data)).ravel()
        e0 = np.maximum(np.maximum(ocp.lbg[rows] - g0, g0 - ocp.ubg[rows]), 0.0)
        sol = solver(x0=np.concatenate([w, e0]), p=data,
                     lbx=np.concatenate([ocp.lbw, np.zeros(n)]),
                     ubx=np.concatenate([ocp.ubw, np.full(n, np.inf)]), lbg=lbg, ubg=ubg)
        return np.array(sol["x"]).ravel()[:w.size], str(solver.stats()["return_status"])

    def _result(self, w: np.ndarray, lam_g: np.ndarray, lam_x: np.ndarray,
                p_values: np.ndarray, success: bool, status: str, stats: dict[str, Any]
                ) -> OptimalControlResult:
        ocp = self.problem
        model = ocp.model
        data = ocp._data(p_values)
        X_end, Q_end, Z_end, Ub, path = (np.array(v) for v in ocp.trajectory_function(w, data))
        # IPOPT relaxes bounds by about 1e-8 internally; the controls reported are within
        # them, so that they can be fed back to a model that checks its input ranges.
        U = np.clip(w[ocp._u_slice].reshape(ocp.n_u_nodes, ocp.nc).T,
                    ocp.u_lower[:, None], ocp.u_upper[:, None])
        objective, smoothing = (float(v) for v in ca.Function(
            "f", [ocp.nlp_w, ocp.P_all], [ocp.objective_expr, ocp.smoothing_expr])(w, data))
        stats["smoothing_cost"] = smoothing
        N = ocp.N
        xd = np.hstack([(ocp.x_start[ocp.dyn] / ocp.x_nominal[ocp.dyn])[:, None],
                        X_end.reshape(ocp.nd, N)])
        xq = np.hstack([(ocp.x_start[ocp.quad] / ocp.x_nominal[ocp.quad])[:, None],
                        Q_end.reshape(ocp.nq, N)])
        z_end = Z_end.reshape(ocp.nz, N)
        z = np.hstack([z_end[:, :1], z_end])  # at t0: the first interval's end (a guess)
        uc = np.hstack([U[:, :1], Ub.reshape(ocp.nc, N)])
        U = U * ocp.u_nominal[:, None]
        sig0 = ocp.sig_c0[:, :1] if N else np.zeros((ocp.n_sig, 1))
        sig = np.hstack([sig0, ocp._end_signals()])
        values = np.array(ocp.f_observe.map(N + 1)(ocp.grid, xd, xq, z, uc, sig, p_values))
        traj = {n: values[k] for k, n in enumerate(model.observable_names)}
        for k, n in enumerate(model.parameter_names):
            traj.setdefault(n, np.full(N + 1, p_values[k]))
        controls = {c.name: U[i].copy() for i, c in enumerate(ocp.controls)}
        g = np.array(ca.Function("g", [ocp.nlp_w, ocp.P_all], [ocp.g])(w, data)).ravel()
        violations, active = self._classify(g, lam_g)
        return OptimalControlResult(ocp.grid.copy(), objective, success, status, controls,
                                    stats, violations, active, traj, _w=w.copy(),
                                    _lam_x=lam_x.copy(), _lam_g=lam_g.copy())

    def _classify(self, g: np.ndarray, lam_g: np.ndarray
                  ) -> tuple[list[Violation], dict[str, list[float]]]:
        """Violated constraints (by name and time) and the times where path constraints
        bind (non-zero multiplier)."""
        ocp = self.problem
        violations: list[Violation] = []
        active: dict[str, list[float]] = {}
        start = 0
        tol = 1e-6
        for kind, idx, n in ocp.g_labels:
            gs, lo, hi = g[start:start + n], ocp.lbg[start:start + n], ocp.ubg[start:start + n]
            lam = lam_g[start:start + n]
            bad = np.flatnonzero((gs < lo - tol) | (gs > hi + tol))
            if kind == "path":
                rows = idx % len(ocp.path_labels)
                cols = idx // len(ocp.path_labels)
                for b in bad:
                    name, scale = ocp.path_labels[rows[b]], ocp.path_scale[rows[b]]
                    violations.append(Violation(name, float(ocp.grid[cols[b] + 1]),
                                                gs[b] * scale, lo[b] * scale, hi[b] * scale))
                scale_l = np.max(np.abs(lam), initial=0.0)
                for b in np.flatnonzero(np.abs(lam) > 1e-8 * max(scale_l, 1e-300)):
                    active.setdefault(ocp.path_labels[rows[b]], []).append(
                        float(ocp.grid[cols[b] + 1]))
            elif kind == "dynamics":
                if bad.size:
                    worst = bad[np.argmax(np.abs(gs[bad]))]
                    per_interval = max(n // max(ocp.N, 1), 1)
                    k = min(worst // per_interval, ocp.N - 1)
                    violations.append(Violation("model equations (collocation)",
                                                float(ocp.grid[k + 1]), gs[worst], 0.0, 0.0))
            else:
                for b in bad:
                    violations.append(Violation(kind, float(ocp.grid[b + 1]), gs[b], lo[b],
                                                hi[b]))
            start += n
        violations.sort(key=lambda v: -v.amount / max(abs(v.upper), abs(v.lower), 1e-300)
                        if np.isfinite(v.upper) or np.isfinite(v.lower) else -v.amount)
        return violations, active
