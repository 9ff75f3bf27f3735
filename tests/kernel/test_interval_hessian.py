"""The Lagrangian's Hessian assembled interval by interval against CasADi's Hessian of the
whole NLP, on generated problems (models with and without algebraic variables and
quadratures, held and linear controls, smoothing, path and point constraints, integral and
final objectives)."""

from __future__ import annotations

import warnings

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hydrocomp import Component, Parameter, System, der
from hydrocomp.optimal_control import (
    DEFAULT_HESSIAN,
    Control,
    Final,
    Integral,
    OptimalControlProblem,
    Path,
    _positive_definite,
)
from hydrocomp.simulate import jit_options

from .parts import Ground, Orifice, Volume
from .test_optimal_control import ControlledFlow, DoubleIntegrator


class WorkedMass(Component):
    """m v' = u - b v^3 (a cubic drag), x' = v, and the work done E' = u v, a quadrature."""

    m = Parameter(2.0, "kg", "mass", min=0.0, min_inclusive=False)
    b = Parameter(0.3, "N s3/m3", "drag coefficient", min=0.0)

    def build(self) -> None:
        u = self.input("u", unit="N", min=-3.0, max=3.0)
        x = self.variable("x", unit="m")
        v = self.variable("v", unit="m/s")
        work = self.variable("work", unit="J")
        self.equations(der(x) == v, self.m * der(v) == u - self.b * v**3,
                       der(work) == u * v)
        self.output("power", u * v, unit="W")


def worked_mass():
    s = System("worked_mass")
    s.add(WorkedMass("mass"))
    return s.compile()


def drained_volume():
    """A controlled flow into a volume that drains through two orifices in series: the
    pressure between them is an algebraic variable (two square-root laws meet there)."""
    s = System("drained_volume")
    s.add(ControlledFlow("pump"), Volume("volume", V=1e-3, beta=1e9),
          Orifice("first"), Orifice("second"), Ground("tank"))
    s.connect(s.pump.port, s.volume.port, s.first.port_a)
    s.connect(s.first.port_b, s.second.port_a)
    s.connect(s.second.port_b, s.tank.port)
    return s.compile()


MODELS = {"worked_mass": worked_mass(), "drained_volume": drained_volume()}


def problem_for(case: str, interpolation: str, degree: int, smoothing: float,
                objective: str, bounded: bool, n: int = 5) -> OptimalControlProblem:
    model = MODELS[case]
    grid = np.linspace(0.0, 1.0, n + 1) ** 1.3  # unequal intervals
    if case == "worked_mass":
        control = Control("mass.u", interpolation=interpolation, smoothing=smoothing)
        objectives = {"integral": Integral("mass.power", power=2, reference=0.2),
                      "final": Final("mass.work"),
                      "final_squared": Final("mass.work", power=2, reference=1.0)}
        constraints = [Path.at("mass.x", grid[-1], lower=0.4),
                       Path.at("mass.work", grid[3], upper=2.0)]
        if bounded:
            constraints.append(Path("mass.v", lower=-1.0, upper=1.5))
    else:
        control = Control("pump.q", 0.0, 2e-4, interpolation=interpolation,
                          smoothing=smoothing * 1e8)
        objectives = {"integral": Integral("pump.q"),
                      "final": Final("volume.p", weight=1e-6),
                      "final_squared": Final("volume.p", weight=1e-12, power=2)}
        constraints = [Path.at("volume.p", grid[-1], lower=5e5)]
        if bounded:
            constraints.append(Path("first.port_b.p", upper=4e5))
    return OptimalControlProblem(model, grid, controls=[control],
                                 objective=objectives[objective], constraints=constraints,
                                 degree=degree)


def casadi_hessian(problem: OptimalControlProblem, scale: float) -> ca.Function:
    """CasADi's own Hessian of the Lagrangian, derived from the whole expanded NLP."""
    solver = ca.nlpsol("reference", "ipopt", {"x": problem.nlp_w, "p": problem.P_all,
                                              "f": problem.objective_expr / scale,
                                              "g": problem.g}, {"expand": True})
    return solver.get_function("nlp_hess_l")


