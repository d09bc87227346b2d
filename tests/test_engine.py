"""The quasi-steady engine's formulation: implicit slip (the thrust law as an equality) equals the
model's inverse, the traction limit as a slip bound is the traction limit, drivable controls
(no acceleration chattering), grid consistency and the multi-start."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import trackopt
from trackopt.models import terramechanics as tm
from trackopt.models.steady_state import (IMPLICIT_OUTPUTS, OUTPUT_NAMES, steady_state_function)
from trackopt.problem import Goal, Limits, Pose, Problem, SolverOptions
from trackopt.solvers import solve
from trackopt.solvers.point_functions import traction_slip
from trackopt.solvers.multistart import multistart, start_guesses

from _problems import curved_traverse

ROOT = Path(__file__).resolve().parents[1]
TANG = trackopt.vehicles["tang2017"]
SOILS = [trackopt.soils["dry_sand"], trackopt.soils["clay"]]


def longest_alternation(a, tol):
    """Longest run of consecutive intervals whose control ``a`` alternates sign (|a| > tol)."""
    s = np.sign(np.where(np.abs(a) > tol, a, 0.0))
    best = run = 0
    for k in range(1, len(s)):
        run = run + 1 if s[k] * s[k - 1] < 0 else 0
        best = max(best, run)
    return best


def test_longest_alternation_counts_sign_changes_on_consecutive_intervals():
    assert longest_alternation([0.1, -0.1, 0.1, -0.1, 0.1], 0.01) == 4
    assert longest_alternation([0.1, 0.1, -0.1, -0.1], 0.01) == 1
    assert longest_alternation([0.005, -0.005, 0.005], 0.01) == 0


@pytest.mark.parametrize("soil", SOILS, ids=lambda s: s.name)
def test_implicit_slip_model_equals_the_model_with_the_inverse(soil):
    """With each track's slip from the model's own inverse, the implicit model's thrust residuals
    vanish and every output equals the explicit model's (speed, turn, slope, braking and driving)."""
    f = steady_state_function(TANG, soil)
    fi = steady_state_function(TANG, soil, implicit_slip=True)
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = [rng.uniform(0, 0.4), rng.uniform(-math.pi, math.pi), rng.uniform(0.05, 2.0),
             rng.uniform(-0.3, 0.3), rng.uniform(-0.5, 0.5)]
        out = dict(zip(OUTPUT_NAMES, (float(v) for v in f(*x))))
        i = [float(tm.slip_for_thrust(soil, out[f"F_{s}"], out[f"W_{s}"], TANG.contact_length,
                                      TANG.track_width)) for s in ("left", "right")]
        if max(abs(v) for v in i) > 0.95:
            continue
        outi = dict(zip(fi.name_out(), (float(v) for v in fi(*x, *i))))
        for r in IMPLICIT_OUTPUTS:
            assert abs(outi[r]) < 1e-10
        for n in OUTPUT_NAMES:
            assert outi[n] == pytest.approx(out[n], rel=1e-9, abs=1e-9), n


@pytest.mark.parametrize("margin", [0.5, 0.8, 0.9, 1.0])
@pytest.mark.parametrize("soil", SOILS, ids=lambda s: s.name)
def test_traction_slip_bound_is_the_traction_limit_at_any_load(soil, margin):
    """|i| <= traction_slip  <=>  |F| <= margin * Fmax, whatever the normal load."""
    p = Problem(TANG, soil, trackopt.Plane(0.2), Pose(0, 0, 0), Goal(10, 0),
                limits=Limits(traction_margin=margin))
    i = traction_slip(p)
    for W in (1e3, 0.3 * TANG.weight, TANG.weight):
        F = tm.thrust(soil, i, W, TANG.contact_length, TANG.track_width)
        Fmax = tm.max_tractive_effort(soil, W, TANG.contact_length, TANG.track_width)
        assert float(F) == pytest.approx(margin * float(Fmax), rel=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["steep_climb_switchback", "uturn_20deg"])
