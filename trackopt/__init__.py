"""trackopt: how a tracked (skid-steered) vehicle can move on slopes and soft soil, and the best
way to do it.

Layers: ``trackopt.models`` (force models) -> problems -> solvers -> planners -> studies -> CLI.
Conventions and units: SI everywhere, angles in radians (DESIGN §2; see README).
"""

from .constants import GRAVITY
from .models.lateral import EmpiricalLateral, lateral_resistance_coefficient
from .models.steady_state import (SteadyStateResult, steady_state, steady_state_expressions,
                                  steady_state_function)
from .models.terramechanics import (aerodynamic_resistance, bulldozing_resistance,
                                    compaction_resistance, grade_resistance, max_tractive_effort,
                                    rolling_resistance, shear_stress, sinkage, slip_for_thrust,
                                    sprocket_rim_speed, thrust, tractive_effort_budget)
from .params import Soil, Vehicle
from .presets import soils, vehicles

__version__ = "0.1.0"

__all__ = [
    "GRAVITY", "Soil", "Vehicle", "soils", "vehicles",
    "steady_state", "steady_state_expressions", "steady_state_function", "SteadyStateResult",
    "EmpiricalLateral", "lateral_resistance_coefficient",
    "aerodynamic_resistance", "bulldozing_resistance", "compaction_resistance", "grade_resistance",
    "max_tractive_effort", "rolling_resistance", "shear_stress", "sinkage", "slip_for_thrust",
    "sprocket_rim_speed", "thrust", "tractive_effort_budget",
]
