"""Check every quotation of the thesis in the product against the thesis's text.

Usage::

    python citations/check.py THESIS_DIR [PATH ...]

THESIS_DIR holds the thesis as plain text (``*.txt``, a PDF extraction). PATH are the files or
folders to check; without them, the product files of this checkout (README.md, docs/,
hydrocomp/, examples/) and its tests (tests/; a folder's walk leaves out the checker's own
tests, tests/test_citations.py, whose quotations are wrong on purpose). The convention it
checks is docs/develop/citations.md: a quotation is text in double quotes followed at once by
its location in parentheses, ``"verbatim text" (sec 5.5)``, ``"..." (Table 9)``,
``"..." (sec 2.6, Fig 6)``.

A quotation fails when

- its text is not in the thesis (after normalizing whitespace, line-end hyphenation, ligatures,
  dashes and quote characters of the PDF extraction; only the first letter of each part may
  differ in case),
- the text is in the thesis but not in the cited section (a table or figure cites the section
  that holds its caption), every cited location must hold it,
- an ellipsis ("..." or "…") joins parts that are not all in one section, in order,
- its citation is not understood (``(sec 5.3 and conclusions)``),
- a quoted run of four or more words is the thesis's text but carries no citation,
- a quoted run of three or more words carries no citation in a sentence that names the thesis
  or one of its sections, tables or figures before it (``sec 5.5: the drives "..."``); one
  that names the FMI standard is about that document. Text read off a figure (axis labels,
  legends) is matched without whitespace when cited to the figure, as the extraction breaks
  those labels up.

Output: one line per failing quotation, ``file:line: "quotation" (citation): what is wrong``,
and exit status 1; exit status 0 with a count when all pass; 2 on bad arguments.

The script is independent of the package (standard library only) so that it runs before the
package is installed.
"""

from __future__ import annotations

import argparse
import io
import os
import re
import sys
import tokenize
import unicodedata
from dataclasses import dataclass, field
from pathlib import Path

#: The product files checked by default, relative to the checkout, and the tests (their
#: comments and docstrings quote the thesis as the product does).
DEFAULT_PATHS = ("README.md", "docs", "hydrocomp", "examples", "tests")
#: Files a folder's walk leaves out, relative to the checkout: the checker's own tests, whose
#: quotations are its inputs, wrong on purpose. A file named as a path is read all the same.
SKIP_FILES = ("tests/test_citations.py",)
#: Folders never entered: builds, generated pages, caches, environments.
SKIP_DIRS = {"_build", "generated", "__pycache__", ".venv", ".venv-ci", ".git", "build", "dist"}
#: File kinds read and how their prose is found.
SUFFIXES = {".md", ".py", ".csv", ".rst", ".txt"}
#: A quoted run this long (in words) that is the thesis's text must carry a citation.
UNCITED_MIN_WORDS = 4
#: A quoted run this long in a sentence that names the thesis must carry a citation.
ATTRIBUTED_MIN_WORDS = 3
#: The words that mark a choice no passage makes (quoted where the convention is named).
LABEL = "the library's assumption"

_ELLIPSIS = re.compile(r"\s*(?:\.\s?\.\s?\.|…)\s*")
_QUOTE_CHARS = str.maketrans({c: "'" for c in "\"“”„‟‘’‚‛`´"})
_DASHES = str.maketrans({c: "-" for c in "‐‑‒–—―−"})


def normalize(text: str) -> str:
    """The comparison form of text from either side.

    NFKC folds ligatures (ﬁ -> fi); every quote character becomes ' (the thesis's curly
    apostrophes and inner quotes against the product's straight ones); dashes become -; a
    hyphen at a line end joins its word (``steady-\\nstate`` -> ``steady-state``, as both the
    PDF extraction and a wrapped comment break there); whitespace collapses to one space.
    """
    text = unicodedata.normalize("NFKC", text).translate(_QUOTE_CHARS).translate(_DASHES)
    text = text.replace("\u00ad", "")
    text = re.sub(r"(\w)-\s*\n\s*", r"\1-", text)
    return re.sub(r"\s+", " ", text).strip()


