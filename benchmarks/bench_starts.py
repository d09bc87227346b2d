"""The default quasi-steady solve against the best of ``k`` starts, per problem: how far the
optimum IPOPT lands on from the default start is from the best one the engine can find, and what
each start costs (not a test: no timing assertions).

    python benchmarks/bench_starts.py --shipped --k 8
    python benchmarks/bench_starts.py --seed 1 --n 10 --k 8 --out table.md
    python benchmarks/bench_starts.py --turns 7 --n 8 --k 8
    python benchmarks/bench_starts.py --shipped --seed 1 --n 6 --turns 7 --rule
    python benchmarks/bench_starts.py --turns 7 --n 8 --k 1 --rule     # the rule alone

Problems: ``--shipped`` the shipped plane problems (``_cases.plane_problems``); ``--seed K --n N``
the held-out random plane problems of ``bench_heldout.py`` (its generator, imported); ``--turns
K --n N`` random turning manoeuvres (a U-turn or a 90-degree turn over 10-40 m on a random slope,
soil and slope direction, energy or weighted objective; ``turns``), which the held-out draw,
mostly point-to-point traverses of 40-160 m, has few of.

Per problem, each in a fresh subprocess with this checkout on ``PYTHONPATH``: the default solve as
``trackopt.solve`` runs it with ``[solver] starts = 1`` (``one``), then every start of
``trackopt.solvers.multistart.start_guesses`` (``k`` of them; start 0 is the default solve again,
so it is not repeated) and the default guess without the minimum-time first stage (``nohom``);
no starts when the default is the pre-check's "infeasible".
Columns: the objective of each (MJ for energy and weighted, s for time), the best, the gap of the
default to it, CPU s of each (``time.process_time`` of the ``Collocation.solve`` call in its
process). ``--rule``: also ``trackopt.solve`` with ``[solver] starts = "auto"`` (the automatic
rule, ``trackopt.solvers.multistart.auto_starts``), its objective, gap and CPU (the parent
process and its start workers), and the rule's inputs (``heading_change`` in degrees and
``turning_share``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
from pathlib import Path


sys.path.insert(0, str(Path(__file__).resolve().parent))
from _cases import plane_problems, run_worker  # noqa: E402
from _random_problems import draw, turns  # noqa: E402
from _random_problems import toml as _toml  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

_WORKER = r"""
import json, os, sys, time
import trackopt
from trackopt.solvers.collocation import Collocation
from trackopt.solvers.guess import default_guess
from trackopt.solvers.multistart import _start_problems, start_guesses
path, which, k = sys.argv[1], sys.argv[2], int(sys.argv[3])
p = trackopt.load_problem(path)
extra = {}
c0 = time.process_time()
if which == "one":
    r = trackopt.solve(p.with_options(starts=1))
elif which == "rule":
    r = trackopt.solve(p.with_options(starts="auto"))
    ch = os.times()
    extra = dict(children_cpu=ch.children_user + ch.children_system,
                 starts=[d["start"] for d in r.stats.get("starts", [])],
                 best_start=r.stats.get("best_start"))
elif which == "nohom":
    r = Collocation().solve(p.with_options(homotopy="none"), default_guess(p))
else:
    i = int(which)
    g = start_guesses(p, k)
    if i >= len(g):
        print("RESULT " + json.dumps(dict(status="none")))
        sys.exit()
    r = Collocation().solve(_start_problems(p, len(g))[i], g[i])
cpu = time.process_time() - c0 + extra.pop("children_cpu", 0.0)
print("RESULT " + json.dumps(dict(status=str(r.status), cpu=cpu, objective=p.objective.value(r.energy, r.duration),
      fine=r.stats.get("energy_fine_grid"), energy=r.energy, **extra)))
"""


def run(path: Path, which: str, k: int, timeout: float) -> dict:
    return run_worker(ROOT, _WORKER, [str(path), which, str(k)], timeout)


def _scale(kind, r):
    """The objective in the table's unit: s for time, MJ otherwise (nan when not optimal)."""
    if r.get("status") != "optimal":
        return math.nan
    return r["objective"] if kind == "time" else r["objective"] / 1e6


def _rule_inputs(path) -> str:
    """The inputs of ``auto_starts`` for the problem file ``path``."""
    sys.path.insert(0, str(ROOT))
    import trackopt
    from trackopt.solvers.multistart import heading_change, turning_share

    p = trackopt.load_problem(path)
    return f"{math.degrees(heading_change(p)):.0f}, {turning_share(p):.3f}"


