"""Terramechanics primitives against the papers' relations, written out independently here."""

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import trackopt
from trackopt.models import terramechanics as tm

SAND = trackopt.soils["dry_sand"]
KAR = trackopt.vehicles["kar"]
L, B_TRACK = KAR.contact_length, KAR.track_width


def wong_fmax(c, phi, K, W, l, b):
    """Al-Milli et al. (2007), eq. 31 written out: Fmax = (A c + W tan phi)(1 - K/l (1 - exp(-l/K)))."""
    A = b * l
    return (A * c + W * math.tan(phi)) * (1 - K / l * (1 - math.exp(-l / K)))


@pytest.mark.parametrize("soil", ["dry_sand", "dry_sandy_loam", "tang_sand", "new_ground_clay", "clay"])
@pytest.mark.parametrize("W", [1e3, 5e4, 2e5])
def test_fmax_is_wongs_expression(soil, W):
    s = trackopt.soils[soil]
    ours = trackopt.max_tractive_effort(s, W, L, B_TRACK)
    assert ours == pytest.approx(wong_fmax(s.cohesion, s.friction_angle, s.shear_modulus, W, L, B_TRACK),
                                 rel=1e-12)


def test_fmax_of_kar_on_dry_sand_is_about_48_6_kN():
    """Al-Milli et al. (2007), Fig. 7 draws Fmax for the Kar vehicle on dry sand: 48.6 kN per track at W/2."""
    assert trackopt.max_tractive_effort(SAND, KAR.weight / 2, L, B_TRACK) / 1e3 == pytest.approx(48.57, abs=0.01)


@pytest.mark.parametrize("F", [-45e3, -20e3, -1.0, -1e-3, 0.0, 1e-6, 1.0, 100.0, 1e4, 3e4, 47e3, 48.5e3])
def test_slip_inverse_round_trips(F):
    W = 89e3
    i = trackopt.slip_for_thrust(SAND, F, W, L, B_TRACK)
    assert trackopt.thrust(SAND, i, W, L, B_TRACK) == pytest.approx(F, rel=1e-10, abs=1e-8)
    assert np.sign(i) == np.sign(F)


def test_slip_inverse_against_lambert_w():
    """Independent closed form: 1 - w x = exp(-x) has root x = 1/w + W0(-exp(-1/w)/w)."""
    from scipy.special import lambertw
    W = 50e3
    cap = tm.tractive_capacity(SAND, W, L, B_TRACK)
    for u in (1e-4, 0.01, 0.3, 0.7, 0.95, 0.999):
        w = 1 - u
        x = 1 / w + lambertw(-math.exp(-1 / w) / w, 0).real
        i_ref = x * SAND.shear_modulus / L
        assert trackopt.slip_for_thrust(SAND, u * cap, W, L, B_TRACK) == pytest.approx(i_ref, rel=1e-9)


def test_thrust_at_full_slip_is_fmax_and_law_is_odd():
    W = 70e3
    assert trackopt.thrust(SAND, 1.0, W, L, B_TRACK) == trackopt.max_tractive_effort(SAND, W, L, B_TRACK)
    i = np.linspace(-1, 1, 41)
    np.testing.assert_allclose(trackopt.thrust(SAND, -i, W, L, B_TRACK),
                               -trackopt.thrust(SAND, i, W, L, B_TRACK), rtol=1e-14)


def test_thrust_slip_law_is_smooth_through_zero_slip():
    i = ca.SX.sym("i")
    F = tm.thrust(SAND, i, 60e3, L, B_TRACK)
    f = ca.Function("f", [i], [F, ca.jacobian(F, i)])
    cap = tm.tractive_capacity(SAND, 60e3, L, B_TRACK)
    for x in (-1e-6, -1e-9, 0.0, 1e-9, 1e-6, 1e-5):
        val, der = (float(v) for v in f(x))
        assert math.isfinite(val) and math.isfinite(der)
        assert der == pytest.approx(cap * L / (2 * SAND.shear_modulus), rel=2e-3)   # F ~ cap i l/(2K)


def test_slip_inverse_symbolic_matches_numeric_and_has_finite_derivative():
    F = ca.SX.sym("F")
    expr = tm.slip_for_thrust(SAND, F, 89e3, L, B_TRACK)
    f = ca.Function("f", [F], [expr, ca.jacobian(expr, F)])
    for val in (-3e4, -1.0, 0.0, 1e-7, 2e4, 4.8e4):
        i, di = (float(v) for v in f(val))
        assert i == pytest.approx(float(tm.slip_for_thrust(SAND, val, 89e3, L, B_TRACK)), rel=1e-12, abs=1e-300)
        assert math.isfinite(di) and di > 0


BEKKER = trackopt.soils["dry_sand_bekker"]


def test_sinkage_is_bekker():
    W = 80e3
    p = W / (L * B_TRACK)
    z = (p / (BEKKER.k_c / B_TRACK + BEKKER.k_phi)) ** (1 / BEKKER.n)
    assert trackopt.sinkage(BEKKER, W, L, B_TRACK) == pytest.approx(z, rel=1e-6)


