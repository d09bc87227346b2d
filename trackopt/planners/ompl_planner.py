"""The OMPL backend of ``plan`` (``facade``): ``run_ompl`` builds an OMPL 2.x (nanobind) problem over
the planning window; it imports only ``base`` (and the ``turn_drive_turn`` motion model):

* state space SE2, Dubins or Reeds-Shepp (turning radius: the planning radius, default twice the
  minimum radius of the curvature limit), bounded by the corridor / the terrain's extent;
* validity: inside the window, outside every obstacle, and the heading the state implies on the
  local slope can be held straight at the nominal speed (the straight margin of the
  ``TraversabilityMap`` >= ``clearance``: ``base.Validity``, the limits of ``trackopt.limits``);
* objective: energy per metre (``base.CostModel``) as a function of local slope and heading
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

import numpy as np

from .base import CostModel, GeometricPath, PlanningError, Validity, shortcut
from .turn_drive_turn import TurnDriveTurn

#: Planner names -> OMPL class names in ``ompl.geometric``.
OMPL_PLANNERS = {"rrtstar": "RRTstar", "informedrrtstar": "InformedRRTstar", "bitstar": "BITstar",
                 "prmstar": "PRMstar", "rrtconnect": "RRTConnect", "sorrtstar": "SORRTstar",
                 "fmt": "FMT", "bfmt": "BFMT", "aorrtc": "AORRTC", "prm": "PRM", "rrt": "RRT"}


def _goal_tolerance(cell, win):
    """Distance (state-space metric) within which a state satisfies the goal, m."""
    return max(1.5 * cell, 0.01 * max(win[1] - win[0], win[3] - win[2]))


def run_ompl(tmap, win, obstacles, start, goal, planner, space_name, radius, rng_seed, iterations,
              time_s, objective, speed, clearance, log, simplify=True, time_weight=0.0):
    """Plan with OMPL's ``planner`` in ``space_name`` over the window ``win`` (the module
    docstring); returns a ``GeometricPath`` or raises ``PlanningError``."""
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

        validity = Validity(tmap, obstacles, clearance)
        costs = CostModel(tmap, objective, speed, time_weight)

        def valid(state):
            return validity.ok(state.getX(), state.getY(), state.getYaw())

        ss.setStateValidityChecker(valid)
        si = ss.getSpaceInformation()
        extent = max(win[1] - win[0], win[3] - win[2])
        si.setStateValidityCheckingResolution(min(0.02, max(cell / extent, 0.004)))
        # the Python objects OMPL calls back reach OMPL only through this dict, emptied on exit, so
        # no reference cycle keeps an OMPL object alive until interpreter exit (nanobind leak warnings)
        refs = {"si": si, "space": space, "scratch": space.allocState()}
        cmin = costs.lower_bound(clearance)
        cache: dict = {}

        def state_cost(st_):
            key = (st_.getX(), st_.getY(), st_.getYaw())
            c = cache.get(key)
            if c is None:
                if len(cache) > 200000:
                    cache.clear()
                c = cache[key] = costs.per_metre(*key)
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
        pl = getattr(og, OMPL_PLANNERS[planner])(si)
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


def _simplify(og, si, cost, path):
    """Cost-aware shortcutting of the planner's path: the cheapest subsequence of its vertices.

    An asymptotically optimal planner stopped after a few hundred iterations returns a path that
    still wanders: on the Jacksboro ridge route RRT* (600 iterations, Dubins R = 100 m) gave
    7.7 km with 39 rad of turning and a full loop for a 2.9 km crossing, which no collocation grid
    of a hundred intervals can follow (the OCP started 6.5 rad away from its own yaw dynamics).
    OMPL's ``PathSimplifier.reduceVertices`` does not look at the objective (it turned that path
    into the straight line over the summit, 62 % dearer), so the shortcut is done here: a
    shortest path over the vertices (``base.shortcut``: a DAG, vertex i -> j > i wherever the direct motion is valid,
    costed by ``cost(s1, s2)``: the planning objective integrated on sub-steps of half a map cell,
    finer than the planner's own estimate, so a long shortcut cannot jump a ridge between two
    samples), so the result is never dearer than the planner's path and keeps its detours where
    they pay. Deterministic (no sampling).
    """
    n = path.getStateCount()
    if n <= 2:
        return path
    states = [path.getState(k) for k in range(n)]

    def link_cost(i, js):
        return [cost(states[i], states[j]) if j == i + 1 or si.checkMotion(states[i], states[j])
                else math.inf for j in js]

    keep = shortcut(n, link_cost)
    if keep is None or len(keep) == n:
        return path
    path.assign(og.PathGeometric(si, [states[k] for k in keep]))   # (copies the states)
    return path
