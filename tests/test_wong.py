"""Wong's general theory for the lateral coefficient mu_t (Al-Milli et al. 2007, §III, eqs. 11-29) and its
B-spline interpolant inside the steady-state model."""

import math

import casadi as ca
import numpy as np
import pytest

import trackopt
from trackopt.models.steady_state import INPUTS, OUTPUT_NAMES, steady_state_function
from trackopt.models.wong import WongLateral, mu_from_moment

KAR, SAND = trackopt.vehicles["kar"], trackopt.soils["dry_sand"]
FIG6_SPEEDS = (0.0447, 2.235, 4.47, 6.25)   # m/s, Al-Milli et al. (2007), Fig. 6


@pytest.fixture(scope="module")
def wong():
    return WongLateral.build(KAR, SAND)


@pytest.fixture(scope="module")
def wong_cg():
    return WongLateral.build(KAR, SAND, speeds=(0.0, 2.0, 4.0), moment="cg")


# -- the theory itself ---------------------------------------------------------------------------
@pytest.mark.parametrize("speed,radius", [(0.0447, 50.0), (2.235, 10.0), (4.47, 20.0)])
def test_direct_solve_satisfies_the_equilibrium(wong, speed, radius):
    t = wong.solve(speed, 1 / radius)
    assert t.converged and t.residual < 1e-8
    # longitudinal balance by hand: thrusts = motion resistance + longitudinal centrifugal force
    ayg = speed**2 / radius / 9.81
    W_o = KAR.weight / 2 + KAR.cg_height / KAR.tread * KAR.weight * ayg
    W_i = KAR.weight - W_o
    resist = SAND.rolling_f0 * (W_o + W_i) + KAR.mass * speed**2 / radius**2 * t.offset
    assert t.F_outer + t.F_inner == pytest.approx(resist, rel=1e-6)
    # eq. 5 with this mu_t gives back the moment it was defined from (eq. 29)
    Mr = t.mu_t * KAR.weight * KAR.contact_length / 4 * (1 - (ayg / t.mu_t) ** 2)
    assert Mr == pytest.approx(t.moment_turn_centre, rel=1e-9)


@pytest.mark.parametrize("radius", [3.0, 10.0, 100.0, 1000.0])
def test_quasi_static_mu_t_stays_below_the_track_friction(wong, radius):
    """At V -> 0 the lateral stress is at most mu sigma, so M_r <= mu W l / 4 and mu_t <= mu."""
    t = wong.solve(0.0, 1 / radius)
    assert t.converged
    assert 0.0 < t.mu_t < SAND.coulomb_friction


def test_quadrature_is_converged():
    coarse = WongLateral.build(KAR, SAND, speeds=(0.0, 3.0), radii=(5.0,), nodes=(12, 3))
    fine = WongLateral.build(KAR, SAND, speeds=(0.0, 3.0), radii=(5.0,), nodes=(24, 6))
    for v in (0.0, 3.0):
        a, b = coarse.solve(v, 0.2), fine.solve(v, 0.2)
        assert a.mu_t == pytest.approx(b.mu_t, rel=5e-3)   # 12x3 Gauss nodes: within 0.5 %


@pytest.mark.parametrize("speed", [0.0, 0.0447])
def test_the_two_moment_references_agree_without_centrifugal_force(wong, wong_cg, speed):
    for R in (4.0, 30.0):
        assert wong.solve(speed, 1 / R).mu_t == pytest.approx(wong_cg.solve(speed, 1 / R).mu_t,
                                                              rel=1e-3)


def test_mu_from_moment_inverts_eq5():
    mu, ayg = 0.37, 0.21
    W, l = 1e5, 3.0
    M = mu * W * l / 4 * (1 - (ayg / mu) ** 2)
    assert mu_from_moment(M, W, l, ayg) == pytest.approx(mu, rel=1e-12)


# -- Al-Milli et al. (2007), Fig. 6: speed dependence ----------------------------------------------------------
@pytest.mark.parametrize("radius", [3.0, 5.0, 7.0, 10.0, 15.0])
def test_mu_t_grows_with_speed_at_small_radii(wong, radius):
    """Fig. 6: 'vehicle velocity has significant influence on the value of mu_t': at R <= 15 m
    mu_t rises strictly with speed over the Fig. 6 speeds that still have a steady solution
    (at least two of them), by more than 1 % per step."""
    turns = [wong.solve(v, 1 / radius) for v in FIG6_SPEEDS]
    mus = [t.mu_t for t in turns if t.converged]
    assert len(mus) >= 2
    assert all(b > 1.01 * a for a, b in zip(mus, mus[1:]))


@pytest.mark.parametrize("radius", [20.0, 30.0])
def test_mu_t_speed_dependence_on_medium_radii(wong, radius):
    """R = 20-30 m: the two low speeds of Fig. 6 agree within 3 %; above them mu_t rises with
    speed (6.25 m/s > 4.47 m/s > 2.235 m/s)."""
    mu = [wong.solve(v, 1 / radius).mu_t for v in FIG6_SPEEDS]
    assert mu[1] == pytest.approx(mu[0], rel=0.03)
    assert mu[3] > mu[2] > mu[1]
    assert mu[3] > 1.3 * mu[0]


def test_mu_t_is_nearly_speed_independent_on_wide_turns(wong):
    mus = [wong.solve(v, 1 / 100.0).mu_t for v in FIG6_SPEEDS]
    assert max(mus) / min(mus) < 1.12


