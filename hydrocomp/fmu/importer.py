"""Import a model-exchange FMU (FMI 2.0 or 3.0) as a component of a hydrocomp system.

    from hydrocomp.fmu import FMUComponent
    motor_side = FMUComponent("motor_side", "out/motor_side.fmu",
                              hydraulic_ports={"port": ("supply.flow_input", "gauge.p")})
    circuit.add(motor_side)
    circuit.connect(circuit.pump.port_b, motor_side.port)

The FMU's real inputs become `RealInput` ports, its real outputs `RealOutput` ports and its
real parameters `Parameter`s of the component (overridable at simulation time like any other);
its continuous states join the circuit's DAE, ``der(x) = f(t, x, u, p)``, where ``f`` is one
CasADi Function calling the FMU. The circuit is then integrated in one piece by the kernel's
integrator, which differentiates ``f`` through the FMU's directional derivatives (finite
differences where the FMU provides none). Both the evaluation and the derivatives reach the
FMU's C functions through a small library compiled for it (`compiled`), without FMPy in the
loop, whenever its continuous inputs and real outputs are 64-bit floats.

FMI exchanges signals, not physical connectors. To put an FMU into a hydraulic circuit,
export the sub-circuit with a flow input and a pressure output (a `FlowSource` with
``use_input=True`` and a pressure sensor) and map that pair to a `HydraulicPort` with
``hydraulic_ports``: the volume flow into the port drives the input, the output sets the
port pressure.

The FMU is driven through FMPy along the FMI state machine: time with ``SetTime``, states
with ``SetContinuousStates``, inputs with ``SetReal``/``SetFloat64``, parameters before
initialization (a changed parameter re-initializes the instance). CasADi's own FMU import
(``DaeBuilder`` on the unzipped FMU) is not used: CasADi 3.8.2 sets states and parameters with
``SetReal`` in Continuous-Time Mode, which the FMI standard does not require an FMU to accept
and which hydrocomp's own FMUs refuse.

Each FMU is unzipped into a private temporary folder (see `UnpackedFMU`), checked (FMI
version, interface, binary for this platform), and the folder is removed when the component
is closed, at interpreter exit, or at once when the import fails.

The pieces live in their own modules: `archive` (safe unzip), `description` (the unpacked
FMU and its variables), `instance` (FMI calls through FMPy), `callback` (the CasADi Function),
`compiled` (its C route);
this module holds the component and re-exports their public names.
"""

from __future__ import annotations

import ctypes
import math
import os
from collections.abc import Callable, Mapping
from typing import Any

import casadi as ca
import numpy as np

from ..component import Component, Parameter, der, time
from ..events import EventSource
from ..ports import HydraulicPort, RealOutput
from .archive import FMUImportError, extract_fmu
from .callback import FmuCallback, dependency_pattern, keep_alive
from .compiled import compiled_forward
from .description import SUPPORTED_VERSIONS as SUPPORTED_VERSIONS
from .description import FMUSignal, UnpackedFMU
from .instance import FMULog as FMULog
from .instance import ModelExchange, event_iteration
from .instance import call_error as call_error
from .instance import free_instance as free_instance
from .instance import instantiate as instantiate

# The `X as X` imports re-export the names this module had before it was split.
__all__ = [
    "FMUComponent",
    "FMUImportError",
    "FMUSignal",
    "UnpackedFMU",
    "extract_fmu",
]


