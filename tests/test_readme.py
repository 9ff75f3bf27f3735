"""The README's lines run: every python block and every command (fenced or inline) is parsed
out of README.md and the documentation's Markdown pages (`DOCUMENTS`) and run, so neither can
drift from the code.

Commands are checked against the CLI's parser in the default run and executed (in a
temporary folder, DIR and the model placeholder filled in); the long studies run under
`slow`. Only the install steps (venv, pip), the test-suite commands themselves and the
documentation's build are not executed here; `.ci/run` runs those. The tutorial's scripts
(docs/tutorial) run when the site is built.
"""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from hydrocomp import cli
from hydrocomp.monitors import PhysicalRangeWarning

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
#: The README and the documentation pages written for the site; docs/model.md and
#: docs/robust.md are the model's and the robust study's documents, cited by the tests.
DOCUMENTS = [README, ROOT / "docs" / "index.md"] + sorted(
    path for folder in ("guide", "explanation", "develop", "reference")
    for path in (ROOT / "docs" / folder).glob("*.md"))
TEXT = "\n".join(path.read_text() for path in DOCUMENTS)

#: Placeholders of the README's commands and what stands in for them here.
PLACEHOLDERS = {"package.module:factory": "hydrocomp.library.excavator:swing_plant"}
#: Commands that take more than a few seconds (the full studies): run under `slow`.
LONG = {"demo", "displacement-table", "robust", "swing", "cross-check", "benchmarks/run.py",
        "benchmarks/engine.py", "sweep", "reconcile"}
#: Commands too long for CI (the optimal-control benchmark solves a 20 s window by two
#: transcriptions, several minutes each), or that need their output (the report of a
#: whole-cycle run's summary.json; tests/library/test_optimal_cycle_report.py renders the
#: kept ones): run under `manual`.
MANUAL = {"benchmarks/optimal_cycle.py", "benchmarks/refine_indicator.py",
          "hydrocomp.library.optimal_cycle_report"}


def is_manual(words: list[str]) -> bool:
    """Whether a command runs beyond CI's budget.

    Besides MANUAL, a whole-cycle ``optimal-cycle`` (no ``--t-end``) solves the 160 s
    cycle on a 0.05 s grid, 3204 intervals, several minutes per run, and the position
    variants refine that grid in up to three more solves, tens of minutes in all (the
    measurements of docs/guide/optimal_control.md).
    """
    if any(w in MANUAL for w in words[:3]):
        return True
    return words[:2] == ["hydrocomp", "optimal-cycle"] and "--t-end" not in words
#: Options added when a command is run here: the README names `--quick` for the benchmarks.
QUICK = {"python benchmarks/run.py": " --quick", "python benchmarks/studies.py": " --quick",
         "python benchmarks/engine.py --out docs/performance.md": " --quick",
         # The reconciliation's smallest design (2 (d + 2) readings) and two calibration
         # steps: the command's whole path in about a minute.
         "hydrocomp reconcile": " --n 2 --max-nfev 2 --executor serial --out out/reconcile",
         "hydrocomp reconcile --n 32": " --n 2 --max-nfev 2 --executor serial "
                                       "--out out/reconcile"}


def fenced_blocks(text: str = TEXT) -> list[tuple[str, str]]:
    """(tag, body) of every fenced block, in order."""
    blocks, tag, body = [], None, []
    for line in text.splitlines():
        if line.startswith("```"):
            if tag is None:
                tag, body = line[3:].strip(), []
            else:
                blocks.append((tag, "\n".join(body) + "\n"))
                tag = None
        elif tag is not None:
            body.append(line)
    return blocks


def python_blocks() -> list[str]:
    return [body for tag, body in fenced_blocks() if tag == "python"]


def python_block_names() -> list[str]:
    """Where each python block is: "docs/guide/events.md python block 1"."""
    names = []
    for path in DOCUMENTS:
        count = sum(tag == "python" for tag, _ in fenced_blocks(path.read_text()))
        names += [f"{path.relative_to(ROOT)} python block {k + 1}" for k in range(count)]
    return names


