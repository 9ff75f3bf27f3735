"""Compare a compiled model with the naive route at random consistent states."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from hydrocomp import compile
from hydrocomp.flatten import flatten

from .circuits import CircuitSpec
from .naive import NaiveRoute, NaiveRouteError

#: Relative agreement required, of |a - b| against max(|a|, |b|, nominal).
TOLERANCE = 1e-8


@dataclass
class Tally:
    """What the differential runs covered, printed at the end of a test."""

    circuits: int = 0
    points: int = 0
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
        return (f"{title}: {self.circuits} random circuits, {self.points} states compared, "
                f"zero disagreements\n  parts per circuit (size:count) {sizes}\n  totals: "
                f"{feats}")


def _random_state(model, rng: np.random.Generator) -> np.ndarray:
    x = model.x0.copy()
    for k, name in enumerate(model.state_names):
        info = model.info(name)
        if info.unit == "Pa":
            x[k] = rng.uniform(0.2e6, 30e6)
        elif info.unit == "rad/s":
            x[k] = rng.uniform(-100.0, 200.0)
        else:
            x[k] = rng.uniform(-1.0, 1.0) * info.nominal
    return x


def _compiled_algebraic(model, x, u) -> np.ndarray:
    """z from the compiled model's own algebraic equations (Newton from the start guess,
    converged when the step is below 1e-13 of the nominal values)."""
    if model.nz == 0:
        return model.z0
    g = ca.Function("g", [model.z], [ca.substitute(
        model.alg, ca.vertcat(model.x, model.u, model.p, model.t),
        ca.vertcat(ca.DM(x), ca.DM(u), ca.DM(model.p0), 0))])
    jac = g.jacobian()
    nominal = np.array([model.info(n).nominal for n in model.algebraic_names])
    z = model.z0.copy()
    for _ in range(50):
        step = np.linalg.solve(np.array(jac(z, 0), dtype=float),
                               -np.array(g(z), dtype=float).ravel())
        z += step
        if np.all(np.abs(step) <= 1e-13 * (np.abs(z) + nominal)):
            return z
    raise AssertionError(f"the compiled algebraic equations did not converge at x = {x}")


def check(spec: CircuitSpec, rng: np.random.Generator, points: int, tally: Tally) -> None:
    """Compile `spec` and compare with the naive route at `points` random states; raise
    AssertionError with a runnable circuit on any disagreement."""
    system = spec.build()
    model = compile(system)
    naive = NaiveRoute(flatten(system))
    u = np.array([spec.inputs.get(n, 0.0) for n in model.input_names])
    for _ in range(points):
        x = _random_state(model, rng)
        z = _compiled_algebraic(model, x, u)
        ode = np.array(model.dae_function(0.0, x, z, u, [], model.p0)[0], dtype=float).ravel()
        values = dict(zip(model.observable_names, np.array(model.observe_function(
            0.0, x, z, u, [], model.p0), dtype=float).ravel()))
        x_named = {n: values[n] for n in naive.diff_names}
        u_named = dict(zip(model.input_names, u))
        try:
            sol = naive.solve(x_named, u_named)
        except NaiveRouteError:
            # Gauss-Newton from the start values can stall on the machines' efficiency
            # laws; from the compiled values it still converges to the unique x' and z
            # (uniqueness is checked), so a wrong compiled value cannot survive.
            guess = np.zeros(naive.scale.size)
            for k, n in enumerate(naive.diff_names):
                guess[k] = values.get(f"der({n})", 0.0)
            for k, n in enumerate(naive.alg_names):
                guess[naive.n_dx + k] = values[n]
            sol = naive.solve(x_named, u_named, y_guess=guess)
            tally.features["naive solves warm-started"] += 1
        problems = []
        for k, name in enumerate(model.state_names):
            if name in sol.derivatives:
                _compare(f"der({name})", ode[k], sol.derivatives[name],
                         model.info(name).nominal, problems)
        for name, value in sol.algebraic.items():
            _compare(name, values[name], value, model.info(name).nominal, problems)
        if problems:
            state = dict(zip(model.state_names, x))
            raise AssertionError(
                "compiled model and naive route disagree at the state "
                f"{state}:\n  " + "\n  ".join(problems[:12])
                + f"\ncircuit:\n{spec.to_python()}")
    tally.add(spec, model, points)


def _compare(name: str, compiled: float, naive: float, nominal: float,
             problems: list[str]) -> None:
    scale = max(abs(compiled), abs(naive), abs(nominal))
    if not abs(compiled - naive) <= TOLERANCE * scale:
        problems.append(f"{name}: compiled {compiled:.12g}, naive {naive:.12g}")
