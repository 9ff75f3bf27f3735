"""Mutation testing of the Python packages on a bounded, reproducible sample, with Cosmic Ray.

For each package in ``[tool.hydrocomp.mutation.packages]`` of pyproject.toml this lists every
mutant Cosmic Ray's operators make of the package's modules, draws a sample of the
configured size with a fixed seed, and for each sampled mutant applies it to a private copy
of the repository and runs the package's tests there (``pytest -x``, so a kill stops at the
first failing test). It prints, per package, the mutants killed, survived and incompetent
(the tests could not run), the kill ratio killed / (killed + survived), and each survivor
with its diff; survivors listed in ``[tool.hydrocomp.mutation.equivalent]`` (an equivalent
mutant: no test can tell it from the original) are shown with their reason and left out of
the ratio.

    python mutation/run.py                       # every package, the configured samples
    python mutation/run.py --package kernel --sample 40 --json out/kernel.json
    python mutation/run.py --min-ratio 0.9       # exit status 1 below this ratio

The targets (``min_ratio`` per package) are printed beside the measured ratios; a sample of
a few mutants per package, as CI draws, measures them only roughly.
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import random
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]


def load_config() -> dict:
    with open(ROOT / "pyproject.toml", "rb") as handle:
        return tomllib.load(handle)["tool"]["hydrocomp"]["mutation"]


def copy_repository(target: Path) -> None:
    """The tracked files (and untracked ones not ignored) of the work tree, so that a mutant
    never touches the developer's files."""
    listed = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT,
                            capture_output=True, text=True, check=True).stdout.split("\n")
    for name in filter(None, listed):
        source = ROOT / name
        if source.is_file():
            (target / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, target / name)


def annotation_spans(module: Path) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """(start, end) positions (line, column) of the module's type annotations."""
    tree = ast.parse(module.read_text())
    spans = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            annotation = node.returns
        elif isinstance(node, (ast.arg, ast.AnnAssign)):
            annotation = node.annotation
        else:
            continue
        if annotation is not None:
            spans.append(((annotation.lineno, annotation.col_offset),
                          (annotation.end_lineno, annotation.end_col_offset)))
    return spans


def mutants(modules: list[Path]) -> list:
    """Every mutant (Cosmic Ray work items) of the modules, in a fixed order, without those
    inside type annotations: every module has ``from __future__ import annotations``, so an
    annotation is never evaluated and its mutants are equivalent by construction."""
    from cosmic_ray.commands import init
    from cosmic_ray.work_db import WorkDB, use_db

    for module in modules:
        assert "from __future__ import annotations" in module.read_text(), module
    with tempfile.TemporaryDirectory() as folder, \
            use_db(str(Path(folder) / "session.sqlite"), WorkDB.Mode.create) as db:
        init(modules, db, {})
        items = list(db.work_items)
    spans = {str(m): annotation_spans(m) for m in modules}

    def in_annotation(item) -> bool:
        m = item.mutations[0]
        return any(a <= tuple(m.start_pos) < b for a, b in spans[str(m.module_path)])

    items = [w for w in items if not in_annotation(w)]
    return sorted(items, key=lambda w: (str(w.mutations[0].module_path),
                                        w.mutations[0].start_pos, w.mutations[0].operator_name,
                                        w.mutations[0].occurrence))


def key(item, root: Path) -> str:
    m = item.mutations[0]
    return (f"{Path(m.module_path).relative_to(root).as_posix()}:{m.start_pos[0]}:"
            f"{m.operator_name}:{m.occurrence}")


def run_package(name: str, spec: dict, sample: int, seed: int, equivalent: dict,
                timeout: float) -> dict:
    from cosmic_ray.mutating import mutate_and_test

    with tempfile.TemporaryDirectory(prefix="hydrocomp_mutation_") as folder:
        copy = Path(folder)
        copy_repository(copy)
        modules = [copy / m for m in spec["modules"]]
        every = mutants(modules)
        chosen = sorted(random.Random(f"{seed}:{name}").sample(range(len(every)),
                                                               min(sample, len(every))))
        # Both cores: a survivor runs its package's whole test list, several minutes on one.
        command = [sys.executable, "-m", "pytest", "-x", "-q", "-n", "2", "-p",
                   "no:cacheprovider", "-p", "no:randomly", *spec["tests"]]
        os.environ["PYTHONPATH"] = str(copy)
        cwd = os.getcwd()
        os.chdir(copy)
        results = []
        try:
            for index in chosen:
                item = every[index]
                started = time.perf_counter()
                result = mutate_and_test(item.mutations, shlex.join(command), timeout)
                outcome = (result.test_outcome.value if result.test_outcome is not None
                           else result.worker_outcome.value)
                results.append({"mutant": key(item, copy), "outcome": outcome,
                                "seconds": round(time.perf_counter() - started, 1),
                                "diff": result.diff or ""})
                print(f"  {name}: {key(item, copy)} {outcome} "
                      f"({results[-1]['seconds']:.0f} s)", flush=True)
        finally:
            os.chdir(cwd)
    killed = sum(r["outcome"] == "killed" for r in results)
    survivors = [r for r in results if r["outcome"] == "survived"]
    equivalents = [r for r in survivors if r["mutant"] in equivalent]
    live = [r for r in survivors if r["mutant"] not in equivalent]
    incompetent = len(results) - killed - len(survivors)
    counted = killed + len(live)
    return {"package": name, "mutants": len(every), "sampled": len(results),
            "killed": killed, "survived": len(live), "equivalent": len(equivalents),
            "incompetent": incompetent,
            "kill_ratio": killed / counted if counted else 1.0,
            "survivors": live, "equivalents": [
                {**r, "reason": equivalent[r["mutant"]]} for r in equivalents],
            "results": results}


def main(argv: list[str] | None = None) -> int:
    config = load_config()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--package", action="append", choices=sorted(config["packages"]),
                        help="only this package (repeatable)")
    parser.add_argument("--sample", type=int, help="mutants per package (default: config)")
    parser.add_argument("--seed", type=int, default=config["seed"])
    parser.add_argument("--min-ratio", type=float, default=None,
                        help="exit with status 1 if a package's kill ratio is below this")
    parser.add_argument("--json", type=Path, help="write the full results here")
    args = parser.parse_args(argv)
    reports = []
    for name in args.package or sorted(config["packages"]):
        spec = config["packages"][name]
        sample = args.sample or spec["sample"]
        print(f"{name}: {sample} mutants of {', '.join(spec['modules'])}", flush=True)
        reports.append(run_package(name, spec, sample, args.seed,
                                   config.get("equivalent", {}), config["timeout"]))
    print("\npackage      mutants  sampled  killed  survived  equivalent  incompetent  ratio"
          "  target")
    for r in reports:
        target = config["packages"][r["package"]]["min_ratio"]
        print(f"{r['package']:<12} {r['mutants']:>7}  {r['sampled']:>7}  {r['killed']:>6}  "
              f"{r['survived']:>8}  {r['equivalent']:>10}  {r['incompetent']:>11}  "
              f"{r['kill_ratio']:.2f}   {target:.2f}"
              f"{'' if r['kill_ratio'] >= target else '  below target'}")
    for r in reports:
        for s in r["survivors"]:
            print(f"\nSURVIVED {s['mutant']}\n{s['diff']}")
        for s in r["equivalents"]:
            print(f"\nequivalent {s['mutant']}: {s['reason']}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(reports, indent=1))
    if args.min_ratio is not None and any(r["kill_ratio"] < args.min_ratio for r in reports):
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