class FMUComponent(Component):
    """A model-exchange FMU as a component.

    Args:
        name: component name.
        path: the ``.fmu`` file (FMI 2.0 or 3.0 with a model-exchange interface and a
            binary for this platform).
        hydraulic_ports: ``{port name: (flow input, pressure output)}``: a `HydraulicPort`
            whose flow into the component drives the FMU's input and whose pressure is the
            FMU's output. The pair is then not exposed as signal ports.
        **parameters: values of FMU parameters, by FMI name (``**{"hose.K0": 1.6e9}``).

    # Parameters
    - every real parameter of the FMU (causality parameter, fixed or tunable), with its
      start value as default, its unit, description and range.

    # Ports
    - one `RealInput` per real input and one `RealOutput` per real output, named by their
      FMI names (``fmu.ports["gauge.p"]``, or `port`); the `hydraulic_ports`.

    # Variables
    - the FMU's continuous states, named by their FMI names, starting at their start
      values.

    # Equations
        der(x) = f(t, x, u, p),  y = g(t, x, u, p)     (f, g: one call of the FMU)
    """

    _fmu_declarations: dict[str, Parameter] = {}

    def __init__(self, name: str, path: str | os.PathLike[str], *,
                 hydraulic_ports: Mapping[str, tuple[str, str]] | None = None,
                 **parameters: float) -> None:
        fmu = UnpackedFMU(path)
        try:
            fmu.require("me")
            parameters = _by_own_name(fmu, parameters)
            self._setup(fmu, name, dict(hydraulic_ports or {}))
            declarations = {}
            for v in fmu.parameters:
                decl = Parameter(0.0 if v.start is None else v.start, v.unit, v.description,
                                 min=v.min, max=v.max)
                decl.name = v.name
                declarations[v.name] = decl
            self.__class__ = type(type(self).__name__, (type(self),), {
                "_fmu_declarations": declarations, "__module__": type(self).__module__,
                "__doc__": type(self).__doc__})
            super().__init__(name, **parameters)
        except BaseException:
            fmu.close()
            raise

    @classmethod
    def declared_parameters(cls) -> dict[str, Parameter]:
        return {**super().declared_parameters(), **cls._fmu_declarations}

    def _setup(self, fmu: UnpackedFMU, name: str,
               hydraulic_ports: dict[str, tuple[str, str]]) -> None:
        object.__setattr__(self, "fmu", fmu)
        bound_inputs: dict[str, str] = {}
        bound_outputs: dict[str, str] = {}
        for port, pair in hydraulic_ports.items():
            if not (isinstance(pair, (tuple, list)) and len(pair) == 2):
                raise fmu.error(f"hydraulic_ports[{port!r}] must be a pair (flow input, "
                                f"pressure output), got {pair!r}")
            flow, pressure = pair
            # an alias stands for its variable
            flow = fmu.signal(flow, "input").alias_of or flow
            pressure = fmu.signal(pressure, "output").alias_of or pressure
            bound_inputs[flow], bound_outputs[pressure] = port, port
        object.__setattr__(self, "hydraulic_ports", dict(hydraulic_ports))
        object.__setattr__(self, "_bound", (bound_inputs, bound_outputs))
        sizes = (len(fmu.states), len(fmu.inputs), len(fmu.parameters), len(fmu.outputs))
        me = ModelExchange(fmu, name, fmu.inputs, fmu.outputs, fmu.parameters)
        function = FmuCallback(f"fmu_{name}", me, sizes,
                                dependency_pattern(fmu, fmu.outputs, fmu.inputs))
        p0 = np.array([0.0 if s.start is None else s.start for s in fmu.parameters])
        # the states' start values are the FMU's own, after its initialization mode (states
        # without a start value, or computed from parameters, included)
        object.__setattr__(self, "state_starts", me.start_states(p0))
        self._check_evaluation(fmu, me.evaluate, self.state_starts, p0)
        self._check_events(fmu, me)
        function.use_compiled(compiled_forward(fmu, me, function.directional))
        keep_alive(function, fmu)
        object.__setattr__(self, "function", function)

    @staticmethod
    def _check_events(fmu: UnpackedFMU, me: ModelExchange) -> None:
        """An FMU with state, time or step events is evaluated only while the kernel's
        event loop drives it (`hydrocomp.events`); elsewhere it refuses, rather than being
        integrated straight through its events."""
        problems = []
        if fmu.n_event_indicators:
            problems.append(f"{fmu.n_event_indicators} event indicator(s) (state events)")
        if me.next_event_time is not None:
            problems.append(f"a time event at t = {me.next_event_time:g} s")
        if fmu.needs_completed_integrator_step():
            problems.append("step events (it needs CompletedIntegratorStep)")
        me.events = " and ".join(problems) or None

    def event_source(self) -> EventSource | None:
        """The FMU's events for `hydrocomp.events` (None for an FMU without events)."""
        me = self.function.me
        if me.events is None:
            return None
        source = getattr(self, "_event_source", None)
        if source is None:
            source = _FMUEvents(self)
            object.__setattr__(self, "_event_source", source)
        return source

    @staticmethod
    def _check_evaluation(fmu: UnpackedFMU, evaluate: Callable[..., np.ndarray],
                          x0: np.ndarray, p0: np.ndarray) -> None:
        u0 = np.array([0.0 if s.start is None else s.start for s in fmu.inputs])
        value = evaluate(0.0, x0, u0, p0)
        if not np.all(np.isfinite(value)):
            bad = [n for n, v in zip([d.name for d in fmu.derivatives]
                                     + [y.name for y in fmu.outputs], value)
                   if not math.isfinite(v)]
            raise fmu.error(f"gives non-finite values at its start values: {', '.join(bad)}")

    def build(self) -> None:
        fmu = self.fmu
        bound_inputs, bound_outputs = self._bound
        ports: dict[str, HydraulicPort] = {}
        for port in self.hydraulic_ports:
            ports[port] = HydraulicPort(f"hydraulic boundary of FMU {fmu.label}")
            setattr(self, port, ports[port])
        # a state that is also an output (one value reference) is the output port's value
        output_states = {y.value_reference for y in fmu.outputs}
        # the symbol of each variable by FMI name, for its aliases
        symbols: dict[str, ca.SX] = {}
        states = []
        for s, start in zip(fmu.states, self.state_starts, strict=True):
            if s.value_reference in output_states:
                port = RealOutput(s.description, unit=s.unit or "1", start=float(start),
                                  nominal=s.nominal)
                setattr(self, s.name, port)
                self._output_names.append(s.name)
                states.append(port.value)
            else:
                states.append(self.variable(s.name, start=float(start), unit=s.unit,
                                            description=s.description, nominal=s.nominal))
            symbols[s.name] = states[-1]
        inputs = []
        for v in fmu.inputs:
            if v.name in bound_inputs:
                inputs.append(ports[bound_inputs[v.name]].q)
            else:
                inputs.append(self.input(v.name, unit=v.unit, description=v.description,
                                         start=0.0 if v.start is None else v.start,
                                         nominal=v.nominal))
            symbols[v.name] = inputs[-1]
        p = [self._parameters[v.name].sym for v in fmu.parameters]

        def column(items: list[ca.SX]) -> ca.SX:
            return ca.vertcat(*items) if items else ca.SX(0, 1)

        out = self._calls(column(states), inputs, column(p))
        nx = len(states)
        for j, s in enumerate(fmu.states):
            self.equation(der(states[j]) == out[j], label=f"der({s.name}) from the FMU")
        for k, y in enumerate(fmu.outputs):
            if y.value_reference in {x.value_reference for x in fmu.states}:
                continue  # the state itself
            if y.name in bound_outputs:
                self.equation(ports[bound_outputs[y.name]].p == out[nx + k],
                              label=f"{bound_outputs[y.name]}.p = {y.name} from the FMU")
                symbols[y.name] = ports[bound_outputs[y.name]].p
            else:
                symbols[y.name] = self.output(y.name, out[nx + k], unit=y.unit,
                                              description=y.description, nominal=y.nominal)
        # An alias is another name of one value: a variable equal to it, which the model's
        # alias elimination substitutes away and the results still show under its name.
        # Aliases of parameters are only names for the constructor's arguments.
        for alias, signal in fmu.aliases.items():
            if signal.alias_of in symbols:
                symbol = self.variable(alias, unit=signal.unit, description=signal.description,
                                       nominal=signal.nominal)
                self.equation(symbol == symbols[signal.alias_of],
                              label=f"{alias} = {signal.alias_of} (FMI alias)")

    def _calls(self, x: ca.SX, inputs: list[ca.SX], p: ca.SX) -> list[ca.SX]:
        """``[der(x); y]`` as calls of the FMU, one call per set of inputs the rows depend
        on, the other inputs fixed at their start values.

        Structural analysis sees through a call by its Jacobian sparsity, substitution does
        not: an output that does not depend on an input, passed that input anyway, would
        make an output -> input -> output cycle of expressions in a circuit that feeds the
        output back to the input (a pressure output setting a flow input)."""
        fmu = self.fmu
        u_pattern = dependency_pattern(fmu, fmu.outputs, fmu.inputs)[1]
        rows = u_pattern.size1()
        depends: dict[int, set[int]] = {i: set() for i in range(rows)}
        for i, j in zip(*u_pattern.get_triplet()):
            depends[i].add(j)
        groups: dict[frozenset[int], list[int]] = {}
        for i in range(rows):
            groups.setdefault(frozenset(depends[i]), []).append(i)
        starts = [0.0 if v.start is None else v.start for v in fmu.inputs]
        out: list[ca.SX] = [ca.SX(0)] * rows
        for used, members in groups.items():
            u = [inputs[j] if j in used else ca.SX(starts[j]) for j in range(len(inputs))]
            call = self.function(time, x, ca.vertcat(*u) if u else ca.SX(0, 1), p)
            for i in members:
                out[i] = call[i]
        return out

    def port(self, name: str) -> Any:
        """The port `name` (an FMI input or output name or an alias of one, or a hydraulic
        port)."""
        if name in self._ports:
            return self._ports[name]
        alias = self.fmu.aliases.get(name)
        if alias is not None and alias.alias_of in self._ports:
            return self._ports[alias.alias_of]
        raise KeyError(f"{self.label()} has no port {name!r}; its ports are "
                       f"{sorted(self._ports)}")

    def close(self) -> None:
        """Free the FMU instance and remove its temporary folder. The component and any
        model compiled from it cannot be evaluated afterwards."""
        me = getattr(self.function, "me", None)
        if me is not None:
            me.free()
        self.fmu.close()


