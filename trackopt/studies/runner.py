"""Running a study: each case solved from its plain spec, on a Dask cluster (a local one sized to
the machine by default, or an existing scheduler) or serially in this process.

* No CasADi object crosses a process boundary: a task receives the case's problem spec (a dict of
  plain values) and an optional warm start (arrays), builds the problem itself, solves it and
  returns a plain row plus the trajectory arrays.
* Warm starts, ``run.warm_mode = "chain"``: the cases are arranged in chains along one numeric
  varied key (``run.continuation``, default the last numeric grid key); the client submits the
  next case of a chain when the previous one finishes, starting it from the last optimal solution
  of the chain (and, if that fails, again from the default guess). Chains are split only until
  there is one per worker (each split adds a cold start), and start longest first. When the
  chains are done, a case that failed next to an optimal neighbour it was not started from is
  solved again from that neighbour (``_retries``), and kept if that is optimal; otherwise its
  message says the retry failed too.
* ``run.warm_mode = "second_pass"`` (the default since round 7): every case is first solved from
  its own default start (no case waits for another: all in parallel); then each case that is
  optimal or failed is solved again from the first-pass solution of each optimal grid neighbour
  (``_neighbours``: one value away along any grid key, e.g. the next slope or the next soil),
  with the homotopy skipped and at most ``SECOND_PASS_MAX_ITER`` iterations
  (``run_case(direct=True)``), and the better answer is kept (``_keep_better``). On Dask a pair
  starts as soon as both its cases have a first answer. The answer does not depend on the order
  (the second pass starts from first-pass solutions only) but within ``SECOND_PASS_GAIN``: of two
  neighbours' answers that close, the one finished first is kept. Why (the shipped study, serial,
  CPU; benchmarks/results/bench_sweep.md): a warm start from the lower slope led the staged
  pipeline astray where the optimum changes shape (dry sand 20 and sandy loam 25 degrees: 3303
  and 4118 iterations, all failed, before a cold solve found the optimum in ~320), so the chains
  cost 296 s where cold solves cost 116 s; the second pass (162.6 s in all) then lowered three of
  the cold answers (by 0.35, 0.7 and 0.006 %).
* Every row says what the case cost: ``cpu_time`` (the worker's CPU and its C compiler's, s;
  ``compile_cpu`` the compiler's), ``iterations_all`` (IPOPT iterations of every stage of every
  attempt) and ``stages`` (which stage took how many, ``stage_record``), and ``warm_from`` (the
  neighbour the answer was started from).
* Every finished case is written at once to ``OUT/cases/<case_id>.json``; a case whose file exists
  is not solved again, so an interrupted study resumes where it stopped.
* A case that is infeasible, fails, raises, or whose worker dies is recorded as a row with its
  reason; the rest go on.
* ``OUT/results.csv`` (always) and ``OUT/results.parquet`` (when pyarrow is installed) hold one row
  per case.
"""

from __future__ import annotations

import csv
import json
import math
import os
import time
import traceback
from pathlib import Path

import numpy as np

from ..problem import Objective
from .spec import Case, Study

#: Columns of the results table after the varied keys.
COLUMNS = ("case_id", "status", "energy", "duration", "worst_margin", "binding_limit",
           "solve_time", "iterations", "warm_started", "message", "note", "cpu_time",
           "compile_cpu", "iterations_all", "warm_from", "stages")
_GUESS_FIELDS = ("t", "x", "y", "yaw", "speed", "curvature", "accel")
#: Iteration cap of a second-pass solve (``run.warm_mode = "second_pass"``: a case solved again
#: from a solved neighbour's solution, the homotopy skipped). Measured on the shipped study
#: (every case first from its default start, then from each solved neighbour with a cap of 300,
#: ``WARM_OPTIONS``, no refinement): the solves that ended optimal took 56-280 iterations, 9 of
#: 14 at most 150, and the five that took more lowered no objective by more than 0.004 %; the
#: others stopped at the cap or infeasible. With 150 (the shipped study): 24 second-pass solves,
#: 9 optimal, 3 kept as lower, 15 at the cap (~1.5 s of CPU each).
SECOND_PASS_MAX_ITER = 150
#: A second-pass answer replaces the first when its objective is lower by more than this
#: fraction (the same optimum found again differs in the last digits).
SECOND_PASS_GAIN = 1e-5


