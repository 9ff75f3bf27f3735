"""Perturbed plants of the swing drive (thesis section 4.2): steady states and
linearizations of the nonlinear open-loop swing circuit (`hydrocomp.library.excavator.swing_plant`)
over an operating range of motor speed, load torque at the motor shaft, oil temperature
(through the viscosity, which moves the pump's and the motor's efficiencies) and motor
displacement.

Each steady state is the kernel's `hydrocomp.steady_state`: with the motor speed, the load
torque and the motor displacement given, the hose pressure and the pump swash fraction are
the unknowns of ``dp/dt = 0`` (flow balance of the hose) and ``dw/dt = 0`` (torque balance
of the shaft).

Units of the linear plants: the input is the pump swash angle [deg] (so that the control
weight w_u = 1/12 reads "12 degrees at most"), the output the motor speed [rad/s] (velocity
control) or the swing angle of the upper structure [rad] (position control).
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..components.fluids import MINERAL_OIL_10W, Oil, celsius
from ..design.robust import require_control
from ..design.robust.uncertainty import DEFAULT_FREQUENCIES, PlantSet, frequency_response
from ..linearize import linearize
from ..model import Model
from ..steady_state import SteadyStateError
from ..steady_state import steady_state as solve_steady_state
from .excavator import SwingParameters, swing_plant

if TYPE_CHECKING:
    import control

RPM = math.pi / 30.0

#: Controlled output of each control objective and its SI unit.
OUTPUTS = {"velocity": ("motor_speed.w", "rad/s"), "position": ("swing_angle.angle", "rad")}

#: Units the controlled output may be expressed in, as factors on the SI value. The control
#: weight w_u bounds the swash command per unit of error, so this choice is part of the
#: design: SI by default; "rpm" and "deg" are the units of the thesis's plots.
OUTPUT_UNITS = {"rad/s": 1.0, "rpm": 30.0 / math.pi, "rad": 1.0, "deg": 180.0 / math.pi}
SI_UNITS = {"velocity": "rad/s", "position": "rad"}
THESIS_UNITS = {"velocity": "rpm", "position": "deg"}

# --------------------------------------------------------------------- operating points
@dataclass(frozen=True)
class OperatingPoint:
    """A steady operating condition of the swing drive.

    Attributes:
        motor_speed: [rad/s].
        load_torque: load torque at the motor shaft [N m].
        oil_temperature: [deg C]; sets the viscosity of the pump and the motor.
        motor_fraction: motor displacement as a fraction of its maximum [1] (the motor swash
            fraction of a variable motor, a scaled displacement of a fixed one).
        viscosity: dynamic viscosity at `oil_temperature` [Pa s].
    """

    motor_speed: float
    load_torque: float
    oil_temperature: float
    motor_fraction: float
    viscosity: float

    def describe(self) -> str:
        return (f"{self.motor_speed / RPM:.0f} rpm, {self.load_torque:.0f} N m, "
                f"{self.oil_temperature:.0f} C ({1e3 * self.viscosity:.1f} mPa s), motor at "
                f"{100 * self.motor_fraction:.0f} % displacement")

    def as_dict(self) -> dict[str, float]:
        return {"motor_speed_rpm": self.motor_speed / RPM, "load_torque_Nm": self.load_torque,
                "oil_temperature_C": self.oil_temperature,
                "motor_fraction": self.motor_fraction, "viscosity_Pa_s": self.viscosity}


@dataclass(frozen=True)
class OperatingRange:
    """The conditions the robust controller must cover: every combination of the levels
    below is one perturbed plant.

    Defaults: the thesis's robust velocity range (600-1400 rpm at the motor), the load torque
    range of its Fig 7 (0-200 N m at the motor shaft), oil at 40-80 C around the thesis's
    60 C (viscosity 0.042-0.0094 Pa s, efficiencies through the loss law) and the motor
    displacement within 10 % of its maximum: the "partial range of varying parameters" (sec 5.4)
    the thesis designed for. The variable motor's optimal table commands down to about 10 %
    displacement at low speed and torque; a single controller cannot cover that (the
    multiplicative error exceeds one at low frequency), as the thesis also found.
    """

    motor_speeds_rpm: tuple[float, ...] = (600.0, 1000.0, 1400.0)
    load_torques: tuple[float, ...] = (0.0, 100.0, 200.0)
    oil_temperatures: tuple[float, ...] = (40.0, 60.0, 80.0)
    motor_fractions: tuple[float, ...] = (0.9, 0.95, 1.0)
    oil: Oil = field(default=MINERAL_OIL_10W, compare=False)

    def points(self) -> list[OperatingPoint]:
        """All combinations, speed varying slowest."""
        return [self.point(w, T, theta, x) for w, T, theta, x in itertools.product(
            self.motor_speeds_rpm, self.load_torques, self.oil_temperatures,
            self.motor_fractions)]

    def point(self, speed_rpm: float, load_torque: float, oil_temperature: float,
              motor_fraction: float) -> OperatingPoint:
        return OperatingPoint(speed_rpm * RPM, float(load_torque), float(oil_temperature),
                              float(motor_fraction),
                              float(self.oil.viscosity(celsius(oil_temperature))))

    def center(self) -> OperatingPoint:
        """The middle level of each range (the median of the levels)."""
        return self.point(*(float(np.median(levels)) for levels in (
            self.motor_speeds_rpm, self.load_torques, self.oil_temperatures,
            self.motor_fractions)))


@dataclass(frozen=True)
class SteadyState:
    """Hose pressure [Pa] and pump swash fraction [1] holding an operating point."""

    pressure: float
    pump_fraction: float


def point_parameters(point: OperatingPoint, motor: str,
                     params: SwingParameters | None = None) -> dict[str, float]:
    """Parameter overrides of the compiled swing plant for an operating point: viscosity of
    both machines, and for a fixed motor the scaled displacement."""
    overrides = {"pump.viscosity": point.viscosity, "motor.viscosity": point.viscosity}
    if motor == "fixed":
        p = params or SwingParameters()
        overrides["motor.displacement"] = point.motor_fraction * p.motor_displacement
    return overrides


def _operating_values(model: Model, point: OperatingPoint, motor: str) -> dict[str, float]:
    values = {"inertia.w": point.motor_speed, "load.torque_input": point.load_torque}
    if motor == "variable":
        values["motor.swash_fraction"] = point.motor_fraction
    return {k: v for k, v in values.items()
            if k in model.state_names or k in model.input_names}


def steady_state(model: Model, point: OperatingPoint, motor: str = "variable",
                 params: SwingParameters | None = None) -> SteadyState:
    """The hose pressure and the pump swash fraction that hold `point`: the kernel's
    `hydrocomp.steady_state` with the pump swash fraction freed to meet the motor speed and
    the swing angle held (it integrates the speed), so that ``d(hose.p)/dt = 0`` (flow
    balance of the hose) and ``d(inertia.w)/dt = 0`` (torque balance of the shaft).

    The start guess is the lossless balance: ``x_p = x_m D_m w / (D_p w_p)``,
    ``p = T / (x_m D_m)``.

    Raises:
        ValueError: if Newton's method does not converge or the pump fraction is outside
            [0, 1] (the operating point is not reachable).
    """
    p = params or SwingParameters()
    known = _operating_values(model, point, motor)
    inputs = {k: v for k, v in known.items() if k in model.input_names}
    motor_disp = point.motor_fraction * p.motor_displacement
    guess = {"hose.p": point.load_torque / motor_disp,
             "pump.swash_fraction": motor_disp * point.motor_speed
             / (p.pump_displacement * p.pump_speed)}
    hold = [n for n in model.state_names if n not in ("hose.p", "inertia.w")]
    try:
        solution = solve_steady_state(
            model, inputs=inputs, parameters=point_parameters(point, motor, p), guess=guess,
            free=["pump.swash_fraction"], targets={"inertia.w": point.motor_speed},
            hold=hold)
    except SteadyStateError as exc:
        raise ValueError(f"no steady state of {model.name!r} at {point.describe()}: "
                         f"{exc}") from None
    return SteadyState(pressure=solution["hose.p"],
                       pump_fraction=solution["pump.swash_fraction"])


def linear_plant(model: Model, point: OperatingPoint, objective: str = "velocity",
                 motor: str = "variable", params: SwingParameters | None = None,
                 state: SteadyState | None = None,
                 output_unit: str | None = None) -> control.StateSpace:
    """The linearized swing plant at the steady state of `point`: pump swash angle [deg] to
    motor speed (``objective="velocity"``) or swing angle ("position") in `output_unit`
    (default SI: rad/s, rad), as a minimal python-control state space (the swing angle is
    unobservable from the speed)."""
    ct = require_control()
    output, _ = OUTPUTS[objective]
    state = state or steady_state(model, point, motor, params)
    op = _operating_values(model, point, motor)
    op.update({"hose.p": state.pressure, "pump.swash_fraction": state.pump_fraction})
    overrides = point_parameters(point, motor, params)
    lin = linearize(model, op, inputs=["pump.swash_fraction"], outputs=[output],
                    parameters=overrides)
    max_angle = float(model.parameter_vector(overrides)[
        model.parameter_names.index("pump.max_swash_angle")])
    per_degree = math.radians(1.0) / max_angle  # swash fraction per degree
    scale = OUTPUT_UNITS[output_unit or SI_UNITS[objective]]
    sys = ct.ss(lin.A, lin.B * per_degree, lin.C * scale, lin.D * per_degree * scale)
    return ct.minreal(sys, tol=1e-9, verbose=False)



def perturbed_plants(objective: str = "velocity", motor: str = "variable",
                     operating_range: OperatingRange | None = None,
                     params: SwingParameters | None = None, nominal: str = "minimax",
                     omega: np.ndarray | None = None,
                     output_unit: str | None = None) -> PlantSet:
    """Linearize the swing plant at every point of `operating_range`, the output in
    `output_unit` (default SI).

    The nominal plant (`nominal`):

    - ``"minimax"`` (default): the member of the set whose worst relative distance to the
      others, ``max_w max_p |G_p - G|/|G|``, is smallest: the plant at the centre of the set
      in the sense of the multiplicative error, which makes w_I as small as the set allows.
      The relative error does not depend on the output's integrator, so velocity and
      position control get the same nominal point.
    - ``"center"``: the plant at the middle level of every range.
    """
    if objective not in OUTPUTS:
        raise ValueError(f"objective must be 'velocity' or 'position', got {objective!r}")
    rng = operating_range or OperatingRange()
    p = params or SwingParameters()
    model = swing_plant(motor, p).compile()
    points = rng.points()
    states = [steady_state(model, pt, motor, p) for pt in points]
    unit = output_unit or SI_UNITS[objective]
    if unit not in OUTPUT_UNITS:
        raise ValueError(f"output_unit must be one of {sorted(OUTPUT_UNITS)}, got {unit!r}")
    plants = [linear_plant(model, pt, objective, motor, p, st, unit)
              for pt, st in zip(points, states)]
    if nominal == "minimax":
        w = DEFAULT_FREQUENCIES[::8] if omega is None else omega
        resp = np.array([frequency_response(g, w) for g in plants])
        worst = [np.max(np.abs(resp - r) / np.abs(r)) for r in resp]
        index, rule = int(np.argmin(worst)), (
            "member minimizing the peak multiplicative error to the other members")
    elif nominal == "center":
        center = rng.center()
        index = int(np.argmin([
            abs(pt.motor_speed - center.motor_speed) + abs(pt.load_torque - center.load_torque)
            + abs(pt.oil_temperature - center.oil_temperature)
            + abs(pt.motor_fraction - center.motor_fraction) for pt in points]))
        rule = "middle level of every range"
    else:
        raise ValueError(f"nominal must be 'minimax' or 'center', got {nominal!r}")
    max_angle = float(model.p0[model.parameter_names.index("pump.max_swash_angle")])
    return PlantSet(objective, motor, points, states, plants, index, rule, unit, max_angle)


