"""``hydrocomp cross-check``: the swing plant against its FMU passes with the default
tolerances and fails (exit status 1) when a parameter baked into the FMU is off by 5 %."""

from __future__ import annotations

import json
import math

import pytest

from hydrocomp import cli
from hydrocomp.component import TimeTable
from hydrocomp.fmu import crosscheck
from hydrocomp.fmu.crosscheck import cross_check
from hydrocomp.library.excavator import SwingParameters, swing_plant

FACTORY = "hydrocomp.library.excavator:swing_plant"
ARGS = ["--t-end", "2", "--input", "pump.swash_fraction=0.8", "--input",
        "load.torque_input=500", "--initial", "hose.p=1e7"]


def run_cli(argv: list[str]) -> int:
    """Through ``hydrocomp cross-check`` once it is registered, else the module's parser."""
    if "cross-check" in cli.COMMANDS:
        return cli.main(["cross-check", *argv])
    return crosscheck.main(argv)


@pytest.fixture(scope="module")
def swing():
    return swing_plant().compile()


@pytest.fixture(scope="module")
def fmus(swing, export_cache):
    inertia = SwingParameters().inertia
    return {"good": export_cache(swing, "swing", "2.0", "both"),
            "perturbed": export_cache(swing, "swing_perturbed", "2.0", "both",
                                      start_values={"inertia.J": 1.05 * inertia})}


@pytest.mark.parametrize("interface", ["me", "cs"])
def test_cli_passes_on_the_exported_plant(fmus, tmp_path, capsys, interface):
    out = tmp_path / interface
    status = run_cli([FACTORY, str(fmus["good"]), *ARGS, "--interface", interface,
                      "--out", str(out)])
    printed = capsys.readouterr().out
    assert status == 0, printed
    assert "passed" in printed
    report = json.loads((out / "cross_check.json").read_text())
    assert report["passed"] is True and report["interface"] == interface
    assert report["rtol"] == 1e-3
    assert {"hose.p", "inertia.w", "motor_speed.w"} <= set(report["signals"])
    worst = max(s["max_relative"] for s in report["signals"].values())
    assert worst < 1e-4, report["signals"]
    assert (out / "cross_check.png").stat().st_size > 10_000


@pytest.mark.parametrize("interface", ["me", "cs"])
def test_cli_fails_when_an_fmu_parameter_is_off_by_five_percent(fmus, tmp_path, capsys,
                                                                 interface):
    out = tmp_path / interface
    status = run_cli([FACTORY, str(fmus["perturbed"]), *ARGS, "--interface", interface,
                      "--out", str(out)])
    printed = capsys.readouterr().out
    assert status == 1, printed
    assert "FAILED" in printed and "FAIL inertia.w" in printed.replace("  ", " ")
    report = json.loads((out / "cross_check.json").read_text())
    assert report["passed"] is False
    assert report["signals"]["inertia.w"]["max_relative"] > 0.03
    assert report["worst"] in ("motor.shaft_power", "inertia.w", "motor_speed.w")


def test_cli_errors_give_status_two(fmus, tmp_path, capsys):
    assert run_cli([FACTORY, str(tmp_path / "missing.fmu"), *ARGS]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert run_cli(["hydrocomp.library.excavator:no_such_factory", str(fmus["good"])]) == 2
    assert "has no attribute" in capsys.readouterr().err
    assert run_cli([FACTORY, str(fmus["good"]), "--input", "pump.swash=0.8"]) == 2
    assert "has no real input 'pump.swash'" in capsys.readouterr().err


def test_time_varying_inputs_and_tolerances(swing, fmus):
    """A held table (steps at 0.5 s and 1 s) reaches both simulations alike; the perturbed
    inertia barely moves the hose pressure, so checking that signal alone passes."""
    swash = TimeTable([0.0, 0.5, 1.0], [0.8, 0.4, 0.9], "hold")
    report = cross_check(swing, fmus["good"], {"pump.swash_fraction": swash,
                                               "load.torque_input": 300.0}, 1.5,
                         initial={"hose.p": 1e7})
    assert report.passed, report.summary()
    assert report.signals["hose.p"].max_relative < 1e-4
    loose = cross_check(swing, fmus["perturbed"], {"pump.swash_fraction": 0.8}, 1.0,
                        names=["hose.p"], rtol=1e-3)
    assert loose.passed and list(loose.signals) == ["hose.p"]
    assert math.isfinite(loose.signals["hose.p"].max_abs)


def test_co_simulation_outputs_fed_through_are_not_compared_at_input_steps(swing, fmus):
    """A held load-torque step at t = 1 s: co-simulation records the outputs at t = 1 with
    the torque before the step (the step that ended there), the model with the torque after
    it. An output the torque feeds through differs by the jump at that instant only, which
    is no deviation of the FMU; everything else is compared as before."""
    torque = TimeTable([0.0, 1.0, 2.0], [0.0, 800.0, 800.0], interpolation="hold")
    fed = [n for n in swing.output_names if "load" in n or "torque" in n]
    assert fed, swing.output_names
    report = cross_check(swing, fmus["good"], {"pump.swash_fraction": 0.8,
                                               "load.torque_input": torque},
                         t_end=2.0, dt=0.01, interface="cs", initial={"hose.p": 1e7})
    assert report.passed, report.summary()
    assert max(s.max_relative for s in report.signals.values()) < 1e-3
