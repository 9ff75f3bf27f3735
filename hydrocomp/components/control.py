"""Controllers as components: PID with derivative filter, limits and anti-windup, saturation,
and linear time-invariant controllers in state-space form.

Signals are dimensionless unless a unit is given; the controller does not know what it
controls. All blocks are causal: RealInputs in, a RealOutput out.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from ..component import Component, Parameter, der
from ..errors import ParameterError


class PID(Component):
    """PID controller in ideal (ISA) form with a first-order derivative filter, output limits
    and back-calculation anti-windup.

    Equations (e = setpoint - measurement)::

        v  = k (e + I + D)                unsaturated control
        dI/dt = e / Ti + (y - v) / (k Tt)  integral, with back-calculation of the excess
        D  = Nd (e - d),  dd/dt = Nd (e - d) / Td     D(s) = Td s / (1 + s Td/Nd) e
        y  = min(max(v, y_min), y_max)

    Back-calculation (Astrom and Hagglund) bleeds the integral when the output saturates, at
    the rate 1/Tt, so the integrator cannot wind up while the actuator is at a limit; the
    thesis's controller wound up at swash saturation before anti-windup was added.

    # Parameters
    - `k` [1]: proportional gain (output units per error unit), > 0; default 1
    - `Ti` [s]: integral time, > 0; default 1 s
    - `Td` [s]: derivative time, >= 0 (0 disables the derivative); default 0
    - `Nd` [1]: derivative filter: the derivative acts up to about Nd/Td rad/s, > 0;
      default 10
    - `Tt` [s]: tracking time of the anti-windup, > 0; default 1 s
    - `y_min`, `y_max`: output limits; default none (-inf, inf)

    # Ports
    - `setpoint`, `measurement`: RealInputs; `y`: RealOutput

    # Variables
    - `I` [1]: integral state (starts at `I_start`); `d` [1]: derivative filter state
    """

    k = Parameter(1.0, "1", "proportional gain", min=0.0, min_inclusive=False)
    Ti = Parameter(1.0, "s", "integral time", min=0.0, min_inclusive=False)
    Td = Parameter(0.0, "s", "derivative time", min=0.0)
    Nd = Parameter(10.0, "1", "derivative filter ratio", min=0.0, min_inclusive=False)
    Tt = Parameter(1.0, "s", "anti-windup tracking time", min=0.0, min_inclusive=False)
    y_min = Parameter(-np.inf, "1", "lower output limit", allow_infinite=True)
    y_max = Parameter(np.inf, "1", "upper output limit", allow_infinite=True)

    def __init__(self, name: str | None = None, *, I_start: float = 0.0,
                 error_nominal: float = 1.0, **parameters: float) -> None:
        self.I_start = float(I_start)
        self.error_nominal = float(error_nominal)
        super().__init__(name, **parameters)

    def build(self) -> None:
        r = self.input("setpoint", description="desired value")
        m = self.input("measurement", description="measured value")
        e = r - m
        integral = self.variable("I", start=self.I_start, nominal=self.error_nominal,
                                 description="integral of the error over Ti")
        d = self.variable("d", start=0.0, nominal=self.error_nominal,
                          description="derivative filter state")
        # The filter state follows e with time constant Td/Nd; D vanishes when Td = 0.
        derivative = ca.if_else(self.Td > 0, self.Nd * (e - d), 0.0)
        tau_filter = ca.if_else(self.Td > 0, self.Td / self.Nd, 1.0)
        v = self.k * (e + integral + derivative)
        y = ca.fmin(ca.fmax(v, self.y_min), self.y_max)
        self.equations(
            der(d) == (e - d) / tau_filter,
            der(integral) == e / self.Ti + (y - v) / (self.k * self.Tt),
        )
        self.output("y", y, description="control signal (limited)")
        self.output("unlimited", v, description="control signal before the limits")

    def check(self) -> None:
        if self.parameter_value("y_min") >= self.parameter_value("y_max"):
            raise ParameterError(
                f"{self.label()}: y_min = {self.parameter_value('y_min')} must be below "
                f"y_max = {self.parameter_value('y_max')}")

    @classmethod
    def from_parallel(cls, name: str, kp: float, ki: float, kd: float = 0.0,
                      **parameters: float) -> PID:
        """A PID from parallel gains ``u = kp e + ki int(e) + kd de/dt``:
        ``k = kp, Ti = kp/ki, Td = kd/kp``; without `kd` a PI controller (Td = 0)."""
        if kp <= 0 or ki <= 0 or kd < 0:
            raise ParameterError(f"PID {name!r}: parallel gains need kp > 0, ki > 0, kd >= 0; "
                                 f"got kp = {kp}, ki = {ki}, kd = {kd}")
        return cls(name, k=kp, Ti=kp / ki, Td=kd / kp, **parameters)


class FirstOrder(Component):
    """First-order lag: T dy/dt = k u - y (a measurement filter).

    # Parameters
    - `T` [s]: time constant, > 0; `k` [1]: gain.

    # Configuration (keywords)
    - `unit`: of the filtered signal, its input and output alike (default unspecified: any
      signal); `nominal`: its typical size.

    # Ports
    - `u`: RealInput; `y`: RealOutput (a state, starting at `y_start`).
    """

    T = Parameter(0.1, "s", "time constant", min=0.0, min_inclusive=False)
    k = Parameter(1.0, "1", "gain")

    def __init__(self, name: str | None = None, *, y_start: float = 0.0,
                 nominal: float = 1.0, unit: str = "", **parameters: float) -> None:
        self.y_start = float(y_start)
        self.nominal = nominal
        self.unit = unit
        super().__init__(name, **parameters)

    def build(self) -> None:
        u = self.input("u", nominal=self.nominal, unit=self.unit)
        y = self.variable("x", start=self.y_start, nominal=self.nominal, unit=self.unit,
                          description="filtered value")
        self.equation(self.T * der(y) == self.k * u - y)
        self.output("y", y, nominal=self.nominal, unit=self.unit)


class Gain(Component):
    """Scales a signal and says what its value is: y = k u, with `y` in `unit`.

    Put it between a block whose output has no unit (a PID, a `Constant`) and an input with
    a physical unit, to state the conversion: a PID whose output means rpm drives a speed
    input [rad/s] through ``Gain("rpm", k=math.pi / 30, unit="rad/s")``.

    # Parameters
    - `k`: the factor (1), in the output's unit per unit of the input.

    # Configuration (keywords)
    - `unit`: of the output `y` (default unspecified); `nominal`: its typical size.

    # Ports
    - `u`: RealInput, any unit; `y`: RealOutput in `unit`.
    """

    k = Parameter(1.0, "", "factor")

    def __init__(self, name: str | None = None, *, unit: str = "", nominal: float = 1.0,
                 **parameters: float) -> None:
        self.unit = unit
        self.nominal = nominal
        super().__init__(name, **parameters)

    def build(self) -> None:
        u = self.input("u", description="signal in")
        self.output("y", self.k * u, unit=self.unit, nominal=self.nominal,
                    description="k u")


class Saturation(Component):
    """Output limited to [y_min, y_max]: y = min(max(u, y_min), y_max).

    # Parameters
    - `y_min`, `y_max`: limits

    # Ports
    - `u`: RealInput; `y`: RealOutput
    """

    y_min = Parameter(0.0, "1", "lower limit")
    y_max = Parameter(1.0, "1", "upper limit")

    def build(self) -> None:
        u = self.input("u")
        self.output("y", ca.fmin(ca.fmax(u, self.y_min), self.y_max))

    def check(self) -> None:
        if self.parameter_value("y_min") >= self.parameter_value("y_max"):
            raise ParameterError(
                f"{self.label()}: y_min = {self.parameter_value('y_min')} must be below "
                f"y_max = {self.parameter_value('y_max')}")


class StateSpaceController(Component):
    """Continuous LTI controller ``dx/dt = A x + B e + L (y - v)``, ``v = gain (C x + D e) +
    offset``, ``y = min(max(v, y_min), y_max)``, acting on the error
    ``e = setpoint - measurement``.

    The matrices are structural (they fix the number of states) and are given to the
    constructor; `gain` scales the output and is a tunable parameter. The optional
    anti-windup gain `L` (one entry per state, default zero: no anti-windup) feeds the
    excess of the limited over the unlimited output back into the states, as
    back-calculation does for a PID, so that the states stop winding up while the output is
    at a limit.

    # Parameters
    - `gain` [1]: output scaling
    - `y_min`, `y_max`: output limits (infinite by default)

    # Ports
    - `setpoint`, `measurement`: RealInputs; `y`: RealOutput
    """

    gain = Parameter(1.0, "1", "output scaling")
    y_min = Parameter(-np.inf, "1", "lower output limit", allow_infinite=True)
    y_max = Parameter(np.inf, "1", "upper output limit", allow_infinite=True)

    def __init__(self, name: str | None = None, *, A: Sequence[Sequence[float]],
                 B: Sequence[Sequence[float]], C: Sequence[Sequence[float]],
                 D: Sequence[Sequence[float]] | float = 0.0, offset: float = 0.0,
                 anti_windup: Sequence[float] | None = None,
                 state_nominal: float = 1.0, **parameters: float) -> None:
        self.A = np.atleast_2d(np.asarray(A, dtype=float))
        n = self.A.shape[0]
        self.B = np.asarray(B, dtype=float).reshape(n, 1)
        self.C = np.asarray(C, dtype=float).reshape(1, n)
        self.D = float(np.asarray(D, dtype=float).ravel()[0])
        self.offset = float(offset)
        self.anti_windup = (np.zeros(n) if anti_windup is None
                            else np.asarray(anti_windup, dtype=float).reshape(n))
        self.state_nominal = state_nominal
        if self.A.shape != (n, n):
            raise ParameterError(f"StateSpaceController {name!r}: A must be square, got "
                                 f"shape {self.A.shape}")
        super().__init__(name, **parameters)

    def build(self) -> None:
        e = self.input("setpoint") - self.input("measurement")
        x = ca.vertcat(*[self.variable(f"x{k}", nominal=self.state_nominal)
                         for k in range(self.A.shape[0])])
        v = self.gain * ((ca.DM(self.C) @ x)[0] + self.D * e) + self.offset
        y = ca.fmin(ca.fmax(v, self.y_min), self.y_max)
        dx = ca.DM(self.A) @ x + ca.DM(self.B) * e + ca.DM(self.anti_windup) * (y - v)
        for k in range(self.A.shape[0]):
            self.equation(der(x[k]) == dx[k])
        self.output("y", y)
