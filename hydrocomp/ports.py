"""Connectors: the points where components meet.

A connector carries *potential* variables, which are equal in every connector of a connection,
and *flow* variables, which sum to zero over a connection (positive into the component, as in
Modelica). Signal connectors carry one value that flows from a `RealOutput` to `RealInput`s.

| connector       | potential                 | flow                                 |
|-----------------|---------------------------|--------------------------------------|
| `HydraulicPort` | pressure `p` [Pa]         | volume flow `q` [m^3/s] into the part |
| `Flange`        | angular speed `w` [rad/s] | torque `tau` [N m] acting on the part |
| `TranslationalFlange` | position `s` [m]    | force `f` [N] acting on the part     |
| `RealInput`     | `value`                   | none (causal signal)                 |
| `RealOutput`    | `value`                   | none (causal signal)                 |

The rotational flange carries speed rather than angle: hydrostatic drives are speed
controlled, and an angle, where one is wanted, is the integral of a speed (see
`components.mechanics.AngleSensor`).

The translational flange carries the position, as Modelica.Mechanics.Translational's: a
cylinder's chamber volumes and end stops are functions of the rod position, and a speed is
the derivative of a position (see `components.translational`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import casadi as ca

from .variables import Owner, Variable


@dataclass(frozen=True)
class PortField:
    """One variable of a connector: its name, unit, description, start and nominal value,
    and the unit its values are shown in (`Variable.display_unit`)."""

    name: str
    unit: str
    description: str
    start: float = 0.0
    nominal: float = 1.0
    min: float = -math.inf
    max: float = math.inf
    display_unit: str = ""


class Port:
    """Base connector. Subclasses list their potential and flow fields.

    A port belongs to one component; its variables are created when the component registers
    it (by assigning it to an attribute in `build`).
    """

    potentials: ClassVar[tuple[PortField, ...]] = ()
    flows: ClassVar[tuple[PortField, ...]] = ()
    domain: ClassVar[str] = "abstract"

    def __init__(self, description: str = "") -> None:
        self.description = description
        self.name: str | None = None
        self.owner: Owner | None = None
        self.variables: dict[str, Variable] = {}

    # Filled in by Component when the port is attached.
    def _attach(self, owner: Owner, name: str) -> None:
        if self.owner is not None:
            raise ValueError(
                f"port {name!r} of {owner.label()} is already attached to "
                f"{self.owner.label()} as {self.name!r}; create a new port instead"
            )
        self.owner = owner
        self.name = name
        for field in self.potentials + self.flows:
            self.variables[field.name] = Variable(
                name=f"{name}.{field.name}",
                sym=ca.SX.sym(f"{name}.{field.name}"),
                unit=field.unit,
                description=field.description,
                start=field.start,
                nominal=field.nominal,
                owner=owner,
                is_flow=field in self.flows,
                min=field.min,
                max=field.max,
                display_unit=field.display_unit,
            )

    def __getattr__(self, item: str) -> ca.SX:
        variables = self.__dict__.get("variables", {})
        if item in variables:
            return variables[item].sym
        raise AttributeError(f"{type(self).__name__} has no variable {item!r}")

    @property
    def path(self) -> str:
        """Hierarchical name, for instance ``"circuit.pump.port_a"``."""
        if self.owner is None:
            return f"<unattached {type(self).__name__}>"
        return f"{self.owner.path}.{self.name}" if self.owner.path else str(self.name)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.path})"


#: Standard atmosphere [Pa]: a gauge pressure below minus this is below absolute zero.
ABSOLUTE_ZERO_GAUGE = 101325.0


class HydraulicPort(Port):
    """Hydraulic connector: pressure `p` [Pa] and volume flow `q` [m^3/s], positive into the
    component."""

    domain = "hydraulic"
    # Pressures are gauge: below -1 standard atmosphere the oil would be at negative absolute
    # pressure (it cavitates first), which the result monitors report.
    potentials = (PortField("p", "Pa", "pressure (gauge)", start=1.0e5, nominal=1.0e7,
                            min=-ABSOLUTE_ZERO_GAUGE, display_unit="bar"),)
    flows = (PortField("q", "m3/s", "volume flow rate into the component", nominal=1.0e-3,
                       display_unit="L/min"),)


class Flange(Port):
    """Rotational connector: angular speed `w` [rad/s] and torque `tau` [N m] acting on the
    component."""

    domain = "rotational"
    potentials = (PortField("w", "rad/s", "absolute angular speed", nominal=100.0,
                            display_unit="rpm"),)
    flows = (PortField("tau", "N.m", "torque acting on the component", nominal=100.0),)


class TranslationalFlange(Port):
    """Translational connector: position `s` [m] along the axis and force `f` [N] acting on
    the component (positive in the direction of positive `s`), as
    Modelica.Mechanics.Translational.Interfaces.Flange."""

    domain = "translational"
    potentials = (PortField("s", "m", "absolute position", nominal=0.1),)
    flows = (PortField("f", "N", "force acting on the component", nominal=1.0e3),)


class SignalPort(Port):
    """A causal signal: one real value without a flow variable."""

    domain = "signal"

    def __init__(self, description: str = "", unit: str = "", start: float = 0.0,
                 nominal: float = 1.0, min: float = -math.inf,
                 max: float = math.inf) -> None:
        super().__init__(description)
        self.unit = unit
        self.start = start
        self.nominal = nominal
        self.min = float(min)
        self.max = float(max)

    def _attach(self, owner: Owner, name: str) -> None:
        self.potentials = (PortField("value", self.unit, self.description or name,
                                     self.start, self.nominal, self.min, self.max),)
        super()._attach(owner, name)
        # A signal is named by its port alone: "pump.swash_fraction", not "...value".
        self.variables["value"].name = name

    @property
    def value(self) -> ca.SX:
        """The signal's symbol, for use in equations."""
        return self.variables["value"].sym


class RealInput(SignalPort):
    """Signal input `u`: its value is set by whatever drives it."""


class RealOutput(SignalPort):
    """Signal output `y`: its value is set by an equation of its component."""


def compatible(a: Port, b: Port) -> bool:
    """Whether two ports may share a connection (same physical domain)."""
    return a.domain == b.domain
