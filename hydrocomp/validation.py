"""Argument checks of `simulate` and `linearize`: one clear line per bad argument.

Each check names the argument and the value (and the unit where one applies), so that a
wrong number typed by a user is refused before anything is integrated. Values with a unit
(``"350 bar"``, a pint Quantity) are converted to the declared SI unit here.
"""

from __future__ import annotations

import argparse
import math
import numbers
import tempfile
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .component import TimeTable
from .errors import ArgumentError, UnitError
from .units import compatible, to_si, unit_text

if TYPE_CHECKING:
    from .model import Model

__all__ = ["InputRangeWarning", "check_linearize_arguments", "check_simulate_arguments",
           "import_from_working_folder", "number_type", "output_file_problem",
           "output_folder_problem", "plain_number", "real_number"]

SOLVERS = ("auto", "rosenbrock", "cvodes", "idas")
INPUT_RANGE_OPTIONS = ("error", "clip")


class InputRangeWarning(UserWarning):
    """A callable input left its valid range and was clipped (``input_range="clip"``)."""


def real_number(value: Any, argument: str, *, positive: bool = False,
                non_negative: bool = False, finite: bool = True, unit: str = "") -> float:
    """`value` as a float, or `ArgumentError` naming `argument`: booleans, strings that are
    not quantities, NaN and (unless `finite` is False) infinities are refused."""
    where = f"{argument} [{unit}]" if unit else argument
    if isinstance(value, bool) or value is None:
        raise ArgumentError(f"{where} must be a number, got {value!r}")
    try:
        number = float(to_si(value, unit, where) if unit else value)
    except UnitError as exc:
        raise ArgumentError(str(exc)) from None
    except (TypeError, ValueError):
        raise ArgumentError(f"{where} must be a number, got {value!r}") from None
    if math.isnan(number) or (finite and math.isinf(number)):
        raise ArgumentError(f"{where} must be finite, got {value!r}")
    if positive and not number > 0:
        raise ArgumentError(f"{where} must be > 0, got {value!r}")
    if non_negative and not number >= 0:
        raise ArgumentError(f"{where} must be >= 0, got {value!r}")
    return number


def plain_number(value: Any, argument: str, **conditions: bool) -> float:
    """`real_number` for an argument that is used as given (a time, a tolerance): a string
    or a quantity is refused, even one that reads as a number ("10", "10 s")."""
    if isinstance(value, (str, bytes)) or hasattr(value, "magnitude"):
        raise ArgumentError(f"{argument} must be a number, got {type(value).__name__} "
                            f"{value!r}; give it as a bare number (in SI units)")
    return real_number(value, argument, **conditions)


def number_type(argument: str, *, integer: bool = False,
                **conditions: bool) -> Callable[[str], float]:
    """An argparse type for the option `argument`: a finite number meeting `conditions`
    (see `real_number`; `integer` for a whole number), or a one-line usage error naming the
    option and the value."""
    import argparse

    def convert(text: str) -> float:
        try:
            value = real_number(text, argument, **conditions)
        except ArgumentError as error:
            raise argparse.ArgumentTypeError(str(error)) from None
        if integer:
            if value != int(value):
                raise argparse.ArgumentTypeError(f"{argument} must be a whole number, got "
                                                 f"{text!r}")
            return int(value)
        return value

    convert.__name__ = argument
    return convert


def _range_text(low: float, high: float) -> str:
    return f"[{low:g}, {high:g}]"


def _check_range(name: str, values: np.ndarray, info: Any, what: str) -> None:
    low, high = info.min, info.max
    bad = ~((values >= low) & (values <= high))
    if np.any(bad):
        value = float(np.asarray(values)[bad][0])
        raise ArgumentError(
            f"input {name!r} = {value:g} {unit_text(info.unit)} {what} is outside its valid "
            f"range {_range_text(low, high)} ({info.description or 'no description'})")


