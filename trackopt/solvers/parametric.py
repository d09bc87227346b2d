"""A problem's numbers as symbols of its point functions: one compiled library per model structure.

The quasi-steady engine compiles its point functions and their derivatives to C
(``point_functions.point_derivatives``, ``compiled``) and caches each library by its C source. With
the vehicle, the soil, the plane's gradient, the limits and the objective's efficiencies folded
into the SX graph as numbers, each case of a study (a soil, a slope) was a new source, hence a
new compiler run and a new cache entry. ``Parameters`` makes those numbers symbols instead: the
point function takes them as one more input (its last, ``q``, a constant of every point), fed
with the case's numbers at evaluation, so that every case of one model structure has the same C
source and shares one library.

The models stay the one source of the physics: ``Parameters.of(obj)`` is a stand-in for a
vehicle, soil, limits or objective whose numeric fields read as SX symbols, and whose
properties and methods are the class's own, evaluated on the stand-in (``Vehicle.weight`` is
``mass * GRAVITY`` of the symbol ``vehicle.mass``). What a model decides in Python stays
numeric and is part of the structure, hence of the C source, hence of the cache key:

* ``None`` and flags (a soil without Bekker parameters is firm ground, ``Soil.deformable``; a
  vehicle without a power cap; ``mu_max`` given or derived; ``Objective.power_sharing``): the
  attribute is returned as it is, and the graph differs where it matters;
* methods that pick a value in Python (``Limits.speed_cap``: the smaller of two caps;
  ``curvature_cap``; ``power_cap``): ``overrides`` give the stand-in the real method's number as
  one parameter (None stays None);
* anything that compares a symbol in Python fails loudly (CasADi refuses ``bool`` of a
  symbolic expression) instead of silently folding one case's branch into every case;
* the terrain: ``constant_gradient`` makes the gradient of a terrain whose gradient does not
  depend on the position (a plane) two parameters, from the terrain's own ``gradient``; any
  other terrain keeps its numbers in the graph (a new library per terrain).

An option (``transcription.COMPILE_PARAMETRIC``, off): the default shares the libraries by
compiling the folded graphs with their constants as an input (``pointwise.lift_constants``),
which keeps their values to the last bit; the symbolic graph rounds differently (CasADi folds
products of constants that symbols keep apart) and its nonconvex solves take other paths.

Decisions the solver takes from values outside the graph are numbers in the NLP's bounds, not
in the library: the merged limit pairs of ``point_functions.limit_rows`` (which pairs merge is
structure, in the source; the constant upper bound is a number) and the traction bound on the
slips (``point_functions.traction_slip``).
"""

from __future__ import annotations

import inspect
import types

import casadi as ca
import numpy as np


#: A number that is exactly zero stays a zero in the graph instead of becoming a parameter (a
#: soil without cohesion or bulldozing, no drag, no regeneration, no cross-slope): the terms it
#: removes are not computed, and the Jacobian and Hessian keep the sparsity of the numbers (a
#: parametric ``regen_efficiency`` added four nonzeros to the switchback's stage Hessian and the
#: sprocket powers to its objective gradient, 22 -> 602 instructions). Which fields are zero is
#: then structure (in the C source, hence the cache key): a study varying a field between zero and
#: non-zero compiles one library for each.
ZERO_IS_STRUCTURE = True


class Parameters:
    """The parameters of one point function: SX symbols with their numbers (in the order they
    were first read, which the structure determines)."""

    def __init__(self):
        self.names: list[str] = []
        self.symbols: list = []
        self.values: list[float] = []
        self._memo: dict = {}
        self.zeros: set[str] = set()

    def symbol(self, name: str, value: float):
        """The parameter ``name`` (one SX symbol, the same for every read) of number ``value``;
        a zero stays the number 0.0 (``ZERO_IS_STRUCTURE``)."""
        if ZERO_IS_STRUCTURE and value == 0.0:
            self.zeros.add(name)
            return 0.0
        if name not in self._memo:
            sym = ca.SX.sym(name.replace(".", "_"))
            self._memo[name] = sym
            self.names.append(name)
            self.symbols.append(sym)
            self.values.append(float(value))
        return self._memo[name]

    def of(self, obj, prefix: str, overrides: dict | None = None) -> "Symbolic":
        """A stand-in for ``obj`` whose numbers are parameters named ``prefix.field``."""
        return Symbolic(obj, self, prefix, overrides or {})

    def vector(self):
        """The parameters stacked (SX column)."""
        return ca.vertcat(*self.symbols) if self.symbols else ca.SX(0, 1)

    def numbers(self) -> np.ndarray:
        """Their numbers, in the order of ``vector``."""
        return np.array(self.values, dtype=float)


class Symbolic:
    """``obj`` with its int and float attributes read as parameters (``Parameters.of``); its
    class's properties and methods evaluated on the stand-in; other attributes (None, bool,
    str, tuples) as they are; ``overrides``: name -> value, or a callable replacing a method."""

    def __init__(self, obj, params: Parameters, prefix: str, overrides: dict):
        self.__dict__.update(_obj=obj, _params=params, _prefix=prefix, _overrides=overrides)

    def __getattr__(self, name):
        if name.startswith("__"):
            raise AttributeError(name)
        if name in self._overrides:
            return self._overrides[name]
        obj = self._obj
        attr = inspect.getattr_static(type(obj), name, None)
        if isinstance(attr, property):
            return attr.fget(self)
        if isinstance(attr, (staticmethod, classmethod)):
            return getattr(obj, name)
        if inspect.isfunction(attr):
            return types.MethodType(attr, self)
        value = getattr(obj, name)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return value
        return self._params.symbol(f"{self._prefix}.{name}", value)


def constant_gradient(terrain, params: Parameters):
    """(z_x, z_y) of ``terrain`` as two parameters when its gradient does not depend on the
    position (a plane: its own ``gradient`` at SX symbols is constant), else None."""
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    try:
        g = ca.vertcat(*[ca.SX(v) for v in terrain.gradient(x, y)])
    except (TypeError, ValueError, AttributeError, RuntimeError):   # a terrain not in trackopt._sym
        return None
    if ca.depends_on(g, ca.vertcat(x, y)) or not g.is_constant():
        return None
    zx, zy = (float(v) for v in np.array(ca.evalf(g)).ravel())
    return params.symbol("terrain.z_x", zx), params.symbol("terrain.z_y", zy)


__all__ = ["Parameters", "Symbolic", "constant_gradient"]
