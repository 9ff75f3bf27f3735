"""The robust-control study of the swing drive (thesis chapter 4 and section 5.3-5.5).

Four H-infinity designs (velocity/position control x multiplicative/additive uncertainty),
their analysis (NS, NP, RS, RP), DC-matched order reduction, and the reduced velocity
controller in the nonlinear work-cycle simulation against the PID on the 600-1400 rpm
cycle (thesis Table 11: robust 64.38 % vs PID 64.06 %).

CLI: ``hydrocomp robust --out DIR`` writes ``summary.json`` and the plots.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..component import System
from ..components.control import StateSpaceController
from ..design.robust import require_control
from ..design.robust.analysis import (
    Measures,
    closed_form_measures,
    closed_loop_poles,
    is_stable,
    lft_measures,
    perturbed_performance,
    perturbed_stability,
)
from ..design.robust.synthesis import (
    ANALYSIS_SPEC,
    DESIGN_SPEC,
    INTEGRATOR_SHIFT,
    MAX_SWASH_COMMAND_DEG,
    REDUCTION_CUTOFF,
    PerformanceSpec,
    Reduction,
    Synthesis,
    controller_summary,
    generalized_plant,
    hinf_synthesis,
    modal_coordinates,
    reduce_controller,
)
from ..design.robust.uncertainty import (
    DEFAULT_FREQUENCIES,
    MagnitudeBound,
    PlantSet,
    additive_error,
    describe_set,
    fit_magnitude_bound,
    frequency_response,
    multiplicative_error,
    shift_integrators,
)
from ..simulate import SimulationResult
from ..studies.progress import Progress, progress_settings
from .excavator import (
    SwingCase,
    swing_circuit,
    work_cycle,
)
from .swing_plants import (
    OUTPUT_UNITS,
    SI_UNITS,
    THESIS_UNITS,
    OperatingRange,
    perturbed_plants,
)
from .swing_study import run_case

OBJECTIVES = ("velocity", "position")
UNCERTAINTIES = ("multiplicative", "additive")

#: Thesis Table 11, velocity control of the variable motor on the 600-1400 rpm cycle [%].
THESIS_ROBUST_CYCLE = {"robust": 64.38, "PID": 64.06}

#: The speed range of the robust velocity controller [rpm] (thesis section 5.5).
ROBUST_SPEED_RANGE = (600.0, 1400.0)

#: The efficiency is also reported from this time on [s], leaving out the start from rest
#: (0.01 rpm, Table 9) where the pump saturates and the controllers differ most.
AFTER_START = 10.0


def cycle_figures(res: SimulationResult, after: float = AFTER_START) -> dict[str, float]:
    """Cumulative efficiency E_out/E_in from `after` [s] to the end, the RMS and largest
    speed error [rpm] over the same span, and the lowest hose pressure of the run [Pa]."""
    k = int(np.searchsorted(res.t, after))
    e_in = res["energy.pump_shaft"][-1] - res["energy.pump_shaft"][k]
    e_out = res["energy.motor_shaft"][-1] - res["energy.motor_shaft"][k]
    error = (res["desired.y"][k:] - res["motor_speed.w"][k:]) * 30 / math.pi
    return {"after_s": after, "cumulative_efficiency_after_start": float(e_out / e_in),
            "rms_error_after_start_rpm": float(np.sqrt(np.mean(error**2))),
            "max_abs_error_after_start_rpm": float(np.max(np.abs(error))),
            "min_pressure_Pa": float(np.min(res["hose.p"]))}


# ------------------------------------------------------------------------------ designs
@dataclass
class RobustDesign:
    """One of the four cases: plants, weight, controller before and after reduction, and
    the analysis of the controller that is used (the reduced one).

    Attributes:
        design_plant: the nominal plant of the generalized plants (for position control
            with its integrator shifted to -`INTEGRATOR_SHIFT`).
        measures: NP, RS, RP curves of the reduced controller (closed forms).
        lft_check: the same curves from the lower LFT of the generalized plant.
        full_measures: the curves of the full-order controller (closed forms).
    """

    objective: str
    uncertainty: str
    plants: PlantSet
    bound: MagnitudeBound
    design_plant: Any
    synthesis: Synthesis
    reduction: Reduction
    measures: Measures
    lft_check: Measures
    full_measures: Measures
    measures_with_control_weight: Measures

    @property
    def name(self) -> str:
        return f"{self.objective}_{self.uncertainty}"

    @property
    def controller(self) -> Any:
        return self.reduction.controller


def design_case(objective: str, uncertainty: str, plants: PlantSet,
                omega: np.ndarray = DEFAULT_FREQUENCIES, *,
                design_spec: PerformanceSpec = DESIGN_SPEC,
                analysis_spec: PerformanceSpec = ANALYSIS_SPEC,
                max_command_deg: float = MAX_SWASH_COMMAND_DEG,
                cutoff: float = REDUCTION_CUTOFF,
                bound: MagnitudeBound | None = None) -> RobustDesign:
    """Weight fit, synthesis, reduction and analysis of one case.

    The uncertainty weight bounds l_I or l_A of `plants` on `omega` around the nominal
    plant used in the generalized plant (for position control the one with the shifted
    integrator, so that the true plants are covered); the controller is the
    H-infinity controller of the generalized plant with the design performance weight and
    w_u = 1/`max_command_deg`; the analysis uses the analysis performance weight and the
    performance output alone (z1 = w_P e; the control weight is a design device), and is
    repeated with the control output for reference.
    """
    nominal = plants.nominal
    if objective == "position":
        nominal = shift_integrators(nominal, INTEGRATOR_SHIFT)
    if bound is None:
        error = (multiplicative_error if uncertainty == "multiplicative"
                 else additive_error)(plants, omega, nominal)
        bound = fit_magnitude_bound(omega, error)
    w_u = 1.0 / max_command_deg
    P_design = generalized_plant(nominal, bound.weight, design_spec.weight(), uncertainty,
                                 control_weight=w_u)
    synthesis = hinf_synthesis(P_design)
    reduction = reduce_controller(synthesis.controller, cutoff)
    wp = analysis_spec.weight()
    P_analysis = generalized_plant(nominal, bound.weight, wp, uncertainty, control_weight=None)
    K = reduction.controller
    return RobustDesign(
        objective, uncertainty, plants, bound, nominal, synthesis, reduction,
        measures=closed_form_measures(nominal, K, wp, bound.weight, uncertainty, omega),
        lft_check=lft_measures(P_analysis, K, omega),
        full_measures=closed_form_measures(nominal, synthesis.controller, wp, bound.weight,
                                           uncertainty, omega),
        measures_with_control_weight=closed_form_measures(
            nominal, K, wp, bound.weight, uncertainty, omega, control_weight=w_u))


def design_summary(d: RobustDesign) -> dict[str, Any]:
    """JSON-ready figures of one design."""
    K, K_full = d.controller, d.synthesis.controller
    ns = is_stable(closed_loop_poles(d.design_plant, K))
    ns_full = is_stable(closed_loop_poles(d.design_plant, modal_coordinates(K_full)))
    exact_nominal = is_stable(closed_loop_poles(d.plants.nominal, K))
    peaks, check = d.measures.peaks(), d.lft_check.peaks()
    out = {
        "objective": d.objective, "uncertainty": d.uncertainty,
        "output_unit": d.plants.output_unit,
        "gamma_sb10ad": d.synthesis.gamma,
        "gamma_achieved": d.synthesis.achieved_norm,
        "rcond_sb10ad": d.synthesis.rcond.tolist(),
        "controller_order_full": d.reduction.orders[0],
        "controller_order_reduced": d.reduction.orders[1],
        "removed_poles_Hz": [float(abs(p) / (2 * math.pi)) for p in d.reduction.removed_poles],
        "controller_full": controller_summary(K_full),
        "controller_reduced": controller_summary(K),
        "weight": {"coefficients": d.bound.coefficients, "margin": d.bound.margin,
                   "rms_log10_error": d.bound.rms_log_error,
                   "peak_error": float(np.max(d.bound.magnitude)),
                   "poles": [[float(p.real), float(p.imag)] for p in d.bound.weight.poles()]},
        "nominal_stability": ns and exact_nominal,
        "nominal_stability_full_order": ns_full,
        "peaks": peaks,
        "peaks_lft_route": check,
        "route_difference": max(abs(peaks[k] - check[k]) for k in ("NP", "RS", "RP")),
        "peaks_full_order": d.full_measures.peaks(),
        "peaks_with_control_weight": d.measures_with_control_weight.peaks(),
        "meets": {"NS": ns and exact_nominal, "NP": peaks["NP"] < 1, "RS": peaks["RS"] < 1,
                  "RP": peaks["RP"] < 1},
        "perturbed_loops": perturbed_stability(d.plants.plants, K),
        "perturbed_worst_wPS": perturbed_performance(d.plants.plants, K,
                                                     ANALYSIS_SPEC.weight(),
                                                     d.measures.omega),
    }
    return out


# ------------------------------------------------------------------- in the work cycle
def conditioning_gain(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: float,
                      gain: float) -> np.ndarray:
    """Back-calculation gain L of Hanus's conditioning technique (Hanus, Kinnaert and
    Henrotte 1987) for ``dx/dt = A x + B e``, ``v = gain (C x + D e)``: the controller is
    driven by the error that would have produced the limited output, e + (y - v)/(gain D),
    so ``L = B / (gain D)``. While the output is held at a limit the states then move with
    ``A - B C / D``, the controller's zeros, which must be stable; otherwise a ValueError
    names them (a wrong anti-windup would be worse than none)."""
    if abs(D) < 1e-12 * max(1.0, float(np.max(np.abs(B))) * float(np.max(np.abs(C)))):
        raise ValueError("conditioning_gain: the controller has no direct feedthrough "
                         "(D = 0); Hanus's conditioning needs D != 0")
    held = np.asarray(A) - np.outer(B, C) / D
    zeros = np.linalg.eigvals(held)
    if np.max(zeros.real) >= 0:
        raise ValueError(f"conditioning_gain: the controller has zeros in the closed right "
                         f"half-plane ({zeros[zeros.real >= 0]}), so its conditioned states "
                         f"would diverge at a limit")
    return np.asarray(B, dtype=float).ravel() / (gain * D)


def controller_component(design: RobustDesign, trim: float, name: str = "controller",
                         anti_windup: bool = True) -> StateSpaceController:
    """The reduced controller as a `StateSpaceController` on e = desired - measured [SI]:
    the input is converted to the design's output unit, the output from degrees to the pump
    swash fraction (the component's `gain`), `trim` [1] is added (the nominal steady pump
    fraction; the controller's lag at w_B A is not an integrator) and the output is limited
    to [0, 1]. With `anti_windup` its states are conditioned on the limited output
    (`conditioning_gain`)."""
    ct = require_control()
    K = design.controller
    scale = OUTPUT_UNITS[design.plants.output_unit]
    K = ct.ss(K.A, np.asarray(K.B) * scale, K.C, np.asarray(K.D) * scale)
    max_angle_deg = math.degrees(design.plants.pump_max_swash_angle)
    A, B, C = np.asarray(K.A), np.asarray(K.B).ravel(), np.asarray(K.C).ravel()
    D = float(np.asarray(K.D).ravel()[0])
    L = conditioning_gain(A, B, C, D, 1.0 / max_angle_deg) if anti_windup else None
    return StateSpaceController(name, A=A, B=B.reshape(-1, 1), C=C.reshape(1, -1), D=D,
                                offset=trim, gain=1.0 / max_angle_deg, y_min=0.0, y_max=1.0,
                                anti_windup=L)


def robust_velocity_circuit(controller: StateSpaceController, case: SwingCase) -> System:
    """The closed-loop swing drive of `swing_circuit` under velocity control, with
    `controller` in place of the PID."""
    return swing_circuit(replace(case, control="velocity"), controller=controller)


def run_robust_cycle(design: RobustDesign, case: SwingCase, rtol: float = 1e-7,
                     atol: float = 1e-7, anti_windup: bool = True
                     ) -> tuple[dict[str, Any], SimulationResult]:
    """Simulate the reduced velocity controller over the cycle of `case`; the summary has
    the same fields as `swing_study.run_case`."""
    trim = design.plants.states[design.plants.nominal_index].pump_fraction
    summary, res = run_case(replace(case, control="velocity"), rtol=rtol, atol=atol,
                            controller=controller_component(design, trim,
                                                            anti_windup=anti_windup))
    summary["controller"] = design.name
    summary["anti_windup"] = anti_windup
    return summary, res


def cycle_comparison(designs: dict[str, RobustDesign], motor: str = "variable",
                     out_dir: Path | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
    """The reduced velocity controllers, with and without anti-windup, and the PID on the
    default cycle rebuilt on 600-1400 rpm (`WorkCycle.rescaled_speed`: slow phases at
    600 rpm, fast at 1400 rpm, same phases, ramps and load torques)."""
    cycle = work_cycle().rescaled_speed(*ROBUST_SPEED_RANGE)
    case = SwingCase("velocity", motor, cycle=cycle)
    robust_keys = [k for k in ("velocity_additive", "velocity_multiplicative") if k in designs]
    progress = Progress(1 + 2 * len(robust_keys), "robust: work cycles", unit="run")
    pid_summary, pid_res = run_case(case)
    progress.update()
    summaries: dict[str, Any] = {"PID": pid_summary}
    results: dict[str, Any] = {"PID": pid_res}
    for key in robust_keys:
        summaries[key], results[key] = run_robust_cycle(designs[key], case)
        progress.update()
        summaries[f"{key}_no_anti_windup"], results[f"{key}_no_anti_windup"] = (
            run_robust_cycle(designs[key], case, anti_windup=False))
        progress.update()
    progress.close()
    for key, res in results.items():
        summaries[key].update(cycle_figures(res))
    return summaries, results


# --------------------------------------------------------------------------------- plots
def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_weights(designs: dict[str, RobustDesign], out_dir: Path) -> None:
    """Figs 17-20: each error magnitude and the weight bounding it."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(10, 7))
    for ax, key in zip(axes.ravel(), [f"{o}_{u}" for o in OBJECTIVES for u in UNCERTAINTIES]):
        if key not in designs:
            continue
        d = designs[key]
        w = d.bound.omega
        ax.loglog(w, d.bound.magnitude, label="l (max over the perturbed plants)")
        ax.loglog(w, d.bound.weight_magnitude(), "--", label="|w| (3rd-order bound)")
        ax.set_title(f"{d.uncertainty} error, {d.objective} control")
        ax.set_xlabel("frequency [rad/s]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(out_dir / "uncertainty_weights.png", dpi=110)
    plt.close(fig)


def plot_controllers(designs: dict[str, RobustDesign], out_dir: Path) -> None:
    """Figs 22-23: Bode comparison of the full and the reduced controllers."""
    plt = _pyplot()
    fastest = max([abs(p) for d in designs.values() for p in d.reduction.removed_poles],
                  default=1e5)
    w = np.logspace(-2, max(6.0, np.ceil(np.log10(10 * fastest))), 800)
    keys = [k for k in designs if designs[k].objective == "velocity"]
    fig, axes = plt.subplots(2, len(keys), figsize=(5 * len(keys), 6), squeeze=False)
    for col, key in enumerate(keys):
        d = designs[key]
        for K, label, style in ((d.synthesis.controller, "original", "-"),
                                (d.controller, "reduced order", "--")):
            r = frequency_response(K, w)
            axes[0, col].semilogx(w, 20 * np.log10(np.abs(r)), style, label=label)
            axes[1, col].semilogx(w, np.degrees(np.unwrap(np.angle(r))), style, label=label)
        axes[0, col].set_title(f"{d.objective} control, {d.uncertainty} error")
        axes[0, col].set_ylabel("magnitude [dB]")
        axes[1, col].set_ylabel("phase [deg]")
        axes[1, col].set_xlabel("frequency [rad/s]")
        for ax in axes[:, col]:
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(out_dir / "controller_reduction.png", dpi=110)
    plt.close(fig)


def plot_measures(designs: dict[str, RobustDesign], out_dir: Path) -> None:
    """Figs 29-31: NP, RS and RP over frequency for the four cases."""
    plt = _pyplot()
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 9))
    for d in designs.values():
        m = d.measures
        label = f"{d.uncertainty} {d.objective}"
        axes[0].semilogx(m.omega, m.nominal_performance, label=label)
        axes[1].semilogx(m.omega, m.robust_stability, label=label)
        axes[2].semilogx(m.omega, m.robust_performance, label=label)
    for ax, title in zip(axes, ("nominal performance |w_P S|",
                                "robust stability mu(N11)", "robust performance mu(N)")):
        ax.axhline(1.0, color="k", lw=0.8, ls=":")
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("frequency [rad/s]")
    fig.tight_layout()
    fig.savefig(out_dir / "robustness_analysis.png", dpi=110)
    plt.close(fig)


