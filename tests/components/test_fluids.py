"""Oil properties against docs/model.md §1 and their own closed forms."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from hydrocomp.components.fluids import (
    MINERAL_OIL_10W,
    Oil,
    air_compliance,
    celsius,
    effective_bulk_modulus,
    hose_wall_bulk_modulus,
    liquid_bulk_modulus,
    liquid_density,
    walther_constants,
    walther_viscosity,
)

K0, M = 1.56e9, 5.6
E, NU, DO, DI = 5.9e9, 0.47, 0.0498, 0.0318


def test_worked_values_of_docs_model_section_1():
    # the values worked by hand in docs/model.md §1 (eqs 2.11-2.13)
    beta_c = hose_wall_bulk_modulus(E, NU, DO, DI)
    assert beta_c == pytest.approx(1036.2e6, rel=5e-5)
    assert effective_bulk_modulus(0.0, K0, M, beta_c) == pytest.approx(622.6e6, rel=5e-5)
    assert liquid_bulk_modulus(35e6, K0, M) == pytest.approx(1937.2e6, rel=5e-5)


def test_tangent_modulus_is_consistent_with_the_secant_density_law():
    # beta = rho dP/drho for rho(P) = rho0 / (1 - P/(K0 + m P)).
    for p in (0.0, 5e6, 20e6, 35e6):
        h = 1e3
        drho = liquid_density(p + h, 870.0, K0, M) - liquid_density(p - h, 870.0, K0, M)
        beta = liquid_density(p, 870.0, K0, M) * 2 * h / drho
        assert beta == pytest.approx(liquid_bulk_modulus(p, K0, M), rel=1e-6)


def test_functions_accept_floats_arrays_and_casadi():
    p = np.array([0.0, 10e6, 35e6])
    beta_c = hose_wall_bulk_modulus(E, NU, DO, DI)
    as_array = effective_bulk_modulus(p, K0, M, beta_c)
    assert as_array.shape == (3,)
    sym = ca.SX.sym("p")
    f = ca.Function("beta", [sym], [effective_bulk_modulus(sym, K0, M, beta_c, 0.01)])
    with_air = effective_bulk_modulus(p, K0, M, beta_c, 0.01)
    np.testing.assert_allclose(np.array(f(ca.DM(p).T)).ravel(), with_air, rtol=1e-12)
    for k, pk in enumerate(p):
        assert effective_bulk_modulus(float(pk), K0, M, beta_c) == pytest.approx(as_array[k])
    T = ca.SX.sym("T")
    g = ca.Function("mu", [T], [MINERAL_OIL_10W.viscosity(T)])
    assert float(g(celsius(60.0))) == pytest.approx(0.018, rel=1e-12)


def test_air_lowers_the_modulus_at_low_pressure_only():
    beta_c = hose_wall_bulk_modulus(E, NU, DO, DI)
    no_air = effective_bulk_modulus(0.0, K0, M, beta_c)
    assert effective_bulk_modulus(0.0, K0, M, beta_c, air_fraction=0.0) == no_air
    with_air = effective_bulk_modulus(0.0, K0, M, beta_c, air_fraction=0.01)
    # 1 % air at atmospheric pressure, adiabatic: 1/beta gains 0.01/(1.4 * 101325 Pa).
    expected = 1 / (1 / no_air + 0.01 / (1.4 * 101325.0))
    assert with_air == pytest.approx(expected, rel=1e-6)
    assert with_air < 0.03 * no_air
    high = effective_bulk_modulus(35e6, K0, M, beta_c, air_fraction=0.01)
    assert high == pytest.approx(effective_bulk_modulus(35e6, K0, M, beta_c), rel=2e-2)
    assert air_compliance(10e6, 0.0) == 0.0


def test_rigid_container_gives_the_liquid_modulus():
    assert effective_bulk_modulus(10e6, K0, M) == pytest.approx(liquid_bulk_modulus(10e6, K0, M))


def test_10w_preset_viscosity():
    oil = MINERAL_OIL_10W
    assert oil.viscosity(celsius(60.0)) == pytest.approx(0.018, rel=1e-12)
    assert oil.kinematic_viscosity(celsius(100.0)) == pytest.approx(6.8e-6, rel=1e-12)
    # ISO VG 46 band at 40 C, as an SAE 10 mineral oil.
    assert 41.4e-6 < oil.kinematic_viscosity(celsius(40.0)) < 50.6e-6
    temps = celsius(np.linspace(5.0, 90.0, 18))
    mu = oil.viscosity(temps)
    assert np.all(np.diff(mu) < 0)
    assert oil.density_at(celsius(60.0)) == pytest.approx(844.55, rel=1e-4)
    assert oil.bulk_modulus(35e6) == pytest.approx(1937e6, rel=5e-3)


def test_walther_law_passes_through_its_points():
    A, B = walther_constants(celsius(40.0), 32e-6, celsius(100.0), 5.4e-6)
    assert walther_viscosity(celsius(40.0), A, B) == pytest.approx(32e-6, rel=1e-12)
    assert walther_viscosity(celsius(100.0), A, B) == pytest.approx(5.4e-6, rel=1e-12)
    with pytest.raises(ValueError):
        walther_constants(300.0, 1e-5, 300.0, 2e-5)
    oil = Oil("test", 870.0, celsius(15.0), 0.0, K0, M,
              ((celsius(40.0), 32e-6), (celsius(100.0), 5.4e-6)))
    assert oil.viscosity(celsius(40.0)) == pytest.approx(870.0 * 32e-6)
    assert math.isclose(oil.walther[0], A) and math.isclose(oil.walther[1], B)
