"""The optimal-displacement table: CSV in and out, and a look-up for controllers.

A `DisplacementTable` holds the optimal motor swash fraction (and, where known, the pump
fraction, pressure, efficiency and status) on a grid of speed ratios ``r = w_m / w_p`` [1]
and motor torques ``T`` [N m]. The variable-motor controller of the thesis (chapter 4) reads
it as a look-up indexed by the measured speed ratio and torque:

- `DisplacementTable.interpolant` is a CasADi Function ``(r, T) -> x_m``, bilinear;
- `DisplacementTable.expression` gives an SX expression of two symbols, with the arguments
  clamped to the grid (no extrapolation), for use inside component equations;
- `DisplacementTable.component` gives a `LookupTable2D` component with RealInputs
  ``speed_ratio`` and ``torque`` and the RealOutput ``swash_fraction``.

Cells where no displacement is feasible are stored as NaN and looked up as `fill_value`
(1, full displacement, the fixed-motor setting) unless another is given.

CSV layout (one row per grid cell, a header line, SI units)::

    speed_ratio,torque,motor_swash_fraction,pump_swash_fraction,pressure,efficiency,status,
    viscosity,pump_speed
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from ..components.control_tables import LookupTable2D

if TYPE_CHECKING:
    from .transmission import OptimalDisplacement

#: Table 3 grid of the thesis: speed ratios w_m / w_p [1] and motor torques [N m].
TABLE_3_SPEED_RATIOS = (0.25, 0.5, 0.75, 1.0)
TABLE_3_TORQUES = (10.0, 25.0, 50.0, 100.0, 150.0, 200.0, 250.0, 300.0, 350.0, 400.0)

#: The thesis's Table 3: optimal motor swash fraction, rows by speed ratio, columns by torque.
THESIS_TABLE_3 = np.array([
    [0.07857, 0.1071, 0.1714, 0.4643, 1, 1, 1, 1, 1, 1],
    [0.1071, 0.1646, 0.9143, 1, 1, 1, 1, 1, 1, 1],
    [0.9, 0.9571, 0.9929, 1, 1, 1, 1, 1, 1, 1],
    [0.9929, 0.9929, 0.9857, 0.9857, 0.9786, 0.9786, 0.9714, 0.9643, 0.9643, 0.9571],
])

#: CSV columns, in order: name -> (attribute, unit).
CSV_COLUMNS: dict[str, tuple[str, str]] = {
    "speed_ratio": ("speed_ratio", "1"),
    "torque": ("torque", "N.m"),
    "motor_swash_fraction": ("motor_fraction", "1"),
    "pump_swash_fraction": ("pump_fraction", "1"),
    "pressure": ("pressure", "Pa"),
    "efficiency": ("efficiency", "1"),
    "status": ("status", ""),
    "viscosity": ("viscosity", "Pa.s"),
    "pump_speed": ("pump_speed", "rad/s"),
}


def _grid(values: Sequence[float], name: str) -> np.ndarray:
    grid = np.asarray(values, dtype=float).ravel()
    if grid.size < 2 or not np.all(np.isfinite(grid)) or np.any(np.diff(grid) <= 0):
        raise ValueError(f"DisplacementTable: the {name} grid must hold at least two "
                         f"strictly increasing finite values, got {grid.tolist()}")
    return grid


@dataclass(frozen=True)
class DisplacementTable:
    """Optimal motor swash fraction on a (speed ratio x torque) grid.

    Attributes:
        speed_ratios: r grid [1], increasing, at least two values.
        torques: T grid [N m], increasing, at least two values.
        motor_fraction: optimal x_m [1], shape (len(speed_ratios), len(torques)); NaN
            where infeasible.
        pump_fraction: x_p [1], pressure: P [Pa], efficiency: overall [1] (same shape,
            NaN when unknown).
        status: per cell, an `OperatingStatus` value as text ("" when unknown).
        viscosity: mu [Pa s] and pump_speed: w_p [rad/s] the table was made for (NaN when
            unknown).
    """

    speed_ratios: np.ndarray
    torques: np.ndarray
    motor_fraction: np.ndarray
    pump_fraction: np.ndarray | None = None
    pressure: np.ndarray | None = None
    efficiency: np.ndarray | None = None
    status: np.ndarray | None = None
    viscosity: float = math.nan
    pump_speed: float = math.nan
    _interpolants: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        r = _grid(self.speed_ratios, "speed ratio")
        T = _grid(self.torques, "torque")
        shape = (r.size, T.size)
        object.__setattr__(self, "speed_ratios", r)
        object.__setattr__(self, "torques", T)
        for name in ("motor_fraction", "pump_fraction", "pressure", "efficiency"):
            value = getattr(self, name)
            if value is None:
                if name == "motor_fraction":
                    raise ValueError("DisplacementTable: motor_fraction is required")
                value = np.full(shape, np.nan)
            value = np.asarray(value, dtype=float)
            if value.shape != shape:
                raise ValueError(f"DisplacementTable: {name} has shape {value.shape}, "
                                 f"expected (speed ratios, torques) = {shape}")
            object.__setattr__(self, name, value)
        status = self.status if self.status is not None else np.full(shape, "", dtype=object)
        status = np.asarray(status, dtype=object)
        if status.shape != shape:
            raise ValueError(f"DisplacementTable: status has shape {status.shape}, expected "
                             f"{shape}")
        object.__setattr__(self, "status", np.vectorize(str, otypes=[object])(status))
        bad = np.isfinite(self.motor_fraction) & ((self.motor_fraction <= 0)
                                                  | (self.motor_fraction > 1 + 1e-9))
        if np.any(bad):
            raise ValueError("DisplacementTable: motor fractions must lie in (0, 1]")

    # ----------------------------------------------------------------- construction
    @classmethod
    def thesis(cls) -> DisplacementTable:
        """The thesis's Table 3 (10W oil at 60 C, pump at 2000 rpm)."""
        return cls(np.array(TABLE_3_SPEED_RATIOS), np.array(TABLE_3_TORQUES),
                   THESIS_TABLE_3.copy(), viscosity=0.018, pump_speed=2000 * math.pi / 30)

    @classmethod
    def from_results(cls, speed_ratios: Sequence[float], torques: Sequence[float],
                     results: Sequence[OptimalDisplacement]) -> DisplacementTable:
        """A table from optimizer results listed row by row (speed ratio outer)."""
        r = np.asarray(speed_ratios, dtype=float)
        T = np.asarray(torques, dtype=float)
        if len(results) != r.size * T.size:
            raise ValueError(f"DisplacementTable.from_results: {len(results)} results for a "
                             f"{r.size} x {T.size} grid")
        shape = (r.size, T.size)

        def grid(attr: str) -> np.ndarray:
            return np.array([getattr(res, attr) for res in results], dtype=float
                            ).reshape(shape)

        for res, (rk, Tk) in zip(results, np.broadcast(r[:, None], T[None, :])):
            if not (math.isclose(res.speed_ratio, rk) and math.isclose(res.torque, Tk)):
                raise ValueError("DisplacementTable.from_results: results must be listed "
                                 "row by row, speed ratio outer")
        status = np.array([str(res.status) for res in results], dtype=object).reshape(shape)
        viscosities = {res.viscosity for res in results}
        speeds = {res.pump_speed for res in results}
        return cls(r, T, grid("motor_fraction"), grid("pump_fraction"), grid("pressure"),
                   grid("efficiency"), status,
                   viscosities.pop() if len(viscosities) == 1 else math.nan,
                   speeds.pop() if len(speeds) == 1 else math.nan)

    # ------------------------------------------------------------------------ CSV
    def to_csv(self, path: str | Path) -> Path:
        """Write the table, one row per cell (see the module docstring for the columns)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(list(CSV_COLUMNS))
            for i, r in enumerate(self.speed_ratios):
                for j, T in enumerate(self.torques):
                    writer.writerow([
                        _number(r), _number(T), _number(self.motor_fraction[i, j]),
                        _number(self.pump_fraction[i, j]), _number(self.pressure[i, j]),
                        _number(self.efficiency[i, j]), self.status[i, j],
                        _number(self.viscosity), _number(self.pump_speed)])
        return path

    @classmethod
    def from_csv(cls, path: str | Path) -> DisplacementTable:
        """Read a table written by `to_csv` (or any CSV with at least the columns
        ``speed_ratio``, ``torque`` and ``motor_swash_fraction`` covering a full grid)."""
        path = Path(path)
        with path.open(newline="") as handle:
            rows = list(csv.DictReader(handle))
        if not rows:
            raise ValueError(f"{path}: no rows")
        for column in ("speed_ratio", "torque", "motor_swash_fraction"):
            if column not in rows[0]:
                raise ValueError(f"{path}: missing column {column!r}; columns are "
                                 f"{list(rows[0])}")
        r = np.unique([float(row["speed_ratio"]) for row in rows])
        T = np.unique([float(row["torque"]) for row in rows])
        shape = (r.size, T.size)
        cells: dict[str, np.ndarray] = {name: np.full(shape, np.nan) for name in
                                        ("motor_swash_fraction", "pump_swash_fraction",
                                         "pressure", "efficiency")}
        status = np.full(shape, "", dtype=object)
        seen = np.zeros(shape, dtype=bool)
        for number, row in enumerate(rows, start=2):
            i = int(np.searchsorted(r, float(row["speed_ratio"])))
            j = int(np.searchsorted(T, float(row["torque"])))
            if seen[i, j]:
                raise ValueError(f"{path}, line {number}: cell (speed_ratio "
                                 f"{row['speed_ratio']}, torque {row['torque']}) repeated")
            seen[i, j] = True
            for name in cells:
                if row.get(name) not in (None, ""):
                    cells[name][i, j] = float(row[name])
            status[i, j] = row.get("status") or ""
        if not seen.all():
            missing = [(r[i], T[j]) for i, j in zip(*np.nonzero(~seen))][:5]
            raise ValueError(f"{path}: the table does not cover the full grid; missing "
                             f"(speed ratio, torque) cells such as {missing}")

        def constant(name: str) -> float:
            values = {row.get(name) for row in rows} - {None, ""}
            return float(values.pop()) if len(values) == 1 else math.nan

        return cls(r, T, cells["motor_swash_fraction"], cells["pump_swash_fraction"],
                   cells["pressure"], cells["efficiency"], status, constant("viscosity"),
                   constant("pump_speed"))

    # --------------------------------------------------------------------- look-up
    def filled(self, fill_value: float = 1.0) -> np.ndarray:
        """The motor fractions with infeasible (NaN) cells replaced by `fill_value` [1]."""
        return np.where(np.isfinite(self.motor_fraction), self.motor_fraction, fill_value)

    def interpolant(self, fill_value: float = 1.0) -> ca.Function:
        """A CasADi Function ``(r, T) -> x_m``, bilinear on the grid (it extrapolates
        linearly outside it; `expression` clamps)."""
        key = float(fill_value)
        if key not in self._interpolants:
            self._interpolants[key] = ca.interpolant(
                "optimal_motor_fraction", "linear", [self.speed_ratios, self.torques],
                self.filled(fill_value).ravel(order="F"))
        return self._interpolants[key]

    def expression(self, speed_ratio: ca.SX, torque: ca.SX,
                   fill_value: float = 1.0) -> ca.SX:
        """The looked-up motor fraction as an SX expression of `speed_ratio` [1] and
        `torque` [N m], both clamped to the grid."""
        r = ca.fmin(ca.fmax(speed_ratio, self.speed_ratios[0]), self.speed_ratios[-1])
        T = ca.fmin(ca.fmax(torque, self.torques[0]), self.torques[-1])
        return self.interpolant(fill_value)(ca.vertcat(r, T))

    def __call__(self, speed_ratio: float | np.ndarray, torque: float | np.ndarray,
                 fill_value: float = 1.0) -> float | np.ndarray:
        """The looked-up motor fraction at numeric points (clamped to the grid) [1]."""
        r, T = np.broadcast_arrays(np.asarray(speed_ratio, dtype=float),
                                   np.asarray(torque, dtype=float))
        points = np.vstack([np.clip(r.ravel(), self.speed_ratios[0], self.speed_ratios[-1]),
                            np.clip(T.ravel(), self.torques[0], self.torques[-1])])
        f = self.interpolant(fill_value)
        values = np.asarray(f.map(points.shape[1])(points)).ravel()
        return float(values[0]) if r.ndim == 0 else values.reshape(r.shape)

    def component(self, name: str = "displacement_table",
                  fill_value: float = 1.0) -> LookupTable2D:
        """A `LookupTable2D` component: RealInputs ``speed_ratio`` [1] and ``torque`` [N m],
        RealOutput ``swash_fraction`` [1]."""
        return LookupTable2D(name, self.speed_ratios, self.torques, self.filled(fill_value),
                             inputs=("speed_ratio", "torque"), input_units=("1", "N.m"),
                             output="swash_fraction", output_unit="1")

    def format(self, digits: int = 4) -> str:
        """The motor fractions as a text table in the layout of the thesis's Table 3."""
        head = "r \\ T".ljust(7) + " ".join(f"{T:>7g}" for T in self.torques)
        lines = [head]
        for i, r in enumerate(self.speed_ratios):
            cells = " ".join(f"{v:7.{digits}f}" if np.isfinite(v) else "    ---"
                             for v in self.motor_fraction[i])
            lines.append(f"{r:<7g}" + cells)
        return "\n".join(lines)


def _number(value: float) -> str:
    return "" if value is None or not np.isfinite(value) else repr(float(value))
