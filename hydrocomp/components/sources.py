"""Sources (prescribed speed, torque and flow) and signal blocks.

A source's quantity comes from one of three places, chosen at construction:

- a parameter (the default): ``SpeedSource("prime_mover", speed=209.44)``, tunable at
  simulation time like any parameter;
- a time table: ``SpeedSource("prime_mover", table=TimeTable(t, w))``, fed by the simulator;
- a signal input: ``SpeedSource("prime_mover", use_input=True)`` creates a RealInput
  ``speed_input`` (connect a controller, or leave it open to make it a model input).
"""

from __future__ import annotations

import math

import casadi as ca

from ..component import Component, Parameter, TimeTable, der
from ..ports import Flange, HydraulicPort


class PartialSource(Component):
    """A component whose prescribed quantity is a parameter, a time table or an input.

    # Configuration (keywords)
    - `table`: a `TimeTable` of the quantity, or None.
    - `use_input`: create a RealInput ``<quantity>_input`` instead.
    """

    def __init__(self, name: str | None = None, *, table: TimeTable | None = None,
                 use_input: bool = False, **parameters: float) -> None:
        if table is not None and use_input:
            raise ValueError(f"{type(self).__name__} {name!r}: give a table or use_input, "
                             f"not both")
        if table is not None and not isinstance(table, TimeTable):
            raise TypeError(f"{type(self).__name__} {name!r}: table must be a TimeTable, "
                            f"got {table!r}")
        self.table = table
        self.use_input = use_input
        super().__init__(name, **parameters)

    def prescribed(self, quantity: str, unit: str, description: str,
                   nominal: float = 1.0) -> ca.SX:
        """The prescribed value: parameter `quantity`, table ``<quantity>_table`` or input
        ``<quantity>_input``."""
        if self.table is not None:
            return self.time_table(f"{quantity}_table", self.table, unit=unit,
                                   description=description)
        if self.use_input:
            return self.input(f"{quantity}_input", unit=unit, description=description,
                              nominal=nominal)
        return getattr(self, quantity)


class SpeedSource(PartialSource):
    """Drives a flange at a prescribed speed (a prime mover at constant or scheduled speed).

    # Parameters
    - `speed` [rad/s]: used unless a table or input is chosen (2000 rpm). A bare number
      beyond 6000 rpm that is plausible in rpm (``speed=2000``) is a `UnitSlipWarning`;
      write ``speed="2000 rpm"``.

    # Ports
    - `flange`: the driven flange; the source supplies whatever torque it takes.
    - `speed_input`: RealInput [rad/s] with ``use_input=True``.

    # Equation
        flange.w = speed

    Prescribing the speed of an `Inertia` differentiates the inertia's equation (an index
    problem); drive a pump shaft, or an inertia through a torque.
    """

    # typical: an assumption, prime movers of hydrostatic drives turn below 6000 rpm; a bare
    # 2000 [rad/s] (19,099 rpm) is then taken for a slip from "2000 rpm".
    speed = Parameter(2000 * math.pi / 30, "rad/s", "prescribed speed",
                      typical=("-6000 rpm", "6000 rpm"), display_unit="rpm")

    def build(self) -> None:
        self.flange = Flange("driven flange")
        w = self.prescribed("speed", "rad/s", "prescribed speed", nominal=100.0)
        self.equation(self.flange.w == w)


class TorqueSource(PartialSource):
    """Applies a load torque to a flange.

    A positive `torque` is a *load*: it acts against positive rotation of the flange it is
    connected to (the excavator's T_load at the motor shaft, thesis eq 2.7). In the flange
    convention the torque acting on the source is ``+torque``, so the connected part
    receives ``-torque``.

    # Parameters
    - `torque` [N m]: used unless a table or input is chosen (0).

    # Ports
    - `flange`: the loaded flange.
    - `torque_input`: RealInput [N m] with ``use_input=True``.

    # Equation
        flange.tau = torque
    """

    torque = Parameter(0.0, "N.m", "load torque")

    def build(self) -> None:
        self.flange = Flange("loaded flange")
        tau = self.prescribed("torque", "N.m", "load torque", nominal=100.0)
        self.equation(self.flange.tau == tau)


class FlowSource(PartialSource):
    """Delivers a prescribed volume flow into the connected circuit (from a reservoir).

    # Parameters
    - `flow` [m^3/s]: flow delivered, used unless a table or input is chosen (0).

    # Ports
    - `port`: HydraulicPort; the pressure is whatever the circuit sets.
    - `flow_input`: RealInput [m^3/s] with ``use_input=True``.

    # Equation
        port.q = -flow
    """

    flow = Parameter(0.0, "m3/s", "delivered volume flow",
                     typical=("-5000 L/min", "5000 L/min"),  # an assumption, for unit slips
                     display_unit="L/min")

    def build(self) -> None:
        self.port = HydraulicPort("delivery port")
        q = self.prescribed("flow", "m3/s", "delivered volume flow", nominal=1.0e-3)
        self.equation(self.port.q == -q)


class Constant(Component):
    """A constant signal.

    # Parameters
    - `k`: the value.

    # Ports
    - `y`: RealOutput, ``y = k``.
    """

    k = Parameter(1.0, "", "constant value")

    def build(self) -> None:
        self.output("y", self.k, description="constant value")


class TableSource(Component):
    """A signal given by a time table (a work cycle's desired speed or load torque).

    # Configuration (keywords)
    - `unit`: of the signal (documentation).
    - `table`: a `TimeTable` (linear or hold interpolation, held beyond its ends).

    # Ports
    - `y`: RealOutput, the table's value at the current time.
    """

    def __init__(self, name: str | None = None, *, table: TimeTable,
                 unit: str = "") -> None:
        if not isinstance(table, TimeTable):
            raise TypeError(f"TableSource {name!r}: table must be a TimeTable, got {table!r}")
        self.table = table
        self.unit = unit
        super().__init__(name)

    def build(self) -> None:
        value = self.time_table("value", self.table, unit=self.unit)
        self.output("y", value, unit=self.unit, description="table value")


class Integrator(Component):
    """Integrates a signal: energies from powers, angles from speeds.

    # Parameters
    - `k`: gain (1).

    # Configuration (keywords)
    - `unit`: of the integral, e.g. "J" for an energy; `nominal`: its typical size.

    # Ports
    - `u`: RealInput; `y`: RealOutput.

    # Variables
    - `integral`: the state, starting at 0 (set another value with ``initial=``).

    # Equations
        der(integral) = k u,  y = integral
    """

    k = Parameter(1.0, "", "gain")

    def __init__(self, name: str | None = None, *, unit: str = "", nominal: float = 1.0,
                 **parameters: float) -> None:
        self.unit = unit
        self.nominal = nominal
        super().__init__(name, **parameters)

    def build(self) -> None:
        u = self.input("u", unit="", description="integrand")
        integral = self.variable("integral", start=0.0, unit=self.unit,
                                 description="integral of k u", nominal=self.nominal)
        self.equation(der(integral) == self.k * u)
        self.output("y", integral, unit=self.unit, description="integral of k u",
                    nominal=self.nominal)


__all__ = [
    "Constant", "FlowSource", "Integrator", "PartialSource", "SpeedSource", "TableSource",
    "TorqueSource",
]
