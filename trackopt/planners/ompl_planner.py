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
import dataclasses
from dataclasses import dataclass

import numpy as np

#: Planner names -> OMPL class names in ``ompl.geometric``.
PLANNERS = {"rrtstar": "RRTstar", "informedrrtstar": "InformedRRTstar", "bitstar": "BITstar",
            "prmstar": "PRMstar", "rrtconnect": "RRTConnect", "sorrtstar": "SORRTstar",
            "fmt": "FMT", "bfmt": "BFMT", "aorrtc": "AORRTC", "prm": "PRM", "rrt": "RRT",
            # not OMPL: the deterministic anisotropic lattice search of ``trackopt.planners.lattice``
            "lattice": None}
SPACES = ("auto", "dubins", "reedsshepp", "polyline")
#: Tried, in order, when the requested planner finds no path in the polyline space.
FALLBACK_PLANNERS = ("bitstar",)
#: Planner iterations per second of requested planning time (about real time for RRT* on a
#: DEM window on a 2-core machine; the budget is counted, not timed, for reproducibility).
ITERATIONS_PER_SECOND = 300
#: When no path is found, the planner is run again with this many times the iterations.
RETRY_FACTOR = 4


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
    #: the planner's own path cost before simplification (same units as ``cost``)
    raw_cost: float | None = None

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
                    plan_time=self.plan_time, iterations=self.iterations, objective=self.objective,
                    raw_cost=self.raw_cost)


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
         rng_seed: int | None = None, iterations: int | None = None, space: str = "auto",
         turning_radius: float | None = None, speed: float | None = None,
         traction_margin: float | None = None, objective: str | None = None,
         clearance: float = 0.002, log: bool = False, tmap=None,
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
    from ..traversability import traversability_map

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
    time_weight = 0.0 if time_weight is None else float(time_weight)
    if not (math.isfinite(time_weight) and time_weight >= 0.0):
        raise ValueError(f"time_weight = {time_weight!r} W is out of range; accepted [0, inf) W")
    speed = 1.0 if speed is None else float(speed)
    traction_margin = None if traction_margin is None else float(traction_margin)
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
        from .lattice import lattice_plan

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
            path = _run_ompl(tmap, win, obstacles, start, goal, pl_name, space, turning_radius,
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


def _goal_tolerance(cell, win):
    """Distance (state-space metric) within which a state satisfies the goal, m."""
    return max(1.5 * cell, 0.01 * max(win[1] - win[0], win[3] - win[2]))


def _run_ompl(tmap, win, obstacles, start, goal, planner, space_name, radius, rng_seed, iterations,
              time_s, objective, speed, clearance, log, simplify=True, time_weight=0.0):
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
            # nearest neighbours: a turn of 1 rad counts like driving one turning radius
            space.setSubspaceWeight(1, radius)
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
                             1e-6)) + time_weight / speed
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
                c = cache[key] = max(tmap.cost_at(*key), 1e-6) + time_weight / speed
            return c

        tdt = TurnDriveTurn(tmap, obstacles, clearance, radius, objective, speed, time_weight) \
            if space_name == "polyline" else None
        if tdt is not None:
            class _Validator(ob.MotionValidator):
                def checkMotion(self, s1, s2, *rest):
                    return tdt.motion((s1.getX(), s1.getY(), s1.getYaw()),
                                      (s2.getX(), s2.getY(), s2.getYaw())) is not None

            # built on a throw-away SpaceInformation: nanobind keeps the constructor's argument
            # alive, and with the real one that would be a cycle si <-> validator (leak at exit)
            refs["mv"] = _Validator(ob.SpaceInformation(space))
            si.setMotionValidator(refs["mv"])

        def integrated_cost(s1, s2, step):
            # the objective integrated along the motion (trapezoid rule on sub-steps <= step)
            if tdt is not None:
                c = tdt.motion((s1.getX(), s1.getY(), s1.getYaw()),
                               (s2.getX(), s2.getY(), s2.getYaw()))
                return math.inf if c is None else c
            d = refs["si"].distance(s1, s2)
            n = max(1, int(math.ceil(d / step)))
            total, prev = 0.0, state_cost(s1)
            for k in range(1, n + 1):
                if k == n:
                    cur = state_cost(s2)
                else:
                    refs["space"].interpolate(s1, s2, k / n, refs["scratch"])
                    cur = state_cost(refs["scratch"])
                total += 0.5 * (prev + cur) * d / n
                prev = cur
            return total

        def fine_cost(s1, s2):
            return integrated_cost(s1, s2, 0.5 * cell)

        class _Objective(ob.OptimizationObjective):
            def motionCost(self, s1, s2):
                # coarse on purpose: at most two sub-steps of 5 % of the window. It under-estimates
                # long edges over ridges (the RRT* path on the Jacksboro ridge route: 65 MJ
                # estimated, 342 MJ on half-cell steps), which ``_simplify`` corrects with the fine
                # cost; one-cell steps here made planning 9x slower (21.5 s against 2.4 s) and
                # the simplified path dearer (92 MJ against 85 MJ)
                d = refs["si"].distance(s1, s2)
                return ob.Cost(integrated_cost(s1, s2, max(0.5 * d, 0.05 * extent)))

            def motionCostHeuristic(self, s1, s2):
                return ob.Cost(cmin * refs["si"].distance(s1, s2))

        obj = _Objective(si)

        ss.setOptimizationObjective(obj)
        s0, s1 = space.allocState(), space.allocState()
        s0.setX(start[0]); s0.setY(start[1]); s0.setYaw(start[2])   # noqa: E702
        s1.setX(goal[0]); s1.setY(goal[1]); s1.setYaw(goal[2])      # noqa: E702
        # (a free goal yaw is fixed beforehand by _goal_yaws: a Python GoalSampleableRegion
        # subclass is not honoured by these bindings, which leaves only a goal state)
        ss.setStartAndGoalStates(s0, s1, _goal_tolerance(cell, win))
        pl = getattr(og, PLANNERS[planner])(si)
        if hasattr(pl, "setRange"):
            pl.setRange(max(4.0 * cell, 0.2 * extent))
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
        raw_cost = _path_cost(path, fine_cost)
        if simplify:
            _simplify(og, si, fine_cost, path)
        cost = _path_cost(path, fine_cost)
        length = float(path.length())
        n = int(min(2000, max(50, length / (0.5 * cell) if cell > 0 else 200)))
        if tdt is None:
            path.interpolate(n)
        xs, ys, yaws = [], [], []
        for k in range(path.getStateCount()):
            st_ = path.getState(k)
            xs.append(st_.getX()); ys.append(st_.getY()); yaws.append(st_.getYaw())   # noqa: E702
        if tdt is not None:
            xs, ys, yaws = tdt.densify(list(zip(xs, ys, yaws)))
        return GeometricPath(x=np.array(xs), y=np.array(ys), yaw=np.unwrap(np.array(yaws)),
                             cost=cost, exact=exact, planner=planner, space=space_name,
                             rng_seed=rng_seed, turning_radius=float(radius), plan_time=plan_time,
                             iterations=counter[0], objective=objective, raw_cost=raw_cost)
    finally:
        refs.clear()
        ou.setLogLevel(prev_level)


