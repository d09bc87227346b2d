"""The speed profile along a fixed path (TOPP-RA style) under the free-path OCP's own limits.

``drive_path(problem_or_parts, path, objective=None)`` answers: along this path, how fast can the
vehicle go (or how cheaply), where does it fail and why. The path is fixed in the plane
(``trackopt.paths``); the speed profile V(s) over the surface arc length s is the unknown.

Formulation (Pham & Pham's reachability analysis, TOPP-RA, 2018): the state is b = V^2 and the
control a = b' / 2 = dV/dt (the path acceleration). On a grid s_0 < ... < s_{N-1} the steps obey
b_{i+1} = b_i + 2 a_i (s_{i+1} - s_i) exactly, and at every grid point (b_i, a_i) must satisfy
every limit of the quasi-steady OCP, evaluated by the same model and limit functions
(``steady_state_function`` and ``trackopt.limits.limit_terms``) at that
point's slope, heading on the slope and geodesic curvature; plus the OCP's boxes
0 <= V <= speed cap, |a| <= max_accel, and the path's own |kappa| <= curvature cap, corridor,
obstacles and terrain extent.

The admissible accelerations at a point and a speed form an interval [a_min(b), a_max(b)]: each
limit is monotone in a (a enters the model only through the inertial resistance, so traction is
affine in a; the power limit is monotone and not affine, because the slip grows with the
thrust) or independent of it (side slide, roll-over). Each bound is the root in a of its limit:
Newton from a = 0 with CasADi's exact derivative, exact in one step for an affine limit, and
NEWTON_STEPS more steps, a fixed number with no tolerance test, for a limit that is not affine
(the power limit, whose tangent always lands on its infeasible side, converges from there). The
bounds are tabulated on ``LEVELS`` speed levels
per point and interpolated linearly in b; the highest admissible b (the speed-limit curve) is
the root of the feasibility (a_max - a_min and the a-free limits) between levels, refined by
secant steps. Then the backward pass computes the controllable sets [L_i, U_i] (speeds from
which the end can be reached) and the forward pass drives the fastest admissible profile inside
them, as TOPP-RA does with its linear programs (here 1-D root finds on piecewise-linear
functions). The tables are then re-evaluated on a narrow band of speeds around that profile and
the passes repeated, so the profile's constraints are exact to second order in the band; the
result's margins are evaluated from the model at the final profile (``Result.worst_margin``),
and a profile whose worst margin is below -MARGIN_TOL is "failed", naming the limit and place.

Grid: the limits hold at the grid points with each interval's acceleration from its start (the
collocation scheme of TOPP-RA), so a coarse grid is conservative where a limit falls with speed
(power): on the Jacksboro route 1121 s at 100 points (34 m apart), 897.9 s at 1,000 and 898.2 s at
10,000 (TOPP-RA on the same grids agrees to 0.007 %); the default step is 1 m.

``objective = "energy"`` or ``"weighted"``: a sparse NLP in b (CasADi + IPOPT): the same limit
terms at every grid point, energy with the OCP's exact slacks, warm-started from the
time-optimal profile.

Infeasible paths: the first stretch where no speed satisfies the limits is found point by
point (where no speed level fits, the feasibility margin is first maximised between the levels by
golden-section search, which finds a window of speeds that excludes V = 0 but is not a proof for
a margin with several maxima between two levels); the answer names it (s from-to, x, y), the
limit that fails at every speed searched, the geometry there, and the profile up to it.
"""

from __future__ import annotations

import bisect
import functools
import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .._format import format_finite
from .._validate import check_keys
from ..limits import LIMIT_TEXT, LIMIT_UNIT, energy_rate, geometry_margins, worst
from ..result import Result
from .drive_limits import V_FLOOR, Key as _Key, limit_function
from .postprocess import evaluate_trajectory

#: Speed levels per point of the first table (equally spaced in V from 0 to the cap).
LEVELS = 9
#: Relative half-width of the band of the second table around the first profile (in V).
BAND = 0.02
#: Newton steps per bound that is not affine in a (a fixed number, no tolerance test).
NEWTON_STEPS = 3
#: Most negative margin (per weight) of the final profile that is still "optimal"; below it the
#: result is "failed", naming the limit and the place.
MARGIN_TOL = 1e-6
#: Refinements of the table around the profile at most, and the speed change (per speed cap) of
#: the profile below which they stop.
ROUNDS, PROFILE_TOL = 8, 1e-6
#: Halvings of the speed levels at most when a profile ends early.
LEVEL_REFINES = 2
#: Golden-section steps maximising the feasibility margin between two levels where no level of
#: a point is feasible (the interval shrinks to 0.618^GOLDEN_STEPS of the levels' spacing).
GOLDEN_STEPS = 14
#: Secant steps refining the speed-limit curve between levels.
MVC_STEPS = 3
#: Relative excess of the curvature cap accepted on a path: a spline through the points of a path
#: that rides the cap (the OCP's piecewise-constant curvature) overshoots it by up to about 1 %
#: (0.3 % measured on the OCP's own U-turn on a 20-degree slope); the model is evaluated at the
#: path's own curvature either way, and ``stats["curvature_over_cap"]`` reports the ratio.
CURVATURE_TOLERANCE = 0.02
#: Extra texts of the path's own limits.
PATH_LIMIT_TEXT = {
    "curvature": "the curvature cap (|kappa| <= limits.max_curvature, default 1 / tread)",
    "terrain": "the terrain's extent",
    "accel": "the acceleration cap (|a| <= limits.max_accel)",
    "controllable": "the braking and driving limits along the path",
}


def _text(name):
    return LIMIT_TEXT.get(name) or PATH_LIMIT_TEXT.get(name, name)


