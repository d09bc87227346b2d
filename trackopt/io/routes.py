"""Routes as people have them, and the ``[path]`` table of problem files.

``read_route(file, terrain=None, crs=None)`` returns planar points (n, 2) in trackopt's
coordinates (x east, y north, m; a DEM's are metres from its south-west sample) from

* GPX (``.gpx``, read with gpxpy): the first track's points (all its segments), else the first
  route's, else the waypoints; always WGS84 longitude/latitude;
* GeoJSON (``.geojson``, ``.json``): a LineString or MultiLineString geometry, Feature or the
  first such Feature of a FeatureCollection; WGS84 longitude/latitude (RFC 7946) unless
  ``crs`` says otherwise;
* CSV (``.csv``): a header row naming the columns ``x, y`` (planar metres), ``lon, lat`` /
  ``longitude, latitude`` (WGS84 degrees) or ``easting, northing`` (the DEM's own CRS).

``crs``: "local" (trackopt's planar metres), "lonlat" (WGS84 degrees) or "dem" (the DEM file's
own coordinate reference system, e.g. UTM metres); longitude/latitude and DEM coordinates need a
georeferenced terrain (a GeoTIFF, or the Jacksboro grid) and pyproj. Every bad file is one
``ValueError`` naming the file and what is wrong.

Problem files::

    [path]
    file = "route.gpx"           # or points = [[x, y], ...] (m); relative to the problem file
    crs = "lonlat"               # optional: "local" | "lonlat" | "dem" (default from the format)
    smoothing = 2.0              # m, RMS distance of the points from the spline (default 0)
    step = 1.0                   # m between the profile's grid points (or n = points)

With ``[path]`` the start position and heading come from the path's first point and direction
(``[start]`` gives the speed) and ``[goal]`` is optional (its ``speed`` is the end speed);
``trackopt drive`` drives the path, ``trackopt solve`` the free path between the same ends.
"""

from __future__ import annotations

import csv
import json
import math
import os

import numpy as np

from .._validate import check_keys

CRS_KINDS = ("local", "lonlat", "dem")
PATH_KEYS = {"file": "a string", "points": "an array of [x, y] pairs", "crs": "a string",
             "smoothing": "a number", "step": "a number", "n": "an integer"}
_FORMATS = (".gpx", ".geojson", ".json", ".csv")


def _bad(name, what):
    return ValueError(f"{name}: {what}")


def _read_gpx(path, name):
    try:
        import gpxpy
        import gpxpy.gpx
    except ModuleNotFoundError:
        raise _bad(name, "reading GPX needs gpxpy (pip install 'trackopt[geo]')") from None
    try:
        with open(path, encoding="utf-8") as fh:
            g = gpxpy.parse(fh)
    except (gpxpy.gpx.GPXException, ValueError, UnicodeDecodeError) as exc:
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise _bad(name, f"not a readable GPX file ({why})") from None
    pts = []
    for trk in g.tracks:
        for seg in trk.segments:
            pts += [(p.longitude, p.latitude) for p in seg.points]
        if pts:
            break
    if not pts:
        for rte in g.routes:
            pts = [(p.longitude, p.latitude) for p in rte.points]
            if pts:
                break
    if not pts:
        pts = [(p.longitude, p.latitude) for p in g.waypoints]
    if not pts:
        raise _bad(name, "the GPX file has no track, route or waypoint")
    return np.asarray(pts, float), "lonlat"


def _line_coords(obj, name):
    kind = obj.get("type") if isinstance(obj, dict) else None
    if kind == "FeatureCollection":
        for f in obj.get("features") or []:
            geom = (f or {}).get("geometry") or {}
            if geom.get("type") in ("LineString", "MultiLineString"):
                return _line_coords(geom, name)
        raise _bad(name, "the FeatureCollection has no LineString feature")
    if kind == "Feature":
        return _line_coords(obj.get("geometry") or {}, name)
    if kind == "LineString":
        return obj.get("coordinates")
    if kind == "MultiLineString":
        lines = obj.get("coordinates") or []
        return [c for line in lines for c in line]
    raise _bad(name, f"GeoJSON type {kind!r} is not a LineString (accepted: LineString, "
                     "MultiLineString, a Feature or FeatureCollection of one)")


