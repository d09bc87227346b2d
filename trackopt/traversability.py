"""Traversability of a terrain for a vehicle and soil: where each heading can be held, and at what cost.

Two layers:

``HeadingTable``
    The quasi-steady model (``trackopt.steady_state``, one vectorised call) over a grid of slope
    angles x headings on the slope, at a nominal speed, straight and at the minimum turning radius
    (left and right): the worst limit margin of each, the binding limit, and the energy per metre of
    straight driving. On a terrain, the model sees a cell only through its slope and the heading
    relative to the local uphill direction, so this table *is* the per-cell answer, up to the
    interpolation in slope (linear) and heading (linear, periodic); it also gives the critical
    climbing heading psi_c(alpha): the heading closest to the fall line that can be held straight
    (refined by bisection on the model).

``TraversabilityMap``
    The table evaluated on the cells of a terrain (a DEM's own grid, or a regular grid over an
    analytic terrain's window) x planar yaw directions (``Terrain.heading`` converts each yaw into
    the heading on the slope): which directions can be held straight and in a minimum-radius turn,
    psi_c per cell, and the cheapest direction and its energy per planar metre. Planners look states
    up in it (``margin_at``, ``cost_at``).

Limits and energy are ``trackopt.limits``'s, the ones the OCP enforces: traction of each track
with the traction margin, side slide and roll-over with their required margins, and the power cap
of the limits or the vehicle (give ``limits`` = a problem's ``Limits`` for all of them; by default
``Limits(traction_margin=...)``); energy per metre is the objective's drive model
(``limits.energy_per_metre``) over the speed.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ._validate import check_int, check_number
from .limits import critical_headings, energy_per_metre, limit_set, manoeuvre_margins
from .problem import Limits, Objective
from .terrain import ElevationGrid

#: Floor of the planning cost, as a fraction of the energy per metre on flat ground.
COST_FLOOR = 0.02


@dataclass(frozen=True, eq=False)
class HeadingTable:
    """Margins and energy of the quasi-steady model over slope x heading (see module docstring).

    Arrays are indexed ``[slope, heading]``; ``slopes`` (rad, ascending from 0), ``headings`` (rad,
    ``[-pi, pi)``, uniform, 0 = straight uphill). Margins are dimensionless (forces per weight G,
    power per its limit), >= 0 where the manoeuvre is traversable.
    """

    slopes: np.ndarray
    headings: np.ndarray
    speed: float
    min_radius: float
    traction_margin: float
    straight: np.ndarray
    turn_left: np.ndarray
    turn_right: np.ndarray
    binding_straight: np.ndarray
    energy_per_metre: np.ndarray
    critical_heading: np.ndarray

    # -- lookup -------------------------------------------------------------------------------
    def _weights(self, slope, heading):
        slope = np.clip(np.asarray(slope, dtype=float), self.slopes[0], self.slopes[-1])
        fs = np.interp(slope, self.slopes, np.arange(self.slopes.size))
        i0 = np.minimum(np.floor(fs).astype(int), self.slopes.size - 2)
        ws = fs - i0
        nh = self.headings.size
        dh = 2.0 * math.pi / nh
        fh = (np.mod(np.asarray(heading, dtype=float) + math.pi, 2.0 * math.pi)) / dh
        j0 = np.floor(fh).astype(int) % nh
        wh = fh - np.floor(fh)
        return i0, ws, j0, (j0 + 1) % nh, wh

    def lookup(self, name: str, slope, heading):
        """Bilinear (periodic in heading) interpolation of the array ``name`` at slope, heading."""
        arr = getattr(self, name)
        i0, ws, j0, j1, wh = self._weights(slope, heading)
        a = (1 - wh) * arr[i0, j0] + wh * arr[i0, j1]
        b = (1 - wh) * arr[i0 + 1, j0] + wh * arr[i0 + 1, j1]
        return (1 - ws) * a + ws * b

    def psi_c(self, slope):
        """Critical climbing heading at ``slope``, rad (0: straight up is fine; nan: no heading
        can be held)."""
        return np.interp(np.asarray(slope, dtype=float), self.slopes, self.critical_heading)


def heading_table(vehicle, soil, *, speed: float = 1.0, min_radius: float = 10.0,
                  traction_margin: float | None = None, max_slope_deg: float = 60.0,
                  slope_step_deg: float = 0.5, n_headings: int = 144, drive_efficiency: float = 1.0,
                  regen_efficiency: float = 0.0, limits=None, objective=None) -> HeadingTable:
    """Tabulate the quasi-steady model over slope x heading, one vectorised call.

    speed (m/s, > 0) nominal speed; min_radius (m, > 0) radius of the turns checked;
    traction_margin (-, (0, 1]) fraction of Fmax a track may use (default: that of ``limits``,
    else 1); ``limits`` (a ``trackopt.problem.Limits``) the other limits (side slide, roll-over,
    power cap); ``objective`` (a ``trackopt.problem.Objective``) the drive model of the energy,
    else ``drive_efficiency`` and ``regen_efficiency``; slopes 0..max_slope_deg in steps of
    slope_step_deg; n_headings uniform headings in [-pi, pi).
    """
    check_number("speed", speed, 0.0, math.inf, lo_open=True)
    check_number("min_radius", min_radius, 0.0, math.inf, lo_open=True)
    check_number("max_slope_deg", max_slope_deg, 0.0, 89.0, lo_open=True)
    check_number("slope_step_deg", slope_step_deg, 0.0, 10.0, lo_open=True)
    check_int("n_headings", n_headings, 8, 3600)
    if limits is None:
        limits = Limits(traction_margin=1.0 if traction_margin is None else traction_margin)
    elif traction_margin is not None and traction_margin != limits.traction_margin:
        limits = dataclasses.replace(limits, traction_margin=traction_margin)
    if objective is None:
        objective = Objective(drive_efficiency=drive_efficiency, regen_efficiency=regen_efficiency)
    ls = limit_set(vehicle, soil, limits)
    n_s = int(math.ceil(max_slope_deg / slope_step_deg)) + 1
    slopes = np.radians(np.linspace(0.0, max_slope_deg, n_s))
    headings = -math.pi + 2.0 * math.pi * np.arange(n_headings) / n_headings
    kappa = np.array([0.0, 1.0 / min_radius, -1.0 / min_radius])
    S, H, K = np.meshgrid(slopes, headings, kappa, indexing="ij")
    res, m = manoeuvre_margins(ls, S, H, speed, K)
    names = list(m)
    margins = np.stack([np.broadcast_to(m[n], S.shape) for n in names])
    worst = margins.min(axis=0)
    binding = np.asarray(names, dtype=object)[np.argmin(margins[..., 0], axis=0)]
    energy = energy_per_metre(objective, res)[..., 0]
    up = headings >= 0.0                   # 0 .. pi - dpsi, ascending
    psi_c = critical_headings(ls, slopes, speed, grid=headings[up], values=worst[:, up, 0])
    return HeadingTable(slopes=slopes, headings=headings, speed=float(speed),
                        min_radius=float(min_radius), traction_margin=float(limits.traction_margin),
                        straight=worst[..., 0], turn_left=worst[..., 1], turn_right=worst[..., 2],
                        binding_straight=binding, energy_per_metre=energy, critical_heading=psi_c)


@dataclass(frozen=True, eq=False)
class TraversabilityMap:
    """A ``HeadingTable`` evaluated on a terrain's cells x planar yaw directions.

    Arrays are indexed ``[row (y), column (x)]`` or ``[row, column, yaw]``; ``x``, ``y`` (m) the
    cell centres, ``yaws`` (rad from +x, uniform over [0, 2 pi)). ``straight``, ``turn`` (the worse
    of the left and right minimum-radius turns) are margins (>= 0 traversable); ``cost`` is the
    energy per *planar* metre (J/m: per surface metre times the stretch, floored at ``COST_FLOOR`` x the flat-ground
    value and capped where the heading cannot be held); ``critical_heading`` psi_c
    (rad on the slope; nan where no heading can be held); ``best_yaw`` / ``best_energy`` the
    cheapest direction that can be held straight and its cost (nan if none).
    """

    terrain: object
    table: HeadingTable
    x: np.ndarray
    y: np.ndarray
    yaws: np.ndarray
    slope: np.ndarray
    uphill: np.ndarray
    straight: np.ndarray
    turn: np.ndarray
    cost: np.ndarray
    critical_heading: np.ndarray
    best_yaw: np.ndarray
    best_energy: np.ndarray

    @property
    def fraction_straight(self) -> np.ndarray:
        """Fraction of yaw directions that can be held straight, per cell."""
        return np.mean(self.straight >= 0.0, axis=-1)

    @property
    def fraction_turn(self) -> np.ndarray:
        """Fraction of yaw directions in which both minimum-radius turns are traversable."""
        return np.mean(self.turn >= 0.0, axis=-1)

    # -- point lookups for planners (pure Python floats, fast) ---------------------------------
    def _index(self, x, y, yaw):
        x0, dx, y0, dy = self._grid()
        fx = (x - x0) / dx
        fy = (y - y0) / dy
        nx, ny = self.x.size, self.y.size
        fx = min(max(fx, 0.0), nx - 1.000001)
        fy = min(max(fy, 0.0), ny - 1.000001)
        i, j = int(fy), int(fx)
        nyaw = self.yaws.size
        fk = (yaw % (2.0 * math.pi)) / (2.0 * math.pi) * nyaw
        k = int(fk)
        return i, j, fy - i, fx - j, k % nyaw, (k + 1) % nyaw, fk - k

    def _grid(self):
        g = self.__dict__.get("_grid_cache")
        if g is None:
            g = self.__dict__["_grid_cache"] = (float(self.x[0]), float(self.x[1] - self.x[0]),
                                                float(self.y[0]), float(self.y[1] - self.y[0]))
        return g

    def _lists(self, name):
        cache = self.__dict__.setdefault("_list_cache", {})
        if name not in cache:
            cache[name] = getattr(self, name).tolist()     # nested lists: fast scalar access
        return cache[name]

    def _bilinear(self, name, x, y, yaw):
        """Trilinear lookup: bilinear in x, y, linear (periodic) in yaw."""
        arr = self._lists(name)
        i, j, wy, wx, k0, k1, wk = self._index(x, y, yaw)
        r0, r1 = arr[i], arr[i + 1]
        out = 0.0
        for k, w in ((k0, 1.0 - wk), (k1, wk)):
            a = r0[j][k] * (1 - wx) + r0[j + 1][k] * wx
            b = r1[j][k] * (1 - wx) + r1[j + 1][k] * wx
            out += w * (a * (1 - wy) + b * wy)
        return float(out)

    def values_at(self, name: str, x, y, yaw) -> np.ndarray:
        """``name`` ("straight", "turn" or "cost") at planar poses, arrays of any (broadcast)
        shape: the interpolation of ``_bilinear`` (bilinear in x, y, linear and periodic in yaw,
        clamped to the map), vectorised for the lattice planner's batches of edges."""
        arr = getattr(self, name)
        x0, dx, y0, dy = self._grid()
        x, y, yaw = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float),
                                        np.asarray(yaw, float))
        fx = np.clip((x - x0) / dx, 0.0, self.x.size - 1.000001)
        fy = np.clip((y - y0) / dy, 0.0, self.y.size - 1.000001)
        j, i = fx.astype(int), fy.astype(int)
        wx, wy = fx - j, fy - i
        nyaw = self.yaws.size
        fk = np.mod(yaw, 2.0 * math.pi) / (2.0 * math.pi) * nyaw
        k = fk.astype(int)
        wk = fk - k
        out = np.zeros(x.shape)
        for kk, w in ((k % nyaw, 1.0 - wk), ((k + 1) % nyaw, wk)):
            a = arr[i, j, kk] * (1 - wx) + arr[i, j + 1, kk] * wx
            b = arr[i + 1, j, kk] * (1 - wx) + arr[i + 1, j + 1, kk] * wx
            out += w * (a * (1 - wy) + b * wy)
        return out

    def margin_at(self, x: float, y: float, yaw: float) -> float:
        """Straight-driving margin at a planar pose (bilinear in x, y, linear in yaw)."""
        return self._bilinear("straight", x, y, yaw)

    def turn_margin_at(self, x: float, y: float, yaw: float) -> float:
        return self._bilinear("turn", x, y, yaw)

    def cost_at(self, x: float, y: float, yaw: float) -> float:
        """Energy per planar metre at a planar pose, J/m."""
        return self._bilinear("cost", x, y, yaw)


