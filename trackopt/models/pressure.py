"""Normal-pressure distributions along a track's contact patch (Tang et al. 2017, §3.2 and §5.2-5.3).

A distribution is a density ``s(x)`` over the patch x in [-L/2, L/2] (x forward from the patch
centre, m) with mean 1, so the normal pressure under a track carrying the load W is

    p(x) = W / (b L) * s(x)          (Tang et al. 2017, eqs. 20-21)

and the patch always carries exactly W. Tang et al. neglect the variation across the width
(b << B), and so do we. Every ``density`` accepts floats, numpy arrays and CasADi symbols.

* ``Uniform``: s = 1.
* ``Trapezoid``: s = 1 + 2 k2 x / L (Tang et al. 2017, eq. 28), front/rear factor k2 in [-1, 1]; its
  centroid is at x = k2 L / 6. With ``k2=None`` (the default of the transient model) k2 follows
  the load: the centroid sits under the CG, moved back by the pitch load transfer
  h (a_x + g sin(alpha) cos(psi)) / (g cos(alpha)) (docs/physics.md), i.e. k2 = 6 x_p / L, clipped
  smoothly to [-1, 1] (past |k2| = 1 the pressure would turn negative at one end: the patch
  would shorten, which this model does not represent).
* ``DualTrapezoid``: s = 1 + k (|x| - L/4) (Tang et al. 2017, eq. 26; k in 1/m, the slope of the two
  diagonal lines). Normalisation: the OCR of eq. 26 reads "k x + 1 - k L/4" for x >= 0 (mirrored
  for x < 0); that is exactly the mean-1 normalisation (the mean of |x| over the patch is L/4), so
  the load of the patch does not depend on k. k > 0 concentrates the load at the ends, k < 0 in
  the middle; s >= 0 needs |k| <= 4/L. ``|x|`` has a kink at x = 0, so the quadrature splits the
  patch there (``breakpoints``).
"""

from __future__ import annotations

from dataclasses import dataclass

from .. import _sym as s

#: Width of the smooth clip of the automatic trapezoid factor k2 to [-1, 1], dimensionless.
K2_CLIP_EPS = 1e-3


@dataclass(frozen=True)
class Uniform:
    """Uniform pressure s(x) = 1 (Tang et al. 2017, §3.2: s(x_tL) = s(x_tR) = 1)."""

    def density(self, x, length, centroid=0.0):
        """s(x), - ; x and length in m. ``centroid`` (m) is ignored: a uniform patch cannot move
        its centre of pressure."""
        return 1.0 + 0.0 * x

    def breakpoints(self, length):
        return ()

    def describe(self) -> str:
        return "uniform"


@dataclass(frozen=True)
class Trapezoid:
    """Trapezoid s(x) = 1 + 2 k2 x / L (Tang et al. 2017, eq. 28); ``k2=None``: from the centre of pressure."""

    k2: float | None = None

    def __post_init__(self):
        if self.k2 is not None and not (-1.0 <= float(self.k2) <= 1.0):
            raise ValueError(f"Trapezoid.k2 = {self.k2:g} is out of range; accepted range [-1, 1] "
                             "(the pressure would be negative at one end)")

    @staticmethod
    def factor_for_centroid(centroid, length):
        """k2 = 6 x_p / L, the factor that puts the centroid at x_p (m), smoothly clipped to
        [-1, 1]."""
        return s.smooth_clip(6.0 * centroid / length, -1.0, 1.0, K2_CLIP_EPS)

    def density(self, x, length, centroid=0.0):
        """s(x), - ; x, length and the centre of pressure ``centroid`` (ahead of the patch centre)
        in m. A fixed k2 ignores ``centroid``."""
        k2 = self.k2 if self.k2 is not None else self.factor_for_centroid(centroid, length)
        return 1.0 + 2.0 * k2 * x / length

    def breakpoints(self, length):
        return ()

    def describe(self) -> str:
        return "trapezoid (k2 from the load transfer)" if self.k2 is None else f"trapezoid k2={self.k2:g}"


@dataclass(frozen=True)
class DualTrapezoid:
    """Dual trapezoid s(x) = 1 + k (|x| - L/4), k in 1/m (Tang et al. 2017, eq. 26, normalised to mean 1)."""

    k: float = 0.0

    def density(self, x, length, centroid=0.0):
        """s(x), - ; ``centroid`` ignored (the distribution is symmetric)."""
        if abs(self.k) > 4.0 / length + 1e-12:
            raise ValueError(f"DualTrapezoid.k = {self.k:g} 1/m is out of range for L = {length:g} m; "
                             f"accepted range [-{4 / length:.4g}, {4 / length:.4g}] 1/m (s(x) >= 0)")
        return 1.0 + self.k * (s.fabs(x) - 0.25 * length)

    def breakpoints(self, length):
        return (0.0,) if self.k != 0.0 else ()

    def describe(self) -> str:
        return f"dual trapezoid k={self.k:g} 1/m"


def pressure_from_spec(spec) -> object:
    """A distribution from a short spec: a distribution object, ``"uniform"``, ``"trapezoid"``
    (automatic k2), ``"trapezoid:K2"`` or ``"dual:K"`` (k in 1/m)."""
    if hasattr(spec, "density") and hasattr(spec, "breakpoints"):
        return spec   # any distribution object (duck-typed: density(x, L, centroid), breakpoints(L))
    if not isinstance(spec, str):
        raise ValueError(f"pressure = {spec!r} is not a pressure distribution (accepted: Uniform(), "
                         "Trapezoid(k2), DualTrapezoid(k), 'uniform', 'trapezoid[:k2]', 'dual:k')")
    name, _, arg = spec.partition(":")
    name = name.strip().lower()
    try:
        if name == "uniform" and not arg:
            return Uniform()
        if name == "trapezoid":
            return Trapezoid(float(arg) if arg else None)
        if name in ("dual", "dual_trapezoid") and arg:
            return DualTrapezoid(float(arg))
    except ValueError as exc:
        if "accepted range" in str(exc):
            raise
        raise ValueError(f"pressure = {spec!r}: {arg!r} is not a number") from None
    raise ValueError(f"pressure = {spec!r} is not known (accepted: 'uniform', 'trapezoid', "
                     "'trapezoid:K2' with K2 in [-1, 1], 'dual:K' with K in 1/m)")
