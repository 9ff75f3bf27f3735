"""``hydrocomp demo``: the swing-drive study end to end, with the thesis's figures beside
ours."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from ..studies.progress import progress_settings
from .swing_study import format_table, run_all


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=Path("out/demo"),
                        help="folder for the summaries, trajectories and plots")
    parser.add_argument("--quiet", action="store_true", help="no progress output")


def run(args: argparse.Namespace) -> int:
    wall = time.perf_counter()
    with progress_settings(quiet=args.quiet):
        report = run_all(args.out)
    print(format_table(report))
    runs = [c for r in report["settings"].values() for c in r["cases"].values()]
    print(f"\n{len(runs)} runs in {time.perf_counter() - wall:.1f} s; files in "
          f"{args.out.resolve()}")
    return 0 if all(c["completed"] for c in runs) else 1
