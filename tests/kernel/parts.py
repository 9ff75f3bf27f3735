"""Small generic components used to test the kernel (the real library is hydrocomp.components)."""

from __future__ import annotations

import casadi as ca

from hydrocomp import Component, Flange, HydraulicPort, Parameter, der, time
from hydrocomp.components import IdealGear as LibraryGear


class Inertia(Component):
    J = Parameter(1.0, "kg.m2", "moment of inertia", min=0.0, min_inclusive=False)
    one_node_ports = (("flange_a", "flange_b"),)  # as the library's: a free end is no slip

    def build(self) -> None:
        self.flange_a = Flange()
        self.flange_b = Flange()
        w = self.variable("w", start=0.0, unit="rad/s")
        self.equations(self.flange_a.w == w, self.flange_b.w == w,
                       self.J * der(w) == self.flange_a.tau + self.flange_b.tau)


class Damper(Component):
    """Viscous damper to ground: tau = -b w."""

    b = Parameter(1.0, "N.m.s/rad", "damping", min=0.0)

    def build(self) -> None:
        self.flange = Flange()
        self.equation(self.flange.tau == self.b * self.flange.w)


class TorqueSource(Component):
    torque = Parameter(1.0, "N.m", "driving torque")

    def build(self) -> None:
        self.flange = Flange()
        self.equation(self.flange.tau == -self.torque)


class InputTorque(Component):
    def build(self) -> None:
        self.flange = Flange()
        tau = self.input("torque", unit="N.m")
        self.equation(self.flange.tau == -tau)


class IdealGear(Component):
    ratio = Parameter(1.0, "1", "w_a / w_b", min=0.0, min_inclusive=False)

    def build(self) -> None:
        self.flange_a = Flange()
        self.flange_b = Flange()
        self.equations(self.flange_a.w == self.ratio * self.flange_b.w,
                       self.flange_b.tau == -self.ratio * self.flange_a.tau)


class Volume(Component):
    V = Parameter(1e-3, "m3", "volume", min=0.0, min_inclusive=False)
    beta = Parameter(1e9, "Pa", "bulk modulus", min=0.0, min_inclusive=False)

    def build(self) -> None:
        self.port = HydraulicPort()
        p = self.variable("p", start=0.0, unit="Pa", nominal=1e7)
        self.equations(self.port.p == p, self.V / self.beta * der(p) == self.port.q)


class LaminarRestriction(Component):
    K = Parameter(1e-11, "m3/(s.Pa)", "conductance", min=0.0)

    def build(self) -> None:
        self.port_a = HydraulicPort()
        self.port_b = HydraulicPort()
        self.equations(self.port_a.q == self.K * (self.port_a.p - self.port_b.p),
                       self.port_a.q + self.port_b.q == 0)


class Orifice(Component):
    """Turbulent restriction q = c * dp / sqrt(|dp| + eps): smooth and nonlinear."""

    c = Parameter(1e-6, "m3/(s.Pa^0.5)", "flow coefficient", min=0.0)

    def build(self) -> None:
        self.port_a = HydraulicPort()
        self.port_b = HydraulicPort()
        dp = self.port_a.p - self.port_b.p
        self.equations(self.port_a.q == self.c * dp / ca.sqrt(ca.fabs(dp) + 1e3),
                       self.port_a.q + self.port_b.q == 0)


class Ground(Component):
    """Fixed pressure."""

    p0 = Parameter(0.0, "Pa", "pressure")

    def build(self) -> None:
        self.port = HydraulicPort()
        self.equation(self.port.p == self.p0)


class FlowSource(Component):
    Q = Parameter(1e-4, "m3/s", "flow delivered into port")

    def build(self) -> None:
        self.port = HydraulicPort()
        self.equation(self.port.q == -self.Q)


class BlowUp(Component):
    """x' = x^2 from x(0) = 1 escapes to infinity at t = 1 (x = 1 / (1 - t))."""

    def build(self) -> None:
        x = self.variable("x", start=1.0)
        self.equation(der(x) == x**2)


# ---------------------------------------------------------------------------------------------
# Parts for the differential suite (tests/kernel/circuits.py): library ports and conventions,
# with what the library leaves out on purpose (time in an equation, a gear that reverses).


class SineSpeed(Component):
    """Prescribed motion ``flange.w = w0 + amplitude sin(omega t)``: on an inertia, index
    reduction differentiates a constraint that contains time explicitly (the inertia's
    torque is ``J amplitude omega cos(omega t)``)."""

    w0 = Parameter(10.0, "rad/s", "mean speed")
    amplitude = Parameter(5.0, "rad/s", "amplitude of the speed")
    omega = Parameter(1000.0, "rad/s", "angular frequency of the motion")

    def build(self) -> None:
        self.flange = Flange()
        self.equation(self.flange.w == self.w0 + self.amplitude * ca.sin(self.omega * time))


class SinePressure(Component):
    """``port.p = p0 + amplitude sin(omega t)``: on a node with a volume, a clamped storage
    whose pressure derivative is ``amplitude omega cos(omega t)``."""

    p0 = Parameter(10e6, "Pa", "mean pressure")
    amplitude = Parameter(1e6, "Pa", "amplitude of the pressure")
    omega = Parameter(1000.0, "rad/s", "angular frequency")

    def build(self) -> None:
        self.port = HydraulicPort()
        self.equation(self.port.p == self.p0 + self.amplitude * ca.sin(self.omega * time))


class SineFlow(Component):
    """Delivers ``q0 + amplitude sin(omega t)`` [m^3/s] into its port."""

    q0 = Parameter(1e-4, "m3/s", "mean flow")
    amplitude = Parameter(1e-4, "m3/s", "amplitude of the flow")
    omega = Parameter(1000.0, "rad/s", "angular frequency")

    def build(self) -> None:
        self.port = HydraulicPort()
        self.equation(self.port.q == -(self.q0 + self.amplitude * ca.sin(self.omega * time)))


class RampTorque(Component):
    """A load torque ``tau0 + slope t`` (the library's TorqueSource convention: the flange
    receives minus it)."""

    tau0 = Parameter(0.0, "N.m", "torque at t = 0")
    slope = Parameter(1e4, "N.m/s", "rate of rise")

    def build(self) -> None:
        self.flange = Flange()
        self.equation(self.flange.tau == self.tau0 + self.slope * time)


class SignedGear(LibraryGear):
    """The library's IdealGear with a ratio of either sign (a negative one reverses)."""

    ratio = Parameter(-1.0, "1", "speed ratio flange_a.w / flange_b.w")


class ReversingGear(Component):
    """A gear of ratio exactly -1 written as ``flange_a.w + flange_b.w = 0`` and
    ``flange_a.tau = flange_b.tau`` (lossless: w_a tau_a + w_b tau_b = 0): alias elimination
    substitutes one speed, and with it its derivative, as the negative of the other."""

    def build(self) -> None:
        self.flange_a = Flange()
        self.flange_b = Flange()
        self.equations(self.flange_a.w + self.flange_b.w == 0,
                       self.flange_a.tau == self.flange_b.tau)
