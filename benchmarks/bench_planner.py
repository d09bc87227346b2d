"""Seeded vs straight-line starts on generated Jacksboro routes.

For ``--pairs`` start/goal pairs drawn (numpy seed 0) from gentle cells (< 15 deg) of a 4 km x 4 km
window of the Jacksboro DEM, 1.5-3 km apart, each solved once per start in ``--starts`` with the
same problem: from a planner's seed (``trackopt.planners.seed_guess``; ``lattice``: the
anisotropic lattice search, ``rrtstar`` etc.: OMPL with ``--seed-time`` s) and from the default
guess of the OCP layer (``straight``: a Hermite curve start -> goal, i.e. the straight-line start).
Prints per-pair rows and, for each seeded start against the straight one: success rate, median
energy where both succeed, median plan + solve time. The objective is energy plus time valued at
``--time-weight`` W (2 kW, as the shipped ridge route); "success" is status "optimal" (IPOPT
converged and the 5x re-check holds, after the automatic mesh refinement). The "falling back"
line is what ``trackopt.solve`` does on a DEM problem (the seeded solve; when that does not end
optimal, after a lattice seed the RRT* seed, then the straight start), derived from the columns;
the ``solve`` start measures it directly: ``trackopt.solve(problem)`` on the problem without a
``[seed]`` table, i.e. what a user gets (lattice seed on a DEM, then the fallbacks).

``--draw-seed`` draws other pairs (``--held-out``: seed 1, the held-out set, never used to tune
anything); ``--time-weight 0`` makes the objective pure ``energy``, the default a user writes (rows also
record the energy on the 5x finer re-check grid, which shows a solution exploiting the grid);
``--shipped`` solves the shipped ``problems/jacksboro_*.toml`` routes instead of drawn pairs
(with ``--time-weight 0`` their objective replaced by ``energy``). Rows record wall and CPU
time (``time.process_time``) of plan + solve and the load average.

    python benchmarks/bench_planner.py --pairs 20 --intervals 60
    python benchmarks/bench_planner.py --held-out --starts solve --time-weight 0
    # or in slices on separate cores, then one table (rows of the same pair are merged, so
    # starts can be run separately too):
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
    ap.add_argument("--starts", type=str, default="lattice,rrtstar,straight",
                    help="comma-separated starts: planner names (seeded) and/or straight")
    ap.add_argument("--only", type=str, default=None,
                    help="pairs to run, e.g. 10-19 (the pairs are always drawn in the same order, "
                         "so slices run in separate processes give the same cases)")
    ap.add_argument("--draw-seed", type=int, default=0,
                    help="numpy seed of the drawn pairs (0: the benchmark pairs)")
    ap.add_argument("--held-out", action="store_true",
                    help="the held-out pairs: --draw-seed 1")
    ap.add_argument("--shipped", action="store_true",
                    help="the shipped problems/jacksboro_*.toml routes instead of drawn pairs")
    ap.add_argument("--timeout", type=float, default=None,
                    help="s: run each case and start in a child process stopped after this long "
                         "(recorded as a failure taking that long)")
    ap.add_argument("--cpu-limit", type=float, default=None,
                    help="CPU s: as --timeout, but the child is stopped after this much CPU time "
                         "(RLIMIT_CPU; steadier than wall time on a shared machine)")
    ap.add_argument("--variant", type=str, default=None, metavar="NAME=JSON",
                    help="a constant of the engine (trackopt.solvers) set for this run (several "
                         "joined by ' & '), e.g. 'DEM_IPOPT={\"mu_strategy\": \"adaptive\"}': "
                         "measure an engine option before it becomes the default")
    ap.add_argument("--rows-out", type=str, default=None, help="write the rows as JSON here")
    ap.add_argument("--summarise", nargs="+", default=None,
                    help="print the table of saved --rows-out files and exit")
    ap.add_argument("--baseline", nargs="+", default=None,
                    help="with --summarise: saved rows of the same pairs from another checkout, "
                         "for time ratios")
    args = ap.parse_args(argv)
    if args.summarise:
        import json

        def load(files):
            merged = {}
            for fn in files:
                for r in json.load(open(fn)):
                    merged.setdefault(r["pair"], {}).update(r)
            return [merged[k] for k in sorted(merged, key=str)]

        args.baseline_rows = load(args.baseline) if args.baseline else None
        table(load(args.summarise), args)
        return
    lo, hi = 0, args.pairs - 1
    if args.only:
        lo, hi = (int(v) for v in args.only.split("-"))

    import dataclasses
    import os

    import trackopt as t
    from trackopt.planners import seed_guess
    from trackopt.problem import Goal, Limits, Objective, Pose, Problem, SeedOptions, SolverOptions
    from trackopt.solvers import default_guess, solve
    from trackopt.terrain import ElevationGrid

    if args.variant:            # NAME=JSON, or several joined by " & " (children get it too)
        import json

        from _cases import set_engine_constant

        for part in args.variant.split(" & "):
            name, _, value = part.strip().partition("=")
            try:
                set_engine_constant(name, json.loads(value))
            except ValueError as exc:
                raise SystemExit(f"--variant: {exc}") from None
    if args.held_out:
        args.draw_seed = 1
    if args.shipped:
        from pathlib import Path

        from trackopt.io.problem_file import load_problem

        here = Path(__file__).resolve().parent.parent / "problems"
        cases = []
        for i, name in enumerate(("jacksboro_ridge_energy", "jacksboro_min_time",
                                  "jacksboro_steep_face")):
            if not lo <= i <= hi:
                continue
            prob = load_problem(here / f"{name}.toml")
            if args.time_weight == 0 and prob.objective.type != "energy":
                prob = dataclasses.replace(prob, objective=Objective(
                    "energy", drive_efficiency=prob.objective.drive_efficiency))
            cases.append((name, prob))
    else:
        dem = ElevationGrid.jacksboro(window=(14500.0, 18500.0, 2500.0, 6500.0))
        rng = np.random.default_rng(args.draw_seed)
        cases = []
        for k, (p0, p1) in enumerate(make_pairs(args.pairs, rng, dem)):
            if not lo <= k <= hi:
                continue
            yaw = math.atan2(p1[1] - p0[1], p1[0] - p0[0])
            try:
                prob = Problem(vehicle=t.vehicles["tang2017"], soil=t.soils["sandy_loam"],
                               terrain=dem, start=Pose(p0[0], p0[1], yaw, 1.0),
                               goal=Goal(p1[0], p1[1]),
                               limits=Limits(traction_margin=0.9, max_speed=3.0, max_curvature=0.02),
                               objective=(Objective("weighted", time_weight=args.time_weight)
                                          if args.time_weight > 0 else Objective("energy")),
                               solver=SolverOptions(intervals=args.intervals, max_iter=args.max_iter),
                               seed=SeedOptions("rrtstar", args.seed_time, k))
            except ValueError as exc:
                print(f"pair {k}: skipped ({exc})")
                continue
            cases.append((k, prob))
    rows = []
    for k, prob in cases:
        tw = prob.objective.time_weight if prob.objective.type == "weighted" else 0.0
        p0, p1 = (prob.start.x, prob.start.y), (prob.goal.x, prob.goal.y)
        out = {"pair": k, "draw_seed": None if args.shipped else args.draw_seed,
               "objective": prob.objective.type, "load": os.getloadavg()[0],
               "variant": args.variant}
        for label in args.starts.split(","):
            if args.timeout or args.cpu_limit:
                out[label] = _child(argv, k if not args.shipped else cases.index((k, prob)) + lo,
                                    label, args.timeout, args.cpu_limit)
                continue
            t0, c0 = time.perf_counter(), time.process_time()
            try:
                if label == "solve":            # what a user gets: trackopt.solve, no [seed]
                    res = t.solve(dataclasses.replace(prob, seed=None) if not args.shipped
                                  else prob)
                else:
                    guess = (default_guess(prob) if label == "straight" else
                             seed_guess(prob, planner=label))
                    res = solve(prob, guess=guess)
                ok, energy = res.status == "optimal", res.energy
                # the energy on the 5x finer re-check grid: a solution whose energy there is
                # far above the collocation quadrature's exploits the grid
                fine = res.stats.get("energy_fine_grid", math.nan)
                cost = (res.duration if prob.objective.type == "time"
                        else energy + tw * res.duration)
                if not ok:
                    print(f"pair {k} {label}: {res.status}: {res.message[:160]}")
            except ValueError as exc:           # e.g. no seed path found
                ok, energy, cost, fine = False, math.nan, math.nan, math.nan
                print(f"pair {k} {label}: {exc}")
            out[label] = (ok, energy, time.perf_counter() - t0, cost, time.process_time() - c0,
                          float(fine) if fine is not None else math.nan)
        rows.append(out)
        if args.rows_out:
            import json

            with open(args.rows_out, "w") as fh:
                json.dump(rows, fh)
        def mj(v):
            return f"{v / 1e6:7.2f}" if math.isfinite(v) else "      -"    # (no seed: no value)

        print(f"pair {k} ({p0[0]:.0f},{p0[1]:.0f})->({p1[0]:.0f},{p1[1]:.0f}): " + " | ".join(
            f"{lab} {'ok ' if v[0] else 'FAIL'} E {mj(v[1])} MJ "
            f"(fine grid {mj(v[5]) if len(v) > 5 else '      -'} MJ) J {mj(v[3])} MJ "
            f"{v[2]:6.1f} s (CPU {v[4]:5.1f} s)" for lab, v in out.items()
            if isinstance(v, (list, tuple))), flush=True)
        table(rows, args)                  # running summary (the last one is the result)


def _child(argv, k, label, timeout, cpu_limit=None):
    """One case and start in a child process (``--timeout``, ``--cpu-limit``): its row, or a
    failure taking ``timeout`` s (CPU: ``cpu_limit``) when it does not finish."""
    import json
    import subprocess
    import sys
    import tempfile

    argv = list(sys.argv[1:] if argv is None else argv)
    keep, skip = [], {"--timeout": 1, "--cpu-limit": 1, "--rows-out": 1, "--only": 1,
                      "--starts": 1}
    i = 0
    while i < len(argv):
        if argv[i] in skip:
            i += 1 + skip[argv[i]]
            continue
        keep.append(argv[i])
        i += 1
    with tempfile.NamedTemporaryFile(suffix=".json") as fh:
        cmd = [sys.executable, __file__, *keep, "--only", f"{k}-{k}", "--starts", label,
               "--rows-out", fh.name]
        def limit():
            import resource

            resource.setrlimit(resource.RLIMIT_CPU, (int(cpu_limit), int(cpu_limit) + 5))

        t0 = time.perf_counter()
        try:
            subprocess.run(cmd, timeout=timeout, check=False, stdout=subprocess.DEVNULL,
                           preexec_fn=limit if cpu_limit else None)
            rows = json.load(open(fh.name))
            return rows[0][label]
        except (subprocess.TimeoutExpired, ValueError, IndexError, KeyError):
            print(f"case {k} {label}: no result within {timeout or math.inf:g} s "
                  f"({cpu_limit or math.inf:g} s of CPU)")
            return (False, math.nan, time.perf_counter() - t0, math.nan,
                    float(cpu_limit) if cpu_limit else math.nan)


def _starts(rows):
    return [lab for lab in dict.fromkeys(k for r in rows for k in r)
            if isinstance(rows[0].get(lab, rows[-1].get(lab)), (list, tuple))]


def times_table(rows, baseline=None):
    """Per start: success, median and largest plan + solve wall time, median CPU time (of the
    cases that report one); with ``baseline`` rows (the same pairs, another checkout) the
    ratios new / baseline: of the median wall times, the median of the per-pair wall-time
    ratios and of the per-pair CPU-time ratios."""
    base = {r["pair"]: r for r in baseline or ()}
    print(f"{'start':>10} {'cases':>5} {'success':>8} {'median s':>9} {'max s':>7} "
          f"{'median CPU s':>13} {'max CPU s':>10}" + (f" | {'baseline: success':>17} {'median s':>9} {'max s':>7} "
                                     f"{'CPU s':>6} {'ratio med':>10} {'per-pair':>9} "
                                     f"{'CPU per-pair':>13}"
                                     if base else ""))
    for lab in _starts(rows):
        have = [r for r in rows if lab in r]
        ok = np.array([r[lab][0] for r in have], bool)
        wall = np.array([r[lab][2] for r in have])
        cpu = np.array([r[lab][4] if len(r[lab]) > 4 else math.nan for r in have])
        line = (f"{lab:>10} {len(have):5d} {ok.mean() * 100:7.0f}% {np.median(wall):9.1f} "
                f"{wall.max():7.1f} {np.nanmedian(cpu):13.1f} {np.nanmax(cpu):10.1f}")
        pb = [(r, base[r["pair"]]) for r in have if r["pair"] in base and lab in base[r["pair"]]]
        if pb:
            bok = np.array([b[lab][0] for _, b in pb], bool)
            bw = np.array([b[lab][2] for _, b in pb])
            bc = np.array([b[lab][4] if len(b[lab]) > 4 else math.nan for _, b in pb])
            nw = np.array([r[lab][2] for r, _ in pb])
            nc = np.array([r[lab][4] if len(r[lab]) > 4 else math.nan for r, _ in pb])
            line += (f" | {bok.mean() * 100:16.0f}% {np.median(bw):9.1f} {bw.max():7.1f} "
                     f"{np.nanmedian(bc):6.1f} {np.median(nw) / np.median(bw):10.2f} "
                     f"{np.median(nw / bw):9.2f} {np.nanmedian(nc / bc):13.2f}")
        print(line)


def table(rows, args):
    """Print the summary table of the rows so far: each seeded start against the straight one."""
    starts = _starts(rows)
    print(f"\n{len(rows)} pairs, {args.intervals} intervals, seed time {args.seed_time:g} s")
    times_table(rows, getattr(args, "baseline_rows", None))
    if "straight" not in starts:
        return
    for lab in starts:
        if lab == "straight":
            continue
        have = [r for r in rows if lab in r and "straight" in r]
        if not have:
            continue

        def col(label, i, have=have):
            return np.array([r[label][i] for r in have], dtype=float)

        s_ok, u_ok = col(lab, 0).astype(bool), col("straight", 0).astype(bool)
        both = s_ok & u_ok
        print(f"\n{lab} seed vs straight line, {len(have)} pairs")
        print(f"{'start':>10} {'success':>8} {'median E (both ok), MJ':>24} "
              f"{'median J = E + wT (both ok), MJ':>32} {'median plan+solve, s':>21}")
        for label in (lab, "straight"):
            succ = col(label, 0).mean() * 100
            e = np.median(col(label, 1)[both]) / 1e6 if both.any() else math.nan
            j = np.median(col(label, 3)[both]) / 1e6 if both.any() else math.nan
            e, j = (f"{v:.3f}" if math.isfinite(v) else "-" for v in (e, j))   # "-": none both ok
            print(f"{label:>10} {succ:7.0f}% {e:>24} {j:>32} {np.median(col(label, 2)):21.1f}")
        # what trackopt.solve does on a DEM problem: the seeded solve, and the straight start
        # when that does not end optimal (derived from the two columns: the same deterministic
        # solves)
        chain = [lab] + (["rrtstar"] if lab == "lattice" and all("rrtstar" in r for r in have)
                         else []) + ["straight"]
        done = np.zeros(len(have), bool)
        fb_t = np.zeros(len(have))
        for c in chain:
            fb_t += np.where(done, 0.0, col(c, 2))
            done |= col(c, 0).astype(bool)
        print(f"{lab + ', falling back to ' + ', then '.join(chain[1:]) + ' (trackopt.solve)':>10}: "
              f"success {done.mean() * 100:.0f}%, median plan+solve {np.median(fb_t):.1f} s")
        if both.any():
            es, eu = col(lab, 1)[both], col("straight", 1)[both]
            pos = eu > 1e3                      # a pure descent can cost 0 J
            ratio = np.median(es[pos] / eu[pos]) if pos.any() else math.nan
            js, ju = col(lab, 3)[both], col("straight", 3)[both]
            wins = int(np.sum(js < ju * (1 - 1e-3)))
            losses = int(np.sum(ju < js * (1 - 1e-3)))
            ratio = f"{ratio:.3f}" if math.isfinite(ratio) else "-"
            print(f"median ratio {lab} / straight where both succeed: objective "
                  f"{np.median(js / ju):.3f}, energy {ratio} (pairs with E > 1 kJ); by more "
                  f"than 0.1 % in the objective the {lab} start is cheaper on {wins} and dearer "
                  f"on {losses} of {int(both.sum())}")


if __name__ == "__main__":
    main()
