"""Valves of closed-circuit (reversible) hydrostatic transmissions: the cross-port relief
pair, the loop-flushing shuttle and a proportional 4/3 directional valve.

The make-up (charge) check valves are `CheckValve`s of `hydrocomp.components.lines`, the
charge pump with its charge relief `ChargePump` of `hydrocomp.components.machines`.
Pressures are gauge pressures [Pa]; a flow `q` at a port is positive into the component.
Every valve here dissipates the power that passes it (``loss_power >= 0``).
"""

from __future__ import annotations

import casadi as ca

from ..component import Component, Parameter
from ..ports import HydraulicPort
from .lines import _pressure_ratings, _rate_ports
from .utils import Scalar, smooth_ramp

#: The thesis's maximum flow, 140 cm^3/rev at 2000 rpm [m^3/s] (280 L/min).
_THESIS_MAX_FLOW = 140e-6 * 2000.0 / 60.0


def relief_flow(dp: Scalar, cracking_pressure: Scalar, rated_flow: Scalar,
                pressure_override: Scalar, transition_width: Scalar) -> Scalar:
    """Flow through a relief valve [m^3/s] at the pressure drop `dp` [Pa] across it: the
    characteristic of `ReliefValve`,

        q = rated_flow / pressure_override * smooth_ramp(dp - cracking_pressure, width)
              * dp / sqrt(dp^2 + (width / 10)^2)

    (linear above cracking, rounded over `transition_width`, never against the drop)."""
    opening = smooth_ramp(dp - cracking_pressure, transition_width)
    with_the_drop = dp / ca.sqrt(dp**2 + (0.1 * transition_width)**2)
    return rated_flow / pressure_override * opening * with_the_drop


def orifice_flow(area: Scalar, dp: Scalar, discharge_coefficient: Scalar, density: Scalar,
                 laminar_drop: Scalar) -> Scalar:
    """Turbulent flow through an opening [m^3/s], regularized as `Orifice`:
    ``Cd area sqrt(2/density) dp / (dp^2 + laminar_drop^2)^(1/4)``."""
    return (discharge_coefficient * area * ca.sqrt(2 / density)
            * dp / (dp**2 + laminar_drop**2) ** 0.25)


class CrossPortRelief(Component):
    """The pair of cross-port (high-pressure) relief valves of a closed loop: one from line
    A to line B, one from B to A, with one setting. Whichever line is the high-pressure
    one, its pressure is limited to about the cracking pressure above the other line's.

    # Parameters
    - `cracking_pressure` [Pa]: opening pressure difference (35 MPa, the thesis's circuit
      maximum "Max Pressure 35 MPa" (appendix), read as the relief setting).
    - `rated_flow` [m^3/s]: flow at cracking + override (280 L/min).
    - `pressure_override` [Pa]: (1 MPa), `transition_width` [Pa]: (0.1 MPa), as
      `ReliefValve`.

    # Ratings (monitored, not parameters)
    - `rated_pressure` [Pa] (35 MPa), `peak_pressure` [Pa] (40 MPa), as `ReliefValve`.

    # Ports
    - `port_a`, `port_b`: HydraulicPort, the two loop lines.

    # Variables
    - `q` [m^3/s]: net flow from `port_a` to `port_b`; `dp` [Pa] = port_a.p - port_b.p.

    # Equations
        q = relief_flow(dp) - relief_flow(-dp)      (odd: q(-dp) = -q(dp))
        port_a.q = q,  port_b.q = -q,  loss_power = q dp  (>= 0)
    """

    cracking_pressure = Parameter(35.0e6, "Pa", "cracking pressure", min=0.0,
                                  typical=("1 bar", "2000 bar"), display_unit="bar")
    rated_flow = Parameter(_THESIS_MAX_FLOW, "m3/s", "flow at full opening",
                           min=0.0, min_inclusive=False, typical=("0.1 L/min", "5000 L/min"),
                           display_unit="L/min")
    pressure_override = Parameter(1.0e6, "Pa", "pressure rise above cracking at rated flow",
                                  min=0.0, min_inclusive=False, display_unit="bar")
    transition_width = Parameter(1.0e5, "Pa", "width of the rounded opening",
                                 min=0.0, min_inclusive=False, display_unit="bar")
    rated_pressure, peak_pressure = _pressure_ratings("valve")

    def build(self) -> None:
        self.port_a = HydraulicPort("line A")
        self.port_b = HydraulicPort("line B")
        self.q = self.variable("q", unit="m3/s", nominal=1.0e-3, display_unit="L/min",
                               description="net relief flow from port_a to port_b")
        self.dp = self.variable("dp", unit="Pa", nominal=1.0e7, display_unit="bar",
                                description="pressure drop port_a.p - port_b.p")
        args = (self.cracking_pressure, self.rated_flow, self.pressure_override,
                self.transition_width)
        self.equations(
            self.port_a.q == self.q,
            self.port_b.q == -self.q,
            self.dp == self.port_a.p - self.port_b.p,
            self.q == relief_flow(self.dp, *args) - relief_flow(-self.dp, *args),
        )
        self.output("loss_power", self.q * self.dp, unit="W", min=0.0, nominal=1.0e3,
                    description="power dissipated in the relief valves, q dp")
        _rate_ports(self, ("port_a", "port_b"))


