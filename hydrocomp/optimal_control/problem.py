# Longer than the other kernel modules on purpose: the problem statement, both transcriptions
# (collocation, single shooting) and the failure report share one scaled variable layout.
"""Optimal control of a compiled model: the semi-explicit DAE optimized directly.

`optimal_control(model, t_grid, controls=..., objective=..., constraints=...)` chooses some of
the model's inputs on a time grid so as to minimize an objective built from named variables,
subject to path constraints on named variables, and solves the problem with IPOPT
(`casadi.nlpsol`, exact first derivatives; the second, exact or projected per interval).

Transcription (``method="collocation"``, the default): on every grid interval the
differential states are polynomials through Radau points of the chosen degree (stiffly
accurate, so a stiff hydraulic capacitance on a coarse grid is no trouble), the algebraic
equations hold at every collocation point, and the interval equations are one CasADi
Function mapped over all intervals. The Hessian of the Lagrangian is assembled the same way
(`OptimalControlProblem.interval_hessian`): one interval's Hessian, compiled to C on long
grids, mapped, and summed into the global pattern; by default (`DEFAULT_HESSIAN`) the
solve begins with every block projected onto the positive semidefinite matrices. Sharp
component laws give the exact blocks strong negative curvature, against which IPOPT's own
remedy (a multiple of the identity added to the whole matrix) makes every step tiny; the
projection acts where the curvature is. The optimality conditions tested stay exact
(`HESSIANS` lists the choices). States
that nothing else depends on (energy integrals, an angle) are *quadratures*: they are not
decision variables but sums of the collocation quadrature over the intervals, so a model
with ten energy accounts costs no more than one without them.

``method="single_shooting"`` integrates the model with SUNDIALS over each interval (the
controls are then the only decision variables, and IPOPT uses a limited-memory Hessian); it
is the baseline the collocation solve is measured against.

Other inputs follow their given values (a constant, a callable of time or a `TimeTable`),
time tables inside the model theirs. A table's breakpoint should lie on the grid (a held
step in the middle of an interval is smeared over it); one that does not is warned about.

The model's parameters, the initial states, the other inputs' and the references'
segments and the grid's time offset are parameters of the NLP, not constants in it: one
solver serves a re-solve with other parameter values (`solve(parameters=...)`), a
`continuation` through neighbouring problems, and a horizon moved along in time (`shift`,
the receding horizon of `hydrocomp.mpc`). `replay` integrates given controls with SUNDIALS,
independently of the transcription: the check that a transcribed optimum is what the model
does with its controls, and the feasible start a bound is compared with.

Infeasibility and non-convergence raise `OptimalControlError`, which names the constraints
violated and the times where they are violated, and carries the result at the best iterate:
for an infeasible problem the trajectory that satisfies the model equations exactly and
violates the path constraints least (an elastic re-solve, L1 penalty), otherwise the
iterate of least constraint violation that IPOPT visited.
"""

from __future__ import annotations

import time as _time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Union

import casadi as ca
import numpy as np
import scipy.sparse as sp

from ..component import TimeTable
from ..errors import HydrocompError
from ..model import Model
from ..simulate import SimulationResult, jit_options, simulate

Signal = Union[float, Callable[[float], float], TimeTable]
Bound = Union[float, Sequence[float], np.ndarray, Callable[[float], float], TimeTable]


class OptimalControlError(HydrocompError):
    """The NLP did not converge or is infeasible; `result` holds the best iterate found."""

    def __init__(self, message: str, result: OptimalControlResult) -> None:
        super().__init__(message)
        self.result = result


# ------------------------------------------------------------------------ problem parts
@dataclass(frozen=True)
class Control:
    """A model input chosen by the optimizer.

    Attributes:
        name: the model input.
        lower, upper: bounds in the input's unit; None takes the input's declared range.
        interpolation: "constant" (one value per interval) or "linear" (values at the grid
            points, linear in between).
        max_rate: optional limit on |du/dt| [input unit per s], between grid values.
        smoothing: optional weight of ``integral (du/dt)^2 dt`` added to the objective
            [objective unit s / (input unit)^2], with du/dt taken between grid values; a
            small weight regularizes flat optima (chattering controls) at a cost in the
            objective that the result reports (`stats["smoothing_cost"]`).
        guess: start value (or a signal of time) for the initial simulation.
    """

    name: str
    lower: float | None = None
    upper: float | None = None
    interpolation: str = "constant"
    max_rate: float | None = None
    smoothing: float = 0.0
    guess: Signal | None = None


@dataclass(frozen=True)
class Integral:
    """Objective term ``weight * integral over the horizon of (v - reference)^power``."""

    name: str
    weight: float = 1.0
    reference: Signal = 0.0
    power: int = 1


@dataclass(frozen=True)
class Final:
    """Objective term ``weight * (v(t_end) - reference)^power``."""

    name: str
    weight: float = 1.0
    reference: float = 0.0
    power: int = 1


@dataclass(frozen=True)
class Path:
    """``lower(t) <= v(t) <= upper(t)`` for a named variable at every grid point after the
    first. A bound is a number, an array over the grid (length N + 1), a callable of time or
    a `TimeTable`; infinite entries impose nothing."""

    name: str
    lower: Bound = -np.inf
    upper: Bound = np.inf

    @staticmethod
    def at(name: str, time: float, lower: float = -np.inf, upper: float = np.inf,
           ) -> PointConstraint:
        """A bound at one grid point only (a target to reach at a given time)."""
        return PointConstraint(name, float(time), lower, upper)


@dataclass(frozen=True)
class PointConstraint:
    """``lower <= v(time) <= upper`` at one grid point."""

    name: str
    time: float
    lower: float = -np.inf
    upper: float = np.inf


Objective = Union[Integral, Final, Sequence[Union[Integral, Final]]]
Constraint = Union[Path, PointConstraint]


