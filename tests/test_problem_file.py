"""Problem files: every shipped file loads; each kind of bad key, type, range or missing field
gives one ValueError naming the key (and `trackopt check` exits 2 with one line)."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import pytest

import trackopt
from trackopt.io.problem_file import load_problem, problem_from_dict
from trackopt.problem import Goal, Limits, Objective, Pose, Problem

ROOT = Path(__file__).resolve().parents[1]
MINE = ["gentle_climb", "side_slope_traverse", "uturn_20deg", "steep_climb_switchback",
        "steep_climb_min_time", "impossible_climb"]

BASE = {
    "vehicle": {"preset": "tang2017"}, "soil": {"preset": "dry_sand"},
    "terrain": {"type": "plane", "slope_deg": 10.0},
    "start": {"x": 0.0, "y": 0.0, "yaw_deg": 90.0, "speed": 1.0},
    "goal": {"x": 0.0, "y": 100.0},
    "objective": {"type": "energy"}, "limits": {"traction_margin": 1.0}, "solver": {"intervals": 100},
}


def _with(path, value):
    spec = {k: dict(v) if isinstance(v, dict) else v for k, v in BASE.items()}
    table, _, key = path.partition(".")
    if not key:
        if value is _DELETE:
            del spec[table]
        else:
            spec[table] = value
        return spec
    if value is _DELETE:
        del spec[table][key]
    else:
        spec[table][key] = value
    return spec


_DELETE = object()


@pytest.mark.parametrize("name", MINE)
def test_shipped_problem_loads(name):
    p = load_problem(ROOT / "problems" / f"{name}.toml")
    assert isinstance(p, trackopt.Problem)
    assert p.name == name
    text = (ROOT / "problems" / f"{name}.toml").read_text()
    assert text.startswith("#"), "each shipped problem starts with a comment saying what it shows"


def test_embedded_default_is_the_gentle_climb():
    from trackopt.cli.solve import default_problem_path

    assert default_problem_path().read_text() == (ROOT / "problems" / "gentle_climb.toml").read_text()


def test_degrees_are_converted_at_the_loader():
    spec = _with("goal.yaw_deg", 45.0)
    spec["soil"] = {"preset": "dry_sand", "friction_angle_deg": 30.0}
    spec["limits"] = {"max_heading_step_deg": 10.0}
    p = problem_from_dict(spec)
    assert p.start.yaw == pytest.approx(math.pi / 2)
    assert p.goal.yaw == pytest.approx(math.pi / 4)
    assert p.soil.friction_angle == pytest.approx(math.radians(30.0))
    assert p.limits.max_heading_step == pytest.approx(math.radians(10.0))
    assert p.terrain.slope(0.0, 0.0) == pytest.approx(math.radians(10.0))


def test_vehicle_overrides_and_custom_soil():
    spec = _with("vehicle", {"preset": "tang2017", "cg_height": 0.5})
    spec["soil"] = {"cohesion": 1000.0, "friction_angle_deg": 30.0, "shear_modulus": 0.02}
    p = problem_from_dict(spec)
    assert p.vehicle.cg_height == 0.5 and p.vehicle.mass == trackopt.vehicles["tang2017"].mass
    assert p.soil.cohesion == 1000.0


def test_corridor_obstacles_and_seed():
    spec = _with("limits", {"corridor": {"x_min": -50.0, "x_max": 50.0},
                            "obstacles": [{"x": 0.0, "y": 50.0, "radius": 5.0}]})
    spec["seed"] = {"planner": "RRTstar", "time": 0.5, "rng_seed": 3}
    p = problem_from_dict(spec)
    assert p.limits.corridor.x_max == 50.0 and p.limits.corridor.y_max == math.inf
    assert p.limits.obstacles[0].radius == 5.0
    assert p.seed.planner == "rrtstar" and p.seed.rng_seed == 3


BAD = [
    # (id, path, value, words the one-line message must contain)
    ("unknown-top-table", "solvr", {"intervals": 3}, ["solvr", "unknown"]),
    ("unknown-key", "limits.tracton_margin", 0.5, ["limits.tracton_margin", "unknown"]),
    ("unknown-vehicle-key", "vehicle.mas", 1.0, ["vehicle.mas", "unknown"]),
    ("soil-radians-key", "soil.friction_angle", 0.5, ["soil.friction_angle", "unknown"]),
    ("missing-table", "goal", _DELETE, ["[goal]", "missing"]),
    ("missing-field", "start.yaw_deg", _DELETE, ["start.yaw_deg", "missing"]),
    ("missing-goal-x", "goal.x", _DELETE, ["goal.x", "missing"]),
    ("type-string-for-number", "start.speed", "fast", ["start.speed", "number"]),
    ("type-bool-for-number", "goal.y", True, ["goal.y", "number"]),
    ("type-float-for-int", "solver.intervals", 10.5, ["solver.intervals", "integer"]),
    ("type-number-for-table", "limits", 3, ["limits", "table"]),
    ("range-margin-high", "limits.traction_margin", 1.5, ["limits.traction_margin", "range"]),
    ("range-margin-zero", "limits.traction_margin", 0.0, ["limits.traction_margin", "range"]),
    ("range-speed-negative", "start.speed", -1.0, ["start.speed", "range"]),
    ("range-intervals", "solver.intervals", 1, ["solver.intervals", "range"]),
    ("range-slope", "terrain.slope_deg", 95.0, ["terrain.slope_deg", "range"]),
    ("range-efficiency", "objective.drive_efficiency", 1.2, ["objective.drive_efficiency", "range"]),
    ("unknown-objective", "objective.type", "fuel", ["objective.type", "fuel"]),
    ("unknown-transcription", "solver.transcription", "pseudo", ["solver.transcription"]),
    ("unknown-preset", "vehicle.preset", "tang", ["vehicle.preset", "tang2017"]),
    ("unknown-terrain-type", "terrain.type", "moon", ["terrain.type", "moon"]),
    ("vehicle-range", "vehicle.mass", -5.0, ["vehicle.mass", "range"]),
    ("speed-over-cap", "limits.max_speed", 0.5, ["start.speed", "speed limit"]),
    ("unknown-lateral", "model", {"lateral": "coulomb"}, ["model.lateral", "side_bulldozing"]),
    ("sinkage-missing", "model", {"lateral": "side_bulldozing"}, ["model.sinkage", "missing"]),
    ("sinkage-range", "model", {"lateral": "side_bulldozing", "sinkage": 2.0},
     ["model.sinkage", "range"]),
    ("unit-weight-type", "model", {"lateral": "side_bulldozing", "sinkage": 0.05,
                                   "unit_weight": "wet"}, ["model.unit_weight", "number"]),
    ("transient-key-on-quasi-steady", "model", {"max_slip": 0.5},
     ["model.max_slip = 0.5", "no effect", "'quasi_steady'"]),
    ("pressure-on-quasi-steady", "model", {"type": "quasi_steady", "pressure": "uniform"},
     ["model.pressure = 'uniform'", "no effect"]),
    ("quadrature-on-quasi-steady", "model", {"quadrature": [4, 2]}, ["model.quadrature", "no effect"]),
    ("load-iterations-on-quasi-steady", "model", {"load_iterations": 2},
     ["model.load_iterations = 2", "no effect"]),
]


@pytest.mark.parametrize("path,value,words", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_spec_names_the_key(path, value, words):
    with pytest.raises(ValueError) as exc:
        problem_from_dict(_with(path, value))
    msg = str(exc.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg, msg


def test_keys_of_the_other_model_type_are_refused_only_there():
    """The transient keys of [model] load with type = "transient" and are refused on a
    quasi-steady problem; [solver] starts > 1 is refused on a transient one (a single start is
    what runs), accepted as 1."""
    model = {"type": "transient", "pressure": "uniform", "quadrature": [4, 2],
             "load_iterations": 2, "max_slip": 0.5}
    p = problem_from_dict(_with("model", model))
    assert (p.model.pressure, p.model.quadrature, p.model.max_slip) == ("uniform", (4, 2), 0.5)
    spec = _with("model", {"type": "transient"})
    spec["solver"] = {"intervals": 100, "starts": 1}
    assert problem_from_dict(spec).solver.starts == 1
    for starts in (4, "auto"):
        spec["solver"]["starts"] = starts
        with pytest.raises(ValueError, match=f"solver.starts = {starts!r} has no effect with "
                                             "model.type = 'transient'"):
            problem_from_dict(spec)
    spec = _with("solver", {"intervals": 100, "starts": 4})
    assert problem_from_dict(spec).solver.starts == 4


def test_bad_file_messages_carry_the_file_name(tmp_path):
    f = tmp_path / "broken.toml"
    f.write_text("[vehicle]\npreset = 'tang2017'\n[soil\n")
    with pytest.raises(ValueError, match="broken.toml: not valid TOML"):
        load_problem(f)
    with pytest.raises(FileNotFoundError):
        load_problem(tmp_path / "absent.toml")


def test_problem_dataclass_validates():
    v, s = trackopt.vehicles["tang2017"], trackopt.soils["dry_sand"]
    with pytest.raises(ValueError, match="coincides"):
        Problem(v, s, trackopt.Plane(0.1), Pose(0, 0, 0, 1), Goal(0, 0))
    with pytest.raises(ValueError, match="objective.type"):
        Objective("fastest")
    with pytest.raises(ValueError, match="limits.traction_margin"):
        Limits(traction_margin=2.0)
    p = Problem(v, s, trackopt.Plane(0.1), Pose(0, 0, 0, 1), Goal(10, 0))
    assert p.with_options(intervals=7).solver.intervals == 7
    assert p.limits.speed_cap(v) == 10.0 and p.limits.curvature_cap(v) == pytest.approx(1 / v.tread)


def test_round_trip_of_base_spec_through_toml(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("\n".join(f"[{t}]\n" + "\n".join(f"{k} = {v!r}" if not isinstance(v, str) else
                                                   f'{k} = "{v}"' for k, v in tab.items())
                           for t, tab in BASE.items()).replace("True", "true"))
    assert tomllib.loads(f.read_text())["start"]["yaw_deg"] == 90.0
    assert load_problem(f).goal.y == 100.0


def _turn_spec(**model):
    """A 90-degree turn on a 10-degree dry-sand plane (20 intervals: a quick solve)."""
    spec = {k: dict(v) if isinstance(v, dict) else v for k, v in BASE.items()}
    spec["start"] = {"x": 0.0, "y": 0.0, "yaw_deg": 0.0, "speed": 1.0}
    spec["goal"] = {"x": 20.0, "y": 20.0, "yaw_deg": 90.0, "speed": 1.0}
    spec["limits"] = {"traction_margin": 0.9, "max_speed": 1.5}
    spec["solver"] = {"intervals": 20}
    if model:
        spec["model"] = model
    return spec


def test_side_bulldozing_is_selected_from_the_model_table():
    """[model] lateral = "side_bulldozing" gives the quasi-steady model the mu of
    SideBulldozing.for_ (the Python API's selection) and the transient one its lateral strength."""
    from trackopt.models.lateral import LateralSoil, SideBulldozing
    from trackopt.models.steady_state import steady_state

    plain = problem_from_dict(_turn_spec())
    p = problem_from_dict(_turn_spec(lateral="side_bulldozing", sinkage=0.08, unit_weight=1.6e4))
    sb = SideBulldozing(sinkage=0.08, unit_weight=1.6e4)
    assert p.model.lateral == "side_bulldozing" and isinstance(p.soil, LateralSoil)
    assert p.soil.lateral_strength == pytest.approx(sb.lateral_strength(p.vehicle, plain.soil))
    kw = dict(slope=0.17, heading=0.4, speed=1.2, curvature=0.15)
    ours = steady_state(p.vehicle, p.soil, **kw)
    api = steady_state(plain.vehicle, plain.soil, lateral=sb.for_(plain.vehicle, plain.soil), **kw)
    base = steady_state(plain.vehicle, plain.soil, **kw)
    assert float(ours.mu) == pytest.approx(float(api.mu), rel=1e-12)
    assert float(ours.mu) > 1.2 * float(base.mu)      # x1.34 here
    # a copy keeps the applied soil as it is (no second application)
    assert p.replace(name="again").soil == p.soil
    assert problem_from_dict(_turn_spec(lateral="empirical")).soil == plain.soil


def test_side_bulldozing_follows_the_model_options_of_a_copy():
    """A copy with other model options derives its soil again from the soil the applied one was
    made of: back to "empirical" gives the plain soil, a deeper rut a stronger soil than the
    first one (no second bulldozing stacked on the first), a repeated copy the same soil."""
    import dataclasses

    from trackopt.models.lateral import LateralSoil, SideBulldozing

    plain = problem_from_dict(_turn_spec())
    p = problem_from_dict(_turn_spec(lateral="side_bulldozing", sinkage=0.08))
    back = p.replace(model=dataclasses.replace(p.model, lateral="empirical", sinkage=None))
    assert back.soil == plain.soil and not isinstance(back.soil, LateralSoil)
    deeper = p.replace(model=dataclasses.replace(p.model, sinkage=0.12))
    direct = SideBulldozing(sinkage=0.12).problem_soil(plain.vehicle, plain.soil)
    assert deeper.soil.lateral_strength == pytest.approx(direct.lateral_strength, rel=1e-12)
    assert deeper.soil.mu_max == pytest.approx(direct.mu_max, rel=1e-12)
    assert deeper.soil.lateral_strength > p.soil.lateral_strength
    assert deeper.replace(name="again").replace(name="twice").soil == deeper.soil
    # a lateral strength given by hand is the user's soil, kept as it is
    hand = LateralSoil(**{f.name: getattr(plain.soil, f.name)
                          for f in dataclasses.fields(plain.soil)}, lateral_strength=900.0)
    assert SideBulldozing(sinkage=0.08).problem_soil(plain.vehicle, hand) is hand


def test_side_bulldozing_solves_and_costs_more_to_turn():
    plain = problem_from_dict(_turn_spec())
    p = problem_from_dict(_turn_spec(lateral="side_bulldozing", sinkage=0.08))
    r0, r1 = trackopt.solve(plain), trackopt.solve(p)
    assert r0.status == "optimal" and r1.status == "optimal", (r0.message, r1.message)
    # the stronger lateral resistance makes the turn dearer
    assert r1.energy > 1.02 * r0.energy, (r0.energy, r1.energy)


def test_a_bekker_soil_the_vehicle_sinks_into_without_end_is_refused():
    """k_c = k_phi = 0 made every force NaN (the sinkage (p / k)^(1/n) divided by zero); a
    problem refuses a static sinkage beyond MAX_STATIC_SINKAGE, and every preset pair is inside
    it."""
    from trackopt.models.terramechanics import sinkage
    from trackopt.problem import MAX_STATIC_SINKAGE

    for v in trackopt.vehicles.values():
        for s in trackopt.soils.values():
            if s.deformable:
                assert sinkage(s, v.weight / 2, v.contact_length, v.track_width) < MAX_STATIC_SINKAGE
    bek = {"preset": "dry_sand_bekker"}
    assert problem_from_dict(_with("soil", bek)).soil.k_phi == trackopt.soils["dry_sand_bekker"].k_phi
    for moduli, words in (({"k_c": 0.0, "k_phi": 0.0}, "without end"), ({"k_phi": 0.0}, "16.9 m deep")):
        with pytest.raises(ValueError, match="static sinkage up to 1 m") as exc:
            problem_from_dict(_with("soil", {**bek, **moduli}))
        assert words in str(exc.value) and str(exc.value).startswith("soil: n = 1.1, k_c = ")


def test_objective_value_is_what_each_type_minimises():
    assert Objective("energy").value(5.0e6, 300.0) == 5.0e6
    assert Objective("time").value(5.0e6, 300.0) == 300.0
    assert Objective("weighted", time_weight=2000.0).value(5.0e6, 300.0) == 5.0e6 + 2000.0 * 300.0
