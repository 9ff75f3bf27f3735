"""FMU export of a hand-built model: model description, validation, accuracy, sources.

Error measure throughout: for each trajectory, max_t |fmu(t) - reference(t)| / max_t
|reference(t)|, against CVODES at rtol 1e-12 (see `conftest.reference_solution`).
"""

from __future__ import annotations

import inspect
import shlex
import shutil
import zipfile
from pathlib import Path
from signal import SIGKILL

import casadi as ca
import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from hydrocomp.fmu import FmuExportError, compile_binary, export_fmu, write_sources
from hydrocomp.fmu import export as export_module
from hydrocomp.fmu.model_description import derivative_name

from .conftest import OscillatorModel, reference_solution, worst_relative_error

STOP = 5.0
INTERVAL = 0.01
GRID = np.linspace(0.0, STOP, round(STOP / INTERVAL) + 1)
COMPARED = ["mass.position", "mass.velocity", "sensor.position", "sensor.energy"]


def ramp(t):
    """The force of the model-exchange runs: a ramp (FMPy holds it between output points)."""
    return [0.2 * t]


def step(t):
    """The force of the co-simulation runs: a step at t = 1 s, on a communication point."""
    return [0.0 if t < 1.0 - 1e-12 else 1.0]


RAMP_INPUT = np.array([(0.0, 0.0), (STOP, 0.2 * STOP)],
                      dtype=[("time", float), ("force", float)])
STEP_INPUT = np.array([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (STOP, 1.0)],
                      dtype=[("time", float), ("force", float)])


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
@pytest.mark.parametrize("kind", ["me", "cs"])
def test_exported_fmu_validates(oscillator, export_cache, fmi_version, kind):
    path = export_cache(oscillator, "osc", fmi_version, kind)
    assert validate_fmu(str(path)) == []
    platform = "linux64" if fmi_version == "2.0" else "x86_64-linux"
    names = zipfile.ZipFile(path).namelist()
    assert f"binaries/{platform}/oscillator.so" in names
    assert "sources/hc_fmu.c" in names and "sources/oscillator_model.c" in names
    assert ("sources/buildDescription.xml" in names) == (fmi_version == "3.0")


def test_model_description_lists_variables_with_units_and_structure(oscillator, export_cache):
    md = fmpy.read_model_description(str(export_cache(oscillator, "osc", "2.0", "cs")))
    by_name = {v.name: v for v in md.modelVariables}
    stiffness = by_name["spring.stiffness"]
    assert (stiffness.causality, stiffness.variability, stiffness.initial) == \
        ("parameter", "tunable", "exact")
    assert stiffness.unit == "N/m" and stiffness.description == "spring stiffness"
    assert float(stiffness.start) == 4.0 and float(stiffness.max) == 1e3
    assert by_name["force"].causality == "input" and by_name["force"].unit == "N"
    assert by_name["der(mass.velocity)"].derivative is by_name["mass.velocity"]
    assert by_name["der(mass.velocity)"].unit == "m/s2"
    assert by_name["cosim.tolerance"].variability == "tunable"
    assert md.variableNamingConvention == "structured"
    assert {u.name for u in md.unitDefinitions} >= {"m", "m/s", "N", "N/m", "J", "s"}

    def deps(unknowns):
        return {u.variable.name: sorted(d.name for d in u.dependencies) for u in unknowns}

    derivatives = deps(md.derivatives)
    assert derivatives["der(mass.position)"] == ["mass.velocity"]
    assert derivatives["der(mass.velocity)"] == ["force", "mass.position", "mass.velocity",
                                                 "time"]
    outputs = deps(md.outputs)
    assert outputs["sensor.position"] == ["force", "mass.position"]
    assert outputs["sensor.energy"] == ["mass.position", "mass.velocity"]
    initial = deps(md.initialUnknowns)
    assert initial["sensor.energy"] == ["mass.position", "mass.velocity", "spring.stiffness"]
    assert initial["der(mass.velocity)"] == ["damper.damping", "force", "mass.position",
                                             "mass.velocity", "spring.stiffness", "time"]


def test_derivative_names_count_the_order():
    # The structured naming convention (FMI 2.0 section 2.2.9, the same grammar in FMI 3.0;
    # `derivative_name`'s docstring): "der(name,N)" is the N-th time derivative of name and
    # "der(name)" the first, so the derivative of a state named der(x) is der(x,2).
    assert derivative_name("mass.position") == "der(mass.position)"
    assert derivative_name("der(mass.position)") == "der(mass.position,2)"
    assert derivative_name("der(mass.position,2)") == "der(mass.position,3)"


