"""Edge cases of the exported FMI wrapper: a NULL instance in DoStep, communication points
far from the FMU's time, non-finite directional derivatives, a degenerate largest internal
step, getting values before initialization, and inputs outside their declared range."""

from __future__ import annotations

import ctypes
import functools
import math
import subprocess
import sys
from pathlib import Path

import casadi as ca
import fmpy
import numpy as np
import pytest

from .conftest import Instance, VariableInfo


class SqrtModel:
    """der(level) = -sqrt(level) + inflow, inflow in [-10, 10]; output: the level.

    At level = 0 the derivative is finite (inflow) while d der(level) / d level = -inf."""

    def __init__(self) -> None:
        self.name = "tank"
        self.t = ca.SX.sym("t")
        self.x = ca.SX.sym("x", 1)
        self.z = ca.SX(0, 1)
        self.u = ca.SX.sym("u", 1)
        self.p = ca.SX(0, 1)
        self.ode = -ca.sqrt(self.x[0]) + self.u[0]
        self.alg = ca.SX(0, 1)
        self.y = self.x[0]
        self.state_names = ["tank.level"]
        self.algebraic_names: list[str] = []
        self.input_names = ["inflow"]
        self.output_names = ["level"]
        self.parameter_names: list[str] = []
        self.x0 = np.array([1.0])
        self.z0 = np.zeros(0)
        self.u0 = np.array([0.0])
        self.p0 = np.zeros(0)
        self._infos = {
            "tank.level": VariableInfo("tank.level", "state", "m", "level", 1.0, 1.0),
            "inflow": VariableInfo("inflow", "input", "m/s", "inflow", 0.0, 1.0, -10.0, 10.0),
            "level": VariableInfo("level", "output", "m", "level"),
        }

    def info(self, name: str) -> VariableInfo:
        return self._infos[name]

    def closed_form(self) -> tuple[ca.SX, ca.SX, ca.SX]:
        return self.ode, self.alg, self.y


NULL_STEP = r"""
import ctypes, sys
library = ctypes.CDLL(sys.argv[1])
step = getattr(library, sys.argv[2])
if sys.argv[2] == "fmi2DoStep":
    step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    print(step(None, 0.0, 0.1, 1))
else:
    step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_bool] + \
        [ctypes.c_void_p] * 4
    print(step(None, 0.0, 0.1, True, None, None, None, None))
"""


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_do_step_on_a_null_instance_is_an_error_not_a_crash(oscillator, export_cache,
                                                             fmi_version, tmp_path):
    path = export_cache(oscillator, "osc", fmi_version, "cs")
    unzipdir = Path(fmpy.extract(str(path), str(tmp_path / "fmu")))
    platform = "linux64" if fmi_version == "2.0" else "x86_64-linux"
    library = unzipdir / "binaries" / platform / "oscillator.so"
    function = "fmi2DoStep" if fmi_version == "2.0" else "fmi3DoStep"
    run = subprocess.run([sys.executable, "-c", NULL_STEP, str(library), function],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, f"{function}(NULL) crashed: {run.returncode} {run.stderr}"
    assert run.stdout.strip() == "3"  # fmi2Error / fmi3Error


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_communication_point_far_from_the_fmu_time_is_refused(oscillator, export_cache,
                                                              fmi_version):
    inst = Instance(export_cache(oscillator, "osc", fmi_version, "cs"), "cs")
    inst.initialize()
    inst.expect_error(inst.fmu.doStep, 5.0, 1e10, match="communication point 5")
    inst.initialize()
    # rounding of t = k h against the sum of the steps is accepted
    h, t = 0.1, 0.0
    for k in range(30):
        inst.fmu.doStep(k * h, h)
        t += h
    assert inst.get("time")[0] == pytest.approx(3.0, abs=1e-12)
    inst.free()


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_infinite_directional_derivative_is_an_error(export_cache, fmi_version):
    inst = Instance(export_cache(SqrtModel(), "sqrt", fmi_version, "me"), "me")
    inst.set(tank__level=0.0, inflow=1.0)
    inst.initialize()
    # der(level) = -sqrt(0) + 1 is finite ...
    dx = (ctypes.c_double * 1)()
    (inst.fmu.getContinuousStateDerivatives if inst.fmi3 else inst.fmu.getDerivatives)(dx, 1)
    assert dx[0] == 1.0
    # ... its derivative -1 / (2 sqrt(0)) is not
    inst.expect_error(inst.fmu.getDirectionalDerivative, [inst.vr["der(tank.level)"]],
                      [inst.vr["tank.level"]], [1.0], match="derivative of der(tank.level) is")
    inst.free()


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_tiny_largest_internal_step_fails_at_once(oscillator, export_cache, fmi_version):
    inst = Instance(export_cache(oscillator, "osc", fmi_version, "cs"), "cs")
    inst.set(cosim__max_step=1e-300)
    inst.initialize()
    inst.expect_error(inst.fmu.doStep, 0.0, 0.1, match="needs more than 1000000 internal steps")
    inst.free()


def test_fmi2_get_real_before_initialization_is_an_error(oscillator, export_cache):
    inst = Instance(export_cache(oscillator, "osc", "2.0", "cs"), "cs")
    inst.expect_error(inst.fmu.getReal, [inst.vr["mass.position"]],
                      match="fmi2GetReal must not be called in state Instantiated")
    inst.initialize()
    assert inst.get("mass.position") == [1.0]
    inst.free()


@pytest.mark.parametrize(("fmi_version", "kind"), [("2.0", "me"), ("2.0", "cs"),
                                                   ("3.0", "me"), ("3.0", "cs")])
def test_inputs_outside_their_declared_range_are_refused(export_cache, fmi_version, kind):
    inst = Instance(export_cache(SqrtModel(), "sqrt", fmi_version, kind), kind)
    inst.initialize()
    for bad, shown in ((10.5, "10.5"), (-11.0, "-11"), (math.inf, "inf"), (math.nan, "nan")):
        inst.expect_error(functools.partial(inst.set, inflow=bad), match=f"inflow = {shown}")
        inst.initialize()
    inst.set(inflow=10.0)
    assert inst.get("inflow") == [10.0]
    inst.free()
