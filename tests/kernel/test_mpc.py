"""Model-predictive control (`hydrocomp.mpc`) against the finite-horizon linear-quadratic
regulator it must reproduce, and its bookkeeping: the moving horizon, failures."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from hydrocomp import Component, Parameter, System, der
from hydrocomp.mpc import ModelPredictiveController, closed_loop
from hydrocomp.optimal_control import Control, Integral, OptimalControlProblem, Path


class ScalarLinear(Component):
    """x' = a x + u."""

    a = Parameter(0.5, "1/s", "growth rate")

    def build(self) -> None:
        u = self.input("u")
        x = self.variable("x", start=1.0)
        self.equation(der(x) == self.a * x + u)
        self.output("x2", x**2)


class Escaping(Component):
    """x' = x^2 + u: from x = 1 with u = 0 it reaches infinity at t = 1 s."""

    def build(self) -> None:
        u = self.input("u")
        x = self.variable("x", start=1.0)
        self.equation(der(x) == x**2 + u)


def scalar_model(a: float = 0.5):
    s = System("scalar")
    s.add(ScalarLinear("plant", a=a))
    return s.compile()


def sampled_lqr_gains(a: float, r: float, h: float, n: int) -> np.ndarray:
    """Feedback gains u_k = -K_k x_k of x' = a x + u with u held over samples of h [s],
    minimizing the integral of x^2 + r u^2 over n samples (no terminal cost): the exact
    discretization x_{k+1} = A x_k + B u_k, its sampled cost q x^2 + 2 m x u + rho u^2 per
    sample (integrals of phi = e^{a t} and gamma = (e^{a t} - 1)/a), and the backward
    Riccati recursion from p_n = 0."""
    A, B = math.exp(a * h), (math.exp(a * h) - 1) / a
    q = quad(lambda t: math.exp(a * t) ** 2, 0, h)[0]
    m = quad(lambda t: math.exp(a * t) * (math.exp(a * t) - 1) / a, 0, h)[0]
    rho = quad(lambda t: ((math.exp(a * t) - 1) / a) ** 2, 0, h)[0] + r * h
    p, gains = 0.0, []
    for _ in range(n):
        gain = (m + p * A * B) / (rho + p * B * B)
        p = q + p * A * A - (m + p * A * B) ** 2 / (rho + p * B * B)
        gains.append(gain)
    return np.array(gains[::-1])


def test_mpc_applies_the_finite_horizon_lqr_gain():
    a, r, h, n = 0.5, 0.1, 0.1, 20
    model = scalar_model(a)
    mpc = ModelPredictiveController(
        model, h, n, controls=[Control("plant.u")],
        objective=[Integral("plant.x2"), Integral("plant.u", weight=r, power=2)])
    run = closed_loop(model, mpc, 2.0)
    assert run.completed
    K0 = sampled_lqr_gains(a, r, h, n)[0]
    x = run.trajectory["plant.x"]
    u = run.stats["applied"]["plant.u"]
    # Every sample applies the first gain of a full horizon to the measured state.
    np.testing.assert_allclose(u, -K0 * x[:-1], rtol=1e-6, atol=1e-10)
    # Between samples the plant is integrated with the control held: x_{k+1} = A x_k + B u_k
    # (to the integrator's tolerance, 1e-8, compounded over 20 steps).
    A, B = math.exp(a * h), (math.exp(a * h) - 1) / a
    np.testing.assert_allclose(x[1:], A * x[:-1] + B * u, rtol=1e-6, atol=1e-7)
    # So the loop decays as (A - B K0)^k, to the gains' accuracy compounded over 20 samples.
    np.testing.assert_allclose(x, (A - B * K0) ** np.arange(x.size), rtol=1e-4, atol=1e-7)
    assert len(mpc.steps) == 20
    assert all(s.status == "Solve_Succeeded" for s in mpc.steps)
    assert run.stats["solve_time_max_s"] > 0


def test_shift_moves_inputs_bounds_and_state():
    model = scalar_model()
    grid = np.linspace(0.0, 1.0, 11)
    problem = OptimalControlProblem(
        model, grid, controls=[Control("plant.u")], objective=Integral("plant.x2"),
        constraints=[Path("plant.x", lower=lambda t: -1.0 - t, upper=lambda t: 5.0 + t)])
    problem.shift(3.0, {"plant.x": 2.5})
    np.testing.assert_allclose(problem.grid, 3.0 + grid)
    rows = problem._path_rows()
    np.testing.assert_allclose(problem.lbg[rows], -1.0 - (3.0 + grid[1:]))
    np.testing.assert_allclose(problem.ubg[rows], 5.0 + 3.0 + grid[1:])
    res = problem.solve()
    assert res.t[0] == 3.0
    assert res["plant.x"][0] == pytest.approx(2.5)
    with pytest.raises(KeyError, match="'plant.y' is not a state"):
        problem.shift(0.0, {"plant.y": 1.0})


def test_shift_refuses_a_bound_that_appears():
    model = scalar_model()
    grid = np.linspace(0.0, 1.0, 11)
    problem = OptimalControlProblem(
        model, grid, controls=[Control("plant.u")], objective=Integral("plant.x2"),
        constraints=[Path("plant.x", upper=lambda t: np.inf if t < 1.5 else 3.0)])
    with pytest.raises(ValueError, match=r"'plant.x' at t = 1.5 s is finite"):
        problem.shift(1.0)
    np.testing.assert_allclose(problem.grid, grid)  # unchanged after the refusal


def test_failed_plant_keeps_the_samples_before_the_failure():
    prediction = scalar_model(0.0)
    s = System("escaping")
    s.add(Escaping("plant"))
    plant = s.compile()
    mpc = ModelPredictiveController(prediction, 0.1, 5, controls=[Control("plant.u", 0, 0)],
                                    objective=Integral("plant.x2"))
    run = closed_loop(plant, mpc, 2.0)
    assert not run.completed
    assert "plant at t = 0.9 s" in run.error
    # x = 1 / (1 - t) up to the last completed sample, t = 0.9 s (an error made early is
    # amplified as 1/(1 - t)^2, 100 times by 0.9 s, so 1e-4 for an integration at 1e-8).
    np.testing.assert_allclose(run.trajectory.t, np.arange(10) / 10)
    np.testing.assert_allclose(run.trajectory["plant.x"], 1 / (1 - run.trajectory.t),
                               rtol=1e-4)
