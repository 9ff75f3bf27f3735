"""Circuits on which the differential test (test_differential.py) found the compiled model
and the naive route to disagree, kept as they were printed, as regression tests. The
first two were defects of the compiler, the others of the test harness (the naive route's
accuracy, the compiled route's start values, the naive route's rank decision).

The compiler's two came from the symbolic solve of the linear block of a merged node:
CasADi's `solve` (QR without pivoting) kept about five digits of it. The block is now solved by
Gaussian elimination with pivots chosen at several reference points
(`hydrocomp.model._solve_linear_block`).
"""

from __future__ import annotations

import numpy as np
import pytest

import hydrocomp.components as lib
from hydrocomp import System, steady_state
from hydrocomp.steady_state import SteadyStateError

from .circuits import CircuitSpec, Part
from .differential import Tally, check

# Found by the slow run (mixed family, circuit 1082): two volumes joined to the hose-and-pump
# node through an ideal flow sensor; the pump circulates its flow through the hose, so the
# merged capacitance sees no net flow and der(hose1.p) = 0. The compiled model gave
# 1458 Pa/s at 19.2 MPa: the flows of the merged node (9.5e-5 m^3/s) cancel, and the
# linear block's solution keeps only about five digits of them.
CIRCULATING_PUMP_BEHIND_A_SENSOR = CircuitSpec(
    parts=[Part(cls="Volume", name="volume1", params={"V": 0.001953125}),
           Part(cls="Volume", name="volume2", params={"V": 0.001953125}),
           Part(cls="Hose", name="hose1", params={"length": 1.0}),
           Part(cls="FlowSensor", name="flowsensor1", params={}),
           Part(cls="Inertia", name="inertia1", params={"J": 1.0}),
           Part(cls="Inertia", name="inertia2", params={"J": 1.0}),
           Part(cls="VariableDisplacementPump", name="variabledisplacementpump1",
                params={"displacement": 5e-06})],
    connections=[["hose1.port_a", "flowsensor1.port_b", "variabledisplacementpump1.port_a"],
                 ["hose1.port_b", "variabledisplacementpump1.port_b"],
                 ["volume1.port", "volume2.port", "flowsensor1.port_a"],
                 ["inertia1.flange_a", "variabledisplacementpump1.flange"],
                 ["inertia2.flange_a"]],
    inputs={"variabledisplacementpump1.swash_fraction": 1.0})



# Found by the slow run (hydraulic family): two nodes joined by an ideal flow sensor, one with
# a volume and two hoses, the other with a volume and a hose, fed by a flow source through a
# hose. der(hose2.p) was compiled as 3.32758e8 Pa/s against the naive 3.32775e8 (5e-5 off).
TWO_NODES_JOINED_BY_A_FLOW_SENSOR = CircuitSpec(
    parts=[Part(cls="Volume", name="volume1", params={"V": 0.001953125}),
           Part(cls="Volume", name="volume2", params={"V": 0.001953125}),
           Part(cls="Hose", name="hose1", params={"length": 1.0}),
           Part(cls="Hose", name="hose2", params={"length": 1.0}),
           Part(cls="Hose", name="hose3", params={"length": 1.0}),
           Part(cls="FlowSensor", name="flowsensor1", params={}),
           Part(cls="FlowSource", name="flowsource1", params={"flow": 0.001953125})],
    connections=[["volume1.port", "hose2.port_a", "hose3.port_a", "flowsensor1.port_a"],
                 ["volume2.port", "hose1.port_a", "flowsensor1.port_b"],
                 ["hose3.port_b", "flowsource1.port"]],
    inputs={})



# Found by the slow run (rotational family): a gear of ratio 195 between inertias and a
# constant speed source, so every torque is 0. The naive route gave 1.07e-6 N m at the
# gear: converged in its scaled residual (1e-13 of a row with the ratio in it) before its
# speed derivative was below 1e-9 rad/s^2; it now refines a few steps past convergence.
GEARED_INERTIAS_AT_A_PRESCRIBED_SPEED = CircuitSpec(
    parts=[Part(cls="Inertia", name="inertia1", params={"J": 6.028861400147856}),
           Part(cls="Inertia", name="inertia2", params={"J": 1.0}),
           Part(cls="IdealGear", name="idealgear1", params={"ratio": 195.25}),
           Part(cls="SpeedSource", name="speedsource1", params={"speed": 5.0}),
           Part(cls="Inertia", name="inertia3", params={"J": 1.0})],
    connections=[["inertia1.flange_a", "inertia2.flange_a", "idealgear1.flange_a"],
                 ["idealgear1.flange_b", "speedsource1.flange"],
                 ["inertia3.flange_a"]],
    inputs={})



