"""Designs of experiments: the points a study runs.

A `Factor` is one varied quantity (a parameter, an input, an option of a model factory or
anything a study's evaluate function understands), given by its levels or by a numeric range.
A `Design` is the table of points (one row a point, one column a factor) with the factors'
units; `grid` (full factorial), `latin_hypercube` and `sobol` (through `scipy.stats.qmc`) and
`from_points` (user-given rows) build one.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import pandas as pd


@dataclass(frozen=True)
class Factor:
    """One varied quantity of a study.

    Attributes:
        name: the column name (for instance a model parameter such as ``"leakage.K"``).
        levels: the values of a grid, or the choices of a categorical factor (numbers or
            strings). Sampled designs draw among them with equal probability.
        low, high: the range of a continuous factor, sampled by `latin_hypercube` and
            `sobol`; `Factor.linspace` turns a range into levels for a grid.
        unit: unit of the values (``"degC"``, ``"1"``, ``""`` for a category).
        description: what the factor is.
    """

    name: str
    levels: tuple[Any, ...] | None = None
    low: float | None = None
    high: float | None = None
    unit: str = ""
    description: str = ""

    def __post_init__(self) -> None:
        if not self.name:
            raise ValueError("Factor: the name must not be empty")
        if self.levels is not None:
            object.__setattr__(self, "levels", tuple(self.levels))
            if not self.levels:
                raise ValueError(f"Factor {self.name!r}: levels must not be empty")
            if len(set(self.levels)) != len(self.levels):
                raise ValueError(f"Factor {self.name!r}: repeated levels {self.levels}")
        elif self.low is None or self.high is None:
            raise ValueError(f"Factor {self.name!r}: give levels or both low and high")
        else:
            low, high = float(self.low), float(self.high)
            if not (math.isfinite(low) and math.isfinite(high)) or not low < high:
                raise ValueError(f"Factor {self.name!r}: need finite low < high, got "
                                 f"low = {self.low!r}, high = {self.high!r}")

    @classmethod
    def linspace(cls, name: str, low: float, high: float, n: int, unit: str = "",
                 description: str = "") -> Factor:
        """`n` equally spaced levels from `low` to `high` (both included)."""
        if n < 1:
            raise ValueError(f"Factor {name!r}: n must be at least 1, got {n}")
        levels = np.linspace(float(low), float(high), int(n)).tolist()
        return cls(name, tuple(levels), float(low), float(high), unit, description)

    @property
    def continuous(self) -> bool:
        """True when the factor is sampled from its range rather than from levels."""
        return self.levels is None

    def from_unit_interval(self, u: np.ndarray) -> list[Any]:
        """Map samples in [0, 1) to values: the range linearly, levels by equal bins."""
        if self.levels is None:
            return (float(self.low) + u * (float(self.high) - float(self.low))).tolist()
        idx = np.minimum((u * len(self.levels)).astype(int), len(self.levels) - 1)
        return [self.levels[k] for k in idx]

    def describe(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": self.name, "unit": self.unit,
                               "description": self.description}
        if self.levels is not None:
            out["levels"] = [_plain(v) for v in self.levels]
        if self.low is not None:
            out["low"], out["high"] = float(self.low), float(self.high)
        return out


@dataclass(frozen=True)
class Design:
    """The points of a study: `points` has one row per point (index = point number, from 0)
    and one column per factor.

    Attributes:
        factors: the factors, in column order.
        points: the table of factor values.
        method: ``"grid"``, ``"latin_hypercube"``, ``"sobol"`` or ``"points"``.
        seed: the random seed of a sampled design (None otherwise).
    """

    factors: tuple[Factor, ...]
    points: pd.DataFrame
    method: str
    seed: int | None = None
    options: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.points)

    @property
    def units(self) -> dict[str, str]:
        return {f.name: f.unit for f in self.factors}

    def with_units(self, units: Mapping[str, str]) -> Design:
        """The same design with the units of the named factors set (others unchanged)."""
        factors = tuple(replace(f, unit=units.get(f.name, f.unit)) for f in self.factors)
        points = self.points.copy()
        points.attrs["units"] = {f.name: f.unit for f in factors}
        return replace(self, factors=factors, points=points)

    def rows(self) -> list[dict[str, Any]]:
        """The points as dicts of plain Python values, in order."""
        return [{k: _plain(v) for k, v in row.items()}
                for row in self.points.to_dict(orient="records")]

    def describe(self) -> dict[str, Any]:
        return {"method": self.method, "seed": self.seed, "points": len(self),
                "factors": [f.describe() for f in self.factors], **self.options}


def _plain(value: Any) -> Any:
    """numpy scalars as Python scalars (for JSON and for comparisons on resume)."""
    return value.item() if isinstance(value, np.generic) else value


def _check_names(factors: Sequence[Factor]) -> None:
    names = [f.name for f in factors]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise ValueError(f"design: repeated factor names {duplicates}")
    if not factors:
        raise ValueError("design: no factors given")


def _frame(factors: Sequence[Factor], columns: Mapping[str, list[Any]]) -> pd.DataFrame:
    frame = pd.DataFrame({f.name: columns[f.name] for f in factors})
    frame.index.name = "point"
    frame.attrs["units"] = {f.name: f.unit for f in factors}
    return frame


def grid(*factors: Factor) -> Design:
    """The full factorial design: every combination of the factors' levels, the last factor
    varying fastest."""
    _check_names(factors)
    for f in factors:
        if f.levels is None:
            raise ValueError(f"grid: factor {f.name!r} has a range but no levels; use "
                             f"Factor.linspace or give levels")
    combos = list(itertools.product(*(f.levels for f in factors)))
    columns = {f.name: [c[k] for c in combos] for k, f in enumerate(factors)}
    return Design(tuple(factors), _frame(factors, columns), "grid")


def _sampled(method: str, factors: Sequence[Factor], n: int, seed: int | None,
             sample: np.ndarray, **options: Any) -> Design:
    columns = {f.name: f.from_unit_interval(sample[:, k]) for k, f in enumerate(factors)}
    return Design(tuple(factors), _frame(factors, columns), method, seed, dict(options))


def latin_hypercube(factors: Sequence[Factor], n: int, seed: int | None = 0) -> Design:
    """`n` points of a Latin hypercube (`scipy.stats.qmc.LatinHypercube`): continuous
    factors over their range, level factors in equal bins."""
    from scipy.stats import qmc

    _check_names(factors)
    if n < 1:
        raise ValueError(f"latin_hypercube: n must be at least 1, got {n}")
    sample = qmc.LatinHypercube(d=len(factors), seed=seed).random(n)
    return _sampled("latin_hypercube", factors, n, seed, sample)


def sobol(factors: Sequence[Factor], n: int, seed: int | None = 0,
          scramble: bool = True) -> Design:
    """`n` points of a Sobol sequence (`scipy.stats.qmc.Sobol`); `n` must be a power of 2,
    which keeps the sequence's balance properties."""
    from scipy.stats import qmc

    _check_names(factors)
    if n < 1 or n & (n - 1):
        raise ValueError(f"sobol: n must be a power of 2, got {n}")
    sample = qmc.Sobol(d=len(factors), scramble=scramble, seed=seed).random(n)
    return _sampled("sobol", factors, n, seed, sample, scramble=scramble)


def from_points(factors: Sequence[Factor], rows: Iterable[Mapping[str, Any]]) -> Design:
    """A design of user-given points; each row gives a value for every factor."""
    _check_names(factors)
    rows = list(rows)
    names = [f.name for f in factors]
    for k, row in enumerate(rows):
        missing, extra = set(names) - set(row), set(row) - set(names)
        if missing or extra:
            raise ValueError(f"from_points: point {k} {dict(row)} lacks {sorted(missing)} or "
                             f"has unknown factors {sorted(extra)}")
    columns = {n: [row[n] for row in rows] for n in names}
    return Design(tuple(factors), _frame(factors, columns), "points")


__all__ = ["Design", "Factor", "from_points", "grid", "latin_hypercube", "sobol"]
