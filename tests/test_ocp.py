"""The traverse OCP against independent answers: the analytic energy of a straight climb, Rowe &
Ross's critical heading (closed form at h = 0, a root of the model with load transfer), the
ordering of minimum-time and minimum-energy optima, a re-check of every optimum on a 5x finer
grid, and hopeless problems refused before solving."""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

import trackopt
from trackopt.models.terramechanics import thrust
from trackopt.problem import Goal, Limits, Objective, Pose, Problem, SolverOptions
from trackopt.solvers import Collocation, InitialGuess, critical_heading, default_guess, solve
from trackopt.solvers.feasibility import closed_form_critical_heading
from trackopt.solvers.guess import _leg_yaw

ROOT = Path(__file__).resolve().parents[1]
TANG, SAND = trackopt.vehicles["tang2017"], trackopt.soils["dry_sand"]
#: Intervals used in tests (small, to keep the suite lean; the shipped files use more).
TEST_INTERVALS = {"gentle_climb": 30, "side_slope_traverse": 30, "uturn_20deg": 60,
                  "steep_climb_switchback": 60, "steep_climb_min_time": 60}


def solved(name: str, cg_height: float | None = None):
    """(problem, result) of a shipped problem at the test's interval count; solved once."""
    return _solved(name, cg_height)


@functools.lru_cache(maxsize=None)
def _solved(name, cg_height):
    p = trackopt.load_problem(ROOT / "problems" / f"{name}.toml")
    p = p.with_options(intervals=TEST_INTERVALS[name])
    if cg_height is not None:
        p = p.replace(vehicle=p.vehicle.replace(cg_height=cg_height))
    return p, solve(p)


def analytic_climb_energy(vehicle, soil, slope, planar_length):
    """Energy of a steady straight climb of the fall line, J, from the terramechanics primitives
    only: D * sum_sides F / (1 - i), F = G/2 (f_r cos(alpha) + sin(alpha)) per track (no load
    transfer on the fall line), slip i from a Brent root of the thrust-slip law, D the surface
    length."""
    G = vehicle.weight
    F = 0.5 * G * (soil.rolling_f0 * math.cos(slope) + math.sin(slope))
    W = 0.5 * G * math.cos(slope)
    i = brentq(lambda s: thrust(soil, s, W, vehicle.contact_length, vehicle.track_width) - F,
               1e-12, 1.0)
    return planar_length / math.cos(slope) * 2 * F / (1 - i)


def test_gentle_climb_is_straight_and_matches_the_analytic_energy():
    p, r = solved("gentle_climb")
    assert r.status == "optimal", r.message
    tr = r.trajectory
    assert np.max(np.abs(tr["x"])) < 1e-3                     # straight up the fall line
    assert np.max(np.abs(np.degrees(tr["heading"]))) < 0.1
    ref = analytic_climb_energy(p.vehicle, p.soil, p.terrain.slope_angle, 100.0)
    assert r.energy == pytest.approx(ref, rel=0.01)
    # the energy slack is exact: the NLP's quadrature equals the model's energy on a 5x grid
    assert r.stats["energy_fine_grid"] == pytest.approx(r.energy, rel=1e-3)


@pytest.mark.parametrize("slope_deg", [21.0, 25.0, 28.0])
def test_critical_heading_without_load_transfer_is_rowe_ross_closed_form(slope_deg):
    flat_cg = TANG.replace(cg_height=0.0)
    a = math.radians(slope_deg)
    model = critical_heading(flat_cg, SAND, slope=a, speed=1.0, traction_margin=0.8)
    closed = closed_form_critical_heading(flat_cg, SAND, a, traction_margin=0.8)
    assert model == pytest.approx(closed, abs=1e-8)


@pytest.mark.parametrize("slope_deg", [21.0, 25.0])
def test_load_transfer_moves_the_critical_heading_away_from_the_fall_line(slope_deg):
    a = math.radians(slope_deg)
    with_h = critical_heading(TANG, SAND, slope=a, speed=1.0, traction_margin=0.8)
    without = closed_form_critical_heading(TANG, SAND, a, traction_margin=0.8)
    assert math.degrees(with_h - without) > 10.0   # tens of degrees for h/B = 0.39
    # at psi_c the lighter, uphill-side track is the one that binds
    r = trackopt.steady_state(TANG, SAND, slope=a, heading=with_h, speed=1.0, curvature=0.0)
    assert float(r.W_right) < float(r.W_left)
    assert float(0.8 * r.Fmax_right - r.F_right) == pytest.approx(0.0, abs=1e-6 * TANG.weight)


