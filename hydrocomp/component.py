# One module on purpose: Parameter, TimeTable, Component and System are the vocabulary every
# component is written in, and Component and System share the connection bookkeeping.
"""Components: parameters, variables, ports, sub-components and equations.

A component is written like a page of a textbook::

    class Inertia(PartialTwoFlanges):
        '''Rotational inertia. Equation: J der(w) = flange_a.tau + flange_b.tau.'''

        J = Parameter(1.0, "kg.m2", "moment of inertia", min=0.0, min_inclusive=False)

        def build(self) -> None:
            super().build()
            w = self.variable("w", start=0.0, unit="rad/s", description="angular speed")
            self.equations(
                self.flange_a.w == w,
                self.flange_b.w == w,
                self.J * der(w) == self.flange_a.tau + self.flange_b.tau,
            )

Equations are CasADi SX expressions, either ``lhs == rhs`` or a residual ``r`` meaning
``0 == r``. Parameters are symbols too, so a compiled model can be re-run with other values
without being rebuilt.
"""

from __future__ import annotations

import inspect
import math
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from .errors import ConnectError, ParameterError, UnitError
from .ports import Port, RealInput, RealOutput, SignalPort
from .units import (
    COMMON_SLIPS,
    UnitSlipWarning,
    UnspecifiedUnitWarning,
    check_display_unit,
    check_unit,
    compatible,
    convert,
    dimension_text,
    is_bare_number,
    si_unit_of,
    slip_suggestions,
    to_si,
    unit_text,
    user_stacklevel,
)

# der, derivative_symbol and time are re-exported: components write their equations with them.
from .variables import Equation, Variable, der, derivative_symbol, time

__all__ = ["Component", "Equation", "Parameter", "ParameterValue", "Rating", "System",
           "TableSignal", "TimeTable", "Variable", "der", "derivative_symbol",
           "register_compiler", "time"]

#: The compiler behind `Component.compile`. `hydrocomp.model` sits above this module (it
#: compiles components) and registers its `compile` here when imported, so that this module
#: needs no import of it, not even for the return type.
_COMPILER: Callable[..., Any] | None = None


def register_compiler(compiler: Callable[..., Any]) -> None:
    """Make `compiler(component, **options)` the implementation of `Component.compile`."""
    global _COMPILER
    _COMPILER = compiler


def check_name(name: Any, what: str) -> str:
    """A component or port name must be an identifier: it becomes an attribute and one level
    of the hierarchical names (``"a.b"`` would be read as two levels)."""
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(
            f"{what} name {name!r} is not valid: use letters, digits and underscores, not "
            f"starting with a digit (a '.' separates levels of the hierarchy)")
    return name


