"""FATROP with structure detection against IPOPT on the same stage-wise quasi-steady NLP (not a
test: no timing assertions).

    python benchmarks/bench_fatrop.py                       # the shipped plane energy problems
    python benchmarks/bench_fatrop.py uturn_20deg:40        # a problem at other intervals

FATROP (in the casadi wheel) exploits an optimal-control structure: variables ordered
x_0 u_0 x_1 u_1 ... x_N, and in each stage first the gap-closing rows x_(k+1) - f(x_k, u_k)
(x_(k+1) with coefficient one, in its variables' order), then the stage's own rows, which may
read only x_k and u_k; ``structure_detection = "auto"`` finds the stages from that pattern.
The engine's NLP (``transcription.transcribe``, expanded SX) is reordered to it: x_k = the node
state and the interval's duration variable, u_k = the control, the collocation states, slips and
energy slacks; the end-of-interval equations and the equal-duration rows are the gap-closing
ones; the heading-step and obstacle-step rows, which read the next node, are written on the
interval's end state (the same value at a solution). The control-rate regularisation couples
three intervals and is not stage-separable: it is off here (``rate_regularisation = 0``) for
both solvers. Each problem's two NLPs, the minimum-time first stage and the energy solve (from
the engine's own first-stage solution), are solved by both solvers from the same point, each
with its default options (IPOPT's monotone barrier, not the engine's options) and the
problem's tolerance; CPU of the solve only (``ms/it`` includes the function evaluations of the
expanded SX graph, the same for both).
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import trackopt  # noqa: E402
from trackopt.solvers import transcription  # noqa: E402

#: FATROP's stages close their gaps with x_(k+1) - f(x_k, u_k) rows: the node states as variables
#: of their own, tied to the intervals' last points (``SHARED_NODES`` off).
transcription.SHARED_NODES = False

DEFAULT = ("gentle_climb", "side_slope_traverse", "steep_climb_switchback", "uturn_20deg",
           "plane_obstacles")


def stages(nlp, N, d):
    """Stage (0..N) of every variable of ``nlp`` and whether it is a state (x_k)."""
    nw = sum(v.shape[0] for v in nlp.x)
    stage, isx = np.zeros(nw, int), np.zeros(nw, bool)
    off = 0
    for k, v in enumerate(nlp.x):            # Xn, Xc, U, the durations, then slips, slacks
        m = v.shape[0]
        j = np.arange(m)
        if k == 0:
            stage[off:off + m], isx[off:off + m] = j // 4, True
        elif k == 3:
            stage[off:off + m], isx[off:off + m] = j, True
        elif m % (N * d) == 0:               # one column per collocation point
            stage[off:off + m] = j // (m // (N * d)) // d
        else:                                # one column per interval
            stage[off:off + m] = j // (m // N)
        off += m
    return stage, isx


def stagewise(problem, guess, N, d):
    """The engine's NLP of ``problem`` (SX) in FATROP's order: (nlp dict, solver arguments)."""
    nlp, parts, _ = transcription.transcribe(problem, guess, N, d, sym=ca.SX)
    w, lbx, ubx, x0, g, lbg, ubg = nlp.arrays()
    stage, isx = stages(nlp, N, d)
    Xn, Xc = parts["Xn"], parts["Xc"]
    D = transcription.radau_tables(d)[2]
    end = D[0] * Xn[:, :N]
    for j in range(1, d + 1):
        end = end + D[j] * Xc[:, j - 1::d]
    order = np.concatenate([np.concatenate([np.flatnonzero((stage == k) & isx),
                                            np.flatnonzero((stage == k) & ~isx)])
                            for k in range(N + 1)])
    pos = np.empty_like(order)
    pos[order] = np.arange(len(order))
    sp = ca.jacobian(g, w).sparsity().T
    colind, row = sp.colind(), sp.row()
    rows = [np.array(row[colind[i]:colind[i + 1]], int) for i in range(g.shape[0])]
    exprs, key = [g[i] for i in range(g.shape[0])], []
    for i, cols in enumerate(rows):
        lo, hi = stage[cols].min(), stage[cols].max()
        nxt = cols[stage[cols] == hi]
        gap = hi > lo and lbg[i] == ubg[i] and isx[nxt].all()
        if hi > lo and not gap:              # reads the next node: its interval's end state
            exprs[i] = ca.substitute(exprs[i], Xn[:, lo + 1], end[:, lo])
        # gap-closing rows of stage k first (in x_(k+1)'s order), then the stage's own rows
        key.append((lo, 0 if gap else 1, pos[cols].max() if gap else i))
    gorder = sorted(range(len(exprs)), key=lambda i: key[i])
    prob = dict(x=w[order.tolist()], f=parts["J"], g=ca.vertcat(*[exprs[i] for i in gorder]))
    args = dict(x0=x0[order], lbx=lbx[order], ubx=ubx[order], lbg=lbg[gorder], ubg=ubg[gorder])
    return prob, args


def run(solver, prob, args, tol):
    if solver == "ipopt":
        opts = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.tol": tol}
    else:
        opts = {"print_time": False, "structure_detection": "auto", "expand": True,
                "equality": [bool(a == b) for a, b in zip(args["lbg"], args["ubg"])],
                "fatrop": {"print_level": 0, "tol": tol, "max_iter": 1000}}
    s = ca.nlpsol("s", solver, prob, opts)
    c0 = time.process_time()
    sol = s(**args)
    cpu = time.process_time() - c0
    st = s.stats()
    ok = st.get("success") if solver == "ipopt" else st.get("return_status") == 0
    return dict(ok=bool(ok), it=int(st.get("iter_count") or 0), cpu=cpu, f=float(sol["f"]))


def main(argv=None):
    names = (argv if argv is not None else sys.argv[1:]) or list(DEFAULT)
    print(f"{'case':<26} {'stage':<7} {'solver':<7} {'ok':>3} {'iter':>5} {'cpu s':>7} "
          f"{'ms/it':>6} {'objective':>11}")
    for spec in names:
        name, _, n = spec.partition(":")
        p = trackopt.load_problem(ROOT / "problems" / f"{name}.toml")
        if n:
            p = p.with_options(intervals=int(n))
        p = p.replace(solver=dataclasses.replace(p.solver, rate_regularisation=0.0))
        calls = []
        inner = transcription._solve

        def spy(problem, guess, N, d, ipopt_extra, margin=0.0, _inner=inner, **kw):
            if margin == 0.0 and len(calls) < 2:
                calls.append((problem, guess, N, d))
            return _inner(problem, guess, N, d, ipopt_extra, margin=margin, **kw)

        transcription._solve = spy
        try:
            trackopt.solve(p)
        finally:
            transcription._solve = inner
        for problem, guess, N, d in calls:
            prob, args = stagewise(problem, guess, N, d)
            for solver in ("ipopt", "fatrop"):
                r = run(solver, prob, args, p.solver.tol)
                print(f"{spec:<26} {problem.objective.type:<7} {solver:<7} "
                      f"{'yes' if r['ok'] else 'no':>3} {r['it']:>5} {r['cpu']:>7.2f} "
                      f"{1e3 * r['cpu'] / max(r['it'], 1):>6.1f} {r['f']:>11.6f}", flush=True)


if __name__ == "__main__":
    main()
