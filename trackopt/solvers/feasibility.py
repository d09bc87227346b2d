"""Traversability limits as margins, checks of single states and of hopeless problems, and the
critical heading psi_c of a climb (Rowe & Ross's impermissible-heading boundary).

One definition of the limits serves the NLP (``limit_terms``: smooth ``>= 0`` expressions, CasADi
or numpy) and every report (``limit_margins``: one margin per named limit, the smaller of a pair).
Margins are per vehicle weight G (traction, roll-over), per G cos(alpha)-scaled lateral demand (side
slide), per speed cap (power per G * speed cap): numbers near one for IPOPT, and "-1e-3" means the
same small thing for each.
"""

from __future__ import annotations

import math

import numpy as np

from .. import _sym as s
from ..models.steady_state import lateral_capacity, steady_state

#: Limits enforced on a trajectory, with the sentence that names each in messages.
LIMIT_TEXT = {
    "traction_left": "traction of the left track (|F_left| <= margin * Fmax_left)",
    "traction_right": "traction of the right track (|F_right| <= margin * Fmax_right)",
    "side_slide": "side slide (|lateral demand| <= lateral capacity of the soil)",
    "rollover_left": "roll-over (load on the left track >= 0)",
    "rollover_right": "roll-over (load on the right track >= 0)",
    "power": "drive power (P_left + P_right <= max_power)",
    "corridor": "the corridor (limits.corridor)",
    "obstacle": "an obstacle (limits.obstacles)",
}

#: Length per unit of the corridor margin, m (the NLP's position scale).
_GEOMETRY_SCALE = 100.0


def geometry_margins(problem, x, y) -> dict[str, np.ndarray]:
    """Margins of the corridor ((distance inside) / 100 m) and of the obstacles (distance from the
    centre / radius - 1), numpy; only the ones the problem has."""
    lim = problem.limits
    x, y = np.asarray(x, float), np.asarray(y, float)
    out = {}
    c = lim.corridor
    if c is not None:
        out["corridor"] = np.minimum.reduce([x - c.x_min, c.x_max - x, y - c.y_min, c.y_max - y]) \
            / _GEOMETRY_SCALE
    if lim.obstacles:
        out["obstacle"] = np.minimum.reduce([np.hypot(x - o.x, y - o.y) / o.radius - 1.0
                                             for o in lim.obstacles] + [np.full(x.shape, np.inf)])
    return out


def limit_terms(problem, out: dict, slope, speed) -> list[tuple[str, object]]:
    """The limits as a list of (name, expression >= 0), each smooth (no |.|): a traction limit is
    the pair margin*Fmax -/+ F. ``out`` is the model's output dict (numpy or CasADi)."""
    veh, lim = problem.vehicle, problem.limits
    G = veh.weight
    m = lim.traction_margin
    terms = []
    for side in ("left", "right"):
        F, Fmax = out[f"F_{side}"], out[f"Fmax_{side}"]
        terms += [(f"traction_{side}", (m * Fmax - F) / G), (f"traction_{side}", (m * Fmax + F) / G)]
    cap = lateral_capacity(veh, problem.soil, slope) * s.cos(slope) - lim.side_slide_margin
    q = out["lateral_demand"]
    terms += [("side_slide", cap - q), ("side_slide", cap + q)]
    for side in ("left", "right"):
        terms.append((f"rollover_{side}", out[f"W_{side}"] / G - lim.rollover_margin))
    pmax = lim.power_cap(veh)
    if pmax is not None:
        vs = lim.speed_cap(veh)
        terms.append(("power", (pmax - out["power_left"] - out["power_right"]) / (G * vs)))
    return terms


def limit_margins(problem, out: dict, slope, speed) -> dict[str, np.ndarray]:
    """One numpy margin per named limit (the smaller of each pair); < 0 means violated."""
    margins: dict[str, np.ndarray] = {}
    for name, expr in limit_terms(problem, out, slope, speed):
        v = np.asarray(expr, dtype=float)
        margins[name] = np.minimum(margins[name], v) if name in margins else v
    return margins


