"""The transient 3-DOF model of a skid-steered tracked vehicle on a slope (Tang et al. 2017, §3, eqs. 13-24,
extended with the gravity components of docs/conventions.md and lateral + longitudinal load transfer;
Baladi & Rohani (1981), §III for the transient setting).

States ``(x, y, yaw, u, v, omega)``: planar position of the CG (m, x east / y north), planar yaw
(rad from +x), body velocities on the ground surface (u forward, v left, m/s) and yaw rate about
the surface normal (rad/s). Inputs: the two sprocket speeds ``(omega_sL, omega_sR)`` (rad/s).
``sprocket_states=True`` gives the optimal-control variant: the sprocket speeds are states 7-8 and
their rates (rad/s^2) are the controls.

Equations (body axes on the surface, CG origin; x_c = -cg_offset is the patch centre's position
behind/ahead of the CG; Tang's eq. 13 uses l_x with the opposite sign, CG *behind* the centre):

* track motions (Tang et al. 2017, eq. 13): ``u_tL,R = u -/+ omega B/2``, ``v_tL = v_tR = v + omega x_c``;
  rim speeds ``r omega_sL,R``;
* track forces from ``trackopt.models.track_terrain`` (Tang et al. 2017, eqs. 2-12), plus each track's
  own motion resistance (rolling ``f_r W``, Bekker compaction and bulldozing, docs/physics.md) against
  the direction of its ground speed (sign smoothed over ``SPEED_EPS``);
* balance (Tang et al. 2017, eqs. 22-24 with gravity g_x = -g sin(alpha) cos(psi),
  g_y = +g sin(alpha) sin(psi), docs/conventions.md):
  ``m (u' - v omega) = Fx_L + Fx_R + m g_x``, ``m (v' + u omega) = Fy_L + Fy_R + m g_y``,
  ``I omega' = (B/2)(Fx_R - Fx_L) + x_c (Fy_L + Fy_R) + Mz_L + Mz_R``.
  (The OCR of eqs. 23-24 prints the Coriolis signs as m(v' - u omega), m(u' + v omega); in
  body axes with y to the left and omega counter-clockwise they are the ones above.)
* normal loads (docs/physics.md): the ground's lateral force m (a_y - g_y) moves
  ``(h/B) m (a_y - g_y)`` from the left to the right track (Tang et al. 2017, eqs. 18-19 plus gravity);
  the longitudinal force m (a_x - g_x) moves the centre of pressure back by
  ``h (a_x - g_x) / (g cos(alpha))`` from under the CG (used by the automatic ``Trapezoid``).
  The accelerations are the kinematic ones a_x = -v omega, a_y = u omega (exact in a steady
  turn); ``load_iterations`` > 0 corrects them with u', v' from the forces (one pass each).
* kinematics on the terrain: alpha = terrain.slope(x, y), psi = terrain.heading(x, y, yaw);
  the surface velocity (u, v) at heading psi, resolved along the fall line, is projected onto the
  plane (the fall-line component shrinks by cos(alpha)) and rotated by terrain.uphill(x, y);
  yaw' = omega d(yaw)/d(psi) = omega cos(alpha) / (cos^2 psi cos^2 alpha + sin^2 psi). The
  rotation of the surface normal along the path (terrain curvature) is neglected: exact on a
  plane, a small-curvature approximation on a DEM.

The model is built once into an SX ``casadi.Function`` (``transient_function``); the same
expressions give the diagnostic outputs (``transient_outputs_function``) and the steady turn.
"""

from __future__ import annotations

import casadi as ca

from .. import _sym as s
from ..constants import GRAVITY, LOAD_EPS, SPEED_EPS
from . import terramechanics as tm
from .pressure import Trapezoid, pressure_from_spec
from .track_terrain import DEFAULT_NODES, Regularisation, track_forces_function

STATE_NAMES = ("x", "y", "yaw", "u", "v", "omega")
STATE_UNITS = ("m", "m", "rad", "m/s", "m/s", "rad/s")
INPUT_NAMES = ("omega_sL", "omega_sR")

