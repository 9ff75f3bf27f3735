"""The swing circuit under velocity PID with the fixed motor, as a hand-written NumPy
right-hand side for `scipy.integrate.solve_ivp`: the baseline a user would write without
hydrocomp.

It assembles the circuit by hand (states, flows, torque balance, controller) and evaluates the
machines' losses through the same efficiency-law and regularization objects the components
use, with floats, so that both routes compute the same model. `benchmarks/run.py` checks the
two against each other before it times them.
"""

from __future__ import annotations

import math

import numpy as np

from hydrocomp.components.efficiency import DEFAULT_REGULARIZATION as REG
from hydrocomp.components.fluids import effective_bulk_modulus, hose_wall_bulk_modulus
from hydrocomp.components.lines import CheckValve
from hydrocomp.components.utils import smooth_ramp
from hydrocomp.library.excavator import (
    DEFAULT_GAINS,
    SwingParameters,
    WorkCycle,
    work_cycle,
)

#: State order of the baseline.
STATES = ("hose.p", "inertia.w", "controller.I", "controller.d", "energy.pump_shaft",
          "energy.motor_shaft")
NOMINAL = np.array([1e7, 100.0, 10.0, 10.0, 1e5, 1e5])


class SwingVelocityFixed:
    """``dy/dt = f(t, y)`` of the closed loop; counts its evaluations in `n_rhs`."""

    def __init__(self, params: SwingParameters | None = None,
                 cycle: WorkCycle | None = None) -> None:
        p = params or SwingParameters()
        self.p = p
        # The benchmark's workload: the held-targets cycle under the tuned PI gains (this
        # right-hand side has no derivative term), as `run.py` builds it.
        self.cycle = cycle or work_cycle("held_targets")
        self.gains = DEFAULT_GAINS["velocity"]
        # Hose (Hose component defaults): V = pi/4 di^2 L, wall compliance from E, nu, Do, di.
        di, Do, length = 0.0318, 0.0498, 2.7432
        self.V = math.pi / 4 * di**2 * length
        self.beta_c = hose_wall_bulk_modulus(5.9e9, 0.47, Do, di)
        self.K0, self.m = 1.56e9, 5.6
        self.K_leak = 0.10 * (280e-3 / 60) / 35e6
        self.relief = (35e6, 280e-3 / 60, 1e6, 1e5)  # cracking, rated flow, override, width
        makeup = {k: v.default for k, v in CheckValve.declared_parameters().items()}
        self.makeup = (makeup["cracking_pressure"], makeup["rated_flow"],
                       makeup["pressure_override"], makeup["transition_width"])
        self.n_rhs = 0

    def initial_state(self) -> np.ndarray:
        return np.array([self.p.initial_pressure, self.p.initial_motor_speed, 0, 0, 0, 0],
                        dtype=float)

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        self.n_rhs += 1
        P, w, integral, d, _, _ = y
        p, g = self.p, self.gains
        w_p, D_p, D_m, mu = p.pump_speed, p.pump_displacement, p.motor_displacement, p.viscosity
        # Controller: ideal PI(D) with back-calculation anti-windup (Td = 0: no derivative).
        e = float(self.cycle.speed(t)) - w
        v = g.k * (e + integral)
        x_p = min(max(v, 0.0), 1.0)
        d_dot = e - d
        i_dot = e / g.Ti + (x_p - v) / (g.k * g.Tt)
        # Pump: q = x D w - leakage, torque = x D dp + friction.
        Lv, Lt = REG.loss_fractions(p.pump_law, P, w_p, mu, x_p)
        xs, ws, Ps = REG.fraction(x_p), REG.speed(w_p), REG.pressure(P)
        q_pump = x_p * D_p * w_p - Lv * xs * D_p * ws * REG.pressure_direction(P)
        torque_pump = x_p * D_p * P + REG.divided_loss_ratio(Lt) * xs * D_p * Ps \
            * REG.speed_direction(w_p)
        # Fixed motor at x = 1: q = x D w + leakage, torque = x D dp - friction.
        Lv, Lt = REG.loss_fractions(p.motor_law, P, w, mu, 1.0)
        xs, ws = REG.fraction(1.0), REG.speed(w)
        q_motor = D_m * w + REG.divided_loss_ratio(Lv) * xs * D_m * ws \
            * REG.pressure_direction(P)
        torque_motor = D_m * P - Lt * xs * D_m * Ps * REG.speed_direction(w)
        # Line: leakage and relief valve to the tank at 0 Pa, make-up check valve from it,
        # compressible hose.
        # (ReliefValve's law: the tail flows with the pressure drop, lines.py.)
        cracking, rated, override, width = self.relief
        q_relief = rated / override * smooth_ramp(P - cracking, width) \
            * P / math.hypot(P, width / 10)
        cracking, rated, override, width = self.makeup
        q_makeup = rated / override * smooth_ramp(-P - cracking, width) \
            * -P / math.hypot(P, width / 10)
        beta = effective_bulk_modulus(P, self.K0, self.m, self.beta_c)
        P_dot = beta / self.V * (q_pump - q_motor - self.K_leak * P - q_relief + q_makeup)
        load = float(self.cycle.load_torque(t))
        w_dot = (torque_motor - load - p.damping * w) / p.inertia
        return np.array([P_dot, w_dot, i_dot, d_dot, torque_pump * w_p, torque_motor * w])
