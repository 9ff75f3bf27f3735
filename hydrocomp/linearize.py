"""Exact linearization of a compiled model about an operating point (CasADi Jacobians)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .component import Component
from .model import Model
from .simulate import consistent_algebraics
from .steady_state import SteadyState
from .validation import check_linearize_arguments


@dataclass
class LinearModel:
    """``dx/dt = A dx + B du``, ``dy = C dx + D du`` about an operating point.

    Attributes:
        A, B, C, D: numpy arrays.
        state_names, input_names, output_names: what rows and columns stand for.
        x, u, z: the operating point (states, inputs, algebraic variables).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: list[str]
    input_names: list[str]
    output_names: list[str]
    x: np.ndarray
    u: np.ndarray
    z: np.ndarray

    def to_statespace(self):
        """A python-control `StateSpace` (needs the `robust` extra). Signal names have '.'
        replaced by '_', which python-control reserves."""
        try:
            import control
        except ImportError as exc:  # pragma: no cover - exercised without the extra
            raise ImportError(
                "LinearModel.to_statespace needs python-control: pip install "
                "'hydrocomp[robust]'") from exc
        def names(items: list[str]) -> list[str]:
            # python-control reserves '.' for subsystem paths.
            return [n.replace(".", "_") for n in items]

        return control.ss(self.A, self.B, self.C, self.D, states=names(self.state_names),
                          inputs=names(self.input_names), outputs=names(self.output_names))


def linearize(system: Model | Component, operating_point: Mapping[str, float] | None = None,
              inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None, *,
              parameters: Mapping[str, float] | None = None, t: float = 0.0) -> LinearModel:
    """Linearize about an operating point, with the algebraic variables eliminated.

    Args:
        operating_point: values of states and inputs by name (others keep their start
            values), or a `SteadyState` (whose parameters apply unless `parameters` is
            given); algebraic variables are solved consistently.
        inputs: the inputs whose columns form B and D (default: all model inputs).
        outputs: any observable variables (default: the model outputs).
        parameters: parameter overrides.
        t: time of the operating point [s] (for time-dependent models).
    """
    model = system if isinstance(system, Model) else system.compile()
    z_guess = model.z0.copy()
    if isinstance(operating_point, SteadyState):
        parameters = operating_point.parameters if parameters is None else parameters
        z_guess = operating_point.z if operating_point.algebraic else z_guess
        operating_point = operating_point.operating_point
    op = check_linearize_arguments(model, operating_point, parameters, t)
    x = model.x0.copy()
    u = model.u0.copy()
    for key, value in op.items():
        if key in model.state_names:
            x[model.state_names.index(key)] = value
        elif key in model.input_names:
            u[model.input_names.index(key)] = value
        else:
            raise KeyError(f"operating point: {key!r} is neither a state nor an input of "
                           f"{model.name!r}")
    inputs = list(inputs) if inputs is not None else list(model.input_names)
    outputs = list(outputs) if outputs is not None else list(model.output_names)
    for name in inputs:
        if name not in model.input_names:
            raise KeyError(f"{name!r} is not an input of {model.name!r}: {model.input_names}")
    p = model.parameter_vector(parameters)
    table0 = np.array([tb(t) for tb in model.tables])
    z = consistent_algebraics(model, x, u, table0, p, t, z_guess)

    u_sel = ca.vertcat(*[model.u[model.input_names.index(n)] for n in inputs]) if inputs \
        else ca.SX(0, 1)
    y = ca.vertcat(*[model.expression(n) for n in outputs]) if outputs else ca.SX(0, 1)
    f, g = model.ode, model.alg
    jac = ca.Function("linearize", [model.t, model.x, model.z, model.u, model.table_u, model.p],
                      [ca.jacobian(f, model.x), ca.jacobian(f, model.z), ca.jacobian(f, u_sel),
                       ca.jacobian(g, model.x), ca.jacobian(g, model.z), ca.jacobian(g, u_sel),
                       ca.jacobian(y, model.x), ca.jacobian(y, model.z), ca.jacobian(y, u_sel)])
    fx, fz, fu, gx, gz, gu, hx, hz, hu = (np.array(m) for m in jac(t, x, z, u, table0, p))
    if model.nz:
        # z' = -gz^-1 (gx dx + gu du) eliminates the algebraic variables.
        sol_x = -np.linalg.solve(gz, gx)
        sol_u = -np.linalg.solve(gz, gu)
        A, B = fx + fz @ sol_x, fu + fz @ sol_u
        C, D = hx + hz @ sol_x, hu + hz @ sol_u
    else:
        A, B, C, D = fx, fu, hx, hu
    return LinearModel(A.reshape(model.nx, model.nx), B.reshape(model.nx, len(inputs)),
                       C.reshape(len(outputs), model.nx), D.reshape(len(outputs), len(inputs)),
                       list(model.state_names), inputs, outputs, x, u, z)
