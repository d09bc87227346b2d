"""Slope-aware sampling-based planning with OMPL (DESIGN §8).

``plan`` builds an OMPL 2.x (nanobind) problem over the terrain window:

* state space SE2, Dubins or Reeds-Shepp (turning radius: the planning radius, default twice the
  minimum radius of the curvature limit), bounded by the corridor / the terrain's extent;
* validity: inside the window, outside every obstacle, and the heading the state implies on the
  local slope can be held straight at the nominal speed (the straight margin of the
  ``TraversabilityMap`` >= ``clearance``; DESIGN §4 limits via ``trackopt.steady_state``);
* objective: energy per metre of the quasi-steady model as a function of local slope and heading
  (anisotropic: climbing, descending and traversing cost differently), integrated along each
  motion with the trapezoid rule on sub-steps of about one map cell; or, for minimum time, the
  path length over the nominal speed;
* the RNG is seeded (``ompl.util.RNG.setSeed``) and the planner stops after a fixed number of
  iterations (``iterations``, default from ``time``), so the same seed gives the same path on any
  machine; a wall-clock cap of 10 x ``time`` guards against pathological cases;
* OMPL's log is silenced unless ``log=True``; every OMPL object is released before returning (no
  nanobind leak warnings at exit).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass

import numpy as np

#: Planner names -> OMPL class names in ``ompl.geometric``.
PLANNERS = {"rrtstar": "RRTstar", "informedrrtstar": "InformedRRTstar", "bitstar": "BITstar",
            "prmstar": "PRMstar", "rrtconnect": "RRTConnect", "sorrtstar": "SORRTstar",
            "fmt": "FMT", "bfmt": "BFMT", "aorrtc": "AORRTC", "prm": "PRM", "rrt": "RRT"}
SPACES = ("dubins", "reedsshepp", "se2")
#: Planner iterations per second of requested planning time (about real time for RRT* on a
#: DEM window on a 2-core machine; the budget is counted, not timed, for reproducibility).
ITERATIONS_PER_SECOND = 300


@dataclass(frozen=True, eq=False)
class GeometricPath:
    """A planned path, densely interpolated: planar x, y (m), yaw (rad from +x), arc length s
    along the plane (m); ``cost`` in the objective's units (J for energy, s for time);
    ``exact`` False when the planner only got near the goal."""

    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    cost: float
    exact: bool
    planner: str
    space: str
    rng_seed: int
    turning_radius: float
    plan_time: float
    iterations: int
    objective: str = "energy"

    @property
    def s(self) -> np.ndarray:
        return np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(self.x), np.diff(self.y)))])

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def to_dict(self) -> dict:
        return dict(x=self.x.tolist(), y=self.y.tolist(), yaw=self.yaw.tolist(), cost=self.cost,
                    exact=self.exact, planner=self.planner, space=self.space,
                    rng_seed=self.rng_seed, turning_radius=self.turning_radius,
                    plan_time=self.plan_time, iterations=self.iterations, objective=self.objective)


class PlanningError(ValueError):
    """The planning request is impossible as stated (bad start/goal, no path found)."""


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


def plan(problem=None, *, terrain=None, vehicle=None, soil=None, start=None, goal=None,
         bounds=None, obstacles=(), planner: str | None = None, time: float | None = None,
         rng_seed: int | None = None, iterations: int | None = None, space: str = "dubins",
         turning_radius: float | None = None, speed: float | None = None,
         traction_margin: float | None = None, objective: str | None = None,
         clearance: float = 0.005, log: bool = False, tmap=None) -> GeometricPath:
    """Plan a slope-aware geometric path with OMPL (see the module docstring).

    Either a ``trackopt.Problem`` (its terrain, vehicle, soil, start/goal poses, corridor,
    obstacles, traction margin, curvature and speed limits, objective type and ``[seed]`` options),
    or the plain arguments: ``start`` = (x, y, yaw), ``goal`` = (x, y) or (x, y, yaw) (m, rad),
    ``bounds`` = (x_min, x_max, y_min, y_max) m, ``obstacles`` = [(x, y, radius), ...] m.
    Keyword arguments given explicitly override the problem's. ``planner`` one of ``PLANNERS``;
    ``time`` (s) sets the iteration budget (``ITERATIONS_PER_SECOND`` per second) unless
    ``iterations`` is given; ``speed`` (m/s) the nominal speed of the traversability check;
    ``clearance`` the straight-driving margin (per G) a state must keep.
    Raises ``PlanningError`` (a ``ValueError``) naming the cause for a start or goal that is outside
    the window, inside an obstacle or on ground whose heading cannot be held, or when no path is
    found.
    """
    from ..traversability import traversability_map

    if problem is not None:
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
        if problem.seed is not None:
            planner = planner or problem.seed.planner
            time = time if time is not None else problem.seed.time
            rng_seed = rng_seed if rng_seed is not None else problem.seed.rng_seed
    for name, val in (("terrain", terrain), ("vehicle", vehicle), ("soil", soil), ("start", start),
                      ("goal", goal)):
        if val is None:
            raise ValueError(f"plan: {name} is required (or give a Problem)")
    planner = (planner or "rrtstar").lower()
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
    speed = 1.0 if speed is None else float(speed)
    traction_margin = 1.0 if traction_margin is None else float(traction_margin)
    turning_radius = 2.0 * vehicle.tread if turning_radius is None else float(turning_radius)
    if not turning_radius > 0:
        raise ValueError(f"turning_radius = {turning_radius!r} m is out of range; accepted (0, inf)")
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
        tmap = traversability_map(terrain, vehicle, soil, speed=speed,
                                  min_radius=max(turning_radius, 1e-3), traction_margin=traction_margin,
                                  bounds=win)
    if start and tmap.margin_at(*start) < clearance:
        raise PlanningError(f"start {where(start)}: its yaw {math.degrees(start[2]):.1f} deg cannot "
                            f"be held on the local slope "
                            f"({math.degrees(float(terrain.slope(start[0], start[1]))):.1f} deg) at "
                            f"{speed:g} m/s (traversability margin {tmap.margin_at(*start):.3f})")
    if len(goal) == 2:
        goal = goal + (_goal_yaw(tmap, start, goal, clearance),)
    elif tmap.margin_at(*goal) < clearance:
        raise PlanningError(f"goal {where(goal)}: its yaw {math.degrees(goal[2]):.1f} deg cannot be "
                            "held on the local slope at the nominal speed")
    return _run_ompl(tmap, win, obstacles, start, goal, planner, space, turning_radius, rng_seed,
                     iterations, time, objective, speed, clearance, log)


def _goal_yaw(tmap, start, goal, clearance):
    """A free goal yaw: the direction closest to the bearing from the start that can be held with
    10 degrees to spare on either side (so the planner can reach it)."""
    bearing = math.atan2(goal[1] - start[1], goal[0] - start[0])
    spare = math.radians(10.0)
    best = None
    for yaw in tmap.yaws:
        if all(tmap.margin_at(goal[0], goal[1], yaw + d) >= clearance for d in (-spare, 0.0, spare)):
            d = abs(math.remainder(yaw - bearing, 2 * math.pi))
            if best is None or d < best[0]:
                best = (d, float(yaw))
    if best is None:
        slope = math.degrees(float(tmap.terrain.slope(goal[0], goal[1])))
        raise PlanningError(f"goal ({goal[0]:g}, {goal[1]:g}) m: no heading can be held on its slope "
                            f"({slope:.1f} deg) for this vehicle and soil")
    return best[1]


def _run_ompl(tmap, win, obstacles, start, goal, planner, space_name, radius, rng_seed, iterations,
              time_s, objective, speed, clearance, log):
    import ompl.base as ob
    import ompl.geometric as og
    import ompl.util as ou

    prev_level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_INFO if log else ou.LOG_NONE)
    refs = {}
    try:
        ou.RNG.setSeed(rng_seed + 1)                 # OMPL rejects seed 0
        if space_name == "dubins":
            space = ob.DubinsStateSpace(radius)
        elif space_name == "reedsshepp":
            space = ob.ReedsSheppStateSpace(radius)
        else:
            space = ob.SE2StateSpace()
        b = ob.RealVectorBounds(2)
        b.setLow(0, win[0])
        b.setHigh(0, win[1])
        b.setLow(1, win[2])
        b.setHigh(1, win[3])
        space.setBounds(b)
        ss = og.SimpleSetup(space)
        cell = min(tmap.x[1] - tmap.x[0], tmap.y[1] - tmap.y[0])

        def valid(state):
            x, y = state.getX(), state.getY()
            for ox, oy, r in obstacles:
                if (x - ox) ** 2 + (y - oy) ** 2 < r * r:
                    return False
            return bool(tmap.margin_at(x, y, state.getYaw()) >= clearance)

        ss.setStateValidityChecker(valid)
        si = ss.getSpaceInformation()
        extent = max(win[1] - win[0], win[3] - win[2])
        si.setStateValidityCheckingResolution(min(0.02, max(cell / extent, 0.004)))
        # the Python objects OMPL calls back reach OMPL only through this dict, emptied on exit, so
        # no reference cycle keeps an OMPL object alive until interpreter exit (nanobind leak warnings)
        refs = {"si": si, "space": space, "scratch": space.allocState()}
        if objective == "energy":
            cmin = float(max(np.nanmin(np.where(tmap.straight >= clearance, tmap.cost, np.nan)),
                             1e-6))
        else:
            cmin = 1.0 / speed

        cache: dict = {}

        def state_cost(st_):
            if objective == "time":
                return 1.0 / speed
            key = (st_.getX(), st_.getY(), st_.getYaw())
            c = cache.get(key)
            if c is None:
                if len(cache) > 200000:
                    cache.clear()
                c = cache[key] = max(tmap.cost_at(*key), 1e-6)
            return c

        class _Objective(ob.OptimizationObjective):
            def motionCost(self, s1, s2):
                # trapezoid over the end states; motions are short (the planner's range is a few
                # map cells), and the validity checker has checked the states in between
                d = refs["si"].distance(s1, s2)
                return ob.Cost(0.5 * (state_cost(s1) + state_cost(s2)) * d)

            def motionCostHeuristic(self, s1, s2):
                return ob.Cost(cmin * refs["si"].distance(s1, s2))

        obj = _Objective(si)
        ss.setOptimizationObjective(obj)
        s0, s1 = space.allocState(), space.allocState()
        s0.setX(start[0]); s0.setY(start[1]); s0.setYaw(start[2])   # noqa: E702
        s1.setX(goal[0]); s1.setY(goal[1]); s1.setYaw(goal[2])      # noqa: E702
        ss.setStartAndGoalStates(s0, s1, max(0.5 * cell, 1e-3 * extent))
        pl = getattr(og, PLANNERS[planner])(si)
        if hasattr(pl, "setRange"):
            pl.setRange(max(4.0 * cell, 0.05 * extent))
        ss.setPlanner(pl)
        counter = [0]
        t0 = _time.perf_counter()
        deadline = t0 + 10.0 * time_s + 1.0

        def stop():
            counter[0] += 1
            return counter[0] > iterations or _time.perf_counter() > deadline

        status = ss.solve(ob.PlannerTerminationCondition(stop))
        plan_time = _time.perf_counter() - t0
        have = ss.haveSolutionPath()
        exact = bool(ss.haveExactSolutionPath())
        if not have or not exact:
            raise PlanningError(
                f"{planner} found no path from ({start[0]:g}, {start[1]:g}) to ({goal[0]:g}, "
                f"{goal[1]:g}) m in {counter[0]} iterations ({status}): the traversable ground may "
                "not connect them for this vehicle and soil; try a longer seed time, another "
                "planner or a wider window")
        path = ss.getSolutionPath()
        cost = float(path.cost(obj).value())
        length = float(path.length())
        n = int(min(2000, max(50, length / (0.5 * cell) if cell > 0 else 200)))
        path.interpolate(n)
        xs, ys, yaws = [], [], []
        for k in range(path.getStateCount()):
            st_ = path.getState(k)
            xs.append(st_.getX()); ys.append(st_.getY()); yaws.append(st_.getYaw())   # noqa: E702
        return GeometricPath(x=np.array(xs), y=np.array(ys), yaw=np.unwrap(np.array(yaws)),
                             cost=cost, exact=exact, planner=planner, space=space_name,
                             rng_seed=rng_seed, turning_radius=float(radius), plan_time=plan_time,
                             iterations=counter[0], objective=objective)
    finally:
        refs.clear()
        ou.setLogLevel(prev_level)