# --------------------------------------------------------------------------- the thesis


_TOC_DOTS = re.compile(r"\.{4,}")
_SECTION_HEADING = re.compile(r"^\s*(\d+)\.(\d+)\s+([A-Z][^\n]*?)\s*$")
_CHAPTER_HEADING = re.compile(r"^\s*Chapter\s+(\d+)\s*$")
_CAPTION = re.compile(r"^\s*(Figure|Table)\s+(\d+)\.\s")
_PAGE_NUMBER = re.compile(r"^\s+(?:\d+|[ivxlc]+)\s*$")
_NAMED_HEADINGS = {"ABSTRACT": "abstract", "APPENDIX": "appendix", "BIBLIOGRAPHY": "bibliography"}


@dataclass
class Thesis:
    """The thesis's text in comparison form, split into sections.

    ``sections`` lists (section id, normalized text) in document order: "front" for the pages
    before the abstract, "abstract", chapter intros by chapter number ("2"), sections as
    "2.6", "appendix". ``captions`` maps ("Figure" | "Table", number) to the id of the section
    that holds the caption.
    """

    sections: list[tuple[str, str]] = field(default_factory=list)
    captions: dict[tuple[str, int], str] = field(default_factory=dict)

    def where(self, part: str, loose: bool = False) -> list[tuple[str, int]]:
        """Every (section id, offset) at which normalized ``part`` occurs.

        ``loose`` compares with all whitespace removed (offsets then count in that form): the
        PDF extraction breaks a figure's axis labels at arbitrary places ("Excavato r P ositio
        n ( rad)"), so text read off a figure is matched that way.
        """
        found = []
        for variant in _first_letter_variants(_squeeze(part) if loose else part):
            for sec, text in self.sections:
                text = _squeeze(text) if loose else text
                start = text.find(variant)
                while start >= 0:
                    found.append((sec, start))
                    start = text.find(variant, start + 1)
        return sorted(set(found))

    def text_of(self, sec: str, loose: bool = False) -> str:
        text = " ".join(text for s, text in self.sections if s == sec)
        return _squeeze(text) if loose else text


def _squeeze(text: str) -> str:
    return re.sub(r"\s+", "", text)


def _first_letter_variants(part: str) -> list[str]:
    # A quotation may start mid-sentence or capitalize a sentence start: only the first
    # letter's case is free, the rest is verbatim.
    if not part or not part[0].isalpha():
        return [part]
    return sorted({part[0].lower() + part[1:], part[0].upper() + part[1:]})


def load_thesis(folder: str | os.PathLike[str]) -> Thesis:
    """Read the thesis's ``*.txt`` files (in name order) from ``folder`` and split them."""
    files = sorted(Path(folder).glob("*.txt"))
    if not files:
        raise FileNotFoundError(f"no thesis text (*.txt) in {folder}")
    lines: list[str] = []
    for path in files:
        lines.extend(path.read_text(encoding="utf-8").splitlines())
    return parse_thesis(lines)


