"""Fast infeasibility of a transient problem: the transient model's steady turns along the
quasi-steady optimum.

At every point of the quasi-steady optimum (pose, speed V, curvature kappa, acceleration a), the
transient model's quasi-equilibrium (``steady_states``: the side velocity and the two sprocket
speeds for which u' = a, v' = 0, omega' = 0 at u = V, omega = V kappa) is found twice: at the
point's own speed and acceleration, and at a crawl (``CRAWL`` V, no acceleration), where the
load transfer of the turn and the speed-dependent resistances have all but gone, and at a crawl on
a turn ``WIDER`` times the radius. A point is *unholdable* when all three quasi-equilibria converge
(residual below 1e-6 g) and break the same limit (traction or roll-over of ``limit_terms``) by more
than ``TOLERANCE`` per weight (the crawl and the wider turn are solved only at the points whose own
steady turn breaks a limit). The slip limit is not checked: the quasi-steady optimum of the
20-degree U-turn turns at the curvature cap, where the transient model's steady turns break the
slip limit while the transient NLP finds an optimum (it turns there without being steady).

What that proves: the turn of that radius, at that place and heading, cannot be driven as a
steady turn by the transient model within its limits, neither at the quasi-steady optimum's
speed nor at a crawl (for the quasi-equilibrium Newton finds from the quasi-steady sprocket
speeds). It does not prove that no other path (wider turns, loops) could be driven; a problem is
reported "infeasible" by this check with exactly that statement, and
``TransientCollocation(steady_check=False)`` solves the transient NLP instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...models.terramechanics import max_tractive_effort
from .model import STATES, limit_terms, model_nodes, outputs
from .warm_start import CONVERGED, states_from_quasi_steady, steady_states

#: Speed of the second steady turn at each point, as a fraction of the point's speed.
CRAWL = 0.25
#: Radius factor of the third steady turn (at a crawl): a turn that much wider cannot be held either.
WIDER = 2.0
#: Violation (per weight) beyond which a limit counts as broken (the re-check tolerance).
TOLERANCE = 1e-3
#: Limits a steady turn is checked against (curvature and power are the path's and the speed's).
CHECKED = ("traction_left", "traction_right", "rollover_left", "rollover_right")


@dataclass(frozen=True)
class SteadyCheck:
    """Outcome of ``check_steady_turns``: ``message`` is None unless a point is unholdable."""

    message: str | None
    states: dict = field(repr=False)
    stats: dict = field(default_factory=dict)


def _steady(problem, tr, speed, accel, wider=1.0):
    """Quasi-equilibria at the samples of ``tr`` with the given speed and acceleration (on turns
    ``wider`` times the radius): (states, margins per limit, outputs, converged mask)."""
    st = states_from_quasi_steady(problem, tr["t"], tr["x"], tr["y"], tr["yaw"], speed,
                                  np.asarray(tr["curvature"], float) / wider, accel)
    st, nrm = steady_states(problem, st, accel)
    X = np.vstack([np.asarray(st[k], float) for k in STATES])
    n = X.shape[1]
    fout = outputs(problem)
    res = fout.map(n)(X, np.zeros((2, n)))
    out = {name: np.asarray(a, float).ravel() for name, a in zip(fout.name_out(), res)}
    r = problem.vehicle.sprocket_radius
    margins: dict = {}
    for name, expr in limit_terms(problem, out, X[3], X[4], X[5], r * X[6], r * X[7]):
        v = np.asarray(expr, float) + 0.0 * X[3]
        margins[name] = np.minimum(margins[name], v) if name in margins else v
    return st, margins, out, nrm < CONVERGED


def _subset(problem, tr, mask, speed, accel, wider, like_margins, like_out):
    """``_steady`` at the samples in ``mask`` only, scattered into full-length arrays (margins
    +inf, outputs NaN and not converged elsewhere)."""
    n = mask.size
    margins = {k: np.full(n, np.inf) for k in like_margins}
    out = {k: np.full(n, np.nan) for k in like_out}
    ok = np.zeros(n, bool)
    idx = np.flatnonzero(mask)
    if idx.size:
        sub = {k: np.asarray(tr[k], float)[idx] for k in ("t", "x", "y", "yaw", "curvature")}
        _, m, o, c = _steady(problem, sub, speed[idx], accel[idx], wider)
        for k in margins:
            margins[k][idx] = m[k]
        for k in out:
            out[k][idx] = o[k]
        ok[idx] = c
    return margins, out, ok


def _ratio(problem, out, side, i):
    veh = problem.vehicle
    fmax = float(max_tractive_effort(problem.soil, max(float(out[f"W_{side}"][i]), 0.0),
                                     veh.contact_length, veh.track_width))
    return abs(float(out[f"thrust_{side}"][i])) / fmax if fmax > 0 else math.inf


def check_steady_turns(problem, qs) -> SteadyCheck:
    """The steady-turn check of the module docstring along the quasi-steady optimum ``qs`` (a
    ``Result`` with status "optimal")."""
    tr = qs.trajectory
    V = np.asarray(tr["speed"], float)
    a = np.asarray(tr["accel"], float)
    st, m_own, out, ok_own = _steady(problem, tr, V, a)
    # the crawl and the wider turn only where the own-speed turn breaks a limit (elsewhere the
    # point is holdable whatever they say): on a feasible problem that is no point at all
    cand = ok_own & np.any([m_own[n] < -TOLERANCE for n in CHECKED if n in m_own], axis=0)
    m_crawl, out_c, ok_crawl = _subset(problem, tr, cand, CRAWL * V, 0.0 * a, 1.0, m_own, out)
    m_wide, out_w, ok_wide = _subset(problem, tr, cand, CRAWL * V, 0.0 * a, WIDER, m_own, out)
    ok = ok_own & ok_crawl & ok_wide
    broken = {n: ok & (m_own[n] < -TOLERANCE) & (m_crawl[n] < -TOLERANCE)
              & (m_wide[n] < -TOLERANCE) for n in CHECKED if n in m_own}
    bad = np.zeros(V.shape, bool)
    for b in broken.values():
        bad |= b
    converged = ok_own & (~cand | (ok_crawl & ok_wide))
    stats = dict(points=int(V.size), converged=int(converged.sum()), unholdable=int(bad.sum()),
                 crawl=CRAWL, tolerance=TOLERANCE, quadrature=tuple(model_nodes(problem)))
    if not bad.any():
        return SteadyCheck(None, st, stats)
    i = int(np.argmax(bad))
    name = min((n for n in broken if broken[n][i]), key=lambda n: min(m_own[n][i], m_crawl[n][i]))
    from ...limits import TRANSIENT_LIMIT_UNIT
    from .model import LIMIT_TEXT

    kap = float(tr["curvature"][i])
    radius = f"radius {1.0 / abs(kap):.3g} m" if abs(kap) > 1e-9 else "straight line"
    t_bad = np.asarray(tr["t"], float)[bad]
    where = (f"t = {tr['t'][i]:.3g} s of the quasi-steady optimum, (x, y) = ({tr['x'][i]:.4g}, "
             f"{tr['y'][i]:.4g}) m, heading {math.degrees(tr['heading'][i]):.1f} deg on a "
             f"{math.degrees(tr['slope'][i]):.1f}-degree slope")
    if name.startswith("traction"):
        side = name.split("_")[1]
        need = (f"|thrust_{side}| = {_ratio(problem, out, side, i):.3f} Fmax at {V[i]:.3g} m/s, "
                f"{_ratio(problem, out_c, side, i):.3f} Fmax at {CRAWL * V[i]:.2g} m/s and "
                f"{_ratio(problem, out_w, side, i):.3f} Fmax on a {WIDER:g}x wider turn at "
                f"{CRAWL * V[i]:.2g} m/s (limit {problem.limits.traction_margin:g} Fmax)")
    else:
        need = (f"margin {m_own[name][i]:.3g} at {V[i]:.3g} m/s, {m_crawl[name][i]:.3g} at "
                f"{CRAWL * V[i]:.2g} m/s and {m_wide[name][i]:.3g} on a {WIDER:g}x wider turn "
                f"({TRANSIENT_LIMIT_UNIT[name]})")
    msg = (f"the transient model cannot hold the turns of the quasi-steady optimum: at {where}, "
           f"its steady {radius} breaks the limit of {LIMIT_TEXT[name]}: {need}; "
           f"{int(bad.sum())} of {V.size} points (t = {t_bad.min():.3g}-{t_bad.max():.3g} s) "
           f"cannot be held as steady turns at their speed, nor at {100 * CRAWL:.0f} % of it, nor "
           f"{WIDER:g}x wider. "
           f"Proven for steady turns along that path; a path with turns wider still was not searched "
           f"(TransientCollocation(steady_check=False) solves the transient NLP)")
    stats.update(limit=name, t=float(tr["t"][i]), margin=float(m_own[name][i]),
                 margin_crawl=float(m_crawl[name][i]), margin_wider=float(m_wide[name][i]))
    return SteadyCheck(msg, st, stats)


__all__ = ["check_steady_turns", "SteadyCheck", "CRAWL", "WIDER", "TOLERANCE"]
