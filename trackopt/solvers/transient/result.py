"""Result assembly of the transient OCP: the trajectory over the start node and every collocation
point, energy by the Radau quadrature, the re-check on a 5x finer grid (the state polynomials
between the points) and the status with the named binding or violated limit."""

from __future__ import annotations

import math

import numpy as np

from ...models.terramechanics import max_tractive_effort
from ...models.transient import OUTPUT_NAMES
from ..collocation import collocation_times, cumulative_energy, lagrange_matrix, radau_tables
from ..feasibility import geometry_margins, worst
from .model import LIMIT_TEXT, STATES, outputs

#: Limits re-checked on the 5x finer grid (the soil's and the geometry's; the curvature bound is a
#: bound on the path enforced at the collocation points, where the polynomial of omega / speed
#: may overshoot it in between by a fraction of a per cent).
FINE_CHECKED = ("traction_left", "traction_right", "slip_left", "slip_right", "rollover_left",
                "rollover_right", "power", "corridor", "obstacle")
#: Re-check tolerance on the 5x finer grid (margins per weight), as the quasi-steady Result.
FINE_TOLERANCE = 1e-3
#: Margin below which a limit counts as binding in the message.
BINDING = 1e-4


def _margins(problem, point, names, Z, W):
    gv = np.array(point.map(Z.shape[1])(Z, W)[1])
    out = {}
    for i, n in enumerate(names):
        out[n] = np.minimum(out[n], gv[i]) if n in out else gv[i].copy()
    return out


def evaluate_transient(problem, sc, point, names, t, Z, W) -> dict:
    """Trajectory arrays at scaled states Z [8, n] and scaled controls W [2, n]: the 8 states
    (SI), every output of the transient model, Fmax per track, speed, side slip, curvature,
    and ``limit_<name>`` margins (< 0: violated)."""
    fout = outputs(problem)
    X = np.vstack([sc.L * Z[0], sc.L * Z[1], Z[2], sc.Vs * Z[3], sc.Vs * Z[4], sc.Ws * Z[5],
                   sc.Vs * Z[6] / sc.r, sc.Vs * Z[7] / sc.r])
    res = fout.map(X.shape[1])(X, np.zeros((2, X.shape[1])))
    tr = dict(t=np.asarray(t, float))
    for i, n in enumerate(STATES):
        tr[n] = X[i]
    for n, a in zip(OUTPUT_NAMES, res):
        tr[n] = np.asarray(a, float).ravel()
    veh = problem.vehicle
    for side in ("left", "right"):
        tr[f"Fmax_{side}"] = np.asarray(max_tractive_effort(
            problem.soil, np.maximum(tr[f"W_{side}"], 0.0), veh.contact_length, veh.track_width),
            float)
        tr[f"F_{side}"] = tr[f"thrust_{side}"]
    tr["rim_accel_left"], tr["rim_accel_right"] = sc.ac * W[0], sc.ac * W[1]
    tr["speed"] = np.hypot(tr["u"], tr["v"])
    tr["side_slip"] = np.arctan2(tr["v"], np.maximum(tr["u"], 1e-9))
    tr["curvature"] = tr["omega"] * tr["speed"] / (tr["speed"] ** 2 + 1e-6)
    tr["accel"] = tr["a_x"]
    for n, v in _margins(problem, point, names, Z, W).items():
        tr[f"limit_{n}"] = v
    for n, v in geometry_margins(problem, tr["x"], tr["y"]).items():
        tr[f"limit_{n}"] = v
    return tr


def _where(tr, i) -> str:
    return (f"t = {tr['t'][i]:.3g} s, (x, y) = ({tr['x'][i]:.4g}, {tr['y'][i]:.4g}) m, heading "
            f"{math.degrees(tr['heading'][i]):.1f} deg on a {math.degrees(tr['slope'][i]):.1f}-degree "
            f"slope, speed {tr['speed'][i]:.3g} m/s")


