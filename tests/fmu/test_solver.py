"""The co-simulation integrators of the FMU wrapper (`templates/hc_solver.c`), compiled alone
and called through ctypes on linear systems dx/dt = A x, whose exact solution is
x(t) = expm(A t) x(0).

One RODAS3 step of size h maps x to R(hA) x, with R the scheme's stability function. RODAS3
(hc_solver.h: Sandu et al. 1997) has the single diagonal coefficient gamma = 1/2, so
R(z) = P(z) / (1 - z/2)^4; it is stiffly accurate, so R(z) -> 0 as z -> infinity and P has
degree 3; it has order 3, so R(z) = exp(z) + O(z^4), which fixes P as the Taylor polynomial
of degree 3 of (1 - z/2)^4 exp(z):

    R(z) = (1 - z + z^3/6) / (1 - z/2)^4.
"""

from __future__ import annotations

import ctypes
import os
import shlex
import subprocess
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

import hydrocomp.fmu.templates

TEMPLATES = Path(hydrocomp.fmu.templates.__file__).parent
ROSENBROCK, DOPRI5 = 1, 2  # HC_SCHEME_* of hc_solver.h

RHS = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double,
                       ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_double))
JACOBIAN = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double,
                            ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_double),
                            ctypes.POINTER(ctypes.c_double))


class HcSolver(ctypes.Structure):
    """The struct of hc_solver.h, field by field."""

    _fields_ = [("n", ctypes.c_int), ("scheme", ctypes.c_int), ("rhs", RHS),
                ("jacobian", JACOBIAN), ("context", ctypes.c_void_p),
                ("nominal", ctypes.POINTER(ctypes.c_double)), ("rtol", ctypes.c_double),
                ("max_step", ctypes.c_double), ("step", ctypes.c_double),
                ("max_steps", ctypes.c_long), ("work", ctypes.POINTER(ctypes.c_double)),
                ("pivots", ctypes.POINTER(ctypes.c_int)), ("n_steps", ctypes.c_long),
                ("n_rejected", ctypes.c_long), ("n_rhs", ctypes.c_long),
                ("n_jacobian", ctypes.c_long), ("message", ctypes.c_char * 256)]


@pytest.fixture(scope="module")
def library(tmp_path_factory) -> ctypes.CDLL:
    binary = tmp_path_factory.mktemp("hc_solver") / "hc_solver.so"
    compiler = shlex.split(os.environ.get("CC", "cc"))
    subprocess.run([*compiler, "-O2", "-fPIC", "-shared", "-std=c99", "-Wall", "-Wextra",
                    "-Werror", str(TEMPLATES / "hc_solver.c"), "-o", str(binary), "-lm"],
                   check=True, capture_output=True)
    lib = ctypes.CDLL(str(binary))
    lib.hc_solver_work_size.restype = ctypes.c_size_t
    lib.hc_solver_work_size.argtypes = [ctypes.c_int, ctypes.c_int]
    lib.hc_solver_integrate.restype = ctypes.c_int
    lib.hc_solver_integrate.argtypes = [ctypes.POINTER(HcSolver), ctypes.c_double,
                                        ctypes.c_double, ctypes.POINTER(ctypes.c_double)]
    return lib


def integrate(lib: ctypes.CDLL, A: np.ndarray, x0: np.ndarray, t1: float, *, scheme: int,
              rtol: float, step: float) -> tuple[np.ndarray, HcSolver]:
    """x(t1) of dx/dt = A x from x(0) = x0, and the solver with its statistics."""
    n = len(x0)
    A = np.asarray(A, dtype=float)

    def rhs(_context, _t, x, dx):
        value = A @ np.ctypeslib.as_array(x, (n,))
        for i in range(n):
            dx[i] = value[i]
        return 0

    def jacobian(_context, _t, _x, dfdx, dfdt):
        for j in range(n):  # column-major
            for i in range(n):
                dfdx[i + j * n] = A[i, j]
            dfdt[j] = 0.0
        return 0

    callbacks = RHS(rhs), JACOBIAN(jacobian)
    nominal = (ctypes.c_double * n)(*([1.0] * n))
    size = lib.hc_solver_work_size(n, scheme)
    work = (ctypes.c_double * (size + 1))(*([0.0] * size), np.nan)
    pivots = (ctypes.c_int * n)()
    solver = HcSolver(n=n, scheme=scheme, rhs=callbacks[0], jacobian=callbacks[1],
                      nominal=nominal, rtol=rtol, max_step=0.0, step=step, max_steps=100_000,
                      work=work, pivots=pivots)
    # A NaN just past the state vector and past the work array: a loop that runs one entry
    # too far reads it, and the NaN then shows in the result, where the stray read alone
    # would go unseen.
    x = (ctypes.c_double * (n + 1))(*x0, np.nan)
    status = lib.hc_solver_integrate(ctypes.byref(solver), 0.0, t1, x)
    assert status == 0, solver.message.decode()
    return np.array(x[:n]), solver


def rodas3_step(A: np.ndarray, x0: np.ndarray, h: float) -> np.ndarray:
    """R(hA) x0 with R(z) = (1 - z + z^3/6) / (1 - z/2)^4 (the module docstring)."""
    z = h * np.asarray(A, dtype=float)
    eye = np.eye(len(x0))
    numerator = eye - z + np.linalg.matrix_power(z, 3) / 6.0
    denominator = np.linalg.matrix_power(eye - z / 2.0, 4)
    return np.linalg.solve(denominator, numerator @ x0)


# W = I/(h gamma) - A = 2 I - A at h = 1: its first diagonal entry is 0, so the
# factorisation must exchange rows (partial pivoting) before it can eliminate.
NEEDS_PIVOTING = np.array([[2.0, 1.0], [1.0, 0.0]])
X0 = np.array([1.0, 0.5])


def test_one_rodas3_step_is_the_stability_function_where_the_matrix_needs_pivoting(library):
    # A tolerance this loose accepts the first trial step, so the result is one step of h = 1.
    x, solver = integrate(library, NEEDS_PIVOTING, X0, 1.0, scheme=ROSENBROCK, rtol=1e6,
                          step=1.0)
    assert (solver.n_steps, solver.n_rejected) == (1, 0)
    np.testing.assert_allclose(x, rodas3_step(NEEDS_PIVOTING, X0, 1.0), rtol=1e-13)


def test_one_rodas3_step_on_a_stiff_system(library):
    # Eigenvalues -1 and -1e4: the step (h = 0.5) is 5000 times the fast time constant, the
    # fast mode is damped by R(-5000) (about 1e-11) and the slow one follows R(-0.5).
    A = np.array([[-1.0, 0.0], [1e4, -1e4]])
    x, solver = integrate(library, A, X0, 0.5, scheme=ROSENBROCK, rtol=1e6, step=0.5)
    assert (solver.n_steps, solver.n_rejected) == (1, 0)
    np.testing.assert_allclose(x, rodas3_step(A, X0, 0.5), rtol=1e-12)


@pytest.mark.parametrize("scheme", [ROSENBROCK, DOPRI5])
def test_integration_matches_the_matrix_exponential(library, scheme):
    # With error control at rtol = 1e-9, from a first trial step that needs pivoting.
    x, solver = integrate(library, NEEDS_PIVOTING, X0, 1.0, scheme=scheme, rtol=1e-9,
                          step=1.0)
    exact = expm(NEEDS_PIVOTING) @ X0
    np.testing.assert_allclose(x, exact, rtol=1e-7)
    assert solver.n_steps > 1