@settings(max_examples=80, deadline=None)
@given(case=st.sampled_from(sorted(MODELS)),
       interpolation=st.sampled_from(["constant", "linear"]),
       degree=st.integers(1, 4), smoothing=st.sampled_from([0.0, 0.05]),
       objective=st.sampled_from(["integral", "final", "final_squared"]),
       bounded=st.booleans(), seed=st.integers(0, 2**16))
def test_interval_hessian_equals_the_whole_nlp_hessian(case, interpolation, degree,
                                                        smoothing, objective, bounded, seed):
    problem = problem_for(case, interpolation, degree, smoothing, objective, bounded)
    if case == "drained_volume":
        assert problem.nz >= 1  # the pressure between the orifices
    else:
        assert problem.nq >= 1  # the work, and x where no Path bounds it
    separable = objective != "final_squared" or case == "drained_volume"
    assert problem._hessian_is_separable() == separable
    if not separable:  # (work - 1)^2 at the end couples every interval's work increment
        with pytest.raises(ValueError, match="does not separate"):
            problem.interval_hessian()
        return
    rng = np.random.default_rng(seed)
    scale = float(rng.uniform(0.5, 5.0))
    w = problem.initial_guess() * (1 + 0.1 * rng.standard_normal(problem.nlp_w.numel())) \
        + 0.05 * rng.standard_normal(problem.nlp_w.numel())
    p = problem._data(problem.p_values)
    lam_f = float(rng.uniform(0.1, 2.0))
    lam_g = rng.standard_normal(problem.g.numel())
    mine = problem.interval_hessian(scale)(w, p, lam_f, lam_g)
    reference = casadi_hessian(problem, scale)(w, p, lam_f, lam_g)
    assert mine.sparsity().is_triu()
    mine, reference = np.array(ca.DM(mine)), np.array(ca.DM(reference))
    size = max(1.0, np.max(np.abs(reference)))
    np.testing.assert_allclose(mine, reference, rtol=1e-9, atol=1e-11 * size)

    # Projected blocks: their sum is positive semidefinite, mirrored at least as large as
    # clipped (|l| >= max(l, 0) block by block).
    projected = {}
    for projection in ("mirror", "clip"):
        hessian = problem.interval_hessian(scale, projection=projection)
        value = np.array(hessian(w, p, lam_f, lam_g))
        assert np.allclose(np.tril(value, -1), 0.0)
        projected[projection] = value + np.triu(value, 1).T
        assert np.linalg.eigvalsh(projected[projection]).min() >= -1e-9 * size
    assert np.linalg.eigvalsh(projected["mirror"] - projected["clip"]).min() >= -1e-9 * size


def test_compiled_interval_hessian_equals_the_virtual_machine_one():
    problem = problem_for("worked_mass", "linear", 3, 0.05, "final", True)
    w = problem.initial_guess() + 0.1
    p = problem._data(problem.p_values)
    lam_g = np.linspace(-1.0, 1.0, problem.g.numel())
    plain = np.array(ca.DM(problem.interval_hessian(2.0)(w, p, 0.7, lam_g)))
    with warnings.catch_warnings():
        # A failed compilation falls back to the virtual machine with a warning: here it
        # would make the comparison empty.
        warnings.simplefilter("error")
        hessian = problem.interval_hessian(2.0, compiled=True)
    compiled = np.array(ca.DM(hessian(w, p, 0.7, lam_g)))
    np.testing.assert_allclose(compiled, plain, rtol=1e-12, atol=1e-12 * np.max(np.abs(plain)))


@pytest.mark.parametrize("objective", ["integral", "final"])
def test_every_hessian_reaches_the_same_optimum(objective):
    optima = {}
    for hessian in (DEFAULT_HESSIAN, "exact", "casadi"):
        problem = problem_for("worked_mass", "constant", 3, 0.0, objective, True, n=20)
        problem.solver_options["hessian"] = hessian
        result = problem.solve()
        assert result.success, result.status
        assert [p["hessian"] for p in result.stats["phases"]] == list(
            (hessian,) if isinstance(hessian, str) else hessian)
        optima[hessian] = result
    for hessian in (DEFAULT_HESSIAN, "exact"):
        assert optima[hessian].objective == pytest.approx(optima["casadi"].objective, rel=1e-6)
        if objective == "integral":  # strictly convex in u; the final work is flat in it
            np.testing.assert_allclose(optima[hessian].controls["mass.u"],
                                       optima["casadi"].controls["mass.u"], atol=1e-5)