@pytest.mark.parametrize("speed", FIG6_SPEEDS[:2])
def test_mu_t_falls_with_radius_at_low_speed(wong, speed):
    R = np.geomspace(2.5, 100.0, 12)
    mu = wong.mu(speed, 1 / R)
    assert np.all(np.diff(mu) < 0)
    assert 0.1 < mu[-1] < mu[0] < 0.8            # the range of Fig. 6's axis


def test_high_speed_tight_turns_have_no_steady_solution(wong):
    """Al-Milli et al. (2007): 'convergence ... is less successful ... at high vehicle velocities'; here the
    boundary is where the turn centre reaches the end of the patch."""
    assert not wong.solve(6.25, 1 / 5.0).converged
    assert wong.solve(0.0447, 1 / 5.0).converged
    grid = wong.feasible_grid
    assert grid[0].all()                                          # V = 0: every radius
    i = wong.speeds.index(6.25)
    assert not grid[i].all()


# -- the interpolant ---------------------------------------------------------------------------
@pytest.mark.parametrize("speed,radius", [(0.3, 73.0), (1.2, 13.7), (2.6, 6.3), (3.8, 27.0),
                                          (5.6, 41.0)])
def test_interpolant_matches_the_direct_solve_off_grid(wong, speed, radius):
    direct = wong.solve(speed, 1 / radius)
    assert direct.converged
    assert float(wong.mu(speed, 1 / radius)) == pytest.approx(direct.mu_t, rel=0.015)


def test_mu_is_zero_straight_and_linear_near_it(wong):
    assert wong.mu(2.0, 0.0) == 0.0
    k = np.array([1e-7, 1e-6, 1e-5])
    ratio = wong.mu(2.0, k) / k
    assert np.all(np.isfinite(ratio)) and np.ptp(ratio) < 1e-5 * ratio[0]
    assert 5.0 < ratio[0] < 50.0                  # mu_t / kappa, m


def test_numbers_arrays_and_symbols_agree(wong):
    v, k = np.array([[0.5, 2.0, 5.0]]), np.array([[0.01], [0.2]])
    arr = wong.mu(v, k)
    assert arr.shape == (2, 3)
    assert float(wong.mu(2.0, 0.2)) == pytest.approx(arr[1, 1], rel=1e-14)
    V, K = ca.SX.sym("V"), ca.SX.sym("K")
    f = ca.Function("f", [V, K], [wong.mu(V, K)])
    assert float(f(5.0, 0.01)) == pytest.approx(arr[0, 2], rel=1e-12)
    M = ca.MX.sym("M")
    g = ca.Function("g", [M], [wong.mu(2.0 * ca.MX.ones(1, 1), M)])
    assert float(g(0.2)) == pytest.approx(arr[1, 1], rel=1e-12)


def test_inputs_outside_the_grid_are_clipped(wong):
    assert wong.mu(50.0, 0.01) == pytest.approx(wong.mu(wong.speed_max, 0.01), rel=1e-12)
    assert wong.mu(1.0, 10.0) == pytest.approx(wong.mu(1.0, wong.curvature_max), rel=1e-12)


def test_is_hashable_and_cached_by_steady_state_function(wong):
    assert hash(wong) == hash(wong)
    assert steady_state_function(KAR, SAND, wong) is steady_state_function(KAR, SAND, wong)


# -- inside the steady-state model ------------------------------------------------------------
def test_steady_state_uses_mu_t(wong):
    r = trackopt.steady_state(KAR, SAND, slope=0.0, heading=0.0, speed=2.235,
                              curvature=1 / np.array([5.0, 20.0, 80.0]), lateral=wong)
    # the model regularises |kappa| as sqrt(kappa^2 + 1e-8): 2e-5 relative at R = 80 m
    np.testing.assert_allclose(r.mu, wong.mu(2.235, 1 / np.array([5.0, 20.0, 80.0])), rtol=1e-4)
    assert np.all(r.F_right > r.F_left)                          # outer track pushes harder
    f = steady_state_function(KAR, SAND, wong)
    out = f(0.0, 0.0, 2.235, 1 / 20.0, 0.0)
    assert float(out[OUTPUT_NAMES.index("F_right")]) == pytest.approx(r.F_right[1], rel=1e-9)


@pytest.mark.parametrize("speed", [0.0, 2.0, 6.25])
@pytest.mark.parametrize("curvature", [0.0, 1e-5, -0.1])
def test_finite_jacobian_with_wong_lateral(wong, speed, curvature):
    f = steady_state_function(KAR, SAND, wong)
    x = ca.SX.sym("x", len(INPUTS))
    out = ca.vertcat(*f(*[x[i] for i in range(len(INPUTS))]))
    J = ca.Function("J", [x], [out, ca.jacobian(out, x)])
    val, jac = J([math.radians(10), 0.4, speed, curvature, 0.0])
    assert np.all(np.isfinite(np.asarray(val))) and np.all(np.isfinite(np.asarray(jac)))


# -- bad input -----------------------------------------------------------------------------------
@pytest.mark.parametrize("kw,field", [(dict(shear="coulomb"), "shear"), (dict(moment="O"), "moment"),
                                      (dict(speeds=(1.0,)), "speeds"), (dict(radii=(-1.0,)), "radii"),
                                      (dict(nodes=(0, 3)), "nodes")])
def test_bad_build_arguments_name_the_field(kw, field):
    with pytest.raises(ValueError, match=field):
        WongLateral.build(KAR, SAND, **kw)
