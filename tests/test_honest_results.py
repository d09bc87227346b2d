"""Honest answers: "infeasible" only when proven before solving, "failed" with what was tried,
the likely culprits and what to try; "optimal within tolerance" with its number; a result that is
not optimal carries its last iterate marked as such, with nothing no physical state can have, and
no NaN or inf in its JSON, CSV or summary."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

import trackopt
from trackopt.result import Result, Status
from trackopt.solvers import postprocess
from trackopt.solvers.postprocess import QUASI_STEADY, _limits_of, _status, plausible
from trackopt.studies.runner import _result_row

ROOT = Path(__file__).resolve().parents[1]


def _no_nonfinite_text(text: str):
    for word in ("NaN", "nan", "Infinity", "inf "):
        assert word not in text, word


@pytest.fixture(scope="module")
def uturn_tight_curvature():
    """The 20-degree U-turn with a curvature cap of 1e-6 1/m (a 1000 km radius), cut short."""
    p = trackopt.load_problem(ROOT / "problems" / "uturn_20deg.toml")
    p = p.replace(limits=dataclasses.replace(p.limits, max_curvature=1e-6))
    return p.with_options(intervals=12, max_iter=40, restart=0)


def test_a_failed_solve_is_failed_names_curvature_and_says_what_to_try(uturn_tight_curvature):
    r = trackopt.solve(uturn_tight_curvature)
    assert r.status == "failed"
    assert "curvature cap" in r.message and "1e-06" in r.message
    assert "try:" in r.message and "12 intervals (start: " in r.message
    assert r.trajectory_kind == "last iterate" and math.isnan(r.energy)
    assert "last iterate (not a solution)" in r.summary()
    _no_nonfinite_text(r.summary())
    # no duration either: the last iterate's is diagnosis, kept in stats and the summary, never
    # a study table's answer (a failed case once listed 15,095 s there)
    assert math.isnan(r.duration) and r.stats["duration_last_iterate"] > 0.0
    assert f"duration {r.stats['duration_last_iterate']:.4g} s" in r.summary()
    row = _result_row(r)
    assert row["status"] == "failed" and row["energy"] is None and row["duration"] is None


def test_ipopt_infeasibility_is_no_proof(uturn_tight_curvature):
    """IPOPT's Infeasible_Problem_Detected is a local answer: reported "failed", saying so."""
    r = trackopt.solve(uturn_tight_curvature)
    stats = dict(r.stats, return_status="Infeasible_Problem_Detected")
    lims = _limits_of(r.trajectory)
    status, msg, _ = _status(uturn_tight_curvature, stats, lims, r.trajectory, lims, r.trajectory,
                             QUASI_STEADY)
    assert status == Status.FAILED
    assert "not a proof" in msg and "curvature cap" in msg


def test_infeasible_only_from_a_pre_check():
    r = trackopt.solve(trackopt.load_problem(ROOT / "problems" / "impossible_climb.toml"))
    assert r.status == "infeasible" and r.stats["iterations"] == 0
    assert "traction" in r.message and "(0, 0) m" in r.message     # the limit and the place
    assert r.trajectory_kind == "initial guess"


def test_optimal_within_tolerance_says_so_with_the_number():
    p = trackopt.load_problem(ROOT / "problems" / "gentle_climb.toml").with_options(intervals=10)
    r = trackopt.solve(p)
    assert r.status == "optimal" and not r.within_tolerance
    stats = dict(r.stats, return_status="Solve_Succeeded")
    lims = _limits_of(r.trajectory)
    fine = {k: v.copy() for k, v in lims.items()}
    name = next(iter(fine))
    fine[name][3] = -0.00018
    status, msg, _ = _status(p, stats, lims, r.trajectory, fine, r.trajectory, QUASI_STEADY)
    assert status == Status.OPTIMAL
    assert "within tolerance" in msg and "0.00018" in msg
    # the typed field survives the JSON round trip and labels the summary
    tol = r.replace(message=msg, fine_grid_margin=-0.00018)
    back = Result.from_json(tol.to_json())
    assert back.within_tolerance and back.fine_grid_margin == pytest.approx(-0.00018)
    assert back.summary().startswith("status: optimal within tolerance")


