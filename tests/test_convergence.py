"""Convergence of the quasi-steady OCP: the same answer on any grid and from any start.

Grid consistency (a curved plane traverse at 50 and 200 intervals), the multi-start (the best is
no worse than any start, every start is recorded, parallel processes give the answers of the
sequential run) and the warm start (IPOPT restarted from an optimum's variables and multipliers
stops at once).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import trackopt
from _problems import curved_traverse
from trackopt import Limits, SolverOptions
from trackopt.solvers import solve
from trackopt.solvers import collocation as C
from trackopt.solvers import transcription
from trackopt.solvers.guess import default_guess
from trackopt.solvers.multistart import can_fork, multistart, start_workers

TANG = trackopt.vehicles["tang2017"]

_traverse = curved_traverse


def test_energy_of_a_curved_traverse_is_the_same_on_a_coarse_and_a_fine_grid():
    """20 against 80 intervals: within 0.1 % (measured 0.03 %: 1.1509 and 1.1513 MJ; the
    quadrature of a smooth optimum converges fast, a chattering profile or another local
    optimum would not)."""
    coarse, fine = (solve(_traverse(n)) for n in (20, 80))
    assert coarse.status == fine.status == "optimal"
    assert coarse.energy == pytest.approx(fine.energy, rel=1e-3)


@pytest.mark.slow
def test_energy_of_a_curved_traverse_at_50_and_200_intervals():
    """50 against 200 intervals within 0.1 % (200 runs as the grid sequence 100 -> 200)."""
    coarse, fine = (solve(_traverse(n)) for n in (50, 200))
    assert coarse.status == fine.status == "optimal"
    assert coarse.energy == pytest.approx(fine.energy, rel=1e-3)


def test_multistart_best_is_no_worse_than_any_start_and_parallel_matches_sequential():
    p = _traverse(12, starts=3)
    seq = multistart(p, 3, workers=1)
    par = multistart(p, 3, workers=2)
    assert seq.stats["start_workers"] == 1
    assert par.stats["start_workers"] == (2 if can_fork() else 1) or "start_note" in par.stats
    for r in (seq, par):
        starts = r.stats["starts"]
        assert len(starts) == 3 and len({s["start"] for s in starts}) == 3
        ok = [s["objective"] for s in starts if s["status"] == "optimal"]
        assert ok and r.energy <= min(ok) * (1 + 1e-12)
        assert starts[r.stats["best_start"]]["objective"] == pytest.approx(r.energy)
    for a, b in zip(seq.stats["starts"], par.stats["starts"]):
        assert a["start"] == b["start"] and a["status"] == b["status"]
        assert a["iterations"] == b["iterations"]
        assert a["objective"] == pytest.approx(b["objective"], rel=1e-9)
    with pytest.raises(ValueError, match="workers = 0"):
        multistart(p, 2, workers=0)


def test_start_workers_follows_the_option_and_the_cores():
    assert start_workers(_traverse(20, workers=1), 8) == 1
    assert 1 <= start_workers(_traverse(20), 8) <= 8
    assert start_workers(_traverse(20), 1) == 1
    with pytest.raises(ValueError, match=r"solver.workers = -1 is out of range"):
        SolverOptions(workers=-1)


def test_a_warm_start_from_an_optimum_stops_at_once():
    """The same NLP from the optimum's variables and multipliers with ``RESTART_OPTIONS`` but a
    barrier parameter at the tolerance: converged in at most 5 iterations (4 measured), where a
    cold start takes tens (about 90)."""
    p = _traverse(30)
    g = default_guess(p)
    r = transcription._solve(p, g, 30, 3, {})
    assert r.status == "optimal" and r.stats["iterations"] > 10
    again = transcription._solve(p, g, 30, 3, {**C.RESTART_OPTIONS, "mu_init": 1e-9},
                                 x0=r.stats["w"], lam_x0=r.stats["lam_x"], lam_g0=r.stats["lam_g"])
    assert again.status == "optimal" and again.stats["iterations"] <= 5
    assert again.energy == pytest.approx(r.energy, rel=1e-4)
    assert np.all(np.isfinite(again.stats["lam_g"]))


def test_the_warm_start_arrays_stay_out_of_the_result():
    r = solve(_traverse(20))
    assert not {"w", "lam_x", "lam_g"} & set(r.stats)


def test_an_energy_solve_on_a_plane_goes_through_minimum_time_first():
    """``homotopy = "auto"`` on a plane: the minimum-time stage is recorded and its time counted
    in the solve time; "none" starts from the guess; the answer is the same optimum (0.1 %)."""
    hom = solve(_traverse(12))
    first = hom.stats["homotopy"]
    assert first["objective"] == "time" and first["converged"] and first["iterations"] > 0
    assert 0.0 < first["solve_time"] < hom.stats["solve_time"]
    assert "minimum-time solution" in hom.stats["initial_guess"]
    plain = solve(_traverse(12, homotopy="none"))
    assert "homotopy" not in plain.stats
    assert hom.status == plain.status == "optimal"
    assert hom.energy == pytest.approx(plain.energy, rel=1e-3)
    assert not C.wants_homotopy(_traverse(12, homotopy="none").with_options())
    with pytest.raises(ValueError, match=r"solver.homotopy = 'energy' is not known"):
        SolverOptions(homotopy="energy")


def test_the_yaw_bound_per_interval_is_off_by_default_and_honoured_when_set():
    """``limits.max_heading_step`` (a yaw bound per interval, hence grid-dependent) is not in the
    NLP unless set; when set, N rows and every interval's yaw change within it."""
    assert Limits().max_heading_step is None
    free = _traverse(12)
    step = math.radians(4.0)
    bound = free.replace(limits=Limits(max_speed=2.0, traction_margin=0.9, max_heading_step=step))
    g = default_guess(free)
    rows = [transcription.transcribe(p, g, 12, 3)[0].arrays()[4].shape[0] for p in (free, bound)]
    assert rows[1] - rows[0] == 12
    r = solve(bound)
    assert r.status == "optimal"
    yaw = np.asarray(r.trajectory["yaw"])[::r.stats["degree"]]
    assert np.max(np.abs(np.diff(yaw))) <= step + 1e-6


