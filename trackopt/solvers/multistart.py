"""Multi-start of the quasi-steady OCP: solve from ``k`` different initial guesses and keep the best.

A traverse problem can have distinct local optima (a switchback with two legs or three, a path on
either side of an obstacle, a turn through one side of the slope or the other); IPOPT returns the
one nearest its start. ``multistart(problem, k)`` solves from the first ``k`` of ``start_guesses``
and returns the optimal result of least objective (energy, duration or the weighted sum, as the
problem asks), with every attempt recorded in ``stats["starts"]`` (label, status, objective value,
energy, duration, IPOPT iterations of every stage, ``iterations.iterations``: since round 8 with
the homotopy's stages, solve time) and the winner's index in ``stats["best_start"]``.

The guesses, in order (each one different in a way that can change which optimum IPOPT finds):

1. the default guess (``default_guess``: the Hermite curve, or a switchback on a climb too steep),
   solved as the default solve is (with the minimum-time first stage when the problem has it;
   the other starts go without it, ``_start_problems``);
2. the same path driven at half speed, 3. at the speed cap (the time grid over the path moves);
4. the other kind of default path (a switchback where the default is a Hermite curve, with one
   more leg where it is a switchback), when it can be made;
5. onwards: the default path bent sideways by half a sine of amplitude +-10, +-20 % of the
   start-goal distance (the other homotopy classes: around an obstacle on the other side).

Starts run in parallel processes, one per core the process may use (``os.sched_getaffinity``),
at most ``k`` and at most ``SolverOptions.workers`` when that is set (problem files:
``[solver] workers``; 1 = one after the other): the problem, the guesses and the transcription
are plain picklable values and every worker builds its own CasADi objects. They run one after
the other in this process instead when only one worker would be used, inside a daemonic process
(a Dask or multiprocessing worker may not have children), in a process that runs other threads
(the workers are forked, which copies one thread only: a lock another thread holds would never
be released in the child), where processes cannot be forked, or when the process pool cannot be
started; ``stats["start_workers"]`` says how many processes ran. Forked workers, not spawned
ones: a spawned worker re-imports the caller's main module, which breaks a script that calls
``trackopt.solve`` outside an ``if __name__ == "__main__":`` guard. The results are the same either
way (each start is an independent, deterministic solve). ``SolverOptions.starts`` (problem
files: ``[solver] starts = k``) makes ``trackopt.solve`` call this for ``k > 1``.

``SolverOptions.starts = "auto"`` (``[solver] starts = "auto"``) lets ``auto_starts`` choose ``k``
from the problem: ``AUTO_TURN_STARTS`` when the manoeuvre is a turn for the room it has (its
``turning_share``, the heading change at the curvature cap over the start-goal distance, at
least ``AUTO_TURN_SHARE``) and the objective is energy or weighted, else 1. The default stays 1:
on the held-out traverses the rule also picks turns, one of which no start solves
(``benchmarks/results/bench_starts.md``).
"""

from __future__ import annotations

import math
import multiprocessing
import os
import threading
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from .guess import InitialGuess, default_guess, switchback_guess
from .iterations import iterations
from .manoeuvre import AUTO_TURN_SHARE, heading_change, turning_share  # noqa: F401 (re-exported)

#: Sideways amplitudes of the bent starts, as fractions of the start-goal distance.
BEND_AMPLITUDES = (0.1, -0.1, 0.2, -0.2, 0.3, -0.3)

#: ``auto_starts``: starts of a turn. On the 16 random turns measured the best start was start 1,
#: 3, 4, 5, 6 or 7 (no one start wins: they differ in speed, path kind and side); the best of the
#: first 4 was 1.6-7.0 % above the best of 8 on four turns of seed 7, the best of the first 6
#: 1.1-1.5 % on two of seed 11. 8 costs 7-12 times the CPU of one start on them.
AUTO_TURN_STARTS = 8


def auto_starts(problem) -> int:
    """How many starts a quasi-steady solve with ``SolverOptions.starts = "auto"`` runs:
    ``AUTO_TURN_STARTS`` on a turn (``turning_share`` at least ``AUTO_TURN_SHARE``), 1
    otherwise, and 1 on a minimum-time problem: it has no minimum-time first stage to lead the
    default start astray, and its default was within 0.13 % of the best of 8 on the measured
    problems (the shipped steep climb, a held-out turn at turning share 0.21)."""
    if problem.objective.type == "time":
        return 1
    if turning_share(problem) >= AUTO_TURN_SHARE:
        return AUTO_TURN_STARTS
    return 1


def _rescaled(g: InitialGuess, factor: float, cap: float, label: str) -> InitialGuess:
    """The same path at ``factor`` times the speed (capped), re-timed."""
    v = np.clip(g.speed * factor, 1e-3, cap)
    ds = np.hypot(np.diff(g.x), np.diff(g.y))
    vm = 0.5 * (v[1:] + v[:-1])
    t = np.concatenate([[0.0], np.cumsum(ds / np.maximum(vm, 1e-3))])
    keep = np.concatenate([[True], np.diff(t) > 0])
    return InitialGuess(t=t[keep], x=g.x[keep], y=g.y[keep], yaw=g.yaw[keep], speed=v[keep],
                        curvature=g.curvature[keep], accel=np.zeros(int(keep.sum())),
                        note=f"{g.note}, {label}")


