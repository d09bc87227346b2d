"""Terrains: plane geometry exact, Gaussian hills closed-form, the DEM interpolant against an
analytic hill, the Jacksboro DEM's extent, and problem-file validation."""

import math

import casadi as ca
import numpy as np
import pytest

from trackopt.io.terrain_file import terrain_from_spec
from trackopt.terrain import ElevationGrid, Hill, Hills, Plane, metres_per_degree


@pytest.mark.parametrize("slope_deg,uphill_deg", [(0.0, 90.0), (12.0, 90.0), (25.0, 30.0), (40.0, -135.0)])
def test_plane_slope_and_uphill_exact(slope_deg, uphill_deg):
    p = Plane(math.radians(slope_deg), math.radians(uphill_deg))
    x, y = np.array([0.0, 13.0, -40.0]), np.array([0.0, 7.0, 100.0])
    assert np.allclose(p.slope(x, y), math.radians(slope_deg), atol=1e-9)
    if slope_deg > 0:
        d = np.angle(np.exp(1j * (p.uphill(x, y) - math.radians(uphill_deg))))
        assert np.allclose(d, 0.0, atol=1e-8)     # the 1e-9 flat-ground regularisation
        # driving along the uphill direction is heading 0 on the slope
        assert np.allclose(p.heading(x, y, math.radians(uphill_deg)), 0.0, atol=1e-8)


_HILL = Hills((Hill(100.0, 80.0, 30.0, 50.0, 60.0), Hill(160.0, 150.0, -12.0, 45.0)),
              slope_angle=math.radians(5.0), uphill_direction=math.radians(60.0))


def test_hills_gradient_matches_casadi_derivative():
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    z = _HILL.elevation(x, y)
    g = ca.Function("g", [x, y], [ca.gradient(z, ca.vertcat(x, y))])
    for px, py in [(90.0, 70.0), (150.0, 160.0), (0.0, 0.0)]:
        assert np.allclose(g(px, py).full().ravel(), _HILL.gradient(px, py), rtol=1e-12, atol=1e-14)


def _sampled_hill(h=1.0, degree=None):
    xs, ys = np.arange(0.0, 240.0 + h / 2, h), np.arange(0.0, 220.0 + h / 2, h)
    X, Y = np.meshgrid(xs, ys)
    return ElevationGrid(_HILL.elevation(X, Y), h, h, degree=degree)


@pytest.mark.parametrize("degree", [3, 5])
def test_interpolant_reproduces_analytic_hill(degree):
    """Cubic and quintic B-splines through samples 1 m apart of hills with 45-60 m widths:
    elevation and gradient within 1e-6 relative (of the elevation range / the largest
    gradient) inside."""
    dem = _sampled_hill(1.0, degree)
    assert dem.degree == degree
    rng = np.random.default_rng(0)
    x, y = rng.uniform(20, 220, 400), rng.uniform(20, 200, 400)
    z_ref, (gx_ref, gy_ref) = _HILL.elevation(x, y), _HILL.gradient(x, y)
    z, (gx, gy) = dem.elevation(x, y), dem.gradient(x, y)
    zscale = np.ptp(dem.z)
    gscale = np.max(np.hypot(gx_ref, gy_ref))
    assert np.max(np.abs(z - z_ref)) / zscale < 1e-6
    assert np.max(np.hypot(gx - gx_ref, gy - gy_ref)) / gscale < 1e-6


def test_interpolant_symbolic_and_numeric_agree():
    """SX symbols go through the B-spline, numbers through its polynomial pieces: the same
    values to rounding."""
    dem = _sampled_hill(4.0)
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    f = ca.Function("f", [x, y], [dem.slope(x, y), dem.heading(x, y, 0.3)])
    s_sym, h_sym = (float(v) for v in f(101.0, 77.0))
    assert s_sym == pytest.approx(dem.slope(101.0, 77.0), rel=1e-10)
    assert h_sym == pytest.approx(dem.heading(101.0, 77.0, 0.3), rel=1e-10)
    # gradient is the exact derivative of the interpolated elevation (C2 spline)
    jac = ca.Function("j", [x, y], [ca.gradient(dem.elevation(x, y), ca.vertcat(x, y))])
    assert np.allclose(jac(101.0, 77.0).full().ravel(), dem.gradient(101.0, 77.0), rtol=1e-10)


