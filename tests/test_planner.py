"""OMPL seeds: reproducible, slope-aware, clear input errors, and InitialGuess output."""

import math
import os

import numpy as np
import pytest

import trackopt as t
from trackopt.planners import PlanningError, plan, seed
from trackopt.terrain import ElevationGrid, Plane

pytest.importorskip("ompl")

VEH = t.vehicles["tang2017"]


@pytest.fixture(scope="module")
def dem():
    return ElevationGrid.jacksboro(window=(14500, 18500, 2500, 6500))


def _dem_plan(dem, seed_=3, **kw):
    kw.setdefault("planner", "rrtstar")            # these tests are about OMPL's runs
    return plan(terrain=dem, vehicle=VEH, soil=t.soils["sandy_loam"], start=(14900, 4700, 0.0),
                goal=(17800, 4700), rng_seed=seed_, iterations=150, turning_radius=100.0, **kw)


def test_same_seed_same_path(dem):
    a, b = _dem_plan(dem, 3), _dem_plan(dem, 3)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.y, b.y) and a.cost == b.cost


def test_other_seed_other_path(dem):
    a, b = _dem_plan(dem, 3), _dem_plan(dem, 4)
    assert not (a.x.size == b.x.size and np.allclose(a.x, b.x))


def test_dem_path_valid_and_reaches_goal(dem):
    p = _dem_plan(dem)
    assert p.exact and p.space == "dubins"          # a few steep faces: Dubins curves around them
    assert math.hypot(p.x[-1] - 17800, p.y[-1] - 4700) < 100.0
    assert np.all(dem.contains(p.x, p.y))


def test_shortcut_never_raises_the_cost_and_removes_the_wander(dem):
    """The cost-aware shortcut (``simplify=True``, the default) keeps the cheapest subsequence of
    the planner's vertices: never dearer than the planner's own path (both costed on the same
    half-cell integral), and on this route shorter with less turning."""
    raw, short = _dem_plan(dem, simplify=False), _dem_plan(dem)
    assert raw.cost == pytest.approx(raw.raw_cost, rel=1e-12)
    assert short.raw_cost == pytest.approx(raw.cost, rel=1e-12)   # same planner run
    assert short.cost <= short.raw_cost * (1 + 1e-12)
    assert short.length <= raw.length + 1e-6
    turning = [np.abs(np.diff(np.unwrap(p.yaw))).sum() for p in (raw, short)]
    assert turning[1] <= turning[0] + 1e-9


def _steep_plane_plan(goal, planner="rrt"):
    plane = Plane(math.radians(25.0))
    return plane, plan(terrain=plane, vehicle=VEH, soil=t.soils["dry_sand"],
                       start=(0.0, 0.0, math.radians(152.0)), goal=goal,
                       bounds=(-50, 50, -10, 70), traction_margin=0.8, turning_radius=3.0,
                       speed=1.0, iterations=2000, planner=planner, rng_seed=0)


def _psi_c():
    from trackopt.traversability import heading_table

    return math.degrees(float(heading_table(VEH, t.soils["dry_sand"], speed=1.0, min_radius=3.0,
                                            traction_margin=0.8).psi_c(math.radians(25.0))))


def _straight_headings(plane, p, signed=False):
    psi = np.degrees(plane.heading(p.x, p.y, p.yaw))
    psi = psi if signed else np.abs(psi)
    seg = np.hypot(np.diff(p.x), np.diff(p.y))
    straight = (seg > 1e-6) & (np.abs(np.diff(p.yaw)) < 1e-9)
    return psi[1:][straight]


def test_steep_plane_legs_hold_the_critical_heading():
    """On a 25-degree dry-sand plane straight up breaks traction (psi_c about 57 deg): every
    straight stretch of the seed holds |psi| >= psi_c (the turn-drive-turn model is chosen)."""
    plane, p = _steep_plane_plan((-40.0, 20.0))
    assert p.space == "polyline"
    legs = _straight_headings(plane, p)
    assert legs.size and np.all(legs >= _psi_c() - 1.0)


