"""Routes and DEMs in the formats people have them: GPX, GeoJSON, CSV, GeoTIFF (projected and
geographic), and one line naming the file for every bad one."""

import json

import gpxpy  # the test extra installs the geo formats, so these tests run in CI, never skip
import numpy as np
import pytest
import rasterio
from affine import Affine

from trackopt.cli import main
from trackopt.io.routes import read_route
from trackopt.terrain import ElevationGrid, metres_per_degree


def _tif(path, crs, west, north, cell, z, nodata=None):
    with rasterio.open(path, "w", driver="GTiff", height=z.shape[0], width=z.shape[1], count=1,
                       dtype="float32", crs=crs, transform=Affine.translation(west, north) @ Affine.scale(cell, -cell),
                       nodata=nodata) as dst:
        dst.write(z.astype("float32"), 1)
    return path


def _ramp(rows=12, cols=15):
    """Rising 1 per column east and 0.5 per row north (row 0 of the file is the north edge)."""
    j, i = np.mgrid[0:rows, 0:cols]
    return 100.0 + 1.0 * i + 0.5 * (rows - 1 - j)


@pytest.fixture
def utm_tif(tmp_path):
    # UTM zone 16N, 10 m cells; the south-west sample's centre at E 700005, N 4060005
    return _tif(tmp_path / "utm.tif", "EPSG:32616", 700000.0, 4060120.0, 10.0, _ramp())


@pytest.fixture
def geo_tif(tmp_path):
    # WGS84 degrees, 3 arc-second cells near Jacksboro
    return _tif(tmp_path / "geo.tif", "EPSG:4326", -84.3, 36.6, 1 / 1200, _ramp())


def test_a_projected_geotiff_keeps_its_metres_and_its_orientation(utm_tif):
    g = ElevationGrid.from_file(utm_tif)
    assert (g.dx, g.dy) == (10.0, 10.0)
    assert g.bounds == (0.0, 140.0, 0.0, 110.0)
    assert g.elevation(0.0, 0.0) == pytest.approx(100.0)          # south-west: lowest
    zx, zy = g.gradient(70.0, 55.0)
    assert (zx, zy) == (pytest.approx(0.1), pytest.approx(0.05))   # 1 m / 10 m east, 0.5 m north
    x, y = g.georef.from_crs(700005.0 + 30.0, 4060005.0 + 20.0)
    assert (float(x), float(y)) == (pytest.approx(30.0), pytest.approx(20.0))


def test_a_geographic_geotiff_is_converted_with_pyproj(geo_tif):
    g = ElevationGrid.from_file(geo_tif)
    lat = 36.6 - 6 / 1200
    mx, my = metres_per_degree(lat)
    assert g.dx == pytest.approx(mx / 1200, rel=1e-6)      # pyproj's geodesic = WGS84 formula
    assert g.dy == pytest.approx(my / 1200, rel=1e-6)
    lon0, lat0 = -84.3 + 0.5 / 1200, 36.6 - 11.5 / 1200     # the south-west sample's centre
    x, y = g.georef.from_lonlat(lon0 + 4 / 1200, lat0 + 2 / 1200)
    assert (float(x), float(y)) == (pytest.approx(4 * g.dx, rel=1e-6), pytest.approx(2 * g.dy, rel=1e-6))