def test_accelerations_do_not_chatter(name):
    """The 26-degree-class switchback (shipped, 25 deg, braked descent in the turn) and the
    20-degree U-turn: accelerations may not alternate sign on consecutive intervals over more
    than 3 intervals (before the control-rate regularisation: the switchback 13-17 at 80
    intervals, +-0.16 m/s^2, speed 0 <-> 1 m/s; the U-turn 6 in a row with the regularisation
    over normalised time, speed pulses 1.1 -> 0.2 m/s in one interval)."""
    p = trackopt.load_problem(ROOT / "problems" / f"{name}.toml")
    r = solve(p)
    assert r.status == "optimal", r.message
    d = r.stats["degree"]
    # one value per interval (constant controls), per node (linear controls: their interval
    # means would average an alternation away) or per point (controls at the points)
    kind = r.stats["controls"]
    a = np.asarray(r.trajectory["accel"])
    a = a[::d] if kind == "linear" else a[1:] if kind == "points" else a[1::d]
    assert longest_alternation(a, 0.02 * p.limits.max_accel) <= 3


def _straight_problem(intervals, starts=1):
    return Problem(TANG, trackopt.soils["dry_sand"], trackopt.Plane(math.radians(10.0)),
                   Pose(0.0, 0.0, math.pi / 2, 1.0), Goal(0.0, 60.0, speed=1.0),
                   limits=Limits(max_speed=2.0, traction_margin=0.9),
                   solver=SolverOptions(intervals=intervals, starts=starts))


def test_energy_is_grid_consistent_on_a_climb():
    """Energy at 25 intervals within 1 % of 100 intervals (a plane climb)."""
    e = [solve(_straight_problem(n)).energy for n in (25, 100)]
    assert e[0] == pytest.approx(e[1], rel=0.01)


def test_degree_defaults_to_the_engines_own_and_a_set_degree_is_kept(tmp_path, monkeypatch):
    """``SolverOptions.degree`` None (the default) is the quasi-steady engine's
    ``collocation.DEFAULT_DEGREE``; a degree the problem (or its file) sets is kept, and
    ``Collocation(degree=...)`` wins over both."""
    from _problems import curved_traverse, plane_climb

    import trackopt.solvers.collocation as C
    from trackopt.solvers.collocation import Collocation
    from trackopt.solvers.guess import default_guess

    assert SolverOptions().degree is None
    with pytest.raises(ValueError, match="solver.degree"):
        SolverOptions(degree=6)
    p = curved_traverse(12)
    assert solve(p).stats["degree"] == C.DEFAULT_DEGREE
    monkeypatch.setattr(C, "DEFAULT_DEGREE", 1)
    assert solve(p).stats["degree"] == 1
    assert solve(curved_traverse(12, degree=2)).stats["degree"] == 2
    q = curved_traverse(12, degree=2)
    assert Collocation(degree=3).solve(q, default_guess(q)).stats["degree"] == 3
    path = tmp_path / "climb.toml"
    path.write_text(plane_climb(intervals=12) + "degree = 2\n")
    assert trackopt.load_problem(path).solver.degree == 2
    assert trackopt.load_problem(path).with_options(degree=None).solver.degree is None


def test_multistart_returns_the_best_and_records_every_start():
    p = _straight_problem(20, starts=3)
    r = solve(p)
    assert r.status == "optimal"
    starts = r.stats["starts"]
    assert len(starts) == 3 and len({s["start"] for s in starts}) == 3
    best = min(s["objective"] for s in starts if s["status"] == "optimal")
    assert starts[r.stats["best_start"]]["objective"] == best == pytest.approx(r.energy)
    # every stage's iterations (the homotopy's too), counted as the study's rows count them
    from trackopt.solvers.iterations import iterations

    assert starts[r.stats["best_start"]]["iterations"] == iterations(r)
    assert iterations(r) >= (r.stats.get("homotopy") or {}).get("iterations", 0)


def test_multistart_guesses_differ_and_k_is_validated():
    p = _straight_problem(20)
    gs = start_guesses(p, 5)
    assert len(gs) == 5
    assert len({round(g.duration, 6) for g in gs[:3]}) == 3
    with pytest.raises(ValueError, match="k = 0"):
        multistart(p, 0)
    with pytest.raises(ValueError, match=r"solver.starts = 0 is out of range"):
        SolverOptions(starts=0)


