"""Steady turning on the transient model: Tang et al.'s (2017) under-steer parameter (eq. 27, Table 1
vehicle on Table 2 sand), its trends with the pressure distribution and the CG position,
symmetry, heading independence, straight running and failure reporting."""

import math

import numpy as np
import pytest

import trackopt
from trackopt.models.steady_turn import (difference_to_steering_ratio, kinematic_radius,
                                         steady_turn, steering_ratio_to_difference,
                                         understeer_parameter, yaw_velocity_gain)

TANG, SAND = trackopt.vehicles["tang2017"], trackopt.soils["tang_sand"]
V55 = 55 / 3.6


@pytest.fixture(scope="module")
def kappa():
    """Under-steer parameter (deg/g) at 55 km/h, Delta u/u = 0.05 (Tang et al. 2017, §5.2-5.3)."""
    cache = {}

    def k(pressure="uniform", cg_offset=0.0):
        key = (pressure, cg_offset)
        if key not in cache:
            cache[key] = understeer_parameter(TANG.replace(cg_offset=cg_offset), SAND, speed=V55,
                                              speed_difference_ratio=0.05, pressure=pressure)
        return cache[key]
    return k


def test_tang_uniform_pressure_understeer_9_23_within_5_percent(kappa):
    # ours: 9.11 deg/g (-1.3 %); kappa falls with speed (11.8 at 40 km/h, 7.6 at 70 km/h), so
    # "near 55 km/h" matters: 9.23 is met at about 54 km/h
    assert kappa("uniform") == pytest.approx(9.23, rel=0.05)


def test_tang_cg_0_2_m_rearward_understeer_7_5_within_5_percent(kappa):
    """Tang's l_x is positive REARWARD (eq. 13: v_t = v + omega l_x puts the patch centre ahead of
    the CG; §5.3 calls l_x = 0.2 'slightly rearward'), so l_x = 0.2 is cg_offset = -0.2 here, with
    uniform pressure as in the paper. Ours: 7.39 deg/g (-1.5 %). With cg_offset = +0.2 we get
    10.7, and with the pressure centroid under the CG (Trapezoid) 8.1 (+8 %)."""
    assert kappa("uniform", -0.2) == pytest.approx(7.5, rel=0.05)


#: Tang et al. (2017), §5.2: 4.1, 5.57, 9.23, 11.38 deg/g for k = -0.4, -0.2, 0, 0.2
PAPER_DUAL = {-0.4: 4.1, -0.2: 5.57, 0.0: 9.23, 0.2: 11.38}


def test_understeer_rises_with_the_dual_trapezoid_factor(kappa):
    """The trend of Tang et al. (2017), §5.2 is reproduced; the values are not: ours -0.16 / 4.77 / 9.11 /
    13.29 deg/g against the paper's 4.1 / 5.57 / 9.23 / 11.38 (eq. 26 as printed, k in 1/m^2;
    k = -0.4 and +0.2 need negative pressure there, hence allow_negative; see
    trackopt.models.pressure.DualTrapezoid)."""
    ks = sorted(PAPER_DUAL)
    vals = [kappa("uniform" if k == 0 else f"dual:{k}:allow_negative") for k in ks]
    assert all(np.diff(vals) > 0.5), vals
    assert vals[ks.index(0.0)] == pytest.approx(PAPER_DUAL[0.0], rel=0.05)


def test_understeer_falls_as_the_cg_moves_rearward(kappa):
    vals = [kappa("uniform", -lx) for lx in (0.0, 0.2, 0.4)]
    assert vals[0] > vals[1] > vals[2] > 0


def test_understeer_parameter_matches_the_turn_it_comes_from():
    r = steady_turn(TANG, SAND, speed=V55, speed_difference_ratio=0.05, pressure="uniform")
    ay = r.speed**2 / r.radius / 9.81
    k = math.degrees((0.05 - TANG.tread / r.radius) / ay)
    assert understeer_parameter(TANG, SAND, speed=V55, pressure="uniform") == pytest.approx(k, rel=1e-9)
    g = yaw_velocity_gain(TANG, SAND, speeds=[V55], pressure="uniform")
    assert g[0] == pytest.approx(r.yaw_rate / 0.05, rel=1e-9)


