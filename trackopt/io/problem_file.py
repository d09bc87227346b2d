"""Problem files: TOML in SI units, angles in degrees under ``_deg`` keys.

```toml
name = "gentle_climb"            # optional; description = "..." too
[vehicle]                        # preset = "name" and/or Vehicle field names as overrides
preset = "tang2017"
[soil]                           # preset and/or Soil field names (friction_angle_deg in degrees)
preset = "dry_sand"
[terrain]                        # trackopt.io.terrain_file (a relative path: beside this file)
type = "plane"
slope_deg = 10.0
[start]                          # x, y (m), yaw_deg (planar, from +x, CCW), speed (m/s, default 0)
x = 0.0
y = 0.0
yaw_deg = 90.0
speed = 1.0
[goal]                           # x, y; yaw_deg and speed optional (free when absent)
x = 0.0
y = 100.0
[objective]                      # type = "energy" | "time" | "weighted"; drive_efficiency,
type = "energy"                  # regen_efficiency, power_sharing, time_weight (W)
[limits]                         # traction_margin, max_speed, max_power, max_curvature, max_accel,
traction_margin = 1.0            # side_slide_margin, rollover_margin, max_heading_step_deg
                                 # (a yaw bound per interval: optional, off by default),
                                 # corridor = {x_min, x_max, y_min, y_max},
                                 # obstacles = [{x, y, radius}, ...]
[solver]                         # intervals, transcription, degree, max_iter, tol, verbose,
intervals = 100                  # time_regularisation, smoothness, rate_regularisation,
                                 # refine, restart, starts (k or "auto"), workers, homotopy
[seed]                           # optional seed: planner = "lattice" (default) or an OMPL
                                 # planner ("rrtstar", ...), time (s), rng_seed
[model]                          # optional: type = "quasi_steady" (default) | "transient";
type = "quasi_steady"            # transient only (refused otherwise): pressure, quadrature =
                                 # [nx, ny], load_iterations, max_slip; either type: lateral =
                                 # "empirical" (default) | "side_bulldozing" (with sinkage, m,
                                 # and unit_weight, N/m^3, default 17e3)
```

Every error is one ``ValueError`` whose message names the key (``limits.traction_margin``), the
value and what is accepted: unknown keys, wrong types, out-of-range values, missing fields.
"""

from __future__ import annotations

import math
import os

from .._validate import check_keys, check_number
from ..params import Soil, Vehicle
from ..presets import soils, vehicles
from ..problem import (Corridor, Goal, Limits, ModelOptions, Objective, Obstacle, Pose, Problem,
                       SeedOptions, SolverOptions, _no_effect)
from .terrain_file import terrain_from_spec
from .toml import load_toml

NUM, INT, BOOL, STR, TABLE, TABLES = "a number", "an integer", "true or false", "a string", \
    "a table", "an array of tables"
INTS = "an array of integers"
INT_OR_AUTO = 'an integer or "auto"'

_TOP = {"name": STR, "description": STR, "vehicle": TABLE, "soil": TABLE, "terrain": TABLE,
        "start": TABLE, "goal": TABLE, "objective": TABLE, "limits": TABLE, "solver": TABLE,
        "seed": TABLE, "model": TABLE, "path": TABLE}
_REQUIRED_TOP = ("vehicle", "soil", "terrain", "start", "goal")

_VEHICLE_NUM = [f for f in Vehicle.field_names() if f not in ("name", "source")]
_SOIL_NUM = [f for f in Soil.field_names() if f not in ("name", "source", "friction_angle")]

_SCHEMA = {
    "vehicle": {"preset": STR, **{f: NUM for f in _VEHICLE_NUM}},
    "soil": {"preset": STR, "friction_angle_deg": NUM, **{f: NUM for f in _SOIL_NUM}},
    "start": {"x": NUM, "y": NUM, "yaw_deg": NUM, "speed": NUM},
    "goal": {"x": NUM, "y": NUM, "yaw_deg": NUM, "speed": NUM},
    "objective": {"type": STR, "drive_efficiency": NUM, "regen_efficiency": NUM,
                  "power_sharing": BOOL, "time_weight": NUM},
    "limits": {"traction_margin": NUM, "max_speed": NUM, "max_power": NUM, "max_curvature": NUM,
               "max_accel": NUM, "side_slide_margin": NUM, "rollover_margin": NUM,
               "max_heading_step_deg": NUM, "corridor": TABLE, "obstacles": TABLES},
    "solver": {"intervals": INT, "transcription": STR, "degree": INT, "max_iter": INT, "tol": NUM,
               "verbose": BOOL, "time_regularisation": NUM, "smoothness": NUM, "refine": INT,
               "restart": INT, "rate_regularisation": NUM,
               "starts": INT_OR_AUTO, "workers": INT, "homotopy": STR},
    "seed": {"planner": STR, "time": NUM, "rng_seed": INT},
    "model": {"type": STR, "pressure": STR, "quadrature": INTS, "load_iterations": INT,
              "max_slip": NUM, "lateral": STR, "sinkage": NUM, "unit_weight": NUM},
    "limits.corridor": {"x_min": NUM, "x_max": NUM, "y_min": NUM, "y_max": NUM},
    "limits.obstacles": {"x": NUM, "y": NUM, "radius": NUM},
}
_REQUIRED = {"start": ("x", "y", "yaw_deg"), "goal": ("x", "y"),
             "limits.obstacles": ("x", "y", "radius")}


