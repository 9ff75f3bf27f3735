"""Flattening: from a component hierarchy to one list of variables and equations.

Every component contributes its variables, parameters and equations under hierarchical
names; every connection contributes its connection equations (potentials equal, flows sum
to zero with positive flow into the component, unconnected flows zero; signal values equal,
undriven signal inputs become model inputs). The structural analysis of the result lives in
`hydrocomp.model` and `hydrocomp.structure`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import casadi as ca

from .component import (
    Component,
    Equation,
    ParameterValue,
    TimeTable,
    Variable,
)
from .errors import StructuralError
from .ports import Port, RealInput, RealOutput, SignalPort
from .units import user_stacklevel


class UnconnectedPortWarning(UserWarning):
    """Hydraulic ports or flanges left unconnected when a model is compiled: their flow is
    zero (no flow through a hydraulic port, no torque on a shaft's flange, no force on a
    translational flange), the Modelica convention. Close a port on purpose to say so: a
    hydraulic port with a `Plug`, a shaft's flange with a `FreeEnd`, a translational flange
    with a `ForceSource(force=0)`."""


#: Per port domain: what an unconnected port of it means, and the part of
#: `hydrocomp.components` that closes it on purpose (the warning names only these, so that
#: each domain's hint is a part that exists for that domain).
_CLOSED_BY_DOMAIN = {
    "hydraulic": ("a hydraulic port passes no flow", "a hydraulic port with a Plug"),
    "rotational": ("a shaft's flange carries no torque", "a shaft's flange with a FreeEnd"),
    "translational": ("a translational flange carries no force",
                      "a translational flange with a ForceSource(force=0)"),
}


@dataclass
class VariableInfo:
    """Metadata of one named quantity of a compiled model."""

    name: str
    kind: str  # 'state' | 'algebraic' | 'input' | 'output' | 'parameter' | 'observed'
    unit: str = ""
    description: str = ""
    start: float = 0.0
    nominal: float = 1.0
    min: float = -math.inf
    max: float = math.inf
    min_inclusive: bool = True
    max_inclusive: bool = True
    #: The rated range and the ratings behind it (see `hydrocomp.variables.Variable`).
    rated_min: float = -math.inf
    rated_max: float = math.inf
    rated_min_text: str = ""
    rated_max_text: str = ""
    #: The unit values are shown in (see `hydrocomp.variables.Variable.display_unit`).
    display_unit: str = ""


# ---------------------------------------------------------------------------------- flatten
@dataclass
class FlatSystem:
    """Variables, parameters and equations of a hierarchy, before any elimination."""

    variables: list[Variable]
    parameters: list[ParameterValue]
    equations: list[Equation]
    inputs: list[Variable]
    outputs: list[Variable]
    tables: list[tuple[Variable, TimeTable]]
    names: dict[int, str] = field(default_factory=dict)  # element hash -> full name

    def name_of(self, sym: ca.SX) -> str:
        return self.names.get(sym.element_hash(), sym.name())


def _full_name(var: Variable) -> str:
    owner_path = var.owner.path if var.owner is not None else ""
    return f"{owner_path}.{var.name}" if owner_path else var.name


class _UnionFind:
    def __init__(self) -> None:
        self.parent: dict[int, int] = {}

    def find(self, a: int) -> int:
        self.parent.setdefault(a, a)
        root = a
        while self.parent[root] != root:
            root = self.parent[root]
        while self.parent[a] != root:
            self.parent[a], a = root, self.parent[a]
        return root

    def union(self, a: int, b: int) -> None:
        self.parent[self.find(a)] = self.find(b)


def flatten(root: Component) -> FlatSystem:
    """Collect everything below `root` and generate the connection equations."""
    variables: list[Variable] = []
    parameters: list[ParameterValue] = []
    equations: list[Equation] = []
    names: dict[int, str] = {}
    tables: list[tuple[Variable, TimeTable]] = []
    table_vars: set[int] = set()

    def register(var: Variable) -> None:
        names[var.sym.element_hash()] = _full_name(var)
        variables.append(var)

    for comp in root.walk():
        for var in comp._variables.values():
            register(var)
        for port in comp._ports.values():
            for var in port.variables.values():
                register(var)
        for pv in comp._parameters.values():
            parameters.append(pv)
            names[pv.sym.element_hash()] = pv.path
        equations.extend(comp._equations)
        for signal in comp._tables:
            tables.append((signal.variable, signal.table))
            table_vars.add(id(signal.variable))

    inputs: list[Variable] = []
    outputs: list[Variable] = []

    # Connection sets, one family per level. A port is "inside" (+1) at its owner's parent
    # level and "outside" (-1) at its owner's own level when the owner is a composite. The
    # ports of the root also sit alone at a virtual level above it.
    def connection_sets(level: Component) -> list[list[tuple[Port, int]]]:
        uf = _UnionFind()
        members: dict[int, tuple[Port, int]] = {}
        for child in level._children.values():
            for port in child._ports.values():
                members[id(port)] = (port, +1)
        if level._children:
            for port in level._ports.values():
                members[id(port)] = (port, -1)
        for conn in level._connections:
            for port in conn[1:]:
                uf.union(id(port), id(conn[0]))
        groups: dict[int, list[tuple[Port, int]]] = {}
        for key, item in members.items():
            groups.setdefault(uf.find(key), []).append(item)
        return list(groups.values())

    levels = [connection_sets(level) for level in root.walk()]
    levels.append([[(port, +1)] for port in root._ports.values()])
    unconnected: dict[int, Port] = {}
    for groups in levels:
        for group in groups:
            _connection_equations(group, equations, inputs, outputs)
            if len(group) == 1 and not isinstance(group[0][0], SignalPort):
                unconnected.setdefault(id(group[0][0]), group[0][0])
    # An open end of a node whose other end is connected is closed by meaning, not a slip.
    listed = [p for p in unconnected.values()
              if not any(p.name in ends and any(
                  o in p.owner._ports and id(p.owner._ports[o]) not in unconnected
                  for o in ends if o != p.name)
                  for ends in getattr(p.owner, "one_node_ports", ()))]
    if listed:
        _warn_unconnected(root, listed)
    return FlatSystem(variables, parameters, equations, inputs, outputs, tables, names)


def _warn_unconnected(root: Component, ports: list[Port]) -> None:
    """One `UnconnectedPortWarning` listing every physical port left unconnected."""
    listed = ", ".join(f"{p.path} ({p.domain})" for p in ports)
    them = "them" if len(ports) > 1 else "it"
    count = f"{len(ports)} port{'s' if len(ports) > 1 else ''}"
    # Only the domains listed: a hint for a domain not in the list would be noise.
    domains = list(dict.fromkeys(p.domain for p in ports))
    known = [_CLOSED_BY_DOMAIN[d] for d in domains if d in _CLOSED_BY_DOMAIN]
    meaning = ", ".join([m for m, _ in known]
                        + [f"a {d} port's flow variables are zero"
                           for d in domains if d not in _CLOSED_BY_DOMAIN])
    closing = f", or close {them} on purpose: " + ", ".join(h for _, h in known) if known else ""
    warnings.warn(
        f"{root.label()}: {count} left unconnected, taken as closed ({meaning}): {listed}; "
        f"connect {them}{closing}",
        UnconnectedPortWarning,
        stacklevel=user_stacklevel())


def _connection_equations(group: list[tuple[Port, int]], equations: list[Equation],
                          inputs: list[Variable], outputs: list[Variable]) -> None:
    """Equations of one connection set; undriven signals become inputs, unread ones
    outputs."""
    ports = [p for p, _ in group]
    label_ports = ", ".join(p.path for p in ports)
    where = f"connect({label_ports})" if len(ports) > 1 else f"unconnected {label_ports}"
    first = ports[0]
    if isinstance(first, SignalPort):
        base = first.variables["value"]
        for other in ports[1:]:
            equations.append(Equation(other.value - base.sym, None, f"{where}: value"))
        drivers = [p for p, s in group if (isinstance(p, RealOutput) and s > 0)
                   or (isinstance(p, RealInput) and s < 0)]
        sinks = [p for p, s in group if (isinstance(p, RealInput) and s > 0)
                 or (isinstance(p, RealOutput) and s < 0)]
        if not drivers:
            if not any(isinstance(p, RealInput) for p in ports):
                raise StructuralError(
                    f"signal {label_ports} has no driver: connect a RealOutput to it")
            top = min(ports, key=lambda p: (p.path.count("."), p.path))
            inputs.append(top.variables["value"])
        elif not sinks and isinstance(drivers[0], RealOutput):
            outputs.append(drivers[0].variables["value"])
        return
    for pot in first.potentials:
        base = first.variables[pot.name]
        for other in ports[1:]:
            equations.append(Equation(other.variables[pot.name].sym - base.sym, None,
                                      f"{where}: {pot.name} equal"))
    for flw in first.flows:
        total = sum((s * p.variables[flw.name].sym for p, s in group), ca.SX(0))
        text = "flows sum to zero" if len(ports) > 1 else "flow is zero"
        equations.append(Equation(total, None, f"{where}: {flw.name} {text}"))
