"""Axial-piston pumps and motors with efficiency laws (thesis eqs 2.3-2.9, MODEL.md sections 2-3).

Conventions common to all machines:

- `port_a` is the inlet and `port_b` the outlet; `q` flows from `port_a` to `port_b`.
- `dp` is the pressure difference in the direction of work: the pump's pressure rise
  ``port_b.p - port_a.p``, the motor's pressure drop ``port_a.p - port_b.p``.
- The swash fraction x = alpha / alpha_max of the thesis's machines is in [0, 1]: flow is
  one-way, as in the thesis (the equations stay defined for slightly negative x). The
  four-quadrant machines of closed circuits (`OverCenterPump`, `OverCenterMotor`,
  `FourQuadrantMotor`, `ChargePump`) take x in [-1, 1] and a `MachineLossLaw` instead of an
  efficiency law: leakage from high to low pressure, friction against the motion, whichever
  way the power flows.
- `flange.tau` is the torque acting *on* the machine: the pump absorbs ``tau = torque``,
  the motor delivers ``torque``, so ``flange.tau = -torque``.
- The efficiency law is evaluated through a `Regularization` (see
  `hydrocomp.components.efficiency`): the losses are a leakage flow from high to low
  pressure and a friction torque against the motion, so ``loss_power >= 0`` at every
  operating point, including P -> 0 and w -> 0, slightly negative speeds and pressures.

Powers [W], as outputs: `shaft_power = torque * w`, `hydraulic_power = q * dp`,
`loss_power = leakage * dp + friction_torque * w`. For a pump
``shaft_power = hydraulic_power + loss_power``, for a motor
``hydraulic_power = shaft_power + loss_power``.
"""

from __future__ import annotations

import math

import casadi as ca

from ..component import Component, Parameter, Rating
from ..ports import Flange, HydraulicPort
from .efficiency import (
    DEFAULT_REGULARIZATION,
    FOUR_QUADRANT_LAW,
    THESIS_MOTOR_LAW,
    THESIS_PUMP_LAW,
    EfficiencyLaw,
    MachineLossLaw,
    Regularization,
)
from .utils import (
    ASSUMED_PEAK_PRESSURE,
    PEAK_PRESSURE_SOURCE,
    RATED_PRESSURE_SOURCE,
    THESIS_MAX_PRESSURE,
)
from .valves import relief_flow

#: 140 cm^3/rev, the thesis's pump and motor, in m^3/rad.
THESIS_DISPLACEMENT = 140e-6 / (2 * math.pi)


class PartialDisplacementMachine(Component):
    """What every displacement machine declares: its displacement, swash angle and oil
    viscosity, and its datasheet ratings with the operating envelope they give (see
    `PartialMachine` for the parameters and ratings)."""

    # The typical ranges (assumptions: wide bounds of hydrostatic practice) only serve to
    # catch a bare number typed in another unit; they are no valid range.
    displacement = Parameter(THESIS_DISPLACEMENT, "m3/rad", "maximum displacement",
                             min=0.0, min_inclusive=False,
                             typical=("0.1 cm3/rev", "10000 cm3/rev"), display_unit="cm3/rev")
    max_swash_angle = Parameter(math.radians(17.0), "rad", "swash angle at full displacement",
                                min=0.0, max=math.pi / 2, min_inclusive=False,
                                max_inclusive=False, typical=("2 deg", "45 deg"),
                                display_unit="deg")
    viscosity = Parameter(0.018, "Pa.s", "dynamic viscosity of the oil",
                          min=0.0, min_inclusive=False, typical=("0.5 cP", "2000 cP"),
                          display_unit="mPa.s")

    rated_pressure = Rating(THESIS_MAX_PRESSURE, "Pa", "rated (continuous) pressure",
                            source=RATED_PRESSURE_SOURCE, typical=("1 bar", "2000 bar"),
                            display_unit="bar")
    peak_pressure = Rating(ASSUMED_PEAK_PRESSURE, "Pa", "peak (intermittent) pressure",
                           source=PEAK_PRESSURE_SOURCE, typical=("1 bar", "2000 bar"),
                           display_unit="bar")
    rated_speed = Rating(
        "3000 rpm", "rad/s", "rated shaft speed",
        source='assumption: the thesis rates no speed; it runs the pump at "Pump Speed 2000 '
               'RPM" (Table 9), its parameter table lists "Pump Speed 1800 RPM" (appendix), '
               "and 3000 rpm is of the order of axial-piston units of 140 cm3/rev, above the "
               "cycle's 2000 rpm",
        typical=("100 rpm", "20000 rpm"), display_unit="rpm")

    def rate_envelope(self) -> None:
        """The operating envelope of the ratings: both port pressures up to the peak pressure,
        the shaft speed within +-rated_speed (either port may be the high-pressure one in a
        closed circuit, and the shaft may turn either way)."""
        label = f"of {self.label()}"
        for port in ("port_a", "port_b"):
            self.rate(f"{port}.p", high=self.rating("peak_pressure"),
                      rating=f"peak pressure rating {label}")
        speed = self.rating("rated_speed")
        self.rate("flange.w", low=-speed, high=speed, rating=f"rated speed {label}")


