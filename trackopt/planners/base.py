"""What every planner shares: the planned path (``GeometricPath``), the error (``PlanningError``),
the validity of a pose (``Validity``), the cost per metre (``CostModel``) and the cost-aware
shortcut of a vertex sequence (``shortcut``). The backends (``lattice``, ``ompl_planner``) import
only this module; the ``plan()`` facade (``facade``) imports them.

Validity and cost read a ``TraversabilityMap``, which is built from ``trackopt.limits``: a pose
is valid when it lies outside every obstacle and its heading can be held straight with the map's
margin >= ``clearance``; the cost per planar metre is the map's energy per metre, floored at
``MIN_COST_PER_METRE``, plus ``time_weight / speed`` (a weighted objective), or ``1 / speed`` for
minimum time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Floor of the energy per metre of a motion, J/m (a zero-cost edge would vanish from a sparse
#: graph, and free detours would be planned).
MIN_COST_PER_METRE = 1e-6
#: The shortcut looks this many vertices ahead.
SHORTCUT_REACH = 60


@dataclass(frozen=True, eq=False)
class GeometricPath:
    """A planned path, densely interpolated: planar x, y (m), yaw (rad from +x), arc length s
    along the plane (m); ``cost`` in the objective's units (J for energy, s for time);
    ``exact`` False when the planner only got near the goal."""

    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    cost: float
    exact: bool
    planner: str
    space: str
    rng_seed: int
    turning_radius: float
    plan_time: float
    iterations: int
    objective: str = "energy"
    #: the planner's own path cost before simplification (same units as ``cost``)
    raw_cost: float | None = None

    @property
    def s(self) -> np.ndarray:
        return np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(self.x), np.diff(self.y)))])

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def to_dict(self) -> dict:
        return dict(x=self.x.tolist(), y=self.y.tolist(), yaw=self.yaw.tolist(), cost=self.cost,
                    exact=self.exact, planner=self.planner, space=self.space,
                    rng_seed=self.rng_seed, turning_radius=self.turning_radius,
                    plan_time=self.plan_time, iterations=self.iterations, objective=self.objective,
                    raw_cost=self.raw_cost)


class PlanningError(ValueError):
    """The planning request is impossible as stated (bad start/goal, no path found)."""


class Validity:
    """Is a planar pose valid: outside every obstacle (x, y, radius), and straight-driving margin
    of the map >= ``clearance``? ``ok`` for one pose (Python floats, fast), ``ok_many`` for
    arrays (element-wise)."""

    def __init__(self, tmap, obstacles, clearance: float):
        self.tmap, self.obstacles, self.clearance = tmap, list(obstacles), float(clearance)

    def ok(self, x: float, y: float, yaw: float) -> bool:
        for ox, oy, r in self.obstacles:
            if (x - ox) ** 2 + (y - oy) ** 2 < r * r:
                return False
        return bool(self.tmap.margin_at(x, y, yaw) >= self.clearance)

    def ok_many(self, X, Y, B) -> np.ndarray:
        good = self.tmap.values_at("straight", X, Y, B) >= self.clearance
        for ox, oy, r in self.obstacles:
            good &= (X - ox) ** 2 + (Y - oy) ** 2 >= r * r
        return good


class CostModel:
    """Cost per planar metre at a pose (module docstring): J/m for ``objective = "energy"``, s/m
    for ``"time"``. ``per_metre`` for one pose, ``per_metre_many`` for arrays."""

    def __init__(self, tmap, objective: str, speed: float, time_weight: float = 0.0):
        self.tmap, self.objective = tmap, objective
        self.speed, self.time_weight = float(speed), float(time_weight)

    def per_metre(self, x: float, y: float, yaw: float) -> float:
        if self.objective == "time":
            return 1.0 / self.speed
        return self._from_energy(self.tmap.cost_at(x, y, yaw))

    def per_metre_many(self, X, Y, B) -> np.ndarray:
        if self.objective == "time":
            return np.full(np.shape(X), 1.0 / self.speed)
        return self._from_energy(self.tmap.values_at("cost", X, Y, B))

    def _from_energy(self, e):
        return np.maximum(e, MIN_COST_PER_METRE) + self.time_weight / self.speed

    def lower_bound(self, clearance: float) -> float:
        """The cheapest cost per metre of any valid direction of the map (a heuristic's bound)."""
        if self.objective == "time":
            return 1.0 / self.speed
        tm = self.tmap
        return float(self._from_energy(np.nanmin(np.where(tm.straight >= clearance, tm.cost, np.nan))))


def shortcut(n: int, link_cost, reach: int = SHORTCUT_REACH) -> list[int] | None:
    """Cost-aware shortcut of a path of ``n`` vertices: the cheapest subsequence from the first to
    the last vertex (a shortest path over the DAG i -> j > i, at most ``reach`` ahead), where
    ``link_cost(i, js)`` is the cost of the direct motion from vertex i to each vertex of the
    index array ``js`` (inf where invalid). Never dearer than the path itself, deterministic.
    Returns the kept indices, or None when the last vertex cannot be reached."""
    best = np.full(n, np.inf)
    prev = np.full(n, -1)
    best[0] = 0.0
    for i in range(n - 1):
        if not math.isfinite(best[i]):
            continue
        js = np.arange(i + 1, min(n, i + 1 + reach))
        c = best[i] + np.asarray(link_cost(i, js), float)
        better = c < best[js] * (1.0 - 1e-12)        # (inf stays inf: no nan)
        best[js[better]] = c[better]
        prev[js[better]] = i
    if not math.isfinite(best[-1]):
        return None
    keep = [n - 1]
    while keep[-1] != 0:
        keep.append(int(prev[keep[-1]]))
    return keep[::-1]
