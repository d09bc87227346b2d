"""Traversability tables and maps: the table is the quasi-steady model itself, the
critical climbing heading agrees with a direct 1-D root of the model, maps on a plane are uniform,
and the planner lookups interpolate the arrays."""

import math

import numpy as np
import pytest

import trackopt as t
from trackopt.models.steady_state import steady_state
from trackopt.terrain import Hill, Hills, Plane
from trackopt.traversability import heading_table, traversability_map

VEH, SOIL = t.vehicles["tang2017"], t.soils["dry_sand"]


@pytest.fixture(scope="module")
def table():
    return heading_table(VEH, SOIL, speed=1.0, min_radius=5.0, traction_margin=0.8,
                         max_slope_deg=30.0)


def test_table_entries_are_the_model(table):
    i, j = 40, 17                             # 20 deg, some heading
    r = steady_state(VEH, SOIL, slope=table.slopes[i], heading=table.headings[j], speed=1.0,
                     curvature=0.0)
    traction = min(0.8 * r.Fmax_left - abs(r.F_left), 0.8 * r.Fmax_right - abs(r.F_right)) / VEH.weight
    worst = min(traction, r.side_slide_margin, r.rollover_margin_left, r.rollover_margin_right)
    assert table.straight[i, j] == pytest.approx(float(worst), rel=1e-12)
    e = (max(r.power_left, 0) + max(r.power_right, 0)) / 1.0
    assert table.energy_per_metre[i, j] == pytest.approx(float(e), rel=1e-12)


@pytest.mark.parametrize("slope_deg", [22.0, 25.0, 28.0])
def test_critical_heading_is_the_traction_boundary(table, slope_deg):
    """psi_c from the table equals the heading where the binding margin crosses zero (1-D root
    of the model by scipy's brentq), to 0.05 deg, and headings just inside are infeasible."""
    from scipy.optimize import brentq

    a = math.radians(slope_deg)
    i = int(np.argmin(np.abs(table.slopes - a)))
    a = float(table.slopes[i])
    psi_c = float(table.critical_heading[i])
    assert 0.0 < psi_c < math.pi / 2

    def margin(psi):
        r = steady_state(VEH, SOIL, slope=a, heading=psi, speed=1.0, curvature=0.0)
        return float(min(0.8 * r.Fmax_left - abs(r.F_left), 0.8 * r.Fmax_right - abs(r.F_right),
                         r.side_slide_margin * VEH.weight) / VEH.weight)

    root = brentq(margin, psi_c - math.radians(10), psi_c + math.radians(10), xtol=1e-10)
    assert math.degrees(abs(root - psi_c)) < 0.05
    assert margin(psi_c - math.radians(1)) < 0 < margin(psi_c + math.radians(1))


def test_flat_ground_every_heading_is_fine(table):
    assert np.all(table.straight[0] > 0)
    assert table.critical_heading[0] == 0.0


def test_map_on_plane_is_uniform_and_matches_table():
    plane = Plane(math.radians(25.0), math.radians(90.0))
    m = traversability_map(plane, VEH, SOIL, speed=1.0, min_radius=5.0, traction_margin=0.8,
                           bounds=(0, 50, 0, 50), resolution=6, n_yaw=36)
    assert np.allclose(m.slope, math.radians(25.0))
    assert np.allclose(m.straight, m.straight[0, 0])             # same in every cell
    # straight uphill (yaw 90 deg) is infeasible, along the contour (yaw 0) is fine
    assert m.margin_at(10.0, 10.0, math.radians(90.0)) < 0 < m.margin_at(10.0, 10.0, 0.0)
    assert np.allclose(np.degrees(m.critical_heading), np.degrees(m.table.psi_c(math.radians(25))))
    # the cheapest holdable direction has the smallest cost among holdable ones
    ok = m.straight[0, 0] >= 0
    assert m.best_energy[0, 0] == pytest.approx(float(m.cost[0, 0][ok].min()))


def test_map_on_hills_varies_and_lookup_interpolates():
    hill = Hills((Hill(50.0, 50.0, 25.0, 15.0),), bounds=(0, 100, 0, 100))
    m = traversability_map(hill, VEH, SOIL, speed=1.0, min_radius=5.0, resolution=41, n_yaw=24)
    assert m.slope.max() > math.radians(20) and m.slope[0, 0] < math.radians(1)
    assert m.fraction_straight.min() < 1.0 and m.fraction_straight[0, 0] == 1.0
    i, j, k = 10, 12, 5
    assert m.margin_at(float(m.x[j]), float(m.y[i]), float(m.yaws[k])) == pytest.approx(
        float(m.straight[i, j, k]), rel=1e-6)


def test_bad_arguments_name_the_field():
    with pytest.raises(ValueError, match="speed"):
        heading_table(VEH, SOIL, speed=0.0)
    with pytest.raises(ValueError, match="bounds"):
        traversability_map(Plane(0.1), VEH, SOIL)


def test_cli_map_prints_extent_and_draws(tmp_path, capsys):
    from pathlib import Path

    from trackopt.cli import main

    prob = Path(__file__).parent.parent / "problems" / "jacksboro_steep_face.toml"
    out = tmp_path / "map.png"
    assert main(["map", str(prob), "--plot", str(out)]) == 0
    text = capsys.readouterr().out
    assert "DEM jacksboro" in text and "extent x" in text and "critical climbing heading" in text
    assert out.stat().st_size > 10000


def test_cli_map_bad_speed_is_exit_2(capsys):
    from pathlib import Path

    from trackopt.cli import main

    prob = Path(__file__).parent.parent / "problems" / "plane_obstacles.toml"
    assert main(["map", str(prob), "--speed", "-1"]) == 2
    assert "--speed" in capsys.readouterr().err
