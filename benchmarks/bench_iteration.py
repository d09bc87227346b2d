"""Where the CPU of one quasi-steady IPOPT iteration goes (not a test: no timing assertions).

    python benchmarks/bench_iteration.py                                  # switchback, U-turn, obstacles
    python benchmarks/bench_iteration.py gentle_climb steep_climb_switchback:100
    python benchmarks/bench_iteration.py uturn_20deg --variant 'PLANE_IPOPT={"mumps_pivtol": 1e-4}'

Every case is solved by ``trackopt.solve`` (the whole staged pipeline) in a fresh process with
this checkout first on the path, once as it is and once per ``--variant`` (engine constants of
the engine (``trackopt.solvers``) set, several joined by " & "); every IPOPT call of the solve
(the minimum-time stage, the guided stage, the energy solve, restarts, refinements) writes IPOPT's
own timing statistics (``print_timing_statistics``, CPU) to a file, which is read back. Columns
per IPOPT call: iterations, the iterations on which IPOPT regularised the Hessian (its
``lg(rg)`` column not "-": each of those factorised the KKT matrix more than once), CPU of the
solve (s) and per iteration (ms), and per iteration: the Lagrangian Hessian (``hess``), the
constraint Jacobian (``jac``), constraints and objective (``f+g``, in the line search), the
objective gradient (``grad``), the linear solves (``lin``: IPOPT's
StdAugSystemSolverMultiSolve, MUMPS' factorisations and back solves), and the rest of IPOPT
(``ipopt``: the solve's CPU less those); then the KKT system's size (variables + inequality
slacks + rows, and the nonzeros of the Jacobian and the Hessian's triangle). ``--keep DIR``
keeps IPOPT's output files. ``--factorisations``: IPOPT's files at print level 7 (MUMPS' calls
logged), and the column ``fac`` the numerical factorisations of the KKT matrix per iteration
(1 where every first trial had the right inertia; the log's I/O adds to the CPU figures).

``--curvature K [K ...]`` (small grids: dense linear algebra) instead: where the KKT matrix's
extra negative eigenvalues live. Every IPOPT call of the solve is re-run to ``max_iter`` = K,
and at that iterate the reduced Hessian Z' (W + Sigma_x + J_I' Sigma_s J_I) Z is formed (Z a
basis of the null space of the equality rows' Jacobian, Sigma_x from the bound multipliers and
the distance to the bound, Sigma_s ~ lam^2 / mu for the inequality rows' slacks: an estimate
of IPOPT's own, which this run cannot see); printed: its count of negative eigenvalues, and for
the lowest three their share of each variable block (v0, v1, ... in the order of ``_NLP``:
the node states, the collocation states, the controls, the durations, the slips, the energy
slacks) and the largest terms of v' W v by point function, output row and input pair.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from _cases import ENGINE_LOOKUP

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ("steep_climb_switchback", "uturn_20deg", "plane_obstacles")

_WORKER = ENGINE_LOOKUP + r"""
import json, os, resource, sys, time
import trackopt
co = Engine()  # the engine's names, wherever they are (_cases.Engine)
name, n, variant, out = sys.argv[1], int(sys.argv[2]), json.loads(sys.argv[3]), sys.argv[4]
for k, v in variant.items():
    setattr(co, k, v)
calls = []
run = co.run_ipopt
def timed(name_, arrays, objective, problem, ipopt_extra, t_build, base_options=None, **kw):
    f = f"{out}/ipopt_{len(calls)}.txt"
    extra = dict(ipopt_extra, print_timing_statistics="yes", output_file=f,
                 file_print_level=int(os.environ.get("BENCH_ITER_LEVEL", 5)))
    w, st, bt, stime = run(name_, arrays, objective, problem, extra, t_build, base_options, **kw)
    calls.append(dict(file=f, iterations=int(st.get("iter_count", -1)), cpu=float(st["solve_cpu"]),
                      status=str(st.get("return_status"))))
    return w, st, bt, stime
co.run_ipopt = timed
p = trackopt.load_problem(name)
if n > 0:
    p = p.with_options(intervals=n)
