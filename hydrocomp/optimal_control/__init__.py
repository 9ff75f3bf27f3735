"""Optimal control of a compiled model (see `problem`)."""

from .problem import (
    COMPILE_FROM_INTERVALS,
    DEFAULT_HESSIAN,
    HESSIANS,
    PHASE_TOL,
    WARM_START,
    Bound,
    Constraint,
    Control,
    Final,
    Integral,
    Objective,
    OptimalControlError,
    OptimalControlProblem,
    OptimalControlResult,
    Path,
    PointConstraint,
    Signal,
    Violation,
    _positive_definite,
    control_nodes,
    optimal_control,
    replay,
)

__all__ = [
    "COMPILE_FROM_INTERVALS", "DEFAULT_HESSIAN", "HESSIANS", "PHASE_TOL", "WARM_START",
    "Bound", "Constraint", "Control", "Final", "Integral", "Objective", "OptimalControlError",
    "OptimalControlProblem", "OptimalControlResult", "Path", "PointConstraint", "Signal",
    "Violation", "_positive_definite", "control_nodes", "optimal_control", "replay",
]
