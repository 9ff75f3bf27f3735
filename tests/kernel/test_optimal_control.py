"""Optimal control of compiled models on problems whose optimum is known in closed form."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from hydrocomp import Component, HydraulicPort, Parameter, System, der
from hydrocomp.optimal_control import (
    Control,
    Final,
    Integral,
    OptimalControlError,
    OptimalControlProblem,
    Path,
    optimal_control,
    replay,
)

from .parts import Ground, LaminarRestriction, Volume


class DoubleIntegrator(Component):
    """x'' = u (unit mass driven by a force)."""

    def build(self) -> None:
        u = self.input("u", unit="N")
        x = self.variable("x", unit="m")
        v = self.variable("v", unit="m/s")
        self.equations(der(x) == v, der(v) == u)
        self.output("effort", u**2, unit="N2")


class FirstOrderLag(Component):
    """T y' = u - y."""

    T = Parameter(1.0, "s", "time constant", min=0.0, min_inclusive=False)

    def build(self) -> None:
        u = self.input("u")
        y = self.variable("y")
        self.equation(self.T * der(y) == u - y)


class ControlledFlow(Component):
    """A flow [m^3/s] delivered into the port, set by an input."""

    def build(self) -> None:
        self.port = HydraulicPort()
        q = self.input("q", unit="m3/s", nominal=1e-4)
        self.equation(self.port.q == -q)


def double_integrator():
    s = System("double_integrator")
    s.add(DoubleIntegrator("mass"))
    return s.compile()


def charged_volume():
    """Controlled flow into a volume V/beta p' = q - K p, leaking to ground through K."""
    s = System("charged_volume")
    s.add(ControlledFlow("pump"), Volume("volume", V=1e-3, beta=1e9),
          LaminarRestriction("leak", K=1e-11), Ground("tank"))
    s.connect(s.pump.port, s.volume.port, s.leak.port_a)
    s.connect(s.leak.port_b, s.tank.port)
    return s.compile()


def test_minimum_energy_double_integrator():
    # Rest to rest over 1 m in 1 s with min integral u^2: u = 6 - 12 t, cost 12 (the
    # Euler-Lagrange solution of the linear-quadratic problem: u linear in t).
    model = double_integrator()
    grid = np.linspace(0.0, 1.0, 21)
    res = optimal_control(
        model, grid, controls=[Control("mass.u", interpolation="linear")],
        objective=Integral("mass.effort"),
        constraints=[Path.at("mass.x", 1.0, 1.0, 1.0), Path.at("mass.v", 1.0, 0.0, 0.0)])
    assert res.success
    assert res.objective == pytest.approx(12.0, rel=1e-8)
    np.testing.assert_allclose(res.controls["mass.u"], 6 - 12 * grid, atol=1e-6)
    # x(t) = 3 t^2 - 2 t^3
    np.testing.assert_allclose(res["mass.x"], 3 * grid**2 - 2 * grid**3, atol=1e-8)


def test_first_order_step_tracking_is_bang_then_singular():
    # T y' = u - y, y(0) = 0, |u| <= 2, minimize integral (y - 1)^2: u = 2 until y = 1 at
    # t* = T ln 2, then u = 1 holds y = 1; cost = T (ln 2 - 1/2) (integral of
    # (2 e^{-t/T} - 1)^2 over [0, t*]).
    s = System("lag")
    s.add(FirstOrderLag("lag", T=1.0))
    model = s.compile()
    t_switch = math.log(2.0)
    grid = np.unique(np.concatenate([np.linspace(0, t_switch, 36),
                                     np.linspace(t_switch, 3.0, 60)]))
    res = optimal_control(model, grid, controls=[Control("lag.u", -2.0, 2.0)],
                          objective=Integral("lag.y", reference=1.0, power=2))
    u = res.controls["lag.u"]
    before = grid[:-1] < t_switch - 1e-9
    # On the bound; the interval ending at t* only nearly, since a held control cannot
    # switch inside it.
    assert np.all(u[before][:-1] > 2.0 - 1e-3)
    assert u[before][-1] > 1.99
    np.testing.assert_allclose(u[~before], 1.0, atol=2e-3)
    assert res.objective == pytest.approx(t_switch - 0.5, rel=1e-5)


