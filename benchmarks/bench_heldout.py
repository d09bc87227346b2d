"""The quasi-steady engine on plane problems nobody tuned it on: random problems drawn from a seed
(vehicle, soil, slope and its direction, start heading, goal distance and bearing, objective,
traction margin, speed cap, intervals), solved by this checkout and by each reference checkout in
the same run, case by case, in fresh subprocesses (not a test: no timing assertions).

    python benchmarks/bench_heldout.py --seed 1 --n 12 --ref /path/to/older/checkout
    python benchmarks/bench_heldout.py --seed 2 --n 12 --ref A --ref B --out table.md
    python benchmarks/bench_heldout.py --seed 3 --n 10 --variant 'MERGE_PAIRS=false'
    python benchmarks/bench_heldout.py --turns 7 --n 8 --variant 'TIME_STAGE=false & RELEASE_WARM=true'
    python benchmarks/bench_heldout.py --shipped --only uturn_20deg --variant 'STAGE_FRACTION=null'
    python benchmarks/bench_heldout.py --seed 1 --n 10 --intervals 400 --ref /path/to/older/checkout

The shipped problems are what the engine's changes were measured on (``bench_engine.py``,
``bench_convergence.py``); these are the held-out set: report each seed separately. Every problem
is written as a problem file (the keys every checkout since the first engine reads) into a
temporary folder, so each checkout reads the same file. Columns per checkout: status, IPOPT
iterations (summed over the attempts), CPU s of the whole ``trackopt.solve`` call in its process,
the objective (MJ for energy and weighted, s for time); per case the CPU ratio reference / this
checkout and the objective's relative difference. A case that does not finish within
``--timeout`` seconds of wall time is "timeout".
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import tempfile
from pathlib import Path

from _cases import ENGINE_LOOKUP, run_worker
from _random_problems import draw, turns
from _random_problems import toml as _toml

ROOT = Path(__file__).resolve().parents[1]

_WORKER = ENGINE_LOOKUP + r"""
import json, sys, time
import trackopt
collocation = Engine()  # the engine's names, wherever they are (_cases.Engine)
for name, value in json.loads(sys.argv[2]).items():   # a --variant: an engine constant changed
    setattr(collocation, name, value)
p = trackopt.load_problem(sys.argv[1])
c0 = time.process_time()
r = trackopt.solve(p)
cpu = time.process_time() - c0
s = r.stats
hist = [h if isinstance(h, dict) else h.__dict__
        for h in (getattr(r, "refinements", None) or s.get("refinements") or [])]
it = sum(h.get("iterations") or 0 for h in hist) if hist else s.get("iterations", 0)
it += (s.get("homotopy") or {}).get("iterations", 0) or 0
it += ((s.get("fallback") or {}).get("homotopy") or {}).get("iterations", 0) or 0  # 1st try's
pl = s.get("plain") or {}          # the other of a turn's two solves (TURN_PLAIN)
it += (pl.get("staged") or {}).get("iterations", 0) if pl.get("kept") else pl.get("iterations", 0)
print("RESULT " + json.dumps(dict(status=str(r.status), iterations=int(it or 0), cpu=float(cpu),
      energy=float(r.energy), duration=float(r.duration))))