def _checked_callable(name: str, func: Callable[[float], Any], info: Any,
                      mode: str) -> Callable[[float], float]:
    low, high = info.min, info.max
    warned: list[bool] = []

    def checked(t: float) -> float:
        value = real_number(func(t), f"input {name!r} at t = {t:g} s", finite=True)
        if low <= value <= high:
            return value
        if mode == "error":
            raise ArgumentError(
                f"input {name!r} = {value:g} {unit_text(info.unit)} at t = {t:g} s is outside "
                f"its valid range {_range_text(low, high)}; pass input_range='clip' to clip "
                f"it with a warning")
        if not warned:
            warned.append(True)
            warnings.warn(f"input {name!r} = {value:g} {unit_text(info.unit)} at t = {t:g} s "
                          f"is outside its valid range {_range_text(low, high)}; clipped",
                          InputRangeWarning, stacklevel=2)
        return min(max(value, low), high)

    return checked


def _check_input(model: Model, name: str, spec: Any, mode: str) -> Any:
    info = model.info(name)
    if isinstance(spec, TimeTable):
        if spec.unit and not compatible(spec.unit, info.unit):
            raise ArgumentError(
                f"input {name!r} {unit_text(info.unit)}: the time table's values are in "
                f"[{spec.unit}], a different dimension")
        _check_range(name, spec.values, info, "in its time table")
        return spec
    if callable(spec) and not isinstance(spec, (str, numbers.Number)):
        if math.isinf(info.min) and math.isinf(info.max):
            return spec
        return _checked_callable(name, spec, info, mode)
    value = real_number(spec, f"input {name!r}", unit=info.unit)
    _check_range(name, np.array([value]), info, "")
    return value


def _check_inputs(model: Model, inputs: Any, mode: str) -> dict[str, Any]:
    if inputs is None:
        return {}
    if not isinstance(inputs, Mapping):
        raise ArgumentError(f"inputs must be a mapping of input name to value, got {inputs!r}")
    unknown = [k for k in inputs if k not in model.input_names]
    if unknown:
        raise KeyError(f"model {model.name!r} has no input(s) {unknown}; its inputs are "
                       f"{model.input_names}")
    return {name: _check_input(model, name, spec, mode) for name, spec in inputs.items()}


def _check_initial(model: Model, initial: Any) -> dict[str, float]:
    if initial is None:
        return {}
    if not isinstance(initial, Mapping):
        raise ArgumentError(f"initial must be a mapping of variable name to value, got "
                            f"{initial!r}")
    checked = {}
    for name, value in initial.items():
        if name not in model.observable_names:
            raise ArgumentError(f"initial: {_unknown_name(model, name)}")
        unit = model.info(name).unit
        checked[name] = real_number(value, f"initial value of {name!r}", unit=unit)
    return checked


def _unknown_name(model: Model, name: Any) -> str:
    """``"'hose.pp' is no variable of 'drive'; did you mean 'hose.p'?"``"""
    import difflib

    # The names a start value or an operating point can be given for.
    names = list(model.state_names) + list(model.algebraic_names) + list(model.input_names)
    close = difflib.get_close_matches(str(name), names, n=3) if isinstance(name, str) else []
    hint = (f"; did you mean {', '.join(map(repr, close))}?" if close
            else f"; its states are {model.state_names}")
    return f"{name!r} is no variable of {model.name!r}{hint}"


def _check_mapping(value: Any, argument: str) -> None:
    if value is not None and not isinstance(value, Mapping):
        raise ArgumentError(f"{argument} must be a mapping of name to value, got {value!r}")


