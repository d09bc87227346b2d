"""Steady turning on the transient 3-DOF model (Tang et al. 2017, §5, Baladi & Rohani 1981, Table 3 / Fig. 7).

``steady_turn`` solves the model of ``trackopt.models.transient`` with u' = v' = omega' = 0 for
the side-slip angle beta, the yaw rate omega and the mean rim speed (or the CG speed), given the
CG speed (or the mean rim speed) and a steering input:

* ``speed_difference_ratio`` Delta = (r omega_sR - r omega_sL) / u_r, u_r the mean rim speed
  (Tang et al. 2017, eqs. 14-17: Delta u / u; > 0 turns left);
* ``steering_ratio`` e = omega_sR / omega_sL (Baladi & Rohani 1981, eq. 20 with the right track outer:
  e > 1 turns left, e < 1 right; Baladi's outer/inner ratio of a right turn is 1/e here).
  Delta = 2 (e - 1)/(e + 1).

Root finding: Newton's method on the scaled residuals (u'/g, v'/g, omega' L/(2g)) with the exact
CasADi Jacobian, by **continuation** from straight running on flat ground: the steering input
and the slope are ramped from 0 to their values (secant predictor, adaptive steps). A step whose
side-slip jumps by more than ``max_step_sideslip`` is refused (branch jumping), and a final
|beta| above ``max_sideslip`` (default 45 deg) is reported as ``status="failed"`` with the last
iterate, never as a solution: without continuation Newton lands on spin-out roots at
-50..-90 deg (docs/optimal-control.md).

Under-steer parameter (Tang et al. 2017, eq. 27): ``kappa = (Delta - B/R) / (V^2/(R g))``, radians per g
converted to deg/g. Yaw-velocity gain (Tang et al. 2017, Figs. 10-14): omega / Delta, 1/s.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field, fields

import casadi as ca
import numpy as np

from ..constants import GRAVITY
from ..presets import as_soil, as_vehicle
from .pressure import Trapezoid, pressure_from_spec
from .track_terrain import DEFAULT_NODES, Regularisation
from .transient import OUTPUT_NAMES, vehicle_forces

_TOL = 1e-10
_MAX_NEWTON = 25
#: Newton iterations allowed per continuation step (a good predictor converges in a few; failing
#: fast and halving the step is cheaper than iterating far from the branch).
_MAX_STEP_NEWTON = 15
#: Smallest continuation step (fraction of the steering input) before the branch is declared ended.
_MIN_STEP = 2e-4


def _check_number(name, value, lo=None, hi=None, lo_open=False, unit=""):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ValueError(f"{name} must be a number ({unit}), got {value!r}")
    v = float(value)
    bad = not math.isfinite(v) or (lo is not None and (v < lo or (lo_open and v == lo))) or \
        (hi is not None and v > hi)
    if bad:
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        raise ValueError(f"{name} = {v:g} is out of range; accepted range "
                         f"{'(' if lo_open or lo is None else '['}{lo_s}, {hi_s}{')' if hi is None else ']'} {unit}")
    return v


def steering_ratio_to_difference(e):
    """Delta = 2 (e - 1)/(e + 1) for e = omega_sR / omega_sL (both rim speeds of one sign)."""
    return 2.0 * (e - 1.0) / (e + 1.0)


def difference_to_steering_ratio(delta):
    """e = (2 + Delta)/(2 - Delta)."""
    return (2.0 + delta) / (2.0 - delta)


def kinematic_radius(tread, steering_ratio):
    """No-slip turning radius (B/2)(e + 1)/(e - 1), m (Baladi & Rohani 1981, §III; Tang et al. 2017, eq. 25 as
    R = B u / Delta u); signed like e - 1 (> 0 left)."""
    return 0.5 * tread * (steering_ratio + 1.0) / (steering_ratio - 1.0)



def _mode_flag(speed_reference):
    if speed_reference not in ("cg", "sprocket"):
        raise ValueError(f"speed_reference = {speed_reference!r} is not known (accepted: 'cg' = the "
                         "CG ground speed is given, 'sprocket' = the mean rim speed u_r is given)")
    return 1.0 if speed_reference == "sprocket" else 0.0


@functools.lru_cache(maxsize=64)
def _functions(vehicle, soil, pressure, nodes, reg):
    """(residual+Jacobian Function, outputs Function) of the steady-turn equations.

    z = (beta, omega, w) with w the unknown speed (mean rim speed u_r when the CG speed is given,
    the CG speed when u_r is given); p = (speed, Delta, slope, heading, flag) with flag = 1 when
    ``speed`` is the rim speed."""
    z = ca.SX.sym("z", 3)
    p = ca.SX.sym("p", 5)
    beta, om, w = z[0], z[1], z[2]
    speed, delta, slope, heading, flag = (p[i] for i in range(5))
    V = flag * w + (1.0 - flag) * speed
    ur = flag * speed + (1.0 - flag) * w
    u, v = V * ca.cos(beta), V * ca.sin(beta)
    rimL, rimR = ur * (1.0 - 0.5 * delta), ur * (1.0 + 0.5 * delta)
    out = vehicle_forces(vehicle, soil, slope=slope, heading=heading, u=u, v=v, omega=om,
                         rim_left=rimL, rim_right=rimR, pressure=pressure, nodes=nodes, reg=reg)
    res = ca.vertcat(out["u_dot"] / GRAVITY, out["v_dot"] / GRAVITY,
                     out["omega_dot"] * 0.5 * vehicle.contact_length / GRAVITY)
    fres = ca.Function("steady_turn_residual", [z, p], [res, ca.jacobian(res, z)])
    extra = dict(V=V, u_r=ur, u=u, v=v, rim_left=rimL, rim_right=rimR)
    names = list(OUTPUT_NAMES) + list(extra)
    fout = ca.Function("steady_turn_outputs", [z, p], [out[n] for n in OUTPUT_NAMES] +
                       list(extra.values()), ["z", "p"], names)
    return fres, fout, names


def _newton(fres, z0, p, tol=_TOL, max_iter=_MAX_NEWTON):
    z = np.array(z0, dtype=float)
    r, J = fres(z, p)
    r = np.asarray(r).ravel()
    nr = float(np.linalg.norm(r))
    for it in range(max_iter):
        if nr < tol:
            return z, nr, it, True
        try:
            dz = np.linalg.solve(np.asarray(J), -r)
        except np.linalg.LinAlgError:
            return z, nr, it, False
        step = 1.0
        while step > 1e-4:
            zn = z + step * dz
            rn, Jn = fres(zn, p)
            rn = np.asarray(rn).ravel()
            nn = float(np.linalg.norm(rn))
            if np.isfinite(nn) and nn < (1.0 - 1e-4 * step) * nr:
                break
            step *= 0.5
        else:
            return z, nr, it, False
        z, r, J, nr = zn, rn, Jn, nn
    return z, nr, max_iter, nr < tol


@dataclass(frozen=True)
class TurnResult:
    """A steady turn of the transient model (SI units; left/right tracks; curvature > 0 left).

    ``status`` is "ok" or "failed" (``message`` says why; the fields then hold the last iterate
    on the continuation path, for diagnosis). ``path`` holds the continuation: the homotopy
    parameter, steering input Delta, side-slip and radius at every accepted step.
    """

    status: str
    message: str
    speed: float                  #: CG ground speed V, m/s
    side_slip: float              #: beta = atan2(v, u), rad
    yaw_rate: float               #: omega, rad/s
    curvature: float              #: omega / V, 1/m (> 0 left)
    radius: float                 #: V / omega, m (inf when straight)
    lateral_acceleration: float   #: V omega, m/s^2
    speed_difference_ratio: float  #: Delta = (r omega_sR - r omega_sL) / u_r
    steering_ratio: float         #: e = omega_sR / omega_sL
    mean_rim_speed: float         #: u_r, m/s
    sprocket_speed_left: float    #: rad/s
    sprocket_speed_right: float   #: rad/s
    slope: float
    heading: float
    outputs: dict = field(repr=False)   #: every OUTPUT of trackopt.models.transient, floats
    path: dict = field(repr=False)
    iterations: int = 0
    solve_time: float = 0.0       #: s

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def __getattr__(self, name):
        out = self.__dict__.get("outputs") or {}
        if name in out:
            return out[name]
        raise AttributeError(name)

    @property
    def power(self) -> float:
        """Total sprocket power, W."""
        return self.outputs["power_left"] + self.outputs["power_right"]

    @property
    def torque_left(self) -> float:
        """Left sprocket torque r * thrust, N m."""
        return self.outputs["thrust_left"] * self._r

    @property
    def torque_right(self) -> float:
        return self.outputs["thrust_right"] * self._r

    @property
    def _r(self):
        return self.outputs["_sprocket_radius"]

    @property
    def yaw_velocity_gain(self) -> float:
        """omega / Delta, 1/s (Tang et al. 2017, Figs. 10-14)."""
        return self.yaw_rate / self.speed_difference_ratio if self.speed_difference_ratio else math.nan

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ("outputs", "path")}
        d["radius"] = None if not math.isfinite(self.radius) else self.radius
        d["outputs"] = {k: v for k, v in self.outputs.items() if not k.startswith("_")}
        d["path"] = {k: [float(x) for x in v] for k, v in self.path.items()}
        return d


def steady_turn(vehicle, soil, *, speed, steering_ratio=None, speed_difference_ratio=None,
                slope=0.0, heading=0.0, pressure=None, speed_reference="cg", nodes=DEFAULT_NODES,
                reg=None, max_sideslip=math.radians(45.0), max_step_sideslip=math.radians(8.0),
                initial_steps=8, max_steps=200) -> TurnResult:
    """Steady turn of the transient model for a steering input (module docstring).

    Parameters
    ----------
    vehicle, soil : Vehicle, Soil
    speed : m/s, > 0; the CG ground speed (``speed_reference="cg"``) or the mean rim speed u_r
        (``"sprocket"``, as Tang et al. 2017, eqs. 15-17 set the sprockets from u and Delta u).
    steering_ratio : e = omega_sR / omega_sL in (0, inf) (> 1 left), or
    speed_difference_ratio : Delta in (-2, 2) (> 0 left); exactly one of the two.
    slope, heading : rad (docs/conventions.md); the turn is the quasi-equilibrium at a frozen heading.
    pressure : a distribution or spec (``"uniform"``, ``"trapezoid"``, ``"dual:K"``); default
        ``Trapezoid()`` with k2 from the load transfer.

    Returns a ``TurnResult`` (``status`` "ok" or "failed"; never a silent spin-out root).

    Examples
    --------
    >>> import trackopt
    >>> r = trackopt.steady_turn(trackopt.vehicles["tang2017"], trackopt.soils["tang_sand"],
    ...                          speed=10.0, speed_difference_ratio=0.05)
    >>> r.status, round(r.radius)
    ('ok', 102)
    """
    t_start = time.perf_counter()
    vehicle, soil = as_vehicle(vehicle), as_soil(soil)
    speed = _check_number("speed", speed, 0.0, None, lo_open=True, unit="m/s")
    if (steering_ratio is None) == (speed_difference_ratio is None):
        raise ValueError("give exactly one of steering_ratio (omega_sR/omega_sL, > 0) and "
                         "speed_difference_ratio (Delta u / u, in (-2, 2))")
    if steering_ratio is not None:
        e = _check_number("steering_ratio", steering_ratio, 0.0, None, lo_open=True, unit="-")
        delta = steering_ratio_to_difference(e)
    else:
        delta = _check_number("speed_difference_ratio", speed_difference_ratio, -2.0, 2.0, unit="-")
        if abs(delta) >= 2.0:
            raise ValueError(f"speed_difference_ratio = {delta:g} is out of range; accepted range "
                             "(-2, 2) (|Delta| = 2 stops one sprocket)")
    slope = _check_number("slope", slope, 0.0, math.pi / 2, unit="rad")
    if slope >= math.pi / 2:
        raise ValueError(f"slope = {slope:g} rad is out of range; accepted range [0, pi/2) rad")
    heading = _check_number("heading", heading, unit="rad")
    flag = _mode_flag(speed_reference)
    pressure = Trapezoid() if pressure is None else pressure_from_spec(pressure)
    reg = Regularisation() if reg is None else reg
    fres, fout, names = _functions(vehicle, soil, pressure, tuple(nodes), reg)

    def params(lam):
        return np.array([speed, lam * delta, lam * slope, heading, flag])

    z, nr, its, ok = _newton(fres, [0.0, 0.0, speed], params(0.0))
    total_its = its
    path = dict(lam=[0.0], delta=[0.0], side_slip=[z[0]], radius=[math.inf])
    message = "converged"
    if not ok:
        message = f"no straight-running equilibrium at speed {speed:g} m/s (residual {nr:.2e})"
    lam, dlam = 0.0, 1.0 / max(int(initial_steps), 1)
    z_prev, lam_prev = None, None
    steps = 0
    while ok and lam < 1.0:
        if steps >= max_steps:
            ok, message = False, f"continuation did not reach the steering input in {max_steps} steps"
            break
        steps += 1
        lam_new = min(1.0, lam + dlam)
        guess = z if z_prev is None else z + (z - z_prev) * (lam_new - lam) / (lam - lam_prev)
        zn, nr, its, conv = _newton(fres, guess, params(lam_new), max_iter=_MAX_STEP_NEWTON)
        total_its += its
        jump = conv and abs(zn[0] - z[0]) > max_step_sideslip
        if not conv or jump or not np.all(np.isfinite(zn)):
            dlam *= 0.5
            if dlam < _MIN_STEP:
                ok = False
                message = (f"continuation stalled at {lam:.4f} of the steering input "
                           f"(Delta = {lam * delta:.4g}): the steady-turn branch ends (spin-out or "
                           "traction limit)")
            continue
        z_prev, lam_prev, z, lam = z, lam, zn, lam_new
        path["lam"].append(lam)
        path["delta"].append(lam * delta)
        path["side_slip"].append(z[0])
        path["radius"].append(speed_or_v(z, speed, flag) / z[1] if abs(z[1]) > 1e-12 else math.inf)
        if abs(z[0]) > max_sideslip:
            ok = False
            message = (f"side-slip {math.degrees(z[0]):.1f} deg exceeds max_sideslip "
                       f"{math.degrees(max_sideslip):.0f} deg: the vehicle spins out")
            break
        if its <= 4:
            dlam *= 1.5
    vals = fout(z, params(lam))
    outputs = {n: float(vv) for n, vv in zip(names, vals)}
    outputs["_sprocket_radius"] = vehicle.sprocket_radius
    V, om = outputs["V"], float(z[1])
    curv = om / V
    rimL, rimR = outputs["rim_left"], outputs["rim_right"]
    e_out = rimR / rimL if rimL != 0 else math.inf
    if ok and not all(math.isfinite(x) for k, x in outputs.items() if not k.startswith("_")):
        ok, message = False, "non-finite outputs"
    return TurnResult(
        status="ok" if ok else "failed", message=message, speed=V, side_slip=float(z[0]),
        yaw_rate=om, curvature=curv, radius=(1.0 / curv) if abs(curv) > 1e-12 else math.inf,
        lateral_acceleration=V * om, speed_difference_ratio=lam * delta, steering_ratio=e_out,
        mean_rim_speed=outputs["u_r"], sprocket_speed_left=rimL / vehicle.sprocket_radius,
        sprocket_speed_right=rimR / vehicle.sprocket_radius, slope=lam * slope, heading=heading,
        outputs=outputs, path={k: np.asarray(v, dtype=float) for k, v in path.items()},
        iterations=total_its, solve_time=time.perf_counter() - t_start)


def speed_or_v(z, speed, flag):
    """The CG speed from the unknowns (internal)."""
    return z[2] if flag else speed


def understeer_parameter(vehicle, soil, *, speed, speed_difference_ratio=0.05, **kwargs):
    """Under-steer parameter of a steady turn, deg/g (Tang et al. 2017, eq. 27):

    kappa = (Delta - B/R) / (V^2 / (R g)) * 180/pi,

    the steering input in excess of the no-slip kinematic one (B/R) per unit lateral acceleration.
    Positive: under-steer. ``speed`` (m/s) and ``kwargs`` as ``steady_turn``. Returns nan when the
    turn fails (with no silent wrong root).
    """
    r = steady_turn(vehicle, soil, speed=speed, speed_difference_ratio=speed_difference_ratio,
                    **kwargs)
    if not r.ok:
        return math.nan
    return understeer_from_turn(r, vehicle.tread)


def understeer_from_turn(turn, tread):
    """kappa of eq. 27 (deg/g) from a solved ``TurnResult``."""
    ay_g = turn.speed * turn.speed * turn.curvature / GRAVITY
    return math.degrees((turn.speed_difference_ratio - tread * turn.curvature) / ay_g)


def yaw_velocity_gain(vehicle, soil, *, speeds, speed_difference_ratio=0.05, **kwargs):
    """Yaw-velocity gain omega / Delta (1/s) of steady turns at each speed (m/s) of ``speeds``
    (Tang et al. 2017, Figs. 10-14); nan where the turn fails. Returns a numpy array."""
    speeds = np.atleast_1d(np.asarray(speeds, dtype=float))
    out = np.full(speeds.shape, np.nan)
    for k, V in enumerate(speeds):
        r = steady_turn(vehicle, soil, speed=float(V), speed_difference_ratio=speed_difference_ratio,
                        **kwargs)
        if r.ok:
            out[k] = r.yaw_velocity_gain
    return out


_MPH, _FT, _HP = 0.44704, 0.3048, 745.69987


def baladi1981_windows() -> list[dict]:
    """The steady-state windows of Baladi & Rohani (1981), Table 3 (``trackopt/data/baladi1981_table3.csv``, with its
    provenance comments), in SI: ``test``, ``steering_ratio`` (outer/inner), its
    ``steering_ratio_low/high`` range and ``steering_ratio_uncertain`` flag, ``speed`` (m/s),
    ``radius`` (m), ``lateral_acceleration`` (g), ``power`` (W or nan)."""
    import csv
    from importlib import resources

    text = resources.files("trackopt").joinpath("data/baladi1981_table3.csv").read_text()
    rows = csv.DictReader(line for line in text.splitlines() if line and not line.startswith("#"))

    def num(v):
        return float(v) if v not in ("", None) else math.nan

    out = []
    for row in rows:
        out.append(dict(
            test=row["test"], steering_ratio=num(row["steering_ratio"]),
            steering_ratio_uncertain=bool(int(row["steering_ratio_uncertain"])),
            steering_ratio_low=num(row["steering_ratio_low"]),
            steering_ratio_high=num(row["steering_ratio_high"]),
            speed=num(row["speed_mph"]) * _MPH, radius=num(row["radius_ft"]) * _FT,
            lateral_acceleration=num(row["lateral_accel_g_check"]),
            power=num(row["power_hp"]) * _HP))
    return out