# ----------------------------------------------------------------------------------------------
# the limits at a point, from the model
# ----------------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=16)
def _bounds_functions_cached(problem_key):
    problem = problem_key.problem
    f, _ = limit_function(problem)
    slope, psi, kappa, b, a = (ca.SX.sym(n) for n in ("slope", "heading", "curvature", "b", "a"))
    g, _ = f(slope, psi, kappa, b, a)
    A = problem.limits.max_accel
    big = 10.0 * A

    def newton_step(r, gk, dk):
        return r - gk / ca.if_else(ca.fabs(dk) > 1e-12, dk, 1e-12)

    def sign(d):
        return ca.if_else(d < -1e-12, -1.0, ca.if_else(d > 1e-12, 1.0, 0.0))

    # per term: its root in a, its kind (-1 an upper bound on a, +1 a lower one, 0 no a in it,
    # or no slope in a there) and its value at a = 0; the terms without a, the affine ones (one
    # step from a = 0 is their root) and the others
    n_terms = g.shape[0]
    roots, kinds, g0 = [ca.SX(0.0)] * n_terms, [ca.SX(0.0)] * n_terms, [None] * n_terms
    stat, a_hi, a_lo, curved = ca.inf, A, -A, []
    for j in range(n_terms):
        gj = g[j]
        g0[j] = ca.substitute(gj, a, 0.0)
        if not ca.depends_on(gj, a):             # side slide, roll-over: no acceleration in it
            stat = ca.fmin(stat, gj)
            continue
        dj = ca.jacobian(gj, a)
        if ca.depends_on(dj, a):                 # not affine in a (the power limit): below
            curved.append((j, gj, dj))
            continue
        d0 = ca.substitute(dj, a, 0.0)
        r = ca.fmin(ca.fmax(newton_step(0.0, g0[j], d0), -big), big)
        roots[j], kinds[j] = r, sign(d0)
        a_hi = ca.if_else(d0 < 0, ca.fmin(a_hi, r), a_hi)
        a_lo = ca.if_else(d0 > 0, ca.fmax(a_lo, r), a_lo)
    # Newton for the others, each iterate kept inside the affine bounds and the box [a_lo, a_hi]
    # (beyond them its root does not matter, and the model leaves its range: slip -> 1 past
    # Fmax): from the tangent at a = 0 a concave decreasing limit is approached from the right
    hi_aff, lo_aff = a_hi, a_lo
    for j, gj, dj in curved:
        r = ca.fmin(ca.fmax(newton_step(0.0, g0[j], ca.substitute(dj, a, 0.0)), lo_aff), hi_aff)
        d_r = ca.substitute(dj, a, r)
        for _ in range(NEWTON_STEPS):
            gk, d_r = ca.substitute(gj, a, r), ca.substitute(dj, a, r)
            r = ca.fmin(ca.fmax(newton_step(r, gk, d_r), lo_aff), hi_aff)
        roots[j], kinds[j] = r, sign(d_r)
        a_hi = ca.if_else(d_r < 0, ca.fmin(a_hi, r), a_hi)
        a_lo = ca.if_else(d_r > 0, ca.fmax(a_lo, r), a_lo)
    # common subexpressions eliminated: the Newton steps' values and derivatives share the model
    ins, names = [slope, psi, kappa, b], ["slope", "heading", "curvature", "b"]
    fb = ca.Function("drive_bounds", ins, [ca.vertcat(a_lo, a_hi, stat)], names, ["bounds"],
                     {"cse": True})
    ft = ca.Function("drive_terms", ins, [ca.vertcat(*roots), ca.vertcat(*kinds), ca.vertcat(*g0)],
                     names, ["root", "kind", "g0"], {"cse": True})
    return fb, ft


def bounds_function(problem):
    """casadi.Function (slope, heading, curvature, b) -> [a_min, a_max, static margin]: the
    acceleration interval every limit term leaves at one point and speed b = V^2 (module doc:
    an affine term's root in one step, CasADi telling which terms are affine in a; Newton steps
    for the others), and the smallest margin of the terms without a (unclipped by the box)."""
    return _bounds_functions_cached(_Key(problem))[0]


def terms_function(problem):
    """casadi.Function (slope, heading, curvature, b) -> (root, kind, g0), one row per limit term
    (``limit_function``'s names): the same roots in a as ``bounds_function`` (a root that is not
    affine in a is kept inside the affine terms' bounds), kind -1 for an upper bound on a, +1 a
    lower one, 0 a term without a, and the term's value at a = 0."""
    return _bounds_functions_cached(_Key(problem))[1]


_MAPS: dict = {}


def _mapped(f, n):
    """``f.map(n)``, kept (maps of the same function and size are reused across calls)."""
    key = (id(f), n)
    fm = _MAPS.get(key)
    if fm is None:
        if len(_MAPS) > 64:
            _MAPS.clear()
        fm = _MAPS[key] = (f, f.map(n))
    return fm[1]


def _feasibility(a_min, a_max, stat, amax_box):
    """A margin >= 0 where some acceleration satisfies every limit (per cap / per weight)."""
    return np.minimum(stat, (a_max - a_min) / amax_box)


def _terms(solver, idx, b):
    """(root, kind, g0) arrays (terms x points) of ``terms_function`` at points idx, speeds b."""
    n = len(idx)
    g = solver.geom
    out = _mapped(solver.ft, n)(g.slope[idx][None, :], g.heading[idx][None, :],
                                g.curvature[idx][None, :], np.asarray(b, float)[None, :])
    return tuple(np.asarray(o) for o in out)


def _alone(names, root, kind, g0, amax_box):
    """Per limit name: True where that limit alone leaves some acceleration (per column)."""
    out = {}
    up, lo, static = kind < 0, kind > 0, kind == 0
    for name in dict.fromkeys(names):
        rows = [k for k, n in enumerate(names) if n == name]
        hi = np.full(root.shape[1], amax_box)
        lw = np.full(root.shape[1], -amax_box)
        ok = np.ones(root.shape[1], bool)
        for k in rows:
            hi = np.where(up[k], np.minimum(hi, root[k]), hi)
            lw = np.where(lo[k], np.maximum(lw, root[k]), lw)
            ok &= ~static[k] | (g0[k] >= 0)
        out[name] = ok & (lw <= hi)
    return out


# ----------------------------------------------------------------------------------------------
# the table: a_min, a_max at speed levels of every point
# ----------------------------------------------------------------------------------------------
class _Table:
    """The tabulated bounds: entries (point, b, a_min, a_max, feasibility) gathered in any order;
    ``rows(ds)`` sorts them per point into Python lists for the passes: b, a_min, a_max and the
    next step's reach b + 2 ds a_min, b + 2 ds a_max at each level."""

    def __init__(self, n):
        self.n = n
        self.parts = []

    def add(self, idx, b, amin, amax, phi):
        self.parts.append((np.asarray(idx), np.asarray(b, float), amin, amax, phi))

    def rows(self, ds):
        idx, b, amin, amax, _ = (np.concatenate(c) for c in zip(*self.parts))
        order = np.lexsort((b, idx))
        idx, b, amin, amax = idx[order], b[order], amin[order], amax[order]
        keep = np.ones(len(b), bool)
        keep[1:] = (idx[1:] != idx[:-1]) | (b[1:] > b[:-1] * (1 + 1e-12) + 1e-15)
        idx, b, amin, amax = idx[keep], b[keep], amin[keep], amax[keep]
        d2 = 2.0 * np.append(ds, ds[-1] if len(ds) else 1.0)[idx]
        counts = np.bincount(idx, minlength=self.n)
        ends = np.cumsum(counts).tolist()
        starts = [0] + ends[:-1]
        flo, fhi = b + d2 * amin, b + d2 * amax
        # rows whose reach b + 2 ds a_min/max(b) grows with b everywhere (the passes' fast path)
        same = idx[1:] == idx[:-1]
        dec = same & ((np.diff(flo) < 0) | (np.diff(fhi) < 0))
        mono = np.bincount(idx[1:][dec], minlength=self.n) == 0
        out = []
        for v in (b, amin, amax, flo, fhi):
            lst = v.tolist()
            out.append([lst[s:e] for s, e in zip(starts, ends)])
        return out + [mono.tolist()]


