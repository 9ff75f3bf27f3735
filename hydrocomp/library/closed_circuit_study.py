"""Beyond the thesis: the excavator swing of the thesis's chapter 5 (velocity control, fixed
motor) in three circuits, each driven by a governed diesel engine instead of the fixed-speed
source, so that the fuel comes from the engine's BSFC map:

- ``open``: the thesis's open circuit (`excavator._assemble`'s parts), the pump on the
  engine's crankshaft;
- ``closed``: a closed circuit: over-center pump, four-quadrant motor, charge pump with its
  relief, make-up checks, cross-port reliefs and loop flushing; the PID commands the signed
  swash, so that the drive brakes regeneratively (the motor pumps back, the pump motors the
  engine's shaft);
- ``accumulator``: the open circuit with a gas accumulator that stores the swing's braking
  energy and returns it on the next acceleration (`RegenerationValves`, the library's
  assumption of a valve arrangement, documented there);
- ``directional``: the open circuit with a proportional 4/3 directional valve, so that it
  can run the reversing cycle (`directional_circuit`); it brakes by throttling, returning
  nothing.

Every circuit keeps the thesis's inertia, gear, relief setting, PID velocity controller
(Table 8's fixed-motor velocity gains, as `excavator.study_gains`) and work cycle
(`excavator.work_cycle()`); the engine's governor holds the thesis's "Pump Speed 2000 RPM"
(Table 9). `reversing_cycle` is the variant in which the swing comes back through the same
angle (negative desired speed on the return phases), for the closed and the directional
circuits; the open and accumulator circuits cannot reverse (their pump swash is in [0, 1]
and the motor's inlet is always the pump's line).

The engine (`engine`): `DieselEngine`'s illustrative maps with their torques scaled by
`ENGINE_TORQUE_SCALE`, and `AUXILIARY_TORQUE` of other consumers on its crankshaft, the
library's assumptions.

Loss laws: the open circuits use the thesis's laws (one-quadrant, as the thesis's study).
The four-quadrant machines use `FourQuadrantLossLaw`s fitted to the thesis's laws at the
thesis's operating points (`fitted_loss_law`, the library's assumption).

CLI: ``hydrocomp closed-circuit --out DIR`` writes ``closed_circuit.csv``,
``closed_circuit.md`` and the figures.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
from scipy.optimize import nnls

from ..component import Component, Parameter, System, TimeTable, der
from ..components.accumulators import GasAccumulator
from ..components.control import PID
from ..components.efficiency import (
    THESIS_MOTOR_LAW,
    THESIS_PUMP_LAW,
    FiveCoefficientLaw,
    FourQuadrantLossLaw,
)
from ..components.lines import CheckValve, Hose, Tank, Volume
from ..components.machines import (
    ChargePump,
    FourQuadrantMotor,
    OverCenterPump,
)
from ..components.mechanics import (
    AngleSensor,
    Damper,
    Fixed,
    IdealGear,
    Inertia,
    SpeedSensor,
    TorqueSensor,
)
from ..components.prime_movers import (
    ILLUSTRATIVE_BSFC,
    ILLUSTRATIVE_BSFC_SPEED,
    ILLUSTRATIVE_BSFC_TORQUE,
    ILLUSTRATIVE_FULL_LOAD_SPEED,
    ILLUSTRATIVE_FULL_LOAD_TORQUE,
    DieselEngine,
)
from ..components.sources import TableSource, TorqueSource
from ..components.utils import smooth_ramp
from ..components.valves import (
    CrossPortRelief,
    FlushingValve,
    ProportionalDirectionalValve,
    orifice_flow,
)
from ..design.lookup import TABLE_3_SPEED_RATIOS, TABLE_3_TORQUES
from ..errors import SimulationError
from ..ports import HydraulicPort
from ..simulate import SimulationResult, simulate
from ..studies.progress import Progress, progress_settings
from .excavator import (
    RPM,
    SwingParameters,
    WorkCycle,
    _energy_accounts,
    initial_conditions,
    open_circuit_parts,
    study_gains,
    work_cycle,
)

#: The circuits of the study.
CIRCUITS = ("open", "closed", "accumulator", "directional")
#: The work cycles: the thesis's one-way cycle and the reversing variant.
CYCLES = ("one_way", "reversing")
OUTPUT_STEP = 0.02  # s, as the thesis study's
#: Charge pressure of the closed circuit [Pa] (`ChargePump`'s default, an assumption).
CHARGE_PRESSURE = 2.5e6


# ------------------------------------------------------------------------- loss laws
def _grid_points(machine: str, p: SwingParameters) -> tuple[np.ndarray, ...]:
    """(P [Pa], w [rad/s], x [1]) of the thesis's operating points: Table 3's grid of speed
    ratios and motor torques, the motor at full displacement turning at ratio x 2000 rpm
    under P = T / D, the pump at 2000 rpm with the swash x = ratio that feeds it."""
    ratios, torques = np.meshgrid(TABLE_3_SPEED_RATIOS, TABLE_3_TORQUES, indexing="ij")
    P = (torques / p.motor_displacement).ravel()
    if machine == "motor":
        return P, (ratios * p.pump_speed).ravel(), np.ones(P.size)
    return P, np.full(P.size, p.pump_speed), ratios.ravel()


@dataclass(frozen=True)
class LossLawFit:
    """A `FourQuadrantLossLaw` fitted to a thesis law (see `fitted_loss_law`).

    Attributes:
        law: the fitted law.
        points: operating points used (those where the thesis's law gives both efficiencies
            at or above 0.5).
        max_loss_power_error: largest relative difference of the loss power (leakage dp +
            friction w) between the fitted and the thesis's law at those points [1].
    """

    law: FourQuadrantLossLaw
    points: int
    max_loss_power_error: float


def fitted_loss_law(law: FiveCoefficientLaw, machine: str,
                    params: SwingParameters | None = None) -> LossLawFit:
    """The four-quadrant loss law whose leakage and friction agree best, in the least-squares
    sense with non-negative coefficients (scipy's NNLS), with the thesis's `law` of a
    ``"pump"`` or ``"motor"`` at the thesis's operating points (Table 3's grid, see
    `_grid_points`): the library's assumption, the thesis fits its laws to one quadrant.

    The thesis's losses at a point: a pump leaks ``(1 - eta_v) x D w`` and needs the
    friction torque ``x D P (1/eta_t - 1)``; a motor leaks ``x D w (1/eta_v - 1)`` and loses
    ``(1 - eta_t) x D P``. The four-quadrant law's terms are linear in its coefficients
    (``leakage/D = Cl P/mu + Ct sqrt(x w/(mu P)) P``, ``friction/D = Cc mu w + Cs x P + Ch
    sqrt(mu x w P)``), each row scaled by the ideal flow ``x w`` or torque ``x P`` so that
    the fit is of loss fractions. Points where the thesis's law gives an efficiency below
    0.5 are left out: the thesis fitted its law on Figs 13-14, whose efficiency axes run
    from 0.5 to 1 (see `Regularization.loss_limit`)."""
    if machine not in ("pump", "motor"):
        raise ValueError(f"fitted_loss_law: machine must be 'pump' or 'motor', got "
                         f"{machine!r}")
    p = params or SwingParameters()
    P, w, x = _grid_points(machine, p)
    mu = p.viscosity
    eta_v, eta_t = law.volumetric(P, w, mu, x), law.torque(P, w, mu, x)
    keep = (eta_v >= 0.5) & (eta_t >= 0.5)
    P, w, x, eta_v, eta_t = P[keep], w[keep], x[keep], eta_v[keep], eta_t[keep]
    if machine == "pump":
        leak, fric = (1 - eta_v) * x * w, x * P * (1 / eta_t - 1)
    else:
        leak, fric = x * w * (1 / eta_v - 1), (1 - eta_t) * x * P
    flow_scale, torque_scale = x * w, x * P
    a_leak = np.column_stack([P / mu, np.sqrt(x * w / (mu * P)) * P]) / flow_scale[:, None]
    a_fric = np.column_stack([mu * w, x * P, np.sqrt(mu * x * w * P)]) / torque_scale[:, None]
    (cl, ct), _ = nnls(a_leak, leak / flow_scale)
    (cc, cs, ch), _ = nnls(a_fric, fric / torque_scale)
    fitted = FourQuadrantLossLaw(Cl=float(cl), Ct=float(ct), Cs=float(cs), Cc=float(cc),
                                 Ch=float(ch))
    D = p.motor_displacement
    thesis_loss = D * (leak * P + fric * w)
    own = np.array([float(fitted.loss_power(Pk, wk, mu, xk, D))
                    for Pk, wk, xk in zip(P, w, x)])
    return LossLawFit(fitted, int(P.size), float(np.max(np.abs(own / thesis_loss - 1))))


# ------------------------------------------------------------------------- work cycles
def reversing_cycle(cycle: WorkCycle | None = None, period: float = 80.0) -> WorkCycle:
    """The work cycle with the swing coming back: in each `period` [s] (one dig-swing-dump-
    return round of the thesis's cycle, 80 s) the first half runs forward as in `cycle`
    (dig, loaded swing) and the rows of the second half (dump, empty return) turn negative;
    their magnitudes are scaled so that the desired angle returns to the round's start
    (the integral of the speed over each round is zero; on the default cycle the scales are
    1.03 and 0.97, its two halves being no mirror images). The load torque opposes the
    desired motion: its magnitude as in `cycle`, its sign the desired speed's, with rows
    added where the desired speed crosses zero."""
    base = cycle or work_cycle()
    t, v = base.speed.times, base.speed.values.copy()
    phase = np.mod(t, period)
    # A row at a round's end (phase 0, t > 0) closes that round's return.
    back = (phase > period / 2) | ((phase == 0) & (t > 0))
    v[back] = -v[back]
    # Scale each round's reverse rows so that the round's integral is zero.
    for k in range(int(math.ceil(base.duration / period))):
        start, end = k * period, min((k + 1) * period, base.duration)
        in_round = (t >= start) & (t <= end)
        reverse = in_round & back
        if not np.any(reverse):
            continue

        def integral(values: np.ndarray, lo: float = start, hi: float = end) -> float:
            grid = np.union1d(t[(t >= lo) & (t <= hi)], [lo, hi])
            return float(np.trapezoid(np.interp(grid, t, values), grid))

        forward_only = np.where(reverse, 0.0, v)
        reverse_only = np.where(reverse, v, 0.0)
        f, r = integral(forward_only), integral(reverse_only)
        if r < 0 and k < int(base.duration // period):
            v[reverse] *= -f / r
    speed = TimeTable(t, v, "linear")
    crossings = []
    for k in range(t.size - 1):
        if v[k] * v[k + 1] < 0:
            crossings.append(t[k] - v[k] * (t[k + 1] - t[k]) / (v[k + 1] - v[k]))
    lt = base.load_torque
    times = np.union1d(lt.times, crossings)
    probe = np.minimum(times + 1e-6, base.duration)
    loads = np.abs(lt(times)) * np.sign(speed(probe))
    return replace(base, speed=speed, angle=None,
                   load_torque=TimeTable(times, loads, "hold"))


def cycle_of(name: str) -> WorkCycle:
    """The work cycle named `name` in `CYCLES`."""
    if name == "one_way":
        return work_cycle()
    if name == "reversing":
        return reversing_cycle()
    raise ValueError(f"closed-circuit study: cycle must be one of {CYCLES}, got {name!r}")


# ------------------------------------------------------------------------- parts
#: Torque scale of the engine's illustrative full-load curve and of its BSFC map's torque
#: axis (the library's assumption): the thesis's pump at full swash against the 35 MPa relief
#: absorbs x D P = 780 N m, beyond the default engine's 530 N m at 2000 rpm; scaled by 1.7
#: (900 N m at 2000 rpm) the engine carries it with the auxiliary load, so that it holds
#: the pump near the thesis's fixed 2000 rpm, with the same BSFC at the same share of its
#: full load.
ENGINE_TORQUE_SCALE = 1.7
#: Constant torque [N m] of the machine's other consumers on the crankshaft (fan, the
#: implement pumps' standby; the library's assumption, the same in every circuit): what the
#: energy returned to the crankshaft offsets, instead of only speeding up the flywheel.
AUXILIARY_TORQUE = 100.0


def engine(params: SwingParameters | None = None, name: str = "engine") -> DieselEngine:
    """The diesel engine: the isochronous governor at the thesis's pump speed (2000 rpm,
    Table 9), so that the pump turns at it between load changes; the illustrative full-load
    curve and BSFC map of `prime_movers` (not from a datasheet) with their torques scaled
    by `ENGINE_TORQUE_SCALE`."""
    p = params or SwingParameters()
    return DieselEngine(name, governor="isochronous", speed_setpoint=p.pump_speed,
                        full_load_speed=ILLUSTRATIVE_FULL_LOAD_SPEED,
                        full_load_torque=ILLUSTRATIVE_FULL_LOAD_TORQUE * ENGINE_TORQUE_SCALE,
                        bsfc_speed=ILLUSTRATIVE_BSFC_SPEED,
                        bsfc_torque=ILLUSTRATIVE_BSFC_TORQUE * ENGINE_TORQUE_SCALE,
                        bsfc=ILLUSTRATIVE_BSFC)


def _engine_with_auxiliary(s: System, p: SwingParameters) -> None:
    s.add(engine(p), TorqueSource("auxiliary", torque=AUXILIARY_TORQUE))
    s.connect(s.engine.flange, s.auxiliary.flange)


class RegenerationValves(Component):
    """The accumulator's valves in the open circuit: the library's assumption of an
    arrangement (the thesis has no accumulator). Three turbulent paths of the same full
    area, each an orifice (`valves.orifice_flow`):

    - return: motor outlet (`port_m`) -> tank (`port_t`), open by ``1 - brake``;
    - charge: motor outlet -> accumulator (`port_acc`), open by ``brake``, one-way (a check
      valve in the path): while braking the motor's outlet is routed into the accumulator,
      so that the motor pumps against the gas pressure and brakes the swing;
    - boost: accumulator -> motor inlet (`port_p`, the pump's line), open by ``boost``,
      one-way: while accelerating the accumulator discharges into the motor's inlet.

    The one-way paths open with ``(1 + tanh(dp / check_width)) / 2`` of the drop in the
    passing direction, so every path dissipates (``loss_power >= 0``).

    # Parameters
    - `area` [m^2]: full area of each path (2e-4, a 16 mm bore: about 280 L/min at
      0.5 MPa, the thesis's full pump flow).
    - `leak_area` [m^2]: area of a closed path (1e-9), so that no node is shut in.
    - `check_width` [Pa]: pressure width of the check valves' opening (0.05 MPa).
    - `discharge_coefficient` [1] (0.61), `density` [kg/m^3] (870), `laminar_drop` [Pa]
      (1e4): as `Orifice`.

    # Ports
    - `port_m`, `port_t`, `port_acc`, `port_p`: HydraulicPort.
    - `brake`, `boost`: RealInput [1] in [0, 1].

    # Equations
        q_return = orifice((1 - brake) area + leak_area, p_m - p_t)
        q_charge = brake area s(p_m - p_acc) orifice(1, p_m - p_acc)
        q_boost = boost area s(p_acc - p_p) orifice(1, p_acc - p_p)
        port_m.q = q_return + q_charge,  port_t.q = -q_return,
        port_acc.q = q_boost - q_charge,  port_p.q = -q_boost
    """

    area = Parameter(2.0e-4, "m2", "full area of each path", min=0.0, min_inclusive=False,
                     display_unit="mm2")
    leak_area = Parameter(1.0e-9, "m2", "area of a closed path", min=0.0, display_unit="mm2")
    check_width = Parameter(5.0e4, "Pa", "width of the check valves' opening", min=0.0,
                            min_inclusive=False, display_unit="bar")
    discharge_coefficient = Parameter(0.61, "1", "discharge coefficient", min=0.0, max=1.0,
                                      min_inclusive=False)
    density = Parameter(870.0, "kg/m3", "oil density", min=0.0, min_inclusive=False)
    laminar_drop = Parameter(1.0e4, "Pa", "pressure drop below which the flow is laminar",
                             min=0.0, min_inclusive=False, display_unit="bar")

    def build(self) -> None:
        self.port_m = HydraulicPort("motor outlet")
        self.port_t = HydraulicPort("tank")
        self.port_acc = HydraulicPort("accumulator")
        self.port_p = HydraulicPort("motor inlet")
        brake = self.input("brake", unit="1", min=0.0, max=1.0,
                           description="share of the motor outlet routed to the accumulator")
        boost = self.input("boost", unit="1", min=0.0, max=1.0,
                           description="opening of the accumulator to the motor inlet")
        args = (self.discharge_coefficient, self.density, self.laminar_drop)
        p_m, p_t, p_acc, p_p = (self.port_m.p, self.port_t.p, self.port_acc.p, self.port_p.p)
        drops = {"return": p_m - p_t, "charge": p_m - p_acc, "boost": p_acc - p_p}

        def one_way(dp: ca.SX) -> ca.SX:
            return 0.5 * (1 + ca.tanh(dp / self.check_width))

        areas = {"return": (1 - brake) * self.area + self.leak_area,
                 "charge": brake * self.area * one_way(drops["charge"]),
                 "boost": boost * self.area * one_way(drops["boost"])}
        flows = {}
        for path in ("return", "charge", "boost"):
            q = self.variable(f"q_{path}", unit="m3/s", nominal=1.0e-3, display_unit="L/min",
                              description=f"flow through the {path} path")
            self.equation(q == orifice_flow(areas[path], drops[path], *args),
                          label=f"q_{path} = orifice")
            flows[path] = q
        self.equations(
            self.port_m.q == flows["return"] + flows["charge"],
            self.port_t.q == -flows["return"],
            self.port_acc.q == flows["boost"] - flows["charge"],
            self.port_p.q == -flows["boost"],
        )
        self.output("loss_power", sum(flows[k] * drops[k] for k in flows), unit="W",
                    min=0.0, nominal=1.0e3, description="power dissipated in the valves")


class RegenerationLogic(Component):
    """When the accumulator's valves open (the library's assumption): the braking valve
    opens as the motor runs faster than desired, the boost valve as it runs slower, each
    beyond a dead band (so that the steady tracking error of the PID, about 1 rad/s, opens
    neither) and fully over a band::

        brake = clamp((w - w_desired - dead_band) / band, 0, 1)
        boost = clamp((w_desired - w - dead_band) / band, 0, 1)

    (smoothly clamped). While braking the PID has taken the pump to zero swash; while
    boosting the pump is at full swash, and the accumulator's flow adds to it.

    # Parameters
    - `dead_band` [rad/s] (3, about 29 rpm), `band` [rad/s] (5, about 48 rpm).

    # Ports
    - inputs `desired`, `measured` [rad/s]; outputs `brake`, `boost` [1].
    """

    dead_band = Parameter(3.0, "rad/s", "dead band of the speed error", min=0.0)
    band = Parameter(5.0, "rad/s", "speed error over which a valve opens fully", min=0.0,
                     min_inclusive=False)

    def build(self) -> None:
        w_d = self.input("desired", unit="rad/s", nominal=100.0)
        w = self.input("measured", unit="rad/s", nominal=100.0)
        width = 0.02

        def unit_clamp(u: ca.SX) -> ca.SX:
            # A difference of two softplus ramps: strictly inside (0, 1), so a valve's
            # opening never leaves its range (smooth_clamp undershoots by ~width^2/4).
            return smooth_ramp(u, width) - smooth_ramp(u - 1.0, width)

        self.output("brake", unit_clamp((w - w_d - self.dead_band) / self.band), unit="1")
        self.output("boost", unit_clamp((w_d - w - self.dead_band) / self.band), unit="1")


#: The accumulator of the ``accumulator`` circuit (the library's assumption): 20 L of
#: nitrogen precharged to 8 MPa. Of the precharges 5, 8 and 12 MPa tried on the cycle, 8 MPa
#: returned the most (82 kJ of 115 kJ taken in): at 5 MPa the gas keeps its energy below the
#: line's pressure during the next acceleration (34 of 96 kJ returned); at 12 MPa the
#: metering braking never lifts the motor's outlet to the precharge (nothing stored). It
#: starts empty, at its precharge, and may empty when it boosts: its run-empty rating then
#: warns (a design would keep its lowest pressure above the precharge).
ACCUMULATOR = {"precharge_pressure": 8.0e6, "gas_volume": 20.0e-3, "polytropic_exponent": 1.4}


def _swing_mechanics(s: System, p: SwingParameters, load: TimeTable) -> None:
    """The motor shaft, inertia, damper, load, gear and sensors, as `excavator._assemble`."""
    s.add(
        Inertia("inertia", J=p.inertia, w_start=p.initial_motor_speed),
        Damper("damper", d=p.damping),
        Fixed("ground"),
        TorqueSensor("load_sensor"),
        TorqueSensor("motor_torque"),
        TorqueSource("load", table=load),
        IdealGear("swing_gear", ratio=p.gear_ratio),
        AngleSensor("swing_angle"),
        SpeedSensor("motor_speed"),
    )
    s.connect(s.motor.flange, s.motor_torque.flange_a, s.motor_speed.flange)
    s.connect(s.motor_torque.flange_b, s.inertia.flange_a)
    s.connect(s.inertia.flange_b, s.damper.flange_a, s.swing_gear.flange_a,
              s.load_sensor.flange_a)
    s.connect(s.damper.flange_b, s.ground.flange)
    s.connect(s.load_sensor.flange_b, s.load.flange)
    s.connect(s.swing_gear.flange_b, s.swing_angle.flange)


def _controller(s: System, cycle: WorkCycle, y_min: float, to_pump: bool = True) -> None:
    gains = study_gains("velocity", "fixed")
    s.add(PID("controller", k=gains.k, Ti=gains.Ti, Td=gains.Td, Nd=gains.Nd, Tt=gains.Tt,
              y_min=y_min, y_max=1.0, error_nominal=10.0),
          TableSource("desired", table=cycle.speed, unit="rad/s"))
    s.connect(s.motor_speed.w, s.controller.measurement)
    s.connect(s.desired.y, s.controller.setpoint)
    if to_pump:
        s.connect(s.controller.y, s.pump.swash_fraction)


def _quadrature(s: System, name: str, power: ca.SX, description: str) -> ca.SX:
    e = s.variable(f"energy.{name}", start=0.0, unit="J", nominal=1e5,
                   description=description)
    s.equation(der(e) == power, label=f"energy.{name}")
    return e


def _engine_accounts(s: System) -> None:
    _quadrature(s, "engine_brake", s.engine.symbol("brake_power"),
                "integrated brake power of the engine")
    _quadrature(s, "auxiliary", s.auxiliary.symbol("flange.tau") * s.engine.symbol("w"),
                "work of the auxiliary load on the crankshaft")


def open_circuit(params: SwingParameters | None = None, cycle: WorkCycle | None = None,
                 accumulator: bool = False) -> System:
    """The thesis's open circuit (the parts and connections of `excavator._assemble`, fixed
    motor) with the engine on the pump's shaft, the velocity PID, the cycle and the energy
    quadratures of `excavator._energy_accounts` (plus the engine's). With `accumulator` the
    motor's outlet goes to a return line and `RegenerationValves` instead of the tank, with
    a `GasAccumulator` (`ACCUMULATOR`) and `RegenerationLogic`."""
    p = params or SwingParameters()
    cycle = cycle or work_cycle()
    s = System("swing_accumulator" if accumulator else "swing_open")
    _engine_with_auxiliary(s, p)
    s.add(
        *open_circuit_parts(p), Tank("tank"),
    )
    _swing_mechanics(s, p, cycle.load_torque)
    s.connect(s.engine.flange, s.pump.flange)
    tank_side = [s.tank.port, s.pump.port_a, s.leakage.port_b, s.relief.port_b,
                 s.makeup.port_a]
    s.connect(s.pump.port_b, s.hose.port_a, s.leakage.port_a, s.relief.port_a,
              s.motor.port_a, s.makeup.port_b)
    if accumulator:
        s.add(Hose("return_line", p_start=0.0), RegenerationValves("valves"),
              GasAccumulator("accumulator", **ACCUMULATOR), RegenerationLogic("logic"))
        s.connect(*tank_side, s.valves.port_t)
        s.connect(s.motor.port_b, s.return_line.port_a, s.valves.port_m)
        s.connect(s.valves.port_acc, s.accumulator.port)
        s.connect(s.valves.port_p, s.hose.port_b)
        s.connect(s.logic.brake, s.valves.brake)
        s.connect(s.logic.boost, s.valves.boost)
    else:
        s.connect(*tank_side, s.motor.port_b)
    _controller(s, cycle, y_min=0.0)
    if accumulator:
        s.connect(s.motor_speed.w, s.logic.measured)
        s.connect(s.desired.y, s.logic.desired)
    _energy_accounts(s)
    _engine_accounts(s)
    if accumulator:
        acc_power = s.accumulator.symbol("p") * s.accumulator.symbol("port.q")
        _quadrature(s, "valves_loss", s.valves.symbol("loss_power"),
                    "integrated loss power of the regeneration valves")
        line = s.return_line
        _quadrature(s, "return_line_stored",
                    line.symbol("p") * (line.symbol("port_a.q") + line.symbol("port_b.q")),
                    "compression work stored in the return line")
        _quadrature(s, "accumulator_stored", acc_power, "energy stored in the accumulator")
        _quadrature(s, "accumulator_charged", ca.fmax(acc_power, 0.0),
                    "energy that entered the accumulator")
        _quadrature(s, "recovered", ca.fmax(-acc_power, 0.0),
                    "energy the accumulator returned to the motor inlet")
    return s


class DirectionalLogic(Component):
    """The open circuit's reversing control (the library's assumption): the PID's signed
    output u in [-1, 1] sets the pump's swash to its magnitude and the 4/3 valve's spool to
    its sign, the spool fully over within a small band::

        swash = sqrt(u^2 + width^2) - width         (in [0, 1))
        spool = tanh(u / spool_band)                (in (-1, 1))

    # Parameters
    - `spool_band` [1]: control signal over which the spool strokes (0.05).
    - `width` [1]: rounding of the magnitude at u = 0 (0.005).

    # Ports
    - input `u` [1]; outputs `swash`, `spool` [1].
    """

    spool_band = Parameter(0.05, "1", "control signal over which the spool strokes", min=0.0,
                           min_inclusive=False)
    width = Parameter(0.005, "1", "rounding of the magnitude at zero", min=0.0,
                      min_inclusive=False)

    def build(self) -> None:
        u = self.input("u", unit="1")
        self.output("swash", ca.sqrt(u**2 + self.width**2) - self.width, unit="1")
        self.output("spool", ca.tanh(u / self.spool_band), unit="1")


#: Full area of each path of the open circuit's 4/3 valve [m^2] (the library's assumption:
#: about 0.6 MPa per path at the thesis's full pump flow, 280 L/min).
DIRECTIONAL_VALVE_AREA = 2.0e-4


def directional_circuit(params: SwingParameters | None = None,
                        cycle: WorkCycle | None = None) -> System:
    """The thesis's open circuit with a proportional 4/3 directional valve between the pump's
    line and the motor, so that the swing can reverse: the pump (the thesis's, one-way)
    feeds port P, T returns to the tank, A and B are the motor's two lines, each with an
    anti-cavitation check from the tank, and a cross-port relief pair at the thesis's 35 MPa
    between them. `DirectionalLogic` turns the PID's signed output into the swash and the
    spool; a braking swing (u < 0 while turning forward) pumps into the pump's line through
    the valve, against its relief: the energy is dissipated, not recovered. The thesis's
    one-quadrant laws are evaluated, as the machines regularize them, in every quadrant."""
    p = params or SwingParameters()
    cycle = cycle or reversing_cycle()
    s = System("swing_directional")
    _engine_with_auxiliary(s, p)
    s.add(
        *open_circuit_parts(p), Tank("tank"),
        ProportionalDirectionalValve("valve", max_area=DIRECTIONAL_VALVE_AREA),
        Hose("line_a", p_start=0.0), Hose("line_b", p_start=0.0),
        CheckValve("anticav_a", transition_width=p.makeup_transition_width),
        CheckValve("anticav_b", transition_width=p.makeup_transition_width),
        CrossPortRelief("port_relief", cracking_pressure=p.relief_pressure),
        DirectionalLogic("logic"),
    )
    _swing_mechanics(s, p, cycle.load_torque)
    s.connect(s.engine.flange, s.pump.flange)
    s.connect(s.tank.port, s.pump.port_a, s.leakage.port_b, s.relief.port_b, s.makeup.port_a,
              s.valve.port_t, s.anticav_a.port_a, s.anticav_b.port_a)
    s.connect(s.pump.port_b, s.hose.port_a, s.leakage.port_a, s.relief.port_a,
              s.makeup.port_b, s.valve.port_p)
    s.connect(s.valve.port_a, s.line_a.port_a, s.anticav_a.port_b, s.port_relief.port_a,
              s.motor.port_a)
    s.connect(s.valve.port_b, s.line_b.port_a, s.anticav_b.port_b, s.port_relief.port_b,
              s.motor.port_b)
    _controller(s, cycle, y_min=-1.0, to_pump=False)
    s.connect(s.controller.y, s.logic.u)
    s.connect(s.logic.swash, s.pump.swash_fraction)
    s.connect(s.logic.spool, s.valve.spool)
    _energy_accounts(s)
    _engine_accounts(s)
    for part in ("valve", "port_relief"):
        _quadrature(s, f"{part}_loss", getattr(s, part).symbol("loss_power"),
                    f"integrated loss power of {part}")
    for part in ("anticav_a", "anticav_b"):
        _quadrature(s, f"{part}_loss", getattr(s, part).symbol("q") * getattr(s, part).symbol(
            "dp"), f"integrated loss power of {part}")
    _quadrature(s, "lines_stored", sum(
        line.symbol("p") * (line.symbol("port_a.q") + line.symbol("port_b.q"))
        for line in (s.line_a, s.line_b)), "compression work stored in the motor's lines")
    return s


def four_quadrant_laws(params: SwingParameters | None = None
                       ) -> tuple[FourQuadrantLossLaw, FourQuadrantLossLaw]:
    """(pump, motor) `FourQuadrantLossLaw`s fitted to the thesis's pump and motor laws
    (`fitted_loss_law`)."""
    p = params or SwingParameters()
    return (fitted_loss_law(THESIS_PUMP_LAW, "pump", p).law,
            fitted_loss_law(THESIS_MOTOR_LAW, "motor", p).law)


#: The loss terms of the closed circuit (components with a `loss_power` output).
CLOSED_LOSSES = ("pump", "charge", "motor", "cross_relief", "makeup_a", "makeup_b",
                 "flushing")


def closed_circuit(params: SwingParameters | None = None,
                   cycle: WorkCycle | None = None) -> System:
    """The closed circuit on the thesis's swing. The over-center pump's `port_b` feeds line
    B to the motor's `port_a` for positive swash; line A returns. The charge pump (on the
    engine's shaft, `ChargePump`'s defaults: 20 cm^3/rev, 2.5 MPa) feeds both lines through
    make-up checks; the cross-port reliefs are set at the thesis's 35 MPa; the flushing
    shuttle drains the low line. The PID's output is the signed swash in [-1, 1].

    Energies [J] (states): ``energy.pump_shaft``, ``energy.charge_shaft``, the losses
    ``energy.<part>_loss`` for `CLOSED_LOSSES` and ``energy.damper_loss``, ``energy.load``,
    ``energy.lines_stored`` (compression work in the lines), ``energy.recovered`` (the
    pump's shaft power where negative: energy returned to the engine's shaft),
    ``energy.engine_brake``; ``kinetic_energy``."""
    p = params or SwingParameters()
    cycle = cycle or work_cycle()
    pump_law, motor_law = four_quadrant_laws(p)
    s = System("swing_closed")
    _engine_with_auxiliary(s, p)
    s.add(
        OverCenterPump("pump", displacement=p.pump_displacement, viscosity=p.viscosity,
                       losses=pump_law),
        ChargePump("charge", cracking_pressure=CHARGE_PRESSURE, viscosity=p.viscosity),
        Tank("tank"),
        Hose("line_a", p_start=CHARGE_PRESSURE),
        Hose("line_b", p_start=p.initial_pressure),
        Volume("charge_line", V=1e-4, p_start=CHARGE_PRESSURE),
        CheckValve("makeup_a", transition_width=p.makeup_transition_width),
        CheckValve("makeup_b", transition_width=p.makeup_transition_width),
        CrossPortRelief("cross_relief", cracking_pressure=p.relief_pressure),
        FlushingValve("flushing"),
        FourQuadrantMotor("motor", displacement=p.motor_displacement, viscosity=p.viscosity,
                          losses=motor_law),
    )
    _swing_mechanics(s, p, cycle.load_torque)
    s.connect(s.engine.flange, s.pump.flange, s.charge.flange)
    s.connect(s.pump.port_b, s.line_b.port_a)
    s.connect(s.line_b.port_b, s.motor.port_a, s.makeup_b.port_b, s.cross_relief.port_b,
              s.flushing.port_b)
    s.connect(s.pump.port_a, s.line_a.port_a)
    s.connect(s.line_a.port_b, s.motor.port_b, s.makeup_a.port_b, s.cross_relief.port_a,
              s.flushing.port_a)
    s.connect(s.tank.port, s.charge.port_a, s.flushing.port_t)
    s.connect(s.charge.port_b, s.charge_line.port, s.makeup_a.port_a, s.makeup_b.port_a)
    _controller(s, cycle, y_min=-1.0)
    w_m = s.motor.symbol("flange.w")
    pump_shaft = s.pump.symbol("shaft_power")
    stored = sum(line.symbol("p") * (line.symbol("port_a.q") + line.symbol("port_b.q"))
                 for line in (s.line_a, s.line_b)) + (
        s.charge_line.symbol("p") * s.charge_line.symbol("port.q"))
    _quadrature(s, "pump_shaft", pump_shaft, "integrated pump shaft power")
    _quadrature(s, "charge_shaft", s.charge.symbol("shaft_power"),
                "integrated charge pump shaft power")
    _quadrature(s, "load", s.load.symbol("flange.tau") * w_m, "work against the load")
    for part in CLOSED_LOSSES:
        _quadrature(s, f"{part}_loss", getattr(s, part).symbol("loss_power"),
                    f"integrated loss power of {part}")
    _quadrature(s, "damper_loss", s.damper.symbol("d") * w_m**2, "damper loss")
    _quadrature(s, "lines_stored", stored, "compression work stored in the lines")
    _quadrature(s, "recovered", ca.fmax(-pump_shaft, 0.0),
                "energy returned to the engine's shaft by the motoring pump")
    _engine_accounts(s)
    kinetic = s.variable("kinetic_energy", unit="J", nominal=1e5,
                         description="kinetic energy of the motor shaft and upper structure")
    s.equation(kinetic == 0.5 * s.inertia.symbol("J") * w_m**2)
    return s


def circuit(name: str, cycle: WorkCycle | None = None,
            params: SwingParameters | None = None) -> System:
    """The circuit `name` in `CIRCUITS` over `cycle` (default: the thesis's)."""
    if name == "open":
        return open_circuit(params, cycle)
    if name == "accumulator":
        return open_circuit(params, cycle, accumulator=True)
    if name == "closed":
        return closed_circuit(params, cycle)
    if name == "directional":
        return directional_circuit(params, cycle)
    raise ValueError(f"closed-circuit study: circuit must be one of {CIRCUITS}, got {name!r}")


def applicable(circuit_name: str, cycle_name: str) -> str | None:
    """Why a circuit cannot run a cycle, or None if it can."""
    if cycle_name == "reversing" and circuit_name in ("open", "accumulator"):
        # The pump's swash is in [0, 1] and the motor's inlet is always the pump's line.
        return "not applicable: a one-way pump, and no directional valve to reverse the motor"
    if cycle_name == "one_way" and circuit_name == "directional":
        # On the one-way cycle it is the open circuit with its valve held open.
        return "not run: the one-way cycle needs no directional valve (the open circuit)"
    return None


# ------------------------------------------------------------------------- runs
def initial_state(circuit_name: str, params: SwingParameters | None = None
                  ) -> dict[str, float]:
    """Table 9's initial conditions (motor speed 0.01 rpm, 10 MPa in the pump's line)."""
    p = params or SwingParameters()
    start = initial_conditions(p)
    if circuit_name == "closed":
        return {"line_b.p": start["hose.p"], "inertia.w": start["inertia.w"]}
    return start


def run_case(circuit_name: str, cycle_name: str = "one_way",
             params: SwingParameters | None = None, rtol: float = 1e-7, atol: float = 1e-7,
             duration: float | None = None) -> tuple[dict[str, Any], SimulationResult]:
    """Simulate one circuit over one cycle; return its summary (`summarize`) and
    trajectories. `duration` [s] shortens the run (default: the whole cycle)."""
    reason = applicable(circuit_name, cycle_name)
    if reason:
        raise ValueError(f"closed-circuit study: {circuit_name} circuit, {cycle_name} "
                         f"cycle: {reason}")
    cycle = cycle_of(cycle_name)
    wall = time.perf_counter()
    model = circuit(circuit_name, cycle, params).compile()
    try:
        res = simulate(model, duration or cycle.duration, dt=OUTPUT_STEP,
                       initial=initial_state(circuit_name, params), rtol=rtol, atol=atol)
        completed = True
    except SimulationError as err:
        res, completed = err.result, False
    summary = summarize(circuit_name, cycle_name, res)
    summary.update({"completed": completed, "wall_time_s": time.perf_counter() - wall})
    return summary, res


def energy_terms(circuit_name: str) -> dict[str, tuple[str, ...]]:
    """The energy states of a circuit by role: ``input`` (shaft energies), ``losses``,
    ``stored`` (compression and accumulator energy) and ``load``."""
    if circuit_name == "closed":
        return {"input": ("pump_shaft", "charge_shaft"),
                "losses": tuple(f"{k}_loss" for k in CLOSED_LOSSES) + ("damper_loss",),
                "stored": ("lines_stored",), "load": ("load",)}
    losses = ("pump_loss", "motor_loss", "leakage_loss", "relief_loss", "makeup_loss",
              "damper_loss")
    stored: tuple[str, ...] = ("hose_stored",)
    if circuit_name == "accumulator":
        losses += ("valves_loss",)
        stored += ("return_line_stored", "accumulator_stored")
    if circuit_name == "directional":
        losses += ("valve_loss", "port_relief_loss", "anticav_a_loss", "anticav_b_loss")
        stored += ("lines_stored",)
    return {"input": ("pump_shaft",), "losses": losses, "stored": stored, "load": ("load",)}


def summarize(circuit_name: str, cycle_name: str, res: SimulationResult) -> dict[str, Any]:
    """The study's figures of one run.

    - ``E_in_J``: energy at the pump shaft(s) (net: the energy returned while braking is
      subtracted); ``E_recovered_J``: energy returned to the engine's shaft (closed) or
      returned by the accumulator to the motor's inlet (accumulator); 0 for the open one.
    - ``E_engine_J``: the engine's brake energy; ``fuel_mass_kg``, ``fuel_energy_J``
      (lower heating value) from its BSFC map.
    - ``peak_pressure_Pa``: highest line pressure; ``rms_error_rpm``: RMS of desired minus
      measured motor speed.
    - ``energy_balance_residual_J``: E_in - work on the load - losses - change of stored
      energy (compression, accumulator, kinetic energy of the swing), each a quadrature of
      the same DAE; ``engine_balance_residual_J``: engine brake energy - E_in - change of the
      auxiliary load's work - change of the crankshaft's kinetic energy.
    """
    final = {k[len("energy."):]: res.final(k) for k in res.names if k.startswith("energy.")}
    terms = energy_terms(circuit_name)
    e_in = sum(final[k] for k in terms["input"])
    losses = sum(final[k] for k in terms["losses"])
    stored = sum(final[k] for k in terms["stored"])
    kinetic = res.final("kinetic_energy") - res["kinetic_energy"][0]
    residual = e_in - final["load"] - losses - stored - kinetic
    J_engine = res.parameters["engine.J"]
    w_e = res["engine.w"]
    engine_kinetic = 0.5 * J_engine * (w_e[-1] ** 2 - w_e[0] ** 2)
    engine_residual = final["engine_brake"] - e_in - final["auxiliary"] - engine_kinetic
    if circuit_name == "closed":
        pressures = np.maximum(res["line_a.p"], res["line_b.p"])
        shaft = res["pump.shaft_power"] + res["charge.shaft_power"]
    elif circuit_name == "directional":
        pressures = np.maximum.reduce([res["hose.p"], res["line_a.p"], res["line_b.p"]])
        shaft = res["pump.shaft_power"]
    else:
        pressures = res["hose.p"]
        shaft = res["pump.shaft_power"]
    error = (res["desired.y"] - res["motor_speed.w"]) / RPM
    summary: dict[str, Any] = {
        "circuit": circuit_name, "cycle": cycle_name, "duration_s": float(res.t[-1]),
        "E_in_J": e_in, "E_recovered_J": final.get("recovered", 0.0),
        "E_engine_J": final["engine_brake"], "E_load_J": final["load"],
        "losses_J": losses, "stored_J": stored + kinetic,
        "energy_balance_residual_J": residual,
        "engine_balance_residual_J": engine_residual,
        "fuel_mass_kg": res.final("engine.m_fuel"),
        "fuel_energy_J": res.final("engine.fuel_energy"),
        "peak_pressure_Pa": float(np.max(pressures)),
        "rms_error_rpm": float(np.sqrt(np.mean(error**2))),
        "min_pump_shaft_power_W": float(np.min(shaft)),
        "engine_speed_range_rpm": [float(w_e.min() / RPM), float(w_e.max() / RPM)],
        "motor_speed_range_rpm": [float(res["motor_speed.w"].min() / RPM),
                                  float(res["motor_speed.w"].max() / RPM)],
    }
    if circuit_name == "accumulator":
        summary["E_accumulator_charged_J"] = final["accumulator_charged"]
        summary["peak_accumulator_pressure_Pa"] = float(np.max(res["accumulator.p"]))
    return summary


# ------------------------------------------------------------------------- the study
#: The open circuit each cycle's cases are compared with: the thesis's on the one-way cycle,
#: the open circuit with its 4/3 valve on the reversing one.
OPEN_REFERENCE = {"one_way": "open", "reversing": "directional"}

#: The columns of the table: (key, header, factor to the unit of the header).
TABLE_COLUMNS = (
    ("E_in_J", "E_in [kJ]", 1e-3), ("E_recovered_J", "recovered [kJ]", 1e-3),
    ("fuel_mass_kg", "fuel [g]", 1e3), ("fuel_energy_J", "fuel energy [MJ]", 1e-6),
    ("peak_pressure_Pa", "peak p [MPa]", 1e-6), ("rms_error_rpm", "RMS error [rpm]", 1.0),
    ("energy_balance_residual_J", "balance residual [J]", 1.0),
)


def run_all(out_dir: Path | None = None, figures: bool = True,
            results: dict[str, SimulationResult] | None = None) -> dict[str, Any]:
    """Every circuit on every cycle it can run (the others with their reason), with the
    differences against the open circuit on the same cycle (`OPEN_REFERENCE`); writes
    ``closed_circuit.csv``, ``closed_circuit.md``, ``summary.json`` and the figures when
    `out_dir` is given. `results`, when given, receives the trajectories by case key
    (``closed_reversing``)."""
    # A circuit 'not run' on a cycle is left out of the table (the directional valve on the
    # one-way cycle would be the open circuit again).
    runs = [(c, k) for k in CYCLES for c in CIRCUITS
            if not (applicable(c, k) or "").startswith("not run")]
    progress = Progress(sum(applicable(c, k) is None for c, k in runs),
                        "closed-circuit: swing cases", unit="case")
    report: dict[str, Any] = {"cases": {}, "not_applicable": {}}
    results = {} if results is None else results
    for c, k in runs:
        reason = applicable(c, k)
        if reason:
            report["not_applicable"][f"{c}_{k}"] = reason
            continue
        summary, results[f"{c}_{k}"] = run_case(c, k)
        report["cases"][f"{c}_{k}"] = summary
        progress.update()
    progress.close()
    # Each case against the open circuit on the same cycle: the thesis's on the one-way
    # cycle, with its 4/3 valve (the only open circuit that reverses) on the reversing one.
    for summary in report["cases"].values():
        reference = report["cases"][f"{OPEN_REFERENCE[summary['cycle']]}_{summary['cycle']}"]
        summary["fuel_saved_vs_open_kg"] = reference["fuel_mass_kg"] - summary["fuel_mass_kg"]
        summary["E_in_saved_vs_open_J"] = reference["E_in_J"] - summary["E_in_J"]
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "summary.json").write_text(json.dumps(report, indent=2))
        write_csv(report, out_dir / "closed_circuit.csv")
        (out_dir / "closed_circuit.md").write_text(markdown_table(report) + "\n")
        if figures:
            plot(results, out_dir)
    return report


