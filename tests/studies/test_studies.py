"""The study API: designs, executors giving the same table, failures, resume, progress."""

from __future__ import annotations

import functools
import io
import json
import math

import numpy as np
import pandas as pd
import pytest

from hydrocomp.studies import (
    DISTRIBUTED_EXTRA,
    Factor,
    ProcessExecutor,
    SerialExecutor,
    Study,
    from_points,
    grid,
    latin_hypercube,
    load_results,
    progress_settings,
    run_study,
    sobol,
)
from hydrocomp.studies.executors import require_distributed

from . import points


def drive_study(evaluate=points.evaluate, design=None) -> Study:
    return Study("drive", design or points.design(), evaluate, setup=points.setup,
                 result_units={"w_end": "rad/s"})


def analytic(row: pd.Series) -> float:
    # w(t) = (T/b)(1 - exp(-b t / J)) for a torque step on an inertia with a damper.
    J, b, T = row["inertia.J"], row["damper.b"], row["source.torque"]
    return T / b * (1 - math.exp(-b * points.T_END / J))


# ------------------------------------------------------------------------------ designs
def test_grid_is_the_full_factorial_last_factor_fastest():
    d = grid(Factor("a", (1, 2)), Factor("b", ("x", "y", "z")))
    assert len(d) == 6
    assert d.points["a"].tolist() == [1, 1, 1, 2, 2, 2]
    assert d.points["b"].tolist() == ["x", "y", "z"] * 2


def test_latin_hypercube_puts_one_point_in_each_stratum():
    d = latin_hypercube([Factor("T", low=40.0, high=80.0, unit="degC"),
                         Factor("k", low=0.5, high=2.0)], n=8, seed=1)
    for name, low, high in (("T", 40.0, 80.0), ("k", 0.5, 2.0)):
        strata = np.floor((d.points[name] - low) / (high - low) * 8).astype(int)
        assert sorted(strata) == list(range(8))
    assert d.units == {"T": "degC", "k": ""}


def test_sobol_needs_a_power_of_two_and_draws_levels_evenly():
    with pytest.raises(ValueError, match="power of 2"):
        sobol([Factor("x", low=0.0, high=1.0)], n=10)
    d = sobol([Factor("x", low=0.0, high=1.0), Factor("m", ("fixed", "variable"))], n=16)
    # A scrambled Sobol sequence of 2^4 points is balanced: 8 points in each half.
    assert (d.points["m"] == "fixed").sum() == 8
    assert ((d.points["x"] < 0.5).sum()) == 8


def test_bad_factors_are_refused_with_their_name():
    with pytest.raises(ValueError, match="'T'.*low < high"):
        Factor("T", low=80.0, high=40.0)
    with pytest.raises(ValueError, match="'k'.*levels or both"):
        Factor("k")
    with pytest.raises(ValueError, match="'T'.*range but no levels"):
        grid(Factor("T", low=1.0, high=2.0))
    with pytest.raises(ValueError, match="lacks"):
        from_points([Factor("a", (1,)), Factor("b", (2,))], [{"a": 1}])


# ------------------------------------------------------------------------- the results
def test_serial_table_matches_the_analytic_solution_with_units():
    result = run_study(drive_study())
    table = result.table
    assert len(table) == 12 and (table["status"] == "ok").all()
    expected = table.apply(analytic, axis=1)
    np.testing.assert_allclose(table["w_end"], expected, rtol=1e-7)
    assert table.attrs["units"]["w_end"] == "rad/s"
    assert table.attrs["units"]["inertia.J"] == "kg.m2"
    # setup (the compile) ran once in this process for all twelve points.
    assert (table["models_compiled"] == 1).all()
    assert (table["setup_seconds"] > 0).sum() <= 1


def test_process_pool_gives_the_serial_table_and_compiles_once_per_worker():
    serial = run_study(drive_study()).results()
    with ProcessExecutor(2) as pool:
        parallel = run_study(drive_study(), pool)
    pd.testing.assert_frame_equal(parallel.results(), serial)
    # Each worker compiled once: at most one point per worker paid for setup.
    per_worker = parallel.table.groupby("worker")["setup_seconds"].apply(lambda s: (s > 0).sum())
    assert (per_worker == 1).all() and len(per_worker) <= 2


def test_a_killed_pool_worker_loses_no_finished_point(tmp_path):
    """A worker killed mid-study breaks the whole process pool: the points it had in flight
    run again on a new pool, the finished ones are kept, and the table equals the serial
    one (the analytic drive of tests/studies/points.py)."""
    marker = tmp_path / "killed"
    study = drive_study(functools.partial(points.evaluate_or_kill, str(marker)))
    with ProcessExecutor(workers=2) as executor:
        result = run_study(study, executor, out_dir=tmp_path / "out")
    assert marker.exists()  # a worker was killed mid-study
    assert (result.table["status"] == "ok").all() and len(result.table) == 12
    pd.testing.assert_frame_equal(result.results(), run_study(drive_study()).results())
    for _, row in result.table.iterrows():
        assert row["w_end"] == pytest.approx(analytic(row), rel=1e-7)
    journal = (tmp_path / "out" / "points.jsonl").read_text().splitlines()
    assert sorted(json.loads(line)["point"] for line in journal) == list(range(12))