class PartialMachine(PartialDisplacementMachine):
    """A hydrostatic machine: a shaft, two ports, a swash fraction and an efficiency law.

    # Parameters
    - `displacement` [m^3/rad]: maximum displacement D, > 0 (140 cm^3/rev).
    - `max_swash_angle` [rad]: swash angle at x = 1, in (0, pi/2) (17 deg).
    - `viscosity` [Pa s]: dynamic viscosity of the oil mu, > 0 (0.018, 10W oil at 60 C).

    # Ratings (datasheet limits checked by the result monitors, not parameters)
    - `rated_pressure` [Pa]: continuous pressure (35 MPa, the thesis's "Max Pressure").
    - `peak_pressure` [Pa]: intermittent pressure (40 MPa, an assumption); a port pressure
      above it is a warning on the result.
    - `rated_speed` [rad/s]: (3000 rpm, an assumption); a shaft speed beyond +-rated_speed is
      a warning on the result.

    # Configuration (keywords)
    - `efficiency`: an `EfficiencyLaw` (default: the thesis's law for the machine type).
    - `regularization`: a `Regularization` (default `DEFAULT_REGULARIZATION`).

    # Ports
    - `flange`: Flange, the shaft.
    - `port_a`, `port_b`: HydraulicPort, inlet and outlet.

    # Variables
    - `dp` [Pa], `q` [m^3/s], `torque` [N m] (see the module conventions).
    - `leakage` [m^3/s], `friction_torque` [N m]: the losses.
    - `volumetric_efficiency`, `torque_efficiency` [1]: the regularized efficiencies.

    # Outputs
    - `shaft_power`, `hydraulic_power`, `loss_power` [W]; `swash_angle` [rad].
    """

    default_efficiency: EfficiencyLaw = THESIS_PUMP_LAW

    def __init__(self, name: str | None = None, *, efficiency: EfficiencyLaw | None = None,
                 regularization: Regularization | None = None, **parameters: float) -> None:
        self.efficiency = efficiency if efficiency is not None else self.default_efficiency
        self.regularization = (regularization if regularization is not None
                               else DEFAULT_REGULARIZATION)
        if not isinstance(self.efficiency, EfficiencyLaw):
            raise TypeError(f"{type(self).__name__} {name!r}: efficiency must be an "
                            f"EfficiencyLaw, got {self.efficiency!r}")
        super().__init__(name, **parameters)

    # -- hooks for the subclasses
    def swash_fraction_signal(self) -> ca.SX:
        """The swash fraction x [1]: an input or a parameter."""
        raise NotImplementedError

    def machine_equations(self) -> None:
        """The pressure difference, the losses and the flow and torque of the machine."""
        raise NotImplementedError

    # -- shared pieces
    def build(self) -> None:
        self.flange = Flange("shaft")
        self.port_a = HydraulicPort("inlet")
        self.port_b = HydraulicPort("outlet")
        self.x = self.swash_fraction_signal()
        self.w = self.flange.w
        self.dp = self.variable("dp", unit="Pa", description="pressure difference in the "
                                "direction of work", nominal=1.0e7, display_unit="bar")
        self.q = self.variable("q", unit="m3/s", description="flow from port_a to port_b",
                               nominal=1.0e-3, display_unit="L/min")
        self.torque = self.variable("torque", unit="N.m", description="shaft torque",
                                    nominal=100.0)
        self.leakage = self.variable("leakage", unit="m3/s", description="leakage flow",
                                     nominal=1.0e-4, display_unit="L/min")
        self.friction_torque = self.variable("friction_torque", unit="N.m",
                                             description="friction torque", nominal=10.0)
        self.eta_v = self.variable("volumetric_efficiency", unit="1", start=1.0,
                                   description="volumetric efficiency (regularized)")
        self.eta_t = self.variable("torque_efficiency", unit="1", start=1.0,
                                   description="torque efficiency (regularized)")
        self.equations(self.port_a.q == self.q, self.port_b.q == -self.q)
        self.machine_equations()
        self.output("shaft_power", self.torque * self.w, unit="W",
                    description="shaft power", nominal=1.0e4)
        self.output("hydraulic_power", self.q * self.dp, unit="W",
                    description="hydraulic power", nominal=1.0e4)
        self.output("loss_power", self.leakage * self.dp + self.friction_torque * self.w,
                    unit="W", description="power lost to leakage and friction", nominal=1.0e3,
                    min=0.0)
        self.output("swash_angle", self.x * self.max_swash_angle, unit="rad",
                    description="swash plate angle")
        self.rate_envelope()

    def loss_fractions(self) -> tuple[ca.SX, ca.SX]:
        """(L_v, L_t) of the efficiency law at the regularized operating point."""
        return self.regularization.loss_fractions(self.efficiency, self.dp, self.w,
                                                  self.viscosity, self.x)

    def leakage_scale(self) -> ca.SX:
        """The ideal flow magnitude ``x* D w*`` with the direction of the pressure difference,
        which a volumetric loss fraction multiplies [m^3/s]."""
        reg = self.regularization
        return (reg.fraction(self.x) * self.displacement * reg.speed(self.w)
                * reg.pressure_direction(self.dp))

    def friction_scale(self) -> ca.SX:
        """The ideal torque magnitude ``x* D P*`` with the direction of speed, which a torque
        loss fraction multiplies [N m]."""
        reg = self.regularization
        return (reg.fraction(self.x) * self.displacement * reg.pressure(self.dp)
                * reg.speed_direction(self.w))


