"""Shared pieces of the component library: partial components and smoothing helpers.

Partials declare the ports that many components have in common, so that a component adds
only what is its own (as ``Modelica.Mechanics.Rotational.Interfaces``):

- `PartialTwoPorts`: hydraulic ports `port_a`, `port_b`.
- `PartialFlowElement`: two ports and no storage; one flow `q` from a to b and the pressure
  drop `dp = port_a.p - port_b.p`.
- `PartialTwoFlanges`: rotational flanges `flange_a`, `flange_b`.
- `PartialCompliantFlanges`: two flanges and no inertia; one torque `tau` through the
  element and the relative speed `w_rel = flange_b.w - flange_a.w`.

The smoothing helpers replace ``abs``, ``max``, ``min`` and ``sign`` by expressions that are
infinitely differentiable, so that integrators and Newton iterations never meet a kink. Each
takes a `width` in the unit of its argument: the region around the kink that is rounded off.
They accept floats, numpy arrays and CasADi expressions alike.
"""

from __future__ import annotations

from typing import Any, Union

import casadi as ca
import numpy as np

from ..component import Component
from ..ports import Flange, HydraulicPort

#: A number, a numpy array or a CasADi expression: what the helpers and laws accept.
Scalar = Union[float, np.ndarray, ca.SX, ca.MX, ca.DM]

_CASADI_TYPES = (ca.SX, ca.MX, ca.DM)

#: The circuit's maximum pressure, the thesis's parameter table: "Max Pressure 35 MPa" (appendix).
#: Read here as the rated (continuous) pressure of its machines, hose and valves.
THESIS_MAX_PRESSURE = "35 MPa"
#: Peak (intermittent) pressure rating. Assumption: the thesis gives none; axial-piston
#: datasheets put the peak some 10-15 % above the rated pressure (40 MPa = 8/7 of 35 MPa).
ASSUMED_PEAK_PRESSURE = "40 MPa"
RATED_PRESSURE_SOURCE = ('thesis, parameter table: "Max Pressure 35 MPa" (appendix), the '
                         'circuit\'s maximum pressure read as the rated pressure')
PEAK_PRESSURE_SOURCE = ("assumption: the thesis gives no peak rating; axial-piston datasheets "
                        "put it some 10-15 % above the rated pressure (8/7 of 35 MPa)")


def is_symbolic(*values: Any) -> bool:
    """Whether any of `values` is a CasADi expression (then CasADi math is used)."""
    return any(isinstance(v, _CASADI_TYPES) for v in values)


def sqrt(x: Scalar) -> Scalar:
    """Square root of a float, numpy array or CasADi expression."""
    return ca.sqrt(x) if is_symbolic(x) else np.sqrt(x)


def log10(x: Scalar) -> Scalar:
    """Decimal logarithm of a float, numpy array or CasADi expression."""
    return ca.log10(x) if is_symbolic(x) else np.log10(x)


def power(x: Scalar, y: Scalar) -> Scalar:
    """``x ** y`` for floats, numpy arrays and CasADi expressions."""
    return ca.power(x, y) if is_symbolic(x, y) else np.power(x, y)


def smooth_abs(x: Scalar, width: float) -> Scalar:
    """Smooth absolute value ``sqrt(x^2 + width^2)``: at least `width`, within `width` of
    ``|x|`` everywhere. Use it where a positive lower bound is wanted (a floor)."""
    return sqrt(x * x + width * width)


def smooth_magnitude(x: Scalar, width: float) -> Scalar:
    """Smooth ``|x|`` that is zero at zero: ``x^2 / sqrt(x^2 + width^2)``, which equals
    ``x * smooth_sign(x, width)``. Use it where the magnitude multiplies a direction."""
    return x * x / sqrt(x * x + width * width)


def smooth_sign(x: Scalar, width: float) -> Scalar:
    """Smooth sign ``x / sqrt(x^2 + width^2)`` in (-1, 1): about ``sign(x)`` for
    ``|x| >> width``, linear in `x` (slope 1/width) near zero."""
    return x / sqrt(x * x + width * width)


def smooth_max(a: Scalar, b: Scalar, width: float) -> Scalar:
    """Smooth maximum ``(a + b + sqrt((a - b)^2 + width^2)) / 2``, at least ``max(a, b)``
    and within ``width / 2`` of it (the error falls off as ``width^2 / (4 |a - b|)``)."""
    return 0.5 * (a + b + sqrt((a - b) * (a - b) + width * width))


