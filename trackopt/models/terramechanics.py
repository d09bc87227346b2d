"""Terramechanics primitives, one function per published relation (docs/physics.md).

Every function accepts floats, numpy arrays (broadcast) and CasADi symbols alike (see
``trackopt._sym``). Units are SI: forces in N, lengths in m, pressures in Pa, angles in rad.

Regularisation: the power laws of the Bekker relations are evaluated on a smooth positive part
of the normal load (``load_eps`` wide, N), so a track that lifts off (W <= 0, roll-over) gives a
finite, smooth, vanishing resistance instead of a complex number; the thrust-slip law uses its
Taylor series near zero slip, where its closed form is 0/0.
"""

from __future__ import annotations

from .. import _sym as s
from ..constants import GRAVITY

#: Below this |i l / K| the thrust-slip law is evaluated from its Taylor series.
_SERIES_X = 1e-4
#: Below this |F| / F_capacity the inverse thrust-slip law is evaluated from its series.
_SERIES_U = 1e-6
#: Newton iterations of the inverse thrust-slip law: monotone from the right of the root, measured
#: 1.3e-8 relative after 4 and 2e-16 after 6 over u = |F|/capacity in [1e-6, 1 - 1e-6]. Each one
#: adds to every optimiser's graph, so no more than needed.
_NEWTON_ITERATIONS = 6


def _bekker_modulus(soil, track_width):
    return soil.k_c / track_width + soil.k_phi


def _positive_load(normal_load, load_eps):
    return s.smooth_pos(normal_load, load_eps)


def ground_pressure(normal_load, contact_length, track_width):
    """Mean ground pressure p = W / (b l), Pa (Milićević & Blagojević 2023, eq. 7). W in N, l and b in m."""
    return normal_load / (contact_length * track_width)


def sinkage(soil, normal_load, contact_length, track_width, load_eps=1.0):
    """Static sinkage z0 = (p / (k_c/b + k_phi))**(1/n), m (Bekker; Milićević & Blagojević 2023, eqs. 6-7).

    p = W/(b l) is the mean pressure under one track (W in N, l, b in m). Zero on firm ground
    (``soil.n is None``). W enters through a smooth positive part of width ``load_eps`` N.
    """
    if not soil.deformable:
        return 0.0 * s.asarray(normal_load)
    p = ground_pressure(_positive_load(normal_load, load_eps), contact_length, track_width)
    return s.power(p / _bekker_modulus(soil, track_width), 1.0 / soil.n)


def compaction_resistance(soil, normal_load, contact_length, track_width, load_eps=1.0):
    """Compaction (motion) resistance of one track, N (Milićević & Blagojević 2023, eqs. 8-10).

    Rc = (W/l)**((n+1)/n) / ((n+1) b**(1/n) (k_c/b + k_phi)**(1/n)).

    Correction: Milićević & Blagojević (2023), eq. 10 prints the exponent of (G/l) as 1/n; integrating its own eq. 9
    (work = b l / ((n+1) k) (W/(b l))**((n+1)/n), divided by the length l) gives (n+1)/n, which
    is also Bekker's and Wong's form. Zero on firm ground.
    """
    if not soil.deformable:
        return 0.0 * s.asarray(normal_load)
    n = soil.n
    k = _bekker_modulus(soil, track_width)
    w = _positive_load(normal_load, load_eps)
    return s.power(w / contact_length, (n + 1.0) / n) / (
        (n + 1.0) * track_width ** (1.0 / n) * k ** (1.0 / n))


def bulldozing_resistance(soil, normal_load, contact_length, track_width, load_eps=1.0):
    """Bulldozing resistance of one track, N (Milićević & Blagojević 2023, eq. 11, after Bekker/Wong).

    Rb = b (c z0 K_pc + 0.5 z0**2 gamma_s K_pgamma), with z0 the static sinkage.
    """
    z0 = sinkage(soil, normal_load, contact_length, track_width, load_eps)
    return track_width * (soil.cohesion * z0 * soil.K_pc
                          + 0.5 * z0 * z0 * soil.unit_weight * soil.K_pgamma)


def rolling_coefficient(soil, speed):
    """Rolling-resistance coefficient f_r = f_0 + f_s V, - (Milićević & Blagojević 2023, eq. 5). V in m/s."""
    return soil.rolling_f0 + soil.rolling_fs * speed


