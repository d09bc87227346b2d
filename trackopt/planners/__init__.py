"""Geometric planners that seed the OCP (DESIGN §8): ``plan`` (slope-aware: the lattice search of
``lattice`` by default, or an OMPL planner),
``seed`` (path -> time-parametrised ``InitialGuess``), ``seed_guess`` (both, for the solver).

OMPL is imported only when a plan is made, so ``import trackopt.planners`` stays cheap.
"""

from .ompl_planner import PLANNERS, SPACES, GeometricPath, PlanningError, plan
from .seed import plan_and_seed, seed, seed_guess

__all__ = ["GeometricPath", "PLANNERS", "PlanningError", "SPACES", "plan", "plan_and_seed", "seed",
           "seed_guess"]
