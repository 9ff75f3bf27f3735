"""Circuits on which the differential test (test_differential.py) found the compiled model
and the naive route to disagree, kept as they were printed, as regression tests.

Both came from the symbolic solve of the linear block of a merged node: CasADi's `solve`
(Gram-Schmidt QR, no pivoting) kept about five digits of it. The block is now solved by
Gaussian elimination with pivots chosen at several reference points
(`hydrocomp.model._solve_linear_block`).
"""

from __future__ import annotations

import numpy as np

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


def test_circulating_pump_behind_a_flow_sensor():
    check(CIRCULATING_PUMP_BEHIND_A_SENSOR, np.random.default_rng(0), 2, Tally())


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


def test_two_nodes_joined_by_a_flow_sensor():
    check(TWO_NODES_JOINED_BY_A_FLOW_SENSOR, np.random.default_rng(0), 2, Tally())
