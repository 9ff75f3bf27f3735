"""The slips a user makes in the first hour are reported, not simulated silently: a bare
number that is plausible only in another unit, a port left unconnected, a signal without a
unit driving a physical input. Each message names the component, the parameter or port and
the unit it probably meant (1 rpm = 2 pi / 60 rad/s, 1 cm3/rev = 1e-6 / (2 pi) m3/rad,
1 bar = 1e5 Pa, 1 MPa = 1e6 Pa by definition)."""

from __future__ import annotations

import math
import re
import warnings

import numpy as np
import pint
import pytest

import hydrocomp.components as library
from hydrocomp import System, simulate
from hydrocomp.components import (
    PID,
    AngleSensor,
    Constant,
    FirstOrder,
    FixedDisplacementMotor,
    FreeEnd,
    Gain,
    Hose,
    Inertia,
    LaminarLeakage,
    Plug,
    PressureSource,
    ReliefValve,
    SpeedSensor,
    SpeedSource,
    Tank,
    TorqueSource,
    VariableDisplacementPump,
)
from hydrocomp.errors import ConnectError, ParameterError
from hydrocomp.flatten import UnconnectedPortWarning
from hydrocomp.units import UnitSlipWarning, UnspecifiedUnitWarning

RPM = 2 * math.pi / 60  # rad/s per rpm
CM3_PER_REV = 1e-6 / (2 * math.pi)  # m3/rad per cm3/rev


def slip_message(build) -> str:
    with pytest.warns(UnitSlipWarning) as caught:
        build()
    (warning,) = [w for w in caught if issubclass(w.category, UnitSlipWarning)]
    return str(warning.message)


def no_warning(build):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return build()


# ---------------------------------------------------------------------------- unit slips
def test_a_speed_of_2000_meant_as_rpm_names_source_parameter_and_rpm():
    message = slip_message(lambda: SpeedSource("prime_mover", speed=2000))
    for text in ("SpeedSource 'prime_mover'", "parameter 'speed'", "2000 [rad/s]",
                 'did you mean "2000 rpm"?', f"(= {2000 * RPM:.4g} rad/s)"):
        assert text in message, message


def test_a_displacement_of_140_meant_as_cm3_per_rev_names_the_unit():
    message = slip_message(lambda: FixedDisplacementMotor("motor", displacement=140))
    for text in ("FixedDisplacementMotor 'motor'", "parameter 'displacement'",
                 "140 [m3/rad]", '"140 cm3/rev"?', f"(= {140 * CM3_PER_REV:.4g} m3/rad)"):
        assert text in message, message


def test_a_cracking_pressure_of_350_meant_as_bar_names_bar_only():
    message = slip_message(lambda: ReliefValve("relief", cracking_pressure=350))
    for text in ("ReliefValve 'relief'", "parameter 'cracking_pressure'", "350 [Pa]",
                 '"350 bar"?', f"(= {350e5:.4g} Pa)"):
        assert text in message, message
    # 350 MPa is beyond any relief valve's setting (the typical range ends at 2000 bar).
    assert '"350 MPa"' not in message


def test_a_pressure_plausible_in_bar_and_in_mpa_names_both():
    message = slip_message(lambda: PressureSource("supply", pressure=35))
    assert '"35 bar"? (= 3.5e+06 Pa) or "35 MPa"? (= 3.5e+07 Pa)' in message, message


@pytest.mark.parametrize("build", [
    lambda: SpeedSource("prime_mover", speed="2000 rpm"),
    lambda: SpeedSource("prime_mover", speed="2000 rad/s"),  # a unit says what is meant
    lambda: SpeedSource("prime_mover", speed=pint.UnitRegistry().Quantity(2000, "rpm")),
    lambda: SpeedSource("prime_mover", speed=2000 * RPM),
    lambda: SpeedSource("prime_mover", speed=0.0),
    lambda: FixedDisplacementMotor("motor", displacement="140 cm3/rev"),
    lambda: ReliefValve("relief", cracking_pressure="350 bar"),
    lambda: ReliefValve("relief", cracking_pressure=35e6),
])
def test_values_with_units_and_plausible_bare_numbers_never_warn(build):
    no_warning(build)


