"""The reconciliation study's parts: the phased cycle against the shipped one, the factor
sampling, Saltelli's estimator on a function with known Sobol indices, and one reading
against the study's own route."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd
import pytest

from hydrocomp.library.excavator import SwingCase, position_task, work_cycle
from hydrocomp.library.reconciliation import (
    FACTORS,
    POSITION_RUN,
    RESULTS,
    THESIS,
    Unknown,
    _to_point,
    defaults,
    evaluate_point,
    factor_table,
    phased_cycle,
    reach,
    saltelli_samples,
    sobol_sensitivity,
    task_of,
)
from hydrocomp.library.swing_study import run_case
from hydrocomp.studies.design import Factor


def test_the_phased_cycle_at_its_defaults_is_the_shipped_cycle():
    built, shipped = phased_cycle(), work_cycle()
    t = np.linspace(0.0, 160.0, 16001)
    assert built.duration == shipped.duration == 160.0
    assert np.array_equal(built.speed(t), shipped.speed(t))
    assert np.array_equal(built.load_torque(t), shipped.load_torque(t))


def test_a_phased_cycle_has_its_phases_speeds_and_loads():
    c = phased_cycle(slow_speed_rpm=400, fast_speed_rpm=1600, slow_s=30, fast_s=10,
                     ramp_s=2, carry_load_Nm=150, empty_load_Nm=0, load_lead_s=0, rounds=1)
    rpm = 30 / math.pi
    # Slow until 29 s, ramp 29-31 s, fast until 39 s, ramp 39-41 s, slow 41-70 s, ...
    assert c.duration == 80.0
    assert c.speed(10.0) * rpm == pytest.approx(400)
    assert c.speed(30.0) * rpm == pytest.approx(1000)  # mid-ramp: the mean of both speeds
    assert c.speed(35.0) * rpm == pytest.approx(1600)
    assert c.speed(60.0) * rpm == pytest.approx(400)
    # Carried over the first half round [0, 40) s, empty over the second.
    assert c.load_torque(39.9) == 150 and c.load_torque(40.1) == 0


def test_a_phased_cycle_refuses_a_ramp_longer_than_a_phase():
    with pytest.raises(ValueError, match="ramp_s = 12"):
        phased_cycle(fast_s=10, ramp_s=12)


def test_the_task_at_the_defaults_is_the_shipped_point_to_point_task():
    built, shipped = task_of(defaults()).work_cycle(), position_task().work_cycle()
    t = np.linspace(0.0, 160.0, 16001)
    assert built.duration == shipped.duration == POSITION_RUN
    for table in ("angle", "speed", "load_torque"):
        assert np.allclose(getattr(built, table)(t), getattr(shipped, table)(t), rtol=1e-12,
                           atol=1e-12)


def test_a_slower_move_shortens_the_hold_and_keeps_the_run_160_s():
    point = {**defaults(), "move_speed_rpm": 155.625}  # half the shipped 311.25 rpm
    task = task_of(point)
    # The moves took 32 s (the task file's header); at half speed they take 64 s.
    assert task.arrival_time() == pytest.approx(24 + 24 + 64)
    assert task.duration() == pytest.approx(POSITION_RUN)


def test_a_uniform_sample_maps_onto_ranges_and_levels():
    u = np.array([0.0, 0.5, 0.49, 0.5, 0.99, 0.25, 1.0, 0.7, 0.2, 0.0, 0.9])
    point = _to_point(u, FACTORS)
    assert point["slow_speed_rpm"] == 300.0  # the low end of 300 .. 800 rpm
    assert point["fast_speed_rpm"] == 1750.0  # halfway in 1500 .. 2000 rpm
    assert point["loss_limit"] == pytest.approx(0.95)
    assert point["drag_cutoff"] == 1 / 140  # 0.7 lies in the second of two slots
    assert point["position_task"] == "point_to_point"  # 0.2 in the first of two
    assert point["move_speed_rpm"] == 150.0
    assert point["e_out"] == "load_work"  # 0.9 lies in the third of three slots


def test_two_level_factors_get_their_indices_from_a_sobol_sample():
    # y = B0 + 0.5 B2 + 0.1 x with B0, B2 two-level factors (0 or 1, each with probability
    # 1/2) and x uniform on [0, 1): additive, so S_i = ST_i = V_i / V with V_B0 = 1/4,
    # V_B2 = 1/16, V_x = 0.01/12. Drawn from the Sobol' sequence like the continuous
    # factors, a two-level factor can take the same level in A and B at every point and get
    # an index of exactly 0 (the next test).
    factors = [Unknown(Factor(f"c{k}", levels=("a", "b")), "a", "a test factor")
               for k in range(4)] + [Unknown(Factor("x", low=0.0, high=1.0), 0.5, "a test")]

    def batch(rows):
        return [{"y": (r["c0"] == "b") + 0.5 * (r["c2"] == "b") + 0.1 * r["x"]} for r in rows]

    res, batches = sobol_sensitivity(batch, factors, 4096, ["y"], seed=0)
    assert [len(rows) for rows, _ in batches] == [4096, 4096, 5 * 4096]
    v = np.array([1 / 4, 0.0, 1 / 16, 0.0, 0.01 / 12])
    # The categorical columns are plain Monte Carlo: at n = 4096 the estimator is within
    # 0.003-0.03 of the exact indices over seeds 0-5 (measured), so 0.05 is off its noise.
    assert np.allclose(res.total_order, v / v.sum(), atol=0.05)


def test_every_factor_has_a_basis_and_a_default_in_its_range():
    table = factor_table()
    assert list(table["factor"]) == [u.factor.name for u in FACTORS]
    for u in FACTORS:
        assert u.basis and ("(sec " in u.basis or "library's assumption" in u.basis)
        f = u.factor
        assert u.default in f.levels if f.levels is not None else f.low <= u.default <= f.high


def test_saltelli_estimator_recovers_the_ishigami_indices():
    # Ishigami, Y = sin x1 + a sin^2 x2 + b x3^4 sin x1 on [-pi, pi]^3 (Saltelli et al.,
    # Global Sensitivity Analysis, 2008, sec 4.8): the partial variances in closed form.
    a, b = 7.0, 0.1
    v1 = 0.5 * (1 + b * math.pi**4 / 5) ** 2
    v2 = a**2 / 8
    v13 = b**2 * math.pi**8 * (1 / 18 - 1 / 50)
    v = v1 + v2 + v13
    factors = [Unknown(Factor(f"x{k}", low=-math.pi, high=math.pi), 0.0, "a test function")
               for k in (1, 2, 3)]

    def batch(rows):
        return [{"y": math.sin(r["x1"]) + a * math.sin(r["x2"]) ** 2
                 + b * r["x3"] ** 4 * math.sin(r["x1"])} for r in rows]

    res, batches = sobol_sensitivity(batch, factors, 2048, ["y"], seed=3)
    # Saltelli's estimator at n = 2048 is within a few hundredths of the exact indices
    # (its Monte Carlo error decays as 1/sqrt(n)); 0.05 keeps the test off that noise.
    assert np.allclose(res.first_order, [v1 / v, v2 / v, 0.0], atol=0.05)
    assert np.allclose(res.total_order, [(v1 + v13) / v, v2 / v, v13 / v], atol=0.05)
    # A, B and the three AB matrices: n (d + 2) evaluations in three batches.
    assert [len(rows) for rows, _ in batches] == [2048, 2048, 3 * 2048]


def test_categorical_columns_of_a_and_b_are_drawn_apart():
    # This study's 11 factors at n = 16 and seed 0: from the Sobol' sequence, the drag
    # cutoff's column (8th) led with the same binary digit in A and B at all 16 points, so
    # its indices were exactly 0 although it moves Table 11 by 1.9 points. Its slots now
    # differ at some points, and the continuous columns are the Sobol' sequence's.
    from scipy.stats import qmc

    a, b = saltelli_samples(FACTORS, 16, seed=0)
    k = [u.factor.name for u in FACTORS].index("drag_cutoff")
    assert 0 < np.mean((a[k] < 0.5) == (b[k] < 0.5)) < 1
    base = qmc.Sobol(2 * len(FACTORS), scramble=True, seed=np.random.default_rng(0)).random(16)
    assert np.array_equal(a[0], base[:, 0]) and np.array_equal(b[0], base[:, len(FACTORS)])


def test_reach_says_which_thesis_figures_lie_inside_the_sampled_range():
    points = pd.DataFrame([{**{r: THESIS[r] - 1.0 for r in RESULTS}},
                           {**{r: THESIS[r] + 1.0 for r in RESULTS}, "velocity_fixed": 0.0}])
    table = reach(points).set_index("result")
    assert not table.loc["velocity_fixed", "reached"]  # 0 and thesis - 1 lie below it
    assert table.loc["position_fixed", "reached"]


def test_one_reading_at_the_defaults_gives_the_study_own_figures():
    # The study's route (phased cycle and rebuilt task, evaluate_point) against
    # swing_study.run_case on the shipped data files, both at rtol 1e-7: the same cycles and
    # models by two routes.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        values = evaluate_point(None, defaults())
        for control in ("velocity", "position"):
            for motor in ("fixed", "variable"):
                summary, _ = run_case(SwingCase(control, motor))
                # The two routes differ only in where the integrator restarts (the shipped
                # file repeats rows at the load steps), far below 1e-3 percentage points.
                assert values[f"{control}_{motor}"] == pytest.approx(
                    100 * summary["cumulative_efficiency"], abs=1e-3)


@pytest.mark.slow
def test_the_reconcile_command_writes_its_tables_and_report(tmp_path):
    from hydrocomp.cli import main

    out = tmp_path / "r"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(["reconcile", "--n", "2", "--max-nfev", "2", "--executor", "serial",
                     "--out", str(out)]) == 0
    readings = pd.read_csv(out / "readings.csv")
    # Saltelli's design: n (d + 2) readings, d = 9 factors.
    assert len(readings) == 2 * (len(FACTORS) + 2)
    report = (out / "reconciliation.md").read_text()
    for r in RESULTS:
        lo, hi = readings[r].min(), readings[r].max()
        reached = "True" if lo <= THESIS[r] <= hi else "False"
        assert f"| {r} |" in report and reached in report
    tables = pd.read_csv(out / "tables.csv", index_col=0)
    assert list(tables.index) == list(RESULTS)
    assert (out / "sobol_total_order.png").stat().st_size > 10_000


def _page_table(text: str, header: str) -> pd.DataFrame:
    """The Markdown table of the page whose header row starts with `header`, as strings."""
    lines = text.split("\n" + header, 1)[1].splitlines()
    rows = [header + lines[0]]
    for line in lines[2:]:
        if not line.startswith("|"):
            break
        rows.append(line)
    cells = [[c.strip() for c in r.strip().strip("|").split("|")] for r in rows]
    return pd.DataFrame(cells[1:], columns=cells[0])


def test_the_published_page_has_this_study_factors_and_its_default_figures():
    # docs/explanation/reconciliation.md is written by `hydrocomp reconcile --report`; its
    # factor table must be this module's, and its "library default" column the figures
    # this code computes now (to the page's 3 significant digits).
    from pathlib import Path

    page = (Path(__file__).parents[2] / "docs" / "explanation" / "reconciliation.md").read_text()
    factors = _page_table(page, "| factor | range |")
    assert list(factors["factor"]) == [u.factor.name for u in FACTORS]
    beside = _page_table(page, "| figure |")
    assert list(beside["figure"]) == list(RESULTS)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        values = evaluate_point(None, defaults())
    for _, row in beside.iterrows():
        assert float(row["thesis"]) == pytest.approx(THESIS[row["figure"]], rel=5e-3)
        assert float(row["library default"]) == pytest.approx(values[row["figure"]],
                                                              rel=5e-3, abs=5e-3)
