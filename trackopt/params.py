"""Vehicle and soil parameters: frozen, validated dataclasses in SI units.

Every field documents its unit and accepted range in its metadata; ``Vehicle.describe()`` and
``Soil.describe()`` list them, and a test fails when a field is undocumented. Invalid values raise
``ValueError`` naming the field, the value and the accepted range.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from . import _sym
from ._validate import check_number, range_text
from .constants import GRAVITY

#: Largest vehicle length (contact length, track width, tread, CG height, sprocket radius), m: the
#: largest crawlers' tracks are about 15 m long; at 1e300 m the pre-solve checks answered with
#: "misses by nan of the weight" and "breaks ... by inf".
MAX_LENGTH = 100.0
#: Largest vehicle top speed, m/s, as ``trackopt.problem.MAX_SPEED_CAP`` (the speed caps' bound).
MAX_SPEED = 100.0
#: Largest mass coefficient delta, -: a mass factor of the form 1.04 + 0.0025 xi^2 (Wong's, xi the
#: overall gear ratio) is about 5 at xi = 40, a very low gear. Measured on a 20 x 40 m turning
#: climb of Tang's vehicle on dry sand (20 intervals, energy): delta = 10 and 100 solve (2.6 s and
#: 4.0 s CPU); 1e300 ended "failed" (Restoration_Failed after 1 iteration).
MAX_MASS_COEFFICIENT = 10.0
#: Largest aerodynamic drag coefficient C_D, -: bluff bodies reach about 2 (a flat plate 1.2-2).
#: Measured on a 20 x 40 m turning climb of Tang's vehicle on a 10-degree dry-sand plane (20
#: intervals, energy; C_D A in one fresh process per value): C_D 100 with A = 10 m^2 solved
#: (slower, 109 s instead of 34 s), 1e300 said the start state breaks traction "by 1.53e+295".
MAX_DRAG_COEFFICIENT = 10.0
#: Largest frontal area A, m^2: MAX_LENGTH squared. Measured as MAX_DRAG_COEFFICIENT (C_D = 1):
#: 1e4 m^2 solved (194 s at the traction limit from the start), 1e300 said "broken by 1.53e+294".
MAX_FRONTAL_AREA = MAX_LENGTH ** 2
#: Largest yaw moment of inertia, kg m^2: a uniform box of the largest mass (1e7 kg) whose
#: length and tread are MAX_LENGTH has m (l^2 + B^2) / 12 = 1.7e10; 1e11 leaves room for a mass
#: far from the centre. The quasi-steady model does not use it (1e300 solved the climb above to
#: the same optimum); in the transient model 1e300 is a body that cannot yaw.
MAX_YAW_INERTIA = 1e11
#: Largest given lateral-resistance coefficient mu_max, -: the model's own value without it,
#: tan(phi) + 2 A c / G, is 0.55 for Tang's vehicle on dry sand, 1.85 on heavy clay (c = 69 kPa)
#: and about 7.7 for a 100 kg robot with two 0.5 x 0.1 m tracks there. Measured: mu_max = 10
#: solves a straight climb of Tang's vehicle (0.4 s CPU; on the 20 x 40 m turning climb 2 to 100
#: end "failed" honestly, the turning moment beyond traction); 1e300 put NaN in the NLP (failed,
#: Diverging_Iterates).
MAX_MU_MAX = 10.0
#: Largest soil cohesion, Pa: Wong's table reaches 69 kPa (heavy clay), hard clays about 200 kPa;
#: 1 MPa is the strength of a soft rock, not of a soil for tracks. Measured on the 20 x 40 m
#: turning climb: 1e6 Pa solves (0.9 s CPU); 1e300 Pa ended "failed" (Diverging_Iterates, 37.8 s
#: CPU on the straight climb).
MAX_COHESION = 1e6
#: The soil bounds below were measured on one problem, the 20 x 40 m turning climb: Tang's vehicle
#: on a 10-degree plane (uphill north) from (0, 0) heading east at 1 m/s to (20, 40) m, energy, 20
#: intervals, traction margin 0.9, speed cap 2 m/s, each value solved in a fresh process (CPU
#: time); dry sand for K and f_s, its Bekker version (``dry_sand_bekker``) for the others.
#:
#: Largest shear deformation modulus K, m: Wong's soils have 0.01-0.05 m (the presets), Tang's
#: sand 0.12 m; Fmax = capacity (1 - K/l (1 - exp(-l/K))) falls like l / (2 K) beyond the contact
#: length, so a K of metres is a track that hardly grips. Measured: K = 1 m solves (1.0 s CPU),
#: 3 m solves by a 150 m detour (14 MJ for the 45 m traverse), 10 m ran past 150 s without an
#: answer; from 100 m on the start state is "infeasible".
MAX_SHEAR_MODULUS = 1.0
#: Largest Bekker modulus k_c or k_phi (N/m^(n+1), N/m^(n+2)): Wong's largest k_phi is 5.3e6 (LETE
#: sand); at 1e9 a 100 kPa track sinks 0.1 mm at n = 1, which is firm ground (give none of n,
#: k_c, k_phi). Measured: k_c or k_phi from 1e8 to 1e300 all solve to the same firm-ground optimum
#: (1.79 MJ); nothing breaks, a modulus beyond this bound is only absurd. (The smallest: see
#: ``trackopt.problem.MAX_STATIC_SINKAGE``.)
MAX_BEKKER_MODULUS = 1e9
#: Largest track-ground friction coefficient of Wong's general theory, -: rubber on dry concrete is
#: about 1, Al-Milli et al.'s sands 0.33-0.4; as ``MAX_MU_MAX``. Measured with
#: ``WongLateral.build(kar, dry_sand, speeds=(0, 2), radii=(5, 20, 50))``: mu = 10 gives mu_t =
#: 7.2 at 1 m/s on 20 m (0.3 s CPU), 100 gives 72; 1e300 overflowed and the theory did not
#: converge for straight driving.
MAX_FRICTION_COEFFICIENT = MAX_MU_MAX
#: Largest speed term f_s of the rolling-resistance coefficient f_0 + f_s V, s/m: at 1 s/m the
#: coefficient reaches 1 (the weight, ``rolling_f0``'s own bound) at 1 m/s. Measured: f_s = 0.1
#: solves (1.6 s CPU; it drives slowly, 451 s); from 1 s/m the 1 m/s start state is "infeasible",
#: at 1e300 "broken by 5.6e+299 (per weight)".
MAX_ROLLING_FS = 1.0
#: Largest bulldozing capacity factor K_pc or K_pgamma, -: from Terzaghi's bearing capacity
#: factors, K_pc = (N_c - tan phi) cos^2 phi is about 66 at phi = 45 deg and 143 at 50 deg.
#: Measured (unit weight 17 kN/m^3): K_pc = 100 and 1000 solve (2.5 s, 0.9 s CPU), from 1e4 the
#: start state is "infeasible", at 1e300 "broken by 1.1e+296 (per weight)"; K_pgamma = 1000
#: solves (2.3 s CPU), 1e300 "broken by 5.2e+295".
MAX_BULLDOZING_FACTOR = 1000.0
#: Largest specific weight of the soil gamma_s, N/m^3, as ``ModelOptions.unit_weight``: soils weigh
#: 15-22 kN/m^3, iron 77 kN/m^3. Measured (K_pgamma = 5): 1e6 solves (1.7 s CPU), 1e300 "broken
#: by 1.5e+292 (per weight)".
MAX_UNIT_WEIGHT = 1e5


def _f(doc: str, unit: str, lo: float | None = None, hi: float | None = None, *,
       lo_open: bool = False, hi_open: bool = False, default: Any = dataclasses.MISSING,
       optional: bool = False):
    meta = dict(doc=doc, unit=unit, lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open,
                optional=optional)
    if default is dataclasses.MISSING:
        return field(metadata=meta)
    return field(default=default, metadata=meta)


def _range_text(m) -> str:
    return range_text(m["lo"], m["hi"], lo_open=m["lo_open"], hi_open=m["hi_open"])


def _validate(obj) -> None:
    cls = type(obj).__name__
    for f in dataclasses.fields(obj):
        m = f.metadata
        if "unit" not in m:
            continue
        v = check_number(f"{cls}.{f.name}", getattr(obj, f.name), m["lo"], m["hi"],
                         lo_open=m["lo_open"], hi_open=m["hi_open"], optional=m["optional"],
                         unit=m["unit"])
        if v is not None:
            object.__setattr__(obj, f.name, v)


class _Params:
    """Shared behaviour of the parameter dataclasses."""

    def replace(self, **changes):
        """A copy with some fields changed (validated again)."""
        names = {f.name for f in dataclasses.fields(self)}
        for k in changes:
            if k not in names:
                raise ValueError(f"{type(self).__name__} has no field {k!r}; fields: {', '.join(sorted(names))}")
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def describe(cls) -> list[dict]:
        """One entry per physical field: name, unit, accepted range, description."""
        out = []
        for f in dataclasses.fields(cls):
            m = f.metadata
            if "unit" in m:
                out.append(dict(name=f.name, unit=m["unit"], range=_range_text(m), doc=m["doc"],
                                optional=m["optional"]))
        return out

    @classmethod
    def field_names(cls) -> list[str]:
        return [f.name for f in dataclasses.fields(cls)]


@dataclass(frozen=True)
class Vehicle(_Params):
    """A skid-steered tracked vehicle (SI units; body axes x forward, y left).

    Examples
    --------
    >>> import trackopt
    >>> v = trackopt.Vehicle(mass=20380, contact_length=4.51, track_width=0.38, tread=2.84,
    ...                      cg_height=1.11, sprocket_radius=0.26)
    >>> round(v.weight)
    199928
    """

    mass: float = _f("total mass (from a 100 g robot to 10,000 t)", "kg", 0.1, 1e7)
    contact_length: float = _f("track-ground contact length l (Tang's L)", "m", 0.0, MAX_LENGTH,
                               lo_open=True)
    track_width: float = _f("width b of one track's contact patch", "m", 0.0, MAX_LENGTH, lo_open=True)
    tread: float = _f("tread B: lateral distance between the track centre lines", "m", 0.0, MAX_LENGTH,
                      lo_open=True)
    cg_height: float = _f("height h of the centre of gravity above the contact plane", "m", 0.0,
                          MAX_LENGTH)
    sprocket_radius: float = _f("sprocket (drive wheel) pitch radius r", "m", 0.0, MAX_LENGTH,
                                lo_open=True)
    yaw_inertia: float | None = _f("yaw moment of inertia about the CG; None: a uniform box, "
                                   "m (l^2 + B^2) / 12", "kg m^2", 0.0, MAX_YAW_INERTIA, lo_open=True,
                                   default=None, optional=True)
    cg_offset: float = _f("longitudinal offset of the CG AHEAD of the patch centre (Tang's l_x is "
                          "positive rearward: cg_offset = -l_x; Baladi's C)", "m", None, None,
                          default=0.0)
    drag_coefficient: float = _f("aerodynamic drag coefficient C_D", "-", 0.0, MAX_DRAG_COEFFICIENT,
                                 default=0.0)
    frontal_area: float = _f("frontal area A for aerodynamic drag", "m^2", 0.0, MAX_FRONTAL_AREA,
                             default=0.0)
    mass_coefficient: float = _f("mass coefficient delta for rotating inertia (Milićević & Blagojević "
                                 "(2023), eqs. 15-16)", "-", 1.0, MAX_MASS_COEFFICIENT, default=1.0)
    max_power: float | None = _f("total sprocket power the drivetrain can deliver; None: unlimited",
                                 "W", 0.0, None, lo_open=True, default=None, optional=True)
    max_speed: float | None = _f("top speed; None: unlimited (at least 0.01 m/s, ten times the "
                                 "models' 1 mm/s standstill smoothing)", "m/s", 0.01, MAX_SPEED,
                                 default=None, optional=True)
    name: str = field(default="custom", compare=False)
    source: str = field(default="", compare=False)

    def __post_init__(self):
        _validate(self)
        if self.track_width > self.tread:
            raise ValueError(f"Vehicle.track_width = {self.track_width:g} m exceeds Vehicle.tread = "
                             f"{self.tread:g} m; the tracks would overlap (accepted: track_width <= tread)")
        if abs(self.cg_offset) >= self.contact_length / 2:
            raise ValueError(f"Vehicle.cg_offset = {self.cg_offset:g} m puts the CG outside the contact "
                             f"patch; accepted range (-{self.contact_length / 2:g}, {self.contact_length / 2:g}) m")

    @property
    def weight(self) -> float:
        """G = m g, N."""
        return self.mass * GRAVITY

    @property
    def inertia(self) -> float:
        """Yaw inertia, kg m^2 (the given one, or that of a uniform box l x B)."""
        if self.yaw_inertia is not None:
            return self.yaw_inertia
        return self.mass * (self.contact_length**2 + self.tread**2) / 12.0

    @property
    def contact_area(self) -> float:
        """Contact area of one track, b l, m^2."""
        return self.track_width * self.contact_length


@dataclass(frozen=True)
class Soil(_Params):
    """Terrain parameters: Mohr-Coulomb / Janosi-Hanamoto shear, Bekker pressure-sinkage,
    rolling resistance and the empirical lateral-resistance law (SI units).

    ``n``, ``k_c``, ``k_phi`` set to None mean firm ground with no sinkage (no compaction or
    bulldozing resistance); give all three or none.
    """

    cohesion: float = _f("cohesion c", "Pa", 0.0, MAX_COHESION)
    friction_angle: float = _f("angle of internal shearing resistance phi", "rad", 0.0, math.pi / 2,
                               hi_open=True)
    shear_modulus: float = _f("shear deformation modulus K (Janosi-Hanamoto)", "m", 0.0, MAX_SHEAR_MODULUS,
                              lo_open=True)
    n: float | None = _f("Bekker sinkage exponent n", "-", 0.0, None, lo_open=True, default=None,
                         optional=True)
    k_c: float | None = _f("Bekker cohesive modulus k_c", "N/m^(n+1)", 0.0, MAX_BEKKER_MODULUS,
                           default=None, optional=True)
    k_phi: float | None = _f("Bekker frictional modulus k_phi", "N/m^(n+2)", 0.0, MAX_BEKKER_MODULUS,
                             default=None, optional=True)
    unit_weight: float = _f("specific weight of the soil gamma_s (bulldozing)", "N/m^3", 0.0,
                            MAX_UNIT_WEIGHT, default=0.0)
    K_pc: float = _f("bulldozing capacity factor K_pc (Milićević & Blagojević (2023), eq. 11)", "-", 0.0,
                     MAX_BULLDOZING_FACTOR, default=0.0)
    K_pgamma: float = _f("bulldozing capacity factor K_pgamma (Milićević & Blagojević (2023), eq. 11)", "-", 0.0,
                         MAX_BULLDOZING_FACTOR, default=0.0)
    rolling_f0: float = _f("rolling-resistance coefficient f_0 (Milićević & Blagojević (2023), eq. 5)", "-", 0.0, 1.0,
                           default=0.05)
    rolling_fs: float = _f("speed term f_s of the rolling-resistance coefficient (Milićević & Blagojević "
                           "(2023), eq. 5)", "s/m", 0.0, MAX_ROLLING_FS, default=0.0)
    mu_max: float | None = _f("lateral-resistance coefficient at R = B/2 (Milićević & Blagojević (2023), "
                              "eq. 19); None: "
                              "the soil's lateral capacity tan(phi) + 2 A c / G for the vehicle", "-", 0.0,
                              MAX_MU_MAX,
                              lo_open=True, default=None,
                              optional=True)
    a_e: float = _f("empirical coefficient a of Milićević & Blagojević (2023), eq. 19 (0.85 or 0.925)", "-", 0.0, 1.0,
                    lo_open=True, hi_open=True, default=0.85)
    friction_coefficient: float | None = _f(
        "track-ground friction coefficient for Wong's general theory (Al-Milli et al. (2007), eqs. 17-24); None: "
        "tan(friction_angle)", "-", 0.0, MAX_FRICTION_COEFFICIENT, lo_open=True, default=None, optional=True)
    name: str = field(default="custom", compare=False)
    source: str = field(default="", compare=False)

    def __post_init__(self):
        _validate(self)
        bek = [self.n, self.k_c, self.k_phi]
        if any(v is not None for v in bek) and any(v is None for v in bek):
            missing = [nm for nm, v in zip(("n", "k_c", "k_phi"), bek) if v is None]
            raise ValueError(f"Soil Bekker parameters must be given together: missing {', '.join(missing)} "
                             "(give n, k_c and k_phi, or none of them for firm ground)")

    @property
    def deformable(self) -> bool:
        """True when the Bekker parameters are given (sinkage, compaction, bulldozing)."""
        return self.n is not None

    def lateral_coefficient_max(self, vehicle=None) -> float:
        """mu_max of Milićević & Blagojević (2023), eq. 19: the given one, or else the Mohr-Coulomb
        lateral capacity of both patches per unit weight on flat ground, tan(phi) + 2 A c / G (a pivot
        turn slews the whole patch sideways, mobilising c and sigma tan(phi) everywhere); without a
        vehicle, tan(phi)."""
        if self.mu_max is not None:
            return self.mu_max
        mu = _sym.tan(self.friction_angle)     # (a number, or a symbol: solvers.parametric)
        if vehicle is not None:
            mu += 2.0 * vehicle.contact_area * self.cohesion / vehicle.weight
        return mu

    @property
    def coulomb_friction(self) -> float:
        """Track-ground friction coefficient for the general theory."""
        if self.friction_coefficient is not None:
            return self.friction_coefficient
        return math.tan(self.friction_angle)