def test_model_identifier_is_a_c_identifier(tmp_path):
    # FMI 2.0 and 3.0: the modelIdentifier names the binary and prefixes the C functions, so
    # it must be a valid C identifier. A model's name is turned into one: every character
    # other than an ASCII letter, digit or underscore becomes "_", and a leading digit gets
    # a prefix.
    path = export_fmu(OscillatorModel("2-mass drive v1.0"), tmp_path / "named.fmu", "2.0", "cs")
    assert validate_fmu(str(path)) == []
    md = fmpy.read_model_description(str(path))
    assert md.coSimulation.modelIdentifier == "m_2_mass_drive_v1_0"
    result = fmpy.simulate_fmu(str(path), stop_time=0.1, output=["mass.position"])
    assert result["time"][-1] == pytest.approx(0.1)


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_model_exchange_matches_reference(oscillator, export_cache, fmi_version):
    """With a constant force the error is CVODE's own (2e-8 measured); with the ramp it is
    3e-5, because FMPy sets inputs at output points only while CVODE has already stepped
    past them with the previous value."""
    path = export_cache(oscillator, "osc", fmi_version, "me")
    parameters = {"spring.stiffness": 6.0, "damper.damping": 0.8}
    for force, signal, bound in ((lambda t: [0.3], None, 1e-6), (ramp, RAMP_INPUT, 1e-4)):
        start = {**parameters, "force": 0.3} if signal is None else parameters
        result = fmpy.simulate_fmu(str(path), stop_time=STOP, solver="CVode",
                                   relative_tolerance=1e-10, output_interval=INTERVAL,
                                   start_values=start, input=signal, output=COMPARED)
        assert np.allclose(result["time"], GRID)
        reference = reference_solution(oscillator, GRID, force, np.array([6.0, 0.8]),
                                       oscillator.x0, outputs_use="current")
        errors = worst_relative_error(result, reference, COMPARED)
        assert max(errors.values()) < bound, errors


@pytest.mark.parametrize(("fmi_version", "scheme"),
                         [("2.0", "rosenbrock"), ("2.0", "dopri5"), ("3.0", "rosenbrock")])
def test_co_simulation_matches_reference(oscillator, export_cache, fmi_version, scheme):
    path = export_cache(oscillator, "osc", fmi_version, "cs", scheme=scheme)
    parameters = {"spring.stiffness": 6.0, "damper.damping": 0.8}
    result = fmpy.simulate_fmu(str(path), stop_time=STOP, output_interval=INTERVAL,
                               start_values=parameters, input=STEP_INPUT, output=COMPARED)
    assert np.allclose(result["time"], GRID)
    reference = reference_solution(oscillator, GRID, step, np.array([6.0, 0.8]),
                                   oscillator.x0, outputs_use="previous")
    errors = worst_relative_error(result, reference, COMPARED)
    assert max(errors.values()) < 1e-3, errors


def test_co_simulation_tolerance_sets_the_accuracy(oscillator, export_cache):
    """The tunable `cosim.tolerance` sets the accuracy: measured errors of 0.5 to 5 times the
    tolerance at communication steps of 0.1 s (whatever the experiment's tolerance says)."""
    path = export_cache(oscillator, "osc", "2.0", "cs")
    grid = np.linspace(0.0, STOP, 51)
    reference = reference_solution(oscillator, grid, step, oscillator.p0, oscillator.x0,
                                   outputs_use="previous")
    errors = []
    for tolerance in (1e-3, 1e-5, 1e-7):
        result = fmpy.simulate_fmu(str(path), stop_time=STOP, output_interval=0.1,
                                   relative_tolerance=1e-4,
                                   start_values={"cosim.tolerance": tolerance},
                                   input=STEP_INPUT, output=COMPARED)
        errors.append(max(worst_relative_error(result, reference, COMPARED).values()))
    assert errors[0] > errors[1] > errors[2], errors
    assert all(e < 10 * tol for e, tol in zip(errors, (1e-3, 1e-5, 1e-7), strict=True)), errors