# ----------------------------------------------------------------------------------------------
# the profile solver
# ----------------------------------------------------------------------------------------------
class _Solver:
    def __init__(self, problem, geom):
        self.problem = problem
        self.geom = geom
        lim, veh = problem.limits, problem.vehicle
        self.A = lim.max_accel
        self.bcap = lim.speed_cap(veh) ** 2
        self.names = limit_function(problem)[1]
        self.fb, self.ft = bounds_function(problem), terms_function(problem)
        self.n = len(geom.s)
        self.ds = np.diff(geom.s).tolist()
        self.table = _Table(self.n)
        self.evaluations = 0
        self.rounds = 0
        self.level_refines = 0
        self.moves = []

    def bounds(self, idx, b):
        n = len(idx)
        self.evaluations += n
        if n == 0:
            return np.zeros(0), np.zeros(0), np.zeros(0)
        fm = _mapped(self.fb, n)
        g = self.geom
        out = np.asarray(fm(g.slope[idx][None, :], g.heading[idx][None, :],
                            g.curvature[idx][None, :], np.asarray(b, float)[None, :]))
        a_min = np.maximum(out[0], -self.A)
        a_max = np.minimum(out[1], self.A)
        return a_min, a_max, _feasibility(a_min, a_max, out[2], self.A)

    def tabulate(self, idx, b):
        a_min, a_max, phi = self.bounds(idx, b)
        self.table.add(idx, b, a_min, a_max, phi)
        return phi

    def first_table(self, idx):
        V = np.linspace(0.0, math.sqrt(self.bcap), LEVELS)
        self.levels_v = V
        ii = np.repeat(idx, LEVELS)
        bb = np.tile(V * V, len(idx))
        phi = self.tabulate(ii, bb).reshape(len(idx), LEVELS)
        return V * V, phi

    def search_between_levels(self, idx):
        """Speeds b (sorted, distinct to 1e-3 of the cap) at which some of points ``idx`` are
        feasible: the feasibility margin maximised by golden-section search (``GOLDEN_STEPS``)
        between each pair of the first table's levels. The margin need not be unimodal there, so
        an empty answer is a search that found nothing, not a proof."""
        V = self.levels_v
        k = len(V) - 1
        ii = np.repeat(idx, k)
        lo, hi = np.tile(V[:-1], len(idx)), np.tile(V[1:], len(idx))
        r = 0.5 * (math.sqrt(5.0) - 1.0)
        c, d = hi - r * (hi - lo), lo + r * (hi - lo)
        fc, fd = self.bounds(ii, c * c)[2], self.bounds(ii, d * d)[2]
        best_v = np.where(fc >= fd, c, d)
        best_f = np.maximum(fc, fd)
        for _ in range(GOLDEN_STEPS):
            left = fc >= fd                       # the maximum lies in [lo, d]
            hi = np.where(left, d, hi)
            lo = np.where(left, lo, c)
            c_new, d_new = hi - r * (hi - lo), lo + r * (hi - lo)
            x = np.where(left, c_new, d_new)
            fx = self.bounds(ii, x * x)[2]
            # left: the old c becomes d, the new point c; right: the old d becomes c, the new d
            c, d, fc, fd = (np.where(left, c_new, d), np.where(left, c, d_new),
                            np.where(left, fx, fd), np.where(left, fc, fx))
            better = fx > best_f
            best_v, best_f = np.where(better, x, best_v), np.maximum(best_f, fx)
        v = best_v[best_f >= 0]
        if not v.size:
            return v
        q = np.unique(np.round(v / (1e-3 * V[-1])))
        return (q * 1e-3 * V[-1]) ** 2

    def finer_levels(self):
        """Tabulate every point at the midpoints of its speed levels (halving their spacing)."""
        V = self.levels_v
        mid = 0.5 * (V[1:] + V[:-1])
        self.levels_v = np.sort(np.concatenate([V, mid]))
        self.level_refines += 1
        self.tabulate(np.repeat(np.arange(self.n), len(mid)), np.tile(mid * mid, self.n))

    def speed_window(self, idx, levels, phi):
        """(b_lo, b_hi) per point: the lowest run of admissible speeds (NaN where none), the
        edges refined by secant steps on the feasibility margin between levels."""
        ok = phi >= 0
        n = len(idx)
        b_lo = np.full(n, np.nan)
        b_hi = np.full(n, np.nan)
        any_ok = ok.any(axis=1)
        first = np.argmax(ok, axis=1)
        # last level of the first run
        run_end = first.copy()
        for k in range(1, len(levels)):
            ext = any_ok & (run_end == k - 1) & ok[np.arange(n), k]
            run_end = np.where(ext, k, run_end)
        b_lo[any_ok] = levels[first[any_ok]]
        b_hi[any_ok] = levels[run_end[any_ok]]
        # refine the upper edge where the next level is infeasible
        for edge, side in ((b_hi, "hi"), (b_lo, "lo")):
            if side == "hi":
                sel = np.nonzero(any_ok & (run_end < len(levels) - 1))[0]
                k0, k1 = run_end[sel], run_end[sel] + 1
            else:
                sel = np.nonzero(any_ok & (first > 0))[0]
                k0, k1 = first[sel], first[sel] - 1
            if not len(sel):
                continue
            ba, bb = levels[k0].astype(float), levels[k1].astype(float)   # a: feasible side
            fa, fb = phi[sel, k0], phi[sel, k1]
            for _ in range(MVC_STEPS):
                with np.errstate(divide="ignore", invalid="ignore"):
                    bc = ba - fa * (bb - ba) / (fb - fa)
                bc = np.where(np.isfinite(bc), bc, 0.5 * (ba + bb))
                # keep inside the bracket, away from its ends
                lo_, hi_ = np.minimum(ba, bb), np.maximum(ba, bb)
                bc = np.clip(bc, lo_ + 1e-3 * (hi_ - lo_), hi_ - 1e-3 * (hi_ - lo_))
                fc = self.tabulate(idx[sel], bc)
                good = fc >= 0
                ba, fa = np.where(good, bc, ba), np.where(good, fc, fa)
                bb, fb = np.where(good, bb, bc), np.where(good, fb, fc)
            edge[sel] = ba
        return b_lo, b_hi

    def band(self, idx, b_prof):
        """Tabulate a narrow band of speeds around a profile (speeds within BAND of it)."""
        v = np.sqrt(np.maximum(b_prof, 0.0))
        vb = np.concatenate([v * (1 - BAND), v * (1 + BAND), v])
        bb = np.minimum(vb * vb, self.bcap)
        self.tabulate(np.tile(idx, 3), bb)

    def passes(self, hi, b_lo, b_hi, b_start, b_end):
        """Backward (controllable sets) and forward passes over points 0..hi.

        Returns (b, a, event): the profile over 0..hi, or up to where it ends, with event None
        or ("stall", i) (no acceleration at i keeps the vehicle on a speed from which the rest
        can be driven: the speed runs out, or it cannot brake enough: ("overspeed", i)),
        ("start", L, U) (the start speed lies outside the controllable set of the first point,
        which spans L to U), ("end", i) (the end speed is not admissible at the last point). Where no speed
        at a point leads on (the set is empty) the backward pass restarts from that point with
        a free end, so the forward pass drives as far as the vehicle can get."""
        B, AMIN, AMAX, FLO, FHI, MONO = self.table.rows(self.ds)
        bl, bh = b_lo.tolist(), b_hi.tolist()
        # the controllable set of each point: a union of intervals (sorted), since with a limit
        # that is not affine (power) the reach b + 2 ds a_max(b) need not grow with b
        K = [None] * (hi + 1)
        if b_end is not None:
            if not (bl[hi] - 1e-9 <= b_end <= bh[hi] + 1e-9):
                return None, None, ("end", hi)
            be = min(max(b_end, bl[hi]), bh[hi])
            K[hi] = [(be, be)]
        else:
            K[hi] = [(bl[hi], bh[hi])]
        left, right = bisect.bisect_left, bisect.bisect_right
        for i in range(hi - 1, -1, -1):
            rb, fl, fh = B[i], FLO[i], FHI[i]
            blo, bhi = bl[i], bh[i]
            klo = left(rb, blo * (1 - 1e-12) - 1e-15)
            khi = right(rb, bhi * (1 + 1e-12) + 1e-15) - 1
            nxt = K[i + 1]
            if MONO[i] and len(nxt) == 1 and khi > klo:
                # both reaches grow with b: the set is one interval, found by bisection
                L, U = nxt[0]
                k = right(fl, U, klo, khi + 1) - 1
                if k < klo:
                    u = None
                elif k >= khi:
                    u = rb[khi]
                else:
                    u = rb[k] + (U - fl[k]) / (fl[k + 1] - fl[k]) * (rb[k + 1] - rb[k])
                k = left(fh, L, klo, khi + 1)
                if k > khi:
                    lw = None
                elif k <= klo:
                    lw = rb[klo]
                else:
                    lw = rb[k - 1] + (L - fh[k - 1]) / (fh[k] - fh[k - 1]) * (rb[k] - rb[k - 1])
                if u is None or lw is None or lw > u + 1e-12:
                    K[i] = [(blo, bhi)]  # nothing from here reaches the end: a free end here
                else:
                    K[i] = [(lw, u)]
                continue
            out = []
            if khi <= klo:                                   # a window of one speed
                for k in range(klo, khi + 1):
                    if any(fl[k] <= U + 1e-12 and fh[k] >= L - 1e-12 for L, U in nxt):
                        out.append((rb[k], rb[k]))
            for k in range(klo, khi):
                b0, b1 = rb[k], rb[k + 1]
                fl0, fl1, fh0, fh1 = fl[k], fl[k + 1], fh[k], fh[k + 1]
                dl, dh = fl1 - fl0, fh1 - fh0
                for L, U in nxt:
                    lo_t, hi_t = 0.0, 1.0
                    # reach from below: b + 2 ds a_min(b) <= U
                    if dl > 0.0:
                        hi_t = min(hi_t, (U - fl0) / dl)
                    elif dl < 0.0:
                        lo_t = max(lo_t, (U - fl0) / dl)
                    elif fl0 > U + 1e-12:
                        continue
                    # and from above: b + 2 ds a_max(b) >= L
                    if dh > 0.0:
                        lo_t = max(lo_t, (L - fh0) / dh)
                    elif dh < 0.0:
                        hi_t = min(hi_t, (L - fh0) / dh)
                    elif fh0 < L - 1e-12:
                        continue
                    if lo_t <= hi_t + 1e-12:
                        out.append((b0 + lo_t * (b1 - b0), b0 + min(hi_t, 1.0) * (b1 - b0)))
            if not out:
                K[i] = [(blo, bhi)]     # nothing from here reaches the end: a free end here
                continue
            out.sort()
            merged = [list(out[0])]
            for lo_, hi_ in out[1:]:
                if lo_ <= merged[-1][1] + 1e-12 * max(1.0, hi_):
                    merged[-1][1] = max(merged[-1][1], hi_)
                else:
                    merged.append([lo_, hi_])
            K[i] = [tuple(m) for m in merged]
        if not any(L - 1e-9 <= b_start <= U + 1e-9 for L, U in K[0]):
            return None, None, ("start", K[0][0][0], K[0][-1][1])
        b = np.zeros(hi + 1)
        a = np.zeros(hi + 1)
        bi = b_start

        def at(row_b, row_v, x):
            k = right(row_b, x)
            if k <= 0:
                return row_v[0]
            if k >= len(row_b):
                return row_v[-1]
            b0, b1 = row_b[k - 1], row_b[k]
            return row_v[k - 1] + (x - b0) / (b1 - b0) * (row_v[k] - row_v[k - 1])

        ds = self.ds
        for i in range(hi):
            d2 = 2.0 * ds[i]
            lo_next = bi + d2 * at(B[i], AMIN[i], bi)
            hi_next = bi + d2 * at(B[i], AMAX[i], bi)
            b[i] = bi
            nxt = None
            for L, U in reversed(K[i + 1]):       # the fastest reachable controllable speed
                if L <= hi_next + 1e-12 and U >= lo_next - 1e-12:
                    nxt = max(min(U, hi_next), L, lo_next, 0.0)
                    break
            if nxt is None:
                if hi_next < K[i + 1][-1][1]:
                    a[i] = (max(hi_next, 0.0) - bi) / d2
                    return b[:i + 1], a[:i + 1], ("stall", i)
                a[i] = (lo_next - bi) / d2
                return b[:i + 1], a[:i + 1], ("overspeed", i)
            a[i] = (nxt - bi) / d2
            bi = nxt
        b[hi] = bi
        a[hi] = min(max(0.0, at(B[hi], AMIN[hi], bi)), at(B[hi], AMAX[hi], bi))
        return b, a, None

    def binding(self, i, b, upper=True):
        """(name, a bound) of the limit that bounds the acceleration at point i and speed b."""
        root, kind, _ = _terms(self, np.array([i]), np.array([b]))
        mask = kind[:, 0] < 0 if upper else kind[:, 0] > 0
        if not mask.any():
            return "accel", self.A if upper else -self.A
        r = np.where(mask, root[:, 0], np.inf if upper else -np.inf)
        k = int(np.argmin(r) if upper else np.argmax(r))
        bound = float(r[k])
        if upper and bound > self.A:
            return "accel", self.A
        if not upper and bound < -self.A:
            return "accel", -self.A
        return self.names[k], bound