def plot_cycle(results: dict[str, SimulationResult], out_dir: Path) -> None:
    """Figs 44-47: speed, pressure, motor swash angle and efficiency, PID vs robust."""
    plt = _pyplot()
    fig, axes = plt.subplots(5, 1, sharex=True, figsize=(8, 11))
    first = next(iter(results.values()))
    axes[0].plot(first.t, first["desired.y"] * 30 / math.pi, "k--", lw=0.8, label="desired")
    for label, res in results.items():
        axes[0].plot(res.t, res["motor_speed.w"] * 30 / math.pi, label=label)
        axes[1].plot(res.t, res["hose.p"] / 1e6, label=label)
        axes[2].plot(res.t, res["pump.swash_fraction"] * 17.0, label=label)
        axes[3].plot(res.t, np.degrees(res["motor.swash_angle"]), label=label)
        axes[4].plot(res.t, res["cumulative_efficiency"] * 100, label=label)
    for ax, ylabel in zip(axes, ("motor speed [rpm]", "hose pressure [MPa]",
                                 "pump swash [deg]", "motor swash [deg]",
                                 "cumulative efficiency [%]")):
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(out_dir / "cycle_pid_vs_robust.png", dpi=110)
    plt.close(fig)


# --------------------------------------------------------------------------- the study
def design_all(operating_range: OperatingRange | None = None, units: str = "si",
               omega: np.ndarray = DEFAULT_FREQUENCIES) -> dict[str, RobustDesign]:
    """The four designs on one operating range, in SI or the thesis's units."""
    unit_table = SI_UNITS if units == "si" else THESIS_UNITS
    designs = {}
    progress = Progress(len(OBJECTIVES) * (1 + len(UNCERTAINTIES)),
                        "robust: plant sets and designs", unit="step")
    for objective in OBJECTIVES:
        plants = perturbed_plants(objective, "variable", operating_range,
                                  output_unit=unit_table[objective])
        progress.update()
        for uncertainty in UNCERTAINTIES:
            d = design_case(objective, uncertainty, plants, omega)
            designs[d.name] = d
            progress.update()
    progress.close()
    return designs


