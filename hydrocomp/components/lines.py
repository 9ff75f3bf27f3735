"""Hydraulic lines, volumes, restrictions, valves, pressure sources and hydraulic sensors.

Pressures are gauge pressures [Pa]; a flow `q` at a port is positive into the component.
"""

from __future__ import annotations

import math

import casadi as ca

from ..component import Component, Parameter, Rating, der
from ..errors import ParameterError
from ..ports import ABSOLUTE_ZERO_GAUGE, HydraulicPort
from .fluids import effective_bulk_modulus, hose_wall_bulk_modulus
from .utils import (
    ASSUMED_PEAK_PRESSURE,
    PEAK_PRESSURE_SOURCE,
    THESIS_MAX_PRESSURE,
    PartialFlowElement,
    smooth_ramp,
)

#: A hose or a valve is taken as rated for the circuit it is in. An assumption: the thesis
#: rates neither; its circuit's maximum pressure is "Max Pressure 35 MPa" (Appendix).
CIRCUIT_RATING_SOURCE = ('assumption: rated for the circuit\'s maximum pressure, the '
                         'thesis\'s parameter table: "Max Pressure 35 MPa" (appendix)')

#: Typical ranges (assumptions) that catch a bare pressure typed in bar or MPa.
_WORKING_PRESSURES = ("1 bar", "2000 bar")
_MODULI = ("10 MPa", "500 GPa")


def _pressure_ratings(label: str) -> tuple[Rating, Rating]:
    return (Rating(THESIS_MAX_PRESSURE, "Pa", f"rated (continuous) pressure of the {label}",
                   source=CIRCUIT_RATING_SOURCE, typical=_WORKING_PRESSURES),
            Rating(ASSUMED_PEAK_PRESSURE, "Pa", f"peak (intermittent) pressure of the {label}",
                   source=PEAK_PRESSURE_SOURCE, typical=_WORKING_PRESSURES))


def _rate_ports(component: Component, ports: tuple[str, ...]) -> None:
    """Port pressures up to the component's peak pressure rating (result monitors)."""
    for port in ports:
        component.rate(f"{port}.p", high=component.rating("peak_pressure"),
                       rating=f"peak pressure rating of {component.label()}")

#: Maximum flow of the thesis's pump, 140 cm^3/rev at 2000 rpm [m^3/s] (280 L/min).
_THESIS_MAX_FLOW = 140e-6 * 2000.0 / 60.0
#: Maximum pressure of the thesis's circuit [Pa].
_THESIS_MAX_PRESSURE = 35.0e6


class PartialCompressibleVolume(Component):
    """A lumped volume of compressible oil with one pressure state.

    Subclasses give the volume and, for an elastic container, the wall's bulk modulus, and
    call `storage` with the net inflow.

    # Parameters
    - `K0` [Pa]: secant bulk modulus of the oil at zero gauge pressure (1560 MPa).
    - `m` [1]: pressure slope of the secant bulk modulus (5.6).
    - `air_fraction` [1]: entrained-air volume fraction at atmospheric pressure, in [0, 1)
      (default 0: no air).
    - `polytropic_index` [1]: of the entrained air (1.4).

    # Variables
    - `p` [Pa]: pressure, the state, starting at the keyword `p_start` (0 Pa gauge by
      default); override it at simulation time with ``initial={"hose.p": 10e6}``.

    # Equation
        der(p) = beta(p) / V * q_in,  1/beta = 1/beta_l(p) + 1/beta_c (+ air)
    """

    K0 = Parameter(1.56e9, "Pa", "secant bulk modulus of the oil at zero gauge pressure",
                   min=0.0, min_inclusive=False, typical=_MODULI, display_unit="MPa")
    m = Parameter(5.6, "1", "pressure slope of the secant bulk modulus", min=0.0)
    air_fraction = Parameter(0.0, "1", "entrained air volume fraction at atmospheric pressure",
                             min=0.0, max=1.0, max_inclusive=False)
    polytropic_index = Parameter(1.4, "1", "polytropic index of the entrained air",
                                 min=1.0, max=2.0)

    def __init__(self, name: str | None = None, *, p_start: float = 0.0,
                 **parameters: float) -> None:
        self.p_start = float(p_start)
        super().__init__(name, **parameters)

    def volume(self) -> ca.SX:
        """The fluid volume V [m^3]."""
        raise NotImplementedError

    def wall_modulus(self) -> ca.SX | float:
        """Bulk modulus of the container wall beta_c [Pa]; infinite when rigid."""
        return math.inf

    def bulk_modulus(self, p: ca.SX) -> ca.SX:
        """Effective bulk modulus beta(p) [Pa]."""
        return effective_bulk_modulus(p, self.K0, self.m, self.wall_modulus(),
                                      self.air_fraction, self.polytropic_index)

    def storage(self, inflow: ca.SX) -> ca.SX:
        """Declare the pressure state, its storage equation, and return it."""
        p = self.variable("p", start=self.p_start, unit="Pa", nominal=1.0e7,
                          description="pressure (gauge; below -1 atm the oil cavitates)",
                          min=-ABSOLUTE_ZERO_GAUGE, display_unit="bar")
        self.equation(der(p) == self.bulk_modulus(p) / self.volume() * inflow,
                      label="der(p) = beta(p)/V * q_in")
        return p


