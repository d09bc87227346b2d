"""Speed of the traverse OCP: solve time and IPOPT iterations for the shipped problems at
50/100/200/400 intervals, and the baseline a user would otherwise write, the *same* transcription
through ``scipy.optimize.minimize(method="SLSQP")`` with finite-difference gradients, measured in
the same run. Prints a table (not a test: no timing assertions anywhere).

    python benchmarks/bench_ocp.py                      # all problems, 50..400 intervals
    python benchmarks/bench_ocp.py --problems gentle_climb --intervals 50 100 --repeat 5
    python benchmarks/bench_ocp.py --slsqp-only --slsqp-budget 600

Times are wall-clock medians over ``--repeat`` runs: "build" is the NLP construction (CasADi
graph, derivative functions), "solve" the IPOPT call, "total" what ``trackopt.solve`` costs.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ["gentle_climb", "side_slope_traverse", "uturn_20deg", "steep_climb_switchback",
            "steep_climb_min_time", "impossible_climb"]


def bench_ipopt(name, intervals, repeat):
    import trackopt
    from trackopt.pipeline import solve

    base = trackopt.load_problem(ROOT / "problems" / f"{name}.toml")
    rows = []
    for n in intervals:
        p = base.with_options(intervals=n)
        runs = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            r = solve(p)
            runs.append((time.perf_counter() - t0, r))
        total = statistics.median(t for t, _ in runs)
        r = runs[-1][1]
        rows.append(dict(problem=name, N=n, status=r.status, iterations=r.stats.get("iterations", 0),
                         build=statistics.median(x.stats.get("build_time", 0.0) for _, x in runs),
                         solve=statistics.median(x.stats.get("solve_time", 0.0) for _, x in runs),
                         total=total, energy=r.energy, duration=r.duration))
        if r.stats.get("iterations", 0) == 0:      # refused before solving: same at every N
            break
    return rows


def bench_slsqp(name, intervals, budget, maxiter):
    """The same NLP (variables, bounds, constraints, objective) through SLSQP with finite
    differences. Returns (wall time, iterations, success, objective, IPOPT's objective)."""
    import casadi as ca
    from scipy.optimize import minimize

    import trackopt
    from trackopt.solvers import default_guess
    from trackopt.solvers.collocation import DEFAULT_DEGREE
    from trackopt.solvers.transcription import transcribe

    p = trackopt.load_problem(ROOT / "problems" / f"{name}.toml").with_options(intervals=intervals)
    nlp, parts, _ = transcribe(p, default_guess(p), intervals, p.solver.degree or DEFAULT_DEGREE)
    w, lbx, ubx, x0, g, lbg, ubg = nlp.arrays()
    fg = ca.Function("fg", [w], [parts["J"], g]).expand()
    eq = np.nonzero(lbg == ubg)[0]
    lo = np.nonzero((lbg != ubg) & np.isfinite(lbg))[0]
    hi = np.nonzero((lbg != ubg) & np.isfinite(ubg))[0]

    def f(x):
        return float(fg(x)[0])

    def geq(x):
        return np.array(fg(x)[1]).ravel()[eq] - lbg[eq]

    def gin(x):
        gv = np.array(fg(x)[1]).ravel()
        return np.concatenate([gv[lo] - lbg[lo], ubg[hi] - gv[hi]])

    bounds = list(zip(np.where(np.isfinite(lbx), lbx, None), np.where(np.isfinite(ubx), ubx, None)))
    x_start = np.clip(x0, np.where(np.isfinite(lbx), lbx, -np.inf), np.where(np.isfinite(ubx), ubx, np.inf))
    t_end = time.perf_counter() + budget
    iters = [0]

    class Budget(Exception):
        pass

    def cb(_):
        iters[0] += 1
        if time.perf_counter() > t_end:
            raise Budget

    t0 = time.perf_counter()
    try:
        res = minimize(f, x_start, method="SLSQP", bounds=bounds,
                       constraints=[{"type": "eq", "fun": geq}, {"type": "ineq", "fun": gin}],
                       options={"maxiter": maxiter, "ftol": 1e-9}, callback=cb)
        ok, obj = bool(res.success), float(res.fun)
    except Budget:
        ok, obj = False, float("nan")
    wall = time.perf_counter() - t0
    # IPOPT on the identical NLP, for the ratio
    t1 = time.perf_counter()
    solver = ca.nlpsol("s", "ipopt", {"x": w, "f": parts["J"], "g": g},
                       {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes"})
    sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    ipopt_wall = time.perf_counter() - t1
    return dict(problem=name, N=intervals, slsqp_time=wall, slsqp_iterations=iters[0], slsqp_ok=ok,
                slsqp_objective=obj, ipopt_time=ipopt_wall, ipopt_objective=float(sol["f"]),
                ipopt_iterations=int(solver.stats()["iter_count"]), n_vars=int(w.shape[0]),
                n_cons=int(g.shape[0]))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", nargs="+", default=PROBLEMS)
    ap.add_argument("--intervals", nargs="+", type=int, default=[50, 100, 200, 400])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--slsqp-problem", default="gentle_climb")
    ap.add_argument("--slsqp-intervals", type=int, default=50)
    ap.add_argument("--slsqp-budget", type=float, default=900.0, help="wall-time cap, s")
    ap.add_argument("--slsqp-maxiter", type=int, default=500)
    ap.add_argument("--slsqp-only", action="store_true")
    ap.add_argument("--no-slsqp", action="store_true")
    args = ap.parse_args(argv)

    if not args.slsqp_only:
        print(f"{'problem':24s} {'N':>5s} {'status':>10s} {'iter':>5s} {'build s':>8s} {'solve s':>8s} "
              f"{'total s':>8s} {'t/t(50)':>8s} {'energy MJ':>10s} {'T s':>8s}")
        for name in args.problems:
            rows = bench_ipopt(name, args.intervals, args.repeat)
            ref = rows[0]["total"]
            for r in rows:
                print(f"{r['problem']:24s} {r['N']:5d} {r['status']:>10s} {r['iterations']:5d} "
                      f"{r['build']:8.3f} {r['solve']:8.3f} {r['total']:8.3f} {r['total'] / ref:8.2f} "
                      f"{r['energy'] / 1e6:10.4f} {r['duration']:8.1f}", flush=True)
    if not args.no_slsqp:
        b = bench_slsqp(args.slsqp_problem, args.slsqp_intervals, args.slsqp_budget, args.slsqp_maxiter)
        print(f"\nbaseline: {b['problem']} at N = {b['N']} ({b['n_vars']} variables, {b['n_cons']} "
              "constraints), identical NLP")
        print(f"  IPOPT, exact sparse derivatives: {b['ipopt_time']:8.3f} s, {b['ipopt_iterations']} "
              f"iterations, objective {b['ipopt_objective']:.6g}")
        state = "converged" if b["slsqp_ok"] else "NOT converged (stopped at the budget/maxiter)"
        print(f"  SLSQP, finite differences:       {b['slsqp_time']:8.3f} s, {b['slsqp_iterations']} "
              f"iterations, {state}, objective {b['slsqp_objective']:.6g}")
        bound = "" if b["slsqp_ok"] else " (a lower bound: SLSQP had not converged)"
        print(f"  ratio SLSQP / IPOPT: {b['slsqp_time'] / b['ipopt_time']:.0f}x{bound}")


if __name__ == "__main__":
    main()
