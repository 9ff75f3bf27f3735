"""Sphinx extension of the hydrocomp documentation.

- **Docstrings in Markdown.** hydrocomp's docstrings are written in the Markdown a reader
  sees in an editor or in ``help()``: `name` for code, ``# Parameters`` headings with ``-``
  lists under them (as ModelingToolkitStandardLibrary writes them), pipe tables, and Google
  sections (``Args:``, ``Returns:``) that napoleon reads. `markdown_docstring` turns that
  Markdown into the reStructuredText autodoc expects before napoleon runs, so the sources
  stay as they are.
- **The component catalogue.** The ``component-catalogue`` directive prints
  ``describe()`` of every component class of `hydrocomp.components`, grouped by module,
  so the catalogue is the library's own account of itself and cannot drift from it.
- **The command line.** The ``cli-help`` directive prints the ``--help`` of every
  ``hydrocomp`` subcommand from the parser itself.
- **The performance table.** ``docs/performance.md`` is written by ``benchmarks/engine.py``;
  the ``optional-include`` directive includes it where it exists and says how to make it
  where it does not, so the site builds on a fresh clone.
"""

from __future__ import annotations

import importlib
import re
from pathlib import Path

from docutils import nodes
from docutils.parsers.rst import Directive, directives
from docutils.statemachine import StringList
from sphinx import addnodes
from sphinx.application import Sphinx
from sphinx.util.docutils import SphinxDirective

# A single-backtick span that is not part of a double-backtick one nor a role (:class:`x`).
_CODE_SPAN = re.compile(r"(?<![`:\w])`([^`\n]+)`(?![`_])")
_HEADING = re.compile(r"^(\s*)#{1,6} (\S.*)$")
_LIST_ITEM = re.compile(r"^\s*(?:[-*+]|\d+\.) ")
_TABLE_ROW = re.compile(r"^\s*\|.*\|\s*$")
_GOOGLE_SECTION = re.compile(r"^\s*(Args|Arguments|Parameters|Returns|Yields|Raises|"
                             r"Attributes|Examples?|Notes?|Warns|See Also|Keyword Args):\s*$")


def _inline(text: str) -> str:
    """Markdown inline code as reStructuredText literals; a bar outside code escaped (a
    ``|x|`` would otherwise be read as a substitution reference)."""
    parts = re.split(r"(``[^`]+``)", _CODE_SPAN.sub(r"``\1``", text))
    for k in range(0, len(parts), 2):
        parts[k] = parts[k].replace("|", r"\|")
    for k in range(1, len(parts), 2):
        # A literal must end before a space or punctuation: ``TimeTable``\ s.
        if k + 1 < len(parts) and re.match(r"\w", parts[k + 1]):
            parts[k] += "\\ "
    return "".join(parts)


