"""`hydrocomp.diagram` (hydrocomp/schematic.py): the README's circuit drawn with one symbol
per component and one group per connection set, domains told apart, in SVG and PNG."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import pytest

from hydrocomp import System, diagram
from hydrocomp.components import (
    CheckValve,
    Constant,
    DieselEngine,
    DoubleActingCylinder,
    ElectricMotor,
    FirstOrder,
    FixedDisplacementMotor,
    FixedPosition,
    FlowSource,
    GasAccumulator,
    Hose,
    Inertia,
    Mass,
    OverCenterPump,
    SpeedSource,
    Spring,
    Tank,
    VariableDisplacementPump,
)
from hydrocomp.schematic import STYLES, connection_sets, symbol_kind


def readme_circuit() -> System:
    """The README's drive: 7 components; 2 hydraulic connection sets of 4 ports each (low
    and high pressure) and 2 shafts (prime mover to pump, motor to inertia)."""
    circuit = System("drive")
    circuit.add(SpeedSource("prime_mover", speed="2000 rpm"), VariableDisplacementPump("pump"),
                Hose("hose"), CheckValve("makeup"), FixedDisplacementMotor("motor"),
                Inertia("shaft", J=7.2579), Tank("tank"))
    circuit.connect(circuit.prime_mover.flange, circuit.pump.flange)
    circuit.connect(circuit.tank.port, circuit.pump.port_a, circuit.motor.port_b,
                    circuit.makeup.port_a)
    circuit.connect(circuit.pump.port_b, circuit.hose.port_a, circuit.motor.port_a,
                    circuit.makeup.port_b)
    circuit.connect(circuit.motor.flange, circuit.shaft.flange_a)
    return circuit


def _groups(svg_text: str) -> list[str]:
    root = ET.fromstring(svg_text)
    return [element.get("id") for element in root.iter("{http://www.w3.org/2000/svg}g")
            if element.get("id")]


def test_the_readme_circuit_has_one_symbol_per_component(tmp_path):
    path = tmp_path / "drive.svg"
    diagram(readme_circuit(), path)
    groups = _groups(path.read_text())
    symbols = [g for g in groups if g.startswith("component-")]
    assert sorted(symbols) == sorted(f"component-{name}" for name in (
        "prime_mover", "pump", "hose", "makeup", "motor", "shaft", "tank"))
    connections = sorted(set(g for g in groups if g.startswith("connection-")))
    domains = sorted(re.sub(r"connection-\d+-", "", g) for g in connections)
    assert domains == ["hydraulic", "hydraulic", "rotational", "rotational"]


def test_connect_calls_sharing_a_port_are_one_connection_set():
    circuit = readme_circuit()
    # a fifth connection onto the high-pressure set joins it, it makes no new set
    circuit.add(Hose("second_hose"))
    circuit.connect(circuit.hose.port_b, circuit.second_hose.port_a)
    circuit.connect(circuit.second_hose.port_a, circuit.pump.port_b)
    sets = connection_sets(circuit)
    assert [len(s) for s in sets] == [2, 4, 6, 2]
    high = sets[2]
    assert {p.path for p in high} == {"pump.port_b", "hose.port_a", "motor.port_a",
                                      "makeup.port_b", "hose.port_b", "second_hose.port_a"}


def test_signals_are_drawn_apart_with_an_arrow_into_each_input(tmp_path):
    system = System("filter")
    system.add(Constant("setpoint", k=2.0), FirstOrder("lag"))
    system.connect(system.setpoint.y, system.lag.u)
    path = tmp_path / "filter.svg"
    figure = diagram(system)
    figure.savefig(path)
    groups = _groups(path.read_text())
    assert sorted(g for g in groups if g.startswith("component-")) == [
        "component-lag", "component-setpoint"]
    assert [g for g in set(groups) if g.startswith("connection-")] == ["connection-0-signal"]
    arrows = [text for text in figure.axes[0].texts if getattr(text, "arrow_patch", None)]
    assert len(arrows) == 1  # one input driven: one arrowhead
    (x_head, _), (x_tail, _) = arrows[0].xy, arrows[0].xyann
    # it points at the lag's left edge (the lag is one layer right of the setpoint), from
    # the bus in the gap between them
    lag = next(p for p in figure.axes[0].patches if p.get_gid() == "component-lag")
    assert x_head == pytest.approx(lag.get_x(), abs=1e-9)
    assert x_tail < x_head


def test_png_and_an_empty_system(tmp_path):
    diagram(readme_circuit(), tmp_path / "drive.png")
    assert (tmp_path / "drive.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match="no components to draw"):
        diagram(System("empty"))


def mass_spring_cylinder() -> System:
    """A cylinder fed by a flow source, its rod driving a mass held by a spring to a wall:
    6 components; 2 hydraulic connection sets (the two chambers) and 3 translational ones
    (rod to mass, mass to spring, spring to wall)."""
    rig = System("rig")
    rig.add(FlowSource("supply", flow="10 L/min"), Tank("tank"),
            DoubleActingCylinder("cylinder"), Mass("load", m=100.0), Spring("spring", c=1e4),
            FixedPosition("wall"))
    rig.connect(rig.supply.port, rig.cylinder.port_a)
    rig.connect(rig.cylinder.port_b, rig.tank.port)
    rig.connect(rig.cylinder.flange, rig.load.flange_a)
    rig.connect(rig.load.flange_b, rig.spring.flange_a)
    rig.connect(rig.spring.flange_b, rig.wall.flange)
    return rig


def _stroke(element: ET.Element) -> dict[str, str]:
    """The stroke properties of an SVG path's style attribute."""
    pairs = (item.split(":", 1) for item in element.get("style", "").split(";") if ":" in item)
    return {k.strip(): v.strip() for k, v in pairs if k.strip().startswith("stroke")}