@pytest.mark.parametrize("name", ["steep_climb_switchback", "uturn_20deg"])
def test_pointwise_gradient_is_casadis_gradient_of_the_objective(name):
    """The objective and its gradient from per-point SX gradients (``objective_gradient``)
    equal CasADi's own of the whole objective (energy quadrature, time and rate
    regularisation) at a random point."""
    import casadi as ca

    from trackopt.solvers import transcription
    from trackopt.solvers.guess import default_guess
    from trackopt.solvers.pointwise import objective_gradient

    p = trackopt.load_problem(ROOT / "problems" / f"{name}.toml")
    nlp, parts, _ = transcription.transcribe(p, default_guess(p), 4, 3, sym=ca.MX, pointwise=True)
    w, _, _, x0, _, _, _ = nlp.arrays()
    grad = objective_gradient(w, parts["J_p"], parts["maps"])
    ref = ca.Function("ref", [w], [parts["J"], ca.gradient(parts["J"], w)])
    x = x0 + 0.01 * np.random.default_rng(2).standard_normal(x0.shape)
    (fa, ga), (fb, gb) = grad(x, []), ref(x)
    assert float(fa) == pytest.approx(float(fb), rel=1e-12)
    ga, gb = np.array(ga).ravel(), np.array(gb).ravel()
    assert np.abs(ga - gb).max() <= 1e-12 * max(1.0, np.abs(gb).max())


def test_compiled_point_functions_equal_the_sx_ones(tmp_path, monkeypatch):
    """The point functions and derivatives compiled to C (``point_derivatives``) give the SX
    Functions' values; without a compiler they are the SX Functions themselves."""
    import casadi as ca

    from trackopt.solvers import point_functions
    from trackopt.solvers import transcription
    from trackopt.solvers.guess import default_guess
    from trackopt.solvers.compiled import compiler

    if compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("TRACKOPT_CACHE", str(tmp_path))
    monkeypatch.setattr(point_functions, "COMPILE_POINTS", 0)
    p = trackopt.load_problem(ROOT / "problems" / "steep_climb_switchback.toml")
    nlp, parts, _ = transcription.transcribe(p, default_guess(p), 2, 3, sym=ca.MX, pointwise=True)
    assert parts["compiled"]["kind"] == "compiled"
    # below COMPILE_POINTS: the cached libraries when there are some, else no compiler at all
    # (a first solve of a small problem does not pay ~1.3 s of compiler for ~2 ms an iteration)
    monkeypatch.setattr(point_functions, "COMPILE_POINTS", 10**9)
    assert transcription.transcribe(p, default_guess(p), 2, 3, sym=ca.MX, pointwise=True)[1][
        "compiled"]["kind"] == "cached"
    monkeypatch.setenv("TRACKOPT_CACHE", str(tmp_path / "empty"))
    kind = transcription.transcribe(p, default_guess(p), 2, 3, sym=ca.MX,
                                    pointwise=True)[1]["compiled"]["kind"]
    assert kind.startswith("virtual machine") and "not cached" in kind
    assert not (tmp_path / "empty").exists() or not any((tmp_path / "empty").iterdir())
    w = nlp.arrays()[0]
    monkeypatch.setattr(point_functions, "COMPILE", False)
    sx, stats = point_functions.point_derivatives(parts["maps"], parts["J_p"], w, 100)
    assert stats["kind"].startswith("virtual machine")
    rng = np.random.default_rng(3)
    for cv, sv in zip(parts["derivatives"], sx):
        for name in ("point", "jac", "hess", "grad"):
            if sv[name] is None:
                assert cv[name] is None
                continue
            args = [rng.standard_normal(sv[name].sparsity_in(i).shape)
                    for i in range(sv[name].n_in())]
            for a, b in zip(cv[name].call(args), sv[name].call(args)):
                a, b = np.array(ca.densify(a)), np.array(ca.densify(b))
                assert np.allclose(a, b, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(b).max()))


def test_limit_rows_merge_pairs_with_a_constant_sum_only_on_a_plane():
    """On a plane the side-slide pair (cap -/+ demand) and the roll-over pair (the loads sum to
    G cos(slope)) each become one two-sided row whose upper bound is that constant sum; the
    traction pairs (Fmax follows the load) stay two rows; with the slope an input (curved
    ground) none merge."""
    import casadi as ca

    from trackopt.limits import limit_terms
    from trackopt.solvers import point_functions

    p = trackopt.load_problem(ROOT / "problems" / "steep_climb_min_time.toml")
    model = steady_state_function(p.vehicle, p.soil)
    x, b = ca.SX.sym("x", 4), ca.SX.sym("slope")      # heading, speed, curvature, accel
    slope = math.radians(25.0)
    res = dict(zip(model.name_out(), model(slope, x[0], x[1], x[2], x[3])))
    rows = point_functions.limit_rows(limit_terms(p, res, slope), [x])
    merged = {r[0]: r[3] for r in rows if "|" in r[0]}
    assert set(merged) == {"side_slide|side_slide", "rollover_left|rollover_right"}
    assert merged["rollover_left|rollover_right"] == pytest.approx(
        math.cos(slope) - 2 * p.limits.rollover_margin, rel=1e-12)
    assert sum(r[0].startswith("traction_") for r in rows) == 4
    res = dict(zip(model.name_out(), model(b, x[0], x[1], x[2], x[3])))
    rows = point_functions.limit_rows(limit_terms(p, res, b), [x, b])
    assert all("|" not in r[0] and r[2:] == (0.0, np.inf) for r in rows)


