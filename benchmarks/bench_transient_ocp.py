"""Speed of the transient OCP, measured in one run.

    python benchmarks/bench_transient_ocp.py                 # table 0: the shipped problems
    python benchmarks/bench_transient_ocp.py --tables 0123 [--intervals 50 100] [--quick]
    python benchmarks/bench_transient_ocp.py --baseline PATH [PATH ...] --timeout 300

Prints (the machine is shared: compare the ratios, each against a baseline measured in the same
run):

0. every shipped transient problem (problems/transient_*.toml, at the intervals of the file),
   solved by ``trackopt.solve`` in a subprocess of this tree and of each baseline tree
   (``--baseline``, default main at the start of the round and f4805a4; each capped at
   ``--timeout`` s), each tree twice: with an empty cache of compiled point functions of its own
   (cold) and with the cache that run filled (warm): intervals,
   iterations, Hessian kind, time per iteration, wall and CPU time of the whole solve (the
   compiler's CPU included), status, energy or duration, and the wall/CPU ratios to each
   baseline's run of the same kind;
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
   warm start on N/2 intervals, the limit rows at every interval start node (``node_points``),
   the nodes eliminated (``node_variables=False``), exact Hessian),
   ratio = solve time / the default's solve time at the same N;
4. held-out minimum-time problems (``--seed``, ``--n``: random transient problems nobody tuned
   on: soil, slope and its direction, start heading and speed, a U-turn, a quarter turn or a
   lane change, speed cap, 60-120 intervals), each solved with the default transcription and
   with each ``--variant NAME=JSON`` (``TransientCollocation`` fields, e.g.
   ``'nodes={"node_points": true, "node_variables": true}'``) in this process (compiled
   libraries cached: warm): status, IPOPT iterations, IPOPT CPU s, CPU s of the whole solve, T.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from pathlib import Path

import casadi as ca
import numpy as np

import trackopt
import trackopt.solvers.transient as tc
from trackopt.solvers.point_functions import LENGTH_SCALE
from trackopt.solvers.transient import TransientCollocation
from trackopt.models.transient import OUTPUT_NAMES, transient_outputs_function
from trackopt.solvers.guess import default_guess

ROOT = Path(__file__).resolve().parents[1]
#: Baseline trees of table 0: main at the start of this round, and the engine before the engine
#: issues (f4805a4).
BASELINES = ["/work/wt-start", "/work/wt-baseline"]
#: Solves one problem file with the trackopt on PYTHONPATH and prints one JSON line (runs under
#: the baseline tree as well: only the public API and plain stats keys).
RUNNER = r"""
import json, math, resource, sys, time
import trackopt
print("trackopt from", trackopt.__file__, file=sys.stderr)
p = trackopt.load_problem(sys.argv[1])
t0, c0 = time.perf_counter(), time.process_time()
r = trackopt.solve(p)
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
import os
while True:     # a compiler that outlived the solve (it fills the cache): its CPU counts too
    try:
        os.waitpid(-1, 0)
    except ChildProcessError:
        break
ch = resource.getrusage(resource.RUSAGE_CHILDREN)
s = r.stats
print(json.dumps(dict(status=str(r.status), energy=r.energy, duration=r.duration, wall=wall,
                      cpu=cpu, child_cpu=ch.ru_utime + ch.ru_stime,
                      iterations=s.get("iterations", 0), hessian=str(s.get("hessian", "-")),
                      solve_time=s.get("solve_time", 0.0), solve_cpu=s.get("solve_cpu"),
                      intervals=s.get("intervals"),
                      compiled=(s.get("compiled") or {}).get("kind", "-"),
                      qs_time=(s.get("warm_start") or {}).get("solve_time"),
                      message=r.message[:160])))