@pytest.mark.parametrize("planner", ["bitstar", "rrtconnect"])
def test_steep_plane_seed_bends_away_from_the_fall_line(planner):
    """A goal whose direct line is steeper than psi_c: the seed zigzags with every straight leg at
    |psi| >= psi_c (a switchback whose turns swing through the downhill side)."""
    plane, p = _steep_plane_plan((-15.0, 40.0), planner)
    legs = _straight_headings(plane, p)
    assert abs(90.0 - math.degrees(math.atan2(40.0, -15.0))) < _psi_c()
    assert legs.size and np.all(legs >= _psi_c() - 1.0)
    signed = _straight_headings(plane, p, signed=True)
    assert signed.min() < 0 < signed.max()                    # legs on both sides: a switchback


@pytest.mark.slow
def test_rrtstar_falls_back_to_bitstar_on_a_steep_plane():
    plane, p = _steep_plane_plan((0.0, 40.0), "rrtstar")
    assert p.planner.startswith("bitstar")
    legs = _straight_headings(plane, p)
    assert legs.size and np.all(legs >= _psi_c() - 1.0)


@pytest.mark.parametrize("planner", ["rrtstar", "lattice"])
@pytest.mark.parametrize("goal,match", [((99999.0, 4700.0), "outside the terrain"),
                                        ((16000.0, 4000.0), "inside the obstacle")])
def test_bad_goal_is_a_clear_input_error(dem, goal, match, planner):
    with pytest.raises(PlanningError, match=match):
        plan(terrain=dem, vehicle=VEH, soil=t.soils["sandy_loam"], start=(14900, 4700, 0.0),
             goal=goal, obstacles=[(16000.0, 4000.0, 200.0)], iterations=10, planner=planner)


def test_unknown_planner_names_the_choices(dem):
    with pytest.raises(ValueError, match="rrtstar"):
        _dem_plan(dem, planner="astar")


def test_seed_is_a_time_parametrised_guess(dem):
    from trackopt.problem import Goal, Limits, Pose, Problem

    prob = Problem(vehicle=VEH, soil=t.soils["sandy_loam"], terrain=dem,
                   start=Pose(14900.0, 4700.0, 0.0, 1.0), goal=Goal(17800.0, 4700.0),
                   limits=Limits(max_speed=2.0, max_curvature=0.02))
    path = _dem_plan(dem)
    g = seed(prob, path)
    assert g.t[0] == 0.0 and np.all(np.diff(g.t) > 0)
    assert g.speed[0] == pytest.approx(1.0) and np.all(g.speed <= 2.0 + 1e-12)
    assert np.all(np.abs(g.curvature) <= 0.02 + 1e-12)
    assert np.all(np.abs(g.accel) <= Limits().max_accel + 1e-9)
    assert "OMPL" in g.note


