"""Fixed-path speed profiles (``trackopt.drive_path``): exact answers where the limits are boxes,
the limits of the free-path OCP at every point, infeasible stretches named, the energy NLP, the
problem-file [path] table and the ``trackopt drive`` command."""

import dataclasses
import math

import numpy as np
import pytest

import trackopt as t
from _problems import DRIVE_PLANE
from trackopt.cli import main
from trackopt.paths import Path
from trackopt.problem import Goal, Limits, Objective, Pose, Problem
from trackopt.solvers.drive import drive_path
from trackopt.terrain import Plane

VEH, SAND = t.vehicles["tang2017"], t.soils["dry_sand"]


def _problem(slope_deg=0.0, v0=0.0, v1=None, **limits):
    lim = dict(max_speed=2.0, traction_margin=0.9)
    lim.update(limits)
    return Problem(VEH, SAND, Plane(math.radians(slope_deg), math.pi / 2), Pose(0, 0, 0, v0),
                   Goal(1, 0, None, v1), objective=Objective("time"), limits=Limits(**lim))


def _arc(radius, angle, n=200, lead=20.0):
    """A straight lead along +x, then a left turn of ``radius`` through ``angle`` (rad)."""
    th = np.linspace(0, angle, n)
    lead_pts = np.c_[np.linspace(-lead, 0, 40, endpoint=False), np.zeros(40)]
    return np.vstack([lead_pts, np.c_[radius * np.sin(th), radius * (1 - np.cos(th))]])


def test_a_straight_run_with_the_acceleration_box_binding_is_exact():
    """Flat ground, 100 m from rest to rest at 0.5 m/s^2 and 2 m/s: 4 s up, 46 s at the cap,
    4 s down = 54 s (the steps b_{i+1} = b_i + 2 a ds are exact at constant a)."""
    r = drive_path(_problem(v1=0.0, max_accel=0.5), [[0, 0], [100, 0]], n=401)
    assert r.status == "optimal"
    assert r.duration == pytest.approx(54.0, rel=1e-9)
    assert r.trajectory["speed"].max() == pytest.approx(2.0)
    assert r.trajectory["speed"][-1] == pytest.approx(0.0, abs=1e-9)


def test_every_limit_of_the_free_path_ocp_holds_at_every_point():
    """A turn on a 12-degree slope, from rest, with a power cap: the margins the OCP's limits give
    (``limit_<name>``, evaluated by the shared post-processor) are >= 0 at every point, and the
    time optimum rides a limit everywhere: the speed cap, the speed-limit curve or an
    acceleration bound."""
    p = _problem(12.0, max_power=60e3, max_speed=3.0)
    r = drive_path(p, _arc(25.0, math.pi), n=600)
    assert r.status == "optimal", r.message
    tr = r.trajectory
    names = [k for k in tr if k.startswith("limit_")]
    assert {"limit_traction_left", "limit_side_slide", "limit_power"} <= set(names)
    assert r.worst_margin > -1e-6
    # rides a limit: at the speed limit, or a limit / the box binds at the point
    worst = np.min(np.stack([tr[k] for k in names]), axis=0)
    at_limit = (tr["speed"] >= tr["speed_limit"] - 1e-3) | (worst < 2e-3) | \
        (np.abs(np.abs(tr["accel"]) - p.limits.max_accel) < 1e-6)
    assert np.mean(at_limit) > 0.97


def test_the_profile_converges_with_the_grid():
    p = _problem(12.0, max_power=60e3, max_speed=3.0)
    d = [drive_path(p, _arc(25.0, math.pi), n=n).duration for n in (500, 2000)]
    assert d[0] == pytest.approx(d[1], rel=5e-3)


def test_a_climb_the_tracks_cannot_hold_stalls_and_says_where():
    """Straight up 25 degrees at 80 % of Fmax (0.49 G needed, 0.40 G available): the vehicle can
    only decelerate there, so the profile from 1 m/s ends within a metre."""
    p = _problem(25.0, v0=1.0, traction_margin=0.8, max_speed=1.0)
    r = drive_path(p, [[0, 0], [0, 60]], n=601)
    assert r.status == "infeasible"
    assert "stalls" in r.message and "traction" in r.message
    assert math.isnan(r.duration)
    assert r.trajectory["s"][-1] < 1.0
    assert r.stats["infeasible"]["limit"].startswith("traction")