def test_default_guess_of_the_steep_climb_is_a_switchback():
    p = trackopt.load_problem(ROOT / "problems" / "steep_climb_switchback.toml")
    g = default_guess(p)
    assert "switchback" in g.note
    assert np.ptp(np.degrees(g.yaw)) > 180.0     # the turn swings through the downhill side


@pytest.mark.slow
@pytest.mark.parametrize("cg_height", [None, 0.0], ids=["load-transfer", "h=0"])
def test_steep_climb_is_a_switchback_at_the_critical_heading(cg_height):
    p, r = solved("steep_climb_switchback", cg_height)
    assert r.status == "optimal", r.message
    tr = r.trajectory
    a = p.terrain.slope_angle
    leg = np.abs(tr["curvature"]) < 2e-3
    assert leg.sum() > 0.25 * leg.size
    psi_leg = np.median(np.abs(tr["heading"][leg]))
    psi_c = critical_heading(p, slope=a, speed=float(np.median(tr["speed"][leg])))
    if cg_height == 0.0:
        assert psi_c == pytest.approx(closed_form_critical_heading(p.vehicle, p.soil, a, 0.8), abs=1e-8)
    assert math.degrees(abs(psi_leg - psi_c)) < 2.0
    # legs on both sides of the fall line (a switchback, not one long traverse)
    assert (tr["heading"][leg] > 0).any() and (tr["heading"][leg] < 0).any()
    # leg energy vs G (f_r cos(alpha) D + H); the rest is what the turn costs
    seg = leg[1:] & leg[:-1]
    v = 0.5 * (tr["speed"][1:] + tr["speed"][:-1])
    D = np.sum((v * np.diff(tr["t"]))[seg])
    H = np.sum(np.diff(p.terrain.elevation(tr["x"], tr["y"]))[seg])
    E_leg = np.sum(np.diff(tr["cumulative_energy"])[seg])
    ref = p.vehicle.weight * (p.soil.rolling_f0 * math.cos(a) * D + H)
    assert E_leg == pytest.approx(ref, rel=0.05)       # slip at 0.8 Fmax adds ~2-3 %
    turn_cost = r.energy - E_leg
    assert 0.0 < turn_cost < 0.25 * r.energy
    print(f"psi_c {math.degrees(psi_c):.2f} deg, legs {math.degrees(psi_leg):.2f} deg; "
          f"E_leg/ref - 1 = {E_leg / ref - 1:+.3f}; turns {turn_cost / 1e6:.2f} MJ of "
          f"{r.energy / 1e6:.2f} MJ")


FINE = [pytest.param("gentle_climb", id="gentle_climb"),
        pytest.param("side_slope_traverse", id="side_slope_traverse"),
        pytest.param("uturn_20deg", id="uturn_20deg", marks=pytest.mark.slow),
        pytest.param("steep_climb_switchback", id="steep_climb_switchback", marks=pytest.mark.slow),
        pytest.param("steep_climb_min_time", id="steep_climb_min_time", marks=pytest.mark.slow)]


@pytest.mark.parametrize("name", FINE)
def test_optimum_rechecked_on_a_5x_finer_grid_stays_within_limits(name):
    p, r = solved(name)
    assert r.status == "optimal", r.message
    N, d = r.stats["intervals"], r.stats["degree"]
    assert r.fine["t"].size == N * (5 * d + 1)
    for key, margin in r.fine.items():
        if key.startswith("limit_"):
            assert np.min(margin) >= -1e-3, key
    # and the trajectory meets the goal
    assert r.trajectory["x"][-1] == pytest.approx(p.goal.x, abs=1e-6)
    assert r.trajectory["y"][-1] == pytest.approx(p.goal.y, abs=1e-6)


def _climb(objective, slope_deg=10.0, intervals=20):
    return Problem(TANG, SAND, trackopt.Plane(math.radians(slope_deg)),
                   Pose(0.0, 0.0, math.pi / 2, 1.0), Goal(0.0, 50.0, speed=1.0),
                   objective=Objective(objective), limits=Limits(max_speed=2.0, traction_margin=0.9),
                   solver=SolverOptions(intervals=intervals))