#: A case whose cold solve (from the default guess, on analytic terrain, no ``[seed]`` table)
#: ends "failed" is solved once more from this planner's seed (``trackopt.planners``), and that
#: answer kept when it is optimal (the row's ``stages`` show both, ``iterations_all`` and
#: ``cpu_time`` include both); None: no retry. Why: the default guesses know straight driving
#: only, and clay at 10 deg in the shipped study (at its critical heading on the fall line: the
#: path must turn very gently) failed from every start in round 7 (cold: 4562 iterations,
#: 49.8 s of CPU) but is optimal from the lattice seed (659 iterations, 7.4 s, round 8). A case
#: solved optimal is untouched; a failed one pays the planner and one more solve. In the study,
#: not in ``trackopt.solve``: measured on the study's failed cases only (tests and callers of
#: ``trackopt.solve`` keep their answers).
STUDY_RETRY_SEED = "lattice"


def _retries_from_seed(problem, result) -> bool:
    """True when a cold solve's failed answer is retried from ``STUDY_RETRY_SEED``'s seed."""
    from ..terrain import ElevationGrid

    return bool(STUDY_RETRY_SEED) and str(result.status) == "failed" and (
        problem.model.type == "quasi_steady" and problem.seed is None
        and not isinstance(problem.terrain, ElevationGrid))


def _solve_from_seed(problem, result, solve, record):
    """The solve from ``STUDY_RETRY_SEED``'s seed when it is optimal, else ``result`` (its
    message then says the seed was tried too)."""
    from ..planners import plan_and_seed

    try:
        path, guess = plan_and_seed(problem, planner=STUDY_RETRY_SEED)
    except (ValueError, RuntimeError, ImportError) as exc:  # no path (PlanningError), no backend
        return result.replace(message=f"{result.message}; the {STUDY_RETRY_SEED} seed could not "
                                      f"be made ({type(exc).__name__}: {exc})")
    seeded = solve(problem, guess=guess)
    record(f"{STUDY_RETRY_SEED} seed", seeded)
    # the row's solve time covers both solves, as its CPU and iterations do
    times = [_finite_or_none((r.stats or {}).get("solve_time")) for r in (result, seeded)]
    both = sum(times) if None not in times else None
    if str(seeded.status) == "optimal":
        return seeded.replace(seed_path=path.to_dict(),
                              seed_note=f"the default guess ended failed; solved from the "
                                        f"{STUDY_RETRY_SEED} seed",
                              stats={**seeded.stats, "solve_time": both})
    return result.replace(message=f"{result.message}; from the {STUDY_RETRY_SEED} seed too: "
                                  f"{seeded.status}", stats={**result.stats, "solve_time": both})


def _finite_or_none(v):
    try:
        v = float(v)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _result_row(result) -> dict:
    stats = getattr(result, "stats", {}) or {}
    return dict(status=str(result.status), energy=_finite_or_none(result.energy),
                duration=_finite_or_none(result.duration),
                worst_margin=_finite_or_none(getattr(result, "worst_margin", None)),
                binding_limit=result.binding_limit or "",
                solve_time=_finite_or_none(stats.get("solve_time", stats.get("t_wall_total"))),
                iterations=stats.get("iterations", stats.get("iter_count")),
                message=str(getattr(result, "message", "")))


def stage_record(result) -> tuple[int, str]:
    """(IPOPT iterations of every stage of a solve, a one-line account of them): the homotopy's
    minimum-time and guided stages, each solve of the problem (grid sequence, restarts,
    refinements) and, after a fallback, what was tried first, e.g. ``time 41/30, guided 96/30,
    60: 77 optimal`` (``trackopt.solvers.iterations.account``, the count every solver uses)."""
    from ..solvers.iterations import account

    return account(result)


def _trajectory_payload(result) -> dict | None:
    traj = getattr(result, "trajectory", None)
    if not traj or str(result.status) != "optimal":
        return None
    try:
        return {f: np.asarray(traj[f], dtype=float).tolist() for f in _GUESS_FIELDS}
    except KeyError:
        return None


def _cpu() -> tuple[float, float]:
    """(CPU of this process, CPU of its finished children: the C compiler), s."""
    t = os.times()
    return time.process_time(), t.children_user + t.children_system


