"""From a collocation solution to a ``trackopt.Result``: the one post-processor of both
transcriptions (quasi-steady ``Collocation`` and ``TransientCollocation``).

``collocation_result(problem, raw, stats, evaluate, wording)``

* ``raw``: N, degree, T and the solution in the units ``evaluate`` takes: ``nodes`` (states at the
  N + 1 nodes), ``colloc`` (states at the N * d Radau points, interval-major), ``controls``
  (N columns, constant over each interval, or N + 1, at the nodes and linear in time on each
  interval, or N * d, at the Radau points with ``control_points`` their local times:
  ``controls_at``);
* ``evaluate(t, Z, U)``: the trajectory dict (``trackopt.result`` module doc) at states Z and
  controls U (columns), with ``limit_<name>`` margins, x, y, heading, slope and the sprocket
  powers;
* the trajectory covers the start node and every collocation point; the energy is the Radau
  quadrature of ``trackopt.limits.energy_rate``; the answer is re-checked on a 5x finer grid (the
  state polynomial of each interval at 5 d + 1 points, the controls there by ``controls_at``)
  against ``FINE_TOLERANCE``;
* status: "optimal" when IPOPT converged and the fine grid holds, naming the binding limit
  (margin <= ``BINDING``) or the closest one; "optimal within tolerance" (status "optimal",
  ``Result.fine_grid_margin`` < 0, said in the message with the number) when the fine grid breaks
  a limit by less than ``FINE_TOLERANCE``; "failed" when it breaks one by more, or IPOPT stopped
  otherwise. IPOPT's "Infeasible_Problem_Detected" is no proof (its restoration phase converged
  to a local minimum of the constraint violation), so it is "failed" too: the message says what
  was tried, the likely culprits at the last iterate (``suspects``) and what to try. Only the
  pre-checks (``hopeless_result``) answer "infeasible";
* a result that is not optimal carries its last iterate (``Result.trajectory_kind`` = "last
  iterate"), with the values no physical state can have omitted (``plausible``): no energy and
  no duration (``Result.energy``/``duration`` NaN; the last iterate's are in ``stats``
  ``energy_last_iterate``/``duration_last_iterate``), and no slip, power, sprocket speed or
  cumulative energy where the slip is beyond +-100 %.

``hopeless_result(problem, message, guess)``: the Result of a problem refused before solving.
``evaluate_trajectory(problem, t, x, y, yaw, speed, curvature, accel)``: the quasi-steady
trajectory arrays of planar states.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..limits import LIMIT_TEXT, LIMIT_UNIT, energy_rate, evaluate_states, worst
from ..result import TRAJECTORY_NAMES, Result, Status
from .radau import collocation_times, cumulative_energy, lagrange_matrix, radau_tables

#: Relative tolerance of the re-check on the 5x finer grid (margins are per vehicle weight).
FINE_TOLERANCE = 1e-3
#: Margin below which a limit counts as binding in the message.
BINDING = 1e-4
#: IPOPT statuses that count as converged.
CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


@dataclass(frozen=True)
class Wording:
    """What differs between the transcriptions' messages: the limit sentences, the model named
    in messages, ``bounds`` (no longer worded: IPOPT's infeasibility is reported "failed" with
    the culprits of ``suspects``; kept so the transcriptions' wordings still build), the advice
    when the fine grid breaks a limit, whether a place names its speed, and the limits the fine
    grid checks (None: all)."""

    limit_text: dict
    model: str = ""
    bounds: str = "corridor, obstacles, heading step or speed bounds"
    refine_hint: str = "use more intervals ([solver] intervals) or more mesh refinements ([solver] refine)"
    with_speed: bool = False
    fine_checked: tuple | None = None
    #: the unit of each limit's margin in messages (``trackopt.limits.LIMIT_UNIT``)
    limit_unit: dict = field(default_factory=lambda: LIMIT_UNIT)

    def unit(self, name) -> str:
        return self.limit_unit.get(name, "scaled")

    def where(self, tr, i) -> str:
        speed = f", speed {tr['speed'][i]:.3g} m/s" if self.with_speed else ""
        return (f"t = {tr['t'][i]:.3g} s, (x, y) = ({tr['x'][i]:.4g}, {tr['y'][i]:.4g}) m, heading "
                f"{math.degrees(tr['heading'][i]):.1f} deg on a "
                f"{math.degrees(tr['slope'][i]):.1f}-degree slope{speed}")


QUASI_STEADY = Wording(LIMIT_TEXT)


def evaluate_trajectory(problem, t, x, y, yaw, speed, curvature, accel) -> dict:
    """Every quasi-steady trajectory array (``trackopt.result``) of the states and controls
    given, from the model."""
    res, slope, heading, margins = evaluate_states(problem, x, y, yaw, speed, curvature, accel)
    traj = dict(t=np.asarray(t, float), x=np.asarray(x, float), y=np.asarray(y, float),
                yaw=np.asarray(yaw, float), speed=np.asarray(speed, float),
                curvature=np.asarray(curvature, float) + 0 * np.asarray(t, float),
                accel=np.asarray(accel, float) + 0 * np.asarray(t, float), heading=heading,
                slope=slope)
    for n in TRAJECTORY_NAMES:
        if n not in traj and n != "cumulative_energy":
            traj[n] = np.asarray(getattr(res, n), float)
    for n, v in margins.items():
        traj[f"limit_{n}"] = np.asarray(v, float)
    return traj


def controls_at(U, N, tau, points=None):
    """The controls at local times ``tau`` (in [0, 1]) of each of the N intervals, interval-major
    (2 x N * len(tau)), from ``U``: N columns, constant over each interval, or N + 1, at the nodes
    and linear in time on each interval ((1 - tau) u_k + tau u_k+1). With ``points`` (the local
    times of the d Radau points, 0 excluded): N * d columns, the controls at those points of each
    interval (``transcription.CONTROLS`` = "points"), the polynomial of degree d - 1 through them
    on each interval (discontinuous at the nodes; on [0, tau_1] its extrapolation): the control
    whose state polynomial the collocation makes (the speed's, V' = a, exactly). CasADi or
    numpy, as ``U``."""
    sym = isinstance(U, (ca.MX, ca.SX, ca.DM))
    kron = ca.kron if sym else np.kron
    row = np.asarray(tau, float).reshape(1, -1)
    if points is not None:
        W = lagrange_matrix(points, np.atleast_1d(np.asarray(tau, float)))   # len(tau) x d
        d = W.shape[1]
        if sym:
            return ca.mtimes(U, ca.kron(ca.DM.eye(N), ca.sparsify(ca.DM(W.T))))
        return (np.asarray(U, float).reshape(U.shape[0], N, d) @ W.T).reshape(U.shape[0], -1)
    if U.shape[1] == N:
        return kron(U, ca.DM(np.ones_like(row)) if sym else np.ones_like(row))
    lo, hi = (ca.DM(1.0 - row), ca.DM(row)) if sym else (1.0 - row, row)
    return kron(U[:, :N], lo) + kron(U[:, 1:], hi)


def _limits_of(tr, names=None) -> dict:
    return {k[6:]: v for k, v in tr.items() if k.startswith("limit_") and (names is None or
                                                                           k[6:] in names)}


def _status(problem, stats, margins, tr, fine_margins, ftr, wording):
    """(status, message, binding limit name or None)."""
    text, where, unit = wording.limit_text, wording.where, wording.unit
    name, val, idx = worst(margins)
    fname, fval, fidx = worst(fine_margins)
    st = stats.get("return_status", "")
    if name is None or (fname is None and math.isnan(fval)):
        # no limit evaluates to a number anywhere: the iterate's states are not finite
        return Status.FAILED, (
            f"IPOPT stopped with {st} after {stats.get('iterations')} iterations on "
            f"{stats.get('intervals')} intervals; no limit can be evaluated at its last iterate "
            f"(its states are not finite numbers); try: {TRY_HINT}"), None
    if st in CONVERGED:
        if fval < -FINE_TOLERANCE:
            return Status.FAILED, (
                f"the solution breaks the limit of {text[fname]} by {-fval:.3g} ({unit(fname)}) "
                f"between the collocation points (re-check on a 5x finer grid) at "
                f"{where(ftr, fidx)}; {wording.refine_hint}"), fname
        tol = ""
        if fval < 0:
            tol = (f"; within tolerance: the re-check on a 5x finer grid breaks "
                   f"{text[fname]} by {-fval:.2g} ({unit(fname)}; accepted up to {FINE_TOLERANCE:g}) "
                   f"at {where(ftr, fidx)}")
        bound = [(n, float(np.mean(v <= BINDING))) for n, v in margins.items() if np.any(v <= BINDING)]
        if not bound:
            return Status.OPTIMAL, (f"no limit binds; the closest is {text[name]} with margin "
                                    f"{val:.3g} at {where(tr, idx)}{tol}"), None
        bound.sort(key=lambda kv: -kv[1])
        n0, frac = bound[0]
        first = int(np.argmax(margins[n0] <= BINDING))
        others = "".join(f"; also {text[n]} ({100 * f:.0f} %)" for n, f in bound[1:3])
        return Status.OPTIMAL, (f"binding limit: {text[n0]} on {100 * frac:.0f} % of the points, "
                                f"first at {where(tr, first)}{others}{tol}"), n0
    what = (f"IPOPT stopped with {st} after {stats.get('iterations')} iterations on "
            f"{stats.get('intervals')} intervals (start: {stats.get('initial_guess') or 'the guess'})")
    if st == "Infeasible_Problem_Detected":
        what += (" (its restoration phase found no feasible point near the last iterate: a local "
                 "answer, not a proof that none exists)")
    sus = suspects(problem, tr, margins, text)
    if val < 0:
        last = (f"worst limit at the last iterate: {text[name]}, broken by {_num(-val)} "
                f"({unit(name)}) at {where(tr, idx)}")
    else:
        last = (f"the limits hold at the last iterate (closest: {text[name]}, margin {_num(val)}), "
                f"its dynamics or goal do not")
    return Status.FAILED, (
        f"{what}; {last}" + (f"; likely culprits: {'; '.join(sus)}" if sus else "")
        + f"; try: {TRY_HINT}"), name


#: What to try after a failed solve (the end of its message).
TRY_HINT = ("relax the limits named, start from a planned seed ([seed] planner = \"lattice\" or "
            "\"rrtstar\"), or change solver.intervals / solver.max_iter")

#: Fraction of the points at a cap above which the cap is named as a culprit.
SATURATED = 0.25


def _num(v) -> str:
    """A margin or size for a message: 3 significant digits; "unbounded" when not finite."""
    return f"{v:.3g}" if math.isfinite(v) else "unbounded"


def suspects(problem, tr, margins, text) -> list[str]:
    """Sentences naming the limits a failed solve most likely ran into: the caps the last iterate
    sits on (curvature, speed, acceleration on at least ``SATURATED`` of its points), every limit
    it breaks, and a turn the curvature cap makes longer than the straight distance several times
    over (|change of heading on the slope| / curvature cap, a lower bound of the path length)."""
    lim, veh = problem.limits, problem.vehicle
    out = []
    kc = lim.curvature_cap(veh)
    st, gl = problem.start, problem.goal
    if gl.yaw is not None:
        ter = problem.terrain
        dpsi = float(ter.heading(gl.x, gl.y, gl.yaw)) - float(ter.heading(st.x, st.y, st.yaw))
        dpsi = abs((dpsi + math.pi) % (2 * math.pi) - math.pi)
        need, dist = dpsi / kc, math.hypot(gl.x - st.x, gl.y - st.y)
        if need > 3 * max(dist, 1.0):
            out.append(f"the curvature cap ({kc:.3g} 1/m, a {1 / kc:.3g} m radius): turning the "
                       f"{math.degrees(dpsi):.0f} deg from the start to the goal heading takes at "
                       f"least {need:.3g} m of path, {need / lim.speed_cap(veh):.3g} s at the speed "
                       f"cap, for a goal {dist:.3g} m away")
    caps = (("curvature", "the curvature cap", kc, "1/m"),
            ("speed", "the speed cap", lim.speed_cap(veh), "m/s"),
            ("accel", "the acceleration cap", lim.max_accel, "m/s^2"))
    for key, label, cap, unit in caps:
        v = tr.get(key)
        if v is None or cap is None or not np.size(v) or (key == "curvature" and out):
            continue
        frac = float(np.mean(np.abs(np.asarray(v, float)) >= 0.99 * cap))
        if frac >= SATURATED:
            out.append(f"{label} ({cap:.3g} {unit}), reached on {100 * frac:.0f} % of the points")
    for n, v in sorted(margins.items(), key=lambda kv: float(np.min(kv[1]))):
        if np.size(v) and float(np.min(v)) < 0:
            out.append(f"{text.get(n, n)} (broken by {_num(-float(np.min(v)))} on "
                       f"{100 * float(np.mean(v < 0)):.0f} % of the points)")
    return out[:4]


#: Slip ratios beyond this size are no physical state (the model clips 1 - i at 1e-6, so the
#: last iterate of a solve that broke traction can hold slips of 1e6); the quantities computed
#: from them are omitted with them.
SLIP_LIMIT = 1.0
_FROM_SLIP = ("slip_{s}", "power_{s}", "sprocket_speed_{s}")


def plausible(tr: dict) -> tuple[dict, dict]:
    """(trajectory, what was omitted): a last iterate with the values no physical state can have
    set to NaN (None in JSON, empty in CSV, gaps in plots): slips beyond +-``SLIP_LIMIT`` and the
    power and sprocket speed of those points, any non-finite value, and the cumulative energy
    from the first point whose power is omitted on."""
    tr = {k: np.array(v, float, copy=True) for k, v in tr.items()}
    omitted = {}
    for side in ("left", "right"):
        slip = tr.get(f"slip_{side}")
        if slip is None:
            continue
        bad = ~(np.abs(slip) <= SLIP_LIMIT)
        if bad.any():
            for pat in _FROM_SLIP:
                n = pat.format(s=side)
                if n in tr:
                    tr[n][bad] = math.nan
                    omitted[n] = int(bad.sum())
    for n, v in tr.items():
        bad = ~np.isfinite(v)
        if n != "cumulative_energy" and bad.any() and n not in omitted:
            omitted[n] = int(bad.sum())
    if "cumulative_energy" in tr:
        lost = np.zeros(len(tr["cumulative_energy"]), bool)
        for side in ("left", "right"):
            if f"power_{side}" in tr:
                lost |= ~np.isfinite(tr[f"power_{side}"])
        lost = np.maximum.accumulate(lost) if lost.size else lost
        if lost.any():
            tr["cumulative_energy"][lost] = math.nan
            omitted["cumulative_energy"] = int(lost.sum())
    return tr, omitted


def collocation_result(problem, raw: dict, stats: dict, evaluate, wording: Wording = QUASI_STEADY
                       ) -> Result:
    """Assemble the Result of a collocation solution (module docstring)."""
    N, d, T = raw["N"], raw["degree"], raw["T"]
    tau, _, _, B, A = radau_tables(d)
    h = T / N
    nodes, colloc, U = raw["nodes"], raw["colloc"], raw["controls"]
    pts = raw.get("control_points")         # controls at the Radau points (``controls_at``)
    # time-ordered points: node 0, then the d collocation points of each interval
    t = collocation_times(N, d, T, tau)
    u0 = U[:, :1] if pts is None else controls_at(U[:, :len(pts)], 1, [0.0], pts)
    tr = evaluate(t, np.hstack([nodes[:, :1], colloc]),
                  np.hstack([u0, controls_at(U, N, tau[1:], pts)]))
    rate = energy_rate(problem.objective, tr["power_left"], tr["power_right"])
    tr["cumulative_energy"], energy = cumulative_energy(rate, N, d, h, A, B)

    # the re-check on the 5x finer grid: the state polynomial of each interval at 5 d + 1 points
    m = 5 * d + 1
    te = np.linspace(0.0, 1.0, m)
    L = lagrange_matrix(tau, te)
    fz = np.hstack([np.hstack([nodes[:, k:k + 1], colloc[:, k * d:(k + 1) * d]]) @ L.T
                    for k in range(N)])
    ft = ((np.arange(N)[:, None] + te[None, :]) * h).ravel()
    ftr = evaluate(ft, fz, controls_at(U, N, te, pts))
    frate = energy_rate(problem.objective, ftr["power_left"], ftr["power_right"]).reshape(N, m)
    fine_energy = float(np.sum(np.trapezoid(frate, dx=h / (m - 1), axis=1)))
    fine = dict(t=ft, **{k: v for k, v in ftr.items() if k.startswith("limit_")}, x=ftr["x"],
                y=ftr["y"], heading=ftr["heading"], slope=ftr["slope"], energy=fine_energy)

    fmargins = _limits_of(ftr, wording.fine_checked)
    fname, fval, _ = worst(fmargins)
    stats = dict(stats, energy_fine_grid=fine_energy,
                 fine_grid_worst={"limit": fname, "margin": float(fval)},
                 controls=("points" if pts is not None else
                           "constant" if U.shape[1] == N else "linear"))
    status, msg, binding = _status(problem, stats, _limits_of(tr), tr, fmargins, ftr, wording)
    kind = "solution"
    if status == Status.FAILED and stats.get("return_status") in CONVERGED:
        stats["fine_grid_failed"] = True
    if status != Status.OPTIMAL:
        # the last iterate, for diagnosis: no energy and no duration (the objective of a point
        # that breaks the limits is no answer: a study table once listed a failed case's 15,095 s
        # as if it were one), and nothing no physical state can have
        kind = "last iterate"
        tr, omitted = plausible(tr)
        if omitted:
            stats["omitted"] = omitted
        stats["energy_last_iterate"] = float(energy) if abs(energy) < 1e15 else None
        stats["duration_last_iterate"] = float(T) if math.isfinite(T) else None
        energy = T = math.nan
    return Result(status=status, message=msg, energy=float(energy), duration=float(T),
                  trajectory=tr, stats=stats, fine=fine, problem=problem, binding_limit=binding,
                  trajectory_kind=kind, fine_grid_margin=float(fval) if math.isfinite(fval) else None)


def hopeless_result(problem, message: str, guess=None) -> Result:
    """Result for a problem refused before solving: trajectory = the initial guess, evaluated."""
    if guess is None:
        from .guess import hermite_guess

        guess = hermite_guess(problem, n=51)
    traj = evaluate_trajectory(problem, guess.t, guess.x, guess.y, guess.yaw, guess.speed,
                               guess.curvature, guess.accel)
    rate = energy_rate(problem.objective, traj["power_left"], traj["power_right"])
    traj["cumulative_energy"] = np.concatenate(
        [[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(guess.t))])
    stats = dict(return_status="not solved (pre-check)", iterations=0, solve_time=0.0,
                 build_time=0.0, intervals=0, initial_guess=guess.note)
    traj, omitted = plausible(traj)
    if omitted:
        stats["omitted"] = omitted
    return Result(status=Status.INFEASIBLE, message=message, energy=math.nan, duration=math.nan,
                  trajectory=traj, stats=stats, problem=problem, trajectory_kind="initial guess")
