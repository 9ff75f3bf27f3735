"""Random valid circuits from the component library, as plain data (a `CircuitSpec`) that
hypothesis can draw and shrink, that builds a `System`, and that prints itself as a runnable
Python program.

Validity by construction, on the merged nodes (ports joined by connections, by hoses whose
two ends share one pressure, by flow sensors, by inertias whose two flanges share one speed,
by torque sensors; gears tie speeds of two merged flange nodes rigidly):

- every merged hydraulic node has a storage (volume or hose) or exactly one pressure source
  (a node with both is a clamped storage: index reduction), except junctions between two
  orifices, whose pressure a nonlinear flow balance determines;
- every rigid mechanical body (flange nodes tied by inertias, sensors and gears) has an
  inertia or exactly one prescribed speed (a speed source or a fixed support; both together
  is again index reduction); gears never close a loop;
- no two-port element that would leave a pressure undetermined on a dangling port (valves
  and machines always have both ports connected).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

from hypothesis import strategies as st

import hydrocomp.components as parts
from hydrocomp import System


@dataclass
class Part:
    cls: str
    name: str
    params: dict[str, float] = field(default_factory=dict)


@dataclass(repr=False)
class CircuitSpec:
    """Parts, connection sets (lists of "part.port") and input values of a circuit."""

    parts: list[Part] = field(default_factory=list)
    connections: list[list[str]] = field(default_factory=list)
    inputs: dict[str, float] = field(default_factory=dict)

    def build(self) -> System:
        s = System("random")
        for p in self.parts:
            s.add(getattr(parts, p.cls)(p.name, **p.params))
        for ports in self.connections:
            if len(ports) > 1:
                s.connect(*[_port(s, ref) for ref in ports])
        return s

    def features(self) -> Counter:
        c = Counter(p.cls for p in self.parts)
        c["parts"] = len(self.parts)
        return c

    def to_python(self) -> str:
        """A program that builds, compiles and evaluates this circuit."""
        classes = sorted({p.cls for p in self.parts})
        lines = ["from hydrocomp import System, compile",
                 f"from hydrocomp.components import {', '.join(classes)}", "",
                 's = System("random")']
        for p in self.parts:
            args = "".join(f", {k}={v!r}" for k, v in p.params.items())
            lines.append(f"s.add({p.cls}({p.name!r}{args}))")
        for ports in self.connections:
            if len(ports) > 1:
                lines.append(f"s.connect({', '.join('s.' + r for r in ports)})")
        lines += ["model = compile(s)", f"inputs = {self.inputs!r}", "print(model)"]
        return "\n".join(lines)

    def __repr__(self) -> str:
        return "\n" + self.to_python() + "\n"


def _port(system: System, ref: str):
    name, port = ref.split(".")
    return getattr(getattr(system, name), port)


class _Nodes:
    """Connection sets with a union-find of what shares one potential."""

    def __init__(self) -> None:
        self.ports: list[list[str]] = []
        self.parent: list[int] = []

    def new(self) -> int:
        self.ports.append([])
        self.parent.append(len(self.parent))
        return len(self.ports) - 1

    def find(self, k: int) -> int:
        while self.parent[k] != k:
            k = self.parent[k]
        return k

    def merge(self, a: int, b: int) -> None:
        self.parent[self.find(a)] = self.find(b)


@st.composite
def circuits(draw, *, hydraulic: bool = True, mechanical: bool = True,
             machines: bool = True, max_nodes: int = 3) -> CircuitSpec:
    """A random valid circuit (see the module docstring for the rules)."""
    spec = CircuitSpec()
    counter = Counter()

    def add(cls: str, **params: float) -> str:
        counter[cls] += 1
        name = f"{cls.lower()}{counter[cls]}"
        spec.parts.append(Part(cls, name, params))
        return name

    def unit(lo: float, hi: float) -> float:
        return draw(st.floats(lo, hi, allow_nan=False, allow_infinity=False))

    pick = lambda n: draw(st.integers(0, n - 1))  # noqa: E731
    h, m = _Nodes(), _Nodes()
    storage: set[int] = set()  # hydraulic nodes (before merging) holding a volume or hose
    clamp: set[int] = set()  # hydraulic nodes holding a pressure source
    inertia: set[int] = set()  # flange nodes on an inertia
    speed: set[int] = set()  # flange nodes with a prescribed speed

    n_h = draw(st.integers(1 if hydraulic else 0, max_nodes if hydraulic else 0))
    n_m = draw(st.integers(0 if hydraulic else 1, max_nodes if mechanical else 0))
    want_machines = draw(st.integers(0, 2)) if machines and n_h > 0 else 0
    if want_machines and n_m == 0:
        n_m = 1
    for _ in range(n_h):
        h.new()
    for _ in range(n_m):
        m.new()

    # Hydraulic storage and hoses (both ends at the hose pressure: a hose merges nodes).
    for _ in range(draw(st.integers(0, 2)) if n_h else 0):
        k = pick(n_h)
        h.ports[k].append(add("Volume", V=unit(1e-4, 2e-3)) + ".port")
        storage.add(k)
    for _ in range(draw(st.integers(0, 3)) if n_h else 0):
        name = add("Hose", length=unit(0.5, 5.0))
        a = pick(n_h)
        h.ports[a].append(name + ".port_a")
        storage.add(a)
        far = draw(st.integers(-1, n_h - 1))  # -1: the far end is left unconnected
        # A far end on the node it already shares a pressure with would close a loop of
        # equal pressures: a redundant equation (refused, as in Modelica tools).
        if far >= 0 and h.find(far) != h.find(a):
            h.ports[far].append(name + ".port_b")
            h.merge(a, far)
    for _ in range(draw(st.integers(0, 1)) if n_h > 1 else 0):
        a, b = pick(n_h), pick(n_h)
        if h.find(a) != h.find(b):
            name = add("FlowSensor")
            h.ports[a].append(name + ".port_a")
            h.ports[b].append(name + ".port_b")
            h.merge(a, b)

    def merged_holds(nodes: _Nodes, members: set[int], k: int) -> bool:
        return any(nodes.find(j) == nodes.find(k) for j in members)

    # At most one pressure source per merged node; a storage-only node may get one too.
    for _ in range(draw(st.integers(0, 2)) if n_h else 0):
        k = pick(n_h)
        if not merged_holds(h, clamp, k):
            h.ports[k].append(add("PressureSource", pressure=unit(0.0, 20e6)) + ".port")
            clamp.add(k)
    for k in range(n_h):
        if not merged_holds(h, storage | clamp, k):
            if draw(st.booleans()):
                h.ports[k].append(add("Volume", V=unit(1e-4, 2e-3)) + ".port")
                storage.add(k)
            else:
                h.ports[k].append(add("Tank") + ".port")
                clamp.add(k)

    # Flow elements between any two nodes (the same merged node included), sources, sensors.
    for _ in range(draw(st.integers(0, 3)) if n_h else 0):
        kind = draw(st.sampled_from(["LaminarLeakage", "ReliefValve", "CheckValve",
                                     "Orifice"]))
        params = {"LaminarLeakage": lambda: {"K": unit(1e-12, 1e-10)},
                  "ReliefValve": lambda: {"cracking_pressure": unit(1e6, 25e6)},
                  "CheckValve": lambda: {},
                  "Orifice": lambda: {"area": unit(1e-6, 2e-5)}}[kind]()
        name = add(kind, **params)
        a, b = pick(n_h), pick(n_h)
        h.ports[a].append(name + ".port_a")
        h.ports[b].append(name + ".port_b")
    # A junction without storage between two orifices (and perhaps a flow source): its
    # pressure is the root of a nonlinear flow balance, an algebraic loop of the DAE.
    for _ in range(draw(st.integers(0, 1)) if n_h else 0):
        j = h.new()
        for end, node in (("port_b", pick(n_h)), ("port_a", pick(n_h))):
            name = add("Orifice", area=unit(1e-6, 2e-5))
            h.ports[j].append(f"{name}.{end}")
            h.ports[node].append(f"{name}.{'port_a' if end == 'port_b' else 'port_b'}")
        if draw(st.booleans()):
            h.ports[j].append(add("FlowSource", flow=unit(-2e-3, 2e-3)) + ".port")
    for _ in range(draw(st.integers(0, 2)) if n_h else 0):
        h.ports[pick(n_h)].append(add("FlowSource", flow=unit(-2e-3, 2e-3)) + ".port")
    for _ in range(draw(st.integers(0, 1)) if n_h else 0):
        h.ports[pick(n_h)].append(add("PressureSensor") + ".port")

    # Rotational mechanics: inertias and torque sensors merge flange nodes, gears tie them.
    body = _Nodes()  # rigid bodies: flange nodes related by equal or proportional speeds
    for _ in range(n_m):
        body.new()
    for _ in range(draw(st.integers(0, 2)) if n_m else 0):
        name = add("Inertia", J=unit(0.05, 10.0))
        a = pick(n_m)
        m.ports[a].append(name + ".flange_a")
        inertia.add(a)
        far = draw(st.integers(-1, n_m - 1))
        if far >= 0 and body.find(far) != body.find(a):
            m.ports[far].append(name + ".flange_b")
            m.merge(a, far)
            body.merge(a, far)
    for _ in range(draw(st.integers(0, 2)) if n_m > 1 else 0):
        a, b = pick(n_m), pick(n_m)
        if body.find(a) != body.find(b):
            is_gear = draw(st.booleans())
            name = add("IdealGear", ratio=unit(0.2, 200.0)) if is_gear else add("TorqueSensor")
            m.ports[a].append(name + ".flange_a")
            m.ports[b].append(name + ".flange_b")
            body.merge(a, b)
            if not is_gear:
                m.merge(a, b)
    for _ in range(draw(st.integers(0, 1)) if n_m else 0):
        k = pick(n_m)
        if not merged_holds(body, speed, k):
            cls = draw(st.sampled_from(["SpeedSource", "Fixed"]))
            params = {"speed": unit(-100.0, 200.0)} if cls == "SpeedSource" else {}
            m.ports[k].append(add(cls, **params) + ".flange")
            speed.add(k)
    for k in range(n_m):
        if not merged_holds(body, inertia | speed, k):
            m.ports[k].append(add("Inertia", J=unit(0.05, 10.0)) + ".flange_a")
            inertia.add(k)
    # Rigid couplings: more inertias on bodies that already have an inertia or a prescribed
    # speed (merged states, or index reduction through a gear).
    for _ in range(draw(st.integers(0, 2)) if n_m else 0):
        m.ports[pick(n_m)].append(add("Inertia", J=unit(0.05, 10.0)) + ".flange_a")
    for _ in range(draw(st.integers(0, 2)) if n_m else 0):
        name = add("Damper", d=unit(0.0, 5.0))
        m.ports[pick(n_m)].append(name + ".flange_a")
        other = draw(st.integers(-1, n_m - 1))  # -1: to a fixed support of its own
        if other >= 0:
            m.ports[other].append(name + ".flange_b")
        else:
            node = m.new()
            m.ports[node] += [name + ".flange_b", add("Fixed") + ".flange"]
    for _ in range(draw(st.integers(0, 2)) if n_m else 0):
        m.ports[pick(n_m)].append(add("TorqueSource", torque=unit(-200.0, 200.0)) + ".flange")
    for _ in range(draw(st.integers(0, 1)) if n_m else 0):
        cls = draw(st.sampled_from(["SpeedSensor", "AngleSensor"]))
        m.ports[pick(n_m)].append(add(cls) + ".flange")

    # Pumps and motors between two hydraulic nodes, on a flange node.
    for _ in range(want_machines):
        cls = draw(st.sampled_from(["VariableDisplacementPump", "VariableDisplacementMotor",
                                    "FixedDisplacementMotor"]))
        name = add(cls, displacement=unit(5e-6, 5e-5))
        h.ports[pick(n_h)].append(name + ".port_a")
        h.ports[pick(n_h)].append(name + ".port_b")
        m.ports[pick(n_m)].append(name + ".flange")
        if cls.startswith("Variable"):
            spec.inputs[name + ".swash_fraction"] = unit(0.1, 1.0)

    spec.connections = [p for p in h.ports + m.ports if p]
    return spec