"""


#: ``--shipped``: the plane problems of ``problems/`` (read from this checkout's files by every
#: checkout: the reference's own problem files may differ).
SHIPPED_PLANE = ("gentle_climb", "side_slope_traverse", "steep_climb_min_time",
                 "steep_climb_switchback", "uturn_20deg", "plane_obstacles")


def _shipped(name: str) -> dict:
    """The spec of a shipped problem (its file's tables), its path under ``_path``."""
    import tomllib

    path = ROOT / "problems" / f"{name}.toml"
    spec = tomllib.loads(path.read_text())
    spec.setdefault("name", name)
    spec.setdefault("solver", {}).setdefault("intervals", "-")
    spec["_path"] = path
    return spec


def run(checkout: Path, path: Path, timeout: float, overrides: dict | None = None) -> dict:
    return run_worker(checkout, _WORKER, [str(path), json.dumps(overrides or {})], timeout)


def objective(spec: dict, r: dict) -> float:
    if r.get("status") != "optimal":
        return math.nan
    kind = spec["objective"]["type"]
    if kind == "time":
        return r["duration"]
    if kind == "weighted":
        return (r["energy"] + spec["objective"]["time_weight"] * r["duration"]) / 1e6
    return r["energy"] / 1e6


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--n", type=int, default=12)
    ap.add_argument("--turns", type=int, default=None, metavar="SEED",
                    help="the random turning manoeuvres of bench_starts.py (U-turns, 90-degree "
                         "turns) of this seed instead of the traverses")
    ap.add_argument("--shipped", action="store_true",
                    help="the shipped plane problems (SHIPPED_PLANE) instead of drawn ones")
    ap.add_argument("--only", nargs="*", default=None, help="only these cases (by name)")
    ap.add_argument("--ref", action="append", default=[], help="a reference checkout (repeatable)")
    ap.add_argument("--variant", action="append", default=[], metavar="NAME=JSON",
                    help="also this checkout with a constant of the engine (trackopt.solvers) set "
                         "(repeatable; several constants joined by ' & '), e.g. "
                         "'TIME_IPOPT={\"mu_strategy\": \"adaptive\"}'")
    ap.add_argument("--intervals", type=int, default=None,
                    help="solve every problem on this many intervals instead of its own (e.g. "
                         "400: the grid sequence, collocation.grid_sequence)")
    ap.add_argument("--timeout", type=float, default=300.0)
    ap.add_argument("--out", help="also write the table to this file")
    args = ap.parse_args(argv)
    checkouts = [("this", ROOT, None)] + [(Path(r).name, Path(r), None) for r in args.ref]
    for v in args.variant:          # NAME=JSON, or several joined by " & "
        pairs = [part.strip().partition("=") for part in v.split(" & ")]
        checkouts.append((f"this with {v}", ROOT,
                          {name: json.loads(value) for name, _, value in pairs}))
    if args.turns is not None:      # the turning manoeuvres of bench_starts.py instead
        sys.path.insert(0, str(Path(__file__).resolve().parent))

        specs = turns(args.turns, args.n)
        for spec in specs:
            spec.pop("_kind", None)
    elif args.shipped:
        specs = [_shipped(name) for name in SHIPPED_PLANE]
    else:
        specs = draw(args.seed, args.n)
    if args.only:
        specs = [s for s in specs if s["name"] in args.only]
    if args.intervals:
        for spec in specs:
            spec.pop("_path", None)         # (a shipped problem: written out with the override)
            spec.setdefault("solver", {})["intervals"] = int(args.intervals)
    kind = ("shipped" if args.shipped else
            f"{'turns' if args.turns is not None else 'seed'} "
            f"{args.seed if args.turns is None else args.turns}")
    if args.intervals:
        kind += f", {args.intervals} intervals"
    lines = [f"{kind}, {len(specs)} problems; load average at start "
             f"{' '.join(f'{v:.2f}' for v in os.getloadavg())}", ""]
    head = ["case", "problem"] + [f"{name}: status, it., CPU s, objective" for name, _, _ in checkouts]
    head += [f"CPU {name}/this, objective vs this" for name, _, _ in checkouts[1:]]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    print("\n".join(lines), flush=True)
    cpu = {name: [] for name, _, _ in checkouts}
    with tempfile.TemporaryDirectory() as tmp:
        for spec in specs:
            path = spec.pop("_path", None) or Path(tmp) / f"{spec['name']}.toml"
            if not path.exists():
                path.write_text(_toml(spec))
            res = [run(c, path, args.timeout, o) for _, c, o in checkouts]
            desc = (f"{spec['soil'].get('preset', '-')} {spec['terrain'].get('slope_deg', '-')} "
                    f"deg, {spec['objective']['type']}, N={spec['solver']['intervals']}")
            cells = [spec["name"], desc]
            for (name, _, _), r in zip(checkouts, res):
                o = objective(spec, r)
                cells.append(f"{r['status']}, {r.get('iterations', '-')}, "
                             f"{r.get('cpu', math.nan):.2f}, {o:.5g}")
                if r.get("status") in ("optimal", "infeasible", "failed"):
                    cpu[name].append(r["cpu"])
            for r in res[1:]:
                c0 = res[0].get("cpu", math.nan)
                ratio = r.get("cpu", math.nan) / c0 if c0 else math.nan
                o0, o1 = objective(spec, res[0]), objective(spec, r)
                rel = 100 * (o1 / o0 - 1) if o0 and math.isfinite(o0) and math.isfinite(o1) else math.nan
                cells.append(f"{ratio:.2f}x, " + ("-" if math.isnan(rel) else f"{rel:+.2f} %"))
            row = "| " + " | ".join(cells) + " |"
            lines.append(row)
            print(row, flush=True)
    lines.append("")
    for name, v in cpu.items():
        if v:
            lines.append(f"{name}: {len(v)} answered, median CPU {statistics.median(v):.2f} s, "
                         f"total {sum(v):.1f} s")
    lines.append(f"load average at end {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print("\n".join(lines[-len(cpu) - 2:]))
    if args.out:
        Path(args.out).write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
