# One module on purpose: input signals, breakpoint segments, the integrator calls with their
# fallback and the result share the grid and segment state of one run.
"""Time-domain simulation with CasADi's integrators.

Compiled (``jit=True``), ``solver="auto"`` integrates by CasADi's Rosenbrock-Wanner
integrator: an L-stable one-step method of order 5 with an embedded method of order 4, for
ODEs and semi-explicit index-1 DAEs. A one-step method carries no history from one step to
the next, so a held input that steps, or a table whose slope changes, costs nothing beyond
ending a step there: the whole run is one call into compiled code, with no restart of any
kind. Interpreted (the default), it integrates by CVODES (ODEs) or IDAS (DAEs), multistep
methods with longer steps, restarted at every held input step (their history would carry
across the jump) and nowhere else.

Inputs and internal time tables are fed to the integrator as piecewise signals
``value(t) = c0 + c1 (t - t_k)`` on each interval of the integration grid, and the grid
holds every breakpoint, so a step or a kink of a time table falls exactly on the end of an
interval instead of being stepped over. Every output interval ends a step: the dense
output of a step across an output time loses accuracy where a law changes sharply within
the step (a check valve opening, a cavitation limit), which the step's error estimate at its
end does not see.
"""

from __future__ import annotations

import csv
import math
import time as _time
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, Union

import casadi as ca
import numpy as np

from .component import Component, TimeTable
from .errors import InitializationError, SimulationError
from .model import Model, jit_options
from .monitors import check_plausibility
from .units import convert
from .validation import check_simulate_arguments

InputSpec = Union[float, Callable[[float], float], TimeTable]


class SimulationResult:
    """Named trajectories on a time grid: ``res["motor.w"]``, ``res.t``.

    Every variable of the flattened model is available, including the ones eliminated as
    aliases or solved explicitly, and the parameters (as constants).
    """

    def __init__(self, t: np.ndarray, names: Sequence[str], values: np.ndarray | None,
                 parameters: Mapping[str, float], stats: Mapping[str, Any] | None = None,
                 units: Mapping[str, str] | None = None,
                 known: Mapping[str, np.ndarray] | None = None,
                 evaluate: Callable[[], np.ndarray] | None = None) -> None:
        """`values` holds one row per name; alternatively `known` gives some rows (states,
        inputs) at once and `evaluate` computes all rows on first access to another name."""
        self.t = np.asarray(t, dtype=float)
        self.names = list(names)
        self._index = {n: k for k, n in enumerate(self.names)}
        self._values = (None if values is None
                        else np.asarray(values, dtype=float).reshape(len(self.names), -1))
        self._known = dict(known or {})
        self._evaluate = evaluate
        self.parameters = dict(parameters)
        self.stats = dict(stats or {})
        self.units = dict(units or {})
        #: The display unit of each trajectory that has one ("bar", "rpm"; see
        #: `hydrocomp.variables.Variable.display_unit`), used where ``units="display"``.
        self.display_units: dict[str, str] = {}
        #: `PlausibilityWarning`s: values outside their physical range (see monitors.py).
        self.warnings: list[Any] = []
        #: (t, X, Z, U, T, p): the raw trajectories of a `simulate` run on its output grid.
        self.raw: tuple[Any, ...] | None = None

    @property
    def values(self) -> np.ndarray:
        """All trajectories, one row per name in `names`."""
        if self._values is None:
            self._values = np.asarray(self._evaluate(), dtype=float).reshape(
                len(self.names), -1)
        return self._values

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time":
            return self.t
        if self._values is None and name in self._known:
            return self._known[name]
        if name in self._index:
            return self.values[self._index[name]]
        if name in self.parameters:
            return np.full_like(self.t, self.parameters[name])
        import difflib

        close = difflib.get_close_matches(name, self.names, n=3)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        raise KeyError(f"no trajectory named {name!r}{hint}")

    def __contains__(self, name: str) -> bool:
        return name in self._index or name in self.parameters or name == "time"

    def final(self, name: str) -> float:
        return float(self[name][-1])

    def in_units(self, name: str, units: Mapping[str, str] | str | None = None
                 ) -> tuple[np.ndarray, str]:
        """The trajectory `name` and its unit, converted to ``units[name]`` if given
        (``{"shaft.w": "rpm", "hose.p": "MPa"}``); ``units="display"``: to the display unit
        its component declares (`display_units`), SI where it declares none."""
        unit = self.units.get(name, "s" if name == "time" else "")
        if isinstance(units, str):
            if units != "display":
                raise ValueError(f"units must be a mapping of names to units or 'display', "
                                 f"got {units!r}")
            units = self.display_units
        display = (units or {}).get(name)
        if display is None or display == unit:
            return self[name], unit
        return convert(self[name], unit, display, f"units[{name!r}]"), display

    def to_csv(self, path: str | Path, names: Sequence[str] | None = None, *,
               units: Mapping[str, str] | str | None = None) -> Path:
        """Write ``time`` and the chosen trajectories (default: all) as CSV; each header is
        ``name [unit]``, in SI or in the display unit given in `units` (``"display"``: the
        components' display units)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        names = list(names) if names is not None else self.names
        columns = [self.in_units(n, units) for n in ["time"] + names]
        with path.open("w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow([f"{n} [{u}]" if u else n
                             for n, (_, u) in zip(["time"] + names, columns)])
            columns = np.vstack([values for values, _ in columns]).T
            writer.writerows(columns.tolist())
        return path

    def plot(self, names: Sequence[str], path: str | Path | None = None, *,
             scale: Mapping[str, float] | None = None, title: str = "",
             units: Mapping[str, str] | str | None = None):
        """Quick plot of some trajectories against time, one axis each, in SI or in the
        display units given in `units` (``{"shaft.w": "rpm"}``; ``"display"``: the
        components' display units). Returns the figure; saves it when `path` is given."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(len(names), 1, sharex=True, figsize=(7, 1.8 * len(names)),
                                 squeeze=False)
        for ax, name in zip(axes[:, 0], names):
            factor = (scale or {}).get(name, 1.0)
            values, unit = self.in_units(name, units)
            ax.plot(self.t, values * factor)
            ax.set_ylabel(f"{name}\n[{unit}]" if unit and factor == 1.0 else name)
            ax.grid(True, alpha=0.3)
        axes[-1, 0].set_xlabel("time [s]")
        if title:
            fig.suptitle(title)
        fig.tight_layout()
        if path is not None:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            fig.savefig(path, dpi=120)
            plt.close(fig)
        return fig

    def _repr_html_(self) -> str:
        """Jupyter shows a result as a table of its trajectories: unit (the display unit
        where there is one), first, last, least and largest value."""
        import html

        rows = []
        for name in self.names[:_HTML_ROWS]:
            values, unit = self.in_units(name, "display")
            cells = [name, unit] + [f"{v:.6g}" for v in (values[0], values[-1], np.min(values),
                                                         np.max(values))]
            rows.append("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in cells)
                        + "</tr>")
        more = len(self.names) - _HTML_ROWS
        note = f"<p>... and {more} more</p>" if more > 0 else ""
        head = "".join(f"<th>{h}</th>" for h in ("name", "unit", "first", "last", "min",
                                                 "max"))
        return (f"<p>SimulationResult: {len(self.names)} trajectories, t = {self.t[0]:g} .. "
                f"{self.t[-1]:g} s, {self.t.size} points</p><table><tr>{head}</tr>"
                f"{''.join(rows)}</table>{note}")


