"""Mutation testing of the FMU's C wrapper (hydrocomp/fmu/templates/*.c) with a fixed list of
operators, on a reproducible sample.

No maintained mutation tool covers C sources that are compiled only at FMU export, so this
applies one textual change at a time to a private copy of the repository and runs the FMU
tests that export and call FMUs there. The operators:

- ``state-mask``: a state-machine check accepts every state (a mode in the mask of
  ``CHECK``, ``hc_allowed`` or ``hc_check_me`` becomes ``M_ANY``);
- ``comparison``: ``<`` and ``<=``, ``>`` and ``>=``, ``==`` and ``!=`` swapped;
- ``status``: an error or discard status returned as OK (``ST_ERROR``, ``ST_DISCARD``,
  ``fmi2Error``, ``fmi3Error`` in a return statement become the OK status);
- ``bool``: ``&&`` and ``||`` swapped.

    python mutation/c_wrapper.py --sample 12 [--json out/c.json] [--min-ratio 0.8]
"""

from __future__ import annotations

import argparse
import json
import os
import random
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "mutation"))
from run import copy_repository, load_config  # noqa: E402

TEMPLATES = "hydrocomp/fmu/templates"
TESTS = ["tests/fmu/test_solver.py", "tests/fmu/test_state_machine.py",
         "tests/fmu/test_cosim_breakpoints.py", "tests/fmu/test_export_instances.py",
         "tests/fmu/test_import_compiled.py"]  # the last for hc_import.c, the import's C route

_MODE = re.compile(r"\bM_(?:INST|INIT|EVENT|CONT|STEP|TERM|ERR)\b")
_COMPARISON = re.compile(r"(?<![<>=!-])(<=|>=|==|!=|<|>)(?![<>=])")
_SWAP = {"<": "<=", "<=": "<", ">": ">=", ">=": ">", "==": "!=", "!=": "=="}
_STATUS = re.compile(r"\b(ST_ERROR|ST_DISCARD|fmi2Error|fmi3Error|fmi2Discard|fmi3Discard)\b")
_OK = {"ST_ERROR": "ST_OK", "ST_DISCARD": "ST_OK", "fmi2Error": "fmi2OK",
       "fmi3Error": "fmi3OK", "fmi2Discard": "fmi2OK", "fmi3Discard": "fmi3OK"}
_BOOL = re.compile(r"&&|\|\|")


@dataclass(frozen=True)
class Mutant:
    path: str
    line: int
    column: int
    operator: str
    original: str
    replacement: str

    @property
    def key(self) -> str:
        return f"{self.path}:{self.line}:{self.operator}:{self.column}"


def _code(line: str) -> bool:
    stripped = line.strip()
    return bool(stripped) and not stripped.startswith(("#", "/*", "*", "//"))


def mutants(root: Path) -> list[Mutant]:
    found = []
    for path in sorted((root / TEMPLATES).glob("*.c")):
        name = path.relative_to(root).as_posix()
        for number, line in enumerate(path.read_text().splitlines(), start=1):
            if not _code(line):
                continue
            code = line.split("/*")[0].split("//")[0]
            if "CHECK(" in code or "hc_allowed(" in code or "hc_check_me(" in code:
                for m in _MODE.finditer(code):
                    found.append(Mutant(name, number, m.start(), "state-mask", m.group(),
                                        "M_ANY"))
            if '"' not in code:  # not inside format strings
                for m in _COMPARISON.finditer(code):
                    found.append(Mutant(name, number, m.start(), "comparison", m.group(),
                                        _SWAP[m.group()]))
            if "return" in code:
                for m in _STATUS.finditer(code):
                    found.append(Mutant(name, number, m.start(), "status", m.group(),
                                        _OK[m.group()]))
            for m in _BOOL.finditer(code):
                found.append(Mutant(name, number, m.start(), "bool", m.group(),
                                    "||" if m.group() == "&&" else "&&"))
    return found


def apply(root: Path, mutant: Mutant) -> str:
    path = root / mutant.path
    lines = path.read_text().splitlines(keepends=True)
    line = lines[mutant.line - 1]
    assert line[mutant.column:].startswith(mutant.original), mutant
    lines[mutant.line - 1] = (line[:mutant.column] + mutant.replacement
                              + line[mutant.column + len(mutant.original):])
    path.write_text("".join(lines))
    return f"{mutant.path}:{mutant.line}: {line.strip()}  ->  {lines[mutant.line - 1].strip()}"


def main(argv: list[str] | None = None) -> int:
    config = load_config()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sample", type=int, default=config["c_wrapper"]["sample"])
    parser.add_argument("--seed", type=int, default=config["seed"])
    parser.add_argument("--min-ratio", type=float, default=None)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    equivalent = config.get("equivalent", {})
    every = mutants(ROOT)
    chosen = sorted(random.Random(f"{args.seed}:c").sample(range(len(every)),
                                                           min(args.sample, len(every))))
    print(f"C wrapper: {len(chosen)} of {len(every)} mutants", flush=True)
    results = []
    for index in chosen:
        mutant = every[index]
        with tempfile.TemporaryDirectory(prefix="hydrocomp_cmutation_") as folder:
            copy = Path(folder)
            copy_repository(copy)
            change = apply(copy, mutant)
            started = time.perf_counter()
            try:
                run = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p",
                                      "no:cacheprovider", *TESTS], cwd=copy,
                                     env={**os.environ, "PYTHONPATH": str(copy),
                                          "PYTHONDONTWRITEBYTECODE": "1"},
                                     capture_output=True, text=True,
                                     timeout=config["timeout"])
                outcome = "survived" if run.returncode == 0 else "killed"
            except subprocess.TimeoutExpired:  # a hang is seen, as Cosmic Ray counts it
                outcome = "killed"
        results.append({**asdict(mutant), "mutant": mutant.key, "change": change,
                        "outcome": outcome,
                        "seconds": round(time.perf_counter() - started, 1)})
        print(f"  {outcome}: {change}", flush=True)
    killed = sum(r["outcome"] == "killed" for r in results)
    live = [r for r in results if r["outcome"] == "survived" and r["mutant"] not in equivalent]
    same = [r for r in results if r["outcome"] == "survived" and r["mutant"] in equivalent]
    counted = killed + len(live)
    ratio = killed / counted if counted else 1.0
    print(f"\nC wrapper: {len(results)} sampled of {len(every)}, {killed} killed, "
          f"{len(live)} survived, {len(same)} equivalent, ratio {ratio:.2f}")
    for r in live:
        print(f"SURVIVED {r['change']}")
    for r in same:
        print(f"equivalent {r['change']}: {equivalent[r['mutant']]}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"mutants": len(every), "killed": killed,
                                         "survived": len(live), "equivalent": len(same),
                                         "kill_ratio": ratio, "results": results},
                                        indent=1))
    return 1 if args.min_ratio is not None and ratio < args.min_ratio else 0


if __name__ == "__main__":
    sys.exit(main())
