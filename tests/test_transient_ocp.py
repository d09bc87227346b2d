"""The transient OCP: the [model] table, the transient optimum against the quasi-steady
one on a gentle manoeuvre, re-simulation of the optimal sprocket-speed history with
trackopt.simulate, a U-turn the soil cannot carry at the requested speed, the shipped problems
and the plot."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import trackopt
from trackopt.io.problem_file import problem_from_dict
from trackopt.problem import Goal, Limits, ModelOptions, Objective, Pose, Problem, SolverOptions
from trackopt.solvers.transient_collocation import (LIMIT_TEXT, TransientCollocation,
                                                    model_nodes)
from trackopt.terrain import Plane

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
TRANSIENT_FILES = ("transient_uturn_20deg", "transient_turn_to_contour", "transient_turn_firm",
                   "transient_turn_soft")


def _spec(**model):
    return {"vehicle": {"preset": "tang2017"}, "soil": {"preset": "tang_sand"},
            "terrain": {"type": "plane", "slope_deg": 10.0},
            "start": {"x": 0.0, "y": 0.0, "yaw_deg": 0.0, "speed": 1.0},
            "goal": {"x": 30.0, "y": 0.0}, "model": model}


# ------------------------------------------------------------------------------------------
# problem files
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", TRANSIENT_FILES)
def test_shipped_transient_problems_load(name):
    p = trackopt.load_problem(PROBLEMS / f"{name}.toml")
    assert p.model.type == "transient"
    assert model_nodes(p) == p.model.quadrature or p.model.quadrature is None


def test_model_table_defaults_to_quasi_steady():
    p = problem_from_dict({k: v for k, v in _spec().items() if k != "model"})
    assert p.model == ModelOptions() and p.model.type == "quasi_steady"


@pytest.mark.parametrize("model, needle", [
    ({"type": "dynamic"}, "model.type = 'dynamic' is not known"),
    ({"quadrature": [4]}, "model.quadrature"),
    ({"quadrature": 4}, "model.quadrature must be an array of integers"),
    ({"pressure": "wavy"}, "pressure = 'wavy' is not known"),
    ({"max_slip": 1.5}, "model.max_slip = 1.5 is out of range"),
    ({"load_iterations": 7}, "model.load_iterations = 7"),
    ({"nodes": [4, 2]}, "model.nodes: unknown key"),
], ids=["type", "quadrature-short", "quadrature-type", "pressure", "max-slip", "load-iter", "unknown"])
def test_model_table_bad_values_name_the_key(model, needle):
    with pytest.raises(ValueError, match=None) as exc:
        problem_from_dict(_spec(**model))
    assert needle in str(exc.value)


def test_transcription_rejects_bad_options():
    with pytest.raises(ValueError, match="TransientCollocation.intervals"):
        TransientCollocation(intervals=1)


# ------------------------------------------------------------------------------------------
# derivatives and IPOPT settings of the transcription
# ------------------------------------------------------------------------------------------
def test_mapped_point_jacobian_is_casadis_own():
    """The NLP's constraint Jacobian with the point function's own SX Jacobian (mapped_point)
    equals CasADi's AD of the plain map, entry by entry (same sparsity, 1e-12 relative)."""
    import casadi as ca

    from trackopt.solvers.guess import default_guess
    from trackopt.solvers.transient import states_from_quasi_steady

    p = _uturn_problem(speed=1.5, intervals=4)
    g0 = default_guess(p)
    states = states_from_quasi_steady(p, g0.t, g0.x, g0.y, g0.yaw, g0.speed, g0.curvature,
                                      g0.accel)
    jac = {}
    for custom in (True, False):
        nlp, *_ = TransientCollocation(custom_jacobian=custom).transcribe(p, states, 4, 3)
        w, _, _, x0, g, _, _ = nlp.arrays()
        x0 = x0 + 1e-2 * np.random.default_rng(0).standard_normal(x0.shape)
        jac[custom] = ca.Function("jg", [w], [ca.jacobian(g, w)])(x0)
    assert jac[True].sparsity() == jac[False].sparsity()
    a, b = np.array(jac[True].nonzeros()), np.array(jac[False].nonzeros())
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * np.abs(b).max())


