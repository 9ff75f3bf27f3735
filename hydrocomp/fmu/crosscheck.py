"""Cross-check a model against its FMU: the same inputs, two simulations, the deviations.

    report = cross_check(model, "out/swing_plant.fmu", inputs={"pump.swash_fraction": 0.8},
                         t_end=2.0, out="out/cross_check")
    report.passed, report.worst, report.signals["hose.p"].max_relative

The model runs through `hydrocomp.simulate` (CVODES/IDAS), the FMU through FMPy's
``simulate_fmu`` (model exchange with CVode, or co-simulation with the FMU's own
integrator), both on the same output grid. Per signal (the states and outputs the two have in
common, or the chosen ones) the report gives

* ``max_abs``: max_t |fmu(t) - model(t)| in the signal's unit;
* ``max_relative``: max_abs / max_t |model(t)| (the deviation relative to the signal's size).

A signal passes when ``max_relative <= rtol`` or ``max_abs <= atol``. `out` receives
``cross_check.json`` and an overlay plot ``cross_check.png``.

Command line (``hydrocomp cross-check``)::

    hydrocomp cross-check hydrocomp.library.excavator:swing_plant out/swing.fmu \\
        --t-end 2 --input pump.swash_fraction=0.8 --rtol 1e-3 --out out/check

exits with status 0 when every signal passes, 1 when a tolerance is exceeded, 2 when the
check cannot run.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..component import TimeTable
from ..errors import HydrocompError
from ..simulate import InputSpec, simulate
from .archive import FMUImportError
from .cli import load_model, parse_assignment
from .codegen import FmuExportError
from .description import UnpackedFMU

__all__ = ["CrossCheckReport", "SignalDeviation", "add_arguments", "cross_check", "run"]


@dataclass
class SignalDeviation:
    """How far the FMU's trajectory of one signal lies from the model's."""

    name: str
    unit: str
    max_abs: float
    max_relative: float
    at_time: float
    passed: bool


@dataclass
class CrossCheckReport:
    """The outcome of `cross_check`."""

    model: str
    fmu: str
    interface: str
    fmi_version: str
    t_end: float
    dt: float
    rtol: float
    atol: float
    signals: dict[str, SignalDeviation] = field(default_factory=dict)
    files: list[str] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return all(s.passed for s in self.signals.values())

    @property
    def worst(self) -> str:
        """The signal with the largest relative deviation."""
        return max(self.signals.values(), key=lambda s: s.max_relative).name

    def to_dict(self) -> dict[str, Any]:
        data = asdict(self)
        data["passed"] = self.passed
        data["worst"] = self.worst if self.signals else None
        return data

    def summary(self) -> str:
        """One line per signal, worst first."""
        lines = [f"cross-check of {self.model!r} against {self.fmu} "
                 f"(FMI {self.fmi_version} {self.interface}, t_end {self.t_end:g} s, "
                 f"rtol {self.rtol:g}, atol {self.atol:g}): "
                 f"{'passed' if self.passed else 'FAILED'}"]
        for s in sorted(self.signals.values(), key=lambda s: -s.max_relative):
            lines.append(f"  {'ok  ' if s.passed else 'FAIL'} {s.name:32s} max abs "
                         f"{s.max_abs:.3e} {s.unit:6s} relative {s.max_relative:.3e} "
                         f"(at t = {s.at_time:g} s)")
        return "\n".join(lines)


def _sides(spec: InputSpec, t: float, first: bool) -> tuple[float, float]:
    """The value of an input just before and at `t` (they differ at a held table's step)."""
    if isinstance(spec, TimeTable):
        after = float(spec(t))
        if spec.interpolation == "hold" and not first:
            index = int(np.searchsorted(spec.times, t, side="left")) - 1
            return float(spec.values[max(index, 0)]), after
        return after, after
    value = float(spec(t))  # type: ignore[operator]
    return value, value


def _input_signal(inputs: Mapping[str, InputSpec], grid: np.ndarray) -> np.ndarray | None:
    """A structured array for FMPy's ``input=``: every time-varying input at the output
    points and at its table points, a held table's steps as two rows at the same time."""
    varying = {n: s for n, s in inputs.items() if isinstance(s, TimeTable) or callable(s)}
    if not varying:
        return None
    times = set(grid.tolist())
    for spec in varying.values():
        if isinstance(spec, TimeTable):
            inside = spec.times[(spec.times > grid[0]) & (spec.times < grid[-1])]
            times.update(inside.tolist())
    rows: list[tuple[float, ...]] = []
    for k, t in enumerate(sorted(times)):
        sides = [_sides(spec, t, k == 0) for spec in varying.values()]
        before = tuple(b for b, _ in sides)
        after = tuple(a for _, a in sides)
        rows.append((t, *before))
        if after != before:
            rows.append((t, *after))
    dtype = [("time", float)] + [(n, float) for n in varying]
    return np.array(rows, dtype=dtype)


def _deviation(name: str, unit: str, t: np.ndarray, model: np.ndarray, fmu: np.ndarray,
               rtol: float, atol: float) -> SignalDeviation:
    error = np.abs(fmu - model)
    k = int(np.argmax(error)) if error.size else 0
    max_abs = float(error[k]) if error.size else 0.0
    scale = float(np.max(np.abs(model))) if model.size else 0.0
    relative = max_abs / scale if scale > 0 else (0.0 if max_abs == 0 else math.inf)
    if not np.all(np.isfinite(fmu)):
        max_abs, relative = math.inf, math.inf
    return SignalDeviation(name, unit, max_abs, relative, float(t[k]) if t.size else 0.0,
                           bool(relative <= rtol or max_abs <= atol))


def cross_check(model: Any, fmu_path: str | os.PathLike[str],
                inputs: Mapping[str, InputSpec] | None = None, t_end: float = 1.0, *,
                dt: float | None = None, parameters: Mapping[str, float] | None = None,
                initial: Mapping[str, float] | None = None,
                names: Sequence[str] | None = None, interface: str = "auto",
                rtol: float = 1e-3, atol: float = 0.0, solver_rtol: float = 1e-8,
                out: str | os.PathLike[str] | None = None) -> CrossCheckReport:
    """Simulate `model` and its FMU on the same inputs and compare them signal by signal.

    Args:
        model: a compiled `Model` or a `System`.
        fmu_path: the FMU exported from it (or claiming to be equivalent).
        inputs: model inputs by name: a constant, a callable of time or a `TimeTable`.
        t_end: final time [s]; `dt`: output step [s] (default t_end/500).
        parameters, initial: parameter values and initial states, applied to both (to the
            FMU as start values).
        names: the signals to compare (default: the model's states and outputs that the
            FMU has too).
        interface: ``"me"``, ``"cs"`` or ``"auto"`` (model exchange when the FMU has it).
        rtol, atol: the pass criterion per signal (see the module docstring).
        solver_rtol: relative tolerance of both simulations.
        out: folder for ``cross_check.json`` and ``cross_check.png``.

    Raises:
        FMUImportError: the FMU cannot be read or lacks the interface or a variable.
    """
    import fmpy

    if not hasattr(model, "closed_form") and hasattr(model, "compile"):
        model = model.compile()
    inputs = dict(inputs or {})
    parameters = dict(parameters or {})
    initial = dict(initial or {})
    dt = dt or t_end / 500
    with UnpackedFMU(fmu_path) as fmu:
        if interface == "auto":
            interface = "me" if fmu.description.modelExchange is not None else "cs"
        if interface not in ("me", "cs"):
            raise ValueError(f"interface must be 'me', 'cs' or 'auto', got {interface!r}")
        fmu.require(interface)
        fmu_names = {v.name for v in fmu.states + fmu.outputs + fmu.inputs}
        if names is None:
            names = [n for n in list(model.state_names) + list(model.output_names)
                     if n in fmu_names]
            if not names:
                raise fmu.error(f"shares no state or output with model {model.name!r}")
        for n in names:
            fmu.signal(n)
        for n in inputs:
            fmu.signal(n, "input")
        reference = simulate(model, t_end, dt=dt, inputs=inputs, parameters=parameters,
                             initial=initial, rtol=solver_rtol, atol=solver_rtol)
        grid = reference.t
        starts = {**parameters, **initial}
        starts.update({n: float(s) for n, s in inputs.items()
                       if not (isinstance(s, TimeTable) or callable(s))})
        for n in starts:
            fmu.signal(n)
        try:
            result = fmpy.simulate_fmu(
                str(fmu.directory), stop_time=t_end, output_interval=dt,
                fmi_type="ModelExchange" if interface == "me" else "CoSimulation",
                solver="CVode", relative_tolerance=solver_rtol, start_values=starts,
                input=_input_signal(inputs, grid), output=list(names))
        except Exception as error:
            raise fmu.error(f"simulation with FMPy failed: {error}") from None
        label, version = fmu.label, fmu.fmi_version
        fmu_inputs = list(fmu.inputs)
        # outputs with the inputs they depend on (None: undeclared, so possibly all)
        outputs = {v.name for v in fmu.outputs}
        feedthrough = {n: fmu.dependencies(n) for n in names if n in outputs}
    times = np.asarray(result["time"], dtype=float)
    keep = np.concatenate([np.diff(times) > 0, [True]])  # last value at event instants
    times = times[keep]
    report = CrossCheckReport(model=model.name, fmu=label, interface=interface,
                              fmi_version=version, t_end=float(t_end), dt=float(dt),
                              rtol=float(rtol), atol=float(atol))
    # Co-simulation records an output at t_k after the step that ended there, computed with
    # the input of that step; the model's output at t_k has the input from t_k on. Where an
    # input jumps at t_k, an output fed through from the inputs differs by the jump on the
    # CS side only: those samples are not compared (ME evaluates both sides at t_k).
    jumps = np.zeros(grid.size, dtype=bool)
    if interface == "cs":
        for k, t in enumerate(grid):
            jumps[k] = any(_sides(spec, float(t), k == 0)[0] != _sides(spec, float(t), k == 0)[1]
                           for spec in inputs.values()
                           if isinstance(spec, TimeTable) or callable(spec))
    input_names = set(inputs) | {v.name for v in fmu_inputs}
    for n in names:
        fmu_values = np.interp(grid, times, np.asarray(result[n], dtype=float)[keep])
        fed = n in feedthrough and (feedthrough[n] is None
                                    or bool(input_names & set(feedthrough[n])))
        compared = ~jumps if fed else np.ones(grid.size, dtype=bool)
        report.signals[n] = _deviation(n, reference.units.get(n, ""), grid[compared],
                                       reference[n][compared], fmu_values[compared], rtol,
                                       atol)
    if out is not None:
        directory = Path(out)
        directory.mkdir(parents=True, exist_ok=True)
        json_path = directory / "cross_check.json"
        report.files = [str(json_path), str(directory / "cross_check.png")]
        json_path.write_text(json.dumps(report.to_dict(), indent=2, default=_json_default))
        _overlay(report, grid, reference, times, result, keep, directory / "cross_check.png")
    return report


def _json_default(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    raise TypeError(f"not JSON serializable: {value!r}")


def _overlay(report: CrossCheckReport, grid: np.ndarray, reference: Any, times: np.ndarray,
             result: Any, keep: np.ndarray, path: Path) -> None:
    """The model's and the FMU's trajectories over each other, worst signals first."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ranked = sorted(report.signals.values(), key=lambda s: -s.max_relative)[:6]
    fig, axes = plt.subplots(len(ranked), 1, sharex=True, figsize=(7, 1.9 * len(ranked)),
                             squeeze=False)
    for ax, s in zip(axes[:, 0], ranked):
        ax.plot(grid, reference[s.name], label="hydrocomp", lw=1.6)
        ax.plot(times, np.asarray(result[s.name], dtype=float)[keep], "--", label="FMU",
                lw=1.2)
        ax.set_ylabel(f"{s.name}\n[{s.unit}]" if s.unit else s.name, fontsize=8)
        ax.set_title(f"max abs {s.max_abs:.2e}, relative {s.max_relative:.2e}"
                     f"{'' if s.passed else ' (exceeds tolerance)'}", fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(f"{report.model} against {report.fmu}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ------------------------------------------------------------------------------------------
# command line


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``hydrocomp cross-check``."""
    parser.add_argument("model", help="'package.module:factory' returning a System or Model")
    parser.add_argument("fmu", help="the FMU to check against the model")
    parser.add_argument("--t-end", type=float, default=1.0, help="final time [s]")
    parser.add_argument("--dt", type=float, default=None,
                        help="output step [s] (default: t_end / 500)")
    parser.add_argument("--input", type=parse_assignment, action="append", default=[],
                        metavar="NAME=VALUE", help="a constant input (repeatable)")
    parser.add_argument("--parameter", type=parse_assignment, action="append", default=[],
                        metavar="NAME=VALUE", help="a parameter value, for both (repeatable)")
    parser.add_argument("--initial", type=parse_assignment, action="append", default=[],
                        metavar="NAME=VALUE", help="an initial state, for both (repeatable)")
    parser.add_argument("--signal", action="append", default=None, metavar="NAME",
                        help="a signal to compare (default: common states and outputs)")
    parser.add_argument("--interface", default="auto", choices=["auto", "me", "cs"],
                        help="the FMU interface to run: model exchange, co-simulation or, "
                             "auto, model exchange when the FMU has it")
    parser.add_argument("--rtol", type=float, default=1e-3,
                        help="largest relative deviation per signal (default 1e-3)")
    parser.add_argument("--atol", type=float, default=0.0,
                        help="absolute deviation that passes anyway (default 0)")
    parser.add_argument("--out", default=None,
                        help="folder for the JSON report and the plot (default: none written)")


def run(args: argparse.Namespace) -> int:
    """Run the check; 0 when it passes, 1 when a tolerance is exceeded, 2 on errors."""
    try:
        model = load_model(args.model)
        report = cross_check(model, args.fmu, dict(args.input), args.t_end, dt=args.dt,
                             parameters=dict(args.parameter), initial=dict(args.initial),
                             names=args.signal, interface=args.interface, rtol=args.rtol,
                             atol=args.atol, out=args.out)
    except (FmuExportError, FMUImportError, HydrocompError, KeyError, ValueError) as error:
        text = error.args[0] if isinstance(error, KeyError) and error.args else error
        print(f"error: {text}", file=sys.stderr)
        return 2
    print(report.summary())
    if report.files:
        print("wrote " + ", ".join(report.files))
    return 0 if report.passed else 1


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m hydrocomp.fmu.crosscheck``: parse `argv` and run."""
    parser = argparse.ArgumentParser(prog="hydrocomp cross-check",
                                     description="Compare a hydrocomp model with its FMU.")
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