def test_a_solve_is_guided_by_a_yaw_bound_then_released_with_the_same_regularisation(monkeypatch):
    """Without ``max_heading_step`` the homotopy solves the first grid with
    ``GUIDE_HEADING_STEP`` and then again without it where the bound is active (else the guided
    optimum is the answer: an inactive bound changes no KKT condition); the later stages keep
    that stage's regularisation scales, whatever their own guess."""
    r = solve(_traverse(12))            # a gentle traverse: no yaw step near 15 degrees
    assert r.status == "optimal"
    guided = r.stats["homotopy"]["guided"]
    assert guided["converged"] and guided["iterations"] > 0
    assert guided["max_heading_step"] == pytest.approx(C.GUIDE_HEADING_STEP)
    assert not guided["released"] and guided["largest_yaw_step"] < C.GUIDE_HEADING_STEP
    assert r.problem.limits.max_heading_step is None         # the answer to the problem as posed
    assert "minimum-time solution" in r.stats["initial_guess"]
    # a bound that binds (the traverse turns by up to 8.7 degrees an interval): released
    monkeypatch.setattr(C, "GUIDE_HEADING_STEP", math.radians(6.0))
    r = solve(_traverse(12))
    assert r.status == "optimal" and r.stats["homotopy"]["guided"]["released"]
    assert "yaw bound per interval" in r.stats["initial_guess"]
    p = _traverse(12, homotopy="none")
    g = default_guess(p)
    own = transcription._solve(p, g, 12, 3, {})
    kept = transcription._solve(p, g, 12, 3, {}, reg_scale=(2.5, 7.0))
    assert kept.stats["regularisation_scale"] == (2.5, 7.0)
    assert own.stats["regularisation_scale"] != (2.5, 7.0)
    assert C.guided_problem(_traverse(12).replace(limits=Limits(max_heading_step=0.3))) is None