def _time_profile(solver, b_lo, b_hi, b_start, b_end, hi):
    """The passes on the first table, then on tables refined around each profile: a band of
    speeds (``BAND``) the first time, the profile's own speeds after that, until the profile
    moves by less than ``PROFILE_TOL`` of the speed cap (at most ``ROUNDS`` refinements). When
    the profile ends early (a stall, or no braking in time) the speed levels of every point are
    halved (``LEVEL_REFINES`` times at most) and it is tried again: between coarse levels the
    interpolated bounds can close a gap that the model leaves open."""
    for attempt in range(LEVEL_REFINES + 1):
        b, a, ev = _refined_passes(solver, b_lo, b_hi, b_start, b_end, hi)
        if ev is None or ev[0] in ("start", "end") or attempt == LEVEL_REFINES:
            return b, a, ev
        solver.finer_levels()
    return b, a, ev   # pragma: no cover


def _refined_passes(solver, b_lo, b_hi, b_start, b_end, hi):
    b, a, ev = solver.passes(hi, b_lo, b_hi, b_start, b_end)
    vcap = math.sqrt(solver.bcap)
    for k in range(ROUNDS):
        if b is None or len(b) < 2:
            break
        idx = np.arange(len(b))
        if k == 0:
            solver.band(idx, b)
        else:
            solver.tabulate(idx, np.minimum(b, solver.bcap))
        b_new, a_new, ev_new = solver.passes(hi, b_lo, b_hi, b_start, b_end)
        m = min(len(b), len(b_new)) if b_new is not None else 0
        moved = (np.max(np.abs(np.sqrt(b_new[:m]) - np.sqrt(b[:m]))) / vcap if m else 0.0)
        same_length = b_new is not None and len(b_new) == len(b)
        b, a, ev = b_new, a_new, ev_new
        solver.rounds += 1
        solver.moves.append(float(moved))
        if moved < PROFILE_TOL and same_length:
            break
    return b, a, ev