def test_gpx_geojson_and_csv_routes_land_on_the_same_points(tmp_path, geo_tif, utm_tif):
    geo = ElevationGrid.from_file(geo_tif)
    lon0, lat0 = -84.3 + 0.5 / 1200, 36.6 - 11.5 / 1200
    lonlat = np.array([[lon0 + k / 1200, lat0 + 0.5 * k / 1200] for k in range(1, 8)])
    gpx = gpxpy.gpx.GPX()
    trk = gpxpy.gpx.GPXTrack()
    seg = gpxpy.gpx.GPXTrackSegment()
    seg.points = [gpxpy.gpx.GPXTrackPoint(lat, lon) for lon, lat in lonlat]
    trk.segments.append(seg)
    gpx.tracks.append(trk)
    (tmp_path / "r.gpx").write_text(gpx.to_xml())
    (tmp_path / "r.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "geometry": {"type": "Point", "coordinates": [0, 0]}},
        {"type": "Feature", "geometry": {"type": "LineString", "coordinates": lonlat.tolist()}}]}))
    (tmp_path / "r.csv").write_text("lat,lon\n" + "".join(f"{b},{a}\n" for a, b in lonlat))
    pts = [read_route(tmp_path / f, terrain=geo)[0] for f in ("r.gpx", "r.geojson", "r.csv")]
    for p in pts[1:]:
        assert np.allclose(p, pts[0], atol=1e-6)
    assert pts[0][0] == pytest.approx([geo.dx, 0.5 * geo.dy], rel=1e-6)
    # planar x, y and the DEM's own CRS (easting, northing)
    utm = ElevationGrid.from_file(utm_tif)
    (tmp_path / "xy.csv").write_text("x,y\n10,10\n50,40\n")
    (tmp_path / "en.csv").write_text("easting,northing\n700015,4060015\n700055,4060045\n")
    assert np.allclose(read_route(tmp_path / "xy.csv", terrain=utm)[0], [[10, 10], [50, 40]])
    assert np.allclose(read_route(tmp_path / "en.csv", terrain=utm)[0], [[10, 10], [50, 40]])
    # a LineString in the DEM's coordinates, said so by path.crs
    (tmp_path / "en.geojson").write_text(json.dumps(
        {"type": "LineString", "coordinates": [[700015, 4060015], [700055, 4060045]]}))
    assert np.allclose(read_route(tmp_path / "en.geojson", terrain=utm, crs="dem")[0],
                       [[10, 10], [50, 40]])


def test_a_drive_problem_on_a_geotiff_with_a_gpx_route(tmp_path, utm_tif, capsys):
    import pyproj

    tr = pyproj.Transformer.from_crs("EPSG:32616", "EPSG:4326", always_xy=True)
    gpx = gpxpy.gpx.GPX()
    rte = gpxpy.gpx.GPXRoute()
    for e, n in ((700015, 4060015), (700075, 4060025), (700125, 4060095)):
        lon, lat = tr.transform(e, n)
        rte.points.append(gpxpy.gpx.GPXRoutePoint(lat, lon))
    gpx.routes.append(rte)
    (tmp_path / "route.gpx").write_text(gpx.to_xml())
    (tmp_path / "p.toml").write_text(
        '[vehicle]\npreset = "tang2017"\n[soil]\npreset = "dry_sand"\n'
        '[terrain]\ntype = "dem"\npath = "utm.tif"\n[start]\nspeed = 1.0\n'
        '[objective]\ntype = "time"\n[limits]\nmax_speed = 2.0\nmax_curvature = 0.2\n'
        '[path]\nfile = "route.gpx"\n')
    assert main(["drive", str(tmp_path / "p.toml")]) == 0
    out = capsys.readouterr().out
    assert "duration:" in out and "worst margin" in out


@pytest.mark.parametrize("name, text, match", [
    ("r.csv", "", "the CSV file is empty"),
    ("r.csv", "a,b\n1,2\n", "names no coordinate columns"),
    ("r.csv", "x,y\n1,2\n3,oops\n", "line 3: x, y must be numbers"),
    ("r.csv", "x,y\n1,2\n", "need at least 2"),
    ("r.gpx", "<gpx><trk>", "not a readable GPX file"),
    ("r.gpx", '<?xml version="1.0"?><gpx version="1.1" creator="t"></gpx>', "no track, route or waypoint"),
    ("r.geojson", "{not json", "not valid JSON"),
    ("r.geojson", '{"type": "Point", "coordinates": [0, 0]}', "is not a LineString"),
    ("r.geojson", '{"type": "LineString", "coordinates": [["a", 1], [2, 3]]}', "must be [x, y]"),
    ("r.kml", "<kml/>", "unknown route format '.kml'"),
    ("r.geojson", '{"type": "LineString", "coordinates": [[700015, 4060015], [700055, 4060045]]}',
     "longitude/latitude out of range"),
])
def test_every_bad_route_is_one_line_naming_the_file(tmp_path, utm_tif, capsys, name, text, match):
    f = tmp_path / name
    f.write_text(text)
    terrain = ElevationGrid.from_file(utm_tif)
    with pytest.raises(ValueError, match=name.replace(".", r"\.")) as e:
        read_route(f, terrain=terrain)
    assert match in str(e.value) and "\n" not in str(e.value)
    (tmp_path / "p.toml").write_text(
        '[vehicle]\npreset = "tang2017"\n[soil]\npreset = "dry_sand"\n'
        '[terrain]\ntype = "dem"\npath = "utm.tif"\n[start]\nspeed = 1.0\n'
        f'[path]\nfile = "{name}"\n')
    assert main(["drive", str(tmp_path / "p.toml")]) == 2
    err = capsys.readouterr().err.strip()
    assert name in err and match in err and len(err.splitlines()) == 1


