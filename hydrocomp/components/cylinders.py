"""A double-acting hydraulic cylinder: two compressible chambers, a rod on a translational
flange, friction, end stops and internal leakage.

Conventions: the rod position `s` = `flange.s` [m] is the extension, 0 fully retracted and
`stroke` fully extended; chamber A is the piston (cap) side, whose pressure pushes the rod
out (towards positive `s`), chamber B the annulus (rod) side. Flows at `port_a` and
`port_b` are positive into the chambers, as at every hydraulic port. The barrel is fixed to
the ground (the reference of `s`).
"""

from __future__ import annotations

import math

import casadi as ca

from ..component import Component, Parameter, Rating, der
from ..errors import ParameterError
from ..ports import ABSOLUTE_ZERO_GAUGE, HydraulicPort, TranslationalFlange
from .fluids import effective_bulk_modulus
from .lines import CIRCUIT_RATING_SOURCE
from .utils import (
    ASSUMED_PEAK_PRESSURE,
    PEAK_PRESSURE_SOURCE,
    THESIS_MAX_PRESSURE,
    smooth_ramp,
    smooth_sign,
)

#: Default bore and rod of the cylinder: 100 mm and 70 mm, an assumption (a mid-size
#: excavator arm cylinder is of this order); the thesis models no cylinder.
_BORE, _ROD = 0.100, 0.070


