"""Anisotropic lattice search over a traversability map (``plan(..., planner="lattice")``).

A deterministic global search of the same cost model the OMPL planners use:

* nodes: the cells of the ``TraversabilityMap`` inside the planning window (a DEM's own samples;
  every k-th of them beyond ``MAX_CELLS``), plus the start and the goal, each joined to the
  cells within ``CONNECT_RADIUS`` cells;
* edges: 16-connected (the 8 neighbours and the 8 knight moves, so bearings every 22.5-26.6 deg);
  an edge is a straight drive at its bearing, valid where the straight-driving margin at that
  bearing is >= ``clearance`` at every sub-step of half a cell and it misses every obstacle;
* edge cost: the cost per metre of the OMPL objective (energy per planar metre at the bearing,
  plus ``time_weight`` / speed; or 1 / speed for minimum time), trapezoid rule on those sub-steps,
  i.e. the ``fine_cost`` the OMPL backend's shortcut uses;
* turning: a node is a cell and the heading of the move that reached it (16 per cell); changing
  heading by dtheta costs an arc of the planning radius, R |dtheta| times the new edge's cost
  per metre (the turn cost of ``TurnDriveTurn``). Without it every mix of legs at +-psi_c costs
  the same on a slope too steep to climb straight, and the path zigzagged cell by cell up a
  25-degree plane; with it the switchback has two long legs;
* Dijkstra (``scipy.sparse.csgraph``), then the cost-aware shortcut of the vertex sequence (the
  cheapest valid subsequence, ``base.shortcut``, costed without the turn term: it
  removes the lattice's staircase), then bounded Chaikin corner cutting (``SMOOTHING_PASSES``,
  ``_smooth``) so the seed's curvature is finite.

Why it exists: on 4 km windows of the Jacksboro DEM the sampling planners, stopped after the
1-2 s seed budget, return detours. RRT* (300 iterations) put benchmark pair 19 at 109.5 MJ of
planning cost and more iterations did not help (1200: 120.6 MJ; its own edge estimate is coarse,
see ``_Objective.motionCost``); this search finds 72.8 MJ in 0.6 s, and the OCP seeded from it
reached J = 65.6 MJ against 84.3 MJ from the RRT* seed and 82.3 MJ from the straight line.

What it simplifies: a turn is costed but not checked (the swept headings may not be holdable, and
a corner is rounded on its inside); the curvature and turning limits are the OCP's to enforce.
The start yaw is the heading of the start node; a goal yaw is not searched for (the OCP's
boundary condition holds it).
"""

from __future__ import annotations

import math

import numpy as np

from .base import CostModel, PlanningError, Validity, shortcut

#: Lattice moves (column step, row step): 8 neighbours and 8 knight moves.
MOVES = ((1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1),
         (2, 1), (1, 2), (-1, 2), (-2, 1), (-2, -1), (-1, -2), (1, -2), (2, -1))
#: The start and the goal are joined to the cells within this many cell sizes.
CONNECT_RADIUS = 2.5
#: Largest number of lattice cells (nodes / 16); a larger window is searched on every k-th cell.
#: (the 4 km x 4 km Jacksboro window has 2520 cells; the whole DEM 139 k, which at full resolution
#: would be a graph of 35 M edges)
MAX_CELLS = 10000
#: Chaikin corner-cutting passes applied to the shortcut polyline.
SMOOTHING_PASSES = 3


class _EdgeCost:
    """Cost and validity of straight motions (vectorised over motions): the base's ``Validity``
    and ``CostModel`` at every sub-step of half a cell, trapezoid rule."""

    def __init__(self, tmap, obstacles, clearance, objective, speed, time_weight):
        self.valid = Validity(tmap, obstacles, clearance)
        self.cost = CostModel(tmap, objective, speed, time_weight)
        self.step = 0.5 * min(tmap.x[1] - tmap.x[0], tmap.y[1] - tmap.y[0])

    def __call__(self, x1, y1, x2, y2):
        """Cost (J or s) of the straight motions (x1, y1) -> (x2, y2), inf where invalid."""
        x1, y1, x2, y2 = np.broadcast_arrays(*(np.asarray(v, float) for v in (x1, y1, x2, y2)))
        length = np.hypot(x2 - x1, y2 - y1)
        if length.size == 0:
            return length
        bearing = np.arctan2(y2 - y1, x2 - x1)
        n = max(1, int(math.ceil(float(np.max(length)) / self.step)))
        f = np.linspace(0.0, 1.0, n + 1)
        X = x1[..., None] + f * (x2 - x1)[..., None]
        Y = y1[..., None] + f * (y2 - y1)[..., None]
        B = np.broadcast_to(bearing[..., None], X.shape)
        ok = np.all(self.valid.ok_many(X, Y, B), axis=-1)
        cost = np.trapezoid(self.cost.per_metre_many(X, Y, B), f, axis=-1) * length
        return np.where(ok, cost, np.inf)