def check_simulate_arguments(model: Model, *, t_end: Any, t: Any, dt: Any, t_start: Any,
                             inputs: Any, parameters: Any, initial: Any, rtol: Any, atol: Any,
                             solver: Any, max_step: Any, input_range: Any = "error"
                             ) -> tuple[dict[str, Any], dict[str, float]]:
    """Check every argument of `simulate`; return the inputs and initial values in SI units
    (a callable input with a range comes back wrapped in a range check)."""
    t_start = plain_number(t_start, "t_start [s]")
    if t is not None:
        try:
            grid = np.asarray(t, dtype=float).ravel()
        except (TypeError, ValueError):
            raise ArgumentError(f"the time grid t must be numbers [s], got {t!r}") from None
        if not np.all(np.isfinite(grid)):
            raise ArgumentError("the time grid t [s] must be finite")
    else:
        if t_end is None:
            raise ArgumentError("give t_end [s] (or the time grid t)")
        t_end = plain_number(t_end, "t_end [s]")
        if not t_end > t_start:
            raise ArgumentError(f"t_end [s] must be after t_start = {t_start:g} s, got "
                                f"{t_end:g}")
        if dt is not None:
            dt = plain_number(dt, "dt [s]", positive=True)
            if dt > t_end - t_start:
                raise ArgumentError(f"dt [s] = {dt:g} is longer than the simulated interval "
                                    f"{t_end - t_start:g} s")
    plain_number(rtol, "rtol", positive=True)
    plain_number(atol, "atol", non_negative=True)
    if max_step is not None:
        plain_number(max_step, "max_step [s]", positive=True)
    if solver not in SOLVERS:
        raise ArgumentError(f"solver must be one of {', '.join(map(repr, SOLVERS))}, got "
                            f"{solver!r}")
    if input_range not in INPUT_RANGE_OPTIONS:
        raise ArgumentError(f"input_range must be 'error' or 'clip', got {input_range!r}")
    _check_mapping(parameters, "parameters")
    return _check_inputs(model, inputs, input_range), _check_initial(model, initial)


def check_linearize_arguments(model: Model, operating_point: Any, parameters: Any,
                              t: Any) -> dict[str, float]:
    """Check the arguments of `linearize`; return the operating point in SI units, with
    its inputs inside their ranges."""
    plain_number(t, "t [s]")
    _check_mapping(parameters, "parameters")
    point = _check_initial(model, operating_point)
    for name, value in point.items():
        if name in model.input_names:
            _check_range(name, np.array([value]), model.info(name), "in the operating point")
    return point


# ----------------------------------------------------------------------- files and folders
def import_from_working_folder(module_name: str) -> Any:
    """Import `module_name` as ``python -m`` would: a module in the current folder is found
    without PYTHONPATH (the ``hydrocomp`` script puts its own folder first on sys.path, not
    the user's)."""
    import importlib
    import os
    import sys

    here = os.getcwd()
    added = here not in sys.path and "" not in sys.path
    if added:
        sys.path.insert(0, here)
    try:
        return importlib.import_module(module_name)
    finally:
        if added and here in sys.path:
            sys.path.remove(here)


def _nearest_existing(path: Path) -> Path:
    for candidate in [path, *path.parents]:
        if candidate.exists():
            return candidate
    return Path.cwd()


def _writable_folder_problem(folder: Path) -> str | None:
    if not folder.is_dir():
        return f"{folder} is a file, not a folder"
    try:  # os.access says yes to root everywhere; trying is the only reliable test
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        return f"cannot write in {folder} ({exc.strerror or exc})"
    return None


def output_folder_problem(path: str | Path) -> str | None:
    """Why files cannot be written into the folder `path` (created if missing), or None."""
    path = Path(path)
    if path.exists():
        return _writable_folder_problem(path)
    return _writable_folder_problem(_nearest_existing(path))


def output_file_problem(path: str | Path) -> str | None:
    """Why the file `path` cannot be written (its folder is created if missing), or None."""
    path = Path(path)
    if path.is_dir():
        return f"{path} is a folder; give a file name inside it"
    return _writable_folder_problem(_nearest_existing(path.parent))


class DefaultsHelpFormatter(argparse.HelpFormatter):
    """``--help`` with each option's default after its help text, ``(default: 0.1)``:
    "off" for a flag, "none" for an option without a value or a repeatable one given no
    times. A help text that already says its default (``(default: ...)``) is left as is."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if (not action.option_strings or action.default is argparse.SUPPRESS
                or "(default" in text or "%(default)" in text):
            return text
        default = action.default
        if action.nargs == 0 and default is False:
            shown = "off"
        elif default is None or (isinstance(default, list) and not default):
            shown = "none"
        else:
            shown = str(default).replace("%", "%%")
        return f"{text} (default: {shown})" if text else f"(default: {shown})"
