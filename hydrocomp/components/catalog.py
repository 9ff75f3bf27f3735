"""``hydrocomp describe``: what a component declares (ports, parameters, signals,
variables), and ``--list`` of the library.

    hydrocomp describe VariableDisplacementPump
    hydrocomp describe --list
    hydrocomp describe mypackage.parts:Valve
"""

from __future__ import annotations

import argparse
import importlib
import sys

from ..component import Component


def library() -> dict[str, type[Component]]:
    """The component classes of `hydrocomp.components`, by name."""
    module = importlib.import_module("hydrocomp.components")
    found = {}
    for name in module.__all__:
        obj = getattr(module, name, None)
        if isinstance(obj, type) and issubclass(obj, Component):
            found[name] = obj
    return dict(sorted(found.items()))


def find_component(target: str) -> type[Component]:
    """A library component by name, or any by ``package.module:Class``; `LookupError`
    naming close matches otherwise."""
    if ":" in target:
        module_name, _, attribute = target.partition(":")
        try:
            obj = getattr(importlib.import_module(module_name), attribute)
        except (ImportError, AttributeError) as exc:
            raise LookupError(f"cannot load {target!r}: {exc}") from None
        if not (isinstance(obj, type) and issubclass(obj, Component)):
            raise LookupError(f"{target!r} is not a Component class")
        return obj
    parts = library()
    if target in parts:
        return parts[target]
    import difflib

    close = difflib.get_close_matches(target, parts, n=3)
    hint = f"; did you mean {', '.join(close)}?" if close else "; see hydrocomp describe --list"
    raise LookupError(f"no component {target!r} in hydrocomp.components{hint}")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("component", nargs="?",
                        help="a name from hydrocomp.components, or package.module:Class")
    parser.add_argument("--list", action="store_true", help="list the library's components")


def run(args: argparse.Namespace) -> int:
    if args.list:
        for name, cls in library().items():
            summary = " ".join((cls.__doc__ or "").strip().split("\n\n")[0].split())
            print(f"{name:28s} {summary[:90]}")
        return 0
    if not args.component:
        print("error: give a component name, or --list", file=sys.stderr)
        return 2
    try:
        cls = find_component(args.component)
    except LookupError as exc:
        print(f"error: {exc.args[0]}", file=sys.stderr)
        return 2
    print(cls.describe())
    return 0
