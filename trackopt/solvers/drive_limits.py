"""The free-path OCP's limit terms at one point of a fixed path, as a function of b = V^2 and the
path acceleration a: what ``trackopt.solvers.drive`` (the passes) and
``trackopt.solvers.drive_nlp`` (the energy NLP) both enforce."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca

from ..limits import limit_terms
from ..models.steady_state import OUTPUT_NAMES, steady_state_function

#: b below which the model sees V = 1e-6 m/s (b floored: finite derivatives at standstill).
B_FLOOR = 1e-12
#: Lowest speed, m/s, of a point after the first in the energy NLP (keeps each dt finite), and
#: below which a point's energy per metre is not used (its interval's other end is).
V_FLOOR = 0.01
_OUT = {n: i for i, n in enumerate(OUTPUT_NAMES)}


@functools.lru_cache(maxsize=16)
def _model_function_cached(problem_key):
    problem = problem_key.problem
    syms = [ca.SX.sym(n) for n in ("slope", "heading", "curvature", "b", "a")]
    slope, psi, kappa, b, a = syms
    res = steady_state_function(problem.vehicle, problem.soil)(slope, psi,
                                                               ca.sqrt(ca.fmax(b, B_FLOOR)), kappa, a)
    return ca.Function("drive_model", syms, [ca.vertcat(*res)],
                       ["slope", "heading", "curvature", "b", "a"], ["outputs"])


def model_function(problem):
    """casadi.Function (slope, heading, curvature, b, a) -> the quasi-steady model's outputs
    (``OUTPUT_NAMES``, one column) at V = sqrt(max(b, B_FLOOR)): the one model evaluation of a fixed path."""
    return _model_function_cached(Key(problem))


@functools.lru_cache(maxsize=16)
def _limit_function_cached(problem_key):
    problem = problem_key.problem
    syms = [ca.SX.sym(n) for n in ("slope", "heading", "curvature", "b", "a")]
    slope, psi, kappa, b, a = syms
    res = model_function(problem)(*syms)
    out = {n: res[i] for n, i in _OUT.items()}
    terms = limit_terms(problem, out, slope)
    g = ca.vertcat(*[e for _, e in terms])
    f = ca.Function("drive_limits", syms, [g, ca.jacobian(g, a)])
    return f, tuple(n for n, _ in terms)


@dataclass(frozen=True)
class Key:
    """Hashable by identity of the problem's model-relevant parts."""

    problem: object

    def __hash__(self):
        p = self.problem
        return hash((p.vehicle, p.soil, p.limits))

    def __eq__(self, other):
        p, q = self.problem, other.problem
        return (p.vehicle, p.soil, p.limits) == (q.vehicle, q.soil, q.limits)


def limit_function(problem):
    """(casadi.Function (slope, heading, curvature, b, a) -> (limit terms g >= 0, dg/da), names):
    the free-path OCP's limit terms at one point of a path, with V = sqrt(b)."""
    return _limit_function_cached(Key(problem))
