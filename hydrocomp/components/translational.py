"""Translational mechanics: mass, spring, damper, fixed point, force and position sources,
and sensors, in the sign conventions of Modelica.Mechanics.Translational.

Flanges (`hydrocomp.ports.TranslationalFlange`) carry the absolute position `s` [m] and the
force `f` [N] acting on the component, positive in the direction of positive `s`. A
two-flange element that transmits a force `f` (spring, damper) has ``flange_b.f = f`` and
``flange_a.f = -f``: a positive `f` pulls the two flanges towards each other.

Energies, for the energy accounts a study writes as quadratures of the DAE (see
`hydrocomp.library.excavator._energy_accounts`): a `Mass` has the variables
`kinetic_energy` and `potential_energy` [J], a spring the variable `stored_energy` [J] and a
damper the variable `loss_power` [W] (>= 0). Over any run

    work done on the parts = change of (kinetic + potential + stored) + integral of loss_power
"""

from __future__ import annotations

import math

import casadi as ca

from ..component import Component, Parameter, der
from ..ports import TranslationalFlange
from .sources import PartialSource


class PartialTwoTranslationalFlanges(Component):
    """Two translational flanges.

    # Ports
    - `flange_a`, `flange_b`: TranslationalFlange (position `s` [m], force `f` [N] acting
      on the part).
    """

    def build(self) -> None:
        self.flange_a = TranslationalFlange("flange a")
        self.flange_b = TranslationalFlange("flange b")


class PartialCompliantTranslational(PartialTwoTranslationalFlanges):
    """Two flanges with a force through the element and no mass between them
    (Modelica.Mechanics.Translational.Interfaces.PartialCompliant).

    # Variables
    - `f` [N]: force through the element (``flange_b.f = f``, ``flange_a.f = -f``); positive
      when the element pulls its flanges together (a stretched spring).
    - `s_rel` [m]: relative position ``flange_b.s - flange_a.s``.
    """

    def build(self) -> None:
        super().build()
        self.f = self.variable("f", unit="N", description="force through the element",
                               nominal=1.0e3)
        self.s_rel = self.variable("s_rel", unit="m", description="relative position "
                                   "flange_b.s - flange_a.s", nominal=0.1)
        self.equations(
            self.flange_b.f == self.f,
            self.flange_a.f == -self.f,
            self.s_rel == self.flange_b.s - self.flange_a.s,
        )

    def relative_velocity(self) -> ca.SX:
        """der(s_rel), written as der(flange_b.s) - der(flange_a.s): differentiating the
        flanges' positions, not `s_rel`, leaves the choice of states to the masses (a mass's
        `s` is the state, not the damper's `s_rel` it is an alias of, so that
        ``initial={"mass.s": ...}`` names a state)."""
        return der(self.flange_b.s) - der(self.flange_a.s)


class Mass(PartialTwoTranslationalFlanges):
    """A rigid sliding mass (a cylinder's rod with its load reflected to the rod).

    # Parameters
    - `m` [kg]: mass, > 0.
    - `g` [m/s^2]: acceleration of gravity acting towards negative `s` (0: motion in a
      horizontal plane, gravity-free; 9.80665 for a mass moving vertically with `s`
      upwards; g sin(angle) on an incline).

    # Ports
    - `flange_a`, `flange_b`: TranslationalFlange, both at the position `s` (the mass has no
      length); with one connected, the other may stay open (a free end).

    # Variables
    - `s` [m] and `v` [m/s]: position and velocity, the states (keywords `s_start`,
      `v_start`).
    - `kinetic_energy` = m v^2 / 2 and `potential_energy` = m g s [J].

    # Equations
        flange_a.s = flange_b.s = s,  der(s) = v,  m der(v) = flange_a.f + flange_b.f - m g
    """

    m = Parameter(1.0, "kg", "mass", min=0.0, min_inclusive=False)
    g = Parameter(0.0, "m/s2", "acceleration of gravity towards negative s (0: none)",
                  typical=("-10 m/s2", "10 m/s2"))
    one_node_ports = (("flange_a", "flange_b"),)

    def __init__(self, name: str | None = None, *, s_start: float = 0.0,
                 v_start: float = 0.0, **parameters: float) -> None:
        self.s_start = float(s_start)
        self.v_start = float(v_start)
        super().__init__(name, **parameters)

    def build(self) -> None:
        super().build()
        s = self.variable("s", start=self.s_start, unit="m", description="position",
                          nominal=0.1)
        v = self.variable("v", start=self.v_start, unit="m/s", description="velocity",
                          nominal=0.1)
        self.equations(
            self.flange_a.s == s,
            self.flange_b.s == s,
            der(s) == v,
            self.m * der(v) == self.flange_a.f + self.flange_b.f - self.m * self.g,
        )
        kinetic = self.variable("kinetic_energy", unit="J", nominal=1.0e3, min=0.0,
                                description="kinetic energy m v^2 / 2")
        potential = self.variable("potential_energy", unit="J", nominal=1.0e3,
                                  description="potential energy m g s in the gravity field")
        self.equations(kinetic == 0.5 * self.m * v**2, potential == self.m * self.g * s)