def build_transient_result(problem, raw, stats, sc, point, names):
    """A ``trackopt.Result`` of the transient OCP: the trajectory over the start node and every
    collocation point (``evaluate_transient``), energy by the Radau quadrature, status and the
    named binding/violated limit, re-checked on a 5x finer grid."""
    from ...result import Result, energy_rate

    N, d, T = raw["N"], raw["degree"], raw["T"]
    tau, _, _, Bq, A = radau_tables(d)
    h = T / N
    nodes, colloc, U = raw["nodes"], raw["colloc"], raw["controls"]
    t = collocation_times(N, d, T, tau)
    Z = np.hstack([nodes[:, :1], colloc])
    Wc = np.hstack([U[:, :1], np.repeat(U, d, axis=1)])
    tr = evaluate_transient(problem, sc, point, names, t, Z, Wc)
    rate = energy_rate(problem, tr["power_left"], tr["power_right"])
    tr["cumulative_energy"], e = cumulative_energy(rate, N, d, h, A, Bq)
    # the node values (sprocket speeds are piecewise linear there: what trackopt.simulate takes)
    tr_nodes = dict(t=np.arange(N + 1) * h)
    for i, n in enumerate(("x", "y", "yaw", "u", "v", "omega")):
        tr_nodes[n] = nodes[i] * (sc.L if i < 2 else 1.0) * (sc.Vs if i in (3, 4) else 1.0) \
            * (sc.Ws if i == 5 else 1.0)
    tr_nodes["omega_sL"] = sc.Vs * nodes[6] / sc.r
    tr_nodes["omega_sR"] = sc.Vs * nodes[7] / sc.r

    # re-check on the 5x finer grid
    m = 5 * d + 1
    te = np.linspace(0.0, 1.0, m)
    Lm = lagrange_matrix(tau, te)
    fz = np.hstack([np.hstack([nodes[:, k:k + 1], colloc[:, k * d:(k + 1) * d]]) @ Lm.T
                    for k in range(N)])
    fw = np.repeat(U, m, axis=1)
    ft = ((np.arange(N)[:, None] + te[None, :]) * h).ravel()
    ftr = evaluate_transient(problem, sc, point, names, ft, fz, fw)
    frate = energy_rate(problem, ftr["power_left"], ftr["power_right"]).reshape(N, m)
    fine_energy = float(np.sum(np.trapezoid(frate, dx=h / (m - 1), axis=1)))
    fine = dict(t=ft, x=ftr["x"], y=ftr["y"], heading=ftr["heading"], slope=ftr["slope"],
                energy=fine_energy, **{k: v for k, v in ftr.items() if k.startswith("limit_")})
    stats = dict(stats, energy_fine_grid=fine_energy, nodes=tr_nodes)

    margins = {k[6:]: v for k, v in tr.items() if k.startswith("limit_")}
    fmargins = {k[6:]: v for k, v in ftr.items() if k.startswith("limit_") and k[6:] in FINE_CHECKED}
    name, val, idx = worst(margins)
    fname, fval, fidx = worst(fmargins)
    st = stats["return_status"]
    if st in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
        if fval < -FINE_TOLERANCE:
            status = "failed"
            msg = (f"the solution breaks the limit of {LIMIT_TEXT[fname]} by {-fval:.3g} (per weight) "
                   f"between the collocation points (re-check on a 5x finer grid) at "
                   f"{_where(ftr, fidx)}; use more intervals")
        else:
            status = "optimal"
            bound = [(n, float(np.mean(v <= BINDING))) for n, v in margins.items()
                     if np.any(v <= BINDING)]
            if bound:
                bound.sort(key=lambda kv: -kv[1])
                n0, frac = bound[0]
                first = int(np.argmax(margins[n0] <= BINDING))
                others = "".join(f"; also {LIMIT_TEXT[n]} ({100 * f:.0f} %)" for n, f in bound[1:3])
                msg = (f"binding limit: {LIMIT_TEXT[n0]} on {100 * frac:.0f} % of the points, first "
                       f"at {_where(tr, first)}{others}")
            else:
                msg = (f"no limit binds; the closest is {LIMIT_TEXT[name]} with margin {val:.3g} at "
                       f"{_where(tr, idx)}")
    elif st == "Infeasible_Problem_Detected":
        status = "infeasible"
        if val < 0:
            msg = (f"no feasible trajectory found with the transient model; at the last iterate the "
                   f"limit of {LIMIT_TEXT[name]} is broken by {-val:.3g} (per weight) at "
                   f"{_where(tr, idx)}")
        else:
            msg = ("no feasible trajectory found with the transient model: the start, goal and "
                   "dynamics cannot be joined within the limits (heading step, speed or sprocket "
                   "acceleration bounds)")
    else:
        status = "failed"
        msg = (f"IPOPT stopped with {st} after {stats.get('iterations')} iterations; worst limit at "
               f"the last iterate: {LIMIT_TEXT[name]}, margin {val:.3g} at {_where(tr, idx)}")
    return Result(status=status, message=msg, energy=float(e), duration=float(T), trajectory=tr,
                  stats=stats, fine=fine, problem=problem)


__all__ = ["evaluate_transient", "build_transient_result", "FINE_CHECKED", "FINE_TOLERANCE"]
