"""The Hessian of the NLP's Lagrangian assembled interval by interval (see
`OptimalControlProblem.interval_hessian`): one interval's Hessian differentiated in SX,
optionally compiled to C, mapped over the grid and summed into the global pattern by a
constant sparse matrix, exact or with every block projected onto the positive semidefinite
matrices; and the expanded first derivatives the solvers of one problem share."""

from __future__ import annotations

import warnings

import casadi as ca
import numpy as np
import scipy.sparse as sp

from ..simulate import jit_options
from .transcription import Transcription


def _assemble_blocks(nw: int, G: np.ndarray, rows: np.ndarray, cols: np.ndarray,
                     si: np.ndarray, sj: np.ndarray, sv: np.ndarray
                     ) -> tuple[ca.Sparsity, sp.csr_matrix, np.ndarray]:
    """The global upper-triangular pattern of interval blocks (local `rows`, `cols`,
    placed by `G`) plus constant triplets, the sparse matrix summing the blocks' values
    (interval by interval, column-major) into its nonzeros, and the constants' values."""
    N, nnz = G.shape[0], rows.size
    gi, gj = G[:, rows], G[:, cols]
    src = np.arange(N)[:, None] * nnz + np.arange(nnz)
    keep = (gi >= 0) & (gj >= 0) & (gi <= gj)
    gi, gj, src = gi[keep], gj[keep], src[keep]
    # Column-major keys: the order of a CasADi pattern's nonzeros.
    keys, inverse = np.unique(np.concatenate([gj * nw + gi, sj * nw + si]),
                              return_inverse=True)
    pattern = ca.Sparsity.triplet(nw, nw, (keys % nw).tolist(), (keys // nw).tolist())
    summation = sp.csr_matrix((np.ones(gi.size), (inverse[:gi.size], src)),
                              shape=(keys.size, N * nnz))
    constants = np.zeros(keys.size)
    np.add.at(constants, inverse[gi.size:], sv)
    return pattern, summation, constants


class _ProjectedHessian(ca.Callback):
    """The Lagrangian's Hessian with every interval block projected onto the positive
    semidefinite matrices (see `OptimalControlProblem.interval_hessian`)."""

    def __init__(self, blocks: ca.Function, local: tuple[np.ndarray, np.ndarray], n: int,
                 pattern: ca.Sparsity, summation: sp.csr_matrix, smoothing: np.ndarray,
                 projection: str, margin: float) -> None:
        ca.Callback.__init__(self)
        self.blocks, (self.rows, self.cols), self.n = blocks, local, n
        self.pattern, self.summation = pattern, summation
        self.smoothing, self.projection, self.margin = smoothing, projection, margin
        self.construct("nlp_hess_l", {})

    def get_n_in(self) -> int:
        return 4

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ("x", "p", "lam_f", "lam_g")[i]

    def get_name_out(self, i: int) -> str:
        return "hess_gamma_x_x"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return self.blocks.sparsity_in(i)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return self.pattern

    def eval(self, arg: list[ca.DM]) -> list[ca.DM]:
        values = np.array(self.blocks(*arg))
        N, n = values.shape[1], self.n
        block = np.zeros((N, n, n))
        block[:, self.rows, self.cols] = values.T
        # Only the blocks that are not already positive definite are decomposed.
        change = ~_positive_definite(block, self.margin)
        if change.any():
            eigenvalues, vectors = np.linalg.eigh(block[change])
            if self.projection == "mirror":
                eigenvalues = np.abs(eigenvalues)
            block[change] = (vectors * np.maximum(eigenvalues, self.margin)[:, None, :]) \
                @ vectors.transpose(0, 2, 1)
        total = self.summation @ block.ravel() + float(arg[2]) * self.smoothing
        return [ca.DM(self.pattern, total)]


def _positive_definite(blocks: np.ndarray, margin: float) -> np.ndarray:
    """Per symmetric block of a stack, whether its Cholesky factorization of (block - margin
    I) succeeds with pivots above 1e-12 of the block's diagonal: the factorization run
    column by column on the whole stack at once."""
    N, n = blocks.shape[0], blocks.shape[1]
    if n == 0:
        # A problem linear in every interval's variables has empty blocks: nothing to project.
        return np.ones(N, dtype=bool)
    L = np.zeros_like(blocks)
    ok = np.ones(N, dtype=bool)
    floor = 1e-12 * np.maximum(np.abs(np.diagonal(blocks, axis1=1, axis2=2)).max(axis=1),
                               1e-300)
    for j in range(n):
        pivot = blocks[:, j, j] - margin - np.einsum("ij,ij->i", L[:, j, :j], L[:, j, :j])
        ok &= pivot > floor
        L[:, j, j] = np.sqrt(np.where(ok, pivot, 1.0))
        if j + 1 < n:
            L[:, j + 1:, j] = (blocks[:, j + 1:, j] - np.einsum(
                "ikl,il->ik", L[:, j + 1:, :j], L[:, j, :j])) / L[:, j, j][:, None]
    return ok


COMPILE_FROM_INTERVALS = 100
"""Grids of at least this many intervals get their interval Hessian compiled to C by
default (solver option ``"compile"``)."""


def _compiled(function: ca.Function) -> ca.Function:
    """`function` generated as C and compiled by the system's C compiler (CasADi's "shell"
    importer), or `function` itself, with a warning, where no compiler works."""
    try:
        return ca.Function(function.name(), function.sx_in(), function.call(function.sx_in()),
                           function.name_in(), function.name_out(), jit_options("-O1"))
    except RuntimeError as exc:
        warnings.warn(f"optimal_control: {function.name()} could not be compiled ({exc}); "
                      f"evaluating it in CasADi's virtual machine", stacklevel=3)
        return function


class IntervalHessian:
    """The interval-assembled Hessian of one transcribed problem, with what it keeps
    between solves: the interval blocks (per `compiled`), the projected-Hessian callbacks
    (alive as long as the solvers that call them) and the expanded first derivatives (per
    objective scale)."""

    def __init__(self, problem: Transcription) -> None:
        self.problem = problem
        self._block_cache: dict[bool, tuple[ca.Function, np.ndarray, np.ndarray,
                                            np.ndarray]] = {}
        self._callbacks: list[ca.Callback] = []
        self._derivative_cache: dict[float, tuple[ca.Function, ca.Function]] = {}
        self._separable: bool | None = None

    def separable(self) -> bool:
        """Whether the Lagrangian is a sum of one term per interval: the path rows and the
        final objective may depend on quadrature states only linearly (a quadrature at a
        grid point sums every earlier interval, so a nonlinear term in it couples them)."""
        ocp = self.problem
        if self._separable is None:
            if ocp.method != "collocation":
                self._separable = False
            elif not ocp.nq:
                self._separable = True
            else:
                jac = ca.jacobian(ca.vertcat(ocp.e_path, ocp.e_final), ocp.s_xq)
                self._separable = not ca.depends_on(
                    jac, ca.vertcat(ocp.s_xd, ocp.s_xq, ocp.s_z, ocp.s_uc))
        return self._separable

    def function(self, scale: float = 1.0, *, compiled: bool = False,
                 projection: str | None = None, margin: float = 0.0) -> ca.Function:
        """IPOPT's ``hess_lag`` for the objective divided by `scale` (the arguments and
        the method: `OptimalControlProblem.interval_hessian`)."""
        ocp = self.problem
        if projection not in (None, "mirror", "clip"):
            raise ValueError(f"interval_hessian: projection must be None, 'mirror' or 'clip', "
                             f"got {projection!r}")
        if not (np.isfinite(margin) and margin >= 0.0):
            raise ValueError(f"interval_hessian: margin must be finite and >= 0 (a negative "
                             f"one leaves the blocks indefinite), got {margin!r}")
        blocks, rows, cols, G = self.blocks(compiled)
        lam_f, lam_g, values = self._block_values(blocks, scale)
        si, sj, sv = self._smoothing_hessian()
        local = rows, cols
        if projection is not None:
            # A projected block is dense over the variables its exact pattern touches
            # (not, for instance, the interval's start state, on which it is linear).
            active = np.unique(np.concatenate([rows, cols]))
            position = np.full(G.shape[1], -1)
            position[active] = np.arange(active.size)
            local = position[rows], position[cols]
            n = active.size
            G = G[:, active]
            rows, cols = (a.ravel() for a in np.meshgrid(np.arange(n), np.arange(n),
                                                         indexing="ij"))
        pattern, summation, smoothing = _assemble_blocks(ocp.nlp_w.numel(), G, rows, cols,
                                                         si, sj, sv)
        if projection is not None:
            callback = _ProjectedHessian(
                ca.Function("interval_blocks", [ocp.nlp_w, ocp.P_all, lam_f, lam_g],
                            [values]),
                local, n, pattern, summation, smoothing / scale, projection, margin)
            self._callbacks.append(callback)
            return callback
        total = ca.mtimes(ca.DM(summation), ca.vec(values)) + lam_f / scale * ca.DM(smoothing)
        return ca.Function("nlp_hess_l", [ocp.nlp_w, ocp.P_all, lam_f, lam_g],
                           [ca.MX(pattern, total)], ["x", "p", "lam_f", "lam_g"],
                           ["hess_gamma_x_x"])

    def blocks(self, compiled: bool
               ) -> tuple[ca.Function, np.ndarray, np.ndarray, np.ndarray]:
        """One interval's Lagrangian Hessian as a Function of its variables, data and
        multipliers (its nonzeros, at local `rows`, `cols`), and `G`, the global index of
        every local variable interval by interval (-1: the fixed initial state)."""
        ocp = self.problem
        if not self.separable():
            raise ValueError("interval_hessian: the Lagrangian does not separate by interval "
                             "(single shooting, or a path row or final objective nonlinear "
                             "in a quadrature state)")
        if compiled in self._block_cache:
            return self._block_cache[compiled]
        d, nd, nz, nq, nc, N = ocp.degree, ocp.nd, ocp.nz, ocp.nq, ocp.nc, ocp.N
        n_path, n_sig = ocp.e_path.numel(), ocp.n_sig
        n_loc = nd * (d + 1) + nz * d + 2 * nc
        v = ca.SX.sym("v", n_loc)
        xs, xc = v[:nd], v[nd:nd * (d + 1)]
        zc = v[nd * (d + 1):nd * (d + 1) + nz * d]
        ua, ub = v[n_loc - 2 * nc:n_loc - nc], v[n_loc - nc:]
        s0, s1 = ca.SX.sym("s0", n_sig), ca.SX.sym("s1", n_sig)
        r0 = ca.SX.sym("r0", ocp.s_ref.numel())
        r1 = ca.SX.sym("r1", ocp.s_ref.numel())
        t0, h, t1 = ca.SX.sym("t0"), ca.SX.sym("h"), ca.SX.sym("t1")
        sig1 = ca.SX.sym("sig1", n_sig)
        lam_dyn = ca.SX.sym("lam_dyn", nd * d)
        lam_alg = ca.SX.sym("lam_alg", nz * d)
        lam_quad = ca.SX.sym("lam_quad", nq)
        lam_path = ca.SX.sym("lam_path", n_path)
        w_integral, w_final = ca.SX.sym("w_integral"), ca.SX.sym("w_final")
        defect, alg, quad, integral = ocp.interval_function(
            xs, ca.reshape(xc, nd, d), ca.reshape(zc, nz, d), ua, ub, s0, s1, r0, r1, t0, h,
            ocp.s_p)
        # The quadratures' value does not matter here: they enter the path rows linearly.
        path, final = ocp.f_end(t1, xc[(d - 1) * nd:], ca.SX.zeros(nq),
                                 zc[(d - 1) * nz:], ub, sig1, ocp.s_p)
        lagrangian = (ca.dot(lam_dyn, ca.vec(defect)) + ca.dot(lam_alg, ca.vec(alg))
                      + ca.dot(lam_quad, quad) + w_integral * integral
                      + ca.dot(lam_path, path) + w_final * final)
        hess = ca.hessian(lagrangian, v)[0]
        rows, cols = (np.array(a, dtype=np.int64) for a in hess.sparsity().get_triplet())
        nonzeros = ca.cse(ca.vertcat(*hess.nonzeros())) if hess.nnz() else ca.SX(0, 1)
        block = ca.Function("interval_hessian",
                            [v, s0, s1, r0, r1, t0, h, ocp.s_p, t1, sig1, lam_dyn, lam_alg,
                             lam_quad, lam_path, w_integral, w_final], [nonzeros])
        if compiled:
            block = _compiled(block)
        k = np.arange(N)[:, None]
        o_z, o_u = nd * d * N, nd * d * N + nz * d * N
        G = np.hstack([np.where(k > 0, (k - 1) * nd * d + (d - 1) * nd + np.arange(nd), -1),
                       k * nd * d + np.arange(nd * d), o_z + k * nz * d + np.arange(nz * d),
                       o_u + k * nc + np.arange(nc),
                       o_u + (k + int(ocp.linear_controls)) * nc + np.arange(nc)]
                      ).astype(np.int64)
        self._block_cache[compiled] = (block, rows, cols, G)
        return self._block_cache[compiled]

    def _block_values(self, block: ca.Function, scale: float
                      ) -> tuple[ca.MX, ca.MX, ca.MX]:
        """The multipliers' symbols and every interval's Hessian nonzeros (columns) in
        terms of the NLP's variables, parameters and those multipliers."""
        ocp = self.problem
        d, nd, nz, nq, N = ocp.degree, ocp.nd, ocp.nz, ocp.nq, ocp.N
        n_path = ocp.e_path.numel()
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", ocp.g.numel())
        o_z = nd * d * N
        lam_dyn_k = ca.reshape(lam_g[:o_z], nd * d, N)
        lam_alg_k = ca.reshape(lam_g[o_z:o_z + nz * d * N], nz * d, N)
        lam_path_k = ca.MX(n_path, N)
        rows_path = ocp._path_rows()
        if rows_path is not None:
            idx = np.flatnonzero(ocp._path_kept.ravel(order="F"))
            scatter = ca.DM(ca.Sparsity.triplet(n_path * N, idx.size, idx.tolist(),
                                                list(range(idx.size))), 1.0)
            lam_path_k = ca.reshape(ca.mtimes(scatter, lam_g[rows_path]), n_path, N)
        weight = lam_f / scale
        w_final_k = ca.horzcat(ca.MX(1, N - 1), weight)
        t_end, sig_end = ocp._end_args
        v_all, S0, S1, R0, R1, t_start, steps, P = ocp._interval_args
        if nq:
            # d(path, final)/d(quadratures): constant in the variables (`separable`)
            e_pf = ca.vertcat(ocp.e_path, ocp.e_final)
            mult = ca.SX.sym("mult", e_pf.numel())
            quad_weight = ca.Function("quad_weight", [ocp.s_t, ocp.s_sig, ocp.s_p, mult],
                                      [ca.mtimes(ca.jacobian(e_pf, ocp.s_xq).T, mult)])
            per_row = quad_weight.map(N)(t_end, sig_end, P, ca.vertcat(lam_path_k, w_final_k))
            lam_quad_k = ca.repmat(ca.sum2(per_row), 1, N) - ca.cumsum(per_row, 1) + per_row
        else:
            lam_quad_k = ca.MX(0, N)
        mapped = block.map(N, "thread", 2) if N >= 8 else block.map(N)
        values = mapped(v_all, S0, S1, R0, R1, t_start, steps, P, t_end, sig_end, lam_dyn_k,
                        lam_alg_k, lam_quad_k, lam_path_k, ca.repmat(weight, 1, N), w_final_k)
        return lam_f, lam_g, values

    def _smoothing_hessian(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The smoothing term's constant Hessian (triplets, upper triangle): c (nominal
        du)^2 / spacing per pair of consecutive control values."""
        ocp = self.problem
        nc, o_u = ocp.nc, ocp.nlp_w.numel() - ocp.nc * ocp.n_u_nodes
        si, sj, sv = [np.zeros(0, np.int64)], [np.zeros(0, np.int64)], [np.zeros(0)]
        for i, c in enumerate(ocp.controls):
            if not c.smoothing or ocp.n_u_nodes < 2:
                continue
            spacing = ocp.h if ocp.linear_controls else 0.5 * (ocp.h[:-1] + ocp.h[1:])
            m = np.arange(ocp.n_u_nodes - 1)
            a, b = o_u + m * nc + i, o_u + (m + 1) * nc + i
            wgt = 2.0 * c.smoothing * ocp.u_nominal[i] ** 2 / spacing
            si += [a, b, a]
            sj += [a, b, b]
            sv += [wgt, wgt, -wgt]
        return np.concatenate(si), np.concatenate(sj), np.concatenate(sv)

    def first_derivatives(self, scale: float) -> tuple[ca.Function, ca.Function]:
        """The objective's gradient and the constraints' Jacobian, in SX (the NLP expanded),
        built once per objective scale."""
        ocp = self.problem
        if scale not in self._derivative_cache:
            fg = ca.Function("nlp_fg", [ocp.nlp_w, ocp.P_all],
                             [ocp.objective_expr / scale, ocp.g]).expand()
            x, p = fg.sx_in()
            f, g = fg(x, p)
            self._derivative_cache[scale] = (
                ca.Function("nlp_grad_f", [x, p], [f, ca.gradient(f, x)], ["x", "p"],
                            ["f", "grad_f_x"]),
                ca.Function("nlp_jac_g", [x, p], [g, ca.jacobian(g, x)], ["x", "p"],
                            ["g", "jac_g_x"]))
        return self._derivative_cache[scale]
