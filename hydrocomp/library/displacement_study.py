"""The optimal-displacement study: our Table 3 beside the thesis's, with its figures.

``hydrocomp displacement-table --out DIR`` writes to DIR:

- ``table.csv``: the NLP optimum on the Table 3 grid (r in {0.25, 0.5, 0.75, 1} x
  T in {10, 25, 50, 100, 150, ..., 400} N m), in the `DisplacementTable` CSV layout;
- ``comparison.csv``: per cell the thesis's value, ours (NLP), the thesis-style sweep of our
  model over 1/140 steps, their differences and efficiencies;
- ``temperature_sweep.csv``: the optimum on the same grid at 5-90 C (10W oil, Walther law);
- ``summary.json``: solve times, infeasible points, differences to Table 3, check values;
- ``fig25_optimal_swash_angle.png``, ``fig26_efficiency_r0.25_T50.png``,
  ``fig27_efficiency_r0.5_T25.png``, ``fig28_efficiency_r1_T400.png``,
  ``temperature_sweep.png``: figures in the style of the thesis's Figs 25-28.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..components.fluids import MINERAL_OIL_10W, celsius
from ..design.displacement import DisplacementOptimizer
from ..design.lookup import TABLE_3_SPEED_RATIOS, TABLE_3_TORQUES, THESIS_TABLE_3, DisplacementTable
from ..design.transmission import (
    THESIS_SWEEP_FRACTIONS,
    THESIS_VISCOSITY,
    OptimalDisplacement,
    sweep_displacement,
)
from ..studies import Factor, Outcome, Study, grid, progress_settings, run_study

#: Two swash fractions count as equal when they differ by less than this: Table 3 is printed
#: to four digits.
EQUAL_TOLERANCE = 5.0e-4

#: Operating points of the thesis's Figs 26-28 (speed ratio [1], torque [N m]).
FIGURE_POINTS = {"fig26": (0.25, 50.0), "fig27": (0.5, 25.0), "fig28": (1.0, 400.0)}

#: Oil temperatures of the sweep [deg C].
SWEEP_TEMPERATURES_C = (5.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0)

#: The reference temperature of the tables, 60 C (10W oil at 0.018 Pa s).
REFERENCE_TEMPERATURE_C = 60.0

#: Maximum swash angle of the thesis's machines [deg].
MAX_SWASH_ANGLE_DEG = 17.0


def _differences(ours: np.ndarray, thesis: np.ndarray) -> dict[str, Any]:
    diff = np.abs(ours - thesis)
    finite = np.isfinite(diff)
    return {"cells_equal": int(np.sum(diff[finite] < EQUAL_TOLERANCE)),
            "cells_compared": int(finite.sum()),
            "mean_abs_difference": float(np.mean(diff[finite])) if finite.any() else None,
            "max_abs_difference": float(np.max(diff[finite])) if finite.any() else None}


def _curve(optimizer: DisplacementOptimizer, r: float, T: float,
           fractions: np.ndarray) -> dict[str, Any]:
    tr = optimizer.transmission
    sweep = sweep_displacement(tr, [r], [T], fractions)[0]
    eta = np.where(sweep.states.feasible, sweep.states.efficiency, np.nan)
    feasible = np.flatnonzero(sweep.states.feasible)
    peaks = []
    e = np.where(np.isfinite(eta), eta, -np.inf)
    for k in feasible:
        left = e[k - 1] if k > 0 else -np.inf
        right = e[k + 1] if k + 1 < e.size else -np.inf
        if e[k] >= left and e[k] >= right:
            peaks.append({"displacement_cm3_per_rev": float(fractions[k] * 140.0),
                          "efficiency": float(e[k]),
                          "pressure_MPa": float(sweep.states.pressure[k] / 1e6)})
    windows = []
    if feasible.size:
        breaks = np.flatnonzero(np.diff(feasible) > 1)
        starts = np.r_[feasible[0], feasible[breaks + 1]]
        ends = np.r_[feasible[breaks], feasible[-1]]
        windows = [[float(fractions[a]), float(fractions[b])] for a, b in zip(starts, ends)]
    return {"fractions": fractions, "efficiency": eta, "sweep": sweep,
            "feasible_windows": windows,
            "peaks": sorted(peaks, key=lambda p: -p["efficiency"])}


def _figures(out_dir: Path, table: DisplacementTable, sweep_grid: np.ndarray,
             curves: dict[str, dict[str, Any]], optima: dict[str, OptimalDisplacement],
             temperature_tables: dict[float, DisplacementTable]) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for i, r in enumerate(table.speed_ratios):
        line, = ax.plot(table.torques, table.motor_fraction[i] * MAX_SWASH_ANGLE_DEG, "-o",
                        label=f"r = {r:g} (NLP)")
        ax.plot(table.torques, THESIS_TABLE_3[i] * MAX_SWASH_ANGLE_DEG, "x", ms=8,
                color=line.get_color(), label=f"r = {r:g} (thesis Table 3)")
        ax.plot(table.torques, sweep_grid[i] * MAX_SWASH_ANGLE_DEG, ":",
                color=line.get_color(), alpha=0.7)
    ax.set_xlabel("motor torque [N m]")
    ax.set_ylabel("optimal motor swash angle [deg]")
    ax.set_title("Optimal motor swash angle (dotted: sweep over 1/140 steps)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    path = out_dir / "fig25_optimal_swash_angle.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    written.append(path.name)

    names = {"fig26": "fig26_efficiency_r0.25_T50.png", "fig27": "fig27_efficiency_r0.5_T25.png",
             "fig28": "fig28_efficiency_r1_T400.png"}
    for key, (r, T) in FIGURE_POINTS.items():
        curve, best = curves[key], optima[key]
        fig, ax = plt.subplots(figsize=(6.5, 4))
        ax.plot(curve["fractions"] * 140.0, curve["efficiency"], "-", label="our model")
        if best.feasible:
            ax.plot(best.motor_fraction * 140.0, best.efficiency, "o", color="C3",
                    label=f"NLP optimum {best.motor_fraction * 140:.1f} cm$^3$/rev, "
                          f"eta {best.efficiency:.3f}")
        i = TABLE_3_SPEED_RATIOS.index(r)
        j = TABLE_3_TORQUES.index(T)
        ax.axvline(THESIS_TABLE_3[i, j] * 140.0, color="0.5", ls="--",
                   label=f"thesis Table 3: {THESIS_TABLE_3[i, j] * 140:.1f} cm$^3$/rev")
        ax.set_xlabel("motor displacement [cm$^3$/rev]")
        ax.set_ylabel("overall efficiency [1]")
        ax.set_title(f"Efficiency against motor displacement, r = {r:g}, T = {T:g} N m")
        ax.set_xlim(0, 141)
        ax.set_ylim(bottom=0)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        path = out_dir / names[key]
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path.name)

    if temperature_tables:
        fig, axes = plt.subplots(1, len(TABLE_3_SPEED_RATIOS), figsize=(12, 3.6), sharey=True)
        cmap = plt.get_cmap("coolwarm")
        temps = sorted(temperature_tables)
        for i, ax in enumerate(axes):
            for t in temps:
                tab = temperature_tables[t]
                color = cmap((t - temps[0]) / max(temps[-1] - temps[0], 1.0))
                ax.plot(tab.torques, tab.motor_fraction[i], "-", color=color, lw=1.2,
                        label=f"{t:g} C")
            ax.set_title(f"r = {TABLE_3_SPEED_RATIOS[i]:g}")
            ax.set_xlabel("motor torque [N m]")
            ax.grid(True, alpha=0.3)
        axes[0].set_ylabel("optimal motor swash fraction [1]")
        axes[-1].legend(fontsize=6, ncol=2)
        fig.suptitle("Optimal motor swash fraction at oil temperatures 5-90 C (10W oil)")
        fig.tight_layout()
        path = out_dir / "temperature_sweep.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path.name)
    return written


def _write_comparison(path: Path, table: DisplacementTable, sweep_results: list,
                      at_thesis: np.ndarray) -> None:
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["speed_ratio", "torque", "thesis_motor_swash_fraction",
                         "nlp_motor_swash_fraction", "nlp_minus_thesis",
                         "sweep_motor_swash_fraction", "sweep_minus_thesis",
                         "nlp_efficiency", "sweep_efficiency", "efficiency_at_thesis_fraction",
                         "nlp_pressure", "status"])
        k = 0
        for i, r in enumerate(table.speed_ratios):
            for j, T in enumerate(table.torques):
                thesis = THESIS_TABLE_3[i, j]
                ours = table.motor_fraction[i, j]
                sweep = sweep_results[k]
                k += 1
                writer.writerow([f"{r:g}", f"{T:g}", f"{thesis:.5g}", f"{ours:.6f}",
                                 f"{ours - thesis:+.6f}", f"{sweep.motor_fraction:.6f}",
                                 f"{sweep.motor_fraction - thesis:+.6f}",
                                 f"{table.efficiency[i, j]:.6f}", f"{sweep.efficiency:.6f}",
                                 f"{at_thesis[i, j]:.6f}", f"{table.pressure[i, j]:.6g}",
                                 table.status[i, j]])


def temperature_sweep(optimizer: DisplacementOptimizer,
                      temperatures_c: tuple[float, ...] = SWEEP_TEMPERATURES_C,
                      ) -> dict[float, DisplacementTable]:
    """The optimal table on the Table 3 grid at each oil temperature [deg C], with the
    viscosity of 10W oil (`MINERAL_OIL_10W`, ASTM D341 / Walther)."""
    design = grid(Factor("temperature_C", tuple(float(t) for t in temperatures_c),
                         unit="degC"))
    result = run_study(Study("displacement table over temperature", design, _table_at,
                             context=optimizer, result_units={"viscosity_Pa_s": "Pa.s"}))
    if len(result.failed):
        raise RuntimeError(f"temperature sweep: {result.failed['error'].tolist()}")
    return {float(t): result.data[k] for k, t in enumerate(design.points["temperature_C"])}


def _table_at(optimizer: DisplacementOptimizer, point: dict[str, float]) -> Outcome:
    mu = float(MINERAL_OIL_10W.viscosity(celsius(point["temperature_C"])))
    table = optimizer.table(TABLE_3_SPEED_RATIOS, TABLE_3_TORQUES, viscosity=mu)
    return Outcome({"viscosity_Pa_s": mu}, data=table)


def _temperature_summary(optimizer: DisplacementOptimizer,
                         tables: dict[float, DisplacementTable]) -> list[dict[str, Any]]:
    """Per temperature: infeasible cells, how far the optimum moved from the 60 C table, and
    what using the 60 C table at that temperature would cost in efficiency."""
    reference = tables.get(REFERENCE_TEMPERATURE_C)
    R, TT = np.meshgrid(TABLE_3_SPEED_RATIOS, TABLE_3_TORQUES, indexing="ij")
    rows = []
    for t, tab in sorted(tables.items()):
        row: dict[str, Any] = {"temperature_C": t, "viscosity_Pa_s": tab.viscosity,
                               "infeasible_points": int(np.sum(~np.isfinite(
                                   tab.motor_fraction)))}
        if reference is not None:
            d = np.abs(tab.motor_fraction - reference.motor_fraction)
            finite = np.isfinite(d)
            row["max_abs_change_vs_60C"] = float(d[finite].max()) if finite.any() else None
            row["mean_abs_change_vs_60C"] = float(d[finite].mean()) if finite.any() else None
            row["cells_changed_by_more_than_0.01"] = int(np.sum(d[finite] > 0.01))
            # The 60 C table used at this temperature.
            usable = np.isfinite(reference.motor_fraction)
            at_ref = optimizer.transmission.at_motor_fraction(
                np.where(usable, reference.motor_fraction, 1.0), R, TT, tab.viscosity)
            ok = usable & at_ref.feasible & np.isfinite(tab.efficiency)
            penalty = tab.efficiency[ok] - at_ref.efficiency[ok]
            row["cells_where_60C_setting_is_infeasible"] = int(np.sum(
                usable & np.isfinite(tab.motor_fraction) & ~at_ref.feasible))
            row["efficiency_cost_of_60C_table_mean"] = (float(penalty.mean())
                                                        if penalty.size else None)
            row["efficiency_cost_of_60C_table_max"] = (float(penalty.max())
                                                       if penalty.size else None)
        rows.append(row)
    return rows


def _write_temperature_csv(path: Path, tables: dict[float, DisplacementTable]) -> None:
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["temperature_C", "viscosity", "speed_ratio", "torque",
                         "motor_swash_fraction", "pump_swash_fraction", "pressure",
                         "efficiency", "status"])
        for t, tab in sorted(tables.items()):
            for i, r in enumerate(tab.speed_ratios):
                for j, T in enumerate(tab.torques):
                    writer.writerow([f"{t:g}", f"{tab.viscosity:.6g}", f"{r:g}", f"{T:g}",
                                     f"{tab.motor_fraction[i, j]:.6f}",
                                     f"{tab.pump_fraction[i, j]:.6f}",
                                     f"{tab.pressure[i, j]:.6g}",
                                     f"{tab.efficiency[i, j]:.6f}", tab.status[i, j]])


def run_displacement_table(out_dir: Path, *, figures: bool = True,
                           temperatures_c: tuple[float, ...] | None = SWEEP_TEMPERATURES_C,
                           optimizer: DisplacementOptimizer | None = None) -> dict:
    """Run the study and write its files to `out_dir` (see the module docstring).

    Args:
        out_dir: output directory (created).
        figures: write the PNG figures.
        temperatures_c: oil temperatures of the sweep [deg C]; None or () to skip it.
        optimizer: a `DisplacementOptimizer` (the thesis's circuit by default).

    Returns the summary (also written to ``summary.json``).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    optimizer = optimizer if optimizer is not None else DisplacementOptimizer()
    build_time = time.perf_counter() - t0
    optimizer.table(TABLE_3_SPEED_RATIOS, TABLE_3_TORQUES)  # first call: map construction
    t1 = time.perf_counter()
    table = optimizer.table(TABLE_3_SPEED_RATIOS, TABLE_3_TORQUES, viscosity=THESIS_VISCOSITY)
    solve_time = time.perf_counter() - t1
    stats = optimizer.statistics
    table.to_csv(out_dir / "table.csv")

    R, TT = np.meshgrid(TABLE_3_SPEED_RATIOS, TABLE_3_TORQUES, indexing="ij")
    t2 = time.perf_counter()
    sweeps = sweep_displacement(optimizer.transmission, R.ravel(), TT.ravel(),
                                THESIS_SWEEP_FRACTIONS)
    sweep_time = time.perf_counter() - t2
    sweep_grid = np.array([s.motor_fraction for s in sweeps]).reshape(R.shape)
    sweep_eta = np.array([s.efficiency for s in sweeps]).reshape(R.shape)
    # Our model run at the thesis's Table 3 settings: what its values cost here.
    thesis_states = optimizer.transmission.at_motor_fraction(THESIS_TABLE_3, R, TT)
    at_thesis = np.where(thesis_states.feasible, thesis_states.efficiency, np.nan)
    _write_comparison(out_dir / "comparison.csv", table, sweeps, at_thesis)
    cost = table.efficiency - at_thesis

    fine = np.linspace(0.25, 140.0, 560) / 140.0
    curves, optima, checks = {}, {}, {}
    for key, (r, T) in FIGURE_POINTS.items():
        curves[key] = _curve(optimizer, r, T, fine)
        optima[key] = optimizer.solve(r, T)
        best = optima[key]
        checks[key] = {
            "speed_ratio": r, "torque_N_m": T,
            "nlp_displacement_cm3_per_rev": best.motor_fraction * 140.0,
            "nlp_efficiency": best.efficiency, "nlp_pressure_MPa": best.pressure / 1e6,
            "status": str(best.status),
            "local_optima": [{"displacement_cm3_per_rev": x * 140.0, "efficiency": e}
                             for x, e in best.local_optima],
            "feasible_fraction_windows": curves[key]["feasible_windows"],
            "sweep_peaks": curves[key]["peaks"],
        }

    feasible = np.isfinite(table.motor_fraction)
    gain = table.efficiency - sweep_eta
    row_r1 = TABLE_3_SPEED_RATIOS.index(1.0)
    summary: dict[str, Any] = {
        "grid": {"speed_ratios": list(TABLE_3_SPEED_RATIOS),
                 "torques_N_m": list(TABLE_3_TORQUES)},
        "viscosity_Pa_s": THESIS_VISCOSITY,
        "points": int(table.motor_fraction.size),
        "infeasible_points": int(np.sum(~feasible)),
        "status_counts": {s: int(np.sum(table.status == s)) for s in np.unique(table.status)},
        "build_time_s": build_time,
        "solve_time_s": solve_time,
        "solve_time_breakdown_s": {"seeding": stats.seconds_seeding,
                                   "ipopt": stats.seconds_solving},
        "ipopt_starts": stats.starts,
        "sweep_1_140_time_s": sweep_time,
        "nlp_vs_table3": _differences(table.motor_fraction, THESIS_TABLE_3),
        "nlp_vs_table3_cells_within_one_step_1_140": int(np.sum(
            np.abs(table.motor_fraction - THESIS_TABLE_3) <= 1.0 / 140.0 + 1e-9)),
        "sweep_1_140_vs_table3": _differences(sweep_grid, THESIS_TABLE_3),
        "nlp_minus_sweep_efficiency": {"min": float(np.nanmin(gain)),
                                       "max": float(np.nanmax(gain))},
        "efficiency_cost_of_table3_settings_in_our_model": {
            "max": float(np.nanmax(cost)), "mean": float(np.nanmean(cost)),
            "infeasible_cells": int(np.sum(~thesis_states.feasible)),
            "per_cell": cost.tolist()},
        "r1_row_flow_limited": bool(np.all(table.status[row_r1] == "flow-limited")),
        "figure_checks": checks,
        "nlp_table": table.motor_fraction.tolist(),
        "sweep_1_140_table": sweep_grid.tolist(),
    }

    temperature_tables: dict[float, DisplacementTable] = {}
    if temperatures_c:
        t3 = time.perf_counter()
        temperature_tables = temperature_sweep(optimizer, tuple(temperatures_c))
        _write_temperature_csv(out_dir / "temperature_sweep.csv", temperature_tables)
        summary["temperature_sweep"] = {
            "time_s": time.perf_counter() - t3,
            "temperatures": _temperature_summary(optimizer, temperature_tables)}
    if figures:
        summary["figures"] = _figures(out_dir, table, sweep_grid, curves, optima,
                                      temperature_tables)
    with (out_dir / "summary.json").open("w") as handle:
        json.dump(_clean(summary), handle, indent=2)
    return summary


def _clean(value: Any) -> Any:
    """JSON-safe: NaN and infinities become null."""
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, np.generic):
        return _clean(value.item())
    return value


