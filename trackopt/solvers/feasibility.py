"""Checks of single states and of hopeless problems, made before any NLP is built.

The limits themselves, the critical heading and the margins live in ``trackopt.limits``; the
names re-exported here (``critical_heading``, ``closed_form_critical_heading``,
``evaluate_states``, ``LIMIT_TEXT``, ``worst``) are that module's.
"""

from __future__ import annotations

import math

import numpy as np

from ..limits import (LIMIT_TEXT, LIMIT_UNIT, closed_form_critical_heading, critical_heading,
                      evaluate_states, straight_margin, worst)

__all__ = ["LIMIT_TEXT", "check_state", "closed_form_critical_heading", "critical_heading",
           "evaluate_states", "holdable_headings", "hopeless", "worst"]


def check_state(problem, which: str, x, y, yaw, speed) -> str | None:
    """Can the vehicle hold this pose at this speed (straight, no acceleration)? Returns None when
    every limit holds, else a sentence naming the broken limit, its margin and the pose."""
    _, slope, heading, margins = evaluate_states(problem, [x], [y], [yaw], [speed], 0.0, 0.0)
    name, val, _ = worst(margins)
    if name is None or val >= -1e-9:      # None: no limit evaluates there (nothing proven)
        return None
    held = holdable_headings(problem, x, y, speed)
    hint = ""
    if held is not None:
        hint = f"; headings that can be held there: {held}"
    return (f"the {which} state breaks the limit of {LIMIT_TEXT[name]} by {-val:.3g} "
            f"({LIMIT_UNIT[name]}) at ({x:g}, {y:g}) m, heading on the slope "
            f"{math.degrees(float(heading[0])):.1f} deg, slope {math.degrees(float(slope[0])):.1f} deg, "
            f"speed {speed:g} m/s{hint}")


def holdable_headings(problem, x, y, speed, n=721) -> str | None:
    """The headings on the slope (deg, from the uphill fall line) that can be held straight at
    ``speed`` at (x, y), as text ranges; None on flat ground."""
    slope = float(problem.terrain.slope(x, y))
    if slope < 1e-6:
        return None
    psi = np.linspace(-math.pi, math.pi, n)
    ok = straight_margin(problem, slope, psi, speed)[0] >= 0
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
        if slope > 1e-6 and not (straight_margin(problem, slope, psi, vg)[0] >= 0).any():
            worst_name = min(straight_margin(problem, slope, psi, vg)[1].items(),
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
            can = any((straight_margin(problem, ter.slope_angle, psi, v)[0] >= 0).any() for v in speeds)
            if not can:
                return (f"no climbing heading can be held on this {math.degrees(ter.slope_angle):.1f}-"
                        f"degree slope with this soil: {_failing_limits(problem, ter.slope_angle, psi)}"
                        f", and the goal is {rise:.1f} m (planar) uphill")
    return None


def _failing_limits(problem, slope, psi) -> str:
    """Which limit fails where, for straight driving at standstill at headings ``psi`` (rad from
    the uphill fall line, ascending) on ``slope``, where every heading fails: the worst limit at
    each heading, grouped into the heading ranges where it is the worst, and the margin of the
    best heading (negative: how far even that heading misses)."""
    worst, m = straight_margin(problem, slope, psi, 0.0)
    names = list(m)
    stack = np.stack([np.broadcast_to(m[n], np.shape(psi)) for n in names])
    which = np.argmin(stack, axis=0)
    absdeg = np.degrees(np.abs(psi))
    parts = []
    for k in dict.fromkeys(which.tolist()):      # in order of first appearance along psi
        sel = which == k
        parts.append(f"{LIMIT_TEXT[names[k]]} at |heading| {absdeg[sel].min():.0f}-"
                     f"{absdeg[sel].max():.0f} deg")
    return (f"at every heading within 90 deg of the fall line a limit fails ({'; '.join(parts)}; "
            f"the best heading misses by {-float(np.max(worst)):.3g} of the weight)")
