"""Summary plots of a study's table."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd


def main_effects(table: pd.DataFrame, result: str, factors: list[str]) -> pd.DataFrame:
    """Per factor, the mean of `result` at each level over all other factors (finished points
    only), and the spread (largest minus smallest level mean), largest spread first."""
    ok = table[table["status"] == "ok"] if "status" in table else table
    rows = []
    for f in factors:
        means = ok.groupby(f)[result].mean()
        rows.append({"factor": f, "low_level": means.idxmin(), "low_mean": means.min(),
                     "high_level": means.idxmax(), "high_mean": means.max(),
                     "spread": means.max() - means.min(), "levels": len(means)})
    return pd.DataFrame(rows).sort_values("spread", ascending=False, ignore_index=True)


def tornado(table: pd.DataFrame, result: str, factors: list[str], path: str | Path,
            units: dict[str, str] | None = None) -> Path:
    """A tornado chart of the factors' main effects on `result` (see `main_effects`): one bar
    per factor from the lowest to the highest level mean, around the overall mean."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    units = units if units is not None else table.attrs.get("units", {})
    effects = main_effects(table, result, factors).iloc[::-1]
    ok = table[table["status"] == "ok"] if "status" in table else table
    mean = ok[result].mean()
    fig, ax = plt.subplots(figsize=(7, 1.0 + 0.6 * len(effects)))
    for k, row in enumerate(effects.itertuples()):
        ax.barh(k, row.high_mean - row.low_mean, left=row.low_mean, color="C0", alpha=0.8)
        ax.annotate(_level(row.low_level, units.get(row.factor, "")), (row.low_mean, k),
                    ha="right", va="center", fontsize=8, xytext=(-3, 0),
                    textcoords="offset points")
        ax.annotate(_level(row.high_level, units.get(row.factor, "")), (row.high_mean, k),
                    ha="left", va="center", fontsize=8, xytext=(3, 0),
                    textcoords="offset points")
    ax.axvline(mean, color="k", lw=0.8, ls=":")
    ax.set_yticks(range(len(effects)), list(effects["factor"]))
    unit = units.get(result, "")
    ax.set_xlabel(f"mean {result}" + (f" [{unit}]" if unit else "") + " at the level")
    ax.set_title(f"Main effects on {result} ({len(ok)} points)")
    ax.margins(x=0.25)
    ax.grid(True, axis="x", alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _level(value: Any, unit: str) -> str:
    text = f"{value:g}" if isinstance(value, float) else str(value)
    return f"{text} {unit}" if unit and unit != "1" else text


__all__ = ["main_effects", "tornado"]