def test_no_leak_warnings_at_exit(tmp_path):
    import subprocess
    import sys

    code = ("import math, trackopt as t\nfrom trackopt.planners import plan\n"
            "from trackopt.terrain import Plane\n"
            "plan(terrain=Plane(0.1), vehicle=t.vehicles['tang2017'], soil=t.soils['dry_sand'], "
            "start=(0, 0, 0), goal=(30, 10), iterations=100, turning_radius=5.0, planner='rrtstar')\n"
            "plan(terrain=Plane(math.radians(25)), vehicle=t.vehicles['tang2017'], "
            "soil=t.soils['dry_sand'], start=(0, 0, math.radians(152)), goal=(-40, 20), "
            "bounds=(-50, 50, -10, 70), traction_margin=0.8, turning_radius=3.0, speed=1.0, "
            "iterations=300, planner='rrtconnect', space='polyline')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "leak" not in out.stderr and "leak" not in out.stdout
    assert "Info:" not in out.stdout + out.stderr                # OMPL's log is silenced


@pytest.mark.slow
def test_seeded_solve_plane_obstacles_optimal_within_limits():
    """problems/plane_obstacles.toml solved from its OMPL seed: "optimal", and within the limits
    on the solver's 5x re-check grid. (From the default Hermite guess the same problem failed at
    the shipped 80 intervals (1000 iterations) and reached a 0.8 % cheaper optimum at 40 intervals:
    the seed's side of the obstacles is not always the cheapest; see the report/benchmark.)"""
    from pathlib import Path

    from trackopt.io.problem_file import load_problem
    from trackopt.pipeline import solve

    prob = load_problem(Path(__file__).parent.parent / "problems" / "plane_obstacles.toml")
    # (IPOPT needs 220-630 iterations here depending on floating-point rounding: the same NLP
    # written V * (kappa / dpsi - 0) instead of V * kappa / dpsi took 629 instead of 223; the
    # obstacle constraints make this problem sensitive, so it gets the default cap)
    seeded = solve(prob.with_options(intervals=40))
    assert "OMPL" in seeded.stats["initial_guess"]
    assert seeded.status == "optimal", seeded.message
    assert seeded.worst_margin >= -1e-3
    assert seeded.energy > 0
    # the result records the seed path (for JSON and the plot, which draws it beside the optimum)
    sp = seeded.seed_path
    assert sp["planner"] == "rrtstar" and len(sp["x"]) == len(sp["y"]) >= 2
    assert (sp["x"][0], sp["y"][0]) == pytest.approx((prob.start.x, prob.start.y), abs=1e-6)
    assert '"seed_path"' in seeded.to_json()


# ------------------------------------------------------------------------------------------
# the shipped Jacksboro routes: seeded solves are optimal; the straight-line start is not better
# ------------------------------------------------------------------------------------------
ROUTES = ("jacksboro_ridge_energy", "jacksboro_steep_face", "jacksboro_min_time")


def _route(name):
    from pathlib import Path

    from trackopt.io.problem_file import load_problem

    return load_problem(Path(__file__).parent.parent / "problems" / f"{name}.toml")


def _cost(res):
    """The route's objective in its own units (J for energy/weighted, s for time)."""
    obj = res.problem.objective
    if obj.type == "time":
        return res.duration
    return res.energy + (obj.time_weight * res.duration if obj.type == "weighted" else 0.0)


#: Intervals the seeded solves start at (None: the file's 80). The mesh refinement takes the two
#: from 40 to 80, where they end optimal (ridge 174 iterations, 14-16 s CPU; steep face 87, 11-12
#: s), the steep face at 1 % less energy than from 80 (which failed there and refined to 160: 23.5
#: s); from the file's 80 the ridge took 19 s. The minimum-time route stays at 80 (30 s; from 40
#: it refined twice, 50 s). Measured one process at a time, seeds as shipped.
START_INTERVALS = {"jacksboro_ridge_energy": 40, "jacksboro_steep_face": 40, "jacksboro_min_time": None}


@pytest.fixture(scope="module")
def seeded_routes():
    from trackopt.pipeline import solve

    out = {}
    for name in ROUTES:
        prob = _route(name)
        if START_INTERVALS[name]:
            prob = prob.with_options(intervals=START_INTERVALS[name])
        out[name] = solve(prob)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("name", ROUTES)
def test_seeded_solve_of_each_shipped_route_is_optimal_within_limits(seeded_routes, name):
    """Each Jacksboro route, as shipped (seeded by OMPL, automatic mesh refinement on; two start
    coarser, ``START_INTERVALS``): status "optimal" means IPOPT converged and the 5x re-check
    holds every limit to 1e-3 G."""
    res = seeded_routes[name]
    assert res.status == "optimal", res.message
    assert res.worst_margin >= -1e-6
    assert min(np.min(v) for k, v in res.fine.items() if k.startswith("limit_")) >= -1e-3
    assert res.seed_path["planner"].startswith("rrtstar")
    prob = res.problem
    assert (res.trajectory["x"][-1], res.trajectory["y"][-1]) == pytest.approx(
        (prob.goal.x, prob.goal.y), abs=1e-3)
    b = prob.terrain.bounds                      # the path stays on the DEM
    assert np.all((res.fine["x"] >= b[0] - 1e-6) & (res.fine["x"] <= b[1] + 1e-6))
    assert np.all((res.fine["y"] >= b[2] - 1e-6) & (res.fine["y"] <= b[3] + 1e-6))


@pytest.mark.slow
@pytest.mark.skipif(not os.environ.get("TRACKOPT_FULL"),
                    reason="three more DEM solves (4-5 min on 2 cores, which would take the suite "
                           "near its 10-minute budget): run with TRACKOPT_FULL=1; the 20-pair "
                           "benchmark (benchmarks/bench_planner.py) measures the same comparison")
@pytest.mark.parametrize("name", ROUTES)
def test_straight_line_start_fails_or_costs_more_than_the_seed(seeded_routes, name):
    """The same route from the default guess (a Hermite curve start -> goal over the ridge),
    with the same mesh refinement, each attempt capped at 300 IPOPT iterations (the seeded
    attempts take 90-510): either it does not reach an optimum, or its optimum is no cheaper than
    the seeded one (0.1 % slack for two optima of the same valley). Which of the two happens is
    printed with -s."""
    from trackopt.pipeline import solve
    from trackopt.solvers import default_guess

    prob = _route(name).with_options(max_iter=300)
    straight = solve(prob, guess=default_guess(prob))
    seeded = seeded_routes[name]
    print(f"{name}: seeded {_cost(seeded):.6g}, straight {straight.status} {_cost(straight):.6g}")
    assert straight.status != "optimal" or _cost(straight) >= _cost(seeded) * (1 - 1e-3)


@pytest.mark.parametrize("planner,first,second,fell_back_to,path_planner", [
    ("rrtstar", "OMPL rrtstar", "cubic Hermite", "the default guess", "rrtstar"),
    ("lattice", "lattice seed", "OMPL rrtstar", "the OMPL RRT* seed", "rrtstar")])
def test_a_failed_seeded_solve_falls_back(planner, first, second, fell_back_to, path_planner):
    """When the seeded solve does not end optimal, ``solve`` tries the next start and says so:
    after an OMPL seed the default guess; after a lattice seed the OMPL RRT* seed (then the
    default guess). Here the first, seeded, attempt is forced to fail."""
    import dataclasses

    from trackopt.problem import Goal, Pose, Problem, SeedOptions, SolverOptions
    from trackopt.pipeline import solve
    from trackopt.solvers import Collocation

    calls = []

    @dataclasses.dataclass(frozen=True)
    class FirstFails(Collocation):
        def solve(self, problem, guess):
            calls.append(guess.note)
            res = super().solve(problem, guess)
            return dataclasses.replace(res, status="failed", message="forced") if len(calls) == 1 else res

    prob = Problem(VEH, t.soils["dry_sand"], Plane(math.radians(5.0)), Pose(0.0, 0.0, math.pi / 2, 1.0),
                   Goal(20.0, 60.0), solver=SolverOptions(intervals=20),
                   seed=SeedOptions(planner, 0.5, 1))
    res = solve(prob, transcription=FirstFails())
    assert len(calls) == 2 and first in calls[0] and second in calls[1]
    assert res.status == "optimal", res.message
    assert f"fell back to {fell_back_to}" in res.seed_note
    assert res.seed_path["planner"] == path_planner


@pytest.mark.parametrize("tw", [-1.0, float("nan")])
def test_bad_time_weight_is_a_clear_input_error(dem, tw):
    with pytest.raises(ValueError, match=r"time_weight = .* is (out of range|not finite); accepted range \[0, inf\) W"):
        _dem_plan(dem, time_weight=tw)


@pytest.mark.slow
@pytest.mark.skipif(not os.environ.get("TRACKOPT_FULL"),
                    reason="one more DEM solve (about 20 s of CPU): run with TRACKOPT_FULL=1")
def test_held_out_energy_route_that_cycled_is_optimal():
    """Held-out pair 1 of ``benchmarks/bench_planner.py --held-out --time-weight 0`` (2.3 km,
    pure energy, 60 intervals, the default lattice seed): with IPOPT's second-order corrections
    (``transcription.DEM_IPOPT`` before ``max_soc = 0``) its solves cycled and gave no answer in
    120 s of CPU; now optimal, refined once, at 21.65 MJ (tolerance 0.5 %: another local optimum
    of the same valley would show as a larger change)."""
    from trackopt.problem import Goal, Limits, Objective, Pose, Problem, SolverOptions

    dem = ElevationGrid.jacksboro(window=(14500.0, 18500.0, 2500.0, 6500.0))
    (x0, y0), (x1, y1) = (15884.082378959634, 2866.7241424988124), (18195.850236930284,
                                                                     3144.149059514826)
    prob = Problem(vehicle=VEH, soil=t.soils["sandy_loam"], terrain=dem,
                   start=Pose(x0, y0, math.atan2(y1 - y0, x1 - x0), 1.0), goal=Goal(x1, y1),
                   limits=Limits(traction_margin=0.9, max_speed=3.0, max_curvature=0.02),
                   objective=Objective("energy"), solver=SolverOptions(intervals=60, max_iter=600))
    res = t.solve(prob)
    assert res.status == "optimal", res.message
    assert res.energy == pytest.approx(21.65e6, rel=5e-3)
    assert len(res.refinements) <= 3


def _held_out_energy_pair(dem, p0, p1, max_iter=600):
    from trackopt.problem import Goal, Limits, Objective, Pose, Problem, SolverOptions

    (x0, y0), (x1, y1) = p0, p1
    return Problem(vehicle=VEH, soil=t.soils["sandy_loam"], terrain=dem,
                   start=Pose(x0, y0, math.atan2(y1 - y0, x1 - x0), 1.0), goal=Goal(x1, y1),
                   limits=Limits(traction_margin=0.9, max_speed=3.0, max_curvature=0.02),
                   objective=Objective("energy"),
                   solver=SolverOptions(intervals=60, max_iter=max_iter))


def test_stall_cap_only_on_a_dem_and_below_the_solves_own_cap(dem, monkeypatch):
    """``collocation._stall_cap``: a DEM solve stops at ``DEM_STALL_ITER`` iterations only when
    that is below its own cap (the problem's ``max_iter`` or the solve's ``max_iter`` option);
    never on analytic terrain, never when the constant is None."""
    from trackopt.solvers import collocation as col

    prob = _held_out_energy_pair(dem, (15884.0, 2866.7), (18195.9, 3144.1))
    monkeypatch.setattr(col, "DEM_STALL_ITER", 300)
    assert col._stall_cap(prob, {}) == 300
    assert col._stall_cap(prob, {"max_iter": 300}) is None
    assert col._stall_cap(prob, {"ipopt.max_iter": 200}) is None
    assert col._stall_cap(_held_out_energy_pair(dem, (15884.0, 2866.7), (18195.9, 3144.1),
                                                max_iter=250), {}) is None
    plane = prob.replace(terrain=Plane(0.1))
    assert col._stall_cap(plane, {}) is None
    monkeypatch.setattr(col, "DEM_STALL_ITER", None)
    assert col._stall_cap(prob, {}) is None


@pytest.mark.slow
@pytest.mark.skipif(not os.environ.get("TRACKOPT_FULL"),
                    reason="one more DEM solve (about 20 s of CPU): run with TRACKOPT_FULL=1")
def test_held_out_energy_route_that_stalled_without_corrections_is_optimal():
    """Held-out pair 12 of ``benchmarks/bench_planner.py --held-out --time-weight 0`` (2.2 km,
    pure energy, 60 intervals, the default lattice seed): without IPOPT's second-order
    corrections (``transcription.DEM_IPOPT``) its first solve took 562 iterations to an optimum
    that broke traction between the points, and the refinements (120, 240 intervals) did too:
    no answer in 120 s of CPU. With ``DEM_STALL_ITER`` the first solve stops at 450 and is
    solved again from the seed with the corrections: optimal at 60 intervals, 85.19 MJ
    (tolerance 0.5 %: another local optimum would show as a larger change)."""
    dem = ElevationGrid.jacksboro(window=(14500.0, 18500.0, 2500.0, 6500.0))
    prob = _held_out_energy_pair(dem, (17972.130766804094, 5363.548395642939),
                                 (15958.655535668366, 6288.298119029652))
    res = t.solve(prob)
    assert res.status == "optimal", res.message
    assert res.energy == pytest.approx(85.19e6, rel=5e-3)
    assert res.stats.get("stalled") is not None
    assert [h.then for h in res.refinements] == ["restarted", None]
