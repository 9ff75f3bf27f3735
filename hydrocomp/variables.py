"""Symbols of the equations: time, derivatives, variables and equations.

These are the vocabulary that ports and components share; they know nothing of either
beyond the owner each variable or equation records for its name and its error messages.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import casadi as ca


class Owner(Protocol):
    """What a variable, an equation or a port knows of the component it belongs to: its
    hierarchical path and its label for messages (a `hydrocomp.component.Component`)."""

    @property
    def path(self) -> str: ...

    def label(self) -> str: ...

#: The independent variable, time [s]. Components that depend on time use this symbol.
time = ca.SX.sym("time")

# Derivative symbols, keyed by the element hash of the differentiated variable's symbol.
_DERIVATIVES: dict[int, tuple[ca.SX, ca.SX]] = {}


def der(x: ca.SX) -> ca.SX:
    """The time derivative of the variable `x`, for use in equations."""
    if not (x.is_symbolic() and x.is_scalar()):
        raise TypeError(f"der() takes a scalar variable, got the expression {x}")
    key = x.element_hash()
    if key not in _DERIVATIVES:
        _DERIVATIVES[key] = (x, ca.SX.sym(f"der({x.name()})"))
    return _DERIVATIVES[key][1]


def derivative_symbol(x: ca.SX) -> ca.SX | None:
    """The derivative symbol of `x` if `der(x)` has been used, else None."""
    entry = _DERIVATIVES.get(x.element_hash())
    return entry[1] if entry else None


@dataclass(eq=False)
class Variable:
    """A scalar unknown of a component (or of a port)."""

    name: str
    sym: ca.SX
    unit: str = ""
    description: str = ""
    start: float = 0.0
    nominal: float = 1.0
    owner: Owner | None = None
    is_flow: bool = False
    #: The unit values are shown in ("rpm", "bar", "L/min"; Modelica's displayUnit): by
    #: `Component.describe`, by results asked for display units and in an exported FMU's
    #: model description. "" shows them in `unit`. Values are always computed in `unit`.
    display_unit: str = ""
    min: float = -math.inf
    max: float = math.inf
    #: A rated range (a datasheet limit, see `Component.rate`), which the result monitors
    #: check like [min, max] but which is no valid range of the variable; the texts name the
    #: rating behind each bound ("peak pressure rating of VariableDisplacementPump 'pump'").
    rated_min: float = -math.inf
    rated_max: float = math.inf
    rated_min_text: str = ""
    rated_max_text: str = ""

    @property
    def path(self) -> str:
        prefix = self.owner.path if self.owner is not None else ""
        return f"{prefix}.{self.name}" if prefix else self.name


@dataclass(eq=False)
class Equation:
    """A residual ``0 == residual`` and where it came from."""

    residual: ca.SX
    owner: Owner | None
    label: str

    @property
    def origin(self) -> str:
        where = self.owner.path if self.owner is not None and self.owner.path else "<top>"
        return f"{where}: {self.label}"
