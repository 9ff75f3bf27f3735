"""A run of ``hydrocomp optimal-cycle`` as Markdown, from its ``summary.json``.

``hydrocomp optimal-cycle`` writes ``report.md`` beside ``summary.json`` with
`report_markdown`; the documentation's records of whole-cycle runs (minutes to an hour each,
not repeated by CI) are such reports, written from a run's summary by

    python -m hydrocomp.library.optimal_cycle_report OUT/summary.json --out FILE.md

so that no figure of a run is copied into a page by hand.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

__all__ = ["report_markdown", "main"]


def _kj(joules: float) -> str:
    return f"{joules / 1e3:.2f}"


def _phases(rows: list[dict[str, Any]]) -> str:
    """The phases a trajectory leaves the bound in, with the largest excess and how long."""
    out = [r for r in rows if r["max_excess_deg"] > 0]
    if not out:
        return "keeps the bound in every phase"
    return "; ".join(f"{r['phase']} by up to {r['max_excess_deg']:.3g} deg for "
                     f"{r['time_outside_s']:.1f} s" for r in out)


def report_markdown(summary: dict[str, Any], *, title: str | None = None,
                    note: str | None = None) -> str:
    """`summary` (the dict ``hydrocomp optimal-cycle`` writes to ``summary.json``) as
    Markdown: the problem, the optimum and its SUNDIALS replay, the PID beside it, and on
    the point-to-point task the bound, who keeps it and the mesh refinement's rounds.
    Energies in kJ, angles in deg, times in s. `note`: a paragraph under the title (where
    and how the run was made)."""
    control, motor = summary["control"], summary["motor"]
    opt, pid, solver = summary["optimal"], summary["pid"], summary["solver"]
    replay = opt.get("sundials_replay", {})
    lines = [f"# {title or f'Optimal cycle: {control} control, {motor} motor'}", ""]
    if note:
        lines += [note, ""]
    lines += [f"Horizon {summary['horizon_s']:g} s, control grid {summary['control_grid_s']:g} s, "
              f"Radau collocation of degree {summary['collocation_degree']}.", "",
              "| | E_in [kJ] | cumulative efficiency |", "|---|---|---|",
              f"| optimum | {_kj(opt['E_in_J'])} | {100 * opt['cumulative_efficiency']:.2f} % |"]
    if replay:
        lines.append(f"| optimum's controls replayed by SUNDIALS | {_kj(replay['E_in_J'])} "
                     f"(relative difference {replay['E_in_relative_difference']:+.1e}) | |")
    lines += [f"| PID | {_kj(pid['E_in_J'])} | {100 * pid['cumulative_efficiency']:.2f} % |",
              f"| thesis, Table 11 | | {100 * summary['thesis_table11_efficiency']:.2f} % |",
              "", f"IPOPT: {solver.get('return_status', 'status not recorded')}, "
              f"{solver.get('iterations', '?')} iterations, "
              f"{solver.get('solve_time_s', float('nan')):.0f} s (the last solve)."]
    bound = summary.get("position_bound")
    if bound is not None:
        b = bound["bound"]
        lines += ["", "## The bound", "",
                  f"Within {b['angle_tolerance_deg']:g} deg of the location during each dwell "
                  f"and at the end of each move; during a move at most "
                  f"{b['move_lag_time_s']:g} s of the move behind the desired angle.", "",
                  f"- PID (the study's gains): E_in {_kj(pid['E_in_J'])} kJ; "
                  f"{_phases(bound['pid_excess_by_phase'])}."]
        if "retuned_pid" in bound:
            r = bound["retuned_pid"]
            lines.append(f"- Best PID of the retuning grid ({len(r['tried'])} pairs tried): "
                         f"k = {r['k']:g} 1/rad, Ti = {r['Ti_s']:g} s, E_in "
                         f"{_kj(r['E_in_J'])} kJ; {_phases(r['excess_by_phase'])}.")
        if "tracked_optimum" in bound:
            r = bound["tracked_optimum"]
            lines.append(f"- The optimum fed forward with a PI on the angle's deviation from "
                         f"it (best of {len(r['tried'])} gains: k = {r['k']:g} 1/rad, Ti = "
                         f"{r['Ti_s']:g} s): E_in {_kj(r['E_in_J'])} kJ, largest excess "
                         f"{r['max_excess_deg']:.4f} deg against the "
                         f"{r['allowed_excess_deg']:.3f} deg allowed; "
                         f"{_phases(r['excess_by_phase'])}.")
        if "backed_off" in bound:
            r = bound["backed_off"]
            lines.append(f"- Solved again within the bound tightened by {r['margin_deg']:.3f} deg "
                         f"(to {r['solved_tolerance_deg']:.3f} deg): E_in {_kj(r['E_in_J'])} kJ, "
                         f"its SUNDIALS replay {_kj(r['replay_E_in_J'])} kJ with a largest "
                         f"excess over the stated bound of {r['max_excess_deg']:.4f} deg "
                         f"against the {r['allowed_excess_deg']:.3f} deg allowed; "
                         f"{_phases(r['excess_by_phase'])}.")
        rep = bound["optimum_replay"]
        lines += [f"- The optimum's SUNDIALS replay: largest excess "
                  f"{rep['max_excess_deg']:.4f} deg against the "
                  f"{rep['allowed_excess_deg']:.3f} deg allowed; "
                  f"{_phases(rep['excess_by_phase'])}.",
                  f"- Comparison controller: {bound['comparison_controller']['name']}.",
                  "- The optimum is the bound (the comparison controller keeps the bound "
                  f"and needs no less E_in): {'yes' if bound['bound_holds'] else 'no'}."]
    rounds = summary.get("mesh_refinement")
    if rounds:
        lines += ["", "## Mesh refinement", "",
                  "| round | intervals | cut | IPOPT iterations | E_in [kJ] | replay E_in [kJ] "
                  "| replay's largest excess [deg] |", "|---|---|---|---|---|---|---|"]
        for k, r in enumerate(rounds):
            lines.append(f"| {k} | {r['intervals']} | {r.get('intervals_cut', '-')} | "
                         f"{r['iterations']} | {_kj(r['E_in_J'])} | {_kj(r['replay_E_in_J'])} "
                         f"| {r['replay_max_excess_deg']:.4f} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="a summary.json of hydrocomp optimal-cycle "
                                                 "as Markdown")
    parser.add_argument("summary", type=Path, help="the run's summary.json")
    parser.add_argument("--out", type=Path, default=None, help="write here (default: print)")
    parser.add_argument("--title", default=None, help="the report's heading")
    parser.add_argument("--note", default=None,
                        help="a paragraph under the heading: the command, the commit, the "
                             "machine and the wall time of the run")
    args = parser.parse_args(argv)
    text = report_markdown(json.loads(args.summary.read_text()), title=args.title,
                           note=args.note)
    if args.out is None:
        print(text, end="")
    else:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
