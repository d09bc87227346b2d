"""Track-terrain model: the ground forces on one track from the Janosi-Hanamoto shear stress
integrated over its contact patch (Tang et al. 2017, §2, eqs. 1-12; docs/physics.md).

Track frame: origin at the patch centre, x_t forward, y_t left. The track moves with velocity
(u_t, v_t) and yaw rate omega; its belt runs backwards under the hull at the rim speed
r omega_s. For a patch point (x, y):

* slip velocity of the belt over the ground (eqs. 2-3):
  ``Vx = u_t - y omega - r omega_s``, ``Vy = v_t + x omega``;
* time since the point touched the ground (eq. 4): ``t = (L/2 - x) / (r omega_s)``;
* shear displacement (eqs. 5-6): ``jx = Vx t``,
  ``jy = v_t t + (omega/2) (L^2/4 - x^2) / (r omega_s)``; ``j = sqrt(jx^2 + jy^2)`` (eq. 7);
* shear stress (eqs. 1, 8): ``tau = (c + p(x) tan(phi)) (1 - exp(-j/K))``, directed against the
  slip velocity (angle theta = atan2(Vy, Vx), eq. 9);
* forces (eqs. 10-11) ``Fx = -int tau cos(theta) dA``, ``Fy = -int tau sin(theta) dA`` and the
  moment about the patch centre ``Mz = int (x dFy - y dFx)``. Tang's eq. 12 keeps only the
  ``x dFy`` part; the ``-y dFx`` part (the longitudinal shear varying across the track width in a
  turn) is the rest of the same moment and is kept here (it is 0.1-1 % of Mz for b << L).

Signs: Fx > 0 propels the track forward (the belt slips backwards, Vx < 0), Fy > 0 pushes it to
the left, Mz > 0 turns it counter-clockwise.

Reverse running (r omega_s < 0) enters the belt at the rear; the formulas below use the entry edge
``x_e = (L/2) sgn(r omega_s)``, which gives the same expressions with ``t = (x_e - x)/(r omega_s)``.

Regularisation (``Regularisation``; the model must be finite and smooth for an optimiser at
straight driving, zero slip and standstill):

* ``1/(r omega_s)`` -> ``r omega_s / ((r omega_s)^2 + eps_v^2)`` and ``|r omega_s|`` ->
  ``sqrt((r omega_s)^2 + eps_v^2)``, eps_v = 1e-2 m/s: exact to (eps_v / r omega_s)^2 (1e-6 at
  10 m/s, 1e-4 at 1 m/s); at standstill the contact time is capped at L / (2 eps_v) (225 s for
  Tang's track) instead of infinity.
* the stress direction ``V/|V|`` -> ``V / sqrt(|V|^2 + eps_s^2)`` and ``j`` ->
  ``sqrt(jx^2 + jy^2 + (t eps_s)^2)``, eps_s = 1e-4 m/s. Together they keep the zero-slip
  stiffness exact: near V = 0 in straight running, tau V/|V| -> tau_max (t/K) V, the linear
  law, instead of a cubic that a naive regularisation of either factor alone would give. The
  error is confined to where |V| is within a few eps_s (a line of width ~eps_s/omega around the
  pivot point in a turn) and is below 1e-6 relative on Tang's cases.
* the panel split points (below) divide by omega: ``1/omega`` -> ``omega/(omega^2 + eps_w^2)``,
  eps_w = 1e-6 rad/s. This only moves a quadrature breakpoint (the integral is exact for any
  breakpoint): it never changes the model, only the quadrature accuracy when omega ~ eps_w.

Quadrature: Gauss-Legendre on panels: an entry panel at each end of the patch as wide as the
shear boundary layer (where the exponential of eq. 1 rises, ~K r omega_s / |V| long: 40 mm for
Baladi's clay with K = 0.5 mm, so a uniform rule would miss it), then splits at the pivot line
x0 = -v_t/omega (where Vy changes sign and the lateral stress flips over a width ~|Vx|/omega) and
at the zero-slip line
y0 = (u_t - r omega_s)/omega (where Vx changes sign), each clipped smoothly into the patch, and
at the kinks of the pressure distribution. ``nodes = (nx, ny)`` per panel; the default (10, 3)
reaches 1e-4 relative against a 96 x 24 reference on Tang's and Baladi's cases
(tests/test_track_terrain.py).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .. import _sym as s
from .pressure import Uniform

#: Default Gauss-Legendre nodes per panel (along the track, across it).
DEFAULT_NODES = (10, 3)
#: Width of the entry panels in shear-layer units: the layer where j grows to ENTRY_LAYER K,
#: ENTRY_LAYER K |r omega_s| / |slip velocity|, clipped to [ENTRY_MIN, ENTRY_MAX] L.
ENTRY_LAYER, ENTRY_MIN, ENTRY_MAX = 8.0, 1e-3, 0.2


@dataclass(frozen=True)
class Regularisation:
    """Widths of the regularisation of the track-terrain model (see the module docstring)."""

    rim_speed: float = 1e-2   #: eps_v, m/s: the division by the rim speed r omega_s
    slip: float = 1e-4        #: eps_s, m/s: the direction of the slip velocity
    yaw_rate: float = 1e-6    #: eps_w, rad/s: the location of the quadrature split lines
    clip: float = 1e-3        #: m: the rounding of the clipped split lines at the patch edges

    def __post_init__(self):
        for name in ("rim_speed", "slip", "yaw_rate", "clip"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and v > 0 and math.isfinite(v)):
                raise ValueError(f"Regularisation.{name} = {v!r} is out of range; accepted range (0, inf)")

    def scaled(self, factor: float) -> "Regularisation":
        """All physical widths (rim_speed, slip) multiplied by ``factor`` (for convergence tests)."""
        return Regularisation(self.rim_speed * factor, self.slip * factor, self.yaw_rate, self.clip)


def _gauss(n: int):
    if not (isinstance(n, (int, np.integer)) and 1 <= n <= 200):
        raise ValueError(f"nodes = {n!r} is out of range; accepted: an integer in [1, 200] per panel")
    return np.polynomial.legendre.leggauss(int(n))


def slip_velocity(u_t, v_t, omega, rim_speed, x, y):
    """Slip velocity of the belt over the ground at patch point (x, y), m/s (Tang et al. 2017, eqs. 2-3):
    (Vx, Vy) = (u_t - y omega - r omega_s, v_t + x omega)."""
    return u_t - y * omega - rim_speed, v_t + x * omega


def contact_time(rim_speed, x, length, eps):
    """Time since the patch point x touched the ground, s (Tang et al. 2017, eq. 4, regularised):
    (L/2 |r w| - x r w) / ((r w)^2 + eps^2) = (L/2 - x)/(r w) for r w >> eps (the belt enters at the
    front when driving forward, at the rear in reverse)."""
    den = rim_speed * rim_speed + eps * eps
    return (0.5 * length * s.smooth_abs(rim_speed, eps) - x * rim_speed) / den


def shear_displacement(u_t, v_t, omega, rim_speed, x, y, length, eps):
    """Shear displacement (jx, jy) at patch point (x, y), m (Tang et al. 2017, eqs. 5-6, regularised):
    jx = Vx t, jy = v_t t + (omega/2)(L^2/4 - x^2)/(r w)."""
    t = contact_time(rim_speed, x, length, eps)
    vx, _ = slip_velocity(u_t, v_t, omega, rim_speed, x, y)
    inv = rim_speed / (rim_speed * rim_speed + eps * eps)
    return vx * t, v_t * t + 0.5 * omega * (0.25 * length * length - x * x) * inv, t


def shear_stress_vector(soil, pressure, u_t, v_t, omega, rim_speed, x, y, length, reg):
    """Shear stress (tau_x, tau_y) of the ground on the belt at (x, y), Pa (Tang et al. 2017, eqs. 1, 7-9):
    magnitude (c + p tan(phi))(1 - exp(-j/K)), against the slip velocity."""
    jx, jy, t = shear_displacement(u_t, v_t, omega, rim_speed, x, y, length, reg.rim_speed)
    vx, vy = slip_velocity(u_t, v_t, omega, rim_speed, x, y)
    j = s.sqrt(jx * jx + jy * jy + (t * reg.slip) ** 2)
    vnorm = s.sqrt(vx * vx + vy * vy + reg.slip * reg.slip)
    tau_max = soil.cohesion + pressure * math.tan(soil.friction_angle)
    m = s.expm1(-j / soil.shear_modulus) / vnorm
    # a lateral law may add lateral strength, Pa (trackopt.models.lateral.SideBulldozing)
    lateral = tau_max + getattr(soil, "lateral_strength", 0.0)
    return tau_max * m * vx, lateral * m * vy


def _panels(lo, hi, split, eps):
    """[lo, c] and [c, hi] with c = split smoothly clipped into [lo, hi]."""
    c = s.smooth_clip(split, lo, hi, eps)
    return ((lo, c), (c, hi))


def track_forces(soil, *, u_t, v_t, omega, rim_speed, normal_load, length, width,
                 pressure=None, centroid=0.0, nodes=DEFAULT_NODES, reg=None):
    """Ground forces on one track, by Gauss-Legendre quadrature of the shear stress over the patch
    [-L/2, L/2] x [-b/2, b/2] (Tang et al. 2017, eqs. 10-12).

    Parameters (SI): u_t, v_t (m/s) and omega (rad/s) the motion of the track frame; rim_speed
    r omega_s (m/s); normal_load W (N, enters through a smooth positive part 1 N wide: a lifted
    track carries nothing); length L, width b (m); ``pressure`` a distribution of
    ``trackopt.models.pressure`` (default uniform) with its centre of pressure ``centroid``
    (m ahead of the patch centre, used by the automatic trapezoid); ``nodes`` (nx, ny) per panel;
    ``reg`` a ``Regularisation``.

    Returns ``(Fx, Fy, Mz)``: N, N, N m about the patch centre. Works on floats, numpy arrays
    and CasADi symbols (one expression for all).
    """
    pressure = Uniform() if pressure is None else pressure
    reg = Regularisation() if reg is None else reg
    nx, ny = nodes
    gx, wx = _gauss(nx)
    gy, wy = _gauss(ny)
    L, b = length, width
    W = s.smooth_pos(normal_load, 1.0)
    p_mean = W / (b * L)
    inv_w = omega / (omega * omega + reg.yaw_rate ** 2)
    x0 = -v_t * inv_w
    y0 = (u_t - rim_speed) * inv_w
    # along the track: an entry panel at each end, as wide as the shear boundary layer (the shear
    # displacement reaches ENTRY_LAYER K within it), then the kinks of the pressure distribution,
    # each sub-interval split at the pivot line
    vc = s.sqrt((u_t - rim_speed) ** 2 + v_t * v_t + reg.slip**2)
    layer = ENTRY_LAYER * soil.shear_modulus * s.smooth_abs(rim_speed, reg.rim_speed) / vc
    d = s.smooth_clip(layer, L * ENTRY_MIN, L * ENTRY_MAX, L * ENTRY_MIN)
    inner = [-0.5 * L + d, *sorted(pressure.breakpoints(L)), 0.5 * L - d]
    x_panels = [(-0.5 * L, inner[0]), (inner[-1], 0.5 * L)]
    for lo, hi in zip(inner[:-1], inner[1:]):
        x_panels.extend(_panels(lo, hi, x0, reg.clip))
    y_panels = _panels(-0.5 * b, 0.5 * b, y0, reg.clip)
    Fx = Fy = Mz = 0.0
    for ya, yb in y_panels:
        hy = 0.5 * (yb - ya)
        for yi, wyi in zip(gy, wy):
            y = 0.5 * (ya + yb) + hy * yi
            for xa, xb in x_panels:
                hx = 0.5 * (xb - xa)
                for xi, wxi in zip(gx, wx):
                    x = 0.5 * (xa + xb) + hx * xi
                    p = p_mean * pressure.density(x, L, centroid)
                    tx, ty = shear_stress_vector(soil, p, u_t, v_t, omega, rim_speed, x, y, L, reg)
                    w = wxi * wyi * hx * hy
                    Fx = Fx + w * tx
                    Fy = Fy + w * ty
                    Mz = Mz + w * (x * ty - y * tx)
    return Fx, Fy, Mz


#: Inputs of ``track_forces_function``, in order, with units.
TRACK_INPUTS = (("u_t", "m/s"), ("v_t", "m/s"), ("omega", "rad/s"), ("rim_speed", "m/s"),
                ("normal_load", "N"), ("centroid", "m"))


@functools.lru_cache(maxsize=128)
def track_forces_function(soil, length, width, pressure=None, nodes=DEFAULT_NODES, reg=None):
    """``track_forces`` compiled once into an SX ``casadi.Function``
    (u_t, v_t, omega, rim_speed, normal_load, centroid) -> (Fx, Fy, Mz); cached. Calling it on SX
    symbols inlines the expression (so a vehicle model built from it stays one SX graph)."""
    syms = [ca.SX.sym(n) for n, _ in TRACK_INPUTS]
    Fx, Fy, Mz = track_forces(soil, u_t=syms[0], v_t=syms[1], omega=syms[2], rim_speed=syms[3],
                              normal_load=syms[4], centroid=syms[5], length=length, width=width,
                              pressure=pressure, nodes=tuple(nodes), reg=reg)
    return ca.Function("track_forces", syms, [Fx, Fy, Mz], [n for n, _ in TRACK_INPUTS],
                       ["Fx", "Fy", "Mz"])