class FlushingValve(Component):
    """A loop-flushing shuttle valve: the pressure difference between the two loop lines
    shifts its spool so that the LOW-pressure line drains through the flushing orifice to
    the tank, exchanging the loop's oil with cooled oil from the charge pump.

    The selection is smooth: the share of the orifice open to line A is
    ``s_a = (1 - tanh((port_a.p - port_b.p) / shift_width)) / 2`` and to line B
    ``s_b = 1 - s_a``, so that within a few `shift_width` of equal pressures both lines
    drain in part, as a centred shuttle does, and beyond it only the low one.

    # Parameters
    - `area` [m^2]: flushing orifice area (3.1e-6, a 2 mm bore: about 9 L/min at 2.5 MPa,
      an assumption sized below the charge pump's 40 L/min).
    - `discharge_coefficient` [1] (0.61), `density` [kg/m^3] (870), `laminar_drop` [Pa]
      (1e4): as `Orifice`.
    - `shift_width` [Pa]: pressure difference over which the shuttle shifts (0.2 MPa).

    # Ratings (monitored, not parameters)
    - `rated_pressure` [Pa] (35 MPa), `peak_pressure` [Pa] (40 MPa), as `ReliefValve`.

    # Ports
    - `port_a`, `port_b`: HydraulicPort, the loop lines; `port_t`: to the tank.

    # Equations
        q_a = s_a orifice(port_a.p - port_t.p),  q_b = s_b orifice(port_b.p - port_t.p)
        orifice(dp) = Cd area sqrt(2 / density) dp / (dp^2 + laminar_drop^2)^(1/4)
        port_a.q = q_a,  port_b.q = q_b,  port_t.q = -(q_a + q_b)
        loss_power = q_a (port_a.p - port_t.p) + q_b (port_b.p - port_t.p)  (>= 0)
    """

    area = Parameter(3.14e-6, "m2", "flushing orifice area", min=0.0, min_inclusive=False,
                     typical=("0.001 mm2", "10000 mm2"), display_unit="mm2")
    discharge_coefficient = Parameter(0.61, "1", "discharge coefficient", min=0.0, max=1.0,
                                      min_inclusive=False)
    density = Parameter(870.0, "kg/m3", "oil density", min=0.0, min_inclusive=False)
    laminar_drop = Parameter(1.0e4, "Pa", "pressure drop below which the flow is laminar",
                             min=0.0, min_inclusive=False, display_unit="bar")
    shift_width = Parameter(2.0e5, "Pa", "pressure difference over which the shuttle shifts",
                            min=0.0, min_inclusive=False, display_unit="bar")
    rated_pressure, peak_pressure = _pressure_ratings("valve")

    def build(self) -> None:
        self.port_a = HydraulicPort("line A")
        self.port_b = HydraulicPort("line B")
        self.port_t = HydraulicPort("to the tank")
        share_a = self.variable("share_a", unit="1", start=0.5, min=0.0, max=1.0,
                                description="share of the orifice open to line A")
        q_a = self.variable("q_a", unit="m3/s", nominal=1.0e-4, display_unit="L/min",
                            description="flushing flow from line A")
        q_b = self.variable("q_b", unit="m3/s", nominal=1.0e-4, display_unit="L/min",
                            description="flushing flow from line B")
        drop_a = self.port_a.p - self.port_t.p
        drop_b = self.port_b.p - self.port_t.p
        args = (self.discharge_coefficient, self.density, self.laminar_drop)
        self.equations(
            share_a == 0.5 * (1 - ca.tanh((self.port_a.p - self.port_b.p) / self.shift_width)),
            q_a == share_a * orifice_flow(self.area, drop_a, *args),
            q_b == (1 - share_a) * orifice_flow(self.area, drop_b, *args),
            self.port_a.q == q_a,
            self.port_b.q == q_b,
            self.port_t.q == -(q_a + q_b),
        )
        self.output("flow", q_a + q_b, unit="m3/s", nominal=1.0e-4,
                    description="flushing flow to the tank")
        self.output("loss_power", q_a * drop_a + q_b * drop_b, unit="W", min=0.0,
                    nominal=1.0e3, description="power dissipated in the flushing orifice")
        _rate_ports(self, ("port_a", "port_b", "port_t"))


