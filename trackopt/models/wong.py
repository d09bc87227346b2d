"""The lateral-resistance coefficient mu_t from Wong's general theory of skid steering
(Al-Milli et al. 2007, §III, eqs. 11-29, after Wong, *Theory of Ground Vehicles*, 3rd ed., §7.3.3).

A steady left turn of the CG at speed V on radius R' = 1/kappa about a turn centre O that lies a
distance s0 ahead of the CG and R'' = sqrt(R'^2 - s0^2) to its left. A ground-contact element of
a track enters the patch at its front (at its rear when that sprocket turns backwards), travels
along it with the track speed r omega relative to the hull, and slides over the ground with the
velocity of the hull point it is at minus r omega. Its shear displacement is the distance it has
travelled over the ground since it touched down (eqs. 11-16); the shear stress
(Janosi-Hanamoto) opposes its sliding velocity (eqs. 25-28). Integrating over both patches
(eqs. 17-24) gives the longitudinal thrusts, the lateral forces and their moments; three
equilibrium conditions (longitudinal, lateral, yaw, with the motion resistance, the centrifugal
force and the lateral load transfer of eqs. 6-8) fix the three unknowns s0, omega_o, omega_i.
Finally mu_t is the coefficient that makes the simple model's moment of turning resistance
(eq. 5) equal the general theory's moment (eq. 29); solving eq. 5 for mu_t,

    mu_t = m/2 + sqrt(m^2/4 + (a_y/g)^2),   m = 4 M_r / (W l).

Formulation (our own, equivalent to eqs. 11-16; written in the hull frame, x forward, y left):
with d = (x - s0, y - R'') the element's position relative to O and theta = Omega t the angle the
hull turned since touchdown at x_e (t = (x_e - x) / (r omega)), the displacement is
j = d - Rot(-theta) d(x_e). It is written with rho = Omega (R'' - y) / V so that it stays exact
as kappa -> 0 (no R'' ~ 1/kappa is formed):

    j_x = (x - s0) - (x_e - s0) cos(theta) + rho sin(theta) / kappa
    j_y = -2 rho sin^2(theta / 2) / kappa + (x_e - s0) sin(theta).

Choices, stated:

* Shear law: ``shear="friction"`` (default) is eqs. 17-24 as printed, tau = mu sigma (1 -
  exp(-j/K)) with the track-ground friction coefficient ``soil.coulomb_friction`` (0.4 for
  ``dry_sand``, Al-Milli et al. (2007), Fig. 6); ``shear="mohr_coulomb"`` uses tau = (c + sigma tan(phi))
  (1 - exp(-j/K)), the soil's own strength (docs/physics.md).
* Normal pressure uniform on each track, sigma = W_side / (b l), with the lateral load transfer of
  eqs. 6-7 (h/B) W a_y / g. Motion resistance per track: the model's own (rolling + compaction +
  bulldozing, ``terramechanics``), acting along the track.
* Moment of eq. 29: ``moment="turn_centre"`` (default) sums the lateral-shear moments about the
  points O1, O2 of each track abreast of the turn centre, as eqs. 23-24 and 29 print it.
  ``moment="cg"`` takes the lateral-shear moment about the CG instead, which is the quantity
  eq. 5 actually is (eq. 5 = moment about O' minus the centrifugal moment W a_y s0 / g); with it
  the steady-state model's steering couple Mr / B equals the general theory's yaw balance. The
  two agree at low speed and differ by W a_y s0 / g, which makes the printed one grow with speed
  (up to ~2.4 mu at the sliding limit).
* Quadrature: Gauss-Legendre, the patch split at the turn-centre line x = s0 (where the lateral
  sliding velocity changes sign), ``nodes = (n_x per panel, n_y across the width)``.
* A track element whose sprocket is (almost) at rest would have rotated with the hull for an
  unbounded time: theta is capped at pi (the displacement is then saturated anyway, j >> K).

What the CasADi model sees: ``WongLateral.build`` solves the theory on a (speed, |kappa|) grid by
continuation in kappa at each speed (scipy ``root``, exact CasADi Jacobian) and tabulates
mu_t / |kappa|, which is finite at kappa -> 0 (mu_t ~ |kappa| when the turn is gentle, as in the
empirical law), then ``mu`` evaluates ``|kappa| * B-spline(speed, |kappa|)`` for numbers, numpy
arrays and CasADi SX/MX. Where the theory has no steady solution (the demand a_y/g exceeds what
the tracks can hold sideways: high speed, small radius) the table holds the
last converged mu_t at that speed (a plateau: no new physics is invented there; the
steady-state model's side-slide margin is what flags such turns), and ``feasible`` marks these
nodes.
Inputs outside the grid are clipped to it (speed to [0, V_max], |kappa| to [0, kappa_max]).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .. import _sym as s
from ..constants import GRAVITY, LOAD_EPS
from . import terramechanics as tm

SHEAR_LAWS = ("friction", "mohr_coulomb")
MOMENT_REFERENCES = ("turn_centre", "cg")

#: Default grid: speeds (m/s) and turning radii (m) where the theory is solved.
DEFAULT_SPEEDS = (0.0, 0.0447, 0.5, 1.0, 1.5, 2.235, 3.0, 3.5, 4.47, 5.25, 6.25, 7.5, 9.0)
#: |kappa| grid: 0, then log-spaced from R = 20 km down to R_min (set from the tread).
_N_RADII = 44
_R_MAX = 2.0e4

_SQRT_TINY = 1e-24
#: Curvature at which "straight driving" (the kappa = 0 node) is solved, 1/m (R = 100 km: deep in
#: the linear range of the shear law, where mu_t / kappa has reached its limit to < 1e-3).
_KAPPA_STRAIGHT = 1e-5
#: Largest |s0| / (l/2) accepted as a steady solution: the turn centre inside the patch (Baladi & Rohani 1981,
#: criterion b, docs/physics.md). Past it the solutions' mu_t from eq. 29 grows without physical bound.
_OFFSET_MAX = 1.0   # inside square roots of sums of squares (unit-free, values ~1e-3..1)


@dataclass(frozen=True)
class WongTurn:
    """One steady turn solved by the general theory (all SI; left turn, so outer = right).

    ``F_outer``/``F_inner`` are the longitudinal shear forces (thrusts) of eqs. 17-18, N;
    ``lateral_outer``/``lateral_inner`` the lateral ones of eqs. 19-20, N; ``moment_cg`` and
    ``moment_turn_centre`` the lateral-shear moments about the CG and about O1/O2, N m;
    ``mu_t`` from eq. 29 with the chosen reference; ``residual`` the largest scaled
    equilibrium residual; ``converged`` whether the root solver met its tolerance.
    """

    speed: float
    curvature: float
    offset: float
    sprocket_speed_outer: float
    sprocket_speed_inner: float
    slip_outer: float
    slip_inner: float
    F_outer: float
    F_inner: float
    lateral_outer: float
    lateral_inner: float
    moment_cg: float
    moment_turn_centre: float
    mu_t: float
    residual: float
    converged: bool
    unknowns: tuple = field(repr=False, default=())


def mu_from_moment(moment, weight, contact_length, lateral_accel_g):
    """Lateral coefficient that makes Al-Milli et al. (2007), eq. 5 give ``moment``, - (eq. 29 solved for mu_t):
    M = (mu W l / 4)(1 - (a_y/(mu g))^2)  =>  mu = m/2 + sqrt(m^2/4 + (a_y/g)^2), m = 4M/(W l).
    ``moment`` in N m, ``weight`` W in N, ``contact_length`` l in m, ``lateral_accel_g`` a_y/g."""
    m = 4.0 * moment / (weight * contact_length)
    return 0.5 * m + s.sqrt(0.25 * m * m + lateral_accel_g * lateral_accel_g)


def _check_choice(name, value, accepted):
    if value not in accepted:
        raise ValueError(f"{name} = {value!r} is not accepted; accepted: {', '.join(accepted)}")


def _equilibrium_function(vehicle, soil, shear, nodes):
    """casadi.Function (z, p) -> (residual[3], outputs[7]) of the general theory.

    z = (s0 / (l/2), e_outer, e_inner): the offset and each track's slip velocity per unit CG
    speed (r omega / V = rho_track + e). p = (kappa, a_y / g, W_outer, W_inner, R_outer, R_inner)
    (1/m, -, N, N, N, N). Residuals: longitudinal and lateral force / W, yaw moment / (W l), the
    latter two divided by min(1, kappa l) so all three rows have similar size at every kappa.
    outputs = (F_long_o, F_long_i, F_lat_o, F_lat_i, M_cg, M_turn_centre, rim_o, rim_i) with the
    rim speeds per unit V.
    """
    nx, ny = nodes
    gx, wx = np.polynomial.legendre.leggauss(nx)
    gy, wy = np.polynomial.legendre.leggauss(ny)
    l, b, B = vehicle.contact_length, vehicle.track_width, vehicle.tread
    G, m = vehicle.weight, vehicle.mass
    x_lo, x_hi = -0.5 * l - vehicle.cg_offset, 0.5 * l - vehicle.cg_offset
    K = soil.shear_modulus

    z = ca.SX.sym("z", 3)
    p = ca.SX.sym("p", 6)
    kappa, ayg = p[0], p[1]
    s0 = z[0] * 0.5 * l
    root = ca.sqrt(1.0 - s0 * s0 * kappa * kappa)    # R'' / R' = cos(beta)

    def track(y_c, e, W):
        sigma = W / (b * l)
        if shear == "friction":
            tau_max = soil.coulomb_friction * sigma
        else:
            tau_max = soil.cohesion + sigma * math.tan(soil.friction_angle)
        rim = root - kappa * y_c + e                   # r omega / V
        forward = rim >= 0
        x_e = ca.if_else(forward, x_hi, x_lo)
        rim_abs = ca.fmax(ca.fabs(rim), 1e-9)
        F_long = F_lat = M_cg = M_o = M_z = 0
        split = ca.fmin(ca.fmax(s0, x_lo), x_hi)          # the pivot line, clipped to the patch
        for a, c in ((x_lo, split), (split, x_hi)):       # two panels, split at the pivot line
            half = 0.5 * (c - a)
            for xi, wxi in zip(gx, wx):
                x = a + half * (xi + 1.0)
                for eta, wyi in zip(gy, wy):
                    dy = 0.5 * b * eta
                    y = y_c + dy
                    w = wxi * wyi * half * 0.5 * b
                    rho = root - kappa * y                 # hull point's forward speed / V
                    theta = ca.fmin(kappa * ca.fabs(x_e - x) / rim_abs, math.pi)
                    jx = (x - s0) - (x_e - s0) * ca.cos(theta) + rho * ca.sin(theta) / kappa
                    jy = -2.0 * rho * ca.sin(0.5 * theta) ** 2 / kappa + (x_e - s0) * ca.sin(theta)
                    jmag = ca.sqrt(jx * jx + jy * jy + _SQRT_TINY * K * K)
                    tau = -tau_max * ca.expm1(-jmag / K)
                    vx = -kappa * dy - e                   # sliding velocity / V
                    vy = kappa * (x - s0)
                    vmag = ca.sqrt(vx * vx + vy * vy + _SQRT_TINY)
                    fx = -tau * vx / vmag * w
                    fy = -tau * vy / vmag * w
                    F_long += fx
                    F_lat += fy
                    M_cg += -x * fy                        # resisting lateral moment about CG
                    M_o += -(x - s0) * fy                  # ... about O1/O2 (eqs. 23-24)
                    M_z += x * fy - y * fx                 # total shear yaw moment about CG
        return F_long, F_lat, M_cg, M_o, M_z, rim

    W_o, W_i, R_o, R_i = p[2], p[3], p[4], p[5]
    Fo, Lo, Mco, Moo, Mzo, rim_o = track(-0.5 * B, z[1], W_o)
    Fi, Li, Mci, Moi, Mzi, rim_i = track(0.5 * B, z[2], W_i)
    Mz = Mzo + Mzi
    scale = ca.fmin(1.0, kappa * l)
    res_x = (Fo + Fi - R_o - R_i - m * GRAVITY * ayg * kappa * s0) / G
    res_y = (Lo + Li - G * ayg * root) / (G * scale)
    # yaw about the CG: shear moments plus the motion resistances (-R at y = -/+ B/2)
    res_m = (Mz - 0.5 * B * R_o + 0.5 * B * R_i) / (G * l * scale)
    return ca.Function("wong_equilibrium", [z, p],
                       [ca.vertcat(res_x, res_y, res_m),
                        ca.vertcat(Fo, Fi, Lo, Li, Mco + Mci, Moo + Moi, rim_o, rim_i)])


class _Solver:
    """Numeric steady-turn solver of the general theory for one vehicle/soil (not hashable)."""

    def __init__(self, vehicle, soil, shear, moment, nodes):
        self.vehicle, self.soil, self.shear, self.moment = vehicle, soil, shear, moment
        self.f = _equilibrium_function(vehicle, soil, shear, nodes)
        zs = ca.SX.sym("z", 3)
        ps = ca.SX.sym("p", 6)
        r, _ = self.f(zs, ps)
        self.fj = ca.Function("wong_fj", [zs, ps], [r, ca.jacobian(r, zs)])

    def params(self, speed, curvature):
        v = self.vehicle
        G = v.weight
        ayg = speed * speed * curvature / GRAVITY
        W_o = 0.5 * G + (v.cg_height / v.tread) * G * ayg
        W_i = 0.5 * G - (v.cg_height / v.tread) * G * ayg
        load_eps = LOAD_EPS * G

        def own(W):
            return float(tm.rolling_resistance(self.soil, W, speed)
                         + tm.compaction_resistance(self.soil, W, v.contact_length, v.track_width, load_eps)
                         + tm.bulldozing_resistance(self.soil, W, v.contact_length, v.track_width, load_eps))

        return np.array([curvature, ayg, W_o, W_i, own(W_o), own(W_i)]), ayg

    def guess(self, speed, curvature):
        """A start for the smallest curvature: straight-driving slip for the motion resistance,
        offset from the simple model with the empirical law."""
        v, soil = self.vehicle, self.soil
        p, ayg = self.params(speed, curvature)
        i0 = float(tm.slip_for_thrust(soil, p[4], p[2], v.contact_length, v.track_width))
        e0 = i0 / max(1.0 - i0, 1e-3)
        return np.array([0.0, e0, e0])

    def solve(self, speed, curvature, z0=None, tol=1e-8):
        from scipy.optimize import root

        p, ayg = self.params(speed, curvature)
        if z0 is None:
            z0 = self.guess(speed, curvature)

        def fun(z):
            r, J = self.fj(z, p)
            return np.asarray(r).ravel(), np.asarray(J)

        sol = root(fun, np.asarray(z0, float), jac=True, method="hybr", options={"xtol": 1e-12})
        z = sol.x
        r = fun(z)[0]
        resid = float(np.max(np.abs(r)))
        ok = bool(np.all(np.isfinite(r)) and resid < tol and abs(z[0]) < _OFFSET_MAX)
        return self._turn(speed, curvature, z, p, ayg, resid, ok)

    def _turn(self, speed, curvature, z, p, ayg, resid, ok):
        v = self.vehicle
        _, out = self.f(z, p)
        out = np.asarray(out).ravel()
        Fo, Fi, Lo, Li, Mcg, Mo, rim_o, rim_i = out
        M = Mo if self.moment == "turn_centre" else Mcg
        mu = float(mu_from_moment(M, v.weight, v.contact_length, ayg))
        rho_o = rim_o - z[1]
        rho_i = rim_i - z[2]

        def slip(rho, rim):
            return float(1.0 - rho / rim) if abs(rim) > 1e-12 else 1.0

        return WongTurn(
            speed=float(speed), curvature=float(curvature), offset=float(z[0] * 0.5 * v.contact_length),
            sprocket_speed_outer=float(speed * rim_o / v.sprocket_radius),
            sprocket_speed_inner=float(speed * rim_i / v.sprocket_radius),
            slip_outer=slip(rho_o, rim_o), slip_inner=slip(rho_i, rim_i),
            F_outer=float(Fo), F_inner=float(Fi), lateral_outer=float(Lo), lateral_inner=float(Li),
            moment_cg=float(Mcg), moment_turn_centre=float(Mo), mu_t=mu, residual=resid,
            converged=ok, unknowns=tuple(float(t) for t in z))

    def sweep(self, speed, curvatures, substeps=6):
        """Continuation in kappa (ascending) at one speed; when a step fails it is retried in
        ``substeps`` geometric sub-steps from the last converged point; the first failure after
        that marks the feasibility boundary: that entry and all later ones are None."""
        out, last = [], None
        for k in curvatures:
            if out and out[-1] is None:
                out.append(None)
                continue
            t = self.solve(speed, k, z0=None if last is None else last.unknowns)
            if not t.converged and last is not None:
                t = None
                z = last.unknowns
                for km in np.geomspace(last.curvature, k, substeps + 1)[1:]:
                    t = self.solve(speed, km, z0=z)
                    if not t.converged:
                        t = None
                        break
                    z = t.unknowns
            if t is None or not t.converged:
                out.append(None)
                continue
            last = t
            out.append(t)
        return out


@functools.lru_cache(maxsize=16)
def _solver(vehicle, soil, shear, moment, nodes):
    return _Solver(vehicle, soil, shear, moment, nodes)


@dataclass(frozen=True)
class WongLateral:
    """Lateral model mu_t(V, |kappa|) from Wong's general theory, tabulated and B-spline
    interpolated; plugs into ``steady_state(..., lateral=...)`` and ``steady_state_function``.

    Build it with ``WongLateral.build(vehicle, soil)``; the instance is frozen and hashable (its
    table is tuples), so ``steady_state_function(vehicle, soil, lateral)`` caches it.

    Examples
    --------
    >>> import trackopt
    >>> kar, sand = trackopt.vehicles["kar"], trackopt.soils["dry_sand"]
    >>> wong = trackopt.WongLateral.build(kar, sand, speeds=(0.0, 2.0), radii=(5.0, 50.0))
    >>> r = trackopt.steady_state(kar, sand, slope=0.0, heading=0.0, speed=1.0,
    ...                           curvature=1 / 20, lateral=wong)
    >>> bool(r.F_right > r.F_left)
    True
    """

    vehicle: object
    soil: object
    speeds: tuple
    curvatures: tuple
    #: mu_t / |kappa| (m) on the grid, speeds x curvatures, row-major.
    table: tuple
    #: True where the theory converged (False: past the boundary, the last mu_t held).
    feasible: tuple
    shear: str = "friction"
    moment: str = "turn_centre"
    nodes: tuple = (12, 3)

    @classmethod
    def build(cls, vehicle, soil, speeds=DEFAULT_SPEEDS, radii=None, *, shear="friction",
              moment="turn_centre", nodes=(12, 3)) -> "WongLateral":
        """Solve the general theory on a grid and tabulate mu_t / |kappa|.

        ``speeds`` (m/s, >= 0, at least 2 distinct) and ``radii`` (m, > 0; default 44 radii
        log-spaced from 20 km down to max(B/2 + b, 1 m)); curvature 0 is always added (solved at
        R = 100 km, in the linear range of the shear law). ``shear`` in ``SHEAR_LAWS``,
        ``moment`` in ``MOMENT_REFERENCES``, ``nodes`` = Gauss points (per panel along, across).
        The interpolant is a cubic B-spline (C2) when each grid dimension has >= 4 nodes; a
        coarser grid gets a lower degree (2 speeds: linear in speed, only C0 across nodes).
        """
        _check_choice("shear", shear, SHEAR_LAWS)
        _check_choice("moment", moment, MOMENT_REFERENCES)
        sp = np.unique(np.asarray(speeds, dtype=float))
        if sp.size < 2 or not np.all(np.isfinite(sp)) or sp[0] < 0:
            raise ValueError(f"speeds = {tuple(speeds)!r}: need at least 2 distinct finite speeds "
                             ">= 0 m/s")
        if radii is None:
            r_min = max(0.5 * vehicle.tread + vehicle.track_width, 1.0)
            radii = np.geomspace(_R_MAX, r_min, _N_RADII)
        r = np.asarray(radii, dtype=float)
        if r.size < 1 or not np.all(np.isfinite(r)) or np.any(r <= 0):
            raise ValueError(f"radii = {tuple(np.ravel(radii))!r}: need finite radii > 0 m")
        nodes = tuple(int(n) for n in nodes)
        if len(nodes) != 2 or min(nodes) < 1:
            raise ValueError(f"nodes = {nodes!r}: need (n_x >= 1, n_y >= 1)")
        ks = np.unique(np.concatenate([[0.0], 1.0 / r]))
        solver = _solver(vehicle, soil, shear, moment, nodes)
        solve_k = ks.copy()
        solve_k[0] = _KAPPA_STRAIGHT
        table = np.empty((sp.size, ks.size))
        ok = np.zeros((sp.size, ks.size), dtype=bool)
        for a, v in enumerate(sp):
            turns = solver.sweep(v, solve_k)
            held = None
            for c, (k, t) in enumerate(zip(solve_k, turns)):
                if t is not None:
                    held = t.mu_t
                    table[a, c] = t.mu_t / k
                    ok[a, c] = True
                elif held is not None:
                    table[a, c] = held / ks[c]          # past the boundary: mu_t held
            if not ok[a, 0]:
                raise ValueError(f"the general theory did not converge for straight driving at "
                                 f"speed {v:g} m/s ({vehicle.name} on {soil.name})")
        return cls(vehicle=vehicle, soil=soil, speeds=tuple(sp.tolist()), curvatures=tuple(ks.tolist()),
                   table=tuple(table.ravel().tolist()), feasible=tuple(ok.ravel().tolist()),
                   shear=shear, moment=moment, nodes=nodes)

    # -- evaluation -------------------------------------------------------------------------
    @functools.cached_property
    def _interpolant(self) -> ca.Function:
        ns, nk = len(self.speeds), len(self.curvatures)
        vals = np.asarray(self.table).reshape(ns, nk)
        # casadi wants the first grid dimension fastest (Fortran order)
        # cubic where the grid allows it (a cubic B-spline needs 4 nodes per dimension)
        degree = [min(3, ns - 1), min(3, nk - 1)]
        return ca.interpolant("wong_mu_over_kappa", "bspline", [list(self.speeds), list(self.curvatures)],
                              vals.ravel(order="F").tolist(), {"degree": degree})

    @property
    def speed_max(self) -> float:
        return self.speeds[-1]

    @property
    def curvature_max(self) -> float:
        return self.curvatures[-1]

    def mu(self, speed, curvature_abs):
        """mu_t at CG speed V (m/s) and |kappa| (1/m), - ; numbers, numpy arrays or CasADi SX/MX.

        |kappa| * spline(V, |kappa|) with V clipped to [0, V_max] and |kappa| to [0, kappa_max]
        (beyond kappa_max mu_t is held at its value there)."""
        f = self._interpolant
        if s.is_symbolic(speed, curvature_abs):
            v = ca.fmin(ca.fmax(speed, 0.0), self.speed_max)
            k = ca.fmin(ca.fmax(curvature_abs, 0.0), self.curvature_max)
            return k * f(ca.vertcat(v, k))
        v, kabs = np.broadcast_arrays(np.asarray(speed, float), np.asarray(curvature_abs, float))
        vc = np.clip(v, 0.0, self.speed_max)
        kc = np.clip(kabs, 0.0, self.curvature_max)
        flat = np.vstack([vc.ravel(), kc.ravel()])
        if flat.shape[1] == 0:
            return np.zeros(v.shape)
        g = np.asarray(f.map(flat.shape[1])(flat)).ravel()
        out = (kc.ravel() * g).reshape(v.shape)
        return out if out.ndim else float(out)

    # -- direct solve (for checks and plots) -------------------------------------------------
    def solve(self, speed, curvature) -> WongTurn:
        """Solve the general theory directly at one (V, |kappa|) (continuation from straight
        driving at that speed). ``converged`` is False where it has no steady solution."""
        solver = _solver(self.vehicle, self.soil, self.shear, self.moment, self.nodes)
        k = abs(float(curvature))
        k = max(k, _KAPPA_STRAIGHT)
        ks = np.geomspace(_KAPPA_STRAIGHT, k, 12) if k > _KAPPA_STRAIGHT else np.array([k])
        turns = solver.sweep(float(speed), ks)
        last = turns[-1]
        if last is None:
            z = None
            for t in turns:
                if t is not None:
                    z = t.unknowns
            return solver.solve(float(speed), k, z0=z)
        return last

    @property
    def feasible_grid(self) -> np.ndarray:
        """Boolean array (speeds x curvatures): where the theory converged."""
        return np.asarray(self.feasible).reshape(len(self.speeds), len(self.curvatures))

    @property
    def mu_grid(self) -> np.ndarray:
        """mu_t on the grid (speeds x curvatures)."""
        g = np.asarray(self.table).reshape(len(self.speeds), len(self.curvatures))
        return g * np.asarray(self.curvatures)[None, :]
