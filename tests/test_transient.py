"""The transient 3-DOF model (Tang et al. 2017, eqs. 13-24 on a slope) and the simulator: symmetry, heading
independence on flat ground, straight running, gravity, steady state = steady_turn, and the
comparison with the quasi-steady model."""

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
import pytest

import trackopt
from trackopt import _sym as s
from trackopt.models.steady_turn import steady_turn
from trackopt.models.transient import (OUTPUT_NAMES, transient_function,
                                       transient_outputs_function)
from trackopt.simulation import simulate
from trackopt.terrain import Plane, Terrain

TANG, SAND = trackopt.vehicles["tang2017"], trackopt.soils["tang_sand"]
APC, CLAY = trackopt.vehicles["apc"], trackopt.soils["new_ground_clay"]
FLAT = Plane()
R = TANG.sprocket_radius


def rates(veh, soil, terrain, x, u, **kw):
    f = transient_function(veh, soil, terrain, **kw)
    return np.asarray(f(x, u), dtype=float).ravel()


def test_rhs_is_one_casadi_function_with_named_io():
    f = transient_function(TANG, SAND, FLAT)
    assert isinstance(f, ca.Function)
    assert f.name_in() == ["x", "u"] and f.name_out() == ["xdot"]
    assert f.size1_in(0) == 6 and f.size1_in(1) == 2
    assert transient_function(TANG, SAND, FLAT) is f          # built once, cached


