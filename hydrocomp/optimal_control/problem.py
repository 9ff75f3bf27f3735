"""The public problem class: a `Transcription` of the problem statement, solved by an
`IpoptSolver` with the `IntervalHessian` of its Lagrangian, with the start point it is
solved from, a receding-horizon shift, continuation, and the replay of controls by
SUNDIALS; and `optimal_control`, the one-call route."""

from __future__ import annotations

import time as _time
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import casadi as ca
import numpy as np

from ..component import TimeTable
from ..errors import HydrocompError
from ..model import Model
from ..simulate import SimulationResult, integrate_intervals, simulate
from .hessian import IntervalHessian
from .result import OptimalControlError, OptimalControlResult, replay
from .solve import IpoptSolver
from .terms import Constraint, Control, Objective, Signal
from .transcription import Transcription


class OptimalControlProblem(Transcription):
    """A transcribed optimal-control problem of a compiled `Model` (see
    `hydrocomp.optimal_control`).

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
        super().__init__(model, t_grid, controls=controls, objective=objective,
                         constraints=constraints, initial=initial, inputs=inputs,
                         parameters=parameters, degree=degree, method=method,
                         objective_scale=objective_scale, solver_options=solver_options)
        self._transcribe()
        self._hessian = IntervalHessian(self)
        self._ipopt = IpoptSolver(self, self._hessian)
        self._warm_start = warm_start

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
        given control values on its grid (see `hydrocomp.optimal_control.replay`); controls not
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

    def local_errors(self, result: OptimalControlResult, *, rtol: float = 1e-10,
                     atol: float = 1e-10) -> np.ndarray:
        """The transcription's local error on each interval of this grid: each interval
        integrated by SUNDIALS from `result`'s state at its start with `result`'s controls,
        minus `result`'s state at its end, in units of each state's nominal value
        (`model.state_names` order, one column per interval). Unlike a whole-horizon
        `replay`, whose drift accumulates, it says where the grid is too coarse: the
        indicator of `refine_grid`."""
        if result.t.size != self.grid.size or not np.allclose(result.t, self.grid):
            raise ValueError(f"local_errors: the result's grid ({result.t.size} points) is "
                             f"not this problem's ({self.grid.size} points)")
        names = self.model.state_names
        X = np.vstack([np.asarray(result[n], dtype=float) for n in names])
        inputs: dict[str, Signal] = dict(self.inputs)
        for name, values in result.controls.items():
            values = np.asarray(values, dtype=float).ravel()
            inputs[name] = TimeTable(self.grid, values, "linear") if self.linear_controls \
                else TimeTable(self.grid[:-1], values, "hold")
        Z = np.vstack([np.asarray(result[n], dtype=float)
                       for n in self.model.algebraic_names]) if self.model.nz else None
        ends = integrate_intervals(self.model, self.grid, X, inputs=inputs,
                                   parameters=self.parameters, algebraic=Z, rtol=rtol,
                                   atol=atol)
        nominal = np.array([self.model.info(n).nominal for n in names])
        return (ends - X[:, 1:]) / nominal[:, None]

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
        return self._ipopt.solve(w0, p_values, scale, start=start, wall=wall,
                                 guess_time=guess_time)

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
        return self._hessian.function(scale, compiled=compiled, projection=projection,
                                      margin=margin)

    def _hessian_is_separable(self) -> bool:
        """Whether the Lagrangian is a sum of one term per interval (`IntervalHessian`)."""
        return self._hessian.separable()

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