def test_controls_at_interpolates_node_controls_and_repeats_interval_ones():
    """``postprocess.controls_at``: N + 1 columns are node values, linear in time on each
    interval ((1 - tau) u_k + tau u_k+1, continuous at the nodes); N columns are constant over
    each interval; numpy and CasADi give the same numbers."""
    import casadi as ca

    from trackopt.solvers.postprocess import controls_at

    rng = np.random.default_rng(4)
    N, tau = 5, np.array([0.0, 0.155, 0.4, 1.0])
    Un = rng.standard_normal((2, N + 1))
    v = controls_at(Un, N, tau).reshape(2, N, len(tau))
    assert np.allclose(v[:, :, 0], Un[:, :N]) and np.allclose(v[:, :, -1], Un[:, 1:])
    assert np.allclose(v[:, :, 2], 0.6 * Un[:, :N] + 0.4 * Un[:, 1:])
    assert np.allclose(v[:, 1:, 0], v[:, :-1, -1])            # continuous at the nodes
    Ui = rng.standard_normal((2, N))
    assert np.allclose(controls_at(Ui, N, tau).reshape(2, N, len(tau)), Ui[:, :, None])
    for U in (Un, Ui):
        dm = np.array(controls_at(ca.DM(U), N, tau))
        X = ca.MX.sym("U", *U.shape)
        mx = np.array(ca.Function("f", [X], [controls_at(X, N, tau)])(U))
        assert np.allclose(dm, controls_at(U, N, tau)) and np.allclose(mx, dm)


def test_controls_at_the_points_are_the_polynomial_through_them():
    """``controls_at`` with ``points`` (N * d columns, ``CONTROLS`` = "points"): the values at
    the points themselves, and between them (and on [0, tau_1]) the polynomial of degree d - 1
    through them, so a control of that degree is reproduced exactly; numpy and CasADi agree."""
    import casadi as ca

    from trackopt.solvers.postprocess import controls_at
    from trackopt.solvers.radau import radau_tables

    N, d = 4, 3
    pts = radau_tables(d)[0][1:]
    te = np.linspace(0.0, 1.0, 7)
    rng = np.random.default_rng(6)
    c = rng.standard_normal((2, N, d))           # a quadratic per interval and control

    def poly(t):
        return sum(c[:, :, m, None] * np.asarray(t)[None, None, :] ** m for m in range(d))

    U = poly(pts).reshape(2, N * d)
    assert np.allclose(controls_at(U, N, pts, pts), U)
    assert np.allclose(controls_at(U, N, te, pts), poly(te).reshape(2, -1))
    dm = np.array(controls_at(ca.DM(U), N, te, pts))
    X = ca.MX.sym("U", *U.shape)
    mx = np.array(ca.Function("f", [X], [controls_at(X, N, te, pts)])(U))
    assert np.allclose(dm, controls_at(U, N, te, pts)) and np.allclose(mx, dm)


def test_linear_constant_and_point_controls_give_the_same_energy(monkeypatch):
    """``transcription.CONTROLS``: the NLP has N + 1 control columns ("linear"), N ("constant") or
    N d ("points"), the Result says which, and on a smooth traverse all give the same optimum
    at 40 intervals (within 0.05 %; measured 1.15115, 1.15116 and 1.15091 MJ, at 10
    intervals 1.15154 and 1.15163). With points of degree ``POINT_DEGREE`` = 1 the controls at
    the three points of each interval lie on a line (the polynomial's quadratic coefficient is
    held at zero), and the node's control (tau = 0) is that line's."""
    energy = {}
    for kind in ("linear", "constant", "points"):
        monkeypatch.setattr(transcription, "CONTROLS", kind)
        p = _traverse(40)
        nlp, parts, _ = transcription.transcribe(p, default_guess(p), 40, 3)
        assert parts["U"].shape[1] == {"linear": 41, "constant": 40, "points": 120}[kind]
        r = solve(p)
        assert r.status == "optimal" and r.stats["controls"] == kind
        energy[kind] = r.energy
        if kind == "points":
            tau = transcription.radau_tables(3)[0]
            for key in ("curvature", "accel"):
                u = np.asarray(r.trajectory[key], float)[1:].reshape(40, 3)
                slope = (u[:, 1] - u[:, 0]) / (tau[2] - tau[1])
                assert np.allclose(u[:, 2], u[:, 1] + slope * (tau[3] - tau[2]),
                                   atol=1e-6 * max(1.0, np.abs(u).max()))
    assert energy["linear"] == pytest.approx(energy["constant"], rel=5e-4)
    assert energy["points"] == pytest.approx(energy["constant"], rel=5e-4)


