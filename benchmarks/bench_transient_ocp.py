"""Speed of the transient OCP (issue 7), measured in one run.

    python benchmarks/bench_transient_ocp.py [--intervals 50 100] [--quick]

Prints two tables:
1. quadrature accuracy vs speed: for Gauss nodes per panel (along, across), the largest error of
   the body accelerations (u', v', omega') over the states of the U-turn's optimum against a
   (24, 6) reference, the SX size of the model, the cost of one model Jacobian per point, and the
   solve time of the U-turn at 30 intervals with that quadrature (ratio to the default
   ``OCP_NODES``);
2. the U-turn (problems/transient_uturn_20deg.toml) at 50 and 100 intervals: the quasi-steady
   warm start (solve s), the transient NLP (build s, solve s, iterations), the result (T, E,
   status), and the ratio of the transient solve to the quasi-steady one measured in the same run.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import casadi as ca
import numpy as np

import trackopt
from trackopt.models.transient import transient_function
from trackopt.solvers.guess import default_guess
from trackopt.solvers.transient_collocation import OCP_NODES, TransientCollocation

ROOT = Path(__file__).resolve().parents[1]
NODE_LIST = [(2, 1), (3, 2), (4, 2), (6, 2), (10, 3)]


def _problem(intervals, nodes=None):
    p = trackopt.load_problem(ROOT / "problems" / "transient_uturn_20deg.toml")
    p = p.with_options(intervals=intervals)
    if nodes is not None:
        p = p.replace(model=dataclasses.replace(p.model, quadrature=tuple(nodes)))
    return p


def _solve(p):
    t0 = time.perf_counter()
    r = TransientCollocation().solve(p, default_guess(p))
    return r, time.perf_counter() - t0


def bench_quadrature(quick):
    print("\n1. quadrature accuracy vs speed (U-turn states; error against (24, 6) nodes per panel)")
    base, _ = _solve(_problem(30))
    tr = base.trajectory
    X = np.vstack([tr[k] for k in ("x", "y", "yaw", "u", "v", "omega", "omega_sL", "omega_sR")])
    n = X.shape[1]
    p = base.problem

    def acc(nodes):
        f = transient_function(p.vehicle, p.soil, p.terrain, pressure=p.model.pressure,
                               nodes=nodes, load_iterations=p.model.load_iterations,
                               sprocket_states=True)
        return np.array(f.map(n)(X, np.zeros((2, n))))[3:6], f

    ref, _ = acc((24, 6))
    scale = np.abs(ref).max(axis=1)
    print(f"{'nodes':>8} {'SX instr':>9} {'jac us/pt':>10} {'max err u_dot':>14} {'v_dot':>8} "
          f"{'omega_dot':>10} {'(rel. to max)':>14} {'solve s (N=30)':>15} {'ratio':>6}")
    t_default = None
    rows = []
    for nodes in NODE_LIST:
        a, f = acc(nodes)
        err = np.abs(a - ref).max(axis=1)
        xs, us = ca.SX.sym("x", 8), ca.SX.sym("u", 2)
        jf = ca.Function("jf", [xs, us], [ca.jacobian(f(xs, us), xs)]).map(n)
        jf(X, np.zeros((2, n)))
        t0 = time.perf_counter()
        for _ in range(5):
            jf(X, np.zeros((2, n)))
        tj = (time.perf_counter() - t0) / 5 / n
        if quick and nodes not in (OCP_NODES, (3, 2)):
            ts = float("nan")
        else:
            r, _ = _solve(_problem(30, nodes))
            ts = r.stats["solve_time"]
            if nodes == OCP_NODES:
                t_default = ts
        rows.append((nodes, f.n_instructions(), tj, err, ts))
    for nodes, ni, tj, err, ts in rows:
        ratio = ts / t_default if t_default else float("nan")
        print(f"{str(nodes):>8} {ni:9d} {tj * 1e6:10.1f} {err[0]:14.2e} {err[1]:8.2e} {err[2]:10.2e} "
              f"{np.max(err / scale):14.2e} {ts:15.2f} {ratio:6.2f}"
              + ("   <- OCP_NODES" if nodes == OCP_NODES else ""))


def bench_uturn(intervals):
    print("\n2. U-turn from uphill on 20 degrees (transient_uturn_20deg.toml), quadrature "
          f"{OCP_NODES} per panel, Radau degree 3, L-BFGS")
    print(f"{'N':>5} {'QS solve s':>11} {'QS iters':>9} {'build s':>8} {'solve s':>8} {'iters':>6} "
          f"{'total s':>8} {'T s':>7} {'E kJ':>8} {'QS T s':>7} {'ratio':>6}  status")
    for N in intervals:
        r, wall = _solve(_problem(N))
        ws = r.stats.get("warm_start", {})
        qs_t = ws.get("solve_time") or float("nan")
        print(f"{N:5d} {qs_t:11.2f} {ws.get('iterations', -1):9d} {r.stats['build_time']:8.2f} "
              f"{r.stats['solve_time']:8.2f} {r.stats['iterations']:6d} {wall:8.2f} "
              f"{r.duration:7.3f} {r.energy / 1e3:8.1f} {ws.get('duration', float('nan')):7.3f} "
              f"{r.stats['solve_time'] / qs_t:6.2f}  {r.status}")
    print("ratio = transient NLP solve time / quasi-steady warm-start solve time (same run)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--intervals", type=int, nargs="+", default=[50, 100])
    ap.add_argument("--quick", action="store_true", help="solve only for OCP_NODES and (3, 2)")
    args = ap.parse_args(argv)
    bench_quadrature(args.quick)
    bench_uturn(args.intervals)


if __name__ == "__main__":
    main()