@pytest.mark.parametrize("shape", ["column", "row output", "row input", "matrix output"])
def test_mapped_point_jacobian_holds_blocks_of_any_shape(shape):
    """mapped_point's own Jacobian equals CasADi's AD of the plain map when a point's input or
    output is a row or a matrix (it took the blocks' row counts for their sizes: a row output
    raised a dimension error)."""
    import casadi as ca

    from trackopt.solvers.transient.mapped import mapped_point

    z, w = ca.SX.sym("z", 2), ca.SX.sym("w")
    a = ca.vertcat(z[0] * w, ca.sin(z[1]))
    zin = z.T if shape == "row input" else z
    out = {"row output": a.T, "matrix output": ca.horzcat(a, z ** 2)}.get(shape, a)
    f = ca.Function("pt", [zin, w], [out, z[0] * z[1] + w ** 2], ["z", "w"], ["a", "b"])
    n = 3
    Ins = [ca.MX.sym(f"i{i}", f.size1_in(i), f.size2_in(i) * n) for i in range(f.n_in())]
    x = ca.vertcat(*[ca.vec(i) for i in Ins])
    v = np.random.default_rng(1).uniform(0.1, 1.0, x.shape[0])
    jac = [ca.Function("j", [x], [ca.jacobian(ca.vertcat(*[ca.vec(o) for o in m.call(Ins)]), x)])(v)
           for m in (mapped_point(f, n), f.map(n))]
    np.testing.assert_allclose(np.array(ca.densify(jac[0])), np.array(ca.densify(jac[1])),
                               rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("J0, expected", [(0.004, 250.0), (1.0, 1.0), (1e-9, 1e4), (1e3, 1e-2)],
                         ids=["energy", "time", "tiny-clipped", "huge-clipped"])
def test_objective_scaling_makes_the_warm_start_objective_one(J0, expected):
    import casadi as ca

    from trackopt.solvers.transient import objective_scaling

    w = ca.MX.sym("w", 2)
    assert objective_scaling(J0 * (w[0] + w[1]), w, np.array([0.5, 0.5])) == pytest.approx(expected)


@pytest.mark.slow
def test_stalled_lbfgs_restarts_with_the_exact_hessian():
    """When L-BFGS has not converged after ``lbfgs_iterations``, the solve restarts with the exact
    Hessian and says so (forced here with a cap of 3 iterations on a small problem)."""
    p = _gentle_problem().with_options(intervals=6)
    r = TransientCollocation(warm_start=False, hessian="limited-memory",
                             lbfgs_iterations=3).solve(p)
    assert r.status == "optimal", r.message
    assert r.stats["hessian"].startswith("limited-memory (3 iterations") and \
        r.stats["hessian"].endswith("then exact")
    assert r.stats["iterations"] > 3


# ------------------------------------------------------------------------------------------
# the transient model's quasi-equilibrium (the warm start, and where the two models agree)
# ------------------------------------------------------------------------------------------
def _equilibria(soil, slope_deg, yaw, radii, speed=1.0):
    """Transient quasi-equilibria (``steady_states``) and quasi-steady states of steady turns at
    the given radii (m, inf: straight) and planar yaw: (transient outputs dict, quasi-steady
    result, Newton residuals)."""
    from trackopt.models.transient import OUTPUT_NAMES
    from trackopt.solvers.feasibility import evaluate_states
    from trackopt.solvers.transient import states_from_quasi_steady, steady_states
    from trackopt.solvers.transient.model import outputs as _outputs

    p = Problem(trackopt.vehicles["tang2017"], trackopt.soils[soil],
                Plane(math.radians(slope_deg)), Pose(0.0, 0.0, yaw, speed), Goal(40.0, 0.0),
                limits=Limits(max_speed=1.2), model=ModelOptions(type="transient"))
    kap = 1.0 / np.asarray(radii, float)
    n = kap.size
    z = np.zeros(n)
    st = states_from_quasi_steady(p, np.arange(n) * 1e6, z, z, yaw + z, speed + z, kap, z)
    st, res = steady_states(p, st, z)
    X = np.vstack([st[k] for k in ("x", "y", "yaw", "u", "v", "omega", "omega_sL", "omega_sR")])
    out = dict(zip(OUTPUT_NAMES, (np.asarray(a).ravel() for a in
                                  _outputs(p).map(n)(X, np.zeros((2, n))))))
    qs, *_ = evaluate_states(p, z, z, yaw + z, speed + z, kap, z)
    return out, qs, res


@pytest.mark.parametrize("slope_deg, tol", [(0.0, 0.05), (10.0, 0.10)], ids=["flat", "fall-line-10deg"])
def test_steady_states_steering_couple_agrees_on_tang_sand(slope_deg, tol):
    """On Tang's sand the transient model's steady-turn thrust couple is the quasi-steady one
    (measured: within 3.7 % on flat ground and 7.4 % on the fall line of 10 degrees, radii
    30-500 m at 1 m/s; on dry sand and heavy clay it is 2-4x larger, so the gentle-manoeuvre
    comparison runs on Tang's sand)."""
    radii = [30.0, 50.0, 150.0, 500.0]
    out, qs, res = _equilibria("tang_sand", slope_deg, math.pi / 2, radii)
    assert res.max() < 1e-8
    couple_tr = out["thrust_right"] - out["thrust_left"]
    couple_qs = np.asarray(qs.F_right) - np.asarray(qs.F_left)
    np.testing.assert_allclose(couple_tr / couple_qs, 1.0, atol=tol)


@pytest.mark.parametrize("yaw, downhill", [(0.0, "right"), (math.pi, "left")],
                         ids=["heading-east", "heading-west"])
def test_steady_states_side_slope_needs_a_thrust_couple(yaw, downhill):
    """Driving straight across a 5-degree slope (uphill north), the transient model needs a
    thrust couple (the downhill track pushes, measured 0.044 G at 1 m/s) to hold the yaw moment of the
    lateral shear that grows towards the rear of the patch; the quasi-steady model has none
    (< 0.001 G). This is the model difference that makes side-slope optima differ."""
    out, qs, res = _equilibria("tang_sand", 5.0, yaw, [np.inf])
    G = trackopt.vehicles["tang2017"].weight
    assert res.max() < 1e-8
    uphill = "left" if downhill == "right" else "right"
    couple = (out[f"thrust_{downhill}"] - out[f"thrust_{uphill}"]) / G
    assert couple[0] > 0.03, couple
    assert abs(float(np.asarray(qs.F_right)[0] - np.asarray(qs.F_left)[0])) / G < 1e-3


# ------------------------------------------------------------------------------------------
# solved cases (module fixtures: each NLP is solved once)
# ------------------------------------------------------------------------------------------
def _gentle_problem():
    """A slow, gentle lane change up the fall line of a 10-degree slope of Tang's sand: 30 m
    uphill and 2 m across at about 1 m/s (speed cap 1.2 m/s), heading north at both ends,
    minimum energy. Chosen where the two models' physics agree (see the test's docstring)."""
    return Problem(trackopt.vehicles["tang2017"], trackopt.soils["tang_sand"],
                   Plane(math.radians(10.0)), Pose(0.0, 0.0, math.pi / 2, 1.0),
                   Goal(2.0, 30.0, math.pi / 2, 1.0), objective=Objective("energy"),
                   limits=Limits(traction_margin=0.9, max_speed=1.2),
                   solver=SolverOptions(intervals=20), model=ModelOptions(type="transient"),
                   name="gentle_lane_change_uphill")


def _uturn_problem(soil="tang_sand", speed=3.0, intervals=30):
    """The shipped U-turn from uphill on 20 degrees, requested at the speed cap (3 m/s)."""
    p = trackopt.load_problem(PROBLEMS / "transient_uturn_20deg.toml")
    return p.replace(soil=trackopt.soils[soil], start=Pose(0.0, 0.0, math.pi / 2, speed),
                     solver=SolverOptions(intervals=intervals))


@pytest.fixture(scope="module")
def gentle():
    return trackopt.solve(_gentle_problem())


@pytest.fixture(scope="module")
def uturn():
    return trackopt.solve(_uturn_problem())


@pytest.mark.slow
def test_gentle_manoeuvre_transient_approaches_quasi_steady(gentle):
    """Slow and gentle: the transient optimum is the quasi-steady one.

    Why this manoeuvre: on Tang's sand (K = 0.12 m, c = 0) the transient model's steering couple
    agrees with the quasi-steady one within 3 % for radii of 30-500 m, on flat ground and on the
    fall line (``test_steady_states_steering_couple_agrees_on_tang_sand``). Across a slope it
    does not: the lateral shear that holds the vehicle grows from the front of the patch to the
    rear, its yaw moment turns the nose downhill and a thrust couple must hold it (see
    ``test_steady_states_side_slope_needs_a_thrust_couple``), which the quasi-steady model does
    not have; there the transient optimum is a different manoeuvre (a slow downhill drift), not
    a numerical defect. Measured at 20 intervals: path 0.04 m apart, energy 0.16 % apart, the
    energy above the grade work 7 % apart, duration 1.3 % apart, side slip below 0.6 deg.
    Tolerances: path 0.1 m, energy 1 %, energy above the grade work 15 %, duration 3 %, side
    slip 1 deg."""
    assert gentle.status == "optimal", gentle.message
    qs = gentle.stats["quasi_steady"]
    assert qs.status == "optimal", qs.message
    tq, tt = qs.trajectory, gentle.trajectory
    ys = np.linspace(1.0, 29.0, 60)
    dx = np.abs(np.interp(ys, tt["y"], tt["x"]) - np.interp(ys, tq["y"], tq["x"]))
    assert dx.max() < 0.1, dx.max()
    assert abs(gentle.energy / qs.energy - 1.0) < 0.01, (gentle.energy, qs.energy)
    p = gentle.problem
    dz = p.terrain.elevation(p.goal.x, p.goal.y) - p.terrain.elevation(p.start.x, p.start.y)
    grade = p.vehicle.weight * float(dz)
    assert abs((gentle.energy - grade) / (qs.energy - grade) - 1.0) < 0.15, \
        (gentle.energy - grade, qs.energy - grade)
    assert abs(gentle.duration / qs.duration - 1.0) < 0.03, (gentle.duration, qs.duration)
    assert np.degrees(np.abs(tt["side_slip"]).max()) < 1.0


@pytest.mark.slow
def test_resimulating_the_optimal_sprocket_speeds_reproduces_the_trajectory(uturn):
    """trackopt.simulate (CVODES) driven by the optimal sprocket-speed history (piecewise linear
    between the nodes, exactly the OCP's) ends within 0.5 m and 2 degrees of the optimal pose."""
    assert uturn.status == "optimal", uturn.message
    p = uturn.problem
    nd = uturn.stats["nodes"]
    x0 = [nd[k][0] for k in ("x", "y", "yaw", "u", "v", "omega")]
    sim = trackopt.simulate(p.vehicle, p.soil, p.terrain,
                            np.column_stack([nd["omega_sL"], nd["omega_sR"]]), nd["t"], x0=x0,
                            pressure=p.model.pressure, nodes=model_nodes(p),
                            load_iterations=p.model.load_iterations)
    assert sim.status == "ok", sim.message
    err_xy = math.hypot(sim.x[-1] - nd["x"][-1], sim.y[-1] - nd["y"][-1])
    err_yaw = abs(math.degrees(sim.yaw[-1] - nd["yaw"][-1]))
    assert err_xy < 0.5, err_xy
    assert err_yaw < 2.0, err_yaw


@pytest.mark.slow
def test_uturn_the_soil_cannot_carry_at_speed_is_slowed_down(uturn):
    """Requested at 3 m/s (the cap), the U-turn from uphill is not carried at that speed: the time
    optimum slows down in the turn and names the soil limit that binds."""
    assert uturn.status == "optimal", uturn.message
    tr = uturn.trajectory
    p = uturn.problem
    assert tr["u"].min() < 0.9 * p.start.speed
    assert any(LIMIT_TEXT[n] in uturn.message for n in
               ("traction_left", "traction_right", "slip_left", "slip_right"))
    # every soil limit holds on the 5x finer re-check
    for n in ("traction_left", "traction_right", "slip_left", "slip_right", "rollover_left",
              "rollover_right"):
        assert uturn.fine[f"limit_{n}"].min() > -1e-3


def test_uturn_on_a_soil_that_cannot_hold_the_start_is_reported_infeasible():
    """On snow the vehicle cannot even hold the uphill start heading at 20 degrees: reported
    infeasible before any NLP is built, the limit named."""
    r = trackopt.solve(_uturn_problem(soil="snow", speed=1.5))
    assert r.status == "infeasible"
    assert "traction" in r.message


@pytest.mark.slow
def test_transient_plot_renders(uturn, tmp_path):
    from trackopt.plots.transient_result import plot_transient_result

    out = tmp_path / "uturn.png"
    plot_transient_result(uturn, out)
    assert out.stat().st_size > 10_000


def test_transient_plot_refuses_a_quasi_steady_result():
    from trackopt.plots.transient_result import plot_transient_result
    from trackopt.result import Result

    r = Result("failed", "x", math.nan, math.nan, {"t": np.zeros(2)})
    with pytest.raises(ValueError, match="transient result"):
        plot_transient_result(r)


# ------------------------------------------------------------------------------------------
# the exact Hessian from per-point second derivatives
# ------------------------------------------------------------------------------------------
def _weighted_three_interval_nlp():
    """(nlp, parts, point function) of the gentle problem, weighted objective, 3 intervals of
    degree 2, transcribed from its quasi-steady warm start: the NLP the Hessian tests compare."""
    from trackopt.solvers.guess import default_guess
    from trackopt.solvers.transient import states_from_quasi_steady

    p = _gentle_problem().with_options(intervals=3)
    p = p.replace(objective=Objective("weighted", time_weight=1.0))
    g0 = default_guess(p)
    states = states_from_quasi_steady(p, g0.t, g0.x, g0.y, g0.yaw, g0.speed, g0.curvature,
                                      g0.accel)
    nlp, parts, _, point, _ = TransientCollocation().transcribe(p, states, 3, 2)
    return nlp, parts, point


def test_lagrangian_hessian_is_casadis_own():
    """The Lagrangian Hessian built from the per-point second derivatives (hessian.py) equals
    CasADi's Hessian of the whole MX graph, entry by entry, at a perturbed warm start with random
    multipliers (same sparsity, 1e-10 relative)."""
    import casadi as ca

    from trackopt.solvers.transient.hessian import lagrangian_hessian

    nlp, parts, point = _weighted_three_interval_nlp()
    w, _, _, x0, g, _, _ = nlp.arrays()
    hl = lagrangian_hessian(w, parts["J_p"], parts["g_p"], parts["P"], parts["Zin"], parts["Win"],
                            point)
    rng = np.random.default_rng(1)
    x = x0 + 1e-2 * rng.standard_normal(x0.shape)
    lam = rng.standard_normal(g.shape[0])
    lf, lg = ca.MX.sym("lf"), ca.MX.sym("lg", g.shape[0])
    H, _ = ca.hessian(lf * parts["J"] + ca.dot(lg, g), w)
    ref = ca.Function("h", [w, lf, lg], [ca.triu(H)])(x, 0.7, lam)
    mine = hl(x, ca.DM.zeros(0, 1), 0.7, lam)
    a, b = np.array(ca.densify(mine)), np.array(ca.densify(ref))
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-10 * np.abs(b).max())