def test_rate_regularisation_of_point_controls_is_the_integral_and_sees_point_alternations():
    """With controls at the collocation points the curvature term is r N sum (du)^2 / dtau over
    consecutive points (across the nodes too): for u = s (normalised time) that is the integral
    of (du/ds)^2 from the first point on, 1 - tau_1 / N; the speed term is zero for a constant
    acceleration (a speed linear in time) and large for accelerations alternating from point to
    point (dV/dtau at the points from the speed polynomial)."""
    import casadi as ca

    from trackopt.solvers.radau import radau_tables

    N, d = 8, 3
    tau = radau_tables(d)[0]
    s = ((np.arange(N)[:, None] + tau[None, 1:]) / N).ravel()
    U = ca.DM(np.vstack([s, np.zeros_like(s)]))
    Vn, Vc = ca.DM(np.arange(N + 1)[None, :] / N), ca.DM(s[None, :])
    term = float(transcription.rate_regularisation(2.0, U, Vn, N, Vc=Vc, tau=tau, points=True))
    assert term == pytest.approx(2.0 * (1.0 - tau[1] / N), rel=1e-9)
    U0 = ca.DM(np.zeros((2, N * d)))
    assert abs(float(transcription.rate_regularisation(2.0, U0, Vn, N, Vc=Vc, tau=tau, points=True))) < 1e-12
    wiggle = Vc + ca.DM(1e-3 * (-1.0) ** np.arange(N * d)[None, :])   # speeds off the line
    assert float(transcription.rate_regularisation(2.0, U0, Vn, N, Vc=wiggle, tau=tau, points=True)) > 1.0


def test_rate_regularisation_of_linear_controls_is_the_integral_and_sees_node_alternations():
    """With linear controls the speed term is r^3 N^3 sum (d^2 V / d tau^2)^2 on each interval's
    speed polynomial: for node accelerations a_k (V quadratic on each interval) that is
    N sum (a_k+1 - a_k)^2, the integral of (dV'/ds)^2 over normalised time; accelerations that
    alternate from node to node pay it, where the node speeds' second differences (the form of
    constant controls) are blind to them."""
    import casadi as ca

    from trackopt.solvers.radau import radau_tables

    N, d = 8, 3
    tau = radau_tables(d)[0]
    h = 1.0 / N

    def speeds(a):
        tl = np.concatenate([[0.0], tau[1:]])
        vn, vc, v = [0.0], [], 0.0
        for k in range(N):
            vk = v + h * (a[k] * tl + 0.5 * (a[k + 1] - a[k]) * tl ** 2)
            vc.extend(vk[1:])
            v = vk[-1]
            vn.append(v)
        return ca.DM(np.array(vn)[None, :]), ca.DM(np.array(vc)[None, :])

    rng = np.random.default_rng(5)
    for a in (rng.standard_normal(N + 1), np.array([(-1.0) ** k for k in range(N + 1)])):
        Vn, Vc = speeds(a)
        U = ca.DM(np.vstack([np.zeros(N + 1), a]))
        term = float(transcription.rate_regularisation(2.0, U, Vn, N, Vc=Vc, tau=tau))
        assert term == pytest.approx(2.0 * N * np.sum(np.diff(a) ** 2), rel=1e-9)
    d2 = np.diff(np.array(Vn).ravel(), 2)               # alternating: the node form sees nothing
    assert np.abs(d2).max() < 1e-12 and term > 100.0


def test_the_energy_quadrature_integrates_at_every_degree(monkeypatch):
    """``radau_tables``: B (the quadrature of a rate known at the d Radau points) sums to one and
    integrates polynomials of degree 2 d - 2 exactly at every degree, and the energy of a
    traverse is the same at degree 1 as at 3 (within 0.2 %; the degree-1 quadrature used to give
    1/2 to the point it reads, and the energy came out halved: 0.576 against 1.151 MJ), with
    either kind of controls."""
    from trackopt.solvers.radau import radau_tables

    for d in range(1, 6):
        tau, _, _, B, _ = radau_tables(d)
        assert B[0] == 0.0 and B.sum() == pytest.approx(1.0, abs=1e-12)
        for q in range(2 * d - 1):
            assert B[1:] @ tau[1:] ** q == pytest.approx(1.0 / (q + 1), abs=1e-12)
    for kind in ("constant", "linear"):
        monkeypatch.setattr(transcription, "CONTROLS", kind)
        energy = {}
        for d in (1, 3):
            r = solve(_traverse(30, degree=d))
            assert r.status == "optimal"
            energy[d] = r.energy
        assert energy[1] == pytest.approx(energy[3], rel=2e-3)
