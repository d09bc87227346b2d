"""The ``[terrain]`` table of problem and study files: its schema, checked key by key, and the
terrain it describes (``terrain_from_spec``). Angles in degrees under ``_deg`` keys; relative DEM
paths resolve against ``base_dir`` (the folder of the file that holds the table).
"""

from __future__ import annotations

import math
import os

from .._validate import check_bool, check_keys, check_number
from ..problem import MAX_COORDINATE
from ..terrain import (DEFAULT_SPLINE_DEGREE, MAX_ELEVATION, SPLINE_DEGREES, ElevationGrid, Hill,
                       Hills, Plane, Terrain)

__all__ = ["terrain_from_spec"]

_WINDOW_KEYS = ("x_min", "x_max", "y_min", "y_max")
_HILL_KEYS = {"x", "y", "height", "sigma", "sigma_x", "sigma_y"}


def _number(key, val, lo=None, hi=None, *, lo_open=False, unit=""):
    """A number of the table (upper bounds exclusive: slopes below 90 degrees)."""
    return check_number(f"terrain.{key}", val, lo, hi, lo_open=lo_open, hi_open=hi is not None,
                        unit=unit)


#: Largest |uphill_deg|, deg: two turns either way, as ``start.yaw_deg`` (``uphill_deg = 1e300``
#: passed ``trackopt check`` and solved the gentle climb to "energy: 0 MJ": its radians had lost
#: every digit of the direction).
MAX_UPHILL_DEG = 720.0


#: Smallest hill width sigma, m: a hill narrower than 10 cm is a stone under one track, not
#: terrain; sigma = 1e-300 m (and a hill centre at 1e300 m, a width of 1e300 m) raised
#: OverflowError, a traceback, in ``trackopt check``. Centres and widths are bounded by
#: ``MAX_COORDINATE``, heights by the DEM elevations' ``MAX_ELEVATION`` (a height of 1e300 m made
#: the start slope 90 degrees, answered with a line naming neither file nor key).
MIN_HILL_SIGMA = 0.1


def _uphill(spec):
    return check_number("terrain.uphill_deg", spec.get("uphill_deg", 90.0), -MAX_UPHILL_DEG,
                        MAX_UPHILL_DEG, unit="deg")


def _reject_unknown(kind, spec, allowed):
    check_keys("terrain", spec, set(allowed), qualifier=f'for type = "{kind}"')


def _window(spec, full=None):
    given = {k: check_number(f"terrain.{k}", spec[k], -MAX_COORDINATE, MAX_COORDINATE, unit="m")
             for k in _WINDOW_KEYS if k in spec}   # 1e300 overflowed the map's sampling
    if not given:
        return None
    if full is None and len(given) < 4:
        missing = [k for k in _WINDOW_KEYS if k not in given]
        raise ValueError(f"terrain: window needs all of x_min, x_max, y_min, y_max (missing "
                         f"{', '.join(missing)})")
    b = tuple(given.get(k, full[i] if full else None) for i, k in enumerate(_WINDOW_KEYS))
    for lo, hi in (("x_min", "x_max"), ("y_min", "y_max")):
        i, j = _WINDOW_KEYS.index(lo), _WINDOW_KEYS.index(hi)
        if not b[i] < b[j]:
            raise ValueError(f"terrain.{lo} = {b[i]:g} must be below terrain.{hi} = {b[j]:g} (m)")
    return b


