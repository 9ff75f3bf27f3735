"""Command-line interface: ``hydrocomp <command> [options]``.

Each command lives with the feature it runs; this module only wires them. A command whose
feature is not installed (for instance `robust` without python-control) says what to install.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings
from collections.abc import Sequence

from .errors import HydrocompError
from .monitors import PhysicalRangeWarning
from .validation import DefaultsHelpFormatter, output_folder_problem

# command name -> (module, help); the module provides add_arguments(parser) and run(args).
COMMANDS: dict[str, tuple[str, str]] = {
    "demo": ("hydrocomp.library.demo", "run the swing-drive study: four work-cycle cases, "
             "Table 10 and 11 beside the thesis"),
    "swing": ("hydrocomp.library.swing_study", "simulate one swing work-cycle case"),
    "displacement-table": ("hydrocomp.library.displacement_study", "optimal motor displacement on "
                           "the thesis's Table 3 grid"),
    "describe": ("hydrocomp.components.catalog", "what a component declares: ports, "
                 "parameters (default, unit, range), inputs, outputs, variables; --list"),
    "optimal-cycle": ("hydrocomp.library.optimal_cycle", "least input energy over the work "
                      "cycle by optimal control of the circuit (the efficiency upper bound)"),
    "export-fmu": ("hydrocomp.fmu.cli", "export a model as an FMU"),
    "cross-check": ("hydrocomp.fmu.crosscheck", "compare a model with its FMU, signal by "
                    "signal; non-zero exit when a tolerance is exceeded"),
    "sweep": ("hydrocomp.studies.cli", "run a design study (parameter sweep, Monte Carlo) "
              "from a TOML file, serially, on a process pool or on Dask"),
    "reconcile": ("hydrocomp.library.reconciliation", "the reconstruction's unknowns as "
                  "factors: Sobol indices of Tables 10-11 and a calibration against them"),
    "closed-circuit": ("hydrocomp.library.closed_circuit_study", "the swing in open, closed "
                       "and accumulator circuits driven by a diesel engine: energy and fuel"),
    "robust": ("hydrocomp.library.robust_study", "robust control: uncertainty weights, H-infinity "
               "synthesis, mu analysis, the robust controller in the work cycle"),
}


#: Third-party packages of the extras; a command that needs a missing one is not offered.
OPTIONAL_DEPENDENCIES = {"control", "slycot"}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hydrocomp",
        description="Model, simulate, optimize and export hydrostatic transmissions.")
    sub = parser.add_subparsers(dest="command", metavar="command")
    for name, (module_name, help_text) in COMMANDS.items():
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            # Only an optional dependency may be missing; a broken module is an error.
            missing = exc.name or ""
            own_module = module_name == missing or module_name.startswith(missing + ".")
            if missing not in OPTIONAL_DEPENDENCIES and not own_module:
                raise
            continue
        cmd = sub.add_parser(name, help=help_text, description=help_text,
                             formatter_class=DefaultsHelpFormatter)
        module.add_arguments(cmd)
        cmd.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run a command; exit status 2, one line and no traceback for a user error (a bad
    option, an output folder that cannot be written, an invalid model or argument)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    out = getattr(args, "out", None)
    problem = output_folder_problem(out) if out is not None else None
    if problem:
        parser.error(f"{args.command} --out {out}: {problem}")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        try:
            code = int(args._run(args) or 0)
        except (HydrocompError, OSError) as error:
            print(f"hydrocomp {args.command}: error: {error}", file=sys.stderr)
            code = 2
    _print_warnings(caught)
    return code


def _print_warnings(caught: list[warnings.WarningMessage]) -> None:
    """Physical-range warnings of the simulations as one line each, after the output; any
    other warning as Python shows it."""
    seen = set()
    for item in caught:
        if issubclass(item.category, PhysicalRangeWarning):
            text = str(item.message)
            if text not in seen:
                seen.add(text)
                print(f"warning: {text}", file=sys.stderr)
        else:
            warnings.showwarning(item.message, item.category, item.filename, item.lineno)


if __name__ == "__main__":
    sys.exit(main())