@dataclass
class Violation:
    """A constraint violated (or, for `active`, binding) at one time."""

    constraint: str
    time: float
    value: float
    lower: float
    upper: float

    @property
    def amount(self) -> float:
        return float(max(self.lower - self.value, self.value - self.upper, 0.0))

    def __str__(self) -> str:
        return (f"{self.constraint} at t = {self.time:g} s: {self.value:.6g} outside "
                f"[{self.lower:.6g}, {self.upper:.6g}]")


@dataclass
class OptimalControlResult:
    """The optimal trajectories on the grid and the solver's account.

    ``result["name"]`` gives any observable variable at the grid points (controls as their
    value at the end of each interval, the left limit, and at t0 their first value).
    `controls` holds the decision values themselves (N per-interval values or N + 1 nodal
    values). `stats` has IPOPT's return status, iteration count, wall and solver time and
    the problem size.
    """

    t: np.ndarray
    objective: float
    success: bool
    status: str
    controls: dict[str, np.ndarray]
    stats: dict[str, Any]
    violations: list[Violation] = field(default_factory=list)
    active: dict[str, list[float]] = field(default_factory=dict)
    _values: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    #: The NLP's primal and dual solution, for a warm start (`OptimalControlProblem.solve`).
    _w: np.ndarray | None = field(default=None, repr=False)
    _lam_x: np.ndarray | None = field(default=None, repr=False)
    _lam_g: np.ndarray | None = field(default=None, repr=False)

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time":
            return self.t
        try:
            return self._values[name]
        except KeyError:
            raise KeyError(f"no trajectory named {name!r}") from None

    def __contains__(self, name: str) -> bool:
        return name in self._values

    @property
    def names(self) -> list[str]:
        return list(self._values)

    def final(self, name: str) -> float:
        return float(self[name][-1])


