"""The quasi-steady slope model (docs/physics.md): papers' relations, symmetries and smoothness."""

import itertools
import math

import casadi as ca
import numpy as np
import pytest

import trackopt
from trackopt.models.steady_state import INPUTS, OUTPUT_NAMES

KAR, SAND = trackopt.vehicles["kar"], trackopt.soils["dry_sand"]
TANG, LOAM = trackopt.vehicles["tang2017"], trackopt.soils["sandy_loam"]   # a Bekker soil
G = 9.81
CASES = [("kar", "dry_sand"), ("tang2017", "sandy_loam"), ("apc", "new_ground_clay")]


def model(v, s, **kw):
    kw.setdefault("accel", 0.0)
    return trackopt.steady_state(trackopt.vehicles[v], trackopt.soils[s], **kw)


@pytest.mark.parametrize("v,s", CASES)
def test_left_turn_at_psi_mirrors_right_turn_at_minus_psi(v, s):
    psi = np.radians(np.arange(-180, 181, 15.0))
    kw = dict(slope=np.radians(15), speed=3.0, accel=0.2)
    a = model(v, s, heading=psi, curvature=1 / 12.0, **kw)
    b = model(v, s, heading=-psi, curvature=-1 / 12.0, **kw)
    for q in ("F", "W", "Fmax", "slip", "power", "sprocket_speed", "traction_margin"):
        np.testing.assert_allclose(getattr(a, f"{q}_left"), getattr(b, f"{q}_right"), rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(getattr(a, f"{q}_right"), getattr(b, f"{q}_left"), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(a.turning_moment, b.turning_moment, rtol=1e-12)
    np.testing.assert_allclose(a.offset, b.offset, rtol=1e-12, atol=1e-12)   # longitudinal: keeps sign
    np.testing.assert_allclose(a.lateral_demand, -b.lateral_demand, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("v,s", CASES)
def test_flat_ground_is_heading_independent(v, s):
    r = model(v, s, slope=0.0, heading=np.linspace(-np.pi, np.pi, 37), speed=4.0, curvature=-1 / 30)
    for name in OUTPUT_NAMES:
        vals = getattr(r, name)
        np.testing.assert_allclose(vals, vals[0], rtol=1e-12, atol=1e-12, err_msg=name)


@pytest.mark.parametrize("v,s", CASES)
def test_straight_driving_on_flat_ground_splits_the_resistance_equally(v, s):
    veh, soil = trackopt.vehicles[v], trackopt.soils[s]
    r = model(v, s, slope=0.0, heading=0.3, speed=5.0, curvature=0.0, accel=0.5)
    W = veh.weight / 2
    own = (trackopt.rolling_resistance(soil, W, 5.0)
           + trackopt.compaction_resistance(soil, W, veh.contact_length, veh.track_width)
           + trackopt.bulldozing_resistance(soil, W, veh.contact_length, veh.track_width))
    expected = own + 0.5 * veh.mass_coefficient * veh.mass * 0.5
    assert r.F_left == pytest.approx(r.F_right, rel=1e-12)
    assert r.F_left == pytest.approx(expected, rel=1e-5)   # loads pass through a smooth pos (1e-6 G)
    assert r.W_left == pytest.approx(W) and r.turning_moment == pytest.approx(0.0, abs=1e-3 * W)


def wong_thrusts(veh, soil, V, R, mu_t):
    """Al-Milli et al. (2007), eqs. 4-10 written out (flat ground, constant mu_t): outer and inner thrusts."""
    W, l, B, h = veh.weight, veh.contact_length, veh.tread, veh.cg_height
    ay = V**2 / R
    s0 = l * ay / (2 * mu_t * G)                                     # eq. 4
    Mr = mu_t * W * l / 4 * (1 - (ay / (mu_t * G)) ** 2)             # eq. 5
    Ro = (W / 2 + h * W * ay / (B * G)) * soil.rolling_f0            # eq. 6
    Ri = (W / 2 - h * W * ay / (B * G)) * soil.rolling_f0            # eq. 7
    CF = W * ay * s0 / (G * R)                                       # eq. 8, shared by both tracks
    return Ro + CF / 2 + Mr / B, Ri + CF / 2 - Mr / B                # eqs. 9-10


@pytest.mark.parametrize("V,R", [(0.0447, 5.0), (2.235, 10.0), (4.47, 25.0), (6.25, 60.0)])
def test_flat_thrusts_equal_wongs_equations(V, R):
    r = trackopt.steady_state(KAR, SAND, slope=0.0, heading=0.0, speed=V, curvature=1 / R)
    Fo, Fi = wong_thrusts(KAR, SAND, V, R, float(r.mu))
    # 2e-4: the smooth corner of Mr where the turn centre leaves the patch (PIVOT_EPS = 1e-2) adds
    # eps^2 / (4 (1 - r^2)) relative to 1 - r^2
    assert r.F_right == pytest.approx(Fo, rel=2e-4)
    assert r.F_left == pytest.approx(Fi, rel=2e-4, abs=1.0)


def eq24(veh, soil, alpha, psi, V, R):
    """Milićević & Blagojević (2023), eqs. 19, 22, 24 in their printed radius form (with the sin/cos of eq. 20 as in
    eqs. 21-26): mu, s0 and Mr for a left turn of radius R > 0."""
    mu = soil.lateral_coefficient_max(veh) / (soil.a_e + (1 - soil.a_e) * (R / veh.tread + 0.5))
    q = V**2 / (G * R) - math.sin(alpha) * math.sin(psi)
    s0 = veh.contact_length / 2 * q / (mu * math.cos(alpha))
    Mr = mu * veh.weight * math.cos(alpha) * veh.contact_length / 4 * (
        1 - ((math.sin(alpha) * math.sin(psi) - V**2 / (G * R)) / (mu * math.cos(alpha))) ** 2)
    return mu, s0, Mr, q


@pytest.mark.parametrize("alpha,psi,V,R", [(0.0, 0.0, 1.0, 5.0), (10, 0, 3.0, 8.0), (20, 5, 1.0, 3.0),
                                           (20, -10, 2.0, 4.0), (30, 180, 0.5, 2.0), (5, 40, 4.0, 20.0)])
def test_agrees_with_milicevic2023_eq24_inside_the_patch(alpha, psi, V, R):
    a, p = math.radians(alpha), math.radians(psi)
    mu, s0, Mr, q = eq24(KAR, SAND, a, p, V, R)
    assert abs(q) < 0.95 * mu * math.cos(a), "case must have the turn centre inside the patch"
    r = trackopt.steady_state(KAR, SAND, slope=a, heading=p, speed=V, curvature=1 / R)
    # tolerances: the smooth pos/clip corners (PIVOT_EPS = 1e-2) add eps^2/(4 (1 - r^2)) relative
    assert r.mu == pytest.approx(mu, rel=5e-6)   # |kappa| smoothed over 1e-4 1/m: eps^2/(2 kappa^2)
    assert r.offset == pytest.approx(s0, rel=5e-4, abs=1e-6)
    assert r.turning_moment == pytest.approx(Mr, rel=5e-4)
    assert r.pivot_margin > 0


def test_straight_across_a_side_slope_crabs_with_no_turning_moment():
    r = trackopt.steady_state(KAR, SAND, slope=math.radians(15), heading=math.pi / 2, speed=2.0,
                              curvature=0.0)
    assert r.pivot_margin < 0 and r.turning_moment == pytest.approx(0.0, abs=1e-6 * KAR.weight)
    assert r.side_slide_margin > 0   # 15 deg on dry sand holds sideways
    # the downhill (left) track carries more load
    assert r.W_left > r.W_right


@pytest.mark.parametrize("v,s", [("kar", "dry_sand"), ("tang2017", "sandy_loam"),
                                 ("apc", "dry_sandy_loam")])
def test_inner_track_brakes_below_the_free_turning_radius(v, s):
    """Milićević & Blagojević (2023), §6 / Fig. 10: on flat ground the inner track's force falls
    with R and is negative for R < R0 (the free turning radius, where it is zero)."""
    # from R = B: below that the longitudinal centrifugal term (m V^2 kappa^2 s0, ~ kappa^3 / mu)
    # grows fast enough to make the inner force pass through a minimum (still braking)
    # (on new_ground_clay the APC's rolling resistance, 0.2, exceeds its turning resistance at every
    # R >= B, so its inner track never brakes there: that case is not in this list)
    R = np.geomspace(trackopt.vehicles[v].tread, 500.0, 400)
    r = model(v, s, slope=0.0, heading=0.0, speed=1.0, curvature=1 / R)
    inner = r.F_left
    assert np.all(np.diff(inner) > 0), "inner force increases monotonically with R"
    k = np.argmax(inner > 0)
    assert 0 < k < len(R) - 1, "there is a free turning radius inside the range"
    assert np.all(inner[:k] < 0) and np.all(inner[k:] > 0)
    assert np.all(np.diff(r.F_right) < 0), "outer force falls with R"


def test_traction_margin_is_monotone_in_soil_strength():
    kw = dict(slope=math.radians(20), heading=np.radians(np.arange(0, 360, 10.0)), speed=2.0,
              curvature=1 / 10)
    # mu_max fixed: by default it is tan(phi), and a larger turning resistance is not 'stronger soil'
    base = SAND.replace(mu_max=math.tan(SAND.friction_angle))
    weak = trackopt.steady_state(KAR, base, **kw)
    for soil in (base.replace(cohesion=3000.0), base.replace(friction_angle=math.radians(32))):
        strong = trackopt.steady_state(KAR, soil, **kw)
        assert np.all(strong.traction_margin_left > weak.traction_margin_left)
        assert np.all(strong.traction_margin_right > weak.traction_margin_right)
        assert np.all(strong.side_slide_margin > weak.side_slide_margin)


def test_numpy_and_casadi_function_agree():
    f = trackopt.steady_state_function(TANG, LOAM)
    pts = np.array(list(itertools.product([0.0, 0.3], [0.0, 1.0, -2.5], [0.0, 0.5, 8.0],
                                          [0.0, 0.05, -0.3], [-0.5, 0.0]))).T
    fm = f.map(pts.shape[1])
    out = fm(*[pts[i] for i in range(5)])
    r = trackopt.steady_state(TANG, LOAM, slope=pts[0], heading=pts[1], speed=pts[2], curvature=pts[3],
                              accel=pts[4])
    for name, val in zip(OUTPUT_NAMES, out):
        np.testing.assert_allclose(np.asarray(val).ravel(), getattr(r, name), rtol=1e-10, atol=1e-9,
                                   err_msg=name)


def _jacobian_function(vehicle, soil):
    f = trackopt.steady_state_function(vehicle, soil)
    x = ca.SX.sym("x", len(INPUTS))
    y = ca.vertcat(*f(*ca.vertsplit(x)))
    return ca.Function("J", [x], [y, ca.jacobian(y, x)])


GRID = np.array(list(itertools.product(
    [0.0, 1e-8, 0.2, 0.6], [0.0, np.pi, -np.pi, np.pi / 2, -2.0, 1e-9],
    [0.0, 1e-9, 0.01, 2.0, 15.0], [0.0, 1e-12, -1e-7, 1e-5, 0.02, -0.5, 2.0], [0.0, -1.0])))


@pytest.mark.parametrize("v,s", CASES + [("scale_atv", "snow")])
def test_no_nan_and_finite_jacobians_over_a_dense_grid(v, s):
    J = _jacobian_function(trackopt.vehicles[v], trackopt.soils[s]).map(len(GRID))
    y, jac = (np.asarray(a) for a in J(GRID.T))
    assert np.all(np.isfinite(y)), f"non-finite outputs at {GRID[~np.all(np.isfinite(y), axis=0)][:3]}"
    assert np.all(np.isfinite(jac))


@pytest.mark.parametrize("alpha,psi", [(0.0, 0.0), (0.2, 0.0), (0.2, 1.2), (0.4, math.pi)])
def test_c1_through_straight_driving(alpha, psi):
    """The Jacobian is continuous across kappa = 0: its jump J(+d) - J(-d) shrinks in proportion
    to d (a kink would leave a jump of fixed size). The regularisation width is 1e-4 1/m, so d is
    taken well below it."""
    J = _jacobian_function(KAR, SAND)

    def jump(d):
        return np.asarray(J([alpha, psi, 3.0, d, 0.0])[1]) - np.asarray(J([alpha, psi, 3.0, -d, 0.0])[1])

    big, small = np.abs(jump(1e-6)), np.abs(jump(1e-7))
    # where the jump is not already negligible it must fall ~10x when d does
    assert np.all(small <= 0.15 * big + 1e-4)   # 1e-4 in SI units: round-off of entries ~1e5


def test_c1_at_standstill():
    J = _jacobian_function(KAR, SAND)
    _, a = J([0.1, 0.5, 0.0, 0.05, 0.0])
    _, b = J([0.1, 0.5, 1e-8, 0.05, 0.0])
    a, b = np.asarray(a), np.asarray(b)
    assert np.all(np.abs(a - b) <= 1e-3 * np.abs(a) + 1e-2)   # SI units: N, W, rad/s per input


def test_slips_and_powers_are_consistent():
    r = trackopt.steady_state(KAR, SAND, slope=0.1, heading=0.4, speed=3.0, curvature=1 / 15)
    for side in ("left", "right"):
        F, i, v = (float(getattr(r, f"{q}_{side}")) for q in ("F", "slip", "speed"))
        rim = v / (1 - i)
        assert float(getattr(r, f"sprocket_speed_{side}")) * KAR.sprocket_radius == pytest.approx(rim)
        assert float(getattr(r, f"power_{side}")) == pytest.approx(F * rim)
        assert float(getattr(r, f"torque_{side}")) == pytest.approx(F * KAR.sprocket_radius)
        W = float(getattr(r, f"W_{side}"))
        # 1e-6: the direction of each track's motion is smoothed over 1 mm/s (SPEED_EPS)
        assert trackopt.thrust(SAND, i, W, KAR.contact_length, KAR.track_width) == pytest.approx(F, rel=1e-6)


def test_broadcasting_shapes():
    r = trackopt.steady_state(KAR, SAND, slope=0.1, heading=np.zeros((3, 1)), speed=np.ones(4),
                              curvature=0.1)
    assert r.F_left.shape == (3, 4) and r.worst_margin.shape == (3, 4)
    assert r.binding_limit.shape == (3, 4)


@pytest.mark.parametrize("kw,msg", [(dict(slope=-0.1), "slope"), (dict(slope=1.6), "slope"),
                                    (dict(speed=-1.0), "speed"), (dict(speed=np.nan), "speed")])
def test_bad_inputs_name_the_argument(kw, msg):
    base = dict(slope=0.1, heading=0.0, speed=1.0, curvature=0.0)
    with pytest.raises(ValueError, match=msg):
        trackopt.steady_state(KAR, SAND, **{**base, **kw})
