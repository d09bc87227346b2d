"""A study case whose cold solve fails is solved once more from the lattice seed
(``runner.STUDY_RETRY_SEED``), that answer kept when optimal, both attempts in the row's
``stages`` and ``iterations_all``; an optimal case, a seeded problem or a switched-off retry is
untouched. The solves are stand-ins (the real case, clay 10 deg of the shipped study, costs a
minute: failed cold in 4562 iterations, optimal from the lattice seed in 659)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _problems import STUDY_BASE

import trackopt.pipeline
import trackopt.planners
from trackopt.result import Result
from trackopt.studies import runner


def _result(status, iterations):
    tr = {f: np.linspace(0.0, 1.0, 5) for f in ("t", "x", "y", "yaw", "speed", "curvature", "accel")}
    ok = status == "optimal"
    return Result(status=status, message=f"{status} stand-in", energy=1.0 if ok else math.nan,
                  duration=2.0 if ok else math.nan, trajectory=tr,
                  stats=dict(iterations=iterations, intervals=16, solve_time=0.1))


class _Path:
    def to_dict(self):
        return {"planner": "lattice"}


@pytest.fixture
def stand_ins(monkeypatch):
    calls = []

    def solve(problem, guess=None, transcription=None, seeder=None):
        calls.append("seeded" if guess is not None else "cold")
        return _result(answers[len(calls) - 1], 100 * len(calls))

    def plan_and_seed(problem, planner=None):
        calls.append(f"plan {planner}")
        from trackopt.solvers.guess import hermite_guess

        return _Path(), hermite_guess(problem)

    answers = []
    monkeypatch.setattr(trackopt.pipeline, "solve", solve)
    monkeypatch.setattr(trackopt.planners, "plan_and_seed", plan_and_seed)
    return calls, answers


def test_a_failed_cold_case_is_solved_from_the_lattice_seed(stand_ins):
    calls, answers = stand_ins
    # the planner is not a solve: answers are consumed by the solves only
    answers += ["failed", "-", "optimal"]
    row = runner.run_case(dict(STUDY_BASE))["row"]
    assert calls == ["cold", "plan lattice", "seeded"]
    assert row["status"] == "optimal" and row["iterations_all"] == 100 + 300
    assert row["stages"].startswith("cold: ") and "|| lattice seed: " in row["stages"]
    assert row["solve_time"] == pytest.approx(0.2)     # both solves' (0.1 s each)


def test_a_seed_that_fails_too_keeps_the_first_answer_and_says_so(stand_ins):
    calls, answers = stand_ins
    answers += ["failed", "-", "failed"]
    row = runner.run_case(dict(STUDY_BASE))["row"]
    assert row["status"] == "failed" and "from the lattice seed too: failed" in row["message"]
    assert row["iterations_all"] == 400 and row["solve_time"] == pytest.approx(0.2)


@pytest.mark.parametrize("case", ["optimal", "seeded", "off"])
def test_no_retry_when_solved_seeded_or_switched_off(stand_ins, monkeypatch, case):
    calls, answers = stand_ins
    spec = dict(STUDY_BASE)
    answers += ["optimal" if case == "optimal" else "failed"]
    if case == "seeded":
        spec["seed"] = {"planner": "lattice"}
    if case == "off":
        monkeypatch.setattr(runner, "STUDY_RETRY_SEED", None)
    runner.run_case(spec)
    assert calls == ["cold"]