# ----------------------------------------------------------------------------------------------
# public API
# ----------------------------------------------------------------------------------------------
def _as_problem(problem_or_parts, geom_start, geom_end, start_speed=None, end_speed=None):
    from ..problem import Goal, Limits, Objective, Pose, Problem, goal_apart_from_start

    if isinstance(problem_or_parts, Problem):
        p = problem_or_parts
        st = Pose(geom_start[0], geom_start[1], geom_start[2],
                  p.start.speed if start_speed is None else start_speed)
        gl = Goal(geom_end[0], geom_end[1], None,
                  p.goal.speed if end_speed is None else end_speed)
        gx, gy = goal_apart_from_start((st.x, st.y), (gl.x, gl.y))    # a closed route
        gl = Goal(gx, gy, None, gl.speed)
        return p.replace(start=st, goal=gl)
    if not isinstance(problem_or_parts, dict):
        raise ValueError("drive_path: problem_or_parts must be a trackopt.Problem or a dict of its "
                         "parts (vehicle, soil, terrain, limits, objective, start_speed, end_speed)")
    parts = dict(problem_or_parts)
    check_keys("drive_path", parts, ("vehicle", "soil", "terrain", "limits", "objective",
                                     "start_speed", "end_speed"), table=False)
    for req in ("vehicle", "soil", "terrain"):
        if req not in parts:
            raise ValueError(f"drive_path: the parts need {req}")
    v0 = parts.get("start_speed", 0.0) if start_speed is None else start_speed
    v1 = parts.get("end_speed") if end_speed is None else end_speed
    obj = parts.get("objective", Objective("time"))
    if isinstance(obj, str):
        obj = Objective(obj)
    gx, gy = goal_apart_from_start(geom_start[:2], geom_end[:2])      # a closed route
    return Problem(parts["vehicle"], parts["soil"], parts["terrain"],
                   Pose(geom_start[0], geom_start[1], geom_start[2], v0), Goal(gx, gy, None, v1),
                   objective=obj, limits=parts.get("limits", Limits()))


def _as_path(path, **kw):
    from ..paths import Path

    if isinstance(path, Path):
        return path
    if isinstance(path, (str, bytes)) or hasattr(path, "__fspath__"):
        from ..io.routes import read_route

        pts, label = read_route(path, terrain=kw.get("terrain"), crs=kw.get("crs"))
        return Path.from_points(pts, smoothing=kw.get("smoothing") or 0.0, n=kw.get("n"),
                                step=kw.get("step"), source=label)
    return Path.from_points(path, smoothing=kw.get("smoothing") or 0.0, n=kw.get("n"),
                            step=kw.get("step"))


def drive_path(problem_or_parts, path, objective=None, *, n=None, step=None, smoothing=None,
               crs=None, start_speed=None, end_speed=None, time_weight=None):
    """The fastest (``objective="time"``), cheapest (``"energy"``) or best weighted
    (``"weighted"``, E + time_weight T) speed profile along a fixed path; a ``DriveResult``.

    problem_or_parts : a ``trackopt.Problem`` (its vehicle, soil, terrain, limits, objective,
        start speed and goal speed; its start and goal positions are replaced by the path's
        ends) or a dict with vehicle, soil, terrain and optionally limits, objective,
        start_speed (m/s, default 0), end_speed (m/s, default free).
    path : a ``trackopt.paths.Path``, an (n, 2) array of planar points (m), or a route file
        (``trackopt.io.routes``: .gpx, .geojson, .csv).
    objective : "time" | "energy" | "weighted" | None (the problem's).
    n, step, smoothing : resampling and spline smoothing (``Path.from_points``) when ``path`` is
        points or a file.
    crs : the coordinates of a route file (``trackopt.io.routes.CRS_KINDS``; None: as the file
        says or implies).
    """
    from ..problem import Objective
    from ..paths import Path

    t0 = time.perf_counter()
    terrain = problem_or_parts.terrain if hasattr(problem_or_parts, "terrain") else \
        (problem_or_parts or {}).get("terrain") if isinstance(problem_or_parts, dict) else None
    if crs is not None and not (isinstance(path, (str, bytes)) or hasattr(path, "__fspath__")):
        raise ValueError(f"drive_path: crs = {crs!r} applies to a route file only, not to points")
    pth = _as_path(path, n=n, step=step, smoothing=smoothing, terrain=terrain, crs=crs)
    if not isinstance(pth, Path):  # pragma: no cover
        raise ValueError("drive_path: path must be a Path, points or a route file")
    problem = _as_problem(problem_or_parts, (pth.x[0], pth.y[0], pth.yaw[0]),
                          (pth.x[-1], pth.y[-1]), start_speed, end_speed)
    if objective is not None or time_weight is not None:
        kind = objective or problem.objective.type
        ob = problem.objective
        tw = ob.time_weight if time_weight is None else time_weight
        problem = problem.replace(objective=Objective(kind, ob.drive_efficiency,
                                                      ob.regen_efficiency, ob.power_sharing,
                                                      tw if kind == "weighted" else ob.time_weight))
    geom = pth.on(problem.terrain)
    t_geom = time.perf_counter() - t0
    return _solve(problem, geom, t0, t_geom)


