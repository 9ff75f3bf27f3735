"""hydrocomp: acausal modelling, simulation, optimization and FMU export of hydrostatic
transmissions, on CasADi.

The kernel (this package's top level) knows no physics: components declare parameters,
ports, variables and equations; `System` composes them; `compile` flattens and analyses the
equations into a `Model`; `simulate`, `steady_state` and `linearize` use it. Physical
components live in `hydrocomp.components`, FMU export and import in `hydrocomp.fmu`.
"""

from .component import Component, Parameter, System, TimeTable, der, time
from .errors import (
    ConnectError,
    HydrocompError,
    InitializationError,
    ParameterError,
    SimulationError,
    StructuralError,
)
from .events import EventSource, simulate_with_events  # registers with simulate
from .flatten import flatten
from .linearize import LinearModel, linearize
from .model import Model, compile
from .ports import Flange, HydraulicPort, Port, RealInput, RealOutput, TranslationalFlange
from .schematic import diagram
from .simulate import IntegrationFallbackWarning, SimulationResult, integrate_intervals, simulate
from .steady_state import SteadyState, SteadyStateError, steady_state

__version__ = "0.1.0"

__all__ = [
    "Component", "ConnectError", "EventSource", "Flange", "HydraulicPort", "HydrocompError",
    "InitializationError", "IntegrationFallbackWarning", "LinearModel", "Model", "Parameter",
    "ParameterError", "Port", "RealInput", "RealOutput", "SimulationError",
    "SimulationResult", "SteadyState", "SteadyStateError", "StructuralError", "System",
    "TimeTable", "TranslationalFlange", "compile", "der", "diagram", "flatten", "linearize",
    "integrate_intervals", "simulate", "simulate_with_events", "steady_state", "time",
]
