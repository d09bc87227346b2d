"""IPOPT on an NLP given as arrays, for both engines (the quasi-steady ``transcription`` and
``transient.transcription``).

``_NLP`` is a minimal builder of variables (bounds, initial values) and constraints (bounds);
``run_ipopt`` creates the ``nlpsol`` of its arrays and solves it, with the problem's verbosity,
iteration cap and tolerance, progress reporting, the solve's CPU time (s) and warm-start
multipliers. Split out of collocation.py (round 8).
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from .. import progress


class _NLP:
    """A minimal SX NLP builder: variables with bounds and initial values, constraints with
    bounds, then one ``nlpsol`` (pure SX, so derivatives are built on the expanded graph)."""

    def __init__(self, sym=ca.SX):
        self.sym = sym
        self.x, self.lbx, self.ubx, self.x0 = [], [], [], []
        self.g, self.lbg, self.ubg = [], [], []
        self.shapes = ([], [])      # (rows, columns) of each variable and constraint block
        self.costate = []           # the constraint blocks of the dynamics (``_warm_arrays``)
        self.time_block = None      # the variable block of the duration

    def variable(self, rows, cols=1, lb=-np.inf, ub=np.inf):
        v = self.sym.sym(f"v{len(self.x)}", rows, cols)
        n = rows * cols
        self.shapes[0].append((rows, cols))
        self.x.append(ca.vec(v))
        self.lbx.append(np.broadcast_to(np.asarray(lb, float).ravel(order="F") if np.ndim(lb) else lb, n))
        self.ubx.append(np.broadcast_to(np.asarray(ub, float).ravel(order="F") if np.ndim(ub) else ub, n))
        self.x0.append(np.zeros(n))
        return v

    def set_initial(self, v, value):
        for k, xv in enumerate(self.x):
            if xv.shape == ca.vec(v).shape and ca.is_equal(xv, ca.vec(v), 1):
                self.x0[k] = np.broadcast_to(np.asarray(value, float).ravel(order="F"),
                                             xv.shape[0]).copy()
                return
        raise KeyError("unknown variable")  # pragma: no cover

    def subject_to(self, expr, lb=0.0, ub=0.0):
        e = ca.vec(expr)
        n = e.shape[0]
        self.shapes[1].append(tuple(expr.shape))
        self.g.append(e)
        self.lbg.append(np.broadcast_to(lb, n))
        self.ubg.append(np.broadcast_to(ub, n))

    def w(self):
        """All variables, stacked (the order of ``arrays``)."""
        return ca.vertcat(*self.x)

    def arrays(self):
        return (ca.vertcat(*self.x), np.concatenate(self.lbx), np.concatenate(self.ubx),
                np.concatenate(self.x0), ca.vertcat(*self.g), np.concatenate(self.lbg),
                np.concatenate(self.ubg))


def run_ipopt(name, arrays, objective, problem, ipopt_extra, t_build, base_options=None,
              lam_x0=None, lam_g0=None):
    """Create IPOPT for an NLP given as ``_NLP.arrays()`` and solve it from its initial values.

    ``problem.solver`` gives verbosity, iteration cap and tolerance; ``base_options`` (plain
    nlpsol/IPOPT options) and ``ipopt_extra`` (keys without the ``ipopt.`` prefix allowed) are
    added. An evaluation error inside IPOPT keeps the initial point for diagnosis and puts the
    error in ``return_status``. Returns (optimal w, IPOPT stats, build time, solve time); the
    build time counts from ``t_build``; ``stats["solve_cpu"]`` is the solve's CPU time (s, this
    process), steadier than the wall time on a shared machine. ``lam_x0``, ``lam_g0``: initial
    multipliers (a warm start); the final ones are returned in ``stats["lam_x"]``, ``["lam_g"]``.
    """
    w, lbx, ubx, x0, g, lbg, ubg = arrays
    opts = {"print_time": False,
            "ipopt.print_level": 5 if problem.solver.verbose else 0,
            "ipopt.sb": "yes", "ipopt.max_iter": problem.solver.max_iter,
            "ipopt.tol": problem.solver.tol}
    opts.update(base_options or {})
    opts.update({(k if k.startswith("ipopt.") or k in ("print_time", "expand") else f"ipopt.{k}"): v
                 for k, v in ipopt_extra.items()})
    report = progress.ipopt_options(w.shape[0], lbg, ubg, problem.solver.max_iter)  # {} when silent
    opts.update(report)
    solver = ca.nlpsol(name, "ipopt", {"x": w, "f": objective, "g": g}, opts)
    build_time = time.perf_counter() - t_build
    progress.current().stage("solve", f"IPOPT on {w.shape[0]} variables, {g.shape[0]} constraints "
                                      f"(built in {build_time:.2g} s)")
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        lam = {k: v for k, v in (("lam_x0", lam_x0), ("lam_g0", lam_g0)) if v is not None}
        sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, **lam)
        wopt = np.array(sol["x"]).ravel()
        stats = dict(solver.stats(), lam_x=np.array(sol["lam_x"]).ravel(),
                     lam_g=np.array(sol["lam_g"]).ravel())
    except RuntimeError as exc:   # an evaluation error: keep the initial point for diagnosis
        wopt = x0
        stats = dict(solver.stats())
        stats["return_status"] = f"error: {str(exc).splitlines()[-1][:200]}"
    stats["solve_cpu"] = time.process_time() - c0
    progress.current().close_bar(f"{stats.get('return_status')} after {stats.get('iter_count')} "
                                 f"iterations")
    return wopt, stats, build_time, time.perf_counter() - t0
