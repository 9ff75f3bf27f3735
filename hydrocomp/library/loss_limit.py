"""Table 10 across the loss law's regularization limit: what the variable motor saves against
the fixed one under velocity control, for `Regularization.loss_limit` from 0.3 to 0.95.

    python -m hydrocomp.library.loss_limit [--out out/loss_limit_sweep] [--limits 0.3 0.5 ...]

`hydrocomp demo` runs it too and shows its figure in the demo's ``index.md``.

`loss_limit` is the loss fraction up to which a machine follows its law where the efficiency
divides (pump torque, motor flow); beyond it the loss grows linearly (docs/model.md §3, where
the law holds). The thesis states no such limit. The sweep shows how far the sign of Table 10
rests on it: per limit, both velocity cases over the default work cycle, the saving over the
whole cycle and over its slow phases (the 500 rpm dig and dump phases, where the light loads
put the fixed motor's pump beyond the law's reach), and the limit at which the saving changes
sign (linear interpolation between the two limits that bracket it).

Also printed, as the evidence the default rests on: the largest loss fraction where an
efficiency divides at the cells of Table 3, evaluated by the raw law at the thesis's own
optimal displacements (`SteadyTransmission`).

Writes ``loss_limit_sweep.json``, ``loss_limit_sweep.md`` (the table) and
``loss_limit_sweep.png`` (the figure) to the output folder; nothing is written elsewhere.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ..components.efficiency import DEFAULT_REGULARIZATION
from .excavator import SwingCase, SwingParameters, work_cycle
from .swing_study import THESIS_TABLE10_SAVING, run_case

LIMITS = tuple(float(v) for v in np.round(np.arange(0.30, 0.951, 0.05), 2))


def table3_dividing_losses() -> dict[str, Any]:
    """The loss fractions where an efficiency divides (pump torque 1 - eta_t, motor flow
    1 - eta_v) at Table 3's cells, by the raw law at the table's own motor fractions."""
    from ..design.lookup import TABLE_3_SPEED_RATIOS, TABLE_3_TORQUES, DisplacementTable
    from ..design.transmission import SteadyTransmission

    f = DisplacementTable.thesis().interpolant()
    ratios, torques = np.meshgrid(TABLE_3_SPEED_RATIOS, TABLE_3_TORQUES, indexing="ij")
    fractions = np.array([[float(f([r, T])) for T in TABLE_3_TORQUES]
                          for r in TABLE_3_SPEED_RATIOS])
    states = SteadyTransmission().at_motor_fraction(fractions, ratios, torques)
    pump = 1 - states.pump_torque_efficiency
    motor = 1 - states.motor_volumetric_efficiency
    worst = np.maximum(pump, motor)
    k = np.unravel_index(np.argmax(worst), worst.shape)
    return {"largest": float(worst[k]), "speed_ratio": float(ratios[k]),
            "torque_Nm": float(torques[k]), "pump_torque_loss": float(pump[k]),
            "motor_volumetric_loss": float(motor[k]),
            "cells_above_half": int(np.sum(worst > 0.5)), "cells": int(worst.size)}


def slow_phase_mask(t: np.ndarray) -> np.ndarray:
    """The times of the velocity cycle's constant slow phases (no ramp, not the top speed)."""
    cycle = work_cycle()
    ramps = cycle.speed.slope(t) != 0
    fast = cycle.speed(t) > 0.99 * cycle.speed.values.max()
    return ~ramps & ~fast


def run_limit(limit: float) -> dict[str, Any]:
    """Both velocity cases at one `loss_limit`; energies in J."""
    params = SwingParameters(regularization=replace(DEFAULT_REGULARIZATION, loss_limit=limit))
    row: dict[str, Any] = {"loss_limit": limit}
    slow: dict[str, float] = {}
    for motor in ("fixed", "variable"):
        summary, res = run_case(SwingCase("velocity", motor, params=params))
        power = np.gradient(res["energy.pump_shaft"], res.t)
        mask = slow_phase_mask(res.t)
        slow[motor] = float(np.sum((power * np.gradient(res.t))[mask]))
        row[f"{motor}_E_in_J"] = summary["E_in_J"]
        row[f"{motor}_efficiency"] = summary["cumulative_efficiency"]
        row[f"{motor}_completed"] = summary["completed"]
    row["saving_J"] = row["fixed_E_in_J"] - row["variable_E_in_J"]
    row["slow_phase_saving_J"] = slow["fixed"] - slow["variable"]
    return row