def test_compiled_point_function_matches_the_virtual_machine(tmp_path, monkeypatch):
    """The point function compiled to C (compiled.py) gives the SX Function's values (1e-12),
    is cached by its source or by a key (a second start compiles nothing; a keyed builder is
    not even built), and without a compiler the SX Function itself is used, saying why."""
    from trackopt.solvers import compiled
    from trackopt.solvers.transient import point_function

    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path))
    point, _ = point_function(_gentle_problem())
    off = compiled.start([point], enabled=False, why="test")
    assert off.functions() == [point] and "test" in off.stats["kind"]
    if compiled.compiler() is None:
        pytest.skip("no C compiler")
    fc, = compiled.start([point]).functions()
    again = compiled.start([point])
    assert again.functions() and again.stats["kind"] == "cached"
    # a cache directory that cannot be written: the virtual machine, saying why
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path / "file"))
    (tmp_path / "file").write_text("")
    ro = compiled.start([point])
    assert ro.functions() == [point] and ro.stats["kind"].startswith("virtual machine")
    z = np.array([0.1, 0.2, 0.3, 0.5, 0.01, 0.1, 0.55, 0.6])
    for a, b in zip(fc(z, [0.1, -0.2]), point(z, [0.1, -0.2])):
        np.testing.assert_allclose(np.array(a), np.array(b), rtol=1e-12, atol=1e-14)
    # a builder with a key: built to compile once, not at all when the key's library is cached
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path / "keyed"))
    calls = []

    def build():
        calls.append(1)
        return [point]

    key, names = "test " + point.serialize(), ["transient_point"]
    first = compiled.start(build, key=key, names=names)
    assert first.functions() and first.stats["kind"] == "compiled" and len(calls) == 1
    cached = compiled.start(build, key=key, names=names)
    fk, = cached.functions()
    assert cached.stats["kind"] == "cached" and len(calls) == 1
    np.testing.assert_allclose(np.array(fk(z, [0.1, -0.2])[0]),
                               np.array(point(z, [0.1, -0.2])[0]), rtol=1e-12)


