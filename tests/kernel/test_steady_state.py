"""The public steady-state (trim) solver on small models with analytic steady states."""

from __future__ import annotations

import numpy as np
import pytest

from hydrocomp import (
    Component,
    SteadyStateError,
    System,
    compile,
    der,
    linearize,
    steady_state,
)

from .parts import Damper, Inertia, InputTorque


def braked_inertia():
    """J w' = tau - b w (torque input, damper to ground): at rest w = tau / b."""
    s = System("braked")
    s.add(Inertia("shaft", J=2.0), Damper("brake", b=0.5), InputTorque("drive"))
    s.connect(s.drive.flange, s.shaft.flange_a)
    s.connect(s.shaft.flange_b, s.brake.flange)
    return compile(s)


def test_steady_speed_is_torque_over_damping():
    ss = steady_state(braked_inertia(), inputs={"drive.torque": 3.0})
    assert ss["shaft.w"] == pytest.approx(3.0 / 0.5, rel=1e-12)
    assert ss.inputs == {"drive.torque": 3.0}


def test_freed_input_meets_a_target_speed():
    ss = steady_state(braked_inertia(), free=["drive.torque"], targets={"shaft.w": 8.0},
                      parameters={"brake.b": 0.25})
    assert ss["drive.torque"] == pytest.approx(8.0 * 0.25, rel=1e-12)  # tau = b w
    assert ss.parameters == {"brake.b": 0.25}


def test_linearize_takes_the_steady_state_and_its_parameters():
    model = braked_inertia()
    ss = steady_state(model, free=["drive.torque"], targets={"shaft.w": 8.0},
                      parameters={"brake.b": 0.25})
    lin = linearize(model, ss)
    np.testing.assert_allclose(lin.A, [[-0.25 / 2.0]], rtol=1e-12)  # -b / J
    np.testing.assert_allclose(lin.x, [8.0], rtol=1e-12)


class NoRest(Component):
    """x' = x^2 + 1 never vanishes."""

    def build(self) -> None:
        x = self.variable("x", start=1.0)
        self.equation(der(x) == x**2 + 1)


def test_failure_names_the_unsatisfied_equation():
    s = System("restless")
    s.add(NoRest("part"))
    with pytest.raises(SteadyStateError, match=r"der\(part\.x\) = 0") as info:
        steady_state(compile(s))
    assert "der(part.x) = 0" in info.value.unsatisfied


def test_free_inputs_and_targets_must_pair_up():
    with pytest.raises(ValueError, match="1 free input.*0 target"):
        steady_state(braked_inertia(), free=["drive.torque"])


def test_unknown_names_are_refused():
    with pytest.raises(KeyError, match="hold: 'shaft.v' is not a state"):
        steady_state(braked_inertia(), hold=["shaft.v"])
