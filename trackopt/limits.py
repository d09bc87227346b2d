"""Every traversability and drive limit of a traverse, defined once.

The quasi-steady OCP, the transient OCP, the fixed-path speed optimiser, the traversability map
and the planners all ask this module; no other module writes an enforced limit, a critical heading
or an energy rate of its own. (The quasi-steady model's own outputs ``traction_margin_*``,
``side_slide_margin`` and ``rollover_margin_*`` are the physical margins of one manoeuvre, with no
safety margins, for force studies; the limits enforced with the ``Limits`` margins are these.)

What the limits need is a *limit set*: any object with ``vehicle``, ``soil`` and ``limits``
attributes (a ``trackopt.Problem`` is one; ``limit_set(vehicle, soil, limits)`` makes one without
a terrain, start or goal, as the traversability map does).

Margins (each ``>= 0`` when the limit holds; per vehicle weight G unless said, so that IPOPT sees
numbers near one and "-1e-3" means the same small thing for each):

* ``traction_left/right``: |F| <= traction_margin * Fmax of each track (written as the smooth pair
  margin*Fmax -/+ F);
* ``side_slide``: |lateral demand| <= mu_lat cos(alpha) - side_slide_margin (per G);
* ``rollover_left/right``: W >= rollover_margin G;
* ``power``: P_left + P_right <= the power cap (per G * speed cap), only when a cap is set;
* ``corridor``, ``obstacle``: the geometry (``geometry_margins``: distance inside / 100 m,
  distance from the centre / radius - 1);
* the transient model adds ``slip_left/right`` and ``curvature`` (``transient_limit_terms``);
* the box bounds of the NLP, speed in [0, speed cap], |curvature| <= curvature cap,
  |accel| <= max_accel, are bounds on the NLP's variables, not terms: ``box_margins`` gives their
  margins (per cap); the advisory pivot margin (the turn centre inside the patch) is the model's
  own output, ``SteadyStateResult.pivot_margin``, in every quasi-steady trajectory.

API:

``LIMIT_TEXT``, ``TRANSIENT_LIMIT_TEXT``
    name -> the sentence that names each limit in messages.
``LIMIT_UNIT``, ``TRANSIENT_LIMIT_UNIT``
    name -> the unit of that limit's margin ("per weight" for the forces).
``limit_terms(ls, out, slope)``
    the quasi-steady limits as (name, expression >= 0), smooth; CasADi or numpy.
``transient_limit_terms(ls, out, u, v, omega, rim_left, rim_right)``
    the transient ones (same names where the physics is the same).
``margins(ls, out, slope)``, ``geometry_margins``, ``box_margins``
    one numpy margin per named limit (the smaller of each pair).
``evaluate_states(problem, x, y, yaw, speed, curvature, accel)``
    the model and every margin at planar states.
``worst(margins)``
    the smallest margin: (name, value, flat index).
``straight_margin(ls, slope, heading, speed)``
    the worst margin of straight steady driving (the planners' validity).
``critical_headings(ls, slopes, speed)`` / ``critical_heading(...)``
    psi_c of a climb (Rowe & Ross's impermissible-heading boundary), vectorised / scalar.
``energy_rate(objective, p_left, p_right)``, ``energy_per_metre(objective, res)``
    the electrical power drawn by the objective's drive model, and per metre of surface.
"""

from __future__ import annotations

import math
from collections import namedtuple
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import _sym as s
from .models.steady_state import SteadyStateResult, lateral_capacity, steady_state
from .models.terramechanics import max_tractive_effort
from .params import Soil, Vehicle
from .problem import Limits, Objective, Problem

#: A number, numpy array or CasADi expression (the limit terms work on each).
Expr = Any

#: Limits of the quasi-steady model, with the sentence that names each in messages.
LIMIT_TEXT = {
    "traction_left": "traction of the left track (|F_left| <= margin * Fmax_left)",
    "traction_right": "traction of the right track (|F_right| <= margin * Fmax_right)",
    "side_slide": "side slide (|lateral demand| <= lateral capacity of the soil)",
    "rollover_left": "roll-over (load on the left track >= rollover_margin * G)",
    "rollover_right": "roll-over (load on the right track >= rollover_margin * G)",
    "power": "drive power (P_left + P_right <= max_power)",
    "corridor": "the corridor (limits.corridor)",
    "obstacle": "an obstacle (limits.obstacles)",
}

