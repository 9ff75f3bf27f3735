"""Optimal motor displacement of a hydrostatic transmission (thesis section 3, Table 3).

For a speed ratio ``r = w_m / w_p`` and an output torque ``T`` the transmission can run at
many motor displacements: a smaller motor needs more pressure for the same torque and less
flow for the same speed, and the losses of both machines move with it. The displacement that
maximizes the overall efficiency ``eta = (T w_m) / (T_p w_p)`` (motor shaft power over pump
shaft power; ``eta_pump * eta_motor`` when no flow leaks between the machines) is what a
variable motor should be set to. The thesis found it by sweeping 140 displacements per
operating point; here each point is one small nonlinear program solved by IPOPT.

Where the equations come from
-----------------------------
`SteadyTransmission` assembles the circuit from the component library and compiles it::

    prime_mover (SpeedSource, w_p) -> pump (VariableDisplacementPump)
        -> line (Hose, + leakage: LaminarLeakage to the tank) -> motor (VariableDisplacementMotor)
        -> load (SpeedSource, w_m = r w_p);   tank (Tank) on the low-pressure side

The compiled model has one state, the line pressure P, and two inputs, the swash fractions.
At steady state ``der(P) = 0``, i.e. the flow into the line vanishes; the motor torque is the
required torque. So the operating point is fixed by the component equations themselves:

    pump:   Q_p = eta_vp(P, w_p, mu, x_p) x_p D_p w_p        T_p = x_p D_p P / eta_tp
    motor:  Q_m = x_m D_m w_m / eta_vm(P, w_m, mu, x_m)       T   = eta_tm x_m D_m P
    line:   Q_p - Q_m - K P = 0                                (steady state)

The machines evaluate their efficiency law through a `Regularization`. For optimization the
raw law is wanted (a point with an efficiency <= 0 is infeasible, not rounded off), so the
circuit is built with `RAW_LAW`, a regularization whose floors and widths are far below any
operating point: there the machines follow the raw law to about 1e-12, except that they cap
an efficiency at 1 (the thesis's motor law gives eta_vm up to about 1.0002 at low pressure).
Feasibility (every efficiency > 0) is judged on the raw law objects themselves.

The nonlinear program (one per operating point, built once with parameters)::

    variables   x_m in [x_min, 1], x_p in [x_min, 1], P in [P_min, P_max]
    parameters  r, T, mu, w_p
    maximize    eta = motor.shaft_power / pump.shaft_power
    subject to  flow into the line = 0, motor.torque = T,
                eta_vp, eta_tp, eta_vm, eta_tm >= min_efficiency   (of the raw laws)

Efficiency against displacement can have more than one local maximum (MODEL.md expects two
at r = 0.5, T = 25 N m; on the reconstructed law the curve there falls monotonically from
its peak at 20.5 cm^3/rev to 0.114 at full displacement), so IPOPT is started from the local
maxima of a coarse sweep and the best solution is kept. The coarse sweep and the brute-force
reference use the same compiled model: at a fixed motor fraction the torque balance is
solved for P and the flow balance for x_p by bisection, unrolled into a CasADi function and
mapped over all points at once.

Batches: the NLP is built once with (r, T, mu, w_p) as parameters; all starts of all points
go to IPOPT in one mapped call. Each start is first solved without the efficiency
constraints; an answer with every efficiency above the bound is also the constrained
optimum (the constraints are inactive there), any other start is solved again with them.

Statuses: ``optimal`` (an interior optimum or at full motor displacement),
``flow-limited`` (the pump is at full displacement: x_p = 1 bounds the motor fraction, as on
the r = 1 row of Table 3), ``pressure-limited`` (P = P_max), ``infeasible`` (no displacement
delivers the torque at that speed with all efficiencies positive, x_p <= 1 and P <= P_max).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import Enum
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np

from ..component import System
from ..components.efficiency import (
    THESIS_MOTOR_LAW,
    THESIS_PUMP_LAW,
    EfficiencyLaw,
    Regularization,
)
from ..components.lines import Hose, LaminarLeakage, Tank
from ..components.machines import (
    THESIS_DISPLACEMENT,
    VariableDisplacementMotor,
    VariableDisplacementPump,
)
from ..components.sources import SpeedSource

#: The thesis's pump speed, 2000 rpm [rad/s].
THESIS_PUMP_SPEED = 2000.0 * math.pi / 30.0

#: Viscosity of 10W oil at 60 C that the thesis's efficiency coefficients need [Pa s].
THESIS_VISCOSITY = 0.018

#: Maximum (relief) pressure of the thesis's circuit [Pa].
THESIS_MAX_PRESSURE = 35.0e6

#: The thesis's sweep: motor displacements 1, 2, ..., 140 cm^3/rev as fractions of 140 [1].
THESIS_SWEEP_FRACTIONS = np.arange(1, 141) / 140.0

#: A regularization far below every operating point of interest: floors of 1e-3 Pa,
#: 1e-9 rad/s and 1e-9, a dividing-loss limit of 1 - 1e-7 and widths of 1e-9 and 1e-12.
#: Wherever every efficiency of the raw law exceeds 1e-6 the machines then follow it to
#: about 1e-12 (relative), which is what an optimizer needs. (Beyond the loss limit the
#: regularized efficiency stays positive, about 1e-7 / loss, where the raw law's is <= 0;
#: feasibility is therefore judged on the raw law itself.)
RAW_LAW = Regularization(pressure_scale=1.0e-3, speed_scale=1.0e-9, fraction_floor=1.0e-9,
                         loss_limit=1.0 - 1.0e-7, limit_width=1.0e-9, loss_width=1.0e-12)

#: The quantities of an operating point, in the order of `SteadyTransmission.point`.
POINT_OUTPUTS = ("motor_torque", "line_inflow", "pump_volumetric_efficiency",
                 "pump_torque_efficiency", "motor_volumetric_efficiency",
                 "motor_torque_efficiency", "efficiency", "pump_torque",
                 "raw_pump_volumetric_efficiency", "raw_pump_torque_efficiency",
                 "raw_motor_volumetric_efficiency", "raw_motor_torque_efficiency")

#: The raw-law efficiencies, on which feasibility is judged.
RAW_EFFICIENCIES = POINT_OUTPUTS[8:12]


class OperatingStatus(str, Enum):
    """How an optimal operating point is limited."""

    OPTIMAL = "optimal"                     #: interior optimum, or full motor displacement
    FLOW_LIMITED = "flow-limited"           #: the pump is at full displacement (x_p = 1)
    PRESSURE_LIMITED = "pressure-limited"   #: the pressure is at its maximum
    INFEASIBLE = "infeasible"               #: no displacement can deliver the point

    def __str__(self) -> str:
        return self.value


def _check_positive(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} = {value!r} must be a positive, finite number")
    return value


# ------------------------------------------------------------------------ steady circuit
class SteadyTransmission:
    """A pump driving a motor through a line, at steady state, from the compiled components.

    Args:
        pump_law, motor_law: efficiency laws of the machines (the thesis's by default).
        pump_displacement, motor_displacement: maximum displacements [m^3/rad]
            (140 cm^3/rev each).
        max_pressure: highest admissible line pressure P_max [Pa] (35 MPa).
        leakage_coefficient: laminar leakage K from the line to the tank [m^3/(s Pa)];
            0 (none) by default, as in the thesis's displacement study.
        regularization: how the machines evaluate their laws (`RAW_LAW`).
        pressure_bracket: lowest pressure of the torque-balance bisection [Pa] (1 kPa).

    Attributes:
        system: the uncompiled `System`.
        model: the compiled `Model` (state ``line.p``, inputs ``pump.swash_fraction`` and
            ``motor.swash_fraction``).
        point: CasADi Function ``(x_m, x_p, P, r, mu, w_p) -> POINT_OUTPUTS``: of the
            compiled circuit the motor torque [N m], the flow into the line [m^3/s], the four
            machine efficiencies [1], the overall efficiency (motor over pump shaft power)
            [1] and the pump's input torque [N m]; then the four efficiencies of the raw
            laws [1], on which feasibility is judged.
        fixed_displacement: CasADi Function ``(x_m, r, T, mu, w_p) -> (P, x_p,
            torque_reachable, flow_reachable, *POINT_OUTPUTS)``: the steady state at a given
            motor fraction (see `at_motor_fraction`).
    """

    def __init__(self, pump_law: EfficiencyLaw = THESIS_PUMP_LAW,
                 motor_law: EfficiencyLaw = THESIS_MOTOR_LAW, *,
                 pump_displacement: float = THESIS_DISPLACEMENT,
                 motor_displacement: float = THESIS_DISPLACEMENT,
                 max_pressure: float = THESIS_MAX_PRESSURE,
                 leakage_coefficient: float = 0.0,
                 regularization: Regularization = RAW_LAW,
                 pressure_bracket: float = 1.0e3, bisection_steps: int = 50) -> None:
        self.pump_law = pump_law
        self.motor_law = motor_law
        self.pump_displacement = _check_positive("pump_displacement", pump_displacement)
        self.motor_displacement = _check_positive("motor_displacement", motor_displacement)
        self.max_pressure = _check_positive("max_pressure", max_pressure)
        self.leakage_coefficient = float(leakage_coefficient)
        if not (math.isfinite(self.leakage_coefficient) and self.leakage_coefficient >= 0):
            raise ValueError(f"leakage_coefficient = {leakage_coefficient!r} [m^3/(s Pa)] "
                             f"must be >= 0")
        self.regularization = regularization
        self.pressure_bracket = _check_positive("pressure_bracket", pressure_bracket)
        if not self.pressure_bracket < self.max_pressure:
            raise ValueError(f"pressure_bracket = {pressure_bracket!r} Pa must lie below "
                             f"max_pressure = {max_pressure!r} Pa")
        self.bisection_steps = int(bisection_steps)
        self.system = self._circuit()
        self.model = self.system.compile()
        self.point = self._point_function()
        self._fixed: dict[int, ca.Function] = {}
        self.fixed_displacement = self.fixed_displacement_function(self.bisection_steps)

    def _circuit(self) -> System:
        s = System("steady_transmission")
        s.add(SpeedSource("prime_mover", speed=THESIS_PUMP_SPEED),
              VariableDisplacementPump("pump", efficiency=self.pump_law,
                                       regularization=self.regularization,
                                       displacement=self.pump_displacement),
              Hose("line"),
              LaminarLeakage("leakage", K=self.leakage_coefficient),
              VariableDisplacementMotor("motor", efficiency=self.motor_law,
                                        regularization=self.regularization,
                                        displacement=self.motor_displacement),
              SpeedSource("load", speed=THESIS_PUMP_SPEED),
              Tank("tank"))
        s.connect(s.prime_mover.flange, s.pump.flange)
        s.connect(s.load.flange, s.motor.flange)
        s.connect(s.pump.port_b, s.line.port_a, s.leakage.port_a)
        s.connect(s.line.port_b, s.motor.port_a)
        s.connect(s.tank.port, s.pump.port_a, s.motor.port_b, s.leakage.port_b)
        return s

    def _point_function(self) -> ca.Function:
        m = self.model
        x_m, x_p, P = ca.SX.sym("x_m"), ca.SX.sym("x_p"), ca.SX.sym("P")
        r, mu, w_p = ca.SX.sym("r"), ca.SX.sym("mu"), ca.SX.sym("w_p")
        inputs = {"pump.swash_fraction": x_p, "motor.swash_fraction": x_m}
        values = {"prime_mover.speed": w_p, "load.speed": r * w_p,
                  "pump.viscosity": mu, "motor.viscosity": mu}
        p = ca.vertcat(*[values.get(n, float(v)) for n, v in zip(m.parameter_names, m.p0)])
        u = ca.vertcat(*[inputs[n] for n in m.input_names])
        if m.state_names != ["line.p"] or m.nz != 0:
            raise RuntimeError(f"the steady transmission compiled to states {m.state_names} "
                               f"and {m.nz} algebraic variables; expected the line pressure "
                               f"alone")

        def expr(name: str) -> ca.SX:
            e = m.expression(name)
            return ca.substitute(e, ca.vertcat(m.t, m.x, m.u, m.p),
                                 ca.vertcat(0.0, P, u, p))

        w_m = r * w_p
        outputs = [
            expr("motor.torque"),
            expr("line.port_a.q") + expr("line.port_b.q"),
            expr("pump.volumetric_efficiency"), expr("pump.torque_efficiency"),
            expr("motor.volumetric_efficiency"), expr("motor.torque_efficiency"),
            expr("motor.shaft_power") / expr("pump.shaft_power"),
            expr("pump.torque"),
            # Feasibility is judged on the raw law: the machines follow it wherever every
            # efficiency lies in (1e-6, 1] (see RAW_LAW); they cap an efficiency above 1
            # (the motor's negative Ct gives eta_vm slightly above 1 at low pressure).
            self.pump_law.volumetric(P, w_p, mu, x_p), self.pump_law.torque(P, w_p, mu, x_p),
            self.motor_law.volumetric(P, w_m, mu, x_m),
            self.motor_law.torque(P, w_m, mu, x_m),
        ]
        return ca.Function("operating_point", [x_m, x_p, P, r, mu, w_p], outputs,
                           ["x_m", "x_p", "P", "r", "mu", "w_p"], list(POINT_OUTPUTS))

    def fixed_displacement_function(self, steps: int) -> ca.Function:
        """The steady state at a fixed motor fraction by `steps` bisection steps, unrolled:
        P from the torque balance (geometric steps between `pressure_bracket` and P_max),
        then x_p from the flow balance (on [0, 1]). 50 steps resolve P to about 1e-14
        (relative) and x_p to 1e-15; 14 steps, enough for starting points, to 6e-4 and
        6e-5."""
        if steps in self._fixed:
            return self._fixed[steps]
        x_m, r, T, mu, w_p = (ca.SX.sym(n) for n in ("x_m", "r", "T", "mu", "w_p"))
        point = self.point

        def torque(P: ca.SX) -> ca.SX:
            return point(x_m, 1.0, P, r, mu, w_p)[0]

        def inflow(x_p: ca.SX, P: ca.SX) -> ca.SX:
            return point(x_m, x_p, P, r, mu, w_p)[1]

        lo, hi = ca.log(self.pressure_bracket), ca.log(self.max_pressure)
        for _ in range(steps):
            mid = 0.5 * (lo + hi)
            below = torque(ca.exp(mid)) < T
            lo, hi = ca.if_else(below, mid, lo), ca.if_else(below, hi, mid)
        P = ca.exp(0.5 * (lo + hi))
        # Reachability within 1e-8 of the scale, the NLP's feasibility tolerance, so that a
        # point exactly at a limit (an optimum at x_p = 1, say) counts as feasible.
        torque_reachable = (torque(self.max_pressure)
                            >= T - 1e-8 * self.motor_displacement * self.max_pressure)
        lo_x, hi_x = ca.SX(0.0), ca.SX(1.0)
        for _ in range(steps):
            mid = 0.5 * (lo_x + hi_x)
            short = inflow(mid, P) < 0
            lo_x, hi_x = ca.if_else(short, mid, lo_x), ca.if_else(short, hi_x, mid)
        x_p = 0.5 * (lo_x + hi_x)
        flow_reachable = inflow(1.0, P) >= -1e-8 * self.pump_displacement * w_p
        at = point(x_m, x_p, P, r, mu, w_p)
        function = ca.Function("fixed_displacement", [x_m, r, T, mu, w_p],
                               [P, x_p, torque_reachable, flow_reachable, *at],
                               ["x_m", "r", "T", "mu", "w_p"],
                               ["P", "x_p", "torque_reachable", "flow_reachable",
                                *POINT_OUTPUTS])
        self._fixed[steps] = function
        return function

    # -------------------------------------------------------------------- evaluation
    def evaluate(self, motor_fraction: Any, pump_fraction: Any, pressure: Any,
                 speed_ratio: Any, viscosity: Any = THESIS_VISCOSITY,
                 pump_speed: Any = THESIS_PUMP_SPEED) -> dict[str, np.ndarray]:
        """`point` at many operating points (arguments broadcast against each other).

        Returns the arrays of `POINT_OUTPUTS` by name, shaped like the broadcast arguments.
        """
        args = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (
            motor_fraction, pump_fraction, pressure, speed_ratio, viscosity, pump_speed)))
        out = evaluate_mapped(self.point, args)
        return dict(zip(POINT_OUTPUTS, out))

    def at_motor_fraction(self, motor_fraction: Any, speed_ratio: Any, torque: Any,
                          viscosity: Any = THESIS_VISCOSITY,
                          pump_speed: Any = THESIS_PUMP_SPEED, *,
                          bisection_steps: int | None = None) -> SteadyStates:
        """The steady state at prescribed motor fractions (the thesis's sweep step).

        The torque balance ``motor.torque(P) = T`` is solved for the pressure and then the
        flow balance for the pump fraction, both by bisection (the motor torque rises with P
        and the pump flow with x_p where they are positive). A point is feasible when the
        torque is reachable below P_max, the flow below x_p = 1, and all four efficiencies
        are positive. Arguments broadcast against each other; `bisection_steps` defaults
        to the transmission's.
        """
        args = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (
            motor_fraction, speed_ratio, torque, viscosity, pump_speed)))
        if np.any(args[0] <= 0) or np.any(args[0] > 1):
            raise ValueError("motor fractions must lie in (0, 1]")
        if np.any(args[1] <= 0):
            raise ValueError("speed ratios must be positive (the law needs w_m > 0)")
        steps = self.bisection_steps if bisection_steps is None else int(bisection_steps)
        P, x_p, torque_ok, flow_ok, *out = evaluate_mapped(self.fixed_displacement_function(steps),
                                                   args)
        values = dict(zip(POINT_OUTPUTS, out))
        efficiencies = np.stack([values[k] for k in RAW_EFFICIENCIES])
        feasible = (torque_ok > 0.5) & (flow_ok > 0.5) & np.all(efficiencies > 0, axis=0)
        return SteadyStates(motor_fraction=args[0], pump_fraction=x_p, pressure=P,
                            efficiency=values["efficiency"],
                            pump_volumetric_efficiency=values["pump_volumetric_efficiency"],
                            pump_torque_efficiency=values["pump_torque_efficiency"],
                            motor_volumetric_efficiency=values["motor_volumetric_efficiency"],
                            motor_torque_efficiency=values["motor_torque_efficiency"],
                            torque_reachable=torque_ok > 0.5, flow_reachable=flow_ok > 0.5,
                            feasible=feasible)


@lru_cache(maxsize=64)
def map_of(function: ca.Function, n: int) -> ca.Function:
    return function.map(n)


@lru_cache(maxsize=16)
def stacked(function: ca.Function) -> ca.Function:
    """`function` with its scalar inputs stacked into one column and its scalar outputs
    stacked into one: one conversion per call instead of one per argument."""
    args = [ca.SX.sym(function.name_in(k)) for k in range(function.n_in())]
    out = function(*args)
    out = out if isinstance(out, (list, tuple)) else [out]
    return ca.Function(f"{function.name()}stacked", [ca.vertcat(*args)], [ca.vertcat(*out)])


def evaluate_mapped(function: ca.Function, args: Sequence[np.ndarray]) -> list[np.ndarray]:
    """Evaluate a scalar-in, scalar-out Function over equally shaped arrays."""
    shape = args[0].shape
    n = int(np.prod(shape)) if shape else 1
    if n == 0:
        return [np.zeros(shape) for _ in range(function.n_out())]
    rows = np.vstack([np.asarray(a, dtype=float).reshape(1, n) for a in args])
    out = np.asarray(map_of(stacked(function), n)(rows), dtype=float)
    return [row.reshape(shape) for row in out]


@dataclass(frozen=True)
class SteadyStates:
    """Steady operating points at prescribed motor fractions (arrays of equal shape).

    Attributes:
        motor_fraction, pump_fraction: x_m, x_p [1].
        pressure: line pressure P [Pa].
        efficiency: overall efficiency [1]; the four machine efficiencies [1].
        torque_reachable: the torque is reached below P_max.
        flow_reachable: the motor's flow is delivered with x_p <= 1.
        feasible: both, and every efficiency positive.
    """

    motor_fraction: np.ndarray
    pump_fraction: np.ndarray
    pressure: np.ndarray
    efficiency: np.ndarray
    pump_volumetric_efficiency: np.ndarray
    pump_torque_efficiency: np.ndarray
    motor_volumetric_efficiency: np.ndarray
    motor_torque_efficiency: np.ndarray
    torque_reachable: np.ndarray
    flow_reachable: np.ndarray
    feasible: np.ndarray

    @property
    def feasible_efficiency(self) -> np.ndarray:
        """The overall efficiency where feasible, -inf elsewhere [1]."""
        return np.where(self.feasible, self.efficiency, -np.inf)


# ------------------------------------------------------------------------------ results
@dataclass(frozen=True)
class OptimalDisplacement:
    """The most efficient steady operating point for one speed ratio and torque.

    Attributes:
        speed_ratio: r = w_m / w_p [1].
        torque: motor output torque T [N m].
        viscosity: mu [Pa s]; pump_speed: w_p [rad/s].
        motor_fraction, pump_fraction: optimal x_m and the pump's x_p [1] (NaN if
            infeasible).
        pressure: line pressure P [Pa].
        efficiency: overall efficiency [1]; pump_efficiency, motor_efficiency: eta_v eta_t
            of each machine [1]; the four efficiencies [1].
        status: an `OperatingStatus`.
        local_optima: the distinct local optima found, (x_m, efficiency), best first.
        starts: number of IPOPT starts.
    """

    speed_ratio: float
    torque: float
    viscosity: float
    pump_speed: float
    motor_fraction: float
    pump_fraction: float
    pressure: float
    efficiency: float
    pump_volumetric_efficiency: float
    pump_torque_efficiency: float
    motor_volumetric_efficiency: float
    motor_torque_efficiency: float
    status: OperatingStatus
    local_optima: tuple[tuple[float, float], ...] = ()
    starts: int = 0

    @property
    def pump_efficiency(self) -> float:
        return self.pump_volumetric_efficiency * self.pump_torque_efficiency

    @property
    def motor_efficiency(self) -> float:
        return self.motor_volumetric_efficiency * self.motor_torque_efficiency

    @property
    def feasible(self) -> bool:
        return self.status is not OperatingStatus.INFEASIBLE


@dataclass(frozen=True)
class SweepResult:
    """A brute-force sweep over motor fractions at one operating point.

    Attributes:
        speed_ratio [1], torque [N m], viscosity [Pa s], pump_speed [rad/s].
        states: the `SteadyStates` at every swept fraction.
        best: index of the most efficient feasible fraction, or -1 if none is feasible.
    """

    speed_ratio: float
    torque: float
    viscosity: float
    pump_speed: float
    states: SteadyStates
    best: int

    @property
    def motor_fraction(self) -> float:
        """The best swept fraction [1] (NaN if none is feasible)."""
        return float(self.states.motor_fraction[self.best]) if self.best >= 0 else math.nan

    @property
    def efficiency(self) -> float:
        """Overall efficiency at the best swept fraction [1] (NaN if none is feasible)."""
        return float(self.states.efficiency[self.best]) if self.best >= 0 else math.nan


def sweep_displacement(transmission: SteadyTransmission, speed_ratios: Any, torques: Any,
                       fractions: Sequence[float] = THESIS_SWEEP_FRACTIONS, *,
                       viscosity: float = THESIS_VISCOSITY,
                       pump_speed: float = THESIS_PUMP_SPEED) -> list[SweepResult]:
    """The thesis's method, vectorized: at each (speed ratio, torque) pair try every motor
    fraction in `fractions`, keep the feasible ones and pick the most efficient.

    Args:
        transmission: the circuit.
        speed_ratios, torques: equally long sequences (or scalars) of r [1] and T [N m].
        fractions: motor fractions to try [1] (1/140 ... 1, the thesis's 140 displacements).
        viscosity: mu [Pa s]; pump_speed: w_p [rad/s].
    """
    r = np.atleast_1d(np.asarray(speed_ratios, dtype=float))
    T = np.atleast_1d(np.asarray(torques, dtype=float))
    r, T = np.broadcast_arrays(r, T)
    x = np.asarray(fractions, dtype=float)
    states = transmission.at_motor_fraction(x[None, :], r[:, None], T[:, None], viscosity,
                                            pump_speed)
    results = []
    for k in range(r.size):
        row = SteadyStates(**{f: getattr(states, f)[k] for f in
                              SteadyStates.__dataclass_fields__})
        e = row.feasible_efficiency
        best = int(np.argmax(e)) if np.any(row.feasible) else -1
        results.append(SweepResult(float(r[k]), float(T[k]), float(viscosity),
                                   float(pump_speed), row, best))
    return results


# ---------------------------------------------------------------- thesis-style reference
@dataclass(frozen=True)
class ThesisSweepPoint:
    """The thesis's method at one operating point: best of the swept displacements.

    Attributes:
        motor_fraction [1], efficiency [1], pressure [Pa], pump_fraction [1]: at the best
            feasible fraction (NaN if none).
        feasible: per swept fraction.
        efficiencies: overall efficiency per swept fraction (NaN where infeasible) [1].
    """

    motor_fraction: float
    efficiency: float
    pressure: float
    pump_fraction: float
    feasible: np.ndarray = field(repr=False)
    efficiencies: np.ndarray = field(repr=False)


def thesis_style_sweep(speed_ratio: float, torque: float,
                       fractions: Sequence[float] = THESIS_SWEEP_FRACTIONS, *,
                       viscosity: float = THESIS_VISCOSITY,
                       pump_speed: float = THESIS_PUMP_SPEED,
                       pump_law: EfficiencyLaw = THESIS_PUMP_LAW,
                       motor_law: EfficiencyLaw = THESIS_MOTOR_LAW,
                       pump_displacement: float = THESIS_DISPLACEMENT,
                       motor_displacement: float = THESIS_DISPLACEMENT,
                       max_pressure: float = THESIS_MAX_PRESSURE,
                       leakage_coefficient: float = 0.0) -> ThesisSweepPoint:
    """The thesis's procedure in plain Python, one displacement at a time.

    For every motor fraction: the pressure from the motor torque balance
    ``eta_tm x_m D_m P = T`` by `scipy.optimize.root` (the thesis used fminsearch), then the
    pump fraction from the flow balance ``eta_vp x_p D_p w_p = x_m D_m w_m / eta_vm + K P`` by
    a bounded scalar minimization of the squared residual over [0, 1] (fminbnd); points with
    an efficiency <= 0, P > P_max or an unmet flow are dropped, and the most efficient of
    the rest is kept. The efficiencies come from the law objects, evaluated with floats.
    This is the reference the NLP route is timed against; use `sweep_displacement` for a
    fast sweep of the compiled circuit.
    """
    from scipy.optimize import minimize_scalar, root

    w_p = float(pump_speed)
    w_m = float(speed_ratio) * w_p
    mu = float(viscosity)
    Dp, Dm = float(pump_displacement), float(motor_displacement)
    Q_scale = Dp * w_p
    x_all = np.asarray(fractions, dtype=float)
    eta = np.full(x_all.size, np.nan)
    pressures = np.full(x_all.size, np.nan)
    pumps = np.full(x_all.size, np.nan)
    for i, x_m in enumerate(x_all):
        x_m = float(x_m)

        def torque_residual(y: np.ndarray, x_m: float = x_m) -> np.ndarray:
            P = float(y[0]) * 1.0e7
            return np.array([(motor_law.torque(P, w_m, mu, x_m) * x_m * Dm * P - torque)
                             / (Dm * 1.0e7)])

        guess = torque / (x_m * Dm) / 1.0e7
        found = root(torque_residual, [guess])
        P = float(found.x[0]) * 1.0e7
        if not found.success or not 0 < P <= max_pressure:
            continue
        eta_vm = float(motor_law.volumetric(P, w_m, mu, x_m))
        eta_tm = float(motor_law.torque(P, w_m, mu, x_m))
        if eta_vm <= 0 or eta_tm <= 0:
            continue
        Q_needed = x_m * Dm * w_m / eta_vm + leakage_coefficient * P

        def flow_residual(x_p: float, P: float = P, Q_needed: float = Q_needed) -> float:
            return ((pump_law.volumetric(P, w_p, mu, x_p) * x_p * Dp * w_p - Q_needed)
                    / Q_scale) ** 2

        best = minimize_scalar(flow_residual, bounds=(1.0e-9, 1.0), method="bounded",
                               options={"xatol": 1e-12})
        x_p = float(best.x)
        if math.sqrt(float(best.fun)) > 1e-7:
            continue
        eta_vp = float(pump_law.volumetric(P, w_p, mu, x_p))
        eta_tp = float(pump_law.torque(P, w_p, mu, x_p))
        if eta_vp <= 0 or eta_tp <= 0:
            continue
        eta[i] = torque * w_m / (x_p * Dp * P / eta_tp * w_p)
        pressures[i] = P
        pumps[i] = x_p
    feasible = np.isfinite(eta)
    if not feasible.any():
        return ThesisSweepPoint(math.nan, math.nan, math.nan, math.nan, feasible, eta)
    k = int(np.nanargmax(eta))
    return ThesisSweepPoint(float(x_all[k]), float(eta[k]), float(pressures[k]),
                            float(pumps[k]), feasible, eta)
