"""The geometry of a manoeuvre: how much a path from the start pose to the goal has to turn, and
how tight that turning is for the room it has. Read by the multi-start rule
(``multistart.auto_starts``) and by the staged solve (``collocation.wants_plain``); a module of
its own so that neither imports the other."""

from __future__ import annotations

import math

#: ``multistart.auto_starts``: a problem is a turn when its turning share (``turning_share``) is at least
#: this. Measured with ``benchmarks/bench_starts.py`` (``benchmarks/results/bench_starts.md``):
#: below it the default start was within 1 % of the best of 8 on every problem measured (the
#: shipped traverses and climbs at 0-0.05, held-out seed 1 at 0.011 and 0.066: +0.06 %, +0.31 %);
#: at 0.070-0.74 the 16 random turns, the U-turn and a held-out turn were 0.01-31 % above it
#: (0.078: +6.9 %, 0.10: +4.9 %, 0.45: +28 %, 0.74: +21 %), 12 of 18 by more than 1 %. 0.07
#: sits in that bracket; the data do not place the boundary closer.
AUTO_TURN_SHARE = 0.07


def _wrap(a: float) -> float:
    """An angle wrapped to [-pi, pi), rad."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def heading_change(problem) -> float:
    """rad, [0, 2 pi]: the least total turning of a path from the start pose to the goal: from
    the start yaw to the start-goal bearing, and from it to the goal yaw (0 when the goal yaw is
    free). 0 for a straight traverse that starts heading at the goal; pi for a U-turn."""
    st, gl = problem.start, problem.goal
    bearing = math.atan2(gl.y - st.y, gl.x - st.x)
    turn = abs(_wrap(bearing - st.yaw))
    if gl.yaw is not None:
        turn += abs(_wrap(gl.yaw - bearing))
    return turn


def turning_share(problem) -> float:
    """-, >= 0: the heading change (``heading_change``) driven at the curvature cap
    (``Limits.curvature_cap``) as a share of the straight start-goal distance: the length of
    the tightest arcs that make the turn over the distance. 0 on a straight traverse, 0.45 on
    the shipped U-turn (pi rad at 1/B over 20 m); it grows as the turn gets tighter for the
    room it has."""
    st, gl = problem.start, problem.goal
    dist = math.hypot(gl.x - st.x, gl.y - st.y)
    cap = problem.limits.curvature_cap(problem.vehicle)
    return heading_change(problem) / (cap * max(dist, 1e-9))