def smooth_min(a: Scalar, b: Scalar, width: float) -> Scalar:
    """Smooth minimum ``(a + b - sqrt((a - b)^2 + width^2)) / 2``, at most ``min(a, b)``."""
    return 0.5 * (a + b - sqrt((a - b) * (a - b) + width * width))


def smooth_ramp(x: Scalar, width: float) -> Scalar:
    """Smooth ``max(x, 0)`` with exponential tails: ``width * log(1 + exp(x / width))``,
    evaluated without overflow. It is ``width * ln 2`` at zero and within
    ``width * exp(-|x|/width)`` of ``max(x, 0)`` elsewhere."""
    z = x / width
    if is_symbolic(x):
        return width * (ca.fmax(z, 0) + ca.log1p(ca.exp(-ca.fabs(z))))
    return width * (np.maximum(z, 0) + np.log1p(np.exp(-np.abs(z))))


def smooth_floor(x: Scalar, floor: float, width: float | None = None) -> Scalar:
    """`x`, smoothly kept above `floor`: ``smooth_max(x, floor, width)`` (width defaults to
    `floor`)."""
    return smooth_max(x, floor, floor if width is None else width)


def smooth_clamp(x: Scalar, low: float, high: float, width: float) -> Scalar:
    """`x`, smoothly kept inside [low, high]: ``low + r(x - low) - r(x - high)`` with the
    smooth ramp ``r(t) = smooth_max(t, 0, width)``. As r's slope lies in (0, 1), the result
    is the integral of a slope in (0, 1) over an interval of length ``high - low`` and so
    stays strictly inside (low, high), unlike a smooth maximum then a smooth minimum, which
    undershoots `low` by about ``width^2 / (4 (high - low))``; within ``width / 2`` of the
    hard clamp at the corners and closer away from them."""
    return low + smooth_max(x - low, 0.0, width) - smooth_max(x - high, 0.0, width)


class PartialTwoPorts(Component):
    """Two hydraulic ports.

    # Ports
    - `port_a`, `port_b`: HydraulicPort (pressure `p` [Pa], flow `q` [m^3/s] into the part).
    """

    def build(self) -> None:
        self.port_a = HydraulicPort("port a")
        self.port_b = HydraulicPort("port b")


class PartialFlowElement(PartialTwoPorts):
    """A hydraulic element that stores no fluid: what enters at `port_a` leaves at `port_b`.

    # Variables
    - `q` [m^3/s]: volume flow from `port_a` to `port_b`.
    - `dp` [Pa]: pressure drop ``port_a.p - port_b.p``.

    # Equations
        port_a.q = q,  port_b.q = -q,  dp = port_a.p - port_b.p
    """

    def build(self) -> None:
        super().build()
        self.q = self.variable("q", unit="m3/s", description="volume flow from port_a to port_b",
                               nominal=1.0e-3)
        self.dp = self.variable("dp", unit="Pa", description="pressure drop port_a.p - port_b.p",
                                nominal=1.0e7)
        self.equations(
            self.port_a.q == self.q,
            self.port_b.q == -self.q,
            self.dp == self.port_a.p - self.port_b.p,
        )


class PartialTwoFlanges(Component):
    """Two rotational flanges.

    # Ports
    - `flange_a`, `flange_b`: Flange (speed `w` [rad/s], torque `tau` [N m] acting on the part).
    """

    def build(self) -> None:
        self.flange_a = Flange("flange a")
        self.flange_b = Flange("flange b")


class PartialCompliantFlanges(PartialTwoFlanges):
    """Two flanges with a torque through the element and no inertia between them.

    # Variables
    - `tau` [N m]: torque transmitted from `flange_a` to `flange_b`
      (``flange_b.tau = tau``, ``flange_a.tau = -tau``).
    - `w_rel` [rad/s]: relative speed ``flange_b.w - flange_a.w``.
    """

    def build(self) -> None:
        super().build()
        self.tau = self.variable("tau", unit="N.m", description="transmitted torque",
                                 nominal=100.0)
        self.w_rel = self.variable("w_rel", unit="rad/s", description="relative speed",
                                   nominal=100.0)
        self.equations(
            self.flange_b.tau == self.tau,
            self.flange_a.tau == -self.tau,
            self.w_rel == self.flange_b.w - self.flange_a.w,
        )
