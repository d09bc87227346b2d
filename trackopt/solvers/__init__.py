"""Solving a ``trackopt.Problem``: ``solve(problem, guess=None, transcription=None, seeder=None)
-> Result``.

The transcription is a strategy object (``Collocation(intervals=..., degree=...)``; rockit style;
``TransientCollocation`` when the problem's ``[model]`` says ``type = "transient"``); the initial
guess is pluggable (an ``InitialGuess``; default: ``default_guess``), and so is the seeding: a
``seeder`` is a callable ``seeder(problem, planner=name) -> (path, InitialGuess)`` (``path`` with
a ``to_dict()``), such as ``trackopt.planners.plan_and_seed``, which ``trackopt.solve`` hands in.
With a seeder, a problem with a ``[seed]`` table (and a DEM problem without one) is started from
the planned seed; when a quasi-steady seeded solve does not end optimal, or a planner finds no
path, the next start is tried: after a lattice seed the OMPL RRT* seed (``FALLBACK_SEEDS``), then
the default guess. Without a seeder those problems start from the default guess (the solvers
import nothing of the planners, which sit above them). Hopeless problems (a start or goal state
that breaks a limit, a climb no heading can hold) are answered "infeasible" before any NLP is
built.
"""

from __future__ import annotations

from collections.abc import Callable

from .. import progress
from ..problem import Problem, seed_label
from ..result import Result
from ..terrain import ElevationGrid
from .collocation import Collocation
from .feasibility import critical_heading, hopeless
from .guess import InitialGuess, default_guess, hermite_guess, switchback_guess
from .postprocess import hopeless_result

__all__ = ["solve", "Collocation", "InitialGuess", "default_guess", "hermite_guess",
           "switchback_guess", "critical_heading", "FALLBACK_SEEDS"]

#: A seeding strategy: ``seeder(problem, planner=name) -> (path, InitialGuess)``.
Seeder = Callable[..., tuple]


def _transcription_for(problem):
    if problem.model.type == "transient":
        # the 3-DOF transient dynamics (warm-started from the quasi-steady solution)
        from .transient_collocation import TransientCollocation

        return TransientCollocation()
    if problem.solver.transcription == "collocation":
        return Collocation()
    raise ValueError(f"solver.transcription = {problem.solver.transcription!r} is not known")


def _seed(seeder, problem, planner):
    """(guess or None, why not, seed path as a plain dict or None)."""
    progress.current().stage("seed planning", f"the {seed_label(planner)}")
    try:
        path, guess = seeder(problem, planner=planner)
    except Exception as exc:  # noqa: BLE001 - a failed seed falls back, and says why
        return None, f"seed planning failed ({type(exc).__name__}: {exc})", None
    return guess, "", path.to_dict()


#: Starts tried after the requested seed when a seeded quasi-steady solve does not end optimal
#: (then the default guess): on the 20 Jacksboro benchmark pairs the lattice-seeded solve failed
#: on one (pair 12) that the RRT* seed solved.
FALLBACK_SEEDS = {"lattice": ("rrtstar",)}


def _seeded_by_default(problem) -> bool:
    """DEM problems are seeded unless told otherwise: a straight line over real ground rarely
    starts IPOPT anywhere useful."""
    return problem.seed is None and isinstance(problem.terrain, ElevationGrid)


def solve(problem: Problem, guess: InitialGuess | None = None, transcription=None,
          seeder: Seeder | None = None) -> Result:
    """Solve a traverse problem; returns a ``trackopt.Result`` (never raises on an infeasible or
    failed solve; raises ``ValueError`` on bad arguments). ``seeder``: the seeding strategy
    (module docstring); None: no planned seeds."""
    if not isinstance(problem, Problem):
        raise ValueError(f"solve: problem must be a trackopt.Problem, got {type(problem).__name__}")
    if guess is not None and not isinstance(guess, InitialGuess):
        raise ValueError(f"solve: guess must be a trackopt.solvers.InitialGuess, got "
                         f"{type(guess).__name__}")
    if transcription is None:
        transcription = _transcription_for(problem)
    if not hasattr(transcription, "solve"):
        raise ValueError("solve: transcription must be a transcription object such as Collocation()")
    if seeder is not None and not callable(seeder):
        raise ValueError(f"solve: seeder must be callable (problem, planner=...) -> (path, guess), "
                         f"got {type(seeder).__name__}")
    why = hopeless(problem)
    if why is not None:
        return hopeless_result(problem, why)
    wants_seed = problem.seed is not None or _seeded_by_default(problem)
    if (guess is None and problem.solver.starts != 1 and problem.model.type == "quasi_steady"
            and not wants_seed):
        from .multistart import auto_starts, multistart

        k = auto_starts(problem) if problem.solver.starts == "auto" else problem.solver.starts
        if k > 1:
            return multistart(problem, k, transcription)
    if guess is not None or not wants_seed:
        return transcription.solve(problem, guess if guess is not None else default_guess(problem))
    if seeder is None:
        result = transcription.solve(problem, default_guess(problem))
        return result.replace(seed_note="no seeder given (trackopt.solvers.solve without "
                                        "seeder=; trackopt.solve plans one): default guess used")
    # the seeded starts in turn, then the default guess: a seed that leads IPOPT astray (or a
    # planner that finds no path) is no proof; the transient model is not retried after a solve,
    # whose failures already take many minutes
    first = problem.seed.planner if problem.seed is not None else "lattice"
    retry = problem.model.type == "quasi_steady"
    notes, result, seed_path = [], None, None
    for planner in (first, *FALLBACK_SEEDS.get(first, ()), None):
        if planner is None:
            guess, path, label = default_guess(problem), None, "the default guess"
            if result is None:
                notes.append("default guess used")
        else:
            label = f"the {seed_label(planner)}"
            guess, why, path = _seed(seeder, problem, planner)
            if guess is None:
                notes.append(f"{label} could not be made: {why}")
                continue
        attempt = transcription.solve(problem, guess)
        if result is None:
            result, seed_path = attempt, path
        elif attempt.status == "optimal":
            notes.append(f"fell back to {label}, which solved it")
            result, seed_path = attempt, path or seed_path
        if attempt.status == "optimal" or not retry:
            break
        notes.append(f"{label} ended {attempt.status} ({attempt.message[:120]})")
    # the seed path is drawn by Result.plot beside the optimised path
    return result.replace(seed_note="; ".join(notes), seed_path=seed_path)
