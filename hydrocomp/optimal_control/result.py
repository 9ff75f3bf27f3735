"""What a solve returns: the result on the grid, the constraints it violates, the error a
failed solve raises, and the way back from a result to a simulation (`replay`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..component import TimeTable
from ..errors import HydrocompError
from ..model import Model
from ..simulate import SimulationResult, simulate
from .terms import Signal


class OptimalControlError(HydrocompError):
    """The NLP did not converge or is infeasible; `result` holds the best iterate found."""

    def __init__(self, message: str, result: OptimalControlResult) -> None:
        super().__init__(message)
        self.result = result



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



def refine_grid(t_grid: Sequence[float], indicator: Sequence[float], threshold: float, *,
                factor: int = 2) -> np.ndarray:
    """The grid with each interval whose `indicator` (one value per interval, e.g. the
    largest of `OptimalControlProblem.local_errors` over the states that matter) exceeds
    `threshold` cut into `factor` equal parts; the other intervals and every point of
    `t_grid` stay, so that a solution on the old grid is a start point on the new one.

    Raises:
        ValueError: the indicator does not fit the grid, or `factor` < 2.
    """
    grid = np.asarray(t_grid, dtype=float).ravel()
    ind = np.asarray(indicator, dtype=float).ravel()
    if ind.size != grid.size - 1:
        raise ValueError(f"refine_grid: {grid.size - 1} intervals but {ind.size} indicator "
                         f"values")
    if int(factor) != factor or factor < 2:
        raise ValueError(f"refine_grid: factor must be an integer >= 2, got {factor!r}")
    split = np.flatnonzero(np.abs(ind) > threshold)
    fractions = np.arange(1, int(factor)) / factor
    new = (grid[split, None] + np.diff(grid)[split, None] * fractions[None, :]).ravel()
    return np.union1d(grid, new)