class Parameter:
    """A numeric, symbolic parameter declared on a component class.

    Args:
        default: value used when the component is built without one [unit].
        unit: SI unit (pint syntax with FMI spelling: "m3/s", "N.m"); checked when the
            component class is defined. Values may be given as quantities ("350 bar").
        description: what the parameter is.
        min, max: valid range; a value outside it raises `ParameterError` at construction and
            when overridden at simulation time.
        min_inclusive, max_inclusive: whether the bounds themselves are valid.
        allow_infinite: whether +-inf is a valid value (for instance an absent limit).
        typical: (low, high), the range of plausible values [unit, or quantities such as
            "6000 rpm"]. A bare number outside it whose reading in one of `slips` falls
            inside it (``speed=2000`` read as 2000 rpm) is a `UnitSlipWarning` naming the
            unit it probably meant; values given with a unit never warn. None: no check.
        slips: the units a bare number is tried in (default: `COMMON_SLIPS` of `unit`,
            e.g. rpm for rad/s, bar and MPa for Pa).
        display_unit: the unit values are shown in (Modelica's displayUnit: "cm3/rev",
            "bar", "rpm"), by `Component.describe`, results asked for display units and an
            exported FMU's model description; the value itself stays in `unit`. "": `unit`.
    """

    def __init__(self, default: float, unit: str = "", description: str = "", *,
                 min: float = -math.inf, max: float = math.inf,
                 min_inclusive: bool = True, max_inclusive: bool = True,
                 allow_infinite: bool = False,
                 typical: tuple[Any, Any] | None = None,
                 slips: Sequence[str] | None = None, display_unit: str = "") -> None:
        self.unit = unit
        check_display_unit(unit, display_unit, f"parameter [{unit}] {description!r}")
        self.display_unit = display_unit
        self.default = float(to_si(default, unit, f"default of a parameter [{unit}]"))
        self.allow_infinite = allow_infinite
        self.description = description
        self.min = float(min)
        self.max = float(max)
        self.min_inclusive = min_inclusive
        self.max_inclusive = max_inclusive
        self.typical = None if typical is None else tuple(
            float(to_si(v, unit, f"typical range of a parameter [{unit}]")) for v in typical)
        self.slips = tuple(COMMON_SLIPS.get(unit, ()) if slips is None else slips)
        for slip in self.slips:
            check_unit(slip, f"slip unit of a parameter [{unit}]")
        self.name = ""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __get__(self, instance: Component | None, owner: type) -> Any:
        if instance is None:
            return self
        return instance._parameters[self.name].sym

    def __set__(self, instance: Component, value: Any) -> None:
        raise AttributeError(
            f"parameter {self.name!r} of {instance.label()} is read-only; pass it to the "
            f"constructor or override it at simulation time"
        )

    def __repr__(self) -> str:
        unit = f" [{self.unit}]" if self.unit else ""
        text = f" {self.description!r}" if self.description else ""
        return f"Parameter {self.name or '?'} = {self.default:g}{unit} in {self.range_text()}{text}"

    def validate(self, value: Any, where: str, *, given: bool = True) -> float:
        """`value` (a number in SI units, or a quantity such as "350 bar") as a float in the
        declared unit, checked against the range. A bare number that looks like a unit slip
        (see `typical`) is a `UnitSlipWarning`, unless `given` is False (the default)."""
        if isinstance(value, bool):  # True is an int to Python, never a physical value
            raise ParameterError(
                f"{where}: parameter {self.name!r} must be a number [{self.unit}], got "
                f"{value!r}")
        bare = given and is_bare_number(value)
        try:
            value = to_si(value, self.unit, f"{where}: parameter {self.name!r}")
            value = float(value)
        except UnitError as exc:
            raise ParameterError(str(exc)) from None
        except (TypeError, ValueError):
            raise ParameterError(
                f"{where}: parameter {self.name!r} must be a number [{self.unit}], got "
                f"{value!r}"
            ) from None
        low_ok = value >= self.min if self.min_inclusive else value > self.min
        high_ok = value <= self.max if self.max_inclusive else value < self.max
        finite_ok = math.isfinite(value) or (self.allow_infinite and not math.isnan(value))
        if not (finite_ok and low_ok and high_ok):
            raise ParameterError(
                f"{where}: parameter {self.name!r} = {value!r} [{self.unit}] is outside its "
                f"valid range {self.range_text()} ({self.description})"
                + (self._slip_hint(value, valid_only=True) if bare else "")
            )
        if bare:
            hint = self._slip_hint(value)
            if hint:
                warnings.warn(
                    f"{where}: parameter {self.name!r} = {value:g} [{self.unit}] is implausible "
                    f"for {self.description or 'its quantity'} (typical "
                    f"{self._typical_text()} {self.unit}){hint}; give the value with its unit "
                    f"to say which is meant", UnitSlipWarning, stacklevel=user_stacklevel())
        return value

    def _typical_text(self) -> str:
        low, high = self.typical or (-math.inf, math.inf)
        return f"{low:.4g} to {high:.4g}"

    def _slip_hint(self, value: float, valid_only: bool = False) -> str:
        """``'; did you mean "2000 rpm"? (= 209.4 rad/s)'`` for a bare number that is typical
        in one of the slip units, or ''."""
        if self.typical is None:
            return ""
        found = slip_suggestions(value, self.unit, self.typical, self.slips)
        if valid_only:
            found = [(u, v) for u, v in found if self.min <= v <= self.max]
        if not found:
            return ""
        options = " or ".join(f'"{value:g} {u}"? (= {v:.4g} {self.unit})' for u, v in found)
        return f"; did you mean {options}"

    def range_text(self) -> str:
        low = "[" if self.min_inclusive else "("
        high = "]" if self.max_inclusive else ")"
        return f"{low}{self.min:g}, {self.max:g}{high}"


class Rating(Parameter):
    """A datasheet rating declared on a component class (a rated or peak pressure, a rated
    speed): a number in SI units that no equation uses and the result monitors compare the
    simulated values with (see `Component.rate` and `hydrocomp.monitors`). It is not a model
    parameter (not in the parameter vector, not tunable in an exported FMU); give another
    value to the constructor (``peak_pressure="450 bar"``), or ``math.inf`` for none.

    Args:
        default, unit, description, typical, slips, display_unit: as for `Parameter`.
        source: where the default comes from: the thesis (with a verbatim quotation and its
            section) or an assumption and its reason.
    """

    def __init__(self, default: Any, unit: str, description: str, *, source: str,
                 typical: tuple[Any, Any] | None = None,
                 slips: Sequence[str] | None = None, display_unit: str = "") -> None:
        super().__init__(default, unit, description, min=0.0, min_inclusive=False,
                         allow_infinite=True, typical=typical, slips=slips,
                         display_unit=display_unit)
        self.source = source

    def __get__(self, instance: Component | None, owner: type) -> Any:
        if instance is None:
            return self
        return instance._ratings[self.name]

    def __repr__(self) -> str:
        return (f"Rating {self.name or '?'} = {self.default:g} [{self.unit}] "
                f"{self.description!r} ({self.source})")