def parse_thesis(lines: list[str]) -> Thesis:
    """Split the thesis's lines into sections at their headings.

    A section heading is a line "N.M Title" without the table of contents' dot leaders; it
    counts only when it comes after the previous heading in numbering order, so that a number
    at a line start inside the text ("0.25 .07857 ...") or a heading repeated out of order is
    not taken for one. "Chapter N" opens the chapter's intro; ABSTRACT and APPENDIX (alone on
    a line) open those parts. Page-number lines (indented digits or roman numerals) are
    dropped, since a sentence that runs over a page break reads through them.
    """
    thesis = Thesis()
    current, chunk = "front", []
    last = (0, 0)
    body_started = False

    def close() -> None:
        thesis.sections.append((current, normalize("\n".join(chunk))))

    for line in lines:
        if _PAGE_NUMBER.match(line):
            continue
        stripped = line.strip()
        heading = None
        if not _TOC_DOTS.search(line):
            m = _SECTION_HEADING.match(line)
            c = _CHAPTER_HEADING.match(line)
            if m and (int(m[1]), int(m[2])) > last and int(m[1]) - last[0] <= 1:
                last = (int(m[1]), int(m[2]))
                heading = f"{m[1]}.{m[2]}"
            elif c and int(c[1]) == last[0] + 1:
                last = (int(c[1]), 0)
                heading = c[1]
            elif stripped in _NAMED_HEADINGS:
                heading = _NAMED_HEADINGS[stripped]
        if heading is not None:
            close()
            current, chunk = heading, []
            body_started = body_started or heading == "1"
        chunk.append(line)
        cap = _CAPTION.match(line)
        if cap and body_started:
            # The last caption line in the body wins: the list of figures comes first, and a
            # wrapped sentence can start with "Figure 47." before the caption itself.
            thesis.captions[(cap[1], int(cap[2]))] = current
    close()
    return thesis


# --------------------------------------------------------------------------- citations


@dataclass(frozen=True)
class Location:
    """One cited place: a section id, or a figure/table (resolved to its section)."""

    kind: str  # "sec", "chapter", "Figure", "Table", "abstract", "appendix"
    ident: str

    def __str__(self) -> str:
        if self.kind == "sec":
            return f"sec {self.ident}"
        if self.kind in ("Figure", "Table", "chapter"):
            return f"{self.kind} {self.ident}"
        return self.kind


_CITE_START = re.compile(
    r"^\s*(?:secs?\b|sec\.|sections?\b|§|tables?\b|figs?\b|figs?\.|figures?\b|chapters?\b"
    r"|ch\.|appendix\b|abstract\b)",
    re.IGNORECASE,
)
_ITEM = re.compile(
    r"^(?P<kind>secs?\.?|sections?|§|tables?|figs?\.?|figures?|chapters?|ch\.)\s*"
    r"(?P<nums>\d+(?:\.\d+)?(?:\s*(?:-|–|,|and|&)\s*\d+(?:\.\d+)?)*)$"
    r"|^(?P<named>appendix|abstract)$",
    re.IGNORECASE,
)


def is_citation(paren: str) -> bool:
    """Whether a parenthetical right after a quotation is meant as a thesis location."""
    return bool(_CITE_START.match(paren))


def parse_citation(paren: str) -> list[Location]:
    """The locations of ``sec 5.5, Table 9; Figs 6-7``; ValueError when a part is not one.

    Items are separated by "," or ";"; a kind applies to the numbers after it
    ("Figs 6-7", "Tables 2, 3"; a range of figures or tables is expanded).
    """
    locations: list[Location] = []
    kind = None
    for raw in re.split(r"\s*;\s*|\s*,\s*(?=[A-Za-z§])", paren.strip()):
        item = raw.strip()
        m = _ITEM.match(item)
        if m is None:
            raise ValueError(f"{item!r} is not a location (sec N.M, Table N, Fig N, appendix)")
        if m["named"]:
            locations.append(Location(m["named"].lower(), ""))
            continue
        word = m["kind"].lower().rstrip(".s")
        kind = {"sec": "sec", "section": "sec", "§": "sec", "table": "Table", "fig": "Figure",
                "figure": "Figure", "chapter": "chapter", "ch": "chapter"}[word]
        for piece in re.split(r"\s*(?:,|and|&)\s*", m["nums"]):
            bounds = re.split(r"\s*[-–]\s*", piece)
            if kind in ("Figure", "Table") and len(bounds) == 2:
                lo, hi = int(bounds[0]), int(bounds[1])
                if not lo <= hi:
                    raise ValueError(f"{item!r}: range {piece} runs backwards")
                locations.extend(Location(kind, str(n)) for n in range(lo, hi + 1))
            elif len(bounds) == 1:
                number = bounds[0]
                if kind == "sec" and "." not in number:
                    locations.append(Location("chapter", number))
                else:
                    locations.append(Location(kind, number))
            else:
                raise ValueError(f"{item!r}: a range of sections is not one location")
    return locations