@pytest.mark.slow
def test_source_fmu_rebuilds_with_fmpy_and_still_matches(oscillator, tmp_path):
    """A source-only FMU, built by FMPy's CMake project from the declared sources."""
    if shutil.which("cmake") is None:
        pytest.skip("cmake is needed to build an FMU from its sources with FMPy")
    build = pytest.importorskip("fmpy.build", reason="FMPy's CMake build (fmpy.build) needed")
    build_platform_binary = build.build_platform_binary

    for fmi_version in ("2.0", "3.0"):
        path = export_fmu(oscillator, tmp_path / f"src{fmi_version[0]}.fmu", fmi_version,
                          "me", compile=False)
        names = zipfile.ZipFile(path).namelist()
        assert not any(n.startswith("binaries/") for n in names)
        unzipped = Path(fmpy.extract(str(path), str(tmp_path / f"unzipped{fmi_version[0]}")))
        build_dir = tmp_path / f"build{fmi_version[0]}"
        build_dir.mkdir()
        build_platform_binary(unzipped, build_dir=build_dir)
        result = fmpy.simulate_fmu(str(unzipped), stop_time=STOP, solver="CVode",
                                   relative_tolerance=1e-10, output_interval=INTERVAL,
                                   input=RAMP_INPUT, output=COMPARED)
        reference = reference_solution(oscillator, GRID, ramp, oscillator.p0, oscillator.x0,
                                       outputs_use="current")
        errors = worst_relative_error(result, reference, COMPARED)
        assert max(errors.values()) < 1e-4, errors


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_sources_compile_without_warnings(oscillator, tmp_path, fmi_version):
    write_sources(oscillator, tmp_path, fmi_version, "both")
    result = compile_binary(tmp_path)
    assert result.output == ""
    assert all({"-O2", "-fPIC", "-Wall", "-Wextra"} <= set(c) for c in result.commands[:-1])
    assert "-shared" in result.commands[-1]
    assert result.binary.is_file()


def test_missing_compiler_is_named(oscillator, tmp_path, monkeypatch):
    monkeypatch.setenv("CC", "no-such-cc")
    with pytest.raises(FmuExportError, match="no-such-cc"):
        export_fmu(oscillator, tmp_path / "x.fmu")
    monkeypatch.delenv("CC")
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(FmuExportError, match="no C compiler found.*cc, gcc, clang"):
        export_fmu(oscillator, tmp_path / "x.fmu")


def test_compiler_output_is_a_warning_at_the_callers_line(oscillator, tmp_path):
    # A compiler that prints something (here a wrapper around cc) has export_fmu warn with
    # its output, attributed to the line that called export_fmu (stacklevel 2).
    compiler = shlex.join(["sh", "-c", 'echo "note: from the wrapper" >&2; exec cc "$@"',
                           "cc"])
    with pytest.warns(UserWarning, match="note: from the wrapper") as caught:
        line = inspect.currentframe().f_lineno + 1
        export_fmu(oscillator, tmp_path / "noisy.fmu", "2.0", "cs", compiler=compiler)
    assert {(w.filename, w.lineno) for w in caught} == {(__file__, line)}


def test_a_compiler_that_fails_to_start_stops_the_ones_already_running(tmp_path,
                                                                      monkeypatch):
    # The sources compile concurrently: when one compiler process cannot be started, those
    # already running are killed and waited for, and the error names the compiler.
    started = []

    def popen(command, **options):
        if started:
            raise OSError("no more processes")
        started.append(real_popen(["sleep", "30"], **options))
        return started[-1]

    real_popen = export_module.subprocess.Popen
    monkeypatch.setattr(export_module.subprocess, "Popen", popen)
    with pytest.raises(FmuExportError, match="could not be run: no more processes"):
        export_module._run_all([["cc", "a.c"], ["cc", "b.c"]])
    assert started[0].returncode == -SIGKILL


def test_algebraic_loop_is_refused(tmp_path):
    model = OscillatorModel("with_loop")
    model.z = ca.SX.sym("z")
    model.alg = model.z - model.x[0] ** 3 - model.z ** 3
    model.algebraic_names = ["loop.z"]
    with pytest.raises(FmuExportError, match="needs an ODE model.*loop.z"):
        export_fmu(model, tmp_path / "loop.fmu")


def test_clashing_names_and_bad_start_values_are_refused(tmp_path):
    model = OscillatorModel()
    model.output_names = ["mass.position", "sensor.energy"]
    with pytest.raises(FmuExportError, match="'mass.position' is used by a state and a output"):
        export_fmu(model, tmp_path / "clash.fmu")
    with pytest.raises(FmuExportError, match=r"spring.stiffness.*outside its range"):
        export_fmu(OscillatorModel(), tmp_path / "range.fmu",
                   start_values={"spring.stiffness": -1.0})
    with pytest.raises(FmuExportError, match="start_values name no state"):
        export_fmu(OscillatorModel(), tmp_path / "typo.fmu", start_values={"spring.k": 1.0})
    with pytest.raises(FmuExportError, match="kind must be one of"):
        export_fmu(OscillatorModel(), tmp_path / "kind.fmu", kind="sc")
