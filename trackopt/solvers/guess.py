"""Initial guesses for the traverse OCP.

``InitialGuess`` is the exchange type: arrays of equal length sampled along a path, planar and
in SI units (t in s, x, y in m, yaw in rad, speed in m/s, curvature in 1/m, accel in m/s^2). The
OMPL seeder (``trackopt.planners.seed_guess``) produces the same type; any user code may too and
pass it as ``trackopt.solve(problem, guess=...)``.

Default guesses:

* ``hermite_guess``: a cubic Hermite curve from the start pose to the goal (its yaw when given,
  else the direction to the goal): straight when the two agree, a loop for a U-turn.
* ``switchback_guess``: legs at the heading +-psi_leg on the slope (psi_leg a little past the
  critical heading psi_c) joined by turns that swing through the downhill side, because on a
  slope too steep to climb straight the vehicle can neither hold nor turn through the uphill
  heading. A straight-line guess makes IPOPT declare such a problem infeasible (docs/optimal-control.md).
* ``default_guess`` picks between them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

_FIELDS = ("t", "x", "y", "yaw", "speed", "curvature", "accel")


@dataclass(frozen=True)
class InitialGuess:
    """A time-parametrised path: equal-length 1-D arrays, t increasing from 0."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    speed: np.ndarray
    curvature: np.ndarray
    accel: np.ndarray
    note: str = ""

    def __post_init__(self):
        n = None
        for f in _FIELDS:
            a = np.asarray(getattr(self, f), dtype=float).ravel()
            if not np.all(np.isfinite(a)):
                raise ValueError(f"InitialGuess.{f} must be finite")
            if n is None:
                n = a.size
            elif a.size != n:
                raise ValueError(f"InitialGuess.{f} has {a.size} samples, t has {n}; all arrays must "
                                 "have the same length")
            object.__setattr__(self, f, a)
        if n < 2:
            raise ValueError("InitialGuess needs at least 2 samples")
        if np.any(np.diff(self.t) <= 0) or self.t[0] != 0.0:
            raise ValueError("InitialGuess.t must start at 0 and increase strictly")

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def sample(self, tau) -> dict:
        """Values at normalised times tau in [0, 1] (linear interpolation; yaw unwrapped)."""
        tt = np.asarray(tau, dtype=float) * self.duration
        out = {}
        for f in _FIELDS[1:]:
            a = np.unwrap(self.yaw) if f == "yaw" else getattr(self, f)
            out[f] = np.interp(tt, self.t, a)
        return out


def _guess_speed(problem) -> float:
    cap = problem.limits.speed_cap(problem.vehicle)
    v = max(problem.start.speed, problem.goal.speed or 0.0, 0.5 * cap)
    return min(v, cap)