def _path_cost(path, cost):
    """Sum of ``cost`` over the path's motions."""
    return float(sum(cost(path.getState(k), path.getState(k + 1))
                     for k in range(path.getStateCount() - 1)))


#: Vertices of the planner's path beyond which the shortcut search only looks this far ahead.
SHORTCUT_REACH = 60


def _simplify(og, si, cost, path):
    """Cost-aware shortcutting of the planner's path: the cheapest subsequence of its vertices.

    An asymptotically optimal planner stopped after a few hundred iterations returns a path that
    still wanders: on the Jacksboro ridge route RRT* (600 iterations, Dubins R = 100 m) gave
    7.7 km with 39 rad of turning and a full loop for a 2.9 km crossing, which no collocation grid
    of a hundred intervals can follow (the OCP started 6.5 rad away from its own yaw dynamics).
    OMPL's ``PathSimplifier.reduceVertices`` does not look at the objective (it turned that path
    into the straight line over the summit, 62 % dearer), so the shortcut is done here: a
    shortest path over the vertices (a DAG, vertex i -> j > i wherever the direct motion is valid,
    costed by ``cost(s1, s2)``: the planning objective integrated on sub-steps of half a map cell,
    finer than the planner's own estimate, so a long shortcut cannot jump a ridge between two
    samples), so the result is never dearer than the planner's path and keeps its detours where
    they pay. Deterministic (no sampling).
    """
    n = path.getStateCount()
    if n <= 2:
        return path
    states = [path.getState(k) for k in range(n)]
    best = [math.inf] * n
    prev = [-1] * n
    best[0] = 0.0
    for i in range(n - 1):
        if not math.isfinite(best[i]):
            continue
        for j in range(i + 1, min(n, i + 1 + SHORTCUT_REACH)):
            if j > i + 1 and not si.checkMotion(states[i], states[j]):
                continue
            c = best[i] + cost(states[i], states[j])
            if c < best[j] - 1e-12 * abs(c):
                best[j], prev[j] = c, i
    keep, k = [], n - 1
    while k >= 0:
        keep.append(k)
        k = prev[k]
    keep = keep[::-1]
    if len(keep) == n or keep[0] != 0:
        return path
    path.assign(og.PathGeometric(si, [states[k] for k in keep]))   # (copies the states)
    return path


