"""Errors raised by hydrocomp. Each names the component, variable or parameter involved."""

from __future__ import annotations

from typing import Any


class HydrocompError(Exception):
    """Base class of hydrocomp's errors."""


class ParameterError(HydrocompError, ValueError):
    """A parameter value is missing, not a number or outside its valid range."""


class ConnectError(HydrocompError, TypeError):
    """Ports that cannot be connected (different domains, several signal drivers, ...)."""


class StructuralError(HydrocompError):
    """The flattened equations cannot determine the unknowns.

    Attributes:
        unmatched_equations: origins of equations that no unknown is left to satisfy.
        unmatched_variables: names of unknowns that no equation determines.
    """

    def __init__(self, message: str, unmatched_equations: list[str] | None = None,
                 unmatched_variables: list[str] | None = None) -> None:
        super().__init__(message)
        self.unmatched_equations = unmatched_equations or []
        self.unmatched_variables = unmatched_variables or []


class InitializationError(HydrocompError):
    """No consistent initial values of the algebraic variables were found."""


class SimulationError(HydrocompError):
    """The integrator failed.

    Attributes:
        time: the last time reached [s].
        state: the state at that time, by name.
        result: the `SimulationResult` computed up to `time` (nothing is lost).
    """

    def __init__(self, message: str, time: float, state: dict[str, float],
                 result: Any = None) -> None:
        super().__init__(message)
        self.time = time
        self.state = state
        self.result = result


class UnitError(HydrocompError, ValueError):
    """A unit is unknown, or a value's unit does not fit the declared one."""


class ArgumentError(HydrocompError, ValueError, TypeError):
    """An argument of `simulate`, `linearize` or a command is not valid (named in the
    message with its value)."""