def run_case(spec: dict, warm: dict | None = None, base_dir: str | None = None,
             warm_from: str = "", direct: bool = False) -> dict:
    """Solve one case from its plain problem spec; never raises (errors become a row).

    Returns ``{"row": {...}, "guess": {...} | None}`` with only plain values (picklable, JSON-able).
    ``warm`` is a previous solution's trajectory arrays (t, x, y, yaw, speed, curvature, accel);
    ``warm_from`` names the case it came from (the row's ``warm_from``); ``base_dir`` the folder
    relative file names of the spec are relative to (``Study.base_dir``). The row holds the
    case's CPU (``cpu_time``: the worker's and its C compiler's, s; ``compile_cpu``: the
    compiler's), the IPOPT iterations of every stage of every attempt (``iterations_all``) and
    an account of them (``stages``: ``warm: ... || cold: ...`` when the warm start failed).
    ``direct`` (a second-pass solve, ``Study.warm_mode``): the quasi-steady problem solved from
    ``warm`` alone (no cold solve after it) without the homotopy, with ``WARM_OPTIONS``, at most
    ``SECOND_PASS_MAX_ITER`` iterations, no restart and no mesh refinement.
    """
    t0 = time.perf_counter()
    c0, k0 = _cpu()
    attempts, total = [], 0

    def record(label, result):
        nonlocal total
        its, text = stage_record(result)
        total += its
        attempts.append(f"{label}: {text} -> {result.status}")

    try:
        from ..pipeline import solve
        from ..io.problem_file import problem_from_dict
        from ..solvers.guess import InitialGuess

        problem = problem_from_dict(spec, base_dir=base_dir)
        result, warm_used, transcription = None, False, None
        if direct and warm is not None and problem.model.type == "quasi_steady":
            from ..solvers import Collocation
            from ..solvers.collocation import WARM_OPTIONS

            problem = problem.with_options(homotopy="none", restart=0, refine=0,
                                           max_iter=min(SECOND_PASS_MAX_ITER,
                                                        problem.solver.max_iter))
            transcription = Collocation(ipopt=tuple(WARM_OPTIONS.items()))
        if warm is not None:
            try:
                result = solve(problem, guess=InitialGuess(**{k: np.asarray(v) for k, v in warm.items()},
                                                           note="warm start from a neighbouring case"),
                               transcription=transcription)
                warm_used = True
                record("warm", result)
            except ValueError:
                result = None
            if result is not None and str(result.status) != "optimal" and not direct:
                result, warm_used = None, False
        if result is None and direct:
            raise ValueError("a second-pass solve needs a warm start")
        if result is None:
            result = solve(problem)
            record("cold", result)
            if _retries_from_seed(problem, result):
                result = _solve_from_seed(problem, result, solve, record)
        row = _result_row(result)
        row["warm_started"] = warm_used
        row["warm_tried"] = warm is not None
        if row["solve_time"] is None:
            row["solve_time"] = time.perf_counter() - t0
        payload = dict(row=row, guess=_trajectory_payload(result))
    except Exception as exc:  # noqa: BLE001 - a case that raises is recorded, never stops the study
        tb = traceback.extract_tb(exc.__traceback__)
        where = f" at {Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else ""
        payload = dict(row=dict(status="error", energy=None, duration=None, worst_margin=None,
                                binding_limit="", solve_time=time.perf_counter() - t0,
                                iterations=None, warm_started=False,
                                message=f"{type(exc).__name__}: {exc}{where}"), guess=None)
    c1, k1 = _cpu()
    payload["row"].update(cpu_time=(c1 - c0) + (k1 - k0), compile_cpu=k1 - k0,
                          iterations_all=total, stages=" || ".join(attempts),
                          warm_from=warm_from if warm is not None else "")
    return payload


def _groups(study: Study, cases: list[Case]) -> list[list[Case]]:
    """The cases in chains of neighbours along the continuation key (one per value of the other
    keys, sorted by it; single cases without warm starts or a numeric key)."""
    key = study.continuation
    if key is None:
        numeric = [k for k in study.grid if all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                for v in study.grid[k])]
        key = numeric[-1] if numeric else None
    if key is None or not study.warm_start:
        return [[c] for c in cases]
    groups: dict = {}
    for c in cases:
        other = tuple((k, json.dumps(v, sort_keys=True)) for k, v in c.values.items() if k != key)
        groups.setdefault(other, []).append(c)
    return [sorted(g, key=lambda c: c.values[key]) for g in groups.values()]