@pytest.mark.parametrize("degree", [3, 5])
def test_patches_are_the_b_spline(degree):
    """The polynomial pieces (numbers, and MX symbols as the OCP uses them) give the B-spline's
    elevation, gradient and second derivatives to 1e-9 of their range, in every cell including
    the edges; outside the samples the edge pieces extend smoothly (the interpolant is 0)."""
    dem = _sampled_hill(8.0, degree=degree)
    assert dem.patches.shape == (dem.y.size - 1, dem.x.size - 1, degree + 1, degree + 1)
    rng = np.random.default_rng(3)
    b = dem.bounds
    x = np.concatenate([rng.uniform(b[0], b[1], 300), np.full(20, b[1]), rng.uniform(b[0], b[1], 20)])
    y = np.concatenate([rng.uniform(b[2], b[3], 300), rng.uniform(b[2], b[3], 20), np.full(20, b[3])])
    n = x.size
    ref = [np.asarray(v).ravel() for v in (dem.function.map(n)(x[None], y[None])[0],
                                           *dem.gradient_function.map(n)(x[None], y[None]))]
    got = dem.derivatives(x, y)
    X, Y = ca.MX.sym("x", 1, n), ca.MX.sym("y", 1, n)
    sym = ca.Function("d", [X, Y], list(dem.derivatives(X, Y)))(x[None], y[None])
    for r, a, m in zip(ref, got, sym):
        scale = np.max(np.abs(r))
        assert np.max(np.abs(a - r)) < 1e-9 * scale
        assert np.max(np.abs(np.asarray(m).ravel() - r)) < 1e-9 * scale
    # the MX lookup's cell index has no derivative: d z / d x is the piece's slope
    dz = ca.Function("g", [X, Y], [ca.jacobian(dem.derivatives(X, Y)[0], X)])(x[None], y[None])
    assert np.allclose(np.diag(np.asarray(dz)), got[1], rtol=1e-12, atol=1e-14)
    import pickle                          # after MX use: the caches are not pickled

    again = pickle.loads(pickle.dumps(dem))
    assert again.derivatives(x[:5], y[:5])[2] == pytest.approx(got[2][:5], rel=1e-15)
    out = dem.derivatives(b[1] + 4.0, 0.5 * (b[2] + b[3]))
    edge = dem.derivatives(b[1], 0.5 * (b[2] + b[3]))
    assert out[0] == pytest.approx(edge[0] + 4.0 * edge[1], abs=0.5 * 16.0 * max(abs(edge[3]), 1e-3))


def test_jacksboro_extent():
    dem = ElevationGrid.jacksboro()
    assert dem.z.shape == (344, 403)
    mx, my = metres_per_degree(36.59)
    assert dem.dx == pytest.approx(mx / 1200, rel=1e-3)      # 3 arc-seconds
    assert dem.dy == pytest.approx(my / 1200, rel=1e-3)
    assert 70 < dem.dx < 80 and 90 < dem.dy < 95
    assert dem.bounds[0] == 0.0 and dem.bounds[2] == 0.0
    assert dem.bounds[1] == pytest.approx(402 * dem.dx)
    assert dem.z.min() == 236 and dem.z.max() == 1076


def test_dem_window_keeps_coordinates():
    full = ElevationGrid.jacksboro()
    w = terrain_from_spec({"type": "dem", "source": "jacksboro", "x_min": 5000.0,
                           "x_max": 8000.0, "y_min": 4000.0, "y_max": 6000.0})
    assert w.bounds[0] <= 5000.0 and w.bounds[1] >= 8000.0
    i, j = 80, 55
    assert float(w.elevation(full.x[i], full.y[j])) == pytest.approx(full.z[j, i], abs=1e-6)


def test_npy_and_npz_roundtrip(tmp_path):
    z = np.add.outer(np.linspace(0, 10, 12), np.linspace(0, 5, 15))   # rows = north index
    np.save(tmp_path / "dem.npy", z[::-1])                            # file: row 0 north
    d = terrain_from_spec({"type": "dem", "path": str(tmp_path / "dem.npy"), "dx": 2.0, "dy": 3.0})
    assert d.bounds == (0.0, 28.0, 0.0, 33.0)
    assert float(d.elevation(0.0, 0.0)) == pytest.approx(0.0, abs=1e-9)
    np.savez(tmp_path / "dem.npz", elevation=z[::-1], dx=2.0, dy=3.0)
    d2 = terrain_from_spec({"type": "dem", "path": str(tmp_path / "dem.npz")})
    assert float(d2.elevation(10.0, 12.0)) == pytest.approx(float(d.elevation(10.0, 12.0)))


