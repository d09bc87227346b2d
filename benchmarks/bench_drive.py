"""Fixed-path speed profiles: trackopt's ``drive_path`` against TOPP-RA on the same paths.

    python benchmarks/bench_drive.py [--points 100,1000,10000] [--repeat 3] [--out table.md]

Paths: a switchback on a 10-degree dry-sand plane (four 60 m legs joined by 20 m half-circles,
tang2017, 2 m/s cap, from rest), the same with a 60 kW drive-power cap (the one limit that is
not affine in the acceleration), and a Jacksboro route (the spline through problems/
jacksboro_route.gpx smoothed by 5 cm, sandy loam, 4 m/s, 200 kW, from 1 m/s), each resampled at 100, 1,000 and
10,000 points; minimum time, to a stop at the end.

TOPP-RA (Pham & Pham 2018; the ``toppra`` package, a benchmark-only dependency: the ``bench``
extra) gets the same grid, the same speed and acceleration boxes and trackopt's limit terms
linearised the way its canonical form needs them (a_i u + b_i x + c_i <= 0 in u = s'', x = s'^2):
the tangent plane of every term in (a, b) at the grid point, taken at trackopt's own
time-optimal profile (the linearisation that should reproduce it, if both solvers are right),
and, second, the chord of every term between standstill and the speed cap at a = 0 (what one
would give TOPP-RA without knowing the answer). Solve times are medians of ``--repeat`` runs
after a warm-up (trackopt: geometry, tables, passes and the result's evaluation; TOPP-RA: its
two passes only, the constraint coefficients precomputed). "fails" counts the runs where
TOPP-RA returned no profile or NaN; a fourth path, straight up a 25-degree slope that the tracks
cannot climb, is answered by trackopt as infeasible with the place and the limit, and TOPP-RA
(chords; there is no profile to linearise at) returns nothing.
"""

from __future__ import annotations

import argparse
import math
import pathlib
import statistics
import sys
import time

import casadi as ca
import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import trackopt  # noqa: E402
from trackopt.paths import Path  # noqa: E402
from trackopt.problem import Goal, Limits, Objective, Pose, Problem  # noqa: E402
from trackopt.solvers.drive import drive_path, limit_function  # noqa: E402
from trackopt.terrain import Plane  # noqa: E402


def switchback_points(legs=4, w=60.0, r=20.0):
    out = []
    for k in range(legs):
        y = 2 * r * k
        x0, x1 = (0.0, w) if k % 2 == 0 else (w, 0.0)
        t = np.linspace(0, 1, 40, endpoint=False)
        out.append(np.c_[x0 + t * (x1 - x0), np.full_like(t, y)])
        if k < legs - 1:
            th = np.linspace(-math.pi / 2, math.pi / 2, 30, endpoint=False)
            sgn = 1.0 if k % 2 == 0 else -1.0
            cx = w if k % 2 == 0 else 0.0
            out.append(np.c_[cx + sgn * r * np.cos(th), y + r + r * np.sin(th)])
    out.append(np.array([[w if (legs - 1) % 2 == 0 else 0.0, 2 * r * (legs - 1)]]))
    return np.vstack(out)


def cases():
    veh, sand = trackopt.vehicles["tang2017"], trackopt.soils["dry_sand"]
    plane = Plane(math.radians(10.0), math.pi / 2)
    pts = switchback_points()

    def plane_problem(power):
        return Problem(veh, sand, plane, Pose(0, 0, 0, 0.0), Goal(1, 0, None, 0.0),
                       objective=Objective("time"),
                       limits=Limits(traction_margin=0.9, max_speed=2.0, max_power=power))

    from trackopt.io.drive_file import load_drive_problem

    jp, jpath = load_drive_problem(ROOT / "problems" / "jacksboro_route_drive.toml")
    jp = jp.replace(goal=Goal(jp.goal.x, jp.goal.y, None, 0.0))
    from trackopt.io.routes import read_route

    jpts, _ = read_route(ROOT / "problems" / "jacksboro_route.gpx", terrain=jp.terrain)
    steep = Problem(veh, sand, Plane(math.radians(25.0), math.pi / 2), Pose(0, 0, 0, 1.0),
                    Goal(1, 0, None, 0.0), objective=Objective("time"),
                    limits=Limits(traction_margin=0.8, max_speed=1.0))
    climb = np.c_[np.zeros(20), np.linspace(0.0, 60.0, 20)]
    return [("plane switchback", plane_problem(None), pts, 0.0),
            ("25-degree fall line (cannot be climbed)", steep, climb, 1.0),
            ("plane switchback, 60 kW", plane_problem(60e3), pts, 0.0),
            ("Jacksboro route", jp, jpts, 1.0)]


def _median_time(fn, repeat):
    ts = []
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), out


def _linearised(problem, geom, b_ref, a_ref):
    """Per grid point: (g, dg/da, dg/db) of every limit term at (b_ref, a_ref)."""
    f, _ = limit_function(problem)
    syms = [ca.SX.sym(n) for n in ("slope", "heading", "curvature", "b", "a")]
    g, _ = f(*syms)
    jac = ca.Function("lin", syms, [g, ca.jacobian(g, syms[4]), ca.jacobian(g, syms[3])])
    n = len(b_ref)
    out = jac.map(n)(geom.slope[None, :n], geom.heading[None, :n], geom.curvature[None, :n],
                     np.maximum(b_ref, 1e-10)[None, :], a_ref[None, :])
    return [np.asarray(v) for v in out]


