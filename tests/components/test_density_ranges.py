"""One oil, one valid range: every part that declares an oil density accepts the same values."""

from __future__ import annotations

import importlib
import inspect
import math
import pkgutil

import hydrocomp.components as components
from hydrocomp import Component


def density_parameters() -> dict[str, object]:
    found = {}
    for info in pkgutil.iter_modules(components.__path__):
        module = importlib.import_module(f"hydrocomp.components.{info.name}")
        for name, cls in inspect.getmembers(module, inspect.isclass):
            if issubclass(cls, Component) and cls.__module__ == module.__name__:
                declared = cls.declared_parameters()
                if "density" in declared:
                    found[f"{info.name}.{name}"] = declared["density"]
    return found


def test_every_oil_density_has_the_range_of_a_density():
    found = density_parameters()
    # The orifice, the flushing valve and the proportional valve at least.
    assert {"lines.Orifice", "valves.FlushingValve",
            "valves.ProportionalDirectionalValve"} <= set(found), sorted(found)
    for where, p in found.items():
        # Any positive density [kg/m3] is a density; zero or less is not.
        assert (p.unit, p.min, p.min_inclusive, p.max) == ("kg/m3", 0.0, False, math.inf), where