class PartialPump(PartialMachine):
    """Pump equations (MODEL.md section 3: eta_v = Q / (x D w), eta_t = x D P / T)::

        dp = port_b.p - port_a.p
        leakage = L_v * x* D w* * sign(dp)                   eta_v multiplies the flow
        friction_torque = L_t/(1 - Lsat_t) * x* D P* * sign(w) eta_t divides the torque
        q = x D w - leakage               (= eta_v x D w)
        torque = x D dp + friction_torque (= x D dp / eta_t)
        flange.tau = torque
    """

    #: Swash fraction from which a negative volumetric efficiency is reported. Below it the
    #: law's leakage, nearly independent of x, may exceed the displaced flow: a pump near
    #: zero swash leaks back from the pressurized line (eta_v about -19 at x = 0 in the
    #: thesis's cycles), which is no fault. At a tenth of its displacement or more the
    #: thesis's pump delivers forward up to its peak pressure from 1000 rpm on (eta_v 0.54
    #: at x = 0.1, 40 MPa, 2000 rpm; 0.08 at 1000 rpm); there a negative efficiency means
    #: the law is evaluated far outside the operating points it was fitted to (a pressure,
    #: speed or viscosity beyond the datasheet's, often a unit slip). An assumption.
    monitored_fraction = 0.1

    def machine_equations(self) -> None:
        Lv, Lt = self.loss_fractions()
        reg, D, x, w = self.regularization, self.displacement, self.x, self.w
        # Volumetric efficiency below zero, and with it loss power above shaft power, are
        # monitored through this variable where the pump works as a pump: displacing
        # (x > monitored_fraction) against a pressure rise (dp > 0). There shaft power -
        # loss power = hydraulic power = q dp < 0 means q < 0, eta_v < 0. Against a pressure
        # fall (a line drawn below the tank) the leakage flows forward and both are
        # physical: the circuit then drives the pump (a few hundred W in the thesis's
        # overrunning swings). The gate rises continuously (x from monitored_fraction to
        # twice it, dp from 0 to the regularization's pressure scale), so that the variable
        # has no jump for an integrator or a Newton iteration to meet.
        x_m = self.monitored_fraction
        gate = (ca.fmin(ca.fmax((x - x_m) / x_m, 0.0), 1.0)
                * ca.fmin(ca.fmax(self.dp / reg.pressure_scale, 0.0), 1.0))
        delivering = self.variable(
            "displacing_volumetric_efficiency", unit="1", start=1.0, min=0.0,
            description="volumetric efficiency while displacing against a pressure rise")
        self.equation(delivering == ca.fmax(self.eta_v, 0.0) + gate * ca.fmin(self.eta_v, 0.0),
                      label="displacing_volumetric_efficiency")
        self.equations(
            self.dp == self.port_b.p - self.port_a.p,
            self.leakage == Lv * self.leakage_scale(),
            self.friction_torque == reg.divided_loss_ratio(Lt, x) * self.friction_scale(),
            self.q == x * D * w - self.leakage,
            self.torque == x * D * self.dp + self.friction_torque,
            self.flange.tau == self.torque,
            self.eta_v == 1 - Lv,
            self.eta_t == 1 / (1 + reg.divided_loss_ratio(Lt, x)),
        )


