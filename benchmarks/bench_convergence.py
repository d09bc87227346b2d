"""Convergence of the quasi-steady OCP: iterations, grid consistency and multi-start, against the
engine of an earlier checkout measured in the same run (not a test: no timing assertions).

    python benchmarks/bench_convergence.py --before /path/to/checkout --out table.md
    python benchmarks/bench_convergence.py --before /path/to/checkout --only uturn_20deg \
        --sections shipped,starts
    python benchmarks/bench_convergence.py --before /path/to/checkout --sections grid --timeout 400

Every case runs in a fresh subprocess with one checkout's package on ``PYTHONPATH`` (this one,
or ``--before``'s). Sections (``--sections``):

* ``shipped``: every plane problem of ``problems/`` at its shipped intervals, solved as
  ``trackopt.solve`` does (seeded where the file says so), before and after: status, IPOPT
  iterations summed over every attempt (grid sequence, restarts, refinements) and the attempts
  (intervals:iterations, ``t`` the minimum-time first stage, ``r`` restarted, ``+`` solved
  next on twice the intervals or the next stage), CPU and
  wall time of the whole ``trackopt.solve`` call in the worker (build included), energy;
  ``--before-variant NAME=JSON`` sets a constant of the engine (``trackopt.solvers``) in the
  before run (``--before . --before-variant 'CONTROLS="constant"'``: this engine against itself).
* ``grid``: this checkout at 50/100/200/400 intervals: energy, iterations, CPU, and the
  deviation of each from the 400-interval energy (goal: 100 within 1 %); with ``--variant
  NAME=JSON`` (repeatable) also this checkout with a constant of
  the engine (``trackopt.solvers``) changed, e.g. ``--variant 'CONTROLS="constant"'`` or
  ``--variant DEFAULT_DEGREE=2`` (the Radau degree of problems that do not set one).
* ``homotopy``, ``lattice`` (not in the default ``--sections``): ideas measured and not adopted,
  a minimum-time solve first and the energy problem warm from it; the lattice seed of
  ``trackopt.planners`` on every problem.
* ``starts``: ``trackopt.solvers.multistart.multistart(problem, k)`` (default k = 8, the
  default guesses, in parallel processes) against the default solve of ``shipped``: the best
  start's objective, the gap of the default solve to it, every start's objective.

A case that does not finish within ``--timeout`` seconds is reported as "timeout". CPU time is the
steadier figure on a shared machine; the load average is printed at the start and the end.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

from _cases import ENGINE_LOOKUP, plane_problems

ROOT = Path(__file__).resolve().parents[1]
GRID = (50, 100, 200, 400)

_WORKER = ENGINE_LOOKUP + r"""
import json, sys, time
import trackopt
collocation = Engine()  # the engine's names, wherever they are (_cases.Engine)
path, n, k = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
for name, value in json.loads(sys.argv[4]).items():   # a --variant: an engine constant changed
    setattr(collocation, name, value)
p = trackopt.load_problem(path)
if n > 0:
    p = p.with_options(intervals=n)
c0, t0 = time.process_time(), time.perf_counter()
first = []
if k > 1:
    from trackopt.solvers.multistart import multistart
    r = multistart(p, k)
elif k == -1:       # homotopy: the minimum-time problem first, the energy problem from it
    import dataclasses
    from trackopt.solvers.collocation import WARM_OPTIONS, Collocation, _guess_from_result
    from trackopt.solvers.guess import default_guess
    q = p.replace(objective=dataclasses.replace(p.objective, type="time"))
    r0 = Collocation().solve(q, default_guess(q))
    first = [(h.intervals, h.iterations or 0, "refined") for h in r0.refinements] or [
        (r0.stats["intervals"], r0.stats["iterations"], "refined")]
    if hasattr(p.solver, "homotopy"):
        p = p.with_options(homotopy="none")     # the stages by hand, as in the code before it
    r = Collocation(ipopt=tuple(WARM_OPTIONS.items())).solve(p, _guess_from_result(r0))
elif k == -2:       # the lattice seed (trackopt.planners), whatever the problem file says
    from trackopt import planners
    from trackopt.solvers.collocation import Collocation
    _, g = planners.plan_and_seed(p, planner="lattice")
    r = Collocation().solve(p, g)
else:
    r = trackopt.solve(p)
cpu, wall = time.process_time() - c0, time.perf_counter() - t0
s = r.stats
hist = list(getattr(r, "refinements", ()) or ())
hom = s.get("homotopy")
if hom:             # the minimum-time first stage of Collocation.solve
    first = [(hom["intervals"], hom["iterations"], "time")]
