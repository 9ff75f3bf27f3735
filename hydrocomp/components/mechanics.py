"""Rotational mechanics: inertia, damper, gear, fixed support, and mechanical sensors.

Flanges carry the speed `w` [rad/s] and the torque `tau` [N m] acting on the component
(positive into it). An angle, where one is wanted, is the integral of a speed: `AngleSensor`.
"""

from __future__ import annotations

from ..component import Component, Parameter, der
from ..ports import Flange
from .utils import PartialCompliantFlanges, PartialTwoFlanges


class Inertia(PartialTwoFlanges):
    """A rigid rotating inertia (the motor shaft with the reflected upper structure: thesis
    eq 2.7, J_eq = 7.2579 kg m^2).

    # Parameters
    - `J` [kg m^2]: moment of inertia, > 0.

    # Ports
    - `flange_a`, `flange_b`: Flange, both at the speed `w`; with one connected, the other
      may stay open (a free shaft end) without being listed as unconnected.

    # Variables
    - `w` [rad/s]: angular speed, the state.

    # Equations
        flange_a.w = flange_b.w = w,  J der(w) = flange_a.tau + flange_b.tau

    Prescribing the speed of an inertia (a `SpeedSource` on it) differentiates this equation
    (an index problem the kernel reduces); drive an inertia by a torque or a motor instead.
    """

    J = Parameter(1.0, "kg.m2", "moment of inertia", min=0.0, min_inclusive=False)
    # Both flanges turn at the one speed: with one connected the other is a free shaft end.
    one_node_ports = (("flange_a", "flange_b"),)

    def __init__(self, name: str | None = None, *, w_start: float = 0.0,
                 **parameters: float) -> None:
        self.w_start = float(w_start)
        super().__init__(name, **parameters)

    def build(self) -> None:
        super().build()
        w = self.variable("w", start=self.w_start, unit="rad/s", description="angular speed",
                          nominal=100.0, display_unit="rpm")
        self.equations(
            self.flange_a.w == w,
            self.flange_b.w == w,
            self.J * der(w) == self.flange_a.tau + self.flange_b.tau,
        )


class Damper(PartialCompliantFlanges):
    """A linear rotational damper between two flanges (viscous friction b_eq of eq 2.7 when
    `flange_b` is `Fixed`).

    # Parameters
    - `d` [N m s/rad]: damping coefficient, >= 0.

    # Ports
    - `flange_a`, `flange_b`: Flange.

    # Equations
        tau = d (flange_b.w - flange_a.w),  flange_b.tau = tau,  flange_a.tau = -tau
    """

    d = Parameter(0.0, "N.m.s/rad", "damping coefficient", min=0.0)

    def build(self) -> None:
        super().build()
        self.equation(self.tau == self.d * self.w_rel)


class IdealGear(PartialTwoFlanges):
    """A lossless gear (the excavator's swing reduction, 166:1).

    # Parameters
    - `ratio` [1]: ``flange_a.w / flange_b.w``, > 0.

    # Ports
    - `flange_a` (input, fast side), `flange_b` (output, slow side).

    # Equations
        flange_a.w = ratio flange_b.w,  flange_b.tau = -ratio flange_a.tau
    """

    ratio = Parameter(166.0, "1", "speed ratio flange_a.w / flange_b.w",
                      min=0.0, min_inclusive=False)

    def build(self) -> None:
        super().build()
        self.equations(
            self.flange_a.w == self.ratio * self.flange_b.w,
            self.flange_b.tau == -self.ratio * self.flange_a.tau,
        )


class Fixed(Component):
    """A flange fixed to the ground.

    # Ports
    - `flange`: Flange at rest.

    # Equation
        flange.w = 0
    """

    def build(self) -> None:
        self.flange = Flange("fixed flange")
        self.equation(self.flange.w == 0)


class FreeEnd(Component):
    """Leaves a flange free on purpose: no torque acts on it (a shaft end that drives
    nothing). It writes what an unconnected flange means, so that `compile` does not list
    the flange as left unconnected.

    # Ports
    - `flange`: Flange, turning at whatever speed the drive sets.

    # Equation
        flange.tau = 0
    """

    def build(self) -> None:
        self.flange = Flange("free flange")
        self.equation(self.flange.tau == 0, label="free end: no torque")


class SpeedSensor(Component):
    """Measures the speed of a flange; applies no torque.

    # Ports
    - `flange`; output `w` [rad/s].

    # Equations
        flange.tau = 0,  w = flange.w
    """

    def build(self) -> None:
        self.flange = Flange("measured flange")
        self.equation(self.flange.tau == 0)
        self.output("w", self.flange.w, unit="rad/s", description="angular speed",
                    nominal=100.0)


class AngleSensor(Component):
    """Measures the angle turned by a flange by integrating its speed.

    # Ports
    - `flange`; output `angle` [rad].

    # Variables
    - `phi` [rad]: the angle, a state starting at 0.

    # Equations
        flange.tau = 0,  der(phi) = flange.w,  angle = phi
    """

    def build(self) -> None:
        self.flange = Flange("measured flange")
        phi = self.variable("phi", start=0.0, unit="rad", description="angle", display_unit="deg")
        self.equations(self.flange.tau == 0, der(phi) == self.flange.w)
        self.output("angle", phi, unit="rad", description="angle")


class TorqueSensor(PartialTwoFlanges):
    """Measures the torque passed from `flange_a` to `flange_b`; rigid and massless.

    # Ports
    - `flange_a`, `flange_b`; output `torque` [N m] = flange_a.tau.

    # Equations
        flange_a.w = flange_b.w,  flange_a.tau + flange_b.tau = 0,  torque = flange_a.tau
    """

    def build(self) -> None:
        super().build()
        self.equations(self.flange_a.w == self.flange_b.w,
                       self.flange_a.tau + self.flange_b.tau == 0)
        self.output("torque", self.flange_a.tau, unit="N.m", description="torque",
                    nominal=100.0)


class PowerSensor(TorqueSensor):
    """Measures the power passed from `flange_a` to `flange_b`.

    # Ports
    - `flange_a`, `flange_b`; outputs `torque` [N m] and `power` [W] = flange_a.tau w.
    """

    def build(self) -> None:
        super().build()
        self.output("power", self.flange_a.tau * self.flange_a.w, unit="W",
                    description="mechanical power", nominal=1.0e4)


__all__ = [
    "AngleSensor", "Damper", "Fixed", "FreeEnd", "IdealGear", "Inertia", "PowerSensor",
    "SpeedSensor", "TorqueSensor",
]
