"""Efficiency laws of pumps and motors, their regularization, and coefficient fitting.

A law gives the volumetric and torque efficiencies of a machine at an operating point::

    law.volumetric(P, w, mu, x)     law.torque(P, w, mu, x)

with the pressure difference P [Pa], shaft speed w [rad/s], viscosity mu [Pa s] and swash
fraction x [1] (displacement over maximum displacement). They accept floats, numpy arrays and
CasADi expressions. These are the *raw* laws, as fitted to measurements; use them for plots,
fitting and optimization, where a point with an efficiency <= 0 is simply infeasible.

How the efficiencies enter a machine (MODEL.md section 3)::

    pump:  Q = eta_v x D w        T = x D P / eta_t
    motor: Q = x D w / eta_v      T = eta_t x D P

A dynamic model also passes through P -> 0 and w -> 0, where an empirical law is outside its
range (it gives efficiencies at or below zero, and divides by zero). The machines therefore
evaluate the law through a `Regularization`, documented there.

Laws:
- `FiveCoefficientLaw`: the thesis's law (eqs 2.5, 2.6) with coefficients Cl, Ct, Cs, Cc,
  Ch and a pluggable exponent of x per term (`SwashExponents`); presets `THESIS_PUMP_LAW`,
  `THESIS_MOTOR_LAW`.
- `ConstantEfficiency`, `IdealEfficiency`.
- `TabulatedEfficiency`: maps over speed and pressure (CasADi interpolants).

Four-quadrant machines (over-center pumps, reversible motors) take a `MachineLossLaw` instead, which
gives the leakage flow and friction torque at a signed operating point:
`FourQuadrantLossLaw` (an assumption of the library, `FOUR_QUADRANT_LAW` its default).

`fit_efficiency_coefficients` solves the linear least-squares problem of eq 3.1 for any
`LinearLossLaw`.
"""

from __future__ import annotations

import dataclasses
import math
from abc import ABC, abstractmethod
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import ClassVar, NamedTuple

import casadi as ca
import numpy as np

from .utils import Scalar, is_symbolic, power, smooth_abs, smooth_ramp, sqrt


class EfficiencyLaw(ABC):
    """Volumetric and torque efficiency of a hydraulic machine [1].

    Arguments of both methods: pressure difference `P` [Pa] (> 0), shaft speed `w` [rad/s]
    (> 0), dynamic viscosity `mu` [Pa s] and swash fraction `x` [1] in (0, 1].
    """

    @abstractmethod
    def volumetric(self, P: Scalar, w: Scalar, mu: Scalar, x: Scalar) -> Scalar:
        """Volumetric efficiency eta_v [1]."""

    @abstractmethod
    def torque(self, P: Scalar, w: Scalar, mu: Scalar, x: Scalar) -> Scalar:
        """Torque (mechanical) efficiency eta_t [1]."""

    def overall(self, P: Scalar, w: Scalar, mu: Scalar, x: Scalar) -> Scalar:
        """Overall efficiency ``eta_v * eta_t`` [1]."""
        return self.volumetric(P, w, mu, x) * self.torque(P, w, mu, x)

    @property
    def can_exceed_one(self) -> bool:
        """Whether the law can give an efficiency above 1 (a negative loss). The
        regularization then caps it smoothly at 1; otherwise it leaves the loss as is, so an
        ideal law stays exactly lossless."""
        return True


class LinearLossLaw(EfficiencyLaw):
    """A law whose losses are linear in its coefficients::

        eta_v = 1 - sum_k C_k f_k(P, w, mu, x)       k in volumetric_coefficients
        eta_t = 1 - sum_j C_j g_j(P, w, mu, x)       j in torque_coefficients

    Subclasses give the regressors f_k, g_j (`volumetric_terms`, `torque_terms`) and the
    coefficient values (`coefficients`); `fit_efficiency_coefficients` then works for them.
    """

    volumetric_coefficients: ClassVar[tuple[str, ...]] = ()
    torque_coefficients: ClassVar[tuple[str, ...]] = ()

    @abstractmethod
    def volumetric_terms(self, P: Scalar, w: Scalar, mu: Scalar,
                         x: Scalar) -> dict[str, Scalar]:
        """Regressors of the volumetric loss, by coefficient name."""

    @abstractmethod
    def torque_terms(self, P: Scalar, w: Scalar, mu: Scalar, x: Scalar) -> dict[str, Scalar]:
        """Regressors of the torque loss, by coefficient name."""

    @property
    @abstractmethod
    def coefficients(self) -> dict[str, float]:
        """The coefficient values, by name."""

    @abstractmethod
    def with_coefficients(self, **coefficients: float) -> LinearLossLaw:
        """The same law with some coefficients replaced."""

    def volumetric(self, P: Scalar, w: Scalar, mu: Scalar, x: Scalar) -> Scalar:
        c = self.coefficients
        terms = self.volumetric_terms(P, w, mu, x)
        return 1 - sum(c[k] * terms[k] for k in self.volumetric_coefficients)

    def torque(self, P: Scalar, w: Scalar, mu: Scalar, x: Scalar) -> Scalar:
        c = self.coefficients
        terms = self.torque_terms(P, w, mu, x)
        return 1 - sum(c[k] * terms[k] for k in self.torque_coefficients)

    @property
    def can_exceed_one(self) -> bool:
        return any(v < 0 for v in self.coefficients.values())