def _by_own_name(fmu: UnpackedFMU, parameters: Mapping[str, float]) -> dict[str, float]:
    """The parameter values keyed by each parameter's own FMI name (an alias name stands for
    its parameter); one parameter given under two names is an error."""
    out: dict[str, float] = {}
    given: dict[str, str] = {}
    for key, value in parameters.items():
        alias = fmu.aliases.get(key)
        own = alias.alias_of if alias is not None and alias.causality == "parameter" else key
        if own in out:
            raise fmu.error(f"the parameter {own!r} is given twice, as {given[own]!r} and "
                            f"{key!r} (= {value!r}): they are one variable")
        out[own], given[own] = value, key
    return out


class _FMUEvents(EventSource):
    """State, time and step events of an imported model-exchange FMU, driven by the kernel's
    event loop through the FMI event iteration."""

    def __init__(self, component: FMUComponent) -> None:
        fmu = component.fmu
        bound_inputs, _ = component._bound
        path = component.path
        self.me: ModelExchange = component.function.me
        self.fmu = fmu
        self.state_names = [f"{path}.{s.name}" for s in fmu.states]
        self.input_names = [f"{path}.{bound_inputs[v.name]}.q" if v.name in bound_inputs
                            else f"{path}.{v.name}" for v in fmu.inputs]
        self.parameter_names = [f"{path}.{v.name}" for v in fmu.parameters]
        self.n_indicators = fmu.n_event_indicators
        self.needs_completed_step = fmu.needs_completed_integrator_step()
        self._z = (ctypes.c_double * max(self.n_indicators, 1))()
        self._x = (ctypes.c_double * max(len(fmu.states), 1))()

    @property
    def active(self) -> bool:
        return self.me.events_driven

    @active.setter
    def active(self, value: bool) -> None:
        self.me.events_driven = value
        if self.me.compiled is not None:
            self.me.compiled.set_driven(value)

    def _serve(self, p: np.ndarray, u: np.ndarray) -> Any:
        """The compiled route, bound to an instance with parameters `p` and the discrete
        inputs of `u` (re-initialized or set through the Python route first), or None."""
        me = self.me
        compiled = me.compiled
        if compiled is None:
            return None
        if me.p is None or not np.array_equal(p, me.p):
            me._initialize(p)
        discrete = me.discrete_input_indices
        if len(discrete) and u.size:
            values = u[discrete]
            if not np.all(values == values[:, :1]):
                return None  # the discrete inputs change between the points
            if me.discrete_inputs_set is None or not np.array_equal(values[:, 0],
                                                                    me.discrete_inputs_set):
                return None
        return compiled

    def _call(self, doing: str, t: float, action: Callable[[], Any]) -> Any:
        try:
            return action()
        except FMUImportError:
            raise
        except Exception as error:
            self.me._key = None
            raise call_error(self.fmu, f"{doing} at t = {t:.17g} s", error, self.me.log) \
                from None

    def start(self, t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray) -> np.ndarray:
        self.me._initialize(p, u)  # a fresh instance: discrete states at their start
        self.next_time = self.me.next_event_time
        return x

    def indicators(self, t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray) -> np.ndarray:
        if not self.n_indicators:
            return np.zeros(0)

        def read() -> np.ndarray:
            self.me._prepare(t, x, u, p)
            self.me.instance.getEventIndicators(self._z, self.n_indicators)
            return np.array(list(self._z)[: self.n_indicators])

        return self._call("getting the event indicators", t, read)

    def indicators_at(self, t: np.ndarray, x: np.ndarray, u: np.ndarray, p: np.ndarray
                      ) -> np.ndarray:
        """The indicators at many points in one call of the compiled route, where it
        serves them."""
        compiled = self._serve(p, u) if self.n_indicators else None
        if compiled is not None:
            u = u if u.size else np.zeros((0, t.size))
            values = compiled.indicators(t, x, u, p)
            if values is not None:
                return values
        return super().indicators_at(t, x, u, p)

    def event(self, t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray
              ) -> tuple[np.ndarray, bool]:
        me = self.me

        def iterate() -> tuple[np.ndarray, bool]:
            me._prepare(t, x, u, p)
            me.instance.enterEventMode()
            terminate, self.next_time = event_iteration(me.instance, me.fmi3)
            me.instance.enterContinuousTimeMode()
            me._key = None  # discrete states changed: cached evaluations are stale
            n = len(x)
            if n:
                me.instance.getContinuousStates(self._x, n)
            return np.array(list(self._x)[:n], dtype=float), terminate

        return self._call("the event iteration", t, iterate)

    def completed_step(self, t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray) -> bool:
        if not self.needs_completed_step:
            return False

        def completed() -> bool:
            self.me._prepare(t, x, u, p)
            enter, _ = self.me.instance.completedIntegratorStep()
            return bool(enter)

        return self._call("completedIntegratorStep", t, completed)

    def completed_steps(self, t: np.ndarray, x: np.ndarray, u: np.ndarray, p: np.ndarray
                        ) -> int | None:
        """completedIntegratorStep at the points in time order through the compiled route
        (one call), where it serves them."""
        if not self.needs_completed_step:
            return None
        compiled = self._serve(p, u)
        if compiled is not None:
            u = u if u.size else np.zeros((0, t.size))
            status, hit = compiled.completed_steps(t, x, u, p)
            if status == 0:
                return hit
            if status == 2:
                self.me._key = None
                raise call_error(self.fmu, f"completedIntegratorStep at t = {t[hit]:.17g} s",
                                 RuntimeError("the FMU returned an error"), self.me.log)
        return super().completed_steps(t, x, u, p)
