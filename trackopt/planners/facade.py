"""``plan()``: slope-aware geometric planning that seeds the OCP, over the traversability map of the
problem's limits (``trackopt.traversability``, ``trackopt.limits``).

The facade checks the request (start, goal, window, obstacles, the start's and goal's headings),
builds the map, and hands the search to a backend: the deterministic lattice search
(``lattice``, the default) or an OMPL planner (``ompl_planner``), retrying a planner that finds
no path (``FALLBACK_PLANNERS``, ``RETRY_FACTOR``). The backends import only ``base``.
"""

from __future__ import annotations

import dataclasses
import math
import time as _time
from collections.abc import Sequence

import numpy as np

from .._validate import check_number
from ..params import Soil, Vehicle
from ..problem import Problem
from ..terrain import Terrain
from ..traversability import TraversabilityMap, traversability_map
from .base import GeometricPath, PlanningError
from .lattice import lattice_plan
from .ompl_planner import OMPL_PLANNERS, run_ompl

__all__ = ["PLANNERS", "SPACES", "plan"]

#: Planner names: OMPL's (-> class names in ``ompl.geometric``), and "lattice", the
#: deterministic anisotropic lattice search of ``trackopt.planners.lattice``.
PLANNERS = {**OMPL_PLANNERS, "lattice": None}
SPACES = ("auto", "dubins", "reedsshepp", "polyline")
#: Tried, in order, when the requested planner finds no path in the polyline space.
FALLBACK_PLANNERS = ("bitstar",)
#: Planner iterations per second of requested planning time (about real time for RRT* on a
#: DEM window on a 2-core machine; the budget is counted, not timed, for reproducibility).
ITERATIONS_PER_SECOND = 300
#: When no path is found, the planner is run again with this many times the iterations.
RETRY_FACTOR = 4


def _window(terrain, start, goal, turning_radius, bounds):
    if bounds is not None:
        b = tuple(float(v) for v in bounds)
    else:
        tb = getattr(terrain, "bounds", None)
        if tb is not None:
            b = tb
        else:
            d = math.hypot(goal[0] - start[0], goal[1] - start[1])
            m = max(0.5 * d, 6.0 * turning_radius)
            b = (min(start[0], goal[0]) - m, max(start[0], goal[0]) + m,
                 min(start[1], goal[1]) - m, max(start[1], goal[1]) + m)
    tb = getattr(terrain, "bounds", None)
    if tb is not None:
        b = (max(b[0], tb[0]), min(b[1], tb[1]), max(b[2], tb[2]), min(b[3], tb[3]))
    if not (b[0] < b[1] and b[2] < b[3]):
        raise PlanningError(f"the planning window x {b[0]:g}..{b[1]:g} m, y {b[2]:g}..{b[3]:g} m is "
                            "empty (corridor outside the terrain?)")
    return b