def commands() -> list[str]:
    """Every command of the README: lines of bash and untagged fences (continuations
    joined, `&&` chains split) and inline code spans that start with hydrocomp or python."""
    found = []
    for tag, block in fenced_blocks():
        if tag not in ("bash", ""):
            continue
        for line in block.replace("\\\n", " ").splitlines():
            found += [part.strip() for part in line.split("&&") if part.strip()]
    found += re.findall(r"`((?:hydrocomp|python) [^`]+)`", TEXT)
    return list(dict.fromkeys(found))


def not_run_here(command: str) -> bool:
    """Install steps, the test suite itself and the documentation's build (`.ci/run`)."""
    return bool(re.match(r"(python3? -m (venv|pytest|sphinx)|\. \.venv|pip )", command))


def argv_of(command: str, folder: Path) -> list[str]:
    command += QUICK.get(command, "")
    for placeholder, value in PLACEHOLDERS.items():
        command = command.replace(placeholder, value)
    words = shlex.split(command)
    out: list[str] = []
    for word in words:
        if word == "NAME":  # hydrocomp describe NAME
            word = "VariableDisplacementPump"
        elif word == "DIR":
            word = str(folder / "DIR")
        elif word.startswith("out/") or out[-1:] == ["--out"]:
            # What a command writes goes to the temporary folder, also where the README
            # names a file of the repository (the benchmark's docs/performance.md): a run
            # here, reduced by QUICK, must not overwrite the page.
            word = str(folder / word)
        elif (ROOT / word).is_file():
            word = str(ROOT / word)
        out.append(word)
    return out


#: Commands whose reduced run (QUICK) another test executes with the same arguments and
#: checks in detail: run there only, so that CI does not spend two minutes on each copy.
_RECONCILE_TEST = ("tests/library/test_reconciliation.py",
                   "test_the_reconcile_command_writes_its_tables_and_report")
RUN_ELSEWHERE = {"hydrocomp reconcile": _RECONCILE_TEST,
                 "hydrocomp reconcile --n 32": _RECONCILE_TEST}


def test_commands_run_elsewhere_are_run_there_with_the_same_arguments():
    for command, (path, name) in RUN_ELSEWHERE.items():
        assert command in commands(), command
        source = (ROOT / path).read_text()
        assert f"def {name}(" in source, (command, path, name)
        # The other test's argument list is the reduced command's, word for word.
        body = source.split(f"def {name}(", 1)[1].split("\ndef ", 1)[0]
        reduced = shlex.split(QUICK[command])
        reduced = [w for w in reduced if not w.startswith("out/")]
        quoted = re.findall(r'"([^"]+)"', body)
        runs = [quoted[k:k + len(reduced)] for k in range(len(quoted))]
        assert reduced in runs, (command, reduced, quoted)


def test_the_readme_has_commands_and_each_is_classified():
    listed = commands()
    assert any(c.startswith("hydrocomp export-fmu") for c in listed)
    assert any(c.startswith("python examples/") for c in listed)
    for command in listed:
        assert command.startswith(("hydrocomp", "python")) or not_run_here(command), command


@pytest.mark.parametrize("command", [c for c in commands() if c.startswith("hydrocomp ")])
def test_each_hydrocomp_command_is_accepted_by_the_cli(command, tmp_path):
    argv = argv_of(command, tmp_path)[1:]
    if len(argv) == 1:  # a mention of a command, "hydrocomp cross-check"
        assert argv[0] in cli.build_parser()._subparsers._group_actions[0].choices
        return
    cli.build_parser().parse_args(argv)  # exits (status 2) on an unknown option


