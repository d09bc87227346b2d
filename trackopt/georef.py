"""GeoTIFF elevation models (the ``geo`` extra: rasterio) and the georeference of a grid (pyproj).

``read_geotiff(path)`` returns the elevation samples with row 0 at the southern edge, the sample
spacing in metres and a ``Georef``: how trackopt's planar coordinates (x east, y north, metres
from the grid's south-west sample) relate to the file's coordinate reference system (CRS) and to
longitude/latitude. Projected CRSs (UTM, national grids) keep their metres; geographic ones
(degrees) are converted with pyproj's geodesic (``pyproj.Geod`` on the CRS's ellipsoid): one
cell east and one cell north measured at the grid's mean latitude, so that the grid stays
regular, as the grid itself is regular in degrees (the equirectangular approximation is the
model's: over the 29 km of the Jacksboro grid the east spacing changes by 0.3 % between its
southern and northern edges).

Every problem with a file is one ``ValueError`` naming the file and what is wrong.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np


def _need(module, path):
    try:
        return __import__(module)
    except ModuleNotFoundError:
        raise ValueError(f"{path}: reading it needs {module} (pip install 'trackopt[geo]')") from None


@dataclass(frozen=True)
class Georef:
    """Planar trackopt coordinates of a grid in its CRS: x = (E - e0) * sx, y = (N - n0) * sy,
    (E, N) the CRS's coordinates (metres for a projected CRS; longitude, latitude in degrees for
    a geographic one), (e0, n0) those of the south-west sample, sx, sy metres per CRS unit.
    ``crs`` is anything ``pyproj.CRS.from_user_input`` accepts (EPSG code, WKT)."""

    crs: str
    e0: float
    n0: float
    sx: float = 1.0
    sy: float = 1.0

    @classmethod
    def geographic(cls, crs, lon0, lat0, cell_lon, cell_lat, lat_mid):
        """For a grid regular in degrees: metres per degree from pyproj's geodesic of the CRS's
        ellipsoid at latitude ``lat_mid`` (returns (georef, dx_m, dy_m) of one cell)."""
        pyproj = _need("pyproj", str(crs))
        geod = pyproj.CRS.from_user_input(crs).get_geod()
        _, _, dx = geod.inv(lon0, lat_mid, lon0 + cell_lon, lat_mid)
        _, _, dy = geod.inv(lon0, lat_mid - 0.5 * cell_lat, lon0, lat_mid + 0.5 * cell_lat)
        return cls(str(crs), float(lon0), float(lat0), dx / cell_lon, dy / cell_lat), dx, dy

    def from_crs(self, e, n):
        """(x, y) in m from the grid's own CRS coordinates."""
        e, n = np.asarray(e, float), np.asarray(n, float)
        return (e - self.e0) * self.sx, (n - self.n0) * self.sy

    def from_lonlat(self, lon, lat):
        """(x, y) in m from WGS84 longitude/latitude (degrees), through pyproj."""
        pyproj = _need("pyproj", "longitude/latitude")
        tr = pyproj.Transformer.from_crs("EPSG:4326", self.crs, always_xy=True)
        e, n = tr.transform(np.asarray(lon, float), np.asarray(lat, float))
        return self.from_crs(e, n)

    def to_lonlat(self, x, y):
        """WGS84 (longitude, latitude) in degrees of planar (x, y) in m."""
        pyproj = _need("pyproj", "longitude/latitude")
        tr = pyproj.Transformer.from_crs(self.crs, "EPSG:4326", always_xy=True)
        e = np.asarray(x, float) / self.sx + self.e0
        n = np.asarray(y, float) / self.sy + self.n0
        return tr.transform(e, n)


def read_geotiff(path):
    """(z with row 0 south, dx m, dy m, Georef) of a single-band GeoTIFF DEM (module doc)."""
    path = os.fspath(path)
    name = os.path.basename(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path}: no such file")
    rasterio = _need("rasterio", name)
    from rasterio.errors import RasterioError

    try:
        with rasterio.open(path) as src:
            if src.count < 1:
                raise ValueError(f"{name}: the GeoTIFF has no band")
            z = src.read(1, masked=True).astype(float).filled(np.nan)
            tr, crs, bounds = src.transform, src.crs, src.bounds
    except RasterioError as exc:
        raise ValueError(f"{name}: not a readable GeoTIFF ({str(exc).splitlines()[0]})") from None
    if tr.b != 0 or tr.d != 0:
        raise ValueError(f"{name}: the raster is rotated (affine terms b = {tr.b:g}, d = {tr.d:g}); "
                         "warp it north-up first (gdalwarp)")
    if crs is None:
        raise ValueError(f"{name}: the GeoTIFF has no coordinate reference system")
    if z.ndim != 2 or min(z.shape) < 2:
        raise ValueError(f"{name}: the elevation band has shape {z.shape}; need a 2-D grid")
    if np.isnan(z).any():
        k = int(np.isnan(z).sum())
        raise ValueError(f"{name}: {k} of {z.size} elevation samples are nodata; fill the voids "
                         "first (gdal_fillnodata)")
    if tr.e < 0:            # north-up: row 0 of the file is the north edge
        z = z[::-1]
    if tr.a < 0:            # columns running east to west
        z = z[:, ::-1]
    ce, cn = abs(tr.a), abs(tr.e)
    # the south-west sample's centre in CRS coordinates (the bounds' edges as the transform's
    # signs give them: left > right when the columns run west)
    e0 = min(bounds.left, bounds.right) + 0.5 * ce
    n0 = min(bounds.bottom, bounds.top) + 0.5 * cn
    if crs.is_geographic:
        lat_mid = 0.5 * (bounds.bottom + bounds.top)
        geo, dx, dy = Georef.geographic(crs.to_wkt(), e0, n0, ce, cn, lat_mid)
    else:
        unit = crs.linear_units_factor[1] if crs.linear_units_factor else 1.0
        geo, dx, dy = Georef(crs.to_wkt(), e0, n0, unit, unit), ce * unit, cn * unit
    if not (math.isfinite(dx) and dx > 0 and math.isfinite(dy) and dy > 0):
        raise ValueError(f"{name}: bad sample spacing {dx!r} x {dy!r} m")
    return np.ascontiguousarray(z), float(dx), float(dy), geo
