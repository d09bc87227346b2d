"""Fixed paths: a smoothing spline through planar points (x, y in m) and, on a terrain, everything
the quasi-steady model needs along it.

``Path.from_points(points, smoothing=0.0)`` fits a parametric cubic smoothing spline (FITPACK
``splprep``, chord-length parameter) with smoothing ``smoothing`` = the RMS distance (m) allowed
between the points and the spline (``s = n smoothing^2``; 0: the spline passes through every
point). The spline is resampled at ``n`` points equally spaced in planar arc length sigma; yaw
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

#: Default resampling: one point per metre of planar length, within these bounds.
DEFAULT_STEP, MIN_POINTS, MAX_POINTS = 1.0, 101, 20001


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
    # drop repeated points (a GPS track standing still): the chord parameter must increase
    keep = np.concatenate([[True], np.hypot(*np.diff(p, axis=0).T) > 1e-9])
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

    def __len__(self):
        return len(self.sigma)

    @classmethod
    def from_points(cls, points, *, smoothing: float = 0.0, n: int | None = None,
                    step: float | None = None, source: str = "points") -> "Path":
        """Fit the smoothing spline (module doc) and resample it at ``n`` points (default: every
        ``step`` m of planar length, default ``DEFAULT_STEP``, within [MIN_POINTS, MAX_POINTS])."""
        from scipy.interpolate import splev, splprep

        p = _points_array(points)
        if isinstance(smoothing, bool) or not isinstance(smoothing, (int, float)) or \
                not (math.isfinite(smoothing) and smoothing >= 0):
            raise ValueError(f"path.smoothing = {smoothing!r} is out of range; accepted range "
                             "[0, inf) m (RMS distance of the points from the spline)")
        chord = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
        u = chord / chord[-1]
        k = min(3, len(p) - 1)
        tck, _ = splprep([p[:, 0], p[:, 1]], u=u, k=k, s=len(p) * float(smoothing) ** 2)
        # planar arc length of the spline, from a fine quadrature in u (Simpson on 8 sub-steps
        # per given point), inverted by interpolation
        m = max(8 * len(p), 2001)
        uf = np.linspace(0.0, 1.0, m)
        dx, dy = splev(uf, tck, der=1)
        speed = np.hypot(dx, dy)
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
        x, y = (np.asarray(v) for v in splev(us, tck))
        d1 = np.array(splev(us, tck, der=1))
        d2 = np.array(splev(us, tck, der=2)) if k >= 2 else np.zeros_like(d1)
        yaw = np.unwrap(np.arctan2(d1[1], d1[0]))
        sp = np.hypot(d1[0], d1[1])
        curv = (d1[0] * d2[1] - d1[1] * d2[0]) / np.maximum(sp, 1e-12) ** 3
        # how far the points are from the spline (at their own parameter)
        px, py = splev(u, tck)
        dev = np.hypot(np.asarray(px) - p[:, 0], np.asarray(py) - p[:, 1])
        i = int(np.argmax(np.abs(curv)))
        fit = dict(n_points=int(len(p)), smoothing=float(smoothing),
                   rms_deviation=float(np.sqrt(np.mean(dev ** 2))), max_deviation=float(dev.max()),
                   max_curvature=float(abs(curv[i])), at_sigma=float(sigma[i]),
                   min_radius=float(1.0 / max(abs(curv[i]), 1e-12)), degree=k)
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