def test_yaw_velocity_gain_saturates_with_speed_for_an_understeering_vehicle():
    """Tang et al. (2017), Fig. 10 (k = 0): the gain rises with speed at a decreasing rate."""
    speeds = np.array([40, 50, 60, 70]) / 3.6
    g = yaw_velocity_gain(TANG, SAND, speeds=speeds, pressure="uniform")
    assert np.all(np.diff(g) > 0) and np.all(np.diff(g, 2) < 0)
    kinematic = speeds / TANG.tread                    # omega / Delta without slip: u / B
    assert np.all(g < kinematic)


@pytest.mark.parametrize("pressure", ["uniform", "trapezoid", "dual:0.15"])
def test_left_right_mirror(pressure):
    a = steady_turn(TANG, SAND, speed=12.0, speed_difference_ratio=0.06, pressure=pressure)
    b = steady_turn(TANG, SAND, speed=12.0, speed_difference_ratio=-0.06, pressure=pressure)
    assert a.ok and b.ok
    assert b.yaw_rate == pytest.approx(-a.yaw_rate, rel=1e-9)
    assert b.side_slip == pytest.approx(-a.side_slip, rel=1e-9)
    for q in ("Fx", "thrust", "W", "slip", "power"):
        assert b.outputs[f"{q}_left"] == pytest.approx(a.outputs[f"{q}_right"], rel=1e-8)
    assert b.outputs["Fy_left"] == pytest.approx(-a.outputs["Fy_right"], rel=1e-8)
    assert b.steering_ratio == pytest.approx(1 / a.steering_ratio, rel=1e-12)


@pytest.mark.parametrize("heading", [0.7, 2.0, -2.9])
def test_flat_ground_heading_independence(heading):
    a = steady_turn(TANG, SAND, speed=10.0, speed_difference_ratio=0.05)
    b = steady_turn(TANG, SAND, speed=10.0, speed_difference_ratio=0.05, heading=heading)
    assert b.radius == pytest.approx(a.radius, rel=1e-12)
    assert b.power == pytest.approx(a.power, rel=1e-12)


@pytest.mark.parametrize("speed", [0.5, 10.0, 20.0])
def test_straight_running_has_zero_yaw_rate(speed):
    r = steady_turn(TANG, SAND, speed=speed, steering_ratio=1.0)
    assert r.ok and r.yaw_rate == 0.0 and r.side_slip == 0.0 and math.isinf(r.radius)


def test_side_slope_turn_solves_and_loads_the_downhill_track():
    # heading +pi/2: downhill on the left
    r = steady_turn(TANG, SAND, speed=5.0, speed_difference_ratio=0.05, slope=math.radians(10),
                    heading=math.pi / 2)
    assert r.ok
    assert r.outputs["W_left"] > r.outputs["W_right"]


def test_spin_out_is_reported_as_a_failure_not_a_wrong_root():
    """70 km/h with Delta u/u = 0.3 asks for more than the sand's lateral capacity (tan 39 deg =
    0.81 g): the steady branch ends near 0.73 g, and continuation reports the end of the branch
    (Newton from a cold start does not converge there either)."""
    r = steady_turn(TANG, SAND, speed=70 / 3.6, speed_difference_ratio=0.3)
    assert r.status == "failed"
    assert "continuation stalled" in r.message or "spins out" in r.message
    assert abs(r.lateral_acceleration) / 9.81 < math.tan(SAND.friction_angle)
    assert abs(math.degrees(r.side_slip)) < 45