@dataclass(eq=False)
class ParameterValue:
    """A parameter of one component instance: its declaration, symbol and value."""

    declaration: Parameter
    sym: ca.SX
    value: float
    owner: Component

    @property
    def path(self) -> str:
        prefix = self.owner.path
        return f"{prefix}.{self.declaration.name}" if prefix else self.declaration.name


@dataclass(frozen=True)
class TimeTable:
    """A signal given as a table of time [s] against value, held or linearly interpolated.

    `breakpoints` are the times at which the integrator restarts so that steps are exact.
    Beyond the table the first and last values are held.
    """

    times: np.ndarray
    values: np.ndarray
    interpolation: str = "linear"
    #: SI unit of the values when they were given as a quantity ("" for bare numbers).
    unit: str = ""

    def __post_init__(self) -> None:
        times = np.asarray(to_si(self.times, "s", "time table times"), dtype=float).ravel()
        raw, unit = si_unit_of(self.values)
        values = np.asarray(raw, dtype=float).ravel()
        object.__setattr__(self, "unit", self.unit or unit)
        if times.size != values.size or times.size == 0:
            raise ValueError(
                f"time table needs equally many times and values, got {times.size} and "
                f"{values.size}"
            )
        if np.any(np.diff(times) < 0):
            raise ValueError("time table times must be non-decreasing")
        if not (np.all(np.isfinite(times)) and np.all(np.isfinite(values))):
            raise ValueError(f"time table times [s] and values must be finite, got times "
                             f"{times.tolist()} and values {values.tolist()}")
        if self.interpolation not in ("linear", "hold"):
            raise ValueError(
                f"time table interpolation must be 'linear' or 'hold', got "
                f"{self.interpolation!r}"
            )
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "values", values)

    def __call__(self, t: np.ndarray | float) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        if self.interpolation == "linear":
            return np.interp(t, self.times, self.values)
        idx = np.searchsorted(self.times, t, side="right") - 1
        return self.values[np.clip(idx, 0, self.values.size - 1)]

    def slope(self, t: np.ndarray | float) -> np.ndarray:
        """Slope on the segment that starts at or before `t` (zero when held)."""
        t = np.asarray(t, dtype=float)
        if self.interpolation == "hold" or self.times.size < 2:
            return np.zeros_like(t)
        idx = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, self.times.size - 2)
        dt = np.diff(self.times)[idx]
        dv = np.diff(self.values)[idx]
        with np.errstate(divide="ignore", invalid="ignore"):
            slope = np.where(dt > 0, dv / np.where(dt > 0, dt, 1.0), 0.0)
        inside = (t >= self.times[0]) & (t < self.times[-1])
        return np.where(inside, slope, 0.0)

    @property
    def breakpoints(self) -> np.ndarray:
        return np.unique(self.times)

    def expression(self, t: ca.SX) -> ca.SX:
        """The table as a closed-form SX expression of `t` (used by code generation)."""
        if self.times.size == 1:
            return ca.SX(self.values[0])
        if self.interpolation == "linear":
            # pw_lin extrapolates beyond the ends; the table holds its end values there
            t_in = ca.fmin(ca.fmax(t, self.times[0]), self.times[-1])
            return ca.pw_lin(t_in, ca.DM(self.times), ca.DM(self.values))
        expr = ca.SX(self.values[0])
        for k in range(1, self.times.size):
            expr = ca.if_else(t >= self.times[k], self.values[k], expr)
        return expr


@dataclass(eq=False)
class TableSignal:
    """A time table used inside a component's equations (see `Component.time_table`)."""

    variable: Variable
    table: TimeTable


def _split_equation(expr: Any) -> ca.SX:
    """Turn ``lhs == rhs`` into ``lhs - rhs``; a plain expression is already a residual."""
    expr = ca.SX(expr)
    out = []
    for k in range(expr.numel()):
        e = expr[k]
        if e.is_op(ca.OP_EQ):
            out.append(e.dep(0) - e.dep(1))
        else:
            out.append(e)
    return ca.vertcat(*out) if out else ca.SX(0, 1)


class _class_or_instance:  # noqa: N801 - used as a decorator, like classmethod
    """A method that receives the class when called on the class, the instance otherwise."""

    def __init__(self, function: Callable[..., Any]) -> None:
        self.function = function
        self.__doc__ = function.__doc__

    def __get__(self, instance: Any, owner: type) -> Callable[..., Any]:
        target = owner if instance is None else instance
        return lambda *args, **kwargs: self.function(target, *args, **kwargs)


