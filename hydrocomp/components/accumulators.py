"""Gas-charged (bladder or piston) hydraulic accumulators.

Pressures at ports are gauge pressures [Pa]; the gas law is written in absolute pressure,
gauge + 101325 Pa.
"""

from __future__ import annotations

import casadi as ca

from ..component import Component, Parameter, Rating, der
from ..errors import ParameterError
from ..ports import ABSOLUTE_ZERO_GAUGE, HydraulicPort
from .lines import _pressure_ratings, _rate_ports
from .utils import smooth_max


class GasAccumulator(Component):
    """A gas-charged accumulator: a gas volume precharged to `precharge_pressure`, which
    the oil compresses polytropically as it enters.

    With the absolute pressures P = p + p_atm and P0 = precharge_pressure + p_atm, the gas
    follows ``P0 V0^n = P_gas V_gas^n``: the fluid volume is ``V_f = V0 - V_gas =
    V0 (1 - (P0 / P_gas)^(1/n))``. Below the precharge the gas fills the shell and the
    accumulator holds no oil (its poppet closes); only the oil of its port (`dead_volume`)
    stays, compressible with `bulk_modulus`. The switch is smooth: the gas pressure is
    ``P_gas = smooth_max(P, P0, transition_width)``, so that V_f stays in [0, V0) at every
    pressure, without a kink.

    # Parameters
    - `precharge_pressure` [Pa]: gauge gas pressure with no oil (2 MPa, an assumption:
      below a closed circuit's charge pressure of some 2.5 MPa).
    - `gas_volume` [m^3]: V0, the gas volume at precharge, the accumulator's size (1 L).
    - `polytropic_exponent` [1]: n, in [1, 1.4]: 1 isothermal (slow), 1.4 adiabatic (fast,
      nitrogen) (1.4).
    - `dead_volume` [m^3]: oil volume of the port and poppet, > 0 (0.01 L).
    - `bulk_modulus` [Pa]: of the oil in the dead volume (1560 MPa, the oil's K0).
    - `transition_width` [Pa]: width of the rounded switch at the precharge (0.01 MPa).

    # Ratings (monitored, not parameters)
    - `min_fluid_fraction` [1]: below it the accumulator runs empty (0.02, an assumption:
      bladder makers keep some 10 % of the gas volume as oil at the lowest working pressure
      so that the bladder does not close the poppet; 2 % counts as empty).
    - `max_fluid_fraction` [1]: above it the accumulator bottoms out (0.75, an assumption:
      bladder datasheets limit the compression ratio P_max/P0 to 4, which is V_f/V0 = 0.75
      isothermally).
    - `rated_pressure` [Pa] (35 MPa), `peak_pressure` [Pa] (40 MPa), as `ReliefValve`.

    # Ports
    - `port`: HydraulicPort.

    # Variables
    - `p` [Pa]: gauge pressure, the state (start: keyword `p_start`, default the
      precharge pressure); `gas_pressure` [Pa] gauge; `fluid_volume` [m^3];
      `fluid_fraction` [1] = V_f / V0, in [0, 1], rated in [min, max]_fluid_fraction.

    # Equations
        P_gas = smooth_max(p + p_atm, P0, transition_width)
        V_f = V0 (1 - (P0 / P_gas)^(1/n))
        (dV_f/dp + dead_volume / bulk_modulus) der(p) = port.q,  port.p = p
    """

    precharge_pressure = Parameter(2.0e6, "Pa", "gauge precharge pressure of the gas",
                                   min=0.0, min_inclusive=False, typical=("1 bar", "1000 bar"),
                                   display_unit="bar")
    gas_volume = Parameter(1.0e-3, "m3", "gas volume at precharge", min=0.0,
                           min_inclusive=False, typical=("0.01 L", "1000 L"), display_unit="L")
    polytropic_exponent = Parameter(1.4, "1", "polytropic exponent of the gas", min=1.0,
                                    max=1.4)
    dead_volume = Parameter(1.0e-5, "m3", "oil volume of the port and poppet", min=0.0,
                            min_inclusive=False, typical=("0.0001 L", "100 L"),
                            display_unit="L")
    bulk_modulus = Parameter(1.56e9, "Pa", "bulk modulus of the oil in the dead volume",
                             min=0.0, min_inclusive=False, typical=("10 MPa", "500 GPa"),
                             display_unit="MPa")
    transition_width = Parameter(1.0e4, "Pa", "width of the rounded switch at the precharge",
                                 min=0.0, min_inclusive=False, display_unit="bar")
    min_fluid_fraction = Rating(
        0.02, "1", "fluid fraction below which the accumulator runs empty",
        source="assumption: bladder makers keep some 10 % of the gas volume as oil at the "
               "lowest working pressure; 2 % counts as empty")
    max_fluid_fraction = Rating(
        0.75, "1", "fluid fraction above which the accumulator bottoms out",
        source="assumption: bladder datasheets limit the compression ratio P_max/P0 to 4, "
               "V_f/V0 = 1 - 1/4 isothermally")
    rated_pressure, peak_pressure = _pressure_ratings("accumulator")

    def __init__(self, name: str | None = None, *, p_start: float | None = None,
                 **parameters: float) -> None:
        self.p_start = p_start
        super().__init__(name, **parameters)

    def build(self) -> None:
        self.port = HydraulicPort("fluid port")
        start = (self.parameter_value("precharge_pressure") if self.p_start is None
                 else float(self.p_start))
        p = self.variable("p", start=start, unit="Pa", nominal=1.0e7, min=-ABSOLUTE_ZERO_GAUGE,
                          description="gauge pressure at the port", display_unit="bar")
        P0 = self.precharge_pressure + ABSOLUTE_ZERO_GAUGE
        V0, n = self.gas_volume, self.polytropic_exponent
        P_gas = smooth_max(p + ABSOLUTE_ZERO_GAUGE, P0, self.transition_width)
        fluid = V0 * (1 - (P0 / P_gas) ** (1 / n))
        capacity = ca.jacobian(fluid, p) + self.dead_volume / self.bulk_modulus
        gas_pressure = self.variable("gas_pressure", unit="Pa", nominal=1.0e7, start=start,
                                     description="gauge pressure of the gas",
                                     display_unit="bar")
        fluid_volume = self.variable("fluid_volume", unit="m3", nominal=1.0e-3, min=0.0,
                                     description="oil volume in the shell", display_unit="L")
        fraction = self.variable("fluid_fraction", unit="1", min=0.0, max=1.0,
                                 description="oil volume over the gas volume at precharge")
        self.equations(
            self.port.p == p,
            gas_pressure == P_gas - ABSOLUTE_ZERO_GAUGE,
            fluid_volume == fluid,
            fraction == fluid / V0,
        )
        self.equation(capacity * der(p) == self.port.q,
                      label="(dV_f/dp + V_dead/K) der(p) = port.q")
        label = self.label()
        self.rate("fluid_fraction", low=self.rating("min_fluid_fraction"),
                  rating=f"minimum fluid fraction rating of {label} (run empty)")
        self.rate("fluid_fraction", high=self.rating("max_fluid_fraction"),
                  rating=f"maximum fluid fraction rating of {label} (bottomed out)")
        _rate_ports(self, ("port",))

    def check(self) -> None:
        low, high = self.rating("min_fluid_fraction"), self.rating("max_fluid_fraction")
        if not low < high <= 1.0:
            raise ParameterError(
                f"{self.label()}: rating 'min_fluid_fraction' = {low!r} [1] must be below "
                f"'max_fluid_fraction' = {high!r} [1], which is at most 1")


__all__ = ["GasAccumulator"]