def evaluate_states(problem, x, y, yaw, speed, curvature, accel):
    """Model outputs (SteadyStateResult), slope, heading and limit margins at planar states."""
    ter = problem.terrain
    x, y, yaw = (np.asarray(a, dtype=float) for a in (x, y, yaw))
    slope = np.asarray(ter.slope(x, y), dtype=float) + 0.0 * x
    heading = np.asarray(ter.heading(x, y, yaw), dtype=float) + 0.0 * x
    res = steady_state(problem.vehicle, problem.soil, slope=slope, heading=heading,
                       speed=np.maximum(np.asarray(speed, dtype=float), 0.0), curvature=curvature,
                       accel=accel)
    out = {n: getattr(res, n) for n in ("F_left", "F_right", "Fmax_left", "Fmax_right", "W_left",
                                        "W_right", "lateral_demand", "power_left", "power_right")}
    margins = limit_margins(problem, out, slope, speed)
    margins.update(geometry_margins(problem, x, y))
    return res, slope, heading, margins


def worst(margins: dict) -> tuple[str, float, int]:
    """(name, value, flat index) of the smallest margin over all limits and points."""
    best = (None, math.inf, -1)
    for name, v in margins.items():
        v = np.atleast_1d(v)
        i = int(np.argmin(v))
        if v[i] < best[1]:
            best = (name, float(v[i]), i)
    return best


def check_state(problem, which: str, x, y, yaw, speed) -> str | None:
    """Can the vehicle hold this pose at this speed (straight, no acceleration)? Returns None when
    every limit holds, else a sentence naming the broken limit, its margin and the pose."""
    _, slope, heading, margins = evaluate_states(problem, [x], [y], [yaw], [speed], 0.0, 0.0)
    name, val, _ = worst(margins)
    if val >= -1e-9:
        return None
    held = holdable_headings(problem, x, y, speed)
    hint = ""
    if held is not None:
        hint = f"; headings that can be held there: {held}"
    return (f"the {which} state breaks the limit of {LIMIT_TEXT[name]} by {-val:.3g} "
            f"(per weight) at ({x:g}, {y:g}) m, heading on the slope "
            f"{math.degrees(float(heading[0])):.1f} deg, slope {math.degrees(float(slope[0])):.1f} deg, "
            f"speed {speed:g} m/s{hint}")


def _heading_margin(problem, slope, psi, speed):
    """Worst limit margin of straight, steady driving at headings psi (array) on a slope."""
    res = steady_state(problem.vehicle, problem.soil, slope=slope, heading=psi, speed=speed,
                       curvature=0.0, accel=0.0)
    out = {n: getattr(res, n) for n in ("F_left", "F_right", "Fmax_left", "Fmax_right", "W_left",
                                        "W_right", "lateral_demand", "power_left", "power_right")}
    m = limit_margins(problem, out, slope, speed)
    return np.min(np.stack([np.broadcast_to(v, np.shape(psi)) for v in m.values()]), axis=0), m


def holdable_headings(problem, x, y, speed, n=721) -> str | None:
    """The headings on the slope (deg, from the uphill fall line) that can be held straight at
    ``speed`` at (x, y), as text ranges; None on flat ground."""
    slope = float(problem.terrain.slope(x, y))
    if slope < 1e-6:
        return None
    psi = np.linspace(-math.pi, math.pi, n)
    ok = _heading_margin(problem, slope, psi, speed)[0] >= 0
    if not ok.any():
        return "none"
    runs, start = [], None
    for i, flag in enumerate(ok):
        if flag and start is None:
            start = i
        if (not flag or i == n - 1) and start is not None:
            end = i if flag else i - 1
            runs.append(f"[{math.degrees(psi[start]):.0f}, {math.degrees(psi[end]):.0f}]")
            start = None
    return ", ".join(runs)


