"""Events: state events (zero crossings of event indicators), time events and step events,
for components whose behaviour changes discretely (an imported FMU with events, a check
valve seating, a hard stop).

A component declares its events by returning an `EventSource` from ``event_source()``.
`simulate` hands a system with such components to `simulate_with_events`, which integrates
the compiled model from event to event:

1. from the start, or the last event, up to the next time event (or held input step, or the
   end), the model is integrated by one CVODES call (IDAS for a DAE) that returns every
   output point in between: the integrator is not restarted at plain output points. With
   event indicators, one call spans at most twice the longer of the last two calls that
   ended at a crossing (doubled after each call that ends without one), so that what is
   integrated past a crossing, and discarded, stays about as long as what is kept;
2. the event indicators of every source are evaluated at those points; at the first pair of
   neighbouring points between which one changed sign, the crossing is located by root
   finding to `event_tolerance`, and the integration stops just after it. The first trial
   is the crossing along the cubic Hermite interpolant of the two points, re-integrated by
   CVODES from the point before it; the trials after it, a tiny step from a point already
   integrated, are micro-steps (one step of Heun's method, taken where its error estimate
   is below `MICRO_STEP_ERROR` of the integrator's tolerance, for an ODE);
3. sources that need it are told of every completed output point before the crossing
   (`completed_step`, FMI's completedIntegratorStep, in time order); a source may ask for a
   step event there, which ends the integration at that point;
4. at a state, time or step event every source runs its event iteration (for an FMU: Event
   Mode, new discrete states until converged, Continuous-Time Mode) and may reset its
   states, and the integration restarts from there. An indicator left a round-off from
   zero and moving back through it (a bounce leaves the ball just below the floor, rising)
   is caught by micro-steps before the next integration.

What is integrated past the first event of a call is discarded. An event source that is
not driven by this loop refuses to be evaluated (see `EventSource.active`), so that a model
with events is never integrated straight through them.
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

#: segment integrators kept per model (one per start time and output grid)
_CACHE_SIZE = 64

#: a trial of the crossing search is a micro-step (Heun's method from the nearer end of the
#: bracket) where the step's error estimate is below this fraction of the integrator's
#: tolerance, else a re-integration by CVODES
MICRO_STEP_ERROR = 1e-3


class EventSource:
    """The discrete part of one component, in terms of the flattened model's names.

    Attributes:
        state_names: the states it owns (flattened names); an event may reset them.
        input_names: the variables its indicators and events depend on besides its states
            (flattened names of any observable of the model).
        parameter_names: the model parameters it uses (flattened names).
        n_indicators: number of event indicators.
        next_time: the next time event [s], or None.
        needs_completed_step: whether `completed_step` must be called at the output points
            (None: where `completed_step` or `completed_steps` is overridden).
        active: set while `simulate_with_events` drives the source.
    """

    state_names: Sequence[str] = ()
    input_names: Sequence[str] = ()
    parameter_names: Sequence[str] = ()
    n_indicators: int = 0
    next_time: float | None = None
    needs_completed_step: bool | None = None
    active: bool = False

    def start(self, t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Initialize the discrete part at the start time; returns the states."""
        return x

    def indicators(self, t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The event indicators; an event happens where one changes sign."""
        return np.zeros(0)

    def indicators_at(self, t: np.ndarray, x: np.ndarray, u: np.ndarray, p: np.ndarray
                      ) -> np.ndarray:
        """The indicators at the times `t` [s] (one column per time; `x` and `u` one column
        per time too). Overridden where one call over many points is cheaper."""
        out = np.zeros((self.n_indicators, t.size))
        for k in range(t.size):
            out[:, k] = self.indicators(float(t[k]), x[:, k], u[:, k], p)
        return out

    def event(self, t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray
              ) -> tuple[np.ndarray, bool]:
        """Handle an event at `t`: returns the (possibly reset) states and whether the
        simulation must stop (terminate requested)."""
        return x, False

    def completed_step(self, t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray) -> bool:
        """Called at every completed output point, in time order; True requests a step
        event at `t`."""
        return False

    def completed_steps(self, t: np.ndarray, x: np.ndarray, u: np.ndarray, p: np.ndarray
                        ) -> int | None:
        """`completed_step` at the times `t` in order, up to the first that requests a step
        event: its index, or None."""
        for k in range(t.size):
            if self.completed_step(float(t[k]), x[:, k], u[:, k], p):
                return k
        return None


def _wants_steps(source: EventSource) -> bool:
    if source.needs_completed_step is not None:
        return bool(source.needs_completed_step)
    kind = type(source)
    return (kind.completed_step is not EventSource.completed_step
            or kind.completed_steps is not EventSource.completed_steps)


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


class _Buffered:
    """A Function called through CasADi's buffer interface: its inputs and outputs are
    arrays allocated once, so that a call builds no DM (a plain Python call of a Function
    costs about 0.1 ms in conversions, which for the small, frequent calls of the event loop
    is most of their cost). Positional arguments in input order; inputs not given keep
    their last values (zeros at first)."""

    def __init__(self, function: ca.Function) -> None:
        self.function = function
        self._buffer, self._evaluate = function.buffer()
        self._in = [np.zeros(function.nnz_in(i)) for i in range(function.n_in())]
        self._out = [np.zeros(function.nnz_out(i)) for i in range(function.n_out())]
        for i, array in enumerate(self._in):
            self._buffer.set_arg(i, memoryview(array))
        for i, array in enumerate(self._out):
            self._buffer.set_res(i, memoryview(array))

    def __call__(self, *args: Any) -> list[np.ndarray]:
        for array, value in zip(self._in, args):
            if array.size:
                # column by column, as CasADi stores a dense matrix
                array[:] = np.ravel(np.asarray(value, dtype=float), order="F")
        self._evaluate()
        return [array.copy() for array in self._out]


class _Integrators:
    """The model's integrators: over the output points of one segment (from an event to the
    next), with the inputs as controls ``c0 + c1 (t - t_ref)`` per output interval, and over
    one piece [t0, t0 + h] in normalized time (inputs linear between its ends) for locating
    a crossing. States are integrated scaled by their nominal values."""

    def __init__(self, model: Model, rtol: float, atol: float) -> None:
        ode, alg, _ = model.closed_form()
        nu = model.nu
        self.nominal = np.array([model.info(n).nominal for n in model.state_names])
        nominal = ca.DM(self.nominal)
        xs = ca.SX.sym("xs", model.nx)
        self.solver = "cvodes" if model.is_ode else "idas"
        self.opts: dict[str, Any] = {"abstol": atol, "reltol": rtol, "max_num_steps": 100000,
                                     "disable_internal_warnings": True,
                                     "show_eval_warnings": False}
        if model.nz:
            self.opts["calc_ic"] = True
        # segments: physical time, controls per output interval
        c0, c1, ref = ca.SX.sym("c0", nu), ca.SX.sym("c1", nu), ca.SX.sym("ref")
        f, g = ca.substitute([ode, alg], [model.u, model.x],
                             [c0 + c1 * (model.t - ref), xs * nominal])
        self.dae: dict[str, Any] = {"x": xs, "t": model.t, "p": model.p,
                                    "u": ca.vertcat(c0, c1, ref), "ode": f / nominal}
        if model.nz:
            self.dae["z"], self.dae["alg"] = model.z, g
        self._segments: dict[bytes, _Buffered] = {}
        # pieces: normalized time s in [0, 1], t = t0 + h s, inputs a0 + a1 s
        a0, a1 = ca.SX.sym("a0", nu), ca.SX.sym("a1", nu)
        t0, h, s = ca.SX.sym("t0"), ca.SX.sym("h"), ca.SX.sym("s")
        f, g = ca.substitute([ode, alg], [model.u, model.x, model.t],
                             [a0 + a1 * s, xs * nominal, t0 + h * s])
        piece: dict[str, Any] = {"x": xs, "t": s, "p": ca.vertcat(model.p, a0, a1, t0, h),
                                 "ode": h * f / nominal}
        if model.nz:
            piece["z"], piece["alg"] = model.z, g
        self.piece_integrator = _Buffered(ca.integrator("event_piece", self.solver, piece,
                                                        0.0, [1.0], self.opts))
        # An ODE's micro-steps: Heun's method over [t0, t0 + h] (inputs ua at t0, ub at the
        # end) with the Euler-Heun difference as its error estimate, for the trials of the
        # crossing search that lie a tiny step from a point already integrated.
        self.rtol, self.atol = rtol, atol
        self.rhs: _Buffered | None = None
        self.micro: _Buffered | None = None
        if not model.nz:
            rhs = ca.Function("event_rhs", [model.t, model.x, model.u, model.p], [ode])
            t0, h = ca.SX.sym("t0"), ca.SX.sym("h")
            x0, ua, ub = ca.SX.sym("x0", model.nx), ca.SX.sym("ua", nu), ca.SX.sym("ub", nu)
            fa = rhs(t0, x0, ua, model.p)
            fb = rhs(t0 + h, x0 + h * fa, ub, model.p)
            self.rhs = _Buffered(rhs)
            self.micro = _Buffered(ca.Function("event_micro_step",
                                               [t0, h, x0, ua, ub, model.p],
                                               [x0 + 0.5 * h * (fa + fb), 0.5 * h * (fb - fa)]))

    def segment(self, t0: float, times: np.ndarray, x: np.ndarray, z: np.ndarray,
                p: np.ndarray, controls: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """States and algebraics at `times` (one column each), from (x, z) at `t0`."""
        key = np.concatenate([[t0], times]).tobytes()
        integrator = self._segments.get(key)
        if integrator is None:
            if len(self._segments) >= _CACHE_SIZE:
                self._segments.pop(next(iter(self._segments)))
            integrator = _Buffered(ca.integrator("event_segment", self.solver, self.dae,
                                                 float(t0), times.tolist(), self.opts))
            self._segments[key] = integrator
        xf, zf = integrator(x / self.nominal, z, p, controls)[:2]
        n = times.size
        return (xf.reshape(n, -1).T * self.nominal[:, None], zf.reshape(n, -1).T)

    def micro_step(self, t0: float, h: float, x: np.ndarray, ua: np.ndarray, ub: np.ndarray,
                   p: np.ndarray) -> np.ndarray | None:
        """The states at t0 + h [s] (h of either sign) by one step of Heun's method from `x`
        at t0, or None (a DAE, or an error estimate above `MICRO_STEP_ERROR` of the
        integrator's tolerance, weighted as CVODES weighs it)."""
        if self.micro is None:
            return None
        xh, err = self.micro(t0, h, x, ua, ub, p)
        weight = self.rtol * np.abs(x) + self.atol * self.nominal
        if not (np.all(np.isfinite(xh)) and np.all(np.abs(err) <= MICRO_STEP_ERROR * weight)):
            return None
        return xh

    def piece(self, x: np.ndarray, z: np.ndarray, p: np.ndarray, u0: np.ndarray,
              u1: np.ndarray, t0: float, h: float) -> tuple[np.ndarray, np.ndarray]:
        """States and algebraics at t0 + h from (x, z) at t0, inputs linear from u0 to u1."""
        xf, zf = self.piece_integrator(x / self.nominal, z,
                                       np.concatenate([p, u0, u1 - u0, [t0, h]]))[:2]
        return xf * self.nominal, zf


def _controls(times: np.ndarray, signals: list[_Signal]) -> np.ndarray:
    """Column k: the inputs ``c0 + c1 (t - t_ref)`` on (times[k], times[k+1]], with t_ref the
    last breakpoint before the interval (the last point where a callable is given), so that
    the controls, and hence the integrator's stops, change only where an input changes its
    piece."""
    n = times.size - 1
    nu = len(signals)
    if any(sig.piecewise_on_grid for sig in signals):
        reference = times[:-1]
    else:
        bps = np.unique(np.concatenate([times[:1]] + [sig.breakpoints() for sig in signals]))
        bps = bps[bps >= times[0]]
        reference = bps[np.searchsorted(bps, times[:-1], side="right") - 1]
    U = np.zeros((2 * nu + 1, n))
    for s, sig in enumerate(signals):
        c0, c1 = sig.segments(times, reference)
        U[s], U[nu + s] = c0, c1
    U[2 * nu] = reference
    return U


def _cached(system: Component, model: Model, sources: list[tuple[str, EventSource]]
            ) -> Model:
    """The model compiled earlier from `system` if it has the same functions and event
    sources (with its integrators and mapped functions), else `model`, kept for later."""
    cache = system.__dict__.setdefault("_event_models", {})
    key = (model.dae_function.serialize(), model.observe_function.serialize(),
           tuple(model.state_names), tuple(id(source) for _, source in sources))
    if key not in cache:
        if len(cache) >= 4:
            cache.pop(next(iter(cache)))
        cache[key] = model
    return cache[key]


def _crossed(before: np.ndarray, after: np.ndarray) -> np.ndarray:
    """Which indicators changed sign (positive on one side only)."""
    return (before > 0) != (after > 0)


def simulate_with_events(system: Component | Model, t_end: float | None = None, *,
                         t: Sequence[float] | None = None, dt: float | None = None,
                         t_start: float = 0.0, inputs: Mapping[str, InputSpec] | None = None,
                         parameters: Mapping[str, float] | None = None,
                         initial: Mapping[str, float] | None = None, rtol: float = 1e-6,
                         atol: float = 1e-8, event_tolerance: float = 1e-10,
                         **ignored: Any) -> SimulationResult:
    """Simulate a system with events on an output grid (arguments as `simulate`).

    `event_tolerance` [s] is the width of the bracket a state event is located in; the
    event is handled at its upper end, where the indicator has changed sign. The result has
    the grid's points; ``stats["events"]`` lists ``(time, kind)`` of every event and
    ``stats["segments"]`` counts the integrator calls between events, ``stats["integrated"]``
    is the time they spanned together [s] (what lies past a crossing included),
    ``stats["reintegrations"]`` and ``stats["micro_steps"]`` count the trials of the
    crossing searches by CVODES and by micro-steps.
    """
    if not isinstance(system, Component):
        raise TypeError("simulate_with_events needs the System (its components declare the "
                        "events), not a compiled Model")
    wall = _time.perf_counter()
    sources = event_sources(system)
    model = _cached(system, system.compile(), sources)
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
    inside = (breakpoints > grid[0]) & (breakpoints < grid[-1])
    stops = np.unique(np.concatenate([grid, breakpoints[inside]]))
    # a held step is a discontinuity of the model: the integration restarts there
    held = [s.breakpoints() for s in signals if s.table is not None
            and s.table.interpolation == "hold"]
    held += [np.asarray(tb.breakpoints, dtype=float) for tb in model.tables
             if tb.interpolation == "hold"]
    restarts = np.unique(np.concatenate(held + [np.zeros(0)]))
    restarts = restarts[(restarts > grid[0]) & (restarts < grid[-1])]
    p = model.parameter_vector(parameters)
    x, z = model.initial_values(dict(initial or {}), p)
    observe = model.observe_function
    obs_index = {n: k for k, n in enumerate(model.observable_names)}
    x_index = {n: k for k, n in enumerate(model.state_names)}
    p_index = {n: k for k, n in enumerate(model.parameter_names)}
    maps = model.__dict__.setdefault("_event_observe_maps", {})

    def u_at(ts: np.ndarray) -> np.ndarray:
        return (np.vstack([s.evaluate(ts) for s in signals]) if signals
                else np.zeros((0, ts.size)))

    def observables(ts: np.ndarray, X: np.ndarray, Z: np.ndarray) -> np.ndarray:
        """Every observable at the times `ts` (one column each)."""
        n = ts.size
        if not n:
            return np.zeros((len(model.observable_names), 0))
        # one mapped Function per power of two, the last point repeated to fill it
        width = 1 << max(0, (n - 1).bit_length())
        if width not in maps:
            maps[width] = _Buffered(observe.map(width))
        pad = np.full(width - n, n - 1, dtype=int)
        columns = np.concatenate([np.arange(n), pad])
        tables = (np.vstack([np.asarray(tb(ts), dtype=float).reshape(-1)
                             for tb in model.tables]) if model.tables
                  else np.zeros((0, n)))
        out = maps[width](ts[columns].reshape(1, -1), X[:, columns], Z[:, columns],
                          u_at(ts)[:, columns], tables[:, columns],
                          np.tile(p.reshape(-1, 1), (1, width)))[0]
        return out.reshape(width, -1).T[:, :n]

    views = []
    for _, source in sources:
        views.append((np.array([x_index[n] for n in source.state_names], dtype=int),
                      np.array([obs_index[n] for n in source.input_names], dtype=int),
                      np.array([p[p_index[n]] for n in source.parameter_names])))

    def local(k: int, X: np.ndarray, obs: np.ndarray | None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The states, inputs and parameters of source k at the points (columns)."""
        xi, ui, pk = views[k]
        u = obs[ui] if obs is not None and ui.size else np.zeros((0, X.shape[1]))
        return X[xi], u, pk

    any_inputs = any(v[1].size for v in views)
    wants_steps = [_wants_steps(source) for _, source in sources]
    n_indicators = sum(s.n_indicators for _, s in sources)

    def indicators(ts: np.ndarray, X: np.ndarray, Z: np.ndarray,
                   obs: np.ndarray | None = None) -> np.ndarray:
        """All sources' indicators at the points, stacked (one column per point)."""
        if not n_indicators:
            return np.zeros((0, ts.size))
        if obs is None and any_inputs:
            obs = observables(ts, X, Z)
        return np.vstack([source.indicators_at(ts, *local(k, X, obs))
                          for k, (_, source) in enumerate(sources) if source.n_indicators])

    def handle(tk: float, xk: np.ndarray, zk: np.ndarray, kind: str) -> tuple[np.ndarray, bool]:
        events.append((tk, kind))
        stop = False
        X = xk.reshape(-1, 1)
        obs = observables(np.array([tk]), X, zk.reshape(-1, 1)) if any_inputs else None
        for k, (_, source) in enumerate(sources):
            xs, us, pk = local(k, X, obs)
            values, terminate = source.event(tk, xs[:, 0], us[:, 0], pk)
            xk = xk.copy()
            xk[views[k][0]] = values
            X = xk.reshape(-1, 1)
            stop = stop or terminate
        return xk, stop

    def rates(tk: float, xk: np.ndarray, zk: np.ndarray) -> np.ndarray:
        u = u_at(np.array([tk]))[:, 0]
        if integrators is not None and integrators.rhs is not None:
            return integrators.rhs(tk, xk, u, p)[0]
        tables = np.array([float(tb(tk)) for tb in model.tables])
        return np.array(model.dae_function(tk, xk, zk, u, tables, p)[0],
                        dtype=float).ravel()

    def tolerance(tk: float) -> float:
        """`event_tolerance`, or a few units of round-off of the time where that is wider
        (a bracket cannot shrink below it)."""
        return max(event_tolerance, 4.0 * float(np.spacing(max(abs(tk), 1.0))))

    def hermite_guess(lo: float, x_lo: np.ndarray, z_lo: np.ndarray, g_lo: np.ndarray,
                      hi: float, x_hi: np.ndarray, z_hi: np.ndarray) -> float | None:
        """The first crossing along the cubic Hermite interpolant of the states on
        [lo, hi] (algebraics linear), as a fraction of the interval, or None if none is
        seen: the indicators sampled at 32 points, then at 32 points between the two around
        the crossing, and interpolated linearly between the two around it there (the
        linear interpolation over 1/1024 of the interval is what keeps the guess within
        micro-step reach of the root on a coarse output grid)."""
        h = hi - lo
        f_lo, f_hi = rates(lo, x_lo, z_lo) * h, rates(hi, x_hi, z_hi) * h
        s0, g0, s1 = 0.0, g_lo, 1.0
        for _ in range(2):
            s = s0 + (s1 - s0) * np.linspace(0.0, 1.0, 33)[1:]
            h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
            h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
            X = (np.outer(x_lo, h00) + np.outer(f_lo, h10) + np.outer(x_hi, h01)
                 + np.outer(f_hi, h11))
            Z = np.outer(z_lo, 1 - s) + np.outer(z_hi, s)
            G = indicators(lo + s * h, X, Z)
            hit = np.flatnonzero(np.any(_crossed(g_lo[:, None], G), axis=0))
            if not hit.size:
                return None
            k = int(hit[0])
            if k:
                s0, g0 = float(s[k - 1]), G[:, k - 1]
            s1, g1 = float(s[k]), G[:, k]
        changed = _crossed(g0, g1)
        a, b = g0[changed], g1[changed]
        with np.errstate(divide="ignore", invalid="ignore"):
            fraction = np.where(a != b, a / (a - b), 0.5)
        return s0 + float(np.min(np.clip(fraction, 0.0, 1.0))) * (s1 - s0)

    def micro(t0: float, x0: np.ndarray, t1: float) -> np.ndarray | None:
        """The states at t1 by one micro-step from (t0, x0), where it is accurate."""
        if integrators is None:
            return None
        u = u_at(np.array([t0, t1]))
        out = integrators.micro_step(t0, t1 - t0, x0, u[:, 0], u[:, 1], p)
        work["micro_steps"] += out is not None
        return out

    def trial(lo: float, x_lo: np.ndarray, z_lo: np.ndarray, hi: float, x_hi: np.ndarray,
              mid: float) -> tuple[np.ndarray, np.ndarray]:
        """(states, algebraics) at `mid` in (lo, hi): a micro-step from the nearer end
        where its error estimate allows, else a re-integration from lo."""
        if integrators is None:
            return x_lo, z_lo  # no states: the indicators depend on time and inputs only
        x_mid = micro(lo, x_lo, mid) if mid - lo <= hi - mid else micro(hi, x_hi, mid)
        if x_mid is not None:
            return x_mid, z_lo
        u = u_at(np.array([lo, mid]))
        work["reintegrations"] += 1
        return integrators.piece(x_lo, z_lo, p, u[:, 0], u[:, 1], lo, mid - lo)

    def locate(lo: float, x_lo: np.ndarray, z_lo: np.ndarray, g_lo: np.ndarray, hi: float,
               x_hi: np.ndarray, z_hi: np.ndarray, g_hi: np.ndarray, guess: bool = True
               ) -> tuple[float, np.ndarray, np.ndarray]:
        """The first crossing in (lo, hi]: (time, states, algebraics) just after it, within
        `event_tolerance`.

        Each trial estimates the root of every indicator that changed sign, the earliest
        taken: with `guess`, the first is the crossing of the indicators along the cubic
        Hermite interpolant of the two points (their derivatives from the model); then the
        secant through the last two trials where it falls inside the bracket (near the
        root, where the trials are close together, it is nearly exact), else regula falsi
        with the Illinois halving, which keeps both ends moving; bisection when the bracket
        has not halved in three trials. The trial is then put half a tolerance past the
        estimate, away from the nearer end, so that an accurate estimate closes the
        bracket in one trial more. A trial a tiny step from either end is a micro-step
        from it (`trial`), any other one a re-integration from the last point before the
        crossing."""
        side = 0
        w_lo = w_hi = 1.0
        tol = tolerance(hi)
        # a bracket of one tolerance, up to the round-off of the times, is done
        wide = tol + 4.0 * float(np.spacing(max(abs(hi), 1.0)))
        first = hermite_guess(lo, x_lo, z_lo, g_lo, hi, x_hi, z_hi) \
            if guess and hi - lo > wide else None
        recent: list[tuple[float, np.ndarray]] = []  # the last two trials (time, indicators)
        widths = [hi - lo]
        while hi - lo > wide:
            changed = _crossed(g_lo, g_hi)
            estimate = None
            if first is not None:
                estimate, first = lo + first * (hi - lo), None
            elif len(widths) > 3 and hi - lo > 0.5 * widths[-4]:
                estimate = 0.5 * (lo + hi)
            elif len(recent) == 2:
                (ta, ga), (tb, gb) = recent
                a, b = ga[changed], gb[changed]
                with np.errstate(divide="ignore", invalid="ignore"):
                    roots = np.where(a != b, tb - b * (tb - ta) / (b - a), np.nan)
                roots = roots[(roots > lo) & (roots < hi)]
                if roots.size:
                    estimate = float(np.min(roots))
            if estimate is None:
                a, b = g_lo[changed] * w_lo, g_hi[changed] * w_hi
                with np.errstate(divide="ignore", invalid="ignore"):
                    fraction = np.where(a != b, a / (a - b), 0.5)
                estimate = lo + float(np.min(np.clip(fraction, 0.0, 1.0))) * (hi - lo)
            aim = estimate + 0.5 * tol if estimate - lo <= hi - estimate else \
                estimate - 0.5 * tol
            margin = min(0.25 * tol, 0.25 * (hi - lo))
            mid = min(max(aim, lo + margin), hi - margin)
            x_mid, z_mid = trial(lo, x_lo, z_lo, hi, x_hi, mid)
            g_mid = indicators(np.array([mid]), x_mid.reshape(-1, 1),
                               z_mid.reshape(-1, 1))[:, 0]
            recent = [*recent[-1:], (mid, g_mid)]
            if np.any(_crossed(g_lo, g_mid)):
                hi, x_hi, z_hi, g_hi = mid, x_mid, z_mid, g_mid
                w_lo, w_hi = (0.5 * w_lo if side == 1 else 1.0), 1.0
                side = 1
            else:
                lo, x_lo, z_lo, g_lo = mid, x_mid, z_mid, g_mid
                w_lo, w_hi = 1.0, (0.5 * w_hi if side == -1 else 1.0)
                side = -1
            widths.append(hi - lo)
        return hi, x_hi, z_hi

    def imminent(tk: float, xk: np.ndarray, zk: np.ndarray, g: np.ndarray, limit: float
                 ) -> tuple[float, np.ndarray, np.ndarray] | None:
        """A crossing within micro-step reach of `tk` (before `limit`), as (time, states,
        indicators) just past it, or None. An event often leaves an indicator a
        round-off away from zero and moving back through it (a bounce leaves the ball just
        below the floor, rising): its rate, from the indicators one tolerance later,
        predicts the crossing, which a micro-step then brackets without integrating the
        segment that follows."""
        if integrators is None or integrators.micro is None or not n_indicators:
            return None
        eps = tolerance(tk)
        ahead = tk + eps
        if ahead >= limit:
            return None
        x1 = micro(tk, xk, ahead)
        if x1 is None:
            return None
        g1 = indicators(np.array([ahead]), x1.reshape(-1, 1), zk.reshape(-1, 1))[:, 0]
        if np.any(_crossed(g, g1)):
            return ahead, x1, g1
        slope = (g1 - g) / eps
        approaching = ((g > 0) & (slope < 0)) | ((g <= 0) & (slope > 0))
        if not np.any(approaching):
            return None
        delay = float(np.min(np.abs(g[approaching] / slope[approaching])))
        target = tk + 1.1 * delay + 0.25 * eps  # just past the predicted crossing
        if not target < limit:
            return None
        xt = micro(tk, xk, target)
        if xt is None:
            return None
        gt = indicators(np.array([target]), xt.reshape(-1, 1), zk.reshape(-1, 1))[:, 0]
        return (target, xt, gt) if np.any(_crossed(g, gt)) else None

    for _, source in sources:
        source.active = True
    events: list[tuple[float, str]] = []
    cache = model.__dict__.setdefault("_event_integrators", {})
    integrators = cache.get((rtol, atol))
    if integrators is None and model.nx:
        integrators = cache[rtol, atol] = _Integrators(model, rtol, atol)
    # the points kept and their observables, computed before the next event changes the
    # discrete states they may depend on
    out_times: list[np.ndarray] = [stops[:1]]
    out_values: list[np.ndarray] = []
    tk = float(stops[0])
    n_segments = 0
    work = {"integrated": 0.0, "reintegrations": 0, "micro_steps": 0}
    same_instant = 0
    just_after_event = False
    # With indicators, an integration spans at most `span`: twice the longer of the last two
    # integrations that ended at a crossing (the first one runs to the stop; two crossings
    # close together do not shrink it), doubled after each that ends without one, so that
    # what is integrated past a crossing, and discarded, stays about as long as what is
    # kept.
    span = np.inf
    found: list[float] = []  # lengths of the last two integrations that ended at a crossing
    try:
        for k, (_, source) in enumerate(sources):
            X0 = x.reshape(-1, 1)
            xs, us, pk = local(k, X0, observables(np.array([tk]), X0, z.reshape(-1, 1))
                               if any_inputs else None)
            x = x.copy()
            x[views[k][0]] = source.start(tk, xs[:, 0], us[:, 0], pk)
        out_values.append(observables(np.array([tk]), x.reshape(-1, 1), z.reshape(-1, 1)))
        g_now = indicators(np.array([tk]), x.reshape(-1, 1), z.reshape(-1, 1))[:, 0]
        end_time = float(stops[-1])
        scale = max(1.0, abs(end_time))
        while tk < end_time - 1e-13 * scale:
            next_times = [s.next_time for _, s in sources if s.next_time is not None]
            t_event = min(next_times) if next_times else np.inf
            later = restarts[restarts > tk + 1e-13 * scale]
            t_stop = min(end_time, float(later[0]) if later.size else np.inf)
            kind = "time" if t_event <= t_stop + 1e-12 * scale else None
            t_stop = min(t_stop, t_event)
            # the output points up to the stop, and the stop itself
            times = stops[(stops > tk + 1e-13 * scale) & (stops < t_stop - 1e-13 * scale)]
            times = np.append(times, t_stop)
            soon = imminent(tk, x, z, g_now, float(times[0])) if just_after_event else None
            just_after_event = False
            if soon is not None:
                # a crossing right after the event, bracketed by micro-steps
                end, xe, ze = locate(tk, x, z, g_now, soon[0], soon[1], z, soon[2],
                                     guess=False)
                kind, n_keep, obs = "state", 0, None
                times, X, Z = times[:0], np.zeros((model.nx, 0)), np.zeros((model.nz, 0))
            else:
                if n_indicators and times.size > 1:
                    # at least the first output point, however short the span
                    n = max(1, int(np.searchsorted(times, tk + span, side="right")))
                    if n < times.size:
                        times, kind = times[:n], None  # a chunk ending before the stop
                if integrators is not None:
                    span_start = tk
                    full = np.concatenate([[tk], times])
                    X, Z = integrators.segment(tk, times, x, z, p, _controls(full, signals))
                    n_segments += 1
                    work["integrated"] += float(times[-1]) - tk
                else:
                    X, Z = np.zeros((0, times.size)), np.zeros((model.nz, times.size))
                if not np.all(np.isfinite(X)):
                    raise RuntimeError("the state became non-finite")
                obs = observables(times, X, Z) if any_inputs else None
                G = indicators(times, X, Z, obs)
                # the first interval in which an indicator changed sign
                before = np.column_stack([g_now, G[:, :-1]]) if G.size else G
                changed = np.any(_crossed(before, G), axis=0) if G.size else \
                    np.zeros(times.size, dtype=bool)
                first = int(np.argmax(changed)) if np.any(changed) else None
                # completed steps: every output point before the crossing (or the stop)
                last = times.size - 1 if first is None else first - 1
                step_at = None
                if last >= 0:
                    for k, (_, source) in enumerate(sources):
                        if not wants_steps[k]:
                            continue
                        xs, us, pk = local(k, X[:, :last + 1],
                                           None if obs is None else obs[:, :last + 1])
                        hit = source.completed_steps(times[:last + 1], xs, us, pk)
                        if hit is not None and (step_at is None or hit < step_at):
                            step_at = hit
                            last = hit
                if step_at is not None:
                    end, kind, n_keep = float(times[step_at]), "step", step_at + 1
                    xe, ze = X[:, step_at], Z[:, step_at]
                elif first is not None:
                    lo = tk if first == 0 else float(times[first - 1])
                    x_lo = x if first == 0 else X[:, first - 1]
                    z_lo = z if first == 0 else Z[:, first - 1]
                    g_lo = g_now if first == 0 else G[:, first - 1]
                    end, xe, ze = locate(lo, x_lo, z_lo, g_lo, float(times[first]),
                                         X[:, first], Z[:, first], G[:, first])
                    kind, n_keep = "state", first
                    if end >= float(times[first]) - 1e-13 * scale:
                        n_keep = first + 1  # located at the output point itself
                    if integrators is not None:
                        found = [*found[-1:], end - span_start]
                        span = 2.0 * max(found)
                else:
                    end, xe, ze, n_keep = float(times[-1]), X[:, -1], Z[:, -1], times.size
                    if kind is None and integrators is not None:
                        span = 2.0 * max(span if np.isfinite(span) else 0.0,
                                         end - span_start)
            if kind is not None and n_keep and float(times[n_keep - 1]) == end:
                n_keep -= 1  # the event point is an output point: reported after the event
            out_times.append(times[:n_keep])
            out_values.append(obs[:, :n_keep] if obs is not None else
                              observables(times[:n_keep], X[:, :n_keep], Z[:, :n_keep]))
            same_instant = same_instant + 1 if kind is not None and end - tk <= \
                event_tolerance else 0
            if same_instant > MAX_EVENTS_PER_INSTANT or \
                    len(events) > MAX_EVENTS_PER_INSTANT * stops.size:
                raise SimulationError(
                    f"model {model.name!r}: more than {MAX_EVENTS_PER_INSTANT} events at "
                    f"t = {end:g} s (chattering or accumulating events)",
                    time=end, state=dict(zip(model.state_names, xe.tolist())))
            tk, x, z = end, xe, ze
            stop = False
            if kind is not None:
                just_after_event = True
                x, stop = handle(tk, x, z, kind)
                if tk in stops:
                    out_times.append(np.array([tk]))
                    out_values.append(observables(np.array([tk]), x.reshape(-1, 1),
                                                  z.reshape(-1, 1)))
            if stop:
                break
            g_now = indicators(np.array([tk]), x.reshape(-1, 1), z.reshape(-1, 1))[:, 0]
    except RuntimeError as error:
        message = str(error).strip().splitlines()
        raise SimulationError(
            f"model {model.name!r}: integration failed after t = {tk:g} s "
            f"({message[-1] if message else 'unknown'})", time=tk,
            state=dict(zip(model.state_names, x.tolist()))) from None
    finally:
        for _, source in sources:
            source.active = False
    times = np.concatenate(out_times)
    keep = np.isin(times, grid)
    times, values = times[keep], np.hstack(out_values)[:, keep]
    units = {n: model.info(n).unit for n in [*model.observable_names, *model.parameter_names]}
    result = SimulationResult(times, model.observable_names, values,
                              dict(zip(model.parameter_names, p.tolist())),
                              {"wall_time": _time.perf_counter() - wall, "events": events,
                               "segments": n_segments, **work,
                               "solver": f"{integrators.solver if integrators else 'none'} "
                                         f"from event to event"}, units)
    # The display units, as on simulate's results (in_units, to_csv(units="display")).
    result.display_units = {n: model.info(n).display_unit for n in units
                            if model.info(n).display_unit}
    return result


register_event_simulator(lambda system: bool(event_sources(system)), simulate_with_events)