class ProportionalDirectionalValve(Component):
    """A proportional 4/3 directional valve (ports P, T, A, B) with a closed centre: the
    spool position s in [-1, 1] opens P->A and B->T for s > 0, P->B and A->T for s < 0,
    each path a turbulent orifice regularized near zero drop as `Orifice`.

    The opening of a path is ``u(s) = smooth_ramp(s - overlap, opening_width) / (1 -
    overlap)``: zero (to exponentially small tails) inside the overlap |s| <= overlap, 1
    at full stroke. A negative overlap is an underlap: all four paths are open in part at
    s = 0 (an open centre).

    # Parameters
    - `max_area` [m^2]: area of each path at full stroke (5e-5, an 8 mm bore: about
      90 L/min at a 1 MPa drop).
    - `overlap` [1]: spool overlap as a fraction of the stroke, in (-1, 1) (0.05).
    - `leak_area` [m^2]: area of each path when closed (1e-9), so that the pressure of a
      port shut in by the spool stays defined.
    - `opening_width` [1]: smoothing width of the opening in spool stroke (0.005: at the
      centre the tail ``opening_width ln(1 + exp(-overlap / opening_width))`` opens 2e-7
      of `max_area`, below the leak area).
    - `discharge_coefficient` [1] (0.61), `density` [kg/m^3] (870), `laminar_drop` [Pa]
      (1e4): as `Orifice`.

    # Ratings (monitored, not parameters)
    - `rated_pressure` [Pa] (35 MPa), `peak_pressure` [Pa] (40 MPa), as `ReliefValve`.

    # Ports
    - `port_p` (supply), `port_t` (tank), `port_a`, `port_b` (work ports).
    - `spool`: RealInput s [1], in [-1, 1].

    # Equations
        A_PA = A_BT = max_area u(s) + leak_area,  A_PB = A_AT = max_area u(-s) + leak_area
        q_PA = orifice(A_PA, p_P - p_A), q_BT = orifice(A_BT, p_B - p_T),
        q_PB = orifice(A_PB, p_P - p_B), q_AT = orifice(A_AT, p_A - p_T)
        orifice(A, dp) = Cd A sqrt(2 / density) dp / (dp^2 + laminar_drop^2)^(1/4)
        port_p.q = q_PA + q_PB,  port_a.q = q_AT - q_PA,  port_b.q = q_BT - q_PB,
        port_t.q = -(q_AT + q_BT),  loss_power = sum of q dp over the paths (>= 0)
    """

    max_area = Parameter(5.0e-5, "m2", "area of a path at full stroke", min=0.0,
                         min_inclusive=False, typical=("0.001 mm2", "10000 mm2"),
                         display_unit="mm2")
    overlap = Parameter(0.05, "1", "spool overlap as a fraction of the stroke",
                        min=-1.0, max=1.0, min_inclusive=False, max_inclusive=False)
    leak_area = Parameter(1.0e-9, "m2", "area of a closed path", min=0.0, display_unit="mm2")
    opening_width = Parameter(0.005, "1", "smoothing width of the opening", min=0.0,
                              min_inclusive=False)
    discharge_coefficient = Parameter(0.61, "1", "discharge coefficient", min=0.0, max=1.0,
                                      min_inclusive=False)
    density = Parameter(870.0, "kg/m3", "oil density", min=0.0, min_inclusive=False)
    laminar_drop = Parameter(1.0e4, "Pa", "pressure drop below which the flow is laminar",
                             min=0.0, min_inclusive=False, display_unit="bar")
    rated_pressure, peak_pressure = _pressure_ratings("valve")

    def opening(self, s: ca.SX) -> ca.SX:
        """The opening u(s) [1] of a path that the spool opens for s > 0."""
        return smooth_ramp(s - self.overlap, self.opening_width) / (1 - self.overlap)

    def build(self) -> None:
        self.port_p = HydraulicPort("supply P")
        self.port_t = HydraulicPort("tank T")
        self.port_a = HydraulicPort("work port A")
        self.port_b = HydraulicPort("work port B")
        s = self.input("spool", unit="1", min=-1.0, max=1.0,
                       description="spool position in [-1, 1] (+: P->A, B->T)")
        forward = self.max_area * self.opening(s) + self.leak_area
        reverse = self.max_area * self.opening(-s) + self.leak_area
        p_p, p_t, p_a, p_b = (self.port_p.p, self.port_t.p, self.port_a.p, self.port_b.p)
        args = (self.discharge_coefficient, self.density, self.laminar_drop)
        flows = {}
        for path, area, drop in (("PA", forward, p_p - p_a), ("BT", forward, p_b - p_t),
                                 ("PB", reverse, p_p - p_b), ("AT", reverse, p_a - p_t)):
            q = self.variable(f"q_{path}", unit="m3/s", nominal=1.0e-3, display_unit="L/min",
                              description=f"flow {path[0]} -> {path[1]}")
            self.equation(q == orifice_flow(area, drop, *args), label=f"q_{path} = orifice")
            flows[path] = (q, drop)
        q_pa, q_bt, q_pb, q_at = (flows[k][0] for k in ("PA", "BT", "PB", "AT"))
        self.equations(
            self.port_p.q == q_pa + q_pb,
            self.port_a.q == q_at - q_pa,
            self.port_b.q == q_bt - q_pb,
            self.port_t.q == -(q_at + q_bt),
        )
        self.output("loss_power", sum(q * drop for q, drop in flows.values()), unit="W",
                    min=0.0, nominal=1.0e3, description="power dissipated in the valve")
        _rate_ports(self, ("port_p", "port_t", "port_a", "port_b"))


__all__ = ["CrossPortRelief", "FlushingValve", "ProportionalDirectionalValve",
           "orifice_flow", "relief_flow"]