V, BETA, K = 1e-3, 1e9, 1e-11  # the parts' defaults


def charging_time(q_max: float, p_target: float) -> float:
    """Time to charge from 0 to p_target at full flow: p(tau) = (q_max/K)(1 - exp(-K beta
    tau / V))."""
    return -(V / (K * BETA)) * math.log(1 - K * p_target / q_max)


def volume_problem(q_max: float, T: float = 1.0, p_target: float = 10e6, n: int = 50,
                   method: str = "collocation"):
    model = charged_volume()
    grid = np.linspace(0.0, T, n + 1)
    if K * p_target < q_max:  # put the switch of the optimum on the grid
        grid = np.unique(np.append(grid, T - charging_time(q_max, p_target)))
    return OptimalControlProblem(
        model, grid, controls=[Control("pump.q", 0.0, q_max)], objective=Integral("pump.q"),
        constraints=[Path.at("volume.p", T, lower=p_target)], initial={"volume.p": 0.0},
        method=method)


def test_volume_charged_against_leakage_waits_then_charges_at_full_flow():
    # Delivered volume = V/beta p* + K * integral p dt: least when the pressure stays zero
    # as long as possible, then q = q_max for the last tau with
    # p(tau) = (q_max/K)(1 - exp(-K beta tau / V)) = p*  =>  tau = -(V/(K beta)) ln(1 - K p*/q_max).
    p_target, q_max = 10e6, 2e-4
    tau = charging_time(q_max, p_target)
    problem = volume_problem(q_max)
    res = problem.solve()
    assert res.success
    q = res.controls["pump.q"]
    charging = problem.grid[:-1] >= 1.0 - tau - 1e-9
    assert np.all(q[charging] > q_max * (1 - 1e-6))
    assert np.all(q[~charging] < q_max * 1e-6)
    assert res.objective == pytest.approx(q_max * tau, rel=1e-6)
    assert res.final("volume.p") == pytest.approx(p_target, rel=1e-6)


def test_nlp_derivatives_match_finite_differences():
    problem = volume_problem(2e-4, n=6)
    nlp = problem.nlp
    rng = np.random.default_rng(1)
    w = problem.initial_guess() + 0.1 * rng.standard_normal(nlp["x"].numel())
    f = ca.Function("f", [nlp["x"]], [nlp["f"], nlp["g"]])
    jac = ca.Function("j", [nlp["x"]], [ca.gradient(nlp["f"], nlp["x"]),
                                        ca.jacobian(nlp["g"], nlp["x"])])
    grad, J = (np.array(v) for v in jac(w))
    eps = 1e-6
    for i in range(w.size):
        e = np.zeros(w.size)
        e[i] = eps
        fp, gp = (np.array(v) for v in f(w + e))
        fm, gm = (np.array(v) for v in f(w - e))
        np.testing.assert_allclose((fp - fm).ravel() / (2 * eps), grad[i], rtol=1e-5,
                                   atol=1e-12)
        np.testing.assert_allclose((gp - gm).ravel() / (2 * eps), J[:, i], rtol=1e-5,
                                   atol=1e-6)


def test_infeasible_problem_names_constraint_and_time():
    # With q_max below the leakage at the target (K p* = 1e-4 m^3/s) the target is out of
    # reach: p can approach q_max/K = 5 MPa only.
    problem = volume_problem(5e-5)
    with pytest.raises(OptimalControlError) as info:
        from hydrocomp.optimal_control import optimal_control as solve

        solve(problem.model, problem.grid, controls=problem.controls,
              objective=Integral("pump.q"), constraints=problem.constraints,
              initial={"volume.p": 0.0})
    message = str(info.value)
    assert "volume.p at t = 1 s" in message
    best = info.value.result
    # The best iterate satisfies the model and charges at full flow from the start, the
    # closest it gets to the target: p(1) = (q_max/K)(1 - exp(-K beta / V)).
    np.testing.assert_allclose(best.controls["pump.q"], 5e-5, rtol=1e-5)
    assert best.final("volume.p") == pytest.approx(5e-5 / K * (1 - math.exp(-K * BETA / V)),
                                                    rel=1e-6)
    assert best.violations[0].constraint == "volume.p"


