"""Speed of the transient OCP, measured in one run.

    python benchmarks/bench_transient_ocp.py [--intervals 50 100] [--quick]

Prints three tables (the machine is shared: compare the ratios, each against a baseline measured
in the same run):

1. quadrature accuracy vs speed: for Gauss nodes per panel (along, across), the largest error of
   the body accelerations (u', v', omega') and of the thrusts over the states of the U-turn's
   optimum against a (24, 6) reference (relative to their largest value), the SX size of the
   model, the cost of its Jacobian per point, and the U-turn at 30 intervals solved with that
   quadrature: solve time (ratio to ``OCP_NODES``) and the optimal time T (difference to the
   finest quadrature's T);
2. the constraint Jacobian of the U-turn NLP at 50 intervals: CasADi's default AD of the mapped
   point function (one forward sweep per colour of the NLP Jacobian) vs ``mapped_point`` (the
   point's own SX Jacobian, mapped), ms per evaluation;
3. the U-turn (problems/transient_uturn_20deg.toml) at 50 and 100 intervals: the quasi-steady
   warm start (solve s, iterations), the transient NLP (build s, solve s, iterations, time in the
   constraint Jacobian), wall time of the whole ``solve``, the result (T, E, status), for the
   default settings and for the alternatives (default map AD, 2 map threads, the quasi-steady
   warm start on N/2 intervals, exact Hessian),
   ratio = solve time / the default's solve time at the same N.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import casadi as ca
import numpy as np

import trackopt
import trackopt.solvers.transient_collocation as tc
from trackopt.models.transient import OUTPUT_NAMES, transient_outputs_function
from trackopt.solvers.guess import default_guess

ROOT = Path(__file__).resolve().parents[1]
NODE_LIST = [(2, 1), (3, 1), (2, 2), (3, 2), (4, 2), (6, 2), (10, 3)]
REFERENCE = (24, 6)


def _problem(intervals, nodes=None):
    p = trackopt.load_problem(ROOT / "problems" / "transient_uturn_20deg.toml")
    p = p.with_options(intervals=intervals)
    if nodes is not None:
        p = p.replace(model=dataclasses.replace(p.model, quadrature=tuple(nodes)))
    return p


def _solve(p, **kw):
    t0 = time.perf_counter()
    r = tc.TransientCollocation(**kw).solve(p, default_guess(p))
    return r, time.perf_counter() - t0


def _timeit(f, *args, k=5):
    """Smallest of k timed calls (s): the machine is shared."""
    f(*args)
    best = float("inf")
    for _ in range(k):
        t0 = time.perf_counter()
        f(*args)
        best = min(best, time.perf_counter() - t0)
    return best


def _resimulate(r, nodes):
    """Final position (m) and yaw (deg) error of ``trackopt.simulate`` with ``nodes`` driven by
    the optimal sprocket-speed history of ``r`` against the optimum's final node."""
    import math

    p, nd = r.problem, r.stats["nodes"]
    x0 = [nd[k][0] for k in ("x", "y", "yaw", "u", "v", "omega")]
    sim = trackopt.simulate(p.vehicle, p.soil, p.terrain,
                            np.column_stack([nd["omega_sL"], nd["omega_sR"]]), nd["t"], x0=x0,
                            pressure=p.model.pressure, nodes=nodes,
                            load_iterations=p.model.load_iterations)
    if sim.status != "ok":
        return float("nan"), float("nan")
    return (math.hypot(sim.x[-1] - nd["x"][-1], sim.y[-1] - nd["y"][-1]),
            abs(math.degrees(sim.yaw[-1] - nd["yaw"][-1])))


