"""The transient OCP's trajectory arrays (``evaluate_transient``) and its Result, assembled by the
shared post-processor (``trackopt.solvers.postprocess``: energy by the Radau quadrature, the
re-check on a 5x finer grid, the status with the named binding or violated limit)."""

from __future__ import annotations


import numpy as np

from ...models.terramechanics import max_tractive_effort
from ...models.transient import OUTPUT_NAMES
from ...limits import TRANSIENT_LIMIT_UNIT, geometry_margins
from ..postprocess import Wording, collocation_result
from .model import LIMIT_TEXT, STATES, outputs

#: Limits re-checked on the 5x finer grid (the soil's and the geometry's; the curvature bound is a
#: bound on the path enforced at the collocation points, where the polynomial of omega / speed
#: may overshoot it in between by a fraction of a per cent).
FINE_CHECKED = ("traction_left", "traction_right", "slip_left", "slip_right", "rollover_left",
                "rollover_right", "power", "corridor", "obstacle")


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


#: How the transient result's messages differ from the quasi-steady one's.
WORDING = Wording(LIMIT_TEXT, model=" with the transient model",
                  bounds="heading step, speed or sprocket acceleration bounds",
                  refine_hint="use more intervals", with_speed=True, fine_checked=FINE_CHECKED,
                  limit_unit=TRANSIENT_LIMIT_UNIT)


def build_transient_result(problem, raw, stats, sc, point, names):
    """A ``trackopt.Result`` of the transient OCP (``postprocess.collocation_result``): the
    trajectory over the start node and every collocation point (``evaluate_transient``); the
    node values (sprocket speeds are piecewise linear there: what ``trackopt.simulate`` takes) in
    ``stats["nodes"]``."""
    nodes = raw["nodes"]
    tr_nodes = dict(t=np.arange(raw["N"] + 1) * (raw["T"] / raw["N"]))
    for i, n in enumerate(("x", "y", "yaw", "u", "v", "omega")):
        tr_nodes[n] = nodes[i] * (sc.L if i < 2 else 1.0) * (sc.Vs if i in (3, 4) else 1.0) \
            * (sc.Ws if i == 5 else 1.0)
    tr_nodes["omega_sL"] = sc.Vs * nodes[6] / sc.r
    tr_nodes["omega_sR"] = sc.Vs * nodes[7] / sc.r
    return collocation_result(problem, raw, dict(stats, nodes=tr_nodes),
                              lambda t, Z, W: evaluate_transient(problem, sc, point, names, t, Z, W),
                              WORDING)


__all__ = ["evaluate_transient", "build_transient_result", "FINE_CHECKED", "WORDING"]
