"""The closed-circuit study: the thesis's swing driven by a diesel engine in the open, closed
and accumulator circuits (hydrocomp.library.closed_circuit_study).

Each expected number comes from an independent route: the energy account closes on
quadratures of the same DAE and is checked against trapezoids of the sampled powers; the fuel
against scipy's RegularGridInterpolator on the engine's own BSFC table integrated by the
trapezoid rule; the accumulator's stored energy against the polytropic gas law in closed
form; the fitted loss law against the thesis's efficiency formulas written out here.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

from hydrocomp import cli
from hydrocomp.library import closed_circuit_study as study
from hydrocomp.library.excavator import RPM, SwingParameters, _assemble, work_cycle

ROOT = Path(__file__).resolve().parents[2]
P = SwingParameters()
#: Thesis appendix coefficients (Cl, Ct, Cs, Cc, Ch), written out for the independent route.
THESIS_PUMP = (4.1990e-9, 1.6867e-6, 9.5492e-4, 2.2229e5, 22.4496)
THESIS_MOTOR = (4.4645e-9, -4.2887e-6, 0.2400, 1.5341e6, -1.0899e3)
#: 1 g/kWh in kg/J.
G_PER_KWH = 1e-3 / 3.6e6
P_ATM = 101325.0


@pytest.fixture(scope="module")
def study_run(tmp_path_factory):
    """The whole study once (four runs of the 160 s cycle, some 10 s), its files and
    trajectories."""
    out = tmp_path_factory.mktemp("closed_circuit")
    results: dict = {}
    report = study.run_all(out, figures=True, results=results)
    return report, results, out


def trapezoid(res, values):
    return float(np.sum(np.diff(res.t) * (values[1:] + values[:-1]) / 2))


def window(res, t0, t1):
    return (res.t >= t0) & (res.t <= t1)


# ----------------------------------------------------------------------- energy balance
@pytest.mark.parametrize("key", ["open_one_way", "closed_one_way", "accumulator_one_way",
                                 "closed_reversing", "directional_reversing"])
def test_energy_balance_of_each_circuit_closes(study_run, key):
    report, results, _ = study_run
    summary, res = report["cases"][key], results[key]
    assert summary["completed"]
    e_in = summary["E_in_J"]
    assert e_in > 1e6
    # The quadratures: E_in = load + losses + stored (compression, accumulator, kinetic).
    assert abs(summary["energy_balance_residual_J"]) < 1e-6 * e_in
    # The engine: brake energy = E_in + auxiliary work + the crankshaft's kinetic energy.
    assert abs(summary["engine_balance_residual_J"]) < 1e-6 * summary["E_engine_J"]
    # E_in against the trapezoid of the sampled shaft power (0.02 s output step): the
    # quadrature is exact, the trapezoid within its own error.
    shaft = res["pump.shaft_power"] + (res["charge.shaft_power"] if "closed" in key else 0)
    assert trapezoid(res, shaft) == pytest.approx(e_in, rel=2e-3)
    # The auxiliary load, 100 N m on the crankshaft, against its own integral.
    assert res.final("energy.auxiliary") == pytest.approx(
        study.AUXILIARY_TORQUE * trapezoid(res, res["engine.w"]), rel=1e-4)


def test_the_open_circuit_has_the_thesis_circuits_parts():
    """The open circuit is `excavator._assemble`'s (fixed motor) with the engine in place of
    the fixed-speed source: same parts, same parameter values."""
    thesis = _assemble("fixed", P, "thesis", work_cycle().load_torque)
    ours = study.open_circuit(P)
    theirs = {n: type(c) for n, c in thesis.children.items() if n != "prime_mover"}
    mine = {n: type(c) for n, c in ours.children.items()
            if n not in ("engine", "auxiliary", "controller", "desired")}
    assert mine == theirs
    for name in theirs:
        a, b = thesis.children[name], ours.children[name]
        for parameter in type(a).declared_parameters():
            assert a.parameter_value(parameter) == b.parameter_value(parameter), (name,
                                                                                  parameter)
    assert ours.engine.parameter_value("speed_setpoint") == pytest.approx(2000 * RPM)


# ----------------------------------------------------------------------- regeneration
def test_the_closed_circuit_returns_braking_energy_to_the_engine_shaft(study_run):
    report, results, _ = study_run
    res = results["closed_one_way"]
    # The first deceleration, 2000 -> 500 rpm over 38-42 s (the cycle's ramp).
    brake = window(res, 38.0, 42.0)
    shaft = res["pump.shaft_power"]
    assert shaft[brake].min() < -20e3
    # While braking the pump motors: dp < 0 (line A, its inlet, the high side), w > 0.
    motoring = brake & (shaft < -1e3)
    assert np.all(res["line_a.p"][motoring] > res["line_b.p"][motoring])
    # The energy returned over the ramp: the trapezoid of the negative shaft power, and the
    # quadrature 'recovered' over the same window.
    returned = trapezoid(res, np.where(brake, np.maximum(-shaft, 0.0), 0.0))
    k0, k1 = np.searchsorted(res.t, 38.0), np.searchsorted(res.t, 42.0)
    quadrature = res["energy.recovered"][k1] - res["energy.recovered"][k0]
    assert quadrature == pytest.approx(returned, rel=2e-2)
    # Less than the swing's kinetic energy given up over the ramp, J (w0^2 - w1^2) / 2.
    w = res["inertia.w"]
    kinetic = 0.5 * P.inertia * (w[k0] ** 2 - w[k1] ** 2)
    assert 0.2 * kinetic < returned < kinetic
    # The open circuit never returns energy (its pump's shaft power stays positive).
    assert results["open_one_way"]["pump.shaft_power"].min() > 0
    assert report["cases"]["closed_one_way"]["E_recovered_J"] == pytest.approx(
        res.final("energy.recovered"))


def test_the_motor_reverses_on_the_reversing_cycle(study_run):
    report, results, _ = study_run
    res = results["closed_reversing"]
    w = res["motor_speed.w"] / RPM
    at = {t: int(np.searchsorted(res.t, t)) for t in (35.0, 55.0, 75.0)}
    desired = study.reversing_cycle().speed
    assert w[at[35.0]] > 1800 and desired(35.0) > 0
    assert desired(55.0) < 0 and w[at[55.0]] == pytest.approx(desired(55.0) / RPM, abs=60)
    assert w[at[75.0]] < -1800
    # The reversal brakes through the pump too, harder than the one-way cycle's.
    assert res["pump.shaft_power"].min() < report["cases"]["closed_one_way"][
        "min_pump_shaft_power_W"]
    # Back near the start angle after each round: the desired angle returns to zero (the
    # integral of the desired speed), the swing within the drift of its speed error.
    forward = res["swing_angle.angle"][np.searchsorted(res.t, 41.0)]
    assert forward > 25.0
    assert abs(res["swing_angle.angle"][np.searchsorted(res.t, 80.0)]) < 0.05 * forward


def test_the_open_circuit_reverses_through_its_directional_valve_and_returns_nothing(
        study_run):
    report, results, _ = study_run
    res = results["directional_reversing"]
    w = res["motor_speed.w"] / RPM
    assert w[np.searchsorted(res.t, 35.0)] > 1800 and w[np.searchsorted(res.t, 75.0)] < -1800
    # Forward: P -> A (spool > 0, line A the high one); reverse: P -> B.
    for t, high, low in ((35.0, "line_a.p", "line_b.p"), (75.0, "line_b.p", "line_a.p")):
        k = int(np.searchsorted(res.t, t))
        assert res[high][k] > res[low][k] + 2e6
        assert np.sign(res["valve.spool"][k]) == np.sign(w[k])
    # The one-way pump never motors: braking is throttled in the valve and its reliefs.
    assert res["pump.shaft_power"].min() > 0
    case = report["cases"]["directional_reversing"]
    assert case["E_recovered_J"] == 0.0
    braking = window(res, 38.0, 42.0)
    assert res["valve.loss_power"][braking].max() > 20e3
    # Against the closed circuit on the same cycle: more at the pump, more fuel.
    closed = report["cases"]["closed_reversing"]
    assert case["E_in_J"] > closed["E_in_J"] and case["fuel_mass_kg"] > closed["fuel_mass_kg"]
    assert "directional_one_way" not in report["cases"]
    assert "directional_one_way" not in report["not_applicable"]


def test_the_reversing_cycle_returns_through_the_same_angle():
    one_way, cycle = work_cycle(), study.reversing_cycle()
    # The integral of the desired speed through the gear, exact on the piecewise-linear
    # table (WorkCycle.target_angle): zero at the end of each 80 s round.
    assert cycle.target_angle(np.array([80.0, 160.0])) == pytest.approx([0.0, 0.0], abs=1e-9)
    assert cycle.target_angle(40.0) == pytest.approx(one_way.target_angle(40.0), rel=0.02)
    t = np.linspace(0, 160, 1601)
    v = cycle.speed(t)
    assert np.all(v[(t > 44) & (t < 78)] < 0) and np.all(v[(t > 124)] < 0)
    assert np.all(v[(t < 38) | ((t > 84) & (t < 118))] > 0)
    # The load opposes the desired motion, with the magnitude of the one-way cycle's.
    away = np.abs(v) > 1.0
    assert np.all(np.sign(cycle.load_torque(t[away])) == np.sign(v[away]))
    assert np.allclose(np.abs(cycle.load_torque(t)), one_way.load_torque(t))


def test_the_open_circuits_cannot_run_the_reversing_cycle(study_run):
    report, _, _ = study_run
    for name in ("open", "accumulator"):
        assert "no directional valve" in report["not_applicable"][f"{name}_reversing"]
        with pytest.raises(ValueError, match=f"{name} circuit, reversing cycle"):
            study.run_case(name, "reversing")


def test_the_accumulator_stores_while_braking_and_returns_on_the_next_acceleration(
        study_run):
    report, results, _ = study_run
    res = results["accumulator_one_way"]
    stored = res["energy.accumulator_stored"]
    at = {t: int(np.searchsorted(res.t, t)) for t in (37.0, 44.0, 61.0, 70.0)}
    # Rising while the swing brakes (2000 -> 500 rpm, 38-42 s) ...
    assert stored[at[44.0]] - stored[at[37.0]] > 50e3
    assert res["valves.brake"][window(res, 38.5, 41.0)].max() > 0.9
    # ... held through the slow phase, falling on the next acceleration (62-66 s).
    assert stored[at[61.0]] == pytest.approx(stored[at[44.0]], rel=1e-3)
    assert stored[at[61.0]] - stored[at[70.0]] > 0.25 * stored[at[61.0]]
    assert report["cases"]["accumulator_one_way"]["E_recovered_J"] > 50e3
    # The energy stored between two instants of the braking, both above the precharge,
    # against the gas law in closed form: the work on the gas from P1, V1 to P2, V2 with
    # V = V0 (P0/P)^(1/n), (P2 V2 - P1 V1)/(n - 1), less the atmosphere's on the oil side,
    # p_atm (V1 - V2), plus the dead volume's compression V_dead (p2^2 - p1^2) / (2 K)
    # (GasAccumulator's defaults 0.01 L and 1560 MPa). (From the start the smooth switch
    # at the precharge adds some 70 J: the state starts at p = P0, where V_f is not 0.)
    acc = study.ACCUMULATOR
    P0, V0, n = acc["precharge_pressure"] + P_ATM, acc["gas_volume"], acc["polytropic_exponent"]
    k1, k2 = int(np.searchsorted(res.t, 40.0)), at[44.0]
    p1, p2 = res["accumulator.p"][k1], res["accumulator.p"][k2]
    assert p1 > P0 + 1e6
    V1, V2 = (V0 * (P0 / (p + P_ATM)) ** (1 / n) for p in (p1, p2))
    gas = ((p2 + P_ATM) * V2 - (p1 + P_ATM) * V1) / (n - 1) - P_ATM * (V1 - V2)
    dead = 1e-5 * (p2**2 - p1**2) / (2 * 1.56e9)
    assert stored[k2] - stored[k1] == pytest.approx(gas + dead, rel=1e-4)


# ----------------------------------------------------------------------- fuel
@pytest.mark.parametrize("key", ["open_one_way", "closed_one_way", "closed_reversing"])
def test_fuel_is_the_integral_of_bsfc_times_engine_power(study_run, key):
    _, results, _ = study_run
    res = results[key]
    engine = study.engine()
    table = RegularGridInterpolator((engine.bsfc_speed, engine.bsfc_torque),
                                    engine.bsfc_table)
    w, torque = res["engine.w"], res["engine.torque"]
    bsfc = table(np.column_stack([np.clip(w, engine.bsfc_speed[0], engine.bsfc_speed[-1]),
                                  np.clip(torque, engine.bsfc_torque[0],
                                          engine.bsfc_torque[-1])]))
    fuel = trapezoid(res, bsfc * G_PER_KWH * torque * w)
    assert res.final("engine.m_fuel") == pytest.approx(fuel, rel=2e-3)
    assert res.final("engine.fuel_energy") == pytest.approx(42.8e6 * fuel, rel=2e-3)


def test_recovered_energy_and_fuel_difference_against_the_thesis_circuit(study_run):
    report, _, out = study_run
    cases = report["cases"]
    thesis, closed = cases["open_one_way"], cases["closed_one_way"]
    assert thesis["E_recovered_J"] == 0.0
    assert closed["E_recovered_J"] > 100e3
    # The closed circuit needs less at the pump shaft and burns less fuel.
    assert closed["fuel_saved_vs_open_kg"] == pytest.approx(
        thesis["fuel_mass_kg"] - closed["fuel_mass_kg"])
    assert closed["fuel_saved_vs_open_kg"] > 0
    assert closed["E_in_saved_vs_open_J"] == pytest.approx(
        thesis["E_in_J"] - closed["E_in_J"])
    assert closed["E_in_saved_vs_open_J"] > 0
    # On the reversing cycle against the open circuit with its 4/3 valve.
    reverse, directional = cases["closed_reversing"], cases["directional_reversing"]
    assert reverse["fuel_saved_vs_open_kg"] == pytest.approx(
        directional["fuel_mass_kg"] - reverse["fuel_mass_kg"])
    assert reverse["fuel_saved_vs_open_kg"] > closed["fuel_saved_vs_open_kg"]
    assert directional["fuel_saved_vs_open_kg"] == 0.0
    # The accumulator gives back part of what it took.
    acc = cases["accumulator_one_way"]
    assert 0 < acc["E_recovered_J"] < acc["E_accumulator_charged_J"]
    # The CSV holds the same figures.
    with (out / "closed_circuit.csv").open() as f:
        rows = {(r["circuit"], r["cycle"]): r for r in csv.DictReader(f)}
    row = rows[("closed", "one_way")]
    assert float(row["fuel_saved_vs_open_kg"]) == pytest.approx(
        closed["fuel_saved_vs_open_kg"])
    assert float(row["E_recovered_J"]) == pytest.approx(closed["E_recovered_J"])
    assert "directional valve" in rows[("open", "reversing")]["E_in_saved_vs_open_J"]
    for name in ("closed_circuit.md", "summary.json", "closed_circuit_one_way.png",
                 "closed_circuit_reversing.png"):
        assert (out / name).stat().st_size > 100, name


# ----------------------------------------------------------------------- loss laws
def thesis_losses(coefficients, machine, P_, w, x, mu=0.018):
    """Leakage [m^3/s / D] and friction torque [N m / D] of the thesis's law (eqs 2.5-2.6,
    default swash exponents): eta_v = 1 - Cl P/(mu w x) - Ct sqrt(P/(mu w x)),
    eta_t = 1 - Cs - Cc mu w/(x P) - Ch sqrt(mu w/(x P))."""
    cl, ct, cs, cc, ch = coefficients
    leak_group, torque_group = P_ / (mu * w * x), mu * w / (x * P_)
    eta_v = 1 - cl * leak_group - ct * math.sqrt(leak_group)
    eta_t = 1 - cs - cc * torque_group - ch * math.sqrt(torque_group)
    if machine == "pump":
        return (1 - eta_v) * x * w, x * P_ * (1 / eta_t - 1), eta_v, eta_t
    return x * w * (1 / eta_v - 1), (1 - eta_t) * x * P_, eta_v, eta_t


@pytest.mark.parametrize("machine, coefficients", [("pump", THESIS_PUMP),
                                                   ("motor", THESIS_MOTOR)])
def test_the_four_quadrant_laws_are_fitted_to_the_thesis_laws(machine, coefficients):
    from hydrocomp.components.efficiency import THESIS_MOTOR_LAW, THESIS_PUMP_LAW

    law = THESIS_PUMP_LAW if machine == "pump" else THESIS_MOTOR_LAW
    fit = study.fitted_loss_law(law, machine)
    D, mu = P.motor_displacement, P.viscosity
    # Table 3's grid: ratios 0.25-1 of 2000 rpm, torques 10-400 N m at P = T / D.
    errors = []
    for ratio in (0.25, 0.5, 0.75, 1.0):
        for T in (10, 25, 50, 100, 150, 200, 250, 300, 350, 400):
            P_ = T / D
            w, x = ((ratio * 2000 * RPM, 1.0) if machine == "motor"
                    else (2000 * RPM, ratio))
            leak, fric, eta_v, eta_t = thesis_losses(coefficients, machine, P_, w, x)
            if eta_v < 0.5 or eta_t < 0.5:
                continue
            thesis = D * (leak * P_ + fric * w)
            errors.append(float(fit.law.loss_power(P_, w, mu, x, D)) / thesis - 1)
    assert len(errors) == fit.points
    assert max(abs(e) for e in errors) == pytest.approx(fit.max_loss_power_error, rel=1e-9)
    assert fit.max_loss_power_error < 0.5
    if machine == "pump":
        # The pump's volumetric law has the four-quadrant law's form: the fit is exact.
        assert fit.law.Cl == pytest.approx(THESIS_PUMP[0], rel=1e-6)
        assert fit.law.Ct == pytest.approx(THESIS_PUMP[1], rel=1e-6)


# ----------------------------------------------------------------------- CLI, README
def test_the_cli_writes_the_table_and_figures(tmp_path, capsys):
    assert "closed-circuit" in cli.COMMANDS
    assert cli.main(["closed-circuit", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr()
    assert "| closed | one-way |" in printed.out
    assert "closed-circuit: swing cases" in printed.err
    for name in ("closed_circuit.csv", "closed_circuit.md", "closed_circuit_one_way.png"):
        assert (tmp_path / name).is_file()
    # One progress line per case, nothing with --quiet.
    assert cli.main(["closed-circuit", "--out", str(tmp_path / "quiet"), "--quiet"]) == 0
    assert "closed-circuit: swing cases" not in capsys.readouterr().err


def readme_table() -> list[list[str]]:
    text = (ROOT / "README.md").read_text()
    section = text.split("## Beyond the thesis", 1)[1].split("\n## ", 1)[0]
    return [[c.strip() for c in line.strip().strip("|").split("|")]
            for line in section.splitlines() if line.startswith("| ") and "---" not in line]


def test_the_readme_table_is_the_studys(study_run):
    """The README's "Beyond the thesis" table regenerated: each number within 1 % (0.2 of
    the last digit shown for the small ones), the balance residual below 1e-6 of E_in, the
    not-applicable rows word for word."""
    report, _, _ = study_run
    ours = [[c.strip() for c in line.strip().strip("|").split("|")]
            for line in study.markdown_table(report).splitlines() if "---" not in line]
    theirs = readme_table()
    assert theirs[0] == ours[0]
    assert len(theirs) == len(ours)
    residual = ours[0].index("balance residual [J]")
    e_in = ours[0].index("E_in [kJ]")
    for mine, shown in zip(ours[1:], theirs[1:]):
        assert mine[:2] == shown[:2]
        if "not applicable" in mine[2]:
            assert mine == shown
            continue
        for k, (a, b) in enumerate(zip(mine[2:], shown[2:]), start=2):
            if k == residual:
                assert abs(float(b)) < 1e-6 * float(shown[e_in]) * 1e3
            else:
                assert float(b) == pytest.approx(float(a), rel=1e-2, abs=0.02), (mine[:2],
                                                                                 ours[0][k])
    # The paragraph below the table.
    text = " ".join((ROOT / "README.md").read_text().split())
    cases = report["cases"]
    thesis, closed, acc = (cases[k] for k in ("open_one_way", "closed_one_way",
                                              "accumulator_one_way"))
    assert "returns 173 kJ to the crankshaft and burns 21 g (2.9 %" in text
    assert closed["E_recovered_J"] / 1e3 == pytest.approx(173, abs=1)
    assert closed["fuel_saved_vs_open_kg"] * 1e3 == pytest.approx(21, abs=0.5)
    assert 100 * closed["fuel_saved_vs_open_kg"] / thesis["fuel_mass_kg"] == pytest.approx(
        2.9, abs=0.05)
    assert "on the reversing cycle it saves 51 g (6.7 %) against the directional valve" in text
    reverse, directional = cases["closed_reversing"], cases["directional_reversing"]
    assert reverse["fuel_saved_vs_open_kg"] * 1e3 == pytest.approx(51, abs=0.5)
    assert 100 * reverse["fuel_saved_vs_open_kg"] / directional["fuel_mass_kg"] == (
        pytest.approx(6.7, abs=0.05))
    assert "tracking five times closer" in text
    assert thesis["rms_error_rpm"] / closed["rms_error_rpm"] == pytest.approx(5, abs=0.5)
    assert "The accumulator returns 82 kJ but needs more at the pump" in text
    assert acc["E_recovered_J"] / 1e3 == pytest.approx(82, abs=1)
    assert acc["E_in_J"] > thesis["E_in_J"]


# ----------------------------------------------------------------------- FMU
@pytest.mark.parametrize("interface", ["me", "cs"])
def test_the_closed_circuit_fmu_matches_the_native_simulation(tmp_path_factory, interface):
    """FMI 2.0 ME and CS of the closed circuit (its PID, tables and engine map in the
    generated code) against simulate over the first 45 s: start, both accelerations' first,
    and the first regenerative braking (38-42 s), through FMPy (CVode for ME, the FMU's own
    Rosenbrock for CS)."""
    from hydrocomp.fmu import export_fmu
    from hydrocomp.fmu.crosscheck import cross_check

    model = study.closed_circuit().compile()
    path = export_fmu(model, tmp_path_factory.mktemp("fmu") / f"closed_{interface}.fmu",
                      "2.0", interface)
    names = ["inertia.w", "line_a.p", "line_b.p", "engine.w", "engine.m_fuel",
             "energy.pump_shaft", "energy.recovered", "pump.shaft_power"]
    # The output step 0.01 s keeps FMPy's CVode within its steps per output interval
    # through the braking transient.
    report = cross_check(model, path, t_end=45.0, dt=0.01,
                         initial=study.initial_state("closed"), interface=interface,
                         names=names)
    assert report.passed, report.summary()
    assert max(s.max_relative for s in report.signals.values()) < 1e-4, report.summary()
    assert report.fmi_version.startswith("2")


def test_the_guides_figures_are_the_studys(study_run):
    """The figures docs/guide/closed_circuit.md states, from the study's own runs."""
    report, results, _ = study_run
    text = (ROOT / "docs" / "guide" / "closed_circuit.md").read_text()
    cases = report["cases"]
    # "to some 2230 rpm on the one-way cycle, 2790 rpm on the reversing one"
    for key, shown in (("closed_one_way", 2230), ("closed_reversing", 2790)):
        assert f"{shown} rpm" in text or f"{shown}\n  rpm" in text
        assert cases[key]["engine_speed_range_rpm"][1] == pytest.approx(shown, abs=10)
    # "After the first second the highest line pressure is 25.9 MPa ... 34.3 MPa"
    for key, shown in (("closed_one_way", 25.9), ("closed_reversing", 34.3)):
        res = results[key]
        later = res.t > 1.0
        peak = np.max(np.maximum(res["line_a.p"], res["line_b.p"])[later]) / 1e6
        assert f"{shown} MPa" in text and peak == pytest.approx(shown, abs=0.05)
    assert "38.7 MPa" in text
    assert cases["closed_one_way"]["peak_pressure_Pa"] / 1e6 == pytest.approx(38.7, abs=0.05)
    # "at most 20 % (pump) and 40 % (motor)"
    from hydrocomp.components.efficiency import THESIS_MOTOR_LAW, THESIS_PUMP_LAW

    assert "20 % (pump) and 40 % (motor)" in text
    assert study.fitted_loss_law(THESIS_PUMP_LAW, "pump").max_loss_power_error == pytest.approx(
        0.20, abs=0.005)
    assert study.fitted_loss_law(THESIS_MOTOR_LAW, "motor").max_loss_power_error == (
        pytest.approx(0.40, abs=0.005))
    # "line A below the tank's pressure for some 0.2 s" (below -1 atm, on the output grid)
    res = results["closed_one_way"]
    assert "for some 0.2 s" in text
    below = np.sum(np.diff(res.t, prepend=0.0)[res["line_a.p"] < -101325.0])
    assert below == pytest.approx(0.2, abs=0.1)
    # "the pump's shaft power falls below -35 kW" over 38-42 s
    assert "falls below -35 kW" in text
    assert res["pump.shaft_power"][window(res, 38.0, 42.0)].min() < -35e3