def test_hessian_begun_in_the_virtual_machine_switches_to_the_compiled_one(tmp_path,
                                                                          monkeypatch):
    """A Hessian whose library is still compiling is evaluated in the virtual machine, then by
    the compiled Function once its compiler is done (``compiled.Swappable``): the same Lagrangian
    Hessian as the plain one; a compiler left running moves its library into the cache itself."""
    import casadi as ca

    from trackopt.solvers import compiled
    from trackopt.solvers.transient.hessian import lagrangian_hessian, point_hessian
    from trackopt.solvers.transient.mapped import point_jacobian

    nlp, parts, point = _weighted_three_interval_nlp()
    w, _, _, x0, g, _, _ = nlp.arrays()
    n = parts["Zin"].shape[1]
    hp = point_hessian(point)
    seen = []

    class Part:      # a compiler that finishes after the first evaluation
        def ready(self):
            return bool(seen)

        def functions(self):
            return [hp]

    def make(fs):
        seen.append("switched")
        return fs[0].map(n)

    swap = compiled.Swappable("h", hp.map(n), Part(), make)
    args = (w, parts["J_p"], parts["g_p"], parts["P"], parts["Zin"], parts["Win"], point)
    jp = point_jacobian(point)
    plain = lagrangian_hessian(*args, (point, jp, hp))
    hl = lagrangian_hessian(*args, (point, jp), hess_map=(swap, hp.sparsity_out(0)))
    rng = np.random.default_rng(2)
    x = x0 + 1e-2 * rng.standard_normal(x0.shape)
    lam = rng.standard_normal(g.shape[0])
    ref = np.array(ca.densify(plain(x, ca.DM.zeros(0, 1), 0.7, lam)))
    seen.append("first call")
    for _ in range(2):
        got = np.array(ca.densify(hl(x, ca.DM.zeros(0, 1), 0.7, lam)))
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    assert swap.calls == 2 and swap.calls_before == 0 and "switched" in seen
    if compiled.compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path))
    xs = ca.SX.sym("x")
    small = ca.Function("small", [xs], [xs * ca.sin(xs)])
    job = compiled.start([small], flags=compiled.FEW_ITERATIONS_FLAGS)
    job._process.wait()           # nobody asks for its functions
    assert list(tmp_path.glob("point_*.so")) and not list(tmp_path.glob("*.c"))
    assert compiled.start([small], flags=compiled.FEW_ITERATIONS_FLAGS).ready()