def test_an_override_at_simulation_time_is_checked_too():
    c = System("bench")
    c.add(SpeedSource("prime_mover"), AngleSensor("angle"))
    c.connect(c.prime_mover.flange, c.angle.flange)
    model = c.compile()
    with pytest.warns(UnitSlipWarning, match=r"parameter override 'prime_mover.speed'.*"
                                             r"\"2000 rpm\"\?"):
        res = simulate(model, 1.0, parameters={"prime_mover.speed": 2000})
    # The number is still used as given (SI): the warning does not change the model.
    np.testing.assert_allclose(res.final("angle.angle"), 2000.0, rtol=1e-9)


def test_an_angle_in_degrees_outside_the_valid_range_is_an_error_with_the_hint():
    with pytest.raises(ParameterError, match=r"'max_swash_angle' = 17.0 \[rad\] is outside "
                                             r".*did you mean \"17 deg\"\?"):
        VariableDisplacementPump("pump", max_swash_angle=17)


# -------------------------------------------------------------------- unconnected ports
def drive(*, motor_outlet: bool = True, pump_shaft: bool = True) -> System:
    c = System("drive")
    c.add(SpeedSource("prime_mover", speed="2000 rpm"), VariableDisplacementPump("pump"),
          Hose("hose"), FixedDisplacementMotor("motor"), Inertia("shaft", J=7.2579),
          TorqueSource("load", torque=100.0), Tank("tank"))
    if pump_shaft:
        c.connect(c.prime_mover.flange, c.pump.flange)
    c.connect(c.tank.port, c.pump.port_a, *([c.motor.port_b] if motor_outlet else []))
    c.connect(c.pump.port_b, c.hose.port_a, c.motor.port_a)
    c.connect(c.motor.flange, c.shaft.flange_a)
    c.connect(c.shaft.flange_b, c.load.flange)
    return c


def test_a_motor_outlet_left_unconnected_is_named_and_its_pressure_reported():
    with pytest.warns(UnconnectedPortWarning) as caught:
        model = drive(motor_outlet=False).compile()
    (warning,) = caught
    message = str(warning.message)
    for text in ("System 'drive'", "1 port left unconnected", "motor.port_b (hydraulic)",
                 "Plug"):
        assert text in message, message
    with pytest.warns(Warning):
        res = simulate(model, 2.0, inputs={"pump.swash_fraction": 0.5},
                       initial={"hose.p": 1e6})
    # Nothing leaves the closed outlet: the hose pressure runs far past the peak rating
    # (40 MPa, the machines' and hose's assumed default), and so does the closed outlet's
    # own pressure (the motor's leakage has nowhere to go); the run says so for both.
    reported = {w.variable: w for w in res.warnings}
    assert set(reported) == {"hose.p", "motor.port_b.p"}, res.warnings
    for name, rating in (("hose.p", "Hose 'hose'"), ("motor.port_b.p",
                                                      "FixedDisplacementMotor 'motor'")):
        peak = reported[name]
        assert peak.rating == f"peak pressure rating of {rating}"
        assert peak.limit == 40e6 and peak.value == res[name].max() > 40e6
        assert peak.time == res.t[np.argmax(res[name] > 40e6)]
    assert "motor.port_a.p" in reported["hose.p"].aliases


def test_a_pump_shaft_left_unconnected_is_named():
    with pytest.warns(UnconnectedPortWarning, match=r"2 ports left unconnected.*"
                                                    r"prime_mover.flange \(rotational\), "
                                                    r"pump.flange \(rotational\)"):
        drive(pump_shaft=False).compile()


def test_the_connected_drive_compiles_without_a_warning():
    # Its hose's second end and its shaft's second flange would each be the same node as
    # the connected one: not listed (a closed hose end, a free shaft end).
    model = no_warning(lambda: drive().compile())
    assert model.nx == 2


def test_a_hose_left_out_altogether_lists_both_its_ends():
    c = drive()
    c.add(Hose("spare"))
    with pytest.warns(UnconnectedPortWarning, match=r"spare.port_a \(hydraulic\), "
                                                    r"spare.port_b \(hydraulic\)"):
        c.compile()


def test_a_plug_closes_a_port_on_purpose_and_passes_no_flow():
    c = System("bench")
    c.add(PressureSource("supply", pressure="50 bar"), LaminarLeakage("gap"), Plug("plug"),
          AngleSensor("clock"), SpeedSource("clock_drive", speed=1.0))
    c.connect(c.supply.port, c.gap.port_a)
    c.connect(c.gap.port_b, c.plug.port)
    c.connect(c.clock_drive.flange, c.clock.flange)
    res = no_warning(lambda: simulate(c, 1.0))
    # No flow through the gap, so no pressure drop across it: the plugged end is at 5 MPa.
    np.testing.assert_allclose(res["gap.q"], 0.0, atol=1e-18)
    np.testing.assert_allclose(res["plug.port.p"], 50e5, rtol=1e-12)