#: Limits of the transient model (traction of the patch thrust, track slips, path curvature).
TRANSIENT_LIMIT_TEXT = {
    **LIMIT_TEXT,
    "traction_left": "traction of the left track (|thrust_left| <= margin * Fmax_left)",
    "traction_right": "traction of the right track (|thrust_right| <= margin * Fmax_right)",
    "slip_left": "slip of the left track (|1 - u_t / (r omega_s)| <= model.max_slip)",
    "slip_right": "slip of the right track (|1 - u_t / (r omega_s)| <= model.max_slip)",
    "curvature": "path curvature (|omega| <= max_curvature * speed)",
}

#: The unit of each limit's margin (its ``limit_<name>`` array and the "broken by ..." of the
#: messages): each term of ``limit_terms`` is scaled to be near one at its cap, forces by the
#: weight G, the power by G times the speed cap, the corridor by ``GEOMETRY_SCALE``. (Every
#: message said "per weight", also of a transient slip limit.)
LIMIT_UNIT = {
    "traction_left": "per weight", "traction_right": "per weight", "side_slide": "per weight",
    "rollover_left": "per weight", "rollover_right": "per weight",
    "power": "W per (weight x speed cap)",
    "corridor": "m per 100 m",
    "obstacle": "distance from the centre per radius",
}

#: The unit of each transient limit's margin (``transient_limit_terms``): the slip term
#: max_slip^2 (r omega_s)^2 - (r omega_s - u_t)^2 is a squared speed, per speed cap squared (it
#: is small wherever the track is slow, whatever its slip); the curvature term
#: max_curvature^2 V^2 - omega^2 a squared yaw rate, per (max_curvature x speed cap)^2.
TRANSIENT_LIMIT_UNIT = {
    **LIMIT_UNIT,
    "slip_left": "(m/s)^2 per speed cap squared", "slip_right": "(m/s)^2 per speed cap squared",
    "curvature": "(rad/s)^2 per (max_curvature x speed cap)^2",
}

#: Box bounds of the NLP's states and controls (``box_margins``), reported, not terms.
BOX_TEXT = {
    "speed": "the speed cap (0 <= V <= limits.max_speed or the vehicle's)",
    "curvature_cap": "the curvature cap (|kappa| <= limits.max_curvature, default 1 / tread)",
    "accel": "the acceleration cap (|a| <= limits.max_accel)",
}

#: Length per unit of the corridor margin, m (the NLP's position scale).
GEOMETRY_SCALE = 100.0

#: Outputs of the quasi-steady model the limits read.
MODEL_OUTPUTS = ("F_left", "F_right", "Fmax_left", "Fmax_right", "W_left", "W_right",
                 "lateral_demand", "power_left", "power_right")

#: A limit set without a terrain: what the limits read of a Problem.
LimitSet = namedtuple("LimitSet", "vehicle soil limits")


def limit_set(vehicle: Vehicle, soil: Soil, limits: Limits | None = None) -> LimitSet:
    """A limit set of ``vehicle`` on ``soil`` under ``limits`` (default ``Limits()``)."""
    if limits is None:
        limits = Limits()
    return LimitSet(vehicle, soil, limits)


# -- the terms the NLPs enforce -------------------------------------------------------------------
def _traction_pair(side, F, fmax, margin, G):
    return [(f"traction_{side}", (margin * fmax - F) / G), (f"traction_{side}", (margin * fmax + F) / G)]


def _rollover(lim, W_left, W_right, G):
    return [("rollover_left", W_left / G - lim.rollover_margin),
            ("rollover_right", W_right / G - lim.rollover_margin)]


def _power(ls, p_left, p_right):
    pmax = ls.limits.power_cap(ls.vehicle)
    if pmax is None:
        return []
    return [("power", (pmax - p_left - p_right) / (ls.vehicle.weight * ls.limits.speed_cap(ls.vehicle)))]


def limit_terms(ls: LimitSet | Problem, out: dict, slope: Expr) -> list[tuple[str, Expr]]:
    """The quasi-steady limits as a list of (name, expression >= 0), each smooth (no |.|): a
    traction limit is the pair margin*Fmax -/+ F. ``out`` is the model's output dict (numpy or
    CasADi, keys ``MODEL_OUTPUTS``); ``slope`` rad."""
    veh, lim = ls.vehicle, ls.limits
    G = veh.weight
    terms = []
    for side in ("left", "right"):
        terms += _traction_pair(side, out[f"F_{side}"], out[f"Fmax_{side}"], lim.traction_margin, G)
    cap = lateral_capacity(veh, ls.soil, slope) * s.cos(slope) - lim.side_slide_margin
    q = out["lateral_demand"]
    terms += [("side_slide", cap - q), ("side_slide", cap + q)]
    terms += _rollover(lim, out["W_left"], out["W_right"], G)
    return terms + _power(ls, out["power_left"], out["power_right"])


