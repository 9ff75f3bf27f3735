"""Steady states (trim points) of a compiled model: ``0 = f(x, z, u, p)``, ``0 = g(x, z, u, p)``.

The unknowns are the states and algebraic variables, plus any inputs set free to meet
targets on chosen variables (the pump swash fraction that holds a motor speed, say). States
whose derivative cannot vanish at a useful operating point (an angle that integrates a
nonzero speed) are held at a given value instead. The system is solved by Newton's method
(CasADi's rootfinder) on unknowns scaled by their nominal values and residuals scaled by the
rows of the Jacobian at the guess.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .component import Component
from .errors import HydrocompError
from .model import Model
from .structure import incidence, unmatched


class SteadyStateError(HydrocompError, ValueError):
    """No steady state was found; the message names the unsatisfied equations.

    Attributes:
        unsatisfied: per unsatisfied equation ("der(hose.p) = 0", "target inertia.w = 100"),
            its scaled residual at the end of the iterations.
    """

    def __init__(self, message: str, unsatisfied: dict[str, float]) -> None:
        super().__init__(message)
        self.unsatisfied = unsatisfied


@dataclass
class SteadyState(Mapping):
    """A steady state: every state, algebraic variable and input by name (a read-only
    mapping), the parameter overrides it holds for, and the solver's scaled residual.

    Pass it to `linearize` as operating point: its parameters are used unless others are
    given.
    """

    model_name: str
    states: dict[str, float]
    algebraic: dict[str, float]
    inputs: dict[str, float]
    parameters: dict[str, float] = field(default_factory=dict)
    residual: float = 0.0
    held: list[str] = field(default_factory=list)

    @property
    def operating_point(self) -> dict[str, float]:
        """States and inputs, as `linearize` and `simulate(initial=...)` take them."""
        return {**self.states, **self.inputs}

    @property
    def x(self) -> np.ndarray:
        return np.array(list(self.states.values()), dtype=float)

    @property
    def z(self) -> np.ndarray:
        return np.array(list(self.algebraic.values()), dtype=float)

    @property
    def u(self) -> np.ndarray:
        return np.array(list(self.inputs.values()), dtype=float)

    def _all(self) -> dict[str, float]:
        return {**self.states, **self.algebraic, **self.inputs}

    def __getitem__(self, name: str) -> float:
        return self._all()[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._all())

    def __len__(self) -> int:
        return len(self._all())


def steady_state(system: Model | Component, *, inputs: Mapping[str, float] | None = None,
                 parameters: Mapping[str, float] | None = None,
                 guess: Mapping[str, float] | None = None,
                 free: Sequence[str] = (), targets: Mapping[str, float] | None = None,
                 hold: Sequence[str] = (), t: float = 0.0, tol: float = 1e-10,
                 max_iter: int = 100) -> SteadyState:
    """Solve for a steady state of `system`.

    Args:
        inputs: input values by name [SI]; inputs not given keep their start values.
        parameters: parameter overrides by name.
        guess: start guesses of states, algebraic variables and free inputs by name (the
            model's start values otherwise).
        free: inputs that become unknowns; there must be as many `targets`.
        targets: values [SI] of observable variables (states, algebraic variables, outputs,
            any named quantity) that the free inputs must meet.
        hold: states held at their `guess` (or start) value whose derivative need not
            vanish, such as an angle integrating a speed.
        t: time [s] at which the model is evaluated (for time-dependent models).
        tol: tolerance on the scaled residuals (derivatives in nominal values per second,
            equations scaled by their largest Jacobian entry at the guess).
        max_iter: Newton iterations.

    Raises:
        SteadyStateError: Newton's method did not converge; the message lists the equations
            left unsatisfied, largest residual first.
        KeyError: an unknown name in `inputs`, `guess`, `free`, `targets` or `hold`.
        ValueError: `free` and `targets` differ in number.
    """
    model = system if isinstance(system, Model) else system.compile()
    inputs, guess, targets = dict(inputs or {}), dict(guess or {}), dict(targets or {})
    free, hold = list(free), list(hold)
    _check_names(model, inputs, guess, free, targets, hold)
    if len(free) != len(targets):
        raise ValueError(f"steady_state of {model.name!r}: {len(free)} free input(s) {free} "
                         f"but {len(targets)} target(s) {list(targets)}; each freed input "
                         f"needs one target")
    p = model.parameter_vector(parameters)
    x0, z0 = model.initial_values({k: v for k, v in guess.items()
                                   if k in model.state_names or k in model.algebraic_names})
    u0 = model.u0.copy()
    for k, name in enumerate(model.input_names):
        u0[k] = inputs.get(name, u0[k])
        if name in free:
            u0[k] = guess.get(name, u0[k])

    free_x = [k for k, n in enumerate(model.state_names) if n not in hold]
    free_u = [model.input_names.index(n) for n in free]
    nominal = np.concatenate([
        [model.info(model.state_names[k]).nominal for k in free_x],
        [model.info(n).nominal for n in model.algebraic_names],
        [model.info(n).nominal for n in free]])
    w = ca.SX.sym("w", nominal.size)
    ws = w * ca.DM(nominal)
    nfx, nz = len(free_x), model.nz
    x = ca.SX(_column(x0))
    for j, k in enumerate(free_x):
        x[k] = ws[j]
    u = ca.SX(_column(u0))
    for j, k in enumerate(free_u):
        u[k] = ws[nfx + nz + j]
    z = ws[nfx:nfx + nz] if nz else ca.SX(0, 1)
    table0 = ca.DM([tb(t) for tb in model.tables]) if model.tables else ca.DM(0, 1)
    x_nominal = np.array([model.info(n).nominal for n in model.state_names])
    exprs = [model.ode[k] / x_nominal[k] for k in free_x]
    exprs += [model.alg[k] for k in range(nz)]
    exprs += [(model.expression(n) - v) / model.info(n).nominal for n, v in targets.items()]
    labels = [f"der({model.state_names[k]}) = 0" for k in free_x]
    labels += [f"algebraic equation of {n}" for n in model.algebraic_names]
    labels += [f"target {n} = {v:g}" for n, v in targets.items()]
    residual = ca.vertcat(*exprs) if exprs else ca.SX(0, 1)
    residual = ca.substitute(residual, ca.vertcat(model.t, model.x, model.z, model.u,
                                                  model.table_u, model.p),
                             ca.vertcat(t, x, z, u, table0, _column(p)))
    w0 = np.concatenate([x0[free_x], z0, u0[free_u]]) / nominal
    _check_determined(model, residual, w, labels, free_x, free)
    jacobian = ca.Function("steady_state_jacobian", [w], [ca.jacobian(residual, w)])
    row = np.abs(np.array(jacobian(w0), dtype=float)).max(axis=1) if nominal.size else np.ones(0)
    row[~np.isfinite(row) | (row == 0)] = 1.0
    F = ca.Function("steady_state_residual", [w], [residual / ca.DM(row)])
    if nominal.size:
        finder = ca.rootfinder("steady_state", "newton", F,
                               {"abstol": tol, "max_iter": max_iter, "error_on_fail": False})
        sol = np.array(finder(w0), dtype=float).ravel()
        res = np.array(F(sol), dtype=float).ravel()
        if not (np.all(np.isfinite(res)) and np.abs(res).max(initial=0.0) <= tol * 10):
            # Plain Newton overshoots from a poor guess: retry with KINSOL's line search.
            damped = ca.rootfinder("steady_state_damped", "kinsol", F, {
                "abstol": tol, "max_iter": max_iter, "error_on_fail": False,
                "strategy": "linesearch", "print_level": 0})
            sol = np.array(damped(w0), dtype=float).ravel()
    else:
        sol = w0
    res = np.array(F(sol), dtype=float).ravel()
    if not (np.all(np.isfinite(sol)) and np.all(np.isfinite(res))
            and np.abs(res).max(initial=0.0) <= tol * 10):
        order = np.argsort(-np.nan_to_num(np.abs(res), nan=np.inf))
        unsatisfied = {labels[i]: float(res[i]) for i in order
                       if not abs(res[i]) <= tol * 10}
        listed = "; ".join(f"{k} (scaled residual {v:.3g})"
                           for k, v in list(unsatisfied.items())[:8])
        hint = ""
        if any(lbl.startswith("der(") for lbl in unsatisfied):
            hint = (" A state whose derivative cannot vanish (an angle at a nonzero speed) "
                    "can be held with hold=[...]; an unreachable target may need other free "
                    "inputs or a better guess.")
        raise SteadyStateError(
            f"no steady state of {model.name!r} found (Newton's method, {max_iter} "
            f"iterations at most): unsatisfied equations {listed}.{hint}", unsatisfied)
    values = sol * nominal
    for j, name in enumerate(free):
        info, value = model.info(name), values[nfx + nz + j]
        if not info.min <= value <= info.max:
            raise SteadyStateError(
                f"no steady state of {model.name!r} within the range of the free input "
                f"{name!r}: meeting the targets {targets} needs {name} = {value:.6g}, outside "
                f"[{info.min:g}, {info.max:g}]", {f"range of {name}": float(value)})
    xs = x0.copy()
    xs[free_x] = values[:nfx]
    us = u0.copy()
    us[free_u] = values[nfx + nz:]
    return SteadyState(
        model.name, dict(zip(model.state_names, xs.tolist())),
        dict(zip(model.algebraic_names, values[nfx:nfx + nz].tolist())),
        dict(zip(model.input_names, us.tolist())), dict(parameters or {}),
        float(np.abs(res).max(initial=0.0)), hold)


def _check_determined(model: Model, residual: ca.SX, w: ca.SX, labels: list[str],
                      free_x: list[int], free: list[str]) -> None:
    """A SteadyStateError naming the unknowns no equation determines (a volume alone, whose
    derivative vanishes at any pressure), before Newton's method meets a structurally
    singular Jacobian (CasADi's rootfinder refuses it with a RuntimeError)."""
    sparsity = ca.jacobian_sparsity(residual, w)
    if w.numel() == 0 or ca.sprank(sparsity) == w.numel():
        return
    equations, unknowns = unmatched(incidence(sparsity), w.numel())
    names = ([model.state_names[k] for k in free_x] + list(model.algebraic_names) + free)
    loose = [names[j] for j in unknowns]
    states = [n for n in loose if n in model.state_names]
    hint = (f"; hold such states at their guess with hold={states!r}" if states else "")
    raise SteadyStateError(
        f"no unique steady state of {model.name!r}: no equation determines "
        f"{', '.join(loose)} (structurally; the equations left over: "
        f"{', '.join(labels[i] for i in equations)}){hint}",
        {labels[i]: float("nan") for i in equations})


def _column(values: np.ndarray) -> ca.DM:
    return ca.DM(np.asarray(values, dtype=float).reshape(-1, 1)) if np.size(values) \
        else ca.DM(0, 1)


def _check_names(model: Model, inputs: dict, guess: dict, free: list, targets: dict,
                 hold: list) -> None:
    known = set(model.state_names) | set(model.algebraic_names) | set(model.input_names)
    for where, names, allowed in (
            ("inputs", inputs, set(model.input_names)), ("guess", guess, known),
            ("free", free, set(model.input_names)), ("hold", hold, set(model.state_names)),
            ("targets", targets, set(model.observable_names))):
        for name in names:
            if name not in allowed:
                kinds = {"inputs": "an input", "free": "an input", "hold": "a state",
                         "guess": "a state, algebraic variable or input",
                         "targets": "a variable"}[where]
                raise KeyError(f"steady_state of {model.name!r}: {where}: {name!r} is not "
                               f"{kinds} of the model")
