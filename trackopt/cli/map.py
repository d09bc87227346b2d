"""``trackopt map PROBLEM.toml [--plot OUT.png]``: the terrain's extent and its traversability for
the problem's vehicle and soil (docs/physics.md)."""

from __future__ import annotations

import math

import numpy as np

from . import _bounds


def register(sub):
    p = sub.add_parser(
        "map", help="terrain extent and traversability map of a problem",
        description="Print the terrain's extent (DEM coordinates: metres east/north of the grid's "
                    "south-west sample) and the traversability of the problem's vehicle on its soil "
                    "(which headings can be held at the nominal speed and at the minimum turning "
                    "radius, critical climbing heading, cheapest energy per metre); optionally draw "
                    "it over a hillshade.")
    p.add_argument("problem", help="problem file (TOML)")
    p.add_argument("--plot", metavar="OUT.png", help="draw the map over a hillshade")
    p.add_argument("--speed", type=float, default=None, help="nominal speed, m/s (0, 100] (default: the "
                   "planner's, half the speed cap up to 3 m/s)")
    p.add_argument("--path", action="store_true", help="also plan the seed path (the problem's [seed] planner, default "
                   "the lattice search) and draw it")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(run=run)


def run(args) -> int:
    from ._problem import load_problem_file
    from ..traversability import traversability_map

    problem = load_problem_file(args.problem)
    ter, veh, lim = problem.terrain, problem.vehicle, problem.limits
    speed = args.speed
    if speed is None:
        speed = min(max(problem.start.speed, 0.5 * lim.speed_cap(veh)), lim.speed_cap(veh), 3.0)
    _bounds.speed("--speed", speed, positive=True)
    describe = getattr(ter, "describe", None)
    print(f"trackopt map: {problem.name}")
    print(describe() if describe else f"terrain: {ter!r} (unbounded)")
    bounds = ter.bounds
    c = lim.corridor
    if c is not None:
        cb = (c.x_min, c.x_max, c.y_min, c.y_max)
        bounds = cb if bounds is None else tuple(
            max(a, b) if k % 2 == 0 else min(a, b) for k, (a, b) in enumerate(zip(bounds, cb)))
    if bounds is None or not all(math.isfinite(v) for v in bounds):
        d = math.hypot(problem.goal.x - problem.start.x, problem.goal.y - problem.start.y)
        m = 0.5 * d
        bounds = (min(problem.start.x, problem.goal.x) - m, max(problem.start.x, problem.goal.x) + m,
                  min(problem.start.y, problem.goal.y) - m, max(problem.start.y, problem.goal.y) + m)
    radius = 1.0 / lim.curvature_cap(veh)
    from ..progress import current

    current().stage("traversability map", f"{problem.name} at {speed:g} m/s")
    tmap = traversability_map(ter, veh, problem.soil, speed=speed, min_radius=radius, bounds=bounds,
                              limits=lim, objective=problem.objective)
    fs, ft = tmap.fraction_straight, tmap.fraction_turn
    psi = np.degrees(tmap.critical_heading)
    print(f"map window x {tmap.x[0]:.0f}..{tmap.x[-1]:.0f} m, y {tmap.y[0]:.0f}..{tmap.y[-1]:.0f} m, "
          f"{tmap.x.size} x {tmap.y.size} cells x {tmap.yaws.size} directions; vehicle "
          f"{veh.name} on {problem.soil.name} at {speed:g} m/s, turns at R = {radius:g} m")
    print(f"slope: median {np.degrees(np.median(tmap.slope)):.1f} deg, max "
          f"{np.degrees(tmap.slope.max()):.1f} deg")
    print(f"cells where every direction can be held straight: {100 * np.mean(fs >= 1):.1f} %; "
          f"where none can: {100 * np.mean(fs <= 0):.1f} %; mean fraction of directions with both "
          f"min-radius turns: {100 * ft.mean():.1f} %")
    climb = psi[np.isfinite(psi) & (psi > 0)]
    if climb.size:
        print(f"cells too steep to climb straight up: {100 * climb.size / psi.size:.1f} % (critical "
              f"climbing heading median {np.median(climb):.1f} deg from the fall line)")
    be = tmap.best_energy[np.isfinite(tmap.best_energy)]
    if be.size:
        print(f"cheapest energy per metre: median {np.median(be) / 1e3:.2f} kJ/m (best direction per "
              "cell)")
    if args.plot:
        from ..plots.terrain import plot_traversability

        paths = []
        if args.path:
            from ..planners import plan
            from ..problem import seed_label

            current().stage("seed planning", "the path to draw")
            gp = plan(problem, tmap=None)
            paths.append((gp.x, gp.y, seed_label(gp.planner)))
        plot_traversability(tmap, args.plot, title=f"{problem.name}: traversability",
                            paths=paths, start=(problem.start.x, problem.start.y),
                            goal=(problem.goal.x, problem.goal.y),
                            obstacles=[(o.x, o.y, o.radius) for o in lim.obstacles])
        print(f"plot written to {args.plot}")
    return 0