def sections_of(location: Location, thesis: Thesis) -> set[str]:
    """The section ids that ``location`` stands for; ValueError when the thesis has none."""
    if location.kind == "sec":
        ids = {location.ident}
    elif location.kind == "chapter":
        ids = {s for s, _ in thesis.sections if s == location.ident
               or s.startswith(location.ident + ".")}
    elif location.kind in ("Figure", "Table"):
        sec = thesis.captions.get((location.kind, int(location.ident)))
        ids = {sec} if sec else set()
    else:
        ids = {location.kind}
    known = {s for s, _ in thesis.sections}
    if not ids & known:
        raise ValueError(f"the thesis has no {location}")
    return ids & known


# --------------------------------------------------------------------------- product text


@dataclass
class Chunk:
    """Prose from one file: its lines (prefixes such as ``#`` removed) and their numbers."""

    path: str
    lines: list[tuple[int, str]]

    @property
    def text(self) -> str:
        return "\n".join(text for _, text in self.lines)

    def line_at(self, offset: int) -> int:
        return self.lines[self.text.count("\n", 0, offset)][0]


def _comment_text(line: str) -> str:
    return re.sub(r"^\s*#+ ?", "", line).rstrip()


def chunks_of_python(path: str, source: str) -> list[Chunk]:
    """Comment blocks and string literals (docstrings, messages) of a Python file."""
    chunks: list[Chunk] = []
    block: list[tuple[int, str]] = []
    strings: list[tuple[int, str]] = []
    last_comment = last_string = -10
    try:
        tokens = list(tokenize.generate_tokens(io.StringIO(source).readline))
    except (tokenize.TokenError, SyntaxError, IndentationError):
        return [Chunk(path, list(enumerate(source.splitlines(), start=1)))]
    for tok in tokens:
        if tok.type == tokenize.COMMENT:
            if tok.start[0] != last_comment + 1 and block:
                chunks.append(Chunk(path, block))
                block = []
            block.append((tok.start[0], _comment_text(tok.string)))
            last_comment = tok.start[0]
        elif tok.type == tokenize.STRING:
            body = re.sub(r"^[A-Za-z]*('''|\"\"\"|'|\")", "", tok.string)
            body = re.sub(r"('''|\"\"\"|'|\")$", "", body)
            if not re.match(r"^[A-Za-z]*[rR]", tok.string):
                # An escaped quote in a literal is a quote of the text.
                body = body.replace('\\"', '"').replace("\\'", "'")
            # Implicitly joined literals ("part one " "part two") on consecutive lines are
            # one text: a quotation may run across them.
            if tok.start[0] > last_string + 1 and strings:
                chunks.append(Chunk(path, strings))
                strings = []
            first = tok.start[0]
            strings.extend((first + i, text.strip()) for i, text in enumerate(body.split("\n")))
            last_string = tok.end[0]
        elif tok.type not in (tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT,
                              tokenize.OP) and strings:
            chunks.append(Chunk(path, strings))
            strings = []
            last_string = -10
    for rest in (block, strings):
        if rest:
            chunks.append(Chunk(path, rest))
    return chunks


def chunks_of(path: str, source: str) -> list[Chunk]:
    """The prose of one file, by kind: Python by tokens, CSV by its ``#`` lines, text whole."""
    if path.endswith(".py"):
        return chunks_of_python(path, source)
    lines = list(enumerate(source.splitlines(), start=1))
    if path.endswith(".csv"):
        comments = [(n, _comment_text(t)) for n, t in lines if t.lstrip().startswith("#")]
        return [Chunk(path, comments)]
    # Markdown: indentation and block-quote markers are layout, not text.
    return [Chunk(path, [(n, re.sub(r"^\s*(?:>\s?)*", "", t).rstrip()) for n, t in lines])]


