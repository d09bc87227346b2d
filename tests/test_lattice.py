"""The lattice planner (``plan(..., planner="lattice")``): a global search of the OMPL
planners' cost model; valid, deterministic, cheaper than RRT*'s seed, clear errors."""

import math

import numpy as np
import pytest

import trackopt as t
from trackopt.planners import PlanningError, plan, seed
from trackopt.terrain import ElevationGrid, Plane
from trackopt.traversability import traversability_map

VEH = t.vehicles["tang2017"]
SAND = t.soils["sandy_loam"]


@pytest.fixture(scope="module")
def dem():
    return ElevationGrid.jacksboro(window=(14500, 18500, 2500, 6500))


def _ridge(dem, planner, **kw):
    return plan(terrain=dem, vehicle=VEH, soil=SAND, start=(14900, 4700, 0.0), goal=(17800, 4700),
                rng_seed=3, iterations=300, turning_radius=100.0, planner=planner, **kw)


def test_vectorised_lookup_equals_the_scalar_one(dem):
    tm = traversability_map(dem, VEH, SAND, bounds=(15000, 17000, 3000, 5000))
    rng = np.random.default_rng(1)
    x, y = rng.uniform(14900, 17100, 200), rng.uniform(2900, 5100, 200)   # some outside: clamped
    yaw = rng.uniform(-10, 10, 200)
    for name, scalar in (("straight", tm.margin_at), ("cost", tm.cost_at), ("turn", tm.turn_margin_at)):
        vec = tm.values_at(name, x, y, yaw)
        ref = np.array([scalar(*p) for p in zip(x, y, yaw)])
        assert vec == pytest.approx(ref, rel=1e-6, abs=1e-9 * np.max(np.abs(ref)))


def test_lattice_path_joins_start_and_goal_and_is_cheaper_than_rrtstar(dem):
    """The same cost model searched globally: never dearer than the RRT* seed's shortcut path on
    this ridge route (both costed by the half-cell integral of the planning cost)."""
    lat, rrt = _ridge(dem, "lattice"), _ridge(dem, "rrtstar")
    assert (lat.x[0], lat.y[0]) == pytest.approx((14900, 4700), abs=1e-9)
    assert (lat.x[-1], lat.y[-1]) == pytest.approx((17800, 4700), abs=1e-9)
    assert lat.space == "lattice" and lat.exact and np.all(dem.contains(lat.x, lat.y))
    assert lat.cost <= rrt.cost
    assert lat.cost <= lat.raw_cost * 1.01        # the shortcut keeps (about) the lattice cost
    again = _ridge(dem, "lattice")
    assert np.array_equal(again.x, lat.x) and again.cost == lat.cost


def test_lattice_seed_is_a_smooth_time_parametrised_guess(dem):
    from trackopt.problem import Goal, Limits, Pose, Problem

    prob = Problem(vehicle=VEH, soil=SAND, terrain=dem, start=Pose(14900.0, 4700.0, 0.0, 1.0),
                   goal=Goal(17800.0, 4700.0), limits=Limits(max_speed=2.0, max_curvature=0.02))
    g = seed(prob, _ridge(dem, "lattice"))
    assert g.t[0] == 0.0 and np.all(np.diff(g.t) > 0) and "lattice seed" in g.note
    # corner cutting: no step in the heading larger than 20 degrees between half-cell samples
    assert np.max(np.abs(np.diff(g.yaw))) < math.radians(20.0)


def test_lattice_on_a_steep_plane_zigzags_at_the_critical_heading():
    """25-degree dry-sand plane, goal almost straight uphill: the lattice path's straight legs
    hold |psi| >= psi_c (a switchback with legs on both sides of the fall line)."""
    from trackopt.traversability import heading_table

    plane = Plane(math.radians(25.0))
    p = plan(terrain=plane, vehicle=VEH, soil=t.soils["dry_sand"], start=(0.0, 0.0, math.radians(152.0)),
             goal=(-15.0, 40.0), bounds=(-50, 50, -10, 70), traction_margin=0.8, turning_radius=3.0,
             speed=1.0, planner="lattice")
    psi_c = math.degrees(float(heading_table(VEH, t.soils["dry_sand"], speed=1.0, min_radius=3.0,
                                             traction_margin=0.8).psi_c(math.radians(25.0))))
    psi = np.degrees(plane.heading(p.x, p.y, p.yaw))
    # away from the rounded corners (where the heading swings through the downhill side)
    held = np.abs(psi) >= psi_c - 1.0
    assert held.mean() > 0.7
    assert psi.min() < -psi_c + 1.0 and psi.max() > psi_c - 1.0    # legs on both sides
    assert abs(90.0 - math.degrees(math.atan2(40.0, -15.0))) < psi_c   # the direct line is too steep


