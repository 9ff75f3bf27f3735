"""Prime movers: a governed diesel engine with a fuel map, and an electric motor with an
efficiency map.

Both turn a rotor of inertia J on their `flange` (the crankshaft, the motor shaft) and
deliver a torque T to it: ``J der(w) = T + flange.tau``, where `flange.tau` is the torque
the driven machine exerts on the rotor (a pump absorbing 300 N m has ``pump.flange.tau =
300``, so the engine's ``flange.tau = -300``).

The maps are tables interpolated by CasADi (``ca.interpolant``, "linear"), their arguments
clamped to the grid as `LookupTable2D` does, so that the simulator and generated code
evaluate the same function.

**The default data are illustrative, not from a datasheet**: a full-load curve and a brake
specific fuel consumption map of the order of a 110 kW, six-litre excavator diesel, and the
efficiency map of a 100 kW class induction machine, made up with the shapes such maps have
(the thesis models neither machine). Give the tables of a real machine as keywords.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import casadi as ca
import numpy as np

from ..component import Parameter, Rating, der
from ..ports import Flange
from .sources import PartialSource
from .utils import smooth_clamp, smooth_magnitude, smooth_sign

_RPM = math.pi / 30.0

#: 1 g/kWh in kg/J (a brake specific fuel consumption in SI).
GRAM_PER_KWH = 1.0e-3 / 3.6e6

#: Lower heating value of diesel fuel [J/kg], 42.8 MJ/kg: Argonne National Laboratory's GREET
#: model (fuel specifications) lists conventional diesel at a lower heating value of
#: 128,450 Btu/gal and a density of 3,167 g/gal, i.e. 128,450 x 1055.06 J / 3.167 kg =
#: 42.79 MJ/kg. Not from the thesis.
DIESEL_LOWER_HEATING_VALUE = 42.8e6

# Illustrative data, not from a datasheet. Full-load (maximum brake) torque of the default
# diesel engine over speed: 110 kW at 1800 rpm, peak torque 630 N m at 1400 rpm.
ILLUSTRATIVE_FULL_LOAD_SPEED = np.array([700, 1000, 1200, 1400, 1600, 1800, 2000, 2200.0]) * _RPM
ILLUSTRATIVE_FULL_LOAD_TORQUE = np.array([380, 520, 600, 630, 620, 585, 530, 440.0])

# Illustrative data, not from a datasheet. Brake specific fuel consumption [g/kWh] of the
# default diesel engine over speed (rows) and brake torque (columns), with the usual shape:
# a minimum of about 218 g/kWh at 1400 rpm and 500 N m, rising towards low load (where the
# friction and pumping work are a large share of the fuel's) and towards both speed ends.
ILLUSTRATIVE_BSFC_SPEED = np.array([800, 1000, 1200, 1400, 1600, 1800, 2000, 2200.0]) * _RPM
ILLUSTRATIVE_BSFC_TORQUE = np.array([0, 100, 200, 300, 400, 500, 600, 650.0])
ILLUSTRATIVE_BSFC = np.array([
    [899, 353, 299, 273, 258, 253, 254, 257],
    [880, 334, 279, 253, 239, 233, 234, 237],
    [868, 322, 268, 241, 227, 221, 223, 225],
    [864, 318, 264, 238, 223, 218, 219, 222],
    [868, 322, 268, 241, 227, 221, 223, 225],
    [880, 334, 279, 253, 239, 233, 234, 237],
    [899, 353, 299, 273, 258, 253, 254, 257],
    [926, 381, 326, 300, 286, 280, 281, 284.0],
])

# Illustrative data, not from a datasheet. Efficiency of the default electric motor over
# speed magnitude (rows) and torque magnitude (columns): low at low speed and light load,
# about 0.95 in the middle of the map.
ILLUSTRATIVE_MOTOR_SPEED = np.array([0, 500, 1000, 1500, 2000, 3000.0]) * _RPM
ILLUSTRATIVE_MOTOR_TORQUE = np.array([0, 50, 150, 300, 450, 600.0])
ILLUSTRATIVE_MOTOR_EFFICIENCY = np.array([
    [0.50, 0.55, 0.55, 0.50, 0.45, 0.40],
    [0.60, 0.85, 0.89, 0.88, 0.86, 0.84],
    [0.65, 0.90, 0.93, 0.93, 0.92, 0.91],
    [0.68, 0.92, 0.95, 0.95, 0.94, 0.93],
    [0.70, 0.93, 0.95, 0.95, 0.95, 0.94],
    [0.70, 0.92, 0.94, 0.95, 0.94, 0.93],
])


def _grid(where: str, label: str, values: Sequence[float] | np.ndarray) -> np.ndarray:
    grid = np.asarray(values, dtype=float).ravel()
    if grid.size < 2 or not np.all(np.isfinite(grid)) or np.any(np.diff(grid) <= 0):
        raise ValueError(f"{where}: {label} must hold at least two strictly increasing finite "
                         f"values, got {grid.tolist()}")
    return grid


def _table(where: str, label: str, values: Sequence[Sequence[float]] | np.ndarray,
           shape: tuple[int, ...], low: float, high: float = math.inf) -> np.ndarray:
    table = np.asarray(values, dtype=float)
    if table.shape != shape:
        raise ValueError(f"{where}: {label} has shape {table.shape}, expected {shape} (one "
                         f"value per grid point)")
    bad = ~np.isfinite(table) | (table <= low) | (table > high)
    if np.any(bad):
        index = tuple(int(k) for k in np.argwhere(bad)[0])
        raise ValueError(f"{where}: {label} must be finite, > {low:g} and <= {high:g}; "
                         f"value {float(table[index])!r} at index {index}")
    return table


def _clamped(x: ca.SX, grid: np.ndarray) -> ca.SX:
    return ca.fmin(ca.fmax(x, float(grid[0])), float(grid[-1]))


class DieselEngine(PartialSource):
    """A diesel engine with a speed governor, a full-load torque curve, rotor inertia and a
    brake specific fuel consumption map; it integrates the fuel it burns.

    # Parameters
    - `speed_setpoint` [rad/s]: the governor's set-point (1800 rpm), unless a table or
      input is chosen (keywords `table`, `use_input`: RealInput ``speed_setpoint_input``).
    - `J` [kg m^2]: inertia of the crankshaft, flywheel and what turns with them, > 0
      (1.5; an assumption of the order of a six-litre engine's).
    - `droop` [1]: delta, the speed fall from no load to full throttle as a fraction of the
      set-point, > 0 (0.05). In isochronous mode it sets the proportional band.
    - `integral_time` [s]: T_i of the isochronous governor's integral action, > 0 (0.5).
    - `throttle_width` [1]: rounding of the throttle limits 0 and 1, > 0 (0.01).
    - `lower_heating_value` [J/kg]: of the fuel, > 0 (42.8 MJ/kg, diesel; see
      `DIESEL_LOWER_HEATING_VALUE` for its source).

    # Ratings (monitored, not parameters)
    - `rated_speed` [rad/s]: (2200 rpm, the end of the illustrative full-load curve);
      a crankshaft speed beyond it is a warning on the result.

    # Configuration (keywords)
    - `governor`: ``"droop"`` (proportional) or ``"isochronous"`` (PI).
    - `full_load_speed` [rad/s], `full_load_torque` [N m]: the full-load curve (default
      `ILLUSTRATIVE_FULL_LOAD_SPEED`, `ILLUSTRATIVE_FULL_LOAD_TORQUE`: illustrative data,
      not from a datasheet).
    - `bsfc_speed` [rad/s], `bsfc_torque` [N m], `bsfc` [g/kWh], shape (len(bsfc_speed),
      len(bsfc_torque)): the fuel map (default `ILLUSTRATIVE_BSFC`: illustrative data, not
      from a datasheet).
    - `w_start` [rad/s]: the initial speed (default: the set-point parameter's value);
      `I_start` [1]: the initial governor integral (isochronous; 0).

    # Ports
    - `flange`: Flange, the crankshaft.

    # Variables
    - `w` [rad/s]: crankshaft speed, a state; `I` [1]: the governor's integral (isochronous).
    - `throttle` [1]: in [0, 1]; `torque` [N m]: brake torque delivered to the flange side.
    - `m_fuel` [kg]: fuel burnt since the start, a state from 0.

    # Outputs
    - `brake_power` [W] = torque w; `fuel_mass_flow` [kg/s]; `fuel_power` [W] = fuel mass
      flow * lower heating value; `fuel_mass` [kg] = m_fuel; `fuel_energy` [J] = m_fuel *
      lower heating value; `efficiency` [1] = brake power / fuel power.

    # Equations
        e = (speed_setpoint - w) / (droop speed_setpoint)
        droop:        u = e
        isochronous:  u = e + I,  der(I) = e / T_i + (throttle - u) / T_i   (anti-windup)
        throttle = smooth_clamp(u, 0, 1, throttle_width)
        torque = throttle T_full(w),  flange.w = w,  J der(w) = torque + flange.tau
        fuel_mass_flow = bsfc(w, torque) torque w,  der(m_fuel) = fuel_mass_flow

    with T_full and bsfc interpolated linearly, their arguments clamped to the grids, bsfc
    converted from g/kWh to kg/J (1 g/kWh = 1/3.6e9 kg/J).

    A droop governor holds, at a load torque T_L, the speed w at which
    ``(speed_setpoint - w) / (droop speed_setpoint) T_full(w) = T_L``: between the
    set-point (no load) and ``(1 - droop)`` of it (full throttle). A map gives no fuel at
    zero brake torque (an idling engine's fuel is not in a BSFC map).
    """

    speed_setpoint = Parameter(1800 * _RPM, "rad/s", "governor speed set-point",
                               min=0.0, min_inclusive=False, typical=("300 rpm", "6000 rpm"),
                               display_unit="rpm")
    J = Parameter(1.5, "kg.m2", "rotor inertia (crankshaft, flywheel)", min=0.0,
                  min_inclusive=False)
    droop = Parameter(0.05, "1", "speed droop from no load to full throttle", min=0.0,
                      max=1.0, min_inclusive=False)
    integral_time = Parameter(0.5, "s", "integral time of the isochronous governor",
                              min=0.0, min_inclusive=False)
    throttle_width = Parameter(0.01, "1", "rounding of the throttle limits", min=0.0,
                               max=0.5, min_inclusive=False)
    lower_heating_value = Parameter(DIESEL_LOWER_HEATING_VALUE, "J/kg",
                                    "lower heating value of the fuel", min=0.0,
                                    min_inclusive=False, typical=("10 MJ/kg", "150 MJ/kg"),
                                    display_unit="MJ/kg")
    rated_speed = Rating(
        "2200 rpm", "rad/s", "rated (maximum) crankshaft speed",
        source="assumption: the end of the illustrative full-load curve (not from a "
               "datasheet)", typical=("300 rpm", "10000 rpm"), display_unit="rpm")

    def __init__(self, name: str | None = None, *, governor: str = "droop",
                 full_load_speed: Sequence[float] | None = None,
                 full_load_torque: Sequence[float] | None = None,
                 bsfc_speed: Sequence[float] | None = None,
                 bsfc_torque: Sequence[float] | None = None,
                 bsfc: Sequence[Sequence[float]] | None = None,
                 w_start: float | None = None, I_start: float = 0.0,
                 **options: object) -> None:
        where = f"DieselEngine {name!r}"
        if governor not in ("droop", "isochronous"):
            raise ValueError(f"{where}: governor must be 'droop' or 'isochronous', got "
                             f"{governor!r}")
        self.governor = governor
        self.full_load_speed = _grid(where, "full_load_speed [rad/s]", (
            ILLUSTRATIVE_FULL_LOAD_SPEED if full_load_speed is None else full_load_speed))
        self.full_load_torque = _table(where, "full_load_torque [N m]", (
            ILLUSTRATIVE_FULL_LOAD_TORQUE if full_load_torque is None else full_load_torque),
            self.full_load_speed.shape, low=0.0)
        self.bsfc_speed = _grid(where, "bsfc_speed [rad/s]", (
            ILLUSTRATIVE_BSFC_SPEED if bsfc_speed is None else bsfc_speed))
        self.bsfc_torque = _grid(where, "bsfc_torque [N m]", (
            ILLUSTRATIVE_BSFC_TORQUE if bsfc_torque is None else bsfc_torque))
        self.bsfc_table = _table(where, "bsfc [g/kWh]", ILLUSTRATIVE_BSFC if bsfc is None
                                 else bsfc, (self.bsfc_speed.size, self.bsfc_torque.size),
                                 low=0.0)
        label = name or "engine"
        self.full_load = ca.interpolant(f"{label}_full_load", "linear",
                                        [self.full_load_speed], self.full_load_torque)
        # CasADi wants the values with the first grid dimension varying fastest.
        self.fuel_map = ca.interpolant(f"{label}_bsfc", "linear",
                                       [self.bsfc_speed, self.bsfc_torque],
                                       self.bsfc_table.ravel(order="F"))
        self.w_start = w_start
        self.I_start = float(I_start)
        super().__init__(name, **options)  # type: ignore[arg-type]

    def full_load_torque_at(self, w: float) -> float:
        """The full-load torque [N m] at the speed `w` [rad/s] (clamped to the curve)."""
        return float(self.full_load(float(np.clip(w, self.full_load_speed[0],
                                                  self.full_load_speed[-1]))))

    def bsfc_at(self, w: float, torque: float) -> float:
        """The map's brake specific fuel consumption [g/kWh] at `w` [rad/s], `torque` [N m]."""
        point = [float(np.clip(w, self.bsfc_speed[0], self.bsfc_speed[-1])),
                 float(np.clip(torque, self.bsfc_torque[0], self.bsfc_torque[-1]))]
        return float(self.fuel_map(point))

    def build(self) -> None:
        self.flange = Flange("crankshaft")
        setpoint = self.prescribed("speed_setpoint", "rad/s", "governor speed set-point",
                                   nominal=100.0)
        start = (self.parameter_value("speed_setpoint") if self.w_start is None
                 else float(self.w_start))
        w = self.variable("w", start=start, unit="rad/s", description="crankshaft speed",
                          nominal=100.0, display_unit="rpm")
        error = (setpoint - w) / (self.droop * setpoint)
        throttle = self.variable("throttle", unit="1", start=0.5, min=0.0, max=1.0,
                                 description="throttle (fuel rack) in [0, 1]")
        if self.governor == "isochronous":
            integral = self.variable("I", unit="1", start=self.I_start,
                                     description="governor integral (throttle share)")
            demand = error + integral
            self.equation(der(integral) == error / self.integral_time
                          + (throttle - demand) / self.integral_time,
                          label="der(I) = e/Ti + (throttle - u)/Ti")
        else:
            demand = error
        self.equation(throttle == smooth_clamp(demand, 0.0, 1.0, self.throttle_width),
                      label="throttle = smooth_clamp(u, 0, 1)")
        torque = self.variable("torque", unit="N.m", nominal=100.0,
                               description="brake torque")
        self.equations(
            torque == throttle * self.full_load(_clamped(w, self.full_load_speed)),
            self.flange.w == w,
            self.J * der(w) == torque + self.flange.tau,
        )
        bsfc = self.fuel_map(ca.vertcat(_clamped(w, self.bsfc_speed),
                                        _clamped(torque, self.bsfc_torque))) * GRAM_PER_KWH
        fuel_flow = bsfc * torque * w
        fuel = self.variable("m_fuel", unit="kg", start=0.0, nominal=1.0,
                             description="fuel burnt since the start")
        self.equation(der(fuel) == fuel_flow, label="der(m_fuel) = fuel_mass_flow")
        self.output("brake_power", torque * w, unit="W", nominal=1.0e4,
                    description="brake power")
        self.output("fuel_mass_flow", fuel_flow, unit="kg/s", nominal=1.0e-3,
                    description="fuel mass flow")
        self.output("fuel_power", fuel_flow * self.lower_heating_value, unit="W",
                    nominal=1.0e5, description="fuel power (lower heating value)")
        self.output("fuel_energy", fuel * self.lower_heating_value, unit="J", nominal=1.0e6,
                    description="fuel energy burnt since the start (lower heating value)")
        self.output("fuel_mass", fuel, unit="kg", nominal=1.0,
                    description="fuel burnt since the start")
        # bsfc > 0: brake power / fuel power = 1 / (bsfc LHV), defined at zero torque too.
        self.output("efficiency", 1 / (bsfc * self.lower_heating_value), unit="1",
                    min=0.0, max=1.0, description="brake efficiency at the operating point")
        self.rate("w", high=self.rating("rated_speed"),
                  rating=f"rated speed of {self.label()}")


class ElectricMotor(PartialSource):
    """An electric motor (and generator) with a torque limit, rotor inertia and an
    efficiency map over speed and torque; it integrates the electric energy it draws.

    # Parameters
    - `torque_command` [N m]: the torque asked for, unless a table or input is chosen
      (keywords `table`, `use_input`: RealInput ``torque_command_input``) (0).
    - `max_torque` [N m]: the torque limit, > 0 (600).
    - `limit_width` [N m]: rounding of the torque limit, > 0 (1).
    - `J` [kg m^2]: rotor inertia, > 0 (0.8; an assumption).
    - `power_width` [W]: width over which the loss law turns from motoring to generating,
      > 0 (10).

    # Ratings (monitored, not parameters)
    - `rated_speed` [rad/s] (3000 rpm, the end of the illustrative map); a speed beyond
      +-rated_speed is a warning on the result.

    # Configuration (keywords)
    - `efficiency_speed` [rad/s] (>= 0), `efficiency_torque` [N m] (>= 0), `efficiency`
      [1] in (0, 1], shape (len(efficiency_speed), len(efficiency_torque)): the map over
      |w| and |torque|, the same in all four quadrants (default
      `ILLUSTRATIVE_MOTOR_EFFICIENCY`: illustrative data, not from a datasheet).
    - `w_start` [rad/s]: the initial speed (0).

    # Ports
    - `flange`: Flange, the motor shaft.

    # Variables
    - `w` [rad/s]: shaft speed, a state; `torque` [N m]: delivered torque;
      `E_el` [J]: electric energy drawn since the start, a state from 0 (it falls while
      generating).

    # Outputs
    - `shaft_power` [W] = torque w; `electric_power` [W]; `loss_power` [W] (>= 0);
      `efficiency` [1] = eta(|w|, |torque|); `electric_energy` [J] = E_el.

    # Equations
        torque = smooth_clamp(torque_command, -max_torque, max_torque, limit_width)
        flange.w = w,  J der(w) = torque + flange.tau
        P = torque w,  eta = map(|w|, |torque|)
        k = (1 + sign_s(P)) / 2,  sign_s(P) = P / sqrt(P^2 + power_width^2)
        loss_power = |P|_s (k (1/eta - 1) + (1 - k) (1 - eta)),  |P|_s = P sign_s(P)
        electric_power = P + loss_power

    so that a motor draws P / eta and a generator returns P eta (P < 0) beyond a few
    `power_width`.
    """

    torque_command = Parameter(0.0, "N.m", "torque command")
    max_torque = Parameter(600.0, "N.m", "torque limit", min=0.0, min_inclusive=False)
    limit_width = Parameter(1.0, "N.m", "rounding of the torque limit", min=0.0,
                            min_inclusive=False)
    J = Parameter(0.8, "kg.m2", "rotor inertia", min=0.0, min_inclusive=False)
    power_width = Parameter(10.0, "W", "width of the motoring-generating transition",
                            min=0.0, min_inclusive=False)
    rated_speed = Rating(
        "3000 rpm", "rad/s", "rated (maximum) shaft speed",
        source="assumption: the end of the illustrative efficiency map (not from a "
               "datasheet)", typical=("100 rpm", "30000 rpm"), display_unit="rpm")

    def __init__(self, name: str | None = None, *,
                 efficiency_speed: Sequence[float] | None = None,
                 efficiency_torque: Sequence[float] | None = None,
                 efficiency: Sequence[Sequence[float]] | None = None,
                 w_start: float = 0.0, **options: object) -> None:
        where = f"ElectricMotor {name!r}"
        self.efficiency_speed = _grid(where, "efficiency_speed [rad/s]", (
            ILLUSTRATIVE_MOTOR_SPEED if efficiency_speed is None else efficiency_speed))
        self.efficiency_torque = _grid(where, "efficiency_torque [N m]", (
            ILLUSTRATIVE_MOTOR_TORQUE if efficiency_torque is None else efficiency_torque))
        for label, grid in (("efficiency_speed [rad/s]", self.efficiency_speed),
                            ("efficiency_torque [N m]", self.efficiency_torque)):
            if grid[0] < 0:
                raise ValueError(f"{where}: {label} is a grid of magnitudes and must start "
                                 f"at or above 0, got {grid[0]!r}")
        self.efficiency_table = _table(
            where, "efficiency [1]", ILLUSTRATIVE_MOTOR_EFFICIENCY if efficiency is None
            else efficiency, (self.efficiency_speed.size, self.efficiency_torque.size),
            low=0.0, high=1.0)
        self.efficiency_map = ca.interpolant(
            f"{name or 'motor'}_efficiency", "linear",
            [self.efficiency_speed, self.efficiency_torque],
            self.efficiency_table.ravel(order="F"))
        self.w_start = float(w_start)
        super().__init__(name, **options)  # type: ignore[arg-type]

    def efficiency_at(self, w: float, torque: float) -> float:
        """The map's efficiency [1] at the speed `w` [rad/s] and `torque` [N m]."""
        point = [float(np.clip(abs(w), self.efficiency_speed[0], self.efficiency_speed[-1])),
                 float(np.clip(abs(torque), self.efficiency_torque[0],
                               self.efficiency_torque[-1]))]
        return float(self.efficiency_map(point))

    def build(self) -> None:
        self.flange = Flange("motor shaft")
        command = self.prescribed("torque_command", "N.m", "torque command", nominal=100.0)
        w = self.variable("w", start=self.w_start, unit="rad/s", description="shaft speed",
                          nominal=100.0, display_unit="rpm")
        torque = self.variable("torque", unit="N.m", nominal=100.0,
                               description="delivered torque")
        self.equations(
            torque == smooth_clamp(command, -self.max_torque, self.max_torque,
                                   self.limit_width),
            self.flange.w == w,
            self.J * der(w) == torque + self.flange.tau,
        )
        eta = self.efficiency_map(ca.vertcat(_clamped(ca.fabs(w), self.efficiency_speed),
                                             _clamped(ca.fabs(torque),
                                                      self.efficiency_torque)))
        power = torque * w
        motoring = 0.5 * (1 + smooth_sign(power, self.power_width))
        loss = smooth_magnitude(power, self.power_width) * (
            motoring * (1 / eta - 1) + (1 - motoring) * (1 - eta))
        energy = self.variable("E_el", unit="J", start=0.0, nominal=1.0e6,
                               description="electric energy drawn since the start")
        self.equation(der(energy) == power + loss, label="der(E_el) = electric_power")
        self.output("shaft_power", power, unit="W", nominal=1.0e4,
                    description="mechanical power delivered at the shaft")
        self.output("electric_power", power + loss, unit="W", nominal=1.0e4,
                    description="electric power drawn (negative when generating)")
        self.output("loss_power", loss, unit="W", nominal=1.0e3, min=0.0,
                    description="power lost in the motor")
        self.output("efficiency", eta, unit="1", min=0.0, max=1.0,
                    description="efficiency of the map at the operating point")
        self.output("electric_energy", energy, unit="J", nominal=1.0e6,
                    description="electric energy drawn since the start")
        speed = self.rating("rated_speed")
        self.rate("w", low=-speed, high=speed, rating=f"rated speed of {self.label()}")


__all__ = [
    "DIESEL_LOWER_HEATING_VALUE", "GRAM_PER_KWH", "ILLUSTRATIVE_BSFC",
    "ILLUSTRATIVE_BSFC_SPEED", "ILLUSTRATIVE_BSFC_TORQUE", "ILLUSTRATIVE_FULL_LOAD_SPEED",
    "ILLUSTRATIVE_FULL_LOAD_TORQUE", "ILLUSTRATIVE_MOTOR_EFFICIENCY",
    "ILLUSTRATIVE_MOTOR_SPEED", "ILLUSTRATIVE_MOTOR_TORQUE", "DieselEngine", "ElectricMotor",
]
