"""Direct collocation of the traverse OCP on CasADi + IPOPT: the strategy object and its staged
solve (docs/optimal-control.md).

The transcription is a strategy object (rockit style): ``Collocation(intervals=100, degree=3)``
is handed to ``trackopt.solve(problem, transcription=...)``; the problem says what, this says how.

``Collocation.solve`` runs the staged pipeline: the homotopy (minimum time first, then the guided
stage with a yaw bound per interval, ``wants_homotopy``, ``guided_problem``), on a coarser grid
(``STAGE_FRACTION``) with the default stages as fallback (``STAGE_FALLBACK``), the grid sequence
(``grid_sequence``), the restarts at the iteration cap and on a DEM's stall (``DEM_STALL_ITER``),
and mesh refinement when the 5x finer re-check breaks a limit (``REFINE_MARGIN``).

The engine, bottom up (each module imports only those below it):

* ``ipopt_run``: the NLP builder ``_NLP`` and ``run_ipopt``;
* ``point_functions``: the SX functions of one point and their derivatives (compiled to C);
* ``transcription``: the NLP of one grid (``transcribe``: states, controls, rows, objective,
  regularisation, initial values) and its solve (``_solve``), the IPOPT options of a solve;
* ``collocation`` (this module): ``Collocation`` and the staged pipeline.

Each engine constant is defined in one of them, next to the code that reads it; the others read
it as ``module.NAME`` at call time, so that ``monkeypatch.setattr(module, "NAME", ...)`` and the
benchmarks' ``--variant NAME=JSON`` (``benchmarks/_cases.set_engine_constant``) reach the code.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .. import progress
from ..result import Refinement
from . import transcription
from .iterations import account as iterations_account
from .iterations import iterations
from .point_functions import _external_terrain
from .postprocess import CONVERGED
from .radau import lagrange_matrix, radau_tables

#: Radau points per interval when neither ``Collocation.degree`` nor the problem's
#: ``solver.degree`` says. Why degree 2 was tried (issue 13, round 8): degree 5 changed no
#: optimum (the error is the constant controls'), and 2 (points 1/3, 1) cuts each interval's
#: block by a quarter (the switchback's KKT 7197 -> 5437 at 80 intervals). Measured
#: (benchmarks/results/bench_convergence.md, run 7), 3 -> 2: IPOPT CPU per iteration of the
#: shipped six's final solves 12-35 % less (the switchback 10.9 -> 8.2 ms), but 1173 -> 1923
#: iterations (the minimum-time climb 109 -> 397), the six's IPOPT CPU 10.8 -> 13.4 s, whole
#: calls 15.2 -> 17.6 s (``bench_convergence.py --sections shipped``: 16.6 -> 22.6 s), and
#: worse optima at the shipped intervals: the minimum-time climb 366.5 -> 376.7 s (+2.8 %),
#: the switchback 15.83 -> 16.00 MJ (+1.1 %; the U-turn 57.6 -> 55.3 kJ, after a refinement
#: to 120 intervals); on the grid the climb 356.1 -> 384.2 s at 100
#: intervals (+7.9 %), the same at 400 (332.4 / 332.9), the switchback within 0.2 % at
#: 100-400 and failed at 50. Held out (``bench_heldout.py --variant DEFAULT_DEGREE=2``): seed 1
#: the same statuses, CPU 83.2 -> 58.1 s, the objective +5.5 % on one energy case, -1.5 to 0 %
#: elsewhere; seed 2 one optimal case failed (27 -> 46 s), one minimum-time case +1.95 %, CPU
#: 145.1 -> 136.8 s. Degree 1 failed the 5x re-check after its refinements on two of the six
#: (the minimum-time climb, the switchback). The worse optima are other local optima, not
#: degree 2's discretisation: degree 2 from degree 3's optimum (``WARM_OPTIONS``) stays there,
#: the climb 366.51 s, the switchback 15.82 MJ, in 28 and 39 iterations (and degree 3 from
#: degree 2's stays at 376.5 s, 16.03 MJ): the lower degree reaches a worse basin from the
#: default guess. Not adopted; ``DEFAULT_DEGREE = 2`` or ``[solver] degree = 2`` remain for a
#: user who measures it on their problem.
DEFAULT_DEGREE = 3


@dataclass(frozen=True)
class Collocation:
    """Radau direct collocation with ``intervals`` intervals of ``degree`` points (None: take the
    problem's solver options). ``ipopt`` adds/overrides IPOPT options."""

    intervals: int | None = None
    degree: int | None = None
    ipopt: tuple = ()

    def __post_init__(self):
        if self.intervals is not None and (isinstance(self.intervals, bool) or
                                           not isinstance(self.intervals, int) or
                                           not 2 <= self.intervals <= 5000):
            raise ValueError(f"Collocation.intervals = {self.intervals!r}; accepted: an integer in "
                             "[2, 5000]")
        if self.degree is not None and (not isinstance(self.degree, int) or not 1 <= self.degree <= 5):
            raise ValueError(f"Collocation.degree = {self.degree!r}; accepted: an integer in [1, 5]")

    def solve(self, problem, guess):
        """Transcribe and solve; returns a ``trackopt.Result``.

        Minimum time first (``wants_homotopy``): an energy or weighted problem is first solved
        for minimum time from ``guess`` on the first grid, and starts from that solution
        (``WARM_OPTIONS``); ``stats["homotopy"]`` records that stage, whose time the solve time
        includes. When it does not converge the energy problem starts from ``guess``. With
        ``STAGE_FRACTION`` (off by default, measured) both stages run on a coarser grid and the
        problem's grid starts from their solution re-sampled. Fallback (``STAGE_FALLBACK``): when
        the solve started from coarse or re-timed stages does not converge, the default stages
        (on the problem's grid, not re-timed) are solved and the problem again from theirs;
        ``stats["fallback"]`` says what was tried first and ``Result.refinements`` lists both
        attempts (the first's last ``then="fallback"``); the solve time covers both.

        Grid sequence: above ``SEQUENCE_ABOVE`` intervals the problem is first solved on half
        the intervals (recursively, ``grid_sequence``) and each finer grid starts from the
        coarser solution with ``WARM_OPTIONS`` and ``SEQUENCE_IPOPT`` (or from its variables
        and multipliers resampled: ``SEQUENCE_WARM``); ``Result.refinements`` lists the coarse solves
        (``then="refined"``). A coarse solve that does not converge leaves the finer grids to
        start from the last converged one (or the given guess).

        Restart: a solve that stops at ``max_iter`` is restarted on the same NLP from its last
        iterate, variables and multipliers (IPOPT's warm start, ``RESTART_OPTIONS``),
        ``problem.solver.restart`` times at most.

        Mesh refinement: when IPOPT converges but the re-check on the 5x finer grid finds a limit
        broken between the collocation points (terrain that changes faster than the grid, e.g.
        a DEM's cells), the problem is solved again on twice the intervals, warm-started from
        that solution (``problem.solver.refine`` times at most), keeping ``REFINE_MARGIN`` on
        every limit at the points (a Jacksboro benchmark pair broke side slide between points by
        0.0038 G at 60 intervals and still by 0.0011 G at 240: where a limit binds along a
        stretch the overshoot between points shrinks slowly with h); ````Result.refinements`` lists
        each attempt (intervals, status, iterations, solve time, worst fine-grid margin) and the
        solve time covers all of them.

        Turns (``TURN_PLAIN``, off by default, measured): an energy or weighted turn is also
        solved without the homotopy and the better optimum kept (``stats["plain"]``).
        """
        if not wants_plain(problem):
            return self._staged(problem, guess)
        if TURN_PLAIN == "instead":
            plain = self._plain(problem, guess, problem.solver.max_iter, restarts=None)
            if str(plain.status) == "optimal":
                return plain
            return self._with_plain(problem, guess, self._staged(problem, guess), plain)
        return self._with_plain(problem, guess, self._staged(problem, guess))

    def _plain(self, problem, guess, cap, restarts=0):
        """The solve of ``problem`` without the homotopy from ``guess``, at most ``cap``
        iterations and ``restarts`` restarts (None: the problem's) (``TURN_PLAIN``)."""
        N = self.intervals or problem.solver.intervals
        d = self.degree or problem.solver.degree or DEFAULT_DEGREE
        progress.current().stage("plain start", f"{N} intervals from the guess, without the "
                                                f"homotopy (a turn), at most {cap} iterations")
        plain = self._pipeline(problem.with_options(homotopy="none"), guess, N, d, False,
                               restarts=restarts, max_iter=cap).replace(problem=problem)
        plain.stats["plain_max_iter"] = int(cap)
        return plain

    def _with_plain(self, problem, guess, result, plain=None):
        """``result`` (the staged solve of a turn) or the solve of the problem without the
        homotopy from ``guess`` (``TURN_PLAIN``; ``plain``: that solve when it is done), whichever
        is optimal at the lower objective; ``stats["plain"]`` records the solve without the
        homotopy (status, objective, iterations, its cap, solve time, ``kept``: it is the Result;
        when kept, ``staged``: the staged solve's), and the solve time covers both."""
        budget = iterations(result)
        if plain is None:
            plain = self._plain(problem, guess, int(min(
                problem.solver.max_iter, max(TURN_PLAIN_MIN_ITER, TURN_PLAIN_ITER_FACTOR * budget))))
        cap = plain.stats.pop("plain_max_iter", None)
        record = dict(status=str(plain.status), return_status=plain.stats.get("return_status"),
                      objective=_objective_of(problem, plain), iterations=iterations(plain),
                      max_iter=cap, solve_time=float(plain.stats.get("solve_time", 0.0)))
        staged = dict(status=str(result.status), objective=_objective_of(problem, result),
                      iterations=budget, solve_time=float(result.stats.get("solve_time", 0.0)))
        better = (str(plain.status) == "optimal"
                  and (str(result.status) != "optimal"
                       or record["objective"] < staged["objective"]))
        total = record["solve_time"] + staged["solve_time"]
        if better:
            plain.stats["plain"] = dict(record, kept=True, staged=staged)
            plain.stats["solve_time"] = total
            return plain
        result.stats["plain"] = dict(record, kept=False)
        result.stats["solve_time"] = total
        return result

    def _staged(self, problem, guess):
        """The solve of ``solve`` but the plain start of a turn (``TURN_PLAIN``)."""
        N = self.intervals or problem.solver.intervals
        d = self.degree or problem.solver.degree or DEFAULT_DEGREE
        first = grid_sequence(N)[0]
        staged = wants_homotopy(problem) and (stage_intervals(first) != first or TIME_STAGE_RETIME)
        if not (staged and STAGE_FALLBACK):
            return self._pipeline(problem, guess, N, d, staged)
        tried = self._pipeline(problem, guess, N, d, True, restarts=STAGE_FALLBACK_RESTARTS,
                               max_iter=STAGE_FALLBACK_MAX_ITER)
        if tried.stats.get("return_status") in CONVERGED:
            return tried
        # the coarse / re-timed stages led the problem's grid astray: the default pipeline
        progress.current().stage("fallback", f"the stages on {first} intervals, not re-timed")
        h0 = tried.stats.get("homotopy") or {}
        before = list(tried.refinements or (_alone(tried),))
        cap = min(STAGE_FALLBACK_MAX_ITER or math.inf, problem.solver.max_iter)
        # the first try's minimum-time stage failed, so its solves started from the guess, and
        # none stopped at its cap: a fallback whose stage fails too would repeat them
        repeats = (FALLBACK_SKIP_REPEAT and h0.get("objective") == "time"
                   and not h0.get("converged") and all((a.iterations or 0) < cap for a in before))
        if repeats and h0.get("intervals") == first:
            # the fallback's minimum-time stage is the first try's (same grid, same guess)
            return self._repeated(problem, tried, before, None, first)
        result = self._pipeline(problem, guess, N, d, False,
                                refine=None if FALLBACK_REFINE else 0, stage_only=repeats)
        what = (f"first the stages on {h0.get('intervals')} intervals"
                + (" with the re-timed minimum-time path" if TIME_STAGE_RETIME else "")
                + f" ({tried.status}: {tried.stats.get('return_status')}), then the default stages")
        before[-1] = dataclasses.replace(before[-1], then="fallback")
        if isinstance(result, dict):        # (``stage_only``: the fallback's stage failed too)
            return self._repeated(problem, tried, before, result, first, what)
        after = list(result.refinements or (_alone(result),))
        result.stats["fallback"] = _fallback_record(tried, what, before)
        result.stats["solve_time"] = (float(result.stats.get("solve_time", 0.0))
                                      + float(tried.stats.get("solve_time", 0.0)))
        result = result.replace(refinements=tuple(before + after))
        if str(result.status) != "optimal":
            its, stages = iterations_account(result)
            skipped = ("; not refined: the fallback failed the 5x finer re-check too"
                       if result.stats.get("fine_grid_failed") and not FALLBACK_REFINE
                       and problem.solver.refine else "")
            result = result.replace(message=f"{result.message} (tried {what}; IPOPT iterations "
                                            f"{its} in all: {stages}{skipped})")
        return result

    def _repeated(self, problem, tried, before, homotopy, first, what=""):
        """The answer of a fallback that would repeat the first try's solves
        (``FALLBACK_SKIP_REPEAT``): the first try's Result, and a message that says so. With
        ``homotopy`` the fallback's minimum-time stage on ``first`` intervals ran and did not
        converge (recorded, the first try's attempts ``before`` then in ``stats["fallback"]``);
        without, that stage would be the first try's own (the same grid) and nothing ran."""
        if homotopy is None:
            result = tried
            why = (f"the fallback (the default stages) was not run: its minimum-time stage on "
                   f"{first} intervals is the first try's, which did not converge, and the rest "
                   f"would repeat the first try's solves from the same guess")
        else:
            stats = dict(tried.stats, homotopy=homotopy,
                         fallback=_fallback_record(tried, what, before, repeated=True))
            stats["solve_time"] = (float(tried.stats.get("solve_time", 0.0))
                                   + homotopy["solve_time"])
            result = tried.replace(stats=stats, refinements=tuple(before))
            why = (f"tried {what}: their minimum-time stage on {first} intervals did not converge "
                   f"either, so the rest would repeat the first try's solves from the same guess")
        its, stages = iterations_account(result)
        return result.replace(message=f"{tried.message} ({why}; IPOPT iterations {its} in all: "
                                      f"{stages})")

    def _pipeline(self, problem, guess, N, d, staged, restarts=None, max_iter=None, refine=None,
                  stage_only=False):
        """The solve of ``solve`` (its docstring): with ``staged`` the homotopy's stages on
        ``stage_intervals`` and the minimum-time path re-timed (``TIME_STAGE_RETIME``), else on
        the first grid and not re-timed; ``restarts``: the restarts at the iteration cap of the
        solves after the stages (None: ``problem.solver.restart``; mesh refinement keeps its
        own); ``max_iter``: their iteration cap (None: the problem's); ``refine``: the mesh
        refinements at most (None: ``problem.solver.refine``); ``stage_only``: when the
        minimum-time stage does not converge, return its record (a dict) instead of solving on."""
        cap = ({} if max_iter is None
               else {"max_iter": int(min(max_iter, problem.solver.max_iter))})
        history = []
        opts = dict(self.ipopt)
        levels = grid_sequence(N)
        homotopy = None
        reg = None          # the regularisation's scales of the first solve, kept by the others
        warm = None         # (guess, x0 and multipliers) of a warm release (``RELEASE_WARM``)
        if wants_homotopy(problem):
            # the stages' grid (coarser: ``STAGE_FRACTION``)
            ns = stage_intervals(levels[0]) if staged else levels[0]
            guided = guided_problem(problem, levels[0] / ns)
            if TIME_STAGE:
                guess, homotopy = self._time_first(guided or _per_interval(problem, levels[0] / ns),
                                                   guess, ns, d,
                                                   retime=staged and TIME_STAGE_RETIME)
            if not STAGE_GUIDED_COARSE:     # only the minimum-time stage on the coarse grid
                ns = levels[0]
                guided = guided_problem(problem)
            if not TIME_STAGE:
                homotopy = dict(objective=None, intervals=ns, status="skipped",
                                converged=True, duration=None, iterations=0, solve_time=0.0)
            if stage_only and not homotopy["converged"]:
                return homotopy
            if homotopy["converged"]:
                # (the guided stage from the guess itself starts cold)
                opts = {**WARM_OPTIONS, **dict(self.ipopt)} if TIME_STAGE else dict(self.ipopt)
                if guided is not None:
                    guess, reg, kept, warm = self._guided(guided, guess, ns, d,
                                                    {**opts, **GUIDED_IPOPT, **dict(self.ipopt)},
                                                    homotopy, final_grid=ns == levels[0])
                    if ns != levels[0]:
                        # a coarse guided stage: its solution is a guess of the problem's grid
                        # (the release always runs, warm: ``WARM_OPTIONS``)
                        opts = {**WARM_OPTIONS, **STAGE_RELEASE_IPOPT, **dict(self.ipopt)}
                    if kept is not None and len(levels) == 1:
                        r, attempts = kept
                        return self._finish(r.replace(problem=problem), attempts, homotopy,
                                            levels[0])
        seq = None          # IPOPT's warm start of a sequence stage (``SEQUENCE_WARM``)
        for i, n in enumerate(levels[:-1]):     # the coarse grids of a fine solve
            progress.current().stage("grid sequence", f"{n} intervals, then twice as many")
            coarse = self._restarted(*self._release(problem, guess, warm), n, d,
                                     {**self._release_opts(opts, warm)[0], **cap}, history,
                                     reg_scale=reg,
                                     warm=warm[1] if warm else seq, restarts=restarts)
            warm = None
            history.append(_attempt(coarse, n, then="refined"))
            reg = reg or coarse.stats.get("regularisation_scale")
            if coarse.stats.get("return_status") not in CONVERGED:
                if seq is not None:     # (no multipliers from the last converged one)
                    seq, opts = None, {**WARM_OPTIONS, **SEQUENCE_IPOPT, **dict(self.ipopt)}
                break           # the finer grids from the last converged one (or the guess)
            guess = _guess_from_result(coarse)
            seq, opts = _sequence_start(coarse, levels[i + 1], guess, dict(self.ipopt))
        result = self._restarted(*self._release(problem, guess, warm), N, d,
                                 {**self._release_opts(opts, warm)[0], **cap}, history,
                                 reg_scale=reg,
                                 warm=warm[1] if warm else seq, restarts=restarts)
        reg = reg or result.stats.get("regularisation_scale")
        refined = 0
        refine = problem.solver.refine if refine is None else refine
        while (result.stats.get("fine_grid_failed") and refined < refine and 2 * N <= 5000):
            history.append(_attempt(result, N, then="refined"))
            refined += 1
            N *= 2
            progress.current().stage("refinement", f"{N} intervals (the 5x finer re-check broke "
                                                   f"a limit)")
            warm = _guess_from_result(result)
            # a refined solve that stops at the cap is restarted like any other (Jacksboro
            # benchmark pair 9: the 120-interval refinement stopped at 600 iterations)
            result = self._restarted(problem, warm, N, d,
                                     {**WARM_OPTIONS, **(DEM_REFINE_IPOPT if _external_terrain(
                                         problem.terrain) else {}), **dict(self.ipopt)},
                                     history, margin=REFINE_MARGIN, reg_scale=reg,
                                     stall_from=DEM_REFINE_STALL_FROM,
                                     stall_iter=DEM_REFINE_STALL_ITER)
        return self._finish(result, history, homotopy, N)

    @staticmethod
    def _release(problem, guess, warm):
        """(problem, guess) of the solve after the guided stage: with a warm release the guess
        the guided NLP was built from (so that its solution's variables fit the new NLP)."""
        return (problem, guess if warm is None else warm[0])

    def _release_opts(self, opts, warm):
        """(IPOPT options,) of the solve after the guided stage: IPOPT's warm start
        (``RELEASE_IPOPT``) with a warm release."""
        return (opts if warm is None else {**RESTART_OPTIONS, **RELEASE_IPOPT, **dict(self.ipopt)},)

    @staticmethod
    def _finish(result, history, homotopy, N=None):
        """The Result with its attempts (``history``) and homotopy record, solve times summed."""
        if history:
            history.append(_attempt(result, N))
            result.stats["solve_time"] = sum(h.solve_time for h in history)
            result = result.replace(refinements=tuple(history))
        if homotopy is not None:
            result.stats["homotopy"] = homotopy
            result.stats["solve_time"] = result.stats.get("solve_time", 0.0) + homotopy["solve_time"]
        for k in _WARM_KEYS:          # the warm-start arrays stay out of the Result
            result.stats.pop(k, None)
        return result

    def _guided(self, guided, guess, N, d, opts, homotopy, final_grid=True):
        """The guided stage of the homotopy (``guided_problem``): the problem with a yaw bound
        per interval on ``N`` intervals from ``guess``; recorded in ``homotopy["guided"]`` (its
        iterations and time added to the homotopy's). Returns (the guess for the solve without
        the bound: that solution when IPOPT converged, else ``guess``; that solve's
        regularisation scales or None; (that solution, its capped attempts) when it is optimal
        and the bound is active at no interval, else None).

        A solution on which the bound is nowhere active (every yaw step below
        ``1 - GUIDE_SLACK`` of it) is a local optimum of the problem without it too (an inactive
        inequality has a zero multiplier), so the solve without the bound would stop where it
        starts: ``Collocation.solve`` keeps it (``homotopy["guided"]["released"]`` False) when
        ``final_grid`` (the stage ran on the problem's own first grid; a coarse stage's solution
        is always released)."""
        progress.current().stage("homotopy", f"{N} intervals with a yaw bound per interval")
        guided = _with_rate(guided, GUIDED_RATE_REGULARISATION)
        attempts = []
        if GUIDED_MAX_ITER:
            # a capped stage: its last iterate is the guess of the release (no restart)
            r = self._restarted(guided, guess, N, d, {**opts, "max_iter": GUIDED_MAX_ITER},
                                attempts, restarts=0)
        else:
            r = self._restarted(guided, guess, N, d, opts, attempts)
        converged = (r.stats.get("return_status") in CONVERGED
                     or bool(GUIDED_MAX_ITER) and r.stats.get("return_status")
                     == "Maximum_Iterations_Exceeded" and "yaw" in r.trajectory)
        its = sum(h.iterations or 0 for h in attempts) + r.stats["iterations"]
        t = sum(h.solve_time for h in attempts) + r.stats["solve_time"]
        homotopy["guided"] = dict(intervals=N, status=str(r.status), converged=converged,
                                  iterations=its, solve_time=t,
                                  max_heading_step=float(guided.limits.max_heading_step))
        homotopy["iterations"] += its
        homotopy["solve_time"] += t
        if not converged:
            return guess, None, None, None
        step = float(guided.limits.max_heading_step)
        d_yaw = np.abs(np.diff(np.asarray(r.trajectory["yaw"], float)[::d]))
        active = bool(d_yaw.size and d_yaw.max() >= (1.0 - GUIDE_SLACK) * step)
        homotopy["guided"].update(largest_yaw_step=float(d_yaw.max()) if d_yaw.size else 0.0,
                                  released=active or str(r.status) != "optimal"
                                  or not final_grid or GUIDED_RATE_REGULARISATION is not None)
        kept = None
        if not homotopy["guided"]["released"]:
            # that solve is the answer: its iterations and time are the Result's own, not the
            # homotopy's
            kept = (r, attempts)
            homotopy["iterations"] -= its
            homotopy["solve_time"] -= t
        note = (f"the {N}-interval solution with a yaw bound per interval, from "
                f"{guess.note or 'the guess'}")
        warm = None
        if RELEASE_WARM and final_grid and homotopy["guided"]["released"]:
            # the same NLP (built from the same guess, so the same scaling) without the yaw
            # rows, from that solution's variables and multipliers
            a, b = r.stats["heading_rows"]
            lam_g = np.asarray(r.stats["lam_g"], float)
            warm = (dataclasses.replace(guess, note=note),
                    dict(x0=r.stats["w"], lam_x0=r.stats["lam_x"],
                         lam_g0=np.concatenate([lam_g[:a], lam_g[b:]])))
        return (_guess_from_result(r, note=note), r.stats.get("regularisation_scale"), kept, warm)

    def _time_first(self, problem, guess, N, d, retime=False):
        """The homotopy's first stage (``wants_homotopy``): the same problem for minimum time on
        ``N`` intervals from ``guess``. Returns (the guess for the energy solve: that solution
        when IPOPT converged, else ``guess``; a record for ``stats["homotopy"]``)."""
        progress.current().stage("homotopy", f"minimum time first, {N} intervals")
        tp = _with_rate(problem.replace(objective=dataclasses.replace(problem.objective,
                                                                     type="time")),
                        TIME_STAGE_RATE_REGULARISATION)
        attempts = []
        if TIME_STAGE_MAX_ITER:
            # capped, then once more from the guess with ``TIME_STAGE_RETRY_IPOPT``
            r = self._restarted(tp, guess, N, d, {**TIME_STAGE_IPOPT, **dict(self.ipopt),
                                                  "max_iter": int(TIME_STAGE_MAX_ITER)},
                                attempts, restarts=0)
            if r.stats.get("return_status") == "Maximum_Iterations_Exceeded":
                attempts.append(_attempt(r, N, then="retried"))
                progress.current().stage("homotopy", f"minimum time again, {N} intervals, "
                                                     f"with {TIME_STAGE_RETRY_IPOPT}")
                r = self._restarted(tp, guess, N, d, {**TIME_STAGE_IPOPT,
                                                      **TIME_STAGE_RETRY_IPOPT,
                                                      **dict(self.ipopt)}, attempts)
        else:
            r = self._restarted(tp, guess, N, d, {**TIME_STAGE_IPOPT, **dict(self.ipopt)},
                                attempts)
        converged = r.stats.get("return_status") in CONVERGED
        record = dict(objective="time", intervals=N, status=str(r.status), converged=converged,
                      duration=float(r.duration) if converged else None,
                      iterations=sum(h.iterations or 0 for h in attempts) + r.stats["iterations"],
                      solve_time=sum(h.solve_time for h in attempts) + r.stats["solve_time"])
        if not converged or not all(k in r.trajectory for k in ("t", "x", "curvature", "accel")):
            return guess, record
        g = _guess_from_result(r, note=f"the {N}-interval minimum-time solution from "
                                      f"{guess.note or 'the guess'}")
        if retime:
            from .guess import retimed
            g = retimed(problem, g, note=g.note + ", re-timed at the guess's speed")
        return g, record

    def _restarted(self, problem, guess, N, d, opts, history, margin=0.0, reg_scale=None,
                   warm=None, restarts=None, stall_from=None, stall_iter=None):
        """Solve on ``N`` intervals; a solve that stops at ``max_iter`` is restarted on the same
        NLP from its last iterate's variables and multipliers (``problem.solver.restart``
        times at most), each capped attempt appended to ``history``. ``warm``: keyword
        arguments ``x0``, ``lam_x0``, ``lam_g0`` of the first solve (``_solve``). On a DEM the
        first solve stops at ``DEM_STALL_ITER`` and is solved again with ``DEM_STALL_IPOPT``
        (from the guess or the last iterate: ``stall_from``, None: ``DEM_STALL_FROM``;
        ``stats["stalled"]``) before the restarts (``stall_iter``: that cap, None: the
        constant's)."""
        stall = _stall_cap(problem, opts, stall_iter)
        result = transcription._solve(problem, guess, N, d,
                                      opts if stall is None else {**opts, "max_iter": stall},
                                      margin=margin, reg_scale=reg_scale, **(warm or {}))
        if stall is not None and result.stats.get("return_status") == "Maximum_Iterations_Exceeded":
            # a DEM solve that has not converged in ``DEM_STALL_ITER`` iterations is solved on
            # with IPOPT's second-order corrections (``DEM_STALL_IPOPT``); not one of the restarts
            history.append(_attempt(result, N, then="restarted"))
            progress.current().stage("restart", f"{N} intervals, stalled after {stall} iterations:"
                                                f" with {DEM_STALL_IPOPT}")
            last = result.stats
            rest = {k: v for k, v in opts.items() if k.split(".")[-1] == "max_iter"}
            start = stall_from or DEM_STALL_FROM
            if start == "last":
                result = transcription._solve(problem, guess, N, d, {**RESTART_OPTIONS, **DEM_STALL_IPOPT,
                                                                     **dict(self.ipopt), **rest},
                                              margin=margin, x0=last.get("w"), lam_x0=last.get("lam_x"),
                                              lam_g0=last.get("lam_g"), reg_scale=reg_scale)
            else:
                result = transcription._solve(problem, guess, N, d, {**opts, **DEM_STALL_IPOPT},
                                              margin=margin,
                                              reg_scale=reg_scale, **(warm or {}))
            result.stats["stalled"] = dict(iterations=last.get("iterations"),
                                           options=DEM_STALL_IPOPT, start=start)
        cap = problem.solver.restart if restarts is None else restarts
        restarts = 0
        while (result.stats.get("return_status") == "Maximum_Iterations_Exceeded"
               and restarts < cap):
            # IPOPT can cycle at a fixed barrier parameter near the optimum when a limit binds
            # along a stretch (Jacksboro benchmark pair 9: 600 iterations at mu = 2e-6, the
            # objective steady to 1e-4, the constraint violation swinging between 1e-9 and 4e-2);
            # a fresh IPOPT from the last iterate converges. The same NLP (same guess, hence the
            # same scaling) from the last iterate's variables AND multipliers (``RESTART_OPTIONS``):
            # measured on the U-turn (60 intervals), the restart took 51 iterations where a
            # restart from the re-sampled trajectory with a margin on every limit took 550
            history.append(_attempt(result, N, then="restarted"))
            restarts += 1
            progress.current().stage("restart", f"from the last iterate, {N} intervals")
            last = result.stats
            result = transcription._solve(problem, guess, N, d, {**RESTART_OPTIONS, **dict(self.ipopt)},
                                          margin=margin, x0=last.get("w"), lam_x0=last.get("lam_x"),
                                          lam_g0=last.get("lam_g"), reg_scale=reg_scale)
            result.stats["restarted"] = restarts
        return result


#: IPOPT options of the homotopy's minimum-time stage (``Collocation._time_first``; not of a
#: minimum-time problem, whose answer that solve is): that stage only shapes the guess of the
#: energy stages, so it stops where its duration changes by less than 1e-4 (relative) over 5
#: iterations at an error below 1e-3 and constraints within 1e-6 (IPOPT's acceptable point).
#: On held-out plane problems it crept for hundreds of iterations at a fixed barrier parameter
#: with full steps, the duration falling by 1e-4 every 25 (heldout_s2_1: 754 iterations, 65
#: with these options). Measured, IPOPT iterations of the whole solve (``python
#: benchmarks/bench_heldout.py --seed 2 --n 10 --variant 'TIME_STAGE_IPOPT=...'``): 712 -> 461,
#: 1207 -> 630, 893 -> 469, 497 -> 305 on four of seed 2 (CPU of the ten 162.1 -> 127.5 s), the
#: same on the other six, on the ten of seed 1 and on the shipped plane problems (their
#: minimum-time stages converge before), the objectives within 0.11 %.
#: Measured, not adopted (round 6): with ``"mu_init": 1e-2`` (the stage spends its first 30
#: iterations at mu = 0.1 with the duration rising from 1 to 5 guess durations on the
#: switchback) the shipped switchback's guided stage took 1101 iterations (CPU 6.1 -> 21.0 s),
#: the U-turn 58.2 -> 70.9 kJ. Round 7 (coarse stages), for every minimum-time stage
#: (bench_staged.md, "Round 7"): ``"mu_strategy": "adaptive"`` or ``"mu_init": 1e-2`` cut the
#: U-turn's stage at 100 intervals from 1030 iterations to 89 / 90 (it spent 360 iterations at
#: mu = 0.1, 600 more at 10^-1.7 and 10^-2.5), but the five held-out and shipped sets took 227.5
#: -> 286.9 / 246.1 s of CPU (2.2-2.8x on heldout_s2_0, s2_2, s2_5, s2_8) and turns 11 ended
#: higher on 5 of 8: not adopted for every stage (see ``TIME_STAGE_MAX_ITER``).
TIME_STAGE_IPOPT = {"acceptable_tol": 1e-3, "acceptable_iter": 5,
                    "acceptable_obj_change_tol": 1e-4, "acceptable_constr_viol_tol": 1e-6}
#: Iteration cap of the homotopy's minimum-time stage (None: the problem's ``max_iter``, with its
#: restarts); a stage that reaches it is solved once more from the guess with
#: ``TIME_STAGE_RETRY_IPOPT`` over ``TIME_STAGE_IPOPT`` (``Collocation._time_first``), whose
#: iterations the stage's record sums. Why tried: the U-turn's stage at 100 intervals ran 1030
#: iterations (see ``TIME_STAGE_IPOPT``), 89 with adaptive mu. Measured with 300, not adopted
#: (bench_staged.md, "Round 7"): no other stage of the shipped problems (at their intervals),
#: the U-turn at 40-80 intervals, the switchback and side slope at 100, or ``--turns 7`` runs
#: that long (the same solves); the U-turn at 100 intervals 13.3 -> 7.5 s of CPU and at 200
#: 15.3 -> 12.8 s, but 46.8 -> 57.2 and 45.7 -> 56.0 kJ (the long stage happened to lead to the
#: better optimum); turn_s11_3 1.14x the CPU and +0.37 %; heldout_s1_3, which fails either way,
#: 52.1 -> 92.6 s, heldout_s2_4 34.8 -> 40.2 s.
TIME_STAGE_MAX_ITER = None
TIME_STAGE_RETRY_IPOPT = {"mu_strategy": "adaptive"}
#: IPOPT options of the guided stage (``Collocation._guided``) over ``WARM_OPTIONS``. Measured,
#: not adopted: mu_init 1e-3 or 1e-5 instead of 1e-4 moved the iterations both ways on the
#: shipped problems (obstacles 196 -> 122 / 195, side slope 56 -> 89 / 50) and on two held-out
#: ones (heldout_s2_5 683 -> 638 / -, mu_init 1e-2 395; heldout_s2_1 184 -> 224, 1e-2 313).
GUIDED_IPOPT: dict = {}
#: IPOPT iteration cap of the guided stage (None: the problem's ``max_iter``, with restarts);
#: a capped stage hands its last iterate on as the release's guess. Why tried: on a coarse grid
#: the obstacles' guided stage cycled at mu = 1e-4 for 180 iterations (full steps, objective
#: swinging by 2 %). Measured, not adopted, with ``STAGE_FRACTION`` 0.5 and a cap of 80 (40):
#: obstacles 7.96 -> 6.52 s (7.20), the switchback 3.86 -> 3.24 s (2.49) at 15.848 (15.914) MJ
#: against 15.833; held out ``--seed 2`` and ``--turns 7``: the same objectives, CPU within
#: the noise but for heldout_s2_1 (5.6 -> 3.6 s) and heldout_s2_2 (6.9 -> 10.4 s).
GUIDED_MAX_ITER = None
#: The solve that releases the guided stage's yaw bound starts from that solution's variables and
#: multipliers on the same NLP (the same guess, hence scaling) without the yaw rows, with
#: IPOPT's warm start (``RESTART_OPTIONS``, then ``RELEASE_IPOPT``), instead of a new NLP built
#: from that solution. Measured, not adopted: the shipped switchback's release 66 -> 47
#: iterations (the same 15.895 MJ; with mu_init 1e-6 44 and 15.904 MJ), but on held-out
#: problems with ``TIME_STAGE_IPOPT`` (``bench_heldout.py --seed K --n 10 --variant
#: "TIME_STAGE_IPOPT=... & RELEASE_WARM=true"``) CPU of the ten 101.0 -> 99.3 s (seed 1) and
#: 127.5 -> 146.3 s (seed 2; heldout_s2_1 630 -> 998 iterations), objectives within 2 % either
#: way; the 12-interval traverse of tests/test_staged.py 30 -> 45.
RELEASE_WARM = False
RELEASE_IPOPT: dict = {}
#: The homotopy's minimum-time stage is solved (False: the guided stage from the guess itself,
#: cold). Measured, not adopted: on the U-turn it is the stage that leads to the worse optima
#: (energies at 40/50/70/80/100 intervals with it 78.7/71.0/75.3/71.9/63.2 kJ, without it
#: 58.2/57.2/49.1/47.5/57.8; at the shipped 60 intervals 58.2 against 62.3). Without it and the
#: guided stage warm from the guess (``WARM_OPTIONS``), before ``TIME_STAGE_IPOPT``: held-out
#: CPU of the ten 98.2 -> 61.4 s (seed 1), 141.4 -> 107.6 s (seed 2), iterations of the shipped
#: switchback 271 -> 241, obstacles 267 -> 179, but the U-turn 58.2 -> 70.5 kJ, heldout_s1_6
#: +1.1 %, heldout_s2_3 +3.8 %, and heldout_s2_0 stopped at the iteration cap (then restarted);
#: cold (as now) and with ``RELEASE_WARM``: 96.2 -> 117.6 s (seed 1), 162.1 -> 178.8 s (seed 2;
#: heldout_s2_8 642 -> 1567 iterations), the objectives moving either way by up to 7 %.
TIME_STAGE = True
#: The minimum-time stage's path handed on re-timed at the default guess's speed (``retimed``):
#: that solution drives at the speed cap, where the energy optimum is slower. Measured, not
#: adopted: the U-turn's energy lower on every grid (40/50/60/70/80/100 intervals: 78.7 -> 67.9,
#: 71.0 -> 64.6, 58.2 -> 54.5, 75.3 -> 56.9, 71.9 -> 66.5, 63.2 -> 52.2 kJ) and the switchback's
#: 15.895 -> 15.885 MJ; on the random turns of ``bench_heldout.py --turns 7 --n 8`` lower on 6 of
#: 8 (by up to 6.1 %) but 8.2 % higher on one; on the held-out traverses more iterations (seed 1:
#: more on all six solved, one 7.1 % higher; seed 2 CPU 132.1 -> 140.5 s, heldout_s2_0 461 ->
#: 1175 iterations). Adopted in round 6 together with ``STAGE_FRACTION`` 0.5 and
#: ``STAGE_FALLBACK`` (see there).
TIME_STAGE_RETIME = True

#: The homotopy's stages (minimum time, guided) on ``ceil(STAGE_FRACTION * N)`` intervals
#: (``stage_intervals``, at least ``STAGE_MIN_INTERVALS``), N the first grid of the solve, the
#: guided stage's yaw bound per interval scaled by N over that (the same bound per unit time);
#: the release on N starts from that solution re-sampled (``_guess_from_result``) with
#: ``WARM_OPTIONS`` and ``STAGE_RELEASE_IPOPT``. None: the stages on N.
#: Measured, not adopted (benchmarks/results/bench_staged.md, round 6; CPU of the whole call): with
#: 0.5 the shipped switchback 6.1 -> 3.9 s (15.895 -> 15.833 MJ), the U-turn 9.4 -> 3.9 s but 58.2
#: -> 67.9 kJ, obstacles 10.0 -> 8.0 s, the gentle climb and side slope the same; held out
#: (``bench_heldout.py``), CPU and the objectives that moved by more than 0.1 %: ``--seed 1 --n
#: 10`` 86.2 -> 74.1 s, worse on 2 (+2.1, +1.8 %); ``--seed 2 --n 10`` 72.1 -> 41.8 s on the eight
#: both solved, worse on 1 (+0.8 %), better on 1 (-0.1 %); ``--turns 7 --n 8`` 30.7 -> 18.5 s,
#: worse on 5 (+0.8 to +7.4 %), better on 1 (-2.6 %); ``--turns 11 --n 8`` 44.7 -> 28.0 s, better
#: on 4 (-0.4 to -6.6 %), worse on 2 (+0.4, +0.8 %). With ``STAGE_MIN_INTERVALS`` = 20 the turns of
#: 40 intervals staged on 20. 0.34: the obstacles' minimum-time stage on 28 intervals did not
#: converge, the U-turn 75.5 kJ, heldout_s1_4 +4 % and 2.9x the CPU, heldout_s1_3 a timeout. Only
#: the minimum-time stage coarse (``STAGE_GUIDED_COARSE`` False): ``--turns 11`` 44.7 -> 23.6 s,
#: objectives within 0.8 % either way; the switchback 5.6 s and 15.905 MJ, the U-turn 4.2 s and
#: 65.7 kJ. Faster, but the coarse grid picks other local optima, worse more often than better (11
#: against 7 over the shipped and held-out sets) and the U-turn, the problem whose optimum was to
#: improve, 17 % worse. A lead, with ``TIME_STAGE_RETIME``: every shipped objective the same or
#: lower (the U-turn 55.6 kJ, 3.1 s), held-out objectives lower on 14 and higher on 4 (turns 7:
#: 31.5 -> 21.4 s, seed 2 168.1 -> 112.5 s), but turn_s11_3 failed (2721 iterations) where the
#: default is optimal; with ``STAGE_FALLBACK`` it solves, at a cost (see there). Adopted in round 6
#: as that combination (0.5, ``TIME_STAGE_RETIME``, ``STAGE_FALLBACK``): see ``STAGE_FALLBACK``.
STAGE_FRACTION = 0.5
STAGE_MIN_INTERVALS = 20
#: IPOPT options of the release after coarse stages (over ``WARM_OPTIONS``). Measured, not
#: adopted (round 8, benchmarks/results/bench_staged.md): the release starts from a converged
#: coarse solution, which IPOPT's default bound_push / bound_frac (and slack_) of 1e-2 push inside
#: its active bounds; with 1e-5 the shipped six 1173 -> 1119 iterations (the switchback 15.833 ->
#: 15.819 MJ), but ``bench_heldout.py --turns 7`` 2069 -> 2205, ``--seed 1 --n 10`` 4835 ->
#: 5033, ``--seed 2 --n 10`` 5915 -> 6563; with 1e-3 1115, 2028, 4609 (heldout_s1_4 +12.8 %),
#: 6760.
STAGE_RELEASE_IPOPT: dict = {}
#: With ``STAGE_FRACTION``: the guided stage on the coarse grid too (False: on the problem's;
#: measured with ``STAGE_FRACTION``, see there).
STAGE_GUIDED_COARSE = True
#: When the solve started from coarse or re-timed stages (``STAGE_FRACTION``,
#: ``TIME_STAGE_RETIME``) does not converge on the problem's grid, the default pipeline (the
#: stages on the problem's grid, not re-timed) solves it again (``Collocation.solve``); both
#: attempts are in ``Result.refinements`` (the first's last ``then="fallback"``) and
#: ``stats["fallback"]`` says what was tried first. Why: turn_s11_3 (``bench_heldout.py --turns
#: 11 --n 8``, lete_sand 20.2 deg, 80 intervals): both stages converged on 40 intervals (the
#: guided stage's yaw bound inactive), but the release on 80 from that solution re-sampled
#: stopped at the 1000-iteration cap, and again after its restart (traction_left broken on the
#: fine grid), where the default pipeline is optimal (1284 iterations). Measured with
#: ``STAGE_FRACTION`` 0.5 and ``TIME_STAGE_RETIME`` (bench_staged.md, last section): no failure
#: where the default solves (turn_s11_3 optimal at the default's optimum, 29.7 s against 15.6
#: s of CPU); CPU totals against main's default ``--turns 11`` 29.3 -> 40.9 s, ``--turns 7`` 21.8
#: -> 14.2 s, ``--seed 1`` 59.4 -> 78.6 s, ``--seed 2`` 127.5 -> 95.5 s, the six shipped plane
#: problems 19.6 -> 14.6 s; a problem that fails either way pays for both pipelines
#: (heldout_s1_3 36.7 -> 59.6 s, heldout_s2_4 32.8 -> 48.6 s); objectives lower on 19, higher on
#: 5 (turn_s7_7 +8.3 %, the others below 1 %); the median CPU per problem lower in every set.
#: Adopted as the default (round 6): every set's median and the five sets' total (257.6
#: -> 243.8 s) lower, the objectives better on balance, no new failure; the price is that a
#: problem that fails either way takes longer to fail (both pipelines), and a release that
#: needs the fallback pays the first try (turn_s11_3 1.9x).
STAGE_FALLBACK = True
#: Restarts at the iteration cap of the solves after coarse / re-timed stages when the fallback
#: follows (None: ``problem.solver.restart``): a release that reaches the cap is handed to the
#: fallback at once (turn_s11_3: the restart was 1000 more iterations, 22 s, to the same failure).
STAGE_FALLBACK_RESTARTS = 0
#: Iteration cap of those solves when the fallback follows (None: the problem's ``max_iter``;
#: never above it): a
#: release from converged stages that needs more is handed to the fallback. Why 600: the whole
#: staged solve (stages included) took at most 553 iterations on every held-out and shipped
#: problem it solved (bench_staged.md, round 6), and a problem that fails either way
#: (heldout_s1_3, heldout_s2_4) then costs 600 iterations more instead of 2000.
STAGE_FALLBACK_MAX_ITER = 600
#: Mesh refinements of the fallback pipeline (``Collocation._staged``): True, as many as any
#: solve (``SolverOptions.refine``); False, none: a fallback whose converged solve breaks a
#: limit on the 5x finer re-check is answered "failed" at once (its message says what was
#: tried, with the iterations of every stage), not refined to 2N and 4N. Why: the first try
#: had failed already, and the refinements from such a point failed again at the largest
#: cost of the whole solve (the shipped study's dry sand 20 deg from its neighbour's warm start,
#: round 7: 3303 iterations, 63.5 s, then the cold solve found the optimum in 318).
#: Measured (benchmarks/results/bench_fails.md, round 8): no case of the held-out seeds 1-3 or the
#: shipped plane problems changes; the study: see there.
FALLBACK_REFINE = False
#: The fallback stops after its minimum-time stage when that does not converge and the first
#: try's did not either, none of the first try's solves having stopped at its cap
#: (``Collocation._staged``): both then solve the problem from the guess itself, the fallback
#: repeating the first try's iterates, so the first try's answer is the fallback's. Why:
#: heldout_s2_4 (round 7) repeated 503 + 195 iterations to the same failure.
FALLBACK_SKIP_REPEAT = True

#: Yaw bound per interval of the guided first solve (``guided_problem``), rad; None: no guided
#: solve.
GUIDE_HEADING_STEP = math.radians(15.0)
#: The guided solution is kept without the solve that releases the bound when every yaw step is
#: below (1 - GUIDE_SLACK) of it (``Collocation._guided``). Measured (CPU of the whole call, load
#: ~2): the bound was active on neither the gentle climb nor the side slope nor the U-turn, where
#: that solve re-solved the same optimum.
GUIDE_SLACK = 1e-3
#: Weight of the control-rate regularisation (``rate_regularisation``) of the guided stage
#: (``Collocation._guided``), at least the problem's ``solver.rate_regularisation`` (None: the
#: problem's); a guided solution on another weight is always released (it is the optimum of
#: another objective). Measured, not adopted (round 8, one solve each, iterations of the shipped
#: obstacles / switchback / U-turn against 363 / 306 / 259): 1e-4 343 / 266 / 447 at 3.19965 MJ /
#: 15.883 MJ (+0.3 %) / 61.9 kJ (+7.6 %). (The same weight on both homotopy stages: 265 / 247
#: / 263, the switchback +1.8 %; 1e-3: the switchback +2.4 %.)
GUIDED_RATE_REGULARISATION = None
#: Weight of the control-rate regularisation of the homotopy's minimum-time stage
#: (``Collocation._time_first``), at least the problem's; None: the problem's. Why tried: the
#: energy stages start from that path, and the obstacles' guided stage cycled on the curvature
#: controls (bench_staged.md, round 8); a smoother start. Measured with 1e-4, not adopted:
#: the shipped six 1173 -> 1039 iterations (the obstacles 363 -> 227, its guided stage 205 ->
#: 96; the U-turn 57.6 -> 48.0 kJ, the switchback +0.10 %), ``--turns 7`` 2069 -> 1894 (lower
#: on 4 of 12 by 0.4-6.4 %, turn_s7_8 +2.1 %), but ``--seed 1 --n 10`` 4835 -> 5586
#: (heldout_s1_4 +21.3 %), ``--seed 2 --n 10`` 5915 -> 6875. The U-turn at 100 intervals 355 ->
#: 228 iterations, 51.8 -> 49.4 kJ. Single solves with 1e-5 / 1e-3: the U-turn 59.6 kJ / 1386
#: iterations.
TIME_STAGE_RATE_REGULARISATION = None


def stage_intervals(N: int) -> int:
    """Intervals of the homotopy's stages (minimum time, guided) of a solve whose first grid has
    ``N``: ``ceil(STAGE_FRACTION * N)``, at least ``STAGE_MIN_INTERVALS`` (and at most N)."""
    if STAGE_FRACTION is None or STAGE_FRACTION >= 1.0:
        return int(N)
    return int(min(N, max(STAGE_MIN_INTERVALS, math.ceil(STAGE_FRACTION * N))))


def guided_problem(problem, scale=1.0):
    """The problem of the guided homotopy stage, or None: when an energy solve goes through
    minimum time first (``wants_homotopy``) and the problem sets no yaw bound per interval
    (``Limits.max_heading_step``, off by default since it makes the optimum depend on the
    grid), ``Collocation.solve`` solves the minimum-time stage and then the problem itself with
    the bound ``GUIDE_HEADING_STEP`` on its first grid, then releases the bound and solves
    again from that solution (``stats["homotopy"]["guided"]``): the answer is an optimum of the
    problem as stated, on the grid-independent feasible set; the guided stage only chooses
    where IPOPT starts.

    Why: the bound spreads every turn over several intervals, and the optimum IPOPT finds from
    there was the better one. Measured on the shipped switchback (80 intervals): without the
    bound, every one of 8 starts ended at 16.28-25.8 MJ; with it 15.94 MJ, and released from
    that 15.87 MJ (64 more iterations, 1.1 s of CPU). The U-turn's minimum-time first stage took
    731 iterations without it, 268 with it; its whole solve 6.7 s of CPU against 3.7 s."""
    if GUIDE_HEADING_STEP is None or problem.limits.max_heading_step is not None:
        return None
    return problem.replace(limits=dataclasses.replace(
        problem.limits, max_heading_step=GUIDE_HEADING_STEP * float(scale)))


def _with_rate(problem, weight):
    """``problem`` with a control-rate regularisation weight of at least ``weight`` (None: as it
    is)."""
    if weight is None or float(weight) <= problem.solver.rate_regularisation:
        return problem
    return problem.replace(solver=dataclasses.replace(problem.solver,
                                                      rate_regularisation=float(weight)))


def _per_interval(problem, scale):
    """``problem`` with its own yaw bound per interval (``Limits.max_heading_step``, if any)
    times ``scale``: the same bound per unit time on a grid of 1 / ``scale`` the intervals."""
    step = problem.limits.max_heading_step
    if step is None or scale == 1.0:
        return problem
    return problem.replace(limits=dataclasses.replace(problem.limits,
                                                      max_heading_step=step * float(scale)))


def grid_sequence(N: int) -> list[int]:
    """The grids of an ``N``-interval solve: N halved (rounded up) while above
    ``SEQUENCE_ABOVE``, coarsest first, each solved warm from the one before (``Collocation.solve``);
    ``[N]`` for ``N <= SEQUENCE_ABOVE``."""
    out = [int(N)]
    while out[0] > SEQUENCE_ABOVE:
        out.insert(0, (out[0] + 1) // 2)
    return out if SEQUENCE_HALVING or len(out) < 3 else [out[0], out[-1]]


def _fallback_record(tried, what, before, **extra):
    """``stats["fallback"]`` of a Result answered after a fallback: what was tried first
    (``what``), its status, IPOPT iterations (its attempts ``before``), solve time, homotopy."""
    return dict(tried=what, status=str(tried.status),
                return_status=tried.stats.get("return_status"),
                iterations=sum(h.iterations or 0 for h in before),
                solve_time=float(tried.stats.get("solve_time", 0.0)),
                homotopy=tried.stats.get("homotopy") or {}, **extra)


def _attempt(result, N, then=None):
    """One solve of ``stats["refinements"]``; ``then``: "restarted" (from its last iterate, on
    the same grid) or "refined" (on twice the intervals), None for the final one."""
    fw = result.stats.get("fine_grid_worst") or {}
    return Refinement(intervals=N, status=str(result.status), iterations=result.stats.get("iterations"),
                      solve_time=float(result.stats.get("solve_time", 0.0)),
                      fine_grid_margin=fw.get("margin"), fine_grid_limit=fw.get("limit"), then=then)


def _alone(result):
    """``_attempt`` of a Result without refinements, its solve time without its homotopy's."""
    a = _attempt(result, result.stats.get("intervals"))
    h = (result.stats.get("homotopy") or {}).get("solve_time") or 0.0
    return dataclasses.replace(a, solve_time=a.solve_time - h)


def wants_homotopy(problem) -> bool:
    """True when an energy (or weighted) solve first solves the same problem for minimum time
    and starts from that solution (``SolverOptions.homotopy``; "auto": on analytic terrain).

    Why: the minimum-time problem is the better conditioned one (its objective is the duration,
    where the energy objective is flat along every braked profile, braking power being free),
    and its solution is a trajectory that already respects every limit. Measured on the plane
    problems (``benchmarks/bench_convergence.py``, homotopy section): IPOPT iterations of both
    stages against the energy solve from the guess: the U-turn 326 against 1051, the
    obstacles 232 against 647 (and 0.8 % less energy), the side slope 36 against 89 (+0.08 %
    energy), the switchback 289 against 214, the gentle climb 28 against 19; 911 against 2020
    in all. Not measured on DEM routes, hence "none" there under "auto"."""
    if problem.objective.type not in ("energy", "weighted"):
        return False
    mode = getattr(problem.solver, "homotopy", "auto")
    return mode == "time" or (mode == "auto" and not _external_terrain(problem.terrain))


#: An energy or weighted turn (``manoeuvre.turning_share`` at least
#: ``manoeuvre.AUTO_TURN_SHARE``) solved through the homotopy (``wants_homotopy``) is also solved
#: without it from the same guess, at most ``TURN_PLAIN_ITER_FACTOR`` times the staged solve's
#: iterations (at least ``TURN_PLAIN_MIN_ITER``, never above the problem's ``max_iter``; no
#: restart), and the optimal one of lower objective is the answer (``Collocation._with_plain``):
#: ``"better"``. ``"instead"``: a turn is solved without the homotopy (the problem's cap), the
#: staged solve only when that is not optimal. False: the staged solve alone.
#: Why tried: the shipped U-turn's default lands on 55.6 kJ, the solve without the homotopy on
#: 48.0, the best of 8 starts 45.4 (bench_starts.md). Measured, not adopted ("better",
#: bench_staged.md, "Round 7"): the U-turn 55.6 -> 48.0 kJ at 2.35x the CPU (2.64 -> 6.20 s),
#: the other shipped problems untouched (no turns); ``--turns 7 --n 8`` CPU 15.2 -> 32.0 s,
#: lower on 4 of 8 (-0.7, -1.5, -2.0, -7.4 %); ``--turns 11 --n 8`` 41.3 -> 69.0 s, lower on 1 of
#: 8 (-0.7 %); held-out seed 1 (with ``TIME_STAGE_MAX_ITER``): the same optima at 2.65x and 3.98x
#: (heldout_s1_6, s1_8), heldout_s1_3 (fails either way) past the 250 s timeout; seed 2 74.4 ->
#: 178.1 s (heldout_s2_8 7.7x), lower on 2 of 7 turns (-0.58, -0.22 %). Never higher
#: (the better is kept), but 1.5-4x the CPU of every turn, against the
#: engine's speed goals; ``SolverOptions.starts = "auto"`` is the way to buy that quality.
TURN_PLAIN = False
TURN_PLAIN_ITER_FACTOR = 2.0
TURN_PLAIN_MIN_ITER = 200


def wants_plain(problem) -> bool:
    """True when ``Collocation.solve`` also solves ``problem`` without the homotopy
    (``TURN_PLAIN``): an energy or weighted turn on analytic terrain."""
    if not TURN_PLAIN or not wants_homotopy(problem):
        return False
    from .manoeuvre import AUTO_TURN_SHARE, turning_share

    return turning_share(problem) >= AUTO_TURN_SHARE


def _objective_of(problem, result) -> float:
    """The problem's objective of a Result (J, s or J + w s); inf when it is not optimal."""
    if str(result.status) != "optimal":
        return math.inf
    return problem.objective.value(result.energy, result.duration)


def _guess_from_result(result, note=None):
    from .guess import InitialGuess

    tr = result.trajectory
    return InitialGuess(t=tr["t"], x=tr["x"], y=tr["y"], yaw=tr["yaw"], speed=tr["speed"],
                        curvature=tr["curvature"], accel=tr["accel"],
                        note=note or f"refined from the {result.stats.get('intervals')}-interval "
                                     "solution")


def _column_kind(cols, N, d):
    """What the columns of an NLP block of ``cols`` columns on ``N`` intervals of degree ``d``
    are (``_warm_arrays``): "points" (the N d collocation points, interval-major), "nodes"
    (N + 1), "intervals" (N), "chain" (N - 1: between consecutive intervals), "all" (the
    nodes, then the points); None for another count."""
    for kind, n in (("points", N * d), ("nodes", N + 1), ("intervals", N), ("chain", N - 1),
                    ("all", N + 1 + N * d)):
        if cols == n:
            return kind
    return None


def _kind_columns(kind, N, d):
    return {"points": N * d, "nodes": N + 1, "intervals": N, "chain": N - 1,
            "all": N + 1 + N * d}[kind]


def _resampled(a, kind, Nc, Nf, d, tau):
    """The block ``a`` (rows x columns of ``kind`` on ``Nc`` intervals) on ``Nf`` intervals,
    each row linear in time between its coarse columns (held at the ends); the points' values
    as d series, one per Radau point (multipliers at the points are not smooth across an
    interval: a limit binds at its end point, a quadrature weight B_j scales another)."""
    def lin(tf, tc, v):
        return np.vstack([np.interp(tf, tc, row) for row in v]) if v.shape[0] else v[:, :0]
    if kind == "nodes":
        return lin(np.arange(Nf + 1) / Nf, np.arange(Nc + 1) / Nc, a).reshape(a.shape[0], -1)
    if kind == "intervals":
        return lin((np.arange(Nf) + 0.5) / Nf, (np.arange(Nc) + 0.5) / Nc, a).reshape(a.shape[0], -1)
    if kind == "chain":
        return lin(np.arange(1, Nf) / Nf, np.arange(1, Nc) / Nc, a).reshape(a.shape[0], -1)
    if kind == "all":
        return np.hstack([_resampled(a[:, :Nc + 1], "nodes", Nc, Nf, d, tau),
                          _resampled(a[:, Nc + 1:], "points", Nc, Nf, d, tau)])
    rows = a.shape[0]
    v = a.reshape(rows, Nc, d)
    out = np.empty((rows, Nf, d))
    for j in range(d):
        out[:, :, j] = lin((np.arange(Nf) + tau[j + 1]) / Nf, (np.arange(Nc) + tau[j + 1]) / Nc,
                           v[:, :, j]).reshape(rows, Nf)
    return out.reshape(rows, Nf * d)


def _state_polynomials(Zn, Zc, Nc, Nf, d, tau):
    """The state variables (nodes ``Zn`` n x Nc+1, points ``Zc`` n x Nc d) on ``Nf`` intervals:
    each coarse interval's collocation polynomial at the fine nodes and points."""
    tn = np.arange(Nf + 1) / Nf
    tp = ((np.arange(Nf)[:, None] + tau[None, 1:]) / Nf).ravel()

    def at(t):
        k = np.minimum((t * Nc).astype(int), Nc - 1)
        L = lagrange_matrix(tau, t * Nc - k)             # len(t) x d+1, row e at its own tau
        Z = np.concatenate([Zn[:, :Nc, None], Zc.reshape(Zn.shape[0], Nc, d)], axis=2)
        return np.einsum("nke,ke->nk", Z[:, k, :], L)
    return at(tn), at(tp)


def _warm_arrays(stats, N, T0, lam_scale=True, primal=True):
    """IPOPT's warm start of the ``N``-interval NLP from the solution of the same problem on
    another grid (``stats``: its ``_solve`` stats, with ``w``, ``lam_x``, ``lam_g`` and
    ``layout``), built from a guess of duration ``T0`` (s): dict(x0, lam_x0, lam_g0) of
    ``_solve`` (x0 only with ``primal``), or None when a block's columns are not known
    (``_column_kind``).

    Every block resampled in time (``_resampled``), the state variables on each interval's
    collocation polynomial (``_state_polynomials``), the duration per T0. The multipliers of
    the dynamics (the collocation and continuity equations, the duration chain: the NLP's
    ``costate`` blocks) are the costate, the same on any grid; every other multiplier (the
    limits, the thrust law, the energy slacks, the bounds) is the step times a density and
    is scaled by Nc / N (``lam_scale``). Measured on the switchback's optima at 100 and 200
    intervals: the RMS of the dynamics' multipliers 100 / 200 = 0.74-1.08, the others' 2.0-2.36."""
    L = (stats or {}).get("layout")
    if not L or any(stats.get(k) is None for k in ("w", "lam_x", "lam_g")):
        return None
    Nc, d = L["N"], L["d"]
    tau = radau_tables(d)[0]
    ratio = Nc / N if lam_scale else 1.0

    def blocks(a, shapes):
        out, i = [], 0
        for r, c in shapes:
            out.append(np.asarray(a[i:i + r * c], float).reshape(c, r).T)
            i += r * c
        return out
    kinds = [[_column_kind(c, Nc, d) for _, c in L[w]] for w in ("x", "g")]
    if any(k is None for ks in kinds for k in ks):
        return None
    xs, lxs, lgs = (blocks(stats[k], L[w]) for k, w in (("w", "x"), ("lam_x", "x"),
                                                           ("lam_g", "g")))
    lam_x = [_resampled(b, k, Nc, N, d, tau) * ratio for b, k in zip(lxs, kinds[0])]
    lam_g = []
    for i, (b, k) in enumerate(zip(lgs, kinds[1])):
        f = 1.0 if i in L["costate"] else ratio
        if k == "chain":
            f *= T0 / L["T0"]           # the chain's rows are durations per T0
        lam_g.append(_resampled(b, k, Nc, N, d, tau) * f)
    out = dict(lam_x0=np.concatenate([b.T.ravel() for b in lam_x]),
               lam_g0=np.concatenate([b.T.ravel() for b in lam_g]))
    if primal:
        x = [_resampled(b, k, Nc, N, d, tau) for b, k in zip(xs, kinds[0])]
        if L.get("state_blocks") == 2:
            x[0], x[1] = _state_polynomials(xs[0], xs[1], Nc, N, d, tau)
        if L.get("time_block") is not None:
            x[L["time_block"]] = x[L["time_block"]] * (L["T0"] / T0)
        out["x0"] = np.concatenate([b.T.ravel() for b in x])
    return out


def _sequence_start(coarse, N, guess, ipopt=None):
    """(IPOPT's warm start or None, IPOPT options) of the ``N``-interval stage of a grid
    sequence from the ``coarse`` solution and its ``guess`` (``SEQUENCE_WARM``,
    ``SEQUENCE_IPOPT``; ``ipopt``: the transcription's options, over them)."""
    seq = None
    if SEQUENCE_WARM == "multipliers":
        seq = _warm_arrays(coarse.stats, N, max(guess.duration, 1e-3), primal=SEQUENCE_PRIMAL)
    base = WARM_OPTIONS if seq is None else {**RESTART_OPTIONS, **SEQUENCE_RESTART_IPOPT}
    return seq, {**base, **SEQUENCE_IPOPT, **dict(ipopt or {})}


#: IPOPT options of a warm re-solve (mesh refinement, restart): start near the previous point
#: (mu_init) and accept one whose error stays below 1e-5 (constraints to 1e-6) for 5 iterations:
#: measured on the Jacksboro steep-face route, the 160-interval refinement sat within the
#: fine-grid tolerance at 67.9 MJ but crept to the 1000-iteration cap without reaching tol = 1e-7.
WARM_OPTIONS = {"mu_init": 1e-4, "acceptable_tol": 1e-5, "acceptable_iter": 5,
                "acceptable_constr_viol_tol": 1e-6}

#: IPOPT options of a restart on the same NLP from the last iterate's variables and multipliers:
#: IPOPT's warm start (the given multipliers, the point pushed at most 1e-6 inside its bounds)
#: at the barrier parameter of ``WARM_OPTIONS``.
RESTART_OPTIONS = {**WARM_OPTIONS, "warm_start_init_point": "yes", "warm_start_bound_push": 1e-6,
                   "warm_start_bound_frac": 1e-6, "warm_start_slack_bound_push": 1e-6,
                   "warm_start_slack_bound_frac": 1e-6, "warm_start_mult_bound_push": 1e-6}

#: Intervals above which a solve starts on a coarser grid (``grid_sequence``): measured on the
#: 25-degree switchback, 400 intervals from the default guess did not converge in 400 s, and
#: 100 -> 200 -> 400, each warm from the last, converged in 655 iterations (29 s of CPU).
SEQUENCE_ABOVE = 150
#: True: every grid of the halving (400: 100, 200, 400); False: the coarsest and N (100, 400).
#: Measured, not adopted (round 8, the whole 400-interval solve, IPOPT iterations of the last
#: stages and CPU, ad hoc; benchmarks/results/bench_convergence.md "Run 8"): the
#: switchback 100 -> 400 160 iterations, 23.1 s against 85 + 125, 22.1 s (primal, mu_init 1e-6);
#: with the multiplier warm start 143, 18.5 s against 70 + 105, 18.0 s.
SEQUENCE_HALVING = True
#: IPOPT options of a grid sequence's finer stages (``_sequence_start``) over ``WARM_OPTIONS``
#: (over ``RESTART_OPTIONS`` and ``SEQUENCE_RESTART_IPOPT`` with the multiplier warm start).
#: AMD ordering (``mumps_pivot_order`` 0): MUMPS's automatic choice gives AMD's fill at 100
#: intervals (the switchback's factor 0.20M doubles either way) but not at 400 (1.23M against
#: 0.82M with AMD; 30 iterations of the 400-interval stage 3.3 -> 2.4 s of CPU). Whole solves
#: with | without it, the same iterations (``bench_convergence.py --sections grid --variant
#: 'SEQUENCE_IPOPT={}'``, round 8, load 5-6), 400 intervals: switchback 11.7 | 19.3 s of CPU,
#: U-turn 15.4 | 18.5, side slope 8.2 | 8.0, minimum-time climb 7.7 | 9.8; 200: 5.4 | 8.5,
#: 9.2 | 9.0, 2.6 | 2.9, 4.0 | 6.2 (with ``SEQUENCE_WARM`` "multipliers"). With the default
#: primal start, against the engine before (9d7eeb7), 400 intervals: switchback 43.2
#: -> 35.0 s (15.2398 -> 15.2171 MJ), side slope 23.6 -> 10.7 (256 -> 221 iterations), U-turn
#: 20.0 -> 18.0 and climb 10.7 -> 7.7 (the same iterations and optima); held out at 400
#: (``bench_heldout.py --seed 1 --n 10 --intervals 400 --only heldout_s1_1 heldout_s1_2
#: heldout_s1_4``) 166.0 -> 132.6 s, the same optima (s1_4 0.11 % lower).
SEQUENCE_IPOPT: dict = {"mumps_pivot_order": 0}
#: IPOPT options of a sequence stage with IPOPT's warm start (``SEQUENCE_WARM``
#: "multipliers") over ``RESTART_OPTIONS``. The barrier parameter decides how far the stage
#: moves from the coarse optimum; measured (the whole 400-interval solve, iterations of the
#: 200- and 400-interval stages, CPU of the whole solve, load 5-6; * with AMD), switchback |
#: side slope: mu_init 1e-5*: 91 + 156, 19.2 s | -; 1e-6: 70 + 105, 18.0 s | 145 + 85, 22.8 s;
#: 1e-7*: 87 + 92, 12.9 s | 29 + 40, 6.9 s; 1e-8: 95 + 129, 31.1 s | 35 + 23, 8.6 s; 1e-9: 100 +
#: 196, 35.4 s | 22 + 23, 6.9 s (4.8 s*); ``"mu_strategy": "adaptive"``: - | 140 + 102, 35.1 s. The
#: side slope's optimum stays put (2.2083 MJ on every grid), the switchback's and the U-turn's
#: move (15.41 -> 15.21 MJ, 200 -> 400): 1e-8 in the grid section (run 8) side slope CPU
#: 400/100 3.8 (1e-7: 6.1) but the U-turn 6.9 (2.8) on other optima (48.3 against 49.4 kJ at
#: 400, 856 against 519 iterations). 1e-7: the compromise of these four problems.
SEQUENCE_RESTART_IPOPT = {"mu_init": 1e-7}
#: How a grid sequence's finer stage starts from the coarser solution: "primal" (its
#: trajectory re-sampled, ``_guess_from_result``, with ``WARM_OPTIONS``: before round 8) or
#: "multipliers" (IPOPT's warm start, ``_warm_arrays``: the multipliers resampled, and with
#: ``SEQUENCE_PRIMAL`` the variables too, the states on the coarse collocation polynomials; a
#: layout it does not know falls back to "primal"). Why: from the trajectory alone with
#: mu_init 1e-4 the switchback's 400-interval stage (from 200) spent 97 iterations at mu =
#: 1e-4 pushed into the interior (objective 0.805 -> 1.040, the optimum 0.761), 281 in all;
#: the side slope's, whose optimum does not move, 132. CPU 400/100 (``bench_convergence.py
#: --sections grid``, run 8), before -> after: switchback 15.5 -> 5.0, side slope 14.4 -> 6.1,
#: U-turn 3.6 -> 2.8, minimum-time climb 2.7 -> 2.5. Primal with mu_init 1e-6 (and AMD): the
#: switchback 85 + 119 iterations, 16.2 s (1e-7 multipliers: 12.9 s), the side slope 30 + 147,
#: 22.7 s (6.9 s). ``SEQUENCE_PRIMAL`` False (the variables from the guess, multipliers
#: resampled; mu_init 1e-6): switchback 400-interval stage 123 against 102 iterations.
#: Not adopted: held out at 400 intervals (``benchmarks/bench_heldout.py --seed 1 --n 10
#: --intervals 400 --ref <9d7eeb7>``, the first five cases), "multipliers" | "primal"
#: (9d7eeb7): heldout_s1_1 3.404 | 3.3698 MJ (+1.0 %), 40.0 | 48.8 s of CPU; s1_2 0.23428 |
#: 0.23287 (+0.6 %), 28.8 | 26.9 s; s1_4 0.16463 | 0.16426 (+0.22 %), 76.7 | 91.4 s; s1_0
#: infeasible and s1_3 no answer in 240 s either way: the warm start stays by the coarse
#: grid's local optimum, where the primal start at mu_init 1e-4 finds a lower one (on the
#: shipped four lower or equal but the minimum-time climb at 200 intervals, 341.28 against
#: 340.20 s). A lead for the goal (CPU 400/100 <= 5): it needs a way out of the coarse optimum.
SEQUENCE_WARM = "primal"
SEQUENCE_PRIMAL = True

#: Keys of ``_solve``'s stats that carry the solution's arrays to a warm re-solve.
_WARM_KEYS = ("w", "lam_x", "lam_g", "heading_rows", "layout")

#: Margin (per weight) every limit keeps at the points in a mesh-refinement solve: the re-check
#: tolerance, so an overshoot between points up to twice the tolerance still passes.
REFINE_MARGIN = 1e-3
#: A DEM solve (every ``Collocation._restarted`` one: the first grid, a refinement) stops after
#: ``DEM_STALL_ITER`` iterations and is solved again with ``DEM_STALL_IPOPT`` over its options
#: (IPOPT's second-order corrections back on), from its guess (``DEM_STALL_FROM`` "guess": on
#: the first grid the seed) or from its last iterate and multipliers ("last", IPOPT's warm start
#: ``RESTART_OPTIONS``; ``DEM_REFINE_STALL_FROM`` of a refinement, whose guess is the coarser
#: solution); that second solve is not one of ``problem.solver.restart``. None: no such cap.
#: Why: ``max_soc = 0`` (``DEM_IPOPT``) fixed the cycling of some routes and broke others.
#: Held-out energy pair 12 (``python benchmarks/bench_planner.py --held-out --time-weight 0
#: --only 12``, IPOPT logs of ``trackopt.solve``, load 5-6): without corrections the lattice
#: seed's 60-interval solve wandered at mu ~ 1e-4 (objective 4.4-4.5, constraint violation
#: 1e-3..1e-1 with full steps) for 400 iterations, then fell to another optimum (562 iterations)
#: that broke traction between the points; its refinements (120: 478, 240: 600 + 325
#: iterations) still broke it (by 0.033), then the RRT* seed: 95.06 MJ after 251 s of CPU
#: (round 6: no answer in 120 s). With corrections from the start: 241 iterations, 85.19 MJ,
#: 8.3 s. Stopped at 300 and solved again with corrections: from the seed 300 + 241, 85.19 MJ,
#: 16.6 s; from the last iterate 300 + 42 to the same grid-exploiting optimum (200.6 s). Pair
#: 16 (the stall in its 120-interval refinement, which on round 6's engine ran to the 600 cap at
#: mu = 1e-11 with its objective steady to 8 digits from iteration 180, then a 6-iteration
#: restart: 65.5 s): 300 + 228 iterations from the last iterate with corrections (53.6 s), 300 +
#: 261 from the coarse solution (56.3 s), 300 + 370 from the last iterate without them (68.7 s),
#: a cap of 120 then 363 (54.1 s). The four benchmark sets (``bench_planner.md``, "Round 7") with
#: 300 for both: held-out energy 19/20 -> 20/20, but three routes that converge without
#: corrections in 308-409 iterations paid for the second solve (held-out energy pair 10 409
#: iterations, 29.9 -> 34.0 s and another optimum, 79.77 -> 91.69 MJ; held-out weighted pair 3
#: 319, 11.3 -> 34.0 s; energy pair 6 308, 9.9 -> 17.4 s), hence 450 on the first grid
#: (``DEM_STALL_ITER``; pair 12 then 450 + 241 iterations, 21.6 s; pairs 10, 3, 6 as without the
#: cap: 29.3 s at 79.77 MJ, 11.0 s, 9.9 s) and 300 in a refinement (``DEM_REFINE_STALL_ITER``,
#: whose iterations cost two to four times as much; pair 16). With 450 / 300 (CPU of plan +
#: solve, round 6 -> 7): held-out energy 19/20 -> 20/20, median 10.5 -> 9.0 s, largest 75.6 ->
#: 52.0 s; energy pairs 0-19, weighted held-out 0-19 and pairs 0-9 every objective as before.
#: Chosen on these routes, held-out ones among them: check on others.
DEM_STALL_ITER = 450
DEM_STALL_IPOPT = {"max_soc": 4}
DEM_STALL_FROM = "guess"
DEM_REFINE_STALL_FROM = "last"
#: ``DEM_STALL_ITER`` of a mesh-refinement solve (None: the same).
DEM_REFINE_STALL_ITER = 300
#: IPOPT options of a mesh-refinement solve on a DEM over ``WARM_OPTIONS`` (and ``DEM_IPOPT``).
#: Measured, not adopted (round 7, with the stall cap above): ``{"mu_strategy": "monotone"}``
#: (the adaptive update drove mu to its floor 1e-11 while the point was still infeasible, pair 16
#: above): held-out energy pair 16 68.0 -> 29.1 s of CPU (120 intervals in 192 iterations, the
#: same 6.255 MJ), pair 19 39.8 -> 16.0 s, pair 5 30.0 -> 38.7 s, but pair 10 optimal in 34.0 s
#: -> no answer in 120 s (its 120-interval refinement converged to a point that broke the re-check,
#: then 240 intervals). A lead, for a refinement that falls back to the adaptive update.
DEM_REFINE_IPOPT: dict = {}


def _stall_cap(problem, opts, at=None):
    """Iterations after which a DEM solve goes on with ``DEM_STALL_IPOPT`` (``DEM_STALL_ITER``),
    or None: analytic terrain, no such cap, or a solve whose own cap is no larger. ``at``:
    the cap (None: ``DEM_STALL_ITER``)."""
    at = DEM_STALL_ITER if at is None else at
    if at is None or not _external_terrain(problem.terrain):
        return None
    own = min([int(v) for k, v in opts.items() if k.split(".")[-1] == "max_iter"]
              + [int(problem.solver.max_iter)])
    return int(at) if at < own else None