class Spring(PartialCompliantTranslational):
    """A linear spring between two flanges.

    # Parameters
    - `c` [N/m]: stiffness, > 0.
    - `s_rel0` [m]: unstretched length (0).

    # Ports
    - `flange_a`, `flange_b`: TranslationalFlange.

    # Variables
    - `stored_energy` [J]: c (s_rel - s_rel0)^2 / 2.

    # Equations
        f = c (s_rel - s_rel0),  flange_b.f = f,  flange_a.f = -f
    """

    c = Parameter(1.0e4, "N/m", "spring stiffness", min=0.0, min_inclusive=False)
    s_rel0 = Parameter(0.0, "m", "unstretched spring length")

    def build(self) -> None:
        super().build()
        self.equation(self.f == self.c * (self.s_rel - self.s_rel0))
        stored = self.variable("stored_energy", unit="J", nominal=1.0e3, min=0.0,
                               description="elastic energy c (s_rel - s_rel0)^2 / 2")
        self.equation(stored == 0.5 * self.c * (self.s_rel - self.s_rel0) ** 2)


class TranslationalDamper(PartialCompliantTranslational):
    """A linear (viscous) damper between two flanges.

    # Parameters
    - `d` [N s/m]: damping coefficient, >= 0.

    # Ports
    - `flange_a`, `flange_b`: TranslationalFlange.

    # Variables
    - `v_rel` [m/s]: relative velocity der(s_rel).
    - `loss_power` [W]: f v_rel = d v_rel^2 (>= 0).

    # Equations
        v_rel = der(s_rel),  f = d v_rel,  flange_b.f = f,  flange_a.f = -f
    """

    d = Parameter(0.0, "N.s/m", "damping coefficient", min=0.0)

    def build(self) -> None:
        super().build()
        v_rel = self.variable("v_rel", unit="m/s", description="relative velocity",
                              nominal=0.1)
        self.equations(v_rel == self.relative_velocity(), self.f == self.d * v_rel)
        loss = self.variable("loss_power", unit="W", nominal=1.0e3, min=0.0,
                             description="power dissipated, d v_rel^2")
        self.equation(loss == self.f * v_rel)


class SpringDamper(PartialCompliantTranslational):
    """A linear spring and damper in parallel between two flanges.

    # Parameters
    - `c` [N/m]: stiffness, > 0; `s_rel0` [m]: unstretched length (0).
    - `d` [N s/m]: damping coefficient, >= 0.

    # Ports
    - `flange_a`, `flange_b`: TranslationalFlange.

    # Variables
    - `v_rel` [m/s]: der(s_rel); `stored_energy` [J] = c (s_rel - s_rel0)^2 / 2;
      `loss_power` [W] = d v_rel^2.

    # Equations
        v_rel = der(s_rel),  f = c (s_rel - s_rel0) + d v_rel
    """

    c = Parameter(1.0e4, "N/m", "spring stiffness", min=0.0, min_inclusive=False)
    s_rel0 = Parameter(0.0, "m", "unstretched spring length")
    d = Parameter(0.0, "N.s/m", "damping coefficient", min=0.0)

    def build(self) -> None:
        super().build()
        v_rel = self.variable("v_rel", unit="m/s", description="relative velocity",
                              nominal=0.1)
        self.equations(v_rel == self.relative_velocity(),
                       self.f == self.c * (self.s_rel - self.s_rel0) + self.d * v_rel)
        stored = self.variable("stored_energy", unit="J", nominal=1.0e3, min=0.0,
                               description="elastic energy c (s_rel - s_rel0)^2 / 2")
        loss = self.variable("loss_power", unit="W", nominal=1.0e3, min=0.0,
                             description="power dissipated, d v_rel^2")
        self.equations(stored == 0.5 * self.c * (self.s_rel - self.s_rel0) ** 2,
                       loss == self.d * v_rel**2)


class FixedPosition(Component):
    """A flange fixed to the ground at a position (a cylinder's mounting, a wall).

    # Parameters
    - `s0` [m]: the fixed position (0).

    # Ports
    - `flange`: TranslationalFlange at rest; it takes whatever force acts on it.

    # Equation
        flange.s = s0
    """

    s0 = Parameter(0.0, "m", "fixed position")

    def build(self) -> None:
        self.flange = TranslationalFlange("fixed flange")
        self.equation(self.flange.s == self.s0)


class ForceSource(PartialSource):
    """Applies a driving force to a flange (Modelica.Mechanics.Translational.Sources.Force).

    A positive `force` pushes the connected part towards positive `s` (unlike
    `TorqueSource`, whose positive torque is a load against the rotation). In the flange
    convention the force acting on the source is ``-force``.

    # Parameters
    - `force` [N]: used unless a table or input is chosen (0).

    # Configuration (keywords)
    - `table`: a `TimeTable` of the force; `use_input`: a RealInput ``force_input`` [N].

    # Ports
    - `flange`: the driven flange.

    # Equation
        flange.f = -force
    """

    force = Parameter(0.0, "N", "driving force in the direction of positive s")

    def build(self) -> None:
        self.flange = TranslationalFlange("driven flange")
        f = self.prescribed("force", "N", "driving force", nominal=1.0e3)
        self.equation(self.flange.f == -f)


