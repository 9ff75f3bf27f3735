"""``hydrocomp export-fmu``: export the model built by a factory function as an FMU.

    hydrocomp export-fmu hydrocomp.library.excavator:swing_plant out/swing.fmu --kind cs

The factory (``package.module:attribute``) is called without arguments and must return a
`System` (compiled here) or a compiled `Model`; an attribute that already is one is used as is.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from typing import Any

from ..errors import HydrocompError
from ..validation import (
    DefaultsHelpFormatter,
    import_from_working_folder,
    number_type,
    output_file_problem,
)
from .codegen import FmuExportError
from .export import _identifier, export_fmu


def load_model(target: str) -> Any:
    """The model named by ``package.module:factory`` (a System is compiled)."""
    if ":" not in target:
        raise FmuExportError(
            f"the model must be given as 'package.module:factory', got {target!r}"
        )
    module_name, _, attribute = target.partition(":")
    try:
        module = import_from_working_folder(module_name)
    except ImportError as error:
        raise FmuExportError(f"cannot import {module_name!r}: {error}") from None
    obj: Any = module
    for part in attribute.split("."):
        if not hasattr(obj, part):
            raise FmuExportError(f"module {module_name!r} has no attribute {attribute!r}")
        obj = getattr(obj, part)
    if callable(obj) and not hasattr(obj, "closed_form") and not hasattr(obj, "compile"):
        obj = obj()
    if not hasattr(obj, "closed_form") and hasattr(obj, "compile"):
        obj = obj.compile()
    if not hasattr(obj, "closed_form"):
        raise FmuExportError(f"{target!r} gave {obj!r}, which is neither a System nor a Model")
    return obj


def parse_assignment(text: str) -> tuple[str, float]:
    """``"NAME=VALUE"`` -> (name, value), for command-line options."""
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    try:
        return name.strip(), float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{value!r} in {text!r} is not a number") from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of the command."""
    parser.add_argument("model", help="'package.module:factory' returning a System or Model")
    parser.add_argument("path", nargs="?", default=None, metavar="FMU",
                        help="FMU file (default: <model name>.fmu); or give it with -o")
    parser.add_argument("-o", "--output", help="FMU file (default: <model name>.fmu)")
    parser.add_argument("--fmi-version", default="2.0", choices=["2.0", "3.0"],
                        help="FMI standard of the FMU")
    parser.add_argument("--kind", default="me", choices=["me", "cs", "both"],
                        help="model exchange, co-simulation or both")
    parser.add_argument("--scheme", default="rosenbrock", choices=["rosenbrock", "dopri5"],
                        help="co-simulation integrator (default: rosenbrock, for stiff models)")
    parser.add_argument("--tolerance", type=number_type("--tolerance", positive=True),
                        default=1e-6,
                        help="relative tolerance of the co-simulation integrator")
    parser.add_argument("--max-step", type=number_type("--max-step [s]", non_negative=True),
                        default=0.0,
                        help="largest internal co-simulation step [s], 0: no bound")
    parser.add_argument("--stop-time", type=number_type("--stop-time [s]", positive=True),
                        default=None,
                        help="stop time of the default experiment [s] (default: none, "
                             "the importer chooses)")
    parser.add_argument("--start", type=parse_assignment, action="append", default=[],
                        metavar="NAME=VALUE",
                        help="start value of a state or input, or a parameter value")
    parser.add_argument("--variable", action="append", default=[], metavar="NAME",
                        dest="variables",
                        help="an internal variable to expose for recording, as an FMI local "
                             "('manifold.p'); repeat for more")
    parser.add_argument("--no-compile", action="store_true", help="write a source-only FMU")


def run(args: argparse.Namespace) -> int:
    """Run the command; returns the exit code (2 for a user error, with one line and no
    traceback; no partial file is left behind)."""
    if args.path and args.output and args.path != args.output:
        print(f"error: two FMU files given: {args.path} and -o {args.output}", file=sys.stderr)
        return 2
    requested = args.path or args.output
    problem = output_file_problem(requested) if requested else None
    if problem:
        print(f"error: FMU file {requested}: {problem}", file=sys.stderr)
        return 2
    try:
        model = load_model(args.model)
        output = requested or f"{_identifier(model.name)}.fmu"
        problem = output_file_problem(output)
        if problem:
            raise FmuExportError(f"FMU file {output}: {problem}")
        start = time.perf_counter()
        path = export_fmu(model, output, args.fmi_version, args.kind, scheme=args.scheme,
                          tolerance=args.tolerance, max_step=args.max_step,
                          stop_time=args.stop_time, start_values=dict(args.start),
                          variables=args.variables, compile=not args.no_compile)
    except (HydrocompError, OSError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(f"wrote {path} in {time.perf_counter() - start:.1f} s")
    return 0


def export_fmu_cli(argv: Sequence[str] | None = None) -> int:
    """Parse `argv` (default: sys.argv[1:]) and run the command."""
    parser = argparse.ArgumentParser(prog="hydrocomp export-fmu",
                                     description="Export a hydrocomp model as an FMU.",
                                     formatter_class=DefaultsHelpFormatter)
    add_arguments(parser)
    return run(parser.parse_args(argv))
