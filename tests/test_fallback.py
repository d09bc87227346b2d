"""The staged solve's fallback (``Collocation._staged``) spends no iterations it need not:
a fallback that would repeat the first try's solves is not run (``FALLBACK_SKIP_REPEAT``), a
failed fallback is not refined (``FALLBACK_REFINE``), and the failed Result's message says what
was tried with the iterations of every stage (``trackopt.solvers.iterations``)."""

from __future__ import annotations

import math

import pytest
from _problems import curved_traverse

import trackopt
import trackopt.solvers.collocation as C
from trackopt import Goal, Limits, Pose, Problem, SolverOptions
from trackopt.problem import Corridor
from trackopt.solvers.iterations import account


def _boxed_sprint(intervals=16):
    """1 -> 1.8 m/s over 12 m at 0.05 m/s^2 inside a 3 m wide corridor: infeasible (the
    speed-up needs 24 m), which the pre-screen does not see and IPOPT finds out locally."""
    return Problem(trackopt.vehicles["tang2017"], trackopt.soils["dry_sand"],
                   trackopt.Plane(math.radians(10.0)), Pose(0.0, 0.0, 0.0, 0.2),
                   Goal(12.0, 0.0, yaw=0.0, speed=1.8),
                   limits=Limits(max_speed=2.0, max_accel=0.05,
                                 corridor=Corridor(-1.0, 13.0, -1.5, 1.5)),
                   solver=SolverOptions(intervals=intervals))


def test_a_fallback_that_would_repeat_the_first_try_is_not_run(monkeypatch):
    """The first try's minimum-time stage (on the problem's 16 intervals: the fallback's own
    stage) does not converge and its solve ends infeasible before its cap: the fallback would
    repeat both, so the first try's answer stands and the message says why."""
    r = trackopt.solve(_boxed_sprint())
    assert r.status == "failed" and r.stats["return_status"] == "Infeasible_Problem_Detected"
    assert "fallback" not in r.stats
    its, text = account(r)
    assert its == r.stats["homotopy"]["iterations"] + r.stats["iterations"]
    assert "was not run" in r.message and f"IPOPT iterations {its} in all" in r.message
    # the old way: the same solves twice, to the same answer
    monkeypatch.setattr(C, "FALLBACK_SKIP_REPEAT", False)
    r2 = trackopt.solve(_boxed_sprint())
    assert r2.status == "failed" and r2.stats["fallback"]
    assert account(r2)[0] == 2 * its - r.stats["iterations"] + r2.refinements[-1].iterations


def test_a_fallback_whose_own_stage_fails_too_stops_there():
    """On 40 intervals the first try's stages run on 20, the fallback's on 40: that stage runs
    (and fails), the rest would repeat the first try's solve, so it stops; both stages and the
    first try's attempts are counted once each."""
    r = trackopt.solve(_boxed_sprint(40))
    fb = r.stats["fallback"]
    assert r.status == "failed" and fb["repeated"] and fb["homotopy"]["intervals"] == 20
    assert r.stats["homotopy"]["intervals"] == 40 and not r.stats["homotopy"]["converged"]
    its, text = account(r)
    assert its == (fb["homotopy"]["iterations"] + r.stats["homotopy"]["iterations"]
                   + sum(a.iterations for a in r.refinements))
    assert text.endswith("| fallback, time %d/40 not converged" % r.stats["homotopy"]["iterations"])
    assert "did not converge either" in r.message


def _small_uturn(n):
    p = curved_traverse(n)
    return p.replace(start=Pose(0.0, 0.0, 0.0, 1.0), goal=Goal(0.0, -12.0, yaw=math.pi, speed=1.0),
                     solver=SolverOptions(intervals=n))


def test_a_failed_fallback_is_not_refined(monkeypatch):
    """On 10 intervals the U-turn's solve breaks a limit between the points and is refined to
    20 (optimal). With the first try capped at 2 iterations the fallback runs; its solve fails
    the 5x finer re-check and is answered at once (``FALLBACK_REFINE`` False), its message
    naming the limit, where, what was tried and the iterations; with ``FALLBACK_REFINE`` it is
    refined as any solve (the price of the rule: a fallback that refinement would rescue)."""
    monkeypatch.setattr(C, "STAGE_FALLBACK_MAX_ITER", 2)
    r = trackopt.solve(_small_uturn(10))
    assert r.status == "failed" and r.stats["fallback"] and r.stats.get("fine_grid_failed")
    assert [a.intervals for a in r.refinements][-1] == 10
    its, text = account(r)
    assert "between the collocation points" in r.message and "at t = " in r.message
    assert "not refined: the fallback failed the 5x finer re-check too" in r.message
    assert f"IPOPT iterations {its} in all: first " in r.message and "| fallback" in text
    monkeypatch.setattr(C, "FALLBACK_REFINE", True)
    r = trackopt.solve(_small_uturn(10))
    assert r.status == "optimal" and r.refinements[-1].intervals == 20


def test_the_held_out_turn_through_the_downhill_side_solves():
    name = "heldout_s2_4"
    """Regression (round 8): heldout_s2_4 (``bench_heldout.py --seed 2``, its spec here: dry sandy loam,
    18.2 deg, 80 intervals, headings within 41 deg of the uphill fall line not holdable) starts
    at -113.8 deg from the fall line and ends 139.5 m away at bearing 57.3 deg: the Hermite
    curve turns through the uphill band and the switchback that replaced it (5 legs, 344 m)
    failed every pipeline (2536 iterations); the turn-drive-turn guess turns through the
    downhill side. Optimal at 9.5627 MJ (the lattice seed's optimum too; 236 iterations)."""
    from trackopt.io.problem_file import problem_from_dict

    spec = {"name": name, "vehicle": {"preset": "tang2017"}, "soil": {"preset": "dry_sandy_loam"},
            "terrain": {"type": "plane", "slope_deg": 18.2, "uphill_deg": 122.0},
            "start": {"x": 0.0, "y": 0.0, "yaw_deg": 8.2, "speed": 1.0},
            "goal": {"x": -139.5, "y": 1.7}, "objective": {"type": "energy"},
            "limits": {"traction_margin": 0.83, "max_speed": 1.2}, "solver": {"intervals": 80}}
    r = trackopt.solve(problem_from_dict(spec))
    assert r.status == "optimal"
    assert "from turn-drive-turn" in r.stats["initial_guess"]
    assert r.energy == pytest.approx(9.5627e6, rel=2e-3)