def test_continuation_stays_on_the_branch_where_a_second_root_exists():
    """At 70 km/h, Delta u/u = 0.15 the equations have two roots: side-slip -9.0 deg (the branch
    from straight running) and -25.7 deg (reached by Newton from beta = -0.5 rad): the latter is
    the kind of spin-out root continuation must not return."""
    import numpy as np_
    from trackopt.models.pressure import Trapezoid
    from trackopt.models.steady_turn import _functions, _newton
    from trackopt.models.track_terrain import DEFAULT_NODES, Regularisation
    V = 70 / 3.6
    r = steady_turn(TANG, SAND, speed=V, speed_difference_ratio=0.15)
    assert r.ok and math.degrees(r.side_slip) == pytest.approx(-9.0, abs=0.5)
    fres, _, _ = _functions(TANG, SAND, Trapezoid(), DEFAULT_NODES, Regularisation())
    z, _, _, ok = _newton(fres, [-0.5, 0.3, V], np_.array([V, 0.15, 0.0, 0.0, 0.0]), max_iter=100)
    assert ok and math.degrees(z[0]) < -20


def test_continuation_path_starts_straight_and_ends_at_the_input():
    r = steady_turn(TANG, SAND, speed=10.0, steering_ratio=1.1)
    assert r.path["lam"][0] == 0.0 and r.path["lam"][-1] == 1.0
    assert r.path["delta"][-1] == pytest.approx(steering_ratio_to_difference(1.1))
    assert r.steering_ratio == pytest.approx(1.1, rel=1e-12)
    assert abs(r.radius) > kinematic_radius(TANG.tread, 1.1)   # slip enlarges the radius


def test_speed_references():
    cg = steady_turn(TANG, SAND, speed=10.0, speed_difference_ratio=0.05)
    sp = steady_turn(TANG, SAND, speed=cg.mean_rim_speed, speed_difference_ratio=0.05,
                     speed_reference="sprocket")
    assert sp.speed == pytest.approx(10.0, rel=1e-8)
    assert sp.yaw_rate == pytest.approx(cg.yaw_rate, rel=1e-8)


def test_conversions():
    assert difference_to_steering_ratio(steering_ratio_to_difference(1.37)) == pytest.approx(1.37)
    assert kinematic_radius(2.0, 3.0) == pytest.approx(2.0)


@pytest.mark.parametrize("kw,msg", [
    (dict(speed=0.0, speed_difference_ratio=0.1), "speed = 0 is out of range"),
    (dict(speed=float("nan"), speed_difference_ratio=0.1), "speed = nan"),
    (dict(speed=5.0), "give exactly one of"),
    (dict(speed=5.0, steering_ratio=1.1, speed_difference_ratio=0.1), "give exactly one of"),
    (dict(speed=5.0, steering_ratio=-1.0), "steering_ratio = -1 is out of range"),
    (dict(speed=5.0, speed_difference_ratio=2.0), "speed_difference_ratio = 2"),
    (dict(speed=5.0, speed_difference_ratio=0.1, slope=2.0), "slope = 2"),
    (dict(speed=5.0, speed_difference_ratio=0.1, pressure="cone"), "pressure = 'cone'"),
    (dict(speed=5.0, speed_difference_ratio=0.1, speed_reference="gps"), "speed_reference"),
])
def test_bad_input_names_the_field(kw, msg):
    with pytest.raises(ValueError, match=msg):
        steady_turn(TANG, SAND, **kw)


def test_result_to_dict_is_json_safe():
    import json
    r = steady_turn(TANG, SAND, speed=8.0, speed_difference_ratio=0.0)
    d = json.loads(json.dumps(r.to_dict()))
    assert d["radius"] is None and d["status"] == "ok"


@pytest.mark.slow
def test_example_tang2017_understeer_runs(tmp_path):
    import subprocess
    import sys
    from pathlib import Path
    out = tmp_path / "tang.png"
    script = Path(__file__).resolve().parents[1] / "examples" / "tang2017_understeer.py"
    res = subprocess.run([sys.executable, str(script), "--out", str(out), "--quick"],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert out.stat().st_size > 10_000