def test_a_free_end_leaves_a_flange_free_on_purpose():
    c = System("bench")
    c.add(TorqueSource("drive", torque=-3.0), SpeedSensor("tach"), FreeEnd("end"),
          Inertia("j", J=1.5))
    c.connect(c.drive.flange, c.j.flange_a)
    c.connect(c.j.flange_b, c.tach.flange, c.end.flange)
    res = no_warning(lambda: simulate(c, 2.0, dt=0.5, rtol=1e-10, atol=1e-12))
    # A load torque of -3 N m is a drive of +3 N m: J dw/dt = 3, w = 3 t / 1.5.
    np.testing.assert_allclose(res["tach.w"], 2.0 * res.t, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(res["end.flange.tau"], 0.0, atol=1e-15)


# ---------------------------------------------------------------- signals without a unit
def speed_loop(controller) -> System:
    c = System("loop")
    c.add(SpeedSource("prime_mover", use_input=True), SpeedSensor("tach"),
          AngleSensor("angle"), Constant("target", k=100.0), controller)
    c.connect(c.prime_mover.flange, c.tach.flange, c.angle.flange)
    c.connect(c.target.y, c.controller.setpoint)
    c.connect(c.tach.w, c.controller.measurement)
    return c


def test_a_unitless_pid_output_into_a_speed_input_names_both_ends_and_units():
    c = speed_loop(PID("controller", k=0.5))
    with pytest.warns(UnspecifiedUnitWarning) as caught:
        c.connect(c.controller.y, c.prime_mover.speed_input)
    message = str(caught[0].message)
    for text in ("controller.y [unspecified]", "prime_mover.speed_input [rad/s]",
                 "PID 'controller' declares no unit", "read in rad/s as it is",
                 "Gain(k=..., unit='rad/s')"):
        assert text in message, message


def test_a_block_that_takes_a_unit_is_named_in_the_hint():
    c = System("loop")
    c.add(FirstOrder("filter"), SpeedSource("prime_mover", use_input=True))
    with pytest.warns(UnspecifiedUnitWarning, match=r"FirstOrder\(\.\.\., unit='rad/s'\)"):
        c.connect(c.filter.y, c.prime_mover.speed_input)


def test_a_unitless_signal_into_a_dimensionless_input_is_no_slip():
    c = System("c")
    c.add(PID("controller"), VariableDisplacementPump("pump"))
    no_warning(lambda: c.connect(c.controller.y, c.pump.swash_fraction))


def test_a_gain_says_what_the_number_is_and_converts_it():
    c = System("c")
    c.add(Constant("rpm", k=2000.0), Gain("to_si", k=RPM, unit="rad/s"),
          SpeedSource("prime_mover", use_input=True), AngleSensor("angle"))
    c.connect(c.prime_mover.flange, c.angle.flange)
    no_warning(lambda: (c.connect(c.rpm.y, c.to_si.u),
                        c.connect(c.to_si.y, c.prime_mover.speed_input)))
    res = simulate(c, 1.0, rtol=1e-10, atol=1e-12)
    # 2000 rpm for 1 s is 2000 * 2 pi / 60 rad.
    np.testing.assert_allclose(res.final("angle.angle"), 2000 * RPM, rtol=1e-9)


def _hints(message: str) -> set[str]:
    """The blocks a message tells the user to put in: 'a Gain(', 'with a Plug', ..."""
    return set(re.findall(r"\b([A-Z][A-Za-z0-9]+)\(", message)) | set(
        re.findall(r"\b(?:a|with a|put a) ([A-Z][A-Za-z0-9]+)\b", message))


def test_every_hint_names_only_blocks_that_exist():
    messages = []
    c = System("c")
    c.add(SpeedSensor("tach"), VariableDisplacementPump("pump"), PID("controller"),
          FirstOrder("filter"), SpeedSource("prime_mover", use_input=True))
    with pytest.raises(ConnectError) as info:
        c.connect(c.tach.w, c.pump.swash_fraction)
    messages.append(str(info.value))
    with pytest.warns(UnspecifiedUnitWarning) as caught:
        c.connect(c.filter.y, c.prime_mover.speed_input)
    messages += [str(w.message) for w in caught]
    with pytest.warns(UnconnectedPortWarning) as caught:
        drive(motor_outlet=False, pump_shaft=False).compile()
    messages += [str(w.message) for w in caught]
    named = set().union(*(_hints(m) for m in messages))
    assert {"Gain", "Plug", "FreeEnd", "FirstOrder"} <= named, named
    missing = sorted(n for n in named if not hasattr(library, n))
    assert not missing, (missing, messages)


# One open port per domain, and the part its hint names: (circuit with the open port,
# the open port's path, the hint's words for the domain).
def _leak_open() -> tuple[System, str]:
    c = System("bench")
    c.add(PressureSource("supply", pressure="50 bar"), LaminarLeakage("gap"))
    c.connect(c.supply.port, c.gap.port_a)
    return c, "gap.port_b"


def _damper_open() -> tuple[System, str]:
    c = System("bench")
    c.add(TorqueSource("drive", torque=-3.0), Inertia("j", J=1.5), library.Damper("d", d=2.0))
    c.connect(c.drive.flange, c.j.flange_a)
    c.connect(c.j.flange_b, c.d.flange_a)
    return c, "d.flange_b"


def _spring_open() -> tuple[System, str]:
    c = System("bench")
    c.add(library.ForceSource("push", force=10.0), library.Mass("load", m=2.0),
          library.Spring("spring", c=1.0e3))
    c.connect(c.push.flange, c.load.flange_a)
    c.connect(c.load.flange_b, c.spring.flange_a)
    return c, "spring.flange_b"


def _closer(message: str, domain: str):
    """The part the message says closes a port of `domain` ('a hydraulic port with a Plug',
    '... with a ForceSource(force=0)'), built as written."""
    words = {"hydraulic": "a hydraulic port", "rotational": "a shaft's flange",
             "translational": "a translational flange"}[domain]
    found = re.search(re.escape(words) + r" with a ([A-Z]\w*)(?:\(([^)]*)\))?", message)
    assert found, message
    keywords = dict(k.split("=") for k in found.group(2).split(", ")) if found.group(2) else {}
    return getattr(library, found.group(1))("end", **{k: float(v) for k, v in keywords.items()})


@pytest.mark.parametrize(("domain", "build", "block", "meaning", "check"), [
    # no flow through the gap: no pressure drop, its open end at the supply's 5 MPa
    ("hydraulic", _leak_open, "Plug", "a hydraulic port passes no flow",
     lambda res: np.testing.assert_allclose(res["gap.port_b.p"], 50e5, rtol=1e-12)),
    # no torque through the damper: J dw/dt = 3 N m, w = 3 t / 1.5
    ("rotational", _damper_open, "FreeEnd", "a shaft's flange carries no torque",
     lambda res: np.testing.assert_allclose(res["j.w"], 2.0 * res.t, rtol=1e-9, atol=1e-12)),
    # no force through the spring: m a = 10 N, s = 10 / 2 t^2 / 2 from rest
    ("translational", _spring_open, "ForceSource", "a translational flange carries no force",
     lambda res: np.testing.assert_allclose(res["load.s"], 2.5 * res.t**2, rtol=1e-8,
                                            atol=1e-12)),
])
def test_each_domain_s_open_port_is_closed_by_the_part_its_hint_names(domain, build, block,
                                                                      meaning, check):
    circuit, path = build()
    with pytest.warns(UnconnectedPortWarning) as caught:
        open_run = simulate(circuit, 2.0, dt=0.5, rtol=1e-10, atol=1e-12)
    (message,) = [str(w.message) for w in caught if w.category is UnconnectedPortWarning]
    assert f"{path} ({domain})" in message and meaning in message, message
    # Only this domain's part is named, it exists, and it is a part of this domain.
    assert _hints(message) == {block}, message
    closer = _closer(message, domain)
    assert [p.domain for p in closer._ports.values()] == [domain]
    check(open_run)
    # The part put in as written closes the port on purpose: no warning, the same run.
    circuit, path = build()
    circuit.add(closer)
    owner, port = path.split(".")
    circuit.connect(getattr(circuit.children[owner], port), next(iter(closer._ports.values())))
    closed_run = no_warning(lambda: simulate(circuit, 2.0, dt=0.5, rtol=1e-10, atol=1e-12))
    check(closed_run)