def test_single_shooting_agrees_with_collocation():
    colloc = volume_problem(2e-4, n=20).solve()
    shoot = volume_problem(2e-4, n=20, method="single_shooting").solve()
    assert shoot.success
    assert shoot.objective == pytest.approx(colloc.objective, rel=1e-5)
    assert shoot.objective == pytest.approx(2e-4 * charging_time(2e-4, 10e6), rel=1e-6)


def test_quadrature_states_are_not_decision_variables():
    model = double_integrator()
    problem = OptimalControlProblem(model, np.linspace(0, 1, 5), controls=["mass.u"],
                                    objective=Final("mass.x"))
    # x is integrated by quadrature (nothing depends on it); only v is collocated.
    assert problem.nd == 1 and problem.nq == 1


def test_bad_input_is_named():
    model = double_integrator()
    with pytest.raises(KeyError, match="mass.w"):
        optimal_control(model, [0, 1], controls=["mass.w"], objective=Final("mass.x"))
    with pytest.raises(KeyError, match="mass.q"):
        optimal_control(model, [0, 1], controls=["mass.u"], objective=Final("mass.q"))
    with pytest.raises(ValueError, match="strictly increasing"):
        optimal_control(model, [0, 0], controls=["mass.u"], objective=Final("mass.x"))


@pytest.mark.parametrize("degree", [1, 2, 3, 5])
def test_quadrature_integrates_the_collocated_trajectory(degree):
    # Constant u = 1 from rest: v = t, x = t^2/2, integral of u^2 = T, for every degree
    # (implicit Euler is exact for a constant acceleration's velocity).
    model = double_integrator()
    grid = np.linspace(0.0, 2.0, 5)
    res = optimal_control(model, grid, controls=[Control("mass.u", 1.0, 1.0)],
                          objective=Integral("mass.effort"), degree=degree)
    assert res.objective == pytest.approx(2.0, rel=1e-9)
    np.testing.assert_allclose(res["mass.v"], grid, atol=1e-9)


def test_parameters_of_a_solve_equal_a_problem_built_with_them():
    # Two routes to the problem with twice the leakage: the parameter passed to one solve
    # of a built problem (an NLP parameter), and a problem built with it.
    p_target, q_max = 10e6, 4e-4
    direct = volume_problem(q_max)
    base = direct.solve(parameters={"leak.K": 2 * K})
    rebuilt = OptimalControlProblem(
        charged_volume(), direct.grid, controls=[Control("pump.q", 0.0, q_max)],
        objective=Integral("pump.q"), constraints=[Path.at("volume.p", 1.0, lower=p_target)],
        initial={"volume.p": 0.0}, parameters={"leak.K": 2 * K}).solve()
    assert base.success and rebuilt.success
    assert base.objective == pytest.approx(rebuilt.objective, rel=1e-9)
    # And the solve with the problem's own values is unchanged by the one before it.
    assert direct.solve().objective == pytest.approx(q_max * charging_time(q_max, p_target),
                                                     rel=1e-6)


def test_continuation_ends_at_the_direct_optimum():
    # Leakage stepped from K/4 up to K, each step from the previous solution: the last
    # step is the problem itself, so it ends where a direct solve does (the analytic
    # delivered volume q_max tau).
    p_target, q_max = 10e6, 2e-4
    problem = volume_problem(q_max)
    res = problem.continuation([{"leak.K": K / 4}, {"leak.K": K / 2}, {}])
    assert res.success
    assert [step["parameters"] for step in res.stats["continuation"]] == [
        {"leak.K": K / 4}, {"leak.K": K / 2}, {}]
    assert res.objective == pytest.approx(q_max * charging_time(q_max, p_target), rel=1e-6)
    assert res.stats["iterations"] == sum(s["iterations"] for s in res.stats["continuation"])


def test_replay_by_sundials_reproduces_the_collocated_optimum():
    # The optimal flow of the charging problem, held over each interval and integrated by
    # CVODES instead of collocated: the same pressure at the grid points.
    problem = volume_problem(2e-4)
    res = problem.solve()
    again = problem.replay(res.controls)
    np.testing.assert_allclose(again["volume.p"], res["volume.p"], rtol=1e-6, atol=1.0)
    with pytest.raises(KeyError, match="not controls"):
        problem.replay({"leak.K": np.zeros(problem.N)})
    with pytest.raises(ValueError, match="needs 51 values"):
        problem.replay({"pump.q": np.zeros(3)})