def _stretch_text(problem, geom, i0, i1):
    """Where and what the path is over points i0..i1: s, x, y, turn radius and slope."""
    s, x, y = geom.s, geom.x, geom.y
    k = int(i0 + np.argmax(np.abs(geom.curvature[i0:i1 + 1])))
    kap = abs(float(geom.curvature[k]))
    slope = math.degrees(float(np.max(geom.slope[i0:i1 + 1])))
    psi = math.degrees(float(geom.heading[k]))
    side = ""
    if slope > 0.5:
        along = abs(abs(psi) - 90.0)
        side = ("side " if along < 30.0 else "")
    turn = (f"the path turns at R = {1.0 / kap:.3g} m" if kap > 1e-3
            else "the path runs straight")
    where = (f"between s = {s[i0]:.4g} and {s[i1]:.4g} m ((x, y) = ({x[i0]:.5g}, {y[i0]:.5g}) to "
             f"({x[i1]:.5g}, {y[i1]:.5g}) m)")
    geo = (f"{turn} on a {slope:.3g}-degree {side}slope (heading {psi:.0f} deg from the fall line)"
           if slope > 0.5 else f"{turn} on level ground")
    return where, geo


def _solve(problem, geom, t0, t_geom):
    lim, veh = problem.limits, problem.vehicle
    n = len(geom.s)
    solver = _Solver(problem, geom)
    idx = np.arange(n)
    stats = dict(points=n, path=geom.path.fit, geometry_time=t_geom, objective=problem.objective.type,
                 path_length=geom.length)

    # the path's own limits: curvature cap, terrain extent, corridor, obstacles
    bad = {}
    kc = lim.curvature_cap(veh)
    kap = _steered_curvature(geom, kc)
    bad["curvature"] = kap > kc * (1 + CURVATURE_TOLERANCE)
    stats["curvature_over_cap"] = float(np.max(kap) / kc)
    inside = problem.terrain.contains(geom.x, geom.y)
    bad["terrain"] = ~np.broadcast_to(np.asarray(inside, bool), (n,))
    for name, m in geometry_margins(problem, geom.x, geom.y).items():
        bad[name] = np.asarray(m) < 0

    levels, phi = solver.first_table(idx)
    b_lo, b_hi = solver.speed_window(idx, levels, phi)
    none_ok = ~np.isfinite(b_hi)
    if none_ok.any():
        # no level fits there: search between the levels before saying no speed does (a window
        # of admissible speeds that excludes V = 0 can lie between two levels)
        extra = solver.search_between_levels(np.nonzero(none_ok)[0])
        if extra.size:
            phi = np.hstack([phi, solver.tabulate(np.repeat(idx, extra.size),
                                                  np.tile(extra, n)).reshape(n, extra.size)])
            levels = np.concatenate([levels, extra])
            order = np.argsort(levels)
            levels, phi = levels[order], phi[:, order]
            b_lo, b_hi = solver.speed_window(idx, levels, phi)
            none_ok = ~np.isfinite(b_hi)
    geo_bad = np.zeros(n, bool)
    for m in bad.values():
        geo_bad |= m
    first_bad = np.nonzero(none_ok | geo_bad)[0]
    b0 = problem.start.speed ** 2
    b_end = None if problem.goal.speed is None else problem.goal.speed ** 2
    why = None
    if first_bad.size:
        i0 = int(first_bad[0])
        # the stretch: the run of bad points from i0
        mask = (none_ok | geo_bad)
        i1 = i0
        while i1 + 1 < n and mask[i1 + 1]:
            i1 += 1
        name = _failing_limit(solver, problem, bad, levels, i0, i1)
        where, geo = _stretch_text(problem, geom, i0, i1)
        if name in bad:
            extra = ""
            if name == "curvature":
                k = float(np.max(kap[i0:i1 + 1]))
                dyaw = np.abs(np.angle(np.exp(1j * np.diff(geom.yaw[max(i0 - 1, 0):i1 + 2]))))
                if dyaw.size and dyaw.max() > 0.5 * math.pi:
                    extra = (f" (the path doubles back there, a cusp: its direction turns by "
                             f"{math.degrees(float(dyaw.max())):.0f} deg between two grid points; "
                             "the vehicle drives forwards only: split the route there)")
                else:
                    extra = (f" (R = {1 / k:.3g} m; the cap allows R >= {1 / kc:.3g} m: smooth "
                             f"the route more, path.smoothing)")
            msg = f"the path breaks {_text(name)} {where}{extra}: {geo}"
        else:
            msg = (f"{_text(name)} fails at every speed searched {where} (0 to "
                   f"{math.sqrt(solver.bcap):.3g} m/s: {LEVELS} levels and the feasibility "
                   f"margin's maximum between each pair, golden-section search): {geo}")
        why = (msg, i0, i1, name)
        hi = i0 - 1
        b_end_part = None
    else:
        hi = n - 1
        b_end_part = b_end
    b = a = None
    if hi >= 1:
        b, a, event = _time_profile(solver, b_lo, b_hi, b0, b_end_part, hi)
        if event is not None:
            # a failure on the way (the stretch, if any, lies beyond it and is said too)
            later = why
            why = _pass_failure(solver, problem, geom, event, b, b_lo, b_hi)
            if later is not None:
                why = (f"{why[0]}; further on, {later[0]}",) + why[1:]
                stats["stretch"] = dict(limit=later[3], s_from=float(geom.s[later[1]]),
                                        s_to=float(geom.s[later[2]]))
    elif why is None:  # pragma: no cover - a path of one point
        why = ("the path has fewer than 2 points", 0, 0, "terrain")
    t_solve = time.perf_counter() - t0
    stats.update(tables=solver.evaluations, table_rounds=solver.rounds,
                 level_refines=solver.level_refines, solve_time=t_solve)
    status = "optimal"
    if why is not None:
        status = "infeasible"
    if b is None:
        b = np.array([b0])
        a = np.array([0.0])
    m = len(b)
    speed_limit = np.sqrt(np.where(np.isfinite(b_hi), b_hi, 0.0))
    if problem.objective.type in ("energy", "weighted") and status == "optimal":
        from .drive_nlp import energy_profile

        b_nlp, a_nlp, nlp_stats = energy_profile(problem, geom, b, a, solver)
        stats.update(nlp_stats)
        if nlp_stats.get("nlp_status") in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
            b, a = b_nlp, a_nlp
        else:
            # IPOPT's last iterate need not satisfy anything: keep the time-optimal profile
            status = "failed"
            why = (f"IPOPT stopped with {nlp_stats.get('nlp_status')} after "
                   f"{nlp_stats.get('nlp_iterations')} iterations on the "
                   f"{problem.objective.type} profile, warm-started from the time-optimal one; "
                   "the result is the time-optimal profile", 0, 0, None)
        stats["solve_time"] = time.perf_counter() - t0
    return _result(problem, geom, b[:m], a[:m], speed_limit, status, why, stats)


