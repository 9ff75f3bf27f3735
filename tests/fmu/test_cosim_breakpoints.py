"""Time-table breakpoints strictly inside one co-simulation communication step.

A free inertia J is driven by three torque tables that change only inside the step
[0, H], H = 1 s: a 5 ms pulse, a step and a ramp. Their integrals give the speed and the
angle at the end of the step in closed form. A co-simulation FMU that integrates across
the step without stopping at the breakpoints (the one-step integrators of the wrapper
choose their own steps, and a 60 ms pulse fits between two of them) misses the pulse or
smears the step; the FMU must land on each breakpoint exactly.
"""

from __future__ import annotations

import numpy as np
import pytest

from hydrocomp.component import System, TimeTable
from hydrocomp.components import AngleSensor, Inertia, TorqueSource

from .conftest import Instance

J = 2.0  # kg m^2
H = 1.0  # s, one communication step
# A positive table value is a load (TorqueSource), so the tables are negative to drive.
# The pulse comes when everything else is constant, so that the speed is a straight line and
# an error-controlled integrator takes one long step over it unless it stops at its edges.
PULSE = (0.71, 0.715, 200.0)  # from, to [s], torque [N m]
STEP = (0.3, 20.0)  # at [s], torque afterwards [N m]
RAMP = (0.1, 0.5, 30.0)  # from, to [s], torque reached (held afterwards) [N m]


def driven_inertia() -> System:
    s = System("kicked_inertia")
    t1, t2, pulse = PULSE
    t_step, step = STEP
    r1, r2, ramp = RAMP
    s.add(
        TorqueSource("pulse", table=TimeTable([0.0, t1, t2], [0.0, -pulse, 0.0], "hold")),
        TorqueSource("step", table=TimeTable([0.0, t_step], [0.0, -step], "hold")),
        TorqueSource("ramp", table=TimeTable([0.0, r1, r2], [0.0, 0.0, -ramp], "linear")),
        Inertia("shaft", J=J),
        AngleSensor("angle"),
    )
    s.connect(s.pulse.flange, s.step.flange, s.shaft.flange_a)
    s.connect(s.ramp.flange, s.angle.flange, s.shaft.flange_b)
    return s


def closed_form(t: float) -> tuple[float, float]:
    """Speed [rad/s] and angle [rad] at time t <= H from rest: J w' = sum of the torques,
    integrated once and twice by hand, piece by piece."""
    t1, t2, pulse = PULSE
    t_step, step = STEP
    r1, r2, ramp = RAMP

    def pulse_integrals(t):
        a, b = min(max(t, t1), t2), t
        # torque integral; angle integral of (torque integral)
        first = pulse * (a - t1)
        second = pulse * (a - t1) ** 2 / 2 + pulse * (t2 - t1) * max(b - t2, 0.0)
        return first, second

    def step_integrals(t):
        d = max(t - t_step, 0.0)
        return step * d, step * d**2 / 2

    def ramp_integrals(t):
        slope = ramp / (r2 - r1)
        a = min(max(t, r1), r2) - r1
        d = max(t - r2, 0.0)
        first = slope * a**2 / 2 + ramp * d
        second = slope * a**3 / 6 + slope * (r2 - r1) ** 2 / 2 * d + ramp * d**2 / 2
        return first, second

    parts = [pulse_integrals(t), step_integrals(t), ramp_integrals(t)]
    return sum(p[0] for p in parts) / J, sum(p[1] for p in parts) / J


def test_closed_form_against_simulate():
    """The hand integration is checked once against the kernel's simulator (CVODES with a
    restart at every breakpoint) on a fine grid."""
    from hydrocomp.simulate import simulate

    res = simulate(driven_inertia(), t=np.linspace(0.0, H, 101), rtol=1e-10,
                   atol=1e-12)
    for k in (20, 30, 45, 60, 71, 72, 80, 100):
        w, phi = closed_form(res.t[k])
        assert res["shaft.w"][k] == pytest.approx(w, rel=1e-7, abs=1e-10)
        assert res["angle.phi"][k] == pytest.approx(phi, rel=1e-7, abs=1e-10)


@pytest.fixture(scope="module")
def model():
    return driven_inertia().compile()


@pytest.mark.parametrize("scheme", ["rosenbrock", "dopri5"])
@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_breakpoints_inside_one_step_are_not_missed(model, export_cache, scheme,
                                                    fmi_version):
    path = export_cache(model, "kicked", fmi_version, "cs", scheme=scheme, tolerance=1e-8)
    inst = Instance(path, "cs")
    inst.initialize()
    inst.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=H)
    w, phi = inst.get("shaft.w", "angle.phi")
    inst.free()
    w_exact, phi_exact = closed_form(H)
    # pulse 1 N m s, step 14 N m s, ramp 6 + 15 N m s: without the pulse 2.8 % lower
    assert w_exact == pytest.approx((1.0 + 14.0 + 21.0) / J)
    # measured at tolerance 1e-8: 3e-7 to 1e-6 (the error shrinks with the tolerance,
    # 1e-3 to 8e-3 at 1e-4, 3e-9 to 5e-9 at 1e-10)
    assert w == pytest.approx(w_exact, rel=5e-6)
    assert phi == pytest.approx(phi_exact, rel=5e-6)