# ----------------------------------------------------------------------------------------------
# "turn-drive-turn" local planner (space = "polyline"): switchbacks on slopes too steep to climb
# ----------------------------------------------------------------------------------------------
_SWEEP_STEP = math.radians(10.0)


class TurnDriveTurn:
    """Motion model of ``space = "polyline"``: from pose (x1, y1, yaw1) to (x2, y2, yaw2) the vehicle
    turns on the spot to the bearing b of the segment, drives straight, and turns to yaw2. Each turn
    sweeps the side (left or right) on which every swept yaw can be held on the local slope (the
    straight margin, every 10 deg; the shorter valid side when both are), so a switchback's turn
    swings through the downhill side exactly when the uphill side is impassable. Cost: energy (or
    time) along the segment plus that of an arc of ``turn_radius`` per turn.

    A shortest (Dubins) connection always turns the short way, so on a slope steeper than the
    critical climb it can never link two legs of a switchback; this motion model can.
    """

    def __init__(self, tmap, obstacles, clearance, turn_radius, objective, speed, time_weight=0.0):
        self.tmap, self.obstacles, self.clearance = tmap, obstacles, clearance
        self.time_weight = float(time_weight)
        self.turn_radius, self.objective, self.speed = turn_radius, objective, speed
        extent = max(tmap.x[-1] - tmap.x[0], tmap.y[-1] - tmap.y[0])
        self.step = max(0.5 * min(tmap.x[1] - tmap.x[0], tmap.y[1] - tmap.y[0]), extent / 80.0)

    def ok(self, x, y, yaw) -> bool:
        for ox, oy, r in self.obstacles:
            if (x - ox) ** 2 + (y - oy) ** 2 < r * r:
                return False
        return self.tmap.margin_at(x, y, yaw) >= self.clearance

    def cost_per_metre(self, x, y, yaw) -> float:
        if self.objective == "time":
            return 1.0 / self.speed
        return max(self.tmap.cost_at(x, y, yaw), 1e-6) + self.time_weight / self.speed

    def sweep(self, x, y, a, b):
        """(signed sweep angle, cost) of the valid turn from yaw a to yaw b at (x, y), or None."""
        d = math.remainder(b - a, 2.0 * math.pi)
        options = sorted([d, d - math.copysign(2.0 * math.pi, d)] if abs(d) > 1e-9 else [0.0],
                         key=abs)
        for th in options:
            n = max(1, int(abs(th) / _SWEEP_STEP))
            good, cost = True, 0.0
            for k in range(n + 1):
                yaw = a + th * k / n
                if not self.ok(x, y, yaw):
                    good = False
                    break
                cost += self.cost_per_metre(x, y, yaw)
            if good:
                return th, cost / (n + 1) * abs(th) * self.turn_radius
        return None

    def motion(self, p1, p2):
        """Cost of the motion p1 -> p2 (poses), or None when it is invalid (memoised: planners
        check a motion and then ask its cost)."""
        key = (p1, p2)
        cache = self.__dict__.setdefault("_cache", {})
        if key in cache:
            return cache[key]
        if len(cache) > 100000:
            cache.clear()
        c = cache[key] = self._motion(p1, p2)
        return c

    def _motion(self, p1, p2):
        x1, y1, a1 = p1
        x2, y2, a2 = p2
        dist = math.hypot(x2 - x1, y2 - y1)
        if dist < 1e-9:
            t = self.sweep(x1, y1, a1, a2)
            return None if t is None else t[1]
        b = math.atan2(y2 - y1, x2 - x1)
        t1 = self.sweep(x1, y1, a1, b)
        if t1 is None:
            return None
        n = max(1, int(dist / self.step))
        total, prev = 0.0, None
        for k in range(n + 1):
            f = k / n
            x, y = x1 + f * (x2 - x1), y1 + f * (y2 - y1)
            if not self.ok(x, y, b):
                return None
            c = self.cost_per_metre(x, y, b)
            if prev is not None:
                total += 0.5 * (prev + c) * dist / n
            prev = c
        t2 = self.sweep(x2, y2, b, a2)
        if t2 is None:
            return None
        return t1[1] + total + t2[1]

    def densify(self, poses):
        """The planned polyline as a drivable curve: straight legs at their bearings and lengths,
        each turn an arc of ``turn_radius`` sweeping the valid side (a loop where it goes the long
        way round); returns arrays x, y, yaw."""
        R = self.turn_radius
        xs, ys, yaws = [poses[0][0]], [poses[0][1]], [poses[0][2]]
        # corners: bearings of the legs, with the turns between them
        pts = [(p[0], p[1]) for p in poses]
        legs = []
        for (xa, ya), (xb, yb) in zip(pts[:-1], pts[1:]):
            if math.hypot(xb - xa, yb - ya) > 1e-9:
                legs.append(((xa, ya), (xb, yb), math.atan2(yb - ya, xb - xa)))
        yaw = poses[0][2]
        x, y = pts[0]
        for k, (pa, pb, b) in enumerate(legs):
            t = self.sweep(x, y, yaw, b)
            th = t[0] if t is not None else math.remainder(b - yaw, 2.0 * math.pi)
            n = max(2, int(abs(th) / _SWEEP_STEP))
            side = math.copysign(1.0, th) if th != 0 else 0.0
            for j in range(1, n + 1):
                ang = yaw + th * j / n
                # arc of radius R: centre at the left (side > 0) or right of the start pose
                x_ = x + side * R * (math.sin(ang) - math.sin(yaw))
                y_ = y - side * R * (math.cos(ang) - math.cos(yaw))
                xs.append(x_); ys.append(y_); yaws.append(ang)   # noqa: E702
            x, y, yaw = xs[-1], ys[-1], yaws[-1]
            # the leg keeps its (holdable) bearing and length: each turn's displacement shifts the
            # rest of the path, so the guess may end a few turning radii from the goal, which the
            # OCP's boundary condition corrects
            b2, dist = b, math.hypot(pb[0] - pa[0], pb[1] - pa[1])
            yaw_unw = yaw + math.remainder(b2 - yaw, 2.0 * math.pi)
            m = max(2, int(dist / self.step))
            for j in range(1, m + 1):
                xs.append(x + dist * math.cos(b2) * j / m)
                ys.append(y + dist * math.sin(b2) * j / m)
                yaws.append(yaw_unw)
            x, y, yaw = xs[-1], ys[-1], yaw_unw
        return np.array(xs), np.array(ys), np.unwrap(np.array(yaws))
