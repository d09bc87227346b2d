"""One count of a Result's IPOPT iterations (``trackopt.solvers.iterations``), the one the
multi-start (``stats["starts"]``), the staged solve (``TURN_PLAIN``'s budget) and a study's row
(``stage_record``) use: every stage once, a kept guided stage once, a fallback's first try,
the other of a turn's two solves."""

from __future__ import annotations

import math

import pytest

from trackopt.result import Refinement, Result
from trackopt.solvers.iterations import account, iterations


def _result(stats, refinements=()):
    return Result(status="failed", message="", energy=math.nan, duration=math.nan, trajectory={},
                  stats=stats, refinements=tuple(refinements))


def test_a_single_solve_is_its_own_iterations():
    r = _result(dict(iterations=42, intervals=30))
    assert account(r) == (42, "30: 42 failed")


def test_homotopy_stages_are_counted_and_a_kept_guided_stage_once():
    # released guided stage: the homotopy's record holds both stages
    h = dict(objective="time", intervals=30, converged=True, iterations=41 + 96,
             guided=dict(intervals=30, iterations=96, converged=True, released=True))
    r = _result(dict(iterations=77, intervals=60, homotopy=h))
    its, text = account(r)
    assert its == 41 + 96 + 77
    assert text == "time 41/30, guided 96/30, 60: 77 failed"
    # kept guided stage: the homotopy's record holds the minimum-time stage only (Collocation
    # takes the kept stage out), the kept solve is the Result's own
    h = dict(objective="time", intervals=30, converged=True, iterations=41,
             guided=dict(intervals=30, iterations=96, converged=True, released=False))
    r = _result(dict(iterations=96, intervals=30, homotopy=h))
    its, text = account(r)
    assert its == 41 + 96 and "guided 96/30 kept" in text


def test_a_fallback_counts_the_first_try_and_every_attempt():
    first_h = dict(objective="time", intervals=50, converged=False, iterations=493)
    h = dict(objective="time", intervals=100, converged=False, iterations=1179)
    refs = [Refinement(100, "failed", 600, 1.0, then="fallback"),
            Refinement(100, "failed", 1000, 1.0, then="restarted"),
            Refinement(100, "failed", 150, 1.0)]
    r = _result(dict(iterations=150, intervals=100, homotopy=h,
                     fallback=dict(homotopy=first_h, iterations=600)), refs)
    its, text = account(r)
    assert its == 493 + 600 + 1179 + 1000 + 150 == iterations(r)
    assert text.startswith("first time 493/50 not converged, 100: 600 failed | fallback, "
                           "time 1179/100 not converged")


@pytest.mark.parametrize("kept", [True, False])
def test_the_other_of_a_turns_two_solves_is_counted(kept):
    plain = dict(status="optimal", iterations=300, kept=kept)
    if kept:
        plain["staged"] = dict(status="optimal", iterations=500)
    r = _result(dict(iterations=300 if kept else 500, intervals=40, plain=plain))
    assert iterations(r) == 800


def test_the_three_callers_share_the_count():
    """multistart's records, the staged solve and the study's row use this module's count."""
    from trackopt.solvers import collocation, multistart
    from trackopt.studies import runner

    assert collocation.iterations is iterations and multistart.iterations is iterations
    r = _result(dict(iterations=12, intervals=20,
                     homotopy=dict(objective="time", intervals=20, converged=True, iterations=5)))
    assert runner.stage_record(r) == account(r) == (17, "time 5/20, 20: 12 failed")
