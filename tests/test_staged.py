"""The staged pipeline of the quasi-steady solve (``Collocation.solve``): the minimum-time stage's
path re-timed for the energy stages (``guess.retimed``) and the release of the guided stage's yaw
bound on the same NLP from its variables and multipliers (``RELEASE_WARM``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import trackopt
from _problems import curved_traverse
from trackopt import Limits
from trackopt.solvers import collocation as C
from trackopt.solvers import transcription
from trackopt.solvers import solve
from trackopt.solvers.guess import _guess_speed, default_guess, retimed

TANG = trackopt.vehicles["tang2017"]

_traverse = curved_traverse


def test_retimed_keeps_the_path_and_drives_it_no_faster_than_the_guess_speed():
    p = _traverse(12)
    g = default_guess(p)
    fast = g.__class__(t=g.t / 2.0, x=g.x, y=g.y, yaw=g.yaw, speed=np.minimum(2 * g.speed, 2.0),
                       curvature=g.curvature, accel=g.accel, note="fast")
    r = retimed(p, fast, note="re-timed")
    v = _guess_speed(p)
    assert np.all(np.diff(r.t) > 0) and r.t[0] == 0.0
    assert np.max(r.speed) <= v + 1e-12
    np.testing.assert_allclose(r.x, fast.x)
    np.testing.assert_allclose(r.y, fast.y)
    # constant speed v along the surface length: duration = length / v
    seg = np.hypot(np.diff(r.x), np.diff(r.y))
    st = p.terrain.stretch(0.5 * (r.x[1:] + r.x[:-1]), 0.5 * (r.y[1:] + r.y[:-1]),
                           0.5 * (r.yaw[1:] + r.yaw[:-1]))
    assert r.duration == pytest.approx(float(np.sum(seg * st)) / v, rel=1e-9)
    assert r.note == "re-timed"


def test_a_warm_release_drops_the_yaw_rows_and_reaches_the_cold_releases_optimum(monkeypatch):
    """A yaw bound that binds (6 degrees: the traverse turns by up to 8.7 an interval): the
    release from the guided solution's variables and multipliers on the same NLP lands on the
    optimum of the release built anew from that solution (0.1 %); it is given multipliers of
    the constraints without the yaw rows (an array of another size would raise)."""
    monkeypatch.setattr(C, "GUIDE_HEADING_STEP", math.radians(6.0))
    seen = []
    plain = transcription._solve

    def spy(problem, guess, N, d, ipopt_extra, **kw):
        seen.append(kw.get("lam_g0") is not None)
        return plain(problem, guess, N, d, ipopt_extra, **kw)

    monkeypatch.setattr(transcription, "_solve", spy)
    out = {}
    for warm in (False, True):
        monkeypatch.setattr(C, "RELEASE_WARM", warm)
        r = solve(_traverse(12))
        assert r.status == "optimal" and r.stats["homotopy"]["guided"]["released"]
        assert "yaw bound per interval" in r.stats["initial_guess"]
        assert "heading_rows" not in r.stats
        out[warm] = r
        assert seen[-1] is warm          # the release, the last solve
    assert out[True].energy == pytest.approx(out[False].energy, rel=1e-3)


def test_the_yaw_rows_are_recorded_where_transcribe_puts_them():
    free = _traverse(12)
    bound = free.replace(limits=Limits(max_speed=2.0, traction_margin=0.9,
                                       max_heading_step=math.radians(4.0)))
    g = default_guess(free)
    nlp, parts, _ = transcription.transcribe(bound, g, 12, 3)
    a, b = parts["heading_rows"]
    assert b - a == 12
    lbg, ubg = nlp.arrays()[5], nlp.arrays()[6]
    np.testing.assert_allclose(ubg[a:b], math.radians(4.0))
    np.testing.assert_allclose(lbg[a:b], -math.radians(4.0))
    assert transcription.transcribe(free, g, 12, 3)[1]["heading_rows"] is None


def test_stage_intervals_scale_with_the_grid_and_keep_a_floor(monkeypatch):
    monkeypatch.setattr(C, "STAGE_FRACTION", None)
    assert C.stage_intervals(80) == 80
    monkeypatch.setattr(C, "STAGE_FRACTION", 0.5)
    monkeypatch.setattr(C, "STAGE_MIN_INTERVALS", 20)
    assert C.stage_intervals(80) == 40 and C.stage_intervals(61) == 31
    assert C.stage_intervals(30) == 20 and C.stage_intervals(12) == 12


def test_the_guide_bound_per_interval_scales_with_the_coarse_grid():
    """The same yaw bound per unit time: twice the bound per interval on half the intervals; a
    problem's own bound (no guided stage then) is scaled the same way for the minimum-time stage."""
    g = C.guided_problem(_traverse(12), 2.0)
    assert g.limits.max_heading_step == pytest.approx(2.0 * C.GUIDE_HEADING_STEP)
    own = _traverse(12).replace(limits=Limits(max_speed=2.0, max_heading_step=0.1))
    assert C._per_interval(own, 3.0).limits.max_heading_step == pytest.approx(0.3)
    assert C._per_interval(_traverse(12), 3.0).limits.max_heading_step is None


