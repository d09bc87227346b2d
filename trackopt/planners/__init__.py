"""Geometric planners that seed the OCP: ``plan`` (slope-aware: the lattice search of ``lattice``
by default, or an OMPL planner; the facade of ``facade``), ``seed`` (path -> time-parametrised
``InitialGuess``), ``plan_and_seed`` / ``seed_guess`` (both; ``plan_and_seed`` is the seeding
strategy ``trackopt.solve`` hands to the solvers).

Modules: ``base`` (path, error, validity, cost, shortcut), ``lattice`` and ``ompl_planner`` (the
backends, importing only ``base``), ``turn_drive_turn`` (the OMPL polyline motion model),
``facade`` (``plan``), ``seed``. OMPL is imported only when an OMPL plan is made, so
``import trackopt.planners`` stays cheap.
"""

from .base import GeometricPath, PlanningError
from .facade import PLANNERS, SPACES, plan
from .seed import plan_and_seed, seed, seed_guess

__all__ = ["GeometricPath", "PLANNERS", "PlanningError", "SPACES", "plan", "plan_and_seed", "seed",
           "seed_guess"]