def test_limits_hold_once_per_point_of_the_collocation_grid():
    """For minimum time the point function is mapped over the N d collocation points and the
    start node only (Radau's last point of an interval is the next interval's start node:
    evaluating the nodes as well repeats 9 (N - 1) limit rows, kept for energy and weighted
    objectives, measured per class); the NLP solved either way, or with the nodes
    eliminated, has the same optimum (the gentle lane change at 6 intervals, energy within 1e-6
    relative, duration 1e-5)."""
    from trackopt.solvers.guess import default_guess
    from trackopt.solvers.transient import states_from_quasi_steady

    p = _gentle_problem().with_options(intervals=6)
    g0 = default_guess(p)
    states = states_from_quasi_steady(p, g0.t, g0.x, g0.y, g0.yaw, g0.speed, g0.curvature,
                                      g0.accel)
    n_g = {}
    for nodes in (False, True):
        tc = TransientCollocation(node_points=nodes)
        nlp, parts, _, _, names = tc.transcribe(p, states, 6, 3)
        assert parts["P"].shape[1] == tc.map_points(p, 6, 3) == (6 * 3 + (6 if nodes else 1))
        n_g[nodes] = nlp.arrays()[4].shape[0]
    assert n_g[True] - n_g[False] == len(names) * (6 - 1)
    # by default (measured per class): without the node rows for minimum time only
    tc = TransientCollocation()
    assert tc.node_points_for(p) and not tc.node_points_for(
        p.replace(objective=Objective("time")))
    # and with the interval ends as the last collocation points (node_variables=False: the
    # continuity rows gone, 8 N variables fewer)
    tc = TransientCollocation(node_variables=False)
    nlp = tc.transcribe(p, states, 6, 3)[0]
    assert nlp.arrays()[0].shape[0] == TransientCollocation().transcribe(
        p, states, 6, 3)[0].arrays()[0].shape[0] - 8 * 6
    a, b, c = (TransientCollocation(node_points=nodes, node_variables=nv, compile=False).solve(p)
               for nodes, nv in ((False, True), (True, True), (False, False)))
    assert a.status == b.status == c.status == "optimal", (a.message, b.message, c.message)
    assert a.energy == pytest.approx(b.energy, rel=1e-6) == c.energy
    assert a.duration == pytest.approx(b.duration, rel=1e-5) == c.duration