class PartialMotor(PartialMachine):
    """Motor equations (MODEL.md section 3: eta_v = x D w / Q, eta_t = T / (x D P))::

        dp = port_a.p - port_b.p
        leakage = L_v/(1 - Lsat_v) * x* D w* * sign(dp)     eta_v divides the flow
        friction_torque = L_t * x* D P* * sign(w)             eta_t multiplies the torque
        q = x D w + leakage               (= x D w / eta_v)
        torque = x D dp - friction_torque (= eta_t x D dp)
        flange.tau = -torque
    """

    default_efficiency = THESIS_MOTOR_LAW

    def machine_equations(self) -> None:
        Lv, Lt = self.loss_fractions()
        reg, D, x, w = self.regularization, self.displacement, self.x, self.w
        self.equations(
            self.dp == self.port_a.p - self.port_b.p,
            self.leakage == reg.divided_loss_ratio(Lv, x) * self.leakage_scale(),
            self.friction_torque == Lt * self.friction_scale(),
            self.q == x * D * w + self.leakage,
            self.torque == x * D * self.dp - self.friction_torque,
            self.flange.tau == -self.torque,
            self.eta_v == 1 / (1 + reg.divided_loss_ratio(Lv, x)),
            self.eta_t == 1 - Lt,
        )


class VariableDisplacementPump(PartialPump):
    """A variable-displacement axial-piston pump: delivers ``Q = eta_v x D w`` from `port_a`
    (low pressure) to `port_b` and absorbs ``T = x D dp / eta_t`` at its shaft.

    # Parameters
    `displacement` [m^3/rad], `max_swash_angle` [rad], `viscosity` [Pa s]
    (see `PartialMachine`); keywords `efficiency` (default `THESIS_PUMP_LAW`) and
    `regularization`.

    # Ports
    - `flange` (shaft), `port_a` (inlet), `port_b` (outlet).
    - `swash_fraction`: RealInput x [1], in [0, 1].

    # Equations
    See `PartialPump`.
    """

    def swash_fraction_signal(self) -> ca.SX:
        return self.input("swash_fraction", unit="1", min=0.0, max=1.0,
                          description="swash fraction alpha/alpha_max in [0, 1]")


class VariableDisplacementMotor(PartialMotor):
    """A variable-displacement axial-piston motor: draws ``Q = x D w / eta_v`` from `port_a`
    (high pressure) to `port_b` and delivers ``T = eta_t x D dp`` at its shaft (the torque
    acting on the motor's flange is ``-T``).

    # Parameters
    `displacement` [m^3/rad], `max_swash_angle` [rad], `viscosity` [Pa s]
    (see `PartialMachine`); keywords `efficiency` (default `THESIS_MOTOR_LAW`) and
    `regularization`.

    # Ports
    - `flange` (shaft), `port_a` (inlet), `port_b` (outlet).
    - `swash_fraction`: RealInput x [1], in [0, 1].

    # Equations
    See `PartialMotor`.
    """

    def swash_fraction_signal(self) -> ca.SX:
        return self.input("swash_fraction", unit="1", min=0.0, max=1.0,
                          description="swash fraction alpha/alpha_max in [0, 1]")


