"""Baladi & Rohani (1981): the APC (Table 1) on New Ground clay (Table 2, mapped to
Janosi-Hanamoto by trackopt.presets.baladi_to_janosi_hanamoto): turning radius against the
steering ratio of the Table 3 windows, and a test-107-like transient run."""


import numpy as np
import pytest

import trackopt
from trackopt.models.steady_turn import kinematic_radius, seed004_windows, steady_turn

APC, CLAY = trackopt.vehicles["apc"], trackopt.soils["new_ground_clay"]
WINDOWS = {w["test"]: w for w in seed004_windows()}
G_FT = 32.174


def test_table3_reconstruction_is_consistent_with_a_y_equals_v2_over_Rg():
    for w in WINDOWS.values():
        ay = w["speed"] ** 2 / (w["radius"] * 9.80665)
        assert ay == pytest.approx(w["lateral_acceleration"], abs=6e-4), w["test"]
    assert set(WINDOWS) == {"107", "108", "109a", "109b", "110", "111"}
    assert [w["test"] for w in WINDOWS.values() if w["steering_ratio_uncertain"]] == \
        ["107", "108", "109b"]


@pytest.fixture(scope="module")
def predictions():
    out = {}
    for name, w in WINDOWS.items():
        r = steady_turn(APC, CLAY, speed=w["speed"], steering_ratio=w["steering_ratio"])
        out[name] = r
    return out


@pytest.mark.parametrize("name", list(WINDOWS))
def test_predicted_radius_is_closer_to_the_measured_one_than_the_kinematic_radius(name, predictions):
    """Errors (model vs measured radius, ft): 107 132 vs 156 (-15 %), 108 36 vs 64 (-44 %),
    109a 92 vs 104 (-11 %), 109b 110 vs 121 (-10 %), 110 43 vs 83 (-48 %), 111 22 vs 34 (-34 %);
    kinematic: -37, -57, -36, -35, -61, -50 %. The model under-predicts the radius everywhere:
    the mapped clay (K = 0.5 mm, c = 17 kPa) slips too little; Baladi's rate-dependent strength
    is not represented."""
    w, r = WINDOWS[name], predictions[name]
    assert r.ok, r.message
    kin = kinematic_radius(APC.tread, w["steering_ratio"])
    assert abs(r.radius - w["radius"]) < abs(kin - w["radius"])


def test_radius_falls_as_the_steering_ratio_rises():
    """Baladi & Rohani (1981), Fig. 7: the model's radius falls monotonically with e over the table's range at
    5 m/s (the speed of the sharpest window, 111). At 7 m/s it stops falling past e = 1.45, where
    the lateral acceleration (0.53 g) nears the clay's lateral capacity tan(phi) + 2 A c / G =
    0.65: the steady branch bends towards spin-out."""
    es = np.linspace(1.05, 1.6, 8)
    radii = [steady_turn(APC, CLAY, speed=5.0, steering_ratio=e).radius for e in es]
    assert np.all(np.diff(radii) < 0), radii


def test_measured_windows_ordered_by_steering_ratio_have_falling_radii_except_the_slow_109a():
    """In Table 3 the radius falls with e except between 109b (e ~ 1.10, 18 mph) and 109a
    (1.12, 16 mph) and between 107 and 109b: faster runs widen the turn (under-steer). The model
    reproduces the same order for the measured (e, speed) pairs."""
    ws = sorted(WINDOWS.values(), key=lambda w: w["radius"])
    preds = [steady_turn(APC, CLAY, speed=w["speed"], steering_ratio=w["steering_ratio"]).radius
             for w in ws]
    assert np.all(np.diff(preds) > 0), preds


def test_test107_like_transient_run_turns_on_a_circle_of_the_steady_radius():
    """Accelerate straight, then hold an outer/inner track-speed ratio: the trajectory settles on
    the steady-turn circle (in the spirit of test 107, Fig. 13 and Fig. 17)."""
    from trackopt.simulation import simulate
    r = APC.sprocket_radius
    t = np.linspace(0.0, 60.0, 121)
    inner = np.interp(t, [0, 20, 60], [1.0, 9.5, 9.5]) / r
    ratio = np.interp(t, [0, 20, 25, 60], [1.0, 1.0, 1.08, 1.08])
    sim = simulate(APC, CLAY, None, np.column_stack([inner, inner * ratio]), t,
                   x0=[0, 0, 0, 1.0, 0, 0])
    assert sim.status == "ok"
    st = steady_turn(APC, CLAY, speed=9.5 * 1.04, steering_ratio=1.08, speed_reference="sprocket")
    assert sim.radius[-1] == pytest.approx(st.radius, rel=1e-3)
    assert np.max(np.abs(sim.outputs["a_y"])) / 9.81 < 0.6


@pytest.mark.slow
def test_example_baladi1981_field_data_runs(tmp_path):
    import subprocess
    import sys
    from pathlib import Path
    out = tmp_path / "baladi.png"
    script = Path(__file__).resolve().parents[1] / "examples" / "baladi1981_field_data.py"
    res = subprocess.run([sys.executable, str(script), "--out", str(out), "--quick"],
                         capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert out.stat().st_size > 10_000