class Volume(PartialCompressibleVolume):
    """A fixed, rigid volume of oil (a manifold, a pump case): fluid compressibility only.

    # Parameters
    - `V` [m^3]: fluid volume, > 0. Plus the fluid parameters of `PartialCompressibleVolume`.

    # Ports
    - `port`: HydraulicPort.

    # Equations
        port.p = p,  der(p) = beta_l(p) / V * port.q
    """

    V = Parameter(1.0e-3, "m3", "fluid volume", min=0.0, min_inclusive=False,
                  typical=("0.01 L", "1000 L"), display_unit="L")

    def volume(self) -> ca.SX:
        return self.V

    def build(self) -> None:
        self.port = HydraulicPort("fluid port")
        p = self.storage(self.port.q)
        self.equation(self.port.p == p)


class Hose(PartialCompressibleVolume):
    """A hose as one lumped volume, with the compliance of a thick wall (thesis eq 2.10);
    fluid inertia and friction are neglected.

    # Parameters
    - `di` [m]: inner diameter (0.0318).
    - `Do` [m]: outer diameter, > di (0.0498).
    - `length` [m]: (2.7432, the thesis's high-pressure line; V = 2.18 L).
    - `E` [Pa]: Young's modulus of the wall (5900 MPa).
    - `nu` [1]: Poisson's ratio of the wall (0.47).
    - fluid parameters `K0`, `m`, `air_fraction`, `polytropic_index` (see
      `PartialCompressibleVolume`).

    # Ratings (monitored, not parameters)
    - `rated_pressure` [Pa] (35 MPa), `peak_pressure` [Pa] (40 MPa): assumptions, a hose
      rated for the thesis's circuit; a pressure above the peak is a warning on the result.

    # Ports
    - `port_a`, `port_b`: HydraulicPort, both at the hose pressure; with one connected, the
      other may stay open (a closed end) without being listed as unconnected.

    # Variables
    - `p` [Pa]: hose pressure, the state.

    # Equations
        V = pi/4 di^2 length
        1/beta_c = (2/E) ((Do^2 + di^2)/(Do^2 - di^2) + nu)
        der(p) = beta(p) / V * (port_a.q + port_b.q),  port_a.p = port_b.p = p
    """

    di = Parameter(0.0318, "m", "inner diameter", min=0.0, min_inclusive=False,
                   typical=("1 mm", "300 mm"), display_unit="mm")
    Do = Parameter(0.0498, "m", "outer diameter", min=0.0, min_inclusive=False,
                   typical=("1 mm", "300 mm"), display_unit="mm")
    length = Parameter(2.7432, "m", "length", min=0.0, min_inclusive=False,
                       typical=("1 cm", "200 m"))
    E = Parameter(5.9e9, "Pa", "Young's modulus of the hose wall", min=0.0, min_inclusive=False,
                  typical=_MODULI, display_unit="MPa")
    nu = Parameter(0.47, "1", "Poisson's ratio of the hose wall", min=0.0, max=0.5)
    rated_pressure, peak_pressure = _pressure_ratings("hose")
    # Both ends are at the one hose pressure: with one connected the other is a closed end.
    one_node_ports = (("port_a", "port_b"),)

    def volume(self) -> ca.SX:
        return math.pi / 4 * self.di ** 2 * self.length

    def wall_modulus(self) -> ca.SX:
        return hose_wall_bulk_modulus(self.E, self.nu, self.Do, self.di)

    def build(self) -> None:
        self.port_a = HydraulicPort("hose end a")
        self.port_b = HydraulicPort("hose end b")
        p = self.storage(self.port_a.q + self.port_b.q)
        self.equations(self.port_a.p == p, self.port_b.p == p)
        self.rate("p", high=self.rating("peak_pressure"),
                  rating=f"peak pressure rating of {self.label()}")

    def check(self) -> None:
        Do, di = self.parameter_value("Do"), self.parameter_value("di")
        if Do <= di:
            raise ParameterError(
                f"{self.label()}: parameter 'Do' = {Do!r} [m] must exceed parameter "
                f"'di' = {di!r} [m] (outer diameter larger than inner diameter)")