def test_lattice_keeps_out_of_obstacles():
    obstacles = [(25.0, 0.0, 8.0), (50.0, 5.0, 6.0)]
    p = plan(terrain=Plane(math.radians(5.0)), vehicle=VEH, soil=SAND, start=(0.0, 0.0, 0.0),
             goal=(80.0, 0.0), bounds=(-10, 90, -40, 40), obstacles=obstacles, planner="lattice",
             turning_radius=5.0)
    for ox, oy, r in obstacles:
        # corner cutting may graze an obstacle by a fraction of a cell (100 m / 120 cells here)
        assert np.min(np.hypot(p.x - ox, p.y - oy)) >= r - 0.5


def test_no_lattice_path_is_a_clear_error():
    ring = [(40.0 + 12.0 * math.cos(a), 12.0 * math.sin(a), 4.0)
            for a in np.linspace(0, 2 * math.pi, 24, endpoint=False)]
    with pytest.raises(PlanningError, match="lattice: no path"):
        plan(terrain=Plane(0.0), vehicle=VEH, soil=SAND, start=(0.0, 0.0, 0.0), goal=(40.0, 0.0),
             bounds=(-10, 60, -30, 30), obstacles=ring, planner="lattice", turning_radius=5.0)


def test_problem_files_accept_the_lattice_planner():
    from trackopt.problem import SeedOptions

    assert SeedOptions("lattice").planner == "lattice"
    with pytest.raises(ValueError, match="lattice"):
        SeedOptions("astar")


def test_problem_files_accept_exactly_the_planners_plan_runs():
    """``[seed] planner`` is validated against ``SEED_PLANNERS`` (the problem layer does not
    import OMPL); every name there must be one ``plan`` runs (an "lbtrrt" once passed the check
    and then failed inside the planner)."""
    from trackopt.planners import PLANNERS
    from trackopt.problem import SEED_PLANNERS

    assert set(SEED_PLANNERS) == set(PLANNERS)


def test_a_large_window_is_searched_on_every_kth_cell(dem, monkeypatch):
    """Beyond MAX_CELLS cells the lattice takes every k-th cell as a node (the whole Jacksboro
    DEM has 139 k cells: 35 M edges at full resolution); the path still joins start and goal,
    and on the ridge route it costs within 10 % of the full-resolution one."""
    import trackopt.planners.lattice as lat

    full = _ridge(dem, "lattice")
    monkeypatch.setattr(lat, "MAX_CELLS", 300)        # 2520 cells -> every 3rd
    coarse = _ridge(dem, "lattice")
    assert (coarse.x[-1], coarse.y[-1]) == pytest.approx((17800, 4700), abs=1e-9)
    assert not np.array_equal(coarse.x, full.x)
    assert full.cost * 0.9 <= coarse.cost <= full.cost * 1.1


def test_shortcut_of_vertices_that_do_not_chain_is_none():
    from trackopt.planners.lattice import _shortcut

    px, py = np.array([0.0, 1.0, 2.0]), np.array([0.0, 0.0, 0.0])
    assert _shortcut(lambda x1, y1, x2, y2: np.full(np.shape(x2), np.inf), px, py) is None
    qx, qy, cost = _shortcut(lambda x1, y1, x2, y2: np.hypot(x2 - x1, y2 - y1), px, py)
    assert qx.tolist() == [0.0, 2.0] and cost == pytest.approx(2.0)


def test_a_lattice_that_finds_no_path_hands_over_to_the_ompl_seed(monkeypatch):
    """The fallback chain also covers planning: when the lattice finds no path, ``solve`` plans
    with RRT* before falling back to the default guess."""
    import trackopt.planners as planners
    from trackopt.problem import Goal, Pose, Problem, SeedOptions, SolverOptions
    from trackopt.pipeline import solve

    real = planners.plan_and_seed

    def no_lattice(problem, **kw):
        if kw.get("planner") == "lattice":
            raise PlanningError("lattice: no path (forced)")
        return real(problem, **kw)

    monkeypatch.setattr(planners, "plan_and_seed", no_lattice)
    prob = Problem(VEH, t.soils["dry_sand"], Plane(math.radians(5.0)), Pose(0.0, 0.0, math.pi / 2, 1.0),
                   Goal(20.0, 60.0), solver=SolverOptions(intervals=20), seed=SeedOptions("lattice"))
    res = solve(prob)
    assert res.status == "optimal", res.message
    assert "OMPL rrtstar" in res.stats["initial_guess"]
    assert "the lattice seed could not be made" in res.seed_note
    assert res.seed_path["planner"] == "rrtstar"