@pytest.mark.parametrize("spec,key", [
    ({"type": "dem"}, "source"),
    ({"type": "dem", "source": "everest"}, "terrain.source"),
    ({"type": "dem", "source": "jacksboro", "x_min": -10.0}, "terrain.x_min"),
    ({"type": "dem", "source": "jacksboro", "x_mni": 1.0}, "x_mni"),
    ({"type": "dem", "source": "jacksboro", "smoothing": -1.0}, "terrain.smoothing"),
    ({"type": "dem", "path": "/nonexistent/dem.npz"}, "terrain.path"),
    ({"type": "hills", "hills": [{"x": 0.0, "y": 0.0, "height": 1.0}]}, "sigma"),
    ({"type": "hills", "hills": [{"x": 0.0, "y": 0.0, "height": 1.0, "sigma": 0.0}]}, "sigma"),
    ({"type": "hills", "hills": [{"x": 0.0, "y": 0.0, "height": 1.0, "sigma": 1.0, "h": 2}]}, "h"),
    ({"type": "plane", "slope_deg": 90.0}, "terrain.slope_deg"),
    ({"type": "volcano"}, "terrain.type"),
])
def test_bad_terrain_spec_names_the_key(spec, key):
    with pytest.raises((ValueError, FileNotFoundError), match=key.replace(".", r"\.")):
        terrain_from_spec(spec)


@pytest.mark.parametrize("terrain", [_HILL, _sampled_hill(4.0)], ids=["hills", "dem"])
def test_geometry_from_one_gradient_is_slope_heading_and_stretch(terrain):
    """The OCP's point function builds slope, heading and stretch from one gradient evaluation
    (``*_from_gradient``); they equal the terrain's own methods."""
    from trackopt.terrain import heading_from_gradient, slope_from_gradient, stretch_from_gradient

    for px, py, yaw in [(101.0, 77.0, 0.3), (150.0, 160.0, -2.0), (60.0, 40.0, 3.1)]:
        zx, zy = terrain.gradient(px, py)
        assert slope_from_gradient(zx, zy) == pytest.approx(terrain.slope(px, py), rel=1e-14)
        assert heading_from_gradient(zx, zy, yaw) == pytest.approx(terrain.heading(px, py, yaw),
                                                                   rel=1e-14, abs=1e-15)
        assert stretch_from_gradient(zx, zy, yaw) == pytest.approx(terrain.stretch(px, py, yaw),
                                                                   rel=1e-14)


def test_dem_gradient_function_is_the_interpolant_gradient():
    dem = _sampled_hill(4.0)
    zx, zy, zxx, zxy, zyy = dem.gradient_function(101.0, 77.0)
    assert (float(zx), float(zy)) == pytest.approx(dem.gradient(101.0, 77.0), rel=1e-14)
    # second derivatives of the spline against the analytic hill's (4 m samples: 1e-4 relative
    # of the largest curvature on these 45-60 m hills)
    ref = _HILL.hessian(101.0, 77.0)
    scale = max(abs(v) for v in ref)
    assert max(abs(float(a) - b) for a, b in zip((zxx, zxy, zyy), ref)) < 1e-4 * scale
    assert dem.hessian(101.0, 77.0) == pytest.approx((float(zxx), float(zxy), float(zyy)), rel=1e-14)
    assert _HILL.__class__.__name__ == "Hills" and getattr(_HILL, "gradient_function", None) is None


@pytest.mark.parametrize("degree", [4, 7, True])
def test_spline_degree_is_validated(degree):
    with pytest.raises(ValueError, match="ElevationGrid.degree .* accepted: 3, 5"):
        ElevationGrid(np.zeros((8, 8)), 1.0, 1.0, degree=degree)
    with pytest.raises(ValueError, match="terrain.degree .* accepted: 3, 5"):
        terrain_from_spec({"type": "dem", "source": "jacksboro", "degree": degree})