def toppra_profile(problem, geom, b_ref, a_ref, v0, chord=False):
    """(duration or nan, status text, solve time) of TOPP-RA on the linearised limits."""
    import toppra
    from toppra.constraint import DiscretizationType, LinearConstraint

    lim, veh = problem.limits, problem.vehicle
    n = len(geom.s)
    bcap = lim.speed_cap(veh) ** 2
    if chord:
        g0, da, _ = _linearised(problem, geom, np.zeros(n), np.zeros(n))
        g1, _, _ = _linearised(problem, geom, np.full(n, bcap), np.zeros(n))
        db = (g1 - g0) / bcap
        c = g0
    else:
        g, da, db = _linearised(problem, geom, b_ref, a_ref)
        c = g - da * a_ref[None, :] - db * b_ref[None, :]
    m = g0.shape[0] if chord else g.shape[0]

    class Linearised(LinearConstraint):
        def __init__(self):
            super().__init__()
            self.discretization_type = DiscretizationType.Collocation

        def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
            F = np.eye(m)[None, :, :].repeat(n, 0)
            return (-da.T, -db.T, -c.T, F, np.zeros((n, m)),
                    np.tile([-lim.max_accel, lim.max_accel], (n, 1)), np.tile([0.0, bcap], (n, 1)))

    path = toppra.SplineInterpolator(geom.s, np.c_[geom.x, geom.y])
    algo = toppra.algorithm.TOPPRA([Linearised()], path, gridpoints=geom.s,
                                   solver_wrapper="seidel")
    t0 = time.perf_counter()
    try:
        sdd, sd, _ = algo.compute_parameterization(v0, 0.0)       # to a stop, as trackopt
    except Exception as exc:  # noqa: BLE001 - a failure is a result here
        return math.nan, f"error: {type(exc).__name__}", time.perf_counter() - t0
    el = time.perf_counter() - t0
    if sd is None or not np.all(np.isfinite(sd)):
        return math.nan, "no profile", el
    ds = np.diff(geom.s)
    denom = sd[1:] + sd[:-1]
    if np.any(denom <= 0):
        return math.nan, "stops", el
    return float(np.sum(2 * ds / denom)), "ok", el


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", default="100,1000,10000")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", help="also write the table (markdown) here")
    args = ap.parse_args(argv)
    counts = [int(v) for v in args.points.split(",")]
    rows = []
    fails = answered_where_failed = 0
    head = ("| path | points | trackopt ms | TOPP-RA ms | trackopt T (s) | TOPP-RA T, tangent (s) "
            "| diff | TOPP-RA T, chord (s) | diff | worst margin |")
    print(head)
    print("|" + "---|" * 10)
    for name, problem, pts, v0 in cases():
        for n in counts:
            path = Path.from_points(pts, smoothing=0.05 if "Jacksboro" in name else 0.0, n=n)
            drive_path(problem, path)                       # warm-up (compiles the functions)
            el, r = _median_time(lambda: drive_path(problem, path), args.repeat)
            geom = r.geometry
            b_ref = np.asarray(r.trajectory["speed"], float) ** 2
            a_ref = np.asarray(r.trajectory["accel"], float)
            ok = r.status == "optimal"
            if ok:
                Ts = []
                for chord in (False, True):
                    T_tp, st, _ = toppra_profile(problem, geom, b_ref, a_ref, v0, chord=chord)
                    el_tp = statistics.median(
                        [toppra_profile(problem, geom, b_ref, a_ref, v0, chord=chord)[2]
                         for _ in range(args.repeat)]) if not chord else None
                    Ts.append((T_tp, st, el_tp))
                for T_tp, st, _ in Ts:
                    if not math.isfinite(T_tp):
                        fails += 1
                        answered_where_failed += 1
            else:
                # no trackopt profile to linearise at: TOPP-RA gets the chords only
                T_tp, st, el_tp = toppra_profile(problem, geom, b_ref, a_ref, v0, chord=True)
                Ts = [(math.nan, "-", None), (T_tp, st, None)]
                if not math.isfinite(T_tp):
                    fails += 1
                    answered_where_failed += 1      # trackopt: infeasible, with where and why
                    print(f"  trackopt: {r.message[:160]}...", flush=True)

            def fmt(T, st):
                return f"{T:.5g}" if math.isfinite(T) else f"fails ({st})"

            def diff(T):
                return f"{100 * (r.duration / T - 1):+.3f} %" if math.isfinite(T) and ok else "-"

            tp_ms = f"{1e3 * Ts[0][2]:.1f}" if Ts[0][2] is not None else "-"
            row = (f"| {name} | {n} | {1e3 * el:.1f} | {tp_ms} | "
                   f"{r.duration:.5g} ({r.status}) | {fmt(*Ts[0][:2])} | {diff(Ts[0][0])} | "
                   f"{fmt(*Ts[1][:2])} | {diff(Ts[1][0])} | {r.worst_margin:.2g} |")
            print(row, flush=True)
            rows.append(row)
    print(f"\nTOPP-RA failed or returned NaN on {fails} run(s); trackopt answered on "
          f"{answered_where_failed} of them (an optimal profile, or infeasible with where and why).")
    if args.out:
        pathlib.Path(args.out).write_text("\n".join([head, "|" + "---|" * 10] + rows) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
