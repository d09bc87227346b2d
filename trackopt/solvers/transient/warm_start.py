"""Warm start of the transient OCP: quasi-steady trajectories turned into the 8 transient states,
and the transient model's own quasi-equilibrium along them.

``quasi_steady_warm_start`` solves the quasi-steady OCP of the same problem first (from the guess
handed in: the planned seed or the default guess) and turns its trajectory into the 8 states:
u = V, omega = V kappa, and v and the sprocket speeds of the transient model's own
quasi-equilibrium at those (u, omega, accel) (``steady_states``, a vectorised damped Newton;
where it does not converge, v = 0 and rim speeds V_side / (1 - i_side) from the quasi-steady
slips; for minimum time only the latter, see ``TransientCollocation.steady_warm_start``). When
that solve fails, the guess itself is used the same way.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from ...constants import GRAVITY
from ...limits import evaluate_states
from .model import O, STATES, outputs

#: Damped Newton of ``steady_states``: iterations, residual tolerance (per g), largest step per
#: iteration of the side velocity and of the rim speeds (per speed cap).
STEADY_ITERATIONS, STEADY_TOL, STEADY_STEP = 40, 1e-8, (0.02, 0.05)
#: Residual (per g) below which a quasi-equilibrium counts as found.
CONVERGED = 1e-6


def states_from_quasi_steady(problem, t, x, y, yaw, speed, curvature, accel):
    """The 8 transient states (dict of arrays, SI; sprocket speeds in rad/s) of a quasi-steady
    trajectory: u = V, v = 0, omega = V kappa (kappa per surface metre), sprocket speeds from the
    quasi-steady slips, V_side / (1 - i_side) / r."""
    res, _, _, _ = evaluate_states(problem, x, y, yaw, speed, curvature, accel)
    V = np.maximum(np.asarray(speed, float), 0.0)
    kap = np.asarray(curvature, float) + 0.0 * V
    return dict(t=np.asarray(t, float), x=np.asarray(x, float) + 0.0 * V,
                y=np.asarray(y, float) + 0.0 * V,
                yaw=np.unwrap(np.asarray(yaw, float) + 0.0 * V), u=V, v=0.0 * V, omega=V * kap,
                omega_sL=np.asarray(res.sprocket_speed_left, float) + 0.0 * V,
                omega_sR=np.asarray(res.sprocket_speed_right, float) + 0.0 * V)


def _steady_residual_function(problem):
    """SX Functions of (8 states, unknowns q = (v, rim_left, rim_right) per speed cap, targets
    (u', omega')): the residual [3] per g, and (residual, its Jacobian in q [3x3])."""
    veh = problem.vehicle
    Vs = problem.limits.speed_cap(veh)
    fout = outputs(problem)
    X = ca.SX.sym("X", 8)
    q = ca.SX.sym("q", 3)
    a = ca.SX.sym("a", 2)
    Xf = ca.vertcat(X[0], X[1], X[2], X[3], Vs * q[0], X[5], Vs * q[1] / veh.sprocket_radius,
                    Vs * q[2] / veh.sprocket_radius)
    res = fout(Xf, ca.DM.zeros(2))
    F = ca.vertcat(res[O["u_dot"]] - a[0], res[O["v_dot"]],
                   (res[O["omega_dot"]] - a[1]) * 0.5 * veh.contact_length) / GRAVITY
    return (ca.Function("steady_residual", [X, q, a], [F]),
            ca.Function("steady_residual_jac", [X, q, a], [F, ca.jacobian(F, q)]))


def steady_states(problem, states, accel=None):
    """The transient model's own quasi-equilibrium along a trajectory: at each sample, the side
    velocity v and the two sprocket speeds for which u' = accel (default 0), v' = 0 and
    omega' = 0, at the sample's pose, u and omega (damped Newton with a backtracking line search
    from the given v and sprocket speeds, vectorised over the samples still iterating).
    ``states`` as returned by ``states_from_quasi_steady``; returns (new states dict, residual
    per g at each sample). Samples where Newton does not reach ``STEADY_TOL`` keep the smallest
    residual it reached."""
    veh = problem.vehicle
    Vs = problem.limits.speed_cap(veh)
    r = veh.sprocket_radius
    t = np.asarray(states["t"], float)
    n = t.size
    X = np.vstack([np.asarray(states[k], float) + 0.0 * t for k in STATES])
    # omega' = 0: the quasi-steady model holds each turn's yaw moment in balance (its curvature is
    # piecewise constant; d(omega)/dt of its samples is infinite at the steps of a bang-bang turn)
    A = np.vstack([np.zeros(n) if accel is None else np.asarray(accel, float) + 0.0 * t,
                   np.zeros(n)])
    Q = np.vstack([X[4], r * X[6], r * X[7]]) / Vs
    f_res, f_jac = _steady_residual_function(problem)
    maps: dict = {}
    step = np.array([STEADY_STEP[0], STEADY_STEP[1], STEADY_STEP[1]])[:, None]

    def call(f, idx, Qv):
        key = (f.name(), idx.size)
        if key not in maps:
            maps[key] = f.map(idx.size)
        return maps[key](X[:, idx], Qv, A[:, idx])

    nrm = np.linalg.norm(np.array(call(f_res, np.arange(n), Q)), axis=0)
    active = np.flatnonzero(nrm >= STEADY_TOL)
    for _ in range(STEADY_ITERATIONS):
        if active.size == 0:
            break
        Qa = Q[:, active]
        F, J = (np.array(a) for a in call(f_jac, active, Qa))
        k = active.size
        Jb = J.reshape(3, 3, k, order="F").transpose(2, 0, 1) + 1e-12 * np.eye(3)
        try:
            dq = -np.linalg.solve(Jb, F.T[:, :, None])[:, :, 0].T
        except np.linalg.LinAlgError:
            dq = -np.einsum("nij,jn->in", np.linalg.pinv(Jb), F)
        dq *= np.minimum(1.0, 1.0 / np.maximum(np.max(np.abs(dq) / step, axis=0), 1e-300))
        lam = np.ones(k)
        n0 = nrm[active]
        new_q, new_n = Qa.copy(), n0.copy()
        todo = np.ones(k, bool)
        for _ in range(8):   # backtracking, per sample
            Qt = Qa + lam * dq
            nt = np.linalg.norm(np.array(call(f_res, active, Qt)), axis=0)
            ok = todo & (nt < (1.0 - 1e-4 * lam) * n0)
            new_q[:, ok], new_n[ok] = Qt[:, ok], nt[ok]
            todo &= ~ok
            if not todo.any():
                break
            lam = np.where(todo, 0.5 * lam, lam)
        Q[:, active], nrm[active] = new_q, new_n
        # keep iterating the samples that moved and have not converged
        active = active[(~todo) & (new_n >= STEADY_TOL)]
    out = dict(states, v=Vs * Q[0], omega_sL=Vs * Q[1] / r, omega_sR=Vs * Q[2] / r)
    return out, nrm


def projected(problem, st, accel):
    """``steady_states`` kept only where Newton converged to a plausible state (|v| below half
    the speed cap, rim speeds inside the NLP's bounds); elsewhere the given states."""
    Vs = problem.limits.speed_cap(problem.vehicle)
    r = problem.vehicle.sprocket_radius
    new, nrm = steady_states(problem, st, accel)
    ok = (nrm < CONVERGED) & (np.abs(new["v"]) < 0.5 * Vs)
    for k in ("omega_sL", "omega_sR"):
        ok &= (r * new[k] > -Vs) & (r * new[k] < 2 * Vs)
    out = dict(st)
    for k in ("v", "omega_sL", "omega_sR"):
        out[k] = np.where(ok, new[k], np.asarray(st[k], float) + 0.0 * new[k])
    return out, np.where(ok, nrm, np.inf)


def quasi_steady_warm_start(problem, guess, N, d, warm_intervals=None, steady=True, ipopt=()):
    """(states dict, note, quasi-steady Result): the quasi-steady optimum of the same problem
    on ``warm_intervals`` (default N) intervals turned into the 8 states; with ``steady``
    (energy and weighted objectives only) v and the sprocket speeds of the transient model's
    quasi-equilibrium. The guess itself when that solve does not end optimal. ``ipopt``: IPOPT
    options of the quasi-steady solve (pairs), over its defaults."""
    from ...problem import ModelOptions
    from ..collocation import Collocation

    qs_problem = problem.replace(model=ModelOptions())
    t0 = time.perf_counter()
    # the quasi-steady NLP is small (no patch quadrature): expanded to SX it solves 3x faster
    # (measured on the U-turn at 100 intervals: 4.2 s instead of 13.6 s)
    qs = Collocation(intervals=warm_intervals or N, degree=d,
                     ipopt=(("expand", True), *tuple(ipopt))).solve(qs_problem, guess)
    wall = time.perf_counter() - t0
    if qs.status == "optimal":
        tr = qs.trajectory
        st = states_from_quasi_steady(problem, tr["t"], tr["x"], tr["y"], tr["yaw"], tr["speed"],
                                      tr["curvature"], tr["accel"])
        note = ""
        if steady and problem.objective.type != "time":
            st, nrm = projected(problem, st, tr["accel"])
            note = f", side velocity and sprocket speeds from the transient model's quasi-" \
                   f"equilibrium at {100 * np.mean(nrm < CONVERGED):.0f} % of the points"
        return st, f"quasi-steady optimum ({qs.stats.get('intervals')} intervals, {wall:.2f} s) " \
                   f"from {guess.note or 'the guess'}{note}", qs
    st = states_from_quasi_steady(problem, guess.t, guess.x, guess.y, guess.yaw, guess.speed,
                                  guess.curvature, guess.accel)
    return st, f"{guess.note or 'guess'} (the quasi-steady warm start ended {qs.status})", qs


__all__ = ["states_from_quasi_steady", "steady_states", "projected", "quasi_steady_warm_start"]
