"""One formula for numbers, numpy arrays and CasADi symbols.

Every model function in trackopt is written once with the helpers below. They dispatch on the
type of their arguments: CasADi ``SX``/``MX``/``DM`` go to CasADi's operators (so the formula
can be differentiated and compiled into a ``casadi.Function``), anything else goes to numpy
(so the same formula broadcasts over arrays at numpy speed). There is no second numpy copy of
any physical relation.

The smooth approximations (``smooth_abs``, ``smooth_pos``, ``smooth_sign``, ``smooth_clip``)
are the deliberate regularisations of the models; each takes its width explicitly so that the
model that uses it documents which width it chose and why.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

_CASADI_TYPES = (ca.SX, ca.MX, ca.DM)


def is_symbolic(*args) -> bool:
    """True when any argument is a CasADi object (SX, MX or DM)."""
    return any(isinstance(a, _CASADI_TYPES) for a in args)


def _lib(*args):
    return ca if is_symbolic(*args) else np


def asarray(x):
    """Leave CasADi objects alone; turn everything else into a float numpy array."""
    if is_symbolic(x):
        return x
    return np.asarray(x, dtype=float)


def exp(x):
    return _lib(x).exp(x)


def expm1(x):
    return _lib(x).expm1(x)


def log(x):
    return _lib(x).log(x)


def sqrt(x):
    return _lib(x).sqrt(x)


def sin(x):
    return _lib(x).sin(x)


def cos(x):
    return _lib(x).cos(x)


def tan(x):
    return _lib(x).tan(x)


def atan2(y, x):
    if is_symbolic(y, x):
        return ca.atan2(y, x)
    return np.arctan2(y, x)


def fabs(x):
    if is_symbolic(x):
        return ca.fabs(x)
    return np.abs(x)


def sign(x):
    return _lib(x).sign(x)


def power(x, p):
    if is_symbolic(x, p):
        return x**p
    return np.power(x, p)


def fmax(a, b):
    if is_symbolic(a, b):
        return ca.fmax(a, b)
    return np.maximum(a, b)


def fmin(a, b):
    if is_symbolic(a, b):
        return ca.fmin(a, b)
    return np.minimum(a, b)


def where(cond, a, b):
    """``a`` where ``cond`` else ``b``. Both branches are evaluated: guard their arguments."""
    if is_symbolic(cond, a, b):
        return ca.if_else(cond, a, b)
    return np.where(cond, a, b)


def smooth_abs(x, eps):
    """``sqrt(x**2 + eps**2)``: C-infinity, >= eps, within eps of |x|."""
    return sqrt(x * x + eps * eps)


def smooth_sign(x, eps):
    """``x / sqrt(x**2 + eps**2)``: C-infinity, odd, -> sign(x) for |x| >> eps."""
    return x / sqrt(x * x + eps * eps)


def smooth_pos(x, eps):
    """``(x + sqrt(x**2 + eps**2)) / 2``: C-infinity, > 0, within eps/2 of max(x, 0).

    For x < 0 it is evaluated as the equal ``eps**2 / (2 (sqrt(x**2 + eps**2) - x))``, which does not
    cancel to 0 for x << -eps (a power law of it would then have an infinite derivative)."""
    r = sqrt(x * x + eps * eps)
    return where(x > 0, 0.5 * (x + r), 0.5 * eps * eps / (r - x))


def smooth_clip(x, lo, hi, eps):
    """``x`` clipped to [lo, hi] with corners rounded over a width ``eps``; C-infinity."""
    return x - smooth_pos(x - hi, eps) + smooth_pos(lo - x, eps)
