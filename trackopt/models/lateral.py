"""Lateral-resistance coefficient mu of skid steering: how much lateral shear the soil mobilises
when the tracks slew sideways during a turn (the mu of Milicevic & Blagojevic (2023), eqs. 17-19;
Wong's mu_t).

A lateral model is any object with ``mu(speed, curvature_abs)`` that accepts numbers, numpy arrays
and CasADi symbols (``curvature_abs`` > 0 is the regularised |kappa|, 1/m). ``EmpiricalLateral``
is the default. ``SideBulldozing`` adds the lateral bulldozing of sunk tracks on soft soil, for the
quasi-steady model (as a scaled lateral model) and the transient one (as a soil with an extra
lateral strength).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from ..params import Soil


def lateral_resistance_coefficient(mu_max, a_e, tread, curvature_abs):
    """Empirical lateral-resistance coefficient (Milicevic & Blagojevic (2023), eq. 19, after
    Nikitin/Merhof), - .

    Printed in radius form mu = mu_max / (a + (1 - a)(R/B + 1/2)); multiplied through by |kappa| B
    it becomes the curvature form used here (trackopt.models.steady_state), defined at kappa = 0
    (straight: mu = 0):

        mu = mu_max |kappa| B / (a |kappa| B + (1 - a)(1 + |kappa| B / 2)).

    mu = mu_max at R = B/2 (a pivot turn about one track). ``tread`` B in m, ``curvature_abs``
    |kappa| in 1/m, ``a_e`` 0.85 or 0.925 by steering mechanism.
    """
    kb = curvature_abs * tread
    return mu_max * kb / (a_e * kb + (1.0 - a_e) * (1.0 + 0.5 * kb))


@dataclass(frozen=True)
class EmpiricalLateral:
    """Milicevic & Blagojevic (2023), eq. 19 for a given vehicle tread and soil (mu_max, a_e);
    speed-independent."""

    mu_max: float
    a_e: float
    tread: float

    @classmethod
    def for_(cls, vehicle, soil) -> "EmpiricalLateral":
        return cls(mu_max=soil.lateral_coefficient_max(vehicle), a_e=soil.a_e, tread=vehicle.tread)

    def mu(self, speed, curvature_abs):
        return lateral_resistance_coefficient(self.mu_max, self.a_e, self.tread, curvature_abs)


def bulldozing_factors(friction_angle):
    """Bulldozing capacity factors (K_pc, K_pgamma) of a vertical face from phi (rad), - :

        K_pc = (N_c - tan(phi)) cos^2(phi),   K_pgamma = (2 N_gamma / tan(phi) + 1) cos^2(phi)

    (Bekker's bulldozing factors, as given by Wong (2001), Theory of Ground Vehicles), with the
    bearing-capacity factors in closed form: N_q = exp(pi tan(phi)) tan^2(pi/4 + phi/2) and
    N_c = (N_q - 1) / tan(phi) (Prandtl; Reissner), N_gamma = 2 (N_q + 1) tan(phi) (Vesic 1973).
    phi -> 0 gives the limits K_pc -> 2 + pi, K_pgamma -> 9. For the New Ground clay
    (phi = 13.4 deg): K_pc = 9.27, K_pgamma = 17.6.
    """
    phi = max(friction_angle, 1e-7)
    tp = math.tan(phi)
    nq = math.exp(math.pi * tp) * math.tan(0.25 * math.pi + 0.5 * phi) ** 2
    nc = (nq - 1.0) / tp
    ngamma = 2.0 * (nq + 1.0) * tp
    c2 = math.cos(phi) ** 2
    return (nc - tp) * c2, (2.0 * ngamma / tp + 1.0) * c2


def side_bulldozing_force(soil, depth, unit_weight):
    """Bulldozing force per unit length of a vertical track side of depth z pushed sideways, N/m:

        q = c z K_pc + 0.5 gamma z^2 K_pgamma

    (the bulldozing resistance per unit width of Milicevic & Blagojevic (2023), eq. 11, after
    Bekker and Wong, with the full cohesion term of general shear failure, applied to the side
    face). K_pc, K_pgamma: the soil's own when it gives them
    (> 0), otherwise ``bulldozing_factors(phi)``. c from ``soil`` (Pa), z in m, gamma in N/m^3.
    """
    kc, kg = bulldozing_factors(soil.friction_angle)
    kc = soil.K_pc if soil.K_pc > 0 else kc
    kg = soil.K_pgamma if soil.K_pgamma > 0 else kg
    return soil.cohesion * depth * kc + 0.5 * unit_weight * depth * depth * kg


@dataclass(frozen=True)
class SideBulldozing:
    """Lateral bulldozing on the sides of sunk tracks: what isotropic Coulomb shear misses on soft
    soil (an optional lateral-resistance model).

    When a track that has sunk to depth z slews sideways in a turn, its side face pushes a wedge
    of soil, as a bulldozer blade (or the front of a sunk track, Milicevic & Blagojevic (2023),
    eq. 11) does. Shear under the belt, which is all the Coulomb models of the source papers
    count, leaves this lateral bulldozing out; on soft soil, where the tracks sink, it is of the
    same order as the lateral shear. Here each track side carries the bulldozing
    force ``q = side_bulldozing_force(soil, z, gamma)`` per metre of track length, mobilised and
    directed like the lateral shear at the same station (one face pushes ahead of the pivot line,
    the other behind it). Spread over the track width it is an extra lateral shear strength
    ``q / b`` (Pa) on top of c + sigma tan(phi): an anisotropic strength, stronger sideways than
    along the track.

    * Transient model: ``soil_for(vehicle, soil)`` returns the soil with ``lateral_strength =
      q / b``; pass it to ``steady_turn``, ``simulate`` or ``transient_function`` instead of the
      soil (the track-terrain model reads it).
    * Quasi-steady model: ``for_(vehicle, soil)`` returns a lateral model (``mu(speed, |kappa|)``)
      for ``steady_state(..., lateral=...)``: the base law (default the empirical one) scaled by
      the ratio of lateral capacities, 1 + 2 q L / (W mu_max), which is what the extra strength
      does to the moment of turning resistance of a uniformly loaded patch.

    Parameters: ``sinkage`` z (m, the rut depth: not in the soil tables of the source papers; it
    must be measured or estimated), ``unit_weight`` gamma (N/m^3, 17 kN/m^3 a wet clay). Only the
    vertical side face below the surface is counted; the berm the track pushes up is not, and z
    does not grow with slip (no slip-sinkage).

    Measured on Baladi & Rohani's (1981) six field windows (examples/baladi1981_field_data.py):
    with z = 8 cm for all six (lateral capacity x2.33) the radius errors are +22/-11/+19/+20/-20/
    +10 %, against +1/-39/-10/-6/-43/-32 % without; any z in about 7.3-8.8 cm keeps all six
    within 25 %. The report gives no sinkage, so that z is fitted, one value for all windows.
    """

    sinkage: float
    unit_weight: float = 17.0e3

    def __post_init__(self):
        for name, lo in (("sinkage", 0.0), ("unit_weight", 0.0)):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= lo):
                raise ValueError(f"SideBulldozing.{name} = {v!r} is out of range; accepted range "
                                 "[0, inf)")

    def force_per_length(self, soil) -> float:
        """q, N per m of track length on one side."""
        return side_bulldozing_force(soil, self.sinkage, self.unit_weight)

    def lateral_strength(self, vehicle, soil) -> float:
        """Extra lateral shear strength q / b, Pa."""
        return self.force_per_length(soil) / vehicle.track_width

    def soil_for(self, vehicle, soil) -> "LateralSoil":
        """``soil`` with the extra lateral strength (replacing any it had), for the transient
        model."""
        fields = {f.name: getattr(soil, f.name) for f in dataclasses.fields(soil)
                  if f.name != "lateral_strength"}
        return LateralSoil(**fields, lateral_strength=self.lateral_strength(vehicle, soil))

    def capacity_ratio(self, vehicle, soil) -> float:
        """1 + 2 q L / (W mu_max): lateral capacity with the side faces over that without."""
        q = self.force_per_length(soil)
        return 1.0 + 2.0 * q * vehicle.contact_length / (
            vehicle.weight * soil.lateral_coefficient_max(vehicle))

    def problem_soil(self, vehicle, soil) -> "LateralSoil":
        """The soil a ``trackopt.Problem`` solves with under ``[model] lateral =
        "side_bulldozing"`` (``ModelOptions.lateral``), for either model type: ``soil_for``'s
        lateral strength q / b (read by the transient track-terrain model) and mu_max times
        ``capacity_ratio`` (read by the quasi-steady empirical law, ``EmpiricalLateral.for_``,
        which is linear in mu_max: the same mu as ``for_``). A soil that carries a lateral
        strength already (``LateralSoil``) is returned as it is."""
        if isinstance(soil, LateralSoil):
            return soil
        mu_max = self.capacity_ratio(vehicle, soil) * soil.lateral_coefficient_max(vehicle)
        name = f"{soil.name} with side bulldozing (z = {self.sinkage:g} m)"
        return dataclasses.replace(self.soil_for(vehicle, soil), mu_max=mu_max, name=name, base=soil)

    def for_(self, vehicle, soil, base=None) -> "ScaledLateral":
        """A lateral model for the quasi-steady ``steady_state``: ``base`` (default
        ``EmpiricalLateral.for_(vehicle, soil)``) times ``capacity_ratio``."""
        base = EmpiricalLateral.for_(vehicle, soil) if base is None else base
        return ScaledLateral(base, self.capacity_ratio(vehicle, soil))


@dataclass(frozen=True)
class ScaledLateral:
    """A lateral model whose mu is ``factor`` times that of ``base``."""

    base: object
    factor: float

    def mu(self, speed, curvature_abs):
        return self.factor * self.base.mu(speed, curvature_abs)


@dataclass(frozen=True)
class LateralSoil(Soil):
    """A ``Soil`` with an extra lateral shear strength (Pa) read by the track-terrain model.
    ``base``: the soil it was derived from by ``SideBulldozing.problem_soil`` (None for one made by
    hand), so that a ``Problem`` copied with other model options re-derives its soil from that one
    instead of stacking a second bulldozing on the first."""

    lateral_strength: float = 0.0
    base: Soil | None = None