def _kind_ok(value, kind) -> bool:
    if kind == NUM:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if kind == INT:
        return isinstance(value, int) and not isinstance(value, bool)
    if kind == BOOL:
        return isinstance(value, bool)
    if kind == STR:
        return isinstance(value, str)
    if kind == TABLE:
        return isinstance(value, dict)
    if kind == TABLES:
        return isinstance(value, list) and all(isinstance(v, dict) for v in value)
    if kind == INT_OR_AUTO:
        return value == "auto" or (isinstance(value, int) and not isinstance(value, bool))
    if kind == INTS:
        return isinstance(value, list) and all(isinstance(v, int) and not isinstance(v, bool)
                                               for v in value)
    raise AssertionError(kind)  # pragma: no cover


def _check_table(where: str, table: dict, schema: dict, required=()) -> None:
    check_keys(where, table, list(schema))
    for key in required:
        if key not in table:
            raise ValueError(f"{where}.{key} is missing (required in [{where}])")
    for key, value in table.items():
        kind = schema[key]
        if not _kind_ok(value, kind):
            raise ValueError(f"{where}.{key} must be {kind}, got {value!r} ({type(value).__name__})")
        if kind == NUM and not math.isfinite(value):
            raise ValueError(f"{where}.{key} = {value!r} is not finite")


def _rename_error(exc: Exception, cls_name: str, table: str) -> ValueError:
    msg = str(exc).replace(f"{cls_name}.", f"{table}.")
    return ValueError(msg)


def _from_preset(table: str, cls, presets, t: dict, required: tuple, names: str):
    """``cls`` from a ``preset`` (with overrides) or from all ``required`` fields of table ``t``."""
    preset = t.pop("preset", None)
    if preset is not None:
        try:
            base = presets[preset]
        except KeyError as exc:
            raise ValueError(f"{table}.preset: {exc.args[0]}") from None
        return base.replace(**t) if t else base
    missing = [f for f in required if f not in t]
    if missing:
        key = "friction_angle_deg" if missing[0] == "friction_angle" else missing[0]
        raise ValueError(f"{table}.{key} is missing (give {table}.preset or all of {names})")
    return cls(**t)


def _vehicle(t: dict) -> Vehicle:
    try:
        return _from_preset("vehicle", Vehicle, vehicles, dict(t),
                            ("mass", "contact_length", "track_width", "tread", "cg_height",
                             "sprocket_radius"),
                            "mass, contact_length, track_width, tread, cg_height, sprocket_radius")
    except ValueError as exc:
        raise _rename_error(exc, "Vehicle", "vehicle") from None


def _soil(t: dict) -> Soil:
    t = dict(t)
    if "friction_angle_deg" in t:
        phi = check_number("soil.friction_angle_deg", t.pop("friction_angle_deg"), 0.0, 90.0,
                           hi_open=True, unit="deg")
        t["friction_angle"] = math.radians(phi)
    try:
        return _from_preset("soil", Soil, soils, t, ("cohesion", "friction_angle", "shear_modulus"),
                            "cohesion, friction_angle_deg, shear_modulus")
    except ValueError as exc:
        msg = str(exc).replace("Soil.friction_angle ", "soil.friction_angle (from friction_angle_deg) ")
        raise _rename_error(ValueError(msg), "Soil", "soil") from None


def _deg(v):
    return None if v is None else math.radians(v)