def test_a_tight_turn_on_a_side_slope_fails_at_any_speed_and_names_the_stretch():
    """Along the contour of a 25-degree slope, then a 5 m turn uphill: no speed satisfies the
    traction limit of the inner track in the turn."""
    p = _problem(25.0, v0=0.5, traction_margin=0.8, max_speed=1.0)
    pts = _arc(5.0, math.radians(120), lead=10.0)
    r = drive_path(p, pts, n=400)
    assert r.status == "infeasible"
    assert "at every speed searched between s = " in r.message
    assert "R = 5" in r.message and "25-degree" in r.message
    st = r.stats.get("stretch") or r.stats["infeasible"]
    assert st["limit"].startswith("traction")
    assert st["s_from"] < st["s_to"]
    assert r.trajectory["s"][-1] <= st["s_from"]


def test_a_turn_tighter_than_the_curvature_cap_is_named():
    r = drive_path(_problem(max_curvature=0.1), _arc(5.0, math.pi / 2))
    assert r.status == "infeasible"
    assert "curvature cap" in r.message and "the cap allows R >= 10 m" in r.message
    assert r.stats["infeasible"]["s_from"] == pytest.approx(20.0, abs=1.0)   # where the arc starts


def test_a_start_speed_that_cannot_brake_in_time():
    """2 m/s to a stop within 5 m at 0.2 m/s^2: at most sqrt(2 * 0.2 * 5) = 1.41 m/s can stop."""
    r = drive_path(_problem(v0=2.0, v1=0.0, max_accel=0.2), [[0, 0], [5, 0]], n=101)
    assert r.status == "infeasible"
    assert "too high" in r.message and "at most 1.41 m/s" in r.message


def test_energy_optimum_is_cheaper_and_slower_than_the_time_optimum():
    p = _problem(10.0, max_speed=3.0)
    pts = _arc(30.0, math.pi / 2)
    rt = drive_path(p, pts, objective="time", n=150)
    re = drive_path(p, pts, objective="energy", n=150)
    rw = drive_path(p, pts, objective="weighted", time_weight=5e3, n=150)
    assert re.status == rt.status == rw.status == "optimal", re.message
    assert re.energy < rt.energy
    assert re.duration > rt.duration
    assert re.energy <= rw.energy <= rt.energy * 1.001
    assert re.worst_margin > -1e-6


def test_parts_dict_and_bad_arguments():
    r = drive_path(dict(vehicle=VEH, soil=SAND, terrain=Plane(0.0), limits=Limits(max_speed=1.0),
                        start_speed=1.0), [[0, 0], [10, 0]])
    assert r.status == "optimal" and r.duration == pytest.approx(10.0)
    with pytest.raises(ValueError, match="drive_path.bogus: unknown key"):
        drive_path(dict(vehicle=VEH, soil=SAND, terrain=Plane(0.0), bogus=1), [[0, 0], [1, 0]])
    with pytest.raises(ValueError, match="path.points"):
        drive_path(_problem(), [[0, 0]])
    with pytest.raises(ValueError, match="smoothing"):
        Path.from_points([[0, 0], [1, 0]], smoothing=-1.0)


def test_path_geometry_on_a_plane():
    """A circle of radius 20 m climbing the fall line of a 20-degree plane: the geodesic
    curvature there is cos^2(alpha) / R (d psi / d yaw = cos(alpha), stretch 1 / cos(alpha))."""
    th = np.linspace(-math.pi / 2, math.pi / 2, 200)
    g = Path.from_points(np.c_[20 * np.cos(th), 20 * np.sin(th)]).on(Plane(math.radians(20)))
    i = int(np.argmin(np.abs(g.path.x - 20.0)))   # heading north, straight up the fall line
    assert g.heading[i] == pytest.approx(0.0, abs=2e-3)
    assert g.curvature[i] == pytest.approx(math.cos(math.radians(20)) ** 2 / 20, rel=2e-3)
    assert g.stretch[i] == pytest.approx(1 / math.cos(math.radians(20)), rel=1e-6)


