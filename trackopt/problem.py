"""The statement of a traverse: *what* is asked, apart from *how* it is solved
(``trackopt.solvers``; rockit keeps its ``Stage``/``OCP`` apart from its transcriptions the same way).

A ``Problem`` is a frozen dataclass of frozen parts, all in SI units and radians:

* ``vehicle``, ``soil`` (``trackopt.Vehicle``, ``trackopt.Soil``), ``terrain`` (a ``trackopt.Terrain``);
* ``start`` (``Pose``: x, y in m, planar yaw in rad from +x counter-clockwise, speed in m/s) and
  ``goal`` (``Goal``: x, y; yaw and speed optional, free when None);
* ``objective`` (``Objective``: "energy", "time" or "weighted"), ``limits`` (``Limits``),
  ``solver`` (``SolverOptions``), optionally ``seed`` (``SeedOptions``, the planned seed) and
  ``model`` (``ModelOptions``: the quasi-steady model, default, or the transient 3-DOF model).

Problem files (``trackopt.load_problem``) state the same in TOML with degrees under ``_deg`` keys.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass, field

from ._validate import check_bool, check_choice, check_int, check_number
from .params import Soil, Vehicle
from .presets import as_soil, as_vehicle
from .terrain import Terrain

#: Objective types.
OBJECTIVES = ("energy", "time", "weighted")
#: Transcriptions known to ``trackopt.solvers``.
TRANSCRIPTIONS = ("collocation",)
#: Speed cap used when neither the limits nor the vehicle give one, m/s.
DEFAULT_MAX_SPEED = 10.0
#: Default |acceleration| bound, m/s^2 (a box for the NLP; traction usually binds first).
DEFAULT_MAX_ACCEL = 2.0
#: Default weight of the quasi-steady control-rate regularisation (``SolverOptions``).
RATE_REGULARISATION = 1e-9

# Accepted ranges: where trackopt gives a meaningful answer in reasonable time (measured on the
# shipped gentle climb, 2 cores; the bad-input suite in tests/bad_inputs holds a file per bound).
#: Largest |x|, |y| of a start, goal or obstacle, m (10,000 km; beyond it numpy overflows in the
#: NLP's scaling long before a route could mean anything).
MAX_COORDINATE = 1e7
#: Largest |yaw| of a start or goal pose, rad (two full turns either way: 720 deg).
MAX_YAW = 4.0 * math.pi
#: Smallest start-goal distance, m: the NLP measures positions in hundreds of metres with IPOPT's
#: tolerance 1e-7, so a goal 1e-5 m away is below what it resolves (it failed after 40 s); 1 mm
#: still solved, 1 cm keeps two orders of magnitude in hand.
MIN_GOAL_DISTANCE = 0.01
#: Deepest static sinkage of a track on the problem's Bekker soil, m (Bekker's z0 =
#: (p / (k_c / b + k_phi))^(1/n) at the mean pressure of half the weight on flat ground), as the
#: rut depth ``ModelOptions.sinkage`` accepts: the deepest preset pair is 0.52 m (``chiang`` on
#: snow). k_c = k_phi = 0 made every force NaN (``steady_state``: F and the traction margin nan)
#: and 1e-300 too; k_phi = 0 on dry_sand_bekker sinks Tang's vehicle 17 m (answered "infeasible").
MAX_STATIC_SINKAGE = 1.0


def goal_apart_from_start(start_xy, goal_xy) -> tuple[float, float]:
    """The goal position of a closed route (a loop that ends where it starts, a fixed path whose
    goal only carries its end speed): moved 2 ``MIN_GOAL_DISTANCE`` east when it lies closer than
    ``MIN_GOAL_DISTANCE`` to the start, which a ``Problem`` refuses; otherwise unchanged, m."""
    gx, gy = float(goal_xy[0]), float(goal_xy[1])
    if math.hypot(gx - start_xy[0], gy - start_xy[1]) < MIN_GOAL_DISTANCE:
        gx += 2 * MIN_GOAL_DISTANCE
    return gx, gy
#: Smallest speed cap, m/s: ten times the width over which the models smooth a track's direction
#: of motion (1 mm/s); at 1e-9 m/s IPOPT failed, at 1e-4 m/s the energy was already 0.7 % off.
MIN_SPEED_CAP = 0.01
#: Largest speed cap, m/s (360 km/h, five times the fastest tracked vehicles): the gentle climb
#: solved at 100 m/s, IPOPT reported it infeasible at 1000 m/s, and 1e300 m/s gave NaN in the NLP.
MAX_SPEED_CAP = 100.0   # = trackopt.params.MAX_SPEED, the bound of vehicle.max_speed
#: Largest |acceleration| bound, m/s^2 (10 g, ten times what traction can give): the gentle climb
#: solved up to 1e6, but 1e300 m/s^2 ran 37 s of CPU to Error_In_Step_Computation.
MAX_ACCEL_CAP = 100.0
#: Largest ``time_weight``, W (a second worth a TW-second of energy): the gentle climb solved up to
#: 1e15 W (the same optimum from 1e8 W on); at 1e300 W the objective was NaN and IPOPT ran on.
MAX_TIME_WEIGHT = 1e12
#: Curvature caps, 1/m: at most 100 (a turn radius of 1 cm, ``trackopt forces``' smallest), at
#: least 1e-6 (radius 1000 km: straight driving). The gentle climb solved at both; at 1e300 1/m
#: the NLP's Jacobian held NaN (Invalid_Number_Detected), at 1e-300 1/m the straight climb
#: "failed" (Restoration_Failed after 12.7 s).
MAX_CURVATURE_CAP = 100.0
MIN_CURVATURE_CAP = 1e-6
#: Smallest drive efficiency: 1 % (no drivetrain converts less); the gentle climb solved at 1e-6
#: (energy 1e6 times larger), at 1e-300 IPOPT ran on past 20 s of CPU.
MIN_DRIVE_EFFICIENCY = 0.01
#: Most collocation intervals: 1000 solved the gentle climb in 22 s, 2000 in 101 s.
MAX_INTERVALS = 2000
#: Most starts of a multi-start solve (``SolverOptions.starts``): ``multistart.start_guesses``
#: has 10 distinct guesses; 16 leaves room and bounds the CPU of a mistyped count.
MAX_STARTS = 16
#: Most circular obstacles: each adds a constraint at every collocation point (100 obstacles at
#: 100 intervals took 96 s).
MAX_OBSTACLES = 100
#: Longest planning time of an OMPL seed, s (RRT* uses all of it on an open plane).
MAX_SEED_TIME = 60.0


def _num(owner, name, value, lo=None, hi=None, *, lo_open=False, hi_open=False, optional=False):
    """Check one number of a problem part; returns it as float (or None when optional)."""
    return check_number(f"{owner}.{name}", value, lo, hi, lo_open=lo_open, hi_open=hi_open,
                        optional=optional)


def _set(obj, name, value):
    object.__setattr__(obj, name, value)


@dataclass(frozen=True)
class Pose:
    """Start state: position (m), planar yaw (rad from +x, counter-clockwise) and speed (m/s, >= 0)."""

    x: float
    y: float
    yaw: float
    speed: float = 0.0

    def __post_init__(self):
        for n in ("x", "y"):
            _set(self, n, _num("start", n, getattr(self, n), -MAX_COORDINATE, MAX_COORDINATE))
        _set(self, "yaw", _num("start", "yaw", self.yaw, -MAX_YAW, MAX_YAW))
        _set(self, "speed", _num("start", "speed", self.speed, 0.0))


@dataclass(frozen=True)
class Goal:
    """Goal: position (m); planar yaw (rad) and speed (m/s) are free when None."""

    x: float
    y: float
    yaw: float | None = None
    speed: float | None = None

    def __post_init__(self):
        _set(self, "x", _num("goal", "x", self.x, -MAX_COORDINATE, MAX_COORDINATE))
        _set(self, "y", _num("goal", "y", self.y, -MAX_COORDINATE, MAX_COORDINATE))
        _set(self, "yaw", _num("goal", "yaw", self.yaw, -MAX_YAW, MAX_YAW, optional=True))
        _set(self, "speed", _num("goal", "speed", self.speed, 0.0, optional=True))


@dataclass(frozen=True)
class Objective:
    """What is minimised.

    * ``"energy"``: E = ∫ sum_sides [max(P, 0) / drive_efficiency - regen_efficiency max(-P, 0)] dt
      J, with the sprocket powers P of the quasi-steady model. When ``power_sharing``
      is true the two sides share one electrical bus (a double-differential or an electric drive):
      the positive part is taken of P_left + P_right, so one track's braking feeds the other.
    * ``"time"``: the duration T, s (free final time).
    * ``"weighted"``: E + time_weight * T, J (``time_weight`` in W: what one second is worth).
    """

    type: str = "energy"
    drive_efficiency: float = 1.0
    regen_efficiency: float = 0.0
    power_sharing: bool = False
    time_weight: float = 0.0

    def __post_init__(self):
        if self.type not in OBJECTIVES:
            raise ValueError(f"objective.type = {self.type!r} is not known (accepted: "
                             f"{', '.join(repr(o) for o in OBJECTIVES)})")
        _set(self, "drive_efficiency", _num("objective", "drive_efficiency", self.drive_efficiency,
                                            MIN_DRIVE_EFFICIENCY, 1.0))
        _set(self, "regen_efficiency", _num("objective", "regen_efficiency", self.regen_efficiency,
                                            0.0, 1.0))
        _set(self, "time_weight", _num("objective", "time_weight", self.time_weight, 0.0,
                                       MAX_TIME_WEIGHT))
        check_bool("objective.power_sharing", self.power_sharing)
        if self.type == "weighted" and self.time_weight <= 0.0:
            raise ValueError("objective.time_weight must be > 0 W for type = \"weighted\"")

    def value(self, energy: float, duration: float) -> float:
        """The objective of a trajectory of this ``energy`` (J) and ``duration`` (s): J for
        ``energy``, s for ``time``, J + ``time_weight`` * s for ``weighted``."""
        if self.type == "time":
            return float(duration)
        if self.type == "weighted":
            return float(energy) + self.time_weight * float(duration)
        return float(energy)


@dataclass(frozen=True)
class Corridor:
    """Planar box the whole path must stay inside, m."""

    x_min: float = -math.inf
    x_max: float = math.inf
    y_min: float = -math.inf
    y_max: float = math.inf

    def __post_init__(self):
        for n in ("x_min", "x_max", "y_min", "y_max"):
            v = getattr(self, n)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v):
                raise ValueError(f"limits.corridor.{n} must be a number (m), got {v!r}")
            _set(self, n, float(v))
        if not (self.x_min < self.x_max and self.y_min < self.y_max):
            raise ValueError("limits.corridor: need x_min < x_max and y_min < y_max (m)")

    def contains(self, x, y) -> bool:
        return self.x_min <= x <= self.x_max and self.y_min <= y <= self.y_max


@dataclass(frozen=True)
class Obstacle:
    """A circular keep-out zone for the CG: centre (m) and radius (m, > 0)."""

    x: float
    y: float
    radius: float

    def __post_init__(self):
        _set(self, "x", _num("limits.obstacles", "x", self.x, -MAX_COORDINATE, MAX_COORDINATE))
        _set(self, "y", _num("limits.obstacles", "y", self.y, -MAX_COORDINATE, MAX_COORDINATE))
        _set(self, "radius", _num("limits.obstacles", "radius", self.radius, 0.0, MAX_COORDINATE,
                                  lo_open=True))

    def contains(self, x, y) -> bool:
        return (x - self.x) ** 2 + (y - self.y) ** 2 < self.radius ** 2


@dataclass(frozen=True)
class Limits:
    """Traversability and drive limits, enforced at every collocation point.

    traction_margin : -, (0, 1]; each track's |F| <= traction_margin * Fmax (traction and braking).
        A margin below 1 also keeps the sprocket power finite (slip -> 100 % at F = Fmax).
    max_speed : m/s; None: the vehicle's top speed, else ``DEFAULT_MAX_SPEED``.
    max_power : W, total sprocket power P_left + P_right; None: the vehicle's, else unlimited.
    max_curvature : 1/m, |kappa|; None: 1/B (the turn radius at least the tread).
    max_accel : m/s^2, |a| along the path.
    side_slide_margin, rollover_margin : -, required margins (fractions of G cos(alpha) / G), >= 0.
    max_heading_step : rad or None (default), an optional bound on the yaw change over one
        collocation interval. A discretisation device, not a physical limit: a bound per
        interval makes the feasible set, hence the optimum, depend on the number of intervals
        (a 15-degree bound, the former default, bound the minimum-time climb on every grid:
        452 s at 50 intervals where 389 s is feasible). By default nothing bounds it: the yaw
        rate is bounded by the curvature and speed caps, and a turn that jumps across infeasible
        headings between samples is caught by the 5x finer re-check of every limit, which
        re-solves on twice the intervals (``SolverOptions.refine``).
    corridor : ``Corridor`` or None; obstacles : tuple of ``Obstacle``.
    """

    traction_margin: float = 1.0
    max_speed: float | None = None
    max_power: float | None = None
    max_curvature: float | None = None
    max_accel: float = DEFAULT_MAX_ACCEL
    side_slide_margin: float = 0.0
    rollover_margin: float = 0.0
    max_heading_step: float | None = None
    corridor: Corridor | None = None
    obstacles: tuple = ()

    def __post_init__(self):
        _set(self, "traction_margin", _num("limits", "traction_margin", self.traction_margin, 0.0, 1.0,
                                           lo_open=True))
        _set(self, "max_speed", _num("limits", "max_speed", self.max_speed, MIN_SPEED_CAP,
                                     MAX_SPEED_CAP, optional=True))
        _set(self, "max_power", _num("limits", "max_power", self.max_power, 0.0, lo_open=True,
                                     optional=True))
        _set(self, "max_curvature", _num("limits", "max_curvature", self.max_curvature, MIN_CURVATURE_CAP,
                                         MAX_CURVATURE_CAP, optional=True))
        _set(self, "max_accel", _num("limits", "max_accel", self.max_accel, 0.0, MAX_ACCEL_CAP,
                                     lo_open=True))
        _set(self, "side_slide_margin", _num("limits", "side_slide_margin", self.side_slide_margin,
                                             0.0, 1.0))
        _set(self, "rollover_margin", _num("limits", "rollover_margin", self.rollover_margin, 0.0, 0.5))
        _set(self, "max_heading_step", _num("limits", "max_heading_step", self.max_heading_step, 0.0,
                                            math.pi, lo_open=True, optional=True))
        if self.corridor is not None and not isinstance(self.corridor, Corridor):
            raise ValueError("limits.corridor must be a Corridor")
        obs = tuple(self.obstacles)
        if not all(isinstance(o, Obstacle) for o in obs):
            raise ValueError("limits.obstacles must be Obstacle objects")
        if len(obs) > MAX_OBSTACLES:
            raise ValueError(f"limits.obstacles: {len(obs)} obstacles is out of range; accepted: at "
                             f"most {MAX_OBSTACLES} (each adds a constraint at every collocation "
                             "point)")
        _set(self, "obstacles", obs)

    def speed_cap(self, vehicle: Vehicle) -> float:
        """The speed bound in force, m/s."""
        caps = [v for v in (self.max_speed, vehicle.max_speed) if v is not None]
        return min(caps) if caps else DEFAULT_MAX_SPEED

    def power_cap(self, vehicle: Vehicle) -> float | None:
        """The total sprocket power bound in force, W (None: unlimited)."""
        caps = [v for v in (self.max_power, vehicle.max_power) if v is not None]
        return min(caps) if caps else None

    def curvature_cap(self, vehicle: Vehicle) -> float:
        """The |curvature| bound in force, 1/m."""
        return self.max_curvature if self.max_curvature is not None else 1.0 / vehicle.tread


#: First stages of a quasi-steady energy solve (``SolverOptions.homotopy``).
HOMOTOPIES = ("auto", "time", "none")


@dataclass(frozen=True)
class SolverOptions:
    """How the transcription is set up (see ``trackopt.solvers.collocation``).

    intervals : number of collocation intervals N (2..``MAX_INTERVALS``); transcription : "collocation";
    degree : collocation points per interval (1..5, Radau; None, the default: the engine's own,
    ``collocation.DEFAULT_DEGREE`` quasi-steady, ``transient.transcription.DEFAULT_DEGREE``
    transient); max_iter : IPOPT iteration cap;
    tol : IPOPT tolerance; verbose : print IPOPT's log; time_regularisation and
    smoothness : weights of the small regularising terms (see the collocation module;
    ``smoothness`` is the transient transcription's); rate_regularisation : weight of the
    quasi-steady transcription's control-rate term (``trackopt.solvers.collocation``);
    refine : how many times a solution that the 5x re-check finds breaking a limit between the
    collocation points is re-solved on twice as many intervals, warm-started from itself (0..4;
    quasi-steady transcription); restart : how many times a solve that stops at ``max_iter`` is
    restarted from its last iterate on the same grid (0..3; quasi-steady transcription; see
    ``Collocation.solve``); starts : how many initial guesses a quasi-steady solve tries, keeping
    the best optimum (1..16; ``trackopt.solvers.multistart``), or "auto": as many as
    ``multistart.auto_starts`` decides from the problem (1 on a traverse, more on a turn);
    workers : how many processes
    those starts run in (0, the default: one per core, at most ``starts``; 1: one after the
    other; 0..64); homotopy : "time" solves an energy or weighted problem first for minimum
    time and starts it from that solution (with a yaw bound per interval on both, released for
    the last solve, when ``Limits.max_heading_step`` is not set: ``collocation.guided_problem``),
    "none" starts it from the guess, "auto" (default): "time" on analytic terrain, "none" on a
    DEM (``Collocation.solve``).
    """

    intervals: int = 100
    transcription: str = "collocation"
    degree: int | None = None
    max_iter: int = 1000
    tol: float = 1e-7
    verbose: bool = False
    time_regularisation: float = 1e-4
    smoothness: float = 1e-5
    rate_regularisation: float = RATE_REGULARISATION
    refine: int = 2
    restart: int = 1
    starts: int | str = 1
    workers: int = 0
    homotopy: str = "auto"

    def __post_init__(self):
        for n, lo, hi in (("intervals", 2, MAX_INTERVALS), ("degree", 1, 5), ("max_iter", 1, 100000),
                          ("refine", 0, 4), ("restart", 0, 3), ("workers", 0, 64)):
            _set(self, n, check_int(f"solver.{n}", getattr(self, n), lo, hi,
                                    optional=n == "degree"))
        if self.starts != "auto":
            if isinstance(self.starts, str) or not isinstance(self.starts, numbers.Integral) \
                    or isinstance(self.starts, bool):
                raise ValueError(f"solver.starts must be an integer in [1, {MAX_STARTS}] or "
                                 f"\"auto\", got {self.starts!r}")
            _set(self, "starts", check_int("solver.starts", self.starts, 1, MAX_STARTS))
        check_choice("solver.transcription", self.transcription, TRANSCRIPTIONS)
        check_choice("solver.homotopy", self.homotopy, HOMOTOPIES)
        _set(self, "tol", _num("solver", "tol", self.tol, 0.0, 1.0, lo_open=True))
        _set(self, "time_regularisation", _num("solver", "time_regularisation",
                                               self.time_regularisation, 0.0, 1.0))
        _set(self, "smoothness", _num("solver", "smoothness", self.smoothness, 0.0, 1.0))
        _set(self, "rate_regularisation", _num("solver", "rate_regularisation",
                                               self.rate_regularisation, 0.0, 1.0))
        check_bool("solver.verbose", self.verbose)


#: Dynamics models of the OCP (``ModelOptions.type``).
MODEL_TYPES = ("quasi_steady", "transient")
#: Lateral-resistance models (``ModelOptions.lateral``; ``trackopt.models.lateral``).
LATERAL_MODELS = ("empirical", "side_bulldozing")


def _no_effect(key, value, lateral) -> str:
    """The error of a side-bulldozing key given with another lateral model."""
    return (f"model.{key} = {value!r} has no effect with model.lateral = {lateral!r}: it is a "
            f"parameter of model.lateral = 'side_bulldozing' (set that, or remove model.{key})")


@dataclass(frozen=True)
class ModelOptions:
    """Which dynamics the OCP uses.

    type : "quasi_steady" (default; ``trackopt.solvers.collocation``) or "transient" (the 3-DOF
        model with sprocket speeds as states; ``trackopt.solvers.transient_collocation``).
    pressure : normal-pressure distribution of the transient model (``pressure_from_spec``:
        "trapezoid", "uniform", "trapezoid:K2", "dual:K").
    quadrature : Gauss-Legendre nodes per patch panel (along, across) of the transient model;
        None: the OCP's measured choice (``trackopt.solvers.transient_collocation.OCP_NODES``).
    load_iterations : corrections of the load-transfer accelerations (transient model).
    max_slip : -, (0, 1); the transient OCP bounds each track's slip |1 - u_t/(r omega_s)| by it.
    lateral : the lateral resistance, "empirical" (default; Milicevic & Blagojevic (2023), eq. 19)
        or "side_bulldozing" (``trackopt.models.lateral.SideBulldozing``: the sides of tracks sunk
        to ``sinkage`` push soil sideways in a turn; either model type): the ``Problem`` then
        solves with the soil of ``SideBulldozing.problem_soil``.
    sinkage : m, [0, 1]; the rut depth z of "side_bulldozing" (required by it; given with another
        lateral model it would have no effect, and is refused as a key of another terrain type is).
    unit_weight : N/m^3, (0, 1e5]; the soil's unit weight gamma of "side_bulldozing" (a problem
        file that gives it with another lateral model is refused the same way).
    """

    type: str = "quasi_steady"
    pressure: str = "trapezoid"
    quadrature: tuple | None = None
    load_iterations: int = 1
    max_slip: float = 0.9
    lateral: str = "empirical"
    sinkage: float | None = None
    unit_weight: float = 17.0e3

    def __post_init__(self):
        if self.type not in MODEL_TYPES:
            raise ValueError(f"model.type = {self.type!r} is not known (accepted: "
                             f"{', '.join(repr(m) for m in MODEL_TYPES)})")
        from .models.pressure import pressure_from_spec

        try:
            pressure_from_spec(self.pressure)
        except ValueError as exc:
            raise ValueError(f"model.{exc}") from None
        if self.quadrature is None:
            q = None
        elif not isinstance(self.quadrature, (list, tuple)) or len(self.quadrature) != 2 or \
                not all(isinstance(n, int) and not isinstance(n, bool) and 1 <= n <= 50
                        for n in self.quadrature):
            raise ValueError(f"model.quadrature = {self.quadrature!r}; accepted: two integers in "
                             "[1, 50] (Gauss nodes per panel along and across the track)")
        else:
            q = tuple(self.quadrature)
        _set(self, "quadrature", q)
        v = self.load_iterations
        if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 3:
            raise ValueError(f"model.load_iterations = {v!r}; accepted: an integer in [0, 3]")
        _set(self, "max_slip", _num("model", "max_slip", self.max_slip, 0.0, 1.0, lo_open=True,
                                    hi_open=True))
        check_choice("model.lateral", self.lateral, LATERAL_MODELS)
        _set(self, "sinkage", _num("model", "sinkage", self.sinkage, 0.0, 1.0, optional=True))
        _set(self, "unit_weight", _num("model", "unit_weight", self.unit_weight, 0.0, 1e5,
                                       lo_open=True))
        if self.lateral == "side_bulldozing" and self.sinkage is None:
            raise ValueError("model.sinkage is missing (required by model.lateral = "
                             "'side_bulldozing': the rut depth, m)")
        if self.lateral != "side_bulldozing" and self.sinkage is not None:
            # silently ignored, a rut depth given for the empirical model looked like it was used
            raise ValueError(_no_effect("sinkage", self.sinkage, self.lateral))

    def lateral_model(self):
        """The ``SideBulldozing`` of ``lateral = "side_bulldozing"``, else None."""
        if self.lateral != "side_bulldozing":
            return None
        from .models.lateral import SideBulldozing

        return SideBulldozing(sinkage=self.sinkage, unit_weight=self.unit_weight)


#: Planners accepted by the [seed] table (run by ``trackopt.planners`` when it exists).
#: (the keys of ``trackopt.planners.PLANNERS``; a test keeps the two lists equal)
SEED_PLANNERS = ("lattice", "rrtstar", "informedrrtstar", "bitstar", "prmstar", "rrtconnect",
                 "sorrtstar", "fmt", "bfmt", "aorrtc", "prm", "rrt")


def seed_label(planner: str) -> str:
    """How results, plots and the CLI name a seed: "lattice seed" or "OMPL <planner> seed"."""
    if planner == "lattice":
        return "lattice seed"
    return f"OMPL {'RRT*' if planner == 'rrtstar' else planner} seed"


@dataclass(frozen=True)
class SeedOptions:
    """Request for a planned initial guess: planner name, planning time (s) and RNG seed.

    ``planner = "lattice"`` (the default) is the deterministic lattice search of the planning cost
    (``trackopt.planners.lattice``; ``time`` and ``rng_seed`` unused); the others are OMPL
    planners run for ``time`` s worth of iterations from ``rng_seed``. On the 20 Jacksboro
    benchmark pairs the lattice-seeded solve succeeded on 19 (RRT* 18, straight line 16), in a
    median 36 s of plan + solve (RRT* 49 s, straight 82 s) (``benchmarks/bench_planner.py``)."""

    planner: str = "lattice"
    time: float = 1.0
    rng_seed: int = 0

    def __post_init__(self):
        if not isinstance(self.planner, str) or self.planner.lower() not in SEED_PLANNERS:
            raise ValueError(f"seed.planner = {self.planner!r} is not known (accepted: "
                             f"{', '.join(SEED_PLANNERS)})")
        _set(self, "planner", self.planner.lower())
        _set(self, "time", _num("seed", "time", self.time, 0.0, MAX_SEED_TIME, lo_open=True))
        check_int("seed.rng_seed", self.rng_seed, 0)


def _check_sinkage(vehicle, soil) -> None:
    """Refuse a Bekker soil the vehicle sinks into deeper than ``MAX_STATIC_SINKAGE`` (or
    without end: k_c / b + k_phi = 0)."""
    if not soil.deformable:
        return
    b, w = vehicle.track_width, 0.5 * vehicle.weight
    p = w / (vehicle.contact_length * b)
    k = soil.k_c / b + soil.k_phi
    # z0 = (p / k)^(1/n) in logarithms: neither 0 nor overflow to divide by (a tiny k)
    log_z0 = (math.log(p) - math.log(k)) / soil.n if k > 0 else math.inf
    if log_z0 > math.log(MAX_STATIC_SINKAGE):
        z0 = f"{math.exp(log_z0):.3g} m deep" if log_z0 < 700 else "without end"
        raise ValueError(f"soil: n = {soil.n:g}, k_c = {soil.k_c:g}, k_phi = {soil.k_phi:g} sink the "
                         f"vehicle's tracks (mean pressure {p / 1e3:.3g} kPa) {z0}; accepted: a "
                         f"static sinkage up to {MAX_STATIC_SINKAGE:g} m (a stiffer soil, larger "
                         f"k_c / track_width + k_phi)")


@dataclass(frozen=True)
class Problem:
    """A traverse: vehicle on soil over a terrain from ``start`` to ``goal``, minimising
    ``objective`` under ``limits``. Solve it with ``trackopt.solve(problem)``."""

    vehicle: Vehicle
    soil: Soil
    terrain: Terrain
    start: Pose
    goal: Goal
    objective: Objective = field(default_factory=Objective)
    limits: Limits = field(default_factory=Limits)
    solver: SolverOptions = field(default_factory=SolverOptions)
    seed: SeedOptions | None = None
    model: ModelOptions = field(default_factory=ModelOptions)
    name: str = field(default="problem", compare=False)
    description: str = field(default="", compare=False)

    def __post_init__(self):
        _set(self, "vehicle", as_vehicle(self.vehicle, "Problem.vehicle"))
        _set(self, "soil", as_soil(self.soil, "Problem.soil"))
        if isinstance(self.model, ModelOptions) and isinstance(self.soil, Soil):
            # the lateral model the options select, applied to the soil every solver reads; a
            # copy made by ``replace`` carries an applied soil already, which is derived again
            # from the soil it was made of (``LateralSoil.base``): other options, sinkage or
            # vehicle then apply to that, and lateral = "empirical" restores it
            soil = getattr(self.soil, "base", None) or self.soil
            lateral = self.model.lateral_model()
            _set(self, "soil", soil if lateral is None else lateral.problem_soil(self.vehicle, soil))
        for n, cls in (("vehicle", Vehicle), ("soil", Soil), ("terrain", Terrain), ("start", Pose),
                       ("goal", Goal), ("objective", Objective), ("limits", Limits),
                       ("solver", SolverOptions), ("model", ModelOptions)):
            if not isinstance(getattr(self, n), cls):
                raise ValueError(f"Problem.{n} must be a {cls.__name__}, got "
                                 f"{type(getattr(self, n)).__name__}")
        if self.seed is not None and not isinstance(self.seed, SeedOptions):
            raise ValueError("Problem.seed must be a SeedOptions or None")
        _check_sinkage(self.vehicle, self.soil)
        gap = math.hypot(self.goal.x - self.start.x, self.goal.y - self.start.y)
        if gap < MIN_GOAL_DISTANCE:
            raise ValueError(f"goal: (x, y) coincides with the start or lies {gap:.3g} m from it; "
                             f"accepted: at least {MIN_GOAL_DISTANCE:g} m away")
        if self.start.speed > self.limits.speed_cap(self.vehicle):
            raise ValueError(f"start.speed = {self.start.speed:g} m/s exceeds the speed limit "
                             f"{self.limits.speed_cap(self.vehicle):g} m/s")
        if self.goal.speed is not None and self.goal.speed > self.limits.speed_cap(self.vehicle):
            raise ValueError(f"goal.speed = {self.goal.speed:g} m/s exceeds the speed limit "
                             f"{self.limits.speed_cap(self.vehicle):g} m/s")
        c = self.limits.corridor
        for n, p in (("start", self.start), ("goal", self.goal)):
            if c is not None and not c.contains(p.x, p.y):
                raise ValueError(f"{n}: ({p.x:g}, {p.y:g}) m lies outside limits.corridor")
            for o in self.limits.obstacles:
                if o.contains(p.x, p.y):
                    raise ValueError(f"{n}: ({p.x:g}, {p.y:g}) m lies inside the obstacle at "
                                     f"({o.x:g}, {o.y:g}) m of radius {o.radius:g} m")
            if not self.terrain.contains(p.x, p.y):
                raise ValueError(f"{n}: ({p.x:g}, {p.y:g}) m lies outside the terrain")

    def replace(self, **changes) -> "Problem":
        """A copy with some parts changed, e.g. ``p.replace(objective=Objective("time"))``."""
        _check_keywords("Problem.replace", changes, self)
        return dataclasses.replace(self, **changes)

    def with_options(self, **solver_changes) -> "Problem":
        """A copy with some solver options changed, e.g. ``p.with_options(intervals=50)``."""
        _check_keywords("Problem.with_options", solver_changes, self.solver)
        return self.replace(solver=dataclasses.replace(self.solver, **solver_changes))


def _check_keywords(what, changes, obj):
    """A misspelt keyword of ``replace``/``with_options`` is one ``ValueError`` naming the valid
    ones (and the closest), instead of dataclasses' ``TypeError``."""
    import difflib

    valid = [f.name for f in dataclasses.fields(obj) if f.init]
    for key in changes:
        if key not in valid:
            close = difflib.get_close_matches(key, valid, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ValueError(f"{what}: unknown option {key!r}{hint} (valid: {', '.join(valid)})")