def _steered_curvature(geom, kc):
    """|kappa| at each point for the curvature cap: the model's geodesic curvature, or where the
    path's discrete turn (``Path.turn``, per surface metre) exceeds the cap and twice the
    curvature at its points (a cusp or a kink between grid points, which the spline's curvature
    at the points does not see: 0 along a path that doubles back on a line), that turn."""
    k = np.abs(np.asarray(geom.curvature, float))
    kp = np.abs(np.asarray(geom.path.curvature, float))
    turn = geom.path.turn / np.asarray(geom.stretch, float)
    kink = (turn > kc * (1 + CURVATURE_TOLERANCE)) & (turn > 2.0 * kp)
    return np.where(kink, np.maximum(turn, k), k)


def _failing_limit(solver, problem, bad, levels, i0, i1):
    """The name of the limit that fails over points i0..i1 at every speed level (the path's own
    limits first), else the one that fails on most (point, level) pairs."""
    for name, m in bad.items():
        if m[i0:i1 + 1].any():
            return name
    idx = np.arange(i0, i1 + 1)
    ii = np.repeat(idx, len(levels))
    bb = np.tile(levels, len(idx))
    alone = _alone(solver.names, *_terms(solver, ii, bb), solver.A)
    # a limit that alone fails at every level of some point
    counts = {}
    for name, ok in alone.items():
        okp = ok.reshape(len(idx), len(levels))
        counts[name] = int(np.sum(~okp.any(axis=1)))
    name = max(counts, key=lambda k: counts[k])
    if counts[name] > 0:
        return name
    fails = {name: int(np.sum(~ok)) for name, ok in alone.items()}
    return max(fails, key=lambda k: fails[k])


def _pass_failure(solver, problem, geom, event, b, b_lo, b_hi):
    """(message, i0, i1, limit) of a failure of the passes (``_Solver.passes``)."""
    kind = event[0]
    s, x, y = geom.s, geom.x, geom.y
    if kind == "start":
        Lo, Up = event[1], event[2]
        v0 = problem.start.speed
        if v0 * v0 > Up:
            name, _ = solver.binding(0, min(v0 * v0, b_hi[0]), upper=False)
            msg = (f"the start speed {v0:g} m/s is too high: from it the vehicle cannot brake in "
                   f"time within {_text(name)}; at most {math.sqrt(max(Up, 0)):.3g} m/s at the "
                   "first point")
        else:
            name, _ = solver.binding(0, v0 * v0, upper=True)
            msg = (f"the start speed {v0:g} m/s is too low: at least {math.sqrt(Lo):.3g} m/s is "
                   f"needed at the first point ({_text(name)})")
        return (msg, 0, 0, name)
    if kind == "end":
        i = event[1]
        v1 = problem.goal.speed
        lo_v = math.sqrt(max(b_lo[i], 0)) if np.isfinite(b_lo[i]) else math.nan
        msg = (f"the end speed {v1:g} m/s is not admissible at the path's last point "
               f"((x, y) = ({x[i]:.5g}, {y[i]:.5g}) m): {lo_v:.3g} to {math.sqrt(b_hi[i]):.3g} m/s")
        return (msg, i, i, "speed")
    i = event[1]
    bi = float(b[-1]) if b is not None and len(b) else 0.0
    where, geo = _stretch_text(problem, geom, i, min(i + 1, len(s) - 1))
    if kind == "stall":
        name, abound = solver.binding(i, bi, upper=True)
        msg = (f"the vehicle stalls at s = {s[i]:.4g} m ((x, y) = ({x[i]:.5g}, {y[i]:.5g}) m): "
               f"{_text(name)} allows at most a = {abound:.3g} m/s^2 there, and the speed runs "
               f"out before the limits ahead can be met; {geo}")
        ahead = _decelerating_stretch(solver, geom, i, b_lo, b_hi)
        if ahead is not None:
            j0, j1, jname = ahead
            where2, geo2 = _stretch_text(problem, geom, j0, j1)
            msg += (f"; ahead, {_text(jname)} allows only deceleration at every speed {where2} "
                    f"({geo2}), and the vehicle cannot arrive fast enough to coast through")
            return (msg, j0, j1, jname)
    else:
        name, abound = solver.binding(i, bi, upper=False)
        msg = (f"the vehicle cannot brake enough at s = {s[i]:.4g} m ((x, y) = ({x[i]:.5g}, "
               f"{y[i]:.5g}) m): {_text(name)} allows at least a = {abound:.3g} m/s^2 there, and "
               f"the speed ahead exceeds what the limits allow; {geo}")
    return (msg, i, i, name)


def _decelerating_stretch(solver, geom, i, b_lo, b_hi):
    """(j0, j1, limit) of the first run of points from i on where no admissible speed allows
    a >= 0 (the tables' levels), or None."""
    B, _, AMAX, _, _, _ = solver.table.rows(solver.ds)
    n = len(B)
    bad = []
    for j in range(i, n):
        lo, hi = b_lo[j], b_hi[j]
        vals = [am for bb, am in zip(B[j], AMAX[j]) if lo - 1e-12 <= bb <= hi + 1e-12]
        bad.append(bool(vals) and max(vals) < 0.0)
        if len(bad) > 1 and bad[-2] and not bad[-1]:
            break
    if not any(bad):
        return None
    j0 = i + bad.index(True)
    j1 = j0
    while j1 + 1 < i + len(bad) and bad[j1 + 1 - i]:
        j1 += 1
    name, _ = solver.binding(j0, max(b_lo[j0], 0.0), upper=True)
    return j0, j1, name


