"""Start values and `initial` through alias elimination: two parts rigidly coupled are one
state after compile, and what the user gave either of them is kept, or refused when it
contradicts itself."""

from __future__ import annotations

import math

import pytest

from hydrocomp import System, simulate
from hydrocomp.components import Damper, Fixed, Inertia
from hydrocomp.errors import StructuralError


def coupled(wa: float, wb: float) -> System:
    # Two inertias on one shaft, braked by a damper d = 1 N m s/rad: J_total dw/dt = -d w.
    s = System("coupled")
    s.add(Inertia("a", J=1.0, w_start=wa), Inertia("b", J=3.0, w_start=wb),
          Damper("d", d=1.0), Fixed("ground"))
    s.connect(s.a.flange_b, s.b.flange_a)
    s.connect(s.b.flange_b, s.d.flange_a)
    s.connect(s.d.flange_b, s.ground.flange)
    return s


@pytest.mark.parametrize("wa, wb", [(2.0, 0.0), (0.0, 2.0), (2.0, 2.0)])
def test_the_start_given_on_either_coupled_inertia_is_the_state_start(wa, wb):
    model = coupled(wa, wb).compile()
    assert len(model.state_names) == 1
    res = simulate(model, 1.0, dt=0.5, rtol=1e-10, atol=1e-12)
    # w(t) = w0 exp(-d t / (J_a + J_b)), w0 = 2 rad/s whichever inertia it was given on.
    for name in ("a.w", "b.w"):
        assert res[name][0] == 2.0
        assert res.final(name) == pytest.approx(2.0 * math.exp(-1.0 / 4.0), rel=1e-8)


def test_two_different_starts_of_one_state_are_refused_with_both_names():
    with pytest.raises(StructuralError, match=r"a\.w = 1\.0, b\.w = 2\.0.*one state"):
        coupled(1.0, 2.0).compile()


def test_initial_accepts_the_name_of_an_eliminated_alias():
    model = coupled(0.0, 0.0).compile()
    kept = model.state_names[0]
    other = "b.w" if kept == "a.w" else "a.w"
    assert model.aliases[other] == (kept, 1.0)
    res = simulate(model, 1.0, dt=0.5, initial={other: 3.0}, rtol=1e-10, atol=1e-12)
    assert res[kept][0] == res[other][0] == 3.0
    assert res.final(other) == pytest.approx(3.0 * math.exp(-1.0 / 4.0), rel=1e-8)


def test_initial_refuses_two_names_of_one_variable_with_different_values():
    model = coupled(0.0, 0.0).compile()
    with pytest.raises(ValueError, match=r"'a\.w' = 1\.0 and 'b\.w'.*one variable"):
        model.initial_values({"a.w": 1.0, "b.w": 2.0})


def geared(w1: float, w2: float) -> System:
    # i1 drives i2 through a gear w1 = ratio w2 (ratio 2, a parameter: not an alias), so
    # index reduction keeps one speed as the state and computes the other.
    from hydrocomp.components import IdealGear

    s = System("geared")
    s.add(Inertia("i1", J=1.0, w_start=w1), IdealGear("gear", ratio=2.0),
          Inertia("i2", J=1.0, w_start=w2), Damper("d", d=1.0), Fixed("ground"))
    s.connect(s.i1.flange_b, s.gear.flange_a)
    s.connect(s.gear.flange_b, s.i2.flange_a)
    s.connect(s.i2.flange_b, s.d.flange_a)
    s.connect(s.d.flange_b, s.ground.flange)
    return s


@pytest.mark.parametrize("w1, w2", [(8.0, 0.0), (0.0, 4.0), (8.0, 4.0)])
def test_the_start_of_the_side_index_reduction_eliminates_is_kept(w1, w2):
    model = geared(w1, w2).compile()
    assert len(model.state_names) == 1
    res = simulate(model, 1.0, dt=0.5)
    # w1 = 2 w2 whichever speed was given: 8 and 4 rad/s.
    assert res["i1.w"][0] == pytest.approx(8.0, rel=1e-12)
    assert res["i2.w"][0] == pytest.approx(4.0, rel=1e-12)


def test_the_eliminated_side_keeps_its_start_under_another_ratio():
    model = geared(0.0, 4.0).compile()
    res = simulate(model, 1.0, dt=0.5, parameters={"gear.ratio": 4.0})
    # The start was given on i2: it holds, and i1 follows as 4 x 4 = 16 rad/s.
    assert res["i2.w"][0] == pytest.approx(4.0, rel=1e-12)
    assert res["i1.w"][0] == pytest.approx(16.0, rel=1e-12)


def test_starts_the_gear_contradicts_are_refused_naming_them():
    with pytest.raises(StructuralError, match=r"i2\.w = 3\.0 cannot hold.*'i1\.w'"):
        geared(8.0, 3.0).compile()


def test_initial_on_the_state_replaces_the_component_starts():
    model = geared(0.0, 4.0).compile()
    kept = model.state_names[0]
    res = simulate(model, 1.0, dt=0.5, initial={kept: 2.0},
                   parameters={"gear.ratio": 4.0})
    assert res[kept][0] == 2.0