_TOML = DRIVE_PLANE


def test_problem_file_path_table_and_cli(tmp_path, capsys):
    f = tmp_path / "p.toml"
    f.write_text(_TOML + "[path]\npoints = [[0, 0], [50, 0], [80, 20]]\n")
    problem = t.load_problem(f)                       # start and goal from the path's ends
    assert (problem.start.x, problem.goal.x, problem.goal.y) == (0.0, 80.0, 20.0)
    (tmp_path / "r.csv").write_text("x,y\n0,0\n40,0\n")
    g = tmp_path / "q.toml"
    g.write_text(_TOML + '[path]\nfile = "r.csv"\n')
    assert main(["drive", str(g), "--json", str(tmp_path / "o.json"),
                 "--csv", str(tmp_path / "o.csv"), "--plot", str(tmp_path / "o.png")]) == 0
    out = capsys.readouterr().out
    assert "duration:" in out and "worst margin" in out
    assert (tmp_path / "o.png").stat().st_size > 1000
    import json
    d = json.loads((tmp_path / "o.json").read_text())
    assert d["status"] == "optimal" and "s" in d["trajectory"]
    # --path replaces the [path]; an infeasible route exits 1
    (tmp_path / "steep.csv").write_text("x,y\n0,0\n3,0\n3.5,0.5\n")
    assert main(["drive", str(f), "--path", str(tmp_path / "steep.csv")]) == 1
    capsys.readouterr()


def test_drive_json_to_stdout_is_only_json(tmp_path, capsys):
    """``trackopt drive --json -``: stdout holds the JSON alone, the summary goes to stderr (the
    same convention as ``solve``; the drive command used to print the JSON where its messages
    went)."""
    import json
    f = tmp_path / "p.toml"
    f.write_text(_TOML + "[path]\npoints = [[0, 0], [50, 0], [80, 20]]\n")
    assert main(["drive", str(f), "--json", "-"]) == 0
    cap = capsys.readouterr()
    assert json.loads(cap.out)["status"] == "optimal"
    assert "duration:" in cap.err