def terrain_from_spec(spec: dict, base_dir: str | os.PathLike | None = None) -> Terrain:
    """Build a terrain from a problem file's ``[terrain]`` table (angles in degrees, ``_deg`` keys).

    * ``type = "plane"``: ``slope_deg`` in [0, 90), ``uphill_deg`` (direction of steepest ascent
      from +x, default 90).
    * ``type = "hills"``: ``hills = [{x, y, height, sigma} ...]`` (m; ``sigma_x``/``sigma_y`` for
      elliptic hills) on an optional tilt ``slope_deg``/``uphill_deg``; optional extent ``x_min``,
      ``x_max``, ``y_min``, ``y_max`` (m).
    * ``type = "dem"``: ``source = "jacksboro"`` (the DEM shipped with matplotlib) or
      ``path = "file.npz|.npy|.tif"`` (a relative path is taken relative to ``base_dir``: the
      problem file's folder when ``load_problem`` reads one), optional window
      ``x_min``... (m east/north of the grid's south-west sample; a missing side keeps the full
      extent), ``smoothing`` (cells), ``degree`` of the B-spline (3 or 5, default 5), ``dx``/``dy``
      (m, for .npy), ``north_up`` (bool, default true).

    Unknown types or keys, wrong types and out-of-range values raise ``ValueError`` naming the key.
    """
    if not isinstance(spec, dict):
        raise ValueError(f"terrain must be a table, got {type(spec).__name__}")
    spec = dict(spec)
    kind = spec.pop("type", "plane")
    if kind == "plane":
        _reject_unknown(kind, spec, {"slope_deg", "uphill_deg"})
        slope = _number("slope_deg", spec.get("slope_deg", 0.0), 0.0, 90.0, unit="deg")
        uphill = _uphill(spec)
        return Plane(math.radians(slope), math.radians(uphill))
    if kind == "hills":
        _reject_unknown(kind, spec, {"hills", "slope_deg", "uphill_deg", *_WINDOW_KEYS})
        slope = _number("slope_deg", spec.get("slope_deg", 0.0), 0.0, 90.0, unit="deg")
        uphill = _uphill(spec)
        raw = spec.get("hills", [])
        if not isinstance(raw, (list, tuple)):
            raise ValueError(f"terrain.hills must be an array of tables {{x, y, height, sigma}}, "
                             f"got {raw!r}")
        hills = []
        for k, h in enumerate(raw):
            where = f"hills[{k}]"
            if not isinstance(h, dict):
                raise ValueError(f"terrain.{where} must be a table {{x, y, height, sigma}}, got {h!r}")
            check_keys(f"terrain.{where}", h, _HILL_KEYS, table=False)
            for req in ("x", "y", "height"):
                if req not in h:
                    raise ValueError(f"terrain.{where}.{req} is missing (m)")
            if "sigma" in h and ("sigma_x" in h or "sigma_y" in h):
                raise ValueError(f"terrain.{where}: give sigma or sigma_x/sigma_y, not both")
            sx = h.get("sigma", h.get("sigma_x"))
            sy = h.get("sigma", h.get("sigma_y", sx))
            if sx is None:
                raise ValueError(f"terrain.{where}.sigma is missing (m, > 0)")
            vals = [check_number(f"terrain.{where}.{key}", h[key], -bound, bound, unit="m")
                    for key, bound in (("x", MAX_COORDINATE), ("y", MAX_COORDINATE),
                                       ("height", MAX_ELEVATION))]
            sxv = check_number(f"terrain.{where}.sigma_x" if "sigma_x" in h else f"terrain.{where}.sigma",
                               sx, MIN_HILL_SIGMA, MAX_COORDINATE, unit="m")
            syv = check_number(f"terrain.{where}.sigma_y" if "sigma_y" in h else f"terrain.{where}.sigma",
                               sy, MIN_HILL_SIGMA, MAX_COORDINATE, unit="m")
            hills.append(Hill(*vals, sxv, syv))
        return Hills(tuple(hills), math.radians(slope), math.radians(uphill), _window(spec))
    if kind == "dem":
        _reject_unknown(kind, spec, {"source", "path", "smoothing", "dx", "dy", "north_up",
                                     "degree", *_WINDOW_KEYS})
        source, path = spec.get("source"), spec.get("path")
        if (source is None) == (path is None):
            raise ValueError("terrain: type = \"dem\" needs exactly one of source = \"jacksboro\" or "
                             "path = \"file.npz|.npy|.tif\"")
        smoothing = _number("smoothing", spec.get("smoothing", 0.0), 0.0, unit="cells")
        degree = spec.get("degree", DEFAULT_SPLINE_DEGREE)
        if degree not in SPLINE_DEGREES or isinstance(degree, bool):
            raise ValueError(f"terrain.degree = {degree!r} is out of range; accepted: "
                             f"{', '.join(map(str, SPLINE_DEGREES))}")
        north_up = check_bool("terrain.north_up", spec.get("north_up", True))
        spacing = {k: _number(k, spec[k], 0.0, lo_open=True, unit="m") for k in ("dx", "dy")
                   if k in spec}
        if source is not None:
            if source != "jacksboro":
                raise ValueError(f"terrain.source = {source!r} is not known (accepted: \"jacksboro\")")
            for k in ("dx", "dy", "north_up"):
                if k in spec:
                    raise ValueError(f"terrain.{k} applies to path = ... only, not to source = "
                                     f"\"jacksboro\"")
            full = ElevationGrid.jacksboro(smoothing=0.0)
            return ElevationGrid.jacksboro(window=_window(spec, full.bounds), smoothing=smoothing,
                                           degree=degree)
        if not isinstance(path, str) or not path:
            raise ValueError(f"terrain.path must be a file name, got {path!r}")
        if base_dir is not None and not os.path.isabs(path):
            path = os.path.join(os.fspath(base_dir), path)
        full = ElevationGrid.from_file(path, north_up=north_up, **spacing)
        window = _window(spec, full.bounds)
        if window is None and smoothing == 0.0 and degree == DEFAULT_SPLINE_DEGREE:
            return full
        return ElevationGrid.from_file(path, north_up=north_up, window=window, smoothing=smoothing,
                                       degree=degree, **spacing)
    raise ValueError(f"terrain.type = {kind!r} is not known (accepted: \"plane\", \"hills\", \"dem\")")