#: Diagnostic outputs of ``vehicle_forces`` / ``transient_outputs_function`` with units.
OUTPUTS = (
    ("Fx_left", "N", "net longitudinal ground force on the left track (shear - own resistance)"),
    ("Fx_right", "N", "net longitudinal ground force on the right track"),
    ("thrust_left", "N", "longitudinal shear force (thrust) of the left track; torque = r thrust"),
    ("thrust_right", "N", "longitudinal shear force of the right track"),
    ("Fy_left", "N", "lateral ground force on the left track"),
    ("Fy_right", "N", "lateral ground force on the right track"),
    ("Mz_left", "N m", "moment of the left track's shear about its patch centre (CCW +)"),
    ("Mz_right", "N m", "moment of the right track's shear about its patch centre"),
    ("W_left", "N", "normal load on the left track"),
    ("W_right", "N", "normal load on the right track"),
    ("centroid", "m", "centre of pressure ahead of the patch centre"),
    ("resistance_left", "N", "own motion resistance of the left track (rolling, compaction, bulldozing)"),
    ("resistance_right", "N", "own motion resistance of the right track"),
    ("slip_left", "-", "longitudinal slip 1 - u_t/(r omega_s) of the left track (the delta of Tang et al. 2017)"),
    ("slip_right", "-", "longitudinal slip of the right track"),
    ("power_left", "W", "sprocket power thrust * r omega_s of the left track"),
    ("power_right", "W", "sprocket power of the right track"),
    ("u_dot", "m/s^2", "du/dt"), ("v_dot", "m/s^2", "dv/dt"), ("omega_dot", "rad/s^2", "domega/dt"),
    ("a_x", "m/s^2", "longitudinal acceleration u' - v omega"),
    ("a_y", "m/s^2", "lateral acceleration v' + u omega"),
    ("slope", "rad", "local slope alpha"), ("heading", "rad", "heading psi from the uphill fall line"),
)
OUTPUT_NAMES = tuple(o[0] for o in OUTPUTS)


def vehicle_forces(vehicle, soil, *, slope, heading, u, v, omega, rim_left, rim_right,
                   pressure=None, nodes=DEFAULT_NODES, reg=None, load_iterations=0):
    """Forces, loads and body accelerations of the 3-DOF model (dict keyed by ``OUTPUT_NAMES``).

    slope alpha, heading psi (rad); u, v (m/s), omega (rad/s); rim speeds r omega_s (m/s). Floats
    or CasADi SX. ``pressure`` a distribution (default ``Trapezoid()``: k2 from the load
    transfer); ``load_iterations`` corrections of the load-transfer accelerations (0: kinematic).
    """
    pressure = Trapezoid() if pressure is None else pressure_from_spec(pressure)
    reg = Regularisation() if reg is None else reg
    m, G, I = vehicle.mass, vehicle.weight, vehicle.inertia
    L, b, B, h = vehicle.contact_length, vehicle.track_width, vehicle.tread, vehicle.cg_height
    xc = -vehicle.cg_offset
    track = track_forces_function(soil, L, b, pressure, tuple(nodes), reg)
    ca_, sa = s.cos(slope), s.sin(slope)
    gx = -GRAVITY * sa * s.cos(heading)
    gy = GRAVITY * sa * s.sin(heading)
    u_tL, u_tR = u - 0.5 * B * omega, u + 0.5 * B * omega
    v_t = v + omega * xc
    load_eps = LOAD_EPS * G

    def own(W, speed):
        return (tm.rolling_resistance(soil, W, speed)
                + tm.compaction_resistance(soil, W, L, b, load_eps)
                + tm.bulldozing_resistance(soil, W, L, b, load_eps))

    speed = s.sqrt(u * u + v * v + SPEED_EPS**2) - SPEED_EPS
    ax, ay = -v * omega, u * omega
    for it in range(load_iterations + 1):
        lateral = m * (ay - gy)
        W_R = 0.5 * G * ca_ + (h / B) * lateral
        W_L = 0.5 * G * ca_ - (h / B) * lateral
        centroid = vehicle.cg_offset - h * (ax - gx) / (GRAVITY * ca_)
        TL = track(u_tL, v_t, omega, rim_left, W_L, centroid)
        TR = track(u_tR, v_t, omega, rim_right, W_R, centroid)
        RL = own(s.smooth_pos(W_L, load_eps), speed)
        RR = own(s.smooth_pos(W_R, load_eps), speed)
        FxL = TL[0] - RL * s.smooth_sign(u_tL, SPEED_EPS)
        FxR = TR[0] - RR * s.smooth_sign(u_tR, SPEED_EPS)
        FyL, FyR, MzL, MzR = TL[1], TR[1], TL[2], TR[2]
        ax_new = (FxL + FxR) / m + gx
        ay_new = (FyL + FyR) / m + gy
        if it < load_iterations:
            ax, ay = ax_new, ay_new
    u_dot = ax_new + v * omega
    v_dot = ay_new - u * omega
    omega_dot = (0.5 * B * (FxR - FxL) + xc * (FyL + FyR) + MzL + MzR) / I

    def slip(ut, rim):
        return (rim - ut) * rim / (rim * rim + reg.rim_speed**2)

    return dict(
        Fx_left=FxL, Fx_right=FxR, thrust_left=TL[0], thrust_right=TR[0], Fy_left=FyL,
        Fy_right=FyR, Mz_left=MzL, Mz_right=MzR, W_left=W_L, W_right=W_R, centroid=centroid,
        resistance_left=RL, resistance_right=RR, slip_left=slip(u_tL, rim_left),
        slip_right=slip(u_tR, rim_right), power_left=TL[0] * rim_left,
        power_right=TR[0] * rim_right, u_dot=u_dot, v_dot=v_dot, omega_dot=omega_dot,
        a_x=ax_new, a_y=ay_new, slope=slope + 0.0 * u, heading=heading + 0.0 * u)