def run_robust_study(out_dir: str | Path, units: str = "si", simulate_cycle: bool = True,
                     plots: bool = True,
                     designs: dict[str, RobustDesign] | None = None) -> dict[str, Any]:
    """The whole study: four designs (or the given ones), their analysis, the cycle
    comparison; writes ``summary.json`` (and the plots) to `out_dir` and returns the
    summary."""
    require_control()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    wall = time.perf_counter()
    if designs is None:
        designs = design_all(units=units)
    velocity = designs["velocity_multiplicative"].plants
    summary: dict[str, Any] = {
        "units": {"control": "deg of pump swash",
                  **{o: designs[f"{o}_additive"].plants.output_unit for o in OBJECTIVES}},
        "operating_range": {k: list(v) for k, v in vars(OperatingRange()).items()
                            if isinstance(v, tuple)},
        "plant_set": describe_set(velocity),
        "weights": {"design": DESIGN_SPEC.as_dict(), "analysis": ANALYSIS_SPEC.as_dict(),
                    "w_u_per_deg": 1.0 / MAX_SWASH_COMMAND_DEG,
                    "integrator_shift_rad_s": INTEGRATOR_SHIFT,
                    "reduction_cutoff_rad_s": REDUCTION_CUTOFF},
        "cases": {name: design_summary(d) for name, d in designs.items()},
        "design_wall_time_s": time.perf_counter() - wall,
    }
    results: dict[str, Any] = {}
    if simulate_cycle:
        cycles, results = cycle_comparison(designs)
        summary["cycle"] = {
            "speed_range_rpm": list(ROBUST_SPEED_RANGE),
            "thesis_cumulative_efficiency_percent": THESIS_ROBUST_CYCLE,
            "runs": {k: {key: v for key, v in s.items() if not isinstance(v, dict)}
                     for k, s in cycles.items()}}
    if plots:
        plot_weights(designs, out)
        plot_controllers(designs, out)
        plot_measures(designs, out)
        if results:
            plot_cycle(results, out)
    summary["wall_time_s"] = time.perf_counter() - wall
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def format_summary(summary: dict[str, Any]) -> str:
    """A short table of the study."""
    lines = [f"{'case':<26}{'gamma':>8}{'order':>8}{'NP':>8}{'RS':>8}{'RP':>8}  meets",
             "-" * 76]
    for name, c in summary["cases"].items():
        met = ", ".join(k for k, v in c["meets"].items() if v) or "none"
        lines.append(f"{name:<26}{c['gamma_achieved']:>8.3f}"
                     f"{c['controller_order_full']:>4}->{c['controller_order_reduced']:<3}"
                     f"{c['peaks']['NP']:>8.3f}{c['peaks']['RS']:>8.3f}"
                     f"{c['peaks']['RP']:>8.3f}  {met}")
    if "cycle" in summary:
        lines.append("")
        lines.append("Velocity control, variable motor, 600-1400 rpm cycle:")
        for k, s in summary["cycle"]["runs"].items():
            lines.append(f"  {k:<26} efficiency {100 * s['cumulative_efficiency']:6.2f} % "
                         f"(after {s['after_s']:.0f} s: "
                         f"{100 * s['cumulative_efficiency_after_start']:6.2f} %)  "
                         f"RMS error {s['rms_error']:6.1f} rpm "
                         f"(after start {s['rms_error_after_start_rpm']:5.1f})")
        t = summary["cycle"]["thesis_cumulative_efficiency_percent"]
        lines.append(f"  thesis: robust {t['robust']:.2f} %, PID {t['PID']:.2f} %")
    return "\n".join(lines)


# ------------------------------------------------------------------------------ CLI hooks
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=Path("out/robust"),
                        help="directory for summary.json and the plots")
    parser.add_argument("--units", choices=["si", "thesis"], default="si",
                        help="controlled output in SI (rad/s, rad) or the thesis's plot "
                             "units (rpm, deg); the control weight acts per unit of error")
    parser.add_argument("--no-cycle", action="store_true",
                        help="skip the work-cycle simulation")
    parser.add_argument("--quiet", action="store_true", help="no progress output")


def run(args: argparse.Namespace) -> int:
    with progress_settings(quiet=args.quiet):
        summary = run_robust_study(args.out, units=args.units,
                                   simulate_cycle=not args.no_cycle)
    print(format_summary(summary))
    print(f"wrote {args.out}")
    return 0


__all__ = ["RobustDesign", "add_arguments", "cycle_comparison", "design_all", "design_case",
           "format_summary",
           "design_summary", "robust_velocity_circuit", "run", "run_robust_study"]
