"""Running a study: each case solved from its plain spec, on a Dask cluster (a local one sized to
the machine by default, or an existing scheduler) or serially in this process.

* No CasADi object crosses a process boundary: a task receives the case's problem spec (a dict of
  plain values) and an optional warm start (arrays), builds the problem itself, solves it and
  returns a plain row plus the trajectory arrays.
* Warm starts: the cases are arranged in chains along one numeric varied key (``run.continuation``,
  default the last numeric grid key); the client submits the next case of a chain when the previous
  one finishes, starting it from that solution (and, if that fails, again from the default guess).
  Chains are split so there are at least two per worker.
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

from .spec import Case, Study

#: Columns of the results table after the varied keys.
COLUMNS = ("case_id", "status", "energy", "duration", "worst_margin", "binding_limit",
           "solve_time", "iterations", "warm_started", "message")
_GUESS_FIELDS = ("t", "x", "y", "yaw", "speed", "curvature", "accel")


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


def _trajectory_payload(result) -> dict | None:
    traj = getattr(result, "trajectory", None)
    if not traj or str(result.status) != "optimal":
        return None
    try:
        return {f: np.asarray(traj[f], dtype=float).tolist() for f in _GUESS_FIELDS}
    except KeyError:
        return None


def run_case(spec: dict, warm: dict | None = None, base_dir: str | None = None) -> dict:
    """Solve one case from its plain problem spec; never raises (errors become a row).

    Returns ``{"row": {...}, "guess": {...} | None}`` with only plain values (picklable, JSON-able).
    ``warm`` is a previous solution's trajectory arrays (t, x, y, yaw, speed, curvature, accel);
    ``base_dir`` the folder relative file names of the spec are relative to (``Study.base_dir``).
    """
    t0 = time.perf_counter()
    try:
        from ..pipeline import solve
        from ..io.problem_file import problem_from_dict
        from ..solvers.guess import InitialGuess

        problem = problem_from_dict(spec, base_dir=base_dir)
        result, warm_used = None, False
        if warm is not None:
            try:
                result = solve(problem, guess=InitialGuess(**{k: np.asarray(v) for k, v in warm.items()},
                                                           note="warm start from a neighbouring case"))
                warm_used = True
            except ValueError:
                result = None
            if result is not None and str(result.status) != "optimal":
                result, warm_used = None, False
        if result is None:
            result = solve(problem)
        row = _result_row(result)
        row["warm_started"] = warm_used
        if row["solve_time"] is None:
            row["solve_time"] = time.perf_counter() - t0
        return dict(row=row, guess=_trajectory_payload(result))
    except Exception as exc:  # noqa: BLE001 - a case that raises is recorded, never stops the study
        tb = traceback.extract_tb(exc.__traceback__)
        where = f" at {Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else ""
        return dict(row=dict(status="error", energy=None, duration=None, worst_margin=None,
                             binding_limit="", solve_time=time.perf_counter() - t0, iterations=None,
                             warm_started=False,
                             message=f"{type(exc).__name__}: {exc}{where}"), guess=None)


def _chains(study: Study, cases: list[Case], n_workers: int) -> list[list[Case]]:
    """Arrange cases into chains of neighbours along the continuation key."""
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
    chains = [sorted(g, key=lambda c: c.values[key]) for g in groups.values()]
    target = max(2 * n_workers, 1)
    while len(chains) < target and any(len(ch) > 1 for ch in chains):
        longest = max(range(len(chains)), key=lambda i: len(chains[i]))
        ch = chains.pop(longest)
        mid = len(ch) // 2
        chains += [ch[:mid], ch[mid:]]
    return chains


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

    def finish(case, payload):
        store.save(case, payload)
        done[case.case_id] = dict(row=payload["row"], guess=payload.get("guess"), values=case.values)
        if bar is not None:
            bar.update(1)

    if serial or not todo:
        n_workers = 1
        chains = _chains(study, cases, n_workers)
        for ch in chains:
            warm = None
            for c in ch:
                if done[c.case_id] is not None:
                    warm = done[c.case_id].get("guess")
                    continue
                if budget <= 0:
                    break
                payload = run_case(c.spec, warm if study.warm_start else None, study.base_dir)
                budget -= 1
                finish(c, payload)
                warm = payload.get("guess")
    else:
        _run_dask(study, cases, done, finish, scheduler, workers, budget, memory_limit)
    if bar is not None:
        bar.close()
    rows = _table_rows(study, cases, done)
    write_table(out, study, rows)
    return rows


def _run_dask(study, cases, done, finish, scheduler, workers, budget, memory_limit):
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
            nonlocal submitted
            while pos[id(ch)] < len(ch):
                c = ch[pos[id(ch)]]
                if done[c.case_id] is not None:
                    warm = done[c.case_id].get("guess")
                    pos[id(ch)] += 1
                    continue
                if submitted >= budget:
                    return
                fut = client.submit(run_case, c.spec, warm if study.warm_start else None,
                                    study.base_dir, key=f"case-{c.case_id}", pure=False)
                owner[fut.key] = (ch, c)
                futures.add(fut)
                submitted += 1
                return

        for ch in chains:
            submit_next(ch, None)
        for fut in futures:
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
            submit_next(ch, payload.get("guess"))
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
        rows.append({k: row.get(k) for k in list(study.varied) + list(COLUMNS)})
    return rows


def write_table(out: Path, study: Study, rows: list[dict]) -> Path:
    """Write ``results.csv`` (and ``results.parquet`` when pyarrow is installed)."""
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