def markdown_lines(lines: list[str]) -> list[str]:
    """The reStructuredText of a Markdown docstring (see the module's docstring)."""
    out: list[str] = []
    k = 0
    in_literal = False
    literal_indent = 0
    while k < len(lines):
        line = lines[k]
        stripped = line.strip()
        indent = len(line) - len(line.lstrip())
        if in_literal:
            # A literal block (after ``::``) runs while lines are blank or indented deeper.
            if stripped and indent <= literal_indent:
                in_literal = False
            else:
                out.append(line)
                k += 1
                continue
        if stripped.startswith("```"):
            # A fenced block becomes a code block.
            language = stripped[3:].strip() or "text"
            out += ["", " " * indent + f".. code-block:: {language}", ""]
            k += 1
            while k < len(lines) and not lines[k].strip().startswith("```"):
                out.append("    " + lines[k])
                k += 1
            out.append("")
            k += 1
            continue
        if _TABLE_ROW.match(line):
            # A pipe table: its first row the header, the |---| row dropped.
            rows = []
            while k < len(lines) and _TABLE_ROW.match(lines[k]):
                cells = [cell.strip() for cell in lines[k].strip()[1:-1].split("|")]
                if not all(re.fullmatch(r":?-+:?", cell) for cell in cells):
                    rows.append(cells)
                k += 1
            pad = " " * indent
            out += ["", f"{pad}.. list-table::", f"{pad}   :header-rows: 1", ""]
            for cells in rows:
                out += [f"{pad}   * - {_inline(cells[0])}"]
                out += [f"{pad}     - {_inline(cell)}" for cell in cells[1:]]
            out.append("")
            continue
        heading = _HEADING.match(line)
        if heading:
            out += ["", f"{heading.group(1)}.. rubric:: {heading.group(2)}", ""]
            k += 1
            # An indented block right under a heading is Markdown's code block.
            if k < len(lines) and len(lines[k]) - len(lines[k].lstrip()) > indent \
                    and lines[k].strip():
                out += [" " * indent + "::", ""]
                in_literal = True
                literal_indent = indent
            continue
        numbered = re.match(r"^(\s*)(\d+)\. (.*)$", line)
        if numbered:
            # Numbers kept as written (a docstring may number out of order): a bullet.
            line = f"{numbered.group(1)}- {numbered.group(2)}\\. {numbered.group(3)}"
            stripped = line.strip()
        if (_LIST_ITEM.match(line) and out and out[-1].strip()
                and not _LIST_ITEM.match(out[-1]) and not out[-1].startswith(" " * (indent + 1))
                and not _GOOGLE_SECTION.match(out[-1])):
            out.append("")  # reStructuredText needs a blank line before a list
        converted = _inline(line)
        if stripped.endswith("::"):
            in_literal = True
            literal_indent = indent
            out.append(line)  # the text before a literal block is left as written
            # Dedenting a docstring whose only indented lines are the literal block leaves
            # it flush with its introduction: indent it again, up to the next blank line.
            j = k + 1
            while j < len(lines) and not lines[j].strip():
                j += 1
            if j < len(lines) and len(lines[j]) - len(lines[j].lstrip()) <= indent:
                out += lines[k + 1:j]
                while j < len(lines) and lines[j].strip():
                    out.append("    " + lines[j])
                    j += 1
                k = j
                in_literal = False
                continue
        else:
            out.append(converted)
        k += 1
    # A list followed directly by unindented text also needs a blank line between them.
    fixed: list[str] = []
    in_list_at: int | None = None
    for line in out:
        stripped = line.strip()
        indent = len(line) - len(line.lstrip())
        if _LIST_ITEM.match(line):
            in_list_at = indent
        elif not stripped:
            in_list_at = None
        elif in_list_at is not None and indent <= in_list_at:
            fixed.append("")
            in_list_at = None
        fixed.append(line)
    return fixed


def markdown_docstring(app: Sphinx, what: str, name: str, obj: object, options: dict,
                       lines: list[str]) -> None:
    lines[:] = markdown_lines(lines)


def skip_parameter_declarations(app: Sphinx, what: str, name: str, obj: object, skip: bool,
                                options: dict) -> bool | None:
    """A component's `Parameter` declarations are listed in its docstring and its
    catalogue entry; as attributes they would each repeat `Parameter`'s own docstring."""
    from hydrocomp import Parameter

    return True if isinstance(obj, Parameter) else None


class ComponentCatalogue(SphinxDirective):
    """``describe()`` of each component class, one section per module of
    `hydrocomp.components`, in the order of `MODULES`."""

    has_content = False

    MODULES = {
        "machines": "Pumps and motors",
        "lines": "Lines, valves and hydraulic sources",
        "valves": "Closed-circuit valves",
        "accumulators": "Accumulators",
        "mechanics": "Mechanics and mechanical sensors",
        "translational": "Translational mechanics",
        "cylinders": "Cylinders",
        "prime_movers": "Prime movers",
        "sources": "Sources and signal blocks",
        "control": "Controllers",
        "control_tables": "Look-up tables",
    }

    def run(self) -> list[nodes.Node]:
        catalog = importlib.import_module("hydrocomp.components.catalog")
        classes = catalog.library()
        by_module: dict[str, list[str]] = {}
        for name, cls in classes.items():
            by_module.setdefault(cls.__module__.rsplit(".", 1)[-1], []).append(name)
        unknown = set(by_module) - set(self.MODULES)
        if unknown:
            raise self.error(f"component-catalogue: no section for the modules {unknown}; "
                             "add them to ComponentCatalogue.MODULES")
        result: list[nodes.Node] = []
        for module, title in self.MODULES.items():
            names = by_module.get(module, [])
            if not names:
                continue
            section = nodes.section(ids=[nodes.make_id(f"catalogue-{module}")])
            section += nodes.title(text=f"{title} (hydrocomp.components.{module})")
            for name in names:
                cls = classes[name]
                entry = nodes.section(ids=[nodes.make_id(f"catalogue-{name}")])
                entry += nodes.title(text=name)
                target = f"{cls.__module__}.{name}"
                reference = addnodes.pending_xref(
                    "", nodes.literal(target, target), refdomain="py", reftype="class",
                    reftarget=target, refexplicit=True, refwarn=True)
                entry += nodes.paragraph("", "", nodes.Text("API: "), reference)
                summary, _, table = cls.describe().partition("\n")
                # The first line is "Name: summary"; the summary reads as a sentence.
                entry += nodes.paragraph(text=summary.partition(": ")[2])
                table = table.strip("\n")
                entry += nodes.literal_block(table, table, language="text")
                section += entry
            result.append(section)
        return result


