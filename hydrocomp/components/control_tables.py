"""Look-up tables as signal blocks: two RealInputs in, a RealOutput out.

The thesis's variable-motor controller reads its motor swash angle from the optimal table
(Table 3), indexed by the speed ratio w_m / w_p and the motor torque. `LookupTable2D` is that
block for any table on a rectangular grid; `hydrocomp.design.lookup.DisplacementTable.component`
makes one from an optimal-displacement table.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from ..component import Component


class LookupTable2D(Component):
    """Bilinear interpolation in a table over a rectangular grid, inputs clamped to it::

        y = table(min(max(u1, grid_1[0]), grid_1[-1]), min(max(u2, grid_2[0]), grid_2[-1]))

    # Configuration (constructor arguments; the table is structural, not a parameter)
    - `grid_1`, `grid_2`: strictly increasing breakpoints of the two inputs, >= 2 each.
    - `values`: table values, shape (len(grid_1), len(grid_2)), finite.
    - `inputs`: names of the two RealInputs (``("u1", "u2")``); `input_units` their units.
    - `output`: name of the RealOutput (``"y"``); `output_unit` its unit.

    # Ports
    - two RealInputs (named by `inputs`) and one RealOutput (named by `output`).

    The interpolant is a CasADi ``linear`` interpolant, which the simulator and the code
    generator evaluate as a function call inside the equations.
    """

    def __init__(self, name: str | None, grid_1: Sequence[float], grid_2: Sequence[float],
                 values: np.ndarray, *, inputs: tuple[str, str] = ("u1", "u2"),
                 input_units: tuple[str, str] = ("1", "1"), output: str = "y",
                 output_unit: str = "1") -> None:
        g1 = np.asarray(grid_1, dtype=float).ravel()
        g2 = np.asarray(grid_2, dtype=float).ravel()
        table = np.asarray(values, dtype=float)
        where = f"LookupTable2D {name!r}"
        for label, grid in (("grid_1", g1), ("grid_2", g2)):
            if grid.size < 2 or not np.all(np.isfinite(grid)) or np.any(np.diff(grid) <= 0):
                raise ValueError(f"{where}: {label} must hold at least two strictly "
                                 f"increasing finite values, got {grid.tolist()}")
        if table.shape != (g1.size, g2.size):
            raise ValueError(f"{where}: values have shape {table.shape}, expected "
                             f"(len(grid_1), len(grid_2)) = {(g1.size, g2.size)}")
        if not np.all(np.isfinite(table)):
            raise ValueError(f"{where}: values must be finite (fill infeasible cells first)")
        if len(set(inputs)) != 2 or output in inputs:
            raise ValueError(f"{where}: the two inputs and the output need distinct names, "
                             f"got inputs {inputs} and output {output!r}")
        self.grid_1, self.grid_2, self.values = g1, g2, table
        self.input_names, self.input_units = tuple(inputs), tuple(input_units)
        self.output_name, self.output_unit = output, output_unit
        self.function = ca.interpolant(f"{name or 'table'}_interpolant", "linear", [g1, g2],
                                       table.ravel(order="F"))
        super().__init__(name)

    def build(self) -> None:
        u1 = self.input(self.input_names[0], unit=self.input_units[0],
                        description="first table input")
        u2 = self.input(self.input_names[1], unit=self.input_units[1],
                        description="second table input")
        a = ca.fmin(ca.fmax(u1, self.grid_1[0]), self.grid_1[-1])
        b = ca.fmin(ca.fmax(u2, self.grid_2[0]), self.grid_2[-1])
        self.output(self.output_name, self.function(ca.vertcat(a, b)),
                    unit=self.output_unit, description="interpolated table value")
