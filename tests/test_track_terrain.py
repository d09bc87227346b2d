"""Track-terrain model (Tang et al. 2017, eqs. 1-12): closed forms, quadrature convergence, regularisation,
symmetry and smoothness at straight running, zero slip and standstill."""


import casadi as ca
import numpy as np
import pytest

import trackopt
from trackopt.models import terramechanics as tm
from trackopt.models.pressure import DualTrapezoid, Trapezoid, Uniform
from trackopt.models.track_terrain import (Regularisation, track_forces,
                                           track_forces_function)

TANG, SAND = trackopt.vehicles["tang2017"], trackopt.soils["tang_sand"]
APC, CLAY = trackopt.vehicles["apc"], trackopt.soils["new_ground_clay"]
W_TANG = TANG.weight / 2


def forces(veh, soil, **kw):
    kw.setdefault("normal_load", veh.weight / 2)
    return np.array(track_forces(soil, length=veh.contact_length, width=veh.track_width, **kw),
                    dtype=float)


@pytest.mark.parametrize("slip", [0.002, 0.02, 0.1, 0.5, 1.0])
@pytest.mark.parametrize("case", ["tang", "apc"])
def test_straight_driving_reproduces_the_closed_form_thrust_slip_law(case, slip):
    veh, soil = (TANG, SAND) if case == "tang" else (APC, CLAY)
    rw = 10.0
    Fx, Fy, Mz = forces(veh, soil, u_t=rw * (1 - slip), v_t=0.0, omega=0.0, rim_speed=rw)
    ref = tm.thrust(soil, slip, veh.weight / 2, veh.contact_length, veh.track_width)
    # the exp(-i x / K) boundary layer at the front edge is resolved to 1e-4 by 12 nodes for
    # Tang's K = 0.12 m; Baladi's clay has K = 0.5 mm, a layer of K/i: 2e-3 at the smallest slip
    tol = 1e-4 if case == "tang" or slip >= 0.1 else 3e-3
    assert Fx == pytest.approx(ref, rel=tol)
    assert Fy == 0.0 and Mz == pytest.approx(0.0, abs=1e-9)


TURN_CASES = {
    # Tang's vehicle at 55 km/h, Delta u/u = 0.05, inner and outer track (values of a steady turn)
    "tang-outer": dict(veh=TANG, soil=SAND, u_t=15.49, v_t=-0.26, omega=0.24, rim_speed=15.64),
    "tang-inner": dict(veh=TANG, soil=SAND, u_t=14.81, v_t=-0.26, omega=0.24, rim_speed=14.88),
    "tang-dual": dict(veh=TANG, soil=SAND, u_t=15.49, v_t=-0.26, omega=0.24, rim_speed=15.64,
                      pressure=DualTrapezoid(-0.15)),
    "tang-trapezoid": dict(veh=TANG, soil=SAND, u_t=15.49, v_t=-0.26, omega=0.24, rim_speed=15.64,
                           pressure=Trapezoid(), centroid=-0.3),
    # Baladi's APC on clay (K = 0.5 mm: Coulomb-like, the lateral stress flips at the pivot line)
    "apc-outer": dict(veh=APC, soil=CLAY, u_t=8.2, v_t=-0.4, omega=0.3, rim_speed=8.3),
    "apc-inner": dict(veh=APC, soil=CLAY, u_t=6.8, v_t=-0.4, omega=0.3, rim_speed=6.7),
    # reversing in a turn with the zero-slip line outside the patch
    "reverse-turn": dict(veh=APC, soil=CLAY, u_t=-2.0, v_t=0.1, omega=0.4, rim_speed=-2.2),
}
#: The zero-slip line crosses the pivot line inside the patch: the stress direction V/|V| turns
#: through 360 deg around that point, a corner singularity of all four panels that meet there.
#: Gauss-Legendre then converges algebraically (2e-3 at the default nodes, 4e-4 at (16, 4),
#: 8e-5 at (24, 6) against (200, 60) for the first case): this is the honest tolerance.
CORNER_CASES = {
    "zero-slip-line": (dict(veh=TANG, soil=SAND, u_t=10.0, v_t=0.1, omega=0.5, rim_speed=10.02),
                       5e-3),
    "pivot-turn": (dict(veh=APC, soil=CLAY, u_t=-1.0, v_t=0.0, omega=1.0, rim_speed=-1.1), 5e-3),
}


@pytest.mark.parametrize("name", list(TURN_CASES))
def test_default_quadrature_converges_to_1e_4(name):
    c = dict(TURN_CASES[name])
    veh, soil = c.pop("veh"), c.pop("soil")
    ref = forces(veh, soil, nodes=(96, 24), **c)
    got = forces(veh, soil, **c)   # default (12, 3) per panel
    scale = np.array([1.0, 1.0, 1.0 / veh.contact_length])
    err = np.abs(got - ref) * scale / np.max(np.abs(ref * scale))
    assert np.all(err < 1e-4), (got, ref, err)


@pytest.mark.parametrize("name", list(CORNER_CASES))
def test_quadrature_with_the_slip_point_inside_the_patch_converges_at_the_stated_rate(name):
    c, tol = CORNER_CASES[name]
    c = dict(c)
    veh, soil = c.pop("veh"), c.pop("soil")
    ref = forces(veh, soil, nodes=(96, 24), **c)
    scale = np.array([1.0, 1.0, 1.0 / veh.contact_length])
    errs = [np.max(np.abs(forces(veh, soil, nodes=n, **c) - ref) * scale) / np.max(np.abs(ref * scale))
            for n in ((10, 3), (24, 6))]
    assert errs[0] < tol and errs[1] < errs[0] / 5


