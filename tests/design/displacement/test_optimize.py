"""The optimal-displacement NLP against a brute-force sweep of the same model, the thesis's
Table 3 and the docs/model.md §3-§4."""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest

from hydrocomp.components.efficiency import (
    THESIS_MOTOR_LAW,
    THESIS_PUMP_LAW,
    EfficiencyLaw,
    IdealEfficiency,
)
from hydrocomp.components.fluids import MINERAL_OIL_10W, celsius
from hydrocomp.components.lines import LaminarLeakage
from hydrocomp.components.machines import THESIS_DISPLACEMENT
from hydrocomp.design.displacement import DisplacementOptimizer, optimal_displacement
from hydrocomp.design.transmission import (
    THESIS_PUMP_SPEED,
    THESIS_SWEEP_FRACTIONS,
    OperatingStatus,
    SteadyTransmission,
    sweep_displacement,
    thesis_style_sweep,
)
from hydrocomp.library.displacement_study import (
    TABLE_3_SPEED_RATIOS,
    TABLE_3_TORQUES,
    THESIS_TABLE_3,
)

#: The thesis-style sweep (docs/model.md §4) of the default law on the Table 3 grid.
EXPECTED_SWEEP = np.array([
    [0.0786, 0.1000, 0.1429, 0.3143, 1, 1, 1, 1, 1, 1],
    [0.1000, 0.1500, 0.3786, 1, 1, 1, 1, 1, 1, 1],
    [1, 1, 1, 1, 1, 1, 1, 1, 1, 1],
    [0.9929, 0.9929, 0.9857, 0.9857, 0.9786, 0.9786, 0.9714, 0.9643, 0.9643, 0.9571],
])

R1 = TABLE_3_SPEED_RATIOS.index(1.0)


# ----------------------------------------------------------------- NLP vs brute force
def test_nlp_at_least_as_efficient_as_dense_sweep(nlp_table, dense_sweep):
    _, _, sweep_eta = dense_sweep
    assert np.all(np.isfinite(nlp_table.efficiency))
    assert np.all(nlp_table.efficiency >= sweep_eta - 1e-6)
    # ... and never much better: the sweep's grid is fine, the optima are flat.
    assert np.max(nlp_table.efficiency - sweep_eta) < 5e-3


def test_nlp_optimum_is_a_steady_state_of_the_compiled_circuit(transmission, nlp_table):
    """At the NLP's answer the compiled model's line pressure is at rest and the motor
    delivers the torque."""
    m = transmission.model
    dae = m.dae_function
    for i, r in enumerate(nlp_table.speed_ratios):
        for j, T in enumerate(nlp_table.torques):
            u = np.zeros(m.nu)
            u[m.input_names.index("pump.swash_fraction")] = nlp_table.pump_fraction[i, j]
            u[m.input_names.index("motor.swash_fraction")] = nlp_table.motor_fraction[i, j]
            p = m.parameter_vector({"load.speed": r * THESIS_PUMP_SPEED})
            x = [nlp_table.pressure[i, j]]
            ode, _ = dae(0.0, x, [], u, [], p)
            values = dict(zip(m.observable_names, np.asarray(
                m.observe_function(0.0, x, [], u, [], p)).ravel()))
            flow = THESIS_DISPLACEMENT * THESIS_PUMP_SPEED
            # der(p) = beta/V * inflow with beta/V ~ 3e11 Pa/m^3: relative to full flow
            assert abs(float(ode)) / (3e11 * flow) < 1e-7
            assert values["motor.torque"] == pytest.approx(T, rel=1e-7)


def test_raw_law_and_circuit_agree_at_the_optimum(nlp_table, transmission):
    """The circuit uses the RAW_LAW regularization: its machines report the raw law's
    efficiencies, and its shaft-power ratio equals eta_vp eta_tp eta_vm eta_tm."""
    i, j = 0, 2   # r = 0.25, T = 50 N m, an interior optimum
    r, x_m, x_p, P = (0.25, nlp_table.motor_fraction[i, j], nlp_table.pump_fraction[i, j],
                      nlp_table.pressure[i, j])
    w_p, w_m, mu = THESIS_PUMP_SPEED, 0.25 * THESIS_PUMP_SPEED, 0.018
    product = (THESIS_PUMP_LAW.overall(P, w_p, mu, x_p)
               * THESIS_MOTOR_LAW.overall(P, w_m, mu, x_m))
    assert nlp_table.efficiency[i, j] == pytest.approx(product, rel=1e-10)
    values = transmission.evaluate(x_m, x_p, P, r)
    assert float(values["motor_torque"]) == pytest.approx(50.0, rel=1e-8)