class FixedDisplacementMotor(PartialMotor):
    """A motor at a fixed displacement fraction (the thesis's fixed motor: 17 deg, x = 1).

    # Parameters
    - `swash_fraction` [1]: fixed x in [0, 1] (1).
    - `displacement` [m^3/rad], `max_swash_angle` [rad], `viscosity` [Pa s]
      (see `PartialMachine`); keywords `efficiency` and `regularization`.

    # Ports
    - `flange` (shaft), `port_a` (inlet), `port_b` (outlet).

    # Equations
    See `PartialMotor`.
    """

    swash_fraction = Parameter(1.0, "1", "swash fraction alpha/alpha_max", min=0.0, max=1.0)

    def swash_fraction_signal(self) -> ca.SX:
        return self.swash_fraction


# ------------------------------------------------------------------ four-quadrant machines
class PartialFourQuadrantMachine(PartialDisplacementMachine):
    """A machine that runs in all four quadrants: pumping and motoring, either direction of
    rotation and of flow (a closed-circuit transmission's over-center pump and reversible
    motor). Its losses come from a `MachineLossLaw` (default `FOUR_QUADRANT_LAW`, the
    library's assumption), not from the thesis's one-quadrant efficiency laws.

    # Parameters
    `displacement` [m^3/rad], `max_swash_angle` [rad], `viscosity` [Pa s] and the ratings
    `rated_pressure`, `peak_pressure`, `rated_speed`, as for `PartialMachine`.

    # Configuration (keywords)
    - `losses`: a `MachineLossLaw` (default `FOUR_QUADRANT_LAW`).

    # Ports
    - `flange`: Flange, the shaft.
    - `port_a`, `port_b`: HydraulicPort; `q` flows from `port_a` to `port_b`.

    # Variables
    - `dp` [Pa], `q` [m^3/s], `torque` [N m] (the module conventions: a pump's ``dp =
      port_b.p - port_a.p``, a motor's ``dp = port_a.p - port_b.p``), any sign.
    - `leakage` [m^3/s] (sign of dp), `friction_torque` [N m] (sign of speed).

    # Outputs
    - `shaft_power` = torque w, `hydraulic_power` = q dp, `loss_power` = leakage dp +
      friction_torque w (>= 0) [W]; `swash_angle` [rad]. For a pump ``shaft_power =
      hydraulic_power + loss_power``, for a motor ``hydraulic_power = shaft_power +
      loss_power``: a pump driven backwards by the circuit (motoring, braking a load)
      has a negative shaft power, the energy returned to its shaft.
    """

    def __init__(self, name: str | None = None, *, losses: MachineLossLaw | None = None,
                 **parameters: float) -> None:
        self.losses = losses if losses is not None else FOUR_QUADRANT_LAW
        if not isinstance(self.losses, MachineLossLaw):
            raise TypeError(f"{type(self).__name__} {name!r}: losses must be a "
                            f"MachineLossLaw, got {self.losses!r}")
        super().__init__(name, **parameters)

    def swash_fraction_signal(self) -> ca.SX:
        """The swash fraction x [1] in [-1, 1]: an input or a parameter."""
        raise NotImplementedError

    def machine_equations(self) -> None:
        """The pressure difference, flow and torque with the losses."""
        raise NotImplementedError

    def loss_expression(self) -> ca.SX:
        """The power lost in the machine [W]."""
        return self.leakage * self.dp + self.friction_torque * self.w

    def build(self) -> None:
        self.flange = Flange("shaft")
        self.port_a = HydraulicPort("port a")
        self.port_b = HydraulicPort("port b")
        self.x = self.swash_fraction_signal()
        self.w = self.flange.w
        self.dp = self.variable("dp", unit="Pa", description="pressure difference in the "
                                "direction of work", nominal=1.0e7, display_unit="bar")
        self.q = self.variable("q", unit="m3/s", description="flow from port_a to port_b",
                               nominal=1.0e-3, display_unit="L/min")
        self.torque = self.variable("torque", unit="N.m", description="shaft torque",
                                    nominal=100.0)
        self.leakage = self.variable("leakage", unit="m3/s", nominal=1.0e-4,
                                     description="leakage flow from high to low pressure",
                                     display_unit="L/min")
        self.friction_torque = self.variable("friction_torque", unit="N.m", nominal=10.0,
                                             description="friction torque against the motion")
        law, D, mu = self.losses, self.displacement, self.viscosity
        self.equations(
            self.port_a.q == self.q,
            self.port_b.q == -self.q,
            self.leakage == law.leakage(self.dp, self.w, mu, self.x, D),
            self.friction_torque == law.friction(self.dp, self.w, mu, self.x, D),
        )
        self.machine_equations()
        self.output("shaft_power", self.torque * self.w, unit="W",
                    description="shaft power", nominal=1.0e4)
        self.output("hydraulic_power", self.q * self.dp, unit="W",
                    description="hydraulic power", nominal=1.0e4)
        self.output("loss_power", self.loss_expression(), unit="W", min=0.0,
                    description="power lost to leakage and friction", nominal=1.0e3)
        self.output("swash_angle", self.x * self.max_swash_angle, unit="rad",
                    description="swash plate angle")
        self.rate_envelope()


