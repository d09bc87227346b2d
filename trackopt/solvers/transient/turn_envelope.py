"""Fast infeasibility of a transient turn on a plane: the tightest steady turns the transient model
can hold, heading by heading, against the room the goal leaves.

On a plane the transient model's steady turns depend on the heading, the radius and the speed only
(not on the place). At a crawl (``CRAWL_SPEED``) their forces do not depend on the speed (the shear
displacement is a ratio of velocities) and the load transfer and speed-dependent resistances have
all but gone: a steady turn broken there is broken at every speed. For headings from the start
yaw to the goal yaw, turning the shorter way (every ``STEP`` rad; not for a half turn, whose
directions of travel span 180 degrees), and radii from the curvature cap
out to ``FAR`` times the start-goal distance, the quasi-equilibria of ``steady_states`` give
``R_lb(psi)``: the widest radius at which a steady turn at heading psi breaks a limit of
``CHECKED`` (traction, roll-over) by more than ``TOLERANCE`` per weight (converged to 1e-6 g;
tighter turns need a larger thrust couple and break it too; never below the curvature cap).

A path that turns the shorter way from the start yaw to the goal yaw, with steady turns, covers
at least ``D_min = int R_lb(psi) (dx/dpsi, dy/dpsi) |dpsi|`` (the plane velocity of the turn at
``R_lb`` per unit yaw rate: side slip and the projection onto the plane included); whatever
else it does (wider turns, straights) adds displacement in the directions of travel of those
headings (of the converged turns wider than ``R_lb`` and of straight driving), a wedge. When the
goal minus ``D_min`` lies outside that wedge, no such path reaches it: the problem is answered
"infeasible" naming the limit, the heading band and the room needed, before any NLP. Not
covered (said in the message): paths that turn the long way round, turn back and forth, or turn
faster than the transient model can hold steadily (a deceleration lends the thrust of the
vehicle's kinetic energy for a while).
"""

from __future__ import annotations

import math

import numpy as np

from ...limits import TRANSIENT_LIMIT_UNIT
from ...terrain import Plane
from .model import LIMIT_TEXT, STATES, model_nodes
from .steady_check import CHECKED, TOLERANCE, SteadyCheck, _steady

#: Crawl speed of the steady turns, m/s.
CRAWL_SPEED = 0.25
#: Heading step, rad (5 degrees; between two headings the smaller of their bounds is taken).
STEP = math.radians(5.0)
#: Radii: from the curvature cap to FAR times the start-goal distance, RADII of them (geometric:
#: a factor ~1.7 apart on the shipped turns). Measured on the soft-sand turn: 5 deg and 10 radii
#: prove it (51 m of northing needed) in 0.6 s CPU, 3 deg and 14 radii (60 m) in 1.0 s; the
#: feasible turns pay 0.45-0.5 s instead of 0.75-0.9 s.
FAR, RADII = 20.0, 10


def _course(p_dot):
    return np.arctan2(p_dot[1], p_dot[0])


