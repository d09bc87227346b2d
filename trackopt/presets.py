"""Named vehicles and soils from the source papers' tables and from the terramechanics literature.

``trackopt.vehicles["tang2017"]`` and ``trackopt.soils["dry_sand"]`` return frozen dataclasses; every
preset's ``source`` says which table its numbers come from and what had to be assumed.
Unit conversions (lb, in, psi) are done here, once, with the conversion written out.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping

from .constants import GRAVITY
from .params import Soil, Vehicle

LB = 0.45359237          # kg per pound (mass)
LBF = LB * 9.80665       # N per pound-force
INCH = 0.0254            # m per inch
PSI = LBF / INCH**2      # Pa per psi
KN = 1000.0


class PresetRegistry(Mapping):
    """A read-only name -> preset mapping that answers a misspelt name with suggestions."""

    def __init__(self, kind: str, items: dict):
        self._kind = kind
        self._items = dict(items)

    def __getitem__(self, name):
        try:
            return self._items[name]
        except KeyError:
            close = difflib.get_close_matches(str(name), self._items, n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise KeyError(f"unknown {self._kind} preset {name!r}{hint} "
                           f"(known: {', '.join(sorted(self._items))})") from None

    def __iter__(self):
        return iter(self._items)

    def __len__(self):
        return len(self._items)

    def __repr__(self):
        return f"<{self._kind} presets: {', '.join(self._items)}>"


#: Length of the WES field direct-shear box, m (Baladi & Rohani 1981, footnote to §10: 4 in).
SHEAR_BOX_LENGTH = 4 * INCH
#: Shear-displacement range of the least-squares fit in ``baladi_to_janosi_hanamoto``, m.
BALADI_FIT_RANGE = 0.30


def agil_shear_stiffness(G: float, track_length: float, box_length: float = SHEAR_BOX_LENGTH) -> float:
    """Initial shear stiffness of Baladi's eq. 3 scaled from the shear box to the track, Pa/m.

    Baladi & Rohani (1981), footnote to §10: "To account for the effect of the size of the shear
    box on the shear stiffness G, the measured value of G is normalized in AGIL by multiplying it by
    4/L (the length of the shear box = 4 in.)", L the track length in inches: G' = G b_box / L.
    (The stiffness of a shear plate falls with its length: the displacement needed to mobilise the
    strength grows with the sheared length.) For the APC (L = 105 in) on New Ground clay
    (G = 200 psi/in), G' = 7.62 psi/in. G in Pa/m; lengths in m.
    """
    return G * box_length / track_length


def baladi_to_janosi_hanamoto(A: float, M: float, N: float, G: float, pressure: float,
                              displacement_range: float = BALADI_FIT_RANGE):
    """Map Baladi & Rohani's static soil model (Baladi & Rohani 1981, eqs. 1 and 3) to
    Mohr-Coulomb + Janosi-Hanamoto parameters (c, phi, K), all in SI units.

    Eq. 1: tau_max(sigma) = A - M exp(-N sigma) (a curved failure envelope); eq. 3:
    tau = G d tau_max / (tau_max + G d) (hyperbolic in the shear displacement d, initial stiffness
    G; pass the stiffness AGIL uses for the track, ``agil_shear_stiffness``).

    The envelope is linearised at the nominal ground pressure ``pressure`` (tangent: the same
    strength *and* the same sensitivity to load transfer there): ``tan(phi) = M N exp(-N p)``,
    ``c = tau_max(p) - p tan(phi)``.

    K is the least-squares fit of tau_max (1 - exp(-d/K)) to the hyperbola over
    0 <= d <= ``displacement_range``, not the initial stiffness K = tau_max / G. The two differ by
    2.2x for the New Ground clay under the APC (13.1 mm vs 29.2 mm): the hyperbola approaches its
    strength slowly (75 % at d = 3 tau_max/G, where the exponential with the same initial slope has
    95 %). The track forces integrate the stress over the displacements of the whole patch, which
    in the Table 3 turns reach 80-460 mm (median 20-130 mm per window, measured on the steady-turn
    solutions), so the law should match the hyperbola over that range rather than at its origin.
    The default range, 0.30 m, covers it; the fit hardly depends on it beyond 0.2 m (K = 29.18,
    29.25, 29.25 mm for 0.2, 0.3, 0.5 m; 19.7 mm for 25 mm). A, M, c in Pa; N in 1/Pa; G in Pa/m;
    pressure in Pa; K and the range in m.
    """
    tau = A - M * math.exp(-N * pressure)
    tan_phi = M * N * math.exp(-N * pressure)
    c = tau - pressure * tan_phi
    d = [displacement_range * k / 400 for k in range(401)]
    hyperbola = [G * x * tau / (tau + G * x) for x in d]

    def misfit(logK):
        K = math.exp(logK)
        return sum((tau * -math.expm1(-x / K) - h) ** 2 for x, h in zip(d, hyperbola))

    lo, hi = math.log(tau / G) - 3.0, math.log(tau / G) + 5.0   # golden-section search on log K
    ratio = (math.sqrt(5) - 1) / 2
    for _ in range(80):
        a, b = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
        if misfit(a) < misfit(b):
            hi = b
        else:
            lo = a
    return c, math.atan(tan_phi), math.exp(0.5 * (lo + hi))


# ----------------------------------------------------------------------------------------------
# Vehicles
# ----------------------------------------------------------------------------------------------
_APC_W_LB = 18900.0
_APC_L = 105 * INCH
_APC_B_TRACK = 15 * INCH

vehicles = PresetRegistry("vehicle", {
    "kar": Vehicle(
        mass=178e3 / GRAVITY, cg_height=1.270, tread=2.3495, contact_length=3.4544,
        track_width=0.4445, sprocket_radius=0.254, name="kar",
        source="Al-Milli et al. (2007) Table 1, from Kar (1987): W = 178 kN, h = 1.270 m, "
               "B = 2.3495 m, l = 3.4544 m, b = 0.4445 m, r = 0.254 m"),
    "chiang": Vehicle(
        mass=25500.0, cg_height=1.3, tread=2.54, contact_length=3.8, track_width=0.45,
        sprocket_radius=0.32, name="chiang",
        source="Al-Milli et al. (2007) Table 2, from Chiang (1999), the vehicle of Ehlert et al.'s "
               "field tests: "
               "m = 25500 kg, h = 1.3 m, B = 2.54 m, l = 3.8 m, b = 0.45 m, r = 0.32 m"),
    "tang2017": Vehicle(
        mass=20380.0, contact_length=4.51, tread=2.84, track_width=0.38, cg_height=1.11,
        sprocket_radius=0.26, cg_offset=0.0, name="tang2017",
        source="Tang et al. (2017) Table 1: m = 20380 kg, L = 4.51 m, B = 2.84 m, "
               "b = 0.38 m, h = 1.11 m, r = 0.26 m. Table 1 also lists l_x = 0.358 m (positive "
               "rearward in Tang's eq. 13: cg_offset = -0.358); Section 5 takes l_x = 0 as its "
               "baseline (and studies 0.2 m), so the preset uses cg_offset = 0"),
    "apc": Vehicle(
        mass=_APC_W_LB * LB, contact_length=_APC_L, track_width=_APC_B_TRACK, tread=90 * INCH,
        cg_height=35.7 * INCH, yaw_inertia=92000 * LBF * INCH, cg_offset=0.0,
        sprocket_radius=0.24, name="apc",
        source="Baladi & Rohani (1981) Table 1, armored personnel carrier: W = 18900 lb, "
               "L = 105 in, b = 15 in, B = 90 in, H = 35.7 in, I = 92000 lb in s^2, C = 0. "
               "The sprocket radius is not in the table: 0.24 m assumed (M113-class APC)"),
    "scale_atv": Vehicle(
        mass=4.0, contact_length=0.3, track_width=0.015, tread=0.27, cg_height=0.05,
        sprocket_radius=0.035, max_speed=0.2, name="scale_atv",
        source="The scale-model ATV study (IJERT, 2016) Table 1: total load 39.24 N (4 kg), track "
               "length "
               "0.3 m, track width 0.015 m, centre distance 2C = 0.27 m (the tread), sprocket "
               "radius 0.035 m; top speed 0.2 m/s from its design calculation. The CG height is "
               "not given: 0.05 m assumed"),
})

# ----------------------------------------------------------------------------------------------
# Soils
# ----------------------------------------------------------------------------------------------
_APC_PRESSURE = _APC_W_LB * LBF / (2 * _APC_L * _APC_B_TRACK)   # nominal ground pressure, Pa
_NG_G = agil_shear_stiffness(200 * PSI / INCH, _APC_L)     # 7.62 psi/in for the 105 in track
_ng_c, _ng_phi, _ng_K = baladi_to_janosi_hanamoto(
    A=5.00 * PSI, M=4.06 * PSI, N=0.22 / PSI, G=_NG_G, pressure=_APC_PRESSURE)

_WONG = ("Wong, Theory of Ground Vehicles (3rd ed., 2001), Table 2.3 (after Bekker): "
         "n, k_c, k_phi, c, phi")
_K_ASSUMED = "K not in that table: {K} cm assumed, a typical value for this soil class (Wong 2001 §2.4)"
_F0_TRACK = ("rolling_f0 = 0.03 is the track's internal resistance only (compaction comes from the "
             "Bekker terms; bulldozing is off: K_pc = K_pgamma = 0, set them and unit_weight to use it)")

soils = PresetRegistry("soil", {
    "dry_sand": Soil(
        cohesion=1040.0, friction_angle=math.radians(28.0), shear_modulus=0.025,
        rolling_f0=0.0765, friction_coefficient=0.4, name="dry_sand",
        source="Al-Milli et al. (2007) Table 3 (dry sand, after Kar 1987 and Wong): c = 1040 Pa, "
               "phi = 28 deg, "
               "K = 0.025 m, motion-resistance coefficient mu_r = 0.0765 (Wismer & Luth; it "
               "includes compaction, so no Bekker terms), track-ground friction 0.4"),
    "dry_sandy_loam": Soil(
        cohesion=0.0, friction_angle=math.radians(25.0), shear_modulus=0.025,
        rolling_f0=0.0854, friction_coefficient=0.33, name="dry_sandy_loam",
        source="Al-Milli et al. (2007) Table 4 (dry sandy loam, after Ehlert et al. 1992): c = 0, "
               "phi = 25 deg, "
               "K = 0.025 m (fitted by Al-Milli), mu_r = 0.0854, friction 0.33"),
    "tang_sand": Soil(
        cohesion=0.0, friction_angle=math.radians(39.0), shear_modulus=0.12, rolling_f0=0.0,
        name="tang_sand",
        source="Tang et al. (2017) Table 2 (sandy terrain of Rui et al. 2015): K = 0.12 m, c = 0, "
               "phi = 39 deg; the paper neglects rolling resistance in its steady-turn study "
               "(its assumption 4), so rolling_f0 = 0"),
    "new_ground_clay": Soil(
        cohesion=_ng_c, friction_angle=_ng_phi, shear_modulus=_ng_K, rolling_f0=0.2,
        name="new_ground_clay",
        source="Baladi & Rohani (1981) Table 2 (New Ground Area, soft plastic clay CH): static "
               "envelope "
               "A = 5.00 psi, M = 4.06 psi, N = 0.22 1/psi, G = 200 psi/in (shear box), rolling "
               "resistance 0.2 (as printed). G normalised as in AGIL (the footnote to its §10: times "
               f"4 in / L) to {_NG_G / (PSI / INCH):.2f} psi/in for the APC's 105 in track. Mapped to "
               "Janosi-Hanamoto by baladi_to_janosi_hanamoto at the APC's nominal pressure "
               f"{_APC_PRESSURE / PSI:.2f} psi: c = {_ng_c:.0f} Pa, phi = {math.degrees(_ng_phi):.2f} deg, "
               f"K = {_ng_K * 1000:.1f} mm (least-squares fit of the shear law to Baladi's hyperbola "
               "over 0-0.3 m, the displacements of the patch in the Table 3 turns; the initial "
               "stiffness alone would give 13.1 mm). The rate-dependent (dynamic) terms Cd, lambda "
               "are not represented"),
    "dry_sand_bekker": Soil(
        cohesion=1040.0, friction_angle=math.radians(28.0), shear_modulus=0.025,
        n=1.1, k_c=0.99 * KN, k_phi=1528.43 * KN, rolling_f0=0.03, name="dry_sand_bekker",
        source=f"{_WONG} for dry sand (Land Locomotion Lab): n = 1.1, k_c = 0.99 kN/m^(n+1), "
               f"k_phi = 1528.43 kN/m^(n+2), c = 1.04 kPa, phi = 28 deg; K = 0.025 m as "
               "Al-Milli et al. (2007); "
               + _F0_TRACK),
    "sandy_loam": Soil(
        cohesion=1720.0, friction_angle=math.radians(29.0), shear_modulus=0.025,
        n=0.7, k_c=5.27 * KN, k_phi=1515.04 * KN, rolling_f0=0.03, name="sandy_loam",
        source=f"{_WONG} for sandy loam, 15 % moisture (LLL): n = 0.7, k_c = 5.27, k_phi = 1515.04, "
               "c = 1.72 kPa, phi = 29 deg; " + _K_ASSUMED.format(K=2.5) + "; " + _F0_TRACK),
    "lete_sand": Soil(
        cohesion=1300.0, friction_angle=math.radians(31.1), shear_modulus=0.01,
        n=0.79, k_c=102.0 * KN, k_phi=5301.0 * KN, rolling_f0=0.03, name="lete_sand",
        source=f"{_WONG} for LETE sand: n = 0.79, k_c = 102, k_phi = 5301, c = 1.3 kPa, "
               "phi = 31.1 deg; " + _K_ASSUMED.format(K=1.0) + "; " + _F0_TRACK),
    "clay": Soil(
        cohesion=4140.0, friction_angle=math.radians(13.0), shear_modulus=0.02,
        n=0.5, k_c=13.19 * KN, k_phi=692.15 * KN, rolling_f0=0.03, name="clay",
        source=f"{_WONG} for clayey soil (Thailand, 38 % moisture): n = 0.5, k_c = 13.19, "
               "k_phi = 692.15, c = 4.14 kPa, phi = 13 deg; " + _K_ASSUMED.format(K=2.0) + "; "
               + _F0_TRACK),
    "heavy_clay": Soil(
        cohesion=68950.0, friction_angle=math.radians(34.0), shear_modulus=0.02,
        n=0.13, k_c=12.70 * KN, k_phi=1555.95 * KN, rolling_f0=0.03, name="heavy_clay",
        source=f"{_WONG} for heavy clay (WES, 25 % moisture): n = 0.13, k_c = 12.70, "
               "k_phi = 1555.95, c = 68.95 kPa, phi = 34 deg; " + _K_ASSUMED.format(K=2.0) + "; "
               + _F0_TRACK),
    "snow": Soil(
        cohesion=1030.0, friction_angle=math.radians(19.7), shear_modulus=0.04,
        n=1.6, k_c=4.37 * KN, k_phi=196.72 * KN, rolling_f0=0.03, name="snow",
        source=f"{_WONG} for snow (U.S.): n = 1.6, k_c = 4.37, k_phi = 196.72, c = 1.03 kPa, "
               "phi = 19.7 deg; " + _K_ASSUMED.format(K=4.0) + "; " + _F0_TRACK),
})


def as_vehicle(value, where: str = "vehicle") -> Vehicle:
    """A ``Vehicle`` given as itself or as the name of a preset (``"kar"``); anything else, or an
    unknown name, raises one ``ValueError`` naming ``where`` and the known presets."""
    return _resolve(value, Vehicle, vehicles, where)


def as_soil(value, where: str = "soil") -> Soil:
    """A ``Soil`` given as itself or as the name of a preset (``"dry_sand"``); see ``as_vehicle``."""
    return _resolve(value, Soil, soils, where)


def _resolve(value, cls, registry, where):
    if isinstance(value, cls):
        return value
    if isinstance(value, str):
        try:
            return registry[value]
        except KeyError as exc:
            raise ValueError(f"{where}: {exc.args[0]}") from None
    raise ValueError(f"{where} must be a {cls.__name__} or the name of a preset "
                     f"({', '.join(sorted(registry))}), got {type(value).__name__}")
