"""An independent route from a flattened system to state derivatives, for differential tests.

It uses none of the compiler's stages (no alias elimination, matching, index reduction,
block-triangular order or symbolic solve): the flattened residuals ``F(t, x', x, z, u, p)``
(with each time table as one more equation, its value against its closed form in t)
and their total time derivative ``dF/dt`` (the derivative array of Campbell, 1993) are
solved together by Gauss-Newton with minimum-norm steps for
``y = (x', z, x'', z')`` at given values of the differentiated variables x. Where the DAE
has index at most 2 (constraints between states, as rigid couplings and merged volumes
make), x' and z are uniquely determined by this array even though x'' and z' are not; the
solver checks that uniqueness (the null space of the Jacobian has no component along x'
and z) instead of assuming it.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg

from hydrocomp import time
from hydrocomp.flatten import FlatSystem
from hydrocomp.variables import derivative_symbol


class NaiveRouteError(AssertionError):
    """The naive route found no unique solution at the given point."""


@dataclass
class NaiveSolution:
    derivatives: dict[str, float]  # name of a differentiated variable -> its derivative
    algebraic: dict[str, float]  # name of every other unknown -> its value
    residual: float  # scaled infinity norm of F and dF/dt at the solution
    y: np.ndarray | None = None  # every unknown of the derivative array, for a warm start


class NaiveRoute:
    """Built once per flattened system; `solve` at any number of points."""

    def __init__(self, flat: FlatSystem, given: list[str] | None = None) -> None:
        """`given`: the differentiated variables whose values `solve` takes (default all);
        the values of the others become unknowns, fixed by the constraints among them."""
        self.flat = flat
        name = flat.name_of
        known = {v.sym.element_hash() for v in flat.inputs}
        # A time table is one more equation, its value against its closed form in t (the
        # compiled model takes the value as given, from `TimeTable.__call__`).
        F = ca.vertcat(*[e.residual for e in flat.equations],
                       *[v.sym - tb.expression(time) for v, tb in flat.tables])
        differentiated, derivs = [], []
        for v in flat.variables:
            d = derivative_symbol(v.sym)
            if d is not None and ca.depends_on(F, d):
                differentiated.append(v)
                derivs.append(d)
        diff_hashes = {v.sym.element_hash() for v in differentiated}
        others = [v for v in flat.variables
                  if v.sym.element_hash() not in diff_hashes | known]
        self.diff_names = [name(v.sym) for v in differentiated]
        wanted = set(self.diff_names if given is None else given)
        if not wanted <= set(self.diff_names):
            raise NaiveRouteError(f"not differentiated in the flattened system: "
                                  f"{sorted(wanted - set(self.diff_names))}")
        given_k = [k for k, n in enumerate(self.diff_names) if n in wanted]
        free_k = [k for k, n in enumerate(self.diff_names) if n not in wanted]
        self.given_names = [self.diff_names[k] for k in given_k]
        self.free_names = [self.diff_names[k] for k in free_k]
        self.alg_names = [name(v.sym) for v in others]
        self.input_names = [name(v.sym) for v in flat.inputs]
        x = ca.vertcat(*[v.sym for v in differentiated]) if differentiated else ca.SX(0, 1)
        dx = ca.vertcat(*derivs) if derivs else ca.SX(0, 1)
        z = ca.vertcat(*[v.sym for v in others]) if others else ca.SX(0, 1)
        ddx = ca.SX.sym("ddx", x.numel())
        dz = ca.SX.sym("dz", z.numel())
        u = ca.vertcat(*[v.sym for v in flat.inputs]) if flat.inputs else ca.SX(0, 1)
        p = ca.vertcat(*[pv.sym for pv in flat.parameters]) if flat.parameters \
            else ca.SX(0, 1)
        # Total time derivative along (x, x', z) with the inputs held constant.
        dF = (ca.jtimes(F, x, dx) + ca.jtimes(F, dx, ddx) + ca.jtimes(F, z, dz)
              + ca.jacobian(F, time))
        G = ca.vertcat(F, dF)
        x_given = ca.vertcat(*[x[k] for k in given_k]) if given_k else ca.SX(0, 1)
        x_free = ca.vertcat(*[x[k] for k in free_k]) if free_k else ca.SX(0, 1)
        y = ca.vertcat(dx, z, ddx, dz, x_free)
        self.n_dx, self.n_z, self.n_free = x.numel(), z.numel(), len(free_k)
        jac = ca.jacobian(G, y)
        self.function = ca.Function("naive", [y, x_given, u, p, time], [G, jac])
        # dG/dx at fixed y: with dG/dy it gives the derivatives' sensitivity to the state
        # (implicit function theorem), the exact Jacobian an implicit integrator needs.
        self.state_jacobian = ca.Function("naive_dx", [y, x_given, u, p, time],
                                          [ca.densify(ca.jacobian(G, x_given))])
        self.jac_rows, self.jac_cols = (np.array(a, dtype=int)
                                        for a in jac.sparsity().get_triplet())
        self.jac_shape = jac.shape
        nominal = [max(v.nominal, 1e-300) for v in differentiated]
        self.scale = np.concatenate([
            np.array(nominal) * 10.0, [max(v.nominal, 1e-300) for v in others],
            np.array(nominal) * 100.0, [max(v.nominal, 1e-300) * 10.0 for v in others],
            [nominal[k] for k in free_k]])
        self.z_start = np.array([v.start for v in others], dtype=float)
        self.free_start = np.array([differentiated[k].start for k in free_k], dtype=float)
        self.p = np.array([pv.value for pv in flat.parameters], dtype=float)
        self.checked_uniqueness = False

    def solve(self, x: dict[str, float], u: dict[str, float], t: float = 0.0,
              y_guess: np.ndarray | None = None, max_iter: int = 60,
              tolerance: float = 1e-10) -> NaiveSolution:
        xv = np.array([x[n] for n in self.given_names], dtype=float)
        uv = np.array([u[n] for n in self.input_names], dtype=float)
        n = self.scale.size
        if y_guess is None:
            y_guess = np.zeros(n)
            y_guess[self.n_dx:self.n_dx + self.n_z] = self.z_start
            if self.n_free:
                y_guess[-self.n_free:] = self.free_start
        y = np.array(y_guess, dtype=float)

        def evaluate(y: np.ndarray):
            """Residuals and Jacobian scaled by rows, columns scaled by the larger of the
            nominal value and the current magnitude of each unknown; also the row scales."""
            G, nz = self.function(y, xv, uv, self.p, t)
            J = np.zeros(self.jac_shape)
            J[self.jac_rows, self.jac_cols] = nz.nonzeros()
            D = np.maximum(self.scale, np.abs(y))
            J *= D[None, :]
            row = np.abs(J).max(axis=1)
            row[row == 0] = 1.0
            return G.full().ravel(), J / row[:, None], D, row

        G, J, D, row = evaluate(y)
        norm = np.abs(G / row).max(initial=0.0)
        refinements = 0
        for _ in range(max_iter):
            # Converged in the scaled residual, a few more full steps refine the unknowns
            # whose rows are dominated by large coefficients (a gear ratio times a speed
            # derivative): their residual is already below 1e-13 of the row, their error
            # not yet below 1e-13 of their own scale.
            refining = norm < 1e-13
            if norm == 0 or (refining and refinements == 3):
                break
            refinements += refining
            step = D * scipy.linalg.lstsq(J, -G / row, cond=1e-13, lapack_driver="gelsy")[0]
            # Backtracking on the sum of squares in this iterate's row scaling, for which
            # the Gauss-Newton step is a descent direction.
            merit = np.sum((G / row) ** 2)
            lam = 1.0
            while True:
                G_new, J_new, D_new, row_new = evaluate(y + lam * step)
                merit_new = np.sum((G_new / row) ** 2)
                if refining or (np.isfinite(merit_new) and (merit_new < merit or lam < 1e-6)):
                    break
                lam /= 4
            if refining and not merit_new <= merit:
                break
            converged_step = np.all(np.abs(lam * step) <= 1e-15 * D)
            y, G, J, D, row = y + lam * step, G_new, J_new, D_new, row_new
            norm = np.abs(G / row).max(initial=0.0)
            if converged_step:
                break
        if not norm < tolerance:
            raise NaiveRouteError(f"no solution of F = 0, dF/dt = 0 (scaled residual {norm:.3g})")
        if not self.checked_uniqueness:
            self._check_uniqueness(J)
            self.checked_uniqueness = True
        k = self.n_dx + self.n_z
        algebraic = dict(zip(self.alg_names, y[self.n_dx:k]))
        if self.n_free:
            algebraic.update(zip(self.free_names, y[-self.n_free:]))
        return NaiveSolution(dict(zip(self.diff_names, y[:self.n_dx])), algebraic, norm, y)

    def derivative_jacobian(self, solution: NaiveSolution, x: dict[str, float],
                            u: dict[str, float], t: float = 0.0) -> np.ndarray:
        """d x'/d x of the given differentiated variables at a solution: rows and columns
        in the order of `given_names` (least squares through the derivative array, whose
        null space leaves x' unchanged)."""
        xv = np.array([x[n] for n in self.given_names], dtype=float)
        uv = np.array([u[n] for n in self.input_names], dtype=float)
        _, nz = self.function(solution.y, xv, uv, self.p, t)
        J = np.zeros(self.jac_shape)
        J[self.jac_rows, self.jac_cols] = nz.nonzeros()
        Jx = np.array(self.state_jacobian(solution.y, xv, uv, self.p, t), dtype=float)
        if Jx.size == 0:
            return np.zeros((len(self.given_names), len(self.given_names)))
        dy = scipy.linalg.lstsq(J, -Jx, cond=1e-13, lapack_driver="gelsd")[0]
        rows = [self.diff_names.index(n) for n in self.given_names]
        return dy[rows, :]

    def _check_uniqueness(self, J: np.ndarray) -> None:
        """No null direction of the derivative array's Jacobian may move x' or z (checked
        at the first point: the rank is structural away from singular points)."""
        _, sigma, vt = np.linalg.svd(J)
        # Rank below the solver's own cut-off (lstsq, cond 1e-13) only where the gap is wide:
        # two gears of ratios 63 and 72 in series leave a determined direction at 1e-10 of
        # the largest singular value, the null directions sit at rounding (1e-16).
        rank = int(np.sum(sigma > sigma[0] * 1e-12)) if sigma.size else 0
        null = vt[rank:]
        k = self.n_dx + self.n_z
        # x' and z, and the values of the differentiated variables not given, must be fixed.
        must = np.r_[np.arange(k), np.arange(null.shape[1] - self.n_free, null.shape[1])]
        if null.size and np.abs(null[:, must]).max() > 1e-7:
            loose = int(must[np.argmax(np.abs(null[:, must]).max(axis=0))])
            label = (f"der({self.diff_names[loose]})" if loose < self.n_dx
                     else self.alg_names[loose - self.n_dx] if loose < k
                     else self.free_names[loose - null.shape[1] + self.n_free])
            raise NaiveRouteError(f"the derivative array does not determine {label}")
