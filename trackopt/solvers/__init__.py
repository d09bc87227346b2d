"""Solving a ``trackopt.Problem``: ``solve(problem, guess=None, transcription=None) -> Result``.

The transcription is a strategy object (``Collocation(intervals=..., degree=...)``; rockit style;
``TransientCollocation`` when the problem's ``[model]`` says ``type = "transient"``);
the initial guess is pluggable (an ``InitialGuess``; default: ``default_guess``, or the planned seed
(lattice or OMPL) of ``trackopt.planners.seed_guess`` when the problem has a ``[seed]`` table and that module
exists; when a quasi-steady seeded solve does not end optimal, the OMPL RRT* seed (after a
lattice seed) and the default guess are tried in turn). Hopeless problems (a start or goal state that breaks a limit, a climb no heading can hold)
are answered "infeasible" before any NLP is built.
"""

from __future__ import annotations

import importlib

from .collocation import Collocation
from .feasibility import critical_heading, hopeless
from .guess import InitialGuess, default_guess, hermite_guess, switchback_guess

__all__ = ["solve", "Collocation", "InitialGuess", "default_guess", "hermite_guess",
           "switchback_guess", "critical_heading"]


def _transcription_for(problem):
    if problem.model.type == "transient":
        # the 3-DOF transient dynamics (warm-started from the quasi-steady solution)
        from .transient_collocation import TransientCollocation

        return TransientCollocation()
    if problem.solver.transcription == "collocation":
        return Collocation()
    raise ValueError(f"solver.transcription = {problem.solver.transcription!r} is not known")


def _seed(problem, **plan_options):
    """(guess or None, note, seed path as a plain dict or None)."""
    try:
        planners = importlib.import_module("trackopt.planners")
    except ImportError:
        return None, "no OMPL seeder installed (trackopt.planners missing): default guess used", None

    fn = getattr(planners, "plan_and_seed", None)
    if fn is None:
        return None, "trackopt.planners has no plan_and_seed: default guess used", None
    try:
        path, guess = fn(problem, **plan_options)
    except Exception as exc:  # noqa: BLE001 - a failed seed falls back, and says why
        return None, f"seed planning failed ({type(exc).__name__}: {exc}): default guess used", None
    return guess, "", path.to_dict()


def _seeded_by_default(problem) -> bool:
    """DEM problems are seeded unless told otherwise: a straight line over real ground rarely
    starts IPOPT anywhere useful (issue 5; DESIGN §8)."""
    from ..terrain import ElevationGrid

    return problem.seed is None and isinstance(problem.terrain, ElevationGrid)


def solve(problem, guess=None, transcription=None):
    """Solve a traverse problem; returns a ``trackopt.Result`` (never raises on an infeasible or
    failed solve; raises ``ValueError`` on bad arguments)."""
    from ..problem import Problem
    from ..result import hopeless_result

    if not isinstance(problem, Problem):
        raise ValueError(f"solve: problem must be a trackopt.Problem, got {type(problem).__name__}")
    if guess is not None and not isinstance(guess, InitialGuess):
        raise ValueError(f"solve: guess must be a trackopt.solvers.InitialGuess, got "
                         f"{type(guess).__name__}")
    if transcription is None:
        transcription = _transcription_for(problem)
    if not hasattr(transcription, "solve"):
        raise ValueError("solve: transcription must be a transcription object such as Collocation()")
    why = hopeless(problem)
    if why is not None:
        return hopeless_result(problem, why)
    note, seed_path, seeded = "", None, False
    if guess is None and (problem.seed is not None or _seeded_by_default(problem)):
        guess, note, seed_path = _seed(problem)
        seeded = guess is not None
    if guess is None:
        guess = default_guess(problem)
    result = transcription.solve(problem, guess)
    if seeded and result.status != "optimal" and problem.model.type == "quasi_steady":
        # a seed that leads IPOPT astray is no proof: try the other starts too, in turn (on the 20
        # Jacksboro benchmark pairs the lattice-seeded solve failed on ones that the OMPL seed or
        # the straight start solved); not for the transient model, whose failed solves already
        # take many minutes
        planner = seed_path["planner"] if seed_path else ""
        others = [("the OMPL RRT* seed", "rrtstar")] if planner == "lattice" else []
        others.append(("the default guess", None))
        tried = []
        for label, alt_planner in others:
            if alt_planner is not None:
                alt_guess, alt_note, alt_path = _seed(problem, planner=alt_planner)
                if alt_guess is None:
                    tried.append(f"{label} could not be made ({alt_note})")
                    continue
            else:
                alt_guess, alt_path = default_guess(problem), None
            alt = transcription.solve(problem, alt_guess)
            if alt.status == "optimal":
                note = (f"the {planner or 'OMPL'}-seeded solve ended {result.status} "
                        f"({result.message[:120]}); " + "".join(f"{t}; " for t in tried)
                        + f"fell back to {label}, which solved it")
                result = alt
                seed_path = alt_path or seed_path
                break
            tried.append(f"{label} also ended {alt.status}")
        else:
            note = (note + "; " if note else "") + "; ".join(tried)
    if note:
        result.stats["seed_note"] = note
    if seed_path is not None:
        result.stats["seed_path"] = seed_path   # drawn by Result.plot beside the optimised path
    return result