def test_quintic_needs_six_samples_per_axis():
    with pytest.raises(ValueError, match="at least 6 x 6 samples for a degree-5 spline"):
        ElevationGrid(np.zeros((5, 8)), 1.0, 1.0)
    assert ElevationGrid(np.zeros((5, 8)), 1.0, 1.0, degree=3).shape == (5, 8)


def test_hills_hessian_matches_casadi_derivative_and_plane_is_flat():
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    gx, gy = _HILL.gradient(x, y)
    J = ca.Function("J", [x, y], [ca.jacobian(ca.vertcat(gx, gy), ca.vertcat(x, y))])
    for px, py in [(90.0, 70.0), (150.0, 160.0)]:
        Jv = J(px, py).full()
        assert _HILL.hessian(px, py) == pytest.approx((Jv[0, 0], Jv[0, 1], Jv[1, 1]), rel=1e-12)
    assert Plane(0.3).hessian(5.0, 7.0) == (0.0, 0.0, 0.0)


def test_dem_pointwise_hessian_is_casadis_hessian_of_the_whole_nlp():
    """On a DEM the Lagrangian Hessian assembled from per-point SX Hessians (each point's cell
    polynomial a constant input of its point function) equals CasADi's Hessian of the NLP with
    the terrain values computed outside the point function, and so do the constraints and
    their Jacobian, at a random point and random multipliers."""
    from pathlib import Path

    import trackopt
    from trackopt.solvers import transcription
    from trackopt.solvers.guess import default_guess
    from trackopt.solvers.pointwise import lagrangian_hessian

    root = Path(__file__).resolve().parent.parent
    p = trackopt.load_problem(root / "problems" / "jacksboro_ridge_energy.toml")
    nlp, parts, _ = transcription.transcribe(p, default_guess(p), 4, 3, sym=ca.MX, pointwise=True)
    w, _, _, x0, g, _, _ = nlp.arrays()
    H = lagrangian_hessian(w, parts["J_p"], parts["g_p"], parts["maps"])
    ref_nlp, ref_parts, _ = transcription.transcribe(p, default_guess(p), 4, 3, sym=ca.MX, pointwise=False)
    w2, _, _, _, g2, _, _ = ref_nlp.arrays()
    lf, lg = ca.MX.sym("lf"), ca.MX.sym("lg", g2.shape[0])
    ref = ca.Function("ref", [w2, lf, lg], [ca.triu(ca.hessian(lf * ref_parts["J"] + ca.dot(lg, g2),
                                                               w2)[0]), g2, ca.jacobian(g2, w2)])
    new = ca.Function("new", [w], [g, ca.jacobian(g, w)])
    rng = np.random.default_rng(1)
    x = x0 + 0.01 * rng.standard_normal(x0.shape)
    lam = rng.standard_normal(g.shape[0])
    Hr, gr, Jr = (np.array(ca.densify(v)) for v in ref(x, 0.7, lam))
    Hn = np.array(ca.densify(H(x, [], 0.7, lam)))
    gn, Jn = (np.array(ca.densify(v)) for v in new(x))
    assert np.abs(Hn - Hr).max() <= 1e-10 * max(1.0, np.abs(Hr).max())
    assert np.abs(gn - gr).max() <= 1e-10 * max(1.0, np.abs(gr).max())
    assert np.abs(Jn - Jr).max() <= 1e-10 * max(1.0, np.abs(Jr).max())


def test_dem_energy_time_term_counts_seconds_not_guess_durations():
    """On a DEM the duration term of an energy objective is time_regularisation * T / 10 s,
    whatever the guess's duration; on analytic terrain it stays time_regularisation * T / T_guess."""
    from pathlib import Path

    import trackopt
    from trackopt.solvers.transcription import DEM_TIME_UNIT, time_term

    root = Path(__file__).resolve().parent.parent
    dem = trackopt.load_problem(root / "problems" / "jacksboro_ridge_energy.toml")
    plane = trackopt.load_problem(root / "problems" / "gentle_climb.toml")
    w = dem.solver.time_regularisation
    assert time_term(dem, 0.5, 1500.0) == pytest.approx(w * 1500.0 / DEM_TIME_UNIT)
    assert time_term(plane, 0.5, 1500.0) == pytest.approx(plane.solver.time_regularisation * 0.5)