@dataclass(frozen=True)
class SwashExponents:
    """Exponent of the swash fraction x in each loss term of `FiveCoefficientLaw`: the term
    of coefficient C is multiplied by ``x ** -exponent``.

    This is a **reconstruction** (MODEL.md section 3). The thesis prints eqs 2.5-2.6 without x
    (`PRINTED`, all 0), but with them Table 3 cannot be reproduced; its eq 3.1 carries
    alpha/alpha_max in every row. The default (`DEFAULT`: Cl 1, Ct 1/2, Cs 0, Cc 1, Ch 1/2)
    takes the dimensionless group per unit displacement, S = mu w / (x P), in every term that
    has S. `ALTERNATIVE` (Cl 1, Ct 1, Cs 0, Cc 1, Ch 0) fits Table 3 equally well.
    """

    Cl: float = 1.0
    Ct: float = 0.5
    Cs: float = 0.0
    Cc: float = 1.0
    Ch: float = 0.5

    PRINTED: ClassVar[SwashExponents]
    DEFAULT: ClassVar[SwashExponents]
    ALTERNATIVE: ClassVar[SwashExponents]


SwashExponents.PRINTED = SwashExponents(0.0, 0.0, 0.0, 0.0, 0.0)
SwashExponents.DEFAULT = SwashExponents()
SwashExponents.ALTERNATIVE = SwashExponents(1.0, 1.0, 0.0, 1.0, 0.0)


def _fraction_factor(x: Scalar, exponent: float) -> Scalar:
    return 1.0 if exponent == 0 else power(x, -exponent)


@dataclass(frozen=True)
class FiveCoefficientLaw(LinearLossLaw):
    """The thesis's efficiency law (eqs 2.5, 2.6, after Manring) with the group S = mu w / P::

        eta_v = 1 - Cl x^-el / S - Ct x^-et / sqrt(S)
        eta_t = 1 - Cs x^-es - Cc x^-ec S - Ch x^-eh sqrt(S)

    With the default exponents (`SwashExponents.DEFAULT`, a reconstruction) this is
    ``eta_v = 1 - Cl P/(mu w x) - Ct sqrt(P/(mu w x))`` and
    ``eta_t = 1 - Cs - Cc mu w/(x P) - Ch sqrt(mu w/(x P))``.

    Coefficients: Cl [1] laminar leakage and compressibility, Ct [1] turbulent leakage,
    Cs [1] starting torque, Cc [1] Coulomb friction, Ch [1] hydrodynamic (shear) torque;
    S is dimensionless with w in rad/s, P in Pa and mu in Pa s.
    """

    Cl: float
    Ct: float
    Cs: float
    Cc: float
    Ch: float
    exponents: SwashExponents = field(default_factory=SwashExponents)

    volumetric_coefficients: ClassVar[tuple[str, ...]] = ("Cl", "Ct")
    torque_coefficients: ClassVar[tuple[str, ...]] = ("Cs", "Cc", "Ch")

    @property
    def coefficients(self) -> dict[str, float]:
        return {"Cl": self.Cl, "Ct": self.Ct, "Cs": self.Cs, "Cc": self.Cc, "Ch": self.Ch}

    def with_coefficients(self, **coefficients: float) -> FiveCoefficientLaw:
        return dataclasses.replace(self, **coefficients)

    def volumetric_terms(self, P: Scalar, w: Scalar, mu: Scalar,
                         x: Scalar) -> dict[str, Scalar]:
        inverse_group = P / (mu * w)
        e = self.exponents
        return {"Cl": _fraction_factor(x, e.Cl) * inverse_group,
                "Ct": _fraction_factor(x, e.Ct) * sqrt(inverse_group)}

    def torque_terms(self, P: Scalar, w: Scalar, mu: Scalar, x: Scalar) -> dict[str, Scalar]:
        group = mu * w / P
        e = self.exponents
        return {"Cs": _fraction_factor(x, e.Cs) + 0 * group,
                "Cc": _fraction_factor(x, e.Cc) * group,
                "Ch": _fraction_factor(x, e.Ch) * sqrt(group)}


