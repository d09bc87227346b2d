"""trackopt: how a tracked (skid-steered) vehicle can move on slopes and soft soil, and the best
way to do it.

Layers: ``trackopt.models`` (force models) -> terrain -> problems -> limits, results, file schemas
-> traversability -> solvers -> planners -> ``trackopt.solve`` (``pipeline``) -> studies -> CLI
(the README's "Layout"; ``tests/test_layers.py`` checks it).
Conventions and units: SI everywhere, angles in radians (docs/conventions.md; see README).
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

#: Names exported lazily (their modules import heavier parts: solvers, planners, dask).
_LAZY = {
    # terrain (docs/physics.md)
    "Plane": "trackopt.terrain", "Terrain": "trackopt.terrain",
    "terrain_from_spec": "trackopt.io.terrain_file", "ElevationGrid": "trackopt.terrain",
    "Hills": "trackopt.terrain", "Hill": "trackopt.terrain",
    "traversability_map": "trackopt.traversability", "heading_table": "trackopt.traversability",
    # OMPL seeds (docs/optimal-control.md)
    "plan": "trackopt.planners", "seed": "trackopt.planners", "GeometricPath": "trackopt.planners",
    # transient model (docs/physics.md)
    "simulate": "trackopt.simulation", "steady_turn": "trackopt.models.steady_turn",
    "understeer_parameter": "trackopt.models.steady_turn",
    "yaw_velocity_gain": "trackopt.models.steady_turn", "TurnResult": "trackopt.models.steady_turn",
    "ModelOptions": "trackopt.problem",
    "InitialGuess": "trackopt.solvers.guess", "Collocation": "trackopt.solvers.collocation",
    "TransientCollocation": "trackopt.solvers.transient_collocation",
    "critical_heading": "trackopt.limits",
    "SimulationResult": "trackopt.simulation",
    "Uniform": "trackopt.models.pressure", "Trapezoid": "trackopt.models.pressure",
    "DualTrapezoid": "trackopt.models.pressure",
    # optimal control (docs/optimal-control.md)
    "Problem": "trackopt.problem", "load_problem": "trackopt.io.problem_file",
    "Pose": "trackopt.problem", "Goal": "trackopt.problem", "Limits": "trackopt.problem",
    "Objective": "trackopt.problem", "SolverOptions": "trackopt.problem",
    "SeedOptions": "trackopt.problem", "Corridor": "trackopt.problem", "Obstacle": "trackopt.problem",
    "solve": "trackopt.pipeline", "Result": "trackopt.result",
    # fixed paths: the speed profile along a given route
    "drive_path": "trackopt.solvers.drive", "DriveResult": "trackopt.solvers.drive",
    "read_route": "trackopt.io.routes",
    # Wong's general theory for the lateral coefficient (Al-Milli et al. 2007, §III)
    "WongLateral": "trackopt.models.wong",
}


def __getattr__(name):
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'trackopt' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(mod), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))

__all__ = [
    "GRAVITY", "Soil", "Vehicle", "soils", "vehicles",
    "steady_state", "steady_state_expressions", "steady_state_function", "SteadyStateResult",
    "EmpiricalLateral", "lateral_resistance_coefficient",
    "aerodynamic_resistance", "bulldozing_resistance", "compaction_resistance", "grade_resistance",
    "max_tractive_effort", "rolling_resistance", "shear_stress", "sinkage", "slip_for_thrust",
    "sprocket_rim_speed", "thrust", "tractive_effort_budget",
]
