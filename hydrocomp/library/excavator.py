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
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path

import casadi as ca
import numpy as np

from ..component import Component, Parameter, System, TimeTable, der
from ..components.control import PID, FirstOrder
from ..components.efficiency import (
    DEFAULT_REGULARIZATION,
    THESIS_MOTOR_LAW,
    THESIS_PUMP_LAW,
    EfficiencyLaw,
    Regularization,
)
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
from ..components.sources import Integrator, SpeedSource, TableSource, TorqueSource
from ..design.lookup import DisplacementTable

RPM = math.pi / 30.0

@dataclass(frozen=True)
class WorkCycle:
    """Desired motor speed [rad/s], desired swing angle [rad] and load torque [N m] as time
    tables (see the header of ``data/cat320d_work_cycle.csv``).

    `angle` is None when the desired swing angle is the integral of the desired speed
    through the swing gear (a moving target; `target_angle` evaluates it and the circuit
    integrates it as a state), or a time table of held targets (the "held_targets" cycle).
    """

    speed: TimeTable
    angle: TimeTable | None
    load_torque: TimeTable
    duration: float

    def target_angle(self, t: np.ndarray | float, gear_ratio: float = 166.0) -> np.ndarray:
        """Desired swing angle [rad] at `t` [s]: the table's, or the exact integral of the
        piecewise-linear desired speed divided by `gear_ratio` [1]."""
        if self.angle is not None:
            return self.angle(t)
        t = np.asarray(t, dtype=float)
        times, values = self.speed.times, self.speed.values
        # Cumulative trapezoids are exact at the rows; inside a row the speed is linear.
        at_rows = np.concatenate([[0.0], np.cumsum(np.diff(times) * (values[1:] + values[:-1])
                                                   / 2)])
        tc = np.clip(t, times[0], times[-1])
        k = np.clip(np.searchsorted(times, tc, side="right") - 1, 0, times.size - 1)
        h = tc - times[k]
        within = h * self.speed(times[k]) + 0.5 * h**2 * self.speed.slope(times[k])
        beyond = np.maximum(t - times[-1], 0.0) * values[-1]
        return (at_rows[k] + within + beyond) / gear_ratio

    def restricted_speed(self, low_rpm: float, high_rpm: float) -> WorkCycle:
        """The same cycle with the desired speed clipped to [low, high] rpm."""
        values = np.clip(self.speed.values, low_rpm * RPM, high_rpm * RPM)
        return replace(self, speed=TimeTable(self.speed.times, values, "linear"))

    def rescaled_speed(self, low_rpm: float, high_rpm: float) -> WorkCycle:
        """The same cycle built on another speed range: the desired speed mapped affinely so
        that its slow phases run at `low_rpm` and its fast phases at `high_rpm` (same phases,
        durations, ramp times and load torques), for the robust velocity controller's
        600-1400 rpm range."""
        v = self.speed.values
        slow, fast = float(v.min()), float(v.max())
        if not fast > slow:
            raise ValueError(f"WorkCycle.rescaled_speed: the desired speed is constant "
                             f"({slow / RPM:.1f} rpm), there is no range to rescale")
        if not 0 <= low_rpm < high_rpm:
            raise ValueError(f"WorkCycle.rescaled_speed: need 0 <= low_rpm < high_rpm, got "
                             f"{low_rpm!r}, {high_rpm!r}")
        mapped = low_rpm * RPM + (v - slow) * (high_rpm - low_rpm) * RPM / (fast - slow)
        return replace(self, speed=TimeTable(self.speed.times, mapped, "linear"))


#: The work cycles shipped as data: the default (evidence-based reconstruction, see its
#: header) and the first reconstruction with held swing-angle targets, kept for comparison.
WORK_CYCLES = {"default": "cat320d_work_cycle.csv",
               "held_targets": "cat320d_work_cycle_held_targets.csv"}


