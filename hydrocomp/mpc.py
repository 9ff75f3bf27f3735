"""Model-predictive control: the optimal-control transcription over a receding horizon, run
in the loop on a simulated plant.

A `ModelPredictiveController` holds one `OptimalControlProblem` on a horizon of `horizon`
intervals of `dt` seconds, built once. At every sample it moves the horizon to the current
time and state (`OptimalControlProblem.shift`: the other inputs, the references and the
path bounds are functions of absolute time), solves it with IPOPT from the previous
solution shifted by one interval, and applies the first control value, held until the next
sample. The solver is reused across samples, so a step costs IPOPT's iterations only.

`closed_loop(plant, controller, t_end)` runs it: between samples the plant (the same model,
or another with the same input and state names, e.g. a perturbed one) is integrated by
SUNDIALS (`simulate`), independently of the transcription, from the state the previous
sample ended in. The controller measures the plant's full state.

The controller is a sampled-data object rather than a symbolic `Component`: its output is
the solution of an NLP at each sample, not an expression of its inputs.
"""

from __future__ import annotations

import time as _time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import HydrocompError, SimulationError
from .model import Model
from .optimal_control import (
    Constraint,
    Control,
    Objective,
    OptimalControlProblem,
    OptimalControlResult,
    Signal,
)
from .simulate import SimulationResult, simulate


@dataclass
class MpcStep:
    """One sample: time [s], the controls applied, IPOPT's status and iterations, and the
    wall time of the solve [s]."""

    t: float
    controls: dict[str, float]
    status: str
    iterations: int
    solve_time_s: float


class ModelPredictiveController:
    """Receding-horizon optimal control of a compiled model.

    Args:
        model: the prediction model.
        dt: sample time [s], also the control interval of the horizon.
        horizon: number of intervals predicted.
        controls, objective, constraints, inputs, parameters, degree: as for
            `OptimalControlProblem`, over the horizon; bounds, references and inputs given
            as callables or `TimeTable`s of absolute time follow the moving horizon.
        solver_options: IPOPT and nlpsol options (default ``max_iter`` 200: a sample has
            a deadline, and a step that fails applies IPOPT's best iterate).
    """

    def __init__(self, model: Model, dt: float, horizon: int, *,
                 controls: Sequence[str | Control], objective: Objective,
                 constraints: Sequence[Constraint] = (),
                 inputs: Mapping[str, Signal] | None = None,
                 parameters: Mapping[str, float] | None = None, degree: int = 3,
                 initial: Mapping[str, float] | None = None,
                 solver_options: Mapping[str, Any] | None = None) -> None:
        if not (isinstance(horizon, int) and horizon >= 1):
            raise ValueError(f"mpc: horizon must be a positive number of intervals, got "
                             f"{horizon!r}")
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"mpc: dt must be a positive time [s], got {dt!r}")
        self.dt, self.horizon = float(dt), horizon
        self.problem = OptimalControlProblem(
            model, np.arange(horizon + 1) * self.dt, controls=controls, objective=objective,
            constraints=constraints, inputs=inputs, parameters=parameters, degree=degree,
            initial=initial, solver_options={"print_level": 0, "max_iter": 200,
                                             **dict(solver_options or {})})
        self.steps: list[MpcStep] = []
        self.last: OptimalControlResult | None = None

    @property
    def control_names(self) -> list[str]:
        return [c.name for c in self.problem.controls]

    def step(self, t: float, states: Mapping[str, float]) -> dict[str, float]:
        """The controls to apply from time `t` [s] on, given the measured states by name."""
        problem = self.problem
        problem.shift(t, states)
        x0 = None if self.last is None else self._shifted(self.last)
        result = problem.solve(x0)
        if not result.success:
            warnings.warn(f"mpc at t = {t:g} s: IPOPT returned {result.status}; applying its "
                          f"best iterate", stacklevel=2)
        self.last = result
        first = {name: float(values[0]) for name, values in result.controls.items()}
        self.steps.append(MpcStep(float(t), first, result.status,
                                  int(result.stats["iterations"]),
                                  float(result.stats["solve_time_s"])))
        return first

    def _shifted(self, result: OptimalControlResult) -> np.ndarray:
        """The previous solution one interval on: each per-interval block of the NLP
        variables moves left by one interval and the last interval is repeated."""
        problem, w = self.problem, result._w
        assert w is not None
        N, d = problem.N, problem.degree
        blocks = ([problem.nd * d, problem.nz * d] if problem.method == "collocation"
                  else [])
        pieces, start = [], 0
        for rows in blocks:
            block = w[start:start + rows * N].reshape(N, rows)
            pieces.append(np.vstack([block[1:], block[-1:]]).ravel())
            start += rows * N
        n_nodes = problem.n_u_nodes
        u = w[start:start + problem.nc * n_nodes].reshape(n_nodes, problem.nc)
        pieces.append(np.vstack([u[1:], u[-1:]]).ravel())
        return np.concatenate(pieces)

    def solve_times(self) -> np.ndarray:
        """Wall time of each sample's solve [s]."""
        return np.array([s.solve_time_s for s in self.steps])


