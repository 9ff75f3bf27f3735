"""The circuit drawn (`hydrocomp.diagram`): a system's components as symbols and its
connections as lines, so that a model can be checked against the engineer's hydraulic
drawing without reading `connect` calls.

`diagram(system, "circuit.svg")` draws one level of a `System` (its direct parts; a
composite is one symbol) with matplotlib, so it needs nothing beyond hydrocomp's own
dependencies:

- **symbols**, after ISO 1219, by the part's class (`symbol_kind`): a circle for a pump or
  motor (a displacement machine), a barrel with its piston and rod for a cylinder, a capsule
  for an accumulator, a heavy box marked M for a prime mover (engine or electric motor), a
  rectangle for every other part, each labelled with its name and class; the system's own
  ports are small diamonds at the border;
- **connections**: drawn as in a schematic, one vertical bus per connection set (every
  `connect` call sharing a port is one set) in the gap right of its leftmost symbol, each
  symbol joined to it by a horizontal line, with a junction dot where a line meets the bus
  between its ends. Hydraulic lines are solid blue, mechanical shafts thick grey,
  translational links (a rod, a mass, a spring) solid brown, signals dashed green with an
  arrow into each input from the bus of the output that drives it;
- **layout**: layered from the first part added (a prime mover, usually), each part one
  layer right of the nearest part it connects to, parts of a layer ordered by the mean
  height of their neighbours in the layer before (fewer crossings).

In an SVG file each symbol is a group ``<g id="component-NAME">`` and each connection set a
group ``<g id="connection-K-DOMAIN">``, so a test or a script can count and find them.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .ports import Port, RealInput, RealOutput, SignalPort

#: Line style of a connection, by the domain of its ports.
STYLES = {
    "hydraulic": {"color": "#1f5fbf", "linewidth": 1.8, "linestyle": "-"},
    "rotational": {"color": "#555555", "linewidth": 3.2, "linestyle": "-"},
    "translational": {"color": "#a0522d", "linewidth": 2.4, "linestyle": "-"},
    "signal": {"color": "#2a9d4b", "linewidth": 1.2, "linestyle": "--"},
}
LEGEND = {"hydraulic": "hydraulic line", "rotational": "shaft (mechanical)",
          "translational": "rod (translational)", "signal": "signal"}

#: Symbol of a part by the names of its classes (the kernel imports no physical part, so the
#: class names stand for them): the first kind one of whose names is in the part's MRO.
SYMBOLS = (
    ("prime_mover", ("DieselEngine", "ElectricMotor")),
    ("machine", ("PartialDisplacementMachine",)),
    ("cylinder", ("DoubleActingCylinder",)),
    ("accumulator", ("GasAccumulator",)),
)

#: Layout grid [inches per layer, inches per row] and the symbols' size [inches].
LAYER_STEP, ROW_STEP = 2.4, 1.4
BOX_WIDTH, BOX_HEIGHT, MACHINE_RADIUS = 1.55, 0.62, 0.42
#: A cylinder's barrel [fraction of BOX_WIDTH] and its rod's height below the centre [inches].
BARREL, ROD_OFFSET = 0.72, 0.16


def connection_sets(system: Any) -> list[list[Port]]:
    """The system's connections merged into sets: `connect` calls that share a port are one
    set (one node of the circuit), in the order they were first made."""
    sets: list[list[Port]] = []
    for connection in system._connections:
        joined = [k for k, s in enumerate(sets) if any(p in s for p in connection)]
        if not joined:
            sets.append(list(connection))
            continue
        merged: list[Port] = []
        for k in joined:
            merged += [p for p in sets[k] if p not in merged]
        merged += [p for p in connection if p not in merged]
        sets[joined[0]] = merged
        for k in reversed(joined[1:]):
            del sets[k]
    return sets


def _owner_key(system: Any, port: Port) -> str:
    """The symbol a port is drawn on: its component's name, or the system's own port."""
    return f"port:{port.name}" if port.owner is system else port.owner.name


def _layout(system: Any, nets: list[list[Port]]) -> dict[str, tuple[int, float]]:
    """(layer, row) of every symbol."""
    names = list(system.children) + [f"port:{n}" for n in system.ports]
    neighbours: dict[str, list[str]] = {n: [] for n in names}
    for net in nets:
        owners = list(dict.fromkeys(_owner_key(system, p) for p in net))
        for a in owners:
            neighbours[a] += [b for b in owners if b != a and b not in neighbours[a]]
    layer: dict[str, int] = {}
    for root in names:  # a breadth-first search from each part not reached yet
        if root in layer:
            continue
        layer[root] = 0
        queue = [root]
        while queue:
            current = queue.pop(0)
            for other in neighbours[current]:
                if other not in layer:
                    layer[other] = layer[current] + 1
                    queue.append(other)
    rows: dict[str, float] = {}
    for k in range(max(layer.values(), default=-1) + 1):
        members = [n for n in names if layer[n] == k]

        def barycentre(name: str, members: list[str] = members) -> float:
            placed = [rows[o] for o in neighbours[name] if o in rows]
            return sum(placed) / len(placed) if placed else float(members.index(name))

        for row, name in enumerate(sorted(members, key=barycentre)):
            rows[name] = float(row)
    # Centre each layer on the tallest one.
    tallest = max((sum(1 for n in names if layer[n] == k) for k in set(layer.values())),
                  default=1)
    for k in set(layer.values()):
        members = [n for n in names if layer[n] == k]
        shift = (tallest - len(members)) / 2
        for n in members:
            rows[n] += shift
    return {n: (layer[n], rows[n]) for n in names}


def symbol_kind(component: Any) -> str:
    """The symbol `diagram` draws for a part: "machine", "cylinder", "accumulator",
    "prime_mover" or "box" (see `SYMBOLS`); a part of another library whose class is named
    like a pump or a motor is a machine."""
    names = {cls.__name__ for cls in type(component).__mro__}
    for kind, classes in SYMBOLS:
        if names.intersection(classes):
            return kind
    return "machine" if type(component).__name__.endswith(("Pump", "Motor")) else "box"


def _is_machine(component: Any) -> bool:
    return symbol_kind(component) == "machine"


def diagram(system: Any, path: str | Path | None = None, *, title: str | None = None,
            fmt: str | None = None) -> Any:
    """Draw `system` (a `System`): its direct parts and connections (see the module text).

    Args:
        system: the system to draw.
        path: where to save the picture (`.svg`, `.png`, `.pdf`); None: only return it.
        title: the figure's title (default: the system's name and its number of parts).
        fmt: the file format, if not given by the suffix of `path`.

    Returns:
        The matplotlib `Figure`.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon
    from matplotlib.text import Text

    children = system.children
    if not children:
        raise ValueError(f"{system.label()} has no components to draw")
    nets = connection_sets(system)
    places = _layout(system, nets)
    layers = max(layer for layer, _ in places.values()) + 1
    rows = max(row for _, row in places.values()) + 1
    width = max(4.0, layers * LAYER_STEP + 0.6)
    height = max(2.5, rows * ROW_STEP + 1.2)
    fig, ax = plt.subplots(figsize=(width, height))
    ax.set_xlim(0, width)
    ax.set_ylim(0, height)
    ax.set_aspect("equal")
    ax.axis("off")

    def centre(name: str) -> tuple[float, float]:
        layer, row = places[name]
        return 0.3 + (layer + 0.5) * LAYER_STEP, height - 0.9 - row * ROW_STEP

    machines = {name for name, c in children.items() if _is_machine(c)}

    def half_width(name: str) -> float:
        if name in machines:
            return MACHINE_RADIUS
        return 0.15 if name.startswith("port:") else BOX_WIDTH / 2

    def half_height(name: str) -> float:
        if name in machines:
            return MACHINE_RADIUS * 0.7
        return 0.12 if name.startswith("port:") else BOX_HEIGHT / 2

    # Connections drawn as in a schematic: every connection set is a vertical bus in the
    # gap right of its leftmost symbol, each symbol joined to it by a horizontal line. Buses
    # sharing a gap are set apart; lines are drawn over the symbols, so a line that passes
    # a symbol is seen to cross it rather than taken to end there.
    buses: list[tuple[list[str], float]] = []
    in_gap: dict[int, int] = {}
    for net in nets:
        owners = list(dict.fromkeys(_owner_key(system, p) for p in net))
        first_layer = min(places[o][0] for o in owners)
        slot = in_gap.get(first_layer, 0)
        in_gap[first_layer] = slot + 1
        buses.append((owners, 0.3 + (first_layer + 1) * LAYER_STEP + (slot % 5 - 2) * 0.13))
    # A symbol on several connection sets on one side has one line per set, spread over its
    # height (a pump's inlet and outlet are two lines), ordered by where their buses lead.
    stubs: dict[tuple[str, bool], list[int]] = {}
    for k, (owners, bus_x) in enumerate(buses):
        for owner in owners:
            stubs.setdefault((owner, bus_x > centre(owner)[0]), []).append(k)

    def mean_height(k: int, owner: str) -> float:
        others = [centre(o)[1] for o in buses[k][0] if o != owner]
        return sum(others) / len(others) if others else 0.0

    cylinders = {name for name, c in children.items() if symbol_kind(c) == "cylinder"}

    def end_of(k: int, owner: str) -> tuple[float, float]:
        bus_x = buses[k][1]
        x, y = centre(owner)
        right = bus_x > x
        shared = sorted(stubs[(owner, right)], key=lambda j: -mean_height(j, owner))
        if owner in cylinders:  # the rod's line ends at the rod, the oil's at the barrel
            if nets[k][0].domain == "translational":
                return (x + BOX_WIDTH / 2 if right else x - BOX_WIDTH / 2), y - ROD_OFFSET
            shared = [j for j in shared if nets[j][0].domain != "translational"]
            if right:  # above the rod
                y += ROD_OFFSET
        if len(shared) > 1:
            h = half_height(owner) * (0.3 if owner in cylinders and right else 0.6)
            y += h - 2 * h * shared.index(k) / (len(shared) - 1)
        if abs(bus_x - x) < 1e-9:
            return x, y
        reach = half_width(owner)
        if owner in cylinders and right:
            reach = BARREL * BOX_WIDTH - BOX_WIDTH / 2
        if owner in machines:  # the circle's edge at this height
            reach = (MACHINE_RADIUS**2 - (y - centre(owner)[1]) ** 2) ** 0.5
        return (x + reach if right else x - reach), y

    for k, net in enumerate(nets):
        domain = net[0].domain
        style = STYLES.get(domain, STYLES["signal"])
        group = f"connection-{k}-{domain}"
        owners, bus_x = buses[k]
        ends = [end_of(k, o) for o in owners]
        ys = [y for _, y in ends]
        signal = isinstance(net[0], SignalPort)
        if signal:
            drivers = [o for o, p in zip(owners, _first_ports(system, net, owners))
                       if _drives(system, p)]
            source = drivers[0] if drivers else owners[0]
        ax.plot([bus_x, bus_x], [min(ys), max(ys)], gid=group, zorder=4, **style)
        for owner, (x, y) in zip(owners, ends):
            if signal and owner != source:
                arrow = ax.annotate("", xy=(x, y), xytext=(bus_x, y), zorder=4,
                                    arrowprops={"arrowstyle": "-|>", "shrinkA": 0,
                                                "shrinkB": 0, "mutation_scale": 9,
                                                **_arrow(style)})
                arrow.set_gid(group)
            else:
                ax.plot([x, bus_x], [y, y], gid=group, zorder=4, **style)
        if len(owners) > 2:  # a junction where a line meets the bus between its ends
            inner = sorted(ys)[1:-1]
            ax.plot([bus_x] * len(inner), inner, "o", color=style["color"], markersize=4,
                    gid=group, zorder=4)

    for name, component in children.items():
        x, y = centre(name)
        # One patch per part carries its id; a symbol's details (a rod, a mark) carry none.
        for k, artist in enumerate(_symbol(symbol_kind(component), x, y)):
            if k == 0:
                artist.set_gid(f"component-{name}")
            if isinstance(artist, plt.Line2D):
                ax.add_line(artist)
            elif isinstance(artist, Text):
                ax.add_artist(artist)
            else:
                ax.add_patch(artist)
        # Labels over the lines that cross the symbol, on a white ground.
        ground = {"facecolor": "white", "edgecolor": "none", "pad": 0.5}
        ax.text(x, y + 0.08, name, ha="center", va="center", fontsize=8, fontweight="bold",
                zorder=5, bbox=ground)
        ax.text(x, y - 0.14, type(component).__name__, ha="center", va="center",
                fontsize=6, color="#444444", zorder=5, bbox=ground)
    for port_name in system.ports:
        x, y = centre(f"port:{port_name}")
        ax.add_patch(Polygon([(x - 0.15, y), (x, y + 0.15), (x + 0.15, y), (x, y - 0.15)],
                             closed=True, facecolor="#dddddd", edgecolor="black", zorder=3,
                             gid=f"port-{port_name}"))
        ax.text(x, y - 0.28, port_name, ha="center", va="top", fontsize=7, zorder=4)

    domains = list(dict.fromkeys(net[0].domain for net in nets))
    handles = [plt.Line2D([], [], label=LEGEND.get(d, d), **STYLES.get(d, STYLES["signal"]))
               for d in domains]
    if handles:
        ax.legend(handles=handles, loc="lower left", fontsize=7, frameon=False,
                  ncol=len(handles))
    ax.set_title(title if title is not None else
                 f"{system.name}: {len(children)} components, {len(nets)} connections",
                 fontsize=10)
    fig.tight_layout()
    if path is not None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, format=fmt, dpi=130)
        plt.close(fig)
    return fig


