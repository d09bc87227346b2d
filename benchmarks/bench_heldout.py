"""The quasi-steady engine on plane problems nobody tuned it on: random problems drawn from a seed
(vehicle, soil, slope and its direction, start heading, goal distance and bearing, objective,
traction margin, speed cap, intervals), solved by this checkout and by each reference checkout in
the same run, case by case, in fresh subprocesses (not a test: no timing assertions).

    python benchmarks/bench_heldout.py --seed 1 --n 12 --ref /path/to/older/checkout
    python benchmarks/bench_heldout.py --seed 2 --n 12 --ref A --ref B --out table.md
    python benchmarks/bench_heldout.py --seed 3 --n 10 --variant 'MERGE_PAIRS=false'
    python benchmarks/bench_heldout.py --turns 7 --n 8 --variant 'TIME_STAGE=false & RELEASE_WARM=true'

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

import numpy as np
from _cases import run_worker

ROOT = Path(__file__).resolve().parents[1]
SOILS = ("dry_sand", "sandy_loam", "clay", "dry_sandy_loam", "heavy_clay", "lete_sand")
OBJECTIVES = ("energy", "energy", "energy", "time", "weighted")

_WORKER = r"""
import json, sys, time
import trackopt
import trackopt.solvers.collocation as collocation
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
print("RESULT " + json.dumps(dict(status=str(r.status), iterations=int(it or 0), cpu=float(cpu),
      energy=float(r.energy), duration=float(r.duration))))
"""


def draw(seed: int, n: int) -> list[dict]:
    """``n`` random plane problems (plain problem-file dicts) from ``seed``."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        obj = str(rng.choice(OBJECTIVES))
        dist, bearing = rng.uniform(40.0, 160.0), rng.uniform(0.0, 2 * math.pi)
        spec = {
            "name": f"heldout_s{seed}_{k}",
            "vehicle": {"preset": "tang2017"},
            "soil": {"preset": str(rng.choice(SOILS))},
            "terrain": {"type": "plane", "slope_deg": round(float(rng.uniform(3.0, 25.0)), 1),
                        "uphill_deg": round(float(rng.uniform(0.0, 360.0)), 1)},
            "start": {"x": 0.0, "y": 0.0, "yaw_deg": round(float(rng.uniform(-180, 180)), 1),
                      "speed": 1.0},
            "goal": {"x": round(dist * math.cos(bearing), 1), "y": round(dist * math.sin(bearing), 1)},
            "objective": {"type": obj},
            "limits": {"traction_margin": round(float(rng.uniform(0.8, 0.95)), 2),
                       "max_speed": round(float(rng.uniform(1.0, 3.0)), 1)},
            "solver": {"intervals": int(rng.choice((60, 80, 100)))},
        }
        if rng.random() < 0.5:
            spec["goal"]["yaw_deg"] = round(float(rng.uniform(-180, 180)), 1)
        if obj == "weighted":
            spec["objective"]["time_weight"] = round(float(rng.uniform(500.0, 5000.0)), 0)
        out.append(spec)
    return out


def _toml(spec: dict) -> str:
    lines = [f'name = "{spec["name"]}"']
    for table, vals in spec.items():
        if isinstance(vals, dict):
            lines.append(f"[{table}]")
            lines += [f"{k} = " + (f'"{v}"' if isinstance(v, str) else repr(v)) for k, v in vals.items()]
    return "\n".join(lines) + "\n"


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
    ap.add_argument("--ref", action="append", default=[], help="a reference checkout (repeatable)")
    ap.add_argument("--variant", action="append", default=[], metavar="NAME=JSON",
                    help="also this checkout with a constant of trackopt.solvers.collocation set "
                         "(repeatable; several constants joined by ' & '), e.g. "
                         "'TIME_IPOPT={\"mu_strategy\": \"adaptive\"}'")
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
        from bench_starts import turns

        specs = turns(args.turns, args.n)
        for spec in specs:
            spec.pop("_kind", None)
    else:
        specs = draw(args.seed, args.n)
    lines = [f"{'turns' if args.turns is not None else 'seed'} "
             f"{args.seed if args.turns is None else args.turns}, {args.n} problems; load average at start "
             f"{' '.join(f'{v:.2f}' for v in os.getloadavg())}", ""]
    head = ["case", "problem"] + [f"{name}: status, it., CPU s, objective" for name, _, _ in checkouts]
    head += [f"CPU {name}/this, objective vs this" for name, _, _ in checkouts[1:]]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    print("\n".join(lines), flush=True)
    cpu = {name: [] for name, _, _ in checkouts}
    with tempfile.TemporaryDirectory() as tmp:
        for spec in specs:
            path = Path(tmp) / f"{spec['name']}.toml"
            path.write_text(_toml(spec))
            res = [run(c, path, args.timeout, o) for _, c, o in checkouts]
            desc = (f"{spec['soil']['preset']} {spec['terrain']['slope_deg']} deg, "
                    f"{spec['objective']['type']}, N={spec['solver']['intervals']}")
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