@pytest.mark.parametrize("case", ["gentle", pytest.param("steep", marks=pytest.mark.slow)])
def test_min_time_never_slower_and_min_energy_never_dearer(case):
    if case == "gentle":
        re, rt = solve(_climb("energy")), solve(_climb("time"))
    else:
        re, rt = solved("steep_climb_switchback")[1], solved("steep_climb_min_time")[1]
    assert re.status == rt.status == "optimal"
    assert rt.duration <= re.duration * (1 + 1e-3)
    assert re.energy <= rt.energy * (1 + 1e-3)


def test_weighted_objective_lies_between():
    w = Problem(TANG, SAND, trackopt.Plane(math.radians(10.0)), Pose(0.0, 0.0, math.pi / 2, 1.0),
                Goal(0.0, 50.0, speed=1.0), objective=Objective("weighted", time_weight=2e4),
                limits=Limits(max_speed=2.0, traction_margin=0.9), solver=SolverOptions(intervals=20))
    rw, re, rt = solve(w), solve(_climb("energy")), solve(_climb("time"))
    assert rw.status == "optimal"
    assert rt.duration * (1 - 1e-3) <= rw.duration <= re.duration * (1 + 1e-3)


def test_impossible_climb_is_refused_before_solving():
    p = trackopt.load_problem(ROOT / "problems" / "impossible_climb.toml")
    r = solve(p)
    assert r.status == "infeasible"
    assert r.stats["iterations"] == 0
    assert any(w in r.message for w in ("traction", "side slide", "roll-over"))
    assert "none" in r.message                 # no heading can be held there
    assert len(r.trajectory["t"]) == len(r.trajectory["F_left"]) > 1


def test_start_heading_that_cannot_be_held_is_named():
    p = trackopt.load_problem(ROOT / "problems" / "steep_climb_switchback.toml")
    bad = p.replace(start=Pose(0.0, 0.0, math.pi / 2, 1.0))     # straight up the 25-degree slope
    r = solve(bad)
    assert r.status == "infeasible" and r.stats["iterations"] == 0
    assert "start state" in r.message and "traction" in r.message


def test_climb_no_heading_can_hold_is_refused():
    # 32 deg of dry sand: a descending heading (psi = 123 deg) can be held, no climbing one can
    ter = trackopt.Plane(math.radians(32.0))
    p = Problem(TANG, SAND, ter, Pose(0.0, 0.0, _leg_yaw(ter, 0.0, 0.0, math.radians(123.0)), 0.5),
                Goal(0.0, 30.0), limits=Limits(max_speed=1.0, traction_margin=1.0))
    r = solve(p)
    assert r.status == "infeasible" and r.stats["iterations"] == 0, r.message
    assert "no climbing heading" in r.message
    # each failing limit named with the headings where it fails, and the best heading's miss
    assert "side slide" in r.message and "traction" in r.message and "misses by" in r.message


def test_energy_with_regeneration_is_lower_on_a_descent():
    def descent(regen):
        return Problem(TANG, SAND, trackopt.Plane(math.radians(8.0)), Pose(0.0, 0.0, -math.pi / 2, 1.0),
                       Goal(0.0, -50.0, speed=1.0), objective=Objective("energy", regen_efficiency=regen),
                       limits=Limits(max_speed=1.5), solver=SolverOptions(intervals=20))
    r0, r1 = solve(descent(0.0)), solve(descent(0.6))
    assert r0.status == r1.status == "optimal"
    assert r1.energy < r0.energy


def test_obstacle_and_corridor_are_respected():
    from trackopt.problem import Corridor, Obstacle

    p = Problem(TANG, SAND, trackopt.Plane(math.radians(5.0)), Pose(0.0, 0.0, math.pi / 2, 1.0),
                Goal(0.0, 60.0), limits=Limits(max_speed=2.0, corridor=Corridor(-20, 20, -5, 70),
                                               obstacles=(Obstacle(0.0, 30.0, 5.0),)),
                solver=SolverOptions(intervals=30))
    g = default_guess(p)
    shifted = InitialGuess(t=g.t, x=g.x + 8.0 * np.sin(np.pi * g.t / g.t[-1]), y=g.y, yaw=g.yaw,
                           speed=g.speed, curvature=g.curvature, accel=g.accel, note="bent")
    r = solve(p, guess=shifted, transcription=Collocation(intervals=30))
    assert r.status == "optimal", r.message
    d = np.hypot(r.fine["x"] - 0.0, r.fine["y"] - 30.0)
    assert d.min() >= 5.0 * (1 - 1e-3)
    assert np.all(np.abs(r.fine["x"]) <= 20.0 + 1e-6)
    assert np.min(r.fine["limit_obstacle"]) >= -1e-3 and np.min(r.fine["limit_corridor"]) >= -1e-5


