"""Prime movers against closed forms: the droop governor's steady speed, the isochronous
governor's set-point, fuel burnt at constant power from the map's value, and the electric
motor's input power from its efficiency map."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from hydrocomp import System, TimeTable, simulate
from hydrocomp.components import DieselEngine, ElectricMotor, SpeedSource, TorqueSource
from hydrocomp.components.prime_movers import (
    ILLUSTRATIVE_FULL_LOAD_SPEED,
    ILLUSTRATIVE_FULL_LOAD_TORQUE,
)
from hydrocomp.errors import ParameterError

RPM = math.pi / 30


def engine_with_load(load: TorqueSource, **engine: object) -> System:
    s = System("genset")
    s.add(DieselEngine("engine", **engine), load)
    s.connect(s.engine.flange, s.load.flange)
    return s


def droop_speed(setpoint: float, droop: float, load: float) -> float:
    """The droop governor's steady speed [rad/s] at a load torque [N m]: the throttle
    (setpoint - w) / (droop setpoint) times the full-load torque (interpolated linearly in
    the illustrative curve) equals the load."""
    def balance(w: float) -> float:
        full = np.interp(w, ILLUSTRATIVE_FULL_LOAD_SPEED, ILLUSTRATIVE_FULL_LOAD_TORQUE)
        return (setpoint - w) / (droop * setpoint) * full - load
    return brentq(balance, (1 - droop) * setpoint, setpoint, xtol=1e-12)


def test_droop_governor_holds_the_speed_within_its_droop_under_a_load_step():
    setpoint, droop = 1800 * RPM, 0.05
    step = TimeTable([0.0, 1.0, 1.001], [150.0, 150.0, 450.0])
    s = engine_with_load(TorqueSource("load", table=step), throttle_width=1e-4)
    res = simulate(s, 3.0, dt=0.01, rtol=1e-10, atol=1e-10)
    before, after = droop_speed(setpoint, droop, 150.0), droop_speed(setpoint, droop, 450.0)
    # 1781.3 rpm and 1731.0 rpm: the loaded engine runs slower, within the droop band.
    assert res["engine.w"][np.searchsorted(res.t, 0.99)] == pytest.approx(before, rel=1e-8)
    assert res.final("engine.w") == pytest.approx(after, rel=1e-8)
    assert (1 - droop) * setpoint < after < before < setpoint
    # The speed falls from one to the other without undershoot (the governor and the
    # inertia form a first-order loop) and never leaves the band.
    late = res.t > 1.0
    assert res["engine.w"][late].min() >= after * (1 - 1e-9)
    assert np.all(res["engine.w"] <= setpoint)
    throttle = res.final("engine.throttle")
    assert throttle == pytest.approx((setpoint - after) / (droop * setpoint), rel=1e-7)


def test_isochronous_governor_returns_to_the_set_point():
    setpoint = 1500 * RPM
    step = TimeTable([0.0, 1.0, 1.001], [150.0, 150.0, 450.0])
    s = engine_with_load(TorqueSource("load", table=step), governor="isochronous",
                         speed_setpoint=setpoint, integral_time=0.2, throttle_width=1e-4,
                         I_start=150.0 / 625.0)
    res = simulate(s, 8.0, dt=0.01, rtol=1e-10, atol=1e-10)
    # The integral removes the droop: back at the set-point, with the throttle that makes
    # the full-load torque at 1500 rpm (625 N m, between the curve's 630 and 620) carry
    # the load.
    assert res.final("engine.w") == pytest.approx(setpoint, rel=1e-6)
    full = np.interp(setpoint, ILLUSTRATIVE_FULL_LOAD_SPEED, ILLUSTRATIVE_FULL_LOAD_TORQUE)
    assert res.final("engine.throttle") == pytest.approx(450.0 / full, rel=1e-6)
    # The step pulled the speed down by less than the droop before the integral caught up.
    assert res["engine.w"].min() > (1 - 0.05) * setpoint


def test_fuel_over_a_constant_power_run_is_bsfc_times_power_times_time():
    # A droop governor set so that 500 N m holds the engine at 1400 rpm, a grid point of
    # the illustrative fuel map, whose value there is 218 g/kWh (row 1400 rpm, column
    # 500 N m of ILLUSTRATIVE_BSFC); started at that speed, the run is at constant power.
    w, load, droop = 1400 * RPM, 500.0, 0.05
    full = 630.0                                   # the full-load curve at 1400 rpm
    setpoint = w / (1 - droop * load / full)       # (setpoint - w)/(droop setpoint) = 500/630
    s = engine_with_load(TorqueSource("load", torque=load), speed_setpoint=setpoint,
                         w_start=w, throttle_width=1e-4)
    duration = 60.0
    res = simulate(s, duration, dt=1.0, rtol=1e-10, atol=1e-12)
    power = load * w                               # 73.3 kW
    assert res["engine.brake_power"] == pytest.approx(np.full(res.t.size, power), rel=1e-6)
    bsfc = 218.0 * 1.0e-3 / 3.6e6                  # g/kWh -> kg/J
    fuel = bsfc * power * duration                 # 0.2664 kg in a minute
    assert res.final("engine.fuel_mass") == pytest.approx(fuel, rel=1e-6)
    lhv = 42.8e6
    assert res.final("engine.fuel_energy") == pytest.approx(fuel * lhv, rel=1e-6)
    assert res.final("engine.fuel_power") == pytest.approx(bsfc * power * lhv, rel=1e-6)
    # Brake efficiency 1 / (bsfc lhv) = 38.6 %.
    assert res.final("engine.efficiency") == pytest.approx(1 / (bsfc * lhv), rel=1e-6)
    assert s.engine.bsfc_at(w, load) == pytest.approx(218.0, rel=1e-12)


def test_fuel_map_is_interpolated_between_grid_points():
    # Halfway between 1400 and 1600 rpm and between 300 and 400 N m the bilinear value is
    # the mean of the four corners 238, 223, 241 and 227 g/kWh.
    engine = DieselEngine("engine")
    assert engine.bsfc_at(1500 * RPM, 350.0) == pytest.approx((238 + 223 + 241 + 227) / 4,
                                                              rel=1e-12)
    # Beyond the grid the map is held at its edge.
    assert engine.bsfc_at(3000 * RPM, 700.0) == pytest.approx(284.0, rel=1e-12)


@pytest.mark.parametrize("torque, speed_rpm", [(300.0, 1200.0), (-300.0, 1200.0),
                                               (200.0, -1750.0)])
def test_electric_motor_power_is_shaft_power_over_the_map_efficiency(torque, speed_rpm):
    # The motor held at a speed by its load, asked for a torque: it draws P / eta when
    # motoring (P = T w > 0) and returns P eta when generating (P < 0), with eta read from
    # the illustrative map by bilinear interpolation over |w|, |T|.
    w = speed_rpm * RPM
    s = System("drive")
    s.add(ElectricMotor("motor", torque_command=torque), SpeedSource("load", speed=w))
    s.connect(s.motor.flange, s.load.flange)
    res = simulate(s, 1.0, dt=0.5, rtol=1e-10, atol=1e-10)
    delivered = res.final("motor.torque")
    # The torque limit (600 N m) is rounded over 1 N m: the torque is within
    # 1^2 / (4 (600 - |T|)) of the command.
    assert delivered == pytest.approx(torque, abs=1.0 / (4 * (600 - abs(torque))))
    speeds = np.array([0, 500, 1000, 1500, 2000, 3000.0]) * RPM
    torques = np.array([0, 50, 150, 300, 450, 600.0])
    table = np.array([[0.50, 0.55, 0.55, 0.50, 0.45, 0.40],
                      [0.60, 0.85, 0.89, 0.88, 0.86, 0.84],
                      [0.65, 0.90, 0.93, 0.93, 0.92, 0.91],
                      [0.68, 0.92, 0.95, 0.95, 0.94, 0.93],
                      [0.70, 0.93, 0.95, 0.95, 0.95, 0.94],
                      [0.70, 0.92, 0.94, 0.95, 0.94, 0.93]])
    from scipy.interpolate import RegularGridInterpolator

    eta = float(RegularGridInterpolator((speeds, torques), table)(
        [abs(w), abs(delivered)])[0])
    shaft = delivered * w
    electric = shaft / eta if shaft > 0 else shaft * eta
    assert res.final("motor.efficiency") == pytest.approx(eta, rel=1e-12)
    # The loss law rounds |P| over power_width = 10 W: the loss is low by width^2 / (2 P^2)
    # of itself, 3.5e-8 at these 20-40 kW (2e-9 of the electric power).
    assert res.final("motor.electric_power") == pytest.approx(electric, rel=1e-8)
    assert res.final("motor.loss_power") == pytest.approx(electric - shaft, rel=1e-7)
    assert res.final("motor.electric_energy") == pytest.approx(electric * 1.0, rel=1e-7)


def test_electric_motor_torque_limit():
    s = System("drive")
    s.add(ElectricMotor("motor", torque_command=900.0, max_torque=400.0),
          SpeedSource("load", speed=1000 * RPM))
    s.connect(s.motor.flange, s.load.flange)
    res = simulate(s, 0.5, dt=0.5)
    # smooth_clamp(900, -400, 400, 1) = -400 + r(1300) - r(500), r(t) = (t + sqrt(t^2 + 1))/2:
    # 400 + (sqrt(1300^2 + 1) - 1300) / 2 - (sqrt(500^2 + 1) - 500) / 2 = 399.99969.
    expected = 400.0 + (math.sqrt(1300.0**2 + 1) - 1300) / 2 - (math.sqrt(500.0**2 + 1) - 500) / 2
    assert res.final("motor.torque") == pytest.approx(expected, abs=1e-6)


@pytest.mark.parametrize("factory, keywords, message", [
    (DieselEngine, {"governor": "pid"}, "governor must be 'droop' or 'isochronous'"),
    (DieselEngine, {"full_load_torque": [1.0, 2.0]}, r"full_load_torque \[N m\] has shape"),
    (DieselEngine, {"bsfc": np.full((8, 8), -1.0)}, r"bsfc \[g/kWh\] must be finite, > 0"),
    (DieselEngine, {"bsfc_speed": [3.0, 2.0]}, r"bsfc_speed \[rad/s\] must hold at least two"),
    (ElectricMotor, {"efficiency": np.full((6, 6), 1.2)},
     r"efficiency \[1\] must be finite, > 0 and <= 1; value 1.2"),
    (ElectricMotor, {"efficiency_speed": [-1.0, 0, 1, 2, 3, 4]}, "grid of magnitudes"),
])
def test_bad_maps_are_refused_naming_the_part_and_the_table(factory, keywords, message):
    with pytest.raises(ValueError, match=message) as err:
        factory("prime_mover", **keywords)
    assert "'prime_mover'" in str(err.value)


def test_engine_driving_the_thesis_pump_settles_on_its_droop_line():
    # The engine turns the pump (x = 0.8) delivering through a hose into a fixed orifice:
    # the pump's shaft torque is the engine's load, so the speed settles where the droop
    # law gives that torque; the pump's power is what the engine's brake delivers.
    from hydrocomp.components import Constant, Hose, Orifice, Tank, VariableDisplacementPump

    s = System("power_unit")
    s.add(DieselEngine("engine", throttle_width=1e-4), VariableDisplacementPump("pump"),
          Hose("hose"), Orifice("load_valve", area=2.0e-5), Tank("tank"),
          Constant("swash", k=0.8))
    s.connect(s.engine.flange, s.pump.flange)
    s.connect(s.tank.port, s.pump.port_a, s.load_valve.port_b)
    s.connect(s.pump.port_b, s.hose.port_a)
    s.connect(s.hose.port_b, s.load_valve.port_a)
    s.connect(s.swash.y, s.pump.swash_fraction)
    res = simulate(s, 5.0, dt=0.05, rtol=1e-9, atol=1e-10, initial={"hose.p": 1.0e6})
    torque = res.final("pump.torque")                     # about 510 N m at 27 MPa
    assert 20e6 < res.final("hose.p") < 35e6
    assert res.final("engine.w") == pytest.approx(droop_speed(1800 * RPM, 0.05, torque),
                                                  rel=1e-7)
    assert res.final("engine.brake_power") == pytest.approx(res.final("pump.shaft_power"),
                                                            rel=1e-7)


def test_a_zero_torque_limit_is_refused_naming_the_motor():
    # A limit of 0 N m would clamp every command to nothing: the range is (0, inf).
    with pytest.raises(ParameterError, match=r"'motor'.*'max_torque' = 0\.0 .*\(0, inf\]"):
        ElectricMotor("motor", max_torque=0.0)
