"""The transcription's local error per interval and the mesh refinement it drives, on a
first-order lag whose one-interval solution is known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hydrocomp import System, TimeTable
from hydrocomp.optimal_control import (
    Control,
    Integral,
    OptimalControlProblem,
    refine_grid,
)
from hydrocomp.simulate import integrate_intervals

from .test_optimal_control import FirstOrderLag

T = 1.0  # FirstOrderLag's default time constant [s]


def lag():
    s = System("lag")
    s.add(FirstOrderLag("lag"))
    return s.compile()


def solved(degree: int, grid: np.ndarray):
    model = lag()
    problem = OptimalControlProblem(
        model, grid, controls=[Control("lag.u", -2.0, 2.0)],
        objective=Integral("lag.y"), initial={"lag.y": 1.0}, degree=degree)
    # Least integral of y with |u| <= 2: u = -2 throughout, y falls from 1 towards -2.
    return problem, problem.solve()


def test_integrate_intervals_is_the_closed_form_of_each_interval():
    # T y' = u - y from y_k with u held: y(t_k + h) = u + (y_k - u) exp(-h / T).
    model = lag()
    grid = np.array([0.0, 0.1, 0.35, 1.0])
    starts = np.array([[1.0, -0.5, 3.0]])
    u = TimeTable(grid[:-1], [0.5, -1.0, 2.0], "hold")
    ends = integrate_intervals(model, grid, starts, inputs={"lag.u": u}, rtol=1e-12,
                               atol=1e-12)
    h = np.diff(grid)
    exact = np.array([0.5, -1.0, 2.0]) + (starts[0] - [0.5, -1.0, 2.0]) * np.exp(-h / T)
    np.testing.assert_allclose(ends[0], exact, rtol=1e-9, atol=1e-10)


def test_integrate_intervals_through_a_breakpoint_inside_an_interval():
    # u steps from 0 to 1 at 0.5 s, inside the interval [0, 1]: y(0.5) = y0 exp(-0.5),
    # then y(1) = 1 + (y(0.5) - 1) exp(-0.5). The second interval has no breakpoint.
    model = lag()
    u = TimeTable([0.0, 0.5], [0.0, 1.0], "hold")
    ends = integrate_intervals(model, [0.0, 1.0, 2.0], np.array([[2.0, 0.0]]),
                               inputs={"lag.u": u}, rtol=1e-12, atol=1e-12)
    half = 2.0 * math.exp(-0.5)
    np.testing.assert_allclose(ends[0], [1.0 + (half - 1.0) * math.exp(-0.5),
                                         1.0 - math.exp(-1.0)], rtol=1e-8)
    with pytest.raises(ValueError, match=r"states must be \(1, 2\)"):
        integrate_intervals(model, [0.0, 1.0, 2.0], np.zeros((2, 2)))


def test_local_errors_of_implicit_euler_are_its_truncation_error():
    # Radau with one point is implicit Euler: y_{k+1} = (y_k + (h/T) u) / (1 + h/T); the
    # interval's exact end is u + (y_k - u) exp(-h/T); the local error is their difference.
    grid = np.linspace(0.0, 1.0, 11)
    problem, res = solved(1, grid)
    assert res.success
    u = res.controls["lag.u"]
    np.testing.assert_allclose(u, -2.0, atol=1e-6)
    y = res["lag.y"]
    h = np.diff(grid)
    exact_end = u + (y[:-1] - u) * np.exp(-h / T)
    errors = problem.local_errors(res)
    assert errors.shape == (1, 10)
    np.testing.assert_allclose(errors[0], exact_end - y[1:], rtol=1e-6, atol=1e-11)
    # Of order h^2 / 2 (y_k - u) / T^2: 0.005 * 3 = 0.015 on the first interval.
    assert errors[0, 0] == pytest.approx(
        (1.0 + 2.0) * (math.exp(-0.1) - 1.0 / 1.1), rel=1e-6)


def test_local_errors_shrink_with_the_degree():
    grid = np.linspace(0.0, 1.0, 11)
    e1 = np.max(np.abs(solved(1, grid)[0].local_errors(solved(1, grid)[1])))
    problem, res = solved(3, grid)
    e3 = np.max(np.abs(problem.local_errors(res)))
    # Radau IIA of 3 points has local error O(h^6) against O(h^2) for implicit Euler.
    assert e1 > 1e-3
    assert e3 < 1e-8


def test_refine_grid_cuts_only_the_flagged_intervals():
    grid = np.array([0.0, 1.0, 2.0, 4.0])
    new = refine_grid(grid, [0.1, 5.0, 3.0], 1.0, factor=4)
    np.testing.assert_allclose(new, [0.0, 1.0, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0, 3.5, 4.0])
    np.testing.assert_allclose(refine_grid(grid, [0.0, 0.0, 0.0], 1.0), grid)
    with pytest.raises(ValueError, match="3 intervals but 2"):
        refine_grid(grid, [1.0, 2.0], 1.0)
    with pytest.raises(ValueError, match="factor"):
        refine_grid(grid, [1.0, 2.0, 3.0], 1.0, factor=1)


def test_refining_where_the_local_error_is_large_lowers_it_there():
    grid = np.linspace(0.0, 1.0, 11)
    problem, res = solved(1, grid)
    errors = np.abs(problem.local_errors(res)[0])
    # y - u decays, so the first intervals carry the largest error.
    new = refine_grid(grid, errors, 0.5 * errors.max())
    assert 11 < new.size < 21
    problem2, res2 = solved(1, new)
    errors2 = np.abs(problem2.local_errors(res2)[0])
    # Halving h about quarters implicit Euler's local error (order h^2) where it is cut;
    # the largest error left is an interval that was not cut.
    assert errors2[0] < 0.3 * errors[0]
    assert errors2.max() <= 0.5 * errors.max() * 1.0001
    assert errors2.max() == pytest.approx(errors[errors <= 0.5 * errors.max()].max(), rel=0.2)
