"""The compiler's size limits: the largest linear algebraic loop it solves symbolically, and
the growth guard of the substitution that resolves explicit equations behind a function call.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from hydrocomp import Component, System, der, simulate


class Ring(Component):
    """`size` unknowns in one linear loop: x_i + x_{i+1 mod size} / 2 = i + 1, driven by a
    state s (ds/dt = -s + x_0) so that the system has an ODE part."""

    def __init__(self, name: str, size: int) -> None:
        self.size = size
        super().__init__(name)

    def build(self) -> None:
        n = self.size
        x = [self.variable(f"x{i}") for i in range(n)]
        s = self.variable("s", start=0.0)
        self.equations(der(s) == -s + x[0],
                       *[x[i] + 0.5 * x[(i + 1) % n] == i + 1.0 for i in range(n)])


def ring_solution(size: int) -> np.ndarray:
    a = np.eye(size) + 0.5 * np.roll(np.eye(size), 1, axis=1)
    return np.linalg.solve(a, np.arange(1.0, size + 1.0))


@pytest.mark.parametrize("size,explicit", [(12, True), (13, False)])
def test_linear_loops_up_to_twelve_unknowns_are_solved_symbolically(size, explicit):
    # `compile`'s documented default, max_linear_block = 12: a linear loop of at most 12
    # unknowns becomes explicit, a larger one stays algebraic (DAE).
    system = System("ring")
    system.add(Ring("ring", size))
    model = system.compile()
    assert (len(model.algebraic_names) == 0) == explicit
    assert len(model.algebraic_names) == (0 if explicit else size)
    res = simulate(model, 1.0, dt=0.5, rtol=1e-10, atol=1e-12)
    x = ring_solution(size)
    np.testing.assert_allclose([res.final(f"ring.x{i}") for i in range(size)], x,
                               rtol=1e-9)
    # ds/dt = -s + x_0 from s = 0: s(t) = x_0 (1 - exp(-t)).
    assert res.final("ring.s") == pytest.approx(x[0] * (1.0 - np.exp(-1.0)), rel=1e-8)


class CallChain(Component):
    """A chain of 100 explicit variables behind a function call: y_0 = F(x) = 2 x,
    y_k = y_{k-1} / 2 + x, dx/dt = -y_99. Every y_k is 2 x (2 is the fixed point of
    c -> c/2 + 1), so x(t) = x(0) exp(-2 t)."""

    length = 100

    def build(self) -> None:
        a = ca.MX.sym("a")
        # never_inline keeps the call a node of the SX graph, as an imported FMU's is.
        double = ca.Function("double", [a], [2.0 * a], {"never_inline": True})
        x = self.variable("x", start=1.0)
        y = [self.variable(f"y{k}") for k in range(self.length)]
        self.equations(der(x) == -y[-1], y[0] == double(x),
                       *[y[k] == 0.5 * y[k - 1] + x for k in range(1, self.length)])


def test_a_long_chain_behind_a_function_call_resolves():
    # Resolving the chain level by level grows its expression graph from about 300 to about
    # 7500 nodes (measured): legitimate growth, which the guard against a cycle through the
    # call (1000 times the starting size) must let through.
    system = System("chain")
    system.add(CallChain("part"))
    model = system.compile()
    assert model.state_names == ["part.x"] and len(model.algebraic_names) == 0
    res = simulate(model, 1.0, dt=0.25, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(res["part.x"], np.exp(-2.0 * res.t), rtol=1e-8)
    np.testing.assert_allclose(res["part.y99"], 2.0 * np.exp(-2.0 * res.t), rtol=1e-8)


@pytest.mark.parametrize("size", [3, 6])
def test_a_symbolic_solution_that_disagrees_with_the_numeric_solve_is_not_used(size,
                                                                              monkeypatch):
    """Each symbolic solution of a linear loop is checked against a numeric solve at the
    reference points; one that differs by more than 1e-8 (here, a numeric solve made to
    disagree by 1e-6) leaves the loop to the integrator as algebraic equations."""
    import hydrocomp.model as compiler

    assert System("ring").add(Ring("ring", size)).compile().nz == 0  # solved symbolically
    expected = ring_solution(size)  # the loop's solution, constant in time
    real_solve = np.linalg.solve

    class Disagreeing:
        @staticmethod
        def solve(a, b):
            return real_solve(a, b) * (1.0 + 1e-6)

    # (numpy's own module attribute: undone right after the compile)
    monkeypatch.setattr(compiler.np, "linalg", Disagreeing)
    s = System("ring")
    s.add(Ring("ring", size))
    model = s.compile()
    monkeypatch.undo()
    assert sorted(model.algebraic_names) == sorted(f"ring.x{i}" for i in range(size))
    res = simulate(model, 1.0)
    np.testing.assert_allclose([res[f"ring.x{i}"][-1] for i in range(size)], expected,
                               rtol=1e-9)