def bench_quadrature(quick):
    print(f"\n1. quadrature accuracy vs speed (U-turn optimum's states, N = 30; errors against "
          f"{REFERENCE} nodes per panel, relative to the largest value)")
    base, _ = _solve(_problem(30))
    tr = base.trajectory
    X = np.vstack([tr[k] for k in ("x", "y", "yaw", "u", "v", "omega", "omega_sL", "omega_sR")])
    n = X.shape[1]
    p = base.problem
    idx = [OUTPUT_NAMES.index(k) for k in ("u_dot", "v_dot", "omega_dot", "thrust_left",
                                            "thrust_right")]

    def outputs(nodes):
        f = transient_outputs_function(p.vehicle, p.soil, p.terrain, pressure=p.model.pressure,
                                       nodes=nodes, load_iterations=p.model.load_iterations,
                                       sprocket_states=True)
        res = f.map(n)(X, np.zeros((2, n)))
        return np.array([np.asarray(res[i]).ravel() for i in idx]), f

    ref, _ = outputs(REFERENCE)
    scale = np.abs(ref).max(axis=1)
    rows = []
    for nodes in NODE_LIST:
        a, f = outputs(nodes)
        err = np.abs(a - ref).max(axis=1) / scale
        point, _ = tc.point_function(_problem(30, nodes))
        zs, ws = ca.SX.sym("z", 8), ca.SX.sym("w", 2)
        jf = ca.Function("jf", [zs, ws], [ca.jacobian(ca.vertcat(*point(zs, ws)),
                                                      ca.vertcat(zs, ws))])
        Z = np.vstack([X[:2] / tc.LENGTH_SCALE, X[2:3], X[3:5] / p.limits.speed_cap(p.vehicle),
                       X[5:6] / (p.limits.speed_cap(p.vehicle) * p.limits.curvature_cap(p.vehicle)),
                       X[6:8] * p.vehicle.sprocket_radius / p.limits.speed_cap(p.vehicle)])
        tj = _timeit(jf.map(n), Z, np.zeros((2, n))) / n
        if quick and nodes not in (tc.OCP_NODES, (3, 1), (10, 3)):
            ts = T = exy = eyaw = float("nan")
            it = -1
        else:
            r, _ = _solve(_problem(30, nodes))
            ts, T, it = r.stats["solve_time"], r.duration, r.stats["iterations"]
            exy, eyaw = _resimulate(r, (10, 3))
        rows.append((nodes, f.n_instructions(), tj, err, ts, it, T, exy, eyaw))
    t_default = next(r[4] for r in rows if r[0] == tc.OCP_NODES)
    T_fine = rows[-1][6]
    print(f"{'nodes':>8} {'SX instr':>9} {'jac us/pt':>10} {'u_dot':>9} {'v_dot':>9} "
          f"{'omega_dot':>9} {'thrust':>9} {'solve s':>8} {'iters':>5} {'ratio':>6} {'T s':>7} "
          f"{'T-T(10,3)':>10} {'resim m':>8} {'deg':>6}")
    for nodes, ni, tj, err, ts, it, T, exy, eyaw in rows:
        print(f"{str(nodes):>8} {ni:9d} {tj * 1e6:10.1f} {err[0]:9.1e} {err[1]:9.1e} {err[2]:9.1e} "
              f"{max(err[3], err[4]):9.1e} {ts:8.2f} {it:5d} {ts / t_default:6.2f} {T:7.3f} "
              f"{T - T_fine:10.1e} {exy:8.3f} {eyaw:6.2f}"
              + ("   <- OCP_NODES" if nodes == tc.OCP_NODES else ""))
    print("resim = final-pose error when the optimal sprocket-speed history drives the model "
          "with (10, 3) nodes (trackopt.simulate)")


