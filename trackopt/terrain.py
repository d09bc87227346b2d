"""Terrains: elevation z(x, y) over planar coordinates (x east, y north, metres) and what the models
need from it: the local slope alpha, the uphill direction and the vehicle's heading on the slope.

Every method accepts floats, numpy arrays and CasADi symbols (DESIGN §6). A terrain is a frozen
dataclass; new kinds (analytic hills, elevation grids) implement ``elevation`` and ``gradient`` and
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

from . import _sym as s

_GRAD_EPS = 1e-9


class Terrain:
    """Base class: subclasses define ``elevation(x, y)`` and ``gradient(x, y) -> (z_x, z_y)``."""

    def elevation(self, x, y):  # pragma: no cover - abstract
        raise NotImplementedError

    def gradient(self, x, y):  # pragma: no cover - abstract
        raise NotImplementedError

    def slope(self, x, y):
        """Local inclination alpha = atan(|grad z|), rad."""
        zx, zy = self.gradient(x, y)
        return s.atan2(s.sqrt(zx * zx + zy * zy + _GRAD_EPS**2) - _GRAD_EPS, 1.0)

    def uphill(self, x, y):
        """Planar direction of steepest ascent, rad from +x (counter-clockwise)."""
        zx, zy = self.gradient(x, y)
        return s.atan2(zy, zx + _GRAD_EPS)

    def heading(self, x, y, yaw):
        """Heading on the slope psi (DESIGN §2: 0 = straight uphill, CCW positive) of a vehicle whose
        planar yaw is ``yaw`` at (x, y), rad."""
        zx, zy = self.gradient(x, y)
        g2 = zx * zx + zy * zy
        gn = s.sqrt(g2 + _GRAD_EPS**2)
        cos_a = 1.0 / s.sqrt(1.0 + g2)
        # d = yaw - uphill, via the unit gradient (finite on flat ground)
        ux, uy = (zx + _GRAD_EPS) / gn, zy / gn
        cy, sy = s.cos(yaw), s.sin(yaw)
        cos_d = cy * ux + sy * uy
        sin_d = sy * ux - cy * uy
        return s.atan2(sin_d * cos_a, cos_d)

    def stretch(self, x, y, yaw):
        """Surface length per planar length along ``yaw``: sqrt(1 + (grad z . t)^2), >= 1."""
        zx, zy = self.gradient(x, y)
        dz = zx * s.cos(yaw) + zy * s.sin(yaw)
        return s.sqrt(1.0 + dz * dz)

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
        if not (0.0 <= float(self.slope_angle) < math.pi / 2):
            raise ValueError(f"Plane.slope_angle = {self.slope_angle:g} rad is out of range; accepted "
                             "range [0, pi/2) rad")
        if not math.isfinite(self.uphill_direction):
            raise ValueError("Plane.uphill_direction must be finite")

    def gradient(self, x, y):
        t = math.tan(self.slope_angle)
        return (t * math.cos(self.uphill_direction) + 0.0 * x,
                t * math.sin(self.uphill_direction) + 0.0 * y)

    def elevation(self, x, y):
        zx, zy = self.gradient(0.0, 0.0)
        return zx * x + zy * y


def terrain_from_spec(spec: dict) -> Terrain:
    """Build a terrain from a problem file's ``[terrain]`` table (angles in degrees, ``_deg`` keys).

    ``type = "plane"``: ``slope_deg`` in [0, 90), ``uphill_deg`` (direction of steepest ascent from
    +x, default 90). Unknown types or keys raise ``ValueError`` naming the key.
    """
    spec = dict(spec)
    kind = spec.pop("type", "plane")
    if kind == "plane":
        allowed = {"slope_deg", "uphill_deg"}
        extra = set(spec) - allowed
        if extra:
            raise ValueError(f"terrain: unknown key(s) {', '.join(sorted(extra))} for type = \"plane\" "
                             f"(accepted: {', '.join(sorted(allowed))})")
        slope = spec.get("slope_deg", 0.0)
        uphill = spec.get("uphill_deg", 90.0)
        for key, val in (("slope_deg", slope), ("uphill_deg", uphill)):
            if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
                raise ValueError(f"terrain.{key} must be a finite number (degrees), got {val!r}")
        if not 0.0 <= slope < 90.0:
            raise ValueError(f"terrain.slope_deg = {slope:g} is out of range; accepted range [0, 90) deg")
        return Plane(math.radians(slope), math.radians(uphill))
    raise ValueError(f"terrain.type = {kind!r} is not known (accepted: \"plane\")")