def test_transcription_fields_are_validated():
    with pytest.raises(ValueError, match="TransientCollocation.hessian = 'newton'"):
        TransientCollocation(hessian="newton")
    with pytest.raises(ValueError, match="TransientCollocation.lbfgs_iterations"):
        TransientCollocation(lbfgs_iterations=0)
    with pytest.raises(ValueError, match="TransientCollocation.steady_check must be True or False"):
        TransientCollocation(steady_check=1)


# ------------------------------------------------------------------------------------------
# infeasible fast: steady turns along the quasi-steady optimum
# ------------------------------------------------------------------------------------------
def _turn(soil, radius, n=9, speed=2.0):
    """A quasi-steady-like Result of a steady right turn of ``radius`` m at ``speed`` from the
    fall line of the 15-degree turn-onto-the-contour problem, on ``soil``."""
    from trackopt.result import Result

    p = trackopt.load_problem(PROBLEMS / "transient_turn_soft.toml")
    p = p.replace(soil=trackopt.soils[soil])
    t = np.linspace(0.0, 0.5 * math.pi * radius / speed, n)
    ang = speed * t / radius
    yaw = math.pi / 2 - ang
    tr = dict(t=t, x=radius * (1 - np.cos(ang)), y=radius * np.sin(ang), yaw=yaw,
              speed=speed + 0 * t, curvature=-1.0 / radius + 0 * t, accel=0 * t,
              heading=yaw - math.pi / 2, slope=math.radians(15.0) + 0 * t)
    return p, Result("optimal", "", 0.0, float(t[-1]), tr)


def test_steady_check_names_the_turn_dry_sand_cannot_hold():
    """On dry sand the transient model's steady turns of 8 m radius on the 15-degree slope need
    more than 0.9 Fmax where they head across the slope, at 1 m/s, at a crawl and on a 16 m turn
    (the soft-sand file's answer): the check says which limit, where, and what it proves."""
    from trackopt.solvers.transient import check_steady_turns

    p, qs = _turn("dry_sand", 8.0, n=9, speed=1.0)
    c = check_steady_turns(p, qs)
    assert c.message is not None
    assert LIMIT_TEXT[c.stats["limit"]] in c.message
    assert c.stats["limit"].startswith("traction")
    assert max(c.stats["margin"], c.stats["margin_crawl"], c.stats["margin_wider"]) < -1e-3
    assert "t = " in c.message and "Proven for steady turns along that path" in c.message


def test_steady_check_passes_turns_the_soil_can_hold():
    """The same turn at 30 m radius on Tang's sand is held (measured 0.72 Fmax at most along the
    shipped Tang's-sand optimum): no claim, the NLP is solved."""
    from trackopt.solvers.transient import check_steady_turns

    p, qs = _turn("tang_sand", 30.0)
    c = check_steady_turns(p, qs)
    assert c.message is None, c.message
    assert c.stats["unholdable"] == 0 and c.stats["converged"] == c.stats["points"]


def test_soft_sand_turn_is_infeasible_before_the_transient_nlp():
    """The shipped soft-sand turn: answered "infeasible" by the turn envelope before the
    quasi-steady warm start (no NLP at all), naming the traction of a track, the yaw band, the
    radius and the room the turn needs, and what is proven."""
    r = trackopt.solve(trackopt.load_problem(PROBLEMS / "transient_turn_soft.toml"))
    assert r.status == "infeasible", r.message
    assert r.stats["iterations"] == 0 and r.stats["return_status"].endswith("steady-turn check)")
    assert "warm_start" not in r.stats
    env = r.stats["turn_envelope"]
    assert env["limit"] in ("traction_left", "traction_right") and r.binding_limit == env["limit"]
    assert env["margin"] < -1e-3
    # the room needed: more than the goal's 10 m north, by far
    assert env["D_min"][1] > 2 * 10.0
    assert "traction of the" in r.message and "yaw " in r.message
    assert "Proven for paths turning the shorter way with steady turns" in r.message
    # its trajectory: converged steady turns only, margins of the model's own size
    margins = [np.min(v) for k, v in r.trajectory.items() if k.startswith("limit_")]
    assert margins and all(np.isfinite(margins)) and min(margins) > -0.5


@pytest.mark.parametrize("name", ["transient_turn_to_contour", "transient_turn_firm"])
def test_turn_envelope_claims_nothing_where_the_turn_is_driven(name):
    """The same turn on Tang's sand and on heavy clay (both solved optimal): the turn envelope
    proves nothing; a half turn (the U-turn) is not checked."""
    from trackopt.solvers.transient.turn_envelope import check_turn_envelope

    c = check_turn_envelope(trackopt.load_problem(PROBLEMS / f"{name}.toml"))
    assert c is not None and c.message is None
    assert check_turn_envelope(trackopt.load_problem(PROBLEMS / "transient_uturn_20deg.toml")) \
        is None


