"""What the control-rate regularisation costs and what it removes, per shipped plane problem.

    python benchmarks/bench_regularisation.py --weights 0 1e-9 1e-8 1e-7 \
        --only steep_climb_switchback uturn_20deg side_slope_traverse plane_obstacles
    python benchmarks/bench_regularisation.py --weights 0 1e-9 --time-scales none 100
    python benchmarks/bench_regularisation.py --weights 0 1e-9 --controls constant

For each problem, regularisation time scale (``transcription.RATE_TIME_SCALE`` in s, "none": the
normalised time; default: the module's) and ``[solver] rate_regularisation`` weight: the
status, the energy (and its change against the first weight given; the duration and its change
for a minimum-time problem), the duration, the number of sign alternations of the interval
accelerations (consecutive intervals whose accelerations have opposite signs, ignoring
accelerations below 1e-3 of the largest) and the longest run of consecutive alternations (the
chatter the regularisation is there to remove), and the CPU time of the whole solve.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
from _cases import ROOT, plane_problems


def alternations(result) -> tuple[int, int]:
    """(sign alternations, longest run of consecutive ones) of the interval accelerations (with
    linear controls, ``stats["controls"]``, of the node accelerations: their interval means
    would average an alternation away)."""
    tr, N = result.trajectory, result.stats["intervals"]
    if result.stats.get("controls") == "linear":
        a = np.asarray(tr["accel"])[::result.stats["degree"]]
    else:
        mid = (np.arange(N) + 0.5) / N * result.duration
        a = np.interp(mid, np.asarray(tr["t"]), np.asarray(tr["accel"]))
    s = np.sign(np.where(np.abs(a) > 1e-3 * np.abs(a).max(), a, 0.0))
    alt = s[1:] * s[:-1] < 0
    run = best = 0
    for x in alt:
        run = run + 1 if x else 0
        best = max(best, run)
    return int(alt.sum()), best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--weights", type=float, nargs="+", default=[0.0, 1e-9, 1e-8, 1e-7])
    ap.add_argument("--time-scales", nargs="*", help="RATE_TIME_SCALE values, s, or none "
                    "(default: the module's)")
    ap.add_argument("--only", nargs="*", help="problem names (default: every plane problem)")
    ap.add_argument("--controls", choices=("linear", "constant"),
                    help="``transcription.CONTROLS`` (default: the module's)")
    a = ap.parse_args(argv)
    import trackopt
    from trackopt.solvers import transcription

    if a.controls:
        transcription.CONTROLS = a.controls
    print(f"controls: {transcription.CONTROLS}")

    scales = ([None if v == "none" else float(v) for v in a.time_scales] if a.time_scales
              else [transcription.RATE_TIME_SCALE])
    print(f"{'problem':24} {'t_r':>5} {'weight':>8} {'status':>10} {'E [kJ]':>12} {'dJ %':>7} "
          f"{'T [s]':>8} {'alt':>4} {'run':>4} {'cpu s':>6}")
    for name in a.only or plane_problems():
        base = trackopt.load_problem(ROOT / "problems" / f"{name}.toml")
        timed = base.objective.type == "time"
        for ts in scales:
            transcription.RATE_TIME_SCALE = ts
            j_ref = None
            for w in a.weights:
                p = base.replace(solver=dataclasses.replace(base.solver, rate_regularisation=w))
                c0 = time.process_time()
                r = trackopt.solve(p)
                cpu = time.process_time() - c0
                tag = f"{name:24} {str(ts if ts is None else int(ts)):>5} {w:8.0e}"
                if str(r.status) != "optimal":
                    print(f"{tag} {str(r.status):>10}")
                    continue
                j = r.duration if timed else r.energy
                j_ref = j if j_ref is None else j_ref
                alt, run = alternations(r)
                print(f"{tag} {str(r.status):>10} {r.energy / 1e3:12.2f} "
                      f"{100 * (j / j_ref - 1):+7.2f} {r.duration:8.1f} {alt:4d} {run:4d} "
                      f"{cpu:6.1f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