def test_a_route_off_the_dem_or_without_a_georeference(tmp_path, utm_tif):
    terrain = ElevationGrid.from_file(utm_tif)
    (tmp_path / "off.csv").write_text("x,y\n10,10\n500,40\n")
    with pytest.raises(ValueError, match=r"off\.csv: point 2 .* lies outside the terrain"):
        read_route(tmp_path / "off.csv", terrain=terrain)
    (tmp_path / "ll.csv").write_text("lon,lat\n-84.3,36.6\n-84.2,36.6\n")
    with pytest.raises(ValueError, match="need a georeferenced terrain"):
        read_route(tmp_path / "ll.csv", terrain=ElevationGrid(np.zeros((8, 8)), 10.0, 10.0))


@pytest.mark.parametrize("kind, match", [("nodata", "nodata"), ("nocrs", "no coordinate reference"),
                                         ("garbage", "not a readable GeoTIFF")])
def test_every_bad_geotiff_is_one_line_naming_the_file(tmp_path, capsys, kind, match):
    f = tmp_path / "bad.tif"
    z = _ramp()
    if kind == "nodata":
        z[3, 4] = -9999.0
        _tif(f, "EPSG:32616", 700000.0, 4060120.0, 10.0, z, nodata=-9999.0)
    elif kind == "nocrs":
        _tif(f, None, 700000.0, 4060120.0, 10.0, z)
    else:
        f.write_bytes(b"II*\x00 not a tiff at all")
    with pytest.raises(ValueError, match=match) as e:
        ElevationGrid.from_file(f)
    assert "bad.tif" in str(e.value) and "\n" not in str(e.value)
    (tmp_path / "p.toml").write_text(
        '[vehicle]\npreset = "tang2017"\n[soil]\npreset = "dry_sand"\n'
        '[terrain]\ntype = "dem"\npath = "bad.tif"\n[start]\nspeed = 1.0\n'
        '[path]\npoints = [[0, 0], [10, 0]]\n')
    assert main(["drive", str(tmp_path / "p.toml")]) == 2
    err = capsys.readouterr().err.strip()
    assert "bad.tif" in err and len(err.splitlines()) == 1


def test_a_geotiff_whose_columns_run_west_is_flipped(tmp_path, utm_tif):
    """The same ramp stored east to west (a negative x cell size) is the same terrain."""
    z = _ramp()[:, ::-1]
    with rasterio.open(tmp_path / "west.tif", "w", driver="GTiff", height=z.shape[0],
                       width=z.shape[1], count=1, dtype="float32", crs="EPSG:32616",
                       transform=Affine.translation(700150.0, 4060120.0) @ Affine.scale(-10.0, -10.0)
                       ) as dst:
        dst.write(z.astype("float32"), 1)
    g, ref = ElevationGrid.from_file(tmp_path / "west.tif"), ElevationGrid.from_file(utm_tif)
    assert g.bounds == ref.bounds
    for x, y in ((0.0, 0.0), (70.0, 55.0), (130.0, 100.0)):
        assert g.elevation(x, y) == pytest.approx(ref.elevation(x, y))
    assert g.gradient(70.0, 55.0)[0] == pytest.approx(0.1)
    assert g.georef.from_crs(700035.0, 4060025.0)[0] == pytest.approx(30.0)