#: The thesis's pump coefficients (appendix), default swash exponents.
THESIS_PUMP_LAW = FiveCoefficientLaw(Cl=4.1990e-9, Ct=1.6867e-6, Cs=9.5492e-4, Cc=2.2229e5,
                                     Ch=22.4496)

#: The thesis's motor coefficients (appendix), default swash exponents. Pumping coefficients
#: must not be used for a motor.
THESIS_MOTOR_LAW = FiveCoefficientLaw(Cl=4.4645e-9, Ct=-4.2887e-6, Cs=0.2400, Cc=1.5341e6,
                                      Ch=-1.0899e3)


@dataclass(frozen=True)
class ConstantEfficiency(EfficiencyLaw):
    """Efficiencies independent of the operating point.

    Attributes:
        volumetric_efficiency: eta_v [1] in (0, 1].
        torque_efficiency: eta_t [1] in (0, 1].
    """

    volumetric_efficiency: float = 1.0
    torque_efficiency: float = 1.0

    def __post_init__(self) -> None:
        for name in ("volumetric_efficiency", "torque_efficiency"):
            value = getattr(self, name)
            if not 0.0 < value <= 1.0:
                raise ValueError(f"ConstantEfficiency: {name} = {value!r} must lie in (0, 1]")

    def volumetric(self, P: Scalar, w: Scalar, mu: Scalar, x: Scalar) -> Scalar:
        return self.volumetric_efficiency + 0 * (P + w + x)

    def torque(self, P: Scalar, w: Scalar, mu: Scalar, x: Scalar) -> Scalar:
        return self.torque_efficiency + 0 * (P + w + x)

    @property
    def can_exceed_one(self) -> bool:
        return False


class IdealEfficiency(ConstantEfficiency):
    """A lossless machine: eta_v = eta_t = 1."""

    def __init__(self) -> None:
        super().__init__(1.0, 1.0)


class TabulatedEfficiency(EfficiencyLaw):
    """Efficiency maps over shaft speed and pressure difference, interpolated by CasADi.

    Args:
        speeds: grid of shaft speeds [rad/s], increasing.
        pressures: grid of pressure differences [Pa], increasing.
        volumetric, torque: tables of eta_v and eta_t [1], shape (len(speeds),
            len(pressures)).
        method: ``"linear"`` (piecewise bilinear) or ``"bspline"`` (cubic, smooth).

    Viscosity and swash fraction are not arguments of the map (one map per fraction and
    temperature). Outside the grid the interpolants extrapolate.
    """

    def __init__(self, speeds: Sequence[float], pressures: Sequence[float],
                 volumetric: np.ndarray, torque: np.ndarray, method: str = "linear") -> None:
        if method not in ("linear", "bspline"):
            raise ValueError(f"TabulatedEfficiency: method must be 'linear' or 'bspline', "
                             f"got {method!r}")
        self.speeds = np.asarray(speeds, dtype=float)
        self.pressures = np.asarray(pressures, dtype=float)
        shape = (self.speeds.size, self.pressures.size)
        self.volumetric_table = np.asarray(volumetric, dtype=float)
        self.torque_table = np.asarray(torque, dtype=float)
        for name, table in (("volumetric", self.volumetric_table),
                            ("torque", self.torque_table)):
            if table.shape != shape:
                raise ValueError(f"TabulatedEfficiency: {name} table has shape {table.shape}, "
                                 f"expected (len(speeds), len(pressures)) = {shape}")
        self.method = method
        grid = [self.speeds, self.pressures]
        # CasADi wants the values with the first grid dimension varying fastest.
        self._volumetric = ca.interpolant("volumetric_efficiency", method, grid,
                                          self.volumetric_table.ravel(order="F"))
        self._torque = ca.interpolant("torque_efficiency", method, grid,
                                      self.torque_table.ravel(order="F"))

    @staticmethod
    def _evaluate(function: ca.Function, w: Scalar, P: Scalar) -> Scalar:
        if is_symbolic(w, P):
            return function(ca.vertcat(w, P))
        w_arr, P_arr = np.broadcast_arrays(np.asarray(w, dtype=float),
                                           np.asarray(P, dtype=float))
        points = np.vstack([w_arr.ravel(), P_arr.ravel()])
        values = np.asarray(function.map(points.shape[1])(points)).ravel()
        return float(values[0]) if w_arr.ndim == 0 else values.reshape(w_arr.shape)

    def volumetric(self, P: Scalar, w: Scalar, mu: Scalar, x: Scalar) -> Scalar:
        return self._evaluate(self._volumetric, w, P)

    def torque(self, P: Scalar, w: Scalar, mu: Scalar, x: Scalar) -> Scalar:
        return self._evaluate(self._torque, w, P)

    @property
    def can_exceed_one(self) -> bool:
        return bool(np.any(self.volumetric_table > 1) or np.any(self.torque_table > 1)
                    or self.method == "bspline")

    @classmethod
    def from_law(cls, law: EfficiencyLaw, speeds: Sequence[float], pressures: Sequence[float],
                 viscosity: float, fraction: float, method: str = "linear"
                 ) -> TabulatedEfficiency:
        """Tabulate another law on a grid at one viscosity [Pa s] and swash fraction [1]."""
        W, P = np.meshgrid(np.asarray(speeds, float), np.asarray(pressures, float),
                           indexing="ij")
        return cls(speeds, pressures, law.volumetric(P, W, viscosity, fraction),
                   law.torque(P, W, viscosity, fraction), method)