# Found by the slow run (hydraulic family): a junction between two orifices fed by a flow
# source, the larger orifice to a volume at 19 MPa. An undamped Newton from the start
# values (0 Pa at the junction) did not converge; the compiled model's z now comes from
# simulate's own initialization.
ORIFICE_JUNCTION_FED_BY_A_FLOW_SOURCE = CircuitSpec(
    parts=[Part(cls="Tank", name="tank1", params={}),
           Part(cls="Tank", name="tank2", params={}),
           Part(cls="Volume", name="volume1", params={"V": 0.001953125}),
           Part(cls="Orifice", name="orifice1", params={"area": 2e-05}),
           Part(cls="Orifice", name="orifice2", params={"area": 1e-06}),
           Part(cls="FlowSource", name="flowsource1", params={"flow": 0.0001})],
    connections=[["tank1.port", "orifice2.port_b"], ["tank2.port"],
                 ["volume1.port", "orifice1.port_a"],
                 ["orifice1.port_b", "orifice2.port_a", "flowsource1.port"]],
    inputs={})


# Found by the default run once the generator drew gears wired backwards (rotational family):
# an inertia behind two gears of ratios 72 and 63 in series on a fixed support, so that every
# speed and torque is 0. The naive route's uniqueness check took a direction its derivative
# array determines (singular value 1e-10 of the largest) for a null direction and refused
# the circuit; its rank now follows the solver's own cut-off.
GEARS_IN_SERIES_ON_A_FIXED_SUPPORT = CircuitSpec(
    parts=[Part(cls="IdealGear", name="idealgear1", params={"ratio": 63.0}),
           Part(cls="IdealGear", name="idealgear2", params={"ratio": 72.0}),
           Part(cls="Inertia", name="inertia1", params={"J": 10.0}),
           Part(cls="Fixed", name="fixed1", params={})],
    connections=[["idealgear1.flange_a", "idealgear2.flange_b"],
                 ["idealgear2.flange_a", "inertia1.flange_a"],
                 ["idealgear1.flange_b", "fixed1.flange"]],
    inputs={})


FINDINGS = {
    "circulating pump behind a flow sensor": CIRCULATING_PUMP_BEHIND_A_SENSOR,
    "two nodes joined by a flow sensor": TWO_NODES_JOINED_BY_A_FLOW_SENSOR,
    "geared inertias at a prescribed speed": GEARED_INERTIAS_AT_A_PRESCRIBED_SPEED,
    "orifice junction fed by a flow source": ORIFICE_JUNCTION_FED_BY_A_FLOW_SOURCE,
    "gears in series on a fixed support": GEARS_IN_SERIES_ON_A_FIXED_SUPPORT,
}


@pytest.mark.parametrize("finding", list(FINDINGS))
def test_finding_now_agrees_with_the_naive_route(finding):
    check(FINDINGS[finding], np.random.default_rng(0), 2, Tally())


# Found by the steady-state differential test (test_differential_analysis.py): a volume on
# its own, whose derivative vanishes at any pressure. steady_state passed the structurally
# singular system to CasADi's rootfinder, which refused it with a RuntimeError naming no
# variable; it is now a SteadyStateError naming the state and the way to hold it.
def test_steady_state_of_an_undetermined_state_names_it():
    system = System("lone_volume")
    system.add(lib.Volume("volume1"))
    system.add(lib.Plug("plug"))
    system.connect(system.volume1.port, system.plug.port)
    with pytest.raises(SteadyStateError, match=r"no equation determines volume1\.p .*"
                                               r"hold=\['volume1\.p'\]"):
        steady_state(system)
    # Held, the pressure stays at its guess: der(p) = 0 holds for any p.
    held = steady_state(system, hold=["volume1.p"], guess={"volume1.p": 5e6})
    assert held["volume1.p"] == 5e6