def _result(problem, geom, b, a, speed_limit, status, why, stats):
    m = len(b)
    v = np.sqrt(np.maximum(b, 0.0))
    ds = np.diff(geom.s[:m])
    with np.errstate(divide="ignore"):
        dt = np.where(v[1:] + v[:-1] > 0, 2.0 * ds / np.maximum(v[1:] + v[:-1], 1e-300), np.inf)
    stopped = ~np.isfinite(dt)
    if stopped.any() and status == "optimal":
        i = int(np.argmax(stopped))
        status = "infeasible"
        where, geo = _stretch_text(problem, geom, i, i + 1)
        why = (f"the vehicle cannot move off {where}: no positive acceleration at rest fits the "
               f"limits ({geo})", i, i + 1, "controllable")
    dt = np.where(np.isfinite(dt), dt, 0.0)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    traj = evaluate_trajectory(problem, t, geom.x[:m], geom.y[:m], geom.yaw[:m], v,
                               geom.curvature[:m], a)
    traj["s"] = geom.s[:m].copy()
    traj["speed_limit"] = speed_limit[:m].copy()
    cum = path_energy(problem, traj, geom, a)
    traj["cumulative_energy"] = cum
    order = ["t", "s"] + [k for k in traj if k not in ("t", "s")]
    traj = {k: traj[k] for k in order}
    energy, duration = float(cum[-1]), float(t[-1])
    stats = dict(stats, return_status=status, iterations=0, intervals=m - 1)
    margins = {k[6:]: v for k, v in traj.items() if k.startswith("limit_")}
    drove = worst_text = ""
    if status != "infeasible" and margins and worst(margins)[0] is not None:
        name, val, i = worst(margins)
        worst_text = (f"worst margin {val:.3g} ({_text(name)}) at s = {traj['s'][i]:.4g} m, "
                      f"(x, y) = ({traj['x'][i]:.5g}, {traj['y'][i]:.5g}) m")
        drove = f"driven in {duration:.4g} s; {worst_text}"
        stats["worst"] = dict(limit=name, margin=float(val), s=float(traj["s"][i]),
                              x=float(traj["x"][i]), y=float(traj["y"][i]))
        if why is None and val < -MARGIN_TOL:
            # the margins are the model's at the final profile: one that breaks a limit (the
            # bounds' fixed Newton steps or IPOPT's tolerance fell short) is no optimum
            status = "failed"
            why = (f"the {problem.objective.type} profile breaks {_text(name)} by {-val:.3g} "
                   f"({LIMIT_UNIT.get(name, 'scaled')}; accepted {MARGIN_TOL:g}) at s = "
                   f"{traj['s'][i]:.4g} m, (x, y) = "
                   f"({traj['x'][i]:.5g}, {traj['y'][i]:.5g}) m", i, i, name)
    kind = "solution"
    if why is None:
        msg = drove
    elif status == "failed":
        # the Result's rule (trackopt.result): a profile that is not the answer gives no duration
        # and no energy (a failed drive printed its 2877 s and 1.7 MJ as answers); its own are
        # kept in stats, as the free-path solve keeps its last iterate's
        msg = why[0] + (f"; {worst_text}" if worst_text and why[3] is None else "")
        stats["duration_last_iterate"] = duration if math.isfinite(duration) else None
        stats["energy_last_iterate"] = energy if math.isfinite(energy) else None
        energy = duration = math.nan
        kind = "last iterate"
    else:
        msg, i0, i1, name = why
        s_all = geom.s
        stats["infeasible"] = dict(limit=name, s_from=float(s_all[i0]), s_to=float(s_all[i1]),
                                   x_from=float(geom.x[i0]), y_from=float(geom.y[i0]),
                                   x_to=float(geom.x[i1]), y_to=float(geom.y[i1]),
                                   profile_to_s=float(traj["s"][-1]))
        if status == "infeasible":
            energy = duration = math.nan
            # not a solution (it said "solution"): the admissible profile up to the stretch
            kind = "partial profile"
    binding = stats.get("worst", {}).get("limit") if why is None or why[3] is None else why[3]
    return DriveResult(status=status, message=msg, energy=energy, duration=duration,
                       trajectory=traj, stats=stats, problem=problem, geometry=geom,
                       binding_limit=binding, trajectory_kind=kind)


def path_energy(problem, traj, geom, a):
    """Cumulative energy (J) along a profile: the objective's drive-model rate (``energy_rate``)
    per metre, rate / V, at both ends of every interval, each evaluated with that interval's
    own acceleration a_i, averaged and times the interval's length (a point's sampled power
    would miss a hard acceleration off a slow point; a point slower than V_FLOOR
    gives its interval the other end's value). ``traj`` holds the model at (b_i, a_i)."""
    m = len(traj["speed"])
    if m < 2:
        return np.zeros(m)
    v = np.asarray(traj["speed"], float)
    ends = evaluate_trajectory(problem, traj["t"][1:], traj["x"][1:], traj["y"][1:],
                               traj["yaw"][1:], v[1:], traj["curvature"][1:], np.asarray(a)[:-1])
    r_left = energy_rate(problem.objective, traj["power_left"][:-1], traj["power_right"][:-1])
    r_right = energy_rate(problem.objective, ends["power_left"], ends["power_right"])
    floor = V_FLOOR
    with np.errstate(divide="ignore", invalid="ignore"):
        e_left = np.where(v[:-1] >= floor, r_left / np.maximum(v[:-1], floor), np.nan)
        e_right = np.where(v[1:] >= floor, r_right / np.maximum(v[1:], floor), np.nan)
    e_left = np.where(np.isnan(e_left), e_right, e_left)
    e_right = np.where(np.isnan(e_right), e_left, e_right)
    e = np.nan_to_num(0.5 * (e_left + e_right))
    ds = np.diff(np.asarray(traj["s"], float))
    return np.concatenate([[0.0], np.cumsum(e * ds)])


@dataclass(frozen=True)
class DriveResult(Result):
    """A ``trackopt.Result`` of ``drive_path``: the trajectory arrays of ``Result`` over the
    path's grid points plus ``s`` (surface arc length, m) and ``speed_limit`` (the highest
    admissible speed at each point, m/s); ``stats`` has the path fit, the infeasible stretch or
    the worst margin, and timings. An infeasible result keeps the profile up to the stretch
    (``trajectory``, ``trajectory_kind`` "partial profile"), with ``energy`` and ``duration``
    NaN; a failed one (a profile that breaks a
    limit, an energy NLP IPOPT did not finish) keeps its profile as ``Result``'s last iterate:
    ``trajectory_kind`` "last iterate", ``energy`` and ``duration`` NaN, the profile's own in
    ``stats`` ``energy_last_iterate`` / ``duration_last_iterate``."""

    geometry: object = None

    def summary(self) -> str:
        st = self.stats
        lines = [f"status: {self.status}: {self.message}"]
        w = st.get("worst", {})
        where = f" ({w.get('limit')} at s = {w.get('s', 0):.4g} m)" if w else ""
        if self.status == "optimal":
            lines.append(f"duration: {self.duration:.4g} s   energy: {self.energy / 1e6:.4g} MJ   "
                         f"worst margin: {self.worst_margin:.3g}{where}")
        elif self.status == "failed":
            lines.append(f"profile (not a solution): duration "
                         f"{format_finite(st.get('duration_last_iterate'), '.4g')} s, worst margin "
                         f"{format_finite(self.worst_margin, '.3g')}{where}; no energy reported")
        else:
            inf = st.get("infeasible", {})
            lines.append(f"profile driven up to s = {inf.get('profile_to_s', 0):.4g} m of "
                         f"{st.get('path_length', 0):.4g} m")
        f = st.get("path", {})
        lines.append(f"path: {f.get('n_points', '?')} points, {st.get('path_length', 0):.4g} m "
                     f"(surface), {st.get('points')} grid points; smoothing {f.get('smoothing', 0):g} m "
                     f"(points within {f.get('max_deviation', 0):.2g} m), tightest radius "
                     f"{f.get('min_radius', math.inf):.3g} m")
        extra = ""
        if "nlp_iterations" in st:
            extra = f"; IPOPT {st.get('nlp_status')}, {st['nlp_iterations']} iterations"
        lines.append(f"solver: fixed-path profile ({self.stats.get('objective')}), "
                     f"{st.get('solve_time', 0):.3g} s{extra}")
        return "\n".join(lines)

    def plot(self, path):
        from ..plots.drive import plot_drive

        return plot_drive(self, path)