@dataclass(frozen=True)
class Regularization:
    """How a machine evaluates an efficiency law so that it stays smooth and bounded at any
    pressure, speed and swash fraction, and its losses are never negative.

    At the operating points a law is fitted to (pressures and speeds well above
    `pressure_scale` and `speed_scale`, efficiencies above ``1 - loss_limit``) the result
    equals the raw law to about 1e-4. Elsewhere:

    1. *Floors inside the law.* The law is evaluated at ``P* = sqrt(P^2 + pressure_scale^2)``,
       ``w* = sqrt(w^2 + speed_scale^2)``, ``x* = sqrt(x^2 + fraction_floor^2)``, so that
       S = mu w*/(x* P*) is finite and positive and its square roots have bounded slopes.
    2. *Loss fractions.* ``L_v = 1 - eta_v(P*, w*, mu, x*)``, ``L_t = 1 - eta_t(...)``; when
       the law can exceed 1 (negative coefficients, as the thesis's motor) each is kept
       smoothly above 0 by ``smooth_ramp(L, loss_width) = loss_width log(1 + exp(L /
       loss_width))``, so a loss is never negative.
    3. *Where the efficiency multiplies* (pump flow, motor torque), the loss is
       ``L * ideal``: the leakage flow ``L_v x* D w*`` and friction torque ``L_t x* D P*``
       that the law itself implies (laminar leakage Cl D P/mu, viscous drag Cc D mu w, ...),
       finite at w -> 0 and P -> 0. It may exceed the ideal quantity: a stalled pump leaks
       back, a motor spun without pressure brakes.
    4. *Where the efficiency divides* (pump torque, motor flow), the raw ratio
       ``(1 - eta)/eta = L/(1 - L)`` diverges as eta -> 0. It is replaced by
       ``L / (1 - Lsat)`` with ``Lsat = loss_limit - smooth_ramp(loss_limit - L,
       limit_width)``, a smooth ``min(L, loss_limit)`` with exponential tails: equal to the
       law while L < loss_limit, growing linearly (slope ``1/(1 - loss_limit)``) beyond it.
       The efficiency seen there is ``(1 - Lsat)/(1 - Lsat + L)``, always in (0, 1].
    6. *Zero-swash drag* (`drag_cutoff`). As x -> 0 the law's loss ``L x* D P*`` tends to
       its x-independent terms (for the pump's torque Cc mu w D, the viscous drag: 18.9 N m
       at 2000 rpm with the thesis's coefficients), and step 4 divides it by
       ``1 - loss_limit``: with the default the pump drags ``Cc mu w D / (1 - loss_limit)``
       = 37.7 N m (7.9 kW) at zero swash and 2000 rpm. The thesis's raw form
       ``T = x D P / eta_t`` instead goes to zero with x. With ``drag_cutoff = x_c > 0`` a
       dividing loss is multiplied by ``x^2 / (x^2 + x_c^2)``: it follows steps 1-5 down to
       about x_c and vanishes at x = 0 as the raw form does. `RAW_ZERO_SWASH` sets x_c to
       1/140, the smallest displacement (1 of 140 cm^3/rev) at which the thesis evaluates
       its equations (the optimization's sweep); the default 0 keeps the drag above.
    5. *Directions.* Leakage flows from high to low pressure and friction opposes motion:
       the leakage carries the factor ``P / sqrt(P^2 + pressure_scale^2)`` (a smooth sign of
       the pressure difference), the friction torque ``w / sqrt(w^2 + speed_scale^2)`` (a
       smooth sign of speed; Coulomb friction becomes viscous for |w| < speed_scale). Then the
       loss power ``leakage * P + friction * w`` is >= 0 at every operating point.

    Attributes:
        pressure_scale: [Pa] pressure floor in the law and width of the pressure sign.
        speed_scale: [rad/s] speed floor in the law and width of the speed sign.
        fraction_floor: [1] swash-fraction floor in the law.
        loss_limit: [1] loss fraction up to which a dividing efficiency follows the law.
            The default 0.5 is the edge of the range the thesis's law was fitted in: its
            coefficients come from points "as shown by the markers" (sec 3.2) on Figs 13-14,
            whose efficiency axes run from 0.5 to 1. Table 3 uses the law beyond it (dividing
            loss fractions up to 0.755, at 7 of its 40 cells), and where the swing cycle's
            fixed motor dumps the raw law is negative (pump eta_t about -0.34); the
            continuation there, and with it the sign of Table 10, rests on this value and
            on nothing in the thesis (docs/model.md §3, where the law holds).
        limit_width: [1] smoothing width at `loss_limit`.
        loss_width: [1] smoothing width of the cap at eta = 1.
        drag_cutoff: [1] swash fraction below which a dividing loss (pump torque, motor
            flow) fades to zero (step 6); 0 keeps the loss at zero swash.
    """

    pressure_scale: float = 1.0e5
    speed_scale: float = 0.1
    fraction_floor: float = 1.0e-3
    loss_limit: float = 0.5
    limit_width: float = 0.02
    loss_width: float = 1.0e-3
    drag_cutoff: float = 0.0

    def __post_init__(self) -> None:
        for name in ("pressure_scale", "speed_scale", "fraction_floor", "limit_width",
                     "loss_width"):
            if not getattr(self, name) > 0:
                raise ValueError(f"Regularization: {name} = {getattr(self, name)!r} must be "
                                 f"positive")
        if not 0 <= self.drag_cutoff < 1:
            raise ValueError(f"Regularization: drag_cutoff = {self.drag_cutoff!r} must lie in "
                             f"[0, 1)")
        if not 0 < self.loss_limit < 1:
            raise ValueError(f"Regularization: loss_limit = {self.loss_limit!r} must lie in "
                             f"(0, 1)")

    def pressure(self, P: Scalar) -> Scalar:
        """Pressure magnitude with a floor, P* [Pa]."""
        return smooth_abs(P, self.pressure_scale)

    def speed(self, w: Scalar) -> Scalar:
        """Speed magnitude with a floor, w* [rad/s]."""
        return smooth_abs(w, self.speed_scale)

    def fraction(self, x: Scalar) -> Scalar:
        """Swash-fraction magnitude with a floor, x* [1]."""
        return smooth_abs(x, self.fraction_floor)

    def pressure_direction(self, P: Scalar) -> Scalar:
        """Smooth sign of the pressure difference [1]."""
        return P / self.pressure(P)

    def speed_direction(self, w: Scalar) -> Scalar:
        """Smooth sign of the speed [1]."""
        return w / self.speed(w)

    def loss_fractions(self, law: EfficiencyLaw, P: Scalar, w: Scalar, mu: Scalar,
                       x: Scalar) -> tuple[Scalar, Scalar]:
        """(L_v, L_t): the law's volumetric and torque loss fractions at the floored point."""
        Ps, ws, xs = self.pressure(P), self.speed(w), self.fraction(x)
        losses = (1 - law.volumetric(Ps, ws, mu, xs), 1 - law.torque(Ps, ws, mu, xs))
        if law.can_exceed_one:
            return tuple(smooth_ramp(L, self.loss_width) for L in losses)  # type: ignore
        return losses

    def divided_loss_ratio(self, L: Scalar, x: Scalar | None = None) -> Scalar:
        """The loss relative to the ideal quantity where an efficiency divides:
        ``L/(1 - Lsat)`` with ``Lsat = loss_limit - smooth_ramp(loss_limit - L)`` (the raw
        law has ``L/(1 - L)``), times the zero-swash fade ``x^2/(x^2 + drag_cutoff^2)`` when
        the swash fraction `x` is given and `drag_cutoff` > 0."""
        saturated = self.loss_limit - smooth_ramp(self.loss_limit - L, self.limit_width)
        ratio = L / (1 - saturated)
        if x is None or self.drag_cutoff == 0:
            return ratio
        return ratio * x**2 / (x**2 + self.drag_cutoff**2)

    def zero_swash_drag(self, law: EfficiencyLaw, P: Scalar, w: Scalar, mu: Scalar,
                        displacement: Scalar) -> Scalar:
        """The pump's friction torque at x = 0 [N m] at pressure `P` [Pa], speed `w`
        [rad/s], viscosity `mu` [Pa s] and maximum displacement `displacement` [m^3/rad]."""
        _, Lt = self.loss_fractions(law, P, w, mu, 0.0)
        return (self.divided_loss_ratio(Lt, 0.0) * self.fraction(0.0) * displacement
                * self.pressure(P) * self.speed_direction(w))

    def pump_efficiencies(self, law: EfficiencyLaw, P: Scalar, w: Scalar, mu: Scalar,
                          x: Scalar) -> tuple[Scalar, Scalar]:
        """(eta_v, eta_t) as a pump uses them: ``1 - L_v`` and ``1/(1 + ratio(L_t))``."""
        Lv, Lt = self.loss_fractions(law, P, w, mu, x)
        return 1 - Lv, 1 / (1 + self.divided_loss_ratio(Lt, x))

    def motor_efficiencies(self, law: EfficiencyLaw, P: Scalar, w: Scalar, mu: Scalar,
                           x: Scalar) -> tuple[Scalar, Scalar]:
        """(eta_v, eta_t) as a motor uses them: ``1/(1 + ratio(L_v))`` and ``1 - L_t``."""
        Lv, Lt = self.loss_fractions(law, P, w, mu, x)
        return 1 / (1 + self.divided_loss_ratio(Lv, x)), 1 - Lt