def test_initial_guess_is_validated():
    with pytest.raises(ValueError, match="InitialGuess.x"):
        InitialGuess(t=[0, 1], x=[0, 1, 2], y=[0, 1], yaw=[0, 0], speed=[1, 1], curvature=[0, 0],
                     accel=[0, 0])
    with pytest.raises(ValueError, match="guess"):
        solve(_climb("energy"), guess="straight")


def test_seed_failure_falls_back_to_the_default_guess():
    """A seeding strategy that raises is no proof: every seeded start is tried, then the default
    guess, and the note says so."""
    from trackopt.problem import SeedOptions

    def broken(problem, planner):
        raise RuntimeError("no path")

    p = _climb("energy").replace(seed=SeedOptions())
    r = solve(p, seeder=broken)
    assert r.status == "optimal"
    assert "seed planning failed (RuntimeError: no path)" in r.seed_note
    assert "default guess used" in r.seed_note
    with pytest.raises(ValueError, match="seeder must be callable"):
        solve(p, seeder="lattice")


def test_mesh_refinement_repairs_a_grid_too_coarse_for_the_limits():
    """The switchback at 16 intervals converges but breaks traction between the collocation
    points (5x re-check: -0.0042 G, measured); with ``solver.refine = 1`` the same problem is
    re-solved on 32 intervals from that solution and is optimal within the re-check tolerance."""
    p = trackopt.load_problem(ROOT / "problems" / "steep_climb_switchback.toml")
    coarse = trackopt.solve(p.with_options(intervals=16, refine=0))
    assert coarse.status == "failed" and coarse.stats["fine_grid_failed"], coarse.message
    assert "between the collocation points" in coarse.message
    refined = trackopt.solve(p.with_options(intervals=16, refine=1))
    assert refined.status == "optimal", refined.message
    hist = refined.refinements
    assert [h["intervals"] for h in hist] == [16, 32]
    assert hist[0]["fine_grid_margin"] < -1e-3 <= hist[1]["fine_grid_margin"]
    assert refined.stats["intervals"] == 32
    assert "mesh refinement: 16 (failed" in refined.summary()
    first = refined.stats.get("homotopy", {}).get("solve_time", 0.0)   # the minimum-time stage
    assert refined.stats["solve_time"] == pytest.approx(first + sum(h["solve_time"] for h in hist))


def test_refine_option_is_validated():
    with pytest.raises(ValueError, match=r"solver.refine = 9 is out of range; accepted range \[0, 4\]"):
        SolverOptions(refine=9)


def _geodesic_curvature_of_ocp_path(terrain, kappa, dem_inputs=False):
    """Integrate the OCP's own kinematics (the point function, RK4, V = 1 m/s) at constant
    steering kappa on ``terrain`` and return the geodesic curvature of the 3-D curve it traces,
    by finite differences (rad/m)."""

    from trackopt.solvers.point_functions import LENGTH_SCALE, _point_function, _terrain_inputs

    veh = trackopt.vehicles["tang2017"]
    prob = Problem(veh, trackopt.soils["dry_sand"], terrain, Pose(60.0, 40.0, 0.7, 1.0),
                   Goal(200.0, 150.0), limits=Limits(max_speed=1.0))
    point, _ = _point_function(prob)
    kc = prob.limits.curvature_cap(veh)

    def rhs(z):
        Z = np.array([[z[0]], [z[1]], [z[2]], [1.0]])
        extra = _terrain_inputs(terrain, Z, numeric=True)
        return np.array(point(Z, np.array([[kappa / kc], [0.0]]), np.zeros((2, 1)), *extra)[0]).ravel()[:3]

    z, h, pts = np.array([0.6, 0.4, 0.7]), 0.04, []
    for _ in range(750):             # 30 s at 1 m/s
        pts.append(z.copy())
        k1 = rhs(z); k2 = rhs(z + h / 2 * k1); k3 = rhs(z + h / 2 * k2); k4 = rhs(z + h * k3)  # noqa: E702
        z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    P = np.array(pts)
    X, Y = LENGTH_SCALE * P[:, 0], LENGTH_SCALE * P[:, 1]
    R = np.stack([X, Y, np.asarray(terrain.elevation(X, Y), float)], 1)
    d1 = np.gradient(R, h, axis=0)
    d2 = np.gradient(d1, h, axis=0)
    zx, zy = terrain.gradient(X, Y)
    n = np.stack([-np.asarray(zx), -np.asarray(zy), np.ones(len(X))], 1)
    n /= np.linalg.norm(n, axis=1)[:, None]
    kg = np.einsum("ij,ij->i", d2, np.cross(n, d1)) / np.linalg.norm(d1, axis=1) ** 3
    return kg[5:-5], np.linalg.norm(d1, axis=1)[5:-5]