def test_a_failing_point_is_recorded_and_the_rest_complete(tmp_path):
    # J = 0 is outside the Parameter's range (J > 0): that point fails, the others run.
    design = from_points(points.design().factors, [
        {"inertia.J": 1.0, "damper.b": 1.0, "source.torque": 1.0},
        {"inertia.J": 0.0, "damper.b": 1.0, "source.torque": 1.0},
        {"inertia.J": 2.0, "damper.b": 0.5, "source.torque": 3.0}])
    result = run_study(drive_study(design=design), out_dir=tmp_path)
    t = result.table
    assert t["status"].tolist() == ["ok", "failed", "ok"]
    assert "inertia.J" in t.loc[1, "error"] and math.isnan(t.loc[1, "w_end"])
    np.testing.assert_allclose(t.loc[[0, 2], "w_end"], t.loc[[0, 2]].apply(analytic, axis=1),
                               rtol=1e-7)
    saved = load_results(tmp_path)
    assert saved.description["failed"] == 1 and saved.description["finished"] == 3
    assert saved.table.loc[1, "status"] == "failed"


def test_resume_after_an_interruption_recomputes_nothing_finished(tmp_path):
    calls: list[float] = []

    def interrupted(models, point):
        if len(calls) == 5:
            raise KeyboardInterrupt  # the user's Ctrl-C after five points
        calls.append(point["inertia.J"])
        return points.evaluate(models, point)

    with pytest.raises(KeyboardInterrupt):
        run_study(drive_study(interrupted), out_dir=tmp_path)
    journal = (tmp_path / "points.jsonl").read_text().splitlines()
    assert len(journal) == 5  # written as they finished
    assert len(load_results(tmp_path).table) == 5

    resumed_calls: list[int] = []

    def counting(models, point):
        resumed_calls.append(1)
        return points.evaluate(models, point)

    resumed = run_study(drive_study(counting), out_dir=tmp_path)
    assert len(resumed_calls) == 7 and sorted(resumed.computed) == list(range(5, 12))
    pd.testing.assert_frame_equal(resumed.results(), run_study(drive_study()).results())
    # A different design in the same folder is refused rather than mixed in.
    other = grid(Factor("inertia.J", (9.0,)), Factor("damper.b", (1.0,)),
                 Factor("source.torque", (1.0,)))
    with pytest.raises(ValueError, match="not point 0 of this design"):
        run_study(drive_study(design=other), out_dir=tmp_path)


def test_description_and_table_files(tmp_path):
    run_study(drive_study(), out_dir=tmp_path)
    description = json.loads((tmp_path / "study.json").read_text())
    assert description["columns"]["w_end"] == "rad/s"
    assert description["design"]["method"] == "grid" and description["points"] == 12
    assert {r["name"] for r in description["results"]} == {"w_end", "models_compiled"}
    saved = load_results(tmp_path)
    pd.testing.assert_frame_equal(saved.results(), run_study(drive_study()).results(),
                                  check_dtype=False)


# ------------------------------------------------------------------------------ progress
def test_progress_lines_count_the_points_when_not_on_a_terminal():
    stream = io.StringIO()
    with progress_settings(stream=stream, interval=0.0, terminal=False):
        run_study(drive_study())
    lines = stream.getvalue().splitlines()
    counts = [int(line.split(": ")[1].split("/")[0]) for line in lines]
    assert counts == list(range(13))  # 0/12 first, then every finished point
    assert "12/12 points (100 %)" in lines[-1]
    quiet = io.StringIO()
    with progress_settings(stream=quiet, quiet=True):
        run_study(drive_study())
    assert quiet.getvalue() == ""


def test_progress_bar_on_a_terminal_is_tqdm():
    stream = io.StringIO()
    with progress_settings(stream=stream, terminal=True):
        run_study(drive_study())
    assert "12/12" in stream.getvalue() and "point/s" in stream.getvalue()


# --------------------------------------------------------------------------------- Dask
def test_without_dask_the_error_names_the_extra(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    with pytest.raises(ImportError, match=r"hydrocomp\[distributed\]"):
        require_distributed()
    assert DISTRIBUTED_EXTRA == "hydrocomp[distributed]"
    # The other executors do not need it.
    assert len(run_study(drive_study(), SerialExecutor()).table) == 12


@pytest.fixture(scope="module")
def dask_executor():
    pytest.importorskip("dask.distributed")
    from hydrocomp.studies import DaskExecutor

    executor = DaskExecutor(workers=2)
    yield executor
    executor.close()


def test_dask_local_cluster_gives_the_serial_table(dask_executor):
    serial = run_study(drive_study()).results()
    distributed = run_study(drive_study(), dask_executor)
    pd.testing.assert_frame_equal(distributed.results(), serial)
    assert dask_executor.workers == 2


def test_a_killed_dask_worker_loses_no_finished_point(dask_executor, tmp_path):
    marker = tmp_path / "killed"
    study = drive_study(functools.partial(points.evaluate_or_kill, str(marker)))
    result = run_study(study, dask_executor, out_dir=tmp_path / "out")
    assert marker.exists()  # a worker was killed mid-study
    assert (result.table["status"] == "ok").all() and len(result.table) == 12
    pd.testing.assert_frame_equal(result.results(), run_study(drive_study()).results())
    journal = (tmp_path / "out" / "points.jsonl").read_text().splitlines()
    assert sorted(json.loads(line)["point"] for line in journal) == list(range(12))