#: The regularization machines use unless given another.
DEFAULT_REGULARIZATION = Regularization()

#: The default with the zero-swash drag faded out below x = 1/140 (step 6 of
#: `Regularization`): the dividing losses follow the default down to the thesis's smallest
#: evaluated displacement and vanish at zero swash, as the raw form T = x D P / eta_t does.
RAW_ZERO_SWASH = Regularization(drag_cutoff=1.0 / 140.0)


class MachineLossLaw(ABC):
    """Losses of a machine that runs in all four quadrants (pumping and motoring, both
    directions of rotation and flow), as a leakage flow and a friction torque.

    Unlike an `EfficiencyLaw`, whose efficiencies multiply or divide the ideal flow and
    torque depending on which way the power flows (a one-quadrant notion), a loss law gives
    the losses themselves at a signed operating point. Arguments of both methods: pressure
    difference `dp` [Pa] in the machine's direction of work (any sign), shaft speed `w`
    [rad/s] (any sign), dynamic viscosity `mu` [Pa s], swash fraction `x` [1] in [-1, 1]
    and maximum displacement `D` [m^3/rad]. A law gives the leakage with the sign of `dp`
    (from the high- to the low-pressure port) and the friction torque with the sign of `w`
    (against the motion), so that ``loss_power = leakage dp + friction w >= 0`` everywhere.
    """

    @abstractmethod
    def leakage(self, dp: Scalar, w: Scalar, mu: Scalar, x: Scalar, D: Scalar) -> Scalar:
        """Leakage flow across the machine, from high to low pressure [m^3/s]."""

    @abstractmethod
    def friction(self, dp: Scalar, w: Scalar, mu: Scalar, x: Scalar, D: Scalar) -> Scalar:
        """Friction torque against the motion [N m]."""

    def loss_power(self, dp: Scalar, w: Scalar, mu: Scalar, x: Scalar, D: Scalar) -> Scalar:
        """``leakage dp + friction w`` [W], >= 0."""
        return self.leakage(dp, w, mu, x, D) * dp + self.friction(dp, w, mu, x, D) * w


