"""Lateral-resistance coefficient mu of skid steering: how much lateral shear the soil mobilises
when the tracks slew sideways during a turn (the mu of Milićević & Blagojević 2023, eq. 17-19; Wong's mu_t).

A lateral model is any object with ``mu(speed, curvature_abs)`` that accepts numbers, numpy arrays
and CasADi symbols (``curvature_abs`` > 0 is the regularised |kappa|, 1/m). ``EmpiricalLateral``
is the default.
"""

from __future__ import annotations

from dataclasses import dataclass


def lateral_resistance_coefficient(mu_max, a_e, tread, curvature_abs):
    """Empirical lateral-resistance coefficient (Milićević & Blagojević 2023, eq. 19, after Nikitin/Merhof), - .

    Printed in radius form mu = mu_max / (a + (1 - a)(R/B + 1/2)); multiplied through by |kappa| B
    it becomes the curvature form used here (docs/physics.md), defined at kappa = 0 (straight: mu = 0):

        mu = mu_max |kappa| B / (a |kappa| B + (1 - a)(1 + |kappa| B / 2)).

    mu = mu_max at R = B/2 (a pivot turn about one track). ``tread`` B in m, ``curvature_abs``
    |kappa| in 1/m, ``a_e`` 0.85 or 0.925 by steering mechanism.
    """
    kb = curvature_abs * tread
    return mu_max * kb / (a_e * kb + (1.0 - a_e) * (1.0 + 0.5 * kb))


@dataclass(frozen=True)
class EmpiricalLateral:
    """Milićević & Blagojević (2023), eq. 19 for a given vehicle tread and soil (mu_max, a_e); speed-independent."""

    mu_max: float
    a_e: float
    tread: float

    @classmethod
    def for_(cls, vehicle, soil) -> "EmpiricalLateral":
        return cls(mu_max=soil.lateral_coefficient_max(vehicle), a_e=soil.a_e, tread=vehicle.tread)

    def mu(self, speed, curvature_abs):
        return lateral_resistance_coefficient(self.mu_max, self.a_e, self.tread, curvature_abs)