class LaminarLeakage(PartialFlowElement):
    """A laminar leakage path (thesis eq 2.15): flow proportional to the pressure drop.

    # Parameters
    - `K` [m^3/(s Pa)]: leakage coefficient, >= 0. Default 1.33e-11, the **reconstruction**
      of the thesis's "Leakage 10%" (appendix): 10 % of the maximum flow (280 L/min) leaks at the
      maximum pressure (35 MPa).

    # Ports
    - `port_a`, `port_b`: HydraulicPort; `q` flows from a to b.

    # Equation
        q = K * (port_a.p - port_b.p)
    """

    K = Parameter(0.10 * _THESIS_MAX_FLOW / _THESIS_MAX_PRESSURE, "m3/(s.Pa)",
                  "leakage coefficient", min=0.0)

    def build(self) -> None:
        super().build()
        self.equation(self.q == self.K * self.dp)


class Orifice(PartialFlowElement):
    """A sharp-edged orifice: turbulent flow through a fixed opening, with the square root
    of the pressure drop regularized to a laminar law around zero drop.

    # Parameters
    - `area` [m^2]: opening area, > 0. Default 1.96e-5 (a 5 mm bore).
    - `discharge_coefficient` [1]: in (0, 1]. Default 0.61, the value for a sharp-edged
      orifice at high Reynolds number.
    - `density` [kg/m^3]: oil density, > 0. Default 870 (a mineral oil near 40 degC).
    - `laminar_drop` [Pa]: drop below which the characteristic turns linear, > 0.
      Default 1e4 (0.1 bar), small against working pressures.

    # Ports
    - `port_a`, `port_b`: HydraulicPort; `q` flows from a to b.

    # Equation
        q = discharge_coefficient area sqrt(2 / density) regroot(dp, laminar_drop)
        regroot(x, d) = x / (x^2 + d^2)^(1/4)    (sign(x) sqrt|x| for |x| >> d)

    `regroot` is the regularized root of Modelica.Fluid.Utilities.regRoot: smooth, odd and
    strictly increasing, with slope 1/sqrt(d) at zero drop, so that a node between two
    orifices has a unique pressure and Newton's method a finite Jacobian there.
    """

    area = Parameter(math.pi * 0.0025**2, "m2", "opening area", min=0.0, min_inclusive=False,
                     typical=("0.001 mm2", "10000 mm2"), display_unit="mm2")
    discharge_coefficient = Parameter(0.61, "1", "discharge coefficient", min=0.0, max=1.0,
                                      min_inclusive=False)
    density = Parameter(870.0, "kg/m3", "oil density", min=0.0, min_inclusive=False)
    laminar_drop = Parameter(1.0e4, "Pa", "pressure drop below which the flow is laminar",
                             min=0.0, min_inclusive=False, display_unit="bar")

    def build(self) -> None:
        super().build()
        regularized_root = self.dp / (self.dp**2 + self.laminar_drop**2) ** 0.25
        self.equation(self.q == self.discharge_coefficient * self.area
                      * ca.sqrt(2 / self.density) * regularized_root)