c0 = time.process_time()
r = trackopt.solve(p)
print("RESULT " + json.dumps(dict(status=str(r.status), energy=float(r.energy),
                                  duration=float(r.duration), call=time.process_time() - c0,
                                  children=resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime
                                  + resource.getrusage(resource.RUSAGE_CHILDREN).ru_stime,
                                  compiled=(r.stats.get("compiled") or {}).get("kind"),
                                  calls=calls)))
"""

_TIMERS = {"lin": "StdAugSystemSolverMultiSolve", "hess": "Lagrangian Hessian",
           "jac_e": "Equality constraint Jacobian", "jac_i": "Inequality constraint Jacobian",
           "f": "Objective function", "grad": "Objective function gradient",
           "g_e": "Equality constraints", "g_i": "Inequality constraints"}
_SIZES = {"nx": "Total number of variables", "ne": "Total number of equality constraints",
          "ni": "Total number of inequality constraints",
          "nnz_je": "Number of nonzeros in equality constraint Jacobian",
          "nnz_ji": "Number of nonzeros in inequality constraint Jacobian",
          "nnz_h": "Number of nonzeros in Lagrangian Hessian"}


_CURVATURE = ENGINE_LOOKUP + r"""
import json, sys
import numpy as np
import casadi as ca
import trackopt
co = Engine()  # the engine's names, wherever they are (_cases.Engine)
from trackopt.solvers import pointwise as pw
name, n, variant, iters = sys.argv[1], int(sys.argv[2]), json.loads(sys.argv[3]), json.loads(sys.argv[4])
for k, v in variant.items():
    setattr(co, k, v)
run, lagr, calls, LH = co.run_ipopt, co.lagrangian_hessian, [], {}
def lh(w, f, g, maps, *a, **kw):
    LH.update(w=w, g=g, maps=pw.normalised_maps(maps))
    return lagr(w, f, g, maps, *a, **kw)
co.lagrangian_hessian = lh
def sym(H):
    H = np.array(ca.DM(H).full())
    return np.triu(H) + np.triu(H, 1).T
def terms(v, x, lam):
    w, g, maps = LH["w"], LH["g"], LH["maps"]
    vP = ca.vertcat(*[ca.vec(m[2]) for m in maps])
    lg = ca.MX.sym("lg", g.shape[0])
    mu_all = np.array(ca.Function("m", [w, lg], [ca.gradient(ca.dot(lg, g), vP)])(x, lam)).ravel()
    out, off = [], 0
    for fn, Xin, P, Q in maps:
        ny, npt = P.shape
        mu = mu_all[off:off + ny * npt].reshape(npt, ny).T
        off += ny * npt
        hp = pw.point_hessian(fn, pw.fixed_inputs(fn, Q))
        sel = pw._selection(Xin, w).reshape(npt, hp.size1_in(0))
        ins = [f"{fn.name_in(i)}{j}" for i in range(fn.n_in()) for j in range(fn.size1_in(i))]
        outs = [f"{fn.name_out(i)}{j}" for i in range(fn.n_out()) for j in range(fn.size1_out(i))]
        for o in range(ny):
            T = np.zeros((len(ins), len(ins)))
            for i in range(npt):
                if mu[o, i]:
                    m = np.zeros(ny); m[o] = mu[o, i]
                    T += sym(hp(x[sel[i]], m, ca.DM(0, 1))) * np.outer(v[sel[i]], v[sel[i]])
            a, b = np.unravel_index(np.argmax(np.abs(T)), T.shape)
            out.append((T.sum(), f"{fn.name()}.{outs[o]} {T.sum():.2e} ({ins[a]}*{ins[b]} {T[a, b]:.2e})"))
    out.sort(key=lambda t: t[0])
    return "; ".join(t[1] for t in out[:4])