@pytest.mark.parametrize("name", ["tang-outer", "apc-inner", "reverse-turn"])
def test_mirror_symmetry(name):
    c = dict(TURN_CASES[name])
    veh, soil = c.pop("veh"), c.pop("soil")
    a = forces(veh, soil, **c)
    c.update(v_t=-c["v_t"], omega=-c["omega"])
    if "centroid" in c:
        pass   # the centroid is longitudinal: it keeps its sign in the mirror
    b = forces(veh, soil, **c)
    np.testing.assert_allclose(b, a * np.array([1, -1, -1]), rtol=1e-9, atol=1e-6)


def test_zero_slip_stiffness_is_the_linear_law():
    """Near zero slip the thrust is capacity * i L / (2K): the regularisation keeps it linear."""
    rw, i = 10.0, 1e-7
    Fx = forces(TANG, SAND, u_t=rw * (1 - i), v_t=0.0, omega=0.0, rim_speed=rw)[0]
    cap = tm.tractive_capacity(SAND, W_TANG, TANG.contact_length, TANG.track_width)
    assert Fx == pytest.approx(cap * i * TANG.contact_length / (2 * SAND.shear_modulus), rel=1e-3)


def _function():
    return track_forces_function(SAND, TANG.contact_length, TANG.track_width, Uniform())


@pytest.mark.parametrize("point", [
    (10.0, 0.0, 0.0, 10.0, W_TANG, 0.0),      # straight running at zero slip
    (0.0, 0.0, 0.0, 0.0, W_TANG, 0.0),        # standstill, sprockets stopped
    (0.0, 0.0, 0.3, 0.0, W_TANG, 0.0),        # yawing on the spot, sprockets stopped
    (5.0, 0.2, 0.0, 5.0, W_TANG, 0.0),        # omega = 0 with side slip
    (0.5, 0.0, 0.0, -0.5, W_TANG, 0.0),       # sprocket reversing against the motion
    (3.0, 0.0, 0.1, 3.0, 0.0, 0.0),           # lifted track
], ids=["zero-slip", "standstill", "spot-yaw", "omega0-sideslip", "reverse", "lifted"])
def test_finite_value_and_jacobian_everywhere_an_optimiser_goes(point):
    f = _function()
    x = ca.SX.sym("x", 6)
    J = ca.Function("J", [x], [ca.jacobian(ca.vertcat(*f(*[x[i] for i in range(6)])), x)])
    val = np.array([float(v) for v in f(*point)])
    jac = np.array(J(point))
    assert np.all(np.isfinite(val)) and np.all(np.isfinite(jac))
    # smooth: the Jacobian moves little under a tiny perturbation
    jac2 = np.array(J(np.array(point) + 1e-7))
    assert np.allclose(jac, jac2, rtol=1e-3, atol=1e-3 * np.max(np.abs(jac)) + 1e-9)


@pytest.mark.parametrize("point,tol", [
    ((10.0 * (1 - 1e-3), 0.0, 0.0, 10.0), 1e-4),     # small slip, straight
    ((15.49, -0.26, 0.24, 15.64), 1e-4),             # a turn (pivot line inside the patch)
    ((0.05, 0.0, 0.0, 0.1), 5e-3),                   # crawling at r omega_s = 10 eps_v, 50 % slip
], ids=["small-slip", "turn", "crawl"])
def test_results_converge_as_the_regularisation_goes_to_zero(point, tol):
    vals = []
    for f in (1.0, 0.1, 0.01):
        reg = Regularisation().scaled(f)
        vals.append(forces(TANG, SAND, u_t=point[0], v_t=point[1], omega=point[2],
                           rim_speed=point[3], reg=reg))
    scale = np.max(np.abs(vals[-1][:2]))
    d1 = np.max(np.abs(vals[0] - vals[-1])[:2]) / scale
    d2 = np.max(np.abs(vals[1] - vals[-1])[:2]) / scale
    assert d2 <= d1 + 1e-12          # converging
    assert d1 < tol                  # and the default widths are already this close to the limit


def test_standstill_regularisation_converges_to_the_saturated_stress():
    """Sprockets stopped, track dragged sideways: the exact contact time is infinite, the shear
    saturates, Fy -> -(A c + W tan phi); the capped contact time converges to it."""
    cap = tm.tractive_capacity(SAND, W_TANG, TANG.contact_length, TANG.track_width)
    errs = []
    for f in (10.0, 1.0, 0.1):
        Fy = forces(TANG, SAND, u_t=0.0, v_t=1e-3, omega=0.0, rim_speed=0.0,
                    reg=Regularisation().scaled(f))[1]
        errs.append(abs(Fy + cap) / cap)
    assert errs[0] > errs[1] > errs[2] and errs[2] < 1e-3


def test_numpy_and_casadi_give_the_same_numbers():
    c = dict(TURN_CASES["tang-outer"])
    veh, soil = c.pop("veh"), c.pop("soil")
    a = forces(veh, soil, **c)
    f = track_forces_function(soil, veh.contact_length, veh.track_width, Uniform())
    b = np.array([float(v) for v in f(c["u_t"], c["v_t"], c["omega"], c["rim_speed"],
                                      veh.weight / 2, 0.0)])
    np.testing.assert_allclose(a, b, rtol=1e-12)


def test_bad_node_count_is_a_value_error():
    with pytest.raises(ValueError, match="nodes = 0 is out of range"):
        forces(TANG, SAND, u_t=1.0, v_t=0.0, omega=0.0, rim_speed=1.0, nodes=(0, 3))


def test_bad_regularisation_width_is_a_value_error():
    with pytest.raises(ValueError, match="Regularisation.slip"):
        Regularisation(slip=-1.0)