def crossing(rows: list[dict[str, Any]], key: str = "saving_J") -> float | None:
    """The limit at which `key` changes sign, interpolated linearly; None if it does not."""
    for a, b in zip(rows, rows[1:]):
        if a[key] == 0:
            return a["loss_limit"]
        if a[key] * b[key] < 0:
            return a["loss_limit"] + (b["loss_limit"] - a["loss_limit"]) * a[key] / (
                a[key] - b[key])
    return None


def table(rows: list[dict[str, Any]], evidence: dict[str, Any]) -> str:
    lines = ["| loss_limit | fixed / variable motor (Table 11) | variable saves (Table 10) "
             "| of which in the slow phases |", "|---|---|---|---|"]
    for r in rows:
        mark = " (default)" if r["loss_limit"] == DEFAULT_REGULARIZATION.loss_limit else ""
        lines.append(f"| {r['loss_limit']:.2f}{mark} | {100 * r['fixed_efficiency']:.2f} / "
                     f"{100 * r['variable_efficiency']:.2f} % | {r['saving_J'] / 1e3:+.1f} kJ "
                     f"| {r['slow_phase_saving_J'] / 1e3:+.1f} kJ |")
    cross, slow_cross = crossing(rows), crossing(rows, "slow_phase_saving_J")
    lines += ["", f"Thesis, Table 10: +{THESIS_TABLE10_SAVING / 1e3:.1f} kJ."]
    lines.append(f"The saving changes sign at loss_limit = {cross:.3f}." if cross is not None
                 else "The saving keeps its sign over the sweep.")
    lines.append(f"In the slow phases it changes sign at {slow_cross:.3f}."
                 if slow_cross is not None else "In the slow phases it keeps its sign.")
    lines.append(f"Largest dividing loss fraction at Table 3's cells: "
                 f"{evidence['largest']:.3f} (r = {evidence['speed_ratio']:g}, "
                 f"{evidence['torque_Nm']:g} N m); {evidence['cells_above_half']} of "
                 f"{evidence['cells']} cells above 0.5.")
    return "\n".join(lines) + "\n"


def plot(rows: list[dict[str, Any]], evidence: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    limits = [r["loss_limit"] for r in rows]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(limits, [r["saving_J"] / 1e3 for r in rows], "o-", label="whole cycle")
    ax.plot(limits, [r["slow_phase_saving_J"] / 1e3 for r in rows], "s--",
            label="slow phases (500 rpm)")
    ax.axhline(THESIS_TABLE10_SAVING / 1e3, color="k", ls=":", label="thesis, Table 10")
    ax.axhline(0.0, color="grey", lw=0.8)
    ax.axvline(DEFAULT_REGULARIZATION.loss_limit, color="C2", ls="-.", label="default")
    ax.axvline(evidence["largest"], color="C3", ls=":",
               label="largest dividing loss at Table 3's cells")
    ax.set_xlabel("loss_limit [1]")
    ax.set_ylabel("input energy saved by the variable motor [kJ]")
    ax.set_title("Velocity control: the variable motor's saving against loss_limit")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def sweep(out: Path, limits: tuple[float, ...] = LIMITS) -> dict[str, Any]:
    """Run the sweep over `limits` and write ``loss_limit_sweep.json``, ``.md`` and
    ``.png`` to `out`; returns what the JSON holds (rows, both crossings, the evidence)."""
    from ..studies.progress import Progress

    evidence = table3_dividing_losses()
    progress = Progress(len(limits), "loss-limit sweep: both velocity cases", unit="limit")
    rows = []
    for limit in sorted(limits):
        rows.append(run_limit(limit))
        progress.update()
    progress.close()
    out.mkdir(parents=True, exist_ok=True)
    result = {"rows": rows, "crossing": crossing(rows),
              "slow_phase_crossing": crossing(rows, "slow_phase_saving_J"),
              "table3_evidence": evidence, "table": table(rows, evidence),
              "completed": all(r["fixed_completed"] and r["variable_completed"]
                               for r in rows)}
    (out / "loss_limit_sweep.md").write_text(result["table"])
    (out / "loss_limit_sweep.json").write_text(json.dumps(result, indent=2))
    plot(rows, evidence, out / "loss_limit_sweep.png")
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/loss_limit_sweep"))
    parser.add_argument("--limits", type=float, nargs="+", default=list(LIMITS),
                        help="loss_limit values, each in (0, 1) (default 0.30, 0.35, ..., 0.95)")
    args = parser.parse_args(argv)
    result = sweep(args.out, tuple(args.limits))
    print(result["table"])
    print(f"wrote {args.out.resolve()}")
    return 0 if result["completed"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