@pytest.mark.parametrize("table, match", [
    ('[path]\nbogus = 1\npoints = [[0, 0], [1, 0]]\n', "path.bogus: unknown key"),
    ('[path]\nsmoothing = 1.0\n', "exactly one of file"),
    ('[path]\npoints = [[0, 0], [1, 0]]\nstep = -1.0\n', "path.step"),
    ('[path]\npoints = [[0, 0], [1, 0]]\ncrs = "utm"\n', "path.crs"),
    ('[path]\nfile = "missing.gpx"\n', "no such route file"),
    ('[path]\npoints = [[0, 0], [1, 0]]\ncrs = "lonlat"\n', "georeferenced terrain"),
])
def test_bad_path_tables_exit_2_with_one_line(tmp_path, capsys, table, match):
    f = tmp_path / "p.toml"
    f.write_text(_TOML + table)
    assert main(["drive", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert match in err and len(err.splitlines()) == 1


@pytest.mark.slow
def test_the_free_path_optimum_driven_back_takes_the_same_time():
    """Cross-check of both engines: the minimum-time free path of a shipped plane problem, driven
    back through drive_path at the same limits, agrees on the duration within 1 %."""
    import importlib.util
    import pathlib

    f = pathlib.Path(__file__).resolve().parent.parent / "examples" / "drive_free_path.py"
    spec = importlib.util.spec_from_file_location("drive_free_path", f)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    cross_check = mod.cross_check

    ocp, drive = cross_check()
    assert ocp.status == "optimal" and drive.status == "optimal", drive.message
    assert drive.duration == pytest.approx(ocp.duration, rel=0.01)


@pytest.mark.parametrize("objective", ["energy", "weighted"])
def test_energy_and_weighted_profiles_to_rest(objective):
    """An end speed of 0 is a constant of the NLP (not a variable at the infinite derivative of
    sqrt(b) at b = 0), and the last interval's energy is taken at its left end."""
    r = drive_path(_problem(v1=0.0, max_accel=0.5), [[0, 0], [30, 0]], objective=objective,
                   time_weight=5e3, n=61)
    assert r.status == "optimal", r.message
    assert r.trajectory["speed"][-1] == 0.0
    assert np.isfinite(r.energy) and r.energy > 0
    assert r.worst_margin > -1e-6


@pytest.mark.parametrize("pts", [[[0, 0], [10, 0], [0, 0]], [[0, 0], [5, 0], [4.5, 0], [10, 0]]])
def test_a_path_that_doubles_back_breaks_the_curvature_cap(pts):
    """At a cusp the spline's curvature at the grid points is 0 (the path stays on a line) while
    its direction turns by pi between two of them: the discrete turn names the stretch."""
    assert Path.from_points(pts, n=101).fit["max_turn"] > 1.0
    r = drive_path(_problem(), pts, n=101)
    assert r.status == "infeasible"
    assert "curvature cap" in r.message and "doubles back" in r.message
    assert r.stats["infeasible"]["limit"] == "curvature"


def test_an_energy_solve_ipopt_does_not_finish_keeps_the_time_optimal_profile():
    p = _problem(10.0, max_speed=3.0)
    p = p.replace(solver=dataclasses.replace(p.solver, max_iter=1))
    pts = _arc(30.0, math.pi / 2)
    rt = drive_path(p, pts, objective="time", n=150)
    re = drive_path(p, pts, objective="energy", n=150)
    assert re.status == "failed"
    assert "the result is the time-optimal profile" in re.message
    np.testing.assert_array_equal(re.trajectory["speed"], rt.trajectory["speed"])
    # failed: no duration as an answer, the kept profile's in stats
    assert math.isnan(re.duration) and math.isnan(re.energy)
    assert re.stats["duration_last_iterate"] == rt.duration and re.worst_margin > -1e-6


def test_a_profile_that_breaks_a_limit_is_failed_not_optimal(monkeypatch):
    """Bounds that overstate the acceleration (as Newton steps falling short would): the model's
    margins at the final profile break traction, and the result says so instead of "optimal"."""
    from trackopt.solvers import drive

    real = drive._Solver.bounds

    def loose(self, idx, b):
        a_min, a_max, phi = real(self, idx, b)
        return a_min, a_max + 0.3, phi

    monkeypatch.setattr(drive._Solver, "bounds", loose)
    r = drive_path(_problem(15.0, traction_margin=0.8), [[0, 0], [0, 20]], n=101)
    assert r.status == "failed"
    assert "profile breaks traction" in r.message and "at s = " in r.message
    assert r.worst_margin < -drive.MARGIN_TOL


def test_a_window_of_speeds_between_two_levels_is_found_before_claiming_infeasible():
    """On the contour of a 35-degree slope, a turn of R = 0.83 m uphill holds only between about
    1.0 and 2.3 m/s (the centrifugal force against the slope's pull); the speed levels of a
    20 m/s cap (0, 2.5, 5, ... m/s) all miss it, the search between them does not."""
    R = 1 / 1.2
    th = np.linspace(-math.radians(5), math.radians(5), 30)
    p = Problem(VEH, SAND, Plane(math.radians(35), -math.pi / 2), Pose(0, 0, 0, 1.2),
                Goal(1, 0, None, None), objective=Objective("time"),
                limits=Limits(max_speed=20.0, max_curvature=2.0))
    r = drive_path(p, np.c_[R * np.sin(th), R * (1 - np.cos(th))], n=30)
    assert r.status == "optimal", r.message
    v = r.trajectory["speed"]
    assert v.min() > 0.9 and v.max() < 2.4


@pytest.mark.parametrize("sharing", [False, True])
def test_the_slack_energy_rate_at_exact_slacks_is_the_energy_rate(sharing):
    from trackopt.limits import energy_rate, slack_energy_rate

    obj = Objective("energy", 0.8, 0.5, sharing)
    pl, pr = np.array([3e3, -2e3, 1e3, -4e3]), np.array([-1e3, 5e3, 2e3, -1e3])
    s = np.maximum(pl + pr, 0) if sharing else np.maximum(pl, 0) + np.maximum(pr, 0)
    np.testing.assert_allclose(slack_energy_rate(obj, s, pl + pr), energy_rate(obj, pl, pr))


def test_one_model_function_and_one_speed_floor_serve_the_passes_and_the_nlp():
    from trackopt.models.steady_state import OUTPUT_NAMES, steady_state
    from trackopt.solvers import drive, drive_limits, drive_nlp

    p = _problem(10.0)
    out = np.asarray(drive_limits.model_function(p)(0.17, 0.6, 0.05, 2.25, 0.3)).ravel()
    ref = steady_state(VEH, SAND, slope=0.17, heading=0.6, speed=1.5, curvature=0.05, accel=0.3)
    for name in ("power_left", "power_right"):
        assert out[OUTPUT_NAMES.index(name)] == pytest.approx(float(getattr(ref, name)), rel=1e-9)
    pw = np.asarray(drive_nlp._power_function(p)(0.17, 0.6, 0.05, 2.25, 0.3)).ravel()
    np.testing.assert_allclose(pw, [out[OUTPUT_NAMES.index("power_left")],
                                    out[OUTPUT_NAMES.index("power_right")]], rtol=1e-12)
    assert drive_nlp.V_FLOOR is drive_limits.V_FLOOR is drive.V_FLOOR


def test_the_named_limits_come_from_the_same_roots_as_the_bounds():
    """``terms_function`` (what the messages use) and ``bounds_function`` (what the passes use)
    agree: the tightest upper and lower roots are the bounds."""
    from trackopt.solvers.drive import bounds_function, terms_function

    p = _problem(12.0, max_power=60e3, max_speed=3.0)
    for b in (0.0, 1.0, 4.0, 9.0):
        lo, hi, stat = np.asarray(bounds_function(p)(0.2, 0.7, 0.03, b)).ravel()
        root, kind, g0 = (np.asarray(v).ravel() for v in terms_function(p)(0.2, 0.7, 0.03, b))
        A = p.limits.max_accel
        assert hi == pytest.approx(min([A] + list(root[kind < 0])), abs=1e-12)
        assert lo == pytest.approx(max([-A] + list(root[kind > 0])), abs=1e-12)
        assert stat == pytest.approx(min(g0[kind == 0]), abs=1e-12)


def test_smoothing_needs_five_points_and_near_duplicates_are_dropped():
    with pytest.raises(ValueError, match="path.smoothing = 1 m needs at least 5"):
        Path.from_points([[0, 0], [10, 0], [20, 5]], smoothing=1.0)
    # a point 0.1 mm from its neighbour on a 10 m spaced route (a GPS fix repeated with jitter)
    pts = [[0, 0], [10, 0], [10, 1e-4], [20, 5], [30, 5]]
    p = Path.from_points(pts)
    assert p.fit["n_points"] == 4
    assert p.fit["max_curvature"] < 0.1 and p.fit["max_turn"] < 0.1      # 1.47 1/m kept


def test_drive_path_passes_crs_to_a_route_file(tmp_path):
    f = tmp_path / "r.csv"
    f.write_text("x,y\n0,0\n10,0\n")
    r = drive_path(_problem(), f, crs="local", n=21)
    assert r.status == "optimal" and r.geometry.length == pytest.approx(10.0)
    with pytest.raises(ValueError, match="path.crs = 'nope'"):
        drive_path(_problem(), f, crs="nope", n=21)
    with pytest.raises(ValueError, match="route file only"):
        drive_path(_problem(), [[0, 0], [10, 0]], crs="local")


def test_a_closed_loop_route_in_a_problem_file_loads_and_drives(tmp_path):
    """A route that ends where it starts (a loop): the problem's goal, which only carries the end
    speed, is moved just off the start (a Problem refuses a goal on its start), and the loop is
    driven."""
    f = tmp_path / "loop.toml"
    f.write_text(_TOML + "[path]\npoints = [[0, 0], [30, 0], [30, 30], [0, 30], [0, 0]]\n")
    problem = t.load_problem(f)                        # the interpolating spline closes the loop
    assert 0.01 <= math.hypot(problem.goal.x - problem.start.x,
                              problem.goal.y - problem.start.y) < 0.1
    assert main(["drive", str(f)]) in (0, 1)