@pytest.mark.parametrize("kind,kappa", [("hills", 0.0), ("hills", 0.01), ("hills", -0.02),
                                        ("dem", 0.0)])
def test_ocp_kinematics_steer_the_geodesic_curvature_on_curved_ground(kappa, kind):
    """On curved ground the control kappa is the path's geodesic curvature: the curve the OCP's
    kinematics trace at constant kappa bends by exactly kappa on the surface (kappa = 0: a
    geodesic, which curves in the plan), at the commanded surface speed. Without the
    geodesic term of ``geodesic_yaw_rate`` the same check gave kappa_g up to 3.4e-4 rad/m at
    kappa = 0 and -0.0229 at -0.02 on these hills. Tolerance 1e-5 rad/m (finite differences)."""
    from trackopt.terrain import ElevationGrid, Hill, Hills

    hills = Hills((Hill(100.0, 80.0, 30.0, 50.0, 60.0), Hill(160.0, 150.0, -12.0, 45.0)),
                  slope_angle=math.radians(5.0), uphill_direction=math.radians(60.0))
    if kind == "dem":
        xs, ys = np.arange(0.0, 241.0, 2.0), np.arange(0.0, 221.0, 2.0)
        Xg, Yg = np.meshgrid(xs, ys)
        terrain = ElevationGrid(hills.elevation(Xg, Yg), 2.0, 2.0)
    else:
        terrain = hills
    kg, speed = _geodesic_curvature_of_ocp_path(terrain, kappa)
    assert np.max(np.abs(kg - kappa)) < 1e-5
    assert np.max(np.abs(speed - 1.0)) < 1e-6


def test_a_solve_stopped_at_max_iter_is_restarted_from_its_last_iterate():
    """``solver.restart`` (default 1): a solve that stops at the iteration cap is solved again
    from its last iterate on the same grid (a fresh IPOPT escapes the cycling at a fixed barrier
    parameter seen on a Jacksboro benchmark pair); ``stats["refinements"]`` records it."""
    p = _climb("energy").with_options(max_iter=8)
    capped = solve(p.with_options(restart=0))
    assert capped.status == "failed" and capped.stats["return_status"] == "Maximum_Iterations_Exceeded"
    # no restart (the staged pipeline's fallback may add a first try: ``STAGE_FALLBACK``)
    assert all(h["then"] != "restarted" for h in capped.refinements)
    again = solve(p.with_options(max_iter=60, restart=1))          # converges on the first try
    assert "restarted" not in again.stats
    r = solve(p)
    hist = r.refinements
    # with coarse stages (``STAGE_FALLBACK``) a capped first try comes first, then the default
    # pipeline, whose attempts are the ones restarted
    fb = r.stats.get("fallback")
    k = [h["then"] for h in hist].index("fallback") + 1 if fb else 0
    own = hist[k:]
    assert own[0]["then"] == "restarted" and own[0]["status"] == "failed"
    assert all(h["intervals"] == 20 for h in hist)
    assert r.stats["restarted"] == 1 and r.stats["iterations"] <= 8
    assert "then restarted" in r.summary()
    first = r.stats.get("homotopy", {}).get("solve_time", 0.0)        # the minimum-time stage
    tried = fb["solve_time"] if fb else 0.0                            # the first try, all of it
    assert r.stats["solve_time"] == pytest.approx(first + tried + sum(h["solve_time"] for h in own))
    with pytest.raises(ValueError, match=r"solver.restart = 4 is out of range; accepted range \[0, 3\]"):
        p.with_options(restart=4)
