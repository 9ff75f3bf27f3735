"""Smoothing helpers and partial components."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from hydrocomp import Parameter, System, simulate
from hydrocomp.components import Inertia, PressureSource, SpeedSource, Volume
from hydrocomp.components.utils import (
    PartialCompliantFlanges,
    PartialFlowElement,
    smooth_abs,
    smooth_clamp,
    smooth_floor,
    smooth_magnitude,
    smooth_max,
    smooth_min,
    smooth_ramp,
    smooth_sign,
)

X = np.linspace(-5.0, 5.0, 1001)
W = 0.1


def test_smooth_helpers_bound_their_exact_counterparts():
    assert np.all(smooth_abs(X, W) >= np.abs(X))
    assert np.all(smooth_abs(X, W) - np.abs(X) <= W)
    assert np.all(np.abs(smooth_sign(X, W)) < 1)
    np.testing.assert_allclose(smooth_magnitude(X, W), X * smooth_sign(X, W))
    assert np.all(smooth_magnitude(X, W) <= np.abs(X)) and smooth_magnitude(0.0, W) == 0
    mx, mn = smooth_max(X, 1.0, W), smooth_min(X, 1.0, W)
    assert np.all(mx >= np.maximum(X, 1.0))
    assert np.all(mx - np.maximum(X, 1.0) <= W / 2 + 1e-12)
    assert np.all(mn <= np.minimum(X, 1.0))
    assert np.all(np.minimum(X, 1.0) - mn <= W / 2 + 1e-12)
    ramp = smooth_ramp(X, W)
    assert np.all(ramp >= np.maximum(X, 0.0))
    assert smooth_ramp(0.0, W) == pytest.approx(W * np.log(2))
    assert smooth_ramp(-2.0, W) == pytest.approx(W * np.exp(-20.0), rel=1e-6)
    assert smooth_ramp(1e6, 1e-3) == pytest.approx(1e6)          # no overflow
    assert np.all(smooth_floor(X, 0.5) >= 0.5)
    clamped = smooth_clamp(X, 0.0, 1.0, W)
    # Strictly inside the bounds (a smooth maximum then minimum undershot 0 by about
    # W^2 / 4, which the monitors reported as a throttle below 0), and within W / 2 of the
    # hard clamp.
    assert clamped.min() > 0.0 and clamped.max() < 1.0
    assert np.all(np.abs(clamped - np.clip(X, 0.0, 1.0)) <= W / 2 + 1e-12)
    assert smooth_clamp(-3.0, 0.0, 1.0, 0.01) > 0.0


def test_smooth_helpers_on_casadi_match_numpy_and_are_differentiable():
    x = ca.SX.sym("x")
    for fn in (lambda v: smooth_abs(v, W), lambda v: smooth_sign(v, W),
               lambda v: smooth_max(v, 1.0, W), lambda v: smooth_ramp(v, W),
               lambda v: smooth_magnitude(v, W)):
        f = ca.Function("f", [x], [fn(x), ca.jacobian(fn(x), x)])
        for v in (-3.0, -0.05, 0.0, 0.05, 3.0):
            value, slope = f(v)
            assert float(value) == pytest.approx(float(fn(v)), rel=1e-12, abs=1e-15)
            h = 1e-6
            assert float(slope) == pytest.approx((fn(v + h) - fn(v - h)) / (2 * h), rel=1e-5,
                                                 abs=1e-8)


class Orifice(PartialFlowElement):
    """A test flow element: q = G dp."""

    G = Parameter(2e-9, "m3/(s.Pa)", "conductance", min=0.0)

    def build(self) -> None:
        super().build()
        self.equation(self.q == self.G * self.dp)


class Coupling(PartialCompliantFlanges):
    """A test element: a viscous coupling tau = c w_rel."""

    c = Parameter(3.0, "N.m.s/rad", "coupling coefficient", min=0.0)

    def build(self) -> None:
        super().build()
        self.equation(self.tau == self.c * self.w_rel)


def test_partials_give_their_ports_and_variables():
    s = System("bench")
    s.add(PressureSource("a", pressure=5e6), Orifice("orifice"), Volume("volume", V=1.0))
    s.connect(s.a.port, s.orifice.port_a)
    s.connect(s.orifice.port_b, s.volume.port)
    res = simulate(s, 0.1, dt=0.1, rtol=1e-10, atol=1e-10)
    assert res["orifice.q"][0] == pytest.approx(2e-9 * 5e6)
    assert res["orifice.port_b.q"][0] == pytest.approx(-2e-9 * 5e6)
    assert res["orifice.dp"][0] == pytest.approx(5e6)

    s = System("coupling")
    s.add(SpeedSource("drive", speed=10.0), Coupling("coupling"), Inertia("inertia", J=1.0))
    s.connect(s.drive.flange, s.coupling.flange_a)
    s.connect(s.coupling.flange_b, s.inertia.flange_a)
    res = simulate(s, 1.0, dt=0.5, rtol=1e-10, atol=1e-10)
    # J dw/dt = -c (w - 10): w = 10 (1 - exp(-3 t)).
    np.testing.assert_allclose(res["inertia.w"], 10 * (1 - np.exp(-3 * res.t)), rtol=1e-7,
                               atol=1e-9)
    np.testing.assert_allclose(res["coupling.w_rel"], res["inertia.w"] - 10.0)