def rolling_resistance(soil, normal_load, speed):
    """Rolling resistance R_r = f_r W of one track, N (Milićević & Blagojević 2023, eq. 4)."""
    return rolling_coefficient(soil, speed) * normal_load


def aerodynamic_resistance(vehicle, speed, air_density=1.225):
    """Aerodynamic drag of the whole vehicle 0.5 rho C_D A V**2, N (Milićević & Blagojević 2023, eq. 13)."""
    return 0.5 * air_density * vehicle.drag_coefficient * vehicle.frontal_area * speed * speed


def grade_resistance(vehicle, slope, heading):
    """Grade resistance of the whole vehicle m g sin(alpha) cos(psi), N (Milićević & Blagojević 2023, eq. 14 with the
    heading factor of its §4; docs/conventions.md). psi = 0 climbs the fall line."""
    return vehicle.mass * GRAVITY * s.sin(slope) * s.cos(heading)


def inertial_resistance(vehicle, accel):
    """Inertial resistance delta m a, N (Milićević & Blagojević 2023, eq. 15); a in m/s^2 along the path."""
    return vehicle.mass_coefficient * vehicle.mass * accel


def mass_coefficient(transmission_ratio):
    """Empirical mass coefficient of tracked vehicles delta = 1.2 + 0.0025 i_tr**2
    (Milićević & Blagojević 2023, eq. 16)."""
    return 1.2 + 0.0025 * transmission_ratio**2


def shear_strength(soil, normal_stress):
    """Mohr-Coulomb maximum shear stress tau_max = c + sigma tan(phi), Pa (Milićević & Blagojević 2023, eq. 1)."""
    return soil.cohesion + normal_stress * s.tan(soil.friction_angle)


def shear_stress(soil, normal_stress, displacement):
    """Janosi-Hanamoto shear stress tau = (c + sigma tan(phi)) (1 - exp(-j/K)), Pa
    (Milićević & Blagojević 2023, eq. 2). sigma in Pa, shear displacement j >= 0 in m."""
    return shear_strength(soil, normal_stress) * -s.expm1(-displacement / soil.shear_modulus)


def _thrust_shape_ratio(x):
    """g(x)/x for x >= 0, where g(x) = 1 - (1 - exp(-x))/x is the shape of the thrust-slip law
    (x = i l / K). Even in x, so ``x * _thrust_shape_ratio(|x|)`` is the odd, C-infinity-at-zero
    extension of the law. Below |x| = 1e-4 it is the series 1/2 - x/6 + x**2/24 (the closed form
    is 0/0 there)."""
    small = x < _SERIES_X
    xs = s.fmax(x, _SERIES_X)
    closed = (1.0 + s.expm1(-xs) / xs) / xs
    series = 0.5 - x * (1.0 / 6.0 - x / 24.0)
    return s.where(small, series, closed)


def tractive_capacity(soil, normal_load, contact_length, track_width):
    """Asymptotic shear capacity of one track A c + W tan(phi), N (Al-Milli et al. 2007, eq. 30 at i -> inf)."""
    return contact_length * track_width * soil.cohesion + normal_load * s.tan(soil.friction_angle)


def thrust(soil, slip, normal_load, contact_length, track_width):
    """Thrust of one track at slip i, N (Al-Milli et al. 2007, eq. 30; Wong):

    F(i) = (A c + W tan(phi)) (1 - K/(i l) (1 - exp(-i l / K))).

    Driving slip i = 1 - V/(r omega) in [0, 1]; braking (skid, i < 0) uses the same law mirrored,
    F(-i) = -F(i), so the law is odd and C1 through i = 0 (not C2: its second derivative jumps
    there; in closed form it is 0/0 at i = 0 and is evaluated from its series F ~ capacity i l/(2K)).
    """
    x = slip * contact_length / soil.shear_modulus
    g = x * _thrust_shape_ratio(s.fabs(x))   # odd in i; C1 at i = 0 (F''(0) jumps by -/+ 1/3)
    return tractive_capacity(soil, normal_load, contact_length, track_width) * g


