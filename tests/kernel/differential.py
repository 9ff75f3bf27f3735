"""Compare a compiled model with the naive route at random consistent states."""

from __future__ import annotations

import warnings
from collections import Counter
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import scipy.integrate

from hydrocomp import compile, linearize, simulate, steady_state, time
from hydrocomp.flatten import UnconnectedPortWarning, flatten
from hydrocomp.monitors import PhysicalRangeWarning
from hydrocomp.simulate import consistent_algebraics
from hydrocomp.steady_state import SteadyStateError
from hydrocomp.units import UnitSlipWarning
from hydrocomp.variables import derivative_symbol

from .circuits import TIME_SPAN, CircuitSpec
from .naive import NaiveRoute, NaiveRouteError

#: Relative agreement required, of |a - b| against max(|a|, |b|, nominal).
TOLERANCE = 1e-8


@dataclass
class Tally:
    """What the differential runs covered, printed at the end of a test."""

    circuits: int = 0
    points: int = 0
    compared: str = "states"  # what a point is: a state, or a simulated trajectory
    sizes: Counter = field(default_factory=Counter)
    features: Counter = field(default_factory=Counter)

    def add(self, spec: CircuitSpec, model, points: int) -> None:
        self.circuits += 1
        self.points += points
        self.sizes[len(spec.parts)] += 1
        f = self.features
        f["states"] += model.nx
        f["algebraic (DAE)"] += model.nz
        f["circuits with index reduction"] += bool(model.report.dummy_derivatives
                                                   or model.report.differentiated_equations)
        f["circuits with a DAE (nonlinear) block"] += model.nz > 0
        f["circuits with a symbolic linear block"] += any(
            len(b) > 1 for b in model.report.algebraic_blocks) or False
        f["aliases"] += model.report.n_aliases
        for cls, n in spec.features().items():
            if cls != "parts":
                f[cls] += n

    def summary(self, title: str) -> str:
        sizes = ", ".join(f"{k}:{v}" for k, v in sorted(self.sizes.items()))
        feats = ", ".join(f"{k} {v}" for k, v in sorted(self.features.items()))
        return (f"{title}: {self.circuits} random circuits, {self.points} {self.compared} "
                f"compared, zero disagreements\n  parts per circuit (size:count) {sizes}\n"
                f"  totals: {feats}")


def _random_state(model, rng: np.random.Generator, band: float | None = None) -> np.ndarray:
    """Pressures over 0.2-30 MPa, or within 0.01-1 MPa of either sign about `band` [Pa]
    (see `CircuitSpec.pressure_band`); speeds over -100-200 rad/s; the rest about nominal."""
    x = model.x0.copy()
    for k, name in enumerate(model.state_names):
        info = model.info(name)
        if info.unit == "Pa":
            x[k] = (rng.uniform(0.2e6, 30e6) if band is None
                    else band + rng.choice([-1.0, 1.0]) * rng.uniform(0.01e6, 1e6))
        elif info.unit == "rad/s":
            x[k] = rng.uniform(-100.0, 200.0)
        else:
            x[k] = rng.uniform(-1.0, 1.0) * info.nominal
    return x


def _time(model, rng: np.random.Generator) -> float:
    """A time [s] within the span of the circuits' sources, or 0 for a model without time."""
    t = rng.uniform(0.0, TIME_SPAN)
    timed = model.tables or any(ca.depends_on(e, model.t) for e in (model.ode, model.alg))
    return t if timed else 0.0


def _tables(model, t: float) -> np.ndarray:
    return np.array([float(tb(t)) for tb in model.tables])