def test_compaction_equals_the_work_of_eq_9_per_unit_length():
    """Correction of Milićević & Blagojević (2023), eq. 10: Rc is the compaction work of eq. 8
    divided by l, which gives the exponent (n+1)/n. Integrate p(z) numerically from 0 to z0 and compare."""
    from scipy.integrate import quad
    W = 80e3
    k = BEKKER.k_c / B_TRACK + BEKKER.k_phi
    z0 = trackopt.sinkage(BEKKER, W, L, B_TRACK)
    work = B_TRACK * L * quad(lambda z: k * z**BEKKER.n, 0, z0)[0]
    assert trackopt.compaction_resistance(BEKKER, W, L, B_TRACK) == pytest.approx(work / L, rel=1e-5)


def test_bulldozing_is_milicevic2023_eq11():
    soil = BEKKER.replace(K_pc=10.0, K_pgamma=5.0, unit_weight=15e3)
    W = 80e3
    z0 = trackopt.sinkage(soil, W, L, B_TRACK)
    ref = B_TRACK * (soil.cohesion * z0 * 10.0 + 0.5 * z0**2 * 15e3 * 5.0)
    assert trackopt.bulldozing_resistance(soil, W, L, B_TRACK) == pytest.approx(ref, rel=1e-9)


def test_firm_ground_has_no_sinkage_resistance():
    assert trackopt.compaction_resistance(SAND, 80e3, L, B_TRACK) == 0.0
    assert trackopt.bulldozing_resistance(SAND, 80e3, L, B_TRACK) == 0.0


def test_bekker_terms_finite_and_smooth_when_the_track_lifts_off():
    W = ca.SX.sym("W")
    e = tm.compaction_resistance(BEKKER, W, L, B_TRACK) + tm.sinkage(BEKKER, W, L, B_TRACK)
    f = ca.Function("f", [W], [e, ca.jacobian(e, W)])
    for w in (-1e4, -1.0, 0.0, 1.0, 1e4):
        assert all(math.isfinite(float(v)) for v in f(w))


def test_janosi_hanamoto_shear():
    sigma, j = 3e4, 0.01
    ref = (SAND.cohesion + sigma * math.tan(SAND.friction_angle)) * (1 - math.exp(-j / SAND.shear_modulus))
    assert trackopt.shear_stress(SAND, sigma, j) == pytest.approx(ref, rel=1e-12)


def test_sprocket_speed_follows_the_shear_kinematics_in_driving_and_braking():
    """j = (1 - V/(r omega)) x under the track for either sign, so r omega = V/(1 - i) throughout:
    braking Fmax (i = -1) has the sprocket at V/2; the thrust law integrated over the patch with that
    displacement gives the law itself (checked by quadrature here)."""
    from scipy.integrate import quad
    V = 3.0
    assert trackopt.sprocket_rim_speed(V, -1.0) == pytest.approx(V / 2, rel=1e-6)
    assert trackopt.sprocket_rim_speed(V, 0.5) == pytest.approx(6.0, rel=1e-5)
    h = 1e-7
    left = (trackopt.sprocket_rim_speed(V, 0.0) - trackopt.sprocket_rim_speed(V, -h)) / h
    right = (trackopt.sprocket_rim_speed(V, h) - trackopt.sprocket_rim_speed(V, 0.0)) / h
    assert left == pytest.approx(V, rel=1e-5) and right == pytest.approx(V, rel=1e-5)
    W = 80e3
    sigma = W / (L * B_TRACK)
    for rim in (0.6 * V, 0.95 * V, 1.05 * V, 1.8 * V):
        i = 1 - V / rim
        assert trackopt.sprocket_rim_speed(V, i) == pytest.approx(rim, rel=1e-6)
        F = B_TRACK * quad(lambda x: np.sign(i) * trackopt.shear_stress(SAND, sigma, abs(i) * x), 0, L)[0]
        assert trackopt.thrust(SAND, i, W, L, B_TRACK) == pytest.approx(F, rel=1e-8)


@settings(max_examples=60, deadline=None)
@given(c=st.floats(0, 5e4), dc=st.floats(1.0, 1e4), phi=st.floats(0.0, 1.3), dphi=st.floats(1e-3, 0.2),
       W=st.floats(1e2, 3e5))
def test_fmax_monotone_in_cohesion_and_friction_angle(c, dc, phi, dphi, W):
    s = trackopt.Soil(cohesion=c, friction_angle=phi, shear_modulus=0.02)
    base = trackopt.max_tractive_effort(s, W, L, B_TRACK)
    assert trackopt.max_tractive_effort(s.replace(cohesion=c + dc), W, L, B_TRACK) > base
    assert trackopt.max_tractive_effort(s.replace(friction_angle=min(phi + dphi, 1.55)), W, L, B_TRACK) > base


def test_ijert2016_budget_to_the_printed_digits():
    """IJERT (2016), §III.A: RR = 0.8 kg, GR = 0.6944 kg, FA = 0.0815 kg, total 15.46 N, coefficient 0.39-0.4.
    The paper rounds sin(10 deg) to 0.1736; with the exact sine GR = 0.6946 kg (3e-4 relative)."""
    atv = trackopt.vehicles["scale_atv"]
    b = trackopt.tractive_effort_budget(atv.mass, 0.2, math.radians(10), 0.2, 1.0)
    g = trackopt.GRAVITY
    assert b["rolling"] / g == pytest.approx(0.8, abs=5e-5)
    assert b["grade"] / g == pytest.approx(0.6944, rel=5e-4)
    assert b["acceleration"] / g == pytest.approx(0.0815, abs=5e-5)
    assert b["total"] == pytest.approx(15.46, abs=0.005)
    assert 0.39 <= b["coefficient"] <= 0.40
    assert atv.weight == pytest.approx(39.24)