def test_a_mass_spring_cylinder_rig_draws_its_rod_links_as_translational(tmp_path):
    path = tmp_path / "rig.svg"
    diagram(mass_spring_cylinder(), path)
    root = ET.fromstring(path.read_text())
    groups = {g.get("id"): g for g in root.iter("{http://www.w3.org/2000/svg}g")
              if g.get("id")}
    assert sorted(g for g in groups if g.startswith("component-")) == sorted(
        f"component-{name}" for name in ("supply", "tank", "cylinder", "load", "spring",
                                         "wall"))
    connections = sorted(g for g in groups if g.startswith("connection-"))
    assert sorted(re.sub(r"connection-\d+-", "", g) for g in set(connections)) == [
        "hydraulic", "hydraulic", "translational", "translational", "translational"]
    # Each translational line is drawn in the translational style, solid (no dash array),
    # unlike a signal (dashed) and in another colour than a hydraulic line or a shaft.
    style = STYLES["translational"]
    assert style["color"] not in {STYLES[d]["color"] for d in ("hydraulic", "rotational",
                                                                "signal")}
    for name in connections:
        strokes = [_stroke(p) for g in root.iter("{http://www.w3.org/2000/svg}g")
                   if g.get("id") == name for p in g.iter("{http://www.w3.org/2000/svg}path")]
        assert strokes, name
        for stroke in strokes:
            if name.endswith("-translational"):
                assert stroke["stroke"] == style["color"], (name, stroke)
                # matplotlib writes widths in points: 2.4 pt
                assert float(stroke["stroke-width"]) == pytest.approx(style["linewidth"])
                assert "stroke-dasharray" not in stroke, (name, stroke)
            else:
                assert stroke["stroke"] == STYLES["hydraulic"]["color"], (name, stroke)
    # The legend names the rod links.
    legend = diagram(mass_spring_cylinder()).axes[0].get_legend()
    assert [t.get_text() for t in legend.get_texts()] == ["hydraulic line",
                                                          "rod (translational)"]


def test_each_new_part_has_its_symbol():
    # The symbol is chosen by class: the four-quadrant machines are machines (circles), an
    # electric motor or an engine is a prime mover, not a pump or motor of the circuit.
    assert symbol_kind(OverCenterPump("p")) == "machine"
    assert symbol_kind(FixedDisplacementMotor("m")) == "machine"
    assert symbol_kind(DieselEngine("engine")) == "prime_mover"
    assert symbol_kind(ElectricMotor("e_motor")) == "prime_mover"
    assert symbol_kind(DoubleActingCylinder("c")) == "cylinder"
    assert symbol_kind(GasAccumulator("a")) == "accumulator"
    assert symbol_kind(Mass("load")) == "box"


def test_the_rig_as_png(tmp_path):
    diagram(mass_spring_cylinder(), tmp_path / "rig.png")
    assert (tmp_path / "rig.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