def test_replay_reports_between_the_grid_points():
    # A held force on the unit mass: within interval k, v(t) = v_k + u_k (t - t_k), so at
    # the midpoints v is the grid value plus u_k h / 2.
    grid = np.linspace(0.0, 1.0, 5)
    u = np.array([1.0, -2.0, 0.5, 3.0])
    mid = 0.5 * (grid[:-1] + grid[1:])
    out = np.concatenate([[0.0], mid])
    again = replay(double_integrator(), grid, {"mass.u": u}, t_out=out)
    v_grid = np.concatenate([[0.0], np.cumsum(u * np.diff(grid))])
    np.testing.assert_allclose(again.t, out)
    np.testing.assert_allclose(again["mass.v"][1:], v_grid[:-1] + u * 0.125, atol=1e-7)
    # The simulation starts at the first output time: one after the grid's is refused.
    with pytest.raises(ValueError, match="t_out must start at the grid's first time"):
        replay(double_integrator(), grid, {"mass.u": u}, t_out=mid)


def test_continuation_skips_a_failed_intermediate_step():
    # With three times the leakage the 10 MPa target is out of reach (q_max / 3K = 6.7 MPa):
    # that step fails, and the problem itself is then solved from the initial guess.
    p_target, q_max = 10e6, 2e-4
    res = volume_problem(q_max).continuation([{"leak.K": 3 * K}, {}])
    statuses = [step["status"] for step in res.stats["continuation"]]
    assert statuses[0] == "Infeasible_Problem_Detected" and res.success
    assert res.objective == pytest.approx(q_max * charging_time(q_max, p_target), rel=1e-6)


def test_a_state_bounded_along_the_path_is_collocated_and_the_jacobian_stays_sparse():
    # x is a quadrature (nothing depends on it) unless a Path bounds it; then it is
    # collocated, and the constraint Jacobian grows linearly with the grid, not as N^2.
    model = double_integrator()

    def jacobian_entries(n: int) -> tuple[int, int]:
        problem = OptimalControlProblem(
            model, np.linspace(0, 1, n + 1), controls=["mass.u"],
            objective=Integral("mass.effort"), constraints=[Path("mass.x", upper=0.5)])
        nlp = problem.nlp
        return problem.nd, ca.jacobian_sparsity(nlp["g"], nlp["x"]).nnz()

    (nd, coarse), (_, fine) = jacobian_entries(40), jacobian_entries(80)
    assert nd == 2
    assert fine / coarse == pytest.approx(2.0, rel=0.05)


class DrainedTank(Component):
    """h' = u, the level declared non-negative."""

    def build(self) -> None:
        u = self.input("u", unit="m/s", min=-1.0, max=1.0)
        h = self.variable("h", unit="m", start=1.0, min=0.0)
        self.equation(der(h) == u)


def test_declared_ranges_bound_the_collocated_states():
    # Least final level from h(0) = 1 m at up to 1 m/s over 2 s: -1 m unbounded, 0 with the
    # declared h >= 0. The level is collocated although only the objective uses it.
    s = System("tank")
    s.add(DrainedTank("tank"))
    problem = OptimalControlProblem(s.compile(), np.linspace(0.0, 2.0, 11),
                                    controls=["tank.u"], objective=Final("tank.h"))
    assert problem.nd == 1
    res = problem.solve()
    assert res.success
    assert res.final("tank.h") == pytest.approx(0.0, abs=1e-7)
    assert res["tank.h"].min() >= -1e-7
    # Algebraic variables are bounded the same way: the pressure between two orifices.
    from .test_interval_hessian import drained_volume
    volume = OptimalControlProblem(drained_volume(), np.linspace(0.0, 1.0, 4),
                                   controls=[Control("pump.q", 0.0, 2e-4)],
                                   objective=Integral("pump.q"))
    model = volume.model
    k = model.algebraic_names.index("first.port_b.p")
    lower = model.info("first.port_b.p").min
    assert np.isfinite(lower)
    z_rows = slice(volume.nd * volume.degree * volume.N, volume._u_slice.start)
    np.testing.assert_allclose(volume.lbw[z_rows][k::volume.nz], lower / volume.z_nominal[k])