class ReliefValve(PartialFlowElement):
    """A pressure relief valve from `port_a` to `port_b`, opening above its cracking pressure
    with a linear pressure-flow characteristic, rounded off around cracking.

    # Parameters
    - `cracking_pressure` [Pa]: opening pressure difference (35 MPa).
    - `rated_flow` [m^3/s]: flow at `cracking_pressure + pressure_override` (280 L/min).
    - `pressure_override` [Pa]: pressure rise above cracking that passes `rated_flow` (1 MPa).
    - `transition_width` [Pa]: width of the rounded opening (0.1 MPa).

    # Ratings (monitored, not parameters)
    - `rated_pressure` [Pa] (35 MPa), `peak_pressure` [Pa] (40 MPa): assumptions, a valve
      rated for the thesis's circuit; a port pressure above the peak is a warning.

    # Ports
    - `port_a` (inlet, high pressure), `port_b` (outlet).

    # Equation
        q = rated_flow / pressure_override * smooth_ramp(dp - cracking_pressure, width)
              * dp / sqrt(dp^2 + (width / 10)^2)
        smooth_ramp(y, w) = w log(1 + exp(y / w))    (about max(y, 0); exp tails)
        loss_power = q dp  (>= 0)

    The valve is a check valve in reverse: for dp < cracking it passes only the exponentially
    small tail of the ramp (at 1 MPa below cracking, ``rated_flow * 0.1 * e^-10``). The last
    factor (the sign of dp, rounded over a tenth of the width) makes that tail flow with the
    pressure drop, never against it, so the valve never delivers power: without it a make-up
    valve whose line sits just above the tank pressure passed its tail from the tank into
    the line, a negative loss. Above cracking the factor is 1 within 0.5 (width /
    10 / cracking)^2.
    """

    cracking_pressure = Parameter(35.0e6, "Pa", "cracking pressure", min=0.0,
                                  typical=_WORKING_PRESSURES, display_unit="bar")
    rated_flow = Parameter(_THESIS_MAX_FLOW, "m3/s", "flow at full opening",
                           min=0.0, min_inclusive=False, typical=("0.1 L/min", "5000 L/min"),
                           display_unit="L/min")
    pressure_override = Parameter(1.0e6, "Pa", "pressure rise above cracking at rated flow",
                                  min=0.0, min_inclusive=False, display_unit="bar")
    transition_width = Parameter(1.0e5, "Pa", "width of the rounded opening",
                                 min=0.0, min_inclusive=False, display_unit="bar")
    rated_pressure, peak_pressure = _pressure_ratings("valve")

    def build(self) -> None:
        super().build()
        _rate_ports(self, ("port_a", "port_b"))
        opening = smooth_ramp(self.dp - self.cracking_pressure, self.transition_width)
        with_the_drop = self.dp / ca.sqrt(self.dp**2 + (0.1 * self.transition_width)**2)
        self.equation(self.q == self.rated_flow / self.pressure_override * opening
                      * with_the_drop)
        loss = self.variable("loss_power", unit="W", min=0.0, nominal=1.0e3,
                             description="power dissipated in the valve, q dp")
        self.equation(loss == self.q * self.dp)


