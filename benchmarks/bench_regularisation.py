"""What the control-rate regularisation costs and what it removes, per shipped plane problem.

    python benchmarks/bench_regularisation.py --weights 0 1e-9 1e-8 1e-7 \
        --only steep_climb_switchback uturn_20deg side_slope_traverse plane_obstacles

For each problem and ``[solver] rate_regularisation`` weight: the status, the energy (and its
change against the first weight given), the duration, the number of sign alternations of the
interval accelerations (consecutive intervals whose accelerations have opposite signs, ignoring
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
    """(sign alternations, longest run of consecutive ones) of the interval accelerations."""
    tr, N = result.trajectory, result.stats["intervals"]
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
    ap.add_argument("--only", nargs="*", help="problem names (default: every plane problem)")
    a = ap.parse_args(argv)
    import trackopt

    print(f"{'problem':24} {'weight':>8} {'status':>10} {'E [kJ]':>12} {'dE %':>7} {'T [s]':>8} "
          f"{'alt':>4} {'run':>4} {'cpu s':>6}")
    for name in a.only or plane_problems():
        base = trackopt.load_problem(ROOT / "problems" / f"{name}.toml")
        if base.objective.type == "time":
            continue
        e_ref = None
        for w in a.weights:
            p = base.replace(solver=dataclasses.replace(base.solver, rate_regularisation=w))
            c0 = time.process_time()
            r = trackopt.solve(p)
            cpu = time.process_time() - c0
            if str(r.status) != "optimal":
                print(f"{name:24} {w:8.0e} {str(r.status):>10}")
                continue
            e_ref = r.energy if e_ref is None else e_ref
            alt, run = alternations(r)
            print(f"{name:24} {w:8.0e} {str(r.status):>10} {r.energy / 1e3:12.2f} "
                  f"{100 * (r.energy / e_ref - 1):+7.2f} {r.duration:8.1f} {alt:4d} {run:4d} "
                  f"{cpu:6.1f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
