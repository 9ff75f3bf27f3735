"""Simulation says what it does: the fallback to restarting at every output point warns and
is flagged in the statistics, and a failed integration names the variable, its component and
the usual causes."""

from __future__ import annotations

import numpy as np
import pytest

from hydrocomp import Component, SimulationError, System, TimeTable, compile, der, simulate
from hydrocomp.simulate import IntegrationFallbackWarning, _Simulator

from .parts import BlowUp


class Decay(Component):
    """x' = -x from x(0) = 1: x = exp(-t)."""

    def build(self) -> None:
        x = self.variable("x", start=1.0)
        self.equation(der(x) == -x)


def decay_model():
    s = System("decay")
    s.add(Decay("part"))
    return compile(s)


def test_whole_grid_success_is_not_flagged():
    res = simulate(decay_model(), 1.0, dt=0.1, rtol=1e-10, atol=1e-12)
    assert res.stats["fallback"] is False and res.stats["restarted_each_interval"] is False
    assert res.stats["nsteps"] > 0


def test_fallback_warns_and_flags_the_statistics_of_the_run(monkeypatch):
    model = decay_model()
    original = _Simulator.__init__

    def failing_whole_grid(self, *args, **kwargs):
        original(self, *args, **kwargs)

        def refuse(**_):
            raise RuntimeError("whole-grid call refused\nCV_TOO_MUCH_WORK")
        self.integrator = refuse

    monkeypatch.setattr(_Simulator, "__init__", failing_whole_grid)
    with pytest.warns(IntegrationFallbackWarning, match="CV_TOO_MUCH_WORK"):
        res = simulate(model, 1.0, dt=0.1, rtol=1e-10, atol=1e-12)
    assert res.stats["fallback"] is True
    assert res.stats["fallback_reason"] == "CV_TOO_MUCH_WORK"
    # Statistics of the interval-by-interval run: at least one step per interval.
    assert res.stats["nsteps"] >= 10
    np.testing.assert_allclose(res["part.x"], np.exp(-res.t), rtol=1e-8)


def test_failure_names_the_fastest_variable_its_component_and_the_usual_causes():
    s = System("blow_up")
    s.add(BlowUp("part"), Decay("calm"))
    with pytest.raises(SimulationError) as info:
        simulate(s, 2.0, dt=0.05)
    text = str(info.value)
    # At t ~ 1, der(part.x) = part.x^2 is huge while der(calm.x) = -calm.x is about -0.37.
    assert "Variable part.x changes fastest" in text
    assert "component 'part'" in text
    assert "cavitation" in text and "stiff" in text and "node without a volume" in text


class Lag(Component):
    """x' = u - x with a held input u."""

    def build(self) -> None:
        x = self.variable("x", start=0.0)
        u = self.input("u")
        self.equation(der(x) == u - x)


def test_held_input_steps_restart_the_integrator_at_each_output_point():
    s = System("lag")
    s.add(Lag("part"))
    times = np.arange(0.0, 2.01, 0.1)
    values = np.where(np.arange(times.size) % 2 == 0, 1.0, -1.0)
    table = TimeTable(times, values, interpolation="hold")
    res = simulate(s, 2.0, dt=0.1, inputs={"part.u": table}, rtol=1e-10, atol=1e-12)
    assert res.stats["restart_reason"] == "held input steps" and not res.stats["fallback"]
    # Exact solution: on each 0.1 s hold x relaxes towards the held value u_k.
    x = [0.0]
    for u in values[:-1]:
        x.append(u + (x[-1] - u) * np.exp(-0.1))
    np.testing.assert_allclose(res["part.x"], x, rtol=1e-8, atol=1e-12)


def test_sparse_held_steps_restart_only_there():
    s = System("lag")
    s.add(Lag("part"))
    table = TimeTable([0.0, 0.5, 1.2], [1.0, -2.0, 0.5], interpolation="hold")
    res = simulate(s, 2.0, dt=0.01, inputs={"part.u": table}, rtol=1e-10, atol=1e-12)
    assert res.stats["restart_reason"] == "held input steps"
    # Exact solution of x' = u - x, piece by piece.
    t = res.t
    x05 = 1.0 - np.exp(-0.5)
    x12 = -2.0 + (x05 + 2.0) * np.exp(-0.7)
    expected = np.where(t <= 0.5, 1.0 - np.exp(-t), np.where(
        t <= 1.2, -2.0 + (x05 + 2.0) * np.exp(-(t - 0.5)), 0.5 + (x12 - 0.5) * np.exp(-(t - 1.2))))
    np.testing.assert_allclose(res["part.x"], expected, rtol=1e-8, atol=1e-9)