def test_pointwise_gradient_is_none_for_minimum_time():
    """A minimum-time objective reads no point output: CasADi's own gradient is kept."""
    import casadi as ca

    from trackopt.solvers import transcription
    from trackopt.solvers.guess import default_guess
    from trackopt.solvers.pointwise import objective_gradient

    p = trackopt.load_problem(ROOT / "problems" / "steep_climb_min_time.toml")
    nlp, parts, _ = transcription.transcribe(p, default_guess(p), 4, 3, sym=ca.MX, pointwise=True)
    assert objective_gradient(nlp.arrays()[0], parts["J_p"], parts["maps"]) is None


@pytest.mark.parametrize("name", ["steep_climb_switchback", "plane_obstacles"])
def test_pointwise_hessian_is_casadis_hessian_of_the_whole_nlp(name, tmp_path, monkeypatch):
    """The Lagrangian Hessian assembled from per-point SX Hessians equals CasADi's own Hessian of
    the whole NLP (energy slacks, slips, per-interval durations, obstacles) at a random point
    and random multipliers. (An empty cache: a compiled point function cached by an earlier
    solve of the same problem has no derivatives for CasADi's own Hessian.)"""
    import casadi as ca

    monkeypatch.setenv("TRACKOPT_CACHE", str(tmp_path))
    from trackopt.solvers import transcription
    from trackopt.solvers.guess import default_guess
    from trackopt.solvers.pointwise import lagrangian_hessian

    p = trackopt.load_problem(ROOT / "problems" / f"{name}.toml")
    nlp, parts, _ = transcription.transcribe(p, default_guess(p), 4, 3, sym=ca.MX, pointwise=True)
    w, _, _, x0, g, _, _ = nlp.arrays()
    H = lagrangian_hessian(w, parts["J_p"], parts["g_p"], parts["maps"])
    lf, lg = ca.MX.sym("lf"), ca.MX.sym("lg", g.shape[0])
    ref = ca.Function("ref", [w, lf, lg], [ca.triu(ca.hessian(lf * parts["J"] + ca.dot(lg, g), w)[0])])
    rng = np.random.default_rng(1)
    x = x0 + 0.01 * rng.standard_normal(x0.shape)
    lam = rng.standard_normal(g.shape[0])
    a, b = (np.array(ca.densify(v)) for v in (H(x, [], 0.7, lam), ref(x, 0.7, lam)))
    assert np.abs(a - b).max() <= 1e-10 * max(1.0, np.abs(b).max())


def test_grid_sequence_halves_or_goes_straight_to_the_grid(monkeypatch):
    from trackopt.solvers import collocation as C

    assert C.grid_sequence(100) == [100] and C.grid_sequence(150) == [150]
    assert C.grid_sequence(400) == [100, 200, 400] and C.grid_sequence(301) == [76, 151, 301]
    monkeypatch.setattr(C, "SEQUENCE_HALVING", False)
    assert C.grid_sequence(400) == [100, 400] and C.grid_sequence(200) == [100, 200]
    assert C.grid_sequence(120) == [120]