def work_cycle(source: str | Path | None = None) -> WorkCycle:
    """Read a work cycle: a name in `WORK_CYCLES` (default: ``"default"``, the 160 s
    Caterpillar 320D cycle reconstructed from the thesis's text) or the path of a CSV with
    columns ``time``, ``motor_speed_rpm`` (linear), ``load_torque_Nm`` (held) and optionally
    ``swing_angle_deg`` (held targets; without it the target is the integral of the speed)."""
    name = "default" if source is None else source
    if isinstance(name, str) and name in WORK_CYCLES:
        text = resources.files("hydrocomp.library").joinpath(
            f"data/{WORK_CYCLES[name]}").read_text()
        label = name
    else:
        path = Path(source)  # type: ignore[arg-type]
        if not path.exists():
            raise FileNotFoundError(f"work_cycle: {source!r} is neither a named cycle "
                                    f"({', '.join(WORK_CYCLES)}) nor an existing file")
        text, label = path.read_text(), str(path)
    rows = [r for r in csv.reader(line for line in text.splitlines()
                                  if line.strip() and not line.startswith("#"))]
    header, data = rows[0], np.array(rows[1:], dtype=float)
    col = {name: k for k, name in enumerate(header)}
    missing = {"time", "motor_speed_rpm", "load_torque_Nm"} - col.keys()
    if missing:
        raise ValueError(f"work_cycle {label}: missing column(s) {sorted(missing)}")
    t = data[:, col["time"]]
    angle = (TimeTable(t, np.radians(data[:, col["swing_angle_deg"]]), "hold")
             if "swing_angle_deg" in col else None)
    return WorkCycle(
        speed=TimeTable(t, data[:, col["motor_speed_rpm"]] * RPM, "linear"),
        angle=angle,
        load_torque=TimeTable(t, data[:, col["load_torque_Nm"]], "hold"),
        duration=float(t[-1]),
    )


#: The position tasks: the point-to-point task shipped as data (the default of the position
#: cases, see its header) and the moving target, the integral of the velocity cycle's desired
#: speed through the gear (`work_cycle()`), the previous default, kept for comparison.
POSITION_TASKS = {"point_to_point": "cat320d_position_task.csv", "moving_target": None}


