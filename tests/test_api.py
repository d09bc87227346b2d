"""The public API: every advertised name resolves, ``import trackopt`` stays light, and the first
steps of a Python user (problem parts, preset names, numpy scalars) work or fail clearly."""

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

import trackopt


@pytest.mark.parametrize("name", sorted(trackopt._LAZY) + sorted(trackopt.__all__))
def test_every_exported_name_resolves_to_the_object_not_a_module(name):
    """Importing every submodule first: a submodule named like an export would shadow it."""
    import importlib
    import pkgutil
    import types
    for m in pkgutil.walk_packages(trackopt.__path__, "trackopt."):
        if not m.name.startswith("trackopt.cli") and m.name != "trackopt.__main__":
            importlib.import_module(m.name)
    obj = getattr(trackopt, name)
    assert obj is not None and not isinstance(obj, types.ModuleType)


def test_unknown_attribute_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        trackopt.nope


def test_import_trackopt_does_not_import_heavy_optional_parts():
    code = ("import sys, trackopt; heavy = [m for m in ('ompl', 'dask', 'distributed', "
            "'matplotlib.pyplot', 'scipy.optimize') if m in sys.modules]; print(heavy)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


# A user's first steps in Python: the problem parts are importable from trackopt, presets may be
# named, numpy scalars are numbers, strings are not, and a misspelt option names the valid ones.

def test_problem_parts_are_exported():
    from trackopt.problem import Goal, Limits, Objective, Pose, SolverOptions
    assert (trackopt.Pose, trackopt.Goal, trackopt.Limits, trackopt.Objective,
            trackopt.SolverOptions) == (Pose, Goal, Limits, Objective, SolverOptions)


def _problem(**kw):
    parts = dict(vehicle="tang2017", soil="dry_sand", terrain=trackopt.Plane(0.1),
                 start=trackopt.Pose(0.0, 0.0, 1.5707963, 1.0), goal=trackopt.Goal(0.0, 40.0))
    parts.update(kw)
    return trackopt.Problem(**parts)


def test_problem_accepts_preset_names():
    p = _problem()
    assert p.vehicle is trackopt.vehicles["tang2017"] and p.soil is trackopt.soils["dry_sand"]


@pytest.mark.parametrize("kw,words", [
    (dict(soil="sand"), ["Problem.soil", "unknown soil preset 'sand'", "dry_sand"]),
    (dict(vehicle=3), ["Problem.vehicle must be a Vehicle or the name of a preset", "int"]),
])
def test_problem_refuses_unknown_presets_clearly(kw, words):
    with pytest.raises(ValueError) as exc:
        _problem(**kw)
    for w in words:
        assert w in str(exc.value)


def test_models_accept_preset_names():
    by_name = trackopt.steady_state("kar", "dry_sand", slope=0.2, heading=0.5, speed=2.0,
                                    curvature=0.1)
    by_obj = trackopt.steady_state(trackopt.vehicles["kar"], trackopt.soils["dry_sand"], slope=0.2,
                                   heading=0.5, speed=2.0, curvature=0.1)
    assert by_name.F_left == by_obj.F_left
    assert trackopt.steady_state_function("kar", "dry_sand").n_in() == 5
    with pytest.raises(ValueError, match="did you mean"):
        trackopt.steady_state("kar", "dry_snad", slope=0.2, heading=0.5, speed=2.0, curvature=0.1)


def test_numpy_scalars_are_numbers():
    pose = trackopt.Pose(np.int64(0), np.float32(0.0), np.float32(1.5), np.float64(1.0))
    assert isinstance(pose.x, float) and pose.yaw == pytest.approx(1.5)
    lim = trackopt.Limits(traction_margin=np.float32(0.8), max_speed=np.int32(2))
    assert lim.traction_margin == pytest.approx(0.8) and lim.max_speed == 2.0
    veh = dataclasses.replace(trackopt.vehicles["kar"], mass=np.float32(18000.0))
    assert type(veh.mass) is float and veh.mass == 18000.0
    opts = trackopt.SolverOptions(intervals=np.int64(30), max_iter=np.int32(200))
    assert type(opts.intervals) is int and opts.intervals == 30 and type(opts.max_iter) is int
    r = trackopt.steady_state("kar", "dry_sand", slope=np.float32(0.1), heading=np.int64(0),
                              speed=np.float32(2.0), curvature=np.float64(0.0))
    assert np.isfinite(r.F_left)


@pytest.mark.parametrize("bad", [["0", "90"], "90", [True, False]])
def test_string_or_bool_headings_are_refused(bad):
    with pytest.raises(ValueError, match="heading must be a number or an array of numbers"):
        trackopt.steady_state("kar", "dry_sand", slope=0.1, heading=bad, speed=1.0, curvature=0.0)


def test_bool_is_not_a_number():
    with pytest.raises(ValueError, match="must be a number"):
        trackopt.Pose(0.0, 0.0, True, 1.0)


def test_misspelt_with_options_keyword_names_the_valid_ones():
    p = _problem()
    assert p.with_options(intervals=30).solver.intervals == 30
    with pytest.raises(ValueError) as exc:
        p.with_options(interval=30)
    msg = str(exc.value)
    assert "unknown option 'interval'" in msg and "did you mean 'intervals'" in msg
    assert "max_iter" in msg and "refine" in msg
    with pytest.raises(ValueError, match="Problem.replace: unknown option 'objectve'"):
        p.replace(objectve=trackopt.Objective("time"))