def bench_jacobian():
    print("\n2. constraint Jacobian of the U-turn NLP (N = 50, Radau 3, default quadrature)")
    p = _problem(50)
    g0 = default_guess(p)
    states = tc.states_from_quasi_steady(p, g0.t, g0.x, g0.y, g0.yaw, g0.speed, g0.curvature,
                                         g0.accel)
    res = {}
    for custom in (False, True):
        tc.CUSTOM_JACOBIAN = custom
        try:
            nlp, *_ = tc.transcribe(p, states, 50, 3)
        finally:
            tc.CUSTOM_JACOBIAN = True
        w, _, _, x0, g, _, _ = nlp.arrays()
        jg = ca.Function("jg", [w], [ca.jacobian(g, w)])
        res[custom] = (_timeit(jg, x0), jg(x0))
    diff = float(ca.mmax(ca.fabs(res[True][1] - res[False][1])) / ca.mmax(ca.fabs(res[False][1])))
    print(f"{'method':>34} {'ms':>8} {'ratio':>6}")
    print(f"{'CasADi AD of the map (baseline)':>34} {res[False][0] * 1e3:8.1f} {1.0:6.2f}")
    print(f"{'mapped_point (own SX Jacobian)':>34} {res[True][0] * 1e3:8.1f} "
          f"{res[True][0] / res[False][0]:6.2f}   (max rel. difference {diff:.1e})")


def _variant(name, N):
    """Run one configuration of table 3; returns the printed fields."""
    old = (tc.CUSTOM_JACOBIAN, tc.MAP_MODE, tc.MAP_THREADS)
    kw = {}
    if name == "default map AD":
        tc.CUSTOM_JACOBIAN = False
    elif name == "2 map threads":
        tc.MAP_MODE, tc.MAP_THREADS = "thread", 2
    elif name == "exact Hessian":
        kw = dict(ipopt=(("hessian_approximation", "exact"),))
    elif name == "QS on N/2":
        kw = dict(warm_intervals=N // 2)
    try:
        r, wall = _solve(_problem(N), **kw)
    finally:
        tc.CUSTOM_JACOBIAN, tc.MAP_MODE, tc.MAP_THREADS = old
    return r, wall


def bench_uturn(intervals, quick):
    print(f"\n3. U-turn from uphill on 20 degrees (transient_uturn_20deg.toml), quadrature "
          f"{tc.OCP_NODES} per panel, Radau degree 3")
    print(f"{'N':>4} {'variant':>15} {'QS s':>6} {'QS it':>6} {'build s':>7} {'solve s':>8} "
          f"{'iters':>5} {'jac_g s':>7} {'wall s':>7} {'T s':>7} {'E kJ':>8} {'ratio':>6}  status")
    variants = ["default", "default map AD", "2 map threads", "QS on N/2", "exact Hessian"]
    for N in intervals:
        t_def = None
        for v in variants:
            if v == "exact Hessian" and (N > 50 or quick):
                continue
            if v != "default" and quick:
                continue
            r, wall = _variant(v, N)
            ws = r.stats.get("warm_start", {})
            ts = r.stats["solve_time"]
            t_def = ts if v == "default" else t_def
            jac = r.stats["timing"].get("t_wall_nlp_jac_g", float("nan"))
            print(f"{N:4d} {v:>15} {ws.get('solve_time', float('nan')):6.2f} "
                  f"{ws.get('iterations', -1):6d} {r.stats['build_time']:7.2f} {ts:8.2f} "
                  f"{r.stats['iterations']:5d} {jac:7.2f} {wall:7.2f} {r.duration:7.3f} "
                  f"{r.energy / 1e3:8.1f} {ts / t_def:6.2f}  {r.status}", flush=True)
    print("wall = the whole trackopt solve (quasi-steady warm start, build, IPOPT, result with "
          "the 5x re-check)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--intervals", type=int, nargs="+", default=[50, 100])
    ap.add_argument("--quick", action="store_true",
                    help="solve only for OCP_NODES, (3, 1) and (10, 3); only the default variant")
    ap.add_argument("--tables", default="123", help="which tables to print, e.g. 13")
    args = ap.parse_args(argv)
    if "1" in args.tables:
        bench_quadrature(args.quick)
    if "2" in args.tables:
        bench_jacobian()
    if "3" in args.tables:
        bench_uturn(args.intervals, args.quick)


if __name__ == "__main__":
    main()