def _symbol(kind: str, x: float, y: float) -> list[Any]:
    """The artists of one part's symbol centred at (x, y), the outline first. All fit in the
    box of BOX_WIDTH x BOX_HEIGHT (a machine's circle in its radius), where lines end."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, FancyBboxPatch, Rectangle
    from matplotlib.text import Text

    outline = {"facecolor": "white", "edgecolor": "black", "linewidth": 1.2, "zorder": 3}
    left, bottom = x - BOX_WIDTH / 2, y - BOX_HEIGHT / 2
    if kind == "machine":
        return [Circle((x, y), MACHINE_RADIUS, **outline)]
    if kind == "cylinder":  # the barrel, the piston inside it, the rod out of its right end
        barrel = BARREL * BOX_WIDTH
        piston = left + 0.15 * barrel
        detail = {"color": "black", "zorder": 3}
        return [Rectangle((left, bottom), barrel, BOX_HEIGHT, **outline),
                plt.Line2D([piston, piston], [bottom, bottom + BOX_HEIGHT], linewidth=2.0,
                           **detail),
                plt.Line2D([piston, x + BOX_WIDTH / 2], [y - ROD_OFFSET] * 2,
                           linewidth=3.0, solid_capstyle="butt", **detail)]
    if kind == "accumulator":  # a capsule, as ISO 1219's gas accumulator
        return [FancyBboxPatch((left, bottom), BOX_WIDTH, BOX_HEIGHT,
                               boxstyle=f"round,pad=0.02,rounding_size={BOX_HEIGHT / 2}",
                               **outline)]
    box = FancyBboxPatch((left, bottom), BOX_WIDTH, BOX_HEIGHT,
                         boxstyle="round,pad=0.02,rounding_size=0.08", **outline)
    if kind == "prime_mover":  # ISO 1219 marks a motor or an engine M
        box.set_linewidth(2.4)
        return [box, Text(left + 0.12, y, "M", ha="center", va="center", fontsize=9,
                          fontweight="bold", zorder=5)]
    return [box]


def _arrow(style: dict[str, Any]) -> dict[str, Any]:
    return {"color": style["color"], "linewidth": style["linewidth"],
            "linestyle": style["linestyle"]}


def _first_ports(system: Any, net: Sequence[Port], owners: Sequence[str]) -> list[Port]:
    """For each owner of a signal net, the first of its ports in the net."""
    return [next(p for p in net if _owner_key(system, p) == o) for o in owners]


def _drives(system: Any, port: Port) -> bool:
    """Whether `port` supplies a signal connection's value (an output of a part, or the
    system's own input driving inwards)."""
    if port.owner is system:
        return isinstance(port, RealInput)
    return isinstance(port, RealOutput)
