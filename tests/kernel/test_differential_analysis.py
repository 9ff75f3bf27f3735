"""Differential tests of `linearize` and `steady_state` on random circuits
(tests/kernel/circuits.py), against the naive route of tests/kernel/naive.py:

- `linearize` at a random state and time against central differences of the naive route's
  derivatives and variables (A, B, C, D), on circuits with orifice junctions (algebraic
  loops of the DAE) and sources driven by inputs, to 1e-6 of each row's scale;
- `steady_state` against the flattened equations: at the kernel's steady state, with every
  derivative zero, each flattened residual is within 1e-8 of the size of its terms.

The circuits are drawn derandomized, as in test_differential.py; the counts print at the end
(``-s`` or ``-rP``).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from threadpoolctl import threadpool_limits

from .circuits import circuits
from .differential import Tally, check_linearization, check_steady_state
from .test_differential import _without_local_constants

LINEAR_FAMILIES = {
    "hydraulic networks with inputs": dict(mechanical=False, machines=False, inputs=True),
    "pumps and motors with inputs": dict(max_nodes=2, inputs=True),
}

STEADY_FAMILIES = {
    "hydraulic networks": dict(mechanical=False, machines=False, timed=False),
    "rotational mechanics": dict(hydraulic=False, machines=False, timed=False),
    "pumps and motors": dict(max_nodes=2, timed=False, inputs=True),
}


def _run(test, options: dict, examples: int, title: str, record_property, capsys) -> Tally:
    tally = Tally(compared="circuits")

    @settings(max_examples=examples, deadline=None, derandomize=True, database=None,
              suppress_health_check=list(HealthCheck))
    @given(spec=circuits(**options), seed=st.integers(0, 2**32 - 1))
    def differential(spec, seed):
        test(spec, np.random.default_rng(seed), tally)

    with threadpool_limits(1), _without_local_constants():
        differential()
    text = tally.summary(title)
    record_property("differential", text)
    with capsys.disabled():
        print("\n" + text)
    return tally


@pytest.mark.parametrize("family", list(LINEAR_FAMILIES))
def test_linearize_agrees_with_differences_of_the_naive_route(family, record_property,
                                                              capsys):
    tally = _run(check_linearization, LINEAR_FAMILIES[family], 60, f"linearize, {family}",
                 record_property, capsys)
    assert tally.circuits >= 57  # hypothesis may skip a few duplicates
    # The point of the test: models with algebraic loops and with inputs (B and D).
    assert tally.features["circuits with an algebraic loop (DAE)"] >= 15
    assert tally.features["inputs"] >= 20


@pytest.mark.parametrize("family", list(STEADY_FAMILIES))
def test_steady_states_satisfy_the_flattened_equations(family, record_property, capsys):
    tally = _run(lambda spec, rng, tally: check_steady_state(spec, tally),
                 STEADY_FAMILIES[family], 60, f"steady states, {family}", record_property,
                 capsys)
    # Circuits without one (an undamped inertia under a torque) are counted, not compared.
    assert tally.circuits >= 20
