"""The "turn-drive-turn" motion model of the OMPL backend's ``space = "polyline"``: switchbacks on
slopes too steep to climb straight (pure Python; validity and cost from ``base``)."""

from __future__ import annotations

import math

import numpy as np

from .base import CostModel, Validity

_SWEEP_STEP = math.radians(10.0)


class TurnDriveTurn:
    """Motion model of ``space = "polyline"``: from pose (x1, y1, yaw1) to (x2, y2, yaw2) the vehicle
    turns on the spot to the bearing b of the segment, drives straight, and turns to yaw2. Each turn
    sweeps the side (left or right) on which every swept yaw can be held on the local slope (the
    straight margin, every 10 deg; the shorter valid side when both are), so a switchback's turn
    swings through the downhill side exactly when the uphill side is impassable. Cost: energy (or
    time) along the segment plus that of an arc of ``turn_radius`` per turn.

    A shortest (Dubins) connection always turns the short way, so on a slope steeper than the
    critical climb it can never link two legs of a switchback; this motion model can.
    """

    def __init__(self, tmap, obstacles, clearance, turn_radius, objective, speed, time_weight=0.0):
        self.tmap = tmap
        self.turn_radius = turn_radius
        valid, cost = Validity(tmap, obstacles, clearance), CostModel(tmap, objective, speed, time_weight)
        self.ok, self.cost_per_metre = valid.ok, cost.per_metre
        extent = max(tmap.x[-1] - tmap.x[0], tmap.y[-1] - tmap.y[0])
        self.step = max(0.5 * min(tmap.x[1] - tmap.x[0], tmap.y[1] - tmap.y[0]), extent / 80.0)

    def sweep(self, x, y, a, b):
        """(signed sweep angle, cost) of the valid turn from yaw a to yaw b at (x, y), or None."""
        d = math.remainder(b - a, 2.0 * math.pi)
        options = sorted([d, d - math.copysign(2.0 * math.pi, d)] if abs(d) > 1e-9 else [0.0],
                         key=abs)
        for th in options:
            n = max(1, int(abs(th) / _SWEEP_STEP))
            good, cost = True, 0.0
            for k in range(n + 1):
                yaw = a + th * k / n
                if not self.ok(x, y, yaw):
                    good = False
                    break
                cost += self.cost_per_metre(x, y, yaw)
            if good:
                return th, cost / (n + 1) * abs(th) * self.turn_radius
        return None

    def motion(self, p1, p2):
        """Cost of the motion p1 -> p2 (poses), or None when it is invalid (memoised: planners
        check a motion and then ask its cost)."""
        key = (p1, p2)
        cache = self.__dict__.setdefault("_cache", {})
        if key in cache:
            return cache[key]
        if len(cache) > 100000:
            cache.clear()
        c = cache[key] = self._motion(p1, p2)
        return c

    def _motion(self, p1, p2):
        x1, y1, a1 = p1
        x2, y2, a2 = p2
        dist = math.hypot(x2 - x1, y2 - y1)
        if dist < 1e-9:
            t = self.sweep(x1, y1, a1, a2)
            return None if t is None else t[1]
        b = math.atan2(y2 - y1, x2 - x1)
        t1 = self.sweep(x1, y1, a1, b)
        if t1 is None:
            return None
        n = max(1, int(dist / self.step))
        total, prev = 0.0, None
        for k in range(n + 1):
            f = k / n
            x, y = x1 + f * (x2 - x1), y1 + f * (y2 - y1)
            if not self.ok(x, y, b):
                return None
            c = self.cost_per_metre(x, y, b)
            if prev is not None:
                total += 0.5 * (prev + c) * dist / n
            prev = c
        t2 = self.sweep(x2, y2, b, a2)
        if t2 is None:
            return None
        return t1[1] + total + t2[1]

    def densify(self, poses):
        """The planned polyline as a drivable curve: straight legs at their bearings and lengths,
        each turn an arc of ``turn_radius`` sweeping the valid side (a loop where it goes the long
        way round); returns arrays x, y, yaw."""
        R = self.turn_radius
        xs, ys, yaws = [poses[0][0]], [poses[0][1]], [poses[0][2]]
        # corners: bearings of the legs, with the turns between them
        pts = [(p[0], p[1]) for p in poses]
        legs = []
        for (xa, ya), (xb, yb) in zip(pts[:-1], pts[1:]):
            if math.hypot(xb - xa, yb - ya) > 1e-9:
                legs.append(((xa, ya), (xb, yb), math.atan2(yb - ya, xb - xa)))
        yaw = poses[0][2]
        x, y = pts[0]
        for k, (pa, pb, b) in enumerate(legs):
            t = self.sweep(x, y, yaw, b)
            th = t[0] if t is not None else math.remainder(b - yaw, 2.0 * math.pi)
            n = max(2, int(abs(th) / _SWEEP_STEP))
            side = math.copysign(1.0, th) if th != 0 else 0.0
            for j in range(1, n + 1):
                ang = yaw + th * j / n
                # arc of radius R: centre at the left (side > 0) or right of the start pose
                x_ = x + side * R * (math.sin(ang) - math.sin(yaw))
                y_ = y - side * R * (math.cos(ang) - math.cos(yaw))
                xs.append(x_); ys.append(y_); yaws.append(ang)   # noqa: E702
            x, y, yaw = xs[-1], ys[-1], yaws[-1]
            # the leg keeps its (holdable) bearing and length: each turn's displacement shifts the
            # rest of the path, so the guess may end a few turning radii from the goal, which the
            # OCP's boundary condition corrects
            b2, dist = b, math.hypot(pb[0] - pa[0], pb[1] - pa[1])
            yaw_unw = yaw + math.remainder(b2 - yaw, 2.0 * math.pi)
            m = max(2, int(dist / self.step))
            for j in range(1, m + 1):
                xs.append(x + dist * math.cos(b2) * j / m)
                ys.append(y + dist * math.sin(b2) * j / m)
                yaws.append(yaw_unw)
            x, y, yaw = xs[-1], ys[-1], yaw_unw
        return np.array(xs), np.array(ys), np.unwrap(np.array(yaws))