#: rows of a result's table in Jupyter
_HTML_ROWS = 40


# ---------------------------------------------------------------------------------- inputs
class _Signal:
    """One piecewise signal on the integration grid."""

    def __init__(self, name: str, spec: InputSpec) -> None:
        self.name = name
        if isinstance(spec, TimeTable):
            self.table: TimeTable | None = spec
            self.func: Callable[[np.ndarray], np.ndarray] | None = None
            self.constant: float | None = None
        elif callable(spec):
            self.table, self.constant = None, None
            self.func = spec
        else:
            try:
                self.constant = float(spec)
            except (TypeError, ValueError):
                raise TypeError(
                    f"input {name!r}: give a number, a callable of time or a TimeTable, "
                    f"got {spec!r}") from None
            if not math.isfinite(self.constant):
                raise ValueError(f"input {name!r} is not finite: {spec!r}")
            self.table, self.func = None, None

    def breakpoints(self) -> np.ndarray:
        return self.table.breakpoints if self.table is not None else np.zeros(0)

    def evaluate(self, t: np.ndarray) -> np.ndarray:
        if self.constant is not None:
            return np.full_like(t, self.constant)
        if self.table is not None:
            return self.table(t)
        values = np.array([float(self.func(float(tk))) for tk in t])
        if not np.all(np.isfinite(values)):
            bad = t[~np.isfinite(values)][0]
            raise ValueError(f"input {self.name!r} is not finite at t = {bad:g} s")
        return values

    def segments(self, grid: np.ndarray, reference: np.ndarray) -> tuple[np.ndarray,
                                                                         np.ndarray]:
        """(c0, c1) per interval (grid[k], grid[k+1]] such that the signal is
        ``c0 + c1 (t - reference[k])`` there.

        Tables are exact: `reference` is the last breakpoint before the interval, so the
        controls change only at breakpoints (where the integrator then restarts) and held
        steps take effect at their breakpoint. Callables are interpolated linearly between
        grid points.
        """
        starts, ends = grid[:-1], grid[1:]
        if self.constant is not None:
            return np.full(starts.size, self.constant), np.zeros(starts.size)
        if self.table is not None:
            mid = 0.5 * (starts + ends)
            slope = self.table.slope(mid)
            return self.table(mid) - slope * (mid - reference), slope
        values = self.evaluate(grid)
        slope = np.diff(values) / np.diff(grid)
        return values[:-1] - slope * (starts - reference), slope

    @property
    def piecewise_on_grid(self) -> bool:
        """Whether the signal changes its linear piece at every grid point (callables)."""
        return self.func is not None


