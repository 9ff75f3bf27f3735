"""Why the variable motor does not beat the fixed one on the reconstructed cycle: the four
study cases under variants of the two reconstructions that matter most.

    python examples/swing_variants.py [--out out/swing_variants]

Variants: the torque that indexes the displacement table (the measured load torque, or the
motor's own torque through a 0.2 s filter, which includes the torque that accelerates the
inertia) and the swash exponents of the pump's loss law (MODEL.md default or the printed
form without x). Prints cumulative efficiencies and the variable motor's input-energy saving
and writes the table as JSON.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from hydrocomp.components.efficiency import THESIS_PUMP_LAW, SwashExponents
from hydrocomp.library.excavator import SwingCase, SwingParameters, computed_table, work_cycle
from hydrocomp.library.swing_study import run_case

PRINTED_PUMP = replace(THESIS_PUMP_LAW, exponents=SwashExponents.PRINTED)
VARIANTS = {
    "defaults": {},
    "table fed by motor torque": {"schedule_torque": "motor"},
    "printed pump law": {"params": SwingParameters(pump_law=PRINTED_PUMP)},
    "both": {"schedule_torque": "motor", "params": SwingParameters(pump_law=PRINTED_PUMP)},
}


def table_variants() -> dict[str, dict]:
    """Velocity control, variable motor fed by motor torque, with four tables: the thesis's
    Table 3; ours from the NLP with the line leakage in the steady state; ours on a grid
    extended down to the speed ratio of the slow phases (0.1); ours with the machines' losses
    evaluated as in the simulation (regularized) rather than by the raw law."""
    from hydrocomp.design.lookup import TABLE_3_TORQUES

    extended = computed_table(speed_ratios=(0.05, 0.1, 0.15, 0.25, 0.5, 0.75, 1.0),
                              torques=(5.0,) + TABLE_3_TORQUES)
    tables = {"thesis Table 3": None, "ours, with line leakage": computed_table(),
              "ours, grid extended to r = 0.05": extended,
              "ours, with the machines' regularization": computed_table(regularized=True)}
    out = {}
    for label, table in tables.items():
        options = {"schedule_torque": "motor"} | ({"table": table} if table else {})
        summary, _ = run_case(SwingCase("velocity", "variable", **options))
        out[label] = summary
    return out


def phase_split() -> dict[str, tuple[float, float]]:
    """Input energy [J] of the fixed and the variable motor (fed by motor torque) in the
    phases of constant desired speed and in the speed ramps, velocity control."""
    cycle = work_cycle()
    _, fixed = run_case(SwingCase("velocity", "fixed"))
    _, variable = run_case(SwingCase("velocity", "variable", schedule_torque="motor"))
    t = fixed.t
    ramps = cycle.speed.slope(t) != 0
    dt = np.gradient(t)
    split = {}
    for label, mask in (("constant speed", ~ramps), ("ramps", ramps)):
        split[label] = tuple(float(np.sum((np.gradient(r["energy.pump_shaft"], t) * dt)[mask]))
                             for r in (fixed, variable))
    split["time at constant speed, ramps [s]"] = (float(dt[~ramps].sum()),
                                                  float(dt[ramps].sum()))
    return split


def run(controls=("velocity", "position")) -> list[dict]:
    rows = []
    for label, options in VARIANTS.items():
        for control in controls:
            fixed_opts = {k: v for k, v in options.items() if k != "schedule_torque"}
            fixed, _ = run_case(SwingCase(control, "fixed", **fixed_opts))
            variable, _ = run_case(SwingCase(control, "variable", **options))
            rows.append({
                "variant": label, "control": control,
                "fixed_efficiency": fixed["cumulative_efficiency"],
                "variable_efficiency": variable["cumulative_efficiency"],
                "variable_saving_J": fixed["E_in_J"] - variable["E_in_J"],
                "variable_relief_loss_J": variable["losses_J"]["relief_loss"],
                "variable_leakage_loss_J": variable["losses_J"]["leakage_loss"],
                "fixed_leakage_loss_J": fixed["losses_J"]["leakage_loss"],
            })
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/swing_variants"))
    args = parser.parse_args()
    rows = run()
    print(f"{'variant':<28}{'control':<10}{'fixed':>8}{'variable':>10}{'saving [kJ]':>13}"
          f"{'relief [kJ]':>13}")
    for r in rows:
        print(f"{r['variant']:<28}{r['control']:<10}{100 * r['fixed_efficiency']:>7.2f}%"
              f"{100 * r['variable_efficiency']:>9.2f}%{r['variable_saving_J'] / 1e3:>13.1f}"
              f"{r['variable_relief_loss_J'] / 1e3:>13.1f}")
    tables = table_variants()
    print("\nvelocity control, variable motor fed by motor torque, by look-up table:")
    for label, summary in tables.items():
        print(f"  {label:<34}{100 * summary['cumulative_efficiency']:7.2f}%  E_in "
              f"{summary['E_in_J'] / 1e3:7.1f} kJ")
    split = phase_split()
    print("\ninput energy, fixed against variable motor (velocity control) [kJ]:")
    for label, (a, b) in split.items():
        scale = 1.0 if label.startswith("time") else 1e-3
        print(f"  {label:<34}{a * scale:9.1f}{b * scale:9.1f}")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "variants.json").write_text(json.dumps(
        {"variants": rows, "phase_split": split,
         "tables": {k: v["cumulative_efficiency"] for k, v in tables.items()}}, indent=2))


if __name__ == "__main__":
    main()
