"""The problem statement in the transcription's terms: the controls, the other inputs'
and the references' segments, the states split into collocated and quadrature ones, every
variable scaled by its nominal value, and the objective, path rows and their bounds as
expressions of one scaled point (time, states, algebraics, controls, signals, parameters).
Both transcriptions build on this; neither is known here."""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import casadi as ca
import numpy as np

from ..component import TimeTable
from ..model import Model
from .terms import (
    Constraint,
    Control,
    Final,
    Integral,
    Objective,
    Path,
    PointConstraint,
    Signal,
    _bound_on_grid,
    _segments,
)


class ProblemStatement:
    """The validated problem and its scaled point expressions (the arguments are those of
    `OptimalControlProblem`, which builds on this)."""

    def __init__(self, model: Model, t_grid: Sequence[float], *,
                 controls: Sequence[str | Control], objective: Objective,
                 constraints: Sequence[Constraint] = (),
                 initial: Mapping[str, float] | None = None,
                 inputs: Mapping[str, Signal] | None = None,
                 parameters: Mapping[str, float] | None = None, degree: int = 3,
                 method: str = "collocation", objective_scale: float | None = None,
                 solver_options: Mapping[str, Any] | None = None) -> None:
        self.model = model
        grid = np.asarray(t_grid, dtype=float).ravel()
        if grid.size < 2 or np.any(np.diff(grid) <= 0) or not np.all(np.isfinite(grid)):
            raise ValueError("optimal_control: t_grid needs at least two strictly increasing "
                             "finite times")
        self.grid = grid
        self.N = grid.size - 1
        self.h = np.diff(grid)
        if method not in ("collocation", "single_shooting"):
            raise ValueError(f"method must be 'collocation' or 'single_shooting', got "
                             f"{method!r}")
        self.method = method
        if not (isinstance(degree, int) and 1 <= degree <= 9):
            raise ValueError(f"degree must be an integer from 1 to 9, got {degree!r}")
        self.degree = degree
        self.p_values = model.parameter_vector(dict(parameters or {}))
        self.parameters = dict(parameters or {})
        self.initial = dict(initial or {})
        x0, z0 = model.initial_values(self.initial)
        self.x_start, self.z_start = x0, z0
        self.objective_scale = objective_scale
        self.solver_options = dict(solver_options or {})

        self.inputs = dict(inputs or {})
        self.constraints = list(constraints)
        self._setup_controls(controls)
        self._setup_signals(self.inputs)
        self._setup_states()
        self.objective_terms = list(objective) if isinstance(objective, (list, tuple)) \
            else [objective]
        if not self.objective_terms:
            raise ValueError("optimal_control: the objective has no terms")
        self._setup_expressions()

    def _setup_controls(self, controls: Sequence[str | Control]) -> None:
        model = self.model
        specs = [c if isinstance(c, Control) else Control(str(c)) for c in controls]
        if not specs:
            raise ValueError("optimal_control: give at least one control")
        self.controls: list[Control] = []
        lower, upper = [], []
        for c in specs:
            if c.name not in model.input_names:
                raise KeyError(f"optimal_control: {c.name!r} is not an input of model "
                               f"{model.name!r}; its inputs are {model.input_names}")
            if c.interpolation not in ("constant", "linear"):
                raise ValueError(f"control {c.name!r}: interpolation must be 'constant' or "
                                 f"'linear', got {c.interpolation!r}")
            info = model.info(c.name)
            lo = float(info.min if c.lower is None else c.lower)
            hi = float(info.max if c.upper is None else c.upper)
            if not lo <= hi:
                raise ValueError(f"control {c.name!r}: lower bound {lo} above upper {hi}")
            if c.max_rate is not None and not c.max_rate > 0:
                raise ValueError(f"control {c.name!r}: max_rate must be > 0, got "
                                 f"{c.max_rate!r}")
            self.controls.append(c)
            lower.append(lo)
            upper.append(hi)
        names = [c.name for c in self.controls]
        if len(set(names)) != len(names):
            raise ValueError(f"optimal_control: a control is given twice: {names}")
        self.control_index = [model.input_names.index(n) for n in names]
        # Decision variables are controls divided by their nominal values (as states are):
        # IPOPT's bound relaxation and tolerances are absolute.
        nominal = np.array([model.info(n).nominal or 1.0 for n in names])
        self.u_nominal = np.where(nominal > 0, nominal, 1.0)
        self.u_lower = np.array(lower) / self.u_nominal
        self.u_upper = np.array(upper) / self.u_nominal
        # All controls share one interpolation (the transcription is simpler and they are
        # usually alike); mixed requests are refused rather than approximated.
        kinds = {c.interpolation for c in self.controls}
        if len(kinds) > 1:
            raise ValueError("optimal_control: all controls need the same interpolation, got "
                             f"{sorted(kinds)}")
        self.linear_controls = kinds == {"linear"}
        self.nc = len(self.controls)
        self.n_u_nodes = self.N + 1 if self.linear_controls else self.N

    def _setup_signals(self, inputs: dict[str, Signal]) -> None:
        model = self.model
        control_names = {c.name for c in self.controls}
        unknown = [k for k in inputs if k not in model.input_names]
        if unknown:
            raise KeyError(f"optimal_control: model {model.name!r} has no input(s) {unknown}; "
                           f"its inputs are {model.input_names}")
        clash = sorted(set(inputs) & control_names)
        if clash:
            raise ValueError(f"optimal_control: {clash} are controls and cannot also be given "
                             f"as inputs")
        self.other_index = [k for k, n in enumerate(model.input_names) if n not in control_names]
        self.other_specs: list[Signal] = [inputs.get(model.input_names[k], float(model.u0[k]))
                                          for k in self.other_index]
        signals = self.other_specs + list(model.tables)
        self._signals = signals
        self.n_sig = len(signals)
        self.sig_c0, self.sig_c1 = self._signal_segments()
        inner = self.grid[1:-1]
        for spec in signals:
            if isinstance(spec, TimeTable):
                bps = spec.breakpoints
                bps = bps[(bps > self.grid[0]) & (bps < self.grid[-1])]
                off = bps[np.min(np.abs(bps[:, None] - inner[None, :]), axis=1,
                                 initial=np.inf) > 1e-9 * max(1.0, abs(self.grid[-1]))] \
                    if inner.size else bps
                if off.size:
                    warnings.warn(f"optimal_control: time-table breakpoints {off[:5]} are not "
                                  f"on the grid; the table is linearized over those intervals",
                                  stacklevel=4)

    def _signal_segments(self) -> tuple[np.ndarray, np.ndarray]:
        c0 = np.zeros((self.n_sig, self.N))
        c1 = np.zeros((self.n_sig, self.N))
        for k, spec in enumerate(self._signals):
            c0[k], c1[k] = _segments(spec, self.grid)
        return c0, c1

    def _setup_states(self) -> None:
        model = self.model
        rhs = ca.vertcat(model.ode, model.alg)
        # A state bounded along the path is collocated even if nothing depends on it: as a
        # quadrature its value at a grid point is a sum over all earlier intervals, and its
        # constraint rows would fill the Jacobian's lower triangle (N^2 entries).
        path = []
        for c in self.constraints:
            # An unknown name is reported with the constraint in _setup_expressions.
            if isinstance(c, Path) and c.name in model.observable_names:
                path.append(model.expression(c.name))
        rhs = ca.vertcat(rhs, *path)
        used = set(ca.jacobian_sparsity(rhs, model.x).get_triplet()[1]) if model.nx else set()
        # So is a state with a declared range (a pressure above -1 atm): the collocated
        # values are bounded by it (_add_common_constraints).
        used |= {k for k, n in enumerate(model.state_names)
                 if np.isfinite(model.info(n).min) or np.isfinite(model.info(n).max)}
        self.dyn = [k for k in range(model.nx) if k in used]
        self.quad = [k for k in range(model.nx) if k not in used]
        self.nd, self.nq, self.nz = len(self.dyn), len(self.quad), model.nz
        nominal = np.array([model.info(n).nominal or 1.0 for n in model.state_names])
        self.x_nominal = np.where(nominal > 0, nominal, 1.0)
        z_nom = np.array([model.info(n).nominal or 1.0 for n in model.algebraic_names])
        self.z_nominal = np.where(z_nom > 0, z_nom, 1.0)
        # Symbols of a point: time, dynamic states, algebraic, controls, other signals,
        # quadratures, parameters.
        self.s_t = ca.SX.sym("t")
        self.s_xd = ca.SX.sym("xd", self.nd)
        self.s_xq = ca.SX.sym("xq", self.nq)
        self.s_z = ca.SX.sym("z", self.nz)
        self.s_uc = ca.SX.sym("uc", self.nc)
        self.s_sig = ca.SX.sym("sig", self.n_sig)
        self.s_p = ca.SX.sym("p", model.n_parameters)
        x_full = [None] * model.nx
        for i, k in enumerate(self.dyn):
            x_full[k] = self.s_xd[i] * self.x_nominal[k]
        for i, k in enumerate(self.quad):
            x_full[k] = self.s_xq[i] * self.x_nominal[k]
        u_full = [None] * model.nu
        for i, k in enumerate(self.control_index):
            u_full[k] = self.s_uc[i] * self.u_nominal[i]
        for i, k in enumerate(self.other_index):
            u_full[k] = self.s_sig[i]
        n_other = len(self.other_index)
        table = [self.s_sig[n_other + i] for i in range(model.table_u.numel())]
        self._point_old = [model.t, model.x, model.z, model.u, model.table_u, model.p]
        self._point_new = [self.s_t, ca.vertcat(*x_full) if x_full else ca.SX(0, 1),
                           self.s_z * ca.DM(self.z_nominal) if self.nz else ca.SX(0, 1),
                           ca.vertcat(*u_full) if u_full else ca.SX(0, 1),
                           ca.vertcat(*table) if table else ca.SX(0, 1), self.s_p]

    def _at_point(self, expr: ca.SX) -> ca.SX:
        """An expression of the model's symbols in the problem's scaled point symbols."""
        return ca.substitute([expr], self._point_old, self._point_new)[0]

    def _named(self, name: str) -> ca.SX:
        try:
            return self._at_point(self.model.expression(name))
        except KeyError as exc:
            raise KeyError(f"optimal_control: {exc.args[0]}") from None

    def _setup_expressions(self) -> None:
        model = self.model
        nom = self.x_nominal
        ode = self._at_point(model.ode)
        self.e_ode_d = ca.vertcat(*[ode[k] / nom[k] for k in self.dyn]) if self.nd \
            else ca.SX(0, 1)
        self.e_ode_q = ca.vertcat(*[ode[k] / nom[k] for k in self.quad]) if self.nq \
            else ca.SX(0, 1)
        self.e_alg = self._at_point(model.alg)
        # Integral objective terms: integrands of the point, with the reference as a signal.
        self.s_ref = ca.SX.sym("ref", len(self.objective_terms))
        integrands, finals = [], []
        for i, term in enumerate(self.objective_terms):
            if not isinstance(term, (Integral, Final)):
                raise TypeError(f"optimal_control: objective terms are Integral or Final, got "
                                f"{term!r}")
            if term.power not in (1, 2):
                raise ValueError(f"objective term {term.name!r}: power must be 1 or 2, got "
                                 f"{term.power!r}")
            v = self._named(term.name)
            if isinstance(term, Integral):
                if self.nq and ca.depends_on(v, self.s_xq):
                    raise ValueError(f"objective: Integral({term.name!r}) depends on a "
                                     f"quadrature state; integrate its derivative instead")
                integrands.append(term.weight * (v - self.s_ref[i]) ** term.power)
            else:
                finals.append(term.weight * (v - term.reference) ** term.power)
        self.ref_c0, self.ref_c1 = self._reference_segments()
        self.e_integrand = ca.sum1(ca.vertcat(*integrands)) if integrands else ca.SX(0)
        self.e_final = ca.sum1(ca.vertcat(*finals)) if finals else ca.SX(0)
        # Path constraints: values at the grid points, scaled by the variable's nominal.
        rows, labels = [], []
        for c in self.constraints:
            if not isinstance(c, (Path, PointConstraint)):
                raise TypeError(f"optimal_control: constraints are Path or PointConstraint, "
                                f"got {c!r}")
            try:
                scale = self.model.info(c.name).nominal or 1.0
            except KeyError:
                scale = 1.0
            rows.append(self._named(c.name) / scale)
            labels.append(c.name)
        self.path_labels = labels
        self.path_scale = np.array([self.model.info(n).nominal or 1.0 if n in
                                    self.model.observable_names else 1.0 for n in labels])
        self.e_path = ca.vertcat(*rows) if rows else ca.SX(0, 1)
        self.path_lower, self.path_upper = self._path_bounds()
        # Everything observable, for the result.
        self.e_observe = self._at_point(ca.vertcat(*[model.expression(n)
                                                     for n in model.observable_names]))
        point = [self.s_t, self.s_xd, self.s_xq, self.s_z, self.s_uc, self.s_sig, self.s_p]
        names = ["t", "xd", "xq", "z", "uc", "sig", "p"]
        self.f_end = ca.Function("end_point", point, [self.e_path, self.e_final], names,
                                 ["path", "final"])
        self.f_observe = ca.Function("observe", point, [self.e_observe], names, ["v"])

    def _reference_segments(self) -> tuple[np.ndarray, np.ndarray]:
        c0 = np.zeros((len(self.objective_terms), self.N))
        c1 = np.zeros_like(c0)
        for i, term in enumerate(self.objective_terms):
            if isinstance(term, Integral):
                c0[i], c1[i] = _segments(term.reference, self.grid)
        return c0, c1

    def _path_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of the path rows at the grid points after the first,
        scaled by the variables' nominal values (rows x N)."""
        lower, upper = [], []
        for c, scale in zip(self.constraints, self.path_scale):
            if isinstance(c, PointConstraint):
                k = int(np.argmin(np.abs(self.grid - c.time)))
                if abs(self.grid[k] - c.time) > 1e-9 * max(1.0, abs(self.grid[-1])) or k == 0:
                    raise ValueError(f"constraint on {c.name!r} at t = {c.time:g} s: the time "
                                     f"must be a grid point after the first")
                lo = np.full(self.N + 1, -np.inf)
                hi = np.full(self.N + 1, np.inf)
                lo[k], hi[k] = c.lower, c.upper
            else:
                lo = _bound_on_grid(c.lower, self.grid, f"constraint on {c.name!r}")
                hi = _bound_on_grid(c.upper, self.grid, f"constraint on {c.name!r}")
            if np.any(lo[1:] > hi[1:]):
                k = int(np.argmax(lo[1:] > hi[1:])) + 1
                raise ValueError(f"constraint on {c.name!r}: lower bound {lo[k]} above upper "
                                 f"{hi[k]} at t = {self.grid[k]:g} s")
            lower.append(lo[1:] / scale)
            upper.append(hi[1:] / scale)
        n = len(self.constraints)
        return np.array(lower).reshape(n, self.N), np.array(upper).reshape(n, self.N)

    def _default_objective_scale(self) -> float:
        """Each term at its variables' nominal size: weight n^power (times the horizon for
        an integral)."""
        total = 0.0
        for term in self.objective_terms:
            try:
                nominal = self.model.info(term.name).nominal or 1.0
            except KeyError:
                nominal = 1.0
            size = abs(term.weight) * abs(nominal) ** term.power
            if isinstance(term, Integral):
                size *= self.grid[-1] - self.grid[0]
            total += size
        return total if total > 0 else 1.0

    def _control_default(self, c: Control, i: int) -> float:
        value = c.guess if isinstance(c.guess, (int, float)) else \
            self.model.u0[self.control_index[i]]
        return float(value)
