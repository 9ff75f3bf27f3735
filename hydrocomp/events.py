"""Events: state events (zero crossings of event indicators), time events and step events,
for components whose behaviour changes discretely (an imported FMU with events, a check
valve seating, a hard stop).

A component declares its events by returning an `EventSource` from ``event_source()``.
`simulate` hands a system with such components to `simulate_with_events`, which integrates
the compiled model piecewise between events:

1. over each interval of the output grid, cut at the next time event, the model is
   integrated by CVODES (IDAS for a DAE) in normalized time, its inputs interpolated
   linearly between the interval's ends (time-table breakpoints are grid points);
2. the event indicators of every source are evaluated at the interval's end; where one
   changed sign, the crossing is located by bisection (re-integrating from the interval's
   start) to `event_tolerance`, and the integration stops just after it;
3. at a state or time event every source runs its event iteration (for an FMU: Event Mode,
   new discrete states until converged, Continuous-Time Mode) and may reset its states;
   after each accepted interval `completed_step` may ask for a step event.

The integration restarts after every event. An event source that is not driven by this
loop refuses to be evaluated (see `EventSource.active`), so that a model with events is
never integrated straight through them.
"""

from __future__ import annotations

import time as _time
from collections.abc import Mapping, Sequence
from typing import Any

import casadi as ca
import numpy as np

from .component import Component
from .errors import SimulationError
from .model import Model
from .simulate import InputSpec, SimulationResult, _Signal, register_event_simulator

__all__ = ["EventSource", "event_sources", "simulate_with_events"]

#: events at one instant before the loop gives up (a chattering or Zeno model)
MAX_EVENTS_PER_INSTANT = 100


