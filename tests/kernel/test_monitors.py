"""Plausibility monitors: a value outside its declared physical range is a structured
warning on the result and a line printed by the CLI, never a silent number."""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np
import pytest

from hydrocomp import System, cli, simulate
from hydrocomp.components import (
    THESIS_PUMP_LAW,
    AngleSensor,
    CheckValve,
    FixedDisplacementMotor,
    FlowSource,
    Hose,
    Inertia,
    PressureSource,
    SpeedSource,
    Tank,
    VariableDisplacementPump,
)
from hydrocomp.monitors import PhysicalRangeWarning
from hydrocomp.ports import ABSOLUTE_ZERO_GAUGE


def overrunning_drive(makeup: bool) -> System:
    """The README's drive with the motor's inertia spinning at 150 rad/s while the pump
    delivers 10 % swash: the motor, overrunning, draws the line down."""
    c = System("drive")
    c.add(SpeedSource("prime_mover"), VariableDisplacementPump("pump"), Hose("hose"),
          FixedDisplacementMotor("motor"), Inertia("shaft", J=7.2579), Tank("tank"))
    c.connect(c.prime_mover.flange, c.pump.flange)
    c.connect(c.motor.flange, c.shaft.flange_a)
    low = [c.tank.port, c.pump.port_a, c.motor.port_b]
    high = [c.pump.port_b, c.hose.port_a, c.motor.port_a]
    if makeup:
        c.add(CheckValve("makeup"))
        low.append(c.makeup.port_a)
        high.append(c.makeup.port_b)
    c.connect(*low)
    c.connect(*high)
    return c


def simulate_drive(makeup: bool):
    return simulate(overrunning_drive(makeup), 2.0, inputs={"pump.swash_fraction": 0.1},
                    initial={"hose.p": 1e6, "shaft.w": 150.0})


def test_the_line_below_absolute_zero_is_a_cavitation_warning():
    with pytest.warns(PhysicalRangeWarning, match=r"hose.p reaches .* below its physical "
                                                  r"minimum -101325 Pa"):
        res = simulate_drive(makeup=False)
    (warning,) = res.warnings
    assert (warning.variable, warning.component, warning.bound) == ("hose.p", "hose", "min")
    assert warning.limit == -ABSOLUTE_ZERO_GAUGE
    # The reported value and time are the trajectory's own minimum and first crossing.
    assert warning.value == res["hose.p"].min() < -ABSOLUTE_ZERO_GAUGE
    first = np.argmax(res["hose.p"] < -ABSOLUTE_ZERO_GAUGE)
    assert warning.time == res.t[first]
    assert "motor.port_a.p" in warning.aliases and warning.unit == "Pa"


def test_the_make_up_valve_keeps_the_line_above_absolute_zero_without_warnings():
    res = simulate_drive(makeup=True)
    assert res.warnings == []
    assert res["hose.p"].min() > -ABSOLUTE_ZERO_GAUGE
    # The check valve dissipates, never delivers: q dp >= 0 at every output time.
    assert np.all(res["makeup.q"] * res["makeup.dp"] >= 0)
    np.testing.assert_allclose(res["makeup.loss_power"], res["makeup.q"] * res["makeup.dp"])


@pytest.mark.parametrize("dp", [-1e6, -2e4, -1e3, -10.0, 0.0, 10.0, 1e3, 2e4, 3e4, 8e4])
def test_the_check_valve_passes_its_tail_with_the_pressure_drop_only(dp):
    c = System("bench")
    c.add(PressureSource("a", pressure=2e6 + dp), CheckValve("cv"),
          PressureSource("b", pressure=2e6))
    c.connect(c.a.port, c.cv.port_a)
    c.connect(c.cv.port_b, c.b.port)
    res = simulate(c, 1.0, dt=1.0)
    assert res.warnings == []
    q = res.final("cv.q")
    assert q * dp >= 0 and res.final("cv.loss_power") >= 0
    # The law of lines.py: k w ln(1 + e^((dp - c)/w)) dp / sqrt(dp^2 + (w/10)^2), with the
    # CheckValve defaults k = 280 L/min / 0.05 MPa, c = 0.03 MPa, w = 0.01 MPa.
    k, crack, w = 280e-3 / 60 / 0.05e6, 0.03e6, 1e4
    expected = k * w * np.log1p(np.exp((dp - crack) / w)) * dp / np.hypot(dp, w / 10)
    assert q == pytest.approx(expected, rel=1e-9, abs=1e-300)


# A command for the CLI test: it simulates the cavitating drive.
def add_arguments(parser: argparse.ArgumentParser) -> None:
    """No options."""


def run_command(args: argparse.Namespace) -> int:
    simulate_drive(makeup=False)
    return 0


def test_the_cli_prints_each_warning_on_one_line(monkeypatch, capsys):
    monkeypatch.setattr(cli, "COMMANDS", {"cavitate": (__name__, "the cavitating drive")})
    monkeypatch.setattr(sys.modules[__name__], "run", run_command, raising=False)
    assert cli.main(["cavitate"]) == 0
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.startswith("warning: hose.p reaches")]
    assert len(lines) == 1, err
    assert "below its physical minimum -101325 Pa" in lines[0]


