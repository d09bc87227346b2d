"""The answer to a ``Problem``: status, energy, duration, the trajectory as named arrays, solver
statistics; ``to_json``, ``to_csv``, ``plot``.

``status`` is "optimal", "infeasible" or "failed"; ``message`` is one sentence naming the binding
(optimal) or violated (otherwise) limit and where. A failed or infeasible result keeps the last
iterate in ``trajectory`` for diagnosis; it is never None.

Trajectory arrays (all equal length, SI units, time-ordered over the node and the collocation
points of every interval): t, x, y, yaw, speed, curvature, accel, heading (on the slope, from the
uphill fall line), slope, F_left/right, Fmax_left/right, W_left/right, power_left/right, slip_left/
right, cumulative_energy, the model's margins (traction_margin_left/right, side_slide_margin,
rollover_margin_left/right, pivot_margin) and ``limit_<name>``: the margin to each enforced limit
of the problem (``trackopt.solvers.feasibility.LIMIT_TEXT``), per weight; < 0 means violated.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field

import numpy as np

#: Relative tolerance of the re-check on the 5x finer grid (margins are per vehicle weight).
FINE_TOLERANCE = 1e-3

TRAJECTORY_NAMES = (
    "t", "x", "y", "yaw", "speed", "curvature", "accel", "heading", "slope", "F_left", "F_right",
    "Fmax_left", "Fmax_right", "W_left", "W_right", "power_left", "power_right", "slip_left",
    "slip_right", "cumulative_energy", "traction_margin_left", "traction_margin_right",
    "side_slide_margin", "rollover_margin_left", "rollover_margin_right", "pivot_margin")


@dataclass(frozen=True)
class Result:
    """Outcome of ``trackopt.solve``. ``energy`` in J, ``duration`` in s, ``trajectory`` a dict
    of equal-length numpy arrays (see module doc), ``stats`` solver statistics (iterations,
    build_time, solve_time, return_status, ...), ``fine`` the re-check on the 5x grid."""

    status: str
    message: str
    energy: float
    duration: float
    trajectory: dict
    stats: dict = field(default_factory=dict)
    fine: dict = field(default_factory=dict, repr=False)
    problem: object = field(default=None, repr=False, compare=False)

    @property
    def ok(self) -> bool:
        return self.status == "optimal"

    @property
    def worst_margin(self) -> float:
        """Smallest margin to any enforced limit over the trajectory (per weight)."""
        vals = [np.min(v) for k, v in self.trajectory.items() if k.startswith("limit_") and len(v)]
        return float(min(vals)) if vals else math.nan

    def summary(self) -> str:
        """A few lines for the terminal."""
        st = self.stats
        lines = [f"status: {self.status}: {self.message}"]
        if self.status != "infeasible" or st.get("iterations", 0) > 0:
            lines.append(f"energy: {self.energy / 1e6:.4g} MJ   duration: {self.duration:.4g} s   "
                         f"worst margin: {self.worst_margin:.3g}")
        lines.append(f"solver: {st.get('return_status', '-')}, {st.get('iterations', 0)} iterations, "
                     f"{st.get('solve_time', 0.0):.3g} s solve + {st.get('build_time', 0.0):.3g} s build, "
                     f"{st.get('intervals', 0)} intervals; guess: {st.get('initial_guess', '-')}")
        ref = st.get("refinements")
        if ref:
            def step(h):
                fm = h.get("fine_grid_margin")
                fm = "-" if fm is None or not math.isfinite(fm) else f"{fm:.2g}"
                then = {"restarted": ", then restarted"}.get(h.get("then"), "")
                return (f"{h['intervals']} ({h['status']}, {h['iterations']} it., fine-grid "
                        f"margin {fm}{then})")

            lines.append(f"mesh refinement: {', '.join(step(h) for h in ref)}")
        return "\n".join(lines)

    def __str__(self):
        return self.summary()

    def to_dict(self) -> dict:
        """Plain JSON-ready dict: status, message, energy, duration, trajectory, stats."""
        def clean(v):
            if isinstance(v, (float, np.floating)):
                return float(v) if math.isfinite(v) else None
            if isinstance(v, (np.integer,)):
                return int(v)
            if isinstance(v, np.ndarray):
                return [clean(x) for x in v.tolist()]
            if isinstance(v, (list, tuple)):
                return [clean(x) for x in v]
            if isinstance(v, dict):
                return {k: clean(x) for k, x in v.items()}
            return v

        return clean(dict(status=self.status, message=self.message, energy=self.energy,
                          duration=self.duration, worst_margin=self.worst_margin,
                          trajectory=self.trajectory, stats=self.stats))

    def to_json(self, path=None) -> str:
        """JSON text; written to ``path`` when given."""
        text = json.dumps(self.to_dict(), indent=1)
        if path is not None:
            with open(path, "w") as fh:
                fh.write(text + "\n")
        return text

    def to_csv(self, path) -> None:
        """The trajectory as CSV, one column per array, one row per point."""
        names = list(self.trajectory)
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(names)
            for row in zip(*(np.asarray(self.trajectory[n]) for n in names)):
                w.writerow([f"{v:.10g}" for v in row])

    def plot(self, path):
        """Path on the terrain with heading marks, forces against Fmax, speed and power; for a
        transient-model result also side-slip, track slips and sprocket speeds."""
        if "side_slip" in self.trajectory:
            from .plots.transient_result import plot_transient_result

            return plot_transient_result(self, path)
        from .plots.result import plot_result

        return plot_result(self, path)


def _limit_location(traj, idx) -> str:
    return (f"t = {traj['t'][idx]:.3g} s, (x, y) = ({traj['x'][idx]:.4g}, {traj['y'][idx]:.4g}) m, "
            f"heading {math.degrees(traj['heading'][idx]):.1f} deg on a "
            f"{math.degrees(traj['slope'][idx]):.1f}-degree slope")


def evaluate_trajectory(problem, t, x, y, yaw, speed, curvature, accel) -> dict:
    """Every trajectory array (module doc) of the states and controls given, from the model."""
    from .solvers.feasibility import evaluate_states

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


def energy_rate(problem, p_left, p_right):
    """Electrical power drawn (W) of the objective's drive model (DESIGN §7), numpy."""
    obj = problem.objective
    if obj.power_sharing:
        p = p_left + p_right
        return np.maximum(p, 0) / obj.drive_efficiency - obj.regen_efficiency * np.maximum(-p, 0)
    return sum(np.maximum(p, 0) / obj.drive_efficiency - obj.regen_efficiency * np.maximum(-p, 0)
               for p in (p_left, p_right))


