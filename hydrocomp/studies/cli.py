"""``hydrocomp sweep STUDY.toml``: run a study described in a TOML file.

    [study]
    name = "swing_efficiency"
    factory = "hydrocomp.library.sweeps:swing_sweep"   # factory(design, **options) -> Study
    options = { duration = 160.0 }

    [design]
    method = "grid"                 # grid | latin_hypercube | sobol
    # n = 32, seed = 0              # for the sampled designs
    [design.factors]
    oil_temperature_C = { low = 40.0, high = 80.0, n = 5, unit = "degC" }
    leakage_scale = { levels = [0.5, 1.0, 2.0] }
    motor = { levels = ["fixed", "variable"] }

    [run]                           # each can be overridden on the command line
    executor = "process"            # serial | process | dask
    workers = 2
    out = "out/sweep"
    format = "csv"                  # csv | parquet

    [summary]
    result = "cumulative_efficiency"   # the tornado chart of the factors' main effects

A factor has ``levels``, or ``low`` and ``high`` (with ``n`` levels for a grid). The table,
``study.json`` and ``tornado.png`` go to the output folder; running again resumes.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from ..errors import HydrocompError
from ..validation import import_from_working_folder
from .design import Design, Factor, grid, latin_hypercube, sobol
from .executors import make_executor
from .plots import main_effects, tornado
from .progress import progress_settings
from .study import Study, run_study

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


class StudyFileError(HydrocompError, ValueError):
    """A study file that cannot be run, with the file and the key at fault (the command
    prints it as one line and exits with status 2)."""


def _factor(path: Path, name: str, spec: Any, method: str) -> Factor:
    if not isinstance(spec, dict):
        spec = {"levels": spec if isinstance(spec, list) else [spec]}
    known = {"levels", "low", "high", "n", "unit", "description"}
    extra = set(spec) - known
    if extra:
        raise StudyFileError(f"{path}: factor {name!r} has unknown keys {sorted(extra)}; "
                             f"allowed are {sorted(known)}")
    unit, text = str(spec.get("unit", "")), str(spec.get("description", ""))
    try:
        if "levels" in spec:
            return Factor(name, tuple(spec["levels"]), unit=unit, description=text)
        if method == "grid":
            if "n" not in spec:
                raise StudyFileError(f"{path}: factor {name!r} of a grid needs levels or "
                                     f"low, high and n")
            return Factor.linspace(name, spec["low"], spec["high"], int(spec["n"]), unit,
                                   text)
        return Factor(name, low=spec.get("low"), high=spec.get("high"), unit=unit,
                      description=text)
    except (TypeError, ValueError) as err:
        if isinstance(err, StudyFileError):
            raise
        raise StudyFileError(f"{path}: factor {name!r}: {err}") from None


def design_from_config(config: dict[str, Any], path: Path = Path("<study>")) -> Design:
    """The design of the ``[design]`` table of a study file."""
    method = config.get("method", "grid")
    factors_spec = config.get("factors")
    if not factors_spec:
        raise StudyFileError(f"{path}: [design.factors] is missing or empty")
    factors = [_factor(path, name, spec, method) for name, spec in factors_spec.items()]
    if method == "grid":
        return grid(*factors)
    if method in ("latin_hypercube", "sobol"):
        if "n" not in config:
            raise StudyFileError(f"{path}: design method {method!r} needs n (points)")
        build = latin_hypercube if method == "latin_hypercube" else sobol
        return build(factors, int(config["n"]), seed=config.get("seed", 0))
    raise StudyFileError(f"{path}: design method must be grid, latin_hypercube or sobol, "
                         f"got {method!r}")


def load_factory(target: str, path: Path) -> Any:
    module_name, sep, attribute = target.partition(":")
    if not sep:
        raise StudyFileError(f"{path}: study.factory must be 'package.module:function', "
                             f"got {target!r}")
    try:
        module = import_from_working_folder(module_name)
    except ImportError as err:
        raise StudyFileError(f"{path}: cannot import {module_name!r}: {err}") from None
    if not hasattr(module, attribute):
        raise StudyFileError(f"{path}: module {module_name!r} has no {attribute!r}")
    return getattr(module, attribute)


def load_study(path: str | Path) -> tuple[Study, dict[str, Any]]:
    """The study of a TOML file, and the file's contents."""
    path = Path(path)
    try:
        config = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as err:
        raise StudyFileError(f"{path}: {err}") from None
    spec = config.get("study", {})
    if "factory" not in spec:
        raise StudyFileError(f"{path}: [study] needs factory = 'package.module:function'")
    factory = load_factory(spec["factory"], path)
    design = design_from_config(config.get("design", {}), path)
    options = dict(spec.get("options", {}))
    if "name" in spec:
        options["name"] = spec["name"]
    try:
        study = factory(design, **options)
    except (TypeError, ValueError) as err:
        raise StudyFileError(f"{path}: {spec['factory']}: {err}") from None
    return study, config


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("study", type=Path, help="the study file (TOML)")
    parser.add_argument("--out", type=Path, help="output folder (default: [run] out, or "
                        "out/<study name>)")
    parser.add_argument("--executor", choices=["serial", "process", "dask"],
                        help="where the points run (default: [run] executor; dask when "
                             "--workers or --scheduler is given; else serial)")
    parser.add_argument("--workers", type=int, help="worker processes (a Dask LocalCluster "
                        "unless --executor process) (default: [run] workers, else one per "
                        "core)")
    parser.add_argument("--scheduler", help="address of a running Dask scheduler, "
                        "tcp://host:port (default: [run] scheduler, else none: a local "
                        "cluster)")
    parser.add_argument("--format", choices=["csv", "parquet"],
                        help="table format (default: [run] format, else csv)")
    parser.add_argument("--no-resume", action="store_true",
                        help="start afresh instead of reusing finished points")
    parser.add_argument("--retry-failed", action="store_true",
                        help="on resume, compute the failed points again")
    parser.add_argument("--quiet", action="store_true", help="no progress output")