def _chains(study: Study, cases: list[Case], n_workers: int) -> list[list[Case]]:
    """The chains of ``_groups``, the longest split in halves until there is one per worker."""
    if study.warm_mode == "second_pass":
        return [[c] for c in cases]      # the first pass: every case from its default start
    chains = _groups(study, cases)
    target = max(n_workers, 1)
    while len(chains) < target and any(len(ch) > 1 for ch in chains):
        longest = max(range(len(chains)), key=lambda i: len(chains[i]))
        ch = chains.pop(longest)
        mid = len(ch) // 2
        chains += [ch[:mid], ch[mid:]]
    # the longest first: a chain runs its cases one after the other, so the longest bounds the
    # study's wall time and should not be the last to start
    return sorted(chains, key=len, reverse=True)


class _Store:
    """One JSON file per finished case under ``out/cases``."""

    def __init__(self, out: Path):
        self.dir = out / "cases"
        self.dir.mkdir(parents=True, exist_ok=True)

    def path(self, case: Case) -> Path:
        return self.dir / f"{case.case_id}.json"

    def load(self, case: Case) -> dict | None:
        p = self.path(case)
        if not p.is_file():
            return None
        try:
            return json.loads(p.read_text())
        except (json.JSONDecodeError, OSError):
            return None   # a half-written file from an interruption: solve again

    def save(self, case: Case, payload: dict) -> None:
        data = dict(case_id=case.case_id, index=case.index, values=case.values, spec=case.spec,
                    row=payload["row"], guess=payload.get("guess"))
        tmp = self.path(case).with_suffix(".tmp")
        tmp.write_text(json.dumps(data))
        os.replace(tmp, self.path(case))   # atomic: an interrupted write leaves no half file


def _retries(study: Study, cases: list[Case], done: dict) -> list[tuple[Case, Case]]:
    """(case, neighbour) pairs: a case that ended "failed" or "error" next to an optimal case of
    its chain (``_groups``) that it was not started from: the next one up (solved after it), else
    the one before when the case had no warm start."""
    if not study.warm_start or study.warm_mode == "second_pass":
        return []
    out = []
    for ch in _groups(study, cases):
        for i, c in enumerate(ch):
            d = done.get(c.case_id)
            if d is None or d["row"]["status"] not in ("failed", "error") or d["row"].get("retried"):
                continue
            for j in (i + 1, i - 1):
                nb = done.get(ch[j].case_id) if 0 <= j < len(ch) else None
                if nb is None or not nb.get("guess") or (j < i and d["row"].get("warm_tried")):
                    continue
                out.append((c, ch[j]))
                break
    return out


def _shown(case: Case) -> str:
    """The varied values of a case as text (``key = value, ...``)."""
    return ", ".join(f"{k} = {v!r}" for k, v in case.values.items())


def _merge_retry(first: dict, retry: dict, neighbour: Case) -> dict:
    """The payload kept after a retry: the retry's when optimal, else the first with a note."""
    shown = _shown(neighbour)
    # the case's cost is both solves'
    f, r = first["row"], retry["row"]
    cost = {k: (f.get(k) or 0) + (r.get(k) or 0) for k in ("cpu_time", "compile_cpu", "iterations_all")}
    cost["stages"] = f"{f.get('stages', '')} || retry {r.get('stages', '')}"
    retry = dict(retry, row=dict(r, **cost))
    if retry["row"]["status"] == "optimal":
        retry["row"]["message"] = (f"{retry['row']['message']} (solved again from the solution "
                                   f"of its neighbour {shown} after: {first['row']['message'][:160]})")
        retry["row"]["retried"] = True
        return retry
    first = dict(first)
    first["row"] = dict(first["row"], retried=True, **cost, message=f"{first['row']['message']}; solved again from the "
                        f"solution of its neighbour {shown}: {retry['row']['status']} too")
    return first


def _neighbours(study: Study, cases: list[Case]) -> dict[str, list[Case]]:
    """The grid neighbours of each case (by id): the cases one value away along one grid key
    (the value before and after it in that key's list), the others the same; for a study
    without a grid, its neighbours along the continuation key (``_groups``)."""
    by_values = {json.dumps(c.values, sort_keys=True, default=str): c for c in cases}
    out: dict[str, list[Case]] = {c.case_id: [] for c in cases}
    for c in cases:
        for k, vals in study.grid.items():
            i = next((j for j, v in enumerate(vals) if v == c.values.get(k)), None)
            if i is None:
                continue
            for j in (i - 1, i + 1):
                if 0 <= j < len(vals):
                    nb = by_values.get(json.dumps(dict(c.values, **{k: vals[j]}), sort_keys=True,
                                                  default=str))
                    if nb is not None and nb.case_id != c.case_id:
                        out[c.case_id].append(nb)
    if not study.grid:
        for ch in _groups(study, cases):
            for i, c in enumerate(ch):
                out[c.case_id] += [ch[j] for j in (i - 1, i + 1) if 0 <= j < len(ch)]
    return out


