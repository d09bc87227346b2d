"""Terrains: elevation z(x, y) over planar coordinates (x east, y north, metres) and what the models
need from it: the local slope alpha, the uphill direction and the vehicle's heading on the slope.

Every method accepts floats, numpy arrays and CasADi symbols. A terrain is a frozen
value object; every kind (``Plane``, ``Hills``, ``ElevationGrid``) implements ``elevation`` and ``gradient`` and
inherit the rest from ``Terrain``.

Geometry: a planar direction ``yaw`` (radians from +x, counter-clockwise) at a point where the
gradient is grad z = (z_x, z_y) has, on the surface, the heading from the uphill fall line

    psi = atan2(sin(d) cos(alpha), cos(d)),   d = yaw - uphill,

because the surface stretches lengths along the fall line by 1/cos(alpha) and leaves the contour
direction alone; ``stretch`` = ds_surface / ds_planar = sqrt(1 + (grad z . t)^2) for the planar unit
tangent t. On flat ground the uphill direction is undefined: it is taken along +x there, smoothly
(the gradient is regularised over 1e-9), and the heading does not matter to the models.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from . import _sym as s
from ._validate import check_number

_GRAD_EPS = 1e-9


def slope_from_gradient(zx, zy):
    """Inclination alpha = atan(|grad z|) (rad) of a surface with gradient (z_x, z_y); smooth at
    a flat point through the width _GRAD_EPS."""
    return s.atan2(s.sqrt(zx * zx + zy * zy + _GRAD_EPS**2) - _GRAD_EPS, 1.0)


def heading_from_gradient(zx, zy, yaw):
    """Heading on the slope psi (rad; 0 = straight uphill, CCW positive) of planar yaw
    ``yaw`` on a surface with gradient (z_x, z_y)."""
    g2 = zx * zx + zy * zy
    gn = s.sqrt(g2 + _GRAD_EPS**2)
    cos_a = 1.0 / s.sqrt(1.0 + g2)
    # d = yaw - uphill, via the unit gradient (finite on flat ground)
    ux, uy = (zx + _GRAD_EPS) / gn, zy / gn
    cy, sy = s.cos(yaw), s.sin(yaw)
    cos_d = cy * ux + sy * uy
    sin_d = sy * ux - cy * uy
    return s.atan2(sin_d * cos_a, cos_d)


def geodesic_yaw_rate(zx, zy, zxx, zxy, zyy, yaw):
    """Planar yaw rate per unit surface speed (rad/m) of a path that does not steer on a curved
    surface z(x, y): yaw' = V (kappa / (d psi / d yaw) - geodesic_yaw_rate), kappa the geodesic
    curvature (what the tracks steer), rad/m.

    Derivation (planar tangent t = (cos yaw, sin yaw)): the surface curve
    r = (x, y, z) has geodesic curvature kappa_g = (r'' . (n x r')) / |r'|^3. With
    p = grad z . t (along-track gradient), m = grad z . (-sin yaw, cos yaw) (cross gradient),
    H = t' Hess(z) t, W^2 = 1 + |grad z|^2 = 1 + p^2 + m^2 and S = sqrt(1 + p^2) (``stretch``),
    it is kappa_g = (H m / W + W dyaw/ds_p) / S^3 per planar metre s_p, so
    dyaw/dt = V (kappa_g S^2 - H m / (W S)) / W. The first term is the plane's (it equals
    V kappa / (d psi / d yaw), since d psi / d yaw = W / S^2); the second, returned here as
    H m / (W^2 S), is the turning a planar-straight line needs on curved ground, where driving
    straight on the surface (a geodesic) bends in the plan. Zero on planes.
    """
    c, sn = s.cos(yaw), s.sin(yaw)
    p = zx * c + zy * sn
    m = zy * c - zx * sn
    H = zxx * c * c + 2.0 * zxy * c * sn + zyy * sn * sn
    W2 = 1.0 + zx * zx + zy * zy
    return H * m / (W2 * s.sqrt(1.0 + p * p))


def stretch_from_gradient(zx, zy, yaw):
    """Surface length per planar length along ``yaw``: sqrt(1 + (grad z . t)^2) >= 1."""
    dz = zx * s.cos(yaw) + zy * s.sin(yaw)
    return s.sqrt(1.0 + dz * dz)


class Terrain:
    """Base class: subclasses define ``elevation(x, y)`` and ``gradient(x, y) -> (z_x, z_y)``."""

    def elevation(self, x, y):  # pragma: no cover - abstract
        raise NotImplementedError

    def gradient(self, x, y):  # pragma: no cover - abstract
        raise NotImplementedError

    def hessian(self, x, y):
        """Second derivatives (z_xx, z_xy, z_yy) of the elevation, 1/m. This generic version
        differentiates ``gradient`` with CasADi (any terrain written with ``trackopt._sym``);
        subclasses with closed forms override it."""
        fn = getattr(self, "_hess_fn", None)
        if fn is None:
            xs, ys = ca.SX.sym("x"), ca.SX.sym("y")
            gx, gy = self.gradient(xs, ys)
            J = ca.jacobian(ca.vertcat(gx, gy), ca.vertcat(xs, ys))
            fn = ca.Function("terrain_hessian", [xs, ys], [J[0, 0], 0.5 * (J[0, 1] + J[1, 0]),
                                                           J[1, 1]])
            object.__setattr__(self, "_hess_fn", fn)
        if s.is_symbolic(x, y):
            return tuple(fn(x, y))
        xa, ya = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        out = fn.map(max(xa.size, 1))(xa.ravel()[None, :], ya.ravel()[None, :])
        res = tuple(np.asarray(v, float).reshape(xa.shape) for v in out)
        return tuple(float(v) for v in res) if xa.ndim == 0 else res

    def slope(self, x, y):
        """Local inclination alpha = atan(|grad z|), rad."""
        return slope_from_gradient(*self.gradient(x, y))

    def uphill(self, x, y):
        """Planar direction of steepest ascent, rad from +x (counter-clockwise)."""
        zx, zy = self.gradient(x, y)
        return s.atan2(zy, zx + _GRAD_EPS)

    def heading(self, x, y, yaw):
        """Heading on the slope psi (0 = straight uphill, CCW positive) of a vehicle whose
        planar yaw is ``yaw`` at (x, y), rad."""
        return heading_from_gradient(*self.gradient(x, y), yaw)

    def stretch(self, x, y, yaw):
        """Surface length per planar length along ``yaw``: sqrt(1 + (grad z . t)^2), >= 1."""
        return stretch_from_gradient(*self.gradient(x, y), yaw)

    #: (x_min, x_max, y_min, y_max) in m where the terrain is defined; None: everywhere.
    bounds = None

    def contains(self, x, y) -> bool:
        """True where the terrain is defined (planes: everywhere)."""
        return True


@dataclass(frozen=True)
class Plane(Terrain):
    """An inclined plane through z(0, 0) = 0 with inclination ``slope`` (rad, [0, pi/2)) rising
    towards the planar direction ``uphill`` (rad from +x; default pi/2 = north)."""

    slope_angle: float = 0.0
    uphill_direction: float = math.pi / 2

    def __post_init__(self):
        check_number("Plane.slope_angle", float(self.slope_angle), 0.0, math.pi / 2, hi_open=True,
                     unit="rad")
        check_number("Plane.uphill_direction", float(self.uphill_direction), unit="rad")

    def gradient(self, x, y):
        t = math.tan(self.slope_angle)
        return (t * math.cos(self.uphill_direction) + 0.0 * x,
                t * math.sin(self.uphill_direction) + 0.0 * y)

    def elevation(self, x, y):
        zx, zy = self.gradient(0.0, 0.0)
        return zx * x + zy * y

    def hessian(self, x, y):
        zero = 0.0 * x + 0.0 * y
        return zero, zero, zero


# ----------------------------------------------------------------------------------------------
# Analytic hills (sums of Gaussians on an optional inclined plane): known gradients, for tests
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Hill:
    """One Gaussian bump: ``height * exp(-((x - x0)^2 / (2 sigma_x^2) + (y - y0)^2 / (2 sigma_y^2)))``.

    ``x0``, ``y0`` (m) centre; ``height`` (m, negative for a hollow); ``sigma_x``, ``sigma_y`` (m, > 0)
    the standard deviations along x and y.
    """

    x0: float
    y0: float
    height: float
    sigma_x: float
    sigma_y: float | None = None

    def __post_init__(self):
        for name in ("x0", "y0", "height"):
            check_number(f"Hill.{name}", float(getattr(self, name)), unit="m")
        if self.sigma_y is None:
            object.__setattr__(self, "sigma_y", self.sigma_x)
        for name in ("sigma_x", "sigma_y"):
            check_number(f"Hill.{name}", float(getattr(self, name)), 0.0, lo_open=True, unit="m")


@dataclass(frozen=True)
class Hills(Terrain):
    """A sum of Gaussian hills on an inclined plane (``Plane(slope_angle, uphill_direction)``).

    Elevation and gradient are closed-form (exact), so this terrain is the reference the DEM
    interpolant is tested against. ``bounds`` (x_min, x_max, y_min, y_max, m) optionally limits
    where it is defined (``contains``; planners use it as their window).
    """

    hills: tuple = ()
    slope_angle: float = 0.0
    uphill_direction: float = math.pi / 2
    bounds: tuple | None = None

    def __post_init__(self):
        object.__setattr__(self, "hills", tuple(h if isinstance(h, Hill) else Hill(*h)
                                                for h in self.hills))
        Plane(self.slope_angle, self.uphill_direction)   # validates the tilt
        if self.bounds is not None:
            object.__setattr__(self, "bounds", _check_bounds("Hills.bounds", self.bounds))

    def _tilt(self):
        t = math.tan(self.slope_angle)
        return t * math.cos(self.uphill_direction), t * math.sin(self.uphill_direction)

    def elevation(self, x, y):
        px, py = self._tilt()
        z = px * x + py * y
        for h in self.hills:
            z = z + h.height * s.exp(-0.5 * (((x - h.x0) / h.sigma_x) ** 2
                                             + ((y - h.y0) / h.sigma_y) ** 2))
        return z

    def gradient(self, x, y):
        px, py = self._tilt()
        zx, zy = px + 0.0 * x, py + 0.0 * y
        for h in self.hills:
            e = h.height * s.exp(-0.5 * (((x - h.x0) / h.sigma_x) ** 2 + ((y - h.y0) / h.sigma_y) ** 2))
            zx = zx - e * (x - h.x0) / h.sigma_x**2
            zy = zy - e * (y - h.y0) / h.sigma_y**2
        return zx, zy

    def hessian(self, x, y):
        zxx = zxy = zyy = 0.0 * x + 0.0 * y
        for h in self.hills:
            e = h.height * s.exp(-0.5 * (((x - h.x0) / h.sigma_x) ** 2 + ((y - h.y0) / h.sigma_y) ** 2))
            ux, uy = (x - h.x0) / h.sigma_x**2, (y - h.y0) / h.sigma_y**2
            zxx = zxx + e * (ux * ux - 1.0 / h.sigma_x**2)
            zyy = zyy + e * (uy * uy - 1.0 / h.sigma_y**2)
            zxy = zxy + e * ux * uy
        return zxx, zxy, zyy

    def contains(self, x, y) -> bool:
        return _in_bounds(self.bounds, x, y)


# ----------------------------------------------------------------------------------------------
# Elevation grids (DEM)
# ----------------------------------------------------------------------------------------------
#: WGS84 semi-major axis (m) and first eccentricity squared (NIMA TR8350.2, Table 3.1).
WGS84_A = 6378137.0
WGS84_E2 = 6.69437999014e-3


def metres_per_degree(latitude_deg: float) -> tuple[float, float]:
    """Length of one degree of longitude (east) and of latitude (north) at ``latitude_deg`` on the
    WGS84 ellipsoid, m/deg: ``(pi/180) N cos(phi)`` and ``(pi/180) M`` with the prime-vertical
    radius ``N = a / sqrt(1 - e^2 sin^2 phi)`` and the meridional radius
    ``M = a (1 - e^2) / (1 - e^2 sin^2 phi)^(3/2)``."""
    phi = math.radians(latitude_deg)
    w = 1.0 - WGS84_E2 * math.sin(phi) ** 2
    n = WGS84_A / math.sqrt(w)
    m = WGS84_A * (1.0 - WGS84_E2) / w**1.5
    return math.radians(1.0) * n * math.cos(phi), math.radians(1.0) * m


#: Largest |elevation| of a DEM sample, m (Earth's relief spans -11 km to +9 km; 1e300 made the
#: slopes NaN).
MAX_ELEVATION = 1e5

#: Accepted degrees of the DEM's interpolating B-spline (odd: the knots sit at the samples).
SPLINE_DEGREES = (3, 5)
#: The default degree (see ``ElevationGrid``).
DEFAULT_SPLINE_DEGREE = 5


def _scalar_spacing(data, key, path) -> float:
    """The grid spacing ``key`` of an .npz DEM as a float; one line if it is not a single number."""
    value = np.asarray(data[key])
    if value.size != 1 or not np.issubdtype(value.dtype, np.number):
        raise ValueError(f"terrain.path = {path!r}: '{key}' in the .npz must be one number (m), got "
                         f"an array of shape {value.shape}")
    return float(value.reshape(()))


class ElevationGrid(Terrain):
    """A digital elevation model on a regular grid with a smooth interpolant usable inside CasADi.

    ``elevation`` is a 2-D array indexed ``[row, column]`` with **row 0 the southern edge** and
    column 0 the western edge; samples are ``dx`` (east) and ``dy`` (north) metres apart, and sample
    [0, 0] sits at planar coordinates ``origin`` (default (0, 0)): x is metres east, y metres north
    of the grid's south-west sample. The terrain is defined on the hull of the samples
    (``bounds``); ``window`` = (x_min, x_max, y_min, y_max) crops it (coordinates are kept, so a
    window does not move the map).

    Interpolant: a tensor-product B-spline of ``degree`` 5 (default; C4) or 3 (C2) that passes
    through every sample (``casadi.interpolant(..., "bspline")``), and the gradient is its exact
    derivative (CasADi differentiates the spline). Why quintic: the OCP's limits depend on the
    gradient, so IPOPT's Hessian holds third derivatives of the elevation, which a cubic makes
    piecewise constant, jumping at every cell boundary a collocation point crosses. Measured on
    the Jacksboro routes (weighted objective, 80 intervals + one refinement): the steep-face
    route never converged with a cubic (1000 iterations at 160 and at 240 intervals) and was
    optimal in 509 + 264 iterations with a quintic; the ridge crossing needed 80 + 160 intervals
    (52 s) with a cubic and 80 intervals, 128 iterations (18 s) with a quintic, at the same
    energy to 0.05 %. The spline is evaluated two ways, to the same values (1e-11 relative):
    SX symbols call the interpolant (``function``, ``gradient_function``); numbers, numpy arrays
    and MX symbols evaluate its polynomial pieces (``patches``, ``derivatives``), one per cell,
    which the OCP differentiates as plain polynomials (the cell lookup has no derivative): the
    Jacksboro ridge route's Lagrangian Hessian costs a third of what the interpolant's call
    nodes cost. ``smoothing`` (in cells, default 0) applies a Gaussian filter to the samples
    first, for noisy or coarsely quantised DEMs. Outside the samples' hull the interpolant is 0
    and the pieces extend the edge cells' polynomials; neither is terrain: check ``contains``
    (problems and planners do; the OCP bounds its positions to the hull).
    """

    #: How x, y relate to a map projection and to longitude/latitude (``trackopt.georef.Georef``)
    #: when the grid came from a georeferenced file; None otherwise.
    georef = None

    def __init__(self, elevation, dx: float, dy: float, *, origin=(0.0, 0.0), window=None,
                 smoothing: float = 0.0, name: str = "dem", degree: int = None):
        z = np.asarray(elevation, dtype=float)
        degree = DEFAULT_SPLINE_DEGREE if degree is None else degree
        if degree not in SPLINE_DEGREES or isinstance(degree, bool):
            raise ValueError(f"ElevationGrid.degree = {degree!r} is out of range; accepted: "
                             f"{', '.join(map(str, SPLINE_DEGREES))}")
        if z.ndim != 2 or min(z.shape) < degree + 1:
            raise ValueError(f"ElevationGrid.elevation must be a 2-D array with at least "
                             f"{degree + 1} x {degree + 1} samples for a degree-{degree} spline, got "
                             f"shape {z.shape}")
        if not np.all(np.isfinite(z)):
            raise ValueError("ElevationGrid.elevation has non-finite samples (NaN/inf: fill the voids "
                             "first)")
        if np.max(np.abs(z)) > MAX_ELEVATION:
            raise ValueError(f"ElevationGrid.elevation = {float(z.flat[np.argmax(np.abs(z))]):g} m is "
                             f"out of range; accepted range [-{MAX_ELEVATION:g}, {MAX_ELEVATION:g}] m "
                             "(elevations in metres)")
        for key, val in (("dx", dx), ("dy", dy)):
            check_number(f"ElevationGrid.{key}", float(val), 0.0, lo_open=True, unit="m")
        check_number("ElevationGrid.smoothing", float(smoothing), 0.0, unit="cells")
        self.dx, self.dy = float(dx), float(dy)
        self.origin = (float(origin[0]), float(origin[1]))
        self.smoothing = float(smoothing)
        self.degree = int(degree)
        self.name = name
        self.full_bounds = (self.origin[0], self.origin[0] + (z.shape[1] - 1) * self.dx,
                            self.origin[1], self.origin[1] + (z.shape[0] - 1) * self.dy)
        i0, i1, j0, j1 = 0, z.shape[1] - 1, 0, z.shape[0] - 1
        if window is not None:
            w = _check_bounds("window", window)
            fb = self.full_bounds
            tol = 1e-6 * max(fb[1] - fb[0], fb[3] - fb[2])
            for k, key in enumerate(("x_min", "x_max", "y_min", "y_max")):
                outside = w[k] < fb[k] - tol if k % 2 == 0 else w[k] > fb[k] + tol
                inverted = w[k] > fb[k + 1] if k % 2 == 0 else w[k] < fb[k - 1]
                if outside or inverted:
                    raise ValueError(f"terrain.{key} = {w[k]:g} m is outside the DEM's extent "
                                     f"{_fmt_bounds(fb)} (m east/north of the south-west sample)")
            w = (max(w[0], fb[0]), min(w[1], fb[1]), max(w[2], fb[2]), min(w[3], fb[3]))
            i0 = int(math.floor((w[0] - self.origin[0]) / self.dx + 1e-9))
            i1 = int(math.ceil((w[1] - self.origin[0]) / self.dx - 1e-9))
            j0 = int(math.floor((w[2] - self.origin[1]) / self.dy + 1e-9))
            j1 = int(math.ceil((w[3] - self.origin[1]) / self.dy - 1e-9))
            # at least degree + 1 samples per axis
            while i1 - i0 < degree:
                i0, i1 = max(i0 - 1, 0), min(i1 + 1, z.shape[1] - 1)
            while j1 - j0 < degree:
                j0, j1 = max(j0 - 1, 0), min(j1 + 1, z.shape[0] - 1)
        if self.smoothing > 0:
            from scipy.ndimage import gaussian_filter
            z = gaussian_filter(z, self.smoothing, mode="nearest")
        self.z = np.ascontiguousarray(z[j0:j1 + 1, i0:i1 + 1])
        self.x = self.origin[0] + self.dx * np.arange(i0, i1 + 1)
        self.y = self.origin[1] + self.dy * np.arange(j0, j1 + 1)
        self.bounds = (float(self.x[0]), float(self.x[-1]), float(self.y[0]), float(self.y[-1]))
        self._fn = self._gfn = self._pfn = self._patches = self._table = None

    # -- construction --------------------------------------------------------------------------
    @classmethod
    def jacksboro(cls, window=None, smoothing: float = 0.0,
                  degree: int = DEFAULT_SPLINE_DEGREE) -> "ElevationGrid":
        """The Jacksboro fault DEM that ships with matplotlib (``jacksboro_fault_dem.npz``, USGS,
        3 arc-second grid of 344 x 403 samples, 236-1076 m, near 36.6 N 84.2 W, Tennessee).

        The degree spacing is converted to metres at the grid's mean latitude with pyproj's
        geodesic on WGS84 (``trackopt.georef.Georef``; about 74.5 m east and 92.6 m north per
        sample, equal to ``metres_per_degree`` to 1e-9), and ``georef`` places longitude/latitude
        on the grid; the file stores row 0 at the northern edge, which is flipped so that y grows
        northwards.
        """
        from matplotlib import cbook

        data = cbook.get_sample_data("jacksboro_fault_dem.npz")
        return cls._from_degree_npz(data, window=window, smoothing=smoothing, name="jacksboro",
                                    degree=degree)

    @classmethod
    def _from_degree_npz(cls, data, *, window, smoothing, name, degree=None):
        from .georef import Georef   # pyproj's geodesic on WGS84

        z = np.asarray(data["elevation"], dtype=float)
        south = min(float(data["ymin"]), float(data["ymax"]))     # the file's extents are cell edges
        lat = 0.5 * (float(data["ymin"]) + float(data["ymax"]))
        cx, cy = float(data["dx"]), float(data["dy"])
        georef, dx, dy = Georef.geographic("EPSG:4326", float(data["xmin"]) + 0.5 * cx,
                                           south + 0.5 * cy, cx, cy, lat)
        grid = cls(z[::-1], dx, dy, window=window, smoothing=smoothing, name=name,
                   degree=degree or DEFAULT_SPLINE_DEGREE)
        grid.georef = georef
        return grid

    @classmethod
    def from_file(cls, path, *, dx=None, dy=None, north_up: bool = True, window=None,
                  smoothing: float = 0.0, degree: int = None) -> "ElevationGrid":
        """Load a DEM from ``.npy`` (a 2-D array; ``dx``, ``dy`` in metres required), ``.npz`` (array
        ``elevation``; spacing from ``dx``/``dy`` arguments, else the file's ``dx``/``dy``: in
        degrees when the file also has ``ymin``/``ymax`` latitudes, as matplotlib's sample DEM, else
        metres) or GeoTIFF ``.tif``/``.tiff`` (needs ``rasterio``; geographic CRSs are converted
        from degrees at the mean latitude). ``north_up``: row 0 of the file is the northern edge
        (the usual raster layout); it is flipped so that y grows northwards.
        """
        import os

        path = os.fspath(path)
        if not os.path.exists(path):
            raise FileNotFoundError(f"terrain.path = {path!r}: no such file")
        ext = os.path.splitext(path)[1].lower()
        name = os.path.basename(path)
        if ext == ".npy":
            z = np.load(path, allow_pickle=False)
            if dx is None or dy is None:
                raise ValueError(f"terrain.path = {path!r}: a .npy DEM needs dx and dy (m)")
        elif ext == ".npz":
            import zipfile

            try:
                archive = np.load(path, allow_pickle=False)
            except (ValueError, OSError, EOFError, zipfile.BadZipFile):
                raise ValueError(f"terrain.path = {path!r}: not a NumPy .npz archive (an empty or "
                                 "text file, or another format with an .npz name)") from None
            if not hasattr(archive, "files"):   # a plain .npy array saved under an .npz name
                raise ValueError(f"terrain.path = {path!r}: a .npy array, not an .npz archive; "
                                 "name it .npy and give dx and dy (m)")
            with archive as data:
                if "elevation" not in data.files:
                    raise ValueError(f"terrain.path = {path!r}: the .npz has no 'elevation' array "
                                     f"(arrays: {', '.join(data.files)})")
                if dx is None and dy is None and {"dx", "dy", "ymin", "ymax"} <= set(data.files):
                    return cls._from_degree_npz(data, window=window, smoothing=smoothing, name=name,
                                                degree=degree)
                z = data["elevation"]
                dx = _scalar_spacing(data, "dx", path) if dx is None and "dx" in data.files else dx
                dy = _scalar_spacing(data, "dy", path) if dy is None and "dy" in data.files else dy
            if dx is None or dy is None:
                raise ValueError(f"terrain.path = {path!r}: no dx/dy in the file; give dx and dy (m)")
        elif ext in (".tif", ".tiff"):
            from .georef import read_geotiff   # the geo extra: rasterio (and pyproj)

            z, gdx, gdy, georef = read_geotiff(path)
            grid = cls(z, gdx if dx is None else dx, gdy if dy is None else dy, window=window,
                       smoothing=smoothing, name=name, degree=degree or DEFAULT_SPLINE_DEGREE)
            grid.georef = georef
            return grid
        else:
            raise ValueError(f"terrain.path = {path!r}: unknown DEM format {ext!r} (accepted: .npy, "
                             ".npz, .tif, .tiff)")
        z = np.asarray(z, dtype=float)
        return cls(z[::-1] if north_up else z, dx, dy, window=window, smoothing=smoothing, name=name,
                   degree=degree or DEFAULT_SPLINE_DEGREE)

    # -- the interpolant ------------------------------------------------------------------------
    @property
    def function(self) -> ca.Function:
        """``casadi.Function`` (x, y) -> (z, z_x, z_y): the B-spline and its exact gradient (the
        interpolant that defines the terrain; ``patches`` are its polynomial pieces)."""
        if self._fn is None:
            spline = ca.interpolant(f"{_safe(self.name)}_z", "bspline", [self.x, self.y],
                                    self.z.T.ravel(order="F"), {"degree": [self.degree] * 2})
            x, y = ca.SX.sym("x"), ca.SX.sym("y")
            z = spline(ca.vertcat(x, y))
            g = ca.gradient(z, ca.vertcat(x, y))
            self._fn = ca.Function(f"{_safe(self.name)}_terrain", [x, y], [z, g[0], g[1]],
                                   ["x", "y"], ["z", "z_x", "z_y"])
        return self._fn

    @property
    def gradient_function(self) -> ca.Function:
        """``casadi.Function`` (x, y) -> (z_x, z_y, z_xx, z_xy, z_yy): the exact gradient and
        second derivatives of the B-spline, for SX symbols (numbers and MX symbols are evaluated
        on the ``patches``, which give the same values and are cheaper to differentiate)."""
        if self._gfn is None:
            x, y = ca.SX.sym("x"), ca.SX.sym("y")
            _, zx, zy = self.function(x, y)
            J = ca.jacobian(ca.vertcat(zx, zy), ca.vertcat(x, y))
            self._gfn = ca.Function(f"{_safe(self.name)}_derivatives", [x, y],
                                    [zx, zy, J[0, 0], 0.5 * (J[0, 1] + J[1, 0]), J[1, 1]],
                                    ["x", "y"], ["z_x", "z_y", "z_xx", "z_xy", "z_yy"])
        return self._gfn

    def __getstate__(self):
        """Pickled without the cached CasADi objects and pieces, rebuilt on demand (an MX
        constant cannot be pickled, and the pieces hold (degree + 1)^2 numbers per sample)."""
        return {**self.__dict__, "_fn": None, "_gfn": None, "_pfn": None, "_patches": None,
                "_table": None}

    # -- the spline's polynomial pieces ---------------------------------------------------------
    @property
    def patches(self) -> np.ndarray:
        """The B-spline's polynomial pieces: one per cell between four samples (the spline is a
        polynomial of ``degree`` in x and in y on each, its knots sitting at the samples), as an
        array [cell row, cell column, b, a] of the coefficients of s^a t^b, with s, t in [-1, 1]
        across the cell (s = 2 (x - x_i) / dx - 1, t likewise in y).

        Found from the interpolant itself, exactly to rounding (about 1e-12 of the elevations):
        the interpolating tensor-product spline is linear in the samples and separable, so its
        values at (degree + 1)^2 Chebyshev points inside every cell are M Z L' with L, M the
        values of the 1-D interpolants of unit vectors (``casadi.interpolant``, the same B-spline
        along each axis) at the points' x and y; each cell's coefficients then solve the
        Vandermonde system of those points. The points lie strictly inside the cells: the
        interpolant is 0 outside the samples' hull (it does not extrapolate), the pieces do.
        """
        if self._patches is None:
            p = self.degree
            u = 0.5 - 0.5 * np.cos(np.pi * (2 * np.arange(p + 1) + 1) / (2 * p + 2))   # in (0, 1)
            vinv = np.linalg.inv((2 * u - 1)[:, None] ** np.arange(p + 1)[None, :])

            def cardinal(grid, step):
                n = grid.size
                fn = ca.interpolant("cardinal", "bspline", [grid], np.eye(n).ravel(), {"degree": [p]})
                pts = (grid[:-1, None] + step * u[None, :]).ravel()
                return np.asarray(fn.map(pts.size)(pts[None, :]), float).T     # (points, n)

            L, M = cardinal(self.x, self.dx), cardinal(self.y, self.dy)
            zn = (M @ self.z @ L.T).reshape(self.y.size - 1, p + 1, self.x.size - 1, p + 1)
            self._patches = np.ascontiguousarray(np.einsum("al,ykxl,bk->yxba", vinv, zn, vinv))
        return self._patches

    @property
    def patch_function(self) -> ca.Function:
        """``casadi.Function`` (s, t, c) -> (z, z_x, z_y, z_xx, z_xy, z_yy): one cell's polynomial
        (``patches``, coefficients ``c`` flattened as [b, a]) and its derivatives in x and y
        (SI: 1 and 1/m) at the cell coordinates (s, t), i.e. ``patch_values`` on SX."""
        if self._pfn is None:
            p = self.degree
            st = ca.SX.sym("st", 2)
            c = ca.SX.sym("c", (p + 1) ** 2)
            out = patch_values(lambda b, a: c[(p + 1) * b + a], p, st[0], st[1], 2.0 / self.dx,
                               2.0 / self.dy)
            self._pfn = ca.Function(f"{_safe(self.name)}_patch", [st[0], st[1], c], list(out),
                                    ["s", "t", "c"], ["z", "z_x", "z_y", "z_xx", "z_xy", "z_yy"])
        return self._pfn

    def derivatives(self, x, y):
        """(z, z_x, z_y, z_xx, z_xy, z_yy) at (x, y) (m; SI results) from the ``patches``: numbers
        and numpy arrays (broadcast; floats for scalars), or MX symbols (row vectors or scalars,
        the cell chosen by a parametric index whose derivative is zero, so the NLP differentiates
        polynomials only; values as the B-spline's to rounding). Outside the hull the edge cells'
        polynomials extend (the interpolant itself is 0 there). SX symbols: ``gradient_function``."""
        ncy, ncx = self.patches.shape[:2]
        if isinstance(x, ca.SX) or isinstance(y, ca.SX):
            raise TypeError("ElevationGrid.derivatives takes numbers or MX symbols; SX symbols: "
                            "gradient_function")
        if isinstance(x, ca.MX) or isinstance(y, ca.MX):
            x, y = ca.MX(x), ca.MX(y)
            shape = x.shape if x.numel() >= y.numel() else y.shape
            n = shape[0] * shape[1]
            x, y = (ca.reshape(v, 1, n) if v.numel() == n else ca.repmat(v, 1, n) for v in (x, y))
            cell, coef = self.cells(x, y)
            out = self.cell_derivatives(x, y, cell, coef)
            return tuple(ca.reshape(v, shape[0], shape[1]) for v in out)
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        if xa.size == 0:
            return tuple(np.zeros(xa.shape) for _ in range(6))
        fx, fy = (xa.ravel() - self.x[0]) / self.dx, (ya.ravel() - self.y[0]) / self.dy
        cx = np.clip(np.floor(fx), 0, ncx - 1).astype(int)
        cy = np.clip(np.floor(fy), 0, ncy - 1).astype(int)
        coef = self.patches[cy, cx]                           # (points, b, a)
        out = patch_values(lambda b, a: coef[:, b, a], self.degree, 2.0 * (fx - cx) - 1.0,
                           2.0 * (fy - cy) - 1.0, 2.0 / self.dx, 2.0 / self.dy)
        res = tuple(np.asarray(v, dtype=float).reshape(xa.shape) for v in out)
        return tuple(float(v) for v in res) if xa.ndim == 0 else res

    def cells(self, x, y):
        """The cell of each point and its polynomial: MX row vectors ``x``, ``y`` (1 x n, m) ->
        (cell (2 x n): column and row index of the cell, as floats; coefficients
        ((degree + 1)^2 x n): the cell's ``patches`` entry flattened as [b, a]). A parametric
        lookup (floor, clip, table index) whose derivative is zero: the polynomial pieces are
        differentiated by ``cell_derivatives``, which takes the lookup's result as a constant."""
        ncy, ncx = self.patches.shape[:2]
        m = (self.degree + 1) ** 2
        n = x.shape[1]
        if self._table is None:
            self._table = ca.MX(ca.DM(self.patches.ravel()))
        fx, fy = (x - self.x[0]) / self.dx, (y - self.y[0]) / self.dy
        cx = ca.fmin(ca.fmax(ca.floor(fx), 0.0), ncx - 1.0)
        cy = ca.fmin(ca.fmax(ca.floor(fy), 0.0), ncy - 1.0)
        first = m * (cy * ncx + cx)
        index = ca.repmat(first, m, 1) + ca.repmat(ca.DM(np.arange(m, dtype=float)), 1, n)
        return ca.vertcat(cx, cy), self._table[index]

    def cell_derivatives(self, x, y, cell, coef):
        """(z, z_x, z_y, z_xx, z_xy, z_yy) at (x, y) (m; SI results) on the given cell's
        polynomial (``cells``: ``cell`` = (column, row), ``coef`` its coefficients), for CasADi
        symbols of any kind (SX inside a point function, MX row vectors of n points: one mapped
        SX polynomial); a point outside the cell extends its polynomial."""
        fx, fy = (x - self.x[0]) / self.dx, (y - self.y[0]) / self.dy
        s, t = 2.0 * (fx - cell[0, :]) - 1.0, 2.0 * (fy - cell[1, :]) - 1.0
        if isinstance(s, ca.SX):
            return tuple(self.patch_function(s, t, coef))
        return tuple(self.patch_function.map(s.shape[1])(s, t, coef))

    def hessian(self, x, y):
        if isinstance(x, ca.SX) or isinstance(y, ca.SX):
            return tuple(self.gradient_function(x, y)[2:])
        return tuple(self.derivatives(x, y)[3:])

    def _eval(self, x, y):
        if isinstance(x, ca.SX) or isinstance(y, ca.SX):
            return self.function(x, y)
        return tuple(self.derivatives(x, y)[:3])

    def elevation(self, x, y):
        return self._eval(x, y)[0]

    def gradient(self, x, y):
        _, zx, zy = self._eval(x, y)
        return zx, zy

    def contains(self, x, y):
        return _in_bounds(self.bounds, x, y)

    @property
    def shape(self) -> tuple[int, int]:
        """(rows north, columns east) of the (windowed) grid."""
        return self.z.shape

    def describe(self) -> str:
        b = self.bounds
        return (f"DEM {self.name}: {self.z.shape[1]} x {self.z.shape[0]} samples, spacing "
                f"{self.dx:.1f} m east x {self.dy:.1f} m north; extent x {b[0]:.0f}..{b[1]:.0f} m, "
                f"y {b[2]:.0f}..{b[3]:.0f} m (east/north of the full grid's south-west sample); "
                f"elevation {self.z.min():.0f}..{self.z.max():.0f} m")

    def __repr__(self):
        return f"ElevationGrid({self.describe()})"


def patch_values(coef, degree, s, t, kx, ky):
    """(z, z_x, z_y, z_xx, z_xy, z_yy) of the polynomial sum_ab coef(b, a) s^a t^b of ``degree``
    in each variable, at cell coordinates s, t whose derivatives in x and y are ``kx``, ``ky``
    (1/m): Horner's scheme in s for each power of t, then in t. Numbers, numpy arrays (``coef``
    returning arrays of the points) and CasADi symbols alike."""
    q = []                                       # per power of t: (q_b, q_b', q_b'') in s
    for b in range(degree + 1):
        v = d1 = d2 = 0.0 * s
        for a in range(degree, -1, -1):
            d2 = d2 * s + 2.0 * d1
            d1 = d1 * s + v
            v = v * s + coef(b, a)
        q.append((v, d1, d2))
    z = zt = ztt = zs = zst = zss = 0.0 * t
    for b in range(degree, -1, -1):
        v, d1, d2 = q[b]
        ztt = ztt * t + 2.0 * zt
        zt = zt * t + z
        z = z * t + v
        zst = zst * t + zs
        zs = zs * t + d1
        zss = zss * t + d2
    return z, kx * zs, ky * zt, kx * kx * zss, kx * ky * zst, ky * ky * ztt


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in name) or "dem"


def _check_bounds(field, b):
    try:
        vals = tuple(float(v) for v in b)
    except (TypeError, ValueError):
        raise ValueError(f"{field} must be (x_min, x_max, y_min, y_max) in m, got {b!r}") from None
    if len(vals) != 4 or not all(math.isfinite(v) for v in vals):
        raise ValueError(f"{field} must be four finite numbers (x_min, x_max, y_min, y_max) in m, "
                         f"got {b!r}")
    if not (vals[0] < vals[1] and vals[2] < vals[3]):
        raise ValueError(f"{field} = {_fmt_bounds(vals)} is empty; need x_min < x_max and "
                         "y_min < y_max")
    return vals


def _fmt_bounds(b):
    return f"x {b[0]:g}..{b[1]:g} m, y {b[2]:g}..{b[3]:g} m"


def _in_bounds(b, x, y):
    if b is None:
        return True if np.ndim(x) == 0 and np.ndim(y) == 0 else np.ones(np.broadcast(x, y).shape, bool)
    xa, ya = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    tol = 1e-9 * max(1.0, abs(b[1] - b[0]), abs(b[3] - b[2]))
    inside = ((xa >= b[0] - tol) & (xa <= b[1] + tol) & (ya >= b[2] - tol) & (ya <= b[3] + tol))
    return bool(inside) if inside.ndim == 0 else inside