def run(args: argparse.Namespace) -> int:
    study, config = load_study(args.study)
    settings = config.get("run", {})
    kind = args.executor or ("dask" if args.workers or args.scheduler else None) \
        or settings.get("executor", "serial")
    workers = args.workers or settings.get("workers")
    out = args.out or Path(settings.get("out", f"out/{study.name}"))
    fmt = args.format or settings.get("format", "csv")
    wall = time.perf_counter()
    with progress_settings(quiet=args.quiet), \
            make_executor(kind, workers, args.scheduler or settings.get("scheduler")) as ex:
        result = run_study(study, ex, out_dir=out, resume=not args.no_resume,
                           retry_failed=args.retry_failed, fmt=fmt)
    table = result.table
    ok = table[table["status"] == "ok"]
    print(f"{study.name}: {len(table)} points ({len(result.computed)} computed now, "
          f"{len(table) - len(ok)} failed) on {kind} in {time.perf_counter() - wall:.1f} s; "
          f"files in {out.resolve()}")
    summary_result = config.get("summary", {}).get("result")
    if summary_result and len(ok):
        if summary_result not in table:
            raise StudyFileError(f"{args.study}: [summary] result {summary_result!r} is not "
                                 f"a result of the study")
        factors = [f.name for f in study.design.factors]
        effects = main_effects(table, summary_result, factors)
        print(f"main effects on {summary_result} (mean at the lowest and highest level):")
        for row in effects.itertuples():
            print(f"  {row.factor:<22} {row.low_mean:10.4g} ({row.low_level}) .. "
                  f"{row.high_mean:10.4g} ({row.high_level})")
        tornado(table, summary_result, factors, out / "tornado.png")
    for row in table[table["status"] != "ok"].itertuples():
        print(f"  point {row.Index} failed: {row.error}")
    return 0 if len(ok) == len(table) else 1


__all__ = ["StudyFileError", "add_arguments", "design_from_config", "load_study", "run"]
