"""The thesis's chapter 5 study: four work-cycle cases (velocity/position control x
fixed/variable motor), their energy accounts and Tables 10-11 beside the thesis's figures.

CLI: ``hydrocomp swing --control velocity --motor variable --out DIR`` runs one case
(``--position-task moving_target`` puts a position case on the moving target instead of the
point-to-point task); ``hydrocomp demo`` runs all four and the moving-target variant.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from ..component import Component
from ..components.efficiency import DEFAULT_REGULARIZATION, RAW_ZERO_SWASH
from ..errors import SimulationError
from ..simulate import SimulationResult, simulate
from ..studies.progress import Progress
from .excavator import (
    ENERGY_TERMS,
    POSITION_TASKS,
    SwingCase,
    SwingParameters,
    case_cycle,
    initial_conditions,
    study_gains,
    swing_circuit,
)

#: Thesis Table 11, cumulative efficiency over the work cycle [%].
THESIS_TABLE11 = {("position", "fixed"): 74.08, ("position", "variable"): 71.65,
                  ("velocity", "fixed"): 49.53, ("velocity", "variable"): 50.83}
#: Thesis Table 10: input energy saved by the variable motor under velocity control [J].
THESIS_TABLE10_SAVING = 360_600.0
#: Thesis Table 10: difference in energy output by the system [J].
THESIS_TABLE10_OUTPUT_DIFFERENCE = 71_200.0

OUTPUT_STEP = 0.02  # s


def run_case(case: SwingCase, out_dir: Path | None = None, rtol: float = 1e-7,
             atol: float = 1e-7, controller: Component | None = None
             ) -> tuple[dict[str, Any], SimulationResult]:
    """Simulate one case over the whole cycle; return its summary and trajectories, and write
    ``summary.json``, ``trajectories.csv`` and plots when `out_dir` is given. `controller`
    replaces the PID (see `swing_circuit`)."""
    wall = time.perf_counter()
    model = swing_circuit(case, controller=controller).compile()
    compile_time = time.perf_counter() - wall
    duration = case_cycle(case).duration
    try:
        res = simulate(model, duration, dt=OUTPUT_STEP, initial=initial_conditions(case.params),
                       rtol=rtol, atol=atol)
        completed = True
    except SimulationError as err:
        res, completed = err.result, False
    sim_time = time.perf_counter() - wall - compile_time
    summary = summarize(case, res)
    summary.update({"completed": completed, "compile_time_s": compile_time,
                    "simulation_wall_time_s": sim_time,
                    "integrator_steps": int(res.stats.get("nsteps", 0))})
    if controller is None:
        summary["gains"] = asdict(case.gains or study_gains(case.control, case.motor))
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
        res.to_csv(out_dir / "trajectories.csv", [n for n in _csv_columns(case) if n in res])
        plot_case(case, res, out_dir)
    return summary, res


def _csv_columns(case: SwingCase) -> list[str]:
    cols = ["desired.y", "motor_speed.w", "swing_angle.angle", "hose.p", "pump.swash_fraction",
            "motor.swash_angle", "load.flange.tau", "cumulative_efficiency", "kinetic_energy"]
    return cols + [f"energy.{k}" for k in ENERGY_TERMS]


def summarize(case: SwingCase, res: SimulationResult) -> dict[str, Any]:
    """Energies, efficiency, tracking and pressure figures of a simulated case."""
    energies = {k: res.final(f"energy.{k}") for k in ENERGY_TERMS}
    losses = sum(v for k, v in energies.items() if k.endswith("_loss"))
    stored = energies["hose_stored"] + res.final("kinetic_energy") - res["kinetic_energy"][0]
    e_in, e_out = energies["pump_shaft"], energies["motor_shaft"]
    if case.control == "velocity":
        measured, unit_factor, unit = res["motor_speed.w"], 30 / math.pi, "rpm"
    else:
        # rad of swing angle, the unit of the thesis's Fig 36.
        measured, unit_factor, unit = res["swing_angle.angle"], 1.0, "rad"
    error = (res["desired.y"] - measured) * unit_factor
    swash = res["pump.swash_fraction"]
    # Tracking is judged where the pump is not at a limit (it cannot act there).
    unsaturated = (swash > 1e-3) & (swash < 1 - 1e-3)
    at_relief = res["hose.p"] > 0.99 * res.parameters["relief.cracking_pressure"]
    dt = np.diff(res.t, prepend=res.t[0])
    extra: dict[str, Any] = {}
    if case.control == "position":
        task = case.position_task
        extra["position_task"] = ("cycle" if case.cycle is not None
                                  else task if isinstance(task, str) else "custom")
        extra["final_location_reached_s"] = final_location_reached(res)
    return extra | {
        "control": case.control, "motor": case.motor, "duration_s": float(res.t[-1]),
        "E_in_J": e_in, "E_out_J": e_out, "E_load_J": energies["load"],
        "losses_J": {k: v for k, v in energies.items() if k.endswith("_loss")},
        "stored_J": stored,
        # E_in = work on the load + losses + change of stored energy (kinetic, compression).
        "energy_balance_residual_J": e_in - energies["load"] - losses - stored,
        "cumulative_efficiency": e_out / e_in if e_in > 0 else float("nan"),
        "tracking_unit": unit,
        "rms_error": float(np.sqrt(np.mean(error**2))),
        "rms_error_unsaturated": float(np.sqrt(np.mean(error[unsaturated] ** 2)))
        if np.any(unsaturated) else float("nan"),
        "max_abs_error": float(np.max(np.abs(error))),
        "final_error": float(error[-1]),
        "peak_pressure_Pa": float(np.max(res["hose.p"])),
        "time_at_relief_s": float(np.sum(dt[at_relief])),
        "pump_saturated_fraction": float(1.0 - np.mean(unsaturated)),
    }


#: Fraction of the travel from the start to the last desired angle within which a position
#: drive counts as at the final location (the library's choice; the thesis gives none).
ARRIVAL_TOLERANCE = 0.05


def final_location_reached(res: SimulationResult) -> float:
    """First time [s] the swing angle comes within `ARRIVAL_TOLERANCE` of the travel to the
    last desired angle (the drives "achieve the desired position in approximately 80
    seconds" (sec 5.5)); NaN if it never does."""
    final, start = res["desired.y"][-1], res["desired.y"][0]
    near = np.abs(res["swing_angle.angle"] - final) <= ARRIVAL_TOLERANCE * abs(final - start)
    return float(res.t[np.argmax(near)]) if np.any(near) else float("nan")


def plot_case(case: SwingCase, res: SimulationResult, out_dir: Path) -> None:
    """Figs 36-43 style: tracking, pressure, swash angles, cumulative efficiency."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, sharex=True, figsize=(8, 9))
    if case.control == "velocity":
        k = 30 / math.pi
        axes[0].plot(res.t, res["desired.y"] * k, "--", label="desired")
        axes[0].plot(res.t, res["motor_speed.w"] * k, label="motor")
        axes[0].set_ylabel("motor speed [rpm]")
    else:
        axes[0].plot(res.t, res["desired.y"], "--", label="desired")
        axes[0].plot(res.t, res["swing_angle.angle"], label="swing angle")
        axes[0].set_ylabel("excavator position [rad]")
    axes[0].legend(loc="best")
    axes[1].plot(res.t, res["hose.p"] / 1e6)
    axes[1].set_ylabel("hose pressure [MPa]")
    axes[2].plot(res.t, res["pump.swash_fraction"] * 17.0, label="pump")
    axes[2].plot(res.t, np.degrees(res["motor.swash_angle"]), label="motor")
    axes[2].set_ylabel("swash angle [deg]")
    axes[2].legend(loc="best")
    axes[3].plot(res.t, res["cumulative_efficiency"] * 100)
    axes[3].set_ylabel("cumulative efficiency [%]")
    axes[3].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"Work cycle, {case.control} control, {case.motor} motor: tracking, line "
                 "pressure,\nswash angles and cumulative efficiency")
    fig.tight_layout()
    fig.savefig(out_dir / f"{case.control}_{case.motor}.png", dpi=110)
    plt.close(fig)


#: Thesis figure numbers of the comparison plots, by control mode.
THESIS_FIGURES = {"position": "Figs 33, 36-39", "velocity": "Figs 32, 40-43"}


def plot_comparison(control: str, results: dict[str, SimulationResult], out_dir: Path) -> None:
    """The thesis's layout: fixed and variable motor on the same axes, one figure per control
    mode (tracking, pump swash, pressure, motor swash, cumulative efficiency)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(5, 1, sharex=True, figsize=(8, 11))
    first = next(iter(results.values()))
    if control == "velocity":
        axes[0].plot(first.t, first["desired.y"] * 30 / math.pi, "k--", label="desired")
        axes[0].set_ylabel("motor speed [rpm]")
    else:
        axes[0].plot(first.t, first["desired.y"], "k--", label="desired")
        axes[0].set_ylabel("excavator position [rad]")
    for motor, res in results.items():
        label = f"{motor} PID"
        tracked = (res["motor_speed.w"] * 30 / math.pi if control == "velocity"
                   else res["swing_angle.angle"])
        axes[0].plot(res.t, tracked, label=label)
        axes[1].plot(res.t, res["pump.swash_fraction"] * 17.0, label=label)
        axes[2].plot(res.t, res["hose.p"] / 1e6, label=label)
        axes[3].plot(res.t, np.degrees(res["motor.swash_angle"]), label=label)
        axes[4].plot(res.t, res["cumulative_efficiency"] * 100, label=label)
    for ax, ylabel in zip(axes[1:], ("pump swash [deg]", "pressure [MPa]",
                                     "motor swash [deg]", "cumulative\nefficiency [%]")):
        ax.set_ylabel(ylabel)
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    # The thesis's figure numbers are in the demo's index.md, beside the caption.
    fig.suptitle(f"Work cycle, {control} control: the fixed against the variable motor")
    fig.tight_layout()
    fig.savefig(out_dir / f"{control}_fixed_vs_variable.png", dpi=110)
    plt.close(fig)


#: The two zero-swash drag settings the study reports (see `Regularization.drag_cutoff`).
DRAG_SETTINGS = {"default": DEFAULT_REGULARIZATION, "raw_zero_swash": RAW_ZERO_SWASH}


#: The position tasks the study reports besides the default point-to-point task, by the
#: key suffix of their cases (``position_fixed_moving_target``, ...).
POSITION_VARIANTS = ("moving_target",)


def run_all(out_dir: Path, drag_settings: tuple[str, ...] = tuple(DRAG_SETTINGS),
            position_variants: tuple[str, ...] = POSITION_VARIANTS) -> dict[str, Any]:
    """The four cases under each zero-swash drag setting, Table 11 and Table 10 beside the
    thesis, and the position cases on each task of `position_variants` (``variants`` of each
    setting, keyed ``position_<motor>_<task>``). Plots (per case, and fixed against variable
    per control mode as in the thesis's Figs 32-33 and 36-43) and trajectories are written
    for the default setting."""
    report: dict[str, Any] = {"settings": {}}
    runs = (4 + 2 * len(position_variants)) * len(drag_settings)
    progress = Progress(runs, "demo: work-cycle cases", unit="case")
    for setting in drag_settings:
        params = SwingParameters(regularization=DRAG_SETTINGS[setting])
        cases: dict[str, Any] = {}
        for control in ("velocity", "position"):
            results = {}
            for motor in ("fixed", "variable"):
                folder = (out_dir / f"{control}_{motor}" if setting == "default" else None)
                summary, results[motor] = run_case(SwingCase(control, motor, params=params),
                                                   folder)
                cases[f"{control}_{motor}"] = summary
                progress.update()
            if setting == "default":
                out_dir.mkdir(parents=True, exist_ok=True)
                plot_comparison(control, results, out_dir)
        variants: dict[str, Any] = {}
        for task in position_variants:
            for motor in ("fixed", "variable"):
                summary, _ = run_case(SwingCase("position", motor, params=params,
                                                position_task=task))
                summary["position_task"] = task
                variants[f"position_{motor}_{task}"] = summary
                progress.update()
        report["settings"][setting] = {
            "cases": cases,
            "variants": variants,
            "velocity_input_energy_saving_J":
                cases["velocity_fixed"]["E_in_J"] - cases["velocity_variable"]["E_in_J"],
            "velocity_output_energy_difference_J":
                cases["velocity_fixed"]["E_out_J"] - cases["velocity_variable"]["E_out_J"],
        }
    progress.close()
    report["thesis"] = {"table11_percent": {f"{c}_{m}": v for (c, m), v in
                                            THESIS_TABLE11.items()},
                        "table10_input_saving_J": THESIS_TABLE10_SAVING,
                        "table10_output_difference_J": THESIS_TABLE10_OUTPUT_DIFFERENCE}
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "summary.json").write_text(json.dumps(report, indent=2))
    return report