class PartialFourQuadrantPump(PartialFourQuadrantMachine):
    """Four-quadrant pump equations (pump conventions)::

        dp = port_b.p - port_a.p
        q = x D w - leakage
        torque = x D dp + friction_torque,  flange.tau = torque

    With x w > 0 the pump delivers from `port_a` to `port_b`; with x w < 0 from `port_b`
    to `port_a`. When the circuit drives it (q dp < 0: the high pressure at its inlet
    side) it motors and returns power to its shaft.
    """

    def machine_equations(self) -> None:
        D, x, w = self.displacement, self.x, self.w
        self.equations(
            self.dp == self.port_b.p - self.port_a.p,
            self.q == x * D * w - self.leakage,
            self.torque == x * D * self.dp + self.friction_torque,
            self.flange.tau == self.torque,
        )


class PartialFourQuadrantMotor(PartialFourQuadrantMachine):
    """Four-quadrant motor equations (motor conventions)::

        dp = port_a.p - port_b.p
        q = x D w + leakage
        torque = x D dp - friction_torque,  flange.tau = -torque

    Flow from `port_a` to `port_b` turns it forwards (x > 0); the reverse flow turns it
    backwards. Driven by its load against the pressure (torque w < 0) it pumps and brakes.
    """

    def machine_equations(self) -> None:
        D, x, w = self.displacement, self.x, self.w
        self.equations(
            self.dp == self.port_a.p - self.port_b.p,
            self.q == x * D * w + self.leakage,
            self.torque == x * D * self.dp - self.friction_torque,
            self.flange.tau == -self.torque,
        )


class OverCenterPump(PartialFourQuadrantPump):
    """An over-center variable-displacement pump of a closed circuit: the swash plate
    swings through zero, so the flow reverses with the sign of the swash fraction
    (``Q = x D w - leakage``, x in [-1, 1]), and it motors when the circuit drives it.

    # Parameters
    `displacement` [m^3/rad], `max_swash_angle` [rad], `viscosity` [Pa s] (see
    `PartialMachine`); keyword `losses` (default `FOUR_QUADRANT_LAW`).

    # Ports
    - `flange` (shaft), `port_a`, `port_b`.
    - `swash_fraction`: RealInput x [1], in [-1, 1].

    # Equations
    See `PartialFourQuadrantPump`.
    """

    def swash_fraction_signal(self) -> ca.SX:
        return self.input("swash_fraction", unit="1", min=-1.0, max=1.0,
                          description="swash fraction alpha/alpha_max in [-1, 1]")


class FourQuadrantMotor(PartialFourQuadrantMotor):
    """A fixed-displacement motor for all four quadrants: it turns either way with the
    direction of the flow and pumps when its load drives it (braking).

    # Parameters
    - `swash_fraction` [1]: fixed x in [-1, 1] (1).
    - `displacement` [m^3/rad], `max_swash_angle` [rad], `viscosity` [Pa s] (see
      `PartialMachine`); keyword `losses` (default `FOUR_QUADRANT_LAW`).

    # Ports
    - `flange` (shaft), `port_a`, `port_b`.

    # Equations
    See `PartialFourQuadrantMotor`.
    """

    swash_fraction = Parameter(1.0, "1", "swash fraction alpha/alpha_max", min=-1.0, max=1.0)

    def swash_fraction_signal(self) -> ca.SX:
        return self.swash_fraction