def check_turn_envelope(problem) -> SteadyCheck | None:
    """The check of the module docstring; None when it does not apply (not a plane, no goal yaw,
    a turn of less than 2 degrees), else a ``SteadyCheck`` (``message`` None unless proven)."""
    from ...models.transient import pose_rates

    st, gl, lim, veh = problem.start, problem.goal, problem.limits, problem.vehicle
    if not isinstance(problem.terrain, Plane) or gl.yaw is None:
        return None
    turn = (gl.yaw - st.yaw + math.pi) % (2 * math.pi) - math.pi
    if abs(turn) < STEP or abs(turn) > math.pi - STEP:
        # nothing to turn, or a half turn: its wedge of directions (below) spans 180 degrees
        return None
    dist = math.hypot(gl.x - st.x, gl.y - st.y)
    r_cap = 1.0 / lim.curvature_cap(veh)
    if dist <= 0.0:
        return None
    K = int(math.ceil(abs(turn) / STEP))
    heads = st.yaw + turn * np.arange(K + 1) / K
    radii = np.geomspace(r_cap, max(FAR * dist, 2 * r_cap), RADII)
    side = math.copysign(1.0, turn)
    # every (heading, radius) pair, and straight driving at every heading (curvature 0)
    Hh, Rr = np.meshgrid(heads, np.append(radii, np.inf), indexing="ij")
    n = Hh.size
    kap = side / Rr.ravel()
    tr = dict(t=np.arange(n, dtype=float), x=np.full(n, st.x), y=np.full(n, st.y),
              yaw=Hh.ravel(), curvature=kap)
    V = np.full(n, CRAWL_SPEED)
    states, margins, out, ok = _steady(problem, tr, V, 0.0 * V)
    worst = np.full(n, np.inf)
    which = np.full(n, "", dtype=object)
    for name in CHECKED:
        if name in margins:
            better = margins[name] < worst
            worst = np.where(better, margins[name], worst)
            which = np.where(better, name, which)
    broken = (ok & (worst < -TOLERANCE)).reshape(K + 1, RADII + 1)[:, :RADII]
    X = np.vstack([np.asarray(states[k], float) for k in STATES])
    xd, yd, yawd, _, _ = pose_rates(problem.terrain, X[0], X[1], X[2], X[3], X[4], X[5])
    xd, yd, yawd = (np.asarray(a, float) + 0.0 * X[0] for a in (xd, yd, yawd))
    # R_lb per heading: the widest broken radius (index into radii), -1 where none
    j_lb = np.where(broken.any(axis=1), RADII - 1 - np.argmax(broken[:, ::-1], axis=1), -1)
    stats = dict(headings=K + 1, radii=RADII, crawl=CRAWL_SPEED, tolerance=TOLERANCE,
                 converged=int(ok.sum()), samples=n, quadrature=tuple(model_nodes(problem)))
    if (j_lb < 0).all():
        return SteadyCheck(None, {}, stats)
    # D_min: each heading step at the smaller R_lb of its two ends, at the curvature cap where
    # no turn is proven broken (the path may turn there as tight as the cap allows)
    D = np.zeros(2)
    path = [np.array([st.x, st.y])]
    t_path = [0.0]
    idx = []
    for k in range(K):
        a, b = j_lb[k], j_lb[k + 1]
        kk = k if a <= b else k + 1
        j = min(a, b)
        if j < 0:
            # no broken turn at one end: the tightest turn the cap allows (converged or not, the
            # radius is r_cap at least); its plane velocity per yaw rate ~ r_cap
            rate = np.array([math.cos(heads[kk]), math.sin(heads[kk])]) * r_cap
        else:
            i = kk * (RADII + 1) + j
            rate = np.array([xd[i], yd[i]]) / max(abs(yawd[i]), 1e-12)
            idx.append(i)
        step = rate * abs(turn) / K
        D += step
        path.append(path[-1] + step)
        t_path.append(t_path[-1] + float(np.hypot(*step)) / CRAWL_SPEED)
    need = np.array([gl.x - st.x, gl.y - st.y]) - D
    # the wedge of directions of travel of every converged turn wider than R_lb, and straights
    wider = (np.arange(RADII + 1)[None, :] > j_lb[:, None]).ravel()
    c = _course(np.vstack([xd, yd])[:, ok & wider])
    ref = st.yaw + 0.5 * turn
    rel = (c - ref + math.pi) % (2 * math.pi) - math.pi
    lo, hi = float(rel.min()), float(rel.max())
    stats.update(D_min=D.tolist(), wedge_deg=(math.degrees(ref + lo), math.degrees(ref + hi)))
    ang = math.atan2(need[1], need[0])
    rn = (ang - ref + math.pi) % (2 * math.pi) - math.pi
    inside = hi - lo < math.pi and lo - 1e-9 <= rn <= hi + 1e-9
    if hi - lo >= math.pi or inside or np.hypot(*need) < 1e-9:
        return SteadyCheck(None, {}, stats)
    # infeasible: name the band of headings with the widest broken turns and its limit
    k_star = int(np.argmax(np.where(j_lb >= 0, radii[np.maximum(j_lb, 0)], 0.0)))
    i_star = k_star * (RADII + 1) + int(j_lb[k_star])
    name = str(which[i_star])
    band = heads[(j_lb >= 0) & (radii[np.maximum(j_lb, 0)] >= 0.5 * radii[j_lb[k_star]])]
    deg = [math.degrees(float(h)) % 360.0 for h in (band.min(), band.max())]
    slope = math.degrees(problem.terrain.slope_angle)
    direction = "right" if side < 0 else "left"
    msg = (f"no steady turn reaches the goal: on this {slope:.1f}-degree slope the transient "
           f"model's steady turns at yaw {deg[0]:.0f}-{deg[1]:.0f} deg break the limit of "
           f"{LIMIT_TEXT[name]} (margin {worst[i_star]:.3g} {TRANSIENT_LIMIT_UNIT[name]}) unless wider than "
           f"{radii[j_lb[k_star]]:.3g} m (at a crawl, {CRAWL_SPEED:g} m/s, where turns need the "
           f"least); turning {direction} by {abs(math.degrees(turn)):.0f} deg from the start "
           f"(x, y) = ({st.x:.4g}, {st.y:.4g}) m with turns no tighter than those covers at least "
           f"({D[0]:.3g}, {D[1]:.3g}) m, and the goal ({gl.x:.4g}, {gl.y:.4g}) m is not reachable "
           f"from there along the directions of travel of those headings "
           f"({stats['wedge_deg'][0] % 360:.0f}-{stats['wedge_deg'][1] % 360:.0f} deg). Proven for "
           f"paths turning the shorter way with steady turns; paths turning the long way round or "
           f"back and forth were not searched (TransientCollocation(steady_check=False) solves "
           f"the transient NLP)")
    stats.update(limit=name, margin=float(worst[i_star]), radius=float(radii[j_lb[k_star]]),
                 yaw_band_deg=deg)
    # the trajectory of the Result: the minimal turn, the steady turn at R_lb where one is proven
    # broken, else straight driving; only converged quasi-equilibria (their margins are the
    # transient model's own)
    P = np.array(path)
    sel = np.array([k * (RADII + 1) + (int(j_lb[k]) if j_lb[k] >= 0 else RADII)
                    for k in range(K + 1)])
    keep = ok[sel]
    tr_states = {k: np.asarray(states[k], float)[sel][keep] for k in STATES}
    tr_states.update(t=np.array(t_path)[keep], x=P[keep, 0], y=P[keep, 1])
    return SteadyCheck(msg, tr_states, stats)


__all__ = ["check_turn_envelope", "CRAWL_SPEED", "STEP", "FAR", "RADII"]
