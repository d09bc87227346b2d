"""Normal-pressure distributions along a track's contact patch (Tang et al. (2017), §3.2 and
§5.2-5.3).

A distribution is a density ``s(x)`` over the patch x in [-L/2, L/2] (x forward from the patch
centre, m) with mean 1, so the normal pressure under a track carrying the load W is

    p(x) = W / (b L) * s(x)          (Tang et al. (2017), eqs. 20-21)

and the patch always carries exactly W. Tang et al. neglect the variation across the width
(b << B), and so do we. Every ``density`` accepts floats, numpy arrays and CasADi symbols.

* ``Uniform``: s = 1.
* ``Trapezoid``: s = 1 + 2 k2 x / L (Tang et al. (2017), eq. 28), front/rear factor k2 in
  [-1, 1]; its centroid is at x = k2 L / 6. With ``k2=None`` (the default of the transient model)
  k2 follows the load: the centroid sits under the CG, moved back by the pitch load transfer
  h (a_x + g sin(alpha) cos(psi)) / (g cos(alpha)) (``trackopt.models.transient``), i.e.
  k2 = 6 x_p / L, clipped smoothly to [-1, 1] (past |k2| = 1 the pressure would turn negative at
  one end: the patch would shorten, which this model does not represent).
* ``DualTrapezoid``: s = 1 + k L (|x| - L/4) (Tang et al. (2017), eq. 26 as printed; k in
  1/m^2). See the class for the reading of the equation, its admissible range |k| <= 4/L^2 and
  the paper's values that lie outside it. ``|x|`` has a kink at x = 0, so the quadrature splits
  the patch there (``breakpoints``).
"""

from __future__ import annotations

from dataclasses import dataclass

from .. import _sym as s

#: Width of the smooth clip of the automatic trapezoid factor k2 to [-1, 1], dimensionless.
K2_CLIP_EPS = 1e-3


@dataclass(frozen=True)
class Uniform:
    """Uniform pressure s(x) = 1 (Tang et al. (2017), §3.2: s(x_tL) = s(x_tR) = 1)."""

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
    """Trapezoid s(x) = 1 + 2 k2 x / L (Tang et al. (2017), eq. 28); ``k2=None``: from the centre of pressure."""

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
    """Dual trapezoid s(x) = 1 + k L (|x| - L/4), k in 1/m^2 (Tang et al. (2017), eq. 26).

    Reading of eq. 26: the OCR prints, for x >= 0 and (mirrored) x < 0, the tokens of
    ``s(x) = k L x + 1 - k L^2 / 4`` (the fraction kL^2/4 split over three lines, the minus
    signs lost as everywhere in that OCR); every token fits this form, which is
    s = 1 + k L (|x| - L/4). Its mean over the patch is 1 (the mean of |x| is L/4), so the patch
    carries its load whatever k. The diagonal lines have slope ds/dx = k L (the paper's text calls
    k itself "the slope of the diagonal line"; the printed formula is used here). k > 0 concentrates
    the load at the ends, k < 0 in the middle.

    Admissible range: s >= 0 on the whole patch needs |k| <= 4/L^2 (0.197 1/m^2 for Tang's
    L = 4.51 m). Three of the paper's four values lie outside it: k = -0.4 gives s = -1.03 at the
    track ends, k = -0.2 gives s = -0.017 there and k = +0.2 gives s = -0.017 at the middle (only
    k = 0 is admissible). The paper does not say how it treated the negative pressure;
    ``allow_negative=True`` evaluates the printed formula anyway (the shear strength
    c + p tan(phi) is then negative where p < 0, i.e. those parts of the patch push along the slip,
    which is not physical) and is meant only for reproducing the paper.

    What the printed form reproduces and what it does not (55 km/h, Delta u/u = 0.05, Table 1
    vehicle on Table 2 sand; examples/tang2017_understeer.py prints it): k = -0.4 over-steers
    (the yaw-velocity gain rises with speed at an increasing rate, 3.73 -> 5.51 1/s from 40 to
    55 km/h, and there is no steady turn above 58-60 km/h), as the paper's Fig. 10 text and its
    conclusion (2) say; the slope-k reading used before (s = 1 + k (|x| - L/4), no source) cannot
    over-steer for any admissible k. The paper's four under-steer parameters (4.1 / 5.57 / 9.23 /
    11.38 deg/g; ours -0.16 / 4.77 / 9.11 / 13.29) are not one smooth family: its steps from
    k = -0.2 to 0 and from 0 to +0.2 differ by a factor 1.7 (3.66 vs 2.15 deg/g), the model's by
    1.04 (4.34 vs 4.18), and the paper gives a positive under-steer parameter (4.1 deg/g) to the
    k = -0.4 case that it calls over-steering.
    """

    k: float = 0.0
    allow_negative: bool = False

    def check(self, length):
        """Raise ValueError if s(x) < 0 somewhere on a patch of ``length`` m (unless allowed)."""
        limit = 4.0 / (length * length)
        if not self.allow_negative and abs(self.k) > limit * (1 + 1e-12):
            raise ValueError(f"DualTrapezoid.k = {self.k:g} 1/m^2 is out of range for L = {length:g} m; "
                             f"accepted range [-{limit:.4g}, {limit:.4g}] 1/m^2 (4/L^2: s(x) >= 0)")

    def density(self, x, length, centroid=0.0):
        """s(x), - ; x and length in m; ``centroid`` ignored (the distribution is symmetric)."""
        self.check(length)
        return 1.0 + self.k * length * (s.fabs(x) - 0.25 * length)

    def breakpoints(self, length):
        return (0.0,) if self.k != 0.0 else ()

    def describe(self) -> str:
        return f"dual trapezoid k={self.k:g} 1/m^2" + (" (negative pressure allowed)"
                                                       if self.allow_negative else "")


def pressure_from_spec(spec) -> object:
    """A distribution from a short spec: a distribution object, ``"uniform"``, ``"trapezoid"``
    (automatic k2), ``"trapezoid:K2"``, ``"dual:K"`` (k in 1/m^2, |k| <= 4/L^2) or
    ``"dual:K:allow_negative"`` (eq. 26 evaluated beyond that range, for the paper's values)."""
    if hasattr(spec, "density") and hasattr(spec, "breakpoints"):
        return spec   # any distribution object (duck-typed: density(x, L, centroid), breakpoints(L))
    if not isinstance(spec, str):
        raise ValueError(f"pressure = {spec!r} is not a pressure distribution (accepted: Uniform(), "
                         "Trapezoid(k2), DualTrapezoid(k), 'uniform', 'trapezoid[:k2]', 'dual:k')")
    name, _, arg = spec.partition(":")
    name = name.strip().lower()
    arg, _, flag = arg.partition(":") if name in ("dual", "dual_trapezoid") else (arg, "", "")
    if flag and flag.strip() != "allow_negative":
        raise ValueError(f"pressure = {spec!r}: {flag!r} is not known (accepted: 'dual:K' or "
                         "'dual:K:allow_negative')")
    try:
        if name == "uniform" and not arg:
            return Uniform()
        if name == "trapezoid":
            return Trapezoid(float(arg) if arg else None)
        if name in ("dual", "dual_trapezoid") and arg:
            return DualTrapezoid(float(arg), allow_negative=bool(flag))
    except ValueError as exc:
        if "accepted range" in str(exc):
            raise
        raise ValueError(f"pressure = {spec!r}: {arg!r} is not a number") from None
    raise ValueError(f"pressure = {spec!r} is not known (accepted: 'uniform', 'trapezoid', "
                     "'trapezoid:K2' with K2 in [-1, 1], 'dual:K' with K in 1/m^2)")