def analyse(arrays, objective, problem, extra, base, k):
    w, lbx, ubx, x0, g, lbg, ubg = arrays
    opts = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.tol": problem.solver.tol}
    opts.update(base or {})
    opts.update({(q if q.startswith("ipopt.") else "ipopt." + q): v for q, v in extra.items()})
    opts["ipopt.max_iter"] = k
    S = ca.nlpsol("s", "ipopt", {"x": w, "f": objective, "g": g}, opts)
    sol = S(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    mu = S.stats()["iterations"]["mu"][-1]
    x, lx, lam = (np.array(sol[q]).ravel() for q in ("x", "lam_x", "lam_g"))
    H = sym(base["hess_lag"](x, [], 1.0, lam))
    J = np.array(ca.DM(ca.Function("J", [w], [ca.jacobian(g, w)])(x)).full())
    free, eq = lbx < ubx, lbg == ubg
    with np.errstate(divide="ignore", invalid="ignore"):
        sx = np.where(lx < 0, -lx / np.maximum(x - lbx, 1e-14), lx / np.maximum(ubx - x, 1e-14))
    sx = np.where(np.isfinite(sx) & free, sx, 0.0)
    Jf = J[:, free]
    K = H[np.ix_(free, free)] + np.diag(sx[free]) + Jf[~eq].T @ ((lam[~eq] ** 2 / mu)[:, None] * Jf[~eq])
    _, sv, Vt = np.linalg.svd(Jf[eq])
    Z = Vt[int((sv > 1e-10 * sv[0]).sum()):].T
    ev, V = np.linalg.eigh(Z.T @ K @ Z)
    print(f"  iterate {k}: mu {mu:.1e}, reduced Hessian {Z.shape[1]}, {(ev < 0).sum()} negative "
          f"eigenvalues, lowest {', '.join(f'{e:.2e}' for e in ev[:3])}", flush=True)
    blocks = sorted(((s_.name(), s_.shape) for s_ in ca.symvar(w)), key=lambda b: int(b[0][1:]))
    for j in np.flatnonzero(ev < 0)[:3]:
        v = np.zeros(len(x)); v[free] = Z @ V[:, j]
        share, off = [], 0
        for nm, (r, c) in blocks:
            b = v[off:off + r * c].reshape(c, r).T ** 2
            off += r * c
            if b.sum() > 5e-3:
                share.append(f"{nm} {b.sum():.2f} (rows {', '.join(f'{q:.2f}' for q in b.sum(1))})")
        print(f"    {ev[j]:.2e}: " + "; ".join(share), flush=True)
        print(f"      most negative terms: {terms(v, x, lam)}", flush=True)
def hooked(name_, arrays, objective, problem, extra, t_build, base=None, **kw):
    print(f"call {len(calls)}: {problem.objective.type}, {arrays[0].shape[0]} variables", flush=True)
    if kw.get("lam_x0") is None and "hess_lag" in (base or {}):
        for k in iters:
            analyse(arrays, objective, problem, extra, base, k)
    calls.append(1)
    return run(name_, arrays, objective, problem, extra, t_build, base, **kw)
co.run_ipopt = hooked
p = trackopt.load_problem(name)
if n > 0:
    p = p.with_options(intervals=n)
r = trackopt.solve(p)
print(f"result {r.status}, E {r.energy / 1e6:.4f} MJ", flush=True)
"""


def curvature(name: str, n: int, variant: dict, iters: list[int]) -> None:
    """``--curvature``: the worker's report of each IPOPT call of one solve, printed."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    prob = Path(name) if name.endswith(".toml") else ROOT / "problems" / f"{name}.toml"
    cp = subprocess.run([sys.executable, "-c", _CURVATURE, str(prob), str(n), json.dumps(variant),
                         json.dumps(iters)], capture_output=True, text=True, env=env, cwd=str(ROOT))
    print(cp.stdout + (cp.stderr.strip().splitlines() or [""])[-1] * (cp.returncode != 0))


def parse(path: str) -> dict:
    """IPOPT's CPU timers (s), the problem's sizes and the count of regularised iterations from
    one output file (``print_timing_statistics``, ``file_print_level`` 5)."""
    text = Path(path).read_text()
    out = {}
    for key, label in _TIMERS.items():
        m = re.search(r"^\s*" + re.escape(label) + r"\.*:\s*([0-9.]+)", text, re.M)
        out[key] = float(m.group(1)) if m else 0.0
    for key, label in _SIZES.items():
        m = re.search(re.escape(label) + r"\.*:\s*([0-9]+)", text)
        out[key] = int(m.group(1)) if m else 0
    reg = 0
    for line in text.splitlines():
        f = line.split()
        if len(f) >= 10 and re.fullmatch(r"\d+r?", f[0]) and f[6] != "-":
            reg += 1
    out["regularised"] = reg
    out["factorisations"] = text.count("Calling MUMPS-2 for numerical factorization")
    return out


def run_case(name: str, n: int, variant: dict, keep: str | None, cold: bool = False,
             factorisations: bool = False) -> dict:
    out = keep or tempfile.mkdtemp(prefix="bench-iteration-")
    os.makedirs(out, exist_ok=True)
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    if factorisations:  # MUMPS' calls are in IPOPT's log from print level 7
        env["BENCH_ITER_LEVEL"] = "7"
    if cold:            # an empty cache of compiled point functions
        env["TRACKOPT_CACHE"] = tempfile.mkdtemp(prefix="bench-iteration-cache-")
    prob = Path(name) if name.endswith(".toml") else ROOT / "problems" / f"{name}.toml"
    cp = subprocess.run([sys.executable, "-c", _WORKER, str(prob), str(n), json.dumps(variant), out],
                        capture_output=True, text=True, env=env, cwd=str(ROOT))
    for line in cp.stdout.splitlines():
        if line.startswith("RESULT "):
            res = json.loads(line[7:])
            for c in res["calls"]:
                c.update(parse(c["file"]))
            return res
    return dict(status="error: " + (cp.stderr.strip().splitlines() or ["?"])[-1][:100], calls=[])


HEADER = (f"{'case':<26} {'variant':<12} {'call':>4} {'status':>10} {'iter':>5} {'reg':>4} "
          f"{'fac':>4} {'cpu s':>6} {'ms/it':>6} | {'hess':>5} {'jac':>5} {'f+g':>5} {'grad':>5} "
          f"{'lin':>5} {'ipopt':>5} | {'KKT n':>6} {'nnz J':>6} {'nnz H':>6}")


def rows(case: str, label: str, res: dict) -> list[str]:
    out = []
    for k, c in enumerate(res["calls"]):
        it = max(c["iterations"], 1)
        per = {key: 1e3 * c[key] / it for key in _TIMERS}
        jac, fg = per["jac_e"] + per["jac_i"], per["f"] + per["g_e"] + per["g_i"]
        ms = 1e3 * c["cpu"] / it
        rest = ms - per["hess"] - jac - fg - per["grad"] - per["lin"]
        kkt = c["nx"] + 2 * c["ni"] + c["ne"]
        fac = f"{c['factorisations'] / it:>4.2f}" if c["factorisations"] else f"{'-':>4}"
        out.append(f"{case:<26} {label:<12} {k:>4} {c['status'][:10]:>10} {c['iterations']:>5} "
                   f"{c['regularised']:>4} {fac} {c['cpu']:>6.2f} {ms:>6.1f} | {per['hess']:>5.1f} "
                   f"{jac:>5.1f} {fg:>5.1f} {per['grad']:>5.1f} {per['lin']:>5.1f} {rest:>5.1f} | "
                   f"{kkt:>6} {c['nnz_je'] + c['nnz_ji']:>6} {c['nnz_h']:>6}")
    tot_it = sum(c["iterations"] for c in res["calls"])
    tot = sum(c["cpu"] for c in res["calls"])
    e = res.get("energy", float("nan"))
    nf = sum(c.get("factorisations", 0) for c in res["calls"])
    fac = f"{nf / max(tot_it, 1):>4.2f}" if nf else f"{'-':>4}"
    out.append(f"{case:<26} {label:<12} {'all':>4} {res['status'][:10]:>10} {tot_it:>5} "
               f"{sum(c['regularised'] for c in res['calls']):>4} {fac} {tot:>6.2f} "
               f"{1e3 * tot / max(tot_it, 1):>6.1f} | whole call {res.get('call', 0.0):.2f} s CPU "
               f"+ {res.get('children', 0.0):.2f} s compiler, "
               f"E {e / 1e6:.4f} MJ, T {res.get('duration', float('nan')):.1f} s, "
               f"{res.get('compiled')}")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases", nargs="*", default=list(DEFAULT), help="name or name:intervals")
    ap.add_argument("--variant", action="append", default=[], metavar="NAME=JSON",
                    help="also with a constant of the engine (trackopt.solvers) set (repeatable; "
                         "several joined by ' & ')")
    ap.add_argument("--no-base", action="store_true", help="the variants only")
    ap.add_argument("--keep", help="keep IPOPT's output files under this directory")
    ap.add_argument("--cold", action="store_true", help="each solve with an empty cache of "
                    "compiled point functions (the compiler's CPU is in the 'compiler' figure)")
    ap.add_argument("--factorisations", action="store_true", help="count the KKT "
                    "factorisations (IPOPT's files at print level 7; column 'fac', per iteration)")
    ap.add_argument("--curvature", nargs="+", type=int, metavar="K", help="instead: the "
                    "reduced Hessian's negative curvature at iterates K of every IPOPT call "
                    "(dense: small grids, e.g. uturn_20deg:20)")
    ap.add_argument("--heldout", nargs=2, type=int, metavar=("SEED", "N"),
                    help="the N held-out random plane problems of bench_heldout.py's SEED "
                         "instead of the named cases")
    args = ap.parse_args(argv)
    if args.heldout:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from bench_heldout import _toml, draw

        folder = Path(tempfile.mkdtemp(prefix="bench-iteration-heldout-"))
        args.cases = []
        for spec in draw(*args.heldout):
            path = folder / f"{spec['name']}.toml"
            path.write_text(_toml(spec))
            args.cases.append(str(path))
    variants = [] if args.no_base else [("as is", {})]
    if args.curvature:
        for case in args.cases:
            name, _, n = case.partition(":") if not case.endswith(".toml") else (case, "", "")
            for label, var in variants + [(f"variant {k + 1}", {a: json.loads(b) for a, _, b in (
                    part.strip().partition("=") for part in v.split(" & "))})
                                          for k, v in enumerate(args.variant)]:
                print(f"# {case} {label}", flush=True)
                curvature(name, int(n or 0), var, args.curvature)
        return 0
    for k, v in enumerate(args.variant):
        pairs = [part.strip().partition("=") for part in v.split(" & ")]
        variants.append((f"variant {k + 1}", {n: json.loads(val) for n, _, val in pairs}))
        print(f"# variant {k + 1}: {v}")
    print(HEADER)
    totals = {label: [0, 0, 0.0, 0.0, 0.0, 0] for label, _ in variants}
    for case in args.cases:
        name, _, n = case.partition(":") if not case.endswith(".toml") else (case, "", "")
        label_case = Path(name).stem
        for label, var in variants:
            keep = None if args.keep is None else os.path.join(
                args.keep, f"{label_case}_{n or 'shipped'}_{label.replace(' ', '_')}")
            res = run_case(name, int(n or 0), var, keep, args.cold, args.factorisations)
            t = totals[label]
            t[0] += res.get("status") == "optimal"
            t[1] += sum(c["iterations"] for c in res["calls"])
            t[2] += sum(c["cpu"] for c in res["calls"])
            t[3] += res.get("call", 0.0)
            t[4] += res.get("children", 0.0)
            t[5] += sum(c.get("factorisations", 0) for c in res["calls"])
            for line in rows(label_case + (f":{n}" if n else ""), label, res):
                print(line, flush=True)
    for label, (ok, it, cpu, call, cc, nf) in totals.items():
        fac = f"{nf} factorisations ({nf / max(it, 1):.2f} per iteration), " if nf else ""
        print(f"# {label}: {ok}/{len(args.cases)} optimal, {it} iterations, {fac}IPOPT CPU {cpu:.2f} s "
              f"({1e3 * cpu / max(it, 1):.1f} ms/it), whole calls {call:.2f} s CPU + {cc:.2f} s "
              f"compiler = {call + cc:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
