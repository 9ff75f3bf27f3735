"""Differential tests of the compiler: random valid circuits from the component library
(tests/kernel/circuits.py), each compiled (alias elimination, matching, index reduction,
block-triangular order, symbolic linear blocks) and compared at random consistent states
with the naive route of tests/kernel/naive.py (the flattened residuals and their time
derivative solved numerically for x' and z), to 1e-8 relative scaled by the nominal values:
the state derivatives and every other variable (the DAE's algebraic variables, the ones
solved explicitly, the aliases), at a random time where the equations contain one. The
circuits include orifice junctions without volume (nonlinear algebraic loops), check valves
within 0.01-1 MPa of zero pressure difference of either sign, parts and sensors wired b to a
and gears of negative ratio (a ratio of exactly -1 makes negative aliases of speeds and
their derivatives), sine, ramp and tabulated sources, and prescribed motions w = f(t) of
inertias (index reduction of a constraint in time); the counts print with each family.

The default run checks the same 1,200 circuits every time (four families of 300, drawn
derandomized); ``-m slow`` checks 4,000 (four of 1,000, also derandomized, so that CI is
reproducible; cases they found are kept in test_differential_findings.py). The default run
also simulates 100 circuits (25 per family) over 1 ms by `simulate` and by SciPy's Radau on
the naive route's derivatives, comparing the states and, at the simulated states, every
other variable. A failure is shrunk by hypothesis and printed as a runnable
program. The counts and the distribution of sizes and features print at the end of each
test (``-s`` or ``-rP``).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from threadpoolctl import threadpool_limits

from .circuits import circuits
from .differential import Tally, check, check_trajectory

FAMILIES = {
    "hydraulic networks": dict(hydraulic=True, mechanical=False, machines=False),
    "rotational mechanics": dict(hydraulic=False, mechanical=True, machines=False),
    "pumps and motors": dict(max_nodes=2),
    "mixed": dict(),
}


@contextlib.contextmanager
def _without_local_constants() -> Iterator[None]:
    """Hypothesis (6.131 and later) mixes constants found in the source of every local module
    loaded so far into its draws, so a derandomized test draws other circuits when run with
    the whole suite than alone. The circuits must not depend on what else ran: the constant
    pool is emptied for these tests (private API, skipped where it does not exist)."""
    try:
        from hypothesis.internal.conjecture import providers
        empty = providers.Constants()
        original = providers._get_local_constants
    except (ImportError, AttributeError):
        yield
        return
    providers._get_local_constants = lambda: empty
    providers.CONSTANTS_CACHE.cache.clear()
    try:
        yield
    finally:
        providers._get_local_constants = original
        providers.CONSTANTS_CACHE.cache.clear()


def _run(family: str, examples: int, points: int, record_property, capsys,
         derandomize: bool, horizon: float | None = None) -> None:
    """`examples` circuits of `family`, each compared at `points` random states, or with a
    `horizon` [s] simulated by both routes from one random state."""
    tally = Tally(compared="states" if horizon is None else "trajectories")

    # The simulated circuits work over the full pressure range: at a check valve's cracking
    # pressure a volume relaxes within microseconds, which the reference (Radau on
    # Gauss-Newton derivatives) follows only in thousands of steps; the point checks
    # cover those states.
    options = FAMILIES[family] if horizon is None else {**FAMILIES[family], "band": False}

    @settings(max_examples=examples, deadline=None, derandomize=derandomize, database=None,
              suppress_health_check=list(HealthCheck))
    @given(spec=circuits(**options), seed=st.integers(0, 2**32 - 1))
    def differential(spec, seed):
        if horizon is None:
            check(spec, np.random.default_rng(seed), points, tally)
        else:
            check_trajectory(spec, np.random.default_rng(seed), horizon, tally)

    # The dense least-squares solves are small: BLAS threads only contend for the cores.
    with threadpool_limits(1), _without_local_constants():
        differential()
    text = tally.summary(family if horizon is None else f"{family}, simulated {horizon} s")
    record_property("differential", text)
    with capsys.disabled():
        print("\n" + text)
    assert tally.circuits >= examples * 0.95  # hypothesis may skip a few duplicates
    # A reference the naive route could not integrate is no comparison: at most 5 %.
    assert tally.features["naive route could not integrate"] <= 0.05 * examples


#: Circuits per family in the default run: 500 took about 220 s of the default run's CPU,
#: which had reached its 10 minute budget; the slow run checks 1,000 per family.
DEFAULT_FAMILY_EXAMPLES = 300


@pytest.mark.parametrize("family", list(FAMILIES))
def test_random_circuits_agree_with_the_naive_route(family, record_property, capsys):
    _run(family, DEFAULT_FAMILY_EXAMPLES, 1, record_property, capsys, derandomize=True)


#: Simulated horizon [s]: a few time constants of a 1e-4 m^3 volume on an orifice or leak.
HORIZON = 1e-3


@pytest.mark.parametrize("family", list(FAMILIES))
def test_random_circuits_simulate_alike_by_both_routes(family, record_property, capsys):
    _run(family, 25, 1, record_property, capsys, derandomize=True, horizon=HORIZON)


#: Circuits per family in the slow run. Since the generator grew orifice junctions, DAEs and
#: time sources, 5,000 per family took 280-1030 s each (CI on the 2-core machine, 2823 s in
#: all), and 2,500 still left the slow run above CI's budget; 1,000 take a fifth of 5,000.
SLOW_FAMILY_EXAMPLES = 1000
#: The slow run's limit per family [s], about three times the longest family's time.
SLOW_FAMILY_TIMEOUT = 1500


@pytest.mark.slow
@pytest.mark.timeout(SLOW_FAMILY_TIMEOUT)
@pytest.mark.parametrize("family", list(FAMILIES))
def test_many_random_circuits_agree_with_the_naive_route(family, record_property, capsys):
    _run(family, SLOW_FAMILY_EXAMPLES, 2, record_property, capsys, derandomize=True)
