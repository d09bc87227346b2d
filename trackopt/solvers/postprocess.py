"""From a collocation solution to a ``trackopt.Result``: the one post-processor of both
transcriptions (quasi-steady ``Collocation`` and ``TransientCollocation``).

``collocation_result(problem, raw, stats, evaluate, wording)``

* ``raw``: N, degree, T and the solution in the units ``evaluate`` takes: ``nodes`` (states at the
  N + 1 nodes), ``colloc`` (states at the N * d Radau points, interval-major), ``controls``
  (N columns, constant over each interval);
* ``evaluate(t, Z, U)``: the trajectory dict (``trackopt.result`` module doc) at states Z and
  controls U (columns), with ``limit_<name>`` margins, x, y, heading, slope and the sprocket
  powers;
* the trajectory covers the start node and every collocation point; the energy is the Radau
  quadrature of ``trackopt.limits.energy_rate``; the answer is re-checked on a 5x finer grid (the
  state polynomial of each interval at 5 d + 1 points) against ``FINE_TOLERANCE``;
* status: "optimal" when IPOPT converged and the fine grid holds, naming the binding limit
  (margin <= ``BINDING``) or the closest one; "failed" when the fine grid breaks a limit or IPOPT
  stopped otherwise; "infeasible" on IPOPT's infeasibility proof.

``hopeless_result(problem, message, guess)``: the Result of a problem refused before solving.
``evaluate_trajectory(problem, t, x, y, yaw, speed, curvature, accel)``: the quasi-steady
trajectory arrays of planar states.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..limits import LIMIT_TEXT, energy_rate, evaluate_states, worst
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
    in "no feasible trajectory found...", the bounds an infeasible problem may hit, the advice
    when the fine grid breaks a limit, whether a place names its speed, and the limits the fine
    grid checks (None: all)."""

    limit_text: dict
    model: str = ""
    bounds: str = "corridor, obstacles, heading step or speed bounds"
    refine_hint: str = "use more intervals or a smaller max_heading_step_deg"
    with_speed: bool = False
    fine_checked: tuple | None = None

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


def _limits_of(tr, names=None) -> dict:
    return {k[6:]: v for k, v in tr.items() if k.startswith("limit_") and (names is None or
                                                                           k[6:] in names)}


def _status(stats, margins, tr, fine_margins, ftr, wording):
    """(status, message, binding limit name or None)."""
    text, where = wording.limit_text, wording.where
    name, val, idx = worst(margins)
    fname, fval, fidx = worst(fine_margins)
    st = stats.get("return_status", "")
    if st in CONVERGED:
        if fval < -FINE_TOLERANCE:
            return Status.FAILED, (
                f"the solution breaks the limit of {text[fname]} by {-fval:.3g} (per weight) "
                f"between the collocation points (re-check on a 5x finer grid) at "
                f"{where(ftr, fidx)}; {wording.refine_hint}"), fname
        bound = [(n, float(np.mean(v <= BINDING))) for n, v in margins.items() if np.any(v <= BINDING)]
        if not bound:
            return Status.OPTIMAL, (f"no limit binds; the closest is {text[name]} with margin "
                                    f"{val:.3g} at {where(tr, idx)}"), None
        bound.sort(key=lambda kv: -kv[1])
        n0, frac = bound[0]
        first = int(np.argmax(margins[n0] <= BINDING))
        others = "".join(f"; also {text[n]} ({100 * f:.0f} %)" for n, f in bound[1:3])
        return Status.OPTIMAL, (f"binding limit: {text[n0]} on {100 * frac:.0f} % of the points, "
                                f"first at {where(tr, first)}{others}"), n0
    if st == "Infeasible_Problem_Detected":
        if val < 0:
            return Status.INFEASIBLE, (
                f"no feasible trajectory found{wording.model}; at the last iterate the limit of "
                f"{text[name]} is broken by {-val:.3g} (per weight) at {where(tr, idx)}"), name
        return Status.INFEASIBLE, (
            f"no feasible trajectory found{wording.model}: the start, goal and dynamics cannot be "
            f"joined within the limits ({wording.bounds})"), None
    return Status.FAILED, (f"IPOPT stopped with {st} after {stats.get('iterations')} iterations; "
                           f"worst limit at the last iterate: {text[name]}, margin {val:.3g} at "
                           f"{where(tr, idx)}"), name


def collocation_result(problem, raw: dict, stats: dict, evaluate, wording: Wording = QUASI_STEADY
                       ) -> Result:
    """Assemble the Result of a collocation solution (module docstring)."""
    N, d, T = raw["N"], raw["degree"], raw["T"]
    tau, _, _, B, A = radau_tables(d)
    h = T / N
    nodes, colloc, U = raw["nodes"], raw["colloc"], raw["controls"]
    # time-ordered points: node 0, then the d collocation points of each interval
    t = collocation_times(N, d, T, tau)
    tr = evaluate(t, np.hstack([nodes[:, :1], colloc]), np.hstack([U[:, :1], np.repeat(U, d, axis=1)]))
    rate = energy_rate(problem.objective, tr["power_left"], tr["power_right"])
    tr["cumulative_energy"], energy = cumulative_energy(rate, N, d, h, A, B)

    # the re-check on the 5x finer grid: the state polynomial of each interval at 5 d + 1 points
    m = 5 * d + 1
    te = np.linspace(0.0, 1.0, m)
    L = lagrange_matrix(tau, te)
    fz = np.hstack([np.hstack([nodes[:, k:k + 1], colloc[:, k * d:(k + 1) * d]]) @ L.T
                    for k in range(N)])
    ft = ((np.arange(N)[:, None] + te[None, :]) * h).ravel()
    ftr = evaluate(ft, fz, np.repeat(U, m, axis=1))
    frate = energy_rate(problem.objective, ftr["power_left"], ftr["power_right"]).reshape(N, m)
    fine_energy = float(np.sum(np.trapezoid(frate, dx=h / (m - 1), axis=1)))
    fine = dict(t=ft, **{k: v for k, v in ftr.items() if k.startswith("limit_")}, x=ftr["x"],
                y=ftr["y"], heading=ftr["heading"], slope=ftr["slope"], energy=fine_energy)

    fmargins = _limits_of(ftr, wording.fine_checked)
    fname, fval, _ = worst(fmargins)
    stats = dict(stats, energy_fine_grid=fine_energy,
                 fine_grid_worst={"limit": fname, "margin": float(fval)})
    status, msg, binding = _status(stats, _limits_of(tr), tr, fmargins, ftr, wording)
    if status == Status.FAILED and stats.get("return_status") in CONVERGED:
        stats["fine_grid_failed"] = True
    return Result(status=status, message=msg, energy=float(energy), duration=float(T),
                  trajectory=tr, stats=stats, fine=fine, problem=problem, binding_limit=binding)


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
    return Result(status=Status.INFEASIBLE, message=message, energy=math.nan, duration=math.nan,
                  trajectory=traj, stats=stats, problem=problem)