@dataclass(frozen=True)
class PositionTask:
    """A point-to-point position task: dwells at predefined swing angles and constant-speed
    moves between them (see the header of ``data/cat320d_position_task.csv``, which gives the
    defaults and the passage behind each).

    The phases alternate ``dwell 0, move 1, dwell 1, ..., move n, dwell n``: the swing stands
    at `start_angle` for ``dwells[0]``, moves to ``targets[0]`` at ``move_speeds_rpm[0]``,
    stands there for ``dwells[1]``, and so on; the last dwell is the hold to the end of the
    run. Each field is a parameter a study can vary (``dataclasses.replace``).

    Attributes:
        targets: swing angle [rad] of each predefined location, in the order visited.
        move_speeds_rpm: speed of the desired angle during each move, at the motor shaft
            [rpm] (the swing turns at this over the gear ratio).
        dwells: length of each dwell [s], one more than the moves.
        move_loads: load torque at the motor shaft during each move [N m].
        dwell_loads: load torque at the motor shaft during each dwell [N m].
        start_angle: swing angle at t = 0 [rad]: "Motor Position 0 rad" (Table 9).
        names: phase names, dwells and moves in time order (labels only).
    """

    targets: tuple[float, ...]
    move_speeds_rpm: tuple[float, ...]
    dwells: tuple[float, ...]
    move_loads: tuple[float, ...]
    dwell_loads: tuple[float, ...]
    start_angle: float = 0.0
    names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        n = len(self.targets)
        if n == 0:
            raise ValueError("PositionTask: targets is empty, a task needs at least one move")
        for name, expected in (("move_speeds_rpm", n), ("move_loads", n), ("dwells", n + 1),
                               ("dwell_loads", n + 1)):
            got = len(getattr(self, name))
            if got != expected:
                raise ValueError(f"PositionTask: {name} has {got} values, expected {expected} "
                                 f"for {n} move(s)")
        for k, v in enumerate(self.move_speeds_rpm):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"PositionTask: move_speeds_rpm[{k}] = {v!r} rpm must be "
                                 f"positive")
        for k, v in enumerate(self.dwells):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"PositionTask: dwells[{k}] = {v!r} s must be >= 0")
        for name in ("targets", "move_loads", "dwell_loads"):
            for k, v in enumerate(getattr(self, name)):
                if not math.isfinite(v):
                    raise ValueError(f"PositionTask: {name}[{k}] = {v!r} must be finite")
        if self.names and len(self.names) != 2 * n + 1:
            raise ValueError(f"PositionTask: names has {len(self.names)} entries, expected "
                             f"{2 * n + 1} (dwells and moves in time order)")

    def phases(self, gear_ratio: float = 166.0) -> list[tuple[str, float, float, float,
                                                            float, float]]:
        """The phases in time order: (name, start [s], end [s], angle at the start [rad],
        angle at the end [rad], load torque [N m]). A move lasts its angular distance times
        `gear_ratio` [1] over its speed."""
        names = self.names or tuple(
            f"dwell {k // 2}" if k % 2 == 0 else f"move {k // 2 + 1}"
            for k in range(2 * len(self.targets) + 1))
        out, t, angle = [], 0.0, self.start_angle
        for k in range(2 * len(self.targets) + 1):
            if k % 2 == 0:
                dwell = self.dwells[k // 2]
                out.append((names[k], t, t + dwell, angle, angle, self.dwell_loads[k // 2]))
                t += dwell
            else:
                m = k // 2
                span = abs(self.targets[m] - angle) * gear_ratio / (self.move_speeds_rpm[m]
                                                                     * RPM)
                out.append((names[k], t, t + span, angle, self.targets[m], self.move_loads[m]))
                t, angle = t + span, self.targets[m]
        return out

    def duration(self, gear_ratio: float = 166.0) -> float:
        """Length of the task [s]: all dwells and moves."""
        return self.phases(gear_ratio)[-1][2]

    def arrival_time(self, gear_ratio: float = 166.0) -> float:
        """Time [s] at which the desired angle reaches the last location."""
        return self.phases(gear_ratio)[-2][2]

    def work_cycle(self, gear_ratio: float = 166.0) -> WorkCycle:
        """The task as time tables: the desired swing angle (linear between the phase
        boundaries), the desired motor speed (held: the move speed, signed, or 0) and the
        load torque (held). Zero-length phases are left out of the tables."""
        phases = [p for p in self.phases(gear_ratio) if p[2] > p[1]]
        times = [phases[0][1]] + [p[2] for p in phases]
        angles = [phases[0][3]] + [p[4] for p in phases]
        speed = [(p[4] - p[3]) * gear_ratio / (p[2] - p[1]) for p in phases]
        loads = [p[5] for p in phases]
        return WorkCycle(speed=TimeTable(times, speed + speed[-1:], "hold"),
                         angle=TimeTable(times, angles, "linear"),
                         load_torque=TimeTable(times, loads + loads[-1:], "hold"),
                         duration=float(times[-1]))

    @classmethod
    def from_csv(cls, text: str, label: str = "position task") -> PositionTask:
        """Read a task from CSV text: rows of ``phase, target_rad, motor_speed_rpm, dwell_s,
        load_torque_Nm`` in time order, dwells (``dwell_s``) and moves (``target_rad`` and
        ``motor_speed_rpm``) alternating, a dwell first and last; ``#`` lines are comments."""
        rows = list(csv.DictReader(line for line in text.splitlines()
                                   if line.strip() and not line.startswith("#")))
        needed = {"phase", "target_rad", "motor_speed_rpm", "dwell_s", "load_torque_Nm"}
        missing = needed - set(rows[0] if rows else ())
        if missing:
            raise ValueError(f"{label}: missing column(s) {sorted(missing)}")
        targets, speeds, dwells, move_loads, dwell_loads, names = [], [], [], [], [], []
        for k, row in enumerate(rows):
            is_dwell = k % 2 == 0
            cells = {c: (row[c] or "").strip() for c in needed}
            if is_dwell != bool(cells["dwell_s"]) or is_dwell == bool(cells["target_rad"]):
                kind = ("a dwell (dwell_s only)" if is_dwell
                        else "a move (target_rad and motor_speed_rpm)")
                raise ValueError(f"{label}: row {k + 1} ({cells['phase']!r}) must be {kind}: "
                                 f"dwells and moves alternate, a dwell first")
            names.append(cells["phase"])
            if is_dwell:
                dwells.append(float(cells["dwell_s"]))
                dwell_loads.append(float(cells["load_torque_Nm"]))
            else:
                targets.append(float(cells["target_rad"]))
                speeds.append(float(cells["motor_speed_rpm"]))
                move_loads.append(float(cells["load_torque_Nm"]))
        if len(rows) % 2 == 0:
            raise ValueError(f"{label}: the last phase must be a dwell (the hold)")
        return cls(tuple(targets), tuple(speeds), tuple(dwells), tuple(move_loads),
                   tuple(dwell_loads), names=tuple(names))


def position_task(source: str | Path | None = None) -> PositionTask:
    """Read a point-to-point position task: ``"point_to_point"`` (the default, the data file
    ``data/cat320d_position_task.csv``) or the path of a CSV in its format."""
    name = "point_to_point" if source is None else source
    if isinstance(name, str) and POSITION_TASKS.get(name):
        text = resources.files("hydrocomp.library").joinpath(
            f"data/{POSITION_TASKS[name]}").read_text()
        return PositionTask.from_csv(text, name)
    if name == "moving_target":
        raise ValueError("position_task: 'moving_target' is not a point-to-point task; it is "
                         "the integral of work_cycle()'s speed (SwingCase(position_task="
                         "'moving_target'))")
    path = Path(name)
    if not path.exists():
        raise FileNotFoundError(f"position_task: {source!r} is neither a named task "
                                f"({', '.join(POSITION_TASKS)}) nor an existing file")
    return PositionTask.from_csv(path.read_text(), str(path))


class MotorDisplacementSchedule(Component):
    """Sets the variable motor's swash fraction from an optimal look-up table, indexed by the
    speed ratio w_m/w_p and a torque, with the thesis's pressure override.

    The thesis's table is "based on motor speed and torque" (section 3.6) and its Fig 25's
    axis is "Motor Torque": `swing_circuit` feeds it the motor's own torque through a 0.2 s
    filter by default (`SwingCase.schedule_torque`); the filter breaks the algebraic loop
    (the motor torque depends on the swash fraction being set). The measured load torque is
    the alternative (the table's steady-state meaning, where the two are equal).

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
    #: How both machines evaluate their laws; `RAW_ZERO_SWASH` removes the zero-swash drag.
    regularization: Regularization = DEFAULT_REGULARIZATION
    #: Width [Pa] of the make-up valve's rounded opening (`CheckValve.transition_width`;
    #: the valve is a reconstruction, the thesis describes none).
    makeup_transition_width: float = 1.0e4


@dataclass(frozen=True)
class ControllerSettings:
    """PID settings in SI units: velocity control acts on motor speed [rad/s], position
    control on swing angle [rad]; the output is the pump swash fraction in [0, 1]."""

    k: float
    Ti: float
    Td: float
    Nd: float = 10.0
    Tt: float = 1.0


#: Gains tuned on this plant (velocity: k per rad/s of motor speed error; position: k per
#: rad of swing-angle error), used where no reading of Table 8 reproduces the thesis's
#: described behaviour (see the README), and by the co-simulation and benchmark checks.
DEFAULT_GAINS = {
    "velocity": ControllerSettings(k=0.02, Ti=0.5, Td=0.0, Tt=0.5),
    "position": ControllerSettings(k=0.1, Ti=40.0, Td=0.0, Tt=10.0),
}

#: Table 8 (K_P, K_I, K_D) by (control, motor); their units are not stated.
TABLE8 = {("position", "fixed"): (0.38, 0.01, 0.025),
          ("velocity", "fixed"): (0.38, 0.0001, 0.025),
          ("position", "variable"): (0.22, 0.01, 0.25),
          ("velocity", "variable"): (0.38, 0.0001, 0.025)}

#: The size of one "unit of error" of a Table 8 reading, in SI (rad or rad/s).
ERROR_UNITS = {"rad": 1.0, "rad/s": 1.0, "rpm": RPM, "deg": math.pi / 180}


def table8_gains(control: str, motor: str, error_unit: str | None = None,
                 max_swash_angle_deg: float = 17.0) -> ControllerSettings:
    """Table 8 read as degrees of pump swash per unit of error in parallel form
    K_P + K_I/s + K_D s, converted to this PID's ideal form on the swash fraction:
    k = K_P / 17 deg per unit (per SI unit through `error_unit`), Ti = K_P/K_I [s],
    Td = K_D/K_P [s]. The anti-windup tracking time is Astrom and Hagglund's
    Tt = sqrt(Ti Td) (the thesis names no method). `error_unit`: the unit the thesis plots
    the controlled quantity in by default, ``"rad"`` for position (Fig 36's axis) and
    ``"rpm"`` for velocity (Fig 40's axis); ``"rad/s"`` is the other velocity reading."""
    KP, KI, KD = TABLE8[(control, motor)]
    unit = error_unit or ("rad" if control == "position" else "rpm")
    if unit not in ERROR_UNITS:
        raise ValueError(f"table8_gains: error_unit must be one of {sorted(ERROR_UNITS)}, got "
                         f"{unit!r}")
    Ti, Td = KP / KI, KD / KP
    return ControllerSettings(k=KP / max_swash_angle_deg / ERROR_UNITS[unit], Ti=Ti, Td=Td,
                              Tt=math.sqrt(Ti * Td))


def study_gains(control: str, motor: str) -> ControllerSettings:
    """The PID settings of the study's cases (see the README's reconstruction table)."""
    return STUDY_GAINS[(control, motor)]


#: The study's PID settings by (control, motor), filled below from the evidence.
STUDY_GAINS: dict[tuple[str, str], ControllerSettings] = {
    (c, m): table8_gains(c, m) for c in ("velocity", "position") for m in ("fixed", "variable")}

#: Pressure override of the variable motor's swash angle (thesis, chapter 5).
OVERRIDE_ANGLE = {"velocity": math.radians(6.5), "position": math.radians(3.4)}


def swing_plant(motor: str = "fixed", params: SwingParameters | None = None,
                name: str = "swing_plant") -> System:
    """The open-loop swing circuit. Inputs: ``pump.swash_fraction``, ``load.torque_input``
    and, for the variable motor, ``motor.swash_fraction``."""
    return _assemble(motor, params or SwingParameters(), name, load_table=None)


def open_circuit_parts(p: SwingParameters, motor: str = "fixed") -> list[Component]:
    """The thesis's open circuit (sec 2.2-2.4) but its tank: pump, hose, leakage, relief
    valve, make-up check valve and the `motor` ("fixed" or "variable"), unconnected."""
    return [
        VariableDisplacementPump("pump", displacement=p.pump_displacement,
                                 viscosity=p.viscosity, efficiency=p.pump_law,
                                 regularization=p.regularization),
        Hose("hose", p_start=p.initial_pressure),
        LaminarLeakage("leakage"),
        ReliefValve("relief", cracking_pressure=p.relief_pressure),
        CheckValve("makeup", transition_width=p.makeup_transition_width),
        (FixedDisplacementMotor if motor == "fixed" else VariableDisplacementMotor)(
            "motor", displacement=p.motor_displacement, viscosity=p.viscosity,
            efficiency=p.motor_law, regularization=p.regularization),
    ]


def _assemble(motor: str, p: SwingParameters, name: str,
              load_table: TimeTable | None) -> System:
    if motor not in ("fixed", "variable"):
        raise ValueError(f"motor must be 'fixed' or 'variable', got {motor!r}")
    s = System(name)
    s.add(
        SpeedSource("prime_mover", speed=p.pump_speed),
        *open_circuit_parts(p, motor),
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
    #: Torque that indexes the displacement table: "motor" (the motor's own torque through a
    #: 0.2 s filter, as the thesis's table is "based on motor speed and torque" (sec 3.6)) or
    #: "load" (the measured load torque, the table's steady-state meaning).
    schedule_torque: str = "motor"
    #: The task of a position case when `cycle` is None: ``"point_to_point"`` (the default,
    #: `position_task()`), ``"moving_target"`` (the integral of the velocity cycle through
    #: the gear, the previous default) or a `PositionTask`. Velocity cases ignore it.
    position_task: str | PositionTask = "point_to_point"


def case_cycle(case: SwingCase) -> WorkCycle:
    """The work cycle a case runs: `case.cycle` when given; else, for position control, its
    `position_task`, and for velocity control the default velocity cycle."""
    if case.cycle is not None:
        return case.cycle
    if case.control != "position":
        return work_cycle()
    task = case.position_task
    if isinstance(task, PositionTask):
        return task.work_cycle(case.params.gear_ratio)
    if task not in POSITION_TASKS:
        raise ValueError(f"SwingCase: position_task must be one of {sorted(POSITION_TASKS)} or "
                         f"a PositionTask, got {task!r}")
    if task == "moving_target":
        return work_cycle()
    return position_task(task).work_cycle(case.params.gear_ratio)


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
    cycle = case_cycle(case)
    p = case.params
    s = _assemble(case.motor, p, f"swing_{case.control}_{case.motor}", cycle.load_torque)
    if controller is None:
        gains = case.gains or study_gains(case.control, case.motor)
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
    elif cycle.angle is not None:
        s.add(TableSource("desired", table=cycle.angle, unit="rad"))
        s.connect(s.swing_angle.angle, s.controller.measurement)
    else:
        # The moving target: the desired speed integrated through the swing gear.
        s.add(TableSource("desired_speed", table=cycle.speed, unit="rad/s"),
              Integrator("desired", k=1.0 / p.gear_ratio, unit="rad", nominal=10.0))
        s.connect(s.desired_speed.y, s.desired.u)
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
            s.add(FirstOrder("torque_filter", T=0.2, nominal=100.0, unit="N.m"))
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
                            description="E_out / E_in since the start (eq 2.21); "
                                        "E_out / 1 J while E_in < 1 J")
    s.equation(efficiency == energies["motor_shaft"] / ca.fmax(energies["pump_shaft"], 1.0))


def computed_table(params: SwingParameters | None = None, *, line_leakage: bool = True,
                   regularized: bool = False,
                   speed_ratios: tuple[float, ...] | None = None,
                   torques: tuple[float, ...] | None = None) -> DisplacementTable:
    """The optimal-displacement table of this circuit by the NLP of `hydrocomp.optimize`, on
    the Table 3 grid unless `speed_ratios` [1] and `torques` [N m] are given. With
    `line_leakage` the steady state includes the circuit's laminar leakage K P, which the
    thesis's Table 3 leaves out. With `regularized` the machines' losses are evaluated as the
    simulated machines evaluate them (`params.regularization`) instead of by the raw law,
    which differs where loss fractions exceed one half (low load)."""
    from ..components.lines import LaminarLeakage
    from ..design.displacement import DisplacementOptimizer
    from ..design.lookup import TABLE_3_SPEED_RATIOS, TABLE_3_TORQUES
    from ..design.transmission import SteadyTransmission

    p = params or SwingParameters()
    leakage = LaminarLeakage("leakage").parameter_value("K") if line_leakage else 0.0
    options = {"regularization": p.regularization} if regularized else {}
    transmission = SteadyTransmission(p.pump_law, p.motor_law, leakage_coefficient=leakage,
                                      **options)
    optimizer = DisplacementOptimizer(transmission)
    return optimizer.table(speed_ratios or TABLE_3_SPEED_RATIOS, torques or TABLE_3_TORQUES,
                           viscosity=p.viscosity, pump_speed=p.pump_speed)


def initial_conditions(params: SwingParameters | None = None) -> dict[str, float]:
    """Table 9: motor speed 0.01 rpm, hose pressure 10 MPa, swing angle 0."""
    p = params or SwingParameters()
    return {"hose.p": p.initial_pressure, "inertia.w": p.initial_motor_speed}
