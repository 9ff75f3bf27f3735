"""The kernel's event loop with a native component declaring a state event: a bouncing
ball whose event resets its speed (the same loop drives imported FMUs, tests/fmu)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hydrocomp import Component, EventSource, System, der, simulate


class _Bounce(EventSource):
    def __init__(self, path: str, e: float) -> None:
        self.state_names = [f"{path}.h", f"{path}.v"]
        self.n_indicators = 1
        self.e = e

    def indicators(self, t, x, u, p):
        return np.array([x[0]])

    def event(self, t, x, u, p):
        h, v = x
        return (np.array([h, -self.e * v]) if h <= 0 and v < 0 else x), False


class Ball(Component):
    """der(h) = v, der(v) = -g; at h = 0 falling, v -> -e v."""

    def build(self) -> None:
        h = self.variable("h", start=1.0, unit="m")
        v = self.variable("v", start=0.0, unit="m/s")
        self.equation(der(h) == v)
        self.equation(der(v) == -9.81)

    def event_source(self) -> EventSource:
        return _Bounce(self.path, 0.7)


def test_native_component_events_bounce_at_the_analytic_times():
    system = System("s")
    system.add(Ball("ball"))
    res = simulate(system, 1.6, dt=0.1, rtol=1e-10, atol=1e-12)
    bounces = [t for t, kind in res.stats["events"] if kind == "state"]
    # t1 = sqrt(2 h0 / g), t_{k+1} = t_k + 2 e^k v1 / g, v1 = sqrt(2 g h0); the rising
    # crossing just after each bounce is an event too (it changes nothing)
    v1, g, e = math.sqrt(2 * 9.81), 9.81, 0.7
    expected = [math.sqrt(2 / g)]
    for k in range(1, 3):
        expected.append(expected[-1] + 2 * e**k * v1 / g)
    falling = [t for i, t in enumerate(bounces) if i == 0 or t - bounces[i - 1] > 1e-3]
    assert falling == pytest.approx(expected, abs=1e-6)
    assert np.min(res["ball.h"]) > -1e-6