def _from_path(problem, x, y, note) -> InitialGuess:
    """Time-parametrise a planar polyline at a constant speed (surface length / speed)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    dx, dy = np.gradient(x), np.gradient(y)
    yaw = np.unwrap(np.arctan2(dy, dx))
    seg = np.hypot(np.diff(x), np.diff(y))
    mid_yaw = 0.5 * (yaw[1:] + yaw[:-1])
    stretch = np.asarray(problem.terrain.stretch(0.5 * (x[1:] + x[:-1]), 0.5 * (y[1:] + y[:-1]),
                                                 mid_yaw), dtype=float)
    ds = seg * stretch
    s = np.concatenate([[0.0], np.cumsum(ds)])
    v = _guess_speed(problem)
    t = s / v
    kappa = np.gradient(yaw, s, edge_order=1)
    cap = problem.limits.curvature_cap(problem.vehicle)
    kappa = np.clip(kappa, -cap, cap)
    return InitialGuess(t=t, x=x, y=y, yaw=yaw, speed=np.full_like(t, v), curvature=kappa,
                        accel=np.zeros_like(t), note=note)


def hermite_guess(problem, n: int = 201) -> InitialGuess:
    """A cubic Hermite curve from the start pose to the goal, at a constant speed."""
    st, gl = problem.start, problem.goal
    p0, p1 = np.array([st.x, st.y]), np.array([gl.x, gl.y])
    dist = float(np.hypot(*(p1 - p0)))
    yaw1 = gl.yaw if gl.yaw is not None else math.atan2(*(p1 - p0)[::-1])
    t0 = dist * np.array([math.cos(st.yaw), math.sin(st.yaw)])
    t1 = dist * np.array([math.cos(yaw1), math.sin(yaw1)])
    u = np.linspace(0.0, 1.0, n)[:, None]
    h00, h10, h01, h11 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2
    pts = h00 * p0 + h10 * t0 + h01 * p1 + h11 * t1
    return _from_path(problem, pts[:, 0], pts[:, 1], "cubic Hermite start -> goal")


def _leg_yaw(terrain, x, y, psi) -> float:
    """Planar yaw whose heading on the slope at (x, y) is psi (inverse of Terrain.heading)."""
    up = float(terrain.uphill(x, y))
    ca = math.cos(float(terrain.slope(x, y)))
    d = math.atan2(math.sin(psi), math.cos(psi) * ca)   # tan(d) = tan(psi) / cos(alpha)
    return up + d


def switchback_guess(problem, psi_leg: float, legs: int = 2, radius: float | None = None,
                     n: int = 401) -> InitialGuess:
    """Legs at headings +-psi_leg on the slope (sign of the first from the start heading), joined
    by arcs of ``radius`` (default 3 treads, within the curvature cap) that swing through the
    downhill side; the leg lengths are solved so the path ends at the goal."""
    ter, st, gl = problem.terrain, problem.start, problem.goal
    psi0 = float(ter.heading(st.x, st.y, st.yaw))
    sign = 1.0 if psi0 >= 0 else -1.0
    cap = problem.limits.curvature_cap(problem.vehicle)
    R = radius if radius is not None else max(3.0 * problem.vehicle.tread, 1.0 / cap)
    best = None
    for sgn in (sign, -sign):
        yaws = [_leg_yaw(ter, st.x, st.y, sgn * psi_leg * (1 if k % 2 == 0 else -1))
                for k in range(legs)]
        # each turn swings from +psi to -psi through the downhill side: CCW when leaving +psi
        pts = [np.array([st.x, st.y])]
        arcs = []
        disp = np.zeros(2)
        for k in range(legs - 1):
            a0, turn_dir = yaws[k], (sgn if k % 2 == 0 else -sgn)
            a1 = yaws[k + 1]
            dyaw = (a1 - a0) % (2 * math.pi) if turn_dir > 0 else -((a0 - a1) % (2 * math.pi))
            th = a0 + np.linspace(0.0, dyaw, 60)
            # arc relative displacement (left turn centre at +90 deg from the travel direction)
            arc = turn_dir * R * np.stack([np.sin(th) - math.sin(a0), -(np.cos(th) - math.cos(a0))], 1)
            arcs.append(arc)
            disp += arc[-1]
        e = [np.array([math.cos(a), math.sin(a)]) for a in yaws]
        A = np.zeros((2, 2))
        for k in range(legs):
            A[:, k % 2] += e[k]
        rhs = np.array([gl.x - st.x, gl.y - st.y]) - disp
        try:
            L = np.linalg.solve(A, rhs) if legs > 1 else None
        except np.linalg.LinAlgError:
            continue
        if L is None or np.any(L <= 0):
            continue
        pos = pts[0].copy()
        path = [pos.copy()]
        for k in range(legs):
            seg = pos + np.linspace(0, 1, 40)[1:, None] * (L[k % 2] * e[k])
            path.extend(seg)
            pos = seg[-1].copy()
            if k < legs - 1:
                path.extend(pos + arcs[k][1:])
                pos = pos + arcs[k][-1]
        path = np.array(path)
        length = float(np.sum(np.hypot(*np.diff(path, axis=0).T)))
        if best is None or length < best[0]:
            best = (length, path)
    if best is None:
        raise ValueError(f"no switchback with {legs} legs at +-{math.degrees(psi_leg):.1f} deg "
                         "reaches the goal")
    path = best[1]
    keep = np.concatenate([[True], np.hypot(*np.diff(path, axis=0).T) > 1e-9])
    path = path[keep]
    g = _from_path(problem, path[:, 0], path[:, 1],
                   f"switchback: {legs} legs at +-{math.degrees(psi_leg):.1f} deg on the slope")
    return g


def _fits(problem, g: InitialGuess) -> bool:
    c = problem.limits.corridor
    if c is None:
        return True
    return bool(np.all((g.x >= c.x_min) & (g.x <= c.x_max) & (g.y >= c.y_min) & (g.y <= c.y_max)))


def default_guess(problem) -> InitialGuess:
    """The Hermite guess, unless its straight stretches cannot be held (a climb steeper than the
    traction allows): then a switchback at psi_c + 3 deg with the fewest legs that fit."""
    from ..limits import critical_heading, evaluate_states

    g = hermite_guess(problem)
    _, slope, heading, margins = evaluate_states(problem, g.x, g.y, g.yaw, g.speed, 0.0, 0.0)
    worst = np.min(np.stack(list(margins.values())), axis=0)
    if np.all(worst >= 0):
        return g
    s_mid = float(np.median(slope))
    psi_c = critical_heading(problem, slope=s_mid, speed=float(g.speed[0]))
    if psi_c is None or psi_c == 0.0:
        return g
    psi_leg = min(psi_c + math.radians(3.0), math.radians(89.0))
    for legs in (2, 3, 4, 5, 6, 7, 8):
        try:
            sb = switchback_guess(problem, psi_leg, legs=legs)
        except ValueError:
            continue
        if _fits(problem, sb):
            return sb
    return g


def retimed(problem, g: InitialGuess, note: str) -> InitialGuess:
    """The path of ``g`` driven no faster than the default guess's speed (``_guess_speed``):
    speed min(g.speed, v), the time grid recomputed from the planar arc length and the speeds
    (trapezoidal), acceleration from the new speeds."""
    v = np.clip(np.minimum(g.speed, _guess_speed(problem)), 1e-3, None)
    x, y = g.x, g.y
    seg = np.hypot(np.diff(x), np.diff(y))
    mid_yaw = 0.5 * (g.yaw[1:] + g.yaw[:-1])
    stretch = np.asarray(problem.terrain.stretch(0.5 * (x[1:] + x[:-1]), 0.5 * (y[1:] + y[:-1]),
                                                 mid_yaw), dtype=float) + 0.0 * seg
    dt = seg * stretch / (0.5 * (v[1:] + v[:-1]))
    keep = np.concatenate([[True], dt > 1e-9])
    t = np.concatenate([[0.0], np.cumsum(dt)])[keep]
    v = v[keep]
    acc = np.gradient(v, t) if t.size > 2 else np.zeros_like(t)
    return InitialGuess(t=t, x=x[keep], y=y[keep], yaw=g.yaw[keep], speed=v,
                        curvature=g.curvature[keep], accel=acc, note=note)
