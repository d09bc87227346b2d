"""Fixed paths: a smoothing spline through planar points (x, y in m) and, on a terrain, everything
the quasi-steady model needs along it.

``Path.from_points(points, smoothing=0.0)`` fits a cubic spline through the points in their
chord-length parameter: the interpolating one (``smoothing`` = 0), or per coordinate the
penalised smoothing spline with a knot at every point (``make_smoothing_spline``; its penalty on
the second derivative chosen so that the RMS distance of the points from the spline is
``smoothing``, m). FITPACK's ``splprep`` smoothing places its own few knots and, measured on
the Jacksboro route, left kinks tighter than the points' own turns at every smoothing tried.
The spline is resampled at ``n`` points equally spaced in planar arc length sigma; yaw
(planar direction, rad from +x counter-clockwise, unwrapped) and the planar curvature
kappa_p = d yaw / d sigma (1/m, > 0 turning left) are the spline's exact derivatives there.
``Path.fit`` reports what the smoothing did: RMS and largest distance of the points from the
spline, and the largest curvature it implies.

``Path.on(terrain)`` gives a ``PathGeometry``: surface arc length s (what the vehicle's speed
integrates, m), slope alpha, heading on the slope psi, stretch ds/dsigma and the geodesic
curvature kappa (what the tracks steer, 1/m). With the free-path OCP's kinematics
yaw' = V (kappa / (d psi / d yaw) - g) and d sigma / dt = V / stretch (see
``trackopt.solvers.collocation``), a path with planar curvature kappa_p needs

    kappa = (d psi / d yaw) (kappa_p / stretch + g),

g = ``trackopt.terrain.geodesic_yaw_rate``; d psi / d yaw is CasADi's exact derivative of
``trackopt.terrain.heading_from_gradient``, as in the OCP (on a plane g = 0).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .terrain import (geodesic_yaw_rate, heading_from_gradient, slope_from_gradient,
                      stretch_from_gradient)

#: Points closer to the previous kept point than this fraction of the median spacing are dropped.
DUPLICATE_FRACTION = 1e-3
#: Fewest points the smoothing spline accepts (scipy's make_smoothing_spline).
MIN_SMOOTHING_POINTS = 5
#: Bisection steps at most for the smoothing spline's penalty.
SMOOTHING_STEPS = 40
#: Default resampling: one point per metre of planar length, within these bounds.
DEFAULT_STEP, MIN_POINTS, MAX_POINTS = 1.0, 101, 20001


def _fit(u, p, smoothing):
    """(spline(u, derivative) -> (n, 2) array, penalty lambda or None): the interpolating cubic
    (``smoothing`` = 0) or the penalised cubic smoothing spline of each coordinate (knots at every
    point; ``scipy.interpolate.make_smoothing_spline``) whose lambda gives an RMS distance of the
    points from the spline within 5 % of ``smoothing``, found by bisection in log(lambda)."""
    from scipy.interpolate import make_interp_spline, make_smoothing_spline

    k = min(3, len(p) - 1)
    if smoothing > 0.0 and len(p) < MIN_SMOOTHING_POINTS:
        raise ValueError(f"path.smoothing = {smoothing:g} m needs at least {MIN_SMOOTHING_POINTS} "
                         f"distinct points, got {len(p)}; accepted: smoothing 0 for fewer")
    if smoothing == 0.0:
        spl = make_interp_spline(u, p, k=k)
        return (lambda s, der: spl(s, der) if der <= k else np.zeros((len(s), 2))), None

    def fit(lam):
        return [make_smoothing_spline(u, p[:, j], lam=lam) for j in range(2)]

    def rms(sp):
        return float(np.sqrt(np.mean((sp[0](u) - p[:, 0]) ** 2 + (sp[1](u) - p[:, 1]) ** 2)))

    scale = float(np.mean(np.diff(u)))
    lo, hi = math.log(1e-6 * scale ** 3), math.log(1e12 * scale ** 3)
    sp = None
    for _ in range(SMOOTHING_STEPS):
        mid = 0.5 * (lo + hi)
        sp = fit(math.exp(mid))
        r = rms(sp)
        if abs(r - smoothing) <= 0.05 * smoothing:
            break
        lo, hi = (mid, hi) if r < smoothing else (lo, mid)
    lam = math.exp(mid)
    return (lambda s, der: np.column_stack([c(s, der) for c in sp])), lam


def _points_array(points, where="path.points"):
    try:
        p = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{where} must be a list of [x, y] pairs (m)") from None
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"{where} must be a list of [x, y] pairs (m), got an array of shape "
                         f"{p.shape}")
    if not np.all(np.isfinite(p)):
        i = int(np.nonzero(~np.all(np.isfinite(p), axis=1))[0][0])
        raise ValueError(f"{where}[{i}] = {p[i].tolist()} is not finite")
    # drop repeated points (a GPS track standing still): the chord parameter must increase, and
    # a step far below the others (here 1e-3 of the median) makes the interpolating spline ring
    step = np.hypot(*np.diff(p, axis=0).T)
    tol = max(1e-9, DUPLICATE_FRACTION * float(np.median(step))) if step.size else 1e-9
    keep = np.ones(len(p), bool)
    last = p[0]
    for i in range(1, len(p)):
        keep[i] = math.hypot(*(p[i] - last)) > tol
        if keep[i]:
            last = p[i]
    if len(p) > 1 and not keep[-1]:          # keep the last point itself, drop its neighbour
        j = int(np.nonzero(keep)[0][-1])
        if j > 0:
            keep[j], keep[-1] = False, True
    p = p[keep]
    if len(p) < 2:
        raise ValueError(f"{where} needs at least 2 distinct points, got {len(p)}")
    return p


@dataclass(frozen=True)
class Path:
    """A planar path resampled equally in planar arc length: ``sigma`` (m from the first point),
    ``x``, ``y`` (m), ``yaw`` (rad, unwrapped), ``curvature`` (planar, 1/m); ``fit`` says how the
    spline relates to the given points (n_points, smoothing, rms_deviation, max_deviation,
    max_curvature, at_sigma)."""

    sigma: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    curvature: np.ndarray
    fit: dict = field(default_factory=dict, compare=False)
    source: str = field(default="points", compare=False)

    @property
    def length(self) -> float:
        """Planar length, m."""
        return float(self.sigma[-1])

    @property
    def turn(self) -> np.ndarray:
        """Discrete turn rate at each point, 1/m: the larger |yaw_{i+1} - yaw_i| / (sigma_{i+1} -
        sigma_i) of its two intervals. Between grid points it sees what the spline's curvature at
        the points misses: a cusp (the path doubles back, yaw jumps by about pi where
        |dP/du| = 0, and the curvature evaluated at the points is 0 along a line) or a kink."""
        return _turn(self.sigma, self.yaw)

    def __len__(self):
        return len(self.sigma)

    @classmethod
    def from_points(cls, points, *, smoothing: float = 0.0, n: int | None = None,
                    step: float | None = None, source: str = "points") -> "Path":
        """Fit the smoothing spline (module doc) and resample it at ``n`` points (default: every
        ``step`` m of planar length, default ``DEFAULT_STEP``, within [MIN_POINTS, MAX_POINTS])."""
        p = _points_array(points)
        if isinstance(smoothing, bool) or not isinstance(smoothing, (int, float)) or \
                not (math.isfinite(smoothing) and smoothing >= 0):
            raise ValueError(f"path.smoothing = {smoothing!r} is out of range; accepted range "
                             "[0, inf) m (RMS distance of the points from the spline)")
        u = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
        spline, lam = _fit(u, p, float(smoothing))
        # planar arc length of the spline, from a fine quadrature in u, inverted by interpolation
        m = max(8 * len(p), 2001)
        uf = np.linspace(0.0, u[-1], m)
        d = spline(uf, 1)
        speed = np.hypot(d[:, 0], d[:, 1])
        sig = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(uf))])
        L = float(sig[-1])
        if n is None:
            st = DEFAULT_STEP if step is None else float(step)
            if not (math.isfinite(st) and st > 0):
                raise ValueError(f"path.step = {step!r} is out of range; accepted range (0, inf) m")
            n = int(np.clip(math.ceil(L / st) + 1, MIN_POINTS, MAX_POINTS))
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 3 <= n <= 10**6:
            raise ValueError(f"path.n = {n!r} is out of range; accepted: an integer in [3, 1e6]")
        sigma = np.linspace(0.0, L, int(n))
        us = np.interp(sigma, sig, uf)
        xy, d1, d2 = spline(us, 0), spline(us, 1), spline(us, 2)
        x, y = xy[:, 0], xy[:, 1]
        yaw = np.unwrap(np.arctan2(d1[:, 1], d1[:, 0]))
        sp = np.hypot(d1[:, 0], d1[:, 1])
        curv = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.maximum(sp, 1e-12) ** 3
        # how far the points are from the spline (at their own parameter)
        dev = np.hypot(*(spline(u, 0) - p).T)
        i = int(np.argmax(np.abs(curv)))
        turn = _turn(sigma, yaw)
        fit = dict(n_points=int(len(p)), smoothing=float(smoothing),
                   rms_deviation=float(np.sqrt(np.mean(dev ** 2))), max_deviation=float(dev.max()),
                   max_curvature=float(abs(curv[i])), at_sigma=float(sigma[i]),
                   min_radius=float(1.0 / max(abs(curv[i]), 1e-12)), penalty=lam,
                   max_turn=float(turn.max()),
                   # the spline's |dP/du| at the grid over its mean (0 at a cusp)
                   min_speed_ratio=float(sp.min() / max(float(np.mean(sp)), 1e-300)))
        return cls(sigma, x, y, yaw, curv, fit, source)

    def describe(self) -> str:
        f = self.fit
        r = f.get("min_radius", math.inf)
        return (f"path from {self.source}: {f.get('n_points', len(self))} points, planar length "
                f"{self.length:.1f} m, resampled at {len(self)} points; smoothing "
                f"{f.get('smoothing', 0):g} m (points within {f.get('max_deviation', 0):.3g} m of "
                f"the spline, RMS {f.get('rms_deviation', 0):.3g} m); tightest radius "
                f"{'inf' if r > 1e6 else f'{r:.3g}'} m at sigma = {f.get('at_sigma', 0):.1f} m")

    def on(self, terrain) -> "PathGeometry":
        """The path's geometry on ``terrain`` (module doc)."""
        x, y, yaw = self.x, self.y, self.yaw
        zx, zy = (np.asarray(v, float) + 0 * x for v in terrain.gradient(x, y))
        zxx, zxy, zyy = (np.asarray(v, float) + 0 * x for v in terrain.hessian(x, y))
        slope, psi, stretch, dpsi = (np.asarray(v, float).ravel() for v in
                                     _heading_function().map(len(x))(zx, zy, yaw))
        geo = np.asarray(geodesic_yaw_rate(zx, zy, zxx, zxy, zyy, yaw), float) + 0 * x
        kappa = dpsi * (self.curvature / stretch + geo)
        s = np.concatenate([[0.0], np.cumsum(0.5 * (stretch[1:] + stretch[:-1]) * np.diff(self.sigma))])
        return PathGeometry(path=self, s=s, slope=slope, heading=psi, stretch=stretch, curvature=kappa)