def test_coarse_stages_run_on_fewer_intervals_and_the_release_on_the_problems_grid(monkeypatch):
    """With ``STAGE_FRACTION`` the minimum-time and guided stages solve on half the intervals,
    the guided solution is always released (it is a guess of another grid), and the answer is
    on the problem's grid, within 1 % of the energy of the stages on the full grid."""
    out = {}
    for frac in (None, 0.5):
        monkeypatch.setattr(C, "STAGE_FRACTION", frac)
        monkeypatch.setattr(C, "STAGE_MIN_INTERVALS", 4)
        r = solve(_traverse(16))
        h = r.stats["homotopy"]
        assert r.status == "optimal" and r.stats["intervals"] == 16
        assert h["intervals"] == (8 if frac else 16) and h["guided"]["intervals"] == h["intervals"]
        if frac:
            assert h["guided"]["released"]
            assert h["guided"]["max_heading_step"] == pytest.approx(2 * C.GUIDE_HEADING_STEP)
            assert "8-interval solution" in r.stats["initial_guess"]
        out[frac] = r
    assert out[0.5].energy == pytest.approx(out[None].energy, rel=1e-2)


def test_a_capped_guided_stage_hands_its_last_iterate_on(monkeypatch):
    monkeypatch.setattr(C, "GUIDE_HEADING_STEP", math.radians(6.0))
    monkeypatch.setattr(C, "GUIDED_MAX_ITER", 3)
    r = solve(_traverse(12))
    g = r.stats["homotopy"]["guided"]
    assert g["iterations"] == 3 and g["converged"] and g["released"]
    assert r.status == "optimal" and "yaw bound per interval" in r.stats["initial_guess"]


def test_only_the_minimum_time_stage_coarse(monkeypatch):
    """``STAGE_GUIDED_COARSE`` False: the minimum-time stage on half the intervals, the guided
    stage (with the unscaled bound) on the problem's."""
    monkeypatch.setattr(C, "STAGE_FRACTION", 0.5)
    monkeypatch.setattr(C, "STAGE_MIN_INTERVALS", 4)
    monkeypatch.setattr(C, "STAGE_GUIDED_COARSE", False)
    r = solve(_traverse(16))
    h = r.stats["homotopy"]
    assert r.status == "optimal" and r.stats["intervals"] == 16
    assert h["intervals"] == 8 and h["guided"]["intervals"] == 16
    assert h["guided"]["max_heading_step"] == pytest.approx(C.GUIDE_HEADING_STEP)


def test_a_staged_solve_that_does_not_converge_falls_back_to_the_default_stages(monkeypatch):
    """``STAGE_FALLBACK``: the release after coarse, re-timed stages capped at 2 iterations
    (``STAGE_FALLBACK_MAX_ITER``) stops at the cap; the default pipeline (stages on the
    problem's grid, not re-timed) then solves the problem, to the default's own optimum (1e-6),
    and both attempts are recorded."""
    monkeypatch.setattr(C, "STAGE_MIN_INTERVALS", 4)
    monkeypatch.setattr(C, "STAGE_FRACTION", None)
    monkeypatch.setattr(C, "TIME_STAGE_RETIME", False)
    plain = solve(_traverse(16))
    monkeypatch.setattr(C, "STAGE_FRACTION", 0.5)
    monkeypatch.setattr(C, "TIME_STAGE_RETIME", True)
    monkeypatch.setattr(C, "STAGE_FALLBACK_MAX_ITER", 2)
    r = solve(_traverse(16))
    fb = r.stats["fallback"]
    assert r.status == "optimal" and r.stats["intervals"] == 16
    assert fb["return_status"] == "Maximum_Iterations_Exceeded" and fb["homotopy"]["intervals"] == 8
    assert "8 intervals with the re-timed minimum-time path" in fb["tried"]
    assert r.stats["homotopy"]["intervals"] == 16
    assert r.refinements[0].then == "fallback" and r.refinements[0].iterations == 2
    assert r.refinements[-1].then is None
    assert r.energy == pytest.approx(plain.energy, rel=1e-6)
    # without the fallback the cap does not apply, and nothing falls back
    monkeypatch.setattr(C, "STAGE_FALLBACK", False)
    r = solve(_traverse(16))
    assert "fallback" not in r.stats and r.stats["homotopy"]["intervals"] == 8


def _uturn(intervals):
    """A U-turn on the 15-degree plane of ``curved_traverse``: east along the contour, back west
    12 m further down (turning share 0.3: a turn for ``multistart.auto_starts``)."""
    from trackopt import Goal, Pose, SolverOptions

    p = _traverse(intervals)
    return p.replace(start=Pose(0.0, 0.0, 0.0, 1.0), goal=Goal(0.0, -12.0, yaw=math.pi, speed=1.0),
                     solver=SolverOptions(intervals=intervals))