def build_result(problem, raw: dict, stats: dict) -> Result:
    """Assemble a Result from the collocation solution ``raw`` (see solvers.collocation)."""
    from .solvers.collocation import (collocation_times, cumulative_energy, lagrange_matrix,
                                      radau_tables)

    N, d, T = raw["N"], raw["degree"], raw["T"]
    tau, _, _, B, A = radau_tables(d)
    h = T / N
    nodes, colloc, U = raw["nodes"], raw["colloc"], raw["controls"]
    # time-ordered points: node 0, then the d collocation points of each interval
    t = collocation_times(N, d, T, tau)
    Z = np.hstack([nodes[:, :1], colloc])
    Uc = np.hstack([U[:, :1], np.repeat(U, d, axis=1)])
    traj = evaluate_trajectory(problem, t, Z[0], Z[1], Z[2], Z[3], Uc[0], Uc[1])
    rate = energy_rate(problem, traj["power_left"], traj["power_right"])
    traj["cumulative_energy"], energy = cumulative_energy(rate, N, d, h, A, B)

    # re-check on a 5x finer grid: the state polynomial of each interval at 5 d + 1 points
    m = 5 * d + 1
    te = np.linspace(0.0, 1.0, m)
    L = lagrange_matrix(tau, te)
    fine_pts = []
    for k in range(N):
        Zk = np.hstack([nodes[:, k:k + 1], colloc[:, k * d:(k + 1) * d]])
        fine_pts.append(((k + te) * h, Zk @ L.T, np.repeat(U[:, k:k + 1], m, axis=1)))
    ft = np.concatenate([f[0] for f in fine_pts])
    fz = np.hstack([f[1] for f in fine_pts])
    fu = np.hstack([f[2] for f in fine_pts])
    ftraj = evaluate_trajectory(problem, ft, fz[0], fz[1], fz[2], np.maximum(fz[3], 0.0), fu[0], fu[1])
    frate = energy_rate(problem, ftraj["power_left"], ftraj["power_right"]).reshape(N, m)
    fine_energy = float(np.sum(np.trapezoid(frate, dx=h / (m - 1), axis=1)))
    fine = dict(t=ft, **{k: v for k, v in ftraj.items() if k.startswith("limit_")}, x=ftraj["x"],
                y=ftraj["y"], heading=ftraj["heading"], slope=ftraj["slope"], energy=fine_energy)
    stats = dict(stats, energy_fine_grid=fine_energy)

    from .solvers.feasibility import LIMIT_TEXT, worst

    fmargins = {k[6:]: v for k, v in ftraj.items() if k.startswith("limit_")}
    fname, fval, fidx = worst(fmargins)
    status_ipopt = stats.get("return_status", "")
    margins = {k[6:]: v for k, v in traj.items() if k.startswith("limit_")}
    name, val, idx = worst(margins)
    stats["fine_grid_worst"] = {"limit": fname, "margin": float(fval)}
    if status_ipopt in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
        if fval < -FINE_TOLERANCE:
            status = "failed"
            stats["fine_grid_failed"] = True
            msg = (f"the solution breaks the limit of {LIMIT_TEXT[fname]} by {-fval:.3g} (per weight) "
                   f"between the collocation points (re-check on a 5x finer grid) at "
                   f"{_limit_location(ftraj, fidx)}; use more intervals or a smaller "
                   "max_heading_step_deg")
        else:
            status = "optimal"
            binding = np.zeros(len(t), bool)
            bound_names = []
            for n, v in margins.items():
                close = v <= 1e-4
                if close.any():
                    bound_names.append((n, float(np.mean(close))))
                binding |= close
            if bound_names:
                bound_names.sort(key=lambda kv: -kv[1])
                n0, frac = bound_names[0]
                first = int(np.argmax(margins[n0] <= 1e-4))
                others = "".join(f"; also {LIMIT_TEXT[n]} ({100 * f:.0f} %)" for n, f in bound_names[1:3])
                msg = (f"binding limit: {LIMIT_TEXT[n0]} on {100 * frac:.0f} % of the points, first at "
                       f"{_limit_location(traj, first)}{others}")
            else:
                msg = (f"no limit binds; the closest is {LIMIT_TEXT[name]} with margin {val:.3g} at "
                       f"{_limit_location(traj, idx)}")
    elif status_ipopt in ("Infeasible_Problem_Detected",):
        status = "infeasible"
        if val < 0:
            msg = (f"no feasible trajectory found; at the last iterate the limit of {LIMIT_TEXT[name]} "
                   f"is broken by {-val:.3g} (per weight) at {_limit_location(traj, idx)}")
        else:
            msg = ("no feasible trajectory found: the start, goal and dynamics cannot be joined "
                   "within the limits (corridor, obstacles, heading step or speed bounds)")
    else:
        status = "failed"
        msg = (f"IPOPT stopped with {status_ipopt} after {stats.get('iterations')} iterations; "
               f"worst limit at the last iterate: {LIMIT_TEXT[name]}, margin {val:.3g} at "
               f"{_limit_location(traj, idx)}")
    return Result(status=status, message=msg, energy=energy, duration=float(T), trajectory=traj,
                  stats=stats, fine=fine, problem=problem)


def hopeless_result(problem, message: str, guess=None) -> Result:
    """Result for a problem refused before solving: trajectory = the initial guess, evaluated."""
    if guess is None:
        from .solvers.guess import hermite_guess

        guess = hermite_guess(problem, n=51)
    traj = evaluate_trajectory(problem, guess.t, guess.x, guess.y, guess.yaw, guess.speed,
                               guess.curvature, guess.accel)
    rate = energy_rate(problem, traj["power_left"], traj["power_right"])
    traj["cumulative_energy"] = np.concatenate(
        [[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(guess.t))])
    stats = dict(return_status="not solved (pre-check)", iterations=0, solve_time=0.0,
                 build_time=0.0, intervals=0, initial_guess=guess.note)
    return Result(status="infeasible", message=message, energy=math.nan, duration=math.nan,
                  trajectory=traj, stats=stats, problem=problem)