def format_table(report: dict[str, Any]) -> str:
    """Table 11 (both drag settings side by side) and Table 10 beside the thesis."""
    settings = list(report["settings"])
    head = "".join(f"{name:>16}" for name in settings)
    lines = ["Cumulative efficiency over the work cycle (Table 11) [%], by zero-swash drag",
             f"{'case':<38}{head}{'thesis':>9}{'RMS err':>14}{'peak p':>10}"]
    first = report["settings"][settings[0]]["cases"]
    for key, s in first.items():
        efficiencies = [report["settings"][n]["cases"][key]["cumulative_efficiency"]
                        for n in settings]
        values = "".join(f"{100 * e:>15.2f}%" for e in efficiencies)
        lines.append(
            f"{s['control'] + ' PID, ' + s['motor'] + ' motor':<38}{values}"
            f"{THESIS_TABLE11[(s['control'], s['motor'])]:>8.2f}%"
            f"{s['rms_error']:>9.1f} {s['tracking_unit']:<4}"
            f"{s['peak_pressure_Pa'] / 1e6:>7.1f}MPa")
    for key, s in report["settings"][settings[0]].get("variants", {}).items():
        efficiencies = [report["settings"][n]["variants"][key]["cumulative_efficiency"]
                        for n in settings]
        values = "".join(f"{100 * e:>15.2f}%" for e in efficiencies)
        label = f"position PID, {s['motor']} motor, {s['position_task'].replace('_', ' ')}"
        lines.append(
            f"{label:<38}{values}"
            f"{THESIS_TABLE11[(s['control'], s['motor'])]:>8.2f}%"
            f"{s['rms_error']:>9.1f} {s['tracking_unit']:<4}"
            f"{s['peak_pressure_Pa'] / 1e6:>7.1f}MPa")
    lines.append("")
    lines.append("Variable motor against fixed, velocity control (Table 10) [kJ]:")
    for n in settings:
        r = report["settings"][n]
        lines.append(f"  {n:<16} input saved {r['velocity_input_energy_saving_J'] / 1e3:8.1f}, "
                     f"output difference {r['velocity_output_energy_difference_J'] / 1e3:8.1f}")
    lines.append(f"  {'thesis':<16} input saved {THESIS_TABLE10_SAVING / 1e3:8.1f}, "
                 f"output difference {THESIS_TABLE10_OUTPUT_DIFFERENCE / 1e3:8.1f}")
    return "\n".join(lines)


# ------------------------------------------------------------------------------ CLI hooks
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--control", choices=["velocity", "position"], default="velocity",
                        help="the case's controller: swing speed or swing angle")
    parser.add_argument("--motor", choices=["fixed", "variable"], default="fixed",
                        help="the case's motor: fixed or variable displacement")
    parser.add_argument("--position-task", choices=sorted(POSITION_TASKS),
                        default="point_to_point",
                        help="task of a position case (default: point_to_point, the thesis's "
                             "moves to predefined locations; moving_target: the integral of "
                             "the velocity cycle)")
    parser.add_argument("--out", type=Path, default=Path("out/swing"),
                        help="folder for the case's summary.json, trajectories and plots")


def run(args: argparse.Namespace) -> int:
    case = SwingCase(args.control, args.motor,
                     position_task=getattr(args, "position_task", "point_to_point"))
    summary, _ = run_case(case, args.out)
    print(json.dumps({k: v for k, v in summary.items() if not isinstance(v, dict)}, indent=2))
    print(f"wrote {args.out}")
    return 0 if summary["completed"] else 1
