"""Seeded vs straight-line starts on generated Jacksboro routes (issue 5).

For ``--pairs`` start/goal pairs drawn (numpy seed 0) from gentle cells (< 15 deg) of a 4 km x 4 km
window of the Jacksboro DEM, 1.5-3 km apart, each solved twice with the same problem: from the OMPL
seed (``trackopt.planners.seed_guess``: RRT*, ``--seed-time`` s) and from the default guess of the
OCP layer (a Hermite curve start -> goal, i.e. the straight-line start). Prints per-pair rows and a
table: success rate, median energy where both succeed, median plan + solve time. The objective is
energy plus time valued at ``--time-weight`` W (2 kW, as the shipped ridge route); "success" is
status "optimal" (IPOPT converged and the 5x re-check holds, after the automatic mesh refinement).
The last row is what ``trackopt.solve`` does by default on a DEM problem (the seeded solve, then
the straight start when that does not end optimal), derived from the two columns.

    python benchmarks/bench_planner.py --pairs 20 --intervals 60
    # or in slices on separate cores, then one table:
    python benchmarks/bench_planner.py --only 0-9 --rows-out a.json &
    python benchmarks/bench_planner.py --only 10-19 --rows-out b.json
    python benchmarks/bench_planner.py --summarise a.json b.json
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np


def make_pairs(n, rng, dem, max_slope_deg=15.0):
    X, Y = np.meshgrid(dem.x[2:-2], dem.y[2:-2])
    slope = np.degrees(np.asarray(dem.slope(X, Y)))
    ok = np.argwhere(slope < max_slope_deg)
    pairs = []
    while len(pairs) < n:
        a, b = ok[rng.integers(len(ok))], ok[rng.integers(len(ok))]
        p0, p1 = (X[tuple(a)], Y[tuple(a)]), (X[tuple(b)], Y[tuple(b)])
        d = math.hypot(p1[0] - p0[0], p1[1] - p0[1])
        if 1500.0 <= d <= 3000.0:
            pairs.append((p0, p1))
    return pairs


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=20)
    ap.add_argument("--intervals", type=int, default=60)
    ap.add_argument("--seed-time", type=float, default=1.0)
    ap.add_argument("--max-iter", type=int, default=600)
    ap.add_argument("--time-weight", type=float, default=2000.0,
                    help="W: the objective is energy + time_weight * T, as in "
                         "problems/jacksboro_ridge_energy.toml (0: pure energy, which crawls)")
    ap.add_argument("--only", type=str, default=None,
                    help="pairs to run, e.g. 10-19 (the pairs are always drawn in the same order, "
                         "so slices run in separate processes give the same cases)")
    ap.add_argument("--rows-out", type=str, default=None, help="write the rows as JSON here")
    ap.add_argument("--summarise", nargs="+", default=None,
                    help="print the table of saved --rows-out files and exit")
    args = ap.parse_args(argv)
    if args.summarise:
        import json

        rows = [r for fn in args.summarise for r in json.load(open(fn))]
        table(rows, args)
        return
    lo, hi = 0, args.pairs - 1
    if args.only:
        lo, hi = (int(v) for v in args.only.split("-"))

    import trackopt as t
    from trackopt.planners import seed_guess
    from trackopt.problem import Goal, Limits, Objective, Pose, Problem, SeedOptions, SolverOptions
    from trackopt.solvers import default_guess, solve
    from trackopt.terrain import ElevationGrid

    dem = ElevationGrid.jacksboro(window=(14500.0, 18500.0, 2500.0, 6500.0))
    rng = np.random.default_rng(0)
    rows = []
    for k, (p0, p1) in enumerate(make_pairs(args.pairs, rng, dem)):
        if not lo <= k <= hi:
            continue
        yaw = math.atan2(p1[1] - p0[1], p1[0] - p0[0])
        try:
            prob = Problem(vehicle=t.vehicles["tang2017"], soil=t.soils["sandy_loam"], terrain=dem,
                           start=Pose(p0[0], p0[1], yaw, 1.0), goal=Goal(p1[0], p1[1]),
                           limits=Limits(traction_margin=0.9, max_speed=3.0, max_curvature=0.02),
                           objective=(Objective("weighted", time_weight=args.time_weight)
                                      if args.time_weight > 0 else Objective("energy")),
                           solver=SolverOptions(intervals=args.intervals, max_iter=args.max_iter),
                           seed=SeedOptions("rrtstar", args.seed_time, k))
        except ValueError as exc:
            print(f"pair {k}: skipped ({exc})")
            continue
        out = {}
        for label in ("seeded", "straight"):
            t0 = time.perf_counter()
            try:
                guess = seed_guess(prob) if label == "seeded" else default_guess(prob)
                res = solve(prob, guess=guess)
                ok, energy = res.status == "optimal", res.energy
                cost = energy + args.time_weight * res.duration
                if not ok:
                    print(f"pair {k} {label}: {res.status}: {res.message[:160]}")
            except ValueError as exc:           # e.g. no seed path found
                ok, energy, cost = False, math.nan, math.nan
                print(f"pair {k} {label}: {exc}")
            out[label] = (ok, energy, time.perf_counter() - t0, cost)
        rows.append(out)
        if args.rows_out:
            import json

            with open(args.rows_out, "w") as fh:
                json.dump(rows, fh)
        s, u = out["seeded"], out["straight"]
        print(f"pair {k:2d} ({p0[0]:.0f},{p0[1]:.0f})->({p1[0]:.0f},{p1[1]:.0f}): seeded "
              f"{'ok ' if s[0] else 'FAIL'} E {s[1] / 1e6:7.2f} MJ J {s[3] / 1e6:7.2f} MJ {s[2]:6.1f} s"
              f" | straight {'ok ' if u[0] else 'FAIL'} E {u[1] / 1e6:7.2f} MJ J {u[3] / 1e6:7.2f} MJ"
              f" {u[2]:6.1f} s", flush=True)
        table(rows, args)                  # running summary (the last one is the result)


def table(rows, args):
    """Print the summary table of the rows so far."""
    def col(label, i):
        return np.array([r[label][i] for r in rows], dtype=float)

    both = col("seeded", 0).astype(bool) & col("straight", 0).astype(bool)
    print(f"\n{len(rows)} pairs, {args.intervals} intervals, seed time {args.seed_time:g} s")
    print(f"{'start':>10} {'success':>8} {'median E (both ok), MJ':>24} "
          f"{'median J = E + wT (both ok), MJ':>32} {'median plan+solve, s':>21}")
    for label in ("seeded", "straight"):
        succ = col(label, 0).mean() * 100 if rows else math.nan
        e = np.median(col(label, 1)[both]) / 1e6 if both.any() else math.nan
        j = np.median(col(label, 3)[both]) / 1e6 if both.any() else math.nan
        print(f"{label:>10} {succ:7.0f}% {e:24.3f} {j:32.3f} {np.median(col(label, 2)):21.1f}")
    # what trackopt.solve does on a DEM problem: the seeded solve, and the straight start when that
    # does not end optimal (derived from the two columns: the same deterministic solves)
    s_ok, u_ok = col("seeded", 0).astype(bool), col("straight", 0).astype(bool)
    fb_ok = s_ok | u_ok
    fb_t = col("seeded", 2) + np.where(s_ok, 0.0, col("straight", 2))
    print(f"{'seeded, falling back to straight (trackopt.solve)':>10}: success "
          f"{fb_ok.mean() * 100:.0f}%, median plan+solve {np.median(fb_t):.1f} s")
    if both.any():
        es, eu = col("seeded", 1)[both], col("straight", 1)[both]
        pos = eu > 1e3                      # a pure descent can cost 0 J
        ratio = np.median(es[pos] / eu[pos]) if pos.any() else math.nan
        js, ju = col("seeded", 3)[both], col("straight", 3)[both]
        jr = np.median(js / ju)
        wins = int(np.sum(js < ju * (1 - 1e-3)))
        losses = int(np.sum(ju < js * (1 - 1e-3)))
        print(f"median ratio seeded / straight where both succeed: objective {jr:.3f}, energy "
              f"{ratio:.3f} (pairs with E > 1 kJ); by more than 0.1 % in the objective the seeded "
              f"start is cheaper on {wins} and dearer on {losses} of {int(both.sum())}")


if __name__ == "__main__":
    main()
