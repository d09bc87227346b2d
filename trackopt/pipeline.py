"""``trackopt.solve``: the solve of ``trackopt.solvers`` with the planners' seeding strategy
(``trackopt.planners.plan_and_seed``) handed in, so a problem with a ``[seed]`` table, or on a
DEM, starts from a planned seed. It sits above both: the solvers import nothing of the planners.
"""

from __future__ import annotations

from . import planners
from .problem import Problem
from .result import Result
from .solvers import Seeder
from .solvers import solve as _solve
from .solvers.guess import InitialGuess

__all__ = ["solve"]


def solve(problem: Problem, guess: InitialGuess | None = None, transcription=None,
          seeder: Seeder | None = None) -> Result:
    """Solve a traverse problem (``trackopt.solvers.solve``) seeded by ``seeder`` (default: the
    planners' ``plan_and_seed``, looked up at each call)."""
    return _solve(problem, guess, transcription,
                  seeder=planners.plan_and_seed if seeder is None else seeder)