def test_thesis_style_sweep_agrees_with_vectorized_sweep(transmission):
    """The plain-Python reference (scipy root and bounded scalar solves on the law objects)
    and the vectorized sweep of the compiled circuit pick the same displacement."""
    fractions = THESIS_SWEEP_FRACTIONS[::4]
    for r, T in ((0.25, 50.0), (0.5, 25.0), (1.0, 400.0), (0.75, 150.0)):
        fast = sweep_displacement(transmission, [r], [T], fractions)[0]
        slow = thesis_style_sweep(r, T, fractions)
        assert slow.motor_fraction == fast.motor_fraction
        assert slow.efficiency == pytest.approx(fast.efficiency, abs=1e-6)
        both = np.isfinite(slow.efficiencies)
        assert np.array_equal(both, fast.states.feasible)
        assert np.allclose(slow.efficiencies[both], fast.states.efficiency[both], atol=1e-6)


# -------------------------------------------------------------------- against Table 3
def test_brute_force_reproduces_thesis_style_sweep(dense_sweep):
    _, fractions, _ = dense_sweep
    assert np.allclose(fractions, EXPECTED_SWEEP, atol=6e-5)
    diff = np.abs(fractions - THESIS_TABLE_3)
    assert int(np.sum(diff < 5e-4)) == 31
    assert np.mean(diff) == pytest.approx(0.022, abs=5e-4)
    # The r = 1 row is Table 3 exactly.
    assert np.allclose(fractions[R1], THESIS_TABLE_3[R1], atol=5e-5)


def test_r1_row_is_the_pump_flow_limit(nlp_table, dense_sweep, transmission):
    """At r = 1 the optimum is the largest displacement the pump can feed:
    x_m = eta_vp eta_vm at x_p = 1 (no leakage)."""
    row = R1
    assert all(s == "flow-limited" for s in nlp_table.status[row])
    assert np.allclose(nlp_table.pump_fraction[row], 1.0)
    values = transmission.evaluate(nlp_table.motor_fraction[row], 1.0,
                                   nlp_table.pressure[row], 1.0)
    limit = values["pump_volumetric_efficiency"] * values["motor_volumetric_efficiency"]
    assert np.allclose(nlp_table.motor_fraction[row], limit, atol=1e-7)
    # The sweep over 1/140 steps lands on the last step below that limit.
    _, fractions, _ = dense_sweep
    assert np.all(fractions[row] <= nlp_table.motor_fraction[row])
    assert np.all(nlp_table.motor_fraction[row] - fractions[row] < 1.0 / 140.0)


def test_nlp_table_against_table_3(nlp_table):
    diff = np.abs(nlp_table.motor_fraction - THESIS_TABLE_3)
    assert np.mean(diff) < 0.025
    # Within one sweep step of Table 3 everywhere except the three flat cells at r = 0.5,
    # 50 N m and r = 0.25, 50 and 100 N m, and r = 0.75 at 10 and 25 N m.
    assert int(np.sum(diff <= 1.0 / 140.0 + 1e-9)) >= 33


# ------------------------------------------------------------------ figure check values
def test_fig28_check_values(optimizer):
    best = optimizer.solve(1.0, 400.0)
    assert best.status is OperatingStatus.FLOW_LIMITED
    assert best.efficiency == pytest.approx(0.856, abs=1e-3)
    assert best.pressure == pytest.approx(20e6, rel=0.02)


def test_fig27_check_values(optimizer, transmission):
    best = optimizer.solve(0.5, 25.0)
    assert best.status is OperatingStatus.OPTIMAL
    assert best.efficiency == pytest.approx(0.156, abs=1e-3)
    assert best.motor_fraction * 140 == pytest.approx(21, abs=1.0)
    full = sweep_displacement(transmission, [0.5], [25.0], [1.0])[0]
    assert full.efficiency == pytest.approx(0.114, abs=1e-3)


def test_fig26_check_values(optimizer, transmission):
    best = optimizer.solve(0.25, 50.0)
    assert best.efficiency == pytest.approx(0.156, abs=1e-3)
    sweep = sweep_displacement(transmission, [0.25], [50.0], np.arange(1, 561) / 560)[0]
    feasible = sweep.states.motor_fraction[sweep.states.feasible]
    assert feasible.min() == pytest.approx(0.11, abs=0.01)
    assert feasible.max() == pytest.approx(0.26, abs=0.01)
    # one contiguous window
    assert feasible.size == np.ptp(np.flatnonzero(sweep.states.feasible)) + 1


