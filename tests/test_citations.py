"""The citation checker (citations/check.py, docs/develop/citations.md).

The repository's own quotations are checked against the thesis's text when it is next to the
checkout (../shared/seed, not part of the product). Every other test runs against the
synthetic excerpt tests/data/citations/thesis.txt: its text, written for these tests in the
layout of the thesis's PDF extraction (table of contents with dot leaders, page-number lines,
a hyphen at a line end, a ligature, curly quotes, a figure whose axis label is broken up), is
the independent source of every expected section and line number below.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CHECKER = ROOT / "citations" / "check.py"
EXCERPT = ROOT / "tests" / "data" / "citations"
THESIS_TEXT = ROOT.parent / "shared" / "seed"

_spec = importlib.util.spec_from_file_location("citations_check", CHECKER)
check = importlib.util.module_from_spec(_spec)
sys.modules["citations_check"] = check
_spec.loader.exec_module(check)


@pytest.fixture(scope="module")
def excerpt() -> check.Thesis:
    return check.load_thesis(EXCERPT)


def run(*args: str | Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(CHECKER), *map(str, args)], capture_output=True,
                          text=True, cwd=ROOT)


@pytest.mark.skipif(not THESIS_TEXT.is_dir(), reason="the thesis's text (../shared/seed next to "
                    "the checkout) is not part of the repository; absent here")
def test_repository_quotations_are_the_thesis_s_text_in_their_sections() -> None:
    result = run(THESIS_TEXT)
    assert result.returncode == 0, result.stdout + result.stderr
    # The work cycle's header alone carries 18 cited quotations (counted in the file), so a
    # checker that found none would not pass here.
    assert int(result.stdout.split()[1]) >= 18, result.stdout


@pytest.mark.skipif(not THESIS_TEXT.is_dir(), reason="the thesis's text (../shared/seed next to "
                    "the checkout) is not part of the repository; absent here")
def test_thesis_sections_and_captions_are_found() -> None:
    thesis = check.load_thesis(THESIS_TEXT)
    ids = [s for s, _ in thesis.sections]
    # The table of contents lists 1.1-6.2: 6, 8, 7, 7, 6 and 2 sections per chapter.
    assert [s for s in ids if "." in s] == (
        [f"1.{i}" for i in range(1, 7)] + [f"2.{i}" for i in range(1, 9)]
        + [f"3.{i}" for i in range(1, 8)] + [f"4.{i}" for i in range(1, 8)]
        + [f"5.{i}" for i in range(1, 7)] + ["6.1", "6.2"])
    # Its lists of figures and tables: 47 figures and 11 tables, each caption in the body.
    assert len([k for k in thesis.captions if k[0] == "Figure"]) == 47
    assert len([k for k in thesis.captions if k[0] == "Table"]) == 11
    assert thesis.captions[("Table", 9)] == "5.5"  # "Table 9. Simulation Initial Conditions"
    assert thesis.captions[("Figure", 6)] == "2.6"  # "Figure 6. Work Cycle Motor Velocity"


def test_excerpt_is_split_at_its_headings(excerpt: check.Thesis) -> None:
    # The excerpt's headings, in order; the contents' dot-leader lines are not headings.
    assert [s for s, _ in excerpt.sections] == [
        "front", "abstract", "1", "1.1", "1.2", "2", "2.1", "2.2", "appendix"]
    # The list of figures names Figure 1 in the front matter; its caption is in 1.2.
    assert excerpt.captions == {("Figure", 1): "1.2", ("Table", 1): "2.1"}
    # The page-number line " 4" inside 2.1's paragraph is dropped.
    assert "applied ten seconds sooner" in excerpt.text_of("2.1")


@pytest.mark.parametrize("quote, cite", [
    ("The pump turns at a constant speed", "sec 1.1"),
    # Only the first letter's case is free.
    ("the pump runs at a fixed speed", "sec 1.2"),
    # A line-end hyphen in the excerpt ("steady-" / "state").
    ("a steady-state leakage model is used", "sec 1.2"),
    # The excerpt's ligature (U+FB03 "ffi") against plain letters.
    ("The efficiency of the pump is highest at full displacement", "sec 1.2"),
    # Curly apostrophe and inner quotes in the excerpt, straight and single here.
    ("The operator's 'best guess' is used", "sec 1.1"),
    # Across the page-number line.
    ("The load was applied ten seconds sooner than planned", "sec 2.1"),
    # Both parts in 2.1, in order.
    ("Both motors fail ... ten seconds sooner", "sec 2.1"),
    ("... seconds sooner than planned", "sec 2.1"),
    ("Load Torque 25 N-m", "Table 1"),
    ("Pump Speed 2000 RPM", "sec 2.1, Table 1"),
    ("Max Pressure 35 MPa", "appendix"),
    ("A variable motor can be more efficient", "sec 2"),
    # The axis label "Pum / p Sp / eed ( / rpm)" read off the figure.
    ("Pump Speed (rpm)", "Fig 1"),
    ("A synthetic abstract", "abstract"),
])
def test_verbatim_quotation_in_its_section_passes(excerpt: check.Thesis, quote: str,
                                                  cite: str) -> None:
    assert check.check_quotation(excerpt, quote, cite) is None


@pytest.mark.parametrize("quote, cite, what", [
    ("The pump turns at a variable speed", "sec 1.1", "not in the thesis"),
    # Case beyond the first letter is verbatim.
    ("The Pump Runs at a fixed speed", "sec 1.2", "not in the thesis"),
    ("seconds sooner than planned", "sec 1.1", "found in sec 2.1, not in sec 1.1"),
    ("Max Pressure 35 MPa", "Table 1", "found in appendix, not in Table 1 (sec 2.1)"),
    ("Pump Speed 2000 RPM", "sec 2.1, sec 2.2", "found in sec 2.1, not in sec 2.2"),
    ("A variable motor can be more efficient", "sec 1", "found in sec 2.2, not in chapter 1"),
    # The axis label is matched loosely only when cited to its figure.
    ("Pump Speed (rpm)", "sec 1.2", "not in the thesis"),
    # One part in 2.1, the other in 2.2 (a sentence of the results joined to the discussion).
    ("fail to reach the top speed ... most likely because the pump reaches its flow limit",
     "sec 2.1", "the ellipsis joins parts not in one section in order: 'fail to reach the top "
     "speed' in sec 2.1; 'most likely because the pump reaches its flow limit' in sec 2.2"),
    ("sooner than planned ... Both motors fail", "sec 2.1",
     "the ellipsis joins parts not in one section in order"),
    ("Both motors fail ... at a variable speed", "sec 2.1",
     "not in the thesis: 'at a variable speed'"),
    ("Both motors fail to reach the top speed", "sec 2.1 and conclusions",
     "citation not understood: 'sec 2.1 and conclusions' is not a location"),
    ("Both motors fail to reach the top speed", "Table 7",
     "citation not understood: the thesis has no Table 7"),
    ("Both motors fail to reach the top speed", "sec 3.1",
     "citation not understood: the thesis has no sec 3.1"),
])
def test_misquotation_or_wrong_location_fails(excerpt: check.Thesis, quote: str, cite: str,
                                              what: str) -> None:
    found = check.check_quotation(excerpt, quote, cite)
    assert found is not None and found.startswith(what), found


def test_uncited_thesis_text_and_attributed_quotations_fail(excerpt: check.Thesis) -> None:
    # Four words of 1.1's text without a location.
    assert check.check_quotation(excerpt, "repeats itself many times", None) == (
        "the thesis's text (sec 1.1) without a citation")
    # A parenthetical that is no location is no citation.
    assert check.check_quotation(excerpt, "repeats itself many times", "see above") == (
        "the thesis's text (sec 1.1) without a citation")
    # Not the thesis's text, but given as its words.
    assert check.check_quotation(excerpt, "motors are always efficient", None, True) == (
        "given as the thesis's words without a citation (not in the thesis)")
    # Neither: an ordinary quoted phrase.
    assert check.check_quotation(excerpt, "motors are always efficient", None) is None
    assert check.check_quotation(excerpt, "steady state", None, True) is None


def test_files_are_read_by_kind_and_report_file_and_line(tmp_path: Path) -> None:
    (tmp_path / "page.md").write_text(
        "# A page\n"
        "\n"
        "The results: both motors \"fail to reach the top speed of the\n"  # line 3
        "cycle\" (sec 2.1), and the load \"was applied ten seconds\n"       # line 4
        "sooner than planned\" (sec 1.1).\n"
        "> The thesis says \"the pump always wins\".\n",                   # line 6
        encoding="utf-8")
    (tmp_path / "module.py").write_text(
        '"""A module.\n'
        "\n"
        'The pump "turns at a constant speed" (sec 1.1).\n'
        '"""\n'
        "\n"
        "X = 1  # an ordinary comment\n"
        "# A comment block: the drives \"fail to reach the top speed\n"  # line 7
        "# of the cycle\" (sec 1.2).\n"
        'MESSAGE = "a text with \\"Max Pressure 35 MPa\\" (Table 1) in it"\n',  # line 9
        encoding="utf-8")
    (tmp_path / "cycle.csv").write_text(
        "# A cycle: \"The cycle repeats itself many times\" (sec 1.1), and\n"
        "# \"a variable motor can be\n"                                   # line 2
        "#   more efficient\" (sec 2.1).\n"
        "time,value\n"
        "0,\"1\"\n",
        encoding="utf-8")
    problems, cited = check.check_paths(check.load_thesis(EXCERPT), [str(tmp_path)])
    # Cited: 2 in the page, 2 in the module, 1 in the message, 2 in the CSV.
    assert cited == 7
    lines = sorted(f"{Path(p.path).name}:{p.line}: {p.what}" for p in problems)
    assert lines == [
        "cycle.csv:2: found in sec 2.2, not in sec 2.1",
        "module.py:7: found in sec 2.1, not in sec 1.2",
        "module.py:9: found in appendix, not in Table 1 (sec 2.1)",
        "page.md:4: found in sec 2.1, not in sec 1.1",
        "page.md:6: given as the thesis's words without a citation (not in the thesis)",
    ]