class CheckValve(ReliefValve):
    """A check valve from `port_a` to `port_b`: it opens when port_a's pressure exceeds
    port_b's by its small cracking pressure, as a relief valve with a low setting.

    Used as a make-up (anti-cavitation) valve from the tank into a line, it keeps the line
    from falling below the tank pressure minus the cracking and override pressures, as real
    circuits do: with the defaults and a tank at 0 Pa gauge the line stays above -0.08 MPa
    gauge (above vacuum) while the valve passes up to its rated flow.

    # Parameters
    - `cracking_pressure` [Pa] (0.03 MPa), `rated_flow` [m^3/s] (280 L/min),
      `pressure_override` [Pa] (0.05 MPa), `transition_width` [Pa] (0.01 MPa):
      see `ReliefValve`.
    """

    cracking_pressure = Parameter(0.03e6, "Pa", "cracking pressure", min=0.0,
                                  typical=("0.01 bar", "20 bar"), display_unit="bar")
    pressure_override = Parameter(0.05e6, "Pa", "pressure rise above cracking at rated flow",
                                  min=0.0, min_inclusive=False, display_unit="bar")
    transition_width = Parameter(1.0e4, "Pa", "width of the rounded opening",
                                 min=0.0, min_inclusive=False, display_unit="bar")


class PressureSource(Component):
    """A fixed pressure (an accumulator, a charge pump, a supply).

    # Parameters
    - `pressure` [Pa]: gauge pressure at the port.

    # Ports
    - `port`: HydraulicPort; any flow is absorbed or supplied.

    # Equation
        port.p = pressure
    """

    pressure = Parameter(0.0, "Pa", "gauge pressure", typical=("0.1 bar", "2000 bar"),
                         display_unit="bar")

    def build(self) -> None:
        self.port = HydraulicPort("pressure port")
        self.equation(self.port.p == self.pressure)


class Tank(PressureSource):
    """A reservoir or the low-pressure (charge) side of a closed circuit: a fixed pressure,
    0 Pa gauge by default (the thesis's return line).

    # Parameters
    - `pressure` [Pa]: tank or charge gauge pressure (0).

    # Ports
    - `port`: HydraulicPort.
    """


class Plug(Component):
    """Closes a hydraulic port on purpose: no flow passes it (a plugged port of a manifold,
    a hose end that leads nowhere). It writes what an unconnected port means, so that
    `compile` does not list the port as left unconnected.

    # Ports
    - `port`: HydraulicPort, at whatever pressure the circuit sets.

    # Equation
        port.q = 0
    """

    def build(self) -> None:
        self.port = HydraulicPort("plugged port")
        self.equation(self.port.q == 0, label="plugged: no flow")


class PressureSensor(Component):
    """Measures the pressure at a port; draws no flow.

    # Ports
    - `port`: HydraulicPort; output `p` [Pa].

    # Equations
        port.q = 0,  p = port.p
    """

    def build(self) -> None:
        self.port = HydraulicPort("measured port")
        self.equation(self.port.q == 0)
        self.output("p", self.port.p, unit="Pa", description="pressure", nominal=1.0e7)


class FlowSensor(PartialFlowElement):
    """Measures the flow through it from `port_a` to `port_b`; no pressure drop.

    # Ports
    - `port_a`, `port_b`: HydraulicPort; outputs `flow` [m^3/s] and `power` [W]
      (hydraulic power ``port_a.p * q`` carried through it).

    # Equations
        dp = 0,  flow = q,  power = port_a.p q
    """

    def build(self) -> None:
        super().build()
        self.equation(self.dp == 0)
        self.output("flow", self.q, unit="m3/s", description="volume flow", nominal=1.0e-3)
        self.output("power", self.port_a.p * self.q, unit="W",
                    description="hydraulic power through the sensor", nominal=1.0e4)


__all__ = [
    "CheckValve", "FlowSensor", "Hose", "LaminarLeakage", "Orifice",
    "PartialCompressibleVolume", "Plug", "PressureSensor", "PressureSource", "ReliefValve",
    "Tank", "Volume",
]