# ---------------------------------------------------------------------------- command line
def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``hydrocomp displacement-table``."""
    parser.add_argument("--out", type=Path, default=Path("out/displacement-table"),
                        help="output directory (default: out/displacement-table)")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--no-temperature-sweep", action="store_true",
                        help="skip the 5-90 C temperature sweep")
    parser.add_argument("--quiet", action="store_true", help="no progress output")


def run(args: argparse.Namespace) -> int:
    """Run ``hydrocomp displacement-table``."""
    with progress_settings(quiet=args.quiet):
        summary = run_displacement_table(
            args.out, figures=not args.no_figures,
            temperatures_c=() if args.no_temperature_sweep else SWEEP_TEMPERATURES_C)
    nlp, sweep = summary["nlp_vs_table3"], summary["sweep_1_140_vs_table3"]
    print(f"optimal displacement table written to {args.out}")
    print(f"  NLP: {summary['points']} points in {summary['solve_time_s']:.3f} s, "
          f"{summary['infeasible_points']} infeasible; vs Table 3: "
          f"{nlp['cells_equal']} cells equal, mean |diff| {nlp['mean_abs_difference']:.4f}, "
          f"max {nlp['max_abs_difference']:.4f}")
    print(f"  sweep over 1/140 steps vs Table 3: {sweep['cells_equal']} cells equal, "
          f"mean |diff| {sweep['mean_abs_difference']:.4f}")
    return 0


def add_cli(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``displacement-table`` on an argparse sub-parser collection."""
    parser = subparsers.add_parser("displacement-table",
                                   help="optimal motor displacement on the Table 3 grid")
    add_arguments(parser)
    parser.set_defaults(_run=run)
    return parser


def main(args: argparse.Namespace) -> int:
    """Entry point for a parsed ``displacement-table`` command (same as `run`)."""
    return run(args)