def traversability_map(terrain, vehicle, soil, *, speed: float = 1.0, min_radius: float = 10.0,
                       traction_margin: float | None = None, n_yaw: int = 72, bounds=None,
                       resolution: int | None = None, drive_efficiency: float = 1.0,
                       regen_efficiency: float = 0.0, table: HeadingTable | None = None,
                       limits=None, objective=None) -> TraversabilityMap:
    """Evaluate the traversability of ``terrain`` for ``vehicle`` on ``soil`` (see module docstring).

    Cells: a DEM's own samples (inside ``bounds`` if given); other terrains a regular grid of
    ``resolution`` (default 121) points per side over ``bounds`` (default ``terrain.bounds``; a
    plane needs ``bounds``). ``n_yaw`` planar directions. The remaining arguments go to
    ``heading_table``.
    """
    check_int("n_yaw", n_yaw, 8, 720)
    b = bounds if bounds is not None else getattr(terrain, "bounds", None)
    if isinstance(terrain, ElevationGrid) and resolution is None:
        xs, ys = terrain.x, terrain.y
        if bounds is not None:
            xs = xs[(xs >= b[0] - terrain.dx) & (xs <= b[1] + terrain.dx)]
            ys = ys[(ys >= b[2] - terrain.dy) & (ys <= b[3] + terrain.dy)]
    else:
        if b is None:
            raise ValueError("traversability_map: this terrain has no extent; give bounds = "
                             "(x_min, x_max, y_min, y_max) in m")
        n = 121 if resolution is None else check_int("resolution", int(resolution), 4, 2000)
        xs, ys = np.linspace(b[0], b[1], n), np.linspace(b[2], b[3], n)
    X, Y = np.meshgrid(xs, ys)                     # [row (y), column (x)]
    slope = np.asarray(terrain.slope(X, Y), dtype=float)
    uphill = np.asarray(terrain.uphill(X, Y), dtype=float)
    if table is None:
        max_slope = float(np.degrees(slope.max()))
        table = heading_table(vehicle, soil, speed=speed, min_radius=min_radius,
                              traction_margin=traction_margin,
                              max_slope_deg=min(max(5.0, math.ceil(max_slope + 1.0)), 89.0),
                              drive_efficiency=drive_efficiency, regen_efficiency=regen_efficiency,
                              limits=limits, objective=objective)
    yaws = 2.0 * math.pi * np.arange(n_yaw) / n_yaw
    X3, Y3, W3 = X[..., None], Y[..., None], yaws[None, None, :]
    psi = np.asarray(terrain.heading(np.broadcast_to(X3, X.shape + (n_yaw,)),
                                     np.broadcast_to(Y3, X.shape + (n_yaw,)),
                                     np.broadcast_to(W3, X.shape + (n_yaw,))), dtype=float)
    stretch = np.asarray(terrain.stretch(X3, Y3, W3), dtype=float)
    S3 = np.broadcast_to(slope[..., None], psi.shape)
    straight = table.lookup("straight", S3, psi).astype(np.float32)
    turn = np.minimum(table.lookup("turn_left", S3, psi),
                      table.lookup("turn_right", S3, psi)).astype(np.float32)
    cost = table.lookup("energy_per_metre", S3, psi) * stretch
    # where a heading cannot be held the model's power runs away (slip -> 1): cap the cost at 10x
    # the dearest holdable direction, and floor it at 2 % of the cheapest climb-free cost (a
    # descent without recuperation costs nothing, which would make detours free for a planner)
    ok = straight >= 0.0
    hi = 10.0 * float(np.max(cost[ok])) if ok.any() else 1.0
    flat = float(table.lookup("energy_per_metre", 0.0, 0.0))
    cost = np.clip(cost, COST_FLOOR * flat, max(hi, COST_FLOOR * flat)).astype(np.float32)
    masked = np.where(straight >= 0.0, cost, np.inf)
    k = np.argmin(masked, axis=-1)
    best = np.take_along_axis(masked, k[..., None], axis=-1)[..., 0]
    any_ok = np.isfinite(best)
    return TraversabilityMap(
        terrain=terrain, table=table, x=np.asarray(xs, float), y=np.asarray(ys, float), yaws=yaws,
        slope=slope, uphill=uphill, straight=straight, turn=turn, cost=cost,
        critical_heading=table.psi_c(slope),
        best_yaw=np.where(any_ok, yaws[k], np.nan), best_energy=np.where(any_ok, best, np.nan))