# --------------------------------------------------------------- qualitative findings
def test_below_max_displacement_only_at_low_ratio_and_torque(nlp_table):
    below = nlp_table.motor_fraction < 1 - 1e-5
    for i, r in enumerate(nlp_table.speed_ratios):
        for j, T in enumerate(nlp_table.torques):
            if r == 1.0:
                continue   # the flow limit, not a choice
            if below[i, j]:
                assert r <= 0.5 and T <= 100, (r, T)
    assert np.all(~below[TABLE_3_SPEED_RATIOS.index(0.75)])
    assert np.all(~below[:, TABLE_3_TORQUES.index(150.0):][:R1])


def test_temperature_moves_the_optimum_little_near_60_celsius(optimizer, nlp_table):
    """Around the reference temperature, one table serves: the r = 0.75 row stays at full
    displacement from 50 to 90 C, and using the 60 C table at 50 or 70 C costs under 1 %
    efficiency on average."""
    R, T = np.meshgrid(TABLE_3_SPEED_RATIOS, TABLE_3_TORQUES, indexing="ij")
    for t in (50.0, 70.0, 90.0):
        mu = float(MINERAL_OIL_10W.viscosity(celsius(t)))
        table = optimizer.table(TABLE_3_SPEED_RATIOS, TABLE_3_TORQUES, viscosity=mu)
        assert np.allclose(table.motor_fraction[TABLE_3_SPEED_RATIOS.index(0.75)], 1.0)
        if t == 90.0:
            continue
        at_reference = optimizer.transmission.at_motor_fraction(
            nlp_table.motor_fraction, R, T, mu)
        usable = at_reference.feasible
        penalty = table.efficiency[usable] - at_reference.efficiency[usable]
        assert np.all(penalty >= -1e-6)
        assert np.mean(penalty) < 0.01


def test_cold_oil_is_outside_the_law(optimizer):
    """At 5 C (0.39 Pa s) the fitted law gives no positive motor torque efficiency anywhere
    on the grid: every point is infeasible, and is reported as such."""
    best = optimal_displacement(0.5, 200.0, temperature=celsius(5.0))
    assert best.status is OperatingStatus.INFEASIBLE
    assert math.isnan(best.motor_fraction)


# ------------------------------------------------------------------- statuses, options
def test_infeasible_points(optimizer, transmission):
    for r, T in ((1.0, 700.0), (0.25, 800.0)):
        best = optimizer.solve(r, T)
        assert best.status is OperatingStatus.INFEASIBLE and not best.feasible
        sweep = sweep_displacement(transmission, [r], [T], np.linspace(0.005, 1, 400))[0]
        assert sweep.best == -1


def test_pressure_limited_status():
    """With P_max = 15 MPa the interior optimum at (0.25, 50 N m), 17.9 MPa, moves onto the
    pressure limit."""
    optimizer = DisplacementOptimizer(SteadyTransmission(max_pressure=15e6))
    best = optimizer.solve(0.25, 50.0)
    assert best.status is OperatingStatus.PRESSURE_LIMITED
    assert best.pressure == pytest.approx(15e6, rel=1e-6)


def test_leakage_lowers_the_flow_limit():
    K = LaminarLeakage.K.default
    with_leakage = DisplacementOptimizer(SteadyTransmission(leakage_coefficient=K))
    plain = optimal_displacement(1.0, 200.0)
    leaky = with_leakage.solve(1.0, 200.0)
    assert leaky.status is OperatingStatus.FLOW_LIMITED
    assert leaky.motor_fraction < plain.motor_fraction - 0.01
    assert leaky.efficiency < plain.efficiency


def test_optimal_displacement_defaults_and_arguments():
    best = optimal_displacement(0.25, 100.0)
    assert best.viscosity == 0.018 and best.pump_speed == pytest.approx(209.4395, rel=1e-6)
    assert best.motor_fraction == pytest.approx(0.313, abs=2e-3)
    assert best.pump_efficiency * best.motor_efficiency == pytest.approx(best.efficiency,
                                                                         rel=1e-9)
    at_60 = optimal_displacement(0.25, 100.0, temperature=celsius(60.0))
    assert at_60.motor_fraction == pytest.approx(best.motor_fraction, abs=1e-6)
    with pytest.raises(ValueError, match="not both"):
        optimal_displacement(0.25, 100.0, viscosity=0.02, temperature=330.0)
    with pytest.raises(ValueError, match="speed ratio"):
        optimal_displacement(0.0, 100.0)
    with pytest.raises(ValueError, match="torque"):
        optimal_displacement(0.5, -1.0)