def _bent(problem, g: InitialGuess, amplitude: float) -> InitialGuess:
    """The path displaced sideways (normal to start->goal) by amplitude * dist * sin(pi s)."""
    from .guess import _from_path

    st, gl = problem.start, problem.goal
    dx, dy = gl.x - st.x, gl.y - st.y
    dist = math.hypot(dx, dy)
    nx, ny = -dy / dist, dx / dist
    s = np.linspace(0.0, 1.0, len(g.x))
    off = amplitude * dist * np.sin(math.pi * s)
    return _from_path(problem, g.x + off * nx, g.y + off * ny,
                      f"{g.note}, bent sideways by {100 * amplitude:+.0f} % of the distance")


def start_guesses(problem, k: int) -> list[InitialGuess]:
    """The first ``k`` initial guesses of the list in the module docstring (fewer when some
    cannot be made)."""
    from ..limits import critical_heading

    base = default_guess(problem)
    cap = problem.limits.speed_cap(problem.vehicle)
    out = [base, _rescaled(base, 0.5, cap, "at half speed"),
           _rescaled(base, 1e9, cap, "at the speed cap")]
    try:           # the other kind of path
        psi_c = critical_heading(problem, slope=float(np.median(problem.terrain.slope(base.x, base.y)
                                                                 + 0.0 * base.x)),
                                 speed=float(base.speed[0]))
        legs = 3 if base.note.startswith("switchback: 2") else 2
        if psi_c:
            out.append(switchback_guess(problem, min(psi_c + math.radians(3.0),
                                                     math.radians(89.0)), legs=legs))
    except ValueError:
        pass
    for a in BEND_AMPLITUDES:
        if len(out) >= k:
            break
        out.append(_bent(problem, base, a))
    return out[:k]


def _solve_start(transcription, problem, guess):
    """One start (a module-level function, so that a process pool can run it)."""
    return transcription.solve(problem, guess)


def _start_problems(problem, n):
    """The problem of each start: the first as given (the default solve), the others without
    the minimum-time first stage (``SolverOptions.homotopy``), which would lead the re-timed
    starts to the same minimum-time solution and so to the same optimum."""
    if n <= 1 or getattr(problem.solver, "homotopy", "none") == "none":
        return [problem] * n
    other = problem.with_options(homotopy="none")
    return [problem] + [other] * (n - 1)


def can_fork() -> bool:
    """True when this process may fork start workers (module docstring): not daemonic, no
    other thread running, and a platform that forks."""
    return (not multiprocessing.current_process().daemon and threading.active_count() == 1
            and "fork" in multiprocessing.get_all_start_methods())


def start_workers(problem, k: int) -> int:
    """How many processes a ``k``-start solve uses (module docstring)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:      # pragma: no cover - not on Linux
        cores = os.cpu_count() or 1
    cap = getattr(problem.solver, "workers", 0) or cores
    if not can_fork():
        return 1
    return max(1, min(k, cores, cap))


def _solve_all(problem, guesses, tr, workers):
    """Results of every start, in order; (results, workers actually used)."""
    problems = _start_problems(problem, len(guesses))
    if workers > 1:
        try:
            ctx = multiprocessing.get_context("fork")
            with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
                futures = [pool.submit(_solve_start, tr, q, g) for q, g in zip(problems, guesses)]
                return [f.result() for f in futures], workers
        except (OSError, RuntimeError, ValueError, ImportError, AttributeError, TypeError) as exc:
            # no pool here (or something that does not pickle): one after the other
            note = f"parallel starts unavailable ({type(exc).__name__}: {exc}); ran sequentially"
            results, _ = _solve_all(problem, guesses, tr, 1)
            results[0].stats["start_note"] = note
            return results, 1
    return [tr.solve(q, g) for q, g in zip(problems, guesses)], 1


def multistart(problem, k: int, transcription=None, workers: int | None = None):
    """Solve from ``k`` starts (``start_guesses``); returns the best optimal ``Result`` (or, when
    none is optimal, the first start's), with ``stats["starts"]``, ``stats["best_start"]`` and
    ``stats["start_workers"]``. ``workers``: processes to use (None: ``start_workers``)."""
    from .collocation import Collocation

    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise ValueError(f"multistart: k = {k!r}; accepted: an integer >= 1")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise ValueError(f"multistart: workers = {workers!r}; accepted: an integer >= 1")
    tr = transcription or Collocation()
    guesses = start_guesses(problem, k)
    if workers is None:
        n = start_workers(problem, len(guesses))
    else:
        n = min(workers, len(guesses)) if can_fork() else 1
    results, used = _solve_all(problem, guesses, tr, n)
    records = [dict(start=g.note, status=r.status, objective=problem.objective.value(r.energy, r.duration),
                    energy=r.energy, duration=r.duration, iterations=iterations(r),
                    solve_time=r.stats.get("solve_time"), solve_cpu=r.stats.get("solve_cpu"))
               for g, r in zip(guesses, results)]
    ok = [i for i, r in enumerate(results) if r.status == "optimal"]
    best = min(ok, key=lambda i: records[i]["objective"]) if ok else 0
    r = results[best]
    r.stats["starts"] = records
    r.stats["best_start"] = best
    r.stats["start_workers"] = used
    if "start_note" in results[0].stats:
        r.stats["start_note"] = results[0].stats["start_note"]
    return r

