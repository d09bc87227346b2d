"""A route on real terrain: the Jacksboro DEM, the lattice and OMPL seeds, and the
optimal traverse from each start, built in code.

    python examples/dem_route.py --out figs           # benchmark pair 19: three starts (~5 min)
    python examples/dem_route.py --out figs --quick   # a shorter route, lattice seed only (~20 s)

The route is pair 19 of ``benchmarks/bench_planner.py`` (2.5 km across the Jacksboro window,
energy plus time at 2 kW). It prints, per start, the planning cost of the seed and the optimum's
energy, time and objective, and writes dem_route.png: the traversability map (the fraction of
directions holdable straight, over a hillshade) with the seed paths and the optimised paths.
Measured on 2026-12-15 with this script: the lattice-seeded optimum J = 65.6 MJ (south, round the
valley), the RRT*-seeded 84.3 MJ (a detour round the north of a hill), the straight-line start
82.6 MJ (over the middle); the quick route: 63.9 MJ.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import trackopt
from trackopt.planners import plan, seed
from trackopt.plots.terrain import plot_traversability
from trackopt.problem import Goal, Limits, Objective, Pose, Problem, SolverOptions
from trackopt.solvers import default_guess, solve
from trackopt.terrain import ElevationGrid
from trackopt.traversability import traversability_map

TIME_WEIGHT = 2000.0     # W: each second of the traverse is worth 2 kJ


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=".", help="folder for the figure")
    ap.add_argument("--quick", action="store_true", help="a shorter route, lattice seed only (tests)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    dem = ElevationGrid.jacksboro(window=(14500.0, 18500.0, 2500.0, 6500.0))
    print(f"terrain: Jacksboro DEM window, {dem.x.size} x {dem.y.size} cells of "
          f"{dem.dx:.0f} m x {dem.dy:.0f} m, extent {dem.bounds}")
    if args.quick:       # benchmark pair 5: all starts reach the same optimum
        p0, p1, starts = (14616.0, 4716.0), (15884.0, 2867.0), ("lattice",)
    else:
        p0, p1, starts = (14765.0, 3607.0), (17301.0, 3791.0), ("lattice", "rrtstar", "straight")
    problem = Problem(
        vehicle=trackopt.vehicles["tang2017"], soil=trackopt.soils["sandy_loam"], terrain=dem,
        start=Pose(p0[0], p0[1], math.atan2(p1[1] - p0[1], p1[0] - p0[0]), 1.0),
        goal=Goal(p1[0], p1[1]),
        objective=Objective("weighted", time_weight=TIME_WEIGHT),
        limits=Limits(traction_margin=0.9, max_speed=3.0, max_curvature=0.02),
        solver=SolverOptions(intervals=60, max_iter=600))

    paths = []
    print(f"{'start':>9} {'seed cost, MJ':>14} {'status':>8} {'E, MJ':>8} {'T, s':>7} "
          f"{'J = E + wT, MJ':>15}")
    for name in starts:
        if name == "straight":
            guess, cost = default_guess(problem), math.nan
        else:
            path = plan(problem, planner=name, rng_seed=19)
            guess, cost = seed(problem, path), path.cost
            paths.append((path.x, path.y, f"{name} seed"))
        res = solve(problem, guess=guess)
        J = res.energy + TIME_WEIGHT * res.duration
        cost_text = "-" if math.isnan(cost) else f"{cost / 1e6:.2f}"
        print(f"{name:>9} {cost_text:>14} {res.status:>8} {res.energy / 1e6:8.2f} "
              f"{res.duration:7.0f} {J / 1e6:15.2f}")
        paths.append((res.trajectory["x"], res.trajectory["y"], f"optimum from {name}"))

    tmap = traversability_map(dem, problem.vehicle, problem.soil, speed=1.5, min_radius=100.0,
                              traction_margin=0.9)
    fig_path = out / "dem_route.png"
    plot_traversability(tmap, fig_path, title="Jacksboro route: seeds and optima", paths=paths,
                        start=p0, goal=p1)
    print(f"figure written to {fig_path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