@dataclass(frozen=True)
class FourQuadrantLossLaw(MachineLossLaw):
    """The library's four-quadrant loss law (an assumption: the thesis's laws, eqs 2.5-2.6,
    are fitted to one quadrant): the five loss terms of `FiveCoefficientLaw` (default swash
    exponents) read as physical leakage and friction, each given the direction of the
    pressure difference or of the speed::

        leakage  = D [Cl dp / mu + Ct sqrt(x* w* / (mu P*)) dp]
        friction = D [Cc mu w + (Cs x* P* + Ch sqrt(mu x* w* P*)) w / w*]
        P* = sqrt(dp^2 + pressure_scale^2), w* = sqrt(w^2 + speed_scale^2),
        x* = sqrt(x^2 + fraction_floor^2)

    Cl: laminar leakage, Ct: turbulent leakage, Cc: viscous drag, Cs: Coulomb friction
    proportional to the load (the torque x D P), Ch: hydrodynamic friction. ``w / w*`` is a
    smooth sign of the speed (Coulomb friction turns viscous for |w| < speed_scale). Where
    the floors are negligible (|dp| >> pressure_scale, |w| >> speed_scale, |x| >>
    fraction_floor) the leakage is ``L_v |x| D |w|`` and the friction ``L_t |x| D |dp|``
    with the thesis's loss fractions ``L_v = Cl/S + Ct/sqrt(S)`` and ``L_t = Cs + Cc S +
    Ch sqrt(S)`` at S = mu |w| / (|x| |dp|): in the first quadrant the volumetric loss of a
    pump equals the thesis's; the torque loss is its multiplying form ``L_t x D P``, where
    the thesis's pump divides (``x D P (1/eta_t - 1)``, larger by the factor 1/eta_t).

    The machine's equations add the losses in the one way that holds in every quadrant: a
    pump's flow is ``x D w - leakage`` and its torque ``x D dp + friction``, a motor's flow
    ``x D w + leakage`` and torque ``x D dp - friction``. With all coefficients >= 0 the
    loss power ``D [Cl dp^2/mu + Ct sqrt(x* w*/(mu P*)) dp^2 + Cc mu w^2 + (Cs x* P* + Ch
    sqrt(mu x* w* P*)) w^2/w*]`` is a sum of non-negative terms, whichever way the power
    flows.

    Attributes:
        Cl, Ct, Cs, Cc, Ch: [1] loss coefficients, >= 0 (default: the thesis's pump
            coefficients, Appendix, also used for motors: the thesis's motor law has
            negative Ct and Ch, efficiency gains that are no losses in every quadrant).
        pressure_scale: [Pa] pressure floor and width of the pressure sign (1e5).
        speed_scale: [rad/s] speed floor and width of the speed sign (0.1).
        fraction_floor: [1] swash-fraction floor (1e-3).
    """

    Cl: float = THESIS_PUMP_LAW.Cl
    Ct: float = THESIS_PUMP_LAW.Ct
    Cs: float = THESIS_PUMP_LAW.Cs
    Cc: float = THESIS_PUMP_LAW.Cc
    Ch: float = THESIS_PUMP_LAW.Ch
    pressure_scale: float = 1.0e5
    speed_scale: float = 0.1
    fraction_floor: float = 1.0e-3

    def __post_init__(self) -> None:
        for name in ("Cl", "Ct", "Cs", "Cc", "Ch"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"FourQuadrantLossLaw: coefficient {name} = {value!r} [1] "
                                 f"must be finite and >= 0 (a negative loss term would "
                                 f"deliver power in some quadrant)")
        for name in ("pressure_scale", "speed_scale", "fraction_floor"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"FourQuadrantLossLaw: {name} = {value!r} must be finite "
                                 f"and positive")

    @classmethod
    def from_law(cls, law: FiveCoefficientLaw, **scales: float) -> FourQuadrantLossLaw:
        """The four-quadrant reading of a `FiveCoefficientLaw` with the default swash
        exponents and non-negative coefficients (`scales`: the floors, see above)."""
        if law.exponents != SwashExponents.DEFAULT:
            raise ValueError(f"FourQuadrantLossLaw.from_law: the law's swash exponents "
                             f"{law.exponents!r} are not SwashExponents.DEFAULT, whose "
                             f"terms the four-quadrant law reads")
        return cls(**law.coefficients, **scales)

    def leakage(self, dp: Scalar, w: Scalar, mu: Scalar, x: Scalar, D: Scalar) -> Scalar:
        Ps = smooth_abs(dp, self.pressure_scale)
        ws = smooth_abs(w, self.speed_scale)
        xs = smooth_abs(x, self.fraction_floor)
        return D * (self.Cl * dp / mu + self.Ct * sqrt(xs * ws / (mu * Ps)) * dp)

    def friction(self, dp: Scalar, w: Scalar, mu: Scalar, x: Scalar, D: Scalar) -> Scalar:
        Ps = smooth_abs(dp, self.pressure_scale)
        ws = smooth_abs(w, self.speed_scale)
        xs = smooth_abs(x, self.fraction_floor)
        return D * (self.Cc * mu * w
                    + (self.Cs * xs * Ps + self.Ch * sqrt(mu * xs * ws * Ps)) * w / ws)