def critical_heading(problem_or_vehicle, soil=None, *, slope, speed=0.0, traction_margin=1.0,
                     n=361) -> float | None:
    """Critical heading psi_c of a climb, rad in [0, pi/2]: the smallest |psi| at which the
    vehicle can drive straight and steadily at ``speed`` on a slope ``slope`` (rad) within every
    limit (Rowe & Ross's impermissible-heading boundary). 0 when it can climb the fall line; None
    when no climbing heading (|psi| < pi/2) can be held.

    Computed from the quasi-steady model itself, load transfer included: a 1-D root (Brent) in psi
    of the worst margin, bracketed on a grid. Without load transfer (h = 0) and sinkage it equals
    ``acos((2 m Fmax/G - f_r cos(alpha)) / sin(alpha))`` with Fmax at W = G cos(alpha)/2.
    Accepts a Problem (its limits), or a vehicle and soil with ``traction_margin``.
    """
    from scipy.optimize import brentq

    if soil is None:
        problem = problem_or_vehicle
    else:
        from ..problem import Goal, Limits, Pose, Problem
        from ..terrain import Plane

        problem = Problem(problem_or_vehicle, soil, Plane(float(slope)), Pose(0, 0, 0, 0),
                          Goal(0, 1), limits=Limits(traction_margin=traction_margin,
                                                    max_speed=max(speed, 1e-3) * 10))

    def g(psi):
        return float(_heading_margin(problem, slope, np.array([psi]), speed)[0][0])

    grid = np.linspace(0.0, math.pi / 2, n)
    vals = _heading_margin(problem, slope, grid, speed)[0]
    if vals[0] >= 0:
        return 0.0
    ok = np.nonzero(vals >= 0)[0]
    if ok.size == 0 or grid[ok[0]] >= math.pi / 2 - 1e-12:
        return None
    i = ok[0]
    return float(brentq(g, grid[i - 1], grid[i], xtol=1e-12))


def closed_form_critical_heading(vehicle, soil, slope, traction_margin=1.0) -> float | None:
    """Rowe & Ross's boundary without load transfer and sinkage (h = 0), rad:
    cos(psi_c) = (2 m Fmax/G - f_r cos(alpha)) / sin(alpha), Fmax at W = G cos(alpha)/2."""
    from ..models.terramechanics import max_tractive_effort, rolling_coefficient

    G = vehicle.weight
    fmax = max_tractive_effort(soil, 0.5 * G * math.cos(slope), vehicle.contact_length,
                               vehicle.track_width)
    c = (2 * traction_margin * fmax / G - rolling_coefficient(soil, 0.0) * math.cos(slope)) / math.sin(slope)
    if c >= 1:
        return 0.0
    if c <= 0:
        return None
    return math.acos(c)


def hopeless(problem) -> str | None:
    """A sentence when the problem cannot have a solution (checked before solving), else None.

    Checks: the start and goal states (the goal at any admissible heading when its yaw is free);
    on a plane, whether any heading that climbs can be held when the goal is uphill.
    """
    st, gl = problem.start, problem.goal
    msg = check_state(problem, "start", st.x, st.y, st.yaw, st.speed)
    if msg:
        return msg
    vg = gl.speed if gl.speed is not None else min(st.speed, problem.limits.speed_cap(problem.vehicle))
    if gl.yaw is not None:
        msg = check_state(problem, "goal", gl.x, gl.y, gl.yaw, vg)
        if msg:
            return msg
    else:
        slope = float(problem.terrain.slope(gl.x, gl.y))
        psi = np.linspace(-math.pi, math.pi, 721)
        if slope > 1e-6 and not (_heading_margin(problem, slope, psi, vg)[0] >= 0).any():
            worst_name = min(_heading_margin(problem, slope, psi, vg)[1].items(),
                             key=lambda kv: np.max(kv[1]))[0]
            return (f"the goal ({gl.x:g}, {gl.y:g}) m cannot be reached at any heading: the limit of "
                    f"{LIMIT_TEXT[worst_name]} fails on its {math.degrees(slope):.1f}-degree slope")
    from ..terrain import Plane

    ter = problem.terrain
    if isinstance(ter, Plane) and ter.slope_angle > 1e-6:
        rise = (gl.x - st.x) * math.cos(ter.uphill_direction) + (gl.y - st.y) * math.sin(ter.uphill_direction)
        if rise > 1e-6:
            speeds = [0.0, st.speed] + ([gl.speed] if gl.speed is not None else [])
            psi = np.linspace(-math.pi / 2 + 1e-3, math.pi / 2 - 1e-3, 721)
            can = any((_heading_margin(problem, ter.slope_angle, psi, v)[0] >= 0).any() for v in speeds)
            if not can:
                m = _heading_margin(problem, ter.slope_angle, psi, 0.0)[1]
                name = min(m.items(), key=lambda kv: np.max(kv[1]))[0]
                return (f"no climbing heading can be held on this {math.degrees(ter.slope_angle):.1f}-"
                        f"degree slope with this soil: the limit of {LIMIT_TEXT[name]} fails at every "
                        f"heading within 90 deg of the fall line (best margin "
                        f"{float(np.max(m[name])):.3g}), and the goal is {rise:.1f} m (planar) uphill")
    return None
