"""The automatic multi-start rule (``SolverOptions.starts = "auto"``,
``trackopt.solvers.multistart.auto_starts``): its decisions on shipped, turning and traverse
problems (no solve), the validation of ``starts``, the problem-file key, and one short solve."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

import trackopt
from trackopt.io.problem_file import problem_from_dict
from trackopt.problem import SolverOptions
from trackopt.solvers import multistart as ms

ROOT = Path(__file__).resolve().parents[1]


def _spec(start_yaw, goal, goal_yaw=None, **solver):
    """A plane problem file dict: from (0, 0) heading ``start_yaw`` deg to ``goal`` (x, y)."""
    g = {"x": goal[0], "y": goal[1], "speed": 1.0}
    if goal_yaw is not None:
        g["yaw_deg"] = goal_yaw
    return {"vehicle": {"preset": "tang2017"}, "soil": {"preset": "dry_sand"},
            "terrain": {"type": "plane", "slope_deg": 12.0, "uphill_deg": 90.0},
            "start": {"x": 0.0, "y": 0.0, "yaw_deg": start_yaw, "speed": 1.0}, "goal": g,
            "objective": {"type": "energy"},
            "limits": {"traction_margin": 0.9, "max_speed": 1.5},
            "solver": {"intervals": 40, **solver}}


def test_heading_change_and_turning_share_are_the_geometry():
    straight = problem_from_dict(_spec(0.0, (100.0, 0.0), 0.0))
    assert ms.heading_change(straight) == pytest.approx(0.0)
    assert ms.turning_share(straight) == pytest.approx(0.0)
    uturn = trackopt.load_problem(ROOT / "problems" / "uturn_20deg.toml")
    assert ms.heading_change(uturn) == pytest.approx(math.pi)
    b = uturn.vehicle.tread
    assert ms.turning_share(uturn) == pytest.approx(math.pi * b / 20.0)
    # a free goal yaw counts the start's turn only; the wrap takes the short way round
    free = problem_from_dict(_spec(170.0, (0.0, -30.0)))
    assert ms.heading_change(free) == pytest.approx(math.radians(100.0))
    # a tighter curvature cap makes the same turn a larger share
    tight = problem_from_dict({**_spec(0.0, (0.0, -20.0), 180.0),
                               "limits": {"traction_margin": 0.9, "max_speed": 1.5,
                                          "max_curvature": 0.1}})
    assert ms.turning_share(tight) == pytest.approx(math.pi / (0.1 * 20.0))


@pytest.mark.parametrize("name, k", [
    ("gentle_climb", 1), ("side_slope_traverse", 1), ("plane_obstacles", 1),
    ("steep_climb_switchback", 1), ("steep_climb_min_time", 1), ("uturn_20deg", ms.AUTO_TURN_STARTS)])
def test_auto_starts_on_the_shipped_plane_problems(name, k):
    assert ms.auto_starts(trackopt.load_problem(ROOT / "problems" / f"{name}.toml")) == k


@pytest.mark.parametrize("start_yaw, goal, goal_yaw, k", [
    (0.0, (0.0, -12.0), 180.0, ms.AUTO_TURN_STARTS),     # a tight U-turn
    (90.0, (-25.0, 25.0), 180.0, ms.AUTO_TURN_STARTS),    # a 90-degree turn over 35 m
    (0.0, (120.0, 10.0), None, 1),                        # a traverse, heading at the goal
    (0.0, (120.0, 10.0), 0.0, 1),                         # the same with the goal yaw fixed
    (-30.0, (0.0, 130.0), 120.0, 1),                      # turning 150 deg over 130 m: a traverse
])
def test_auto_starts_on_turns_and_traverses(start_yaw, goal, goal_yaw, k):
    assert ms.auto_starts(problem_from_dict(_spec(start_yaw, goal, goal_yaw))) == k


def test_auto_starts_is_one_for_minimum_time():
    spec = _spec(0.0, (0.0, -12.0), 180.0)
    assert ms.auto_starts(problem_from_dict(spec)) == ms.AUTO_TURN_STARTS
    spec["objective"] = {"type": "time"}
    assert ms.auto_starts(problem_from_dict(spec)) == 1


def test_starts_accepts_auto_and_names_what_is_accepted():
    assert SolverOptions(starts="auto").starts == "auto"
    assert SolverOptions(starts=4).starts == 4
    p = problem_from_dict(_spec(0.0, (0.0, -20.0), 180.0, starts="auto"))
    assert p.solver.starts == "auto"
    for bad in ("many", "Auto", 2.0, True, None):
        with pytest.raises(ValueError, match=r'solver.starts must be an integer in \[1, 16\] or "auto"'):
            SolverOptions(starts=bad)
    for bad in (0, 17):
        with pytest.raises(ValueError, match=rf"solver.starts = {bad} is out of range"):
            SolverOptions(starts=bad)
    with pytest.raises(ValueError, match='solver.starts must be an integer or "auto"'):
        problem_from_dict(_spec(0.0, (0.0, -20.0), 180.0, starts="many"))


def test_auto_solve_runs_the_rule_s_starts(monkeypatch):
    """The one multi-start solve of this file: a U-turn at 20 intervals with "auto" runs
    AUTO_TURN_STARTS starts (2 here, to keep it short) and keeps the best."""
    monkeypatch.setattr(ms, "AUTO_TURN_STARTS", 2)
    p = problem_from_dict(_spec(0.0, (0.0, -20.0), 180.0, starts="auto", intervals=20))
    r = trackopt.solve(p)
    starts = r.stats["starts"]
    assert len(starts) == 2
    ok = [s["objective"] for s in starts if s["status"] == "optimal"]
    assert r.status == "optimal" and r.energy == pytest.approx(min(ok))