# --------------------------------------------------------------------------- signals
def _segments(spec: Signal, grid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(c0, c1) per interval such that the signal is c0 + c1 (t - t_k) on (t_k, t_k+1)."""
    starts, ends = grid[:-1], grid[1:]
    if isinstance(spec, TimeTable):
        mid = 0.5 * (starts + ends)
        slope = spec.slope(mid)
        return spec(mid) - slope * (mid - starts), slope
    if callable(spec):
        values = np.array([float(spec(float(t))) for t in grid])
        if not np.all(np.isfinite(values)):
            raise ValueError(f"signal {spec!r} is not finite on the grid")
        return values[:-1], np.diff(values) / np.diff(grid)
    value = float(spec)
    if not np.isfinite(value):
        raise ValueError(f"signal value {spec!r} is not finite")
    return np.full(starts.size, value), np.zeros(starts.size)


def control_nodes(source: SimulationResult | OptimalControlResult, names: Sequence[str],
                  t_grid: Sequence[float], interpolation: str = "constant"
                  ) -> dict[str, np.ndarray]:
    """Control values on a grid taken from a trajectory: at the interval midpoints for
    held controls (N values), at the grid points for linear ones (N + 1 values)."""
    grid = np.asarray(t_grid, dtype=float).ravel()
    times = grid if interpolation == "linear" else 0.5 * (grid[:-1] + grid[1:])
    return {n: np.interp(times, source["time"], source[n]) for n in names}


def replay(model: Model, t_grid: Sequence[float], controls: Mapping[str, np.ndarray], *,
           interpolation: str = "constant", inputs: Mapping[str, Signal] | None = None,
           initial: Mapping[str, float] | None = None,
           parameters: Mapping[str, float] | None = None, rtol: float = 1e-8,
           atol: float = 1e-8, t_out: Sequence[float] | None = None) -> SimulationResult:
    """The model simulated by SUNDIALS (not by the transcription) with control values on
    the grid: held over each interval (N values per control) or linear between the grid
    points (N + 1 values). Output at the grid points (or at the times `t_out` [s], from
    the grid's first). A trajectory that a transcribed problem can represent exactly, up to
    its discretization error: the feasible point a bound is compared with.

    Raises:
        ValueError: a control's value count does not fit the grid and interpolation.
        SimulationError: the integration failed (it carries the partial result).
    """
    grid = np.asarray(t_grid, dtype=float).ravel()
    if interpolation not in ("constant", "linear"):
        raise ValueError(f"replay: interpolation must be 'constant' or 'linear', got "
                         f"{interpolation!r}")
    n = grid.size if interpolation == "linear" else grid.size - 1
    tables: dict[str, Signal] = dict(inputs or {})
    for name, values in controls.items():
        values = np.asarray(values, dtype=float).ravel()
        if values.size != n:
            raise ValueError(f"replay: control {name!r} needs {n} values on a grid of "
                             f"{grid.size} points ({interpolation}), got {values.size}")
        tables[name] = TimeTable(grid, values, "linear") if interpolation == "linear" \
            else TimeTable(grid[:-1], values, "hold")
    out = grid if t_out is None else np.asarray(t_out, dtype=float).ravel()
    if out[0] != grid[0] or out[-1] > grid[-1]:
        # The simulation starts at the first output time, with the initial state.
        raise ValueError(f"replay: t_out must start at the grid's first time {grid[0]:g} s "
                         f"and end within it ({grid[-1]:g} s), got [{out[0]:g}, {out[-1]:g}]")
    return simulate(model, t=out, inputs=tables, initial=initial, parameters=parameters,
                    rtol=rtol, atol=atol)


def _bound_on_grid(bound: Bound, grid: np.ndarray, what: str) -> np.ndarray:
    if isinstance(bound, TimeTable):
        return np.asarray(bound(grid), dtype=float)
    if callable(bound):
        return np.array([float(bound(float(t))) for t in grid])
    arr = np.asarray(bound, dtype=float)
    if arr.ndim == 0:
        return np.full(grid.size, float(arr))
    if arr.shape != grid.shape:
        raise ValueError(f"{what}: a bound array needs one value per grid point "
                         f"({grid.size}), got shape {arr.shape}")
    return arr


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


# --------------------------------------------------------------------------- the problem
class OptimalControlProblem:
    """A transcribed optimal-control problem of a compiled `Model` (see the module text).

    Args:
        model: the compiled model.
        t_grid: the control grid [s], strictly increasing (N + 1 points).
        controls: the inputs chosen by the optimizer (names or `Control`s).
        objective: an `Integral`, a `Final` or a list of them (minimized).
        constraints: `Path` and `PointConstraint`s on named variables.
        initial: initial values of states by name (the others take their start values);
            all initial states are fixed.
        inputs: values of the other model inputs (constant, callable, `TimeTable`); inputs
            not given keep their start value.
        parameters: parameter overrides by name.
        degree: number of Radau collocation points per interval.
        method: "collocation" or "single_shooting".
        warm_start: a `SimulationResult` (or an earlier `OptimalControlResult`) to start
            from; without it the model is simulated with the controls' guesses.
        objective_scale: the objective is divided by this inside the NLP (default: its
            nominal size, see `_default_objective_scale`).
        solver_options: IPOPT options (``{"max_iter": 500}``), nlpsol options, and
            ``"hessian"`` (one of `HESSIANS`; where the Lagrangian does not separate by
            interval, CasADi's) with ``"compile"`` (the interval Hessian compiled to C;
            default from `COMPILE_FROM_INTERVALS` intervals on).
    """

    def __init__(self, model: Model, t_grid: Sequence[float], *,
                 controls: Sequence[str | Control], objective: Objective,
                 constraints: Sequence[Constraint] = (),
                 initial: Mapping[str, float] | None = None,
                 inputs: Mapping[str, Signal] | None = None,
                 parameters: Mapping[str, float] | None = None, degree: int = 3,
                 method: str = "collocation",
                 warm_start: SimulationResult | OptimalControlResult | None = None,
                 objective_scale: float | None = None,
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
        # Parameters are NLP parameters: a re-solve with other values (a continuation in a
        # smoothing width, a sweep) reuses the transcription and the solver.
        self.P = ca.MX.sym("p", model.n_parameters)
        self._grid_base = self.grid.copy()
        self._data_symbols()
        self._solvers: dict[Any, tuple[ca.Function, _Tracker]] = {}
        self._block_cache: dict[bool, tuple[ca.Function, np.ndarray, np.ndarray,
                                            np.ndarray]] = {}
        self._callbacks: list[ca.Callback] = []  # alive as long as their solvers
        self._derivative_cache: dict[float, tuple[ca.Function, ca.Function]] = {}
        self._separable: bool | None = None
        wall = _time.perf_counter()
        if method == "collocation":
            self._transcribe_collocation()
        else:
            self._transcribe_shooting()
        self._add_common_constraints()
        self.build_time = _time.perf_counter() - wall
        self._warm_start = warm_start

    # ------------------------------------------------------------------ set-up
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
                                  stacklevel=3)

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

    # ------------------------------------------------------------------ transcriptions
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

    # ------------------------------------------------------------------ NLP access
    @property
    def nlp(self) -> dict[str, ca.MX]:
        """The NLP as ``{"x", "f", "g"}`` (unscaled objective) at the problem's parameter
        values, e.g. for derivative checks."""
        f, g = ca.substitute([self.objective_expr, self.g], [self.P_all],
                             [ca.DM(self._data(self.p_values))])
        return {"x": self.nlp_w, "f": f, "g": g}

    def shift(self, t_start: float, states: Mapping[str, float] | None = None) -> None:
        """Move the horizon to start at `t_start` [s], with the same spacing, from the given
        state values (states not named keep theirs): the other inputs, references and path
        bounds are evaluated on the moved grid, and the same solver is reused (a receding
        horizon, `hydrocomp.mpc`). Bounds given as arrays over the grid move with it.

        Raises:
            KeyError: a name in `states` is not a state of the model.
            ValueError: a bound that was infinite at some grid point becomes finite there
                (the constraint rows are fixed when the problem is built), or a point
                constraint's time is no longer on the grid.
        """
        grid = self._grid_base - self._grid_base[0] + float(t_start)
        x_start = self.x_start.copy()
        for name, value in (states or {}).items():
            if name not in self.model.state_names:
                raise KeyError(f"shift: {name!r} is not a state of model {self.model.name!r}")
            x_start[self.model.state_names.index(name)] = float(value)
        previous = self.grid
        self.grid = grid
        try:
            lower, upper = self._path_bounds()
        except ValueError:
            self.grid = previous
            raise
        rows = self._path_rows()
        if rows is not None:
            keep = np.isfinite(lower) | np.isfinite(upper)
            if np.any(keep & ~self._path_kept):
                k, col = np.argwhere(keep & ~self._path_kept)[0]
                self.grid = previous
                raise ValueError(f"shift: the bound on {self.path_labels[k]!r} at t = "
                                 f"{grid[col + 1]:g} s is finite but was infinite when the "
                                 f"problem was built; give it a finite (wide) bound there")
            idx = np.flatnonzero(self._path_kept.ravel(order="F"))
            self.lbg[rows] = lower.ravel(order="F")[idx]
            self.ubg[rows] = upper.ravel(order="F")[idx]
        self.path_lower, self.path_upper = lower, upper
        self.sig_c0, self.sig_c1 = self._signal_segments()
        self.ref_c0, self.ref_c1 = self._reference_segments()
        self.x_start = x_start

    def parameter_values(self, overrides: Mapping[str, float] | None = None) -> np.ndarray:
        """The parameter vector with `overrides` by name on top of the problem's own."""
        if not overrides:
            return self.p_values
        return self.model.parameter_vector({**self.parameters, **dict(overrides)})

    def initial_guess(self) -> np.ndarray:
        """The NLP's start point from the warm start (or a simulation with the guesses)."""
        source = self._warm_start if self._warm_start is not None else self._simulate_guess()
        model = self.model

        def trajectory(name: str, times: np.ndarray, default: float) -> np.ndarray:
            if source is not None and name in source:
                return np.interp(times, source["time"], source[name])
            return np.full(times.shape, default)

        u_times = self.grid if self.linear_controls else 0.5 * (self.grid[:-1] + self.grid[1:])
        U = np.vstack([np.clip(trajectory(c.name, u_times, self._control_default(c, i))
                               / self.u_nominal[i], self.u_lower[i], self.u_upper[i])
                       for i, c in enumerate(self.controls)])
        parts: list[np.ndarray] = []
        if self.method == "collocation":
            tc = (self.grid[:-1, None] + self.tau[None, 1:] * self.h[:, None]).ravel()
            Xc = np.vstack([trajectory(model.state_names[k], tc, self.x_start[k])
                            / self.x_nominal[k] for k in self.dyn]) if self.nd \
                else np.zeros((0, tc.size))
            Zc = np.vstack([trajectory(n, tc, self.z_start[i]) / self.z_nominal[i]
                            for i, n in enumerate(model.algebraic_names)]) if self.nz \
                else np.zeros((0, tc.size))
            d = self.degree
            # (nd, d*N) column blocks -> (nd*d, N) with point j of interval k in rows j*nd.
            parts.append(Xc.reshape(self.nd, self.N, d).transpose(2, 0, 1)
                         .reshape(d * self.nd, self.N).ravel(order="F"))
            parts.append(Zc.reshape(self.nz, self.N, d).transpose(2, 0, 1)
                         .reshape(d * self.nz, self.N).ravel(order="F"))
        parts.append(U.ravel(order="F"))
        return np.concatenate(parts)

    def replay(self, controls: Mapping[str, np.ndarray], *, rtol: float = 1e-8,
               atol: float = 1e-8) -> SimulationResult:
        """This problem's model, inputs, initial values and parameters simulated with the
        given control values on its grid (see the module function `replay`); controls not
        given keep their start value."""
        unknown = sorted(set(controls) - {c.name for c in self.controls})
        if unknown:
            raise KeyError(f"replay: {unknown} are not controls of this problem; they are "
                           f"{[c.name for c in self.controls]}")
        initial = {**{n: float(v) for n, v in zip(self.model.state_names, self.x_start)},
                   **self.initial}
        return replay(self.model, self.grid, controls,
                      interpolation="linear" if self.linear_controls else "constant",
                      inputs=self.inputs, initial=initial, parameters=self.parameters,
                      rtol=rtol, atol=atol)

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

    def _simulate_guess(self) -> SimulationResult | None:
        inputs: dict[str, Signal] = {}
        for i, c in enumerate(self.controls):
            guess = c.guess if c.guess is not None else float(np.clip(
                self.model.u0[self.control_index[i]], self.u_lower[i] * self.u_nominal[i],
                self.u_upper[i] * self.u_nominal[i]))
            inputs[c.name] = guess
        for k, spec in zip(self.other_index, self.other_specs):
            inputs[self.model.input_names[k]] = spec
        initial = {**{n: float(v) for n, v in zip(self.model.state_names, self.x_start)},
                   **self.initial}
        try:
            return simulate(self.model, t=self.grid, inputs=inputs, initial=initial,
                            parameters=self.parameters)
        except HydrocompError as exc:
            partial = getattr(exc, "result", None)
            warnings.warn(f"optimal_control: the initial-guess simulation failed ({exc}); "
                          f"starting from its partial result", stacklevel=3)
            return partial

    # ------------------------------------------------------------------ solving
    def solve(self, x0: np.ndarray | None = None, *,
              parameters: Mapping[str, float] | None = None,
              start: OptimalControlResult | None = None) -> OptimalControlResult:
        """Solve with IPOPT; returns the result even when IPOPT fails (see `success`).

        Args:
            x0: the NLP start point (default: `initial_guess`).
            parameters: parameter values by name for this solve (on top of the problem's);
                the transcription and the solver are reused.
            start: an earlier result of this problem; IPOPT starts from its primal and dual
                values with a small barrier parameter (a warm start, as in `continuation`).
        """
        wall = _time.perf_counter()
        p_values = self.parameter_values(parameters)
        if start is not None:
            if start._w is None or start._w.size != self.nlp_w.numel():
                raise ValueError("solve: `start` is not a result of this problem")
            w0 = start._w
        else:
            w0 = self.initial_guess() if x0 is None else np.asarray(x0, dtype=float)
        w0 = np.clip(w0, self.lbw, self.ubw)
        guess_time = _time.perf_counter() - wall
        scale = self.objective_scale or self._default_objective_scale()

        def violation(w: np.ndarray, g: np.ndarray) -> float:
            return float(max(np.max(self.lbg - g, initial=0.0), np.max(g - self.ubg,
                                                                         initial=0.0),
                             np.max(self.lbw - w, initial=0.0), np.max(w - self.ubw,
                                                                      initial=0.0)))

        ipopt: dict[str, Any] = {"print_level": 0, "max_iter": 3000, "tol": 1e-8,
                                 "acceptable_tol": 1e-6, "mu_strategy": "adaptive"}
        if start is not None:
            ipopt.update(WARM_START)
        nlp_opts: dict[str, Any] = {"print_time": False}
        if self.method == "single_shooting":
            ipopt["hessian_approximation"] = "limited-memory"
        for key, value in self.solver_options.items():
            (nlp_opts if key in ("expand", "print_time", "jit", "compiler", "jit_options",
                                 "hessian", "compile", "hess_lag") else ipopt)[key] = value
        hessian = nlp_opts.pop("hessian", DEFAULT_HESSIAN)
        sequence = (hessian,) if isinstance(hessian, str) else tuple(hessian)
        if not sequence or any(h not in HESSIANS for h in sequence):
            raise ValueError(f"solver option 'hessian' must be one of {HESSIANS} or a "
                             f"sequence of them, got {hessian!r}")
        if "hess_lag" in nlp_opts or ipopt.get("hessian_approximation", "exact") != "exact" \
                or not self._hessian_is_separable():
            sequence = ("casadi",)
        data = self._data(p_values)
        warm = {} if start is None else {"lam_x0": start._lam_x, "lam_g0": start._lam_g}
        phases: list[dict[str, Any]] = []

        def run(w_start: np.ndarray, warm: dict[str, np.ndarray], hessian: str,
                ipopt: dict[str, Any]) -> tuple[dict[str, np.ndarray], dict[str, Any],
                                                _Tracker]:
            clock = _time.perf_counter()
            solver, tracker = self._solver(scale, {**nlp_opts, "hessian": hessian,
                                                   "ipopt": ipopt}, violation)
            setup = _time.perf_counter() - clock
            sol = solver(x0=w_start, p=data, lbx=self.lbw, ubx=self.ubw, lbg=self.lbg,
                         ubg=self.ubg, **warm)
            stats = solver.stats()
            phases.append({"hessian": hessian, "return_status": str(stats.get(
                "return_status", "unknown")), "iterations": int(stats.get("iter_count", -1)),
                "setup_time_s": setup, "time_s": _time.perf_counter() - clock})
            self._last_stats = stats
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
        if status == "Infeasible_Problem_Detected" and self._path_rows() is not None:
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
            "build_time_s": self.build_time, "n_variables": int(self.nlp_w.numel()),
            "n_constraints": int(self.g.numel()), "n_intervals": self.N,
            "degree": self.degree if self.method == "collocation" else None,
            "method": self.method, "objective_scale": scale,
            "t_wall_nlp_f": stats.get("t_wall_nlp_f"),
            "t_wall_total": stats.get("t_wall_total"), "elastic_status": diagnosis})
        return result

    def _solver(self, scale: float, nlp_opts: dict[str, Any],
                violation: Callable[[np.ndarray, np.ndarray], float]
                ) -> tuple[ca.Function, _Tracker]:
        """The IPOPT solver for these options, built once (its setup, the expansion and
        the derivative graphs, costs as much as a short solve)."""
        key = (scale, repr(sorted((k, repr(v)) for k, v in nlp_opts.items())))
        if key not in self._solvers:
            tracker = _Tracker(self.nlp_w.numel(), self.g.numel(), violation)
            nlp_opts = dict(nlp_opts)
            hessian = nlp_opts.pop("hessian")
            # Compiling takes about half a second: worth it on long grids only.
            compiled = nlp_opts.pop("compile", self.N >= COMPILE_FROM_INTERVALS)
            if hessian != "casadi":
                nlp_opts["hess_lag"] = self.interval_hessian(
                    scale, compiled=compiled,
                    projection=None if hessian == "exact" else hessian)
                if nlp_opts.get("expand"):
                    # The expanded first derivatives are shared by this problem's solvers
                    # (the phases of a "hessian" sequence); f and g stay mapped.
                    nlp_opts["grad_f"], nlp_opts["jac_g"] = self._first_derivatives(scale)
                    nlp_opts["expand"] = False
            solver = ca.nlpsol("ocp", "ipopt", {"x": self.nlp_w, "p": self.P_all,
                                                "f": self.objective_expr / scale,
                                                "g": self.g},
                               {**nlp_opts, "iteration_callback": tracker})
            self._solvers[key] = (solver, tracker)
        solver, tracker = self._solvers[key]
        tracker.best = None
        return solver, tracker

    # ------------------------------------------------------------------ derivatives
    def _hessian_is_separable(self) -> bool:
        """Whether the Lagrangian is a sum of one term per interval: the path rows and the
        final objective may depend on quadrature states only linearly (a quadrature at a
        grid point sums every earlier interval, so a nonlinear term in it couples them)."""
        if self._separable is None:
            if self.method != "collocation":
                self._separable = False
            elif not self.nq:
                self._separable = True
            else:
                jac = ca.jacobian(ca.vertcat(self.e_path, self.e_final), self.s_xq)
                self._separable = not ca.depends_on(
                    jac, ca.vertcat(self.s_xd, self.s_xq, self.s_z, self.s_uc))
        return self._separable

    def interval_hessian(self, scale: float = 1.0, *, compiled: bool = False,
                         projection: str | None = None, margin: float = 0.0
                         ) -> ca.Function:
        """The Hessian of the NLP's Lagrangian (upper triangle, IPOPT's ``hess_lag`` with
        the objective divided by `scale`) assembled from one interval's Hessian.

        The interval's Lagrangian (its collocation defects, algebraic equations, quadrature
        increments, integral objective and the path rows at its end, each with its
        multiplier) is differentiated twice in SX over the interval's own variables,
        common subexpressions eliminated, and mapped over the grid; the blocks are summed
        into the global pattern by a constant sparse matrix. A quadrature state enters the
        rows at every later grid point, so its multipliers are summed backwards along the
        grid first. This replaces the Hessian CasADi derives from the whole expanded NLP,
        whose setup and evaluation grow with the grid (a 1,600-interval cycle: 19 s to set
        up, 35 ms per evaluation).

        Args:
            scale: the objective's divisor inside the NLP.
            compiled: the interval's Hessian generated as C and compiled (`_compiled`),
                about four times faster than CasADi's virtual machine.
            projection: None (exact), or every interval's block projected onto the
                positive semidefinite matrices before summing, so that the sum is
                positive semidefinite too: "mirror" replaces a negative eigenvalue by its
                magnitude, "clip" raises it to zero (then everything below `margin` is
                raised to it). Sharp laws (a valve's opening over a few kPa) give the
                exact blocks large negative curvature; IPOPT then adds a multiple of the
                identity to the whole matrix until its inertia is right, and takes tiny
                steps everywhere. A projection changes the Newton step, not the problem:
                the optimality conditions IPOPT tests are the exact ones.
            margin: see `projection` (in the scaled variables' units).
        """
        if projection not in (None, "mirror", "clip"):
            raise ValueError(f"interval_hessian: projection must be None, 'mirror' or 'clip', "
                             f"got {projection!r}")
        if not (np.isfinite(margin) and margin >= 0.0):
            raise ValueError(f"interval_hessian: margin must be finite and >= 0 (a negative "
                             f"one leaves the blocks indefinite), got {margin!r}")
        blocks, rows, cols, G = self._interval_blocks(compiled)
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
        pattern, summation, smoothing = _assemble_blocks(self.nlp_w.numel(), G, rows, cols,
                                                         si, sj, sv)
        if projection is not None:
            callback = _ProjectedHessian(
                ca.Function("interval_blocks", [self.nlp_w, self.P_all, lam_f, lam_g],
                            [values]),
                local, n, pattern, summation, smoothing / scale, projection, margin)
            self._callbacks.append(callback)
            return callback
        total = ca.mtimes(ca.DM(summation), ca.vec(values)) + lam_f / scale * ca.DM(smoothing)
        return ca.Function("nlp_hess_l", [self.nlp_w, self.P_all, lam_f, lam_g],
                           [ca.MX(pattern, total)], ["x", "p", "lam_f", "lam_g"],
                           ["hess_gamma_x_x"])

    def _interval_blocks(self, compiled: bool
                         ) -> tuple[ca.Function, np.ndarray, np.ndarray, np.ndarray]:
        """One interval's Lagrangian Hessian as a Function of its variables, data and
        multipliers (its nonzeros, at local `rows`, `cols`), and `G`, the global index of
        every local variable interval by interval (-1: the fixed initial state)."""
        if not self._hessian_is_separable():
            raise ValueError("interval_hessian: the Lagrangian does not separate by interval "
                             "(single shooting, or a path row or final objective nonlinear "
                             "in a quadrature state)")
        if compiled in self._block_cache:
            return self._block_cache[compiled]
        d, nd, nz, nq, nc, N = self.degree, self.nd, self.nz, self.nq, self.nc, self.N
        n_path, n_sig = self.e_path.numel(), self.n_sig
        n_loc = nd * (d + 1) + nz * d + 2 * nc
        v = ca.SX.sym("v", n_loc)
        xs, xc = v[:nd], v[nd:nd * (d + 1)]
        zc = v[nd * (d + 1):nd * (d + 1) + nz * d]
        ua, ub = v[n_loc - 2 * nc:n_loc - nc], v[n_loc - nc:]
        s0, s1 = ca.SX.sym("s0", n_sig), ca.SX.sym("s1", n_sig)
        r0 = ca.SX.sym("r0", self.s_ref.numel())
        r1 = ca.SX.sym("r1", self.s_ref.numel())
        t0, h, t1 = ca.SX.sym("t0"), ca.SX.sym("h"), ca.SX.sym("t1")
        sig1 = ca.SX.sym("sig1", n_sig)
        lam_dyn = ca.SX.sym("lam_dyn", nd * d)
        lam_alg = ca.SX.sym("lam_alg", nz * d)
        lam_quad = ca.SX.sym("lam_quad", nq)
        lam_path = ca.SX.sym("lam_path", n_path)
        w_integral, w_final = ca.SX.sym("w_integral"), ca.SX.sym("w_final")
        defect, alg, quad, integral = self.interval_function(
            xs, ca.reshape(xc, nd, d), ca.reshape(zc, nz, d), ua, ub, s0, s1, r0, r1, t0, h,
            self.s_p)
        # The quadratures' value does not matter here: they enter the path rows linearly.
        path, final = self.f_end(t1, xc[(d - 1) * nd:], ca.SX.zeros(nq),
                                 zc[(d - 1) * nz:], ub, sig1, self.s_p)
        lagrangian = (ca.dot(lam_dyn, ca.vec(defect)) + ca.dot(lam_alg, ca.vec(alg))
                      + ca.dot(lam_quad, quad) + w_integral * integral
                      + ca.dot(lam_path, path) + w_final * final)
        hess = ca.hessian(lagrangian, v)[0]
        rows, cols = (np.array(a, dtype=np.int64) for a in hess.sparsity().get_triplet())
        nonzeros = ca.cse(ca.vertcat(*hess.nonzeros())) if hess.nnz() else ca.SX(0, 1)
        block = ca.Function("interval_hessian",
                            [v, s0, s1, r0, r1, t0, h, self.s_p, t1, sig1, lam_dyn, lam_alg,
                             lam_quad, lam_path, w_integral, w_final], [nonzeros])
        if compiled:
            block = _compiled(block)
        k = np.arange(N)[:, None]
        o_z, o_u = nd * d * N, nd * d * N + nz * d * N
        G = np.hstack([np.where(k > 0, (k - 1) * nd * d + (d - 1) * nd + np.arange(nd), -1),
                       k * nd * d + np.arange(nd * d), o_z + k * nz * d + np.arange(nz * d),
                       o_u + k * nc + np.arange(nc),
                       o_u + (k + int(self.linear_controls)) * nc + np.arange(nc)]
                      ).astype(np.int64)
        self._block_cache[compiled] = (block, rows, cols, G)
        return self._block_cache[compiled]

    def _block_values(self, block: ca.Function, scale: float
                      ) -> tuple[ca.MX, ca.MX, ca.MX]:
        """The multipliers' symbols and every interval's Hessian nonzeros (columns) in
        terms of the NLP's variables, parameters and those multipliers."""
        d, nd, nz, nq, N = self.degree, self.nd, self.nz, self.nq, self.N
        n_path = self.e_path.numel()
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", self.g.numel())
        o_z = nd * d * N
        lam_dyn_k = ca.reshape(lam_g[:o_z], nd * d, N)
        lam_alg_k = ca.reshape(lam_g[o_z:o_z + nz * d * N], nz * d, N)
        lam_path_k = ca.MX(n_path, N)
        rows_path = self._path_rows()
        if rows_path is not None:
            idx = np.flatnonzero(self._path_kept.ravel(order="F"))
            scatter = ca.DM(ca.Sparsity.triplet(n_path * N, idx.size, idx.tolist(),
                                                list(range(idx.size))), 1.0)
            lam_path_k = ca.reshape(ca.mtimes(scatter, lam_g[rows_path]), n_path, N)
        weight = lam_f / scale
        w_final_k = ca.horzcat(ca.MX(1, N - 1), weight)
        t_end, sig_end = self._end_args
        v_all, S0, S1, R0, R1, t_start, steps, P = self._interval_args
        if nq:
            # d(path, final)/d(quadratures): constant in the variables (_hessian_is_separable)
            e_pf = ca.vertcat(self.e_path, self.e_final)
            mult = ca.SX.sym("mult", e_pf.numel())
            quad_weight = ca.Function("quad_weight", [self.s_t, self.s_sig, self.s_p, mult],
                                      [ca.mtimes(ca.jacobian(e_pf, self.s_xq).T, mult)])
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
        nc, o_u = self.nc, self.nlp_w.numel() - self.nc * self.n_u_nodes
        si, sj, sv = [np.zeros(0, np.int64)], [np.zeros(0, np.int64)], [np.zeros(0)]
        for i, c in enumerate(self.controls):
            if not c.smoothing or self.n_u_nodes < 2:
                continue
            spacing = self.h if self.linear_controls else 0.5 * (self.h[:-1] + self.h[1:])
            m = np.arange(self.n_u_nodes - 1)
            a, b = o_u + m * nc + i, o_u + (m + 1) * nc + i
            wgt = 2.0 * c.smoothing * self.u_nominal[i] ** 2 / spacing
            si += [a, b, a]
            sj += [a, b, b]
            sv += [wgt, wgt, -wgt]
        return np.concatenate(si), np.concatenate(sj), np.concatenate(sv)

    def _first_derivatives(self, scale: float) -> tuple[ca.Function, ca.Function]:
        """The objective's gradient and the constraints' Jacobian, in SX (the NLP expanded),
        built once per objective scale."""
        if scale not in self._derivative_cache:
            fg = ca.Function("nlp_fg", [self.nlp_w, self.P_all],
                             [self.objective_expr / scale, self.g]).expand()
            x, p = fg.sx_in()
            f, g = fg(x, p)
            self._derivative_cache[scale] = (
                ca.Function("nlp_grad_f", [x, p], [f, ca.gradient(f, x)], ["x", "p"],
                            ["f", "grad_f_x"]),
                ca.Function("nlp_jac_g", [x, p], [g, ca.jacobian(g, x)], ["x", "p"],
                            ["g", "jac_g_x"]))
        return self._derivative_cache[scale]

    def continuation(self, steps: Sequence[Mapping[str, float]],
                     x0: np.ndarray | None = None) -> OptimalControlResult:
        """Solve a sequence of neighbouring problems, each from the previous solution: for
        instance a smoothing width of the model narrowed step by step to its value, so that
        IPOPT meets the sharp problem near its solution rather than from a remote start.
        The last step is the problem wanted (``{}``: the problem's own parameters).

        An intermediate step that fails (a neighbouring problem may be infeasible where the
        wanted one is not) is skipped: the next step starts from the last solution that
        succeeded, or from `x0` / the initial guess. Returns the last step's result, with
        ``stats["iterations"]`` and ``stats["solve_time_s"]`` summed over the steps and
        ``stats["continuation"]`` listing every step's parameters, status, iterations and
        time.
        """
        if not steps:
            raise ValueError("continuation: give at least one step")
        log: list[dict[str, Any]] = []
        start: OptimalControlResult | None = None
        result: OptimalControlResult | None = None
        for step in steps:
            result = self.solve(x0, parameters=step) if start is None else \
                self.solve(parameters=step, start=start)
            log.append({"parameters": dict(step), "status": result.status,
                        "iterations": result.stats["iterations"],
                        "solve_time_s": result.stats["solve_time_s"],
                        "objective": result.objective})
            if result.success:
                start = result
        assert result is not None
        result.stats["continuation"] = log
        result.stats["iterations"] = sum(e["iterations"] for e in log)
        result.stats["solve_time_s"] = sum(e["solve_time_s"] for e in log)
        return result

    def _path_rows(self) -> slice | None:
        start = 0
        for kind, _, n in self.g_labels:
            if kind == "path":
                return slice(start, start + n)
            start += n
        return None

    def _elastic(self, w: np.ndarray, p_values: np.ndarray, ipopt: dict[str, Any],
                 nlp_opts: dict[str, Any]) -> tuple[np.ndarray, str]:
        """The least total violation of the path constraints with the model equations
        kept exact: the trajectory that shows where (and by how much) the constraints
        cannot be met."""
        rows = self._path_rows()
        n = rows.stop - rows.start
        e = ca.MX.sym("elastic", n)
        g_path = self.g[rows.start:rows.stop]
        others = [self.g[:rows.start], self.g[rows.stop:]]
        g = ca.vertcat(*others, g_path + e, g_path - e)
        lbg = np.concatenate([self.lbg[:rows.start], self.lbg[rows.stop:], self.lbg[rows],
                              np.full(n, -np.inf)])
        ubg = np.concatenate([self.ubg[:rows.start], self.ubg[rows.stop:], np.full(n, np.inf),
                              self.ubg[rows]])
        opts = {k: v for k, v in nlp_opts.items() if k not in ("iteration_callback",
                                                                "compile")}
        opts["ipopt"] = {**ipopt, "max_iter": ipopt.get("max_iter", 3000)}
        solver = ca.nlpsol("elastic", "ipopt", {"x": ca.vertcat(self.nlp_w, e),
                                                "p": self.P_all, "f": ca.sum1(e), "g": g},
                           opts)
        data = self._data(p_values)
        g0 = np.array(ca.Function("g", [self.nlp_w, self.P_all], [g_path])(w, data)).ravel()
        e0 = np.maximum(np.maximum(self.lbg[rows] - g0, g0 - self.ubg[rows]), 0.0)
        sol = solver(x0=np.concatenate([w, e0]), p=data,
                     lbx=np.concatenate([self.lbw, np.zeros(n)]),
                     ubx=np.concatenate([self.ubw, np.full(n, np.inf)]), lbg=lbg, ubg=ubg)
        return np.array(sol["x"]).ravel()[:w.size], str(solver.stats()["return_status"])

    def _result(self, w: np.ndarray, lam_g: np.ndarray, lam_x: np.ndarray,
                p_values: np.ndarray, success: bool, status: str, stats: dict[str, Any]
                ) -> OptimalControlResult:
        model = self.model
        data = self._data(p_values)
        X_end, Q_end, Z_end, Ub, path = (np.array(v) for v in
                                         self.trajectory_function(w, data))
        # IPOPT relaxes bounds by about 1e-8 internally; the controls reported are within
        # them, so that they can be fed back to a model that checks its input ranges.
        U = np.clip(w[self._u_slice].reshape(self.n_u_nodes, self.nc).T,
                    self.u_lower[:, None], self.u_upper[:, None])
        objective, smoothing = (float(v) for v in ca.Function(
            "f", [self.nlp_w, self.P_all], [self.objective_expr, self.smoothing_expr])(w, data))
        stats["smoothing_cost"] = smoothing
        N = self.N
        xd = np.hstack([(self.x_start[self.dyn] / self.x_nominal[self.dyn])[:, None],
                        X_end.reshape(self.nd, N)])
        xq = np.hstack([(self.x_start[self.quad] / self.x_nominal[self.quad])[:, None],
                        Q_end.reshape(self.nq, N)])
        z_end = Z_end.reshape(self.nz, N)
        z = np.hstack([z_end[:, :1], z_end])  # at t0: the first interval's end (a guess)
        uc = np.hstack([U[:, :1], Ub.reshape(self.nc, N)])
        U = U * self.u_nominal[:, None]
        sig0 = self.sig_c0[:, :1] if N else np.zeros((self.n_sig, 1))
        sig = np.hstack([sig0, self._end_signals()])
        values = np.array(self.f_observe.map(N + 1)(self.grid, xd, xq, z, uc, sig,
                                                      p_values))
        traj = {n: values[k] for k, n in enumerate(model.observable_names)}
        for k, n in enumerate(model.parameter_names):
            traj.setdefault(n, np.full(N + 1, p_values[k]))
        controls = {c.name: U[i].copy() for i, c in enumerate(self.controls)}
        g = np.array(ca.Function("g", [self.nlp_w, self.P_all], [self.g])(w, data)).ravel()
        violations, active = self._classify(g, lam_g)
        return OptimalControlResult(self.grid.copy(), objective, success, status, controls,
                                    stats, violations, active, traj, _w=w.copy(),
                                    _lam_x=lam_x.copy(), _lam_g=lam_g.copy())

    def _classify(self, g: np.ndarray, lam_g: np.ndarray
                  ) -> tuple[list[Violation], dict[str, list[float]]]:
        """Violated constraints (by name and time) and the times where path constraints
        bind (non-zero multiplier)."""
        violations: list[Violation] = []
        active: dict[str, list[float]] = {}
        start = 0
        tol = 1e-6
        for kind, idx, n in self.g_labels:
            gs, lo, hi = g[start:start + n], self.lbg[start:start + n], \
                self.ubg[start:start + n]
            lam = lam_g[start:start + n]
            bad = np.flatnonzero((gs < lo - tol) | (gs > hi + tol))
            if kind == "path":
                rows = idx % len(self.path_labels)
                cols = idx // len(self.path_labels)
                for b in bad:
                    name, scale = self.path_labels[rows[b]], self.path_scale[rows[b]]
                    violations.append(Violation(name, float(self.grid[cols[b] + 1]),
                                                gs[b] * scale, lo[b] * scale, hi[b] * scale))
                scale_l = np.max(np.abs(lam), initial=0.0)
                for b in np.flatnonzero(np.abs(lam) > 1e-8 * max(scale_l, 1e-300)):
                    active.setdefault(self.path_labels[rows[b]], []).append(
                        float(self.grid[cols[b] + 1]))
            elif kind == "dynamics":
                if bad.size:
                    worst = bad[np.argmax(np.abs(gs[bad]))]
                    per_interval = max(n // max(self.N, 1), 1)
                    k = min(worst // per_interval, self.N - 1)
                    violations.append(Violation("model equations (collocation)",
                                                float(self.grid[k + 1]), gs[worst], 0.0, 0.0))
            else:
                for b in bad:
                    violations.append(Violation(kind, float(self.grid[b + 1]), gs[b], lo[b],
                                                hi[b]))
            start += n
        violations.sort(key=lambda v: -v.amount / max(abs(v.upper), abs(v.lower), 1e-300)
                        if np.isfinite(v.upper) or np.isfinite(v.lower) else -v.amount)
        return violations, active


def optimal_control(model: Model, t_grid: Sequence[float], *,
                    controls: Sequence[str | Control], objective: Objective,
                    constraints: Sequence[Constraint] = (),
                    raise_on_failure: bool = True, **options: Any) -> OptimalControlResult:
    """Solve an optimal-control problem of `model` on `t_grid` (see `OptimalControlProblem`
    for the arguments).

    Raises:
        OptimalControlError: IPOPT did not converge or found the problem infeasible (unless
            `raise_on_failure` is False); the message names the worst violated constraints
            and their times, and the error's `result` holds the best iterate.
    """
    problem = OptimalControlProblem(model, t_grid, controls=controls, objective=objective,
                                    constraints=constraints, **options)
    result = problem.solve()
    if not result.success and raise_on_failure:
        worst = result.violations[:5]
        detail = "; ".join(str(v) for v in worst) if worst else "no constraint violated " \
            "at the best iterate (the solver stopped before optimality)"
        raise OptimalControlError(
            f"optimal_control of {model.name!r}: IPOPT returned {result.status} after "
            f"{result.stats['iterations']} iterations. Worst violations at the best iterate: "
            f"{detail}", result)
    return result