#: The four-quadrant machines' default loss law: the thesis's pump coefficients.
FOUR_QUADRANT_LAW = FourQuadrantLossLaw()


class EfficiencyPoint(NamedTuple):
    """One measured operating point for `fit_efficiency_coefficients`. Leave an efficiency
    NaN when it was not measured at this point."""

    pressure: float                 #: pressure difference P [Pa]
    speed: float                    #: shaft speed w [rad/s]
    viscosity: float                #: dynamic viscosity mu [Pa s]
    fraction: float                 #: swash fraction x [1]
    volumetric: float = math.nan    #: measured eta_v [1]
    torque: float = math.nan        #: measured eta_t [1]


@dataclass(frozen=True)
class EfficiencyFit:
    """Result of `fit_efficiency_coefficients`.

    Attributes:
        law: the law with the fitted coefficients.
        coefficients: fitted values by name.
        residuals: fitted minus measured efficiency [1], one per measured value, in the
            order of `kinds`.
        kinds: ``"volumetric"`` or ``"torque"`` per residual.
        residual_norm: Euclidean norm of `residuals` [1].
        rank: rank of the (column-scaled) regression matrix; below the number of
            coefficients the data do not determine them all.
    """

    law: LinearLossLaw
    coefficients: dict[str, float]
    residuals: np.ndarray
    kinds: tuple[str, ...]
    residual_norm: float
    rank: int