def write_csv(report: dict[str, Any], path: Path) -> None:
    """The table in SI units, one row a case."""
    keys = ["circuit", "cycle", "E_in_J", "E_recovered_J", "E_engine_J", "fuel_mass_kg",
            "fuel_energy_J", "peak_pressure_Pa", "rms_error_rpm", "energy_balance_residual_J",
            "fuel_saved_vs_open_kg", "E_in_saved_vs_open_J"]
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(keys)
        for summary in report["cases"].values():
            writer.writerow([summary[k] for k in keys])
        for key, reason in report["not_applicable"].items():
            circuit_name, cycle_name = key.split("_", 1)
            writer.writerow([circuit_name, cycle_name] + [""] * (len(keys) - 3) + [reason])


def markdown_table(report: dict[str, Any]) -> str:
    """The table as Markdown (the README's "Beyond the thesis" table)."""
    head = ["circuit", "cycle"] + [h for _, h, _ in TABLE_COLUMNS] + ["fuel saved vs open [g]"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for summary in report["cases"].values():
        cells = [summary["circuit"], summary["cycle"].replace("_", "-")]
        for key, _, factor in TABLE_COLUMNS:
            value = summary[key] * factor
            cells.append(f"{value:.2e}" if key == "energy_balance_residual_J"
                         else f"{value:.1f}" if abs(value) >= 10 else f"{value:.2f}")
        cells.append(f"{summary['fuel_saved_vs_open_kg'] * 1e3:.1f}")
        lines.append("| " + " | ".join(cells) + " |")
    for key, reason in report["not_applicable"].items():
        circuit_name, cycle_name = key.split("_", 1)
        lines.append(f"| {circuit_name} | {cycle_name} | {reason} |"
                     + " |" * (len(head) - 3))
    return "\n".join(lines)


def plot(results: dict[str, SimulationResult], out_dir: Path) -> None:
    """Speed tracking, line pressure, pump shaft power (negative while the closed circuit's
    pump returns braking energy) and cumulative fuel, one figure per cycle."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    for cycle_name in CYCLES:
        runs = {k.split("_", 1)[0]: r for k, r in results.items()
                if k.split("_", 1)[1] == cycle_name}
        if not runs:
            continue
        fig, axes = plt.subplots(4, 1, sharex=True, figsize=(8, 10))
        first = next(iter(runs.values()))
        axes[0].plot(first.t, first["desired.y"] / RPM, "k--", label="desired")
        for name, res in runs.items():
            axes[0].plot(res.t, res["motor_speed.w"] / RPM, label=name)
            pressure = (np.maximum(res["line_a.p"], res["line_b.p"]) if name == "closed"
                        else res["hose.p"])
            axes[1].plot(res.t, pressure / 1e6, label=name)
            shaft = res["pump.shaft_power"] + (res["charge.shaft_power"] if name == "closed"
                                               else 0.0)
            axes[2].plot(res.t, shaft / 1e3, label=name)
            axes[3].plot(res.t, res["engine.m_fuel"] * 1e3, label=name)
        axes[2].axhline(0.0, color="k", lw=0.5)
        for ax, label in zip(axes, ("motor speed [rpm]", "high line pressure [MPa]",
                                    "pump shaft power [kW]", "cumulative fuel [g]")):
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
            ax.legend(loc="best", fontsize=8)
        axes[-1].set_xlabel("time [s]")
        fig.suptitle(f"Swing work cycle ({cycle_name.replace('_', '-')}), diesel-driven: "
                     f"the {', '.join(runs)} circuits")
        fig.tight_layout()
        fig.savefig(out_dir / f"closed_circuit_{cycle_name}.png", dpi=110)
        plt.close(fig)


# ------------------------------------------------------------------------- CLI hooks
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=Path("out/closed_circuit"),
                        help="folder for the table (CSV, Markdown), summary.json and figures")
    parser.add_argument("--quiet", action="store_true", help="no progress output")


def run(args: argparse.Namespace) -> int:
    with progress_settings(quiet=args.quiet):
        report = run_all(args.out)
    print(markdown_table(report))
    print(f"wrote {args.out}")
    return 0 if all(s["completed"] for s in report["cases"].values()) else 1
