"""Baladi & Rohani (1981): the APC (Table 1) on New Ground clay (Table 2, its shear stiffness G
normalised as in AGIL and mapped to Janosi-Hanamoto by trackopt.presets.baladi_to_janosi_hanamoto):
turning radius against the steering ratio of the Table 3 windows, and a test-107-like transient
run."""

import math

import numpy as np
import pytest

import trackopt
from trackopt.models.steady_turn import kinematic_radius, baladi1981_windows, steady_turn

APC, CLAY = trackopt.vehicles["apc"], trackopt.soils["new_ground_clay"]
WINDOWS = {w["test"]: w for w in baladi1981_windows()}
G_FT = 32.174


def test_agil_normalised_shear_stiffness_and_the_K_it_implies():
    """Baladi & Rohani (1981), footnote to §10: G (200 psi/in, shear box) times 4 in / L (L = 105 in)
    = 7.62 psi/in; tau_max / G' = 13.1 mm (initial stiffness); the least-squares fit of the
    exponential law to the hyperbola over the patch displacements (0-0.3 m) gives K = 29.25 mm,
    the preset's K, and the fit barely moves beyond 0.2 m."""
    from trackopt.presets import INCH, PSI, agil_shear_stiffness, baladi_to_janosi_hanamoto
    G = agil_shear_stiffness(200 * PSI / INCH, APC.contact_length)
    assert G / (PSI / INCH) == pytest.approx(200 * 4 / 105, rel=1e-12)
    p = APC.weight / 2 / APC.contact_area
    tau = CLAY.cohesion + p * math.tan(CLAY.friction_angle)
    assert tau / G == pytest.approx(13.05e-3, rel=2e-3)
    assert CLAY.shear_modulus == pytest.approx(29.25e-3, rel=1e-3)
    K02 = baladi_to_janosi_hanamoto(5.0 * PSI, 4.06 * PSI, 0.22 / PSI, G, p, 0.2)[2]
    assert K02 == pytest.approx(CLAY.shear_modulus, rel=5e-3)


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
    """Errors (model vs measured radius, ft): 107 158 vs 156 (+1 %), 108 39 vs 64 (-39 %),
    109a 93 vs 104 (-10 %), 109b 114 vs 121 (-6 %), 110 47 vs 83 (-43 %), 111 23 vs 34 (-32 %);
    kinematic: -37, -57, -36, -35, -61, -50 %. (With the raw shear-box G, K = 1.1 mm, they were
    -15/-44/-11/-10/-48/-34 %.) The model under-predicts the radius of the sharp turns:
    isotropic Coulomb lateral shear gives too small a turning resistance there (see
    test_paper_claims and examples/baladi1981_field_data.py for the lateral-resistance model and
    the steering-ratio sensitivity)."""
    w, r = WINDOWS[name], predictions[name]
    assert r.ok, r.message
    kin = kinematic_radius(APC.tread, w["steering_ratio"])
    assert abs(r.radius - w["radius"]) < abs(kin - w["radius"])


def test_radius_falls_as_the_steering_ratio_rises():
    """Baladi & Rohani (1981) Fig. 7: the model's radius falls monotonically with e over the
    table's range at 5 m/s (the speed of the sharpest window, 111). At 7 m/s it stops falling
    past e = 1.45, where the lateral acceleration (0.52 g) nears the clay's lateral capacity
    tan(phi) + 2 A c / G = 0.65: the steady branch bends towards spin-out."""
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
    """The example writes its figure and gives every claim a verdict with its numbers."""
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
    claims = res.stdout.split("Claims:")[1].splitlines()[1:-1]
    assert len(claims) == 5 and all("holds" in c or "does not hold" in c for c in claims), claims
    assert "within 25 % (+ side bulldozing, z fitted once): holds (worst 22 %)" in res.stdout
    assert "within 25 % (Coulomb shear): does not hold (worst 43 %)" in res.stdout
    assert "Steering-ratio sensitivity" in res.stdout and "nan" not in res.stdout.lower()


def test_side_bulldozing_soil_runs_in_the_simulator_and_settles_on_its_steady_turn():
    """The transient model takes the LateralSoil as any soil: constant sprocket speeds from its
    steady turn (window 110's ratio) hold that turn in simulation."""
    from trackopt.models.lateral import SideBulldozing
    from trackopt.simulation import simulate
    soil = SideBulldozing(0.08).soil_for(APC, CLAY)
    st = steady_turn(APC, soil, speed=7.0, steering_ratio=1.26, speed_reference="sprocket")
    assert st.ok
    t = np.linspace(0.0, 30.0, 31)
    u = np.column_stack([np.full(t.size, st.sprocket_speed_left),
                         np.full(t.size, st.sprocket_speed_right)])
    sim = simulate(APC, soil, None, u, t, x0=[0, 0, 0, st.outputs["u"], st.outputs["v"], st.yaw_rate])
    assert sim.status == "ok"
    assert sim.radius[-1] == pytest.approx(st.radius, rel=1e-4)
    plain = steady_turn(APC, CLAY, speed=7.0, steering_ratio=1.26, speed_reference="sprocket")
    assert st.radius > 1.3 * plain.radius