def test_a_location_before_the_quotation_is_no_citation(tmp_path: Path) -> None:
    (tmp_path / "page.md").write_text(
        'As sec 2.2 puts it, "Neither motor reached".\n'             # line 1: in 2.2, uncited
        'The FMI standard, section 2.1: "the call is ignored".\n'    # another document's
        'The standard\'s words "the call is ignored" (FMI 2.0, section 2.1.8).\n'
        # Line 4: a quotation inside the parenthetical after another one is still checked.
        'A "mode" (the thesis\'s table is "Both motors fail to reach", sec 2.1) or not.\n',
        encoding="utf-8")
    problems, cited = check.check_paths(check.load_thesis(EXCERPT), [str(tmp_path)])
    assert cited == 0
    assert [(p.line, p.what) for p in problems] == [
        (1, "given as the thesis's words without a citation (in sec 2.2)"),
        (4, "the thesis's text (sec 2.1) without a citation")]


def test_command_line_exit_status_and_report(tmp_path: Path) -> None:
    good = tmp_path / "good.md"
    good.write_text('Both motors "fail to reach the top speed" (sec 2.1).\n', encoding="utf-8")
    bad = tmp_path / "bad.md"
    bad.write_text('\nThe pump "turns at a variable speed" (sec 1.1).\n', encoding="utf-8")
    ok = run(EXCERPT, good)
    assert ok.returncode == 0 and "1 cited quotation(s)" in ok.stdout, ok.stdout + ok.stderr
    failed = run(EXCERPT, good, bad)
    assert failed.returncode == 1
    assert failed.stdout.splitlines() == [
        f'{bad}:2: "turns at a variable speed" (sec 1.1): not in the thesis']
    assert run(tmp_path / "absent", good).returncode == 2


def test_the_tests_are_checked_but_not_the_checker_s_own_inputs(excerpt: check.Thesis) -> None:
    assert "tests" in check.DEFAULT_PATHS
    walked = {p.resolve() for p in check.product_files([str(ROOT / "tests")])}
    # The tests' comments quote the thesis (test_swing.py cites sec 5.5 and sec 6.1) ...
    assert (ROOT / "tests" / "library" / "test_swing.py").resolve() in walked
    # ... but this file's quotations are the checker's inputs, wrong on purpose.
    assert Path(__file__).resolve() not in walked
    # Named as a path it is read: against the excerpt its misquotations are found, as the
    # command-line test's "turns at a variable speed" (sec 1.1).
    problems, _ = check.check_paths(excerpt, [__file__])
    assert any(p.quote == "turns at a variable speed" and p.what == "not in the thesis"
               for p in problems), problems
