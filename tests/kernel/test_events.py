"""The kernel's event loop with a native component declaring a state event: a bouncing
ball whose event resets its speed (the same loop drives imported FMUs, tests/fmu)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hydrocomp import Component, EventSource, System, TimeTable, der, simulate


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


class _SineCrossings(EventSource):
    """Indicators sin(phase - offset) per offset: a crossing wherever phase - offset is a
    multiple of pi, the event changing nothing."""

    def __init__(self, path: str, offsets: tuple[float, ...]) -> None:
        self.state_names = [f"{path}.phase"]
        self.n_indicators = len(offsets)
        self.offsets = np.array(offsets)

    def indicators(self, t, x, u, p):
        return np.sin(x[0] - self.offsets)


class Rotor(Component):
    """der(phase) = speed (an input), phase(0) = 0.5 rad; indicators sin(phase - offset)."""

    def __init__(self, name: str, offsets: tuple[float, ...] = (0.0,)) -> None:
        super().__init__(name)
        self.offsets = offsets

    def build(self) -> None:
        phase = self.variable("phase", start=0.5, unit="rad")
        speed = self.input("speed", unit="rad/s")
        self.equation(der(phase) == speed)

    def event_source(self) -> EventSource:
        return _SineCrossings(self.path, self.offsets)


W0, ACCEL, HORIZON = 4 * math.pi, 0.2 * math.pi, 10.0


def _rotor_crossings(t0: float, n: int, offset: float = 0.0) -> np.ndarray:
    """phase = 0.5 + W0 s + ACCEL s^2 / 2 (s = t - t0) reaches k pi + offset at
    s_k = (sqrt(W0^2 + 2 ACCEL (k pi + offset - 0.5)) - W0) / ACCEL."""
    k = np.arange(1, n + 1)
    return t0 + (np.sqrt(W0**2 + 2 * ACCEL * (k * math.pi + offset - 0.5)) - W0) / ACCEL


def _rotor_run(t0: float, offsets: tuple[float, ...] = (0.0,)):
    system = System("s")
    system.add(Rotor("rotor", offsets))
    ramp = TimeTable([t0, t0 + HORIZON], [W0, W0 + ACCEL * HORIZON])
    return simulate(system, t0 + HORIZON, t_start=t0, dt=0.01, inputs={"rotor.speed": ramp},
                    rtol=1e-12, atol=1e-14)


def test_many_crossings_cost_about_one_horizon_of_integration():
    """50 crossings in 10 s (speed ramping from 4 pi to 6 pi rad/s, an input the micro-steps
    follow) at the analytic times, and what is integrated past each crossing bounded: the
    first integration spans the 10 s, each later one at most twice the last span that ended
    at a crossing (0.25 to 0.17 s between crossings here), about 10 + 50 x 0.4 = 30 s in
    all; integrating every time to the end would be 10 + sum (10 - t_k), about 260 s. One
    re-integration by CVODES per crossing, the other trials micro-steps."""
    res = _rotor_run(0.0)
    crossings = np.array([t for t, kind in res.stats["events"] if kind == "state"])
    assert crossings.size == 50
    # measured 7e-10 s: the integration error after up to 50 restarts at rtol 1e-12
    assert np.max(np.abs(crossings - _rotor_crossings(0.0, 50))) < 1e-8
    assert res.stats["integrated"] < 35.0
    assert res.stats["segments"] == 51
    assert res.stats["reintegrations"] <= 50
    assert res.stats["micro_steps"] > 50
    phase = 0.5 + W0 * res.t + 0.5 * ACCEL * res.t**2
    assert np.max(np.abs(res["rotor.phase"] - phase)) < 1e-7


def test_crossings_are_located_late_in_a_long_run():
    """From t = 1e7 s, where the round-off of the time (1.9e-9 s) is wider than the
    event tolerance (1e-10 s), the crossings are located to a few round-off units of the time
    (the search does not stall on a bracket it cannot split): the same 50 analytic times,
    shifted by 1e7 s, to 1e-7 s (about 50 units of round-off at 1e7 s)."""
    res = _rotor_run(1e7)
    crossings = np.array([t for t, kind in res.stats["events"] if kind == "state"])
    assert crossings.size == 50
    assert np.max(np.abs(crossings - _rotor_crossings(1e7, 50))) < 1e-7


def test_crossings_close_together_do_not_shrink_the_integrations():
    """Two indicators 1e-3 rad apart: 50 pairs of crossings 8e-5 s apart, every 0.17 to
    0.25 s, at the analytic times. The short gap inside a pair does not cut the next
    integration into short chunks (it spans twice the longer of the last two gaps): one
    integration per crossing, 101 in all, and at most 10 + 100 x 2 x 0.25 = 60 s
    integrated (measured 49 s)."""
    res = _rotor_run(0.0, (0.0, 1e-3))
    crossings = np.array([t for t, kind in res.stats["events"] if kind == "state"])
    expected = np.sort(np.concatenate([_rotor_crossings(0.0, 50),
                                       _rotor_crossings(0.0, 50, 1e-3)]))
    assert crossings.size == 100
    assert np.max(np.abs(crossings - expected)) < 1e-8
    assert res.stats["segments"] == 101
    assert res.stats["integrated"] < 60.0


def test_an_event_route_result_carries_the_display_units():
    from hydrocomp.components import Plug, PressureSource, SpeedSensor, SpeedSource

    def bench(with_ball: bool) -> System:
        system = System("s")
        system.add(PressureSource("supply", pressure="50 bar"), Plug("plug"),
                   SpeedSource("drive", speed="2000 rpm"), SpeedSensor("tach"))
        system.connect(system.supply.port, system.plug.port)
        system.connect(system.drive.flange, system.tach.flange)
        if with_ball:
            system.add(Ball("ball"))
        return system

    res = simulate(bench(True), 1.6, dt=0.1, rtol=1e-10, atol=1e-12)
    assert res.stats["solver"].endswith("from event to event")
    # The same display units as simulate's own route gives the bench without an event.
    plain = simulate(bench(False), 1.6, dt=0.1)
    assert "from event to event" not in plain.stats.get("solver", "")
    assert plain.display_units, "the bench declares display units"
    assert res.display_units == plain.display_units
    assert res.display_units["supply.port.p"] == "bar"
    assert res.display_units["drive.flange.w"] == "rpm"
    # 50 bar and 2000 rpm as given: 1 bar = 1e5 Pa, 1 rpm = 2 pi / 60 rad/s by definition.
    np.testing.assert_allclose(res["supply.port.p"], 50e5, rtol=1e-12)
    values, unit = res.in_units("supply.port.p", "display")
    assert unit == "bar"
    np.testing.assert_allclose(values, 50.0, rtol=1e-12)
    values, unit = res.in_units("drive.flange.w", "display")
    assert unit == "rpm"
    np.testing.assert_allclose(values, 2000.0, rtol=1e-12)
    # A parameter too: its SI unit is known, so its display value is converted from it.
    assert res.in_units("supply.pressure", "display")[1] == "bar"
    np.testing.assert_allclose(res.in_units("supply.pressure", "display")[0], 50.0,
                               rtol=1e-12)


def test_an_event_route_result_writes_its_csv_in_display_units(tmp_path):
    system = System("s")
    from hydrocomp.components import Plug, PressureSource

    system.add(PressureSource("supply", pressure="50 bar"), Plug("plug"), Ball("ball"))
    system.connect(system.supply.port, system.plug.port)
    res = simulate(system, 0.5, dt=0.1, rtol=1e-10, atol=1e-12)
    path = res.to_csv(tmp_path / "run.csv", ["supply.port.p", "ball.h"], units="display")
    header, first = path.read_text().splitlines()[:2]
    assert header == "time [s],supply.port.p [bar],ball.h [m]"
    # the ball is dropped from 1 m at t = 0, the supply at 50 bar
    assert [float(v) for v in first.split(",")] == pytest.approx([0.0, 50.0, 1.0])
