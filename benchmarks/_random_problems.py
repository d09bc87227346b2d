"""Random plane problems the benchmarks share (held-out sets: nobody tuned the engine on them):
``draw`` (traverses, ``bench_heldout.py --seed``) and ``turns`` (turning manoeuvres,
``--turns``), as plain problem-file dicts; ``toml`` writes one as a problem file."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SOILS = ("dry_sand", "sandy_loam", "clay", "dry_sandy_loam", "heavy_clay", "lete_sand")
OBJECTIVES = ("energy", "energy", "energy", "time", "weighted")


def _ground(rng, lo: float, hi: float) -> dict:
    """The vehicle, a random soil of ``SOILS`` and a plane of ``lo``-``hi`` degrees in a random
    uphill direction (problem-file tables; three draws of ``rng``, in that order)."""
    return {"vehicle": {"preset": "tang2017"},
            "soil": {"preset": str(rng.choice(SOILS))},
            "terrain": {"type": "plane", "slope_deg": round(float(rng.uniform(lo, hi)), 1),
                        "uphill_deg": round(float(rng.uniform(0.0, 360.0)), 1)}}


def draw(seed: int, n: int) -> list[dict]:
    """``n`` random plane problems (plain problem-file dicts) from ``seed``."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        obj = str(rng.choice(OBJECTIVES))
        dist, bearing = rng.uniform(40.0, 160.0), rng.uniform(0.0, 2 * math.pi)
        spec = {
            "name": f"heldout_s{seed}_{k}",
            **_ground(rng, 3.0, 25.0),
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


def toml(spec: dict) -> str:
    lines = [f'name = "{spec["name"]}"']
    for table, vals in spec.items():
        if isinstance(vals, dict):
            lines.append(f"[{table}]")
            lines += [f"{k} = " + (f'"{v}"' if isinstance(v, str) else repr(v)) for k, v in vals.items()]
    return "\n".join(lines) + "\n"


def turns(seed: int, n: int) -> list[dict]:
    """``n`` random turning manoeuvres (problem-file dicts) from ``seed``: a U-turn (the goal
    10-30 m to one side, 0-10 m ahead, heading back) or a 90-degree turn (the goal 15-40 m ahead
    and as far to one side, heading that way), on a plane of 5-22 degrees in any direction."""
    sys.path.insert(0, str(ROOT))
    from trackopt.io.problem_file import problem_from_dict
    from trackopt.solvers.feasibility import hopeless

    rng = np.random.default_rng(1000 + seed)
    out = []
    j = 0
    while len(out) < n:
        yaw0 = float(rng.uniform(-180.0, 180.0))
        side = float(rng.choice((-1.0, 1.0)))
        c, s = math.cos(math.radians(yaw0)), math.sin(math.radians(yaw0))
        if rng.random() < 0.5:
            kind, ahead, across, dyaw = "U-turn", rng.uniform(0.0, 10.0), rng.uniform(10.0, 30.0), 180.0
        else:
            kind, ahead, across, dyaw = "90-deg turn", rng.uniform(15.0, 40.0), None, 90.0
            across = ahead * rng.uniform(0.6, 1.4)
        gx, gy = ahead * c - side * across * s, ahead * s + side * across * c
        obj = str(rng.choice(("energy", "energy", "weighted")))
        spec = {
            "name": f"turn_s{seed}_{len(out)}",
            **_ground(rng, 5.0, 22.0),
            "start": {"x": 0.0, "y": 0.0, "yaw_deg": round(yaw0, 1), "speed": 1.0},
            "goal": {"x": round(gx, 1), "y": round(gy, 1),
                     "yaw_deg": round((yaw0 + side * dyaw + 180.0) % 360.0 - 180.0, 1),
                     "speed": 1.0},
            "objective": {"type": obj},
            "limits": {"traction_margin": round(float(rng.uniform(0.8, 0.95)), 2),
                       "max_speed": round(float(rng.uniform(1.0, 2.5)), 1)},
            "solver": {"intervals": int(rng.choice((40, 60, 80)))},
            "_kind": kind,
        }
        if obj == "weighted":
            spec["objective"]["time_weight"] = round(float(rng.uniform(200.0, 2000.0)), 0)
        j += 1
        plain = {key: v for key, v in spec.items() if key != "_kind"}
        if hopeless(problem_from_dict(plain)) is None:     # a manoeuvre, not a pre-check refusal
            out.append(spec)
    return out
