"""A time table's closed form (what code generation and FMU export use) equals the table
the simulator feeds, beyond its ends included: `TimeTable` holds its first and last
values there (its docstring), the form must not extrapolate."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from hydrocomp.component import TimeTable


@pytest.mark.parametrize("interpolation", ["linear", "hold"])
def test_closed_form_equals_the_table_everywhere(interpolation):
    table = TimeTable([0.2, 0.5, 0.8], [1.0, -2.0, 4.0], interpolation)
    t = ca.SX.sym("t")
    form = ca.Function("form", [t], [table.expression(t)])
    times = np.array([-1.0, 0.0, 0.2, 0.35, 0.5, 0.65, 0.8, 0.9, 5.0])
    values = np.array([float(form(x)) for x in times])
    assert np.allclose(values, table(times), rtol=0.0, atol=1e-14)
    # by hand: the ends are held, the linear table halfway between its points
    held = {"linear": [1.0, 1.0, 1.0, -0.5, -2.0, 1.0, 4.0, 4.0, 4.0],
            "hold": [1.0, 1.0, 1.0, 1.0, -2.0, -2.0, 4.0, 4.0, 4.0]}[interpolation]
    assert np.allclose(values, held, rtol=0.0, atol=1e-14)