def problem_from_dict(spec: dict, *, name: str = "problem",
                      base_dir: str | os.PathLike | None = None) -> Problem:
    """Validate a problem spec (the parsed TOML) and build the ``Problem``. Raises one
    ``ValueError`` naming the offending key. Relative file names in it (``terrain.path``,
    ``path.file``) are taken relative to ``base_dir`` (the problem file's folder; None: the
    current directory). A ``[path]`` table (a fixed path, read by ``trackopt.io.routes``) gives
    the start position and heading and the goal when those are absent."""
    if not isinstance(spec, dict):
        raise ValueError(f"a problem spec must be a table (dict), got {type(spec).__name__}")
    _check_table("problem", spec, _TOP)
    if "path" in spec:
        from .routes import with_path_ends

        spec = with_path_ends(spec, base_dir)
    for key in _REQUIRED_TOP:
        if key not in spec:
            raise ValueError(f"[{key}] is missing (required tables: {', '.join(_REQUIRED_TOP)})")
    for table in ("vehicle", "soil", "start", "goal", "objective", "limits", "solver", "seed",
                  "model"):
        if table in spec:
            _check_table(table, spec[table], _SCHEMA[table], _REQUIRED.get(table, ()))
    lim = dict(spec.get("limits", {}))
    if "corridor" in lim:
        _check_table("limits.corridor", lim["corridor"], _SCHEMA["limits.corridor"])
    for o in lim.get("obstacles", []):
        _check_table("limits.obstacles", o, _SCHEMA["limits.obstacles"], _REQUIRED["limits.obstacles"])

    vehicle = _vehicle(spec["vehicle"])
    soil = _soil(spec["soil"])
    terrain = terrain_from_spec(spec["terrain"], base_dir=base_dir)
    st, gl = spec["start"], spec["goal"]
    for where, table in (("start", st), ("goal", gl)):
        if table.get("yaw_deg") is not None:   # checked in the file's unit, degrees
            check_number(f"{where}.yaw_deg", table["yaw_deg"], -720.0, 720.0, unit="deg")
    start = Pose(st["x"], st["y"], math.radians(st["yaw_deg"]), st.get("speed", 0.0))
    goal = Goal(gl["x"], gl["y"], _deg(gl.get("yaw_deg")), gl.get("speed"))
    objective = Objective(**spec.get("objective", {}))
    if "max_heading_step_deg" in lim:
        step = check_number("limits.max_heading_step_deg", lim.pop("max_heading_step_deg"), 0.0, 180.0,
                            lo_open=True, unit="deg")
        lim["max_heading_step"] = math.radians(step)
    if "corridor" in lim:
        lim["corridor"] = Corridor(**lim["corridor"])
    if "obstacles" in lim:
        lim["obstacles"] = tuple(Obstacle(**o) for o in lim["obstacles"])
    limits = Limits(**lim)
    solver = SolverOptions(**spec.get("solver", {}))
    seed = SeedOptions(**spec["seed"]) if "seed" in spec else None
    model = ModelOptions(**spec.get("model", {}))
    if "unit_weight" in spec.get("model", {}) and model.lateral != "side_bulldozing":
        # ModelOptions cannot tell a given unit weight from its default; the file can
        raise ValueError(_no_effect("unit_weight", spec["model"]["unit_weight"], model.lateral))
    _check_model_keys(spec.get("model", {}), spec.get("solver", {}), model)
    _check_pressure_fits(model, vehicle)
    return Problem(vehicle=vehicle, soil=soil, terrain=terrain, start=start, goal=goal,
                   objective=objective, limits=limits, solver=solver, seed=seed, model=model,
                   name=spec.get("name", name), description=spec.get("description", ""))


#: Keys of [model] read only by the transient model (``trackopt.solvers.transient``): the
#: quasi-steady solve never reads them, so a quasi-steady file that gives one is refused (a
#: ``max_slip = 0.5`` there looked like a slip limit that held). The API keeps them on a
#: quasi-steady ``ModelOptions``: ``TransientCollocation().solve`` solves such a problem with
#: the transient model and uses them.
TRANSIENT_ONLY = ("pressure", "quadrature", "load_iterations", "max_slip")


def _check_model_keys(model_table: dict, solver_table: dict, model) -> None:
    """Keys a file gives for the other model type, where they would have no effect: the
    transient keys of [model] on a quasi-steady problem, and ``[solver] starts`` other than 1 on
    a transient one (``trackopt.solvers.solve`` runs one start of the transient model; only the
    quasi-steady solve is multi-started)."""
    if model.type == "quasi_steady":
        given = [k for k in TRANSIENT_ONLY if k in model_table]
        if given:
            key = given[0]
            raise ValueError(f"model.{key} = {model_table[key]!r} has no effect with model.type = "
                             f"'quasi_steady': it is a parameter of the transient model (set "
                             f"model.type = \"transient\", or remove model.{key})")
    elif solver_table.get("starts", 1) != 1:
        raise ValueError(f"solver.starts = {solver_table['starts']!r} has no effect with model.type = "
                         f"'transient': only a quasi-steady solve tries several starts (remove "
                         f"solver.starts, or set model.type = \"quasi_steady\")")


def _check_pressure_fits(model, vehicle) -> None:
    """A ``dual:K`` pressure whose K is out of range for the vehicle's contact length: ModelOptions
    checks the spec's form only (it has no vehicle), so ``trackopt check`` called ``dual:1e9``
    valid and ``trackopt solve`` refused it."""
    from ..models.pressure import pressure_from_spec

    dist = pressure_from_spec(model.pressure)
    if hasattr(dist, "check"):
        try:
            dist.check(vehicle.contact_length)
        except ValueError as exc:
            raise ValueError(f"model.pressure = {model.pressure!r}: {exc}") from None


def load_problem(path: str | os.PathLike) -> Problem:
    """Read and validate a TOML problem file; returns a ``trackopt.Problem``.

    Raises ``FileNotFoundError`` for a missing file and one ``ValueError`` (message prefixed with
    the file name, naming the key) for anything wrong inside it.
    """
    return load_toml(path, "problem",
                     lambda spec, p: problem_from_dict(spec, name=p.stem, base_dir=p.parent))