def _turn(sigma, yaw):
    """Per point, the larger |d yaw| / d sigma of its two intervals (``Path.turn``), 1/m."""
    # the wrapped difference: a cusp's jump of pi is not unwrapped reliably
    dy = np.abs(np.angle(np.exp(1j * np.diff(np.asarray(yaw, float)))))
    r = dy / np.maximum(np.diff(np.asarray(sigma, float)), 1e-300)
    return np.maximum(np.append(r, r[-1]), np.insert(r, 0, r[0]))


@functools.lru_cache(maxsize=1)
def _heading_function():
    """(z_x, z_y, yaw) -> (slope, psi, stretch, d psi / d yaw): the terrain module's relations,
    the last by CasADi's exact derivative (as the OCP's kinematics)."""
    zx, zy, yaw = ca.SX.sym("zx"), ca.SX.sym("zy"), ca.SX.sym("yaw")
    psi = heading_from_gradient(zx, zy, yaw)
    return ca.Function("path_heading", [zx, zy, yaw],
                       [slope_from_gradient(zx, zy), psi, stretch_from_gradient(zx, zy, yaw),
                        ca.jacobian(psi, yaw)])


@dataclass(frozen=True)
class PathGeometry:
    """A ``Path`` on a terrain: ``s`` surface arc length (m), ``slope`` (rad), ``heading`` on
    the slope psi (rad from the uphill fall line), ``stretch`` (ds / dsigma, >= 1) and
    ``curvature`` kappa, the geodesic curvature the tracks steer (1/m), at the path's points."""

    path: Path
    s: np.ndarray
    slope: np.ndarray
    heading: np.ndarray
    stretch: np.ndarray
    curvature: np.ndarray

    @property
    def x(self):
        return self.path.x

    @property
    def y(self):
        return self.path.y

    @property
    def yaw(self):
        return self.path.yaw

    @property
    def length(self) -> float:
        """Surface length, m."""
        return float(self.s[-1])