def _compiled_algebraic(model, x, u, t: float = 0.0) -> np.ndarray:
    """z from the compiled model's own algebraic equations at time `t` [s]: Newton from the
    start guess until the step is below 1e-13 of the nominal values; where that diverges (an
    orifice junction far from its start value), from `simulate`'s initialization."""
    if model.nz == 0:
        return model.z0
    tables = _tables(model, t)
    g = ca.Function("g", [model.z], [ca.substitute(
        model.alg, ca.vertcat(model.x, model.u, model.table_u, model.p, model.t),
        ca.vertcat(ca.DM(x), ca.DM(u), ca.DM(tables), ca.DM(model.p0), t))])
    jac = g.jacobian()
    nominal = np.array([model.info(n).nominal for n in model.algebraic_names])

    def newton(z: np.ndarray) -> np.ndarray | None:
        with np.errstate(all="ignore"):
            for _ in range(50):
                try:
                    step = np.linalg.solve(np.array(jac(z, 0), dtype=float),
                                           -np.array(g(z), dtype=float).ravel())
                except np.linalg.LinAlgError:
                    return None
                z = z + step
                if not np.all(np.isfinite(z)):
                    return None
                if np.all(np.abs(step) <= 1e-13 * (np.abs(z) + nominal)):
                    return z
        return None

    z = newton(model.z0.copy())
    if z is None:
        z = newton(consistent_algebraics(model, np.asarray(x, float), np.asarray(u, float),
                                         tables, model.p0, t, model.z0))
    if z is None:
        raise AssertionError(f"the compiled algebraic equations did not converge at x = {x}")
    return z