class DoubleActingCylinder(Component):
    """A double-acting (differential) cylinder with a rod on one side.

    # Parameters
    - `piston_area` [m^2]: A_A, the bore's area, > 0 (pi/4 (100 mm)^2 = 7.854e-3).
    - `rod_area` [m^2]: the rod's cross-section, in [0, piston_area) (pi/4 (70 mm)^2);
      the annulus area is A_B = piston_area - rod_area.
    - `stroke` [m]: > 0 (1.0).
    - `dead_volume_a`, `dead_volume_b` [m^3]: oil volume of each chamber at its end of the
      stroke (ports, hoses to the valve), > 0 (0.1 L each; an assumption).
    - `K0` [Pa], `m` [1], `air_fraction` [1], `polytropic_index` [1]: the oil, as
      `lines.PartialCompressibleVolume` (1560 MPa, 5.6, 0, 1.4); rigid barrel.
    - `viscous_friction` [N s/m]: b, >= 0 (1000; an assumption).
    - `coulomb_friction` [N]: F_C, >= 0 (200; an assumption).
    - `friction_velocity` [m/s]: v_s, the width over which the Coulomb force changes sign,
      > 0 (1 mm/s).
    - `leakage` [m^3/(s Pa)]: K_L, internal leakage across the piston from A to B, >= 0 (0).
    - `stop_stiffness` [N/m]: c_s, > 0 (1e9), `stop_damping` [N s/m]: d_s, >= 0 (1e6),
      `stop_width` [m]: w_s, the regularization of the contact, > 0 (0.1 mm).

    # Ratings (monitored, not parameters)
    - `rated_pressure` [Pa] (35 MPa), `peak_pressure` [Pa] (40 MPa): assumptions, a
      cylinder rated for the thesis's circuit; a chamber pressure above the peak is a
      warning on the result.

    # Ports
    - `port_a` (piston side), `port_b` (rod side): HydraulicPort.
    - `flange`: TranslationalFlange, the rod end; `flange.s` is the extension s.

    # Variables
    - `p_a`, `p_b` [Pa]: chamber pressures, states (keywords `p_a_start`, `p_b_start`).
    - `v` [m/s]: rod velocity der(s); `V_a`, `V_b` [m^3]: chamber volumes.
    - `friction_force`, `stop_force` [N]; `leakage_flow` [m^3/s] from A to B.

    # Outputs
    - `force` [N]: the force the rod delivers, p_a A_A - p_b A_B - friction - stop force
      (``= -flange.f``).
    - `hydraulic_power` [W] = p_a q_a + p_b q_b, into the cylinder at its ports;
      `mechanical_power` [W] = force v, delivered at the rod.
    - `loss_power` [W] (>= 0): friction, leakage and stop damping.
    - `compression_power` [W]: into the oil's compression, p_a (net inflow of A) + p_b
      (net inflow of B); `stop_spring_power` [W]: into the end stops' springs. So that
      hydraulic_power = mechanical_power + loss_power + compression_power +
      stop_spring_power.

    # Equations
        V_a = dead_volume_a + A_A s,  V_b = dead_volume_b + A_B (stroke - s),  v = der(s)
        q_L = K_L (p_a - p_b)
        der(p_a) = beta(p_a) / V_a (port_a.q - A_A v - q_L)
        der(p_b) = beta(p_b) / V_b (port_b.q + A_B v + q_L)
        friction = b v + F_C sign_s(v),  sign_s(v) = v / sqrt(v^2 + v_s^2)
        x_out = ramp(s - stroke),  x_in = ramp(-s),  ramp(x) = w_s log(1 + exp(x / w_s))
        stop = c_s (x_out - x_in) + d_s v (sigma(s - stroke) + sigma(-s)),
            sigma(x) = 1 / (1 + exp(-x / w_s))  (= d ramp/dx; evaluated as tanh)
        force = p_a A_A - p_b A_B - friction - stop,  flange.f = -force

    beta is the effective bulk modulus of `fluids.effective_bulk_modulus`, as in
    `lines.PartialCompressibleVolume`. The end stops are a stiff spring-damper acting beyond
    [0, stroke], regularized so that the force is smooth: the penetration `ramp` is within
    w_s exp(-d / w_s) of the true one at a distance d from the stop, so that 1 mm inside
    the stroke the stop pushes with c_s w_s e^-10 = 4.5 N at the defaults, and 10 mm inside
    with nothing measurable. In contact the rod rests within a few w_s of the end, where the
    stop's force balances the load: short of the end under less than c_s w_s ln 2 (69 kN at
    the defaults), beyond it under more. The stop damping acts only in contact (weight sigma),
    and may pull the rod briefly as it leaves a stop, as Modelica's ElastoGap without its
    force limit.
    """

    piston_area = Parameter(math.pi / 4 * _BORE**2, "m2", "piston (bore) area A_A",
                            min=0.0, min_inclusive=False, typical=("10 mm2", "2 m2"),
                            display_unit="cm2")
    rod_area = Parameter(math.pi / 4 * _ROD**2, "m2", "rod cross-section",
                         min=0.0, typical=("0 mm2", "2 m2"), display_unit="cm2")
    stroke = Parameter(1.0, "m", "stroke", min=0.0, min_inclusive=False,
                       typical=("1 mm", "20 m"))
    dead_volume_a = Parameter(1.0e-4, "m3", "oil volume of chamber A at s = 0",
                              min=0.0, min_inclusive=False, typical=("0.001 L", "1000 L"),
                              display_unit="L")
    dead_volume_b = Parameter(1.0e-4, "m3", "oil volume of chamber B at s = stroke",
                              min=0.0, min_inclusive=False, typical=("0.001 L", "1000 L"),
                              display_unit="L")
    K0 = Parameter(1.56e9, "Pa", "secant bulk modulus of the oil at zero gauge pressure",
                   min=0.0, min_inclusive=False, typical=("10 MPa", "500 GPa"),
                   display_unit="MPa")
    m = Parameter(5.6, "1", "pressure slope of the secant bulk modulus", min=0.0)
    air_fraction = Parameter(0.0, "1", "entrained air volume fraction at atmospheric pressure",
                             min=0.0, max=1.0, max_inclusive=False)
    polytropic_index = Parameter(1.4, "1", "polytropic index of the entrained air",
                                 min=1.0, max=2.0)
    viscous_friction = Parameter(1.0e3, "N.s/m", "viscous friction coefficient", min=0.0)
    coulomb_friction = Parameter(200.0, "N", "Coulomb friction force", min=0.0)
    friction_velocity = Parameter(1.0e-3, "m/s", "velocity width of the Coulomb friction's "
                                  "sign change", min=0.0, min_inclusive=False)
    leakage = Parameter(0.0, "m3/(s.Pa)", "internal leakage coefficient from A to B",
                        min=0.0)
    stop_stiffness = Parameter(1.0e9, "N/m", "end stop stiffness", min=0.0,
                               min_inclusive=False)
    stop_damping = Parameter(1.0e6, "N.s/m", "end stop damping in contact", min=0.0)
    stop_width = Parameter(1.0e-4, "m", "regularization width of the end stop contact",
                           min=0.0, min_inclusive=False)
    rated_pressure = Rating(THESIS_MAX_PRESSURE, "Pa", "rated (continuous) pressure of the "
                            "cylinder", source=CIRCUIT_RATING_SOURCE,
                            typical=("1 bar", "2000 bar"), display_unit="bar")
    peak_pressure = Rating(ASSUMED_PEAK_PRESSURE, "Pa", "peak (intermittent) pressure of the "
                           "cylinder", source=PEAK_PRESSURE_SOURCE,
                           typical=("1 bar", "2000 bar"), display_unit="bar")

    def __init__(self, name: str | None = None, *, p_a_start: float = 0.0,
                 p_b_start: float = 0.0, **parameters: float) -> None:
        self.p_a_start = float(p_a_start)
        self.p_b_start = float(p_b_start)
        super().__init__(name, **parameters)

    def _chamber(self, label: str, start: float, volume: ca.SX, net_inflow: ca.SX) -> ca.SX:
        p = self.variable(f"p_{label}", start=start, unit="Pa", nominal=1.0e7,
                          min=-ABSOLUTE_ZERO_GAUGE, display_unit="bar",
                          description=f"pressure of chamber {label.upper()} (gauge)")
        beta = effective_bulk_modulus(p, self.K0, self.m, math.inf, self.air_fraction,
                                      self.polytropic_index)
        self.equation(der(p) == beta / volume * net_inflow,
                      label=f"der(p_{label}) = beta(p_{label})/V_{label} * q_in")
        self.rate(f"p_{label}", high=self.rating("peak_pressure"),
                  rating=f"peak pressure rating of {self.label()}")
        return p

    def build(self) -> None:
        self.port_a = HydraulicPort("piston-side chamber A")
        self.port_b = HydraulicPort("rod-side chamber B")
        self.flange = TranslationalFlange("rod end (position = extension)")
        area_a = self.piston_area
        area_b = self.piston_area - self.rod_area
        s = self.flange.s
        v = self.variable("v", unit="m/s", description="rod velocity", nominal=0.1)
        V_a = self.variable("V_a", unit="m3", description="oil volume of chamber A",
                            start=self.parameter_value("dead_volume_a"), nominal=1.0e-3,
                            display_unit="L")
        V_b = self.variable("V_b", unit="m3", description="oil volume of chamber B",
                            start=self.parameter_value("dead_volume_b"), nominal=1.0e-3,
                            display_unit="L")
        q_leak = self.variable("leakage_flow", unit="m3/s", nominal=1.0e-5, display_unit="L/min",
                               description="internal leakage from chamber A to B")
        self.equations(
            v == der(s),
            V_a == self.dead_volume_a + area_a * s,
            V_b == self.dead_volume_b + area_b * (self.stroke - s),
        )
        inflow_a = self.port_a.q - area_a * v - q_leak
        inflow_b = self.port_b.q + area_b * v + q_leak
        p_a = self._chamber("a", self.p_a_start, V_a, inflow_a)
        p_b = self._chamber("b", self.p_b_start, V_b, inflow_b)
        self.equations(self.port_a.p == p_a, self.port_b.p == p_b,
                       q_leak == self.leakage * (p_a - p_b))

        friction = self.variable("friction_force", unit="N", nominal=1.0e3,
                                 description="friction force against the motion")
        self.equation(friction == self.viscous_friction * v + self.coulomb_friction
                      * smooth_sign(v, self.friction_velocity))
        width = self.stop_width
        out, in_ = s - self.stroke, -s
        penetration = smooth_ramp(out, width) - smooth_ramp(in_, width)
        # The logistic written with tanh: 1 / (1 + exp(-x/w)) overflows (and its derivative
        # is inf/inf) far from the stop, where x/w is some -10^4.
        contact = 0.5 * (2 + ca.tanh(out / (2 * width)) + ca.tanh(in_ / (2 * width)))
        spring = self.stop_stiffness * penetration
        damping = self.stop_damping * contact * v
        stop = self.variable("stop_force", unit="N", nominal=1.0e3,
                             description="end stop force against the penetration")
        self.equation(stop == spring + damping)
        force = p_a * area_a - p_b * area_b - friction - stop
        self.equation(self.flange.f == -force)

        self.output("force", force, unit="N", nominal=1.0e4,
                    description="force delivered at the rod, p_a A_A - p_b A_B - friction "
                                "- stop")
        self.output("hydraulic_power", p_a * self.port_a.q + p_b * self.port_b.q, unit="W",
                    nominal=1.0e4, description="hydraulic power into the ports")
        self.output("mechanical_power", force * v, unit="W", nominal=1.0e4,
                    description="mechanical power delivered at the rod")
        self.output("loss_power", friction * v + q_leak * (p_a - p_b) + damping * v,
                    unit="W", nominal=1.0e3, min=0.0,
                    description="power lost to friction, leakage and stop damping")
        self.output("compression_power", p_a * inflow_a + p_b * inflow_b, unit="W",
                    nominal=1.0e3, description="power stored in compressing the oil")
        self.output("stop_spring_power", spring * v, unit="W", nominal=1.0e3,
                    description="power stored in the end stops' springs")

    def check(self) -> None:
        piston, rod = self.parameter_value("piston_area"), self.parameter_value("rod_area")
        if rod >= piston:
            raise ParameterError(
                f"{self.label()}: parameter 'rod_area' = {rod!r} [m2] must be less than "
                f"parameter 'piston_area' = {piston!r} [m2] (the annulus area "
                f"piston_area - rod_area must be positive)")


__all__ = ["DoubleActingCylinder"]