def _objective(row: dict, spec: dict) -> float | None:
    """The objective of an optimal row (J, s or J + w T, as the problem's ``objective.type``)."""
    if row.get("status") != "optimal":
        return None
    obj = spec.get("objective") or {}
    kind = obj.get("type", "energy")
    e, t = row.get("energy"), row.get("duration")
    if (kind != "time" and e is None) or (kind != "energy" and t is None):
        return None
    return Objective(type=kind, time_weight=float(obj.get("time_weight", 0.0))).value(
        e or 0.0, t or 0.0)


def _second_pass_pairs(study: Study, cases: list[Case], done: dict, first: dict,
                       nbs: dict | None = None, only: Case | None = None
                       ) -> list[tuple[Case, Case]]:
    """(case, neighbour) pairs of the second pass (``Study.warm_mode``): every case with a first
    answer that is optimal or failed, from each neighbour whose first answer is optimal, not yet
    tried (``row["tried_from"]``, so a resumed study does not repeat them). ``first``: the
    first-pass guesses by case id (a case without one has no first answer yet); ``nbs``:
    ``_neighbours`` (computed when not given); ``only``: the pairs of which it is one end."""
    if not (study.warm_start and study.warm_mode == "second_pass"):
        return []
    out = []
    nbs = _neighbours(study, cases) if nbs is None else nbs
    if only is not None:
        ids = {only.case_id} | {n.case_id for n in nbs[only.case_id]}
        cases = [c for c in cases if c.case_id in ids]
    for c in cases:
        d = done.get(c.case_id)
        if d is None or d["row"]["status"] not in ("optimal", "failed"):
            continue
        tried = set(d["row"].get("tried_from") or ())
        out += [(c, nb) for nb in nbs[c.case_id] if first.get(nb.case_id)
                and nb.case_id not in tried
                and (only is None or only.case_id in (c.case_id, nb.case_id))]
    return out


def _keep_better(current: dict, attempt: dict, case: Case, neighbour: Case) -> dict:
    """The payload kept after a second-pass solve of ``case`` from ``neighbour``: the attempt's
    when it is optimal and ``current`` is not, or its objective is lower by more than
    ``SECOND_PASS_GAIN``; either way with both solves' cost and the neighbour in ``tried_from``."""
    f, r = current["row"], attempt["row"]
    cost = {k: (f.get(k) or 0) + (r.get(k) or 0) for k in ("cpu_time", "compile_cpu", "iterations_all")}
    shown = _shown(neighbour)
    cost["stages"] = f"{f.get('stages', '')} || from {shown}: {r.get('stages', '')}"
    cost["tried_from"] = list(f.get("tried_from") or ()) + [neighbour.case_id]
    j0, j1 = _objective(f, case.spec), _objective(r, case.spec)
    better = j1 is not None and (j0 is None or j1 < j0 - SECOND_PASS_GAIN * abs(j0))
    if better:
        was = (f"{f['status']}" if j0 is None else f"objective {j0:.6g}")
        row = dict(r, **cost, warm_started=True, warm_from=shown,
                   message=f"{r['message']} (solved again from the solution of its neighbour "
                           f"{shown}: {was} -> {j1:.6g})")
        return dict(row=row, guess=attempt.get("guess"))
    return dict(row=dict(f, **cost), guess=current.get("guess"))


def _progress(total: int, initial: int, enabled: bool):
    if not enabled:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:  # pragma: no cover - tqdm is in the study extra
        return None
    return tqdm(total=total, initial=initial, unit="case", desc="sweep", dynamic_ncols=True)


