"""The structure's promises, each a regression test of a bug the copies caused: the planners honour
every limit the OCP enforces; a transient result (with its quasi-steady warm start inside) writes
JSON and reads it back; the study table fills its binding-limit column; a relative DEM path in a
problem file resolves against the file's folder; no dead switches are left behind."""

import inspect
import json
import math

import numpy as np
import pytest

import trackopt as t
from trackopt.limits import LIMIT_TEXT, straight_margin
from trackopt.problem import Corridor, Goal, Limits, Objective, Pose, Problem
from trackopt.result import Refinement, Result, Status
from trackopt.terrain import Plane

VEH, SAND = t.vehicles["tang2017"], t.soils["dry_sand"]


def _climb(max_power):
    """A 10-degree fall-line climb of 60 m; at the planners' nominal 1 m/s the fall line needs
    50 kW, 55 degrees off it 33 kW, across the slope 15 kW (tang2017 on dry sand)."""
    return Problem(VEH, SAND, Plane(math.radians(10.0), math.pi / 2), Pose(0.0, 0.0, 0.0, 0.0),
                   Goal(0.0, 60.0),
                   limits=Limits(max_speed=2.0, max_power=max_power,
                                 corridor=Corridor(-60.0, 60.0, -10.0, 70.0)))


def _held(problem, path, speed=1.0):
    """Fraction of the path's points whose heading can be held straight within every limit."""
    ter = problem.terrain
    slope = np.asarray(ter.slope(path.x, path.y), float)
    psi = np.asarray(ter.heading(path.x, path.y, path.yaw), float)
    return float(np.mean(straight_margin(problem, slope, psi, speed)[0] >= 0.0))


def test_the_planner_goes_round_a_power_cap_the_ocp_enforces():
    """A power cap of the problem's limits (not of the vehicle) closes the fall line: the seed
    must climb on holdable headings (it used to go straight up, ignoring the cap)."""
    from trackopt.planners import plan

    free = plan(_climb(None))
    capped_problem = _climb(36e3)
    assert _held(capped_problem, free) < 0.2              # the straight climb breaks the cap
    capped = plan(capped_problem)
    assert _held(capped_problem, capped) > 0.8            # (the rounded corners may not)
    assert capped.length > 1.1 * free.length


def test_the_planner_reports_no_path_when_a_cap_closes_every_heading():
    from trackopt.planners import PlanningError, plan

    with pytest.raises(PlanningError, match="cannot be held|no path|no heading"):
        plan(_climb(10e3))


def test_the_traversability_map_sees_the_rollover_margin():
    """A roll-over margin the problem asks for closes the steep side slopes in the map too."""
    from trackopt.traversability import heading_table

    plain = heading_table(VEH, SAND, max_slope_deg=30.0)
    strict = heading_table(VEH, SAND, max_slope_deg=30.0, limits=Limits(rollover_margin=0.45))
    assert np.mean(strict.straight >= 0) < np.mean(plain.straight >= 0)
    assert "rollover_left" in set(strict.binding_straight.ravel())


def _result(**kw):
    tr = {"t": np.array([0.0, 1.0]), "x": np.array([0.0, 1.0]), "limit_traction_left": np.array([0.5, 0.0])}
    base = dict(status="optimal", message="m", energy=1.0e5, duration=2.0, trajectory=tr,
                stats={"iterations": 3, "return_status": "Solve_Succeeded"},
                binding_limit="traction_left")
    return Result(**{**base, **kw})


def test_a_result_with_a_nested_result_writes_json():
    """A transient result keeps its quasi-steady warm start (a whole Result) in its statistics;
    ``trackopt solve problems/transient_turn_firm.toml --json`` ended in
    ``TypeError: Object of type Result is not JSON serializable``."""
    qs = _result()
    r = _result(stats={"iterations": 3, "quasi_steady": qs})
    d = json.loads(r.to_json())
    assert d["stats"]["quasi_steady"]["status"] == "optimal"
    assert d["stats"]["quasi_steady"]["trajectory"]["x"] == [0.0, 1.0]


