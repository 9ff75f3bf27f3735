"""`hydrocomp.steady_state` on the swing plant: the pump swash fraction freed to hold the
motor speed, checked against an independent route, a long simulation to rest."""

from __future__ import annotations

import pytest

from hydrocomp import SteadyStateError, compile, simulate, steady_state
from hydrocomp.library.excavator import swing_plant
from hydrocomp.library.swing_plants import OperatingRange, point_parameters

#: (motor speed [rpm], load torque [N m], oil temperature [C], motor fraction): corners and
#: the centre of the robust study's operating range (swing_plants.OperatingRange).
POINTS = [(600, 0, 40, 0.9), (600, 200, 80, 1.0), (1000, 100, 60, 0.95),
          (1400, 0, 80, 1.0), (1400, 200, 40, 0.9)]


@pytest.fixture(scope="module")
def plant():
    return compile(swing_plant("variable"))


def solve(plant, point):
    return steady_state(
        plant, inputs={"load.torque_input": point.load_torque,
                       "motor.swash_fraction": point.motor_fraction},
        parameters=point_parameters(point, "variable"), free=["pump.swash_fraction"],
        targets={"inertia.w": point.motor_speed}, hold=["swing_angle.phi"],
        guess={"pump.swash_fraction": 0.5, "hose.p": 5e6})


@pytest.mark.parametrize("levels", POINTS)
def test_steady_state_is_where_a_long_simulation_comes_to_rest(plant, levels):
    point = OperatingRange().point(*levels)
    ss = solve(plant, point)
    assert ss["inertia.w"] == pytest.approx(point.motor_speed, rel=1e-12)
    # From half the pressure and speed, with the found swash held: the transient of the
    # hose and the inertia has died out long before 60 s.
    res = simulate(plant, 60.0, dt=1.0, inputs=ss.inputs, parameters=ss.parameters,
                   initial={"hose.p": 0.5 * ss["hose.p"], "inertia.w": 0.5 * ss["inertia.w"]},
                   rtol=1e-10, atol=1e-12)
    assert res.final("inertia.w") == pytest.approx(ss["inertia.w"], rel=1e-6)
    assert res.final("hose.p") == pytest.approx(ss["hose.p"], rel=1e-6, abs=1.0)


def test_unreachable_speed_names_the_free_input_and_its_range(plant):
    # 4000 rpm at the motor needs more flow than the pump delivers at full swash.
    point = OperatingRange().point(4000, 100, 60, 1.0)
    with pytest.raises(SteadyStateError, match="pump.swash_fraction.*outside \\[0, 1\\]"):
        solve(plant, point)
