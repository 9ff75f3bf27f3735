"""Fixtures shared across the test packages, each built once per session: the thesis's
steady circuit, its optimizer, the optimal table on the Table 3 grid and the dense sweep over
1/140 steps (design and library tests), and the four robust designs of the default study with
their work-cycle runs (needs the ``robust`` extra)."""

from __future__ import annotations

import numpy as np
import pytest

from hydrocomp.design.displacement import DisplacementOptimizer
from hydrocomp.design.transmission import (
    THESIS_SWEEP_FRACTIONS,
    SteadyTransmission,
    sweep_displacement,
)
from hydrocomp.library.displacement_study import TABLE_3_SPEED_RATIOS, TABLE_3_TORQUES


@pytest.fixture(scope="session")
def transmission() -> SteadyTransmission:
    return SteadyTransmission()


@pytest.fixture(scope="session")
def optimizer(transmission: SteadyTransmission) -> DisplacementOptimizer:
    return DisplacementOptimizer(transmission)


@pytest.fixture(scope="session")
def nlp_table(optimizer: DisplacementOptimizer):
    return optimizer.table(TABLE_3_SPEED_RATIOS, TABLE_3_TORQUES)


@pytest.fixture(scope="session")
def dense_sweep(transmission: SteadyTransmission):
    R, T = np.meshgrid(TABLE_3_SPEED_RATIOS, TABLE_3_TORQUES, indexing="ij")
    results = sweep_displacement(transmission, R.ravel(), T.ravel(), THESIS_SWEEP_FRACTIONS)
    fractions = np.array([s.motor_fraction for s in results]).reshape(R.shape)
    efficiency = np.array([s.efficiency for s in results]).reshape(R.shape)
    return results, fractions, efficiency


@pytest.fixture(scope="session")
def designs():
    pytest.importorskip("control")
    pytest.importorskip("slycot")
    from hydrocomp.library.robust_study import design_all

    return design_all()


@pytest.fixture(scope="session")
def cycle_runs(designs):
    from hydrocomp.library.robust_study import cycle_comparison

    return cycle_comparison(designs)