def run_study(study: Study, out_dir, *, scheduler: str | None = None, workers: int | None = None,
              serial: bool = False, progress: bool = True, max_cases: int | None = None,
              memory_limit: str | None = "auto") -> list[dict]:
    """Solve every case of ``study`` not already in ``out_dir``; returns the table rows.

    ``scheduler``: address of an existing Dask scheduler; else a ``LocalCluster`` with ``workers``
    processes (default: one per core), one thread each. ``serial=True`` solves in this process
    (the baseline, and what tests compare against). ``max_cases`` stops after that many new solves
    (to test resuming).
    """
    out = Path(out_dir)
    store = _Store(out)
    cases = study.validate_cases()
    done = {c.case_id: store.load(c) for c in cases}
    todo = [c for c in cases if done[c.case_id] is None]
    bar = _progress(len(cases), len(cases) - len(todo), progress)
    budget = len(todo) if max_cases is None else max(0, int(max_cases))

    def finish(case, payload, count=True):
        store.save(case, payload)
        done[case.case_id] = dict(row=payload["row"], guess=payload.get("guess"), values=case.values)
        if bar is not None and count:
            bar.update(1)

    def retries():
        """The retries (module doc), once every case has a first answer."""
        if any(done[c.case_id] is None for c in cases):
            return []
        return _retries(study, cases, done)

    def second_pass():
        """(the pairs of the second pass between the cases answered, the guesses they start
        from) (``run.warm_mode = "second_pass"``)."""
        first = {c.case_id: (done[c.case_id] or {}).get("guess") for c in cases}
        return _second_pass_pairs(study, cases, done, first), first

    def keep(case, nb, payload):
        current = dict(row=done[case.case_id]["row"], guess=done[case.case_id].get("guess"))
        finish(case, _keep_better(current, payload, case, nb), count=False)

    if serial or not todo:
        n_workers = 1
        chains = _chains(study, cases, n_workers)
        for ch in chains:
            warm, warm_from = None, ""
            for c in ch:
                if done[c.case_id] is not None:
                    if done[c.case_id].get("guess"):
                        warm, warm_from = done[c.case_id]["guess"], _shown(c)
                    continue
                if budget <= 0:
                    break
                payload = run_case(c.spec, warm if study.warm_start else None, study.base_dir,
                                   warm_from)
                budget -= 1
                finish(c, payload)
                if payload.get("guess"):
                    warm, warm_from = payload["guess"], _shown(c)
        for c, nb in retries():
            first = dict(row=done[c.case_id]["row"], guess=done[c.case_id].get("guess"))
            finish(c, _merge_retry(first, run_case(c.spec, done[nb.case_id]["guess"],
                                                   study.base_dir, _shown(nb)), nb), count=False)
        pairs, first = second_pass()
        for c, nb in pairs:
            keep(c, nb, run_case(c.spec, first[nb.case_id], study.base_dir, _shown(nb), direct=True))
    else:
        _run_dask(study, cases, done, finish, scheduler, workers, budget, memory_limit, retries,
                  keep)
    if bar is not None:
        bar.close()
    rows = _table_rows(study, cases, done)
    write_table(out, study, rows)
    return rows