# ------------------------------------------------------------------------------------------
# the JSON of a transient result
# ------------------------------------------------------------------------------------------
def test_cli_writes_the_json_of_a_transient_result(tmp_path, capsys):
    """`trackopt solve <transient file> --json` writes the result (it failed on the quasi-steady
    Result nested in the stats); the warm start's data is in it as plain values. (At 6 intervals
    the U-turn's heading steps cannot turn it: a quick, non-optimal transient result.)"""
    import json

    from trackopt.cli import main

    text = (PROBLEMS / "transient_uturn_20deg.toml").read_text().replace(
        "intervals = 100", "intervals = 6")
    src = tmp_path / "uturn6.toml"
    src.write_text(text)
    out = tmp_path / "r.json"
    code = main(["solve", str(src), "--json", str(out)])
    assert code in (0, 1)
    data = json.loads(out.read_text())
    assert data["status"] in ("optimal", "failed", "infeasible")
    qs = data["stats"]["quasi_steady"]   # at 6 intervals the quasi-steady warm start fails
    assert qs["status"] in ("optimal", "failed", "infeasible") and qs["trajectory"]["t"]


def test_transient_positions_are_bounded_by_the_terrain_extent_as_quasi_steady():
    """The transient transcription bounds every position by the corridor and the terrain's extent
    (transcription.position_box), as the quasi-steady one does; it used to take the corridor only,
    so a transient path could leave a DEM where its B-spline extrapolates."""
    import dataclasses

    from trackopt.solvers.transcription import position_box
    from trackopt.solvers.transient.model import scales
    from trackopt.solvers.transient_collocation import states_from_quasi_steady
    from trackopt.terrain import Hills

    p = problem_from_dict(_spec(type="transient"))
    p = dataclasses.replace(p, terrain=Hills(slope_angle=math.radians(10.0),
                                             bounds=(-5.0, 40.0, -8.0, 8.0)))
    t = np.linspace(0.0, 30.0, 11)
    z = np.zeros_like(t)
    st = states_from_quasi_steady(p, t, t, z, z, np.ones_like(t), z, z)
    st["t"] = t
    N, d = 4, 3
    nlp = TransientCollocation(intervals=N).transcribe(p, st, N, d)[0]
    lb = np.asarray(nlp.lbx[0]).reshape((8, N + 1), order="F")
    ub = np.asarray(nlp.ubx[0]).reshape((8, N + 1), order="F")
    L = scales(p).L
    assert position_box(p) == (-5.0, 40.0, -8.0, 8.0)
    assert lb[0, 1] * L == pytest.approx(-5.0) and ub[0, 1] * L == pytest.approx(40.0)
    assert lb[1, 1] * L == pytest.approx(-8.0) and ub[1, 1] * L == pytest.approx(8.0)


@pytest.mark.parametrize("objective, hessian, flags", [
    (Objective("time"), "limited-memory", ["FEW_ITERATIONS_FLAGS"]),
    (Objective("energy"), "exact", ["FLAGS", "HESSIAN_FLAGS"])], ids=["time", "energy"])
def test_compiler_flags_follow_the_hessian(objective, hessian, flags, monkeypatch, tmp_path):
    """What is compiled, with which flags: L-BFGS (minimum time) compiles the point function and
    its Jacobian at -O0, the exact Hessian compiles them at -O1 and the Hessian at -Og; the
    flags are the module's constants."""
    from trackopt.solvers import compiled
    from trackopt.solvers.transient import transcription

    import casadi as ca

    import types

    seen = {}
    x = ca.SX.sym("x")
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path))     # nothing cached
    monkeypatch.setattr(compiled, "compiler", lambda: "cc")
    monkeypatch.setattr(transcription, "point_hessian",   # its SX build is what costs here
                        lambda point: ca.Function("hess_point", [x], [x]))
    monkeypatch.setattr(compiled, "start_group",
                        lambda groups, enabled=True, why=None, flags=None, recipes=None:
                        seen.update(groups=[[f.name() for f in g()] for g in groups], flags=flags,
                                    names=[names for _, names in recipes],
                                    recipes=recipes) or types.SimpleNamespace())
    p = _gentle_problem().replace(objective=objective)
    tc = TransientCollocation()
    assert tc.hessian_for(p) == hessian
    point, _ = transcription.point_function(p)
    group = tc._compile(p, point, 10_000)
    assert seen["flags"] == [getattr(compiled, f) for f in flags]
    assert seen["groups"][0] == ["transient_point", "jac_point"]
    assert seen["groups"][1:] == ([["hess_point"]] if hessian == "exact" else [])
    assert seen["names"] == seen["groups"]
    assert compiled.FEW_ITERATIONS_FLAGS[0] == "-O0" and compiled.HESSIAN_FLAGS[0] == "-Og"
    # L-BFGS: the same recipe again at -O1 once the -O0 library is loaded (``upgrade_compile``)
    assert group.upgrade == (seen["recipes"][0] if hessian == "limited-memory" else None)
    assert TransientCollocation(upgrade_compile=False)._compile(p, point, 10_000).upgrade is None
    if hessian == "limited-memory":     # the -O1 library cached: that one, nothing after it
        lib = compiled.library_path(None, compiled.FLAGS, seen["recipes"][0][0])
        lib.write_bytes(b"")
        assert tc._compile(p, point, 10_000).upgrade is None
        assert seen["flags"] == [compiled.FLAGS]


