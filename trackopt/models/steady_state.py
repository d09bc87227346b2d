"""The quasi-steady turning model of a tracked vehicle on a slope (docs/physics.md; Milićević &
Blagojević 2023, §4-5, Al-Milli et al. 2007, §II): heading, speed, curvature and acceleration ->
left/right track forces, normal loads, Fmax, slips, sprocket speeds, torques, powers and the
margin of every traversability limit.

Conventions (docs/conventions.md): slope alpha in [0, pi/2); heading psi on the slope from the uphill fall
line, counter-clockwise seen from above (psi = 0 climbs, psi = +pi/2 has the downhill side on the
left); curvature kappa = 1/R > 0 for a left turn; speed V >= 0 of the CG; forces positive forward.

One formula, three uses: ``steady_state_expressions`` works on numpy arrays and on CasADi symbols;
``steady_state`` evaluates it on broadcast arrays and wraps the result; ``steady_state_function``
compiles it once into a ``casadi.Function`` for optimisers.

Regularisation (all widths in ``trackopt.constants``):

* ``|kappa|`` -> sqrt(kappa^2 + eps_k^2) inside mu, and sgn(kappa) -> kappa / sqrt(kappa^2 + eps_k^2),
  eps_k = 1e-4 1/m (R = 10 km). The steering couple sgn(kappa) Mr is then exactly proportional to
  kappa near straight driving (mu ~ |kappa|), finite and smooth through kappa = 0; the couple is
  within 1e-4 relative of the unregularised model for R < 1 km, mu itself within 5e-3 at R = 1 km
  and 5e-4 at R = 300 m (eps_k^2 / (2 kappa^2) plus the eq. 19 denominator).
* Where the turn centre leaves the contact patch (|q| >= mu cos(alpha): side slope, or a turn at
  speed), Milićević & Blagojević (2023), eq. 24 would turn negative: the moment is taken as
  mu G cos(alpha) l / 4 * pos(1 - r^2), r = q / (mu cos(alpha)), with pos a smooth positive part
  1e-2 wide, so Mr -> 0 smoothly (the vehicle crabs, docs/physics.md) and equals eq. 24 to
  eps^2 / (4 (1 - r^2)) inside the patch (2.5e-5 at r = 0, 1.3e-4 at r = 0.9). The width is a
  trade: every turn on a side slope passes |r| = 1, and at 1e-3 the Hessian there reached ~3e3.
  The offset s0 = (l/2) sgn(kappa) clip(r) stays in the patch [-l/2, l/2] (clip smooth
  over 1e-3); when crabbing straight across a side slope it goes from -l/2 to +l/2 over |kappa| ~ eps_k.
  The reported ``turning_moment`` is sgn(kappa)^2 Mr (smooth, 0 when driving straight, Mr for
  |kappa| >> eps_k); the forces use the couple sgn(kappa) Mr / B.
* The margins take |F| and |q| as sqrt(x^2 + eps^2) with eps = 1e-6 (of G): smooth where a track
  force or the lateral demand crosses zero, and conservative by at most 1e-6.
* The sign of each track's ground speed (which decides driving vs braking slip) is smoothed over
  1 mm/s, so standstill is smooth: slip and sprocket speed go to 0 there.
* Sprocket power F V / (1 - i) grows without bound as a track approaches 100 % slip (F -> Fmax):
  that is the model's physics, and it keeps energy optima off the traction limit itself.
* ``turning_moment`` and ``offset`` have very large second derivatives near kappa = 0 (they
  switch over eps_k); the forces do not. Do not use those two outputs as optimisation constraints.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, fields

import casadi as ca
import numpy as np

from .. import _sym as s
from ..constants import (AIR_DENSITY, CURVATURE_EPS, GRAVITY, LOAD_EPS, MARGIN_EPS, PIVOT_EPS,
                         SPEED_EPS)
from ..presets import as_soil, as_vehicle
from . import terramechanics as tm
from .lateral import EmpiricalLateral

#: Inputs of the model, in order, with units.
INPUTS = (("slope", "rad"), ("heading", "rad"), ("speed", "m/s"), ("curvature", "1/m"),
          ("accel", "m/s^2"))

#: Outputs of the model, in order, with units and meaning.
OUTPUTS = (
    ("F_left", "N", "longitudinal ground force on the left track (+ propulsive, - braking)"),
    ("F_right", "N", "longitudinal ground force on the right track"),
    ("W_left", "N", "normal load on the left track"),
    ("W_right", "N", "normal load on the right track"),
    ("Fmax_left", "N", "maximum tractive effort of the left track (Al-Milli et al. 2007, eq. 31)"),
    ("Fmax_right", "N", "maximum tractive effort of the right track"),
    ("R_left", "N", "the left track's own motion resistance (rolling + compaction + bulldozing)"),
    ("R_right", "N", "the right track's own motion resistance"),
    ("shared_resistance", "N", "grade + inertia + aero + longitudinal centrifugal, whole vehicle"),
    ("turning_moment", "N m", "moment of turning resistance Mr (Milićević & Blagojević 2023, eq. 24), >= 0"),
    ("offset", "m", "turn-centre offset s0 ahead of the CG, clipped to the patch"),
    ("mu", "-", "lateral-resistance coefficient"),
    ("lateral_demand", "-", "q = V^2 kappa / g - sin(alpha) sin(psi): lateral ground force / G"),
    ("speed_left", "m/s", "ground speed of the left track V (1 - kappa B / 2)"),
    ("speed_right", "m/s", "ground speed of the right track V (1 + kappa B / 2)"),
    ("slip_left", "-", "slip (>0) or skid (<0) of the left track from the thrust-slip law"),
    ("slip_right", "-", "slip or skid of the right track"),
    ("sprocket_speed_left", "rad/s", "sprocket angular speed of the left track"),
    ("sprocket_speed_right", "rad/s", "sprocket angular speed of the right track"),
    ("torque_left", "N m", "sprocket torque of the left track F r"),
    ("torque_right", "N m", "sprocket torque of the right track"),
    ("power_left", "W", "sprocket power of the left track F r omega (+ drawn, - regenerated)"),
    ("power_right", "W", "sprocket power of the right track"),
    ("traction_margin_left", "-", "(Fmax - |F|) / G for the left track; < 0: it spins or slides"),
    ("traction_margin_right", "-", "(Fmax - |F|) / G for the right track"),
    ("side_slide_margin", "-", "mu_lat cos(alpha) - |q| (Milićević & Blagojević 2023, §4); < 0: slides off"),
    ("rollover_margin_left", "-", "W_left / G; < 0: the left track lifts off"),
    ("rollover_margin_right", "-", "W_right / G"),
    ("pivot_margin", "-", "mu cos(alpha) - |q|; < 0: the turn centre is outside the patch (crabbing)"),
)

OUTPUT_NAMES = tuple(o[0] for o in OUTPUTS)
MARGIN_NAMES = tuple(n for n in OUTPUT_NAMES if n.endswith("_margin") or "_margin_" in n)
#: Limits a manoeuvre must respect to be traversable (the pivot margin is advisory).
LIMIT_NAMES = tuple(n for n in MARGIN_NAMES if n != "pivot_margin")


def lateral_capacity(vehicle, soil, slope):
    """Lateral capacity of the soil as a coefficient of G cos(alpha), - (docs/physics.md):
    mu_lat = tan(phi) + 2 A c / (G cos(alpha)), the Mohr-Coulomb strength of both patches."""
    return s.tan(soil.friction_angle) + 2.0 * vehicle.contact_area * soil.cohesion / (
        vehicle.weight * s.cos(slope))


def steady_state_expressions(vehicle, soil, slope, heading, speed, curvature, accel=0.0, *,
                             lateral=None, air_density=AIR_DENSITY, thrust_slip=None):
    """The quasi-steady model as expressions; returns a dict keyed by ``OUTPUT_NAMES``.

    Works on floats, broadcast numpy arrays and CasADi symbols (SX/MX). Units as in ``OUTPUTS``.
    ``lateral`` is a lateral model with ``mu(speed, curvature_abs)`` (default: Milićević & Blagojević 2023, eq. 19).

    ``thrust_slip`` (optional pair (left, right), -): the slip at which each track's thrust law
    develops its force, taken as given instead of solved for (``terramechanics.slip_for_thrust``).
    An optimiser makes them unknowns and imposes the law itself as an equality: the dict then also
    holds ``thrust_residual_left/right`` = (F(i) - F) / G (``terramechanics.thrust``), which is zero
    exactly when the given slips are the model's. The Newton steps of the inverse are then not in
    the graph at all, and its derivatives are those of the closed-form law.
    """
    if lateral is None:
        lateral = EmpiricalLateral.for_(vehicle, soil)
    G = vehicle.weight
    l, b, B, h = vehicle.contact_length, vehicle.track_width, vehicle.tread, vehicle.cg_height
    ca_, sa = s.cos(slope), s.sin(slope)

    # lateral demand (docs/physics.md; Milićević & Blagojević 2023, eq. 21 with cos(beta) = 1, signed)
    q = speed * speed * curvature / GRAVITY - sa * s.sin(heading)
    # normal loads with lateral load transfer (Milićević & Blagojević 2023, eqs. 25-26, first term)
    W_right = 0.5 * G * ca_ + (h / B) * G * q
    W_left = 0.5 * G * ca_ - (h / B) * G * q

    # lateral resistance, turn-centre offset and moment of turning resistance
    # (Milićević & Blagojević 2023, eqs. 19-24)
    k_abs = s.smooth_abs(curvature, CURVATURE_EPS)
    k_sgn = s.smooth_sign(curvature, CURVATURE_EPS)
    mu = lateral.mu(speed, k_abs)
    mu_c = mu * ca_
    r = q / mu_c
    Mr = 0.25 * mu_c * G * l * s.smooth_pos(1.0 - r * r, PIVOT_EPS)
    s0 = 0.5 * l * k_sgn * s.smooth_clip(r, -1.0, 1.0, PIVOT_EPS)

    # each track's own resistances from its own load (Milićević & Blagojević 2023, eqs. 4-12)
    load_eps = LOAD_EPS * G

    def own(W):
        # rolling resistance on the smooth positive part of W: a lifted track neither rolls nor pushes
        return (tm.rolling_resistance(soil, s.smooth_pos(W, load_eps), speed)
                + tm.compaction_resistance(soil, W, l, b, load_eps)
                + tm.bulldozing_resistance(soil, W, l, b, load_eps))

    R_left, R_right = own(W_left), own(W_right)
    # shared: grade, inertia, aero and the longitudinal centrifugal component m V^2 kappa^2 s0
    # (Al-Milli et al. 2007, eq. 8; Milićević & Blagojević 2023, eq. 25 prints G V^2 s0 / (2 g R),
    # which drops a 1/R: not a force)
    shared = (tm.grade_resistance(vehicle, slope, heading) + tm.inertial_resistance(vehicle, accel)
              + tm.aerodynamic_resistance(vehicle, speed, air_density)
              + vehicle.mass * speed * speed * curvature * curvature * s0)
    couple = k_sgn * Mr / B
    F_right = R_right + 0.5 * shared + couple
    F_left = R_left + 0.5 * shared - couple

    Fmax_left = tm.max_tractive_effort(soil, W_left, l, b)
    Fmax_right = tm.max_tractive_effort(soil, W_right, l, b)

    # kinematics, slips, sprocket speeds and powers (Al-Milli et al. 2007, eqs. 30, 41-42)
    speed_left = speed * (1.0 - 0.5 * curvature * B)
    speed_right = speed * (1.0 + 0.5 * curvature * B)

    def drive(F, W, v, i_thrust):
        # slip relative to the track's own motion: odd in F, times the (smoothed) sign of the track
        # speed, so a track running backwards (R < B/2) brakes with a forward force and standstill
        # gives slip 0; the sign is applied outside the steep inverse so that it does not distort it
        if i_thrust is None:
            i_thrust = tm.slip_for_thrust(soil, F, W, l, b)
        slip = s.smooth_sign(v, SPEED_EPS) * i_thrust
        rim = tm.sprocket_rim_speed(v, slip)
        omega = rim / vehicle.sprocket_radius
        return slip, omega, F * vehicle.sprocket_radius, F * rim

    i_left, i_right = (None, None) if thrust_slip is None else thrust_slip
    slip_left, om_left, T_left, P_left = drive(F_left, W_left, speed_left, i_left)
    slip_right, om_right, T_right, P_right = drive(F_right, W_right, speed_right, i_right)

    mu_lat_c = lateral_capacity(vehicle, soil, slope) * ca_
    # margins use |.| smoothed over 1e-6 (of G): C-infinity where a force or q crosses zero
    q_abs = s.smooth_abs(q, MARGIN_EPS)
    F_abs_left = s.smooth_abs(F_left, MARGIN_EPS * G)
    F_abs_right = s.smooth_abs(F_right, MARGIN_EPS * G)
    implicit = {} if thrust_slip is None else dict(
        thrust_residual_left=(tm.thrust(soil, i_left, W_left, l, b) - F_left) / G,
        thrust_residual_right=(tm.thrust(soil, i_right, W_right, l, b) - F_right) / G)
    return dict(**implicit,
        F_left=F_left, F_right=F_right, W_left=W_left, W_right=W_right,
        Fmax_left=Fmax_left, Fmax_right=Fmax_right, R_left=R_left, R_right=R_right,
        shared_resistance=shared, turning_moment=k_sgn * k_sgn * Mr, offset=s0, mu=mu, lateral_demand=q,
        speed_left=speed_left, speed_right=speed_right, slip_left=slip_left, slip_right=slip_right,
        sprocket_speed_left=om_left, sprocket_speed_right=om_right,
        torque_left=T_left, torque_right=T_right, power_left=P_left, power_right=P_right,
        traction_margin_left=(Fmax_left - F_abs_left) / G,
        traction_margin_right=(Fmax_right - F_abs_right) / G,
        side_slide_margin=mu_lat_c - q_abs,
        rollover_margin_left=W_left / G, rollover_margin_right=W_right / G,
        pivot_margin=mu_c - q_abs,
    )


#: Extra inputs and outputs of the model with implicit slip (``steady_state_function(...,
#: implicit_slip=True)``): the thrust-law slip of each track in, the law's residual per G out.
IMPLICIT_INPUTS = (("thrust_slip_left", "-"), ("thrust_slip_right", "-"))
IMPLICIT_OUTPUTS = ("thrust_residual_left", "thrust_residual_right")


@functools.lru_cache(maxsize=64)
def steady_state_function(vehicle, soil, lateral=None, air_density=AIR_DENSITY,
                          implicit_slip=False) -> ca.Function:
    """The model compiled once into a ``casadi.Function`` of SX symbols.

    Inputs ``(slope, heading, speed, curvature, accel)``, outputs ``OUTPUT_NAMES`` (all scalars);
    use ``.map(N)`` to evaluate N points at once inside an optimiser. Cached per
    (vehicle, soil, lateral, air_density, implicit_slip); vehicle and soil may be preset names.

    With ``implicit_slip`` the inputs end with ``IMPLICIT_INPUTS`` (each track's thrust-law slip,
    see ``steady_state_expressions(thrust_slip=...)``) and the outputs with ``IMPLICIT_OUTPUTS``
    (the thrust law's residuals, which the caller must drive to zero).
    """
    vehicle, soil = as_vehicle(vehicle), as_soil(soil)
    syms = [ca.SX.sym(n) for n, _ in INPUTS]
    extra = [ca.SX.sym(n) for n, _ in IMPLICIT_INPUTS] if implicit_slip else []
    out = steady_state_expressions(vehicle, soil, *syms, lateral=lateral, air_density=air_density,
                                   thrust_slip=tuple(extra) if extra else None)
    names = list(OUTPUT_NAMES) + (list(IMPLICIT_OUTPUTS) if implicit_slip else [])
    return ca.Function("steady_state", syms + extra, [out[n] for n in names],
                       [n for n, _ in INPUTS] + [n for n, _ in IMPLICIT_INPUTS][:len(extra)], names)


@dataclass(frozen=True)
class SteadyStateResult:
    """Result of ``steady_state``: every output of the model as a numpy array of the broadcast
    input shape (see ``OUTPUTS`` for units), plus the inputs."""

    slope: np.ndarray
    heading: np.ndarray
    speed: np.ndarray
    curvature: np.ndarray
    accel: np.ndarray
    F_left: np.ndarray
    F_right: np.ndarray
    W_left: np.ndarray
    W_right: np.ndarray
    Fmax_left: np.ndarray
    Fmax_right: np.ndarray
    R_left: np.ndarray
    R_right: np.ndarray
    shared_resistance: np.ndarray
    turning_moment: np.ndarray
    offset: np.ndarray
    mu: np.ndarray
    lateral_demand: np.ndarray
    speed_left: np.ndarray
    speed_right: np.ndarray
    slip_left: np.ndarray
    slip_right: np.ndarray
    sprocket_speed_left: np.ndarray
    sprocket_speed_right: np.ndarray
    torque_left: np.ndarray
    torque_right: np.ndarray
    power_left: np.ndarray
    power_right: np.ndarray
    traction_margin_left: np.ndarray
    traction_margin_right: np.ndarray
    side_slide_margin: np.ndarray
    rollover_margin_left: np.ndarray
    rollover_margin_right: np.ndarray
    pivot_margin: np.ndarray

    @property
    def power(self) -> np.ndarray:
        """Total sprocket power P_left + P_right, W."""
        return self.power_left + self.power_right

    @property
    def worst_margin(self) -> np.ndarray:
        """The smallest margin of the traversability limits (traction, side slide, roll-over)."""
        return np.min(np.stack([getattr(self, n) for n in LIMIT_NAMES]), axis=0)

    @property
    def binding_limit(self) -> np.ndarray:
        """Name of the limit with the smallest margin, per point."""
        stack = np.stack([getattr(self, n) for n in LIMIT_NAMES])
        return np.asarray(LIMIT_NAMES, dtype=object)[np.argmin(stack, axis=0)]

    @property
    def feasible(self) -> np.ndarray:
        """True where every traversability limit holds (margin >= 0)."""
        return self.worst_margin >= 0.0

    def inner_outer(self, name: str):
        """(inner, outer) arrays of a per-track quantity, e.g. ``inner_outer("F")``: the inner track
        is the left one in a left turn (kappa > 0)."""
        left, right = getattr(self, f"{name}_left"), getattr(self, f"{name}_right")
        left_turn = self.curvature >= 0
        return np.where(left_turn, left, right), np.where(left_turn, right, left)

    def to_dict(self) -> dict:
        """Plain lists, for JSON."""
        return {f.name: np.asarray(getattr(self, f.name)).tolist() for f in fields(self)}


def steady_state(vehicle, soil, *, slope, heading, speed, curvature, accel=0.0, lateral=None,
                 air_density=AIR_DENSITY) -> SteadyStateResult:
    """Evaluate the quasi-steady turning model on a slope (docs/physics.md), broadcasting over arrays.

    Parameters
    ----------
    vehicle, soil : Vehicle, Soil, or preset names
    slope : rad, in [0, pi/2)
    heading : rad (0 = straight uphill, CCW positive)
    speed : m/s, >= 0
    curvature : 1/m (1/R, > 0 turning left)
    accel : m/s^2 along the path
    lateral : lateral-resistance model (default: Milićević & Blagojević 2023, eq. 19)

    Examples
    --------
    >>> import numpy as np, trackopt
    >>> r = trackopt.steady_state(trackopt.vehicles["kar"], trackopt.soils["dry_sand"],
    ...                           slope=0.0, heading=0.0, speed=2.0, curvature=0.0)
    >>> bool(np.isclose(r.F_left, r.F_right))
    True
    """
    vehicle, soil = as_vehicle(vehicle), as_soil(soil)
    arrays = np.broadcast_arrays(*(_numeric(n, v, u) for (n, u), v in
                                   zip(INPUTS, (slope, heading, speed, curvature, accel))))
    sl, hd, sp, cu, ac = (np.array(a) for a in arrays)
    _check_inputs(sl, sp)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        out = steady_state_expressions(vehicle, soil, sl, hd, sp, cu, ac, lateral=lateral,
                                       air_density=air_density)
    out = {k: np.broadcast_to(np.asarray(v, dtype=float), sl.shape).copy() for k, v in out.items()}
    return SteadyStateResult(slope=sl, heading=hd, speed=sp, curvature=cu, accel=ac, **out)


def _numeric(name, value, unit):
    """``value`` as a float array; strings (``["0", "90"]``: degrees or radians?), bools and
    objects are refused with one ``ValueError`` rather than converted."""
    arr = np.asarray(value)
    if arr.dtype.kind not in "iuf":
        raise ValueError(f"{name} must be a number or an array of numbers ({unit}), got "
                         f"{value!r}")
    return arr.astype(float)


def _check_inputs(slope, speed):
    for name, arr, lo, hi in (("slope", slope, 0.0, math.pi / 2), ("speed", speed, 0.0, math.inf)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite")
    if np.any(slope < 0) or np.any(slope >= math.pi / 2):
        bad = slope[(slope < 0) | (slope >= math.pi / 2)].flat[0]
        raise ValueError(f"slope = {bad:g} rad is out of range; accepted range [0, pi/2) rad")
    if np.any(speed < 0):
        raise ValueError(f"speed = {speed[speed < 0].flat[0]:g} m/s is out of range; accepted range "
                         "[0, inf) m/s")
