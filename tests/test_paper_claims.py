"""The qualitative claims of Milićević & Blagojević (2023), §6 (Figs. 7-10) against
``trackopt.steady_state``.

Vehicle: the paper gives no vehicle table; we use ``tang2017`` (Tang et al. 2017, Table 1, a 20 t
high-speed tracked vehicle, the class the paper models) on ``dry_sand`` (Al-Milli et al. 2007,
Table 3, firm ground with motion-resistance coefficient 0.0765), left turn at V = 2 m/s on R = 10 m, far below
the free turning radius (R0 = 87 m), as the paper's §6 prescribes (R < R0, firm ground, constant
speed). Lateral resistance: Milićević & Blagojević (2023), eq. 19 (mu_max = tan(phi), a = 0.85).

Honest limits: the braking window at 30 deg is [100, 257] deg (paper: "100 to 250"; tolerance
15 deg on each end). The inner track is positive on a wider window than the paper's [-70, 70]
(about [-95, 100] deg), so we test that it is positive on all of [-70, 70]. The claim that the
inner track brakes at every heading on gentle slopes depends on speed and radius: it holds here
(alpha <= 10 deg, V = 2 m/s, R = 10 m) but not at 4 m/s, where the inner track pushes on part of
the climb at 10 deg. "The sharpest rate of change ... in the range 100 to 250 deg" holds for the
inner track; the outer track changes fastest near psi = 45 deg at 30 deg, where the lateral
weight component pushes the turn centre out of the contact patch (the vehicle crabs; docs/physics.md),
which the paper's eq. 24 does not model, so that half of the claim is not tested. On flat ground
the inner track brakes for every R in [3 m, R0) at 1-2 m/s; at 4 m/s it pushes again below
R = 5 m, where the longitudinal centrifugal component m V^2 s0 / R^2 (Al-Milli et al. 2007, eq. 8) outgrows
the steering couple, so the flat-ground test runs at 1 and 2 m/s.
"""

import math

import numpy as np
import pytest

import trackopt

VEHICLE, SOIL = trackopt.vehicles["tang2017"], trackopt.soils["dry_sand"]
SPEED, RADIUS = 2.0, 10.0
PSI_DEG = np.arange(0.0, 360.0, 1.0)


def turn(alpha_deg, speed=SPEED, radius=RADIUS):
    r = trackopt.steady_state(VEHICLE, SOIL, slope=math.radians(alpha_deg),
                              heading=np.radians(PSI_DEG), speed=speed, curvature=1.0 / radius)
    inner, outer = r.inner_outer("F")
    return r, inner, outer


def free_turning_radius(speed):
    def inner(R):
        r = trackopt.steady_state(VEHICLE, SOIL, slope=0.0, heading=0.0, speed=speed, curvature=1 / R)
        return float(r.inner_outer("F")[0])
    lo, hi = 5.0, 2000.0
    assert inner(lo) < 0 < inner(hi)
    for _ in range(60):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if inner(mid) < 0 else (lo, mid)
    return math.sqrt(lo * hi)


def test_at_30_degrees_both_tracks_brake_for_psi_about_100_to_250():
    _, fi, fo = turn(30)
    both = PSI_DEG[(fi < 0) & (fo < 0)]
    assert both.size and np.all(np.diff(both) == 1.0)            # one contiguous window
    assert abs(both[0] - 100) <= 15 and abs(both[-1] - 250) <= 15


@pytest.mark.parametrize("alpha", [25, 30])
def test_above_20_degrees_the_inner_track_pushes_for_psi_in_minus_70_to_70(alpha):
    _, fi, _ = turn(alpha)
    window = (PSI_DEG <= 70) | (PSI_DEG >= 290)
    assert np.all(fi[window] > 0)
    assert np.all(fi[(PSI_DEG >= 120) & (PSI_DEG <= 240)] < 0)   # and brakes going down


@pytest.mark.parametrize("alpha", [0, 5, 10])
def test_on_gentle_slopes_the_inner_track_brakes_at_every_heading(alpha):
    _, fi, _ = turn(alpha)
    assert np.all(fi < 0)


def test_at_20_degrees_a_track_can_slip_and_turning_gets_harder_with_slope():
    """Milićević & Blagojević (2023), §6: at 20 deg slippage is possible; with an increase in the
    slope angle turning becomes impossible. (It says nothing of 10 deg: there our worst margin is
    marginal, about -0.01 to +0.01 depending on mu_max.)"""
    r20, _, _ = turn(20)
    assert np.any(np.minimum(r20.traction_margin_left, r20.traction_margin_right) < 0)
    worst = [np.minimum(r.traction_margin_left, r.traction_margin_right).min()
             for r in (turn(a)[0] for a in (0, 10, 20, 30))]
    assert np.all(np.diff(worst) < 0)


def test_outer_track_force_is_lowest_and_negative_heading_down_a_steep_slope():
    _, _, fo = turn(30)
    assert fo.min() < 0
    assert abs(PSI_DEG[np.argmin(fo)] - 180) <= 40             # paper: "the closer to 180 deg"
    assert fo[PSI_DEG == 0][0] > 0


def test_inner_force_changes_fastest_in_the_psi_100_to_250_window():
    _, f, _ = turn(30)
    rate = np.abs(np.diff(f))
    mid = 0.5 * (PSI_DEG[1:] + PSI_DEG[:-1])
    assert 100 <= mid[np.argmax(rate)] <= 250


@pytest.mark.parametrize("speed", [1.0, 2.0])
def test_flat_ground_inner_track_brakes_below_the_free_turning_radius(speed):
    R0 = free_turning_radius(speed)
    radii = np.geomspace(3.0, 500.0, 80)
    r = trackopt.steady_state(VEHICLE, SOIL, slope=0.0, heading=0.0, speed=speed, curvature=1 / radii)
    fi, fo = r.inner_outer("F")
    assert np.all(fi[radii < 0.99 * R0] < 0) and np.all(fi[radii > 1.01 * R0] > 0)
    assert np.all(fo > 0)
    wide = radii > 8.0
    assert np.all(np.diff(fo[wide]) < 0)                       # outer force grows as R shrinks