def test_result_json_round_trips(tmp_path):
    r = _result(energy=math.nan, seed_path={"planner": "lattice", "x": [0.0, 1.0]},
                seed_note="default guess used",
                refinements=(Refinement(20, "failed", 8, 0.5, -2e-3, "power", "restarted"),
                             Refinement(20, "optimal", 30, 1.5)))
    back = Result.from_json(r.to_json(tmp_path / "r.json"))
    again = Result.from_json(tmp_path / "r.json")
    for b in (back, again):
        assert b.status is Status.OPTIMAL and b.ok
        assert math.isnan(b.energy) and b.duration == r.duration
        assert b.binding_limit == "traction_left" and b.seed_note == r.seed_note
        assert b.seed_path == r.seed_path and b.refinements == r.refinements
        assert all(np.array_equal(b.trajectory[k], v) for k, v in r.trajectory.items())
        assert b.stats == r.stats and b.worst_margin == r.worst_margin
    assert json.loads(r.to_json())["status"] == "optimal"
    assert f"{r.status}" == "optimal" and r.status == "optimal"


def test_the_study_table_fills_the_binding_limit_column():
    """studies/runner.py read ``result.binding_limit``, which did not exist: the column was empty
    in every study table. A minimum-time climb binds traction as it accelerates."""
    from trackopt.solvers import solve
    from trackopt.studies.runner import _result_row

    p = Problem(VEH, SAND, Plane(math.radians(15.0), math.pi / 2), Pose(0.0, 0.0, math.pi / 2, 1.0),
                Goal(0.0, 40.0), objective=Objective("time"),
                limits=Limits(traction_margin=0.8, max_speed=2.0))
    r = solve(p.with_options(intervals=20))
    assert r.status == "optimal", r.message
    row = _result_row(r)
    assert row["binding_limit"] in LIMIT_TEXT
    assert row["binding_limit"] == r.binding_limit


def test_a_relative_dem_path_resolves_against_the_problem_file(tmp_path, monkeypatch):
    """``path = "grid.npz"`` in a problem file names the file beside it, wherever the program
    runs (``terrain_from_spec``'s base_dir was never passed: it resolved against the cwd)."""
    folder = tmp_path / "case"
    folder.mkdir()
    z = np.add.outer(np.linspace(0.0, 5.0, 30), np.zeros(30))
    np.savez(folder / "grid.npz", elevation=z, dx=10.0, dy=10.0)
    (folder / "p.toml").write_text("""
[vehicle]
preset = "tang2017"
[soil]
preset = "dry_sand"
[terrain]
type = "dem"
path = "grid.npz"
[start]
x = 50.0
y = 50.0
yaw_deg = 90.0
[goal]
x = 50.0
y = 150.0
""")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    p = t.load_problem(folder / "p.toml")
    assert p.terrain.bounds[1] == pytest.approx(290.0)


def test_no_dead_switches_are_left():
    """Constants never changed (MAP_THREADS = 1, NODE_CHECKS = True) guarded dead branches; the
    speed argument of limit_terms was unused; Problem.from_dict was unused."""
    from trackopt import limits
    from trackopt.solvers import collocation

    assert not hasattr(collocation, "NODE_CHECKS") and not hasattr(collocation, "MAP_THREADS")
    assert "speed" not in inspect.signature(limits.limit_terms).parameters
    assert not hasattr(Problem, "from_dict")


def test_limits_api_one_critical_heading_for_tables_and_solvers():
    """The vectorised critical heading (maps) and the scalar one (solvers, guesses) are one
    function; the box margins and the energy rate follow their definitions."""
    from trackopt.limits import (box_margins, critical_heading, critical_headings, energy_rate,
                                 limit_set)
    from trackopt.problem import Objective

    ls = limit_set(VEH, SAND, Limits(traction_margin=0.8))
    slopes = np.radians([5.0, 22.0, 25.0, 60.0])
    many = critical_headings(ls, slopes, 1.0)
    one = [critical_heading(ls, slope=a, speed=1.0) for a in slopes]
    assert many[0] == 0.0 and one[0] == 0.0
    assert one[1] == many[1] and one[2] == many[2] and 0 < many[1] < many[2] < math.pi / 2
    assert one[3] is None
    b = box_margins(ls, [0.0, 5.0], [0.0, 0.5 / VEH.tread], [1.0, -2.0])
    assert b["speed"].tolist() == [0.0, 0.5] and b["curvature_cap"].tolist() == [1.0, 0.5]
    assert b["accel"].tolist() == [0.5, 0.0]
    obj = Objective(drive_efficiency=0.8, regen_efficiency=0.5)
    assert energy_rate(obj, 800.0, -400.0) == pytest.approx(1000.0 - 200.0)
    shared = Objective(drive_efficiency=0.8, regen_efficiency=0.5, power_sharing=True)
    assert energy_rate(shared, 800.0, -400.0) == pytest.approx(500.0)