@dataclass
class ClosedLoopResult:
    """The plant's trajectories at the samples (`trajectory`, a `SimulationResult`), the
    controller's per-sample account (`steps`) and whether the run reached its end."""

    trajectory: SimulationResult
    steps: list[MpcStep]
    completed: bool
    error: str | None = None
    stats: dict[str, Any] = field(default_factory=dict)


def closed_loop(plant: Model, controller: ModelPredictiveController, t_end: float, *,
                initial: Mapping[str, float] | None = None,
                inputs: Mapping[str, Signal] | None = None,
                parameters: Mapping[str, float] | None = None, rtol: float = 1e-8,
                atol: float = 1e-8) -> ClosedLoopResult:
    """Run `controller` on `plant` from t = 0 to `t_end` [s], one sample every
    `controller.dt`. `inputs` are the plant's other inputs (default: the controller's
    problem's). A failed plant integration or a failed step ends the run early and keeps
    what was computed (``completed`` False, ``error`` says why)."""
    dt = controller.dt
    n = int(round(t_end / dt))
    if n < 1 or abs(n * dt - t_end) > 1e-9 * max(t_end, 1.0):
        raise ValueError(f"closed_loop: t_end = {t_end} s is not a whole number of samples "
                         f"of {dt} s")
    missing = [c for c in controller.control_names if c not in plant.input_names]
    if missing:
        raise KeyError(f"closed_loop: the plant {plant.name!r} has no input(s) {missing}")
    other = dict(controller.problem.inputs if inputs is None else inputs)
    states = {name: float(v) for name, v in zip(plant.state_names,
                                                plant.initial_values(dict(initial or {}))[0])}
    names = None
    columns: list[np.ndarray] = []
    times: list[float] = []
    applied: dict[str, list[float]] = {c: [] for c in controller.control_names}
    completed, error = True, None
    wall = _time.perf_counter()
    plant_time = 0.0
    for k in range(n):
        t = k * dt
        try:
            u = controller.step(t, {s: states[s] for s in controller.problem.model.state_names
                                    if s in states})
        except HydrocompError as exc:
            completed, error = False, f"controller at t = {t:g} s: {exc}"
            break
        tick = _time.perf_counter()
        try:
            res = simulate(plant, t=[t, t + dt], inputs={**other, **u}, initial=states,
                           parameters=parameters, rtol=rtol, atol=atol)
        except SimulationError as exc:
            completed, error = False, f"plant at t = {t:g} s: {exc}"
            break
        plant_time += _time.perf_counter() - tick
        names = names or res.names
        columns.append(res.values[:, 0])
        times.append(t)
        for c in applied:
            applied[c].append(u[c])
        states = {s: res.final(s) for s in plant.state_names}
        last = res
    if columns:
        columns.append(last.values[:, -1])
        times.append(times[-1] + dt)
    values = np.array(columns).T if columns else np.zeros((0, 0))
    trajectory = SimulationResult(np.array(times), names or [], values,
                                  parameters=dict(parameters or {}))
    steps = list(controller.steps)
    solve = np.array([s.solve_time_s for s in steps]) if steps else np.zeros(0)
    stats = {"samples": len(times) - 1 if times else 0, "wall_time_s":
             _time.perf_counter() - wall, "plant_time_s": plant_time,
             "solve_time_mean_s": float(solve.mean()) if solve.size else float("nan"),
             "solve_time_max_s": float(solve.max()) if solve.size else float("nan"),
             "iterations_mean": float(np.mean([s.iterations for s in steps]))
             if steps else float("nan"), "applied": {c: np.array(v) for c, v in
                                                      applied.items()}}
    return ClosedLoopResult(trajectory, steps, completed, error, stats)
