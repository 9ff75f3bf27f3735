"""The direct transcriptions of a `ProblemStatement` into one NLP: Radau collocation (the
interval equations one CasADi Function mapped over the grid) and single shooting (SUNDIALS
over each interval), the objective, path, rate and range constraints they share, and the
NLP's parameters (model parameters, initial states, signal and reference segments, the
grid's time offset), so that one transcription serves re-solves and a moved horizon."""

from __future__ import annotations

import time as _time

import casadi as ca
import numpy as np

from .statement import ProblemStatement


class Transcription(ProblemStatement):
    """A problem statement transcribed: the decision variables `nlp_w`, the constraints
    `g` with bounds `lbg`, `ubg` (labelled by `g_labels`), the variable bounds `lbw`,
    `ubw`, the objective `objective_expr`, all functions of `nlp_w` and the NLP parameters
    `P_all`."""

    def _transcribe(self) -> None:
        """Build the NLP of `method` (`build_time` [s] is what it took)."""
        # Parameters are NLP parameters: a re-solve with other values (a continuation in a
        # smoothing width, a sweep) reuses the transcription and the solver.
        self.P = ca.MX.sym("p", self.model.n_parameters)
        self._grid_base = self.grid.copy()
        self._data_symbols()
        wall = _time.perf_counter()
        if self.method == "collocation":
            self._transcribe_collocation()
        else:
            self._transcribe_shooting()
        self._add_common_constraints()
        self.build_time = _time.perf_counter() - wall

    def _data_symbols(self) -> None:
        """NLP parameters besides the model's: initial states, the other inputs' and the
        references' segments, and the time offset of the grid, so that the same solver
        serves a shifted horizon (`shift`, model-predictive control)."""
        N = self.N
        self.X0 = ca.MX.sym("x0", self.nd)
        self.Q0 = ca.MX.sym("q0", self.nq)
        self.S0 = ca.MX.sym("sig0", self.n_sig, N)
        self.S1 = ca.MX.sym("sig1", self.n_sig, N)
        self.R0 = ca.MX.sym("ref0", self.s_ref.numel(), N)
        self.R1 = ca.MX.sym("ref1", self.s_ref.numel(), N)
        self.T_offset = ca.MX.sym("t_offset")
        self.P_all = ca.vertcat(self.P, self.X0, self.Q0, ca.vec(self.S0), ca.vec(self.S1),
                                ca.vec(self.R0), ca.vec(self.R1), self.T_offset)

    def _data(self, p_values: np.ndarray) -> np.ndarray:
        """The numeric value of `P_all` for the problem's current data."""
        return np.concatenate([
            p_values, self.x_start[self.dyn] / self.x_nominal[self.dyn],
            self.x_start[self.quad] / self.x_nominal[self.quad],
            self.sig_c0.ravel(order="F"), self.sig_c1.ravel(order="F"),
            self.ref_c0.ravel(order="F"), self.ref_c1.ravel(order="F"),
            [self.grid[0] - self._grid_base[0]]])

    def _control_symbols(self) -> tuple[ca.MX, ca.MX, ca.MX]:
        """The control decision matrix and its values at the start and end of intervals."""
        U = ca.MX.sym("U", self.nc, self.n_u_nodes)
        if self.linear_controls:
            return U, U[:, :-1], U[:, 1:]
        return U, U, U

    def _transcribe_collocation(self) -> None:
        d, nd, nz, nq, N = self.degree, self.nd, self.nz, self.nq, self.N
        tau = np.append(0.0, ca.collocation_points(d, "radau"))
        # C[r, j]: derivative at tau_j of the r-th Lagrange polynomial through tau_0..tau_d
        # (the state); B[j]: Radau quadrature weight of point j, the integral of the
        # Lagrange polynomial through the collocation points tau_1..tau_d alone (where the
        # integrands are evaluated).
        C = np.zeros((d + 1, d + 1))
        B = np.zeros(d + 1)
        for r in range(d + 1):
            coeff = np.poly1d([1.0])
            for s in range(d + 1):
                if s != r:
                    coeff *= np.poly1d([1.0, -tau[s]]) / (tau[r] - tau[s])
            dcoeff = np.polyder(coeff)
            for j in range(d + 1):
                C[r, j] = dcoeff(tau[j])
        for r in range(1, d + 1):
            coeff = np.poly1d([1.0])
            for s in range(1, d + 1):
                if s != r:
                    coeff *= np.poly1d([1.0, -tau[s]]) / (tau[r] - tau[s])
            B[r] = np.polyint(coeff)(1.0)
        self.tau = tau

        xs = ca.SX.sym("xs", nd)
        Xc = ca.SX.sym("Xc", nd, d)
        Zc = ca.SX.sym("Zc", nz, d)
        ua, ub = ca.SX.sym("ua", self.nc), ca.SX.sym("ub", self.nc)
        s0, s1 = ca.SX.sym("s0", self.n_sig), ca.SX.sym("s1", self.n_sig)
        r0 = ca.SX.sym("r0", self.s_ref.numel())
        r1 = ca.SX.sym("r1", self.s_ref.numel())
        t0, h = ca.SX.sym("t0"), ca.SX.sym("h")
        point = ca.Function("point", [self.s_t, self.s_xd, self.s_z, self.s_uc, self.s_sig,
                                      self.s_ref, self.s_p],
                            [self.e_ode_d, self.e_alg, self.e_ode_q, self.e_integrand])
        defects, algs = [], []
        quad = ca.SX.zeros(nq)
        integral = ca.SX(0)
        for j in range(1, d + 1):
            xp = sum((C[r, j] * (xs if r == 0 else Xc[:, r - 1]) for r in range(d + 1)),
                     ca.SX.zeros(nd))
            tj = tau[j] * h
            uj = (1 - tau[j]) * ua + tau[j] * ub
            f_d, g, f_q, w = point(t0 + tj, Xc[:, j - 1], Zc[:, j - 1], uj, s0 + s1 * tj,
                                   r0 + r1 * tj, self.s_p)
            defects.append(h * f_d - xp)
            algs.append(g)
            quad += h * B[j] * f_q
            integral += h * B[j] * w
        F = ca.Function("interval", [xs, Xc, Zc, ua, ub, s0, s1, r0, r1, t0, h, self.s_p],
                        [ca.horzcat(*defects), ca.horzcat(*algs), quad, integral])
        self.interval_function = F
        Fmap = F.map(N, "thread", 2) if N >= 8 else F.map(N)

        # Decision variables: collocation states and algebraics per interval, controls.
        Xc_all = ca.MX.sym("X", nd * d, N)
        Zc_all = ca.MX.sym("Z", nz * d, N)
        U, Ua, Ub = self._control_symbols()
        X_end = Xc_all[(d - 1) * nd:, :] if nd else ca.MX(0, N)
        X_start = ca.horzcat(self.X0, X_end[:, :-1]) if nd else ca.MX(0, N)
        Xc_blocks = ca.reshape(Xc_all, nd, d * N)
        Zc_blocks = ca.reshape(Zc_all, nz, d * N)
        defect, alg, quad_k, integral_k = Fmap(
            X_start, Xc_blocks, Zc_blocks, Ua, Ub, self.S0, self.S1, self.R0, self.R1,
            self._grid_base[:-1] + self.T_offset, self.h, self.P)
        Z_end = Zc_all[(d - 1) * nz:, :] if nz else ca.MX(0, N)
        # The interval's local variables, column k for interval k, as the Hessian needs them.
        self._interval_args = (ca.vertcat(X_start, Xc_all, Zc_all, Ua, Ub),
                               self.S0, self.S1, self.R0, self.R1,
                               self._grid_base[:-1] + self.T_offset, self.h, self.P)
        self._finish(w=[ca.vec(Xc_all), ca.vec(Zc_all), ca.vec(U)],
                     g_dyn=[ca.vec(defect), ca.vec(alg)], X_end=X_end, Z_end=Z_end,
                     Ub=Ub, quad_k=quad_k, integral_k=integral_k, U=U)

    def _transcribe_shooting(self) -> None:
        nq, nz, N = self.nq, self.nz, self.N
        # One interval in normalized time s in [0, 1]: t = t0 + s h.
        s = ca.SX.sym("s")
        ua, ub = ca.SX.sym("ua", self.nc), ca.SX.sym("ub", self.nc)
        s0, s1 = ca.SX.sym("s0", self.n_sig), ca.SX.sym("s1", self.n_sig)
        r0 = ca.SX.sym("r0", self.s_ref.numel())
        r1 = ca.SX.sym("r1", self.s_ref.numel())
        t0, h = ca.SX.sym("t0"), ca.SX.sym("h")
        params = ca.vertcat(ua, ub, s0, s1, r0, r1, t0, h, self.s_p)
        sub_old = [self.s_t, self.s_uc, self.s_sig, self.s_ref]
        sub_new = [t0 + s * h, (1 - s) * ua + s * ub, s0 + s1 * s * h, r0 + r1 * s * h]
        ode_d, ode_q, alg, w = ca.substitute(
            [self.e_ode_d, self.e_ode_q, self.e_alg, self.e_integrand], sub_old, sub_new)
        dae = {"x": self.s_xd, "z": self.s_z, "p": params, "t": s, "ode": h * ode_d,
               "quad": ca.vertcat(h * ode_q, h * w)}
        if nz:
            dae["alg"] = alg
        opts = {"abstol": 1e-8, "reltol": 1e-8, "max_num_steps": 100000,
                "show_eval_warnings": False, "disable_internal_warnings": True}
        if nz:
            opts["calc_ic"] = True
        step = ca.integrator("step", "idas" if nz else "cvodes", dae, 0.0, 1.0, opts)
        U, Ua, Ub = self._control_symbols()
        X = self.X0
        z_guess = ca.DM(self.z_start / self.z_nominal) if nz else ca.DM(0, 1)
        x_ends, z_ends, q_ends = [], [], []
        # Sequential by nature: each interval starts where the previous one ended.
        for k in range(N):
            out = step(x0=X, z0=z_guess, p=ca.vertcat(
                Ua[:, k], Ub[:, k], self.S0[:, k], self.S1[:, k], self.R0[:, k],
                self.R1[:, k], self._grid_base[k] + self.T_offset, self.h[k], self.P))
            X = out["xf"]
            x_ends.append(X)
            z_ends.append(out["zf"])
            q_ends.append(out["qf"])
        Q = ca.horzcat(*q_ends)
        self._finish(w=[ca.vec(U)], g_dyn=[], X_end=ca.horzcat(*x_ends),
                     Z_end=ca.horzcat(*z_ends) if nz else ca.MX(0, N), Ub=Ub,
                     quad_k=Q[:nq, :], integral_k=Q[nq:, :], U=U)

    def _finish(self, *, w: list[ca.MX], g_dyn: list[ca.MX], X_end: ca.MX, Z_end: ca.MX,
                Ub: ca.MX, quad_k: ca.MX, integral_k: ca.MX, U: ca.MX) -> None:
        """Objective, path constraints and the NLP from the per-interval pieces."""
        N, nq = self.N, self.nq
        Q_end = ca.cumsum(quad_k, 1) + ca.repmat(self.Q0, 1, N) if nq else ca.MX(0, N)
        f_end = self.f_end.map(N)
        end_signals = self.S0 + self.S1 * ca.repmat(ca.DM(self.h).T, self.n_sig, 1)
        path, final = f_end(self._grid_base[1:] + self.T_offset, X_end, Q_end, Z_end, Ub,
                            end_signals, self.P)
        self._end_args = (self._grid_base[1:] + self.T_offset, end_signals)
        objective = final[:, -1] + ca.sum2(integral_k)
        self.nlp_w = ca.vertcat(*w)
        self.U_sym = U
        self.objective_expr = objective
        self.g_parts = list(g_dyn)
        self.g_lower, self.g_upper, self.g_labels = [], [], []
        for part in g_dyn:
            n = part.numel()
            self.g_lower.append(np.zeros(n))
            self.g_upper.append(np.zeros(n))
            self.g_labels.append(("dynamics", None, n))
        if self.e_path.numel():
            keep = np.isfinite(self.path_lower) | np.isfinite(self.path_upper)
            idx = np.flatnonzero(keep.ravel(order="F"))
            self.g_parts.append(ca.vec(path)[idx.tolist()])
            self.g_lower.append(self.path_lower.ravel(order="F")[idx])
            self.g_upper.append(self.path_upper.ravel(order="F")[idx])
            self.g_labels.append(("path", idx, idx.size))
            self._path_kept = keep
        self.trajectory_function = ca.Function(
            "trajectories", [self.nlp_w, self.P_all], [X_end, Q_end, Z_end, Ub, path])

    def _end_signals(self) -> np.ndarray:
        return self.sig_c0 + self.sig_c1 * self.h

    def _add_common_constraints(self) -> None:
        U = self.U_sym
        smoothing = ca.MX(0)
        for i, c in enumerate(self.controls):
            if c.smoothing and self.n_u_nodes >= 2:
                du = ca.vec(U[i, 1:] - U[i, :-1]) * self.u_nominal[i]
                spacing = self.h if self.linear_controls else 0.5 * (self.h[:-1] + self.h[1:])
                smoothing += c.smoothing * ca.sum1(du**2 / ca.DM(spacing))
        self.smoothing_expr = smoothing
        self.objective_expr = self.objective_expr + smoothing
        for i, c in enumerate(self.controls):
            if c.max_rate is None or self.n_u_nodes < 2:
                continue
            du = ca.vec(U[i, 1:] - U[i, :-1])
            rate = c.max_rate / self.u_nominal[i]
            if self.linear_controls:
                limit = rate * self.h
            else:  # between the centres of consecutive intervals
                limit = rate * 0.5 * (self.h[:-1] + self.h[1:])
            self.g_parts.append(du)
            self.g_lower.append(-limit)
            self.g_upper.append(limit)
            self.g_labels.append((f"rate of {c.name}", None, du.numel()))
        self.g = ca.vertcat(*self.g_parts) if self.g_parts else ca.MX(0, 1)
        self.lbg = np.concatenate(self.g_lower) if self.g_lower else np.zeros(0)
        self.ubg = np.concatenate(self.g_upper) if self.g_upper else np.zeros(0)
        nw = self.nlp_w.numel()
        self.lbw, self.ubw = np.full(nw, -np.inf), np.full(nw, np.inf)
        nU = self.nc * self.n_u_nodes
        offset = nw - nU if self.method == "collocation" else 0
        self._u_slice = slice(offset, offset + nU)
        self.lbw[self._u_slice] = np.tile(self.u_lower, self.n_u_nodes)
        self.ubw[self._u_slice] = np.tile(self.u_upper, self.n_u_nodes)
        if self.method == "collocation":
            # Collocated states and algebraics within their declared ranges: the interior
            # point method then never evaluates the model where its laws do not hold (a
            # gauge pressure below -1 atm), and the optimum is physical.
            n_points = self.degree * self.N
            ranges = [(self.model.state_names[k], self.x_nominal[k]) for k in self.dyn] + \
                [(n, self.z_nominal[i]) for i, n in enumerate(self.model.algebraic_names)]
            lo = np.array([self.model.info(n).min / nom for n, nom in ranges])
            hi = np.array([self.model.info(n).max / nom for n, nom in ranges])
            nx_pts = self.nd * n_points
            self.lbw[:nx_pts] = np.tile(lo[:self.nd], n_points)
            self.ubw[:nx_pts] = np.tile(hi[:self.nd], n_points)
            self.lbw[nx_pts:offset] = np.tile(lo[self.nd:], n_points)
            self.ubw[nx_pts:offset] = np.tile(hi[self.nd:], n_points)

    def _path_rows(self) -> slice | None:
        start = 0
        for kind, _, n in self.g_labels:
            if kind == "path":
                return slice(start, start + n)
            start += n
        return None