def max_tractive_effort(soil, normal_load, contact_length, track_width):
    """Maximum tractive effort of one track, F at 100 % slip, N (Al-Milli et al. 2007, eq. 31; Wong):

    Fmax = (A c + W tan(phi)) (1 - K/l (1 - exp(-l/K))).

    This is the traversability criterion: a track that must carry more than Fmax spins (or, in
    braking, slides locked).
    """
    return thrust(soil, 1.0, normal_load, contact_length, track_width)


def slip_for_thrust(soil, force, normal_load, contact_length, track_width):
    """Slip of one track that develops thrust ``force`` (inverse of ``thrust``), - .

    Solves F(i) = force for i (odd: braking force gives skid i < 0). With u = |F| / (A c + W tan
    phi) and w = 1 - u the law reads 1 - w x = exp(-x), x = |i| l / K, whose nontrivial root lies in
    (0, 1/w); Newton's method on this concave function from x0 = 2u/w**2 (right of the root)
    converges monotonically. Where |F| exceeds the capacity (u >= 1, no root) u is clipped to
    1 - 1e-9 (slip far beyond 1): such a track is over its traction limit, which the models report
    as a negative traction margin. Exact zero thrust gives zero slip; the inverse is C1 there.
    """
    cap = tractive_capacity(soil, normal_load, contact_length, track_width)
    cap = s.fmax(cap, 1e-9)
    u_signed = force / cap
    u = s.fmin(s.fabs(u_signed), 1.0 - 1e-9)
    us = s.fmax(u, _SERIES_U)
    w = 1.0 - us
    x = 2.0 * us / (w * w)
    for _ in range(_NEWTON_ITERATIONS):
        # e(x) = 1 - w x - exp(-x) and e'(x) = exp(-x) - w, written with expm1 so that the small-x
        # end (u -> 0, where e ~ u x - x^2/2) keeps its digits
        em = s.expm1(-x)
        x = x - (-em - w * x) / (em + us)
    # x/u is even in u and -> 2 as u -> 0 (series x = 2u + 4/3 u^2 + ...): the inverse is u times it,
    # which keeps the slope 2 at zero thrust (an odd extension via sign(u) would give slope 0 there)
    ratio = s.where(u < _SERIES_U, 2.0 + 4.0 / 3.0 * u, x / us)
    return u_signed * ratio * soil.shear_modulus / contact_length


def sprocket_rim_speed(track_speed, slip):
    """Sprocket rim speed r omega of a track moving at ``track_speed`` over the ground with slip i,
    m/s (Al-Milli et al. 2007, eqs. 41-42; docs/physics.md): r omega = V / (1 - i).

    The same formula holds for driving (0 <= i < 1, r omega > V) and braking (i < 0, r omega < V):
    the shear displacement under the track is j = i x with i = 1 - V/(r omega) whatever the sign
    (Tang et al. 2017, eq. 7, t = x / (r omega)), which is what the mirrored thrust law F(i) = -F(-i) is
    written in. A locked track (r omega = 0) is the limit i -> -inf, where the braking force tends
    to the full shear capacity; braking reaches Fmax at i = -1, with the sprocket at V/2.
    (An earlier version used Wong's skid, r omega = V (1 + i), for braking: that does not match this
    shear kinematics and under-estimated regenerated power near the braking limit.)
    The denominator is a smooth positive part of 1 - i (1e-3 wide, 2.5e-6 relative error at
    i = 0.9): slip 1 is the traction limit, and past it the speed stays finite and positive.
    """
    return track_speed / s.smooth_pos(1.0 - slip, 1e-3)


def tractive_effort_budget(mass, rolling_coefficient, slope, top_speed, accel_time):
    """Tractive-effort budget of IJERT (2016), §III.A (eqs. 3-5), all in N:

    RR = m g C_r (rolling), GR = m g sin(theta) (grade), FA = m V_max / T_a (acceleration to top
    speed in T_a seconds); total = RR + GR + FA; traction coefficient = total / (m g).
    IJERT (2016) writes the terms in kilogram-force (RR = 0.8 kg, GR = 0.6944 kg, FA = 0.0815 kg for its
    4 kg model); divide by g to compare. Its grade term uses sin(10 deg) rounded to 0.1736.
    """
    weight = mass * GRAVITY
    rr = weight * rolling_coefficient
    gr = weight * s.sin(slope)
    fa = mass * top_speed / accel_time
    total = rr + gr + fa
    return dict(rolling=rr, grade=gr, acceleration=fa, total=total, coefficient=total / weight)