def test_projection_keeps_a_convex_problem_exact():
    # Rest to rest with the least integral u^2 and a bound on v: every interval's block is
    # 2 w B_j (d u_j/d w)^2 >= 0 (the dynamics are linear), so nothing is projected.
    s = System("double_integrator")
    s.add(DoubleIntegrator("mass"))
    problem = OptimalControlProblem(
        s.compile(), np.linspace(0.0, 1.0, 11),
        controls=[Control("mass.u", interpolation="linear")],
        objective=Integral("mass.effort"),
        constraints=[Path.at("mass.x", 1.0, 1.0, 1.0), Path("mass.v", upper=1.4)])
    rng = np.random.default_rng(3)
    w = rng.standard_normal(problem.nlp_w.numel())
    p = problem._data(problem.p_values)
    lam_g = rng.standard_normal(problem.g.numel())
    exact = np.array(ca.DM(problem.interval_hessian(2.0)(w, p, 1.0, lam_g)))
    for projection in ("mirror", "clip"):
        projected = np.array(problem.interval_hessian(2.0, projection=projection)(
            w, p, 1.0, lam_g))
        np.testing.assert_allclose(projected, exact, atol=1e-12 * np.max(np.abs(exact)))


def test_a_projection_that_would_not_be_semidefinite_is_refused():
    problem = problem_for("worked_mass", "constant", 2, 0.0, "integral", False)
    with pytest.raises(ValueError, match="margin must be finite and >= 0.*-0.1"):
        problem.interval_hessian(projection="clip", margin=-0.1)
    with pytest.raises(ValueError, match="projection must be.*'absolute'"):
        problem.interval_hessian(projection="absolute")


def test_an_unknown_hessian_is_refused_by_name():
    problem = problem_for("worked_mass", "constant", 2, 0.0, "integral", False)
    problem.solver_options["hessian"] = ("mirror", "newton")
    with pytest.raises(ValueError, match=r"'hessian' must be one of .*'newton'"):
        problem.solve()


def test_the_stacked_cholesky_test_agrees_with_the_eigenvalues():
    rng = np.random.default_rng(0)
    blocks = rng.standard_normal((300, 7, 7))
    blocks = blocks @ blocks.transpose(0, 2, 1) + rng.uniform(-1.0, 2.0, 300)[:, None, None] \
        * np.eye(7)
    for margin in (0.0, 0.5):
        expected = np.linalg.eigvalsh(blocks).min(axis=1) > margin
        assert 0 < expected.sum() < 300
        np.testing.assert_array_equal(_positive_definite(blocks, margin), expected)


def test_empty_interval_blocks_need_no_projection():
    # A problem linear in every interval's variables has 0 x 0 blocks: each is (vacuously)
    # positive definite, so the projection leaves them, instead of failing on an empty
    # reduction (which IPOPT reported as "eval_h failed").
    np.testing.assert_array_equal(_positive_definite(np.zeros((4, 0, 0)), 0.1), [True] * 4)


def test_the_exact_last_phase_is_what_converges():
    # Minimizing the final work: the projected Hessian alone converges only linearly and
    # stops at the iteration limit; the default sequence's exact phase finishes.
    alone = problem_for("worked_mass", "constant", 3, 0.0, "final", True, n=20)
    alone.solver_options.update({"hessian": "mirror", "max_iter": 500})
    assert alone.solve().status == "Maximum_Iterations_Exceeded"
    default = problem_for("worked_mass", "constant", 3, 0.0, "final", True, n=20)
    result = default.solve()
    assert result.success
    assert [p["hessian"] for p in result.stats["phases"]] == list(DEFAULT_HESSIAN)
    assert result.stats["phases"][-1]["iterations"] < 50


def test_jit_options_really_compile():
    # The options hand the Function to the C compiler: a flag it does not know fails the
    # build (without "jit" the Function would be built for CasADi's virtual machine).
    x = ca.SX.sym("x")
    assert float(ca.Function("square", [x], [x**2], jit_options())(3.0)) == 9.0
    with pytest.raises(RuntimeError):
        ca.Function("square", [x], [x**2], jit_options("--no-such-compiler-flag"))