class CliHelp(SphinxDirective):
    """``hydrocomp --help`` and the ``--help`` of each subcommand, from the parser itself."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        import os

        cli = importlib.import_module("hydrocomp.cli")
        # argparse wraps to the terminal's width: a fixed one, whatever builds the site.
        previous = os.environ.get("COLUMNS")
        os.environ["COLUMNS"] = "92"
        try:
            parser = cli.build_parser()
            result: list[nodes.Node] = []
            text = parser.format_help()
            result.append(nodes.literal_block(text, text, language="text"))
            subparsers = parser._subparsers._group_actions[0].choices
            for name, subparser in subparsers.items():
                section = nodes.section(ids=[nodes.make_id(f"cli-{name}")])
                section += nodes.title(text=f"hydrocomp {name}")
                text = subparser.format_help()
                section += nodes.literal_block(text, text, language="text")
                result.append(section)
        finally:
            if previous is None:
                os.environ.pop("COLUMNS", None)
            else:
                os.environ["COLUMNS"] = previous
        return result


class OptionalInclude(Directive):
    """Include a Markdown file relative to this document if it exists; otherwise a note
    with the directive's content."""

    required_arguments = 1
    has_content = True
    option_spec = {"heading-offset": directives.nonnegative_int}

    def run(self) -> list[nodes.Node]:
        env = self.state.document.settings.env
        source = Path(env.doc2path(env.docname)).parent / self.arguments[0]
        if source.is_file():
            env.note_dependency(str(source))
            text = source.read_text()
            offset = self.options.get("heading-offset", 0)
            if offset:
                text = re.sub(r"(?m)^(#+) ", lambda m: "#" * (len(m.group(1)) + offset) + " ",
                              text)
            container = nodes.container()
            # In a MyST page the nested parse reads Markdown.
            self.state.nested_parse(StringList(text.splitlines(), source=str(source)),
                                    0, container)
            return container.children
        note = nodes.note()
        self.state.nested_parse(self.content, self.content_offset, note)
        return [note]


def _dump(app: Sphinx, what: str, name: str, obj: object, options: dict,
          lines: list[str]) -> None:
    """With HYDROCOMP_DOCS_DUMP=FILE, append each docstring as reStructuredText (after the
    conversion and napoleon) with line numbers: docutils' warnings give the line there."""
    import os

    target = os.environ.get("HYDROCOMP_DOCS_DUMP")
    if target:
        with open(target, "a") as fh:
            fh.write(f"===== {name}\n")
            fh.writelines(f"{k + 1:3d} {line}\n" for k, line in enumerate(lines))


def setup(app: Sphinx) -> dict:
    # Before napoleon (priority 500), which reads the Google sections the conversion keeps.
    app.connect("autodoc-process-docstring", markdown_docstring, priority=400)
    # Last, to show what docutils is given.
    app.connect("autodoc-process-docstring", _dump, priority=900)
    app.connect("autodoc-skip-member", skip_parameter_declarations)
    app.add_directive("component-catalogue", ComponentCatalogue)
    app.add_directive("optional-include", OptionalInclude)
    app.add_directive("cli-help", CliHelp)
    return {"parallel_read_safe": True, "parallel_write_safe": True, "version": "1"}
