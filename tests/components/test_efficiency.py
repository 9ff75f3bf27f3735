"""Efficiency laws: docs/model.md §3 worked values, regularization, tables and fitting."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from hydrocomp.components.efficiency import (
    DEFAULT_REGULARIZATION,
    RAW_ZERO_SWASH,
    THESIS_MOTOR_LAW,
    THESIS_PUMP_LAW,
    ConstantEfficiency,
    EfficiencyPoint,
    FiveCoefficientLaw,
    IdealEfficiency,
    Regularization,
    SwashExponents,
    TabulatedEfficiency,
    fit_efficiency_coefficients,
)

MU = 0.018
RPM = math.pi / 30
PUMP_SPEED = 2000 * RPM
PUMP_FRACTION = 12 / 17


@pytest.mark.parametrize("pressure, expected", [(1e6, 0.997), (10e6, 0.981), (35e6, 0.938)])
def test_pump_volumetric_efficiency_fig_13(pressure, expected):
    eta = THESIS_PUMP_LAW.volumetric(pressure, PUMP_SPEED, MU, PUMP_FRACTION)
    assert eta == pytest.approx(expected, abs=1e-3)


@pytest.mark.parametrize("pressure, expected", [(5e6, 0.74), (10e6, 0.87), (45e6, 0.965)])
def test_pump_torque_efficiency_fig_13(pressure, expected):
    eta = THESIS_PUMP_LAW.torque(pressure, PUMP_SPEED, MU, PUMP_FRACTION)
    # 0.74 and 0.87 are read to two digits (the law gives 0.738 and 0.864), 0.965 to three.
    assert eta == pytest.approx(expected, abs=1e-3 if expected == 0.965 else 1e-2)


@pytest.mark.parametrize("rpm, expected", [(500, 0.90), (1000, 0.96), (3000, 0.99)])
def test_motor_volumetric_efficiency_fig_14(rpm, expected):
    eta = THESIS_MOTOR_LAW.volumetric(25e6, rpm * RPM, MU, 1.0)
    assert eta == pytest.approx(expected, abs=5e-3)


def test_motor_torque_efficiency_fig_14():
    assert THESIS_MOTOR_LAW.torque(25e6, 100 * RPM, MU, 1.0) == pytest.approx(0.84, abs=5e-3)
    rpm = np.linspace(100, 3000, 2901)
    eta = THESIS_MOTOR_LAW.torque(25e6, rpm * RPM, MU, 1.0)
    k = int(np.argmax(eta))
    assert eta[k] == pytest.approx(0.954, abs=1e-3)
    assert rpm[k] == pytest.approx(1700, abs=100)
    # Low-speed validity note of docs/model.md §3: motor eta_v about 0.45 at 100 rpm.
    assert THESIS_MOTOR_LAW.volumetric(25e6, 100 * RPM, MU, 1.0) == pytest.approx(0.45, abs=0.01)


def test_default_law_closed_form_and_exponents():
    P, w, x = 20e6, 150.0, 0.4
    c = THESIS_PUMP_LAW
    eta_v = 1 - c.Cl * P / (MU * w * x) - c.Ct * math.sqrt(P / (MU * w * x))
    eta_t = 1 - c.Cs - c.Cc * MU * w / (x * P) - c.Ch * math.sqrt(MU * w / (x * P))
    assert c.volumetric(P, w, MU, x) == pytest.approx(eta_v, rel=1e-14)
    assert c.torque(P, w, MU, x) == pytest.approx(eta_t, rel=1e-14)
    printed = c.with_coefficients()
    printed = FiveCoefficientLaw(**printed.coefficients, exponents=SwashExponents.PRINTED)
    assert printed.volumetric(P, w, MU, x) == pytest.approx(printed.volumetric(P, w, MU, 1.0))
    alt = FiveCoefficientLaw(**c.coefficients, exponents=SwashExponents.ALTERNATIVE)
    assert alt.volumetric(P, w, MU, x) == pytest.approx(
        1 - c.Cl * P / (MU * w * x) - c.Ct * math.sqrt(P / (MU * w)) / x, rel=1e-14)
    # At full displacement every exponent choice is the same law.
    for law in (printed, alt):
        assert law.torque(P, w, MU, 1.0) == pytest.approx(c.torque(P, w, MU, 1.0), rel=1e-14)


def test_laws_evaluate_on_casadi_symbols():
    P, w, mu, x = (ca.SX.sym(n) for n in ("P", "w", "mu", "x"))
    for law in (THESIS_PUMP_LAW, THESIS_MOTOR_LAW, ConstantEfficiency(0.95, 0.9)):
        f = ca.Function("eta", [P, w, mu, x], [law.volumetric(P, w, mu, x),
                                               law.torque(P, w, mu, x)])
        v, t = f(25e6, 120.0, MU, 0.6)
        assert float(v) == pytest.approx(law.volumetric(25e6, 120.0, MU, 0.6), rel=1e-14)
        assert float(t) == pytest.approx(law.torque(25e6, 120.0, MU, 0.6), rel=1e-14)


def test_constant_and_ideal_laws():
    law = ConstantEfficiency(0.95, 0.9)
    assert law.volumetric(1e6, 10.0, MU, 0.5) == 0.95
    assert law.torque(1e6, 10.0, MU, 0.5) == 0.9
    assert law.overall(1e6, 10.0, MU, 0.5) == pytest.approx(0.855)
    assert IdealEfficiency().overall(3e7, 200.0, MU, 1.0) == 1.0
    with pytest.raises(ValueError, match="volumetric_efficiency = 1.2"):
        ConstantEfficiency(1.2, 0.9)
    with pytest.raises(ValueError, match="torque_efficiency = 0.0"):
        ConstantEfficiency(0.9, 0.0)
    # An ideal law stays exactly lossless through the regularization.
    Lv, Lt = DEFAULT_REGULARIZATION.loss_fractions(IdealEfficiency(), 1e7, 100.0, MU, 1.0)
    assert Lv == 0.0 and Lt == 0.0


@pytest.mark.parametrize("method", ["linear", "bspline"])
def test_tabulated_map_follows_the_law(method):
    speeds = np.linspace(50.0, 350.0, 31)
    pressures = np.linspace(2e6, 45e6, 44)
    table = TabulatedEfficiency.from_law(THESIS_PUMP_LAW, speeds, pressures, MU,
                                         PUMP_FRACTION, method=method)
    # At the nodes, exact.
    for w, P in [(speeds[3], pressures[7]), (speeds[-1], pressures[0])]:
        assert table.volumetric(P, w, MU, PUMP_FRACTION) == pytest.approx(
            THESIS_PUMP_LAW.volumetric(P, w, MU, PUMP_FRACTION), abs=1e-9)
    # Between them, close (bspline is the closer).
    P = np.array([10.5e6, 20.25e6, 33.3e6])
    exact = THESIS_PUMP_LAW.torque(P, PUMP_SPEED, MU, PUMP_FRACTION)
    tol = 2e-3 if method == "linear" else 2e-4
    np.testing.assert_allclose(table.torque(P, PUMP_SPEED, MU, PUMP_FRACTION), exact, atol=tol)
    sP, sw = ca.SX.sym("P"), ca.SX.sym("w")
    f = ca.Function("f", [sP, sw], [table.torque(sP, sw, MU, PUMP_FRACTION)])
    assert float(f(P[1], PUMP_SPEED)) == pytest.approx(
        float(table.torque(P[1], PUMP_SPEED, MU, PUMP_FRACTION)), rel=1e-12)
    with pytest.raises(ValueError, match="shape"):
        TabulatedEfficiency(speeds, pressures, np.ones((2, 2)), np.ones((2, 2)))


def test_regularization_matches_the_law_where_it_is_valid():
    reg = DEFAULT_REGULARIZATION
    for P in (5e6, 10e6, 35e6, 45e6):
        eta_v, eta_t = reg.pump_efficiencies(THESIS_PUMP_LAW, P, PUMP_SPEED, MU, PUMP_FRACTION)
        assert eta_v == pytest.approx(
            THESIS_PUMP_LAW.volumetric(P, PUMP_SPEED, MU, PUMP_FRACTION), abs=2e-5)
        assert eta_t == pytest.approx(
            THESIS_PUMP_LAW.torque(P, PUMP_SPEED, MU, PUMP_FRACTION), abs=1e-4)
    for rpm in (500, 1000, 1700, 3000):
        eta_v, eta_t = reg.motor_efficiencies(THESIS_MOTOR_LAW, 25e6, rpm * RPM, MU, 1.0)
        assert eta_v == pytest.approx(
            THESIS_MOTOR_LAW.volumetric(25e6, rpm * RPM, MU, 1.0), abs=1e-4)
        assert eta_t == pytest.approx(
            THESIS_MOTOR_LAW.torque(25e6, rpm * RPM, MU, 1.0), abs=2e-5)


def test_regularization_is_bounded_and_smooth_everywhere():
    reg = DEFAULT_REGULARIZATION
    P, w, x = np.meshgrid(np.concatenate([[-1e5, 0.0], np.logspace(0, 7.7, 25)]),
                          np.concatenate([[-1.0, 0.0], np.logspace(-4, 2.5, 25)]),
                          [0.0, 1e-3, 0.1, 0.5, 1.0], indexing="ij")
    for law in (THESIS_PUMP_LAW, THESIS_MOTOR_LAW):
        Lv, Lt = reg.loss_fractions(law, P, w, MU, x)
        assert np.all(np.isfinite(Lv)) and np.all(np.isfinite(Lt))
        assert Lv.min() >= 0 and Lt.min() >= 0
        for eta in reg.pump_efficiencies(law, P, w, MU, x) + reg.motor_efficiencies(
                law, P, w, MU, x):
            assert np.all(eta <= 1.0)
        divided = 1 / (1 + reg.divided_loss_ratio(np.concatenate([Lv.ravel(), Lt.ravel()])))
        assert divided.min() > 0
        # The loss ratio where an efficiency divides grows at most linearly in L.
        assert np.all(reg.divided_loss_ratio(Lt) <= Lt / (1 - reg.loss_limit) + 1e-12)
    # Finite slopes at P = 0, w = 0, x = 0.
    sP, sw, sx = ca.SX.sym("P"), ca.SX.sym("w"), ca.SX.sym("x")
    for law in (THESIS_PUMP_LAW, THESIS_MOTOR_LAW):
        Lv, Lt = reg.loss_fractions(law, sP, sw, MU, sx)
        L = ca.vertcat(Lv, reg.divided_loss_ratio(Lt))
        J = ca.Function("J", [sP, sw, sx], [ca.jacobian(L, ca.vertcat(sP, sw, sx))])
        for point in [(0.0, 0.0, 0.0), (0.0, 100.0, 1.0), (1e7, 0.0, 1.0), (1e7, 1e-3, 0.5)]:
            assert np.all(np.isfinite(np.array(J(*point))))


def test_regularization_validates_its_settings():
    with pytest.raises(ValueError, match="loss_limit"):
        Regularization(loss_limit=1.0)
    with pytest.raises(ValueError, match="speed_scale"):
        Regularization(speed_scale=0.0)


def _synthetic_points(law, rng=None, noise=0.0):
    points = []
    for x in (0.3, 0.6, 1.0):
        for P in (5e6, 15e6, 30e6):
            for rpm in (600.0, 1500.0, 2500.0):
                w = rpm * RPM
                eta_v = law.volumetric(P, w, MU, x)
                eta_t = law.torque(P, w, MU, x)
                if rng is not None:
                    eta_v += noise * rng.standard_normal()
                    eta_t += noise * rng.standard_normal()
                points.append(EfficiencyPoint(P, w, MU, x, eta_v, eta_t))
    return points


@pytest.mark.parametrize("law", [THESIS_PUMP_LAW, THESIS_MOTOR_LAW,
                                 FiveCoefficientLaw(**THESIS_PUMP_LAW.coefficients,
                                                    exponents=SwashExponents.ALTERNATIVE)])
def test_fit_recovers_coefficients_from_noise_free_data(law):
    fit = fit_efficiency_coefficients(_synthetic_points(law), law.with_coefficients(
        Cl=1.0, Ct=1.0, Cs=1.0, Cc=1.0, Ch=1.0))
    assert fit.rank == 5
    for name, value in law.coefficients.items():
        assert fit.coefficients[name] == pytest.approx(value, rel=1e-6)
    assert fit.residual_norm < 1e-10
    assert fit.law.volumetric(2e7, 100.0, MU, 0.5) == pytest.approx(
        law.volumetric(2e7, 100.0, MU, 0.5), rel=1e-8)


def test_fit_reports_residuals_on_noisy_data():
    rng = np.random.default_rng(3)
    noise = 1e-3
    points = _synthetic_points(THESIS_PUMP_LAW, rng, noise)
    fit = fit_efficiency_coefficients(points, THESIS_PUMP_LAW)
    n = len(fit.residuals)
    assert n == 2 * len(points) and fit.kinds.count("torque") == len(points)
    # Residual norm of least squares with 5 unknowns: about noise * sqrt(n - 5).
    assert 0.5 * noise * math.sqrt(n - 5) < fit.residual_norm < 1.5 * noise * math.sqrt(n - 5)
    assert fit.residual_norm == pytest.approx(float(np.linalg.norm(fit.residuals)))
    assert fit.coefficients["Cc"] == pytest.approx(THESIS_PUMP_LAW.Cc, rel=0.05)


def test_fit_uses_only_measured_values_and_the_thesis_three_point_layout():
    law = THESIS_MOTOR_LAW
    w = np.array([500.0, 1500.0, 2500.0]) * RPM
    points = [EfficiencyPoint(25e6, wk, MU, 1.0, volumetric=law.volumetric(25e6, wk, MU, 1.0))
              for wk in w]
    points += [(25e6, wk, MU, 1.0, math.nan, law.torque(25e6, wk, MU, 1.0)) for wk in w]
    fit = fit_efficiency_coefficients(points, law)
    assert fit.kinds == ("volumetric",) * 3 + ("torque",) * 3
    for name, value in law.coefficients.items():
        assert fit.coefficients[name] == pytest.approx(value, rel=1e-6)
    with pytest.raises(ValueError, match="no measured"):
        fit_efficiency_coefficients([(1e7, 100.0, MU, 1.0)], law)


def test_efficiency_curves_example_writes_its_figures(tmp_path):
    path = Path(__file__).resolve().parents[2] / "examples" / "efficiency_curves.py"
    spec = importlib.util.spec_from_file_location("efficiency_curves", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    written = module.main(["--out", str(tmp_path / "figures")])
    names = sorted(p.name for p in written)
    assert names == ["motor_efficiency.png", "pump_efficiency.png", "viscosity_sweep.png"]
    for p in written:
        assert p.parent == tmp_path / "figures"
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000


@pytest.mark.parametrize("pressure", [1e6, 10e6, 30e6])
def test_zero_swash_drag_of_the_thesis_pump(pressure):
    # `Regularization` step 6: with the default the pump drags Cc mu w D / (1 - loss_limit)
    # = 37.7 N m at zero swash and 2000 rpm (the thesis's coefficients, D = 140 cm^3/rev);
    # the remaining pressure terms move it by less than 0.4 N m between 1 and 30 MPa. The
    # drag opposes the rotation, and RAW_ZERO_SWASH fades it out at x = 0 as the thesis's raw
    # form T = x D P / eta_t does.
    displacement = 140e-6 / (2 * math.pi)
    drag = DEFAULT_REGULARIZATION.zero_swash_drag(THESIS_PUMP_LAW, pressure, PUMP_SPEED, MU,
                                                  displacement)
    assert float(drag) == pytest.approx(37.7, abs=0.4)
    assert float(DEFAULT_REGULARIZATION.zero_swash_drag(
        THESIS_PUMP_LAW, pressure, -PUMP_SPEED, MU, displacement)) == pytest.approx(-drag)
    assert float(RAW_ZERO_SWASH.zero_swash_drag(THESIS_PUMP_LAW, pressure, PUMP_SPEED, MU,
                                                displacement)) == 0.0
