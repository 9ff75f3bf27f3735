"""The thesis's figures as docs/model.md states them, read from the document itself, so that
a test's thesis number and the document a reader checks it against cannot drift apart."""

from __future__ import annotations

import re
from functools import cache
from pathlib import Path

MODEL_DOC = Path(__file__).resolve().parents[1] / "docs" / "model.md"


def section(number: int) -> str:
    """The text of ``## §<number>`` up to the next section."""
    text = MODEL_DOC.read_text()
    start = text.index(f"## §{number} ")
    end = text.find("\n## ", start + 1)
    return text[start:end if end >= 0 else len(text)]


@cache
def table_11_percent() -> dict[str, float]:
    """Table 11 (docs/model.md §7): case -> cumulative efficiency [%]; the robust row gives
    two entries, 'velocity robust 600-1400 rpm' and 'velocity PID 600-1400 rpm'."""
    rows = {}
    for case, value in re.findall(r"^\| ([^|]+?) \| ([0-9.]+ %(?: / [0-9.]+ %)?) \|$",
                                  section(7), flags=re.M):
        numbers = [float(v) for v in re.findall(r"[0-9.]+(?= %)", value)]
        if len(numbers) == 2:
            rows["velocity robust 600-1400 rpm"] = numbers[0]
            rows["velocity PID 600-1400 rpm"] = numbers[1]
        else:
            rows[case] = numbers[0]
    return rows


def table_10_saving_kj() -> float:
    """Table 10 (docs/model.md §7): input energy the variable motor saves [kJ]."""
    return float(re.search(r"saves ([0-9.]+) kJ", section(7)).group(1))