def test_a_last_iterate_holds_no_absurd_numbers(tmp_path):
    """The numbers impossible_climb.json once held (slip 7.8e6, power 9.9e17 W, energy 2.9e20
    J) are omitted: None in JSON, empty in CSV, with what was omitted listed."""
    n = 6
    tr = {k: np.linspace(0.0, 1.0, n) for k in ("t", "x", "y", "speed")}
    tr.update(slip_left=np.array([0.01, 0.02, 7.8e6, 0.03, 0.02, 0.01]), slip_right=np.full(n, 0.01),
              power_left=np.array([1e3, 2e3, 9.9e17, 1e3, 1e3, 1e3]), power_right=np.full(n, 1e3),
              sprocket_speed_left=np.array([1.0, 1.0, 1e7, 1.0, 1.0, 1.0]),
              sprocket_speed_right=np.ones(n), cumulative_energy=np.array([0, 1, 2.9e20, 3, 4, 5.0]),
              limit_traction_left=np.array([0.1, 0.1, np.inf, 0.1, 0.1, 0.1]))
    clean, omitted = plausible(tr)
    assert np.isnan(clean["slip_left"][2]) and np.isnan(clean["power_left"][2])
    assert np.all(np.isnan(clean["cumulative_energy"][2:])) and clean["cumulative_energy"][1] == 1
    assert omitted["slip_left"] == 1 and omitted["cumulative_energy"] == 4
    r = Result(status="failed", message="m", energy=math.nan, duration=10.0, trajectory=clean,
               trajectory_kind="last iterate")
    text = r.to_json()
    _no_nonfinite_text(text)
    vals = [v for arr in json.loads(text)["trajectory"].values() for v in arr if v is not None]
    assert max(abs(v) for v in vals) < 1e6
    r.to_csv(tmp_path / "t.csv")
    _no_nonfinite_text((tmp_path / "t.csv").read_text())
    assert Result.from_json(text).trajectory_kind == "last iterate"


def test_impossible_climb_json_has_no_absurd_numbers():
    r = trackopt.solve(trackopt.load_problem(ROOT / "problems" / "impossible_climb.toml"))
    d = json.loads(r.to_json())
    vals = [v for arr in d["trajectory"].values() for v in arr if v is not None]
    assert max(abs(v) for v in vals) < 1e9        # forces of a 20 t vehicle: ~1e5 N
    assert d["energy"] is None and d["stats"]["omitted"]
    _no_nonfinite_text(r.summary())


def test_messages_print_no_inf():
    assert postprocess._num(math.inf) == "unbounded" and postprocess._num(0.5) == "0.5"


def test_worst_passes_over_nan_points_and_says_when_nothing_evaluates():
    """``limits.worst`` takes the smallest margin among the points where it is a number (a NaN at
    one point no longer hides a limit's broken points), and (None, nan, -1) when every margin is
    NaN; a last iterate whose margins are all NaN is then a "failed" result that says so, not a
    KeyError."""
    from trackopt.limits import worst

    nan = float("nan")
    assert worst({"traction": np.array([nan, 0.3, -0.1]), "roll": np.array([0.2])}) == \
        ("traction", -0.1, 2)
    name, val, i = worst({"traction": np.array([nan, nan]), "roll": np.array([nan])})
    assert name is None and math.isnan(val) and i == -1
    assert worst({}) == (None, math.inf, -1)
    m = {"traction": np.array([nan, nan])}
    status, msg, binding = _status(None, {"return_status": "Restoration_Failed", "iterations": 7,
                                          "intervals": 20}, m, {}, m, {}, QUASI_STEADY)
    assert status == "failed" and binding is None
    assert "no limit can be evaluated" in msg and "7 iterations" in msg