# A quotation: the nearest pair of double quotes (straight or curly), then optionally the
# parenthetical right after it; a parenthetical holding a quotation is not consumed with the
# one before it, so that its own quotation is checked.
_QUOTATION = re.compile(
    r"(?P<open>[\"“])(?P<quote>[^\"“”]+?)(?P<close>[\"”])"
    r"(?P<cite>[ \t]*\n?[ \t]*\((?P<paren>[^()\"“”]*(?:\([^()\"“”]*\)[^()\"“”]*)*)\))?"
)


@dataclass(frozen=True)
class Problem:
    path: str
    line: int
    quote: str
    cite: str
    what: str

    def __str__(self) -> str:
        quote = re.sub(r"\s+", " ", self.quote).strip()
        cite = f" ({self.cite})" if self.cite else ""
        return f'{self.path}:{self.line}: "{quote}"{cite}: {self.what}'


def _parts(quote: str) -> list[str]:
    return [p for p in (normalize(x) for x in _ELLIPSIS.split(normalize(quote))) if p]


def _in_order(thesis: Thesis, parts: list[str], section: str, loose: bool = False) -> bool:
    text = thesis.text_of(section, loose)
    pos = 0
    for part in parts:
        part = _squeeze(part) if loose else part
        hits = [text.find(v, pos) for v in _first_letter_variants(part)]
        hits = [h for h in hits if h >= 0]
        if not hits:
            return False
        pos = min(hits) + len(part)
    return True


def _names(sections: set[str] | list[str]) -> str:
    def key(s: str) -> tuple:
        return tuple(int(x) if x.isdigit() else 99 for x in s.split("."))

    return ", ".join(("sec " + s) if s[0].isdigit() else s for s in sorted(set(sections), key=key))


def check_quotation(thesis: Thesis, quote: str, paren: str | None,
                    attributed: bool = False) -> str | None:
    """What is wrong with one quotation and its citation, or None when it holds.

    ``attributed``: the sentence before the quotation names the thesis, so the quotation is
    given as the thesis's words and must carry a citation even when it is not the thesis's
    text.
    """
    parts = _parts(quote)
    if paren is None or not is_citation(paren):
        words = normalize(quote).split()
        hits = thesis.where(parts[0]) if len(parts) == 1 else []
        if len(words) >= UNCITED_MIN_WORDS and hits:
            return f"the thesis's text ({_names([s for s, _ in hits])}) without a citation"
        if attributed and len(words) >= ATTRIBUTED_MIN_WORDS and " ".join(words) != LABEL:
            found = f"in {_names([s for s, _ in hits])}" if hits else "not in the thesis"
            return f"given as the thesis's words without a citation ({found})"
        return None
    try:
        locations = parse_citation(paren)
        cited = [sections_of(loc, thesis) for loc in locations]
    except ValueError as err:
        return f"citation not understood: {err}"
    if not parts:
        return "empty quotation"
    # Text read off a figure (its axes and legend) is matched without whitespace.
    loose = any(loc.kind == "Figure" for loc in locations)
    found_each = [{s for s, _ in thesis.where(p, loose)} for p in parts]
    for part, found in zip(parts, found_each):
        if not found:
            return f"not in the thesis: {part!r}" if len(parts) > 1 else "not in the thesis"
    common = set.intersection(*found_each)
    ordered = {s for s in common if _in_order(thesis, parts, s, loose)}
    if len(parts) > 1 and not ordered:
        where = "; ".join(f"{p!r} in {_names(f)}" for p, f in zip(parts, found_each))
        return f"the ellipsis joins parts not in one section in order: {where}"
    for loc, ids in zip(locations, cited):
        if not ids & ordered:
            return f"found in {_names(ordered)}, not in {loc} ({_names(ids)})" if loc.kind in (
                "Figure", "Table") else f"found in {_names(ordered)}, not in {loc}"
    return None


