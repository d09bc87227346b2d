"""``guess.turn_drive_turn_guess`` and ``default_guess``'s use of it (``TURN_DRIVE_TURN``): a
turn to the side whose headings can be held, a straight line, a turn to the goal pose; tried
when the Hermite curve's headings cannot all be held, before a switchback."""

from __future__ import annotations

import math

import numpy as np
import pytest

import trackopt
import trackopt.solvers.guess as G
from trackopt.io.problem_file import problem_from_dict
from trackopt.limits import evaluate_states

#: heldout_s2_4 (``bench_heldout.py --seed 2``): headings within 41 deg of the uphill fall line
#: cannot be held; the start heads -113.8 deg from it, the goal lies at bearing +57.3 deg.
S2_4 = {"name": "heldout_s2_4", "vehicle": {"preset": "tang2017"},
        "soil": {"preset": "dry_sandy_loam"},
        "terrain": {"type": "plane", "slope_deg": 18.2, "uphill_deg": 122.0},
        "start": {"x": 0.0, "y": 0.0, "yaw_deg": 8.2, "speed": 1.0},
        "goal": {"x": -139.5, "y": 1.7}, "objective": {"type": "energy"},
        "limits": {"traction_margin": 0.83, "max_speed": 1.2}, "solver": {"intervals": 80}}


def _headings(p, g):
    return np.degrees(np.asarray(p.terrain.heading(g.x, g.y, g.yaw), float))


def test_it_turns_through_the_side_that_can_be_held_and_reaches_the_goal():
    p = problem_from_dict(S2_4)
    g = G.turn_drive_turn_guess(p)
    assert g is not None and g.note.startswith("turn-drive-turn")
    assert (g.x[0], g.y[0]) == pytest.approx((0.0, 0.0))
    assert (g.x[-1], g.y[-1]) == pytest.approx((-139.5, 1.7), abs=1e-6)
    psi = _headings(p, g)
    assert np.all(np.abs(psi) >= 41.0)            # never through the uphill band
    assert np.any(np.abs(psi) > 170.0)            # but through the downhill side
    _, _, _, m = evaluate_states(p, g.x, g.y, g.yaw, g.speed, 0.0, 0.0)
    assert np.min(np.stack(list(m.values()))) >= 0
    # the Hermite curve turns the short way, through the uphill band
    h = G.hermite_guess(p)
    assert np.any(np.abs(_headings(p, h)) < 41.0)
    assert G.default_guess(p).note == g.note


def test_a_fixed_goal_yaw_is_reached():
    spec = {**S2_4, "goal": {"x": -139.5, "y": 1.7, "yaw_deg": 150.0}}
    p = problem_from_dict(spec)
    g = G.turn_drive_turn_guess(p)
    assert g is not None
    assert math.remainder(float(g.yaw[-1]) - math.radians(150.0), 2 * math.pi) == pytest.approx(
        0.0, abs=0.05)
    assert (g.x[-1], g.y[-1]) == pytest.approx((-139.5, 1.7), abs=1e-6)


def test_default_guess_is_unchanged_where_the_hermite_holds_or_a_switchback_is_needed():
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / "problems"
    sw = trackopt.load_problem(root / "steep_climb_switchback.toml")
    assert G.default_guess(sw).note.startswith("switchback")    # no straight climb holds
    gentle = trackopt.load_problem(root / "gentle_climb.toml")
    assert G.default_guess(gentle).note.startswith("cubic Hermite")


def test_it_can_be_switched_off(monkeypatch):
    monkeypatch.setattr(G, "TURN_DRIVE_TURN", False)
    assert G.default_guess(problem_from_dict(S2_4)).note.startswith("switchback")