def _range_of(low: float, high: float, low_in: bool = True, high_in: bool = True) -> str:
    if math.isinf(low) and math.isinf(high):
        return ""
    return f"{'[' if low_in else '('}{low:g}, {high:g}{']' if high_in else ')'}"


def _text_table(headers: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    if "SI" in headers:  # the SI column only where some value is shown in a display unit
        k = list(headers).index("SI")
        if not any(r[k] for r in rows):
            headers = [h for j, h in enumerate(headers) if j != k]
            rows = [[c for j, c in enumerate(r) if j != k] for r in rows]
    widths = [max(len(str(r[k])) for r in [headers, *rows]) for k in range(len(headers))]
    line = "  ".join(f"{{:<{w}}}" for w in widths)
    return [line.format(*headers).rstrip(), line.format(*("-" * w for w in widths))] + [
        line.format(*map(str, r)).rstrip() for r in rows]


def _shown(value: float, unit: str, display: str) -> tuple[str, str]:
    """(value, unit) as a table shows them: in the display unit when there is one."""
    if display and math.isfinite(value):
        return f"{float(convert(value, unit, display, 'describe')):.6g}", display
    return f"{value:.6g}" if math.isfinite(value) else f"{value:g}", (display or unit)


def _display_range(low: float, high: float, unit: str, display: str, low_in: bool = True,
                   high_in: bool = True) -> str:
    """A range as `_range_of` writes it, in the display unit when there is one."""
    if display:
        low, high = (float(convert(b, unit, display, "describe")) for b in (low, high))
    return _range_of(low, high, low_in, high_in)


def _si_text(value: float, unit: str, display: str) -> str:
    """The SI value beside one shown in a display unit ("2.22817e-05 m3/rad"), else ''."""
    return f"{value:.6g} {unit}" if display and math.isfinite(value) else ""


def describe_table(cls: type[Component], instance: Component | None = None) -> str:
    """The table of `Component.describe()`: for the class `cls` with its defaults (built
    once with them to list what `build` creates), or for `instance` with its values. Values
    with a display unit are shown in it, with the SI value beside them."""
    summary = " ".join((cls.__doc__ or "").strip().split("\n\n")[0].split())
    title = cls.__name__ if instance is None else instance.label()
    lines = [f"{title}: {summary}".rstrip(": ")]
    value_header = "default" if instance is None else "value"
    params = cls.declared_parameters()
    if params:
        rows = []
        for n, d in params.items():
            value = d.default if instance is None else instance.parameter_value(n)
            shown, unit = _shown(value, d.unit, d.display_unit)
            rows.append([n, shown, unit, _si_text(value, d.unit, d.display_unit),
                         _display_range(d.min, d.max, d.unit, d.display_unit,
                                        d.min_inclusive, d.max_inclusive), d.description])
        lines += ["", "parameters"] + _text_table(
            ["name", value_header, "unit", "SI", "range", "description"], rows)
    ratings = cls.declared_ratings()
    if ratings:
        rows = []
        for n, r in ratings.items():
            value = r.default if instance is None else instance.rating(n)
            shown, unit = _shown(value, r.unit, r.display_unit)
            # The source's kind (the thesis's table or an assumption); the whole of it, with
            # the quotation, is the Rating's repr and the class's documentation.
            rows.append([n, shown, unit, _si_text(value, r.unit, r.display_unit),
                         r.description, r.source.split(":")[0]])
        lines += ["", "ratings (monitored, not parameters)"] + _text_table(
            ["name", value_header, "unit", "SI", "description", "source"], rows)
    if instance is None:
        try:
            instance = cls(cls.__name__.lower())
        except Exception as exc:  # noqa: BLE001 - some parts need constructor arguments
            lines += ["", f"(ports and variables are created at construction, which needs "
                          f"arguments: {exc})"]
            return "\n".join(lines)
    ports = [(n, p) for n, p in instance._ports.items() if not isinstance(p, SignalPort)]
    if ports:
        lines += ["", "ports"] + _text_table(
            ["name", "domain", "variables", "description"],
            [[n, p.domain, ", ".join(f"{v.name.split('.')[-1]} [{v.unit}]"
                                     for v in p.variables.values()), p.description]
             for n, p in ports])
    for kind, cls_port in (("inputs", RealInput), ("outputs", RealOutput)):
        signals = [(n, p) for n, p in instance._ports.items() if isinstance(p, cls_port)]
        if signals:
            lines += ["", kind] + _text_table(
                ["name", "unit", "range", "description"],
                [[n, p.unit, _range_of(p.min, p.max), p.description] for n, p in signals])
    if instance._variables:
        rows = []
        for n, v in instance._variables.items():
            shown, unit = _shown(v.start, v.unit, v.display_unit)
            rows.append([n, unit, shown, _display_range(v.min, v.max, v.unit, v.display_unit),
                         v.description])
        lines += ["", "variables"] + _text_table(
            ["name", "unit", "start", "range", "description"], rows)
    if instance._children:
        lines += ["", "parts"] + _text_table(
            ["name", "type", "description"],
            [[n, type(c).__name__,
              " ".join((type(c).__doc__ or "").strip().split("\n\n")[0].split())[:70]]
             for n, c in instance._children.items()])
    return "\n".join(lines)


def describe_html(component: Component) -> str:
    """`describe` of an instance as HTML, for Jupyter (`Component._repr_html_`): the
    table text in a <pre> block, escaped."""
    import html

    text = component.describe()
    return f"<pre>{html.escape(text)}</pre>"


class Component:
    """Base class of every model part.

    Subclasses declare `Parameter`s as class attributes and override `build`, in which they
    create ports (by assigning them to attributes), variables, sub-components and equations.
    Keyword arguments of the constructor set parameter values.
    """

    #: Groups of ports that are ends of one node: a hose's two ends at its one pressure, an
    #: inertia's two flanges at its one speed. While one port of a group is connected, the
    #: others may stay open (a closed hose end, a free shaft end) without being listed as
    #: unconnected by `compile`; a group left open as a whole is listed.
    one_node_ports: tuple[tuple[str, ...], ...] = ()

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        # Units are data: a unit pint cannot read is an error when the class is defined.
        for key, value in vars(cls).items():
            if isinstance(value, Parameter):
                check_unit(value.unit, f"{cls.__name__}.{key}")

    def __init__(self, name: str | None = None, **parameters: float) -> None:
        object.__setattr__(self, "_initialising", True)
        if name is not None:
            check_name(name, f"{type(self).__name__}")
        self.name = name
        self.parent: Component | None = None
        self._parameters: dict[str, ParameterValue] = {}
        self._ports: dict[str, Port] = {}
        self._variables: dict[str, Variable] = {}
        self._equations: list[Equation] = []
        self._children: dict[str, Component] = {}
        self._connections: list[tuple[Port, ...]] = []
        self._tables: list[TableSignal] = []
        self._output_names: list[str] = []

        self._ratings: dict[str, float] = {}

        declared = self.declared_parameters()
        ratings = self.declared_ratings()
        unknown = set(parameters) - set(declared) - set(ratings)
        if unknown:
            import difflib

            known = sorted(declared) + sorted(ratings)
            close = sorted({c for u in unknown for c in difflib.get_close_matches(u, known)})
            hint = f" (did you mean {', '.join(map(repr, close))}?)" if close else ""
            raise ParameterError(
                f"{self.label()}: unknown parameter(s) {sorted(unknown)}{hint}; "
                f"known parameters are {sorted(declared)}"
                + (f", ratings {sorted(ratings)}" if ratings else "")
            )
        for pname, declaration in declared.items():
            value = declaration.validate(parameters.get(pname, declaration.default),
                                         self.label(), given=pname in parameters)
            self._parameters[pname] = ParameterValue(
                declaration, ca.SX.sym(pname), value, self)
        for pname, rating in ratings.items():
            self._ratings[pname] = rating.validate(parameters.get(pname, rating.default),
                                                   self.label(), given=pname in parameters)
        object.__setattr__(self, "_initialising", False)
        self.build()
        self.check()

    # ------------------------------------------------------------------ declaration helpers
    @classmethod
    def declared_parameters(cls) -> dict[str, Parameter]:
        """The symbolic parameters declared on the class and its bases, by name."""
        found: dict[str, Parameter] = {}
        for klass in reversed(cls.__mro__):
            for key, value in vars(klass).items():
                if isinstance(value, Parameter):
                    found[key] = value
        return {k: v for k, v in found.items() if not isinstance(v, Rating)}

    @classmethod
    def declared_ratings(cls) -> dict[str, Rating]:
        """The datasheet ratings declared on the class and its bases, by name."""
        found: dict[str, Parameter] = {}
        for klass in reversed(cls.__mro__):
            for key, value in vars(klass).items():
                if isinstance(value, Parameter):
                    found[key] = value
        return {k: v for k, v in found.items() if isinstance(v, Rating)}

    def rating(self, name: str) -> float:
        """The value of the rating `name` of this instance [its unit]."""
        return self._ratings[name]

    def rate(self, name: str, *, low: float = -math.inf, high: float = math.inf,
             rating: str) -> None:
        """Give the variable or port variable `name` (``"w"``, ``"port_b.p"``) a rated
        range [low, high] in its unit: a datasheet limit, not a physical one. A simulated
        value outside it is a warning on the result (`hydrocomp.monitors`); unlike `min` and
        `max` it is no valid range of the variable (an exported FMU does not carry it).
        `rating` says which rating it is, for the warning ("peak pressure rating")."""
        port, _, field = name.partition(".")
        if name in self._variables:
            var = self._variables[name]
        elif port in self._ports and (field or "value") in self._ports[port].variables:
            var = self._ports[port].variables[field or "value"]
        else:
            raise KeyError(f"{self.label()}: rate(): no variable {name!r}")
        # Two ratings on one variable: the tighter one holds (and names the limit).
        if low > var.rated_min:
            var.rated_min, var.rated_min_text = float(low), rating
        if high < var.rated_max:
            var.rated_max, var.rated_max_text = float(high), rating

    def build(self) -> None:
        """Create ports, variables, sub-components and equations. Override in subclasses."""

    def check(self) -> None:
        """Validate parameter combinations after `build`. Override to add checks."""

    def __setattr__(self, key: str, value: Any) -> None:
        if isinstance(value, Port) and not self.__dict__.get("_initialising", True):
            if key in self._ports:
                raise ValueError(f"{self.label()}: port {key!r} is declared twice")
            value._attach(self, key)
            self._ports[key] = value
        elif (isinstance(value, Component) and key != "parent"
              and not self.__dict__.get("_initialising", True)):
            self.add(value, name=key)
            return
        object.__setattr__(self, key, value)

    def add(self, *components: Component, name: str | None = None) -> Component:
        """Add sub-components; returns the (last) one added, for chaining."""
        if name is not None and len(components) != 1:
            raise ValueError("add(name=...) takes exactly one component")
        for comp in components:
            if not isinstance(comp, Component):
                raise TypeError(f"{self.label()}: add() takes components, got {comp!r}")
            cname = name or comp.name
            if not cname:
                raise ValueError(f"{self.label()}: a sub-component needs a name: {comp!r}")
            check_name(cname, f"{self.label()}: sub-component")
            if comp.parent is not None:
                raise ValueError(
                    f"{comp.label()} is already part of {comp.parent.label()}")
            if cname in self._children or cname in self._ports:
                raise ValueError(f"{self.label()}: the name {cname!r} is already used")
            if comp.name is None:
                comp.name = cname
            elif comp.name != cname:
                raise ValueError(
                    f"{self.label()}: component named {comp.name!r} added as {cname!r}")
            object.__setattr__(comp, "parent", self)
            self._children[cname] = comp
            object.__setattr__(self, cname, comp)
        return components[-1]

    def variable(self, name: str, *, start: float = 0.0, unit: str = "",
                 description: str = "", nominal: float = 1.0,
                 min: float = -math.inf, max: float = math.inf,
                 display_unit: str = "") -> ca.SX:
        """Declare a scalar unknown and return its symbol. A variable whose derivative
        `der(v)` appears in an equation becomes a state; `start` is then its initial value,
        otherwise a guess for initialization. `display_unit` ("rpm", "bar") is the unit its
        values are shown in (see `Parameter`); the variable itself is in `unit`."""
        if name in self._variables or name in self._ports:
            raise ValueError(f"{self.label()}: variable {name!r} is declared twice")
        check_unit(unit, f"{self.label()}: variable {name!r}")
        check_display_unit(unit, display_unit, f"{self.label()}: variable {name!r}")
        if not nominal or not math.isfinite(nominal):
            raise ValueError(f"{self.label()}: variable {name!r} needs a finite, non-zero "
                             f"nominal value, got {nominal!r}")
        var = Variable(name=name, sym=ca.SX.sym(name), unit=unit, description=description,
                       start=float(to_si(start, unit, f"{self.label()}: start of {name!r}")),
                       nominal=abs(float(nominal)), owner=self,
                       min=min, max=max, display_unit=display_unit)
        self._variables[name] = var
        return var.sym

    state = variable

    def input(self, name: str, *, unit: str = "", description: str = "",
              start: float = 0.0, nominal: float = 1.0, min: float = -math.inf,
              max: float = math.inf) -> ca.SX:
        """Declare a signal input port called `name` and return its value symbol.

        `unit` "" leaves the unit unspecified (generic blocks: any signal may drive it);
        "1" is dimensionless. [`min`, `max`] is the input's valid range: `simulate` and an
        exported FMU refuse values outside it.
        """
        check_unit(unit, f"{self.label()}: input {name!r}")
        port = RealInput(description, unit=unit, start=start, nominal=nominal, min=min,
                         max=max)
        setattr(self, name, port)
        return port.value

    def output(self, name: str, expression: Any, *, unit: str = "", description: str = "",
               nominal: float = 1.0, min: float = -math.inf,
               max: float = math.inf) -> ca.SX:
        """Declare a signal output port `name` whose value is `expression`. [`min`, `max`] is
        its physical range (a loss power >= 0, an efficiency in [0, 1]): a simulated value
        outside it is a warning on the result (see `hydrocomp.monitors`)."""
        check_unit(unit, f"{self.label()}: output {name!r}")
        port = RealOutput(description, unit=unit, nominal=nominal, min=min, max=max)
        setattr(self, name, port)
        self.equation(port.value == expression, label=f"{name} = output")
        self._output_names.append(name)
        return port.value

    def time_table(self, name: str, table: TimeTable, *, unit: str = "",
                   description: str = "") -> ca.SX:
        """A signal given by a time table, for sources. The simulator feeds it segment by
        segment and restarts the integrator at its breakpoints; code generation uses its
        closed form."""
        if table.unit and not compatible(table.unit, unit):
            raise UnitError(f"{self.label()}: time table {name!r} {unit_text(unit)} was "
                            f"given values in [{table.unit}], a different dimension")
        sym = self.variable(name, unit=unit, description=description or "time table value",
                            start=float(table(0.0)))
        self._tables.append(TableSignal(self._variables[name], table))
        return sym

    def equation(self, expr: Any, label: str | None = None) -> None:
        """Add one equation (or a vector of them): ``lhs == rhs`` or a residual."""
        residual = _split_equation(expr)
        if label is None:
            label = str(expr if not isinstance(expr, ca.SX) else expr)
        for k in range(residual.numel()):
            text = label if residual.numel() == 1 else f"{label}[{k}]"
            self._equations.append(Equation(residual[k], self, text))

    def equations(self, *exprs: Any) -> None:
        """Add several equations."""
        for expr in exprs:
            self.equation(expr)

    def connect(self, *ports: Port) -> None:
        """Connect ports of sub-components (and of this component itself, for composites).

        Potentials become equal and flows sum to zero. Ports of different domains cannot be
        connected; a signal connection needs exactly one driver.
        """
        if len(ports) < 2:
            raise ConnectError(f"{self.label()}: connect() needs at least two ports")
        for port in ports:
            if not isinstance(port, Port):
                raise ConnectError(
                    f"{self.label()}: connect() takes ports, got {port!r}")
            if port.owner is None:
                raise ConnectError(f"{self.label()}: {port!r} belongs to no component")
            if port.owner is not self and port.owner.parent is not self:
                raise ConnectError(
                    f"{self.label()}: cannot connect {port.path}: it belongs to "
                    f"{port.owner.label()}, which is not a direct part of "
                    f"{self.label()} (add it first)"
                )
        first = ports[0]
        for other in ports[1:]:
            if type(first) is not type(other) and not (
                isinstance(first, SignalPort) and isinstance(other, SignalPort)
            ):
                raise ConnectError(
                    f"{self.label()}: cannot connect {first.path} "
                    f"({type(first).__name__}, {first.domain}) to {other.path} "
                    f"({type(other).__name__}, {other.domain}): ports of different domains"
                )
        if isinstance(first, SignalPort):
            self._check_signal_connection(ports)
        self._connections.append(tuple(ports))

    def _check_signal_connection(self, ports: Sequence[Port]) -> None:
        """Units of a signal connection must agree, and the whole connection set (this call
        and earlier ones sharing a port) must have one driver."""
        declared = [p for p in ports if p.unit]
        for a in declared:
            for b in declared:
                if not compatible(a.unit, b.unit):
                    raise ConnectError(
                        f"{self.label()}: cannot connect {a.path} {unit_text(a.unit)} to "
                        f"{b.path} {unit_text(b.unit)}: the units have different dimensions "
                        f"({dimension_text(a.unit)} is not {dimension_text(b.unit)}); put a "
                        f"Gain(k=..., unit={b.unit!r}) between them (its input takes any "
                        f"unit, its output is in the unit given)")
        members = {id(p): p for p in ports}
        grown = True
        while grown:  # the connection set through earlier connect() calls
            grown = False
            for conn in self._connections:
                if any(id(p) in members for p in conn) and not all(
                        id(p) in members for p in conn):
                    members.update({id(p): p for p in conn})
                    grown = True
        drivers = [p for p in members.values() if self._drives(p)]
        if len(drivers) > 1:
            driven = [p.path for p in members.values() if not self._drives(p)]
            raise ConnectError(
                f"{self.label()}: signal input {', '.join(driven) or '?'} would be driven "
                f"by several outputs ({', '.join(p.path for p in drivers)}); a signal has "
                f"exactly one driver")
        if len(drivers) == 1 and not drivers[0].unit:
            self._warn_unspecified_driver(drivers[0], members.values(), ports)

    def _warn_unspecified_driver(self, driver: Port, members: Iterable[Port],
                                 ports: Sequence[Port]) -> None:
        """An `UnspecifiedUnitWarning` for each input with a physical unit that a signal
        without a unit drives (a PID's output into a speed input): the number is read in
        the input's unit as it is, which is right only by chance."""
        now = {id(p) for p in ports}
        for sink in members:
            if sink is driver or not sink.unit or dimension_text(sink.unit) == "dimensionless":
                continue  # an unspecified or dimensionless input takes the value as it is
            if id(driver) not in now and id(sink) not in now:
                continue  # warned when that pair was connected
            block = driver.owner
            keyword = "unit" in inspect.signature(type(block).__init__).parameters
            declare = (f"declare its unit ({type(block).__name__}(..., unit="
                       f"{sink.unit!r})) or " if keyword else "")
            warnings.warn(
                f"{self.label()}: {driver.path} {unit_text(driver.unit)} drives "
                f"{sink.path} {unit_text(sink.unit)}: {block.label()} declares no unit "
                f"for {driver.name!r}, so its value is read in {sink.unit} as it is; "
                f"{declare}put a Gain(k=..., unit={sink.unit!r}) between them to say what it "
                f"is", UnspecifiedUnitWarning, stacklevel=user_stacklevel())

    def _drives(self, port: Port) -> bool:
        """Whether `port` supplies the value of a signal connection made in `self`."""
        if port.owner is self:  # a composite's own input drives inwards
            return isinstance(port, RealInput)
        return isinstance(port, RealOutput)

    # ------------------------------------------------------------------ introspection
    @property
    def path(self) -> str:
        """Hierarchical name below the top-level system (which has the empty path)."""
        if self.parent is None:
            return ""
        parent = self.parent.path
        return f"{parent}.{self.name}" if parent else str(self.name)

    @_class_or_instance
    def describe(self_or_cls: Any) -> str:  # noqa: N805 - the class or the instance
        """On a class, ``VariableDisplacementPump.describe()``: a table of its parameters
        (default, unit, range, description), ratings, ports (domain, unit), inputs, outputs
        and variables. On an instance, ``pump.describe()``: the same table with that
        instance's values, headed by its `label`, and its parts for a composite. Values
        with a display unit are shown in it ("140 cm3/rev"), the SI value beside them."""
        if isinstance(self_or_cls, type):
            return describe_table(self_or_cls)
        return describe_table(type(self_or_cls), self_or_cls)

    def label(self) -> str:
        """The one-line label that messages name this component by,
        ``"VariableDisplacementPump 'pump'"`` (its path, or its name while it is no part
        of a system)."""
        where = self.path or self.name or "<unnamed>"
        return f"{type(self).__name__} {where!r}"

    def _repr_html_(self) -> str:
        """Jupyter shows a component as its `describe` table."""
        return describe_html(self)

    def parameter_value(self, name: str) -> float:
        return self._parameters[name].value

    def symbol(self, name: str) -> ca.SX:
        """The symbol of a variable (``"dp"``), port variable (``"port_a.q"``) or parameter
        (``"J"``) of this component, for equations written in an enclosing system (energy
        quadratures, monitors)."""
        if name in self._variables:
            return self._variables[name].sym
        if name in self._parameters:
            return self._parameters[name].sym
        port, _, field = name.partition(".")
        if port in self._ports:
            variables = self._ports[port].variables
            key = field or "value"
            if key in variables:
                return variables[key].sym
        known = sorted(list(self._variables) + list(self._parameters) + [
            f"{p}.{f}" if f != "value" else p
            for p, port_obj in self._ports.items() for f in port_obj.variables])
        raise KeyError(f"{self.label()} has no variable {name!r}; it has {known}")

    @property
    def ports(self) -> dict[str, Port]:
        return dict(self._ports)

    @property
    def children(self) -> dict[str, Component]:
        return dict(self._children)

    def walk(self) -> Iterable[Component]:
        """This component and all its descendants, depth first."""
        yield self
        for child in self._children.values():
            yield from child.walk()

    def compile(self, **options: Any) -> Any:
        """Flatten, analyse and build the CasADi functions: the `hydrocomp.model.Model` of
        `hydrocomp.model.compile(self, **options)`."""
        if _COMPILER is None:  # only if hydrocomp.model was never imported
            raise RuntimeError("no compiler registered: import hydrocomp.model first")
        return _COMPILER(self, **options)

    def __repr__(self) -> str:
        return f"<{self.label()}>"


class System(Component):
    """A composition of components and connections, built from outside::

        circuit = System("circuit")
        circuit.add(SpeedSource("prime_mover", speed=209.4), VariableDisplacementPump("pump"))
        circuit.connect(circuit.prime_mover.flange, circuit.pump.flange)
        model = circuit.compile()
    """

    def __init__(self, name: str = "system", components: Sequence[Component] = ()) -> None:
        super().__init__(name)
        if components:
            self.add(*components)