_SENTENCE_END = re.compile(r"(?:[.!?]\s|\n\s*\n)")
_NAMES_THESIS = re.compile(r"\bthesis\b|\bCoombs\b", re.IGNORECASE)
_NAMES_LOCATION = re.compile(r"(?:\bsecs?\.?|\bsections?|§|\bTables?|\bFigs?\.?|\bFigures?)\s*\d",
                             re.IGNORECASE)
# Another document's sections (the FMI standard's) are no thesis locations.
_NAMES_OTHER = re.compile(r"\bFMI\b|\bstandard\b|\bspecification\b|\bRFC\b")


def _attributed(text: str, start: int) -> bool:
    """Whether the sentence that a quotation at ``start`` stands in names the thesis or one of
    its sections, tables or figures before the quotation."""
    before = text[max(0, start - 400):start]
    ends = list(_SENTENCE_END.finditer(before))
    sentence = before[ends[-1].end():] if ends else before
    if _NAMES_THESIS.search(sentence):
        return True
    return bool(_NAMES_LOCATION.search(sentence)) and not _NAMES_OTHER.search(sentence)


def check_chunks(thesis: Thesis, chunks: list[Chunk]) -> tuple[list[Problem], int]:
    """The problems in ``chunks`` and the number of cited quotations checked."""
    problems: list[Problem] = []
    cited = 0
    for chunk in chunks:
        text = chunk.text
        for m in _QUOTATION.finditer(text):
            paren = m["paren"]
            cited += paren is not None and is_citation(paren)
            is_cited = paren is not None and is_citation(paren)
            what = check_quotation(thesis, m["quote"], paren, _attributed(text, m.start()))
            if what:
                cite = re.sub(r"\s+", " ", paren) if is_cited else ""
                problems.append(Problem(chunk.path, chunk.line_at(m.start()), m["quote"], cite,
                                        what))
    return problems, cited


def product_files(paths: list[str]) -> list[Path]:
    """The files under ``paths`` (files or folders) whose kind is read, in a stable order."""
    files: list[Path] = []
    checkout = Path(__file__).resolve().parent.parent
    skipped = {(checkout / f).resolve() for f in SKIP_FILES}
    for p in map(Path, paths):
        if p.is_file():
            files.append(p)
            continue
        if not p.is_dir():
            raise FileNotFoundError(f"no file or folder {p}")
        for root, dirs, names in os.walk(p):
            dirs[:] = sorted(d for d in dirs if d not in SKIP_DIRS and not d.startswith("."))
            files.extend(Path(root, n) for n in sorted(names) if Path(n).suffix in SUFFIXES
                         and Path(root, n).resolve() not in skipped)
    return files


def check_paths(thesis: Thesis, paths: list[str]) -> tuple[list[Problem], int]:
    problems: list[Problem] = []
    cited = 0
    for path in product_files(paths):
        source = path.read_text(encoding="utf-8")
        found, n = check_chunks(thesis, chunks_of(str(path), source))
        problems.extend(found)
        cited += n
    return problems, cited


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("thesis", help="folder with the thesis's text (*.txt)")
    parser.add_argument("paths", nargs="*", help="files or folders to check (default: the "
                        "product files of this checkout)")
    args = parser.parse_args(argv)
    try:
        thesis = load_thesis(args.thesis)
    except FileNotFoundError as err:
        print(f"citations: {err}", file=sys.stderr)
        return 2
    paths = args.paths
    if not paths:
        root = Path(__file__).resolve().parent.parent
        paths = [str(root / p) for p in DEFAULT_PATHS if (root / p).exists()]
        os.chdir(root)
        paths = [os.path.relpath(p) for p in paths]
    try:
        problems, cited = check_paths(thesis, paths)
    except FileNotFoundError as err:
        print(f"citations: {err}", file=sys.stderr)
        return 2
    for problem in problems:
        print(problem)
    if problems:
        print(f"citations: {len(problems)} quotation(s) wrong of {cited} cited", file=sys.stderr)
        return 1
    print(f"citations: {cited} cited quotation(s) found in their sections")
    return 0


if __name__ == "__main__":
    sys.exit(main())