def _run_dask(study, cases, done, finish, scheduler, workers, budget, memory_limit, retries,
              keep):
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        n = workers or os.cpu_count() or 1
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               memory_limit=memory_limit, dashboard_address=None,
                               silence_logs=40)
        client = Client(cluster)
    try:
        n_workers = max(1, len(client.scheduler_info().get("workers", {})) or (workers or 1))
        chains = _chains(study, cases, n_workers)
        pos = {id(ch): 0 for ch in chains}
        futures = as_completed()
        owner = {}
        submitted = 0

        def submit_next(ch, warm):
            """Submit the next unsolved case of ``ch`` from ``warm``: (guess, the case it came
            from) or None."""
            nonlocal submitted
            while pos[id(ch)] < len(ch):
                c = ch[pos[id(ch)]]
                if done[c.case_id] is not None:
                    if done[c.case_id].get("guess"):
                        warm = (done[c.case_id]["guess"], _shown(c))
                    pos[id(ch)] += 1
                    continue
                if submitted >= budget:
                    return
                guess, label = warm if (warm and study.warm_start) else (None, "")
                fut = client.submit(run_case, c.spec, guess, study.base_dir, label,
                                    key=f"case-{c.case_id}", pure=False)
                owner[fut.key] = (ch, c)
                futures.add(fut)
                submitted += 1
                return

        # the second pass streams: a pair starts as soon as both its cases have a first answer
        # (from the first pass's guesses: the answer does not depend on the order)
        nbs = _neighbours(study, cases) if study.warm_mode == "second_pass" else {}
        first = {c.case_id: (done[c.case_id] or {}).get("guess") for c in cases}
        second, started = {}, set()

        def submit_second(pairs):
            for c, nb in pairs:
                if (c.case_id, nb.case_id) in started:
                    continue
                started.add((c.case_id, nb.case_id))
                fut = client.submit(run_case, c.spec, first[nb.case_id], study.base_dir,
                                    _shown(nb), True, key=f"second-{c.case_id}-{nb.case_id}",
                                    pure=False)
                second[fut.key] = (c, nb)
                futures.add(fut)

        last = {}             # the last optimal solution of each chain: the next case's start
        for ch in chains:
            submit_next(ch, None)
        if nbs:   # the pairs whose cases were both answered before (a resumed study)
            submit_second(_second_pass_pairs(study, cases, done, first, nbs))
        for fut in futures:
            if fut.key in second:
                c, nb = second.pop(fut.key)
                try:
                    keep(c, nb, fut.result())
                except Exception:  # noqa: BLE001 - a lost second-pass solve leaves the first answer
                    pass
                continue
            ch, c = owner.pop(fut.key)
            try:
                payload = fut.result()
            except Exception as exc:  # noqa: BLE001 - the worker died or the task could not run
                payload = dict(row=dict(status="error", energy=None, duration=None, worst_margin=None,
                                        binding_limit="", solve_time=None, iterations=None,
                                        warm_started=False,
                                        message=f"worker failure: {type(exc).__name__}: {exc}"),
                               guess=None)
            finish(c, payload)
            pos[id(ch)] += 1
            if payload.get("guess"):
                last[id(ch)] = (payload["guess"], _shown(c))
            submit_next(ch, last.get(id(ch)))
            if nbs:
                first[c.case_id] = payload.get("guess")
                submit_second(_second_pass_pairs(study, cases, done, first, nbs, only=c))
        second = retries()
        futs = {client.submit(run_case, c.spec, done[nb.case_id]["guess"], study.base_dir,
                              _shown(nb), key=f"retry-{c.case_id}", pure=False): (c, nb)
                for c, nb in second}
        for fut in as_completed(list(futs)):
            c, nb = futs[fut]
            first = dict(row=done[c.case_id]["row"], guess=done[c.case_id].get("guess"))
            try:
                payload = _merge_retry(first, fut.result(), nb)
            except Exception:  # noqa: BLE001 - a lost retry leaves the first answer
                continue
            finish(c, payload, count=False)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _table_rows(study: Study, cases: list[Case], done: dict) -> list[dict]:
    rows = []
    for c in cases:
        d = done.get(c.case_id)
        if d is None:
            continue
        row = {k: c.values.get(k) for k in study.varied}
        row.update(case_id=c.case_id)
        row.update(d["row"])
        row["note"] = c.note
        rows.append({k: row.get(k) for k in list(study.varied) + list(COLUMNS)})
    return rows


def write_table(out: Path, study: Study, rows: list[dict]) -> Path:
    """Write ``results.csv`` (and ``results.parquet`` when pyarrow is installed), and
    ``study.json``: the study's name, description, objective type and varied keys (what
    ``trackopt report`` titles and draws by)."""
    meta = dict(name=study.name, description=study.description, varied=list(study.varied),
                objective=(study.base.get("objective") or {}).get("type", "energy"))
    (out / "study.json").write_text(json.dumps(meta, indent=1) + "\n")
    cols = list(study.varied) + list(COLUMNS)
    path = out / "results.csv"
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in cols})
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return path
    table = pa.table({k: [r.get(k) for r in rows] for k in cols})
    pq.write_table(table, out / "results.parquet")
    return path


def read_results(out_dir) -> list[dict]:
    """The rows of a study's ``results.csv`` (numbers as floats, empty cells as None)."""
    path = Path(out_dir) / "results.csv"
    if not path.is_file():
        raise FileNotFoundError(f"no results.csv in {str(out_dir)!r} (run trackopt sweep first)")
    rows = []
    with open(path, newline="") as fh:
        for r in csv.DictReader(fh):
            rows.append({k: _parse(v) for k, v in r.items()})
    return rows


def _parse(v: str):
    if v == "":
        return None
    if v in ("True", "False"):
        return v == "True"
    try:
        return float(v)
    except ValueError:
        return v