class EventSource:
    """The discrete part of one component, in terms of the flattened model's names.

    Attributes:
        state_names: the states it owns (flattened names); an event may reset them.
        input_names: the variables its indicators and events depend on besides its states
            (flattened names of any observable of the model).
        parameter_names: the model parameters it uses (flattened names).
        n_indicators: number of event indicators.
        next_time: the next time event [s], or None.
        active: set while `simulate_with_events` drives the source.
    """

    state_names: Sequence[str] = ()
    input_names: Sequence[str] = ()
    parameter_names: Sequence[str] = ()
    n_indicators: int = 0
    next_time: float | None = None
    active: bool = False

    def start(self, t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Initialize the discrete part at the start time; returns the states."""
        return x

    def indicators(self, t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The event indicators; an event happens where one changes sign."""
        return np.zeros(0)

    def event(self, t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray
              ) -> tuple[np.ndarray, bool]:
        """Handle an event at `t`: returns the (possibly reset) states and whether the
        simulation must stop (terminate requested)."""
        return x, False

    def completed_step(self, t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray) -> bool:
        """Called after every accepted interval; True requests a step event at `t`."""
        return False


def event_sources(system: Any) -> list[tuple[str, EventSource]]:
    """``(path, source)`` of every component of `system` that declares events."""
    if not isinstance(system, Component):
        return []
    out = []
    for component in system.walk():
        source = getattr(component, "event_source", None)
        source = source() if callable(source) else None
        if source is not None:
            out.append((component.path, source))
    return out


class _Piece:
    """The model over one interval [t0, t0 + h] in normalized time s in [0, 1]: inputs
    ``c0 + c1 s``, time ``t0 + h s``."""

    def __init__(self, model: Model, rtol: float, atol: float) -> None:
        ode, alg, _ = model.closed_form()
        nu = model.nu
        c0, c1 = ca.SX.sym("c0", nu), ca.SX.sym("c1", nu)
        t0, h, s = ca.SX.sym("t0"), ca.SX.sym("h"), ca.SX.sym("s")
        self.nominal = np.array([model.info(n).nominal for n in model.state_names])
        xs = ca.SX.sym("xs", model.nx)
        ode, alg = ca.substitute([ode, alg], [model.u, model.x, model.t],
                                 [c0 + c1 * s, xs * ca.DM(self.nominal), t0 + h * s])
        dae: dict[str, Any] = {"x": xs, "t": s, "p": ca.vertcat(model.p, c0, c1, t0, h),
                               "ode": h * ode / ca.DM(self.nominal)}
        opts: dict[str, Any] = {"abstol": atol, "reltol": rtol, "max_num_steps": 100000,
                                "disable_internal_warnings": True, "show_eval_warnings": False}
        if model.nz:
            dae["z"], dae["alg"] = model.z, alg
            opts["calc_ic"] = True
        self.integrator = ca.integrator("event_piece", "cvodes" if model.is_ode else "idas",
                                        dae, 0.0, [1.0], opts)

    def __call__(self, x: np.ndarray, z: np.ndarray, p: np.ndarray, u0: np.ndarray,
                 u1: np.ndarray, t0: float, h: float) -> tuple[np.ndarray, np.ndarray]:
        out = self.integrator(x0=x / self.nominal, z0=z,
                              p=np.concatenate([p, u0, u1 - u0, [t0, h]]))
        return np.array(out["xf"]).ravel() * self.nominal, np.array(out["zf"]).ravel()


def simulate_with_events(system: Component | Model, t_end: float | None = None, *,
                         t: Sequence[float] | None = None, dt: float | None = None,
                         t_start: float = 0.0, inputs: Mapping[str, InputSpec] | None = None,
                         parameters: Mapping[str, float] | None = None,
                         initial: Mapping[str, float] | None = None, rtol: float = 1e-6,
                         atol: float = 1e-8, event_tolerance: float = 1e-10,
                         **ignored: Any) -> SimulationResult:
    """Simulate a system with events on an output grid (arguments as `simulate`).

    `event_tolerance` [s] is the width of the bracket a state event is located in. The
    result has the grid's points; ``stats["events"]`` lists ``(time, kind)`` of every event.
    """
    if not isinstance(system, Component):
        raise TypeError("simulate_with_events needs the System (its components declare the "
                        "events), not a compiled Model")
    wall = _time.perf_counter()
    sources = event_sources(system)
    model = system.compile()
    if t is not None:
        grid = np.asarray(t, dtype=float)
    else:
        if t_end is None:
            raise ValueError("give t_end or the grid t")
        n = max(1, int(round((t_end - t_start) / dt))) if dt else 500
        grid = np.linspace(t_start, t_end, n + 1)
    signals = [_Signal(name, (inputs or {}).get(name, float(model.u0[k])))
               for k, name in enumerate(model.input_names)]
    unknown = sorted(set(inputs or {}) - set(model.input_names))
    if unknown:
        raise KeyError(f"model {model.name!r} has no input(s) {unknown}; its inputs are "
                       f"{model.input_names}")
    breakpoints = np.concatenate([s.breakpoints() for s in signals] + [np.zeros(0)]
                                 + [np.asarray(tb.breakpoints, dtype=float)
                                    for tb in model.tables])
    stops = np.unique(np.concatenate([grid, breakpoints[(breakpoints > grid[0])
                                                        & (breakpoints < grid[-1])]]))
    p = model.parameter_vector(parameters)
    x, z = model.initial_values(dict(initial or {}))
    observe = model.observe_function
    obs_index = {n: k for k, n in enumerate(model.observable_names)}
    x_index = {n: k for k, n in enumerate(model.state_names)}
    p_index = {n: k for k, n in enumerate(model.parameter_names)}

    def u_at(tk: float) -> np.ndarray:
        return np.array([s.evaluate(np.array([tk]))[0] for s in signals]) if signals \
            else np.zeros(0)

    def observables(tk: float, xk: np.ndarray, zk: np.ndarray) -> np.ndarray:
        tables = np.array([float(tb(tk)) for tb in model.tables])
        return np.array(observe(tk, xk, zk, u_at(tk), tables, p)).ravel()

    def local(source: EventSource, tk: float, xk: np.ndarray, zk: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        obs = observables(tk, xk, zk) if source.input_names else None
        return (np.array([xk[x_index[n]] for n in source.state_names]),
                np.array([obs[obs_index[n]] for n in source.input_names]) if obs is not None
                else np.zeros(0),
                np.array([p[p_index[n]] for n in source.parameter_names]))

    def put(source: EventSource, xk: np.ndarray, values: np.ndarray) -> np.ndarray:
        xk = xk.copy()
        for n, v in zip(source.state_names, values, strict=True):
            xk[x_index[n]] = v
        return xk

    def all_indicators(tk: float, xk: np.ndarray, zk: np.ndarray) -> list[np.ndarray]:
        return [source.indicators(tk, *local(source, tk, xk, zk)) for _, source in sources]

    def crossed(before: list[np.ndarray], after: list[np.ndarray]) -> bool:
        return any(np.any((a > 0) != (b > 0)) for a, b in zip(before, after, strict=True))

    def handle(tk: float, xk: np.ndarray, zk: np.ndarray, kind: str) -> tuple[np.ndarray, bool]:
        events.append((tk, kind))
        stop = False
        for _, source in sources:
            values, terminate = source.event(tk, *local(source, tk, xk, zk))
            xk = put(source, xk, values)
            stop = stop or terminate
        return xk, stop

    for _, source in sources:
        source.active = True
    events: list[tuple[float, str]] = []
    piece = _Piece(model, rtol, atol) if model.nx else None
    rows: list[np.ndarray] = []
    tk = float(stops[0])
    try:
        for _, source in sources:
            x = put(source, x, source.start(tk, *local(source, tk, x, z)))
        z_now = all_indicators(tk, x, z)
        rows.append(observables(tk, x, z))
        for target in stops[1:]:
            target = float(target)
            count = 0
            while tk < target - 1e-13 * max(1.0, abs(target)):
                next_times = [s.next_time for _, s in sources if s.next_time is not None]
                t_next = min(next_times) if next_times else np.inf
                kind = "time" if t_next <= target + 1e-12 * max(1.0, abs(target)) else None
                end = min(target, t_next) if kind else target
                u0, u1 = u_at(tk), u_at(end)
                h = end - tk
                x1, z1 = piece(x, z, p, u0, u1, tk, h) if piece and h > 0 else (x, z)
                z_end = all_indicators(end, x1, z1)
                if crossed(z_now, z_end):
                    lo, hi = 0.0, h
                    while hi - lo > event_tolerance:
                        mid = 0.5 * (lo + hi)
                        xm, zm = piece(x, z, p, u0, u0 + (u1 - u0) * mid / h, tk, mid)
                        if crossed(z_now, all_indicators(tk + mid, xm, zm)):
                            hi, x1, z1 = mid, xm, zm
                        else:
                            lo = mid
                    end, kind = tk + hi, "state"
                tk, x, z = end, x1, z1
                step_event = any(source.completed_step(tk, *local(source, tk, x, z))
                                 for _, source in sources)
                if kind is None and step_event:
                    kind = "step"
                if kind is not None:
                    count += 1
                    if count > MAX_EVENTS_PER_INSTANT * len(stops):
                        raise SimulationError(
                            f"model {model.name!r}: more than {count - 1} events before "
                            f"t = {target:g} s (chattering or accumulating events)",
                            time=tk, state=dict(zip(model.state_names, x.tolist())))
                    x, stop = handle(tk, x, z, kind)
                    if stop:
                        break
                z_now = all_indicators(tk, x, z)
            else:
                rows.append(observables(tk, x, z))
                continue
            rows.append(observables(tk, x, z))
            break
    except RuntimeError as error:
        message = str(error).strip().splitlines()
        raise SimulationError(
            f"model {model.name!r}: integration failed after t = {tk:g} s "
            f"({message[-1] if message else 'unknown'})", time=tk,
            state=dict(zip(model.state_names, x.tolist()))) from None
    finally:
        for _, source in sources:
            source.active = False
    times = stops[:len(rows)]
    keep = np.isin(times, grid)
    values = np.array(rows).T[:, keep]
    units = {n: model.info(n).unit for n in model.observable_names}
    return SimulationResult(times[keep], model.observable_names, values,
                            dict(zip(model.parameter_names, p.tolist())),
                            {"wall_time": _time.perf_counter() - wall, "events": events,
                             "solver": "cvodes with event location"}, units)


register_event_simulator(lambda system: bool(event_sources(system)), simulate_with_events)