class OverCenterMotor(PartialFourQuadrantMotor):
    """A variable-displacement motor whose swash plate swings through zero, for all four
    quadrants.

    # Parameters
    `displacement` [m^3/rad], `max_swash_angle` [rad], `viscosity` [Pa s] (see
    `PartialMachine`); keyword `losses` (default `FOUR_QUADRANT_LAW`).

    # Ports
    - `flange` (shaft), `port_a`, `port_b`.
    - `swash_fraction`: RealInput x [1], in [-1, 1].

    # Equations
    See `PartialFourQuadrantMotor`.
    """

    def swash_fraction_signal(self) -> ca.SX:
        return self.input("swash_fraction", unit="1", min=-1.0, max=1.0,
                          description="swash fraction alpha/alpha_max in [-1, 1]")


class ChargePump(PartialFourQuadrantPump):
    """The charge pump of a closed circuit with its charge relief valve: a fixed pump on
    the main pump's shaft that draws from the tank (`port_a`) and feeds the charge line
    (`port_b`), whose pressure the relief valve from `port_b` back to `port_a` holds at
    about `cracking_pressure` while the make-up check valves take less than it delivers.

    # Parameters
    - `displacement` [m^3/rad]: (20 cm^3/rev, an assumption: some 15 % of the 140 cm^3/rev
      main pump, of the order of charge pumps of closed-circuit axial-piston pumps).
    - `viscosity` [Pa s], `max_swash_angle` [rad] (unused: the displacement is fixed).
    - `cracking_pressure` [Pa]: charge pressure setting (2.5 MPa, an assumption: charge
      pressures of closed circuits are some 2-3 MPa).
    - `rated_flow` [m^3/s], `pressure_override` [Pa], `transition_width` [Pa] of the
      relief valve (see `ReliefValve`; 40 L/min, 0.5 MPa, 0.05 MPa).
    - keyword `losses` (default `FOUR_QUADRANT_LAW`).

    # Ports
    - `flange` (shaft), `port_a` (suction, tank), `port_b` (charge line).

    # Equations
        dp = port_b.p - port_a.p
        q_relief = relief_flow(dp)              (`hydrocomp.components.valves.relief_flow`)
        q = D w - leakage - q_relief            (x = 1)
        torque = D dp + friction_torque,  flange.tau = torque
        loss_power = leakage dp + friction_torque w + q_relief dp
    """

    displacement = Parameter(20e-6 / (2 * math.pi), "m3/rad", "displacement",
                             min=0.0, min_inclusive=False,
                             typical=("0.1 cm3/rev", "10000 cm3/rev"), display_unit="cm3/rev")
    cracking_pressure = Parameter(2.5e6, "Pa", "charge relief cracking pressure", min=0.0,
                                  typical=("1 bar", "200 bar"), display_unit="bar")
    rated_flow = Parameter(40.0 / 60000.0, "m3/s", "charge relief flow at full opening",
                           min=0.0, min_inclusive=False, typical=("0.1 L/min", "5000 L/min"),
                           display_unit="L/min")
    pressure_override = Parameter(0.5e6, "Pa", "pressure rise above cracking at rated flow",
                                  min=0.0, min_inclusive=False)
    transition_width = Parameter(0.5e5, "Pa", "width of the rounded opening",
                                 min=0.0, min_inclusive=False)

    def swash_fraction_signal(self) -> ca.SX:
        return ca.SX(1.0)

    def machine_equations(self) -> None:
        D, w = self.displacement, self.w
        self.q_relief = self.variable("q_relief", unit="m3/s", nominal=1.0e-4,
                                      description="charge relief flow back to the tank",
                                      display_unit="L/min")
        self.equations(
            self.dp == self.port_b.p - self.port_a.p,
            self.q_relief == relief_flow(self.dp, self.cracking_pressure, self.rated_flow,
                                         self.pressure_override, self.transition_width),
            self.q == D * w - self.leakage - self.q_relief,
            self.torque == D * self.dp + self.friction_torque,
            self.flange.tau == self.torque,
        )

    def loss_expression(self) -> ca.SX:
        return super().loss_expression() + self.q_relief * self.dp


__all__ = [
    "ChargePump", "FixedDisplacementMotor", "FourQuadrantMotor", "OverCenterMotor",
    "OverCenterPump", "PartialDisplacementMachine", "PartialFourQuadrantMachine",
    "PartialFourQuadrantMotor", "PartialFourQuadrantPump", "PartialMachine", "PartialMotor",
    "PartialPump", "THESIS_DISPLACEMENT", "VariableDisplacementMotor",
    "VariableDisplacementPump",
]