def test_resampled_blocks_are_exact_for_a_linear_function_of_time():
    """``_resampled`` (the sequence's warm start) is linear in time between the coarse columns:
    a row linear in time comes out exact on every kind of column, and the state polynomials
    (``_state_polynomials``) reproduce a polynomial of the collocation degree."""
    from trackopt.solvers import collocation as C
    from trackopt.solvers.radau import radau_tables

    d, Nc, Nf = 3, 7, 14
    tau = radau_tables(d)[0]
    times = {"nodes": lambda N: np.arange(N + 1) / N,
             "intervals": lambda N: (np.arange(N) + 0.5) / N,
             "chain": lambda N: np.arange(1, N) / N,
             "points": lambda N: ((np.arange(N)[:, None] + tau[None, 1:]) / N).ravel()}
    for kind, t in times.items():
        a = np.vstack([1.0 + 2.0 * t(Nc), -3.0 * t(Nc)])
        b = C._resampled(a, kind, Nc, Nf, d, tau)
        inside = (t(Nf) >= t(Nc).min()) & (t(Nf) <= t(Nc).max())   # (held beyond the ends)
        if kind == "points":            # each Radau point's own series
            inside = np.ones(Nf * d, bool)
            inside[:d] = inside[-d:] = False
        assert inside.sum() > Nf // 2
        assert np.allclose(b[:, inside], np.vstack([1.0 + 2.0 * t(Nf), -3.0 * t(Nf)])[:, inside]), kind
        assert C._column_kind(b.shape[1], Nf, d) == kind
    cubic = lambda s: 1.0 - s + 4.0 * s ** 2 - 2.0 * s ** 3        # noqa: E731
    zn, zc = C._state_polynomials(cubic(times["nodes"](Nc))[None], cubic(times["points"](Nc))[None],
                                  Nc, Nf, d, tau)
    assert np.allclose(zn[0], cubic(times["nodes"](Nf)))
    assert np.allclose(zc[0], cubic(times["points"](Nf)))


def test_sequence_warm_start_of_the_same_grid_is_the_solution_itself(monkeypatch):
    """``_warm_arrays`` onto the grid the solution is on returns its own variables and
    multipliers (the mapping is the identity there), and onto twice the intervals arrays of
    the finer NLP's sizes, multipliers of the limits halved (densities), the dynamics' not."""
    from trackopt.solvers import collocation as C
    from trackopt.solvers import transcription

    # (without the homotopy: its guided stage's solution, with the yaw rows, can be the Result)
    p = curved_traverse(12, homotopy="none")
    monkeypatch.setattr(C, "_WARM_KEYS", ())        # keep the arrays in the Result
    r = solve(p)
    s = r.stats
    w = C._warm_arrays(s, 12, s["layout"]["T0"])
    assert np.allclose(w["x0"], s["w"]) and np.allclose(w["lam_g0"], s["lam_g"])
    assert np.allclose(w["lam_x0"], s["lam_x"])
    g = C._guess_from_result(r)
    w2 = C._warm_arrays(s, 24, g.duration)
    layout = s["layout"]
    nx = sum(a * (C._kind_columns(C._column_kind(c, 12, layout["d"]), 24, layout["d"]))
             for a, c in layout["x"])
    assert w2["x0"].size == w2["lam_x0"].size == nx
    fine = transcription._solve(p.with_options(intervals=24), g, 24, p.solver.degree or C.DEFAULT_DEGREE,
                                C.WARM_OPTIONS,
                                reg_scale=s["regularisation_scale"])
    assert w2["x0"].size == fine.stats["w"].size and w2["lam_g0"].size == fine.stats["lam_g"].size
    assert C._warm_arrays({**s, "layout": {**layout, "x": layout["x"] + [(1, 5)]}}, 24, 1.0) is None


def test_sequence_with_the_multiplier_warm_start_reaches_the_primal_warm_start_optimum(monkeypatch):
    """A grid sequence (``SEQUENCE_ABOVE`` lowered: 12 -> 24 intervals) warm-started with the
    resampled multipliers (``SEQUENCE_WARM`` "multipliers", an option) converges to the optimum
    of the sequence started from the re-sampled trajectory alone ("primal") within 0.2 %, in few
    iterations on the fine grid."""
    from trackopt.solvers import collocation as C
    from trackopt.solvers import ipopt_run

    monkeypatch.setattr(C, "SEQUENCE_ABOVE", 16)
    warm = []
    run = ipopt_run.run_ipopt

    def logged(name, arrays, *a, lam_x0=None, lam_g0=None, **k):
        warm.append(lam_g0 is not None and np.size(lam_g0) == arrays[4].shape[0])
        return run(name, arrays, *a, lam_x0=lam_x0, lam_g0=lam_g0, **k)
    monkeypatch.setattr(ipopt_run, "run_ipopt", logged)
    out = {}
    for mode in ("primal", "multipliers"):
        monkeypatch.setattr(C, "SEQUENCE_WARM", mode)
        warm.clear()
        r = solve(curved_traverse(24))
        assert warm[-1] == (mode == "multipliers")      # the 24-interval solve's warm start
        assert str(r.status) == "optimal"
        assert [h.intervals for h in r.refinements] == [12, 24]
        out[mode] = r
    assert out["multipliers"].energy == pytest.approx(out["primal"].energy, rel=2e-3)
    assert out["multipliers"].refinements[-1].iterations <= 60