def plan(problem: Problem | None = None, *, terrain: Terrain | None = None,
         vehicle: Vehicle | None = None, soil: Soil | None = None,
         start: tuple[float, float, float] | None = None, goal: tuple[float, ...] | None = None,
         bounds: tuple[float, float, float, float] | None = None,
         obstacles: Sequence[tuple[float, float, float]] = (), planner: str | None = None,
         time: float | None = None,
         rng_seed: int | None = None, iterations: int | None = None, space: str = "auto",
         turning_radius: float | None = None, speed: float | None = None,
         traction_margin: float | None = None, objective: str | None = None,
         clearance: float = 0.002, log: bool = False, tmap: TraversabilityMap | None = None,
         fallback: bool = True, simplify: bool = True,
         time_weight: float | None = None) -> GeometricPath:
    """Plan a slope-aware geometric path with OMPL (see the module docstring).

    Either a ``trackopt.Problem`` (its terrain, vehicle, soil, start/goal poses, corridor,
    obstacles, traction margin, curvature and speed limits, objective type and ``[seed]`` options),
    or the plain arguments: ``start`` = (x, y, yaw), ``goal`` = (x, y) or (x, y, yaw) (m, rad),
    ``bounds`` = (x_min, x_max, y_min, y_max) m, ``obstacles`` = [(x, y, radius), ...] m.
    Keyword arguments given explicitly override the problem's. ``planner`` one of ``PLANNERS``
    (default ``"lattice"``: the deterministic lattice search of ``trackopt.planners.lattice``,
    over the same validity and cost; the others are OMPL's);
    ``time`` (s) sets the iteration budget (``ITERATIONS_PER_SECOND`` per second) unless
    ``iterations`` is given; ``speed`` (m/s) the nominal speed of the traversability check;
    ``clearance`` the straight-driving margin (per G) a state must keep. ``space = "auto"`` picks
    ``"polyline"`` (turn-drive-turn, see ``TurnDriveTurn``) where most of the window cannot be
    climbed straight, else ``"dubins"``. A planner that finds no path is retried (``fallback``;
    the path's ``planner`` says so): in the polyline space with BIT*, then with ``RETRY_FACTOR``
    times the iterations. ``simplify`` (default True) post-processes
    the planner's path with OMPL's ``PathSimplifier`` under the same objective and validity checks
    (see ``_simplify``); ``raw_cost`` keeps the planner's own cost. ``time_weight`` (W; from a
    problem's ``"weighted"`` objective) adds time_weight / speed to the energy cost per metre, so
    the seed optimises what the OCP will (on the first Jacksboro benchmark pair the energy-only
    seed led to an optimum 7 % dearer in E + wT than the straight-line start).
    Raises ``PlanningError`` (a ``ValueError``) naming the cause for a start or goal that is outside
    the window, inside an obstacle or on ground whose heading cannot be held, or when no path is
    found.
    """
    limits = drive = None
    if problem is not None:
        limits, drive = problem.limits, problem.objective
        terrain = terrain if terrain is not None else problem.terrain
        vehicle = vehicle if vehicle is not None else problem.vehicle
        soil = soil if soil is not None else problem.soil
        st, gl = problem.start, problem.goal
        start = start if start is not None else (st.x, st.y, st.yaw)
        if goal is None:
            goal = (gl.x, gl.y) if gl.yaw is None else (gl.x, gl.y, gl.yaw)
        lim = problem.limits
        if bounds is None and lim.corridor is not None:
            c = lim.corridor
            bounds = (c.x_min, c.x_max, c.y_min, c.y_max)
            if not all(math.isfinite(v) for v in bounds):
                tb = getattr(terrain, "bounds", None)
                bounds = None if tb is None else tuple(
                    v if math.isfinite(v) else tb[k] for k, v in enumerate(bounds))
        if not obstacles:
            obstacles = [(o.x, o.y, o.radius) for o in lim.obstacles]
        traction_margin = lim.traction_margin if traction_margin is None else traction_margin
        if turning_radius is None:
            turning_radius = 2.0 / lim.curvature_cap(vehicle)
        if speed is None:
            speed = min(max(st.speed, 0.5 * lim.speed_cap(vehicle)), lim.speed_cap(vehicle), 3.0)
        if objective is None:
            objective = "time" if problem.objective.type == "time" else "energy"
        if time_weight is None and problem.objective.type == "weighted":
            time_weight = problem.objective.time_weight
        if problem.seed is not None:
            planner = planner or problem.seed.planner
            time = time if time is not None else problem.seed.time
            rng_seed = rng_seed if rng_seed is not None else problem.seed.rng_seed
    for name, val in (("terrain", terrain), ("vehicle", vehicle), ("soil", soil), ("start", start),
                      ("goal", goal)):
        if val is None:
            raise ValueError(f"plan: {name} is required (or give a Problem)")
    planner = (planner or "lattice").lower()
    if planner not in PLANNERS:
        raise ValueError(f"planner = {planner!r} is not known (accepted: {', '.join(PLANNERS)})")
    space = space.lower()
    if space not in SPACES:
        raise ValueError(f"space = {space!r} is not known (accepted: {', '.join(SPACES)})")
    time = 1.0 if time is None else float(time)
    rng_seed = 0 if rng_seed is None else int(rng_seed)
    objective = objective or "energy"
    if objective not in ("energy", "time"):
        raise ValueError(f"objective = {objective!r} is not known (accepted: energy, time)")
    time_weight = check_number("time_weight", 0.0 if time_weight is None else float(time_weight), 0.0,
                               unit="W")
    speed = 1.0 if speed is None else float(speed)
    traction_margin = None if traction_margin is None else float(traction_margin)
    turning_radius = check_number("turning_radius", 2.0 * vehicle.tread if turning_radius is None
                                  else float(turning_radius), 0.0, lo_open=True, unit="m")
    if iterations is None:
        iterations = max(200, int(round(time * ITERATIONS_PER_SECOND)))
    start = tuple(float(v) for v in start)
    goal = tuple(float(v) for v in goal)
    win = _window(terrain, start, goal, turning_radius, bounds)
    obstacles = [tuple(float(v) for v in o) for o in obstacles]

    def where(p):
        return f"({p[0]:g}, {p[1]:g}) m"

    for label, p in (("start", start), ("goal", goal)):
        if not terrain.contains(p[0], p[1]):
            raise PlanningError(f"{label} {where(p)} lies outside the terrain (extent x "
                                f"{terrain.bounds[0]:g}..{terrain.bounds[1]:g} m, y "
                                f"{terrain.bounds[2]:g}..{terrain.bounds[3]:g} m)")
        if not (win[0] <= p[0] <= win[1] and win[2] <= p[1] <= win[3]):
            raise PlanningError(f"{label} {where(p)} lies outside the planning window x "
                                f"{win[0]:g}..{win[1]:g} m, y {win[2]:g}..{win[3]:g} m")
        for o in obstacles:
            if (p[0] - o[0]) ** 2 + (p[1] - o[1]) ** 2 < o[2] ** 2:
                raise PlanningError(f"{label} {where(p)} lies inside the obstacle at "
                                    f"({o[0]:g}, {o[1]:g}) m of radius {o[2]:g} m")
    if tmap is None:
        # every limit the OCP enforces (power cap, side-slide and roll-over margins) and the
        # objective's drive efficiencies, not only the traction margin
        tmap = traversability_map(terrain, vehicle, soil, speed=speed,
                                  min_radius=max(turning_radius, 1e-3), traction_margin=traction_margin,
                                  bounds=win, limits=limits, objective=drive)
    m0 = tmap.margin_at(*start)
    if m0 < 0.0:
        raise PlanningError(f"start {where(start)}: its yaw {math.degrees(start[2]):.1f} deg cannot "
                            f"be held on the local slope "
                            f"({math.degrees(float(terrain.slope(start[0], start[1]))):.1f} deg) at "
                            f"{speed:g} m/s (traversability margin {m0:.3f})")
    # a start the problem accepts may sit closer to a limit than the clearance: relax it to half
    # the start's own margin rather than rejecting the start
    clearance = min(clearance, 0.5 * m0)
    goal_yaws = None
    if len(goal) == 2:
        goal_yaws = _goal_yaws(tmap, start, goal, clearance)
        goal = goal + (goal_yaws[0],)
    elif tmap.margin_at(*goal) < 0.0:
        raise PlanningError(f"goal {where(goal)}: its yaw {math.degrees(goal[2]):.1f} deg cannot be "
                            "held on the local slope at the nominal speed")
    if planner == "lattice":
        t0 = _time.perf_counter()
        x, y, yaw, cost, lattice_cost = lattice_plan(
            tmap, win, obstacles, start, goal, objective=objective, speed=speed,
            clearance=clearance, time_weight=time_weight, turning_radius=turning_radius)
        return GeometricPath(x=x, y=y, yaw=yaw, cost=cost, exact=True, planner="lattice",
                             space="lattice", rng_seed=rng_seed, turning_radius=turning_radius,
                             plan_time=_time.perf_counter() - t0, iterations=0,
                             objective=objective, raw_cost=lattice_cost)
    if space == "auto":
        # Dubins connections always turn the short way: where the ground cannot be climbed straight
        # (psi_c > 0) a switchback may be needed, and only the turn-drive-turn model links its legs
        # (most cells; a DEM with a few steep faces is better served by Dubins curves around them)
        steep = np.mean(~np.isfinite(tmap.critical_heading) | (tmap.critical_heading > 0.0))
        space = "polyline" if steep > 0.5 else "dubins"
    # attempts, in order: the request; in the polyline space the informed batch planner (single
    # -tree planners extend towards the goal from its nearest node, which on a steep slope sits
    # below the goal on a bearing that cannot be held; measured: RRT* 0/3, BIT* 3/3 on a 25-deg
    # plane); then the requested planner with RETRY_FACTOR times the iterations (on the Jacksboro
    # benchmark pair 1 RRT* needed 1200 iterations; 600 found nothing, nor BIT* with 600)
    attempts = [(planner, iterations, time)]
    if fallback:
        if space == "polyline" and planner not in FALLBACK_PLANNERS:
            attempts.append((FALLBACK_PLANNERS[0], iterations, time))
        attempts.append((planner, RETRY_FACTOR * iterations, RETRY_FACTOR * time))
    first_error = None
    for k, (pl_name, its, t_s) in enumerate(attempts):
        try:
            path = run_ompl(tmap, win, obstacles, start, goal, pl_name, space, turning_radius,
                             rng_seed, its, t_s, objective, speed, clearance, log, simplify,
                             time_weight)
        except PlanningError as exc:
            first_error = first_error or exc
            continue
        if k == 0:
            return path
        label = pl_name if pl_name != planner else f"{pl_name} x{RETRY_FACTOR} iterations"
        return dataclasses.replace(path, planner=f"{label} (after {planner} failed)")
    raise first_error


def _goal_yaws(tmap, start, goal, clearance):
    """Free goal yaw: the directions that can be held at the goal with 10 degrees to spare on
    either side, closest to the bearing from the start first."""
    bearing = math.atan2(goal[1] - start[1], goal[0] - start[0])
    spare = math.radians(10.0)
    found = []
    for yaw in tmap.yaws:
        if all(tmap.margin_at(goal[0], goal[1], yaw + d) >= clearance for d in (-spare, 0.0, spare)):
            found.append((abs(math.remainder(yaw - bearing, 2 * math.pi)), float(yaw)))
    if not found:
        slope = math.degrees(float(tmap.terrain.slope(goal[0], goal[1])))
        raise PlanningError(f"goal ({goal[0]:g}, {goal[1]:g}) m: no heading can be held on its slope "
                            f"({slope:.1f} deg) for this vehicle and soil")
    return [y for _, y in sorted(found)]