"""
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
    r = TransientCollocation(**kw).solve(p, default_guess(p))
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


def _run_one(path, pythonpath, timeout, cache=None):
    """(dict of the RUNNER's fields, or None when the run timed out or crashed; wall s).
    ``cache``: the compiled-library cache directory of the run (TRACKOPT_CACHE)."""
    import json
    import os
    import subprocess
    import sys

    import tempfile

    env = dict(os.environ, PYTHONPATH=str(pythonpath), MPLBACKEND="Agg")
    if cache is not None:
        env["TRACKOPT_CACHE"] = str(cache)
    t0 = time.perf_counter()
    try:
        # run outside any tree: "python -c" puts the working directory first on sys.path
        with tempfile.TemporaryDirectory() as cwd:
            cp = subprocess.run([sys.executable, "-c", RUNNER, str(path)], env=env, cwd=cwd,
                                timeout=timeout, capture_output=True, text=True)
    except subprocess.TimeoutExpired:
        return None, time.perf_counter() - t0
    lines = [ln for ln in cp.stdout.splitlines() if ln.startswith("{")]
    if cp.returncode != 0 or not lines:
        tail = (cp.stderr.strip().splitlines() or ["?"])[-1]
        return {"status": f"error: {tail[:60]}"}, time.perf_counter() - t0
    return json.loads(lines[-1]), time.perf_counter() - t0


def _hessian_kind(h):
    h = str(h)
    if "then exact" in h:
        return "L-BFGS+exact"
    return {"limited-memory": "L-BFGS", "exact": "exact", "None": "-"}.get(h, h[:12])


def _num(v, fmt):
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, fmt)


def bench_problems(baselines, timeout, only=None):
    """Table 0 (module docstring): this tree with an empty compiled-library cache (cold: pays
    the compiler) and again with the cache it filled (warm), then each baseline tree."""
    import tempfile

    files = sorted((ROOT / "problems").glob("transient_*.toml"))
    if only:
        files = [f for f in files if any(o in f.stem for o in only)]
    names = {str(b): Path(b).name for b in baselines}
    print(f"\n0. the shipped transient problems, trackopt.solve in a fresh process (this tree with "
          f"a cold and a warm compiled-library cache vs {', '.join(map(str, baselines))}; each "
          f"capped at {timeout:.0f} s)")
    head = (f"{'problem':>26} {'tree':>11} {'N':>4} {'iters':>5} {'Hessian':>12} {'s/iter':>7} "
            f"{'wall s':>7} {'CPU s':>6} {'cc CPU':>6} {'status':>10} {'E kJ':>7} {'T s':>7} "
            + " ".join(f"{'x ' + names[str(b)][:9]:>11}" for b in baselines))
    print(head)
    with tempfile.TemporaryDirectory() as cache:
        # each tree its own cache (its libraries' flags and so its keys differ), each run cold
        # (the empty cache) then warm; cold rows are compared with cold rows, warm with warm
        caches = {str(b): Path(cache) / f"baseline{i}" for i, b in enumerate(baselines)}
        for f in files:
            runs = [("cold", *_run_one(f, ROOT, timeout, Path(cache) / "this")),
                    ("warm", *_run_one(f, ROOT, timeout, Path(cache) / "this"))]
            for b in baselines:
                runs += [(f"{names[str(b)][:6]} {kind}", *_run_one(f, b, timeout, caches[str(b)]))
                         for kind in ("cold", "warm")]
            base = {tag: r for tag, r, _ in runs[2:]}
            for tag, r, wall in runs:
                if r is None or "wall" not in r:
                    st = "timeout" if r is None else r["status"]
                    wl = f">{timeout:.0f}" if r is None else f"{wall:.1f}"
                    print(f"{f.stem:>26} {tag:>11} {'-':>4} {'-':>5} {'-':>12} {'-':>7} {wl:>7} "
                          f"{'-':>6} {'-':>6} {st[:10]:>10}", flush=True)
                    continue
                it = int(r["iterations"] or 0)
                per = r["solve_time"] / it if it > 0 else None
                cpu = r["cpu"] + r["child_cpu"]
                ratios = []
                if tag in ("cold", "warm"):
                    for b in baselines:
                        o = base[f"{names[str(b)][:6]} {tag}"]
                        if o is None:
                            ratios.append(f"<{r['wall'] / timeout:.2f}")
                        elif "wall" not in o:
                            ratios.append("-")
                        else:
                            ratios.append(f"{r['wall'] / o['wall']:.2f}/"
                                          f"{cpu / (o['cpu'] + o['child_cpu']):.2f}")
                hk = _hessian_kind(r["hessian"])
                print(f"{f.stem:>26} {tag:>11} {r['intervals'] or 0:4d} {it:5d} {hk:>12} "
                      f"{_num(per, '.3f'):>7} {r['wall']:7.1f} {cpu:6.1f} {r['child_cpu']:6.1f} "
                      f"{r['status'][:10]:>10} {_num(r['energy'] / 1e3, '7.1f'):>7} "
                      f"{_num(r['duration'], '7.3f'):>7} " + " ".join(f"{x:>11}" for x in ratios),
                      flush=True)
                if r["status"] != "optimal" and tag == "warm":
                    print(f"{'':>26} {r['message']}")
                if tag in ("cold", "warm") and r["status"] == "optimal":
                    print(f"{'':>26} {tag} point functions: {r['compiled']}")
    print("wall = the whole trackopt.solve in a fresh process (turn envelope, warm start, checks, "
          "compile wait, build, IPOPT, result); CPU = its process CPU + its children's (the C "
          "compiler: 'cc CPU', a compiler that outlived the solve included); x tree = wall/CPU "
          "ratio to that tree's run of the same kind (cold to "
          "cold, warm to warm; '<x': it hit the cap); cold = an empty compiled-library cache, warm "
          "= the cache the cold run filled (each tree its own)")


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
        Z = np.vstack([X[:2] / LENGTH_SCALE, X[2:3], X[3:5] / p.limits.speed_cap(p.vehicle),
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
        nlp, *_ = TransientCollocation(custom_jacobian=custom).transcribe(p, states, 50, 3)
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
    kw = {"default map AD": dict(custom_jacobian=False),
          "2 map threads": dict(map_mode="thread", map_threads=2),
          "exact Hessian": dict(hessian="exact"),
          "QS on N/2": dict(warm_intervals=N // 2),
          "node rows": dict(node_points=True),
          "nodes elim.": dict(node_variables=False)}.get(name, {})
    return _solve(_problem(N), **kw)


def bench_uturn(intervals, quick):
    print(f"\n3. U-turn from uphill on 20 degrees (transient_uturn_20deg.toml), quadrature "
          f"{tc.OCP_NODES} per panel, Radau degree 3")
    print(f"{'N':>4} {'variant':>15} {'QS s':>6} {'QS it':>6} {'build s':>7} {'solve s':>8} "
          f"{'iters':>5} {'jac_g s':>7} {'wall s':>7} {'T s':>7} {'E kJ':>8} {'ratio':>6}  status")
    variants = ["default", "default map AD", "2 map threads", "QS on N/2", "node rows",
                "nodes elim.", "exact Hessian"]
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


HELDOUT_SOILS = ("tang_sand", "sandy_loam", "clay", "dry_sandy_loam", "lete_sand")


def draw_heldout(seed, n):
    """``n`` random minimum-time transient problems (problem-file dicts) from ``seed``."""
    from trackopt.io.problem_file import problem_from_dict

    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        yaw = float(rng.uniform(-180, 180))
        turn = float(rng.choice((0.0, 90.0, -90.0, 180.0)))
        fwd, lat = float(rng.uniform(10, 30)), float(rng.uniform(-15, 15))
        if turn == 180.0:
            fwd, lat = float(rng.uniform(0, 6)), float(rng.choice((-1, 1)) * rng.uniform(10, 16))
        c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
        spec = {"name": f"heldout_s{seed}_{k}", "vehicle": {"preset": "tang2017"},
                "soil": {"preset": str(rng.choice(HELDOUT_SOILS))},
                "terrain": {"type": "plane", "slope_deg": round(float(rng.uniform(3, 22)), 1),
                            "uphill_deg": round(float(rng.uniform(0, 360)), 1)},
                "start": {"x": 0.0, "y": 0.0, "yaw_deg": round(yaw, 1),
                          "speed": round(float(rng.uniform(0.8, 2.0)), 1)},
                "goal": {"x": round(fwd * c - lat * s, 1), "y": round(fwd * s + lat * c, 1),
                         "yaw_deg": round(yaw + turn, 1)},
                "objective": {"type": "time"},
                "limits": {"traction_margin": 0.9,
                           "max_speed": round(float(rng.uniform(2.0, 3.0)), 1)},
                "solver": {"intervals": int(rng.choice((60, 80, 100, 120)))},
                "model": {"type": "transient"}}
        out.append((spec, problem_from_dict(spec)))
    return out


def bench_heldout(seed, n, variants):
    import json

    kinds = {"default": {}}
    for v in variants or []:
        name, _, js = v.partition("=")
        kinds[name] = json.loads(js)
    print(f"\n4. held-out minimum-time transient problems (seed {seed}, {n} problems), each "
          f"solved by TransientCollocation with: " + "; ".join(f"{k} {v}" for k, v in kinds.items()))
    print(f"{'problem':>16} {'soil':>14} {'slope':>5} {'turn':>6} {'N':>4} {'variant':>10} "
          f"{'status':>10} {'iters':>5} {'IPOPT s':>8} {'CPU s':>7} {'T s':>8}")
    for spec, p in draw_heldout(seed, n):
        for name, kw in kinds.items():
            c0 = time.process_time()
            r = TransientCollocation(**kw).solve(p)
            cpu = time.process_time() - c0
            s = r.stats
            print(f"{spec['name']:>16} {spec['soil']['preset']:>14} "
                  f"{spec['terrain']['slope_deg']:5.1f} "
                  f"{spec['goal']['yaw_deg'] - spec['start']['yaw_deg']:6.0f} "
                  f"{spec['solver']['intervals']:4d} {name[:10]:>10} {str(r.status)[:10]:>10} "
                  f"{s.get('iterations', 0):5d} {s.get('solve_cpu', 0.0):8.2f} {cpu:7.2f} "
                  f"{_num(r.duration, '8.4f'):>8}", flush=True)
    print("IPOPT s = CPU of the transient IPOPT solve(s); CPU s = the whole solve (turn envelope, "
          "quasi-steady warm start, checks, build, IPOPT, result)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--intervals", type=int, nargs="+", default=[50, 100])
    ap.add_argument("--quick", action="store_true",
                    help="solve only for OCP_NODES, (3, 1) and (10, 3); only the default variant")
    ap.add_argument("--tables", default="0", help="which tables to print, e.g. 013")
    ap.add_argument("--baseline", nargs="+", default=BASELINES,
                    help="the baseline trees (their PYTHONPATH), each run in table 0")
    ap.add_argument("--timeout", type=float, default=300.0, help="cap of each solve in table 0, s")
    ap.add_argument("--only", nargs="+", help="table 0: only the files whose name contains one")
    ap.add_argument("--seed", type=int, default=1, help="table 4: the held-out problems' seed")
    ap.add_argument("--n", type=int, default=8, help="table 4: how many held-out problems")
    ap.add_argument("--variant", nargs="*", help="table 4: NAME=JSON of TransientCollocation "
                                                 "fields, solved beside the default")
    args = ap.parse_args(argv)
    if "0" in args.tables:
        bench_problems(args.baseline, args.timeout, args.only)
    if "1" in args.tables:
        bench_quadrature(args.quick)
    if "2" in args.tables:
        bench_jacobian()
    if "3" in args.tables:
        bench_uturn(args.intervals, args.quick)
    if "4" in args.tables:
        bench_heldout(args.seed, args.n, args.variant)


if __name__ == "__main__":
    main()
