"""The Python API end to end, without a problem file: presets, the quasi-steady model over a turn,
an optimal traverse built in code, its result, and a small study.

    python examples/api_tour.py --out figs [--quick]

Writes api_tour_forces.png (track forces over a full turn on a 15-degree slope with the Fmax band)
and api_tour_traverse.png (the minimum-energy side-slope traverse), and prints what it computed.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import tempfile
from pathlib import Path

import numpy as np

import trackopt
from trackopt.plots.forces import plot_forces
from trackopt.problem import Goal, Limits, Objective, Pose, Problem, SolverOptions


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=".", help="folder for the figures")
    ap.add_argument("--quick", action="store_true", help="fewer intervals (for tests)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    vehicle, soil = trackopt.vehicles["tang2017"], trackopt.soils["dry_sand"]
    print(f"vehicle: {vehicle.name}, {vehicle.mass:.0f} kg ({vehicle.source.split(':')[0]})")
    print(f"soil: {soil.name}, c = {soil.cohesion:.0f} Pa, phi = {math.degrees(soil.friction_angle):.0f} deg")

    # 1. the quasi-steady model, vectorised over heading: a left turn of R = 15 m at 3 m/s
    psi = np.radians(np.arange(0, 361, 5.0))
    r = trackopt.steady_state(vehicle, soil, slope=math.radians(15), heading=psi, speed=3.0,
                              curvature=1 / 15.0)
    ok = r.feasible
    print(f"turn on 15 deg: feasible at {ok.sum()}/{ok.size} headings; worst margin "
          f"{r.worst_margin.min():.3f} ({r.binding_limit[np.argmin(r.worst_margin)]}) at psi = "
          f"{np.degrees(psi[np.argmin(r.worst_margin)]):.0f} deg")
    plot_forces(np.degrees(psi), r, path=out / "api_tour_forces.png",
                title="tang2017 on dry_sand, 15 deg slope, R = 15 m, 3 m/s")

    # 2. an optimal traverse stated in code: 120 m along the contour of a 15-degree slope
    problem = Problem(
        vehicle=vehicle, soil=soil, terrain=trackopt.Plane(math.radians(15.0), math.pi / 2),
        start=Pose(x=0.0, y=0.0, yaw=0.0, speed=1.0), goal=Goal(x=120.0, y=0.0),
        objective=Objective(type="energy"), limits=Limits(traction_margin=0.9, max_speed=3.0),
        solver=SolverOptions(intervals=30 if args.quick else 80), name="api_tour_traverse")
    result = trackopt.solve(problem)
    print(result.summary())
    result.plot(out / "api_tour_traverse.png")
    with tempfile.TemporaryDirectory() as d:
        result.to_json(Path(d) / "r.json")
        result.to_csv(Path(d) / "r.csv")

    # 3. minimum time on the same problem is never slower, and costs at least as much energy
    fast = trackopt.solve(dataclasses.replace(problem, objective=Objective(type="time")))
    print(f"min time: {fast.duration:.1f} s and {fast.energy / 1e6:.3f} MJ vs min energy: "
          f"{result.duration:.1f} s and {result.energy / 1e6:.3f} MJ")
    print(f"wrote {out / 'api_tour_forces.png'} and {out / 'api_tour_traverse.png'}")
    return 0 if result.status == "optimal" and fast.status == "optimal" else 1


if __name__ == "__main__":
    raise SystemExit(main())