def _build(spec: CircuitSpec):
    """The compiled model of `spec` and its flattened equations. Random circuits leave parts
    unconnected and draw parameters over wide ranges on purpose: neither is a slip here."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UnconnectedPortWarning)
        warnings.simplefilter("ignore", UnitSlipWarning)
        system = spec.build()
        model = compile(system)
        return model, flatten(system)


def check(spec: CircuitSpec, rng: np.random.Generator, points: int, tally: Tally) -> None:
    """Compile `spec` and compare with the naive route at `points` random states and times:
    the derivatives of the states and every other variable (the algebraic variables of the
    DAE, the ones solved explicitly and the aliases); raise AssertionError with a runnable
    circuit on any disagreement, or on a valve that delivers power (q dp < 0)."""
    model, flat = _build(spec)
    naive = NaiveRoute(flat)
    u = np.array([spec.inputs.get(n, 0.0) for n in model.input_names])
    for _ in range(points):
        x = _random_state(model, rng, spec.pressure_band)
        t = _time(model, rng)
        tables = _tables(model, t)
        z = _compiled_algebraic(model, x, u, t)
        ode = np.array(model.dae_function(t, x, z, u, tables, model.p0)[0],
                       dtype=float).ravel()
        values = dict(zip(model.observable_names, np.array(model.observe_function(
            t, x, z, u, tables, model.p0), dtype=float).ravel()))
        x_named = {n: values[n] for n in naive.given_names}
        u_named = dict(zip(model.input_names, u))
        try:
            sol = naive.solve(x_named, u_named, t=t)
        except NaiveRouteError:
            # Gauss-Newton from the start values can stall on the machines' efficiency
            # laws; from the compiled values it still converges to the unique x' and z
            # (uniqueness is checked), so a wrong compiled value cannot survive.
            guess = np.zeros(naive.scale.size)
            for k, n in enumerate(naive.diff_names):
                guess[k] = values.get(f"der({n})", 0.0)
            for k, n in enumerate(naive.alg_names):
                guess[naive.n_dx + k] = values[n]
            sol = naive.solve(x_named, u_named, t=t, y_guess=guess)
            tally.features["naive solves warm-started"] += 1
        problems = []
        for k, name in enumerate(model.state_names):
            if name in sol.derivatives:
                _compare(f"der({name})", ode[k], sol.derivatives[name],
                         model.info(name).nominal, problems)
        for name, value in sol.algebraic.items():
            _compare(name, values[name], value, model.info(name).nominal, problems)
        problems += _valve_power(spec, values, tally)
        if problems:
            state = dict(zip(model.state_names, x))
            raise AssertionError(
                f"compiled model and naive route disagree at t = {t!r} s and the state "
                f"{state}:\n  " + "\n  ".join(problems[:12])
                + f"\ncircuit:\n{spec.to_python()}")
        tally.features["points at t > 0 (time in the equations)"] += t > 0
    _count_special_cases(model, naive, tally)
    tally.add(spec, model, points)


def _valve_power(spec: CircuitSpec, values: dict[str, float], tally: Tally) -> list[str]:
    """Relief and check valves pass flow with the pressure drop only (q dp >= 0: they never
    deliver power); counts the check valves working within 0.01-1 MPa of dp = 0."""
    problems = []
    for part in spec.parts:
        if part.cls not in ("CheckValve", "ReliefValve"):
            continue
        q, dp = values[f"{part.name}.q"], values[f"{part.name}.dp"]
        if q * dp < 0 or values[f"{part.name}.loss_power"] < 0:
            problems.append(f"{part.name}: q = {q:.6g} m3/s against dp = {dp:.6g} Pa")
        if part.cls == "CheckValve" and 0.01e6 <= abs(dp) <= 1e6:
            tally.features["check valves at 0.01-1 MPa, "
                           + ("forward" if dp > 0 else "reversed")] += 1
    return problems


def _count_special_cases(model, naive: NaiveRoute, tally: Tally) -> None:
    """Counts what the sign-reversed and time-varying parts are there to reach: derivatives
    eliminated as the negative alias of a state, index reduction of an equation in time."""
    states = {model.x[k].element_hash() for k in range(model.nx)}
    for name in naive.diff_names:
        expr = model.expression(name)
        if (name not in model.state_names and expr.is_op(ca.OP_NEG)
                and expr.dep(0).element_hash() in states):
            tally.features["differentiated variables = -(a state)"] += 1
    tally.features["circuits with index reduction of an equation in time"] += any(
        "time" in label for label in model.report.differentiated_equations)


def _compare(name: str, compiled: float, naive: float, nominal: float,
             problems: list[str]) -> None:
    scale = max(abs(compiled), abs(naive), abs(nominal))
    if not abs(compiled - naive) <= TOLERANCE * scale:
        problems.append(f"{name}: compiled {compiled:.12g}, naive {naive:.12g}")


#: Relative agreement of two simulated trajectories (each integrated at tolerance 1e-9).
TRAJECTORY_TOLERANCE = 1e-5

#: Right-hand sides the reference integration may take over the horizon. The circuits that
#: integrate take at most about 1,500; past this, Radau is shrinking its step towards zero
#: on a reference it cannot follow (seen down to t = 1e-118 s), which has no end in time.
MAX_REFERENCE_EVALUATIONS = 3000


class _ReferenceStalledError(Exception):
    """The reference integration used up MAX_REFERENCE_EVALUATIONS."""


def check_trajectory(spec: CircuitSpec, rng: np.random.Generator, horizon: float,
                     tally: Tally) -> None:
    """Simulate `spec` from a random state over `horizon` [s] with `simulate` (the compiled
    model, CVODES or IDAS) and with the naive route's derivatives integrated by SciPy's
    Radau (a second integrator on a second model); the states must agree at every output
    time to TRAJECTORY_TOLERANCE relative, scaled by their nominal values."""
    model, flat = _build(spec)
    # The naive route integrates the compiled model's states and solves for every other
    # differentiated variable: integrating all of them, an integrator's trial points
    # leave the constraints among them (two volumes at one node), where F = 0 has no
    # solution. The state selection itself is checked: were those states not independent,
    # the naive route would find no unique solution.
    naive = NaiveRoute(flat, given=model.state_names)
    u = np.array([spec.inputs.get(n, 0.0) for n in model.input_names])
    x = _random_state(model, rng, spec.pressure_band)
    z = _compiled_algebraic(model, x, u)
    start = dict(zip(model.observable_names, np.array(model.observe_function(
        0.0, x, z, u, _tables(model, 0.0), model.p0), dtype=float).ravel()))
    grid = np.linspace(0.0, horizon, 11)
    with warnings.catch_warnings():
        # Random states drive some circuits into cavitation: still a well-defined ODE.
        warnings.simplefilter("ignore", PhysicalRangeWarning)
        compiled = simulate(model, t=grid, inputs=dict(zip(model.input_names, u)),
                            initial=dict(zip(model.state_names, x)), rtol=1e-9, atol=1e-9)
    u_named = dict(zip(model.input_names, u))
    warm: list[np.ndarray | None] = [None]

    def naive_at(t: float, xv: np.ndarray):
        x_named = dict(zip(naive.given_names, xv))
        try:
            sol = naive.solve(x_named, u_named, t=t, y_guess=warm[0])
        except NaiveRouteError:
            # From the last point's solution, or afresh; a stall at the rounding noise of
            # residuals whose terms cancel (K/V times nearly balanced flows) is accepted
            # at 1e-7, far below the trajectory tolerance.
            sol = naive.solve(x_named, u_named, t=t, tolerance=1e-7, max_iter=300)
        warm[0] = sol.y
        return sol, x_named

    evaluations = [0]

    def rhs(t: float, xv: np.ndarray) -> np.ndarray:
        evaluations[0] += 1
        if evaluations[0] > MAX_REFERENCE_EVALUATIONS:
            raise _ReferenceStalledError
        sol, _ = naive_at(t, xv)
        dx = np.array([sol.derivatives[n] for n in naive.given_names])
        # Derivatives at rounding level are zero: on a rigid body without torque (1e-30
        # then 1e-46 rad/s^2) Radau's estimate of its Newton rate divided one by the other
        # and shrank the step to the spacing of floating-point times.
        dx[np.abs(dx) <= 1e-20 * nominal] = 0.0
        return dx

    def jacobian(t: float, xv: np.ndarray) -> np.ndarray:
        sol, x_named = naive_at(t, xv)
        return naive.derivative_jacobian(sol, x_named, u_named, t)

    x0 = np.array([start[n] for n in naive.given_names])
    nominal = np.array([model.info(n).nominal for n in naive.given_names])
    # Piece by piece between the time tables' breakpoints, where the right-hand side has a
    # kink (as `simulate` restarts there): across one, Radau only shrinks its step.
    cuts = sorted({float(b) for tb in model.tables for b in tb.breakpoints
                   if 1e-9 * horizon < b < horizon * (1 - 1e-9)} | {0.0, horizon})
    states = np.zeros((x0.size, grid.size))
    integrated = True
    try:
        for lo, hi in zip(cuts[:-1], cuts[1:]):
            inside = (grid >= lo) & ((grid < hi) | (hi == horizon))
            times = np.unique(np.r_[grid[inside], hi])
            piece = scipy.integrate.solve_ivp(rhs, (lo, hi), x0, method="Radau", jac=jacobian,
                                              t_eval=times, rtol=1e-9, atol=1e-9 * nominal)
            if not piece.success:
                integrated = False
                break
            states[:, inside] = piece.y[:, np.isin(times, grid[inside])]
            x0 = piece.y[:, -1]
    except _ReferenceStalledError:
        integrated = False
    if not integrated:
        # Radau on derivatives from a Gauss-Newton solve can stall on the stiffest
        # circuits (step below the spacing of floating-point times) where CVODES or IDAS
        # did not: no reference, so no comparison; counted, and bounded by the caller.
        tally.features["naive route could not integrate"] += 1
        return
    problems = []
    for k, name in enumerate(naive.given_names):
        a, b = compiled[name], states[k]
        scale = np.maximum(np.maximum(np.abs(a), np.abs(b)), nominal[k])
        worst = int(np.argmax(np.abs(a - b) / scale))
        if not abs(a[worst] - b[worst]) <= TRAJECTORY_TOLERANCE * scale[worst]:
            problems.append(f"{name} at t = {grid[worst]:.4g} s: compiled {a[worst]:.10g}, "
                            f"naive {b[worst]:.10g}")
    # The DAE's other results: every variable the naive route solves for (the algebraic
    # variables, the explicitly solved ones, aliases) at the simulated states and times.
    for k, tk in enumerate(grid):
        sol, _ = naive_at(tk, np.array([compiled[n][k] for n in naive.given_names]))
        for name, value in sol.algebraic.items():
            a = compiled[name][k]
            scale = max(abs(a), abs(value), model.info(name).nominal)
            if not abs(a - value) <= TRAJECTORY_TOLERANCE * scale:
                problems.append(f"{name} at t = {tk:.4g} s: compiled {a:.10g}, naive "
                                f"{value:.10g}")
    if problems:
        raise AssertionError(
            f"simulated trajectories disagree from the state {dict(zip(model.state_names, x))}"
            ":\n  " + "\n  ".join(problems[:12]) + f"\ncircuit:\n{spec.to_python()}")
    tally.features["variables compared along the trajectories"] += len(naive.alg_names)
    tally.add(spec, model, 1)


#: Agreement of `linearize` with central differences of the naive route, in each row's
#: scale (the largest change of that row per nominal change of a state or input).
LINEAR_TOLERANCE = 1e-6


def check_linearization(spec: CircuitSpec, rng: np.random.Generator, tally: Tally) -> None:
    """`linearize` at a random state and time against central differences of the naive
    route: A and B from its state derivatives, C and D from every other variable (the
    algebraic variables of the DAE among them), with the inputs of `spec`."""
    model, flat = _build(spec)
    naive = NaiveRoute(flat, given=model.state_names)
    u = np.array([spec.inputs.get(n, 0.0) for n in model.input_names])
    x = _random_state(model, rng, spec.pressure_band)
    t = _time(model, rng)
    outputs = [n for n in naive.alg_names if n in model.observable_names]
    lin = linearize(model, {**dict(zip(model.state_names, x)), **dict(zip(model.input_names, u))},
                    outputs=outputs, t=t)
    # The naive route at the linearization's own states (it solved z itself).
    center_x = dict(zip(model.state_names, x))
    u_named = dict(zip(model.input_names, u))
    center = naive.solve(center_x, u_named, t=t)

    def evaluate(xv: dict, uv: dict) -> np.ndarray:
        try:
            sol = naive.solve(xv, uv, t=t, y_guess=center.y)
        except NaiveRouteError:
            sol = naive.solve(xv, uv, t=t)
        return np.array([sol.derivatives[n] for n in model.state_names]
                        + [sol.algebraic[n] for n in outputs])

    columns, scales = [], []
    for k, name in enumerate(model.state_names):
        scale = max(abs(x[k]), model.info(name).nominal)
        h = 1e-5 * scale
        columns.append((evaluate({**center_x, name: x[k] + h}, u_named)
                        - evaluate({**center_x, name: x[k] - h}, u_named)) / (2 * h))
        scales.append(scale)
    for k, name in enumerate(model.input_names):
        scale = max(abs(u[k]), model.info(name).nominal)
        h = 1e-5 * scale
        columns.append((evaluate(center_x, {**u_named, name: u[k] + h})
                        - evaluate(center_x, {**u_named, name: u[k] - h})) / (2 * h))
        scales.append(scale)
    if not columns:
        tally.features["circuits without states or inputs"] += 1
        tally.add(spec, model, 0)
        return
    fd = np.array(columns).T * np.array(scales)[None, :]
    exact = np.block([[lin.A, lin.B], [lin.C, lin.D]]) * np.array(scales)[None, :]
    rows = np.maximum(np.abs(fd).max(axis=1), np.abs(exact).max(axis=1))
    # The differences carry the naive solutions' rounding (about 1e-12 of each variable's
    # scale) over a step of 1e-5: an absolute allowance of 1e-7 of that scale.
    values = np.r_[[center.derivatives[n] for n in model.state_names],
                   [center.algebraic[n] for n in outputs]]
    nominal = np.array([model.info(n).nominal for n in model.state_names + outputs])
    allowed = LINEAR_TOLERANCE * rows + 1e-7 * np.maximum(np.abs(values), nominal)
    error = np.abs(exact - fd) / allowed[:, None] * LINEAR_TOLERANCE
    if not error.max() <= LINEAR_TOLERANCE:
        i, j = np.unravel_index(int(np.argmax(error)), error.shape)
        names = model.state_names + outputs
        columns_named = model.state_names + model.input_names
        matrix = ("A" if j < model.nx else "B") if i < model.nx else ("C" if j < model.nx
                                                                       else "D")
        raise AssertionError(
            f"linearize and central differences of the naive route disagree at t = {t!r} s, "
            f"the state {center_x}: {matrix}[{names[i]}, {columns_named[j]}] = "
            f"{exact[i, j] / scales[j]:.10g} against {fd[i, j] / scales[j]:.10g} (error "
            f"{error[i, j] / LINEAR_TOLERANCE:.3g} times the allowance)\ncircuit:\n"
            f"{spec.to_python()}")
    tally.features["matrix entries compared"] += exact.size
    tally.features["circuits with an algebraic loop (DAE)"] += model.nz > 0
    tally.features["inputs"] += model.nu
    tally.add(spec, model, 1)


#: Scaled residual of the flattened equations allowed at a steady state. `steady_state`
#: scales its residuals by the Jacobian at the guess: a volume behind a closed check valve
#: stops where the valve's exponential tail (e^-16 of its rated flow at 0.14 MPa reversed)
#: leaves a residual of 6e-8 of the terms at the solution, stationary for any practical
#: purpose; a wrong steady state leaves residuals of the order of the terms.
STEADY_TOLERANCE = 1e-6


def check_steady_state(spec: CircuitSpec, tally: Tally) -> None:
    """`steady_state` of `spec` (angles held), then the flattened equations with every
    derivative zero (a held angle's its compiled value) at the kernel's solution: each
    residual within STEADY_TOLERANCE of its terms, |dF/dv| |v| summed over the variables
    at the larger of their value and nominal value."""
    model, flat = _build(spec)
    hold = [n for n in model.state_names if model.info(n).unit == "rad"]
    try:
        steady = steady_state(model, inputs=spec.inputs, hold=hold)
    except SteadyStateError:
        tally.features["circuits without a steady state"] += 1
        return
    x = np.array([steady.states[n] for n in model.state_names])
    z = np.array([steady.algebraic[n] for n in model.algebraic_names])
    u = np.array([steady.inputs[n] for n in model.input_names])
    tables = _tables(model, 0.0)
    values = dict(zip(model.observable_names, np.array(model.observe_function(
        0.0, x, z, u, tables, model.p0), dtype=float).ravel()))
    F = ca.vertcat(*[e.residual for e in flat.equations])
    syms, vals, scales = [], [], []
    for v in flat.variables:
        name = flat.name_of(v.sym)
        syms.append(v.sym)
        vals.append(values[name])
        scales.append(max(abs(values[name]), v.nominal))
        d = derivative_symbol(v.sym)
        if d is not None and ca.depends_on(F, d):
            syms.append(d)
            vals.append(values.get(f"der({name})", 0.0) if name in hold else 0.0)
            scales.append(max(abs(vals[-1]), v.nominal))
    for pv in flat.parameters:
        syms.append(pv.sym)
        vals.append(pv.value)
        scales.append(max(abs(pv.value), 1e-300))
    v = ca.vertcat(*syms, time)
    f = ca.Function("steady_residual", [v], [F, ca.jacobian(F, v)])
    r, jac = f(np.r_[vals, 0.0])
    r = np.array(r, dtype=float).ravel()
    terms = np.abs(np.array(jac, dtype=float)) @ np.r_[scales, 1.0]
    terms[terms == 0] = 1.0
    worst = int(np.argmax(np.abs(r) / terms))
    if not abs(r[worst]) <= STEADY_TOLERANCE * terms[worst]:
        raise AssertionError(
            f"the flattened equation '{flat.equations[worst].origin}' has the scaled residual "
            f"{abs(r[worst]) / terms[worst]:.3g} at the steady state {dict(steady.states)}"
            f"\ncircuit:\n{spec.to_python()}")
    tally.features["equations checked at a steady state"] += r.size
    tally.features["angles held"] += len(hold)
    tally.add(spec, model, 1)