def _read_geojson(path, name):
    try:
        with open(path, encoding="utf-8") as fh:
            obj = json.load(fh)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise _bad(name, f"not valid JSON ({exc})") from None
    coords = _line_coords(obj, name)
    try:
        pts = np.asarray([c[:2] for c in coords], float)
    except (TypeError, ValueError, IndexError):
        raise _bad(name, "the LineString coordinates must be [x, y] or [lon, lat] numbers") from None
    return pts, "lonlat"


_CSV_COLUMNS = ((("x", "y"), "local"), (("lon", "lat"), "lonlat"),
                (("longitude", "latitude"), "lonlat"), (("easting", "northing"), "dem"))


def _read_csv(path, name):
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except UnicodeDecodeError:
        raise _bad(name, "not a text CSV file") from None
    rows = [r for r in rows if r and any(c.strip() for c in r)]
    if not rows:
        raise _bad(name, "the CSV file is empty")
    head = [c.strip().lower() for c in rows[0]]
    for (cx, cy), kind in _CSV_COLUMNS:
        if cx in head and cy in head:
            ix, iy = head.index(cx), head.index(cy)
            break
    else:
        raise _bad(name, f"the CSV header {rows[0]} names no coordinate columns (accepted: x, y | "
                         "lon, lat | longitude, latitude | easting, northing)")
    pts = []
    for k, r in enumerate(rows[1:], start=2):
        try:
            pts.append((float(r[ix]), float(r[iy])))
        except (ValueError, IndexError):
            raise _bad(name, f"line {k}: {cx}, {cy} must be numbers, got {r!r}") from None
    return np.asarray(pts, float).reshape(-1, 2), kind


def read_route(file, terrain=None, crs=None):
    """(points (n, 2) in planar m, description) of a route file (module doc)."""
    path = os.fspath(file)
    name = os.path.basename(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path}: no such route file")
    if os.path.isdir(path):
        raise _bad(name, "is a folder, not a route file")
    ext = os.path.splitext(path)[1].lower()
    if ext == ".gpx":
        pts, kind = _read_gpx(path, name)
    elif ext in (".geojson", ".json"):
        pts, kind = _read_geojson(path, name)
    elif ext == ".csv":
        pts, kind = _read_csv(path, name)
    else:
        raise _bad(name, f"unknown route format {ext!r} (accepted: {', '.join(_FORMATS)})")
    if crs is not None:
        if crs not in CRS_KINDS:
            raise ValueError(f"path.crs = {crs!r} is not known (accepted: "
                             f"{', '.join(repr(c) for c in CRS_KINDS)})")
        if ext == ".gpx" and crs != "lonlat":
            raise _bad(name, f"GPX coordinates are longitude/latitude; path.crs = {crs!r} does not "
                             "apply")
        kind = crs
    if len(pts) < 2:
        raise _bad(name, f"the route has {len(pts)} point(s); need at least 2")
    if not np.all(np.isfinite(pts)):
        raise _bad(name, "the route has non-finite coordinates")
    xy = to_local(pts, kind, terrain, name)
    return xy, f"{name} ({len(pts)} points, {kind} coordinates)"


def to_local(pts, kind, terrain, name):
    """Planar (x, y) m of points given in ``kind`` coordinates ("local", "lonlat", "dem")."""
    pts = np.asarray(pts, float)
    if kind == "local":
        xy = pts
    else:
        georef = getattr(terrain, "georef", None)
        if georef is None:
            raise _bad(name, f"{'longitude/latitude' if kind == 'lonlat' else 'DEM'} coordinates "
                             "need a georeferenced terrain (a GeoTIFF DEM or source = "
                             "\"jacksboro\"); give x, y in metres (path.crs = \"local\") instead")
        if kind == "lonlat":
            lon, lat = pts[:, 0], pts[:, 1]
            if np.any(np.abs(lat) > 90) or np.any(np.abs(lon) > 360):
                raise _bad(name, "longitude/latitude out of range (|lat| <= 90, |lon| <= 360 deg): "
                                 "are these projected coordinates? set path.crs = \"dem\"")
            xy = np.column_stack(georef.from_lonlat(lon, lat))
        else:
            xy = np.column_stack(georef.from_crs(pts[:, 0], pts[:, 1]))
    if terrain is not None and getattr(terrain, "bounds", None) is not None:
        inside = np.asarray(terrain.contains(xy[:, 0], xy[:, 1]), bool)
        if not inside.all():
            k = int(np.argmin(inside))
            b = terrain.bounds
            raise _bad(name, f"point {k + 1} ({pts[k, 0]:.8g}, {pts[k, 1]:.8g}) lies outside the "
                             f"terrain (x {b[0]:.0f}..{b[1]:.0f} m, y {b[2]:.0f}..{b[3]:.0f} m; at "
                             f"x = {xy[k, 0]:.1f}, y = {xy[k, 1]:.1f} m)")
    return xy