def lattice_plan(tmap, win, obstacles, start, goal, *, objective="energy", speed=1.0,
                 clearance=0.002, time_weight=0.0, turning_radius=0.0):
    """Cheapest lattice path from ``start`` (x, y, ...) to ``goal`` (x, y, ...) in the window
    ``win`` = (x_min, x_max, y_min, y_max) m (see the module docstring).

    Returns ``(x, y, yaw, cost, lattice_cost)``: the smoothed path sampled every half cell, its
    yaw (rad, tangent direction), the cost of the shortcut polyline and that of the raw lattice
    path (J, or s for ``objective = "time"``). Raises ``ValueError`` when the valid edges do not
    connect the start and the goal.
    """
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    edge = _EdgeCost(tmap, obstacles, clearance, objective, speed, time_weight)
    xs, ys = np.asarray(tmap.x, float), np.asarray(tmap.y, float)
    xs = xs[(xs >= win[0]) & (xs <= win[1])]
    ys = ys[(ys >= win[2]) & (ys <= win[3])]
    if xs.size < 2 or ys.size < 2:
        raise PlanningError(f"lattice: the window x {win[0]:g}..{win[1]:g} m, y {win[2]:g}..{win[3]:g} m "
                            "holds fewer than 2 x 2 map cells")
    # on a large window every stride-th cell is a node (the edges are still costed and checked
    # on half-cell sub-steps of the map), so the graph stays below MAX_CELLS x 16 nodes
    stride = max(1, math.ceil(math.sqrt(xs.size * ys.size / MAX_CELLS)))
    xs, ys = xs[::stride], ys[::stride]
    nx, ny = xs.size, ys.size
    rows_i, cols_j = np.meshgrid(np.arange(ny), np.arange(nx), indexing="ij")
    nh = len(MOVES)
    dxc, dyc = float(xs[1] - xs[0]), float(ys[1] - ys[0])
    bearings = np.array([math.atan2(di * dyc, dj * dxc) for dj, di in MOVES])
    # node = cell * nh + heading of the move that arrived there; the start and the goal follow
    n = nx * ny * nh
    S, G = n, n + 1

    def turn(a, b):
        return np.abs(np.remainder(np.asarray(b) - np.asarray(a) + math.pi, 2 * math.pi) - math.pi)

    def nearest_heading(b):
        return np.argmin(turn(bearings[None, :], np.asarray(b)[..., None]), axis=-1)

    src, dst, val = [], [], []
    every = np.arange(nh)
    for h, (dj, di) in enumerate(MOVES):
        i2, j2 = rows_i + di, cols_j + dj
        m = (i2 >= 0) & (i2 < ny) & (j2 >= 0) & (j2 < nx)
        a_i, a_j, b_i, b_j = rows_i[m], cols_j[m], i2[m], j2[m]
        c = edge(xs[a_j], ys[a_i], xs[b_j], ys[b_i])
        ok = np.isfinite(c)
        u, v, c = (a_i * nx + a_j)[ok], (b_i * nx + b_j)[ok], c[ok]
        per_metre = c / math.hypot(dj * dxc, di * dyc)
        # arriving with heading h1: the turn to h is an arc of the planning radius at this
        # edge's cost per metre (TurnDriveTurn's turn cost)
        src.append((u[:, None] * nh + every[None, :]).ravel())
        dst.append(np.repeat(v * nh + h, nh))
        val.append((c[:, None] + turning_radius * turn(bearings, bearings[h])[None, :]
                    * per_metre[:, None]).ravel())
    cell = min(abs(dxc), abs(dyc))
    for p, outgoing in ((start, True), (goal, False)):
        near = (np.hypot(xs[cols_j] - p[0], ys[rows_i] - p[1]) <= CONNECT_RADIUS * cell)
        ii, jj = rows_i[near], cols_j[near]
        px, py = np.full(ii.size, p[0]), np.full(ii.size, p[1])
        c = edge(px, py, xs[jj], ys[ii]) if outgoing else edge(xs[jj], ys[ii], px, py)
        ok = np.isfinite(c)
        cells, c = (ii * nx + jj)[ok], c[ok]
        length = np.hypot(xs[jj[ok]] - p[0], ys[ii[ok]] - p[1])
        b = np.arctan2(ys[ii[ok]] - p[1], xs[jj[ok]] - p[0])
        if not outgoing:
            b = b + math.pi
        per_metre = c / np.maximum(length, 1e-9)
        if outgoing:
            src.append(np.full(cells.size, S))
            dst.append(cells * nh + nearest_heading(b))
            val.append(c + turning_radius * turn(start[2], b) * per_metre)
        else:
            src.append((cells[:, None] * nh + every[None, :]).ravel())
            dst.append(np.full(cells.size * nh, G))
            val.append((c[:, None] + turning_radius * turn(bearings[None, :], b[:, None])
                        * per_metre[:, None]).ravel())
    direct = float(edge(start[0], start[1], goal[0], goal[1]))
    if math.isfinite(direct):
        b = math.atan2(goal[1] - start[1], goal[0] - start[0])
        length = math.hypot(goal[0] - start[0], goal[1] - start[1])
        src.append(np.array([S]))
        dst.append(np.array([G]))
        val.append(np.array([direct * (1.0 + turning_radius * float(turn(start[2], b)) / length)]))
    # (a zero-cost edge would vanish from a sparse matrix: costs are floored at 1e-6 J/m above)
    graph = csr_matrix((np.concatenate(val), (np.concatenate(src), np.concatenate(dst))),
                       shape=(n + 2, n + 2))
    dist, pred = dijkstra(graph, indices=S, return_predecessors=True)
    if not np.isfinite(dist[G]):
        raise PlanningError(
            f"lattice: no path of holdable headings joins ({start[0]:g}, {start[1]:g}) and "
            f"({goal[0]:g}, {goal[1]:g}) m on the {nx} x {ny} cells of the window for this "
            "vehicle and soil")
    seq = [G]
    while seq[-1] != S:
        seq.append(int(pred[seq[-1]]))
    seq = seq[::-1]
    px = np.array([start[0] if k == S else goal[0] if k == G else xs[(k // nh) % nx] for k in seq])
    py = np.array([start[1] if k == S else goal[1] if k == G else ys[(k // nh) // nx] for k in seq])
    short = _shortcut(edge, px, py)
    qx, qy, cost = short if short is not None else (px, py, float(dist[G]))
    x, y = _smooth(qx, qy, edge.step)
    yaw = np.unwrap(np.arctan2(np.gradient(y), np.gradient(x)))
    return x, y, yaw, cost, float(dist[G])


def _shortcut(edge, px, py):
    """Cheapest subsequence of the vertices (``base.shortcut``, each link a valid straight
    motion), as (x, y, cost); None if the vertices do not chain (the consecutive links are the
    lattice's own edges, but a batch of longer links is sampled more finely, which could in
    principle flag one of them; the lattice path is then kept as it is)."""
    links = {}

    def link_cost(i, js):
        links[i] = c = edge(px[i], py[i], px[js], py[js])
        return c

    keep = shortcut(px.size, link_cost)
    if keep is None:
        return None
    cost = sum(float(links[i][j - i - 1]) for i, j in zip(keep[:-1], keep[1:]))
    return px[keep], py[keep], cost


def _smooth(qx, qy, step):
    """Chaikin corner cutting (end points kept), each cut at most ``step`` (half a cell) from the
    corner, resampled every ``step`` m of the plane. The cut is bounded because a rounded corner
    turns through the inside of the corner: at the top of a switchback that is the uphill side,
    where no heading can be held (with Chaikin's quarter-leg cuts the rounding of a 25-degree
    plane's switchback spread over 6 m of its 25 m legs)."""
    q = np.stack([qx, qy], axis=1)
    for _ in range(SMOOTHING_PASSES):
        if len(q) < 3:
            break
        a, b = q[:-1], q[1:]
        f = np.minimum(0.25, step / np.maximum(np.hypot(*(b - a).T), 1e-12))[:, None]
        mid = np.stack([(1 - f) * a + f * b, f * a + (1 - f) * b], axis=1).reshape(-1, 2)
        q = np.vstack([q[:1], mid, q[-1:]])
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(q, axis=0).T))])
    ss = np.linspace(0.0, s[-1], max(2, int(math.ceil(s[-1] / step)) + 1))
    return np.interp(ss, s, q[:, 0]), np.interp(ss, s, q[:, 1])
