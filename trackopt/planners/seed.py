"""From a geometric path to an initial guess for the OCP.

``seed(problem, path)`` time-parametrises a ``GeometricPath``: arc length on the surface
(``Terrain.stretch``), curvature dyaw/ds, a speed profile that cruises at the nominal guess speed
(half the speed cap, at least the start/goal speed) with ramps at half the acceleration limit from
the start speed and, when the goal fixes one, to the goal speed; times from ds / mean speed;
acceleration dv/dt. ``seed_guess(problem)`` plans (``trackopt.planners.plan``) and seeds in one go;
the solver calls it when the problem asks for a seed.
"""

from __future__ import annotations


from typing import TYPE_CHECKING

import numpy as np

from .base import GeometricPath

if TYPE_CHECKING:
    from ..problem import Problem
    from ..solvers.guess import InitialGuess


def _nominal_speed(problem) -> float:
    cap = problem.limits.speed_cap(problem.vehicle)
    v = max(problem.start.speed, problem.goal.speed or 0.0, 0.5 * cap)
    return min(v, cap)


def seed(problem: Problem, path: GeometricPath, *, speed: float | None = None) -> InitialGuess:
    """A time-parametrised ``InitialGuess`` along ``path`` (see the module docstring)."""
    from ..solvers.guess import InitialGuess

    x, y = np.asarray(path.x, float), np.asarray(path.y, float)
    keep = np.concatenate([[True], np.hypot(np.diff(x), np.diff(y)) > 1e-9])
    x, y = x[keep], y[keep]
    yaw = np.unwrap(np.asarray(path.yaw, float)[keep])
    if x.size < 2:
        raise ValueError("seed: the path has fewer than 2 distinct points")
    ter = problem.terrain
    mid_yaw = 0.5 * (yaw[1:] + yaw[:-1])
    ds = np.hypot(np.diff(x), np.diff(y)) * np.asarray(
        ter.stretch(0.5 * (x[1:] + x[:-1]), 0.5 * (y[1:] + y[:-1]), mid_yaw), dtype=float)
    s = np.concatenate([[0.0], np.cumsum(ds)])
    kappa = np.gradient(yaw, s)
    cap_k = problem.limits.curvature_cap(problem.vehicle)
    kappa = np.clip(kappa, -cap_k, cap_k)
    v_cruise = _nominal_speed(problem) if speed is None else float(speed)
    a = 0.5 * problem.limits.max_accel
    v0 = problem.start.speed
    v = np.sqrt(v0**2 + 2.0 * a * s)
    if problem.goal.speed is not None:
        v = np.minimum(v, np.sqrt(problem.goal.speed**2 + 2.0 * a * (s[-1] - s)))
    v = np.minimum(v, v_cruise)
    v[0] = v0
    vm = 0.5 * (v[1:] + v[:-1])
    dt = ds / np.maximum(vm, 1e-3)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    accel = np.gradient(v, t)
    return InitialGuess(t=t, x=x, y=y, yaw=yaw, speed=v, curvature=kappa, accel=accel,
                        note=(f"lattice seed ({path.objective} cost {path.cost:.4g})"
                              if path.space == "lattice" else
                              f"OMPL {path.planner} seed ({path.space}, R = {path.turning_radius:.3g} m, "
                              f"rng_seed {path.rng_seed}, {path.objective} cost {path.cost:.4g})"))


def seed_guess(problem: Problem, **plan_options) -> InitialGuess:
    """Plan with OMPL (``plan(problem, **plan_options)``) and return the seeded ``InitialGuess``
    (use ``plan_and_seed`` to get the ``GeometricPath`` too)."""
    return plan_and_seed(problem, **plan_options)[1]


def plan_and_seed(problem: Problem, **plan_options) -> tuple[GeometricPath, InitialGuess]:
    """``(GeometricPath, InitialGuess)`` for ``problem``."""
    from .facade import plan

    path = plan(problem, **plan_options)
    return path, seed(problem, path)