def test_batch_matches_single_solves(optimizer):
    points = [(0.25, 25.0), (0.5, 50.0), (1.0, 300.0)]
    batch = optimizer.solve_points([p[0] for p in points], [p[1] for p in points])
    for (r, T), b in zip(points, batch):
        single = optimizer.solve(r, T)
        assert b.motor_fraction == pytest.approx(single.motor_fraction, abs=1e-8)
        assert b.status is single.status
    assert optimizer.statistics.points == 1


# ------------------------------------------------------------------------ multi-start
class TwoHumpedMotorLaw(EfficiencyLaw):
    """A made-up motor whose torque efficiency has a trough at x = 0.6: overall efficiency
    against displacement then has a local maximum near x = 0.3 and the global one at 1."""

    def volumetric(self, P, w, mu, x):
        return 0.98 + 0 * (P + w + x)

    def torque(self, P, w, mu, x):
        exp = ca.exp if isinstance(x, (ca.SX, ca.MX, ca.DM)) else np.exp
        return 0.85 + 0.1 * x - 0.35 * exp(-((x - 0.6) / 0.12) ** 2) + 0 * P

    @property
    def can_exceed_one(self) -> bool:
        return False


def test_multistart_returns_the_best_of_two_maxima():
    transmission = SteadyTransmission(IdealEfficiency(), TwoHumpedMotorLaw())
    optimizer = DisplacementOptimizer(transmission)
    best = optimizer.solve(0.5, 100.0)
    assert best.motor_fraction == pytest.approx(1.0)
    assert len(best.local_optima) == 2
    (x1, e1), (x2, e2) = best.local_optima
    assert e1 > e2
    sweep = sweep_displacement(transmission, [0.5], [100.0], np.linspace(0.05, 0.5, 901))[0]
    assert x2 == pytest.approx(sweep.motor_fraction, abs=1e-3)
    assert e2 == pytest.approx(sweep.efficiency, abs=1e-6)
    # One start from the coarse sweep's second peak alone finds only the local maximum.
    local = DisplacementOptimizer(transmission, coarse_fractions=np.linspace(0.1, 0.45, 8))
    assert local.solve(0.5, 100.0).motor_fraction == pytest.approx(x2, abs=1e-6)


def test_other_swash_exponents_are_pluggable():
    from hydrocomp.components.efficiency import SwashExponents

    alt = SwashExponents.ALTERNATIVE
    transmission = SteadyTransmission(dataclasses.replace(THESIS_PUMP_LAW, exponents=alt),
                                      dataclasses.replace(THESIS_MOTOR_LAW, exponents=alt))
    table = DisplacementOptimizer(transmission).table(TABLE_3_SPEED_RATIOS, TABLE_3_TORQUES)
    assert np.all(np.isfinite(table.motor_fraction))
    assert np.mean(np.abs(table.motor_fraction - THESIS_TABLE_3)) < 0.1


def test_screening_gives_the_same_table(nlp_table, transmission):
    """Solving first without the efficiency constraints (the default) changes nothing: the
    constrained NLP alone finds the same optima."""
    constrained = DisplacementOptimizer(transmission, screening=False)
    table = constrained.table(TABLE_3_SPEED_RATIOS, TABLE_3_TORQUES)
    assert np.allclose(table.motor_fraction, nlp_table.motor_fraction, atol=1e-7)
    assert constrained.statistics.constrained_starts == constrained.statistics.starts


def test_active_efficiency_bound_falls_back_to_the_constrained_nlp(transmission):
    """With a bound the screened answer violates, the start is solved again with the
    efficiency constraints, which then hold (some of them active)."""
    optimizer = DisplacementOptimizer(transmission, min_efficiency=0.48)
    best = optimizer.solve(0.25, 50.0)
    assert optimizer.statistics.constrained_starts >= 1
    efficiencies = (best.pump_volumetric_efficiency, best.pump_torque_efficiency,
                    best.motor_volumetric_efficiency, best.motor_torque_efficiency)
    assert min(efficiencies) == pytest.approx(0.48, abs=1e-6)
    unconstrained = DisplacementOptimizer(transmission).solve(0.25, 50.0)
    assert best.efficiency < unconstrained.efficiency
