"""The vocabulary of an optimal-control problem: the controls, the objective terms, the
path and point constraints, and the signals and bounds they are given as, with their values
on the grid."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Union

import numpy as np

from ..component import TimeTable

Signal = Union[float, Callable[[float], float], TimeTable]
Bound = Union[float, Sequence[float], np.ndarray, Callable[[float], float], TimeTable]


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

