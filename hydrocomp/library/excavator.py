"""The swing drive of a Caterpillar 320D excavator (Coombs 2012), assembled from library
components only: a template to copy for other hydrostatic drives.

    prime mover (2000 rpm) -> variable pump -> hose (+ leakage, relief valve, make-up check
    valve from the tank) -> motor
    -> motor-shaft inertia J_eq (upper structure reflected through the 166:1 swing gear)
    -> load torque; a gear 166:1 and an angle sensor give the swing angle.

`swing_plant` is the circuit without a controller (inputs: pump and motor swash fractions,
load torque), for linearization and FMU export. `swing_circuit` closes the loop with a PID
on motor speed or swing angle, feeds the work cycle from `work_cycle()`, schedules the
variable motor's displacement from an optimal look-up table, and integrates the energies
(eqs 2.19-2.21) as states of the same DAE.

Reconstructions (see MODEL.md and the README): the work cycle, the PID's form and gains, the
leakage coefficient, and the efficiency law's swash exponents are parameters or data here.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import casadi as ca
import numpy as np

from ..component import Component, Parameter, System, TimeTable, der
from ..components.control import PID, FirstOrder
from ..components.efficiency import THESIS_MOTOR_LAW, THESIS_PUMP_LAW, EfficiencyLaw
from ..components.lines import CheckValve, Hose, LaminarLeakage, ReliefValve, Tank
from ..components.machines import (
    THESIS_DISPLACEMENT,
    FixedDisplacementMotor,
    VariableDisplacementMotor,
    VariableDisplacementPump,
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
from ..components.sources import SpeedSource, TableSource, TorqueSource
from ..design.lookup import DisplacementTable

RPM = math.pi / 30.0

@dataclass(frozen=True)
class WorkCycle:
    """Desired motor speed [rad/s], desired swing angle [rad] and load torque [N m] as time
    tables (see the header of ``data/cat320d_work_cycle.csv``)."""

    speed: TimeTable
    angle: TimeTable
    load_torque: TimeTable
    duration: float

    def restricted_speed(self, low_rpm: float, high_rpm: float) -> WorkCycle:
        """The same cycle with the desired speed clipped to [low, high] rpm (the robust
        velocity controller's 600-1400 rpm range)."""
        values = np.clip(self.speed.values, low_rpm * RPM, high_rpm * RPM)
        return WorkCycle(TimeTable(self.speed.times, values, "linear"), self.angle,
                         self.load_torque, self.duration)


def work_cycle(path: str | Path | None = None) -> WorkCycle:
    """Read a work-cycle CSV (default: the reconstructed 160 s Caterpillar 320D cycle)."""
    if path is None:
        text = resources.files("hydrocomp.library").joinpath(
            "data/cat320d_work_cycle.csv").read_text()
    else:
        text = Path(path).read_text()
    rows = [r for r in csv.reader(line for line in text.splitlines()
                                  if line.strip() and not line.startswith("#"))]
    header, data = rows[0], np.array(rows[1:], dtype=float)
    col = {name: k for k, name in enumerate(header)}
    t = data[:, col["time"]]
    return WorkCycle(
        speed=TimeTable(t, data[:, col["motor_speed_rpm"]] * RPM, "linear"),
        angle=TimeTable(t, np.radians(data[:, col["swing_angle_deg"]]), "hold"),
        load_torque=TimeTable(t, data[:, col["load_torque_Nm"]], "hold"),
        duration=float(t[-1]),
    )


class MotorDisplacementSchedule(Component):
    """Sets the variable motor's swash fraction from an optimal look-up table, indexed by the
    speed ratio w_m/w_p and the measured load torque, with the thesis's pressure override.

    The load torque (measured between the motor shaft and the load) feeds the table rather
    than the motor's own torque: the table holds steady optima, where the two are equal, and
    the motor torque depends on the swash fraction being set (an algebraic loop).

    Equations::

        optimum = table(w / w_pump, torque)        (arguments clamped to the grid)
        override = (override_angle / max_swash_angle) * (1 + tanh((p - p_override)/width))/2
        y = clamp(optimum + override, min_fraction, 1)

    # Parameters
    - `pump_speed` [rad/s], `max_swash_angle` [rad], `override_pressure` [Pa] (31.5 MPa),
      `override_angle` [rad] (6.5 deg velocity / 3.4 deg position control in the thesis),
      `override_width` [Pa], `min_fraction` [1].

    # Ports
    - inputs `speed` [rad/s], `torque` [N m], `pressure` [Pa]; output `y` [1].
    """

    pump_speed = Parameter(2000 * RPM, "rad/s", "pump speed", min=0.0, min_inclusive=False)
    max_swash_angle = Parameter(math.radians(17.0), "rad", "motor swash angle at x = 1",
                                min=0.0, min_inclusive=False)
    override_pressure = Parameter(31.5e6, "Pa", "pressure at which the swash angle is raised",
                                  min=0.0)
    override_angle = Parameter(math.radians(6.5), "rad", "swash angle added at high pressure",
                               min=0.0)
    override_width = Parameter(0.5e6, "Pa", "pressure width of the smooth override",
                               min=0.0, min_inclusive=False)
    min_fraction = Parameter(0.05, "1", "smallest swash fraction commanded", min=0.0, max=1.0)

    def __init__(self, name: str | None = None, *, table: DisplacementTable,
                 **parameters: float) -> None:
        self.table = table
        super().__init__(name, **parameters)

    def build(self) -> None:
        w = self.input("speed", unit="rad/s", nominal=100.0)
        torque = self.input("torque", unit="N.m", nominal=100.0)
        p = self.input("pressure", unit="Pa", nominal=1e7)
        optimum = self.table.expression(w / self.pump_speed, torque)
        override = (self.override_angle / self.max_swash_angle) * 0.5 * (
            1 + ca.tanh((p - self.override_pressure) / self.override_width))
        self.output("y", ca.fmin(ca.fmax(optimum + override, self.min_fraction), 1.0),
                    description="motor swash fraction")


@dataclass(frozen=True)
class SwingParameters:
    """Caterpillar 320D swing circuit (thesis appendix, Table 9; MODEL.md section 4)."""

    pump_speed: float = 2000 * RPM  # rad/s (Table 9; the appendix's 1800 rpm is not used)
    pump_displacement: float = THESIS_DISPLACEMENT  # m^3/rad
    motor_displacement: float = THESIS_DISPLACEMENT  # m^3/rad
    inertia: float = 7.2579  # kg m^2 at the motor shaft
    damping: float = 1.2266e-16  # N m s/rad
    gear_ratio: float = 166.0
    relief_pressure: float = 35e6  # Pa
    viscosity: float = 0.018  # Pa s, 10W oil at 60 C
    initial_pressure: float = 10e6  # Pa (Table 9)
    initial_motor_speed: float = 0.01 * RPM  # rad/s (Table 9)
    pump_law: EfficiencyLaw = THESIS_PUMP_LAW
    motor_law: EfficiencyLaw = THESIS_MOTOR_LAW


@dataclass(frozen=True)
class ControllerSettings:
    """PID settings in SI units: velocity control acts on motor speed [rad/s], position
    control on swing angle [rad]; the output is the pump swash fraction in [0, 1]."""

    k: float
    Ti: float
    Td: float
    Nd: float = 10.0
    Tt: float = 1.0


#: Gains used here (retuned for this plant; the thesis's Table 8 gains have no stated units
#: and do not transfer, see the README).
DEFAULT_GAINS = {
    "velocity": ControllerSettings(k=0.02, Ti=0.5, Td=0.0, Tt=0.5),
    "position": ControllerSettings(k=0.1, Ti=40.0, Td=0.0, Tt=10.0),
}

#: Pressure override of the variable motor's swash angle (thesis, chapter 5).
OVERRIDE_ANGLE = {"velocity": math.radians(6.5), "position": math.radians(3.4)}


def swing_plant(motor: str = "fixed", params: SwingParameters | None = None,
                name: str = "swing_plant") -> System:
    """The open-loop swing circuit. Inputs: ``pump.swash_fraction``, ``load.torque_input``
    and, for the variable motor, ``motor.swash_fraction``."""
    return _assemble(motor, params or SwingParameters(), name, load_table=None)


def _assemble(motor: str, p: SwingParameters, name: str,
              load_table: TimeTable | None) -> System:
    if motor not in ("fixed", "variable"):
        raise ValueError(f"motor must be 'fixed' or 'variable', got {motor!r}")
    s = System(name)
    s.add(
        SpeedSource("prime_mover", speed=p.pump_speed),
        VariableDisplacementPump("pump", displacement=p.pump_displacement,
                                 viscosity=p.viscosity, efficiency=p.pump_law),
        Hose("hose", p_start=p.initial_pressure),
        LaminarLeakage("leakage"),
        ReliefValve("relief", cracking_pressure=p.relief_pressure),
        CheckValve("makeup"),
        (FixedDisplacementMotor if motor == "fixed" else VariableDisplacementMotor)(
            "motor", displacement=p.motor_displacement, viscosity=p.viscosity,
            efficiency=p.motor_law),
        Inertia("inertia", J=p.inertia, w_start=p.initial_motor_speed),
        Damper("damper", d=p.damping),
        Fixed("ground"),
        TorqueSensor("load_sensor"),
        TorqueSensor("motor_torque"),
        TorqueSource("load", table=load_table) if load_table is not None
        else TorqueSource("load", use_input=True),
        IdealGear("swing_gear", ratio=p.gear_ratio),
        AngleSensor("swing_angle"),
        SpeedSensor("motor_speed"),
        Tank("tank"),
    )
    s.connect(s.prime_mover.flange, s.pump.flange)
    s.connect(s.tank.port, s.pump.port_a, s.motor.port_b, s.leakage.port_b, s.relief.port_b,
              s.makeup.port_a)
    s.connect(s.pump.port_b, s.hose.port_a, s.leakage.port_a, s.relief.port_a,
              s.motor.port_a, s.makeup.port_b)
    s.connect(s.motor.flange, s.motor_torque.flange_a, s.motor_speed.flange)
    s.connect(s.motor_torque.flange_b, s.inertia.flange_a)
    s.connect(s.inertia.flange_b, s.damper.flange_a, s.swing_gear.flange_a,
              s.load_sensor.flange_a)
    s.connect(s.damper.flange_b, s.ground.flange)
    s.connect(s.load_sensor.flange_b, s.load.flange)
    s.connect(s.swing_gear.flange_b, s.swing_angle.flange)
    return s


@dataclass
class SwingCase:
    """One closed-loop case of the study."""

    control: str = "velocity"  # 'velocity' | 'position'
    motor: str = "fixed"  # 'fixed' | 'variable'
    gains: ControllerSettings | None = None
    #: The optimal look-up table of the variable motor: the thesis's Table 3 by default, or
    #: one computed by `hydrocomp.optimize` (see `computed_table`).
    table: DisplacementTable = field(default_factory=DisplacementTable.thesis)
    params: SwingParameters = field(default_factory=SwingParameters)
    cycle: WorkCycle | None = None
    #: Torque that indexes the displacement table: "load" (measured load torque, the table's
    #: steady-state meaning) or "motor" (the motor's own torque through a 0.2 s filter, which
    #: includes the torque that accelerates the inertia).
    schedule_torque: str = "load"


def swing_circuit(case: SwingCase, controller: Component | None = None) -> System:
    """The closed-loop swing drive over the work cycle, with energy quadratures.

    `controller` replaces the PID: any component named ``"controller"`` with RealInputs
    ``setpoint`` and ``measurement`` and a RealOutput ``y`` (the pump swash fraction), for
    instance a `StateSpaceController` from an H-infinity design.

    Energies [J] (states): ``energy.pump_shaft`` (E_in), ``energy.motor_shaft`` (E_out,
    eq 2.20), ``energy.load`` (work against the load), losses ``energy.pump_loss``,
    ``energy.motor_loss``, ``energy.leakage_loss``, ``energy.relief_loss``,
    ``energy.damper_loss``, and ``energy.hose_stored`` (compression work stored in the oil).
    ``kinetic_energy`` [J] and ``cumulative_efficiency`` = E_out/E_in (eq 2.21) are
    variables too.
    """
    if case.control not in ("velocity", "position"):
        raise ValueError(f"control must be 'velocity' or 'position', got {case.control!r}")
    cycle = case.cycle or work_cycle()
    p = case.params
    s = _assemble(case.motor, p, f"swing_{case.control}_{case.motor}", cycle.load_torque)
    if controller is None:
        gains = case.gains or DEFAULT_GAINS[case.control]
        controller = PID("controller", k=gains.k, Ti=gains.Ti, Td=gains.Td, Nd=gains.Nd,
                         Tt=gains.Tt, y_min=0.0, y_max=1.0,
                         error_nominal=10.0 if case.control == "velocity" else 1.0)
    if controller.name != "controller":
        raise ValueError(f"swing_circuit: the controller must be named 'controller', got "
                         f"{controller.name!r}")
    s.add(controller)
    if case.control == "velocity":
        s.add(TableSource("desired", table=cycle.speed, unit="rad/s"))
        s.connect(s.motor_speed.w, s.controller.measurement)
    else:
        s.add(TableSource("desired", table=cycle.angle, unit="rad"))
        s.connect(s.swing_angle.angle, s.controller.measurement)
    s.connect(s.desired.y, s.controller.setpoint)
    s.connect(s.controller.y, s.pump.swash_fraction)
    if case.motor == "variable":
        s.add(MotorDisplacementSchedule("schedule", table=case.table,
                                        pump_speed=p.pump_speed,
                                        override_angle=OVERRIDE_ANGLE[case.control]))
        s.connect(s.motor_speed.w, s.schedule.speed)
        if case.schedule_torque == "load":
            s.connect(s.load_sensor.torque, s.schedule.torque)
        elif case.schedule_torque == "motor":
            s.add(FirstOrder("torque_filter", T=0.2, nominal=100.0))
            s.connect(s.motor_torque.torque, s.torque_filter.u)
            s.connect(s.torque_filter.y, s.schedule.torque)
        else:
            raise ValueError(f"schedule_torque must be 'load' or 'motor', got "
                             f"{case.schedule_torque!r}")
        s.connect(s.schedule.y, s.motor.swash_fraction)
        s.add(_PressureTap("pressure_tap"))
        s.connect(s.pressure_tap.port, s.hose.port_b)
        s.connect(s.pressure_tap.p, s.schedule.pressure)
    _energy_accounts(s)
    return s


class _PressureTap(Component):
    """Pressure measured at a port (no flow)."""

    def build(self) -> None:
        from ..ports import HydraulicPort

        self.port = HydraulicPort()
        self.equation(self.port.q == 0)
        self.output("p", self.port.p, unit="Pa", nominal=1e7)


ENERGY_TERMS = ("pump_shaft", "motor_shaft", "load", "pump_loss", "motor_loss",
                "leakage_loss", "relief_loss", "makeup_loss", "damper_loss", "hose_stored")


def _energy_accounts(s: System) -> None:
    """Energies as quadratures of the same DAE (not post-processing of samples)."""
    w_m = s.motor.symbol("flange.w")
    hose_p = s.hose.symbol("port_a.p")
    powers = {
        "pump_shaft": s.pump.symbol("shaft_power"),
        "motor_shaft": s.motor.symbol("shaft_power"),
        "load": s.load.symbol("flange.tau") * w_m,
        "pump_loss": s.pump.symbol("loss_power"),
        "motor_loss": s.motor.symbol("loss_power"),
        "leakage_loss": s.leakage.symbol("q") * s.leakage.symbol("dp"),
        "relief_loss": s.relief.symbol("q") * s.relief.symbol("dp"),
        "makeup_loss": s.makeup.symbol("q") * s.makeup.symbol("dp"),
        "damper_loss": s.damper.symbol("d") * w_m**2,
        "hose_stored": hose_p * (s.hose.symbol("port_a.q") + s.hose.symbol("port_b.q")),
    }
    energies = {}
    for term, power in powers.items():
        e = s.variable(f"energy.{term}", start=0.0, unit="J", nominal=1e5,
                       description=f"integrated {term.replace('_', ' ')} power")
        s.equation(der(e) == power, label=f"energy.{term}")
        energies[term] = e
    kinetic = s.variable("kinetic_energy", unit="J", nominal=1e5,
                         description="kinetic energy of the motor shaft and upper structure")
    s.equation(kinetic == 0.5 * s.inertia.symbol("J") * w_m**2)
    efficiency = s.variable("cumulative_efficiency", unit="1",
                            description="E_out / E_in since the start (eq 2.21)")
    s.equation(efficiency == energies["motor_shaft"] / ca.fmax(energies["pump_shaft"], 1.0))


def computed_table(params: SwingParameters | None = None, *, line_leakage: bool = True,
                   regularized: bool = False,
                   speed_ratios: tuple[float, ...] | None = None,
                   torques: tuple[float, ...] | None = None) -> DisplacementTable:
    """The optimal-displacement table of this circuit by the NLP of `hydrocomp.optimize`, on
    the Table 3 grid unless `speed_ratios` [1] and `torques` [N m] are given. With
    `line_leakage` the steady state includes the circuit's laminar leakage K P, which the
    thesis's Table 3 leaves out. With `regularized` the machines' losses are evaluated as the
    simulated machines evaluate them (`DEFAULT_REGULARIZATION`) instead of by the raw law,
    which differs where loss fractions exceed one half (low load)."""
    from ..components.efficiency import DEFAULT_REGULARIZATION
    from ..components.lines import LaminarLeakage
    from ..design.displacement import DisplacementOptimizer
    from ..design.lookup import TABLE_3_SPEED_RATIOS, TABLE_3_TORQUES
    from ..design.transmission import SteadyTransmission

    p = params or SwingParameters()
    leakage = LaminarLeakage("leakage").parameter_value("K") if line_leakage else 0.0
    options = {"regularization": DEFAULT_REGULARIZATION} if regularized else {}
    transmission = SteadyTransmission(p.pump_law, p.motor_law, leakage_coefficient=leakage,
                                      **options)
    optimizer = DisplacementOptimizer(transmission)
    return optimizer.table(speed_ratios or TABLE_3_SPEED_RATIOS, torques or TABLE_3_TORQUES,
                           viscosity=p.viscosity, pump_speed=p.pump_speed)


def initial_conditions(params: SwingParameters | None = None) -> dict[str, float]:
    """Table 9: motor speed 0.01 rpm, hose pressure 10 MPa, swing angle 0."""
    p = params or SwingParameters()
    return {"hose.p": p.initial_pressure, "inertia.w": p.initial_motor_speed}
