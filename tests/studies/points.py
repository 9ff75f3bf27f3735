"""Study functions for the tests; module level so that worker processes can import them.

The model is the kernel's test drive: a torque source T on an inertia J with a viscous damper
b, from rest, so that w(t) = (T/b)(1 - exp(-b t / J)).
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

from hydrocomp import System, simulate
from hydrocomp.studies import CompiledModels, Factor, grid
from tests.kernel.parts import Damper, Inertia, TorqueSource

T_END = 2.0  # s


def drive() -> System:
    s = System("drive")
    s.add(TorqueSource("source"), Inertia("inertia"), Damper("damper"))
    s.connect(s.source.flange, s.inertia.flange_a)
    s.connect(s.inertia.flange_b, s.damper.flange)
    return s


def design():
    return grid(Factor("inertia.J", (0.5, 1.0, 2.0), unit="kg.m2"),
                Factor("damper.b", (0.5, 1.0), unit="N.m.s/rad"),
                Factor("source.torque", (1.0, 3.0), unit="N.m"))


def setup() -> CompiledModels:
    return CompiledModels(drive)


def evaluate(models: CompiledModels, point: dict) -> dict:
    res = simulate(models.get(), T_END, parameters=point, rtol=1e-10, atol=1e-10)
    return {"w_end": res.final("inertia.w"), "models_compiled": len(models)}


def evaluate_or_kill(marker: str, models: CompiledModels, point: dict) -> dict:
    """Kills its own worker process at the first point with J = 2 and b = 1 (once: the
    marker file says it happened)."""
    if point["inertia.J"] == 2.0 and point["damper.b"] == 1.0 and not Path(marker).exists():
        Path(marker).write_text(str(os.getpid()))
        os.kill(os.getpid(), signal.SIGKILL)
    return evaluate(models, point)