def test_a_turn_is_also_solved_without_the_homotopy_and_the_better_is_kept(monkeypatch):
    """``TURN_PLAIN``: a turn's answer is the better of the staged solve and the solve without
    the homotopy from the same guess (each equal to that solve alone, 1e-9), the other recorded
    in ``stats["plain"]``; a traverse that is no turn is solved staged alone."""
    from trackopt.solvers.multistart import turning_share

    p = _uturn(16)
    assert turning_share(p) >= 0.07
    monkeypatch.setattr(C, "TURN_PLAIN", False)
    staged = solve(p)
    plain = solve(p.with_options(homotopy="none"))
    assert staged.status == "optimal" and plain.status == "optimal"
    assert "plain" not in staged.stats
    monkeypatch.setattr(C, "TURN_PLAIN", "better")
    r = solve(p)
    rec = r.stats["plain"]
    assert r.status == "optimal" and r.problem is p
    assert r.energy == pytest.approx(min(staged.energy, plain.energy), rel=1e-9)
    assert rec["kept"] == (plain.energy < staged.energy)
    other = plain if not rec["kept"] else staged
    assert (rec["objective"] if not rec["kept"] else rec["staged"]["objective"]) == \
        pytest.approx(other.energy, rel=1e-9)
    assert rec["max_iter"] >= C.TURN_PLAIN_MIN_ITER
    assert r.stats["solve_time"] >= max(staged.stats["solve_time"], plain.stats["solve_time"]) * 0.5
    assert "plain" not in solve(_traverse(12)).stats
    # a minimum-time turn has no homotopy, hence no second solve
    assert not C.wants_plain(p.replace(objective=trackopt.Objective("time")))


def test_a_turn_solved_without_the_homotopy_instead(monkeypatch):
    """``TURN_PLAIN = "instead"``: a turn is the solve without the homotopy (the same energy,
    1e-9), no stage run."""
    p = _uturn(16)
    plain = solve(p.with_options(homotopy="none"))
    monkeypatch.setattr(C, "TURN_PLAIN", "instead")
    r = solve(p)
    assert r.status == "optimal" and "homotopy" not in r.stats and r.problem is p
    assert r.energy == pytest.approx(plain.energy, rel=1e-9)


def test_a_capped_minimum_time_stage_is_solved_again_with_the_retry_options(monkeypatch):
    """``TIME_STAGE_MAX_ITER``: a minimum-time stage stopped at the cap (2 iterations) is solved
    again from the guess with ``TIME_STAGE_RETRY_IPOPT``; the stage's record sums both, and the
    energy is that of the stage solved without the cap (the same converged stage, 1e-6)."""
    monkeypatch.setattr(C, "TIME_STAGE_RETRY_IPOPT", {})
    free = solve(_traverse(12))
    monkeypatch.setattr(C, "TIME_STAGE_MAX_ITER", 2)
    seen = []
    plain = transcription._solve

    def spy(problem, guess, N, d, ipopt_extra, **kw):
        if problem.objective.type == "time":
            seen.append(ipopt_extra.get("max_iter"))
        return plain(problem, guess, N, d, ipopt_extra, **kw)

    monkeypatch.setattr(transcription, "_solve", spy)
    r = solve(_traverse(12))
    h = r.stats["homotopy"]
    assert seen == [2, None] and h["converged"]
    assert h["iterations"] - h["guided"]["iterations"] == \
        2 + free.stats["homotopy"]["iterations"] - free.stats["homotopy"]["guided"]["iterations"]
    assert r.status == "optimal" and r.energy == pytest.approx(free.energy, rel=1e-6)


def test_a_stage_weight_raises_the_rate_regularisation_and_never_lowers_it():
    """``_with_rate``: the weight of a homotopy stage's control-rate regularisation."""
    p = _traverse(12)
    w = p.solver.rate_regularisation
    assert C._with_rate(p, None) is p
    assert C._with_rate(p, w / 10.0) is p
    q = C._with_rate(p, 1e-4)
    assert q.solver.rate_regularisation == pytest.approx(max(1e-4, w))
    assert q.limits == p.limits and q.objective == p.objective


def test_the_minimum_time_stage_weight_is_the_stages_own(monkeypatch):
    """``TIME_STAGE_RATE_REGULARISATION``: the minimum-time stage solves with that weight, the
    guided stage and the release with the problem's; the answer is optimal."""
    monkeypatch.setattr(C, "TIME_STAGE_RATE_REGULARISATION", 1e-4)
    seen = []
    real = transcription._solve

    def spy(problem, *a, **k):
        seen.append((problem.objective.type, problem.solver.rate_regularisation))
        return real(problem, *a, **k)

    monkeypatch.setattr(transcription, "_solve", spy)
    p = _traverse(12)
    r = solve(p)
    assert r.status == "optimal"
    assert seen[0] == ("time", pytest.approx(1e-4))
    assert all(w == pytest.approx(p.solver.rate_regularisation) for _, w in seen[1:])
    assert {t for t, _ in seen[1:]} == {p.objective.type}