#: Modelica.Mechanics.Translational.Sources.Position's critically damped filter: the
#: coefficients af, bf of a second-order Bessel filter.
_BESSEL_AF = 1.3617
_BESSEL_BF = 0.6180


class PositionSource(PartialSource):
    """Moves a flange along a prescribed position, as Modelica's Translational.Sources.Position.

    With ``exact=False`` (the default) the flange follows the reference through a
    second-order Bessel filter of cut-off `f_crit`, so that it has a velocity and an
    acceleration of its own: it may drive a `Mass` from a table or an input (the kernel
    then differentiates the flange's constraint, never the reference). With ``exact=True``
    the flange is at the reference itself: use it to drive compliant parts (a spring), or a
    mass at a constant position.

    # Parameters
    - `position` [m]: the reference, used unless a table or input is chosen (0).
    - `f_crit` [Hz]: cut-off frequency of the filter, > 0 (50).

    # Configuration (keywords)
    - `table`: a `TimeTable` of the reference; `use_input`: a RealInput
      ``position_input`` [m]; `exact`: see above; `s_start`: the filter's starting position.

    # Ports
    - `flange`: the driven flange; the source supplies whatever force it takes.

    # Variables (``exact=False``)
    - `s` [m], `v` [m/s]: the filter's position and velocity, states; `a` [m/s^2].

    # Equations
        exact:      flange.s = position
        filtered:   flange.s = s,  der(s) = v,  der(v) = a,
                    a = ((position - s) w_c - af v) w_c / bf,  w_c = 2 pi f_crit
                    (af = 1.3617, bf = 0.6180)
    """

    position = Parameter(0.0, "m", "reference position")
    f_crit = Parameter(50.0, "Hz", "cut-off frequency of the position filter",
                       min=0.0, min_inclusive=False)

    def __init__(self, name: str | None = None, *, exact: bool = False, s_start: float = 0.0,
                 **options: object) -> None:
        self.exact = bool(exact)
        self.s_start = float(s_start)
        super().__init__(name, **options)  # type: ignore[arg-type]

    def build(self) -> None:
        self.flange = TranslationalFlange("driven flange")
        reference = self.prescribed("position", "m", "reference position", nominal=0.1)
        if self.exact:
            self.equation(self.flange.s == reference)
            return
        s = self.variable("s", start=self.s_start, unit="m", nominal=0.1,
                          description="filtered position")
        v = self.variable("v", unit="m/s", nominal=0.1, description="filtered velocity")
        a = self.variable("a", unit="m/s2", nominal=1.0, description="filtered acceleration")
        w_c = 2 * math.pi * self.f_crit
        self.equations(
            self.flange.s == s,
            der(s) == v,
            der(v) == a,
            a == ((reference - s) * w_c - _BESSEL_AF * v) * (w_c / _BESSEL_BF),
        )


class PositionSensor(Component):
    """Measures the position of a flange; applies no force.

    # Ports
    - `flange`; output `s` [m].

    # Equations
        flange.f = 0,  s = flange.s
    """

    def build(self) -> None:
        self.flange = TranslationalFlange("measured flange")
        self.equation(self.flange.f == 0)
        self.output("s", self.flange.s, unit="m", description="position", nominal=0.1)


class VelocitySensor(Component):
    """Measures the velocity of a flange; applies no force.

    # Ports
    - `flange`; output `v` [m/s].

    # Equations
        flange.f = 0,  v = der(flange.s)
    """

    def build(self) -> None:
        self.flange = TranslationalFlange("measured flange")
        self.equation(self.flange.f == 0)
        self.output("v", der(self.flange.s), unit="m/s", description="velocity",
                    nominal=0.1)


class ForceSensor(PartialTwoTranslationalFlanges):
    """Measures the force passed from `flange_a` to `flange_b`; rigid and massless.

    # Ports
    - `flange_a`, `flange_b`; output `force` [N] = flange_a.f: positive when the part at
      `flange_a` pushes, through the sensor, the part at `flange_b` towards positive `s`.

    # Equations
        flange_a.s = flange_b.s,  flange_a.f + flange_b.f = 0,  force = flange_a.f
    """

    def build(self) -> None:
        super().build()
        self.equations(self.flange_a.s == self.flange_b.s,
                       self.flange_a.f + self.flange_b.f == 0)
        self.output("force", self.flange_a.f, unit="N", description="force", nominal=1.0e3)


__all__ = [
    "FixedPosition", "ForceSensor", "ForceSource", "Mass", "PartialCompliantTranslational",
    "PartialTwoTranslationalFlanges", "PositionSensor", "PositionSource", "Spring",
    "SpringDamper", "TranslationalDamper", "VelocitySensor",
]
