"""Cross-check of the two engines: the minimum-time free path of a shipped plane problem, driven
back along the same path with ``trackopt.drive_path`` at the same limits.

    python examples/drive_free_path.py [--out figs]

The free-path OCP (``trackopt.solve``: the path and its speed optimised together, direct
collocation) and the fixed-path profile (reachability passes on the path's grid) share the
model and the limits (``trackopt.limits``), so along the OCP's optimal path the fastest
profile must take the OCP's time: the two durations must agree within 1 % (the
collocation's and the path grid's discretisations differ). Problem: ``problems/plane_obstacles.toml``
(a 12-degree plane with three obstacles) at minimum time. Measured on 2026-12-15: OCP 63.59 s,
drive_path 63.51 s on 2,000 points (-0.12 %).
"""

from __future__ import annotations

import argparse
import pathlib

import numpy as np

import trackopt
from trackopt.problem import Objective

PROBLEM = pathlib.Path(__file__).resolve().parent.parent / "problems" / "plane_obstacles.toml"


def cross_check(n: int = 2000):
    """(OCP result, drive_path result) of the minimum-time plane_obstacles problem."""
    problem = trackopt.load_problem(PROBLEM).replace(objective=Objective("time"))
    ocp = trackopt.solve(problem)
    tr = ocp.trajectory
    # the OCP's points (node and collocation points), through an interpolating spline
    drive = trackopt.drive_path(problem, np.c_[tr["x"], tr["y"]], objective="time", n=n)
    return ocp, drive


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="folder for drive_free_path.png")
    ap.add_argument("--quick", action="store_true", help="(same run; for the example tests)")
    args = ap.parse_args(argv)
    ocp, drive = cross_check()
    print(f"free path (OCP):     {ocp.status}, {ocp.duration:.4g} s, {ocp.energy / 1e6:.4g} MJ")
    print(f"fixed path (drive):  {drive.status}, {drive.duration:.4g} s, {drive.energy / 1e6:.4g} MJ"
          f" ({drive.stats['points']} points, {drive.stats['solve_time'] * 1e3:.0f} ms)")
    rel = drive.duration / ocp.duration - 1.0
    ok = abs(rel) <= 0.01
    print(f"durations agree within 1 %: {'yes' if ok else 'NO'} ({100 * rel:+.2f} %) holds" if ok
          else f"durations agree within 1 %: NO ({100 * rel:+.2f} %)")
    if args.out:
        out = pathlib.Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        drive.plot(out / "drive_free_path.png")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