def transient_limit_terms(ls: Problem, out: dict, u: Expr, v: Expr, omega: Expr, rim_left: Expr,
                          rim_right: Expr) -> list[tuple[str, Expr]]:
    """The transient limits as (name, expression >= 0), smooth, per weight unless said.

    ``out`` is the transient model's output dict (CasADi or numpy); u, v (m/s) body velocities,
    omega (rad/s) yaw rate, rim_left/right = r omega_s (m/s). Traction of the patch thrust
    against Fmax at that track's own load; slip |1 - u_t / (r omega_s)| <= model.max_slip written
    without the division as max_slip^2 (r omega_s)^2 - (r omega_s - u_t)^2 >= 0 (per speed cap
    squared: a locked or spinning track is infeasible however small the speeds); curvature
    omega^2 <= max_curvature^2 (u^2 + v^2) (per (cap * speed cap)^2); roll-over and power as the
    quasi-steady ones. Needs ``ls.model.max_slip`` (a Problem).
    """
    veh, lim, soil = ls.vehicle, ls.limits, ls.soil
    G, Vs = veh.weight, lim.speed_cap(veh)
    B, L, b = veh.tread, veh.contact_length, veh.track_width
    kc = lim.curvature_cap(veh)
    smax = ls.model.max_slip
    terms = []
    for side, rim, ut in (("left", rim_left, u - 0.5 * B * omega),
                          ("right", rim_right, u + 0.5 * B * omega)):
        fmax = max_tractive_effort(soil, out[f"W_{side}"], L, b)
        terms += _traction_pair(side, out[f"thrust_{side}"], fmax, lim.traction_margin, G)
        terms.append((f"slip_{side}", (smax**2 * rim * rim - (rim - ut) ** 2) / Vs**2))
    terms += _rollover(lim, out["W_left"], out["W_right"], G)
    terms.append(("curvature", (kc * kc * (u * u + v * v) - omega * omega) / (kc * Vs) ** 2))
    return terms + _power(ls, out["power_left"], out["power_right"])


# -- margins for reports, maps and planners ----------------------------------------------------
def min_by_name(terms) -> dict[str, np.ndarray]:
    """One numpy array per name of (name, value) pairs: the smallest of the values of a name."""
    out: dict[str, np.ndarray] = {}
    for name, expr in terms:
        v = np.asarray(expr, dtype=float)
        out[name] = np.minimum(out[name], v) if name in out else v
    return out


def margins(ls: LimitSet | Problem, out: dict, slope: ArrayLike) -> dict[str, np.ndarray]:
    """One numpy margin per quasi-steady limit (the smaller of each pair); < 0 means violated."""
    return min_by_name(limit_terms(ls, out, slope))


def geometry_margins(problem: Problem, x: ArrayLike, y: ArrayLike) -> dict[str, np.ndarray]:
    """Margins of the corridor ((distance inside) / 100 m) and of the obstacles (distance from the
    centre / radius - 1), numpy; only the ones the problem has."""
    lim = problem.limits
    x, y = np.asarray(x, float), np.asarray(y, float)
    out = {}
    c = lim.corridor
    if c is not None:
        out["corridor"] = np.minimum.reduce([x - c.x_min, c.x_max - x, y - c.y_min, c.y_max - y]) \
            / GEOMETRY_SCALE
    if lim.obstacles:
        out["obstacle"] = np.minimum.reduce([np.hypot(x - o.x, y - o.y) / o.radius - 1.0
                                             for o in lim.obstacles] + [np.full(x.shape, np.inf)])
    return out


def box_margins(ls: LimitSet | Problem, speed: ArrayLike, curvature: ArrayLike,
                accel: ArrayLike) -> dict[str, np.ndarray]:
    """Margins of the NLP's box bounds (``BOX_TEXT``), per cap: speed (the smaller of V and
    cap - V), curvature (cap - |kappa|) and acceleration (cap - |a|)."""
    veh, lim = ls.vehicle, ls.limits
    vs, kc = lim.speed_cap(veh), lim.curvature_cap(veh)
    v, k, a = (np.asarray(z, float) for z in (speed, curvature, accel))
    return {"speed": np.minimum(v, vs - v) / vs, "curvature_cap": (kc - np.abs(k)) / kc,
            "accel": (lim.max_accel - np.abs(a)) / lim.max_accel}


