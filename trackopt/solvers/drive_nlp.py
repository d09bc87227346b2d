"""Minimum-energy and weighted speed profiles along a fixed path: a sparse NLP in b = V^2.

Variables b_1 .. b_{m-1} at the path's grid points (b_0 is the start speed squared), the path
acceleration a_i = (b_{i+1} - b_i) / (2 (s_{i+1} - s_i)) (the last point keeps the last
interval's); at every point the free-path OCP's limit terms (``drive.limit_function``: the
model through ``steady_state_function``) and |a| <= max_accel; b_{m-1} a constant when the
problem gives an end speed (a point slower than V_FLOOR at either end gives its interval's energy
the other end's value). Time dt_i = 2 ds_i / (V_i + V_{i+1}) (exact at constant a); energy with the
OCP's exact slacks S >= P, S >= 0 (``trackopt.problem.Objective``: sum_sides max(P, 0) /
drive_efficiency - regen_efficiency max(-P, 0), or of P_left + P_right with ``power_sharing``) as
energy per metre at both ends of every interval, each with that interval's acceleration,
averaged over the interval (``drive.path_energy``, what the result reports). The energy objective
adds the OCP's ``time_regularisation`` * T / T_min (T_min the time-optimal duration; the same
small term that picks the fastest of equal-energy profiles in the OCP); "weighted" adds
time_weight * T. Warm-started from the time-optimal profile, which satisfies every constraint at the points.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from ..limits import slack_energy_rate
from ..models.steady_state import OUTPUT_NAMES
from .drive_limits import V_FLOOR, limit_function, model_function

_OUT = {n: i for i, n in enumerate(OUTPUT_NAMES)}


def _power_function(problem):
    """(slope, heading, curvature, b, a) -> [P_left, P_right] of ``drive_limits.model_function``."""
    syms = [ca.SX.sym(n) for n in ("slope", "heading", "curvature", "b", "a")]
    res = model_function(problem)(*syms)
    return ca.Function("drive_power", syms, [ca.vertcat(res[_OUT["power_left"]],
                                                        res[_OUT["power_right"]])])


def energy_profile(problem, geom, b_time, a_time, solver):
    """(b, a, stats) of the energy / weighted optimum, warm-started from (b_time, a_time)."""
    t0 = time.perf_counter()
    veh, lim, obj = problem.vehicle, problem.limits, problem.objective
    m = len(b_time)
    G, Vs = veh.weight, lim.speed_cap(veh)
    bcap = Vs * Vs
    A = lim.max_accel
    ds = np.diff(geom.s[:m])
    L = float(np.sum(ds))
    # a fixed end speed is a constant, as the start speed b_0 is (a variable with lbx = ubx
    # would put sqrt(b) at b = 0, whose derivative is infinite, into the NLP's derivatives)
    b_end = None
    if problem.goal.speed is not None and m == len(geom.s):
        b_end = float(problem.goal.speed) ** 2
    nx = m - 1 if b_end is None else m - 2
    x = ca.MX.sym("beta", nx)                            # b / bcap at the free points
    b = ca.vertcat(float(b_time[0]), bcap * x, *([] if b_end is None else [b_end]))
    a_int = (b[1:] - b[:-1]) / (2.0 * ca.DM(ds))
    a = ca.vertcat(a_int, a_int[-1])
    V = ca.sqrt(b)
    dt = 2.0 * ca.DM(ds) / (V[1:] + V[:-1])
    geo = [ca.DM(np.asarray(v[:m], float)).T for v in (geom.slope, geom.heading, geom.curvature)]
    f, _ = limit_function(problem)
    g_all, _ = f.map(m)(*geo, b.T, a.T)
    # energy per metre at both ends of every interval with that interval's acceleration
    # (``energy_per_metre``): the sampled power of a point would miss a hard acceleration off a
    # slow point, and the optimiser would pulse and glide between samples to exploit it
    left = [gv[:, :m - 1] for gv in geo]
    right = [gv[:, 1:] for gv in geo]
    pf = _power_function(problem).map(m - 1)
    pl = pf(*left, b[:-1].T, a_int.T) / (G * Vs)            # per G * speed cap
    pr = pf(*right, b[1:].T, a_int.T) / (G * Vs)
    slack_g, rates = [], []
    Ss = []
    for pp in (pl, pr):
        tot = pp[0, :] + pp[1, :]
        if obj.power_sharing:
            S = ca.MX.sym("S", 1, m - 1)
            slack_g.append(ca.vec(S - tot))
            rates.append(slack_energy_rate(obj, S, tot).T)
        else:
            S = ca.MX.sym("S", 2, m - 1)
            slack_g.append(ca.vec(S - pp))
            rates.append(slack_energy_rate(obj, S[0, :] + S[1, :], tot).T)
        Ss.append(S)
    v_floor = V_FLOOR / Vs
    e_left = rates[0] / ca.fmax(V[:-1] / Vs, v_floor)
    e_right = rates[1] / ca.fmax(V[1:] / Vs, v_floor)
    w_left = np.full(m - 1, 0.5)
    if b_time[0] < V_FLOOR ** 2:        # from rest: the first interval by its right end
        w_left[0] = 0.0
    if b_end is not None and b_end < V_FLOOR ** 2:   # to rest: the last by its left end
        w_left[-1] = 1.0
    E_s = ca.sum1((ca.DM(w_left) * e_left + ca.DM(1.0 - w_left) * e_right) * ca.DM(ds)) / L
    T = ca.sum1(dt)
    T_min = float(np.sum(2.0 * ds / np.maximum(np.sqrt(b_time[1:]) + np.sqrt(b_time[:-1]), 1e-12)))
    if obj.type == "energy":
        J = E_s + problem.solver.time_regularisation * T / T_min
    else:
        J = E_s + obj.time_weight * T / (G * L)
    S = ca.horzcat(*Ss)
    w = ca.vertcat(x, ca.vec(S))
    g = ca.vertcat(ca.vec(g_all), a / A, *slack_g)
    ng = g_all.numel()
    nsl = sum(e.numel() for e in slack_g)
    lbg = np.concatenate([np.zeros(ng), -np.ones(m), np.zeros(nsl)])
    ubg = np.concatenate([np.full(ng, np.inf), np.ones(m), np.full(nsl, np.inf)])
    lbx = np.concatenate([np.full(nx, (V_FLOOR / Vs) ** 2), np.zeros(S.numel())])
    ubx = np.concatenate([np.ones(nx), np.full(S.numel(), np.inf)])
    x0 = np.clip(np.asarray(b_time[1:1 + nx], float) / bcap, lbx[:nx], ubx[:nx])
    s0 = []
    for pp in (pl, pr):
        p0 = np.asarray(ca.Function("p0", [x], [pp])(x0))
        s0.append((np.maximum(p0.sum(0, keepdims=True) if obj.power_sharing else p0, 0.0)
                   + 1e-4).ravel(order="F"))
    w0 = np.concatenate([x0, *s0])
    nlp = {"x": w, "f": J, "g": g}
    opts = {"ipopt.print_level": 5 if problem.solver.verbose else 0, "print_time": False,
            "ipopt.tol": problem.solver.tol, "ipopt.max_iter": problem.solver.max_iter,
            "ipopt.sb": "yes"}
    t_build = time.perf_counter()
    S_ = ca.nlpsol("drive_energy", "ipopt", nlp, opts)
    build = time.perf_counter() - t_build
    sol = S_(x0=w0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    st = S_.stats()
    xb = np.asarray(sol["x"]).ravel()[:nx]
    bb = np.concatenate([[b_time[0]], bcap * xb, [] if b_end is None else [b_end]])
    aa = (bb[1:] - bb[:-1]) / (2.0 * ds)
    aa = np.append(aa, aa[-1])
    stats = dict(nlp_status=str(st.get("return_status")), nlp_iterations=int(st.get("iter_count", -1)),
                 nlp_time=time.perf_counter() - t0, nlp_build_time=build, time_optimal_duration=T_min)
    return bb, aa, stats