def pose_rates(terrain, x, y, yaw, u, v, omega):
    """(x', y', yaw') of the CG on the terrain from body velocities on the surface (module
    docstring: projection along the fall line, exact on a plane)."""
    alpha = terrain.slope(x, y)
    psi = terrain.heading(x, y, yaw)
    up = terrain.uphill(x, y)
    c_a = s.cos(alpha)
    cp, sp = s.cos(psi), s.sin(psi)
    v_up = u * cp - v * sp          # along the fall line (uphill), on the surface
    v_across = u * sp + v * cp      # across it, to the left of uphill
    p_up = v_up * c_a               # projected onto the plane
    cu, su = s.cos(up), s.sin(up)
    x_dot = cu * p_up - su * v_across
    y_dot = su * p_up + cu * v_across
    yaw_dot = omega * c_a / (cp * cp * c_a * c_a + sp * sp)
    return x_dot, y_dot, yaw_dot, alpha, psi


def _key(obj):
    try:
        hash(obj)
        return obj
    except TypeError:
        return id(obj)


def _symbolic_model(vehicle, soil, terrain, pressure, nodes, reg, load_iterations, sprocket_states):
    xs = ca.SX.sym("x", 8 if sprocket_states else 6)
    us = ca.SX.sym("u", 2)
    X, Y, yaw, u, v, om = (xs[i] for i in range(6))
    if sprocket_states:
        wL, wR = xs[6], xs[7]
    else:
        wL, wR = us[0], us[1]
    r = vehicle.sprocket_radius
    x_dot, y_dot, yaw_dot, alpha, psi = pose_rates(terrain, X, Y, yaw, u, v, om)
    out = vehicle_forces(vehicle, soil, slope=alpha, heading=psi, u=u, v=v, omega=om,
                         rim_left=r * wL, rim_right=r * wR, pressure=pressure, nodes=nodes,
                         reg=reg, load_iterations=load_iterations)
    rates = [x_dot, y_dot, yaw_dot, out["u_dot"], out["v_dot"], out["omega_dot"]]
    if sprocket_states:
        rates += [us[0], us[1]]
    return xs, us, ca.vertcat(*rates), out


_CACHE: dict = {}


def _cached(kind, vehicle, soil, terrain, pressure, nodes, reg, load_iterations, sprocket_states):
    pressure = Trapezoid() if pressure is None else pressure_from_spec(pressure)
    reg = Regularisation() if reg is None else reg
    key = (kind, vehicle, soil, _key(terrain), pressure, tuple(nodes), reg, load_iterations,
           sprocket_states)
    f = _CACHE.get(key)
    if f is None:
        xs, us, xdot, out = _symbolic_model(vehicle, soil, terrain, pressure, tuple(nodes), reg,
                                            load_iterations, sprocket_states)
        if kind == "rhs":
            f = ca.Function("transient_rhs", [xs, us], [xdot], ["x", "u"], ["xdot"])
        else:
            f = ca.Function("transient_outputs", [xs, us], [out[n] for n in OUTPUT_NAMES],
                            ["x", "u"], list(OUTPUT_NAMES))
        if len(_CACHE) > 64:
            _CACHE.clear()
        _CACHE[key] = f
    return f


def transient_function(vehicle, soil, terrain, *, pressure=None, nodes=DEFAULT_NODES, reg=None,
                       load_iterations=1, sprocket_states=False) -> ca.Function:
    """The right-hand side as ONE SX ``casadi.Function`` ``(x, u) -> xdot`` (cached).

    ``x`` = (x, y, yaw, u, v, omega) [m, m, rad, m/s, m/s, rad/s] and ``u`` = sprocket speeds
    (omega_sL, omega_sR) [rad/s]; with ``sprocket_states=True``, ``x`` has 8 entries (the sprocket
    speeds appended) and ``u`` are their rates [rad/s^2]. ``terrain`` is a ``trackopt.terrain``
    Terrain (plane or elevation model).
    """
    return _cached("rhs", vehicle, soil, terrain, pressure, nodes, reg, load_iterations,
                   sprocket_states)


def transient_outputs_function(vehicle, soil, terrain, *, pressure=None, nodes=DEFAULT_NODES,
                               reg=None, load_iterations=1, sprocket_states=False) -> ca.Function:
    """Diagnostics ``(x, u) -> OUTPUT_NAMES`` (forces, loads, slips, powers, accelerations) of the
    same model as ``transient_function``."""
    return _cached("out", vehicle, soil, terrain, pressure, nodes, reg, load_iterations,
                   sprocket_states)


def state_names(sprocket_states=False):
    return STATE_NAMES + (INPUT_NAMES if sprocket_states else ())


__all__ = ["transient_function", "transient_outputs_function", "vehicle_forces", "pose_rates",
           "STATE_NAMES", "INPUT_NAMES", "OUTPUT_NAMES", "OUTPUTS"]