def model_outputs(res: SteadyStateResult) -> dict:
    """The outputs the limits read (``MODEL_OUTPUTS``) of a ``SteadyStateResult``."""
    return {n: getattr(res, n) for n in MODEL_OUTPUTS}


def evaluate_states(problem: Problem, x: ArrayLike, y: ArrayLike, yaw: ArrayLike, speed: ArrayLike,
                    curvature: ArrayLike, accel: ArrayLike
                    ) -> tuple[SteadyStateResult, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """Model outputs (SteadyStateResult), slope, heading and limit margins (the quasi-steady
    limits and the geometry) at planar states of a Problem."""
    ter = problem.terrain
    x, y, yaw = (np.asarray(a, dtype=float) for a in (x, y, yaw))
    slope = np.asarray(ter.slope(x, y), dtype=float) + 0.0 * x
    heading = np.asarray(ter.heading(x, y, yaw), dtype=float) + 0.0 * x
    res = steady_state(problem.vehicle, problem.soil, slope=slope, heading=heading,
                       speed=np.maximum(np.asarray(speed, dtype=float), 0.0), curvature=curvature,
                       accel=accel)
    m = margins(problem, model_outputs(res), slope)
    m.update(geometry_margins(problem, x, y))
    return res, slope, heading, m


def worst(margins: dict) -> tuple[str | None, float, int]:
    """(name, value, flat index) of the smallest margin over all limits and points; points where
    a margin is NaN (states no model output is defined at, e.g. an iterate IPOPT left at NaN) are
    passed over; (None, nan, -1) when margins are given and every one of them is NaN, (None, inf,
    -1) when none are."""
    best, nan = (None, math.inf, -1), False
    for name, v in margins.items():
        v = np.atleast_1d(np.asarray(v, float))
        ok = ~np.isnan(v)
        if not ok.any():
            nan = nan or v.size > 0
            continue
        i = int(np.flatnonzero(ok)[np.argmin(v[ok])])
        if best[0] is None or v[i] < best[1]:
            best = (name, float(v[i]), i)
    return (None, math.nan, -1) if best[0] is None and nan else best


def manoeuvre_margins(ls: LimitSet | Problem, slope: ArrayLike, heading: ArrayLike, speed: ArrayLike,
                      curvature: ArrayLike = 0.0, accel: ArrayLike = 0.0
                      ) -> tuple[SteadyStateResult, dict[str, np.ndarray]]:
    """(SteadyStateResult, margins dict) of steady driving at slope, heading on the slope (rad),
    speed (m/s), curvature (1/m) and acceleration (m/s^2), broadcast numpy arrays."""
    res = steady_state(ls.vehicle, ls.soil, slope=slope, heading=heading, speed=speed,
                       curvature=curvature, accel=accel)
    return res, margins(ls, model_outputs(res), slope)


def straight_margin(ls: LimitSet | Problem, slope: ArrayLike, heading: ArrayLike,
                    speed: ArrayLike) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(worst margin, margins dict) of straight, steady driving at headings on a slope."""
    _, m = manoeuvre_margins(ls, slope, heading, speed)
    shape = np.broadcast_shapes(np.shape(slope), np.shape(heading))
    return np.min(np.stack([np.broadcast_to(v, shape) for v in m.values()]), axis=0), m


# -- the critical heading --------------------------------------------------------------------------
#: Bisection steps of ``critical_headings`` (from a bracket of a quarter degree: 1e-17 rad).
BISECTION_STEPS = 50


def critical_headings(ls: LimitSet | Problem, slopes: ArrayLike, speed: float, *,
                      grid: np.ndarray | None = None, values: np.ndarray | None = None,
                      n: int = 361) -> np.ndarray:
    """Critical heading psi_c per slope, rad in [0, pi): the smallest |psi| (from the uphill fall
    line) at which the vehicle can drive straight and steadily at ``speed`` within every limit
    (Rowe & Ross's impermissible-heading boundary); 0 where it can climb the fall line, nan where
    no heading can be held. Straight driving is mirror-symmetric in psi.

    Bracketed on ``grid`` (ascending headings in [0, pi); default ``2 n - 1`` points over [0, pi],
    a quarter degree apart for the default n) with the worst margins ``values[slope, heading]``
    there (computed when not given), then ``BISECTION_STEPS`` bisection steps on the model,
    vectorised over slopes. Without load transfer (h = 0) and sinkage it equals
    ``acos((2 m Fmax/G - f_r cos(alpha)) / sin(alpha))`` with Fmax at W = G cos(alpha)/2
    (``closed_form_critical_heading``).
    """
    slopes = np.atleast_1d(np.asarray(slopes, dtype=float))
    if grid is None:
        grid = np.linspace(0.0, math.pi, 2 * n - 1)
    if values is None:
        values = straight_margin(ls, slopes[:, None], grid[None, :], speed)[0]
    ok = values >= 0.0
    psi_c = np.full(slopes.size, np.nan)
    first = np.where(ok.any(axis=1), ok.argmax(axis=1), -1)
    psi_c[first == 0] = 0.0
    todo = np.nonzero(first > 0)[0]
    if todo.size:
        lo = grid[first[todo] - 1].copy()     # infeasible
        hi = grid[first[todo]].copy()         # feasible
        for _ in range(BISECTION_STEPS):
            mid = 0.5 * (lo + hi)
            good = straight_margin(ls, slopes[todo], mid, speed)[0] >= 0.0
            hi = np.where(good, mid, hi)
            lo = np.where(good, lo, mid)
        psi_c[todo] = hi
    return psi_c


def critical_heading(problem_or_vehicle: Problem | LimitSet | Vehicle, soil: Soil | None = None, *,
                     slope: float, speed: float = 0.0, traction_margin: float = 1.0,
                     n: int = 361) -> float | None:
    """Critical heading psi_c of a climb, rad in [0, pi/2] (``critical_headings`` at one slope);
    None when no climbing heading (|psi| < pi/2) can be held. Accepts a Problem or limit set (its
    limits), or a vehicle and soil with ``traction_margin``."""
    if soil is None:
        ls = problem_or_vehicle
    else:
        ls = limit_set(problem_or_vehicle, soil,
                       Limits(traction_margin=traction_margin, max_speed=max(speed, 1e-3) * 10))
    psi = float(critical_headings(ls, float(slope), speed, n=n)[0])
    if not math.isfinite(psi) or psi >= math.pi / 2 - 1e-12:
        return None
    return psi


def closed_form_critical_heading(vehicle: Vehicle, soil: Soil, slope: float,
                                 traction_margin: float = 1.0) -> float | None:
    """Rowe & Ross's boundary without load transfer and sinkage (h = 0), rad:
    cos(psi_c) = (2 m Fmax/G - f_r cos(alpha)) / sin(alpha), Fmax at W = G cos(alpha)/2."""
    from .models.terramechanics import rolling_coefficient

    G = vehicle.weight
    fmax = max_tractive_effort(soil, 0.5 * G * math.cos(slope), vehicle.contact_length,
                               vehicle.track_width)
    c = (2 * traction_margin * fmax / G - rolling_coefficient(soil, 0.0) * math.cos(slope)) / math.sin(slope)
    if c >= 1:
        return 0.0
    if c <= 0:
        return None
    return math.acos(c)


# -- energy ----------------------------------------------------------------------------------------
def _drawn(p, objective):
    return np.maximum(p, 0) / objective.drive_efficiency - objective.regen_efficiency * np.maximum(-p, 0)


def energy_rate(objective: Objective, p_left: ArrayLike, p_right: ArrayLike) -> np.ndarray:
    """Electrical power drawn (W) of the objective's drive model, numpy: per track
    max(P, 0) / eta_drive - eta_regen max(-P, 0), or of P_left + P_right when the sides share
    power (``Objective.power_sharing``)."""
    if getattr(objective, "power_sharing", False):
        return _drawn(p_left + p_right, objective)
    return _drawn(p_left, objective) + _drawn(p_right, objective)


def slack_energy_rate(objective: Objective, slack_sum, power_sum):
    """Electrical power drawn (W) with exact slacks, numbers or CasADi symbols: with S >= P,
    S >= 0 per track (or one S >= P_left + P_right when the sides share power) at an optimum
    S = max(P, 0), so ``energy_rate`` is (1 / eta_drive - eta_regen) sum S + eta_regen sum P.
    ``slack_sum`` is the sum of the slacks, ``power_sum`` P_left + P_right."""
    coef = 1.0 / objective.drive_efficiency - objective.regen_efficiency
    return coef * slack_sum + objective.regen_efficiency * power_sum


def energy_per_metre(objective: Objective, res: SteadyStateResult) -> np.ndarray:
    """Energy drawn per metre of surface, J/m, from a SteadyStateResult at speed > 0: the
    ``energy_rate`` over the speed."""
    return energy_rate(objective, res.power_left, res.power_right) / np.maximum(res.speed, 1e-9)