def test_upgraded_maps_give_the_nlp_of_the_plain_ones():
    """The point function and Jacobian maps that switch to the -O1 library mid-solve
    (``upgrade_compile``: ``compiled.SwappableMap``) give the NLP's constraints and Jacobian of the
    plain maps (the same sparsity, the same values before and after the switch), and nlpsol
    builds on them (their Jacobian sparsity is the map's, not a Callback's dense one)."""
    import casadi as ca

    from trackopt.solvers.guess import default_guess
    from trackopt.solvers.transient import states_from_quasi_steady, transcription
    from trackopt.solvers.transient.mapped import point_jacobian

    p = _gentle_problem().with_options(intervals=3).replace(objective=Objective("time"))
    g0 = default_guess(p)
    states = states_from_quasi_steady(p, g0.t, g0.x, g0.y, g0.yaw, g0.speed, g0.curvature,
                                      g0.accel)
    tc = TransientCollocation(compile=False)
    point, names = transcription.point_function(p)
    jp = point_jacobian(point)
    n = tc.map_points(p, 3, 2)
    switched = []

    class Part:      # a compiler that finishes after the first evaluation
        def ready(self):
            return bool(switched)

        def functions(self):
            return [point, jp]

    maps = tuple(transcription.compiled_mod.SwappableMap(f"m{k}", f.map(n), Part(),
                                             lambda fs, k=k: fs[k].map(n))
                 for k, f in enumerate((point, jp)))
    plain = tc.transcribe(p, states, 3, 2, point=(point, names), functions=[point, jp])[0]
    swap = tc.transcribe(p, states, 3, 2, point=(point, names), functions=[point, jp],
                         maps=maps)[0]
    (w0, *_, x0, g0_, _, _), (w1, *_, _x1, g1, _, _) = plain.arrays(), swap.arrays()
    f0 = ca.Function("f0", [w0], [g0_, ca.jacobian(g0_, w0)])
    f1 = ca.Function("f1", [w1], [g1, ca.jacobian(g1, w1)])
    assert f0.sparsity_out(1) == f1.sparsity_out(1)
    x = x0 + 1e-2 * np.random.default_rng(3).standard_normal(x0.shape)
    ref = [np.array(ca.densify(v)) for v in f0(x)]
    for step in ("before", "after"):
        got = [np.array(ca.densify(v)) for v in f1(x)]
        for a, b in zip(got, ref):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * max(np.abs(b).max(), 1.0))
        switched.append(step)
    assert maps[1].calls_before == 1 and maps[0].calls_before == 1
    solver = ca.nlpsol("s", "ipopt", {"x": w1, "g": g1, "f": w1[0] ** 2},
                       {"ipopt.hessian_approximation": "limited-memory"})
    assert solver.get_function("nlp_jac_g").sparsity_out(1) == f0.sparsity_out(1)


def test_transient_nlp_orders_mumps_by_qamd_for_lbfgs_unless_told(monkeypatch):
    """MUMPS orders the transient KKT matrix by QAMD for L-BFGS (mumps_pivot_order 6,
    ``LBFGS_PIVOT_ORDER``) and by AMD for the exact Hessian (0, ``MUMPS_PIVOT_ORDER``); an
    ``ipopt`` option of the transcription overrides it like any other."""
    from trackopt.solvers.guess import default_guess
    from trackopt.solvers.transient import states_from_quasi_steady, transcription

    class Stop(Exception):
        pass

    seen = {}

    def fake_run_ipopt(name, arrays, J, problem, first, t_build, base=None, **kw):
        opts = dict(base or {})
        opts.update({(k if k.startswith("ipopt.") else f"ipopt.{k}"): v for k, v in first.items()})
        seen.update(opts)
        raise Stop

    monkeypatch.setattr(transcription, "run_ipopt", fake_run_ipopt)
    # minimum time: L-BFGS, no exact Hessian to build
    p = _gentle_problem().with_options(intervals=3).replace(objective=Objective("time"))
    g0 = default_guess(p)
    states = states_from_quasi_steady(p, g0.t, g0.x, g0.y, g0.yaw, g0.speed, g0.curvature,
                                      g0.accel)
    with pytest.raises(Stop):
        TransientCollocation(compile=False)._solve(p, states, "", 3, 2)
    assert seen["ipopt.mumps_pivot_order"] == transcription.LBFGS_PIVOT_ORDER == 6
    seen.clear()
    with pytest.raises(Stop):
        TransientCollocation(compile=False, hessian="exact", custom_hessian=False)._solve(
            p, states, "", 3, 2)
    assert seen["ipopt.mumps_pivot_order"] == transcription.MUMPS_PIVOT_ORDER == 0
    seen.clear()
    with pytest.raises(Stop):
        TransientCollocation(compile=False, ipopt=(("mumps_pivot_order", 2),))._solve(
            p, states, "", 3, 2)
    assert seen["ipopt.mumps_pivot_order"] == 2