def _fmt(v, r=None):
    if math.isfinite(v):
        return f"{v:.5g}"
    return str((r or {}).get("status", "-"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shipped", action="store_true", help="the shipped plane problems")
    ap.add_argument("--seed", type=int, action="append", default=[],
                    help="held-out random problems of this seed (repeatable)")
    ap.add_argument("--turns", type=int, action="append", default=[],
                    help="random turning manoeuvres of this seed (repeatable)")
    ap.add_argument("--n", type=int, default=10, help="problems per seed")
    ap.add_argument("--k", type=int, default=8, help="starts of start_guesses")
    ap.add_argument("--rule", action="store_true", help="also trackopt.solve as shipped")
    ap.add_argument("--jobs", type=int, default=2, help="subprocesses at a time")
    ap.add_argument("--timeout", type=float, default=300.0)
    ap.add_argument("--out", help="also write the table to this file")
    ap.add_argument("--rows-out", help="also write the rows as JSON to this file")
    args = ap.parse_args(argv)
    from concurrent.futures import ThreadPoolExecutor

    lines = [f"command: python benchmarks/bench_starts.py {' '.join(argv or sys.argv[1:])}",
             f"load average at start: {' '.join(f'{v:.2f}' for v in os.getloadavg())}", ""]
    print("\n".join(lines), flush=True)
    head = (["problem", "kind", "default (CPU s)", "no homotopy (CPU s)"]
            + [f"start {i}" for i in range(1, args.k)] + ["best (start)", "gap default",
                                                           "CPU s of the k starts"])
    if args.rule:
        head += ["heading change deg, turning share", "auto (starts run; CPU s)", "gap auto"]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    print("\n".join(lines[-2:]), flush=True)
    rows = []
    with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(args.jobs) as pool:
        cases = []
        if args.shipped:
            cases += [(n, ROOT / "problems" / f"{n}.toml", "time" if n.endswith("min_time") else
                       "energy", "shipped") for n in plane_problems()]
        specs = [s for seed in args.seed for s in draw(seed, args.n)]
        specs += [s for seed in args.turns for s in turns(seed, args.n)]
        for spec in specs:
            kind = spec.pop("_kind", "held-out")
            path = Path(tmp) / f"{spec['name']}.toml"
            path.write_text(_toml(spec))
            cases.append((spec["name"], path, spec["objective"]["type"],
                          f"{kind}, {spec['soil']['preset']} {spec['terrain']['slope_deg']} deg, "
                          f"{spec['objective']['type']}"))
        for name, path, obj, kind in cases:
            which = ["one", "nohom"] + [str(i) for i in range(1, args.k)] + (["rule"] if args.rule
                                                                            else [])
            first = run(path, "one", args.k, args.timeout)
            if first.get("status") == "infeasible":      # the pre-check's answer: nothing to start
                which = ["one"]
            res = dict(zip(which, [first] + list(pool.map(
                lambda w: run(path, w, args.k, args.timeout), which[1:]))))
            for w in ["nohom"] + [str(i) for i in range(1, args.k)] + ["rule"]:
                res.setdefault(w, dict(status="none"))
            val = {w: _scale(obj, r) for w, r in res.items()}
            starts = ["one"] + [str(i) for i in range(1, args.k)]
            finite = [w for w in starts if math.isfinite(val[w])]
            best = min(finite, key=lambda w: val[w]) if finite else None
            bv = val[best] if best else math.nan
            gap = 100 * (val["one"] / bv - 1) if best and math.isfinite(val["one"]) else math.nan
            cpu_k = sum(res[w].get("cpu", 0.0) or 0.0 for w in starts)
            if res["one"].get("status") == "infeasible":
                lines.append(f"| {name} | {kind} | infeasible (pre-check) |")
                print(lines[-1], flush=True)
                continue
            cells = [name, kind, f"{_fmt(val['one'], res['one'])} ({res['one'].get('cpu', math.nan):.1f})",
                     f"{_fmt(val['nohom'], res['nohom'])} ({res['nohom'].get('cpu', math.nan):.1f})"]
            cells += [_fmt(val[str(i)], res[str(i)]) if res[str(i)]["status"] != "none" else "n/a"
                      for i in range(1, args.k)]
            cells += [f"{_fmt(bv)} ({0 if best == 'one' else best})",
                      "-" if math.isnan(gap) else f"{gap:+.2f} %", f"{cpu_k:.1f}"]
            row = dict(name=name, kind=kind, results=res, best=best)
            if args.rule:
                rr = res["rule"]
                g2 = 100 * (val["rule"] / bv - 1) if best and math.isfinite(val["rule"]) else math.nan
                cells += [_rule_inputs(path),
                          f"{_fmt(val['rule'], rr)} ({len(rr.get('starts') or []) or 1}; "
                          f"{rr.get('cpu', math.nan):.1f})", "-" if math.isnan(g2) else f"{g2:+.2f} %"]
            rows.append(row)
            line = "| " + " | ".join(cells) + " |"
            lines.append(line)
            print(line, flush=True)
    lines += ["", f"load average at end: {' '.join(f'{v:.2f}' for v in os.getloadavg())}"]
    print(lines[-1])
    if args.out:
        Path(args.out).write_text("\n".join(lines) + "\n")
    if args.rows_out:
        Path(args.rows_out).write_text(json.dumps(rows, indent=1, default=str) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