att = first + [(h.intervals, h.iterations or 0, h.then or "") for h in hist]
if first and not hist:
    att.append((s.get("intervals"), int(s.get("iterations", 0)), ""))
it = sum(a[1] for a in att) if att else int(s.get("iterations", 0))
starts = [dict(objective=float(d["objective"]), status=str(d["status"]), iterations=d["iterations"],
               cpu=d.get("solve_cpu")) for d in s.get("starts", [])]
print("RESULT " + json.dumps(dict(status=str(r.status), iterations=int(it), attempts=att,
      cpu=cpu, wall=wall, energy=float(r.energy), duration=float(r.duration),
      intervals=int(s.get("intervals", 0)), starts=starts, best_start=s.get("best_start"),
      workers=s.get("start_workers"), energy_fine=s.get("energy_fine_grid"))))
"""


def run_case(checkout: Path, name: str, n: int, k: int, timeout: float, variant=None) -> dict:
    env = dict(os.environ, PYTHONPATH=str(checkout), MPLBACKEND="Agg")
    path = str(ROOT / "problems" / f"{name}.toml")
    t0 = time.perf_counter()
    try:
        # cwd: the checkout, since ``python -c`` puts the working directory first on sys.path
        out = subprocess.run([sys.executable, "-c", _WORKER, path, str(n), str(k),
                              json.dumps(variant or {})], env=env,
                             capture_output=True, text=True, timeout=timeout, cwd=str(checkout))
    except subprocess.TimeoutExpired:
        return dict(status="timeout", wall=time.perf_counter() - t0)
    for line in out.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    return dict(status="error: " + (out.stderr.strip().splitlines() or ["?"])[-1][:100])


def _attempts(r):
    if not r.get("attempts"):
        return "-"
    mark = {"restarted": "r", "refined": "+", "time": "t"}
    return " ".join(f"{n}:{it}{mark.get(then, '')}" for n, it, then in r["attempts"])


def _e(r, unit=1e6, fmt=".4f"):
    return format(r["energy"] / unit, fmt) if r.get("status") == "optimal" else r.get("status", "-")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True, help="a checkout of the 'before' engine (e.g. a "
                    "git worktree of ff239d7)")
    ap.add_argument("--timeout", type=float, default=300.0, help="seconds per case")
    ap.add_argument("--only", nargs="*", help="problem names (default: every plane problem)")
    ap.add_argument("--sections", default="shipped,grid,starts")
    ap.add_argument("--starts", type=int, default=8)
    ap.add_argument("--out", help="also write the tables to this file")
    ap.add_argument("--variant", action="append", default=[], metavar="NAME=JSON",
                    help="grid section: also this checkout with a constant of "
                         "the engine (trackopt.solvers) set (repeatable), e.g. "
                         "'CONTROLS=\"constant\"'")
    ap.add_argument("--before-variant", action="append", default=[], metavar="NAME=JSON",
                    help="shipped section: the 'before' run with a constant of "
                         "the engine (trackopt.solvers) set (repeatable), e.g. --before . "
                         "--before-variant 'CONTROLS=\"constant\"': this checkout against itself "
                         "with that constant")
    a = ap.parse_args(argv)
    before_variant = dict((v.partition("=")[0], json.loads(v.partition("=")[2]))
                          for v in a.before_variant)
    names = a.only or plane_problems()
    sections = a.sections.split(",")
    before = Path(a.before).resolve()
    lines = [f"command: python benchmarks/bench_convergence.py {' '.join(argv or sys.argv[1:])}",
             f"before: {before}; after: {ROOT}",
             f"load average at start: {' '.join(f'{v:.2f}' for v in os.getloadavg())}", ""]

    def emit(s=""):
        print(s, flush=True)
        lines.append(s)

    for s in lines[:-1]:
        print(s, flush=True)
    shipped = {}
    if "shipped" in sections:
        emit("## Shipped plane problems at their intervals: before -> after")
        emit("")
        emit("| problem | status b/a | iterations b -> a | attempts before | attempts after "
             "| CPU s b -> a | wall s b -> a | energy MJ b -> a |")
        emit("|---|---|---|---|---|---|---|---|")
        for name in names:
            rb = run_case(before, name, 0, 1, a.timeout, before_variant)
            ra = run_case(ROOT, name, 0, 1, a.timeout)
            shipped[name] = ra
            emit(f"| {name} | {rb['status']}/{ra['status']} | {rb.get('iterations', '-')} -> "
                 f"{ra.get('iterations', '-')} | {_attempts(rb)} | {_attempts(ra)} | "
                 f"{rb.get('cpu', float('nan')):.1f} -> {ra.get('cpu', float('nan')):.1f} | "
                 f"{rb.get('wall', float('nan')):.1f} -> {ra.get('wall', float('nan')):.1f} | "
                 f"{_e(rb)} -> {_e(ra)} |")
        emit("")
    variants = [("this", None)] + [(v, {v.partition("=")[0]: json.loads(v.partition("=")[2])})
                                   for v in a.variant]
    if "grid" in sections:
        emit("## The objective on 50/100/200/400 intervals (after): energy in MJ, the duration in s "
             "for a minimum-time problem; deviation from 400; CPU 400/100: the ratio of the "
             "solves' CPU times")
        emit("")
        emit("| problem | engine | " + " | ".join(f"{n}: MJ or s (it., CPU s)" for n in GRID)
             + " | 100 vs 400 | CPU 400/100 |")
        emit("|---|---|" + "---|" * (len(GRID) + 2))
        for name, (tag, variant) in ((n, v) for n in names for v in variants):
            rs = {n: run_case(ROOT, name, n, 1, a.timeout, variant) for n in GRID}
            ref = rs[400]
            key, unit, f = ("duration", 1.0, ".2f") if name.endswith("min_time") else ("energy", 1e6,
                                                                                      ".4f")
            cells = []
            for n in GRID:
                r = rs[n]
                cells.append(f"{format(r[key] / unit, f)} ({r.get('iterations', '-')}, "
                             f"{r.get('cpu', float('nan')):.1f})"
                             if r.get("status") == "optimal" else str(r.get("status")))
            dev = ratio = "-"
            if ref.get("status") == rs[100].get("status") == "optimal":
                dev = f"{100 * (rs[100][key] / ref[key] - 1):+.2f} %"
                ratio = f"{ref['cpu'] / rs[100]['cpu']:.1f}"
            emit(f"| {name} | {tag} | " + " | ".join(cells) + f" | {dev} | {ratio} |")
        emit("")
    if "starts" in sections:
        emit(f"## Default solve against the best of {a.starts} starts (after)")
        emit("")
        emit("| problem | default objective | best objective (start) | gap | wall s (workers) | "
             "objective of each start |")
        emit("|---|---|---|---|---|---|")
        for name in names:
            d = shipped.get(name) or run_case(ROOT, name, 0, 1, a.timeout)
            m = run_case(ROOT, name, 0, a.starts, a.timeout * a.starts)
            if m.get("status") != "optimal" or not m.get("starts"):
                emit(f"| {name} | - | {m.get('status')} | - | - | - |")
                continue
            time_obj = name.endswith("min_time")
            dv = d.get("duration") if time_obj else d.get("energy")
            best = m["starts"][m["best_start"]]["objective"]
            gap = f"{100 * (dv / best - 1):+.2f} %" if d.get("status") == "optimal" else d["status"]
            unit, f = (1.0, ".1f") if time_obj else (1e6, ".4f")
            each = ", ".join(format(s["objective"] / unit, f) if s["status"] == "optimal"
                             else s["status"] for s in m["starts"])
            emit(f"| {name} | {format(dv / unit, f) if dv is not None else '-'} | "
                 f"{format(best / unit, f)} ({m['best_start']}) | {gap} | "
                 f"{m.get('wall', float('nan')):.0f} wall ({m.get('workers')}) | {each} |")
        emit("(objectives in MJ, s for the minimum-time problem)")
        emit("")
    if "homotopy" in sections or "lattice" in sections:
        emit("## Tried, not adopted (after): a minimum-time solve first, then the energy problem "
             "from it; the lattice seed")
        emit("")
        emit("| problem | default: iterations, CPU s, energy MJ | min-time first: iterations "
             "(attempts), CPU s, energy MJ | lattice seed: iterations, CPU s, energy MJ |")
        emit("|---|---|---|---|")
        for name in names:
            d = shipped.get(name) or run_case(ROOT, name, 0, 1, a.timeout)
            cells = [f"{d.get('iterations', '-')}, {d.get('cpu', float('nan')):.1f}, {_e(d)}"]
            for mode, sec in ((-1, "homotopy"), (-2, "lattice")):
                if sec not in sections or (mode == -1 and name.endswith("min_time")):
                    cells.append("-")
                    continue
                r = run_case(ROOT, name, 0, mode, a.timeout)
                att = f" ({_attempts(r)})" if mode == -1 else ""
                cells.append(f"{r.get('iterations', '-')}{att}, {r.get('cpu', float('nan')):.1f}, "
                             f"{_e(r)}")
            emit(f"| {name} | " + " | ".join(cells) + " |")
        emit("")
    emit(f"load average at the end: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    if a.out:
        Path(a.out).write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
