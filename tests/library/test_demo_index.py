"""``hydrocomp demo``'s index.md: Tables 11 and 10 beside the thesis's (as docs/model.md states
them), a caption for each figure the demo draws, the comparison plots' efficiency in the
per-case plots' unit (percent), and, end to end (slow), every figure the index shows on disk."""

from __future__ import annotations

import argparse
import re

import numpy as np
import pytest

from hydrocomp.library import demo, swing_study
from tests.model_doc import table_10_saving_kj, table_11_percent

CASES = [("velocity", "fixed"), ("velocity", "variable"), ("position", "fixed"),
         ("position", "variable")]


def _case(control: str, motor: str, efficiency: float) -> dict:
    return {"control": control, "motor": motor, "cumulative_efficiency": efficiency,
            "rms_error": 12.345, "tracking_unit": "rpm" if control == "velocity" else "rad",
            "peak_pressure_Pa": 35.8e6, "pump_saturated_fraction": 0.25,
            "E_in_J": 4.0e6, "E_out_J": 2.0e6, "completed": True}


@pytest.fixture
def report() -> dict:
    """A report of run_all's shape with made-up, distinct efficiencies."""
    default = {f"{c}_{m}": _case(c, m, 0.4 + 0.01 * k) for k, (c, m) in enumerate(CASES)}
    faded = {f"{c}_{m}": _case(c, m, 0.5 + 0.01 * k) for k, (c, m) in enumerate(CASES)}
    variants = {f"position_{m}_moving_target": _case("position", m, 0.6 + 0.01 * k)
                | {"position_task": "moving_target"} for k, m in enumerate(["fixed", "variable"])}
    faded_variants = {key: v | {"cumulative_efficiency": v["cumulative_efficiency"] + 0.1}
                      for key, v in variants.items()}
    return {"settings": {
        "default": {"cases": default, "variants": variants,
                    "velocity_input_energy_saving_J": -229_600.0,
                    "velocity_output_energy_difference_J": -34_100.0},
        "raw_zero_swash": {"cases": faded, "variants": faded_variants,
                           "velocity_input_energy_saving_J": -233_200.0,
                           "velocity_output_energy_difference_J": -34_100.0}}}


def test_table_11_beside_the_thesis_as_docs_model_md_states_it(report):
    text = demo.index_text(report)
    thesis = table_11_percent()
    for k, (control, motor) in enumerate(CASES):
        row = next(line for line in text.splitlines()
                   if line.startswith(f"| {control} PID, {motor} motor |"))
        cells = [cell.strip() for cell in row.strip("|").split("|")]
        # ours, zero-swash drag faded, thesis, RMS error, peak pressure
        assert cells[1:] == [f"{40 + k:.2f} %", f"{50 + k:.2f} %",
                             f"{thesis[f'{control} PID, {motor} motor']:.2f} %",
                             f"12.3 {'rpm' if control == 'velocity' else 'rad'}", "35.8 MPa"]


def test_the_moving_target_variant_stands_beside_the_position_rows(report):
    text = demo.index_text(report)
    thesis = table_11_percent()
    for k, motor in enumerate(["fixed", "variable"]):
        row = next(line for line in text.splitlines()
                   if line.startswith(f"| position PID, {motor} motor, moving target |"))
        cells = [cell.strip() for cell in row.strip("|").split("|")]
        assert cells[1:4] == [f"{60 + k:.2f} %", f"{70 + k:.2f} %",
                              f"{thesis[f'position PID, {motor} motor']:.2f} %"]
    assert "point-to-point" in text and 'position_task="moving_target"' in text


def test_table_10_beside_the_thesis(report):
    text = demo.index_text(report)
    row = "| input energy saved by the variable motor | -229.6 kJ |"
    assert f"{row} {table_10_saving_kj():.1f} kJ |" in text


def test_the_loss_limit_sweep_has_its_figure_and_the_crossing_in_its_caption(report):
    text = demo.index_text({**report, "loss_limit": {"crossing": 0.7581}})
    paragraphs = text.split("\n\n")
    k = next(i for i, p in enumerate(paragraphs) if p.endswith("(loss_limit_sweep.png)"))
    assert "changes sign at loss_limit = 0.758" in paragraphs[k + 1]
    assert "keeps its sign" in demo.index_text({**report, "loss_limit": {"crossing": None}})


def test_each_figure_of_the_demo_has_a_caption(report):
    text = demo.index_text(report)
    # the files run_all writes: one comparison per control mode, one plot per case folder
    expected = [f"{c}_fixed_vs_variable.png" for c in ("velocity", "position")]
    expected += [f"{c}_{m}/{c}_{m}.png" for c, m in CASES]
    images = re.findall(r"^!\[[^\]]+\]\(([^)]+)\)$", text, flags=re.M)
    assert images == expected
    paragraphs = text.split("\n\n")
    for image in images:
        k = next(i for i, p in enumerate(paragraphs) if p.endswith(f"({image})"))
        caption = paragraphs[k + 1]
        assert len(caption) > 200 and not caption.startswith(("!", "#")), image
        assert "[%]" in caption  # the efficiency's unit, the same in every figure
    # a comparison caption states the end values of the two cases it shows
    velocity = paragraphs[[i for i, p in enumerate(paragraphs)
                           if p.endswith("(velocity_fixed_vs_variable.png)")][0] + 1]
    assert "40.00 %" in velocity and "41.00 %" in velocity


class _Result:
    """What plot_comparison reads of a SimulationResult: t and named trajectories."""

    def __init__(self, efficiency: float) -> None:
        self.t = np.linspace(0.0, 1.0, 11)
        ramp = self.t / self.t[-1]
        self._values = {"desired.y": 100.0 * ramp, "motor_speed.w": 90.0 * ramp,
                        "swing_angle.angle": ramp, "pump.swash_fraction": 0.5 + 0 * ramp,
                        "hose.p": 1e7 * ramp, "motor.swash_angle": 0.2 + 0 * ramp,
                        "cumulative_efficiency": efficiency * ramp}

    def __getitem__(self, name: str) -> np.ndarray:
        return self._values[name]


@pytest.mark.parametrize("control", ["velocity", "position"])
def test_the_comparison_plots_efficiency_in_percent_as_the_case_plots(control, tmp_path,
                                                                     monkeypatch):
    import matplotlib.pyplot as plt

    figures = []
    monkeypatch.setattr(plt, "close", figures.append)  # keep the figure to read it back
    runs = {"fixed": _Result(0.5), "variable": _Result(0.48)}
    swing_study.plot_comparison(control, runs, tmp_path)
    monkeypatch.undo()
    axis = figures[-1].axes[-1]
    assert "[%]" in axis.get_ylabel()
    drawn = [line.get_ydata() for line in axis.get_lines()]
    np.testing.assert_allclose(drawn, [100 * runs["fixed"]["cumulative_efficiency"],
                                       100 * runs["variable"]["cumulative_efficiency"]])
    assert "thesis" not in figures[-1]._suptitle.get_text().lower()
    plt.close(figures[-1])


@pytest.mark.slow
def test_the_demo_writes_an_index_whose_figures_exist(tmp_path, capsys):
    assert demo.run(argparse.Namespace(out=tmp_path, quiet=True)) == 0
    assert "index.md" in capsys.readouterr().out
    text = (tmp_path / "index.md").read_text()
    images = re.findall(r"^!\[[^\]]+\]\(([^)]+)\)$", text, flags=re.M)
    assert len(images) == 7  # 2 comparisons, 4 cases, Table 10 across the loss limit
    for image in images:
        assert (tmp_path / image).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", image
