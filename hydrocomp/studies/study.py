"""A study: a design of experiments, a function evaluated at each point, and the tidy table
of the results.

    study = Study("drive", design, evaluate, setup=build_models,
                  result_units={"efficiency": "1"})
    result = run_study(study, ProcessExecutor(2), out_dir="out/drive")
    result.table            # one row a point: factors, results, status, error, timing

``setup()`` builds what the points share (compiled models, solvers) and runs once per worker
process, not once per point: its value is cached in the worker under a key of the pickled
setup function. ``evaluate(context, point)`` gets that value and the point's factors as a
dict, and returns a mapping of scalar results (or an `Outcome` with a trajectory too).

With `out_dir`, every finished point is appended to ``points.jsonl`` as it arrives (an
interrupted study loses nothing finished), and at the end the table is written as
``results.csv`` (or ``results.parquet``) beside ``study.json``, a description of the study:
factors and results with their units, design, executor, counts and times. Running the same
study into the same folder again resumes it: finished points are read back, not recomputed.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import pickle
import platform
import socket
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .design import Design
from .executors import Executor, SerialExecutor
from .progress import Progress

#: Columns every table has besides the factors and the results.
STATUS_COLUMNS = ("status", "error")
#: Columns that describe how a point was run; they differ between runs of the same study.
RUN_COLUMNS = ("seconds", "setup_seconds", "worker")

JOURNAL = "points.jsonl"
DESCRIPTION = "study.json"


@dataclass
class Outcome:
    """What `evaluate` may return instead of a plain mapping: the scalar `values` and an
    optional `trajectory` (a DataFrame, written to ``trajectories/point-NNNNN.csv`` when the
    study has an output folder) or any other `data` kept in memory (`StudyResult.data`)."""

    values: Mapping[str, Any]
    trajectory: pd.DataFrame | None = None
    data: Any = None


@dataclass
class Study:
    """A design of experiments and what to compute at each point.

    Attributes:
        name: used in file names, progress lines and the description.
        design: the points.
        evaluate: ``evaluate(context, point) -> Mapping[str, scalar] | Outcome``; an
            exception marks the point failed, with the message in its row.
        setup: ``setup() -> context``, run once per worker process.
        context: without `setup`, the context itself (sent with every task to other
            processes; for objects that exist only here, use the `SerialExecutor`).
        result_units: unit of each result column (kept in the table's metadata).
        description: free text for ``study.json``.
    """

    name: str
    design: Design
    evaluate: Callable[[Any, dict[str, Any]], Mapping[str, Any] | Outcome]
    setup: Callable[[], Any] | None = None
    context: Any = None
    result_units: dict[str, str] = field(default_factory=dict)
    description: str = ""

    def units(self) -> dict[str, str]:
        return {**self.design.units, **self.result_units, "seconds": "s",
                "setup_seconds": "s"}


# ------------------------------------------------------------------- on the worker side
_CONTEXTS: dict[str, Any] = {}


def _setup_key(setup: Callable[[], Any] | None) -> str:
    """A key for the worker cache: the same setup function (with the same bound arguments)
    gives the same key in every process."""
    if setup is None:
        return "none"
    try:
        blob = pickle.dumps(setup)
    except Exception:
        try:
            import cloudpickle

            blob = cloudpickle.dumps(setup)
        except Exception as err:
            raise TypeError(f"the study's setup {setup!r} cannot be pickled ({err}); give a "
                            f"module-level function (or a functools.partial of one), or pass "
                            f"the object as Study(context=...)") from None
    return hashlib.sha1(blob).hexdigest()


def _context(setup: Callable[[], Any], key: str) -> tuple[Any, float]:
    if key not in _CONTEXTS:
        start = time.perf_counter()
        _CONTEXTS[key] = setup()
        return _CONTEXTS[key], time.perf_counter() - start
    return _CONTEXTS[key], 0.0


def _worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray) and value.size == 1:
        return value.item()
    return value


def run_point(task: tuple) -> dict[str, Any]:
    """Evaluate one point (this runs in the worker): returns its record, with an error
    message instead of values when setup or evaluate raised."""
    setup, key, given, evaluate, index, point = task
    start = time.perf_counter()
    record: dict[str, Any] = {"point": index, "factors": point, "values": {},
                              "status": "ok", "error": None, "setup_seconds": 0.0,
                              "worker": _worker_name()}
    trajectory = data = None
    try:
        if setup is None:
            context = given
        else:
            context, record["setup_seconds"] = _context(setup, key)
        out = evaluate(context, dict(point))
        if isinstance(out, Outcome):
            trajectory, data, out = out.trajectory, out.data, out.values
        if not isinstance(out, Mapping):
            raise TypeError(f"evaluate returned {type(out).__name__}, not a mapping of "
                            f"results or an Outcome")
        record["values"] = {str(k): _plain(v) for k, v in out.items()}
        bad = [k for k, v in record["values"].items()
               if not isinstance(v, (int, float, str, bool, type(None)))]
        if bad:
            raise TypeError(f"results {bad} are not scalars (numbers, strings, booleans); "
                            f"return arrays as an Outcome trajectory")
    except Exception as err:
        record.update(status="failed", error=f"{type(err).__name__}: {err}", values={})
    record["seconds"] = time.perf_counter() - start
    if trajectory is not None or data is not None:
        record["_trajectory"], record["_data"] = trajectory, data
    return record


# ------------------------------------------------------------------------- the results
@dataclass
class StudyResult:
    """The results of a study.

    Attributes:
        table: one row a point (index ``point``), columns the factors, the results, status,
            error and the run columns; ``table.attrs["units"]`` maps columns to units.
        description: what ``study.json`` holds.
        data: per point number, the `Outcome.data` returned in this run (not saved).
        computed: the point numbers computed in this run (the others were read back).
    """

    table: pd.DataFrame
    description: dict[str, Any]
    data: dict[int, Any] = field(default_factory=dict)
    computed: list[int] = field(default_factory=list)

    @property
    def failed(self) -> pd.DataFrame:
        return self.table[self.table["status"] != "ok"]

    def results(self) -> pd.DataFrame:
        """The table without the run columns: equal for equal studies whatever ran them."""
        return self.table.drop(columns=[c for c in RUN_COLUMNS if c in self.table])


def _table(study: Study, records: dict[int, dict[str, Any]]) -> pd.DataFrame:
    design = study.design.points
    result_names: list[str] = list(study.result_units)
    for k in sorted(records):
        for name in records[k]["values"]:
            if name not in result_names:
                result_names.append(name)
    rows = []
    for k in sorted(records):
        r = records[k]
        row = dict(design.loc[k])
        row.update({name: r["values"].get(name, math.nan) for name in result_names})
        row.update({"status": r["status"], "error": r["error"] or "", "seconds": r["seconds"],
                    "setup_seconds": r["setup_seconds"], "worker": r["worker"]})
        rows.append(row)
    columns = [*design.columns, *result_names, *STATUS_COLUMNS, *RUN_COLUMNS]
    table = pd.DataFrame(rows, index=pd.Index(sorted(records), name="point"), columns=columns)
    units = study.units()
    table.attrs["units"] = {c: units.get(c, "") for c in table.columns if c in units}
    table.attrs["study"] = study.name
    return table


def _read_journal(path: Path) -> dict[int, dict[str, Any]]:
    records: dict[int, dict[str, Any]] = {}
    if not path.exists():
        return records
    with path.open() as handle:
        for line in handle:
            line = line.strip()
            if not line:
                continue
            try:
                record = json.loads(line)
            except json.JSONDecodeError:
                continue  # a line cut short by an interruption: that point is recomputed
            records[int(record["point"])] = record
    return records


def _same_point(saved: Mapping[str, Any], point: Mapping[str, Any]) -> bool:
    if set(saved) != set(point):
        return False
    for k, v in point.items():
        s = saved[k]
        if isinstance(v, float) or isinstance(s, float):
            try:
                if not math.isclose(float(s), float(v), rel_tol=1e-12, abs_tol=0.0):
                    return False
            except (TypeError, ValueError):
                return False
        elif s != v:
            return False
    return True


def _versions() -> dict[str, str]:
    import casadi

    from .. import __version__

    return {"hydrocomp": __version__, "casadi": casadi.__version__, "pandas": pd.__version__,
            "numpy": np.__version__, "python": platform.python_version()}


def describe(study: Study, executor: Executor, table: pd.DataFrame,
             wall_time: float, computed: int, table_file: str | None) -> dict[str, Any]:
    """The JSON description of a study and of its run."""
    units = study.units()
    results = [c for c in table.columns
               if c not in study.design.units and c not in STATUS_COLUMNS + RUN_COLUMNS]
    return {
        "name": study.name, "description": study.description,
        "design": study.design.describe(),
        "results": [{"name": c, "unit": units.get(c, "")} for c in results],
        "columns": {c: units.get(c, "") for c in table.columns},
        "executor": executor.describe(),
        "points": len(study.design), "finished": int(len(table)),
        "failed": int((table["status"] != "ok").sum()) if len(table) else 0,
        "computed_in_last_run": computed, "last_run_wall_time_s": wall_time,
        "table": table_file, "journal": JOURNAL, "versions": _versions(),
    }


def _write_table(table: pd.DataFrame, out: Path, fmt: str) -> str:
    if fmt == "csv":
        table.to_csv(out / "results.csv")
        return "results.csv"
    if fmt == "parquet":
        try:
            table.to_parquet(out / "results.parquet")
        except ImportError as err:
            raise ImportError(f"writing Parquet needs pyarrow or fastparquet ({err}); "
                              f"install one or use format='csv'") from None
        return "results.parquet"
    raise ValueError(f"format must be 'csv' or 'parquet', got {fmt!r}")


def run_study(study: Study, executor: Executor | None = None, *,
              out_dir: str | Path | None = None, resume: bool = True,
              retry_failed: bool = False, fmt: str = "csv") -> StudyResult:
    """Run every point of `study` not yet finished and return the table of all points.

    Args:
        study: the study.
        executor: where the points run (default: `SerialExecutor`). It is not closed here.
        out_dir: folder for the journal, the table and the description (None: nothing is
            written, nothing resumed).
        resume: read the points already in ``out_dir/points.jsonl`` instead of computing
            them again (False: start afresh, overwriting the journal).
        retry_failed: on resume, compute failed points again.
        fmt: ``"csv"`` or ``"parquet"`` for the table.

    Raises:
        ValueError: the saved points in `out_dir` belong to another design (a point with the
            same number has other factor values).
    """
    executor = executor or SerialExecutor()
    if fmt not in ("csv", "parquet"):
        raise ValueError(f"format must be 'csv' or 'parquet', got {fmt!r}")
    out = Path(out_dir) if out_dir is not None else None
    points = study.design.rows()
    records: dict[int, dict[str, Any]] = {}
    journal = None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        path = out / JOURNAL
        if resume:
            records = _read_journal(path)
            for k, r in records.items():
                if k >= len(points) or not _same_point(r["factors"], points[k]):
                    raise ValueError(
                        f"study {study.name!r}: {path} holds point {k} = {r['factors']}, "
                        f"which is not point {k} of this design"
                        f"{' (' + str(points[k]) + ')' if k < len(points) else ''}; use "
                        f"another output folder or start afresh (resume=False)")
            if retry_failed:
                records = {k: r for k, r in records.items() if r["status"] == "ok"}
        journal = path.open("a" if resume else "w")
    todo = [k for k in range(len(points)) if k not in records]
    key = _setup_key(study.setup)
    tasks = [(study.setup, key, study.context, study.evaluate, k, points[k]) for k in todo]
    data: dict[int, Any] = {}
    computed: list[int] = []
    wall = time.perf_counter()
    failed_before = sum(r["status"] != "ok" for r in records.values())
    progress = Progress(len(points), study.name, initial=len(records))
    progress.failed = failed_before
    try:
        for index, record, lost in executor.map(run_point, tasks):
            k = todo[index]
            if lost is not None:
                record = {"point": k, "factors": points[k], "values": {}, "status": "failed",
                          "error": lost, "seconds": math.nan, "setup_seconds": math.nan,
                          "worker": None}
            trajectory = record.pop("_trajectory", None)
            if "_data" in record:
                data[k] = record.pop("_data")
            if trajectory is not None and out is not None:
                folder = out / "trajectories"
                folder.mkdir(exist_ok=True)
                trajectory.to_csv(folder / f"point-{k:05d}.csv", index=False)
            records[k] = record
            computed.append(k)
            if journal is not None:
                journal.write(json.dumps(record) + "\n")
                journal.flush()
            progress.update(failed=int(record["status"] != "ok"))
    finally:
        progress.close()
        if journal is not None:
            journal.close()
        table = _table(study, records)
        description = describe(study, executor, table, time.perf_counter() - wall,
                               len(computed), None)
        if out is not None:
            description["table"] = _write_table(table, out, fmt)
            (out / DESCRIPTION).write_text(json.dumps(description, indent=2, default=str))
    return StudyResult(table, description, data, computed)


def load_results(out_dir: str | Path) -> StudyResult:
    """A saved study's table (with its units) and description."""
    out = Path(out_dir)
    description = json.loads((out / DESCRIPTION).read_text())
    name = description.get("table") or "results.csv"
    if name.endswith(".parquet"):
        table = pd.read_parquet(out / name)
    else:
        table = pd.read_csv(out / name, index_col="point")
        table["error"] = table["error"].astype(object).fillna("")
    table.attrs["units"] = {c: u for c, u in description["columns"].items() if c in table}
    table.attrs["study"] = description["name"]
    return StudyResult(table, description)


__all__ = ["RUN_COLUMNS", "STATUS_COLUMNS", "Outcome", "Study", "StudyResult", "describe",
           "load_results", "run_point", "run_study"]