def fit_efficiency_coefficients(points: Iterable[EfficiencyPoint | Sequence[float]],
                                law: LinearLossLaw) -> EfficiencyFit:
    """Least-squares fit of a law's coefficients to measured efficiencies (thesis eq 3.1).

    Each measured eta_v gives the row ``sum_k C_k f_k = 1 - eta_v`` and each measured eta_t
    the row ``sum_j C_j g_j = 1 - eta_t``; the stacked system is solved by
    ``numpy.linalg.lstsq`` (the thesis used MATLAB's mldivide) after scaling each column to
    unit norm, since the coefficients differ by fourteen orders of magnitude.

    Args:
        points: `EfficiencyPoint`s or tuples (P [Pa], w [rad/s], mu [Pa s], x [1],
            eta_v, eta_t), NaN for an efficiency not measured.
        law: the law to fit; its coefficient values are ignored, its structure (and swash
            exponents) used.
    """
    names = law.volumetric_coefficients + law.torque_coefficients
    rows: list[np.ndarray] = []
    rhs: list[float] = []
    kinds: list[str] = []
    for raw in points:
        point = EfficiencyPoint(*raw)
        args = (point.pressure, point.speed, point.viscosity, point.fraction)
        for kind, measured, terms in (
            ("volumetric", point.volumetric, law.volumetric_terms),
            ("torque", point.torque, law.torque_terms),
        ):
            if measured is None or not np.isfinite(measured):
                continue
            values = terms(*args)
            rows.append(np.array([float(values.get(k, 0.0)) for k in names]))
            rhs.append(1.0 - float(measured))
            kinds.append(kind)
    if not rows:
        raise ValueError("fit_efficiency_coefficients: no measured efficiency in the points")
    A = np.vstack(rows)
    b = np.asarray(rhs)
    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0] = 1.0
    solution, _, rank, _ = np.linalg.lstsq(A / scale, b, rcond=None)
    coefficients = dict(zip(names, (solution / scale).tolist()))
    residuals = b - A @ (solution / scale)
    return EfficiencyFit(
        law=law.with_coefficients(**coefficients),
        coefficients=coefficients,
        residuals=residuals,
        kinds=tuple(kinds),
        residual_norm=float(np.linalg.norm(residuals)),
        rank=int(rank),
    )