def _check_path_table(t):
    if not isinstance(t, dict):
        raise ValueError(f"[path] must be a table, got {t!r}")
    check_keys("path", t, PATH_KEYS)
    if ("file" in t) == ("points" in t):
        raise ValueError("[path] needs exactly one of file = \"route.gpx|.geojson|.csv\" or "
                         "points = [[x, y], ...]")
    if "file" in t and (not isinstance(t["file"], str) or not t["file"]):
        raise ValueError(f"path.file must be a file name, got {t['file']!r}")
    for k in ("smoothing", "step"):
        v = t.get(k)
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))):
            raise ValueError(f"path.{k} must be a number (m), got {v!r}")
    if "step" in t and not (math.isfinite(t["step"]) and t["step"] > 0):
        raise ValueError(f"path.step = {t['step']!r} is out of range; accepted range (0, inf) m")
    if "n" in t and (isinstance(t["n"], bool) or not isinstance(t["n"], int) or
                     not 3 <= t["n"] <= 10**6):
        raise ValueError(f"path.n = {t['n']!r}; accepted: an integer in [3, 1000000]")
    if "crs" in t and t["crs"] not in CRS_KINDS:
        raise ValueError(f"path.crs = {t['crs']!r} is not known (accepted: "
                         f"{', '.join(repr(c) for c in CRS_KINDS)})")


def path_from_table(table, terrain=None, base_dir=None, file=None):
    """The ``trackopt.paths.Path`` of a ``[path]`` table (``file`` overrides its route)."""
    from ..paths import Path

    t = dict(table or {})
    if file is not None:
        t.pop("points", None)
        t["file"] = os.fspath(file)
        base_dir = None
    _check_path_table(t)
    if "points" in t:
        pts = t["points"]
        if not isinstance(pts, list):
            raise ValueError(f"path.points must be an array of [x, y] pairs (m), got {pts!r}")
        xy = to_local(_points(pts), t.get("crs", "local"), terrain, "path.points")
        label = f"path.points ({len(xy)} points)"
    else:
        f = t["file"]
        if base_dir is not None and not os.path.isabs(f):
            f = os.path.join(os.fspath(base_dir), f)
        xy, label = read_route(f, terrain=terrain, crs=t.get("crs"))
    return Path.from_points(xy, smoothing=t.get("smoothing", 0.0), n=t.get("n"), step=t.get("step"),
                            source=label)


def _points(pts):
    from ..paths import _points_array

    return _points_array(pts)


def with_path_ends(spec, base_dir=None):
    """A problem spec whose [start] position/heading and [goal] come from its [path] (module
    doc): what ``problem_from_dict`` calls when a spec has [path]."""
    from ..problem import goal_apart_from_start
    from .terrain_file import terrain_from_spec

    _check_path_table(spec["path"])
    spec = dict(spec)
    st = dict(spec.get("start", {}))
    gl = spec.get("goal")
    needs = any(k not in st for k in ("x", "y", "yaw_deg")) or gl is None or \
        any(k not in gl for k in ("x", "y"))
    if not needs:
        return spec
    terrain = None
    crs = spec["path"].get("crs", "local" if "points" in spec["path"] else None)
    if crs != "local" and "terrain" in spec:
        terrain = terrain_from_spec(spec["terrain"], base_dir=base_dir)
    p = path_from_table(spec["path"], terrain, base_dir)
    st.setdefault("x", float(p.x[0]))
    st.setdefault("y", float(p.y[0]))
    st.setdefault("yaw_deg", math.degrees(float(p.yaw[0])))
    spec["start"] = st
    g = dict(gl or {})
    g.setdefault("x", float(p.x[-1]))
    g.setdefault("y", float(p.y[-1]))
    g["x"], g["y"] = goal_apart_from_start((st["x"], st["y"]), (g["x"], g["y"]))   # a loop
    spec["goal"] = g
    return spec
