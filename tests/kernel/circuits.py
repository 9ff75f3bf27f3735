"""Random valid circuits from the component library, as plain data (a `CircuitSpec`) that
hypothesis can draw and shrink, that builds a `System`, and that prints itself as a runnable
Python program.

Validity by construction, on the merged nodes (ports joined by connections, by hoses whose
two ends share one pressure, by flow sensors, by inertias whose two flanges share one speed,
by torque sensors; gears tie speeds of two merged flange nodes rigidly):

- every merged hydraulic node has a storage (volume or hose) or exactly one pressure source
  (a node with both is a clamped storage: index reduction), except junctions between
  orifices, whose pressure a nonlinear flow balance determines (an algebraic loop);
- every rigid mechanical body (flange nodes tied by inertias, sensors and gears) has an
  inertia or exactly one prescribed speed (a speed source or a fixed support; both together
  is again index reduction); gears never close a loop;
- no two-port element that would leave a pressure undetermined on a dangling port (valves
  and machines always have both ports connected).

Beyond the library's defaults the circuits carry what the compiler handles by special
cases: time in an equation (sine and ramp sources of tests/kernel/parts.py, the library's
sources with a `TimeTable`), among them a prescribed motion ``w = f(t)`` of an inertia
(index reduction of a constraint in time); sign-reversed couplings (flanges and sensors
wired b-to-a, gears of negative ratio, a gear of ratio exactly -1 whose speeds are negative
aliases); pressures of a few tenths of a MPa across check valves (`pressure_band`); and
inputs (flow and torque sources with ``use_input=True``) for the linearization tests.
`features()` counts each of these by its tag.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

from hypothesis import strategies as st

import hydrocomp.components as parts
from hydrocomp import System, TimeTable

from . import parts as test_parts

#: Parts of tests/kernel/parts.py that circuits use besides the library's.
TEST_PARTS = ("RampTorque", "ReversingGear", "SignedGear", "SineFlow", "SinePressure",
              "SineSpeed")

#: Times [s] at which the point checks evaluate circuits (uniformly drawn) and over which
#: the time tables vary: the trajectory checks integrate the first millisecond.
TIME_SPAN = 2e-3

# Tags counted by `CircuitSpec.features` (besides the part classes).
BACKWARDS = "two-flange parts wired b to a"
PORTS_SWAPPED = "two-port hydraulic parts wired b to a"
SENSOR_REVERSED = "sensors reversed"
NEGATIVE_RATIO = "gears of negative ratio"
TIME_TABLE = "sources on a time table"
JUNCTION = "orifice junctions without volume"
BAND = "circuits at pressures within 1 MPa (check valves near dp = 0)"
INPUT = "sources driven by an input"


@dataclass
class Part:
    cls: str
    name: str
    params: dict[str, float] = field(default_factory=dict)
    #: Keywords that are no parameters: ``table`` as (times, values), ``use_input``.
    options: dict[str, object] = field(default_factory=dict)

    def keywords(self) -> dict[str, object]:
        out: dict[str, object] = dict(self.params)
        for key, value in self.options.items():
            out[key] = TimeTable(*value) if key == "table" else value
        return out


@dataclass(repr=False)
class CircuitSpec:
    """Parts, connection sets (lists of "part.port") and input values of a circuit."""

    parts: list[Part] = field(default_factory=list)
    connections: list[list[str]] = field(default_factory=list)
    inputs: dict[str, float] = field(default_factory=dict)
    #: Centre [Pa] of the pressures drawn for the states and sources, all within 1 MPa of
    #: it (check valves near zero pressure difference), or None: 0.2-30 MPa.
    pressure_band: float | None = None
    tags: Counter = field(default_factory=Counter)

    def build(self) -> System:
        s = System("random")
        for p in self.parts:
            s.add(_class(p.cls)(p.name, **p.keywords()))
        for ports in self.connections:
            if len(ports) > 1:
                s.connect(*[_port(s, ref) for ref in ports])
        return s

    def features(self) -> Counter:
        c = Counter(p.cls for p in self.parts)
        c.update(self.tags)
        c["parts"] = len(self.parts)
        return c

    def to_python(self) -> str:
        """A program that builds, compiles and evaluates this circuit."""
        library = sorted({p.cls for p in self.parts if p.cls not in TEST_PARTS})
        ours = sorted({p.cls for p in self.parts if p.cls in TEST_PARTS})
        lines = ["from hydrocomp import System, TimeTable, compile"]
        if library:
            lines.append(f"from hydrocomp.components import {', '.join(library)}")
        if ours:
            lines.append(f"from tests.kernel.parts import {', '.join(ours)}")
        lines += ["", 's = System("random")']
        for p in self.parts:
            args = "".join(f", {k}={v!r}" for k, v in p.params.items())
            for key, value in p.options.items():
                shown = (f"TimeTable({list(value[0])!r}, {list(value[1])!r})"
                         if key == "table" else repr(value))
                args += f", {key}={shown}"
            lines.append(f"s.add({p.cls}({p.name!r}{args}))")
        for ports in self.connections:
            if len(ports) > 1:
                lines.append(f"s.connect({', '.join('s.' + r for r in ports)})")
        lines += ["model = compile(s)", f"inputs = {self.inputs!r}"]
        if self.pressure_band is not None:
            lines.append(f"pressure_band = {self.pressure_band!r}  # states drawn within 1 MPa")
        lines.append("print(model)")
        return "\n".join(lines)

    def __repr__(self) -> str:
        return "\n" + self.to_python() + "\n"


def _class(name: str) -> type:
    return getattr(test_parts, name) if name in TEST_PARTS else getattr(parts, name)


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
             machines: bool = True, max_nodes: int = 3, timed: bool = True,
             inputs: bool = False, band: bool = True) -> CircuitSpec:
    """A random valid circuit (see the module docstring for the rules). `timed`: sources
    may vary in time; `inputs`: sources may be model inputs; `band`: the circuit may work
    within 1 MPa of one pressure (`CircuitSpec.pressure_band`)."""
    spec = CircuitSpec()
    counter = Counter()

    def add(cls: str, *, options: dict | None = None, **params: float) -> str:
        counter[cls] += 1
        name = f"{cls.lower()}{counter[cls]}"
        spec.parts.append(Part(cls, name, params, dict(options or {})))
        return name

    def unit(lo: float, hi: float) -> float:
        return draw(st.floats(lo, hi, allow_nan=False, allow_infinity=False))

    def table(lo: float, hi: float) -> tuple[list[float], list[float]]:
        """A linear time table of three points inside TIME_SPAN."""
        times = [unit(0.0, 0.4 * TIME_SPAN)]
        for _ in range(2):
            times.append(times[-1] + unit(0.05 * TIME_SPAN, 0.3 * TIME_SPAN))
        return times, [unit(lo, hi) for _ in times]

    def kind(constant: str, *others: str) -> str:
        # The constant first: hypothesis shrinks towards it.
        return draw(st.sampled_from([constant, *others])) if timed or inputs else constant

    def flow_source() -> str:
        choice = kind("constant", *(["table", "sine"] if timed else []),
                      *(["input"] if inputs else []))
        if choice == "sine":
            return add("SineFlow", q0=unit(-2e-3, 2e-3), amplitude=unit(0.0, 1e-3),
                       omega=unit(100.0, 1000.0))
        if choice == "table":
            spec.tags[TIME_TABLE] += 1
            return add("FlowSource", options={"table": table(-2e-3, 2e-3)})
        name = add("FlowSource", options={"use_input": True} if choice == "input" else None,
                   flow=unit(-2e-3, 2e-3))
        if choice == "input":
            spec.tags[INPUT] += 1
            spec.inputs[name + ".flow_input"] = unit(-2e-3, 2e-3)
        return name

    def pressure() -> float:
        if spec.pressure_band is None:
            return unit(0.0, 20e6)
        return spec.pressure_band + unit(-1e6, 1e6)

    def pressure_source() -> str:
        if kind("constant", *(["sine"] if timed else [])) == "sine":
            return add("SinePressure", p0=pressure(),
                       amplitude=unit(0.0, 2e6 if spec.pressure_band is None else 0.5e6),
                       omega=unit(100.0, 1000.0))
        return add("PressureSource", pressure=pressure())

    def ends(first: str, second: str, tag: str = BACKWARDS) -> tuple[str, str]:
        """The two ports in order, or swapped (wired backwards)."""
        if draw(st.booleans()):
            spec.tags[tag] += 1
            return second, first
        return first, second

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
    if band and n_h and draw(st.booleans()):
        # Every pressure within 1 MPa of one level: the check valves between the nodes
        # work at a few tenths of a MPa of either sign, about their cracking pressure.
        spec.pressure_band = unit(0.5e6, 20e6)
        spec.tags[BAND] += 1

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
            first, second = ends(name + ".port_a", name + ".port_b", SENSOR_REVERSED)
            h.ports[a].append(first)
            h.ports[b].append(second)
            h.merge(a, b)

    def merged_holds(nodes: _Nodes, members: set[int], k: int) -> bool:
        return any(nodes.find(j) == nodes.find(k) for j in members)

    # At most one pressure source per merged node; a storage-only node may get one too.
    for _ in range(draw(st.integers(0, 2)) if n_h else 0):
        k = pick(n_h)
        if not merged_holds(h, clamp, k):
            h.ports[k].append(pressure_source() + ".port")
            clamp.add(k)
    for k in range(n_h):
        if not merged_holds(h, storage | clamp, k):
            if draw(st.booleans()):
                h.ports[k].append(add("Volume", V=unit(1e-4, 2e-3)) + ".port")
                storage.add(k)
            else:
                # Within a pressure band a tank would sit far below the other nodes.
                tank = add("Tank") if spec.pressure_band is None else pressure_source()
                h.ports[k].append(tank + ".port")
                clamp.add(k)

    # Flow elements between any two nodes (the same merged node included), sources, sensors.
    for _ in range(draw(st.integers(0, 3)) if n_h else 0):
        cls = draw(st.sampled_from(["LaminarLeakage", "ReliefValve", "CheckValve",
                                    "Orifice"]))
        params = {"LaminarLeakage": lambda: {"K": unit(1e-12, 1e-10)},
                  "ReliefValve": lambda: {"cracking_pressure": unit(1e6, 25e6)},
                  "CheckValve": lambda: ({"cracking_pressure": unit(0.01e6, 0.5e6)}
                                         if draw(st.booleans()) else {}),
                  "Orifice": lambda: {"area": unit(1e-6, 2e-5)}}[cls]()
        name = add(cls, **params)
        a, b = pick(n_h), pick(n_h)
        others = [k for k in range(n_h) if h.find(k) != h.find(a)]
        if cls == "CheckValve" and others:
            b = others[pick(len(others))]  # a valve across one node never sees a drop
        h.ports[a].append(name + ".port_a")
        h.ports[b].append(name + ".port_b")
    if spec.pressure_band is not None and draw(st.booleans()):
        # A make-up valve: a check valve between a node and a supply of nearly its pressure,
        # either way round.
        supply = h.new()
        h.ports[supply].append(pressure_source() + ".port")
        name = add("CheckValve", **({"cracking_pressure": unit(0.01e6, 0.5e6)}
                                    if draw(st.booleans()) else {}))
        first, second = ends(name + ".port_a", name + ".port_b", PORTS_SWAPPED)
        h.ports[supply].append(first)
        h.ports[pick(n_h)].append(second)
    # Junctions without storage between orifices (and perhaps a leak, a flow source, the
    # junction before): each pressure is the root of a nonlinear flow balance, an
    # algebraic loop of the DAE; two junctions joined by an orifice couple two such roots.
    junctions: list[int] = []
    for _ in range(draw(st.integers(0, 2)) if n_h else 0):
        j = h.new()
        spec.tags[JUNCTION] += 1
        for k in range(draw(st.integers(1, 3))):
            # An orifice from the junction before, or from a node of the circuit.
            other = junctions[-1] if k and junctions and draw(st.booleans()) else pick(n_h)
            name = add("Orifice", area=unit(1e-6, 2e-5))
            first, second = ends(f"{name}.port_a", f"{name}.port_b", PORTS_SWAPPED)
            h.ports[other].append(first)
            h.ports[j].append(second)
        if draw(st.booleans()):
            name = add("LaminarLeakage", K=unit(1e-12, 1e-10))
            h.ports[j].append(name + ".port_a")
            h.ports[pick(n_h)].append(name + ".port_b")
        if draw(st.booleans()):
            h.ports[j].append(flow_source() + ".port")
        junctions.append(j)
    for _ in range(draw(st.integers(0, 2)) if n_h else 0):
        h.ports[pick(n_h)].append(flow_source() + ".port")
    for _ in range(draw(st.integers(0, 1)) if n_h else 0):
        h.ports[pick(n_h)].append(add("PressureSensor") + ".port")

    # Rotational mechanics: inertias and torque sensors merge flange nodes, gears tie them.
    body = _Nodes()  # rigid bodies: flange nodes related by equal or proportional speeds
    for _ in range(n_m):
        body.new()
    for _ in range(draw(st.integers(0, 2)) if n_m else 0):
        name = add("Inertia", J=unit(0.05, 10.0))
        a = pick(n_m)
        first, second = ends(name + ".flange_a", name + ".flange_b")
        m.ports[a].append(first)
        inertia.add(a)
        far = draw(st.integers(-1, n_m - 1))
        if far >= 0 and body.find(far) != body.find(a):
            m.ports[far].append(second)
            m.merge(a, far)
            body.merge(a, far)
    for _ in range(draw(st.integers(0, 2)) if n_m > 1 else 0):
        a, b = pick(n_m), pick(n_m)
        if body.find(a) != body.find(b):
            cls = draw(st.sampled_from(["IdealGear", "TorqueSensor", "SignedGear",
                                        "ReversingGear"]))
            if cls == "IdealGear":
                name = add(cls, ratio=unit(0.2, 200.0))
            elif cls == "SignedGear":
                spec.tags[NEGATIVE_RATIO] += 1
                name = add(cls, ratio=-unit(0.2, 200.0))
            else:
                spec.tags[NEGATIVE_RATIO] += cls == "ReversingGear"
                name = add(cls)
            first, second = ends(name + ".flange_a", name + ".flange_b",
                                 SENSOR_REVERSED if cls == "TorqueSensor" else BACKWARDS)
            m.ports[a].append(first)
            m.ports[b].append(second)
            if cls != "TorqueSensor" and draw(st.booleans()):
                # An inertia behind the gear: its speed is a multiple of the one before it,
                # for ratio -1 a negative alias whose derivative is eliminated with it.
                m.ports[b].append(add("Inertia", J=unit(0.05, 10.0)) + ".flange_a")
            body.merge(a, b)
            if cls == "TorqueSensor":
                m.merge(a, b)
    for _ in range(draw(st.integers(0, 1)) if n_m else 0):
        k = pick(n_m)
        if not merged_holds(body, speed, k):
            cls = draw(st.sampled_from(["SpeedSource", "Fixed", *(["SineSpeed"] if timed
                                                                   else [])]))
            params = {"SpeedSource": lambda: {"speed": unit(-100.0, 200.0)},
                      "Fixed": dict,
                      "SineSpeed": lambda: {"w0": unit(-100.0, 200.0),
                                            "amplitude": unit(0.0, 50.0),
                                            "omega": unit(100.0, 1000.0)}}[cls]()
            m.ports[k].append(add(cls, **params) + ".flange")
            speed.add(k)
    for k in range(n_m):
        if not merged_holds(body, inertia | speed, k):
            m.ports[k].append(add("Inertia", J=unit(0.05, 10.0)) + ".flange_a")
            inertia.add(k)
    # A shaft turning backwards: a new flange node behind a gear of ratio -1 with an inertia
    # on it, whose speed and its derivative are the negatives of the body's (or, behind a
    # prescribed speed, an index reduction through the reversal).
    for _ in range(draw(st.integers(0, 1)) if n_m else 0):
        node = m.new()
        spec.tags[NEGATIVE_RATIO] += 1
        name = add("ReversingGear")
        first, second = ends(name + ".flange_a", name + ".flange_b")
        m.ports[pick(n_m)].append(first)
        m.ports[node] += [second, add("Inertia", J=unit(0.05, 10.0)) + ".flange_a"]
    # Rigid couplings: more inertias on bodies that already have an inertia or a prescribed
    # speed (merged states, or index reduction through a gear, or of a motion in time).
    for _ in range(draw(st.integers(0, 2)) if n_m else 0):
        m.ports[pick(n_m)].append(add("Inertia", J=unit(0.05, 10.0)) + ".flange_a")
    for _ in range(draw(st.integers(0, 2)) if n_m else 0):
        name = add("Damper", d=unit(0.0, 5.0))
        first, second = ends(name + ".flange_a", name + ".flange_b")
        m.ports[pick(n_m)].append(first)
        other = draw(st.integers(-1, n_m - 1))  # -1: to a fixed support of its own
        if other >= 0:
            m.ports[other].append(second)
        else:
            node = m.new()
            m.ports[node] += [second, add("Fixed") + ".flange"]
    for _ in range(draw(st.integers(0, 2)) if n_m else 0):
        choice = kind("constant", *(["table", "ramp"] if timed else []),
                      *(["input"] if inputs else []))
        if choice == "ramp":
            name = add("RampTorque", tau0=unit(-200.0, 200.0), slope=unit(-1e5, 1e5))
        elif choice == "table":
            spec.tags[TIME_TABLE] += 1
            name = add("TorqueSource", options={"table": table(-200.0, 200.0)})
        else:
            name = add("TorqueSource", options={"use_input": True} if choice == "input"
                       else None, torque=unit(-200.0, 200.0))
            if choice == "input":
                spec.tags[INPUT] += 1
                spec.inputs[name + ".torque_input"] = unit(-200.0, 200.0)
        m.ports[pick(n_m)].append(name + ".flange")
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