# ------------------------------------------------------------------------------ simulator
class _Simulator:
    """The integrator of one model for one grid and set of options, reusable across runs with
    other parameters, inputs and initial values."""

    def __init__(self, model: Model, grid: np.ndarray, solver: str, rtol: float, atol: float,
                 max_step: float | None, jit: bool) -> None:
        self.model = model
        self.grid = grid
        n_sig = model.nu + model.table_u.numel()
        c0 = ca.SX.sym("c0", n_sig)
        c1 = ca.SX.sym("c1", n_sig)
        tk = ca.SX.sym("tk")
        xs = ca.SX.sym("xs", model.nx)
        zs = ca.SX.sym("zs", model.nz)
        # States and algebraic variables are integrated scaled by their nominal values.
        self.nominal = np.array([model.info(n).nominal for n in model.state_names])
        self.z_nominal = np.array([model.info(n).nominal for n in model.algebraic_names])
        self.n_sig = n_sig
        signals = ca.vertcat(model.u, model.table_u)
        ode, alg = ca.substitute([model.ode, model.alg], [signals, model.x, model.z],
                                 [c0 + c1 * (model.t - tk), xs * ca.DM(self.nominal),
                                  zs * ca.DM(self.z_nominal)])
        ode = ode / ca.DM(self.nominal)
        dae: dict[str, Any] = {"x": xs, "z": zs, "p": model.p, "t": model.t,
                               "u": ca.vertcat(c0, c1, tk), "ode": ode}
        if model.nz:
            dae["alg"] = alg
        self.solver = solver if solver != "auto" else ("cvodes" if model.is_ode else "idas")
        opts: dict[str, Any] = {"abstol": atol, "reltol": rtol, "max_num_steps": 100000,
                                "disable_internal_warnings": True, "print_stats": False,
                                "show_eval_warnings": False}
        if max_step is not None:
            opts["max_step_size"] = max_step
        if self.solver == "idas":
            opts["calc_ic"] = True
        if jit:
            opts.update(jit_options("-O2"))
        self.dae = dae
        self.opts = opts
        self.integrator = ca.integrator("simulate", self.solver, dae, float(grid[0]),
                                        grid, opts)

    def controls(self, signals: list[_Signal]) -> np.ndarray:
        """The control matrix of this grid (see `_controls`)."""
        return _controls(self.grid, signals, self.n_sig)

    def restarted(self, restart_at: np.ndarray, xs0: np.ndarray, z0: np.ndarray,
                  p: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict]:
        """Integrate with a fresh start at the grid indices `restart_at` only, with the
        output points between them as the integrator's own grid. Segments of one shape (as
        many output intervals at the same relative positions) share one integrator in
        normalized time, and a run of consecutive such segments is one `mapaccum` call, so
        a dense table held on a regular grid is integrated in a few compiled calls. When
        every interval starts with a restart, every interval is one chained call. Returns
        unscaled (X, Z) and the summed integrator statistics of the segment calls."""
        n = self.grid.size - 1
        if restart_at.size == n - 1:
            X, Z = self.chained(xs0, z0, p, U)
            return X, Z, {}
        grid = self.grid
        bounds = np.array([0, *restart_at.tolist(), n])
        X = np.zeros((self.model.nx, n + 1))
        Z = np.zeros((self.model.nz, n + 1))
        X[:, 0], Z[:, 0] = np.ravel(xs0) * self.nominal, np.ravel(z0)
        xs, zs = np.ravel(xs0), np.ravel(z0) / self.z_nominal
        shapes = [self._shape(a, b) for a, b in zip(bounds[:-1], bounds[1:])]
        k = 0
        while k < len(shapes):
            m = 1
            while k + m < len(shapes) and shapes[k + m] == shapes[k]:
                m += 1
            a, b = int(bounds[k]), int(bounds[k + m])
            length = len(shapes[k])
            run = self._run(shapes[k], m)
            starts = bounds[k:k + m]
            u = U[:, a + 1:b + 1]
            P = np.vstack([np.tile(np.reshape(p, (-1, 1)), (1, m)), grid[starts],
                           grid[starts + length] - grid[starts]])
            out = run(xs, zs, P, u)
            X[:, a + 1:b + 1] = np.array(out[2]).reshape(self.model.nx, b - a) \
                * self.nominal[:, None]
            Z[:, a + 1:b + 1] = np.array(out[3]).reshape(self.model.nz, b - a) \
                * self.z_nominal[:, None]
            # The accumulated outputs of mapaccum are the states after each segment.
            xs = np.array(out[0][:, -1]).ravel()
            zs = np.array(out[1][:, -1]).ravel()
            k += m
        if not np.all(np.isfinite(X)):
            raise RuntimeError("the state became non-finite")
        return X, Z, {"segments": len(shapes)}

    def _shape(self, a: int, b: int) -> tuple[float, ...]:
        """The relative positions of the output points of the segment [a, b]."""
        ends = self.grid[a + 1:b + 1] - self.grid[a]
        return tuple(np.round(ends / ends[-1], 12).tolist())

    def _run(self, shape: tuple[float, ...], m: int) -> ca.Function:
        """m consecutive segments of one shape in one call: ``(x0, z0, P, U) -> (x_end,
        z_end, X, Z)``, P one column (p, t_start, length) per segment, U one column per
        output interval."""
        runs = self.__dict__.setdefault("_runs", {})
        if (shape, m) not in runs:
            segment = self.__dict__.setdefault("_shapes", {}).get(shape)
            if segment is None:
                segment = self._segment_integrator(shape)
                self._shapes[shape] = segment
            runs[shape, m] = segment.mapaccum("simulate_run", m, [0, 1], [0, 1])
        return runs[shape, m]

    def _segment_integrator(self, shape: tuple[float, ...]) -> ca.Function:
        """One segment in normalized time tau in [0, 1], outputs at `shape`, as
        ``(x0, z0, P, U) -> (x_end, z_end, X, Z)``."""
        integrator = ca.integrator("simulate_segment", self.solver, self.normalized_dae(),
                                   0.0, list(shape), self.opts)
        x0 = ca.MX.sym("x0", self.model.nx)
        z0 = ca.MX.sym("z0", self.model.nz)
        P = ca.MX.sym("P", self.model.p.numel() + 2)
        u = ca.MX.sym("u", self.dae["u"].numel(), len(shape))
        out = integrator(x0=x0, z0=z0, p=P, u=u)
        return ca.Function("simulate_segment_run", [x0, z0, P, u],
                           [out["xf"][:, -1], out["zf"][:, -1], out["xf"], out["zf"]])

    def chained(self, xs0: np.ndarray, z0: np.ndarray, p: np.ndarray,
                U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """All intervals in one call, the integrator restarted at every grid point (a
        `mapaccum` of the one-interval integrator); (X, Z) unscaled, one column per grid
        point."""
        grid, n = self.grid, self.grid.size - 1
        if getattr(self, "_chain", None) is None:
            self._chain = self.step_integrator().mapaccum("simulate_chain", n, [0, 1],
                                                          [0, 1])
        P = np.vstack([np.tile(np.reshape(p, (-1, 1)), (1, n)), grid[:-1], np.diff(grid)])
        out = self._chain(x0=xs0, z0=np.asarray(z0, dtype=float) / self.z_nominal, p=P,
                          u=U[:, 1:])
        xf = np.array(out["xf"], dtype=float).reshape(self.model.nx, n)
        zf = np.array(out["zf"], dtype=float).reshape(self.model.nz, n)
        X = np.hstack([np.reshape(xs0, (-1, 1)), xf]) * self.nominal[:, None]
        Z = np.hstack([np.reshape(z0, (-1, 1)) / self.z_nominal[:, None], zf]) \
            * self.z_nominal[:, None]
        if not np.all(np.isfinite(X)):
            raise RuntimeError("the state became non-finite")
        return X, Z

    def normalized_dae(self) -> dict[str, Any]:
        """The DAE over an interval [t0, t0 + h] in normalized time tau in [0, 1], with
        (t0, h) appended to the parameters."""
        tau, t0, h = ca.SX.sym("tau"), ca.SX.sym("t0"), ca.SX.sym("h")
        dae = self.dae
        ode, alg = ca.substitute([dae["ode"], dae.get("alg", ca.SX(0, 1))], [dae["t"]],
                                 [t0 + tau * h])
        out = {"x": dae["x"], "z": dae["z"], "p": ca.vertcat(dae["p"], t0, h),
               "u": dae["u"], "t": tau, "ode": ode * h}
        if "alg" in dae:
            out["alg"] = alg
        return out

    def step_integrator(self) -> ca.Function:
        """One interval in normalized time, for locating a failure interval by interval."""
        opts = {k: v for k, v in self.opts.items() if k not in ("jit", "compiler",
                                                              "jit_options")}
        return ca.integrator("simulate_step", self.solver, self.normalized_dae(), 0.0, [1.0],
                             opts)

def _controls(grid: np.ndarray, signals: list[_Signal], n_sig: int) -> np.ndarray:
    """The control matrix: column k drives the interval ending at grid[k].

    Each signal is ``c0 + c1 (t - t_ref)`` with t_ref the last breakpoint of any signal
    (or the last grid point when a callable is given), so that the controls, and hence
    the integrator's stops, change only where a signal changes its piece.
    """
    n = grid.size
    if any(sig.piecewise_on_grid for sig in signals):
        reference = grid[:-1]
    else:
        bps = np.unique(np.concatenate([[grid[0]]] + [sig.breakpoints() for sig in signals]))
        bps = bps[bps >= grid[0]]
        reference = bps[np.searchsorted(bps, grid[:-1], side="right") - 1]
    U = np.zeros((2 * n_sig + 1, n))
    for s, sig in enumerate(signals):
        c0, c1 = sig.segments(grid, reference)
        U[s, 1:] = c0
        U[n_sig + s, 1:] = c1
    U[2 * n_sig, 1:] = reference
    if n > 1:
        U[:, 0] = U[:, 1]
    return U


class _OneStep:
    """The model in CasADi's Rosenbrock-Wanner integrator, in normalized time.

    Output interval k of any grid is tau in [k, k + 1], real time ``t = a_k + h_k tau`` with
    ``h_k`` the interval's length: the integrator depends on the number of intervals only,
    so one instance (and its compiled code, with `jit`) serves every grid of that length.
    The controls per interval are the signals' (c0, c1, t_ref) and (a_k, h_k). A one-step
    method may change the time scale between intervals: each output interval ends a step.
    """

    def __init__(self, model: Model, n: int, rtol: float, atol: float,
                 max_tau: float | None, jit: bool) -> None:
        self.model = model
        self.n_sig = model.nu + model.table_u.numel()
        c0 = ca.SX.sym("c0", self.n_sig)
        c1 = ca.SX.sym("c1", self.n_sig)
        t_ref, a, h = ca.SX.sym("t_ref"), ca.SX.sym("a"), ca.SX.sym("h")
        tau = ca.SX.sym("tau")
        xs = ca.SX.sym("xs", model.nx)
        zs = ca.SX.sym("zs", model.nz)
        self.nominal = np.array([model.info(n).nominal for n in model.state_names])
        self.z_nominal = np.array([model.info(n).nominal for n in model.algebraic_names])
        t = a + h * tau
        signals = ca.vertcat(model.u, model.table_u)
        ode, alg = ca.substitute([model.ode, model.alg], [signals, model.x, model.z, model.t],
                                 [c0 + c1 * (t - t_ref), xs * ca.DM(self.nominal),
                                  zs * ca.DM(self.z_nominal), t])
        dae: dict[str, Any] = {"x": xs, "z": zs, "p": model.p, "t": tau,
                               "u": ca.vertcat(c0, c1, t_ref, a, h),
                               "ode": h * ode / ca.DM(self.nominal)}
        if model.nz:
            dae["alg"] = alg
        # A trial step into a region where a law is undefined (a square root of a negative
        # pressure difference) is rejected and retried shorter; it is not worth a warning.
        opts: dict[str, Any] = {"abstol": atol, "reltol": rtol, "max_num_steps": 100000,
                                "show_eval_warnings": False}
        if max_tau is not None:
            opts["max_step_size"] = max_tau
        grid = np.arange(1.0, n + 1.0)
        #: why the model could not be compiled (None: compiled, or not asked to)
        self.jit_failure: str | None = None
        if jit:
            try:
                self.integrator = ca.integrator("simulate", "rosenbrock", dae, 0.0, grid,
                                                {**opts, **jit_options("-O2")})
                return
            except RuntimeError as exc:
                # A model that calls a function without generated code (an imported FMU)
                # cannot be compiled whole; it is integrated interpreted instead.
                self.jit_failure = _last_line(exc)
        self.integrator = ca.integrator("simulate", "rosenbrock", dae, 0.0, grid, opts)

    def run(self, grid: np.ndarray, signals: list[_Signal], x0: np.ndarray, z0: np.ndarray,
            p: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict[str, Any],
                                    tuple[ca.DM, ca.DM]]:
        """(X, Z) unscaled, one column per grid point, the integrator's statistics, and
        (X, Z) as DMs."""
        U = _controls(grid, signals, self.n_sig)[:, 1:]
        h = np.diff(grid)
        a = grid[:-1] - np.arange(h.size) * h
        out = self.integrator(x0=x0 / self.nominal, z0=np.asarray(z0) / self.z_nominal,
                              p=p, u=np.vstack([U, a, h]))
        # Unscaled in CasADi (cheaper than through NumPy); both forms are kept, the DM for
        # the compiled plausibility screen.
        Xdm = ca.horzcat(ca.DM(x0), ca.diag(ca.DM(self.nominal)) @ out["xf"])
        Zdm = ca.horzcat(ca.DM(z0), ca.diag(ca.DM(self.z_nominal)) @ out["zf"]) \
            if self.model.nz else ca.DM(0, h.size + 1)
        X = np.array(Xdm).reshape(self.model.nx, h.size + 1)
        Z = np.array(Zdm).reshape(self.model.nz, h.size + 1)
        if not np.all(np.isfinite(X)):
            raise RuntimeError("the state became non-finite")
        stats = {k: v for k, v in self.integrator.stats().items()
                 if isinstance(v, (int, float)) and not isinstance(v, bool)}
        # The kernel's reports name steps and right-hand sides as SUNDIALS does.
        if stats.get("n_steps"):
            stats["nsteps"], stats["nfevals"] = stats["n_steps"], stats.get("n_rhs", 0)
        return X, Z, stats, (Xdm, Zdm)


def _signals_of(model: Model, inputs: Mapping[str, InputSpec] | None) -> list[_Signal]:
    """The model's inputs (given, or held at their start values) and its tables, as
    signals in the integrator's order."""
    inputs = dict(inputs or {})
    unknown = [k for k in inputs if k not in model.input_names]
    if unknown:
        raise KeyError(f"model {model.name!r} has no input(s) {unknown}; its inputs are "
                       f"{model.input_names}")
    signals = [_Signal(n, inputs.get(n, float(model.u0[k])))
               for k, n in enumerate(model.input_names)]
    return signals + [_Signal(f"table {k}", tb) for k, tb in enumerate(model.tables)]


def _as_model(system: Model | Component) -> Model:
    if isinstance(system, Model):
        return system
    if isinstance(system, Component):
        return system.compile()
    raise TypeError(f"simulate() takes a Model or a Component, got {system!r}")


def _grid(t_end: float | None, t: Sequence[float] | None, dt: float | None,
          t_start: float) -> np.ndarray:
    if t is not None:
        grid = np.asarray(t, dtype=float).ravel()
        if grid.size < 2 or np.any(np.diff(grid) <= 0):
            raise ValueError("the time grid t must be increasing with at least two points")
        return grid
    if t_end is None or not t_end > t_start:
        raise ValueError(f"t_end must be after t_start = {t_start}, got {t_end!r}")
    if dt is None:
        return np.linspace(t_start, t_end, 501)
    n = max(int(round((t_end - t_start) / dt)), 1)
    return np.linspace(t_start, t_end, n + 1)


def consistent_algebraics(model: Model, x0: np.ndarray, u0: np.ndarray, table0: np.ndarray,
                          p: np.ndarray, t0: float, z_guess: np.ndarray) -> np.ndarray:
    """Solve ``0 = g(t0, x0, z, u0, p)`` for z from the start values (Newton's method).

    The unknowns are scaled by their nominal values and each equation by its largest
    Jacobian entry at the start values, so that the tolerance is relative: unscaled, a
    pressure balance near 20 MPa cannot meet an absolute 1e-10 Pa (its rounding is about
    4e-9 Pa) and converged only when the rounding happened to cancel.
    """
    if model.nz == 0:
        return np.zeros(0)
    g = ca.Function("g", [model.z, ca.vertcat(model.t, model.x, model.u, model.table_u,
                                              model.p)], [model.alg])
    other = np.concatenate([[t0], x0, u0, table0, p])
    z_nominal = np.array([model.info(n).nominal for n in model.algebraic_names], dtype=float)
    z_nominal[~(z_nominal > 0)] = 1.0
    jac = g.factory("g_jac", ["i0", "i1"], ["jac:o0:i0"])
    z_guess = np.asarray(z_guess, dtype=float)
    with np.errstate(all="ignore"):
        row = np.abs(np.array(jac(z_guess, other), dtype=float) * z_nominal[None, :]).max(
            axis=1)
    row[~(np.isfinite(row) & (row > 0))] = 1.0
    w = ca.SX.sym("w", model.nz)
    o = ca.SX.sym("o", other.size)
    scaled = ca.Function("g_scaled", [w, o], [g(w * z_nominal, o) / row])
    finder = ca.rootfinder("initialize", "newton", scaled,
                           {"error_on_fail": True, "max_iter": 100, "abstol": 1e-10})
    try:
        return np.array(finder(z_guess / z_nominal, other)).ravel() * z_nominal
    except RuntimeError as exc:
        failure = exc
    residual = np.array(g(z_guess, other)).ravel()
    worst = np.argsort(-np.abs(residual))[:5]
    detail = ", ".join(f"{model.algebraic_names[i]} (residual {residual[i]:.3g})"
                       for i in worst)
    raise InitializationError(
        f"model {model.name!r}: no consistent initial values for the algebraic "
        f"variables at t = {t0} s; largest residuals at the start values: {detail}. "
        f"Give better start values with initial={{...}}. "
        f"({str(failure).splitlines()[-1]})")


# `hydrocomp.events` registers (declares_events(system), simulate_with_events): systems
# whose components declare events are integrated piecewise between them.
_EVENT_SIMULATOR: tuple[Callable[[Any], bool], Callable[..., Any]] | None = None


def register_event_simulator(declares_events: Callable[[Any], bool],
                             simulator: Callable[..., Any]) -> None:
    """Install the event-aware simulator (called by `hydrocomp.events`)."""
    global _EVENT_SIMULATOR
    _EVENT_SIMULATOR = (declares_events, simulator)


def simulate(system: Model | Component, t_end: float | None = None, *,
             t: Sequence[float] | None = None, dt: float | None = None, t_start: float = 0.0,
             inputs: Mapping[str, InputSpec] | None = None,
             parameters: Mapping[str, float] | None = None,
             initial: Mapping[str, float] | None = None, rtol: float = 1e-6,
             atol: float = 1e-8, solver: str = "auto", max_step: float | None = None,
             jit: bool = False, include_breakpoints: bool = False,
             input_range: str = "error") -> SimulationResult:
    """Simulate a model (or compile and simulate a component) on a time grid.

    Args:
        system: a compiled `Model`, or a `Component`/`System` to compile first.
        t_end: final time [s]; with `dt` (output step [s], default 500 intervals) it defines
            the grid. Alternatively give the grid `t` itself.
        inputs: per input name, a constant, a callable of time or a `TimeTable`. Inputs not
            given keep their start value.
        parameters: parameter overrides by name; the model is not rebuilt.
        initial: initial values of states (and start guesses of algebraic variables).
        rtol, atol: integrator tolerances (states are scaled by their nominal values).
        solver: "rosenbrock" (CasADi's Rosenbrock-Wanner one-step method, for ODEs and
            DAEs), "cvodes" or "idas" (SUNDIALS' BDF methods, restarted at every held
            input step), or "auto": Rosenbrock when compiled (`jit`), else CVODES for ODEs
            and IDAS for DAEs.
        max_step: optional maximum integrator step [s].
        jit: compile the model functions to machine code first (needs a C compiler). The
            compiled integrator is kept with the model for every later run with a grid of
            as many intervals and the same tolerances; `benchmarks/engine.py` prints the
            compile time and the run time beside the interpreted route's.
        include_breakpoints: also return the input breakpoints added to the grid.
        input_range: what a callable input outside its declared range does during the run:
            "error" (default) or "clip" (with an `InputRangeWarning`). Constant and tabulated
            inputs outside their range are always refused.

    Values may carry units ("350 bar", "2000 rpm", pint Quantities); bare numbers are SI.

    Raises:
        SimulationError: the integrator failed; the error carries the time and state
            reached and the result up to that time.
        InitializationError: no consistent algebraic start values were found.
    """
    if _EVENT_SIMULATOR is not None and _EVENT_SIMULATOR[0](system):
        return _EVENT_SIMULATOR[1](system, t_end, t=t, dt=dt, t_start=t_start, inputs=inputs,
                                   parameters=parameters, initial=initial, rtol=rtol,
                                   atol=atol)
    model = _as_model(system)
    inputs, initial = check_simulate_arguments(
        model, t_end=t_end, t=t, dt=dt, t_start=t_start, inputs=inputs, parameters=parameters,
        initial=initial, rtol=rtol, atol=atol, solver=solver, max_step=max_step,
        input_range=input_range)
    wall = _time.perf_counter()
    user_grid = _grid(t_end, t, dt, t_start)
    signals = _signals_of(model, inputs)
    bps = [s.breakpoints() for s in signals]
    bps = np.concatenate(bps) if bps else np.zeros(0)
    bps = np.unique(bps[(bps > user_grid[0]) & (bps < user_grid[-1])])
    # A breakpoint within round-off of an output point is that point (0.3 of a table and
    # 0.30000000000000004 of a 0.1 s grid): the output point stays, so that it is returned.
    tol = 1e-12 * max(1.0, abs(user_grid[-1]))
    pos = np.clip(np.searchsorted(user_grid, bps), 1, user_grid.size - 1)
    near = np.minimum(np.abs(bps - user_grid[pos - 1]), np.abs(bps - user_grid[pos])) <= tol
    bps = bps[~near]
    if bps.size:
        bps = bps[np.concatenate([[True], np.diff(bps) > tol])]
    grid = np.unique(np.concatenate([user_grid, bps]))

    p = model.parameter_vector(parameters)
    x0, z_guess = model.initial_values(dict(initial or {}), p)
    if not np.all(np.isfinite(x0)):
        raise ValueError(f"initial state is not finite: {dict(zip(model.state_names, x0))}")

    method = solver
    if solver == "auto":
        # Compiled, the one-step method is as fast as BDF on a smooth cycle, with a global
        # error far smaller at the same tolerance, and much faster through held input steps
        # (which cost it nothing, while a multistep method restarts at each). Interpreted,
        # its 8 stages per step make it slower than BDF (benchmarks/engine.py).
        method = "rosenbrock" if jit else "multistep"
    sig0 = np.array([s.evaluate(grid[:1])[0] for s in signals])
    u0, table0 = sig0[: model.nu], sig0[model.nu:]
    z0 = consistent_algebraics(model, x0, u0, table0, p, float(grid[0]), z_guess)
    build_time = _time.perf_counter() - wall

    if model.nx == 0:
        # Nothing to integrate: solve the algebraic equations at every grid point.
        S = np.vstack([s.evaluate(grid) for s in signals]) if signals else np.zeros((0, grid.size))
        Z = np.empty((model.nz, grid.size))
        z = z0
        for k, tk in enumerate(grid):
            z = consistent_algebraics(model, x0, S[: model.nu, k], S[model.nu:, k], p,
                                      float(tk), z)
            Z[:, k] = z
        result = _result(model, grid, np.zeros((0, grid.size)), Z, signals, p,
                         {"wall_time": _time.perf_counter() - wall, "solver": "rootfinder"},
                         None if include_breakpoints else user_grid)
        result.warnings = check_plausibility(model, result)
        return result

    fallback, raw = None, None
    if method == "rosenbrock":
        one_step = _one_step(model, grid, rtol, atol, max_step, jit)
        if one_step.jit_failure is not None:
            warnings.warn(f"model {model.name!r} cannot be compiled ({one_step.jit_failure});"
                          f" it is integrated interpreted", JitUnavailableWarning, stacklevel=2)
            jit = False
        try:
            X, Z, stats, raw = one_step.run(grid, signals, x0, z0, p)
            stats.update({"solver": "rosenbrock", "restarts": 0, "restart_reason": None,
                          "fallback": False, "fallback_reason": None,
                          "restarted_each_interval": False})
        except RuntimeError as exc:
            # The multistep route below, with its own interval-by-interval fallback, either
            # succeeds or locates the failure and keeps the result up to it.
            fallback = f"rosenbrock: {_last_line(exc)}"
            method = "multistep"
    if method != "rosenbrock":
        multistep = "auto" if method == "multistep" else method
        X, Z, stats, failure, sim, U, raw = _multistep(model, grid, signals, multistep, rtol,
                                                       atol, max_step, jit, x0, z0, p,
                                                       fallback)
        fallback = stats["fallback_reason"]
        if fallback is not None and failure is None:
            warnings.warn(
                f"model {model.name!r}: the integration over the whole grid failed "
                f"({fallback}); the result comes from {stats['fallback_route']} "
                f"(res.stats['fallback'])", IntegrationFallbackWarning, stacklevel=2)
    else:
        failure = None
    stats.update({"wall_time": _time.perf_counter() - wall, "build_time": build_time,
                  "n_intervals": grid.size - 1})

    n_done = X.shape[1]
    stats["jit"] = jit
    result = _result(model, grid[:n_done], X, Z, signals, p, stats,
                     None if include_breakpoints else user_grid, raw)
    checked = _time.perf_counter()
    result.warnings = check_plausibility(model, result)
    result.stats["monitor_time"] = _time.perf_counter() - checked
    result.stats["wall_time"] = _time.perf_counter() - wall
    if failure is not None:
        t_fail, message = failure
        state = {n: float(v) for n, v in zip(model.state_names, X[:, -1])} if n_done else {}
        diagnosis = _diagnose(model, float(grid[n_done - 1]), X[:, -1], Z[:, -1], U[:, n_done],
                              p, sim) if n_done else ""
        raise SimulationError(
            f"model {model.name!r}: integration failed between t = {grid[n_done - 1]:g} s "
            f"and t = {t_fail:g} s; state reached at t = {grid[n_done - 1]:g} s: "
            + ", ".join(f"{k} = {v:.6g}" for k, v in state.items())
            + f". Solver message: {message}. {diagnosis}",
            time=float(grid[n_done - 1]), state=state, result=result)
    return result


def _one_step(model: Model, grid: np.ndarray, rtol: float, atol: float,
              max_step: float | None, jit: bool) -> _OneStep:
    """The model's one-step integrator for grids of this many intervals (cached)."""
    # In normalized time a step of max_step seconds is max_step / h_k intervals: the
    # longest interval's ratio bounds the step on every interval.
    max_tau = None if max_step is None else max_step / float(np.max(np.diff(grid)))
    key = (grid.size - 1, rtol, atol, max_tau, jit)
    cache = model.__dict__.setdefault("_one_step", {})
    if key not in cache:
        if len(cache) > 8:
            cache.clear()
        cache[key] = _OneStep(model, grid.size - 1, rtol, atol, max_tau, jit)
    return cache[key]


def _held_steps(grid: np.ndarray, signals: list[_Signal]) -> np.ndarray:
    """Indices of the inner grid points where a held input steps.

    One CVODES call carries its multistep history across such a jump: the error estimate
    is then wrong (10x less accurate than restarting, at rtol 1e-6 on the swing plant) or
    fails (CV_ERR_FAILURE at 1e-7). A multistep integrator restarts at those points.
    """
    steps = [s.breakpoints() for s in signals
             if s.table is not None and s.table.interpolation == "hold"]
    steps = np.unique(np.concatenate(steps)) if steps else np.zeros(0)
    inner = grid[1:-1]
    if not (steps.size and inner.size):
        return np.zeros(0, dtype=int)
    # Grid points within round-off of a step (the grid merged such near neighbours).
    pos = np.clip(np.searchsorted(steps, inner), 1, max(steps.size - 1, 1))
    gap = np.minimum(np.abs(inner - steps[pos - 1]), np.abs(inner - steps[pos % steps.size]))
    return np.flatnonzero(gap <= 1e-12 * max(1.0, abs(grid[-1]))) + 1


def _simulator(model: Model, grid: np.ndarray, solver: str, rtol: float, atol: float,
               max_step: float | None, jit: bool) -> _Simulator:
    """The model's simulator for this grid and these options, built once and kept with it
    (at most nine)."""
    key = (grid.tobytes(), solver, rtol, atol, max_step, jit)
    cache = model.__dict__.setdefault("_simulators", {})
    sim = cache.get(key)
    if sim is None:
        if len(cache) > 8:
            cache.clear()
        sim = _Simulator(model, grid, solver, rtol, atol, max_step, jit)
        cache[key] = sim
    return sim


def _multistep(model: Model, grid: np.ndarray, signals: list[_Signal], solver: str,
               rtol: float, atol: float, max_step: float | None, jit: bool, x0: np.ndarray,
               z0: np.ndarray, p: np.ndarray, fallback: str | None
               ) -> tuple[np.ndarray, np.ndarray, dict[str, Any], tuple[float, str] | None,
                          _Simulator, np.ndarray, tuple[ca.DM, ca.DM] | None]:
    """CVODES or IDAS over the grid: one call, restarted at held input steps; on failure,
    interval by interval up to the failure. Returns (X, Z, stats, failure, simulator, U,
    (X, Z) as DMs where the integrator gave them in one piece)."""
    sim = _simulator(model, grid, solver, rtol, atol, max_step, jit)
    U = sim.controls(signals)
    xs0 = x0 / sim.nominal
    restart_at = _held_steps(grid, signals)
    restart = restart_at.size > 0
    route, raw = None, None
    try:
        if fallback is not None:
            # The one-step route failed: the multistep route in its place.
            route = f"{sim.solver.upper()} (BDF)"
        if restart:
            X, Z, stats = sim.restarted(restart_at, xs0, z0, p, U)
        else:
            out = sim.integrator(x0=xs0, z0=z0 / sim.z_nominal, p=p, u=U)
            raw = (ca.diag(ca.DM(sim.nominal)) @ out["xf"],
                   ca.diag(ca.DM(sim.z_nominal)) @ out["zf"] if model.nz
                   else ca.DM(0, grid.size))
            X = np.array(raw[0]).reshape(model.nx, grid.size)
            Z = np.array(raw[1]).reshape(model.nz, grid.size)
            stats = dict(sim.integrator.stats())
        failure = None
    except RuntimeError as exc:
        reason = _last_line(exc)
        fallback = reason if fallback is None else f"{fallback}; {sim.solver}: {reason}"
        route = (f"restarting the integrator at each of the {grid.size - 1} output "
                 f"intervals")
        X, Z, failure, stats = _march(sim, xs0, z0, p, U)
    # The statistics describe the run that produced the result.
    stats["fallback"] = fallback is not None
    stats["fallback_reason"] = fallback
    stats["fallback_route"] = route
    each = route is not None and route.startswith("restarting")
    stats["restarted_each_interval"] = each or restart
    stats["restart_reason"] = "fallback" if each else ("held input steps" if restart else None)
    stats["restarts"] = grid.size - 2 if each else int(restart_at.size)
    stats["solver"] = sim.solver
    return X, Z, stats, failure, sim, U, raw


class JitUnavailableWarning(UserWarning):
    """``jit=True`` was asked for a model that cannot be compiled to C whole (it calls a
    function without generated code, such as an imported FMU): it is integrated
    interpreted."""


class IntegrationFallbackWarning(UserWarning):
    """The single integrator call over the whole grid failed and the result was computed by
    restarting the integrator at every output point (``res.stats["fallback"]`` is True)."""


#: What usually makes a hydraulic model's integration fail.
USUAL_CAUSES = ("a valve or orifice too stiff for the time scale (a small transition width "
                "or a large rated flow into a small volume), cavitation (a pressure driven "
                "far below the tank pressure where a volume empties), or a node without a "
                "volume or hose (a pressure fixed only by flow elements)")


def _last_line(exc: Exception) -> str:
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    return lines[-1] if lines else type(exc).__name__


def _diagnose(model: Model, t: float, x: np.ndarray, z: np.ndarray, controls: np.ndarray,
              p: np.ndarray, sim: _Simulator) -> str:
    """Name the variable that is non-finite or changes fastest (relative to its nominal
    value) at the last state reached, its component, and the usual causes."""
    n_sig = sim.n_sig
    signals = controls[:n_sig] + controls[n_sig:2 * n_sig] * (t - controls[2 * n_sig])
    try:
        rates = np.array(model.dae_function(t, x, z, signals[:model.nu], signals[model.nu:],
                                            p)[0], dtype=float).ravel()
    except RuntimeError:
        rates = np.full(model.nx, np.nan)
    values = np.concatenate([x, z])
    names = model.state_names + model.algebraic_names
    bad = [n for n, v in zip(names, values) if not np.isfinite(v)]
    bad += [f"der({n})" for n, v in zip(model.state_names, rates) if not np.isfinite(v)]
    if bad:
        culprit, what = bad[0], "is not finite"
    else:
        speed = np.abs(rates) / np.maximum(sim.nominal, 1e-300)
        k = int(np.argmax(speed))
        culprit = model.state_names[k]
        what = (f"changes fastest: der({culprit}) = {rates[k]:.3g} "
                f"{model.info(culprit).unit}/s, {speed[k]:.3g} nominal values per second")
    base = culprit.removeprefix("der(").removesuffix(")")
    component = base.rsplit(".", 1)[0] if "." in base else model.name
    return (f"Variable {culprit} {what} (component {component!r}, its equations). Usual "
            f"causes: {USUAL_CAUSES}.")


def _march(sim: _Simulator, xs0: np.ndarray, z0: np.ndarray, p: np.ndarray,
           U: np.ndarray) -> tuple[np.ndarray, np.ndarray, tuple[float, str] | None,
                                   dict[str, Any]]:
    """Integrate interval by interval, restarting the solver at each grid point, up to a
    failure; return what was computed and the failure (None when every interval passed)."""
    model, grid = sim.model, sim.grid
    step = sim.step_integrator()
    stats: dict[str, Any] = {}

    def count() -> None:
        for key, value in step.stats().items():
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                stats[key] = stats.get(key, 0) + value
    xs, zs = np.asarray(xs0, dtype=float), np.asarray(z0, dtype=float) / sim.z_nominal
    X = [xs * sim.nominal]
    Z = [zs * sim.z_nominal]
    for k in range(1, grid.size):
        try:
            out = step(x0=xs, z0=zs, p=np.concatenate([p, [grid[k - 1], grid[k] - grid[k - 1]]]),
                       u=U[:, k])
        except RuntimeError as exc:
            return _columns(X, model.nx), _columns(Z, model.nz), (
                float(grid[k]), _last_line(exc)), stats
        count()
        xs = np.array(out["xf"]).ravel()
        zs = np.array(out["zf"]).ravel()
        if not np.all(np.isfinite(xs)):
            return _columns(X, model.nx), _columns(Z, model.nz), (
                float(grid[k]), "the state became non-finite"), stats
        X.append(xs * sim.nominal)
        Z.append(zs * sim.z_nominal)
    # Every interval succeeded: restarting at each grid point was what the solver needed.
    return _columns(X, model.nx), _columns(Z, model.nz), None, stats


def integrate_intervals(model: Model, t: Sequence[float], states: np.ndarray, *,
                        inputs: Mapping[str, InputSpec] | None = None,
                        parameters: Mapping[str, float] | None = None,
                        algebraic: np.ndarray | None = None, rtol: float = 1e-8,
                        atol: float = 1e-8) -> np.ndarray:
    """Each interval of the grid `t` [s] integrated on its own, started from the given
    state: column k of the answer is the state at ``t[k + 1]`` reached from ``states[:, k]``
    at ``t[k]`` (states in `model.state_names` order, one column per interval or per grid
    point; a last column is ignored). A transcription's local error is the difference
    between these ends and its own states at ``t[k + 1]`` (mesh refinement). All intervals
    run in one mapped call of the one-interval integrator; an interval with an input
    breakpoint inside it is simulated on its own. `algebraic` gives start guesses of the
    algebraic variables per interval (DAEs; IDAS makes them consistent).

    Raises:
        ValueError: the grid is not increasing or `states` does not fit it.
        SimulationError: an interval failed; no partial answer, since each column stands
            alone (the message names the interval).
    """
    grid = np.asarray(t, dtype=float).ravel()
    n = grid.size - 1
    if n < 1 or not np.all(np.diff(grid) > 0):
        raise ValueError(f"integrate_intervals: the grid must increase, with at least two "
                         f"points; got {grid.size} points")
    X0 = np.asarray(states, dtype=float)
    if X0.ndim != 2 or X0.shape[0] != model.nx or X0.shape[1] not in (n, n + 1):
        raise ValueError(f"integrate_intervals: states must be ({model.nx}, {n}) or "
                         f"({model.nx}, {n + 1}) for model {model.name!r} on {n} intervals, "
                         f"got {X0.shape}")
    X0 = X0[:, :n]
    signals = _signals_of(model, inputs)
    p = model.parameter_vector(dict(parameters or {}))
    Z0 = np.zeros((model.nz, n)) if algebraic is None else \
        np.asarray(algebraic, dtype=float).reshape(model.nz, -1)[:, :n]
    sim = _simulator(model, grid, "cvodes" if model.is_ode else "idas", rtol, atol, None,
                     False)
    # A breakpoint strictly inside an interval makes its (c0, c1) piece inexact.
    bps = np.unique(np.concatenate([s.breakpoints() for s in signals] + [np.zeros(0)]))
    tol = 1e-12 * max(1.0, abs(grid[-1]))
    k_in = np.searchsorted(grid, bps, side="right") - 1
    inside = (bps > grid[0] + tol) & (bps < grid[-1] - tol)
    inside &= np.abs(bps - grid[np.clip(k_in, 0, n)]) > tol
    inside &= np.abs(bps - grid[np.clip(k_in + 1, 0, n)]) > tol
    split = np.unique(k_in[inside])
    U = sim.controls(signals)
    P = np.vstack([np.tile(p.reshape(-1, 1), (1, n)), grid[:-1], np.diff(grid)])
    try:
        out = sim.step_integrator().map(n)(x0=X0 / sim.nominal[:, None],
                                           z0=Z0 / sim.z_nominal[:, None], p=P, u=U[:, 1:])
    except RuntimeError as exc:
        raise SimulationError(f"integrate_intervals: model {model.name!r}: an interval "
                              f"failed ({_last_line(exc)})", time=float(grid[0]), state={},
                              result=None) from exc
    ends = np.array(out["xf"], dtype=float).reshape(model.nx, n) * sim.nominal[:, None]
    for k in split:
        start = dict(zip(model.state_names, X0[:, k]))
        piece = simulate(model, t=grid[k:k + 2], inputs=inputs, parameters=parameters,
                         initial=start, rtol=rtol, atol=atol, solver=sim.solver)
        ends[:, k] = [piece[name][-1] for name in model.state_names]
    if not np.all(np.isfinite(ends)):
        bad = int(np.argmax(~np.all(np.isfinite(ends), axis=0)))
        raise SimulationError(f"integrate_intervals: model {model.name!r}: the state became "
                              f"non-finite over [{grid[bad]:g}, {grid[bad + 1]:g}] s",
                              time=float(grid[bad]), state={}, result=None)
    return ends


def _columns(vectors: list[np.ndarray], rows: int) -> np.ndarray:
    return np.array(vectors, dtype=float).reshape(len(vectors), rows).T


def _result(model: Model, grid: np.ndarray, X: np.ndarray, Z: np.ndarray,
            signals: list[_Signal], p: np.ndarray, stats: dict[str, Any],
            user_grid: np.ndarray | None, raw: tuple[ca.DM, ca.DM] | None = None
            ) -> SimulationResult:
    """The result on the output grid; `raw` is (X, Z) as DMs, when the integrator gave
    them, for the plausibility screen."""
    n = grid.size
    S = np.vstack([s.evaluate(grid) for s in signals]) if signals else np.zeros((0, n))
    mask = np.isin(grid, user_grid) if user_grid is not None else np.ones(n, dtype=bool)

    def evaluate() -> np.ndarray:
        # All observables at once: one mapped call, built once per grid length.
        maps = model.__dict__.setdefault("_observe_maps", {})
        if n not in maps:
            maps.clear()
            maps[n] = model.observe_function.map(n)
        values = np.array(maps[n](grid.reshape(1, -1), X, Z, S[: model.nu], S[model.nu:],
                                  np.tile(p.reshape(-1, 1), (1, n))))
        return values[:, mask]

    known = {name: X[k, mask] for k, name in enumerate(model.state_names)}
    if raw is not None and not mask.all():
        keep = np.flatnonzero(mask).tolist()
        raw = (raw[0][:, keep], raw[1][:, keep])
    Xr, Zr = raw if raw is not None else (X[:, mask], Z[:, mask])
    raw = (grid[mask], Xr, Zr, S[: model.nu, mask], S[model.nu:, mask], p)
    known.update({name: Z[k, mask] for k, name in enumerate(model.algebraic_names)})
    known.update({name: S[k, mask] for k, name in enumerate(model.input_names)})
    params = dict(zip(model.parameter_names, p.tolist()))
    units = {nm: model.info(nm).unit for nm in model.observable_names}
    result = SimulationResult(grid[mask], model.observable_names, None, params, stats, units,
                              known=known, evaluate=evaluate)
    result.units.update({nm: model.info(nm).unit for nm in model.parameter_names})
    result.display_units = {nm: model.info(nm).display_unit for nm in
                            [*model.observable_names, *model.parameter_names]
                            if model.info(nm).display_unit}
    result.raw = raw
    return result