def run_command(command: str, folder: Path) -> subprocess.CompletedProcess:
    argv = argv_of(command, folder)
    if argv[0] == "hydrocomp":
        argv = [sys.executable, "-m", "hydrocomp.cli"] + argv[1:]
    elif argv[0] == "python":
        argv = [sys.executable] + argv[1:]
    return subprocess.run(argv, cwd=folder, capture_output=True, text=True, timeout=1800,
                          env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin",
                               "MPLBACKEND": "Agg", "HOME": str(folder)})


def _runnable() -> list:
    params = []
    for command in commands():
        if not_run_here(command) or command in RUN_ELSEWHERE:
            continue
        words = command.split()
        if command.startswith("hydrocomp ") and len(words) == 2 and words[1] in (
                "cross-check",):
            continue  # a mention; the full cross-check command is in a fenced block
        long = any(w in LONG for w in words[:2]) or words[0] == "python"
        mark = (pytest.mark.manual if is_manual(words)
                else pytest.mark.slow if long else None)
        params.append(pytest.param(command, marks=[mark] if mark else []))
    return params


@pytest.mark.parametrize("command", _runnable())
def test_each_command_runs(command, tmp_path):
    if command.startswith("hydrocomp cross-check"):
        # It checks the FMU the README's export command writes.
        export = next(c for c in commands() if c.startswith("hydrocomp export-fmu"))
        done = run_command(export.replace("out/plant.fmu", "out/swing.fmu"), tmp_path)
        assert done.returncode == 0, done.stderr
    done = run_command(command, tmp_path)
    assert done.returncode == 0, f"{command}\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}"
    assert "Traceback" not in done.stderr


def test_readme_circuit_example(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # it draws out/drive.png
    example = next(b for tag, b in fenced_blocks(README.read_text())
                   if tag == "python" and "circuit = System(" in b)
    # As the README says, the spin-up leaves the 40 MPa peak pressure rating (no relief).
    with pytest.warns(PhysicalRangeWarning, match=r"hose.p reaches 8.9\d*e\+07 Pa .* the "
                                                  r"peak pressure rating of Hose 'hose'"):
        exec(compile(example, "README.md", "exec"), {})
    speed, pressure = (float(v) for v in capsys.readouterr().out.split())
    # Half swash at 2000 rpm into an equal motor: about half the pump speed, less leakage.
    assert speed == pytest.approx(0.5 * 209.44, rel=0.02)
    assert 0.0 < pressure < 35e6
    assert (tmp_path / "out" / "drive.png").stat().st_size > 10_000  # the plot it shows


def test_the_readme_is_short_and_links_only_to_files_that_exist():
    """A newcomer's five minutes: about 200 lines at most; every relative link resolves."""
    text = README.read_text()
    assert len(text.splitlines()) <= 200
    links = re.findall(r"\]\(([^)#]+)\)", text)
    local = [link for link in links if not link.startswith(("http://", "https://"))]
    assert local, "the README links into the documentation"
    missing = [link for link in local if not (ROOT / link).exists()]
    assert not missing, missing


def test_the_documents_hold_the_commands_and_blocks_the_tests_run():
    """The parsed pages are the site's own (a page moved away would silently drop its
    blocks from these tests)."""
    names = {path.relative_to(ROOT).as_posix() for path in DOCUMENTS}
    assert {"docs/guide/fmu_export.md", "docs/guide/optimal_control.md",
            "docs/guide/studies.md", "docs/guide/units.md"} <= names
    assert len(python_blocks()) == len(python_block_names())


@pytest.mark.parametrize("index", range(len(python_blocks())),
                         ids=[name.replace(" ", "_") for name in python_block_names()])
def test_each_python_block_runs(index, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    exec(compile(python_blocks()[index], python_block_names()[index], "exec"), {})


def test_the_describe_output_in_the_readme_is_the_commands(capsys):
    block = next(body for tag, body in fenced_blocks()
                 if tag == "text" and body.startswith("$ hydrocomp describe"))
    command, _, shown = block.partition("\n")
    assert cli.main(shlex.split(command[2:])[1:]) == 0
    assert capsys.readouterr().out == shown
