"""The component library: fluids, efficiency laws, machines, lines, mechanics and sources.

| module       | contents                                                                |
|--------------|-------------------------------------------------------------------------|
| `fluids`     | bulk modulus, density and viscosity of oil; `Oil`, `MINERAL_OIL_10W`     |
| `efficiency` | efficiency laws, their `Regularization`, `fit_efficiency_coefficients`   |
| `machines`   | `VariableDisplacementPump`, `VariableDisplacementMotor`, `FixedDisplacementMotor` |
|              | `OverCenterPump`, `OverCenterMotor`, `FourQuadrantMotor`, `ChargePump`  |
| `valves`     | `CrossPortRelief`, `FlushingValve`, `ProportionalDirectionalValve`      |
| `accumulators` | `GasAccumulator`                                                      |
| `lines`      | `Hose`, `Volume`, `LaminarLeakage`, `Orifice`, valves, `Tank`, `Plug`, sensors |
| `mechanics`  | `Inertia`, `Damper`, `IdealGear`, `Fixed`, `FreeEnd`, mechanical sensors |
| `sources`    | `SpeedSource`, `TorqueSource`, `FlowSource`, signal blocks               |
| `translational` | `Mass`, `Spring`, `TranslationalDamper`, `SpringDamper`, sources, sensors |
| `cylinders`  | `DoubleActingCylinder`                                                  |
| `prime_movers` | `DieselEngine`, `ElectricMotor`                                       |
| `utils`      | partial components and smoothing helpers                                |
"""

from .accumulators import GasAccumulator
from .control import PID, FirstOrder, Gain, Saturation, StateSpaceController
from .control_tables import LookupTable2D
from .cylinders import DoubleActingCylinder
from .efficiency import (
    DEFAULT_REGULARIZATION,
    FOUR_QUADRANT_LAW,
    THESIS_MOTOR_LAW,
    THESIS_PUMP_LAW,
    ConstantEfficiency,
    EfficiencyFit,
    EfficiencyLaw,
    EfficiencyPoint,
    FiveCoefficientLaw,
    FourQuadrantLossLaw,
    IdealEfficiency,
    LinearLossLaw,
    MachineLossLaw,
    Regularization,
    SwashExponents,
    TabulatedEfficiency,
    fit_efficiency_coefficients,
)
from .fluids import (
    MINERAL_OIL_10W,
    Oil,
    air_compliance,
    celsius,
    effective_bulk_modulus,
    hose_wall_bulk_modulus,
    liquid_bulk_modulus,
    liquid_density,
    walther_constants,
    walther_viscosity,
)
from .lines import (
    CheckValve,
    FlowSensor,
    Hose,
    LaminarLeakage,
    Orifice,
    Plug,
    PressureSensor,
    PressureSource,
    ReliefValve,
    Tank,
    Volume,
)
from .machines import (
    THESIS_DISPLACEMENT,
    ChargePump,
    FixedDisplacementMotor,
    FourQuadrantMotor,
    OverCenterMotor,
    OverCenterPump,
    VariableDisplacementMotor,
    VariableDisplacementPump,
)
from .mechanics import (
    AngleSensor,
    Damper,
    Fixed,
    FreeEnd,
    IdealGear,
    Inertia,
    PowerSensor,
    SpeedSensor,
    TorqueSensor,
)
from .prime_movers import DieselEngine, ElectricMotor
from .sources import (
    Constant,
    FlowSource,
    Integrator,
    SpeedSource,
    TableSource,
    TorqueSource,
)
from .translational import (
    FixedPosition,
    ForceSensor,
    ForceSource,
    Mass,
    PositionSensor,
    PositionSource,
    Spring,
    SpringDamper,
    TranslationalDamper,
    VelocitySensor,
)
from .valves import CrossPortRelief, FlushingValve, ProportionalDirectionalValve

__all__ = [
    "DieselEngine", "DoubleActingCylinder", "ElectricMotor", "FixedPosition", "ForceSensor",
    "ForceSource", "Mass", "PositionSensor", "PositionSource", "Spring", "SpringDamper",
    "TranslationalDamper", "VelocitySensor",
    "ChargePump", "CrossPortRelief", "FOUR_QUADRANT_LAW", "FlushingValve",
    "FourQuadrantLossLaw", "FourQuadrantMotor", "GasAccumulator", "MachineLossLaw",
    "OverCenterMotor", "OverCenterPump", "ProportionalDirectionalValve",
    "CheckValve", "PID", "FirstOrder", "FreeEnd", "Gain", "LookupTable2D", "Plug",
    "Saturation", "StateSpaceController",
    "DEFAULT_REGULARIZATION", "MINERAL_OIL_10W", "THESIS_DISPLACEMENT", "THESIS_MOTOR_LAW",
    "THESIS_PUMP_LAW", "AngleSensor", "Constant", "ConstantEfficiency", "Damper",
    "EfficiencyFit", "EfficiencyLaw", "EfficiencyPoint", "FiveCoefficientLaw", "Fixed",
    "FixedDisplacementMotor", "FlowSensor", "FlowSource", "Hose", "IdealEfficiency",
    "IdealGear", "Inertia", "Integrator", "LaminarLeakage", "LinearLossLaw", "Oil", "Orifice",
    "PowerSensor", "PressureSensor", "PressureSource", "Regularization", "ReliefValve",
    "SpeedSensor", "SpeedSource", "SwashExponents", "TableSource", "Tank",
    "TabulatedEfficiency", "TorqueSensor", "TorqueSource", "VariableDisplacementMotor",
    "VariableDisplacementPump", "Volume", "air_compliance", "celsius", "effective_bulk_modulus",
    "fit_efficiency_coefficients", "hose_wall_bulk_modulus", "liquid_bulk_modulus",
    "liquid_density", "walther_constants", "walther_viscosity",
]
