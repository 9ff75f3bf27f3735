"""The evidence behind `Regularization.loss_limit` (docs/model.md §3, where the law holds)
and the sweep of Table 10 across it (hydrocomp.library.loss_limit)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from scipy.optimize import brentq

from hydrocomp.components.efficiency import (
    DEFAULT_REGULARIZATION,
    THESIS_MOTOR_LAW,
    THESIS_PUMP_LAW,
)

from .test_pinned_studies import SWING

ROOT = Path(__file__).resolve().parents[2]
MU, W_PUMP = 0.018, 2000 * math.pi / 30  # docs/model.md §1, §5
D = 140e-6 / (2 * math.pi)  # 140 cm^3/rev in m^3/rad, both machines (docs/model.md §5)


def _sweep_module():
    from hydrocomp.library import loss_limit

    return loss_limit


def _raw_cell(speed_ratio: float, torque: float, x_m: float) -> tuple[float, float]:
    """(pump torque loss, motor volumetric loss) at a Table 3 cell by the raw law written out
    (docs/model.md §3, default exponents): the motor's torque balance T = eta_t x D P solved
    for P, then the pump's flow balance x_p D w_p eta_vp = x_m D w_m / eta_vm for x_p."""
    w_m = speed_ratio * W_PUMP

    def motor_eta_t(P):
        S = MU * w_m / (x_m * P)
        m = THESIS_MOTOR_LAW
        return 1 - m.Cs - m.Cc * S - m.Ch * math.sqrt(S)

    P = brentq(lambda P: motor_eta_t(P) * x_m * D * P - torque, 1e5, 35e6)
    motor_loss_v = (THESIS_MOTOR_LAW.Cl * P / (MU * w_m * x_m)
                    + THESIS_MOTOR_LAW.Ct * math.sqrt(P / (MU * w_m * x_m)))
    demand = x_m * D * w_m / (1 - motor_loss_v)

    def pump_flow(x_p):
        loss = (THESIS_PUMP_LAW.Cl * P / (MU * W_PUMP * x_p)
                + THESIS_PUMP_LAW.Ct * math.sqrt(P / (MU * W_PUMP * x_p)))
        return x_p * D * W_PUMP * (1 - loss) - demand

    x_p = brentq(pump_flow, 0.02, 1.0)
    S = MU * W_PUMP / (x_p * P)
    pump_loss_t = (THESIS_PUMP_LAW.Cs + THESIS_PUMP_LAW.Cc * S
                   + THESIS_PUMP_LAW.Ch * math.sqrt(S))
    return pump_loss_t, motor_loss_v


def test_table_3_uses_the_law_beyond_the_default_limit():
    # Table 3's cell (0.25, 10 N m), x_m = 0.07857 (docs/model.md §4): the dividing losses
    # the thesis's own optimum sits at, by the raw law written out here.
    pump_loss, motor_loss = _raw_cell(0.25, 10.0, 0.07857)
    assert motor_loss == pytest.approx(0.755, abs=5e-4)
    assert pump_loss == pytest.approx(0.684, abs=5e-4)
    # The default follows the law only to 0.5 (the fitted range, Figs 13-14's axes): at
    # this cell a simulated machine charges less than the raw law, L/(1 - L).
    assert DEFAULT_REGULARIZATION.loss_limit == 0.5
    assert DEFAULT_REGULARIZATION.divided_loss_ratio(motor_loss) < 0.9 * (
        motor_loss / (1 - motor_loss))
    # The sweep script finds the same cell as the largest over the whole table.
    evidence = _sweep_module().table3_dividing_losses()
    assert (evidence["speed_ratio"], evidence["torque_Nm"]) == (0.25, 10.0)
    assert evidence["largest"] == pytest.approx(motor_loss, abs=2e-3)
    assert evidence["cells_above_half"] == 7 and evidence["cells"] == 40


def test_the_raw_pump_law_is_negative_at_the_fixed_motor_dump_point():
    # 1.86 MPa, x_p = 0.35 at 2000 rpm (docs/model.md §3): S = mu w/(x P), eta_t < 0.
    S = MU * W_PUMP / (0.35 * 1.86e6)
    eta_t = 1 - THESIS_PUMP_LAW.Cs - THESIS_PUMP_LAW.Cc * S - THESIS_PUMP_LAW.Ch * math.sqrt(S)
    assert eta_t == pytest.approx(-0.342, abs=1e-3)
    assert THESIS_PUMP_LAW.torque(1.86e6, W_PUMP, MU, 0.35) == pytest.approx(eta_t, rel=1e-12)


def test_crossing_is_the_linear_interpolation_of_the_sign_change():
    crossing = _sweep_module().crossing
    rows = [{"loss_limit": 0.7, "saving_J": -90.0}, {"loss_limit": 0.8, "saving_J": 110.0}]
    assert crossing(rows) == pytest.approx(0.7 + 0.1 * 90 / 200)
    assert crossing([{"loss_limit": 0.5, "saving_J": -1.0},
                     {"loss_limit": 0.6, "saving_J": -2.0}]) is None


def test_the_sweep_at_the_default_limit_is_the_pinned_table_10():
    row = _sweep_module().run_limit(DEFAULT_REGULARIZATION.loss_limit)
    fixed = SWING[("velocity", "fixed", "point_to_point")][0][0]
    variable = SWING[("velocity", "variable", "point_to_point")][0][0]
    assert row["saving_J"] == pytest.approx(fixed - variable, abs=1e-4 * fixed)
    # The slow phases are part of the cycle: their saving has the whole cycle's sign here.
    assert row["slow_phase_saving_J"] < 0 and row["saving_J"] < 0


@pytest.mark.slow
def test_the_crossing_the_readme_and_the_thesis_study_state_is_the_sweep(tmp_path):
    # The sweep itself (both velocity cases at each limit of 0.30, 0.35, ..., 0.95) against
    # the crossing the README and docs/explanation/thesis_study.md print, rounded as printed.
    result = _sweep_module().sweep(tmp_path)
    assert result["completed"]
    printed = f"{result['crossing']:.3f}"
    readme = " ".join((ROOT / "README.md").read_text().split())
    study = " ".join((ROOT / "docs" / "explanation" / "thesis_study.md").read_text().split())
    assert f"changes sign at {printed}" in readme
    assert f"changes sign at {printed}" in study
    assert (tmp_path / "loss_limit_sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

