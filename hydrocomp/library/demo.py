"""``hydrocomp demo``: the swing-drive study end to end, with the thesis's figures beside
ours, and ``index.md`` saying what each file shows and how to read it."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from ..studies.progress import progress_settings
from . import loss_limit
from .swing_study import (
    THESIS_FIGURES,
    THESIS_TABLE10_OUTPUT_DIFFERENCE,
    THESIS_TABLE10_SAVING,
    THESIS_TABLE11,
    format_table,
    run_all,
)

CASES = (("velocity", "fixed"), ("velocity", "variable"), ("position", "fixed"),
         ("position", "variable"))

#: How a per-case figure reads, by control mode.
CASE_TRACKING = {
    "velocity": "motor speed against the desired speed [rpm]",
    "position": "swing angle against the point-to-point target [rad]",
}


def _percent(value: float) -> str:
    return f"{100 * value:.2f} %"


def index_text(report: dict[str, Any]) -> str:
    """``index.md`` of a demo folder: Tables 11 and 10 beside the thesis's, then each figure
    with a caption (what it shows, how to read it, the figures it is compared with)."""
    settings = report["settings"]
    default = settings["default"]["cases"]
    drag = "raw_zero_swash" in settings
    lines = [
        "# The swing-drive study: the four work-cycle cases",
        "",
        "`hydrocomp demo` simulated the excavator swing drive of D. Coombs's thesis (2012)",
        "over its 160 s work cycle, under velocity and position control (a PID on motor speed",
        "or on swing angle), with the fixed and the variable motor. Each case's folder holds",
        "`summary.json` (energies, efficiency, tracking and pressure figures),",
        "`trajectories.csv` (SI units, named in each header) and its plot. The efficiencies",
        "are E_out / E_in over the cycle (motor shaft energy over pump shaft energy, thesis",
        "eq 2.21), in percent everywhere.",
        "",
        "## Cumulative efficiency over the work cycle (Table 11)",
        "",
    ]
    header = "| case | ours |" + (" zero-swash drag faded |" if drag else "")
    lines += [header + " thesis | RMS tracking error | peak line pressure |",
              "|---|---|" + ("---|" if drag else "") + "---|---|---|"]
    faded_cases = settings["raw_zero_swash"]["cases"] if drag else {}
    for control, motor in CASES:
        case = default[f"{control}_{motor}"]
        faded = (f" {_percent(faded_cases[f'{control}_{motor}']['cumulative_efficiency'])} |"
                 if drag else "")
        lines.append(
            f"| {control} PID, {motor} motor | {_percent(case['cumulative_efficiency'])} |"
            f"{faded} {THESIS_TABLE11[(control, motor)]:.2f} % |"
            f" {case['rms_error']:.1f} {case['tracking_unit']} |"
            f" {case['peak_pressure_Pa'] / 1e6:.1f} MPa |")
    variants = settings["default"].get("variants", {})
    faded_variants = settings["raw_zero_swash"].get("variants", {}) if drag else {}
    for key, case in variants.items():
        motor, task = case["motor"], case["position_task"].replace("_", " ")
        faded = (f" {_percent(faded_variants[key]['cumulative_efficiency'])} |"
                 if drag else "")
        lines.append(
            f"| position PID, {motor} motor, {task} | {_percent(case['cumulative_efficiency'])} |"
            f"{faded} {THESIS_TABLE11[('position', motor)]:.2f} % |"
            f" {case['rms_error']:.1f} {case['tracking_unit']} |"
            f" {case['peak_pressure_Pa'] / 1e6:.1f} MPa |")
    saving = settings["default"]["velocity_input_energy_saving_J"]
    output = settings["default"]["velocity_output_energy_difference_J"]
    lines += [
        "",
        "\"Zero-swash drag faded\" is the same study with the pump's drag at zero swash faded",
        "out (`RAW_ZERO_SWASH`), as the thesis's raw loss law has it. The position cases run",
        "the point-to-point task (`hydrocomp/library/data/cat320d_position_task.csv`: dwells at",
        "the dig site, the dump site a quarter turn on and the dig site a full turn on, slow",
        "moves between them, the last location reached at 80 s); the \"moving target\" rows",
        "run the position cases on the integral of the velocity cycle through the gear",
        "instead (`SwingCase(position_task=\"moving_target\")`).",
        "",
        "## The variable motor against the fixed one, velocity control (Table 10)",
        "",
        "| | ours | thesis |",
        "|---|---|---|",
        f"| input energy saved by the variable motor | {saving / 1e3:.1f} kJ |"
        f" {THESIS_TABLE10_SAVING / 1e3:.1f} kJ |",
        f"| output energy, fixed minus variable | {output / 1e3:.1f} kJ |"
        f" {THESIS_TABLE10_OUTPUT_DIFFERENCE / 1e3:.1f} kJ (sign not given) |",
        "",
        "A negative saving means the variable motor took more input energy than the fixed one.",
        "",
    ]
    sweep = report.get("loss_limit")
    if sweep:
        cross = sweep["crossing"]
        where = (f"changes sign at loss_limit = {cross:.3f}" if cross is not None
                 else "keeps its sign over the sweep")
        lines += [
            "### Table 10 across the loss law's limit",
            "",
            "![Table 10 against loss_limit](loss_limit_sweep.png)",
            "",
            "The saving above, simulated again with the loss law's regularization limit",
            "(`Regularization.loss_limit`, default 0.5, the edge of the range the thesis's",
            "laws were fitted to) from 0.3 to 0.95: the whole cycle (circles), its slow",
            "phases alone (squares), the thesis's Table 10 (dotted) and the default",
            f"(dash-dotted). The saving {where}; beyond the limit the laws are the",
            "library's continuation, not the thesis's (`loss_limit_sweep.md` has the table).",
            "",
        ]
    lines += [
        "## Figures",
        "",
    ]
    for control in ("velocity", "position"):
        fixed, variable = default[f"{control}_fixed"], default[f"{control}_variable"]
        lines += [
            f"### {control.capitalize()} control: fixed against variable motor",
            "",
            f"![{control} control, fixed against variable motor]"
            f"({control}_fixed_vs_variable.png)",
            "",
            f"Both motors under {control} control on the same axes, over the whole cycle, in "
            f"the layout of the thesis's {THESIS_FIGURES[control]}. From the top: the "
            f"{CASE_TRACKING[control]} (dashed: the target), the pump's swash angle [deg] "
            "(17 deg is full displacement), the line pressure [MPa] (the relief valve "
            "opens at 35 MPa), the motor's swash angle [deg] (the fixed motor stays at "
            "17 deg), and the cumulative efficiency E_out / E_in [%], which settles as the "
            f"cycle goes on: it ends at {_percent(fixed['cumulative_efficiency'])} with the "
            f"fixed motor and {_percent(variable['cumulative_efficiency'])} with the "
            f"variable one (thesis: {THESIS_TABLE11[(control, 'fixed')]:.2f} and "
            f"{THESIS_TABLE11[(control, 'variable')]:.2f} %).",
            "",
        ]
    for control, motor in CASES:
        case = default[f"{control}_{motor}"]
        lines += [
            f"### {control.capitalize()} control, {motor} motor",
            "",
            f"![{control} control, {motor} motor]({control}_{motor}/{control}_{motor}.png)",
            "",
            f"One case alone. From the top: the {CASE_TRACKING[control]}, the line "
            "pressure [MPa], the pump's and the motor's swash angles [deg], and the "
            "cumulative efficiency [%]. The RMS tracking error over the cycle is "
            f"{case['rms_error']:.1f} {case['tracking_unit']}, the highest line pressure "
            f"{case['peak_pressure_Pa'] / 1e6:.1f} MPa, and the pump sat at a limit (zero or "
            f"full swash) for {100 * case['pump_saturated_fraction']:.0f} % of the cycle, "
            "where no controller could track. The trajectories are in "
            f"`{control}_{motor}/trajectories.csv`.",
            "",
        ]
    lines += [
        "What reproduces the thesis, what does not, and the reconstructions made where it is",
        "ambiguous are in the documentation's thesis study (docs/explanation/thesis_study.md).",
        "",
    ]
    return "\n".join(lines)


def write_index(report: dict[str, Any], out_dir: Path) -> Path:
    """Write `index_text` of `report` as ``out_dir/index.md``; returns its path."""
    path = Path(out_dir) / "index.md"
    path.write_text(index_text(report))
    return path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=Path("out/demo"),
                        help="folder for the summaries, trajectories, plots and index.md "
                             "(default: out/demo)")
    parser.add_argument("--quiet", action="store_true", help="no progress output")


def run(args: argparse.Namespace) -> int:
    wall = time.perf_counter()
    with progress_settings(quiet=args.quiet):
        report = run_all(args.out)
        report["loss_limit"] = loss_limit.sweep(args.out)
    index = write_index(report, args.out)
    print(format_table(report))
    runs = [c for r in report["settings"].values()
            for c in [*r["cases"].values(), *r.get("variants", {}).values()]]
    print(f"\n{len(runs)} runs in {time.perf_counter() - wall:.1f} s; files in "
          f"{args.out.resolve()}; what each shows: {index.resolve()}")
    return 0 if all(c["completed"] for c in runs) else 1