# ------------------------------------------------------------------- operating envelope
#: The default ratings (hydrocomp.components.utils): the thesis's
#: "Max Pressure 35 MPa" (appendix) as the rated pressure; a peak 8/7 above it and a rated
#: speed of 3000 rpm are assumptions.
PEAK_PRESSURE = 40e6
RATED_SPEED = 3000 * 2 * math.pi / 60


def filled_hose(**hose) -> System:
    """280 L/min into a closed hose: its pressure climbs without bound."""
    c = System("bench")
    c.add(FlowSource("pump", flow="280 L/min"), Hose("hose", **hose))
    c.connect(c.pump.port, c.hose.port_a)
    return c


def test_a_pressure_above_the_peak_rating_is_reported_with_the_rating():
    with pytest.warns(PhysicalRangeWarning, match="peak pressure rating"):
        res = simulate(filled_hose(), 0.05, dt=0.001)
    (warning,) = res.warnings
    assert (warning.variable, warning.bound) == ("hose.p", "max")
    assert warning.rating == "peak pressure rating of Hose 'hose'"
    assert warning.limit == PEAK_PRESSURE
    assert warning.value == res["hose.p"].max() > PEAK_PRESSURE
    assert warning.time == res.t[np.argmax(res["hose.p"] > PEAK_PRESSURE)]
    assert "above 4e+07 Pa, the peak pressure rating of Hose 'hose'" in str(warning)


def test_a_higher_rating_given_with_its_unit_holds_the_same_run():
    res = simulate(filled_hose(peak_pressure="2000 bar"), 0.05, dt=0.001)
    assert 40e6 < res["hose.p"].max() < 200e6  # above the default peak, below 2000 bar
    assert res.warnings == []


def test_the_ratings_are_no_parameters_of_the_model():
    model = filled_hose().compile()
    assert not any("pressure" in n for n in model.parameter_names), model.parameter_names
    # ... and no valid range of the state either (an FMU does not carry them).
    assert model.info("hose.p").max == math.inf
    assert model.info("hose.p").rated_max == PEAK_PRESSURE


def test_a_speed_above_the_rated_speed_is_reported():
    c = System("bench")
    c.add(SpeedSource("prime_mover", speed="4000 rpm"), VariableDisplacementPump("pump"),
          Tank("tank"), AngleSensor("angle"))
    c.connect(c.prime_mover.flange, c.pump.flange, c.angle.flange)
    c.connect(c.tank.port, c.pump.port_a, c.pump.port_b)
    with pytest.warns(PhysicalRangeWarning, match="rated speed"):
        res = simulate(c, 0.1, inputs={"pump.swash_fraction": 0.5})
    (warning,) = res.warnings
    assert (warning.variable, warning.bound) == ("pump.flange.w", "max")
    assert warning.rating == "rated speed of VariableDisplacementPump 'pump'"
    np.testing.assert_allclose([warning.limit, warning.value],
                               [RATED_SPEED, 4000 * 2 * math.pi / 60], rtol=1e-12)


def test_a_negative_volumetric_efficiency_is_reported_where_the_pump_displaces():
    """At 100 rpm against 30 MPa the thesis's pump law leaks more than half its swash
    displaces: the flow runs backwards and the loss exceeds the shaft power."""
    c = System("bench")
    c.add(SpeedSource("prime_mover", speed="100 rpm"), VariableDisplacementPump("pump"),
          Tank("tank"), PressureSource("line", pressure="30 MPa"), AngleSensor("angle"))
    c.connect(c.prime_mover.flange, c.pump.flange, c.angle.flange)
    c.connect(c.tank.port, c.pump.port_a)
    c.connect(c.pump.port_b, c.line.port)
    with pytest.warns(PhysicalRangeWarning, match="displacing_volumetric_efficiency"):
        res = simulate(c, 0.1, inputs={"pump.swash_fraction": 0.5})
    (warning,) = res.warnings
    assert warning.variable == "pump.displacing_volumetric_efficiency"
    assert (warning.bound, warning.limit, warning.rating) == ("min", 0.0, "")
    # The law itself, evaluated at the operating point (30 MPa, 100 rpm, 0.018 Pa s, x = 0.5).
    expected = THESIS_PUMP_LAW.volumetric(30e6, 100 * 2 * math.pi / 60, 0.018, 0.5)
    np.testing.assert_allclose(warning.value, expected, rtol=1e-3)
    assert expected < 0
    assert np.all(res["pump.q"] < 0)
    assert np.all(res["pump.loss_power"] > res["pump.shaft_power"])


def test_a_destroked_pump_leaking_back_is_no_finding():
    """At zero swash the same pump leaks back from the line (eta_v far below zero, flow
    backwards), which is what a pump near zero displacement does: not reported."""
    c = System("bench")
    c.add(SpeedSource("prime_mover", speed="2000 rpm"), VariableDisplacementPump("pump"),
          Tank("tank"), PressureSource("line", pressure="30 MPa"), AngleSensor("angle"))
    c.connect(c.prime_mover.flange, c.pump.flange, c.angle.flange)
    c.connect(c.tank.port, c.pump.port_a)
    c.connect(c.pump.port_b, c.line.port)
    res = simulate(c, 0.1, inputs={"pump.swash_fraction": 0.0})
    assert res["pump.volumetric_efficiency"].max() < -1.0 and np.all(res["pump.q"] < 0)
    assert res.warnings == []
