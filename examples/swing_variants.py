"""How each reconstruction moves Tables 10 and 11: the four study cases under variants of the
work cycle, the zero-swash drag, the torque that indexes the displacement table and the PID
settings, one change at a time from the defaults.

    python examples/swing_variants.py [--out out/swing_variants]

Prints cumulative efficiencies and the variable motor's input-energy saving (Table 10) and
writes the table as JSON.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from hydrocomp.components.efficiency import RAW_ZERO_SWASH
from hydrocomp.library.excavator import (
    DEFAULT_GAINS,
    SwingCase,
    SwingParameters,
    computed_table,
    study_gains,
    table8_gains,
    work_cycle,
)
from hydrocomp.library.swing_study import run_case


def _tuned(control: str, motor: str) -> dict[str, Any]:
    return {"gains": DEFAULT_GAINS[control]}


def _tracking_time_ti(control: str, motor: str) -> dict[str, Any]:
    gains = study_gains(control, motor)
    return {"gains": replace(gains, Tt=gains.Ti)}


def _per_rad_s(control: str, motor: str) -> dict[str, Any]:
    return {"gains": table8_gains(control, motor, "rad/s")} if control == "velocity" else {}


#: label -> options of SwingCase (a dict, or a function of (control, motor) giving one).
VARIANTS: dict[str, Any] = {
    "defaults": {},
    "zero-swash drag faded (raw form)": {"params": SwingParameters(
        regularization=RAW_ZERO_SWASH)},
    "table indexed by load torque": {"schedule_torque": "load"},
    "tuned gains instead of Table 8": _tuned,
    "Table 8 velocity gains per rad/s": _per_rad_s,
    "anti-windup Tt = Ti instead of sqrt(Ti Td)": _tracking_time_ti,
    "moving target instead of point-to-point": {"position_task": "moving_target"},
    "held-targets cycle": {"cycle": work_cycle("held_targets")},
    "held-targets cycle, previous defaults": lambda control, motor: {
        "cycle": work_cycle("held_targets"), "schedule_torque": "load",
        "gains": DEFAULT_GAINS[control]},
}


def options_for(label: str, control: str, motor: str) -> dict[str, Any]:
    spec = VARIANTS[label]
    options = dict(spec(control, motor) if callable(spec) else spec)
    if motor == "fixed":
        options.pop("schedule_torque", None)
    return options


def table_variants() -> dict[str, dict]:
    """Velocity control, variable motor, with four tables: the thesis's Table 3; ours from
    the NLP with the line leakage in the steady state; ours on a grid extended down to a
    speed ratio of 0.05; ours with the machines' losses evaluated as in the simulation
    (regularized) rather than by the raw law."""
    from hydrocomp.design.lookup import TABLE_3_TORQUES

    extended = computed_table(speed_ratios=(0.05, 0.1, 0.15, 0.25, 0.5, 0.75, 1.0),
                              torques=(5.0,) + TABLE_3_TORQUES)
    tables = {"thesis Table 3": None, "ours, with line leakage": computed_table(),
              "ours, grid extended to r = 0.05": extended,
              "ours, with the machines' regularization": computed_table(regularized=True)}
    out = {}
    for label, table in tables.items():
        summary, _ = run_case(SwingCase("velocity", "variable",
                                        **({"table": table} if table else {})))
        out[label] = summary
    return out


def phase_split() -> dict[str, tuple[float, float]]:
    """Input energy [J] of the fixed and the variable motor in the phases of constant desired
    speed and in the speed ramps, velocity control."""
    cycle = work_cycle()
    _, fixed = run_case(SwingCase("velocity", "fixed"))
    _, variable = run_case(SwingCase("velocity", "variable"))
    t = fixed.t
    ramps = cycle.speed.slope(t) != 0
    fast = cycle.speed(t) > 0.99 * cycle.speed.values.max()
    dt = np.gradient(t)
    split = {}
    for label, mask in (("slow phases", ~ramps & ~fast), ("fast phases", ~ramps & fast),
                        ("ramps", ramps)):
        split[label] = tuple(float(np.sum((np.gradient(r["energy.pump_shaft"], t) * dt)[mask]))
                             for r in (fixed, variable))
    return split


def run(controls=("velocity", "position")) -> list[dict]:
    rows = []
    for label in VARIANTS:
        for control in controls:
            fixed, _ = run_case(SwingCase(control, "fixed", **options_for(label, control,
                                                                          "fixed")))
            variable, _ = run_case(SwingCase(control, "variable",
                                             **options_for(label, control, "variable")))
            rows.append({
                "variant": label, "control": control,
                "fixed_efficiency": fixed["cumulative_efficiency"],
                "variable_efficiency": variable["cumulative_efficiency"],
                "variable_saving_J": fixed["E_in_J"] - variable["E_in_J"],
                "fixed_rms_error": fixed["rms_error"],
                "variable_rms_error": variable["rms_error"],
                "tracking_unit": fixed["tracking_unit"],
                "fixed_pump_loss_J": fixed["losses_J"]["pump_loss"],
                "variable_relief_loss_J": variable["losses_J"]["relief_loss"],
                "completed": fixed["completed"] and variable["completed"],
            })
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/swing_variants"))
    args = parser.parse_args()
    rows = run()
    print(f"{'variant':<44}{'control':<10}{'fixed':>8}{'variable':>10}{'saving [kJ]':>13}"
          f"{'RMS fixed/var':>20}")
    for r in rows:
        print(f"{r['variant']:<44}{r['control']:<10}{100 * r['fixed_efficiency']:>7.2f}%"
              f"{100 * r['variable_efficiency']:>9.2f}%{r['variable_saving_J'] / 1e3:>13.1f}"
              f"{r['fixed_rms_error']:>10.1f}/{r['variable_rms_error']:.1f} "
              f"{r['tracking_unit']}{'' if r['completed'] else '  (did not complete)'}")
    tables = table_variants()
    print("\nvelocity control, variable motor, by look-up table:")
    for label, summary in tables.items():
        print(f"  {label:<40}{100 * summary['cumulative_efficiency']:7.2f}%  E_in "
              f"{summary['E_in_J'] / 1e3:7.1f} kJ")
    split = phase_split()
    print("\ninput energy, fixed against variable motor (velocity control) [kJ]:")
    for label, (a, b) in split.items():
        print(f"  {label:<40}{a / 1e3:9.1f}{b / 1e3:9.1f}")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "variants.json").write_text(json.dumps(
        {"variants": rows, "phase_split": split,
         "tables": {k: v["cumulative_efficiency"] for k, v in tables.items()}}, indent=2))


if __name__ == "__main__":
    main()