def test_sprocket_state_variant_integrates_the_rates():
    f = transient_function(TANG, SAND, FLAT, sprocket_states=True)
    assert f.size1_in(0) == 8
    x = [0, 0, 0.1, 10.0, 0.0, 0.05, 10.0 / R, 10.2 / R]
    xdot = np.asarray(f(x, [0.3, -0.2])).ravel()
    np.testing.assert_allclose(xdot[6:], [0.3, -0.2])
    plain = rates(TANG, SAND, FLAT, x[:6], x[6:])
    np.testing.assert_allclose(xdot[:6], plain, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("veh,soil", [(TANG, SAND), (APC, CLAY)], ids=["tang", "apc"])
@pytest.mark.parametrize("slope", [0.0, 0.2])
def test_left_right_mirror(veh, soil, slope):
    """Mirroring the state (y, yaw, v, omega -> -) and swapping the sprockets mirrors the rates;
    on the slope the mirror also reflects the uphill direction (here along +x, so about x)."""
    ter = Plane(slope, 0.0)
    r = veh.sprocket_radius
    x = np.array([1.0, 2.0, 0.3, 6.0, -0.2, 0.15])
    u = np.array([5.8 / r, 6.6 / r])
    a = rates(veh, soil, ter, x, u)
    xm = x * np.array([1, -1, -1, 1, -1, -1])
    b = rates(veh, soil, ter, xm, u[::-1])
    np.testing.assert_allclose(b, a * np.array([1, -1, -1, 1, -1, -1]), rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("yaw", np.radians([0, 37, 90, 180, 251]))
def test_flat_ground_is_heading_independent(yaw):
    x0 = np.array([0.0, 0.0, 0.0, 8.0, -0.1, 0.1])
    u = np.array([7.8 / R, 8.4 / R])
    ref = rates(TANG, SAND, FLAT, x0, u)
    x = x0.copy()
    x[2] = yaw
    got = rates(TANG, SAND, FLAT, x, u)
    np.testing.assert_allclose(got[3:], ref[3:], rtol=1e-10, atol=1e-10)
    # the planar velocity turns with the yaw
    c, sn = math.cos(yaw), math.sin(yaw)
    np.testing.assert_allclose(got[:2], [c * ref[0] - sn * ref[1], sn * ref[0] + c * ref[1]],
                               atol=1e-10)


@pytest.mark.parametrize("veh,soil", [(TANG, SAND), (APC, CLAY)], ids=["tang", "apc"])
def test_straight_running_has_no_yaw(veh, soil):
    r = veh.sprocket_radius
    w = 8.0 / r
    xdot = rates(veh, soil, FLAT, [0, 0, 0.4, 8.0, 0.0, 0.0], [w, w])
    assert xdot[4] == pytest.approx(0.0, abs=1e-12) and xdot[5] == pytest.approx(0.0, abs=1e-12)
    t = np.linspace(0.0, 5.0, 11)
    sim = simulate(veh, soil, FLAT, np.full((t.size, 2), w), t, x0=[0, 0, 0, 7.0, 0, 0])
    assert sim.status == "ok"
    assert np.max(np.abs(sim.omega)) < 1e-12 and np.max(np.abs(sim.y)) < 1e-9


def test_standstill_is_an_equilibrium_on_flat_ground():
    xdot = rates(TANG, SAND, FLAT, [0, 0, 0, 0, 0, 0], [0, 0])
    np.testing.assert_allclose(xdot, 0.0, atol=1e-12)


@pytest.mark.parametrize("psi_deg", [0, 90, 180, -90])
def test_gravity_components_on_a_slope(psi_deg):
    """Sliding freely (sprockets turning with the ground, no slip yet) the body accelerates with
    gravity alone: u' = -g sin(a) cos(psi), v' = +g sin(a) sin(psi) (docs/conventions.md)."""
    alpha = math.radians(20)
    ter = Plane(alpha, math.pi / 2)            # uphill = north
    yaw = math.pi / 2 + math.radians(psi_deg)  # heading psi from uphill
    V = 5.0
    xdot = rates(TANG, SAND, ter, [0, 0, yaw, V, 0, 0], [V / R, V / R])
    psi = math.radians(psi_deg)
    # 1e-8: the slip-direction regularisation (eps_s = 1e-4 m/s) and the terrain's 1e-9 gradient
    assert xdot[3] == pytest.approx(-9.81 * math.sin(alpha) * math.cos(psi), abs=1e-7)
    assert xdot[4] == pytest.approx(9.81 * math.sin(alpha) * math.sin(psi), abs=1e-7)
    # planar motion: the fall-line component is foreshortened by cos(alpha)
    up = math.radians(psi_deg) == 0 or abs(psi_deg) == 180
    if up:
        assert math.hypot(xdot[0], xdot[1]) == pytest.approx(V * math.cos(alpha), rel=1e-8)
    else:
        assert math.hypot(xdot[0], xdot[1]) == pytest.approx(V, rel=1e-8)


@dataclass(frozen=True)
class Hill(Terrain):
    """An analytic Gaussian hill (stands in for a DEM: slope and fall line vary in space)."""

    height: float = 20.0
    width: float = 60.0

    def elevation(self, x, y):
        return self.height * s.exp(-(x * x + y * y) / (self.width**2))

    def gradient(self, x, y):
        e = self.elevation(x, y)
        return -2 * x / self.width**2 * e, -2 * y / self.width**2 * e


def test_a_spatially_varying_terrain_works_through_the_terrain_interface():
    hill = Hill()
    t = np.linspace(0, 10, 21)
    sim = simulate(TANG, SAND, hill, np.column_stack([np.full(21, 5 / R), np.full(21, 5.2 / R)]),
                   t, x0=[-60.0, -20.0, 0.3, 5.0, 0.0, 0.0])
    assert sim.status == "ok"
    assert np.all(np.isfinite(sim.x)) and np.all(sim.slope > 0.0)
    assert np.ptp(sim.heading) > 0.1     # the heading on the slope changes as it drives past


@pytest.mark.parametrize("case", ["tang", "apc", "tang-cg-rearward-dual"])
def test_simulated_steady_state_equals_steady_turn(case):
    veh, soil = (APC, CLAY) if case == "apc" else (TANG, SAND)
    kw = {}
    if case == "tang-cg-rearward-dual":
        veh, kw = veh.replace(cg_offset=-0.2), dict(pressure="dual:0.15")
    ur, delta = 7.0, 0.08
    st = steady_turn(veh, soil, speed=ur, speed_difference_ratio=delta, speed_reference="sprocket",
                     **kw)
    assert st.ok
    t = np.linspace(0.0, 40.0, 41)
    u = np.column_stack([np.full(t.size, st.sprocket_speed_left),
                         np.full(t.size, st.sprocket_speed_right)])
    sim = simulate(veh, soil, FLAT, u, t, x0=[0, 0, 0, ur, 0, 0], **kw)
    assert sim.status == "ok"
    assert sim.omega[-1] == pytest.approx(st.yaw_rate, rel=1e-6)
    assert sim.v[-1] == pytest.approx(st.outputs["v"], rel=1e-6)
    assert sim.u[-1] == pytest.approx(st.outputs["u"], rel=1e-8)
    for name in ("Fx_left", "Fx_right", "Fy_left", "W_right", "power_right"):
        assert sim.outputs[name][-1] == pytest.approx(st.outputs[name], rel=1e-5, abs=1e-3)


def test_outputs_function_names_and_values():
    f = transient_outputs_function(TANG, SAND, FLAT)
    assert tuple(f.name_out()) == OUTPUT_NAMES
    out = f([0, 0, 0, 10.0, -0.05, 0.05], [9.9 / R, 10.3 / R])
    d = dict(zip(OUTPUT_NAMES, (float(v) for v in out)))
    assert d["W_left"] + d["W_right"] == pytest.approx(TANG.weight, rel=1e-12)
    assert d["W_right"] > d["W_left"]          # left turn: the right track is outer
    assert d["slip_right"] > 0 > d["slip_left"]


def test_load_transfer_from_acceleration_moves_the_centre_of_pressure_back():
    """Accelerating (rim speeds ahead of the ground speed) moves the pressure centroid rearward
    by h a_x / g (docs/physics.md), and with load_iterations=1 a_x is the actual acceleration."""
    f = transient_outputs_function(TANG, SAND, FLAT, load_iterations=1)
    out = dict(zip(OUTPUT_NAMES, (float(v) for v in f([0, 0, 0, 5.0, 0, 0], [5.5 / R, 5.5 / R]))))
    assert out["a_x"] > 0.5
    f2 = transient_outputs_function(TANG, SAND, FLAT, load_iterations=3)
    out2 = dict(zip(OUTPUT_NAMES, (float(v) for v in f2([0, 0, 0, 5.0, 0, 0], [5.5 / R, 5.5 / R]))))
    # the fixed point: centroid = -h a_x / g with the a_x the forces give. The iteration contracts
    # by ~0.16 per pass here (a rear-loaded patch on sand gives more thrust): 3 passes are within
    # 1e-3, the default single pass within 20 % of it (transients only; steady turns are exact)
    assert out2["centroid"] == pytest.approx(-TANG.cg_height * out2["a_x"] / 9.81, rel=1e-3)
    assert out["centroid"] == pytest.approx(out2["centroid"], rel=0.2)


@pytest.mark.parametrize("veh,soil,couple_tol", [("tang2017", "tang_sand", 1.15),
                                                 ("kar", "dry_sandy_loam", 3.0)])
def test_quasi_steady_and_transient_agree_on_sign_and_magnitude_in_a_gentle_turn(veh, soil,
                                                                                 couple_tol):
    """Gentle turn (Delta u/u = 0.05 at 5 m/s, R = 68-84 m) on cohesionless soils: the quasi-steady
    model (empirical mu(R) of Milićević & Blagojević 2023, eq. 19) and the transient one (shear integrated over the
    patch) agree on the signs of the total force and of the steering couple (F_R - F_L)/2 and on
    the outer track's force. Measured: Tang on sand within 10 % on both tracks (couple 0.92);
    Kar on dry sandy loam: the total agrees to 0.5 % (both are rolling resistance), the couple
    of the transient model is 2.4x the quasi-steady one, so the inner track brakes (-4.9 kN) where
    the quasi-steady model still drives it (+2.6 kN). Why: with K = 25 mm the lateral shear
    saturates at small slip, so the moment of turning resistance stays near mu G L / 4 for gentle
    turns, while the empirical mu(R) falls like B/R; Tang's K = 0.12 m keeps the transient
    moment proportional to curvature, like mu(R)."""
    V, S = trackopt.vehicles[veh], trackopt.soils[soil]
    tr = steady_turn(V, S, speed=5.0, speed_difference_ratio=0.05)
    assert tr.ok
    qs = trackopt.steady_state(V, S, slope=0.0, heading=0.0, speed=tr.speed, curvature=tr.curvature)
    # transient sprocket force = thrust; quasi-steady F includes the track's own resistance too
    tl, trr = tr.outputs["thrust_left"], tr.outputs["thrust_right"]
    ql, qr = float(qs.F_left), float(qs.F_right)
    assert np.sign(tl + trr) == np.sign(ql + qr) and (tl + trr) / (ql + qr) == pytest.approx(1, abs=0.1) \
        or abs(ql + qr) < 0.01 * V.weight
    ratio = (trr - tl) / (qr - ql)
    assert 1 / couple_tol < ratio < couple_tol
    assert np.sign(trr) == np.sign(qr) and 0.5 < trr / qr < 2.0
