"""Radau direct collocation of the traverse OCP with the transient 3-DOF dynamics.

``TransientCollocation(intervals=..., degree=...)`` is the transcription ``trackopt.solve`` picks
for a problem whose ``[model]`` table says ``type = "transient"``; the problem is the same
``Problem`` as for the quasi-steady OCP, only the dynamics and the limits change (``model``).
Its fields are the tuning of the transcription (Hessian, derivatives, warm start, the
steady-turn check), each with its measured default.

Radau collocation of degree d with the tables, the NLP builder and the position scale of the
quasi-steady transcription (``trackopt.solvers.collocation``). Every limit holds at every
collocation point and at the start node (Radau's last point of each interval is the next
interval's start node: its limits hold there too); the yaw change per interval is bounded by
``limits.max_heading_step`` when it is set (off by default: ``Limits``); the result is re-checked
on a 5x finer grid (``result``). Free
final time T; the controls (rim accelerations) constant over each interval.

The start is a steady state: (x, y, yaw), u = start.speed and omega = 0; v and the sprocket
speeds free but the accelerations u', v', omega' zero there (the sprocket speeds and the crab
angle that hold the start come out of the NLP). At the goal, (x, y) and, when given, yaw and
u = goal.speed.

Objectives as in the quasi-steady OCP: energy of the sprocket powers P = thrust * r omega_s with
the exact slacks S >= P, S >= 0 at every collocation point, integrated with the Radau
quadrature; time; weighted. The same small ``time_regularisation`` and ``smoothness`` (on the rim
accelerations) terms.

Before anything else, a turn on a plane is checked against the tightest steady turns the
transient model can hold at each heading (``turn_envelope``: no quasi-steady solve needed);
then the quasi-steady optimum (``warm_start``) is checked for steady turns the transient model
cannot hold (``steady_check``): such a problem is answered "infeasible" in seconds, with what
the check proves.

Where the two models differ (measured with ``steady_states``, see tests/test_transient_ocp.py):
on Tang's sand the steering couples agree within 4 % (flat) and 8 % (fall line of 10 deg) for
radii of 30-500 m; across a slope the transient model needs a thrust couple to drive straight
(the lateral shear grows towards the rear of the patch and turns the nose downhill: 0.044 G at
1 m/s across 5 degrees), which the quasi-steady model lacks; on heavy clay its steering couple
saturates at small yaw rates (0.4 G at R = 300 m, 1.1 G at 30 m, against 0.04 G and 0.26 G on
Tang's sand) and on dry sand it is 2-4x the quasi-steady one.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from ..ipopt_run import _NLP, run_ipopt
from ..transcription import (OBSTACLE_INFLATION, add_collocation_equations, add_energy_slacks,
                             add_obstacle_steps, objective_expression, position_box)
from ..radau import radau_tables
from .. import compiled as compiled_mod
from . import hessian as hessian_mod
from . import mapped as mapped_mod
from .hessian import lagrangian_hessian, point_hessian
from .mapped import mapped_point, point_jacobian
from .model import model_nodes, point_function, scales
from .result import build_transient_result, evaluate_transient
from .steady_check import check_steady_turns
from .turn_envelope import check_turn_envelope
from .warm_start import quasi_steady_warm_start, states_from_quasi_steady

#: Radau points per interval when neither ``TransientCollocation.degree`` nor the problem's
#: ``solver.degree`` says (the quasi-steady engine has its own, ``collocation.DEFAULT_DEGREE``).
DEFAULT_DEGREE = 3
#: IPOPT return statuses after which an L-BFGS solve is restarted with the exact Hessian.
FALLBACK_STATUSES = ("Maximum_Iterations_Exceeded", "Restoration_Failed",
                     "Error_In_Step_Computation")
#: MUMPS's fill-reducing ordering of the KKT matrix (IPOPT ``mumps_pivot_order``): 0 = AMD.
#: MUMPS's automatic choice (7) costs a third more per iteration on these KKT systems (each
#: point's nine limit rows and eight collocation rows, 3400 variables and 6900 constraints for
#: the U-turn at 100 intervals). Measured in pairs, solve CPU: the U-turn (L-BFGS) 3.78-4.06 s
#: in 76 iterations -> 2.14-2.21 s in 64; the Tang's-sand turn (exact) 10.6 s in 244 -> 7.5 s in
#: 216; the heavy-clay turn (exact) 15.9 s in 327 -> 10.0 s in 241, the same optimum; AMF (2)
#: 2.3-2.4 s and 11.3 s. (The quasi-steady warm start gains nothing: 1.2 s either way.)
MUMPS_PIVOT_ORDER = 0
#: MUMPS's ordering for the L-BFGS solves (the minimum-time class): 6 = QAMD (AMD with
#: quasi-dense rows detected). Measured against AMD, the U-turn at 100 intervals (two pairs,
#: warm cache): 59 -> 52 iterations, IPOPT's linear algebra (PDSystemSolverTotal) 2.06-2.18 ->
#: 1.37-1.59 s CPU, the whole call 5.37-5.65 -> 4.56-4.93 s CPU, T the same to 1e-4 s; PORD
#: (4) and METIS (5) as AMD or slower (58 iterations, 3.4-3.9 s against AMD's 3.2 in that
#: run). Held-out (``bench_transient_ocp.py --tables 4 --seed 1 --n 6``, problems 0, 1, 2, 4,
#: 5, warm cache): iterations 180 / 85 / 223 / 143 / 37 -> 183 / 79 / 218 / 157 / 36, IPOPT CPU
#: 14.9 / 6.6 / 8.3 / 11.3 / 2.7 -> 13.5 / 2.9 / 9.4 / 10.7 / 2.7 s (43.7 -> 39.2), T within
#: 1e-3 s (heldout_s1_1 6.9327 -> 6.9337, heldout_s1_4 11.1784 -> 11.1792). The exact Hessian's
#: solves (energy) keep AMD: not measured with QAMD.
LBFGS_PIVOT_ORDER = 6
# Measured for the minimum-time class (L-BFGS), not adopted: the iteration count of these solves
# moves by +-30 % with any small change of the start or of the linear algebra, so each option was
# judged on the U-turn (100 intervals, 59 iterations, 4.2-4.7 s IPOPT CPU, the same warm start)
# and on held-out problems (``bench_transient_ocp.py --tables 4 --seed 1``, problems 0, 2, 4, 5:
# 180, 223, 143, 37 iterations). mumps_scaling = 0: 10-15 % cheaper iterations, the U-turn
# 75 -> 72 iterations (before the node rows went), held-out 122, 590 (L-BFGS stalled: the exact
# restart), 160, 36. mu_oracle = probing: the U-turn 75 -> 49, held-out 151, 576 (stalled), 175,
# 59 against 161, 227, 187, 63. limited_memory_max_history 3 / 4 / 10 / 20 (default 6): 60 / 62 /
# 79 / 78 iterations, no cheaper; SR1 updates: 112. limited_memory_initialization = scalar2: no
# convergence in 1000. The quasi-steady warm start on N / 4 intervals: a slower local optimum
# (T 32 s instead of 8 s) and 134 transient iterations; N / 3: 242 quasi-steady iterations; its
# tolerance 1e-4 to 1e-6: 138-143 quasi-steady iterations instead of 146, the transient 77, 69, 50;
# degree 2: 298 quasi-steady iterations. IPOPT with L-BFGS updates the barrier adaptively by default (the
# quality-function oracle): mu_init and mu_strategy = adaptive change nothing (59 iterations,
# measured); mu_strategy = monotone is the slower alternative (mu = 0.1 held over 33 iterations
# while the objective rose from 1 to 8). linear_solver = spral (in this IPOPT build): 52
# iterations at 120 instead of 85 ms (IPOPT CPU 6.3-6.5 s); limited_memory_aug_solver =
# extended: 66 iterations at 49 ms (with history 3: 99).
#: IPOPT options of the quasi-steady warm start of a minimum-time problem (``warm_ipopt``).
#: Measured, not adopted: mu_strategy = adaptive, the U-turn's quasi-steady solve 146 -> 119
#: iterations and its transient solve 59 -> 42, but held-out (``bench_transient_ocp.py --tables
#: 4 --seed 1 --n 6 --variant 'a={"warm_ipopt": {"mu_strategy": "adaptive"}}'``) problems 0, 1,
#: 2, 4, 5: 180 -> 134, 85 -> 100, 223 -> 584 (L-BFGS stalled: the exact restart), 143 -> 203,
#: 37 -> 59 iterations. mu_init 1e-3 / 1e-2: the quasi-steady solve 162 / 225 iterations,
#: the transient 77 / 45; the acceptable-point stop of ``collocation.TIME_STAGE_IPOPT``: 146.
WARM_IPOPT: dict = {}
#: Range of IPOPT's objective scaling factor (``objective_scaling``).
OBJ_SCALING_RANGE = (1e-2, 1e4)
HESSIANS = ("auto", "limited-memory", "exact")
MAP_MODES = ("serial", "thread")


def _sample(states, tq):
    """Linear interpolation of the guess states at physical times tq."""
    t = states["t"]
    return {k: np.interp(tq, t, np.asarray(v, float) + 0.0 * t) for k, v in states.items() if k != "t"}


def objective_scaling(J, w, w0) -> float:
    """IPOPT ``obj_scaling_factor`` that makes the objective about one at the warm start.

    The energy objective per G * 100 m is ~1e-3 to 1e-1 (85 kJ of a 20 t vehicle: 0.004), tiny
    beside constraint residuals of order one: L-BFGS then needed > 1000 iterations on the
    lane changes (measured: the flat lane change at 20 intervals converges in 63 iterations
    with the factor, none in 1000 without; the same optimum as the exact Hessian to 3e-4). A
    uniform factor keeps the documented relative weights of the regularising terms."""
    J0 = abs(float(ca.Function("J0", [w], [J])(w0)))
    lo, hi = OBJ_SCALING_RANGE
    return float(min(max(1.0 / max(J0, 1e-12), lo), hi))


@dataclass(frozen=True)
class TransientCollocation:
    """Radau direct collocation of the transient OCP (module docstring).

    ``intervals`` and ``degree`` default to the problem's solver options; ``ipopt`` adds or
    overrides IPOPT options; ``warm_start`` solves the quasi-steady OCP first (on
    ``warm_intervals`` intervals, default ``warm_intervals_for``) and starts from it; ``expand``
    builds the NLP as one SX graph (4x faster Jacobians but 1.5 GB and 23 s of build at 20
    intervals: off; the MX graph maps the one SX point Function over the points).

    Tuning (measured defaults):

    * ``hessian``: IPOPT's Hessian, "limited-memory" (L-BFGS), "exact" or "auto": the measured
      choice per problem class, L-BFGS for minimum time, exact for energy and weighted
      objectives. Minimum time (the U-turn at 100 intervals, MUMPS by AMD): L-BFGS converges in
      64 iterations, the exact Hessian (compiled) in 113, 7.4-8.2 s of IPOPT CPU against
      L-BFGS's 2.1-2.8 s (measured with the node rows, ``node_points``; without them L-BFGS
      takes 59). Energy: L-BFGS stalls where the optimum brake-steers or turns at the
      curvature cap (heavy clay: > 1000 iterations; the baseline's 250 L-BFGS iterations before
      its exact restart were lost), the exact Hessian converges (heavy-clay turn at 60
      intervals: 241 iterations, 10 s of IPOPT CPU compiled; Tang's-sand turn: 216, 7.5 s).
    * ``lbfgs_iterations``: L-BFGS iterations after which a solve that has not converged
      (``FALLBACK_STATUSES``) restarts from the warm start with the exact Hessian for the rest of
      the iteration cap. Measured: the U-turn converges in 48-57 L-BFGS iterations, the
      fall-line lane change in 73; the flat lane change (brake-steer optimum) and the firm-clay
      turn never do (> 1000), and converge with the exact Hessian in 70 and 215 iterations.
    * ``custom_jacobian``: the mapped point function carries its own SX Jacobian
      (``mapped.mapped_point``, 3.3x faster constraint Jacobians); False: CasADi's default AD.
    * ``map_mode``, ``map_threads``: CasADi map parallelisation of the point function.
    * ``steady_warm_start``: energy and weighted objectives start from the transient model's
      quasi-equilibrium along the quasi-steady optimum (measured, L-BFGS iterations at 20
      intervals: flat lane change 48 instead of 105, fall-line lane change 69 instead of 130);
      never for minimum time, whose optimum is far from equilibrium (the U-turn took 79 / 61
      iterations at 50 / 100 intervals with it, 44 / 54 without).
    * ``custom_hessian``: the exact Hessian from per-point second derivatives contracted with the
      multipliers (``hessian.lagrangian_hessian``) instead of CasADi's AD of the MX graph.
    * ``steady_check``: answer "infeasible" before the NLP when the goal cannot be reached with
      the steady turns the transient model holds (``turn_envelope``, before the warm start) or
      the quasi-steady optimum has turns it cannot hold (``steady_check``).
    * ``compile``, ``compile_points``: evaluate the point function and its derivatives as
      compiled C (``compiled``: 3-6x faster per point, compiled while the quasi-steady warm start
      runs, cached on disk) when the NLP has at least ``compile_points`` points (N (d + 1)): the
      compiler's 5-20 s pay on the shipped problems (240-400 points, 50-400 iterations), not on
      a small NLP that converges in seconds. Without a C compiler, or False, CasADi's virtual
      machine (the same values). IPOPT does not wait for the exact Hessian's library (about
      10 s of gcc CPU): it begins with the Hessian in the virtual machine and switches to the
      library when its compiler is done (``_functions``; ``stats["compiled"]`` says after how
      many evaluations). The point function and Jacobian are waited for (with L-BFGS their
      -O0 library is ready before the quasi-steady warm start ends: the U-turn's wait is 1 ms).
    * ``node_points``: evaluate the point function (the dynamics and every limit) at every
      interval's start node as well as at the collocation points (N d + N points), or at the
      collocation points and the start node only (N d + 1); None: the measured choice per
      problem class, N d + 1 for minimum time, N d + N for energy and weighted objectives
      (``node_points_for``). With Radau the last collocation
      point of an interval is the next interval's start node (continuity makes them equal; the
      limits do not depend on the controls), so those N - 1 nodes repeated its limit rows
      (9 (N - 1) duplicate inequalities, degenerate for IPOPT) and cost a quarter of the point
      evaluations. Measured, the U-turn at 100 intervals (L-BFGS): 75 -> 59 iterations, IPOPT
      CPU 5.3-6.5 -> 4.2-4.3 s, T the same to 1e-7 (tests/test_transient_ocp.py); held-out
      minimum-time problems (``bench_transient_ocp.py --tables 4``, seed 1, problems 0, 2, 4,
      5): 161 -> 180, 227 -> 223, 187 -> 143, 63 -> 37 iterations, IPOPT CPU 50 -> 41 s.
      Energy (exact Hessian) without the node rows: the heavy-clay turn (60 intervals) took 114
      iterations instead of 224 (17.5 instead of 30.7 s CPU, cold) but landed on another local
      optimum, 1750.8 kJ instead of 1697.2 kJ; the Tang's-sand turn onto the contour 194
      instead of 221 (939.0 against 939.7 kJ): not adopted for that class (the answers kept).
    * ``upgrade_compile``: L-BFGS (``compile`` on): the point function and its Jacobian are
      compiled at -O0 (``compiled.FEW_ITERATIONS_FLAGS``, ready within the quasi-steady warm
      start), then again at -O1 (``compiled.FLAGS``) beside IPOPT, which switches to that
      library when its compiler is done (``compiled.SwappableMap``; ``stats["compiled"]`` says
      after how many Jacobians); a later solve of the same point function finds the -O1 library cached
      and uses it from the start (nothing compiled). Measured on the U-turn at 100 intervals
      (301 points): the Jacobian map 20.0 -> 7.5 ms, the point map 4.7 -> 1.6 ms, the
      transient IPOPT's function evaluations 1.9-2.0 -> 0.6-0.7 s CPU in its 59 iterations;
      the cold solve pays a second compiler, 5.3 s of gcc CPU instead of 1.8 s (beside IPOPT,
      on the other core; -O1 alone, waited for, would hold IPOPT back ~3 s). Table 0 of
      ``bench_transient_ocp.py`` (with QAMD, ``LBFGS_PIVOT_ORDER``): the U-turn warm 4.9 s CPU
      (wt-start 7.1-9.4), cold 14.0 s of which 7.5 s gcc (wt-start 10.3 s, 2.3 s gcc): its
      -O1 library is done after that solve and serves only the next one, the cost of this
      default for a problem solved once; held-out problems (each cold, 80-120 intervals,
      80-500 iterations) switch within the solve. False: -O0 only.
    * ``warm_ipopt``: IPOPT options of the quasi-steady warm start (None: ``WARM_IPOPT`` for
      minimum time, none for the other objectives).
    * ``node_variables``: the interval start nodes are NLP variables, tied to the last
      collocation point of the interval before by the continuity rows. False: those nodes ARE
      the last collocation points (8 N variables and continuity rows fewer; Radau only).
      Measured, not adopted: 30 % cheaper iterations (U-turn at 100 intervals: 55 against 80 ms)
      but more of them everywhere: U-turn 59 -> 110, held-out (as above) 180 -> 228,
      223 -> 228, 143 -> 154, 37 -> 49; IPOPT CPU 45 -> 48 s over the five.
    """

    intervals: int | None = None
    degree: int | None = None
    ipopt: tuple = ()
    warm_start: bool = True
    warm_intervals: int | None = None
    expand: bool = False
    hessian: str = "auto"
    lbfgs_iterations: int = 250
    custom_jacobian: bool = True
    map_mode: str = "serial"
    map_threads: int = 1
    steady_warm_start: bool = True
    steady_check: bool = True
    custom_hessian: bool = True
    compile: bool = True
    compile_points: int = 200
    node_points: bool | None = None
    node_variables: bool = True
    warm_ipopt: tuple | None = None
    upgrade_compile: bool = True

    def __post_init__(self):
        for name, lo, hi in (("intervals", 2, 5000), ("warm_intervals", 2, 5000), ("degree", 1, 5),
                             ("lbfgs_iterations", 1, 100000), ("map_threads", 1, 64),
                             ("compile_points", 0, 10**9)):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi):
                raise ValueError(f"TransientCollocation.{name} = {v!r}; accepted: an integer in "
                                 f"[{lo}, {hi}]")
        for name in ("warm_start", "expand", "custom_jacobian", "steady_warm_start",
                     "steady_check", "custom_hessian", "compile", "node_variables",
                     "upgrade_compile"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"TransientCollocation.{name} must be True or False, got "
                                 f"{getattr(self, name)!r}")
        if self.node_points is not None and not isinstance(self.node_points, bool):
            raise ValueError(f"TransientCollocation.node_points must be None, True or False, got "
                             f"{self.node_points!r}")
        for name, accepted in (("hessian", HESSIANS), ("map_mode", MAP_MODES)):
            if getattr(self, name) not in accepted:
                raise ValueError(f"TransientCollocation.{name} = {getattr(self, name)!r}; "
                                 f"accepted: {', '.join(accepted)}")

    # --------------------------------------------------------------------------------------
    def solve(self, problem, guess=None):
        """Transcribe and solve; returns a ``trackopt.Result`` (``Result.stats['warm_start']``
        holds the quasi-steady solve's statistics, ``stats['quasi_steady']`` its Result)."""
        from ..guess import default_guess

        if problem.model.type != "transient":
            problem = problem.replace(model=dataclasses.replace(problem.model, type="transient"))
        if guess is None:
            guess = default_guess(problem)
        N = self.intervals or problem.solver.intervals
        d = self.degree or problem.solver.degree or DEFAULT_DEGREE
        qs, check = None, None
        point, names = point_function(problem)
        envelope = check_turn_envelope(problem) if self.steady_check else None
        if envelope is not None and envelope.message is not None:
            result = self._steady_infeasible(problem, envelope, guess.note, N, d, point, names)
            result.stats["turn_envelope"] = envelope.stats
            return result
        build = self._compile(problem, point, N * (d + 1))
        if self.warm_start:
            states, note, qs = quasi_steady_warm_start(problem, guess, N, d,
                                                       self.warm_intervals_for(problem, N),
                                                       self.steady_warm_start,
                                                       self.warm_ipopt_for(problem))
            if self.steady_check and qs.status == "optimal":
                check = check_steady_turns(problem, qs)
        else:
            states = states_from_quasi_steady(problem, guess.t, guess.x, guess.y, guess.yaw,
                                              guess.speed, guess.curvature, guess.accel)
            note = guess.note
        if check is not None and check.message is not None:
            build.discard()
            result = self._steady_infeasible(problem, check, note, N, d, point, names)
        else:
            result = self._solve(problem, states, note, N, d, (point, names, build))
        if check is not None:
            result.stats["steady_check"] = check.stats
        if envelope is not None:
            result.stats["turn_envelope"] = envelope.stats
        if qs is not None:
            result.stats["warm_start"] = dict(status=qs.status, energy=qs.energy,
                                              duration=qs.duration,
                                              iterations=qs.stats.get("iterations"),
                                              solve_time=qs.stats.get("solve_time"),
                                              build_time=qs.stats.get("build_time"),
                                              solve_cpu=qs.stats.get("solve_cpu"))
            result.stats["quasi_steady"] = qs   # drawn beside the transient optimum
        return result

    def _compile(self, problem, point, points):
        """Start compiling the point function, its Jacobian and (for the exact Hessian) its
        Hessian (``compiled.start``; the SX Functions when ``compile`` is off or not useful)."""
        kind = str(dict(self.ipopt).get("hessian_approximation", dict(self.ipopt).get(
            "ipopt.hessian_approximation", self.hessian_for(problem))))
        enabled = self.compile and not self.expand and points >= self.compile_points
        # builders, keyed by the serialised point function and the code deriving them from it:
        # a cached library needs neither their SX build nor their C source
        base = f"casadi {ca.__version__}\n{point.serialize()}\n"
        groups = [lambda: [point, point_jacobian(point)]]
        recipes = [(base + Path(mapped_mod.__file__).read_text(), ["transient_point", "jac_point"])]
        flags = [compiled_mod.FLAGS if kind == "exact" else compiled_mod.FEW_ITERATIONS_FLAGS]
        if enabled and kind == "exact" and self.custom_hessian:
            groups.append(lambda: [point_hessian(point)])   # its own library, side by side
            recipes.append((base + Path(hessian_mod.__file__).read_text(), ["hess_point"]))
            flags.append(compiled_mod.HESSIAN_FLAGS)
        upgrade = None
        if enabled and kind != "exact" and self.upgrade_compile:
            if compiled_mod.library_path(None, compiled_mod.FLAGS, recipes[0][0]).exists():
                flags[0] = compiled_mod.FLAGS       # the faster library is cached: that one
            elif compiled_mod.compiler() is not None:
                upgrade = recipes[0]                # compiled once the -O0 one is loaded
        why = None if enabled else ("compile=False" if not self.compile else
                                    "expand=True" if self.expand else
                                    f"{points} points < compile_points = {self.compile_points}")
        group = compiled_mod.start_group(groups, enabled=enabled, why=why, flags=flags,
                                         recipes=recipes)
        group.upgrade = upgrade
        return group

    @staticmethod
    def _functions(build, n):
        """(the point function and its Jacobian as evaluated, the mapped point Hessian or None,
        the Hessian's ``Compiled`` or None). The Hessian's library (exact Hessian: 10 s of gcc
        CPU, longer than the quasi-steady warm start) is not waited for: while its compiler
        runs IPOPT evaluates it in the virtual machine, then compiled (``compiled.Swappable``,
        the same values)."""
        parts = getattr(build, "parts", [build])
        recipe = getattr(build, "upgrade", None)
        if recipe is not None and len(parts) == 1:
            functions = build.functions()
            if build.stats.get("kind") not in ("compiled", "cached"):
                return functions, None, None, None
            # the -O1 library (``upgrade_compile``): compiled now, beside IPOPT, which switches
            # to it when it is ready (both maps, the same values)
            up = compiled_mod.start(list(parts[0]._sx_functions()), flags=compiled_mod.FLAGS,
                                    key=recipe[0], names=recipe[1])
            maps = tuple(compiled_mod.SwappableMap(f"{functions[k].name()}_map{n}",
                                                   functions[k].map(n), up,
                                                   lambda fs, k=k: fs[k].map(n))
                         for k in (0, 1))
            build.upgraded = (up, maps)
            return functions, None, None, maps
        if len(parts) < 2 or parts[1].ready():
            return build.functions(), None, None, None
        functions = parts[0].functions()
        hpart = parts[1]
        vm = hpart._sx_functions()[0]
        swap = compiled_mod.Swappable(f"hess_point_map{n}", vm.map(n), hpart,
                                      lambda fs: fs[0].map(n))
        return functions, (swap, vm.sparsity_out(0)), hpart, None

    @staticmethod
    def _compiled_stats(build, hess_map, hess_part):
        """``stats["compiled"]``: how the point functions were evaluated (``compiled.Group``),
        with a Hessian that IPOPT began in the virtual machine: how many of its evaluations
        ran there before its library was ready (all of them: the compiler outlived the solve
        and fills the cache for the next one)."""
        if getattr(build, "upgraded", None) is not None:
            up, maps = build.upgraded
            first = dict(build.stats)
            n = maps[1].calls_before
            first["kind"] = (f"{first.get('kind')} -O0, -O1 after {n} of {maps[1].calls} "
                             f"Jacobians" if n is not None else
                             f"{first.get('kind')} -O0 (the -O1 compiler still running)")
            first["upgrade"] = dict(jacobian_calls_before=n, jacobian_calls=maps[1].calls)
            return first
        if hess_map is None:
            return build.stats
        swap = hess_map[0]
        first = build.parts[0].stats
        if swap.calls_before is None:
            kind = f"{first.get('kind')}, Hessian virtual machine (its compiler still running)"
        else:
            kind = (f"{first.get('kind')}, Hessian compiled after {swap.calls_before} of "
                    f"{swap.calls} evaluations in the virtual machine")
        return dict(kind=kind, wait=first.get("wait", 0.0),
                    since_start=first.get("since_start", 0.0), hessian_vm_calls=(
                        swap.calls if swap.calls_before is None else swap.calls_before),
                    hessian_calls=swap.calls,
                    libraries=[first.get("library"), hess_part.stats.get("library")])

    def node_points_for(self, problem) -> bool:
        """Whether every interval's start node is a point of the map (``node_points``; None:
        only for energy and weighted objectives, see the class docstring)."""
        if self.node_points is not None:
            return self.node_points
        return problem.objective.type != "time"

    def map_points(self, problem, N, d) -> int:
        """Points the point function is mapped over: the N d collocation points and the start
        node, and with ``node_points_for`` every interval's start node (N d + N)."""
        return N * d + (N if self.node_points_for(problem) else 1)

    def warm_intervals_for(self, problem, N) -> int:
        """Intervals of the quasi-steady warm start: ``warm_intervals`` when given, else N for
        energy and weighted objectives and N / 2 (at least 10) for minimum time. Measured on the
        U-turn at 100 intervals: the quasi-steady solve takes 413 iterations at N and 184 at
        N / 2 (5.1 -> 1.2 s CPU) and the transient L-BFGS solve 50 and 55 iterations from them
        (157 from N / 4); the minimum-time transient optimum is not the quasi-steady one, the
        coarser start costs it nothing. The energy turns' quasi-steady solves take ~90
        iterations at N (under 1 s): no gain to be had there."""
        if self.warm_intervals is not None:
            return self.warm_intervals
        return max(N // 2, 10) if problem.objective.type == "time" else N

    def warm_ipopt_for(self, problem) -> tuple:
        """IPOPT options of the quasi-steady warm start (``warm_ipopt``; None: ``WARM_IPOPT``
        for minimum time, none otherwise)."""
        if self.warm_ipopt is not None:
            return tuple(tuple(kv) for kv in (self.warm_ipopt.items() if isinstance(
                self.warm_ipopt, dict) else self.warm_ipopt))
        return tuple(WARM_IPOPT.items()) if problem.objective.type == "time" else ()

    def hessian_for(self, problem) -> str:
        """IPOPT's Hessian for this problem ("auto": by objective, see the class docstring)."""
        if self.hessian != "auto":
            return self.hessian
        return "limited-memory" if problem.objective.type == "time" else "exact"

    # --------------------------------------------------------------------------------------
    def _steady_infeasible(self, problem, check, note, N, d, point, names):
        """The "infeasible" Result of a steady-turn check (``steady_check``, ``turn_envelope``):
        the trajectory is the transient model's steady turns it checked (along the quasi-steady
        optimum, or the tightest turns the turn envelope allows; their margins show the broken
        limit)."""
        from ...result import Result
        from .model import STATES

        sc = scales(problem)
        st = check.states
        X = np.vstack([np.asarray(st[k], float) for k in STATES])
        Z = np.vstack([X[0] / sc.L, X[1] / sc.L, X[2], X[3] / sc.Vs, X[4] / sc.Vs, X[5] / sc.Ws,
                       sc.r * X[6] / sc.Vs, sc.r * X[7] / sc.Vs])
        tr = evaluate_transient(problem, sc, point, names, st["t"], Z, np.zeros((2, Z.shape[1])))
        stats = dict(return_status="not solved (steady-turn check)", success=False, iterations=0,
                     solve_time=0.0, build_time=0.0, intervals=N, degree=d, initial_guess=note,
                     model="transient", quadrature=tuple(model_nodes(problem)))
        return Result(status="infeasible", message=check.message, energy=math.nan,
                      duration=math.nan, trajectory=tr, stats=stats, problem=problem,
                      binding_limit=check.stats.get("limit"))

    # --------------------------------------------------------------------------------------
    def transcribe(self, problem, states, N, d, sym=ca.MX, point=None, functions=None,
                   maps=None):
        """Build the NLP from a guess ``states`` (dict of arrays over t, SI): returns (nlp
        builder, symbolic parts, scales, point function, limit names). ``point``: (point
        function, limit names) when already built; ``functions``: the point function and its
        Jacobian as evaluated (``compiled``), default the SX ones."""
        lim, obj = problem.limits, problem.objective
        sc = scales(problem)
        tau, C, D, B, _ = radau_tables(d)
        point, names = point or point_function(problem)
        fpt, jpt = (functions or [point, None])[:2]
        jpt = jpt if self.custom_jacobian else None
        T0 = max(float(states["t"][-1]), 1e-3)
        st, gl = problem.start, problem.goal
        xlo, xhi, ylo, yhi = position_box(problem)   # the corridor and the terrain's extent
        zlb = np.array([xlo / sc.L, ylo / sc.L, -np.inf, 0.0, -1.0, -np.inf, -1.0, -1.0])[:, None]
        zub = np.array([xhi / sc.L, yhi / sc.L, np.inf, 1.0, 1.0, np.inf, 2.0, 2.0])[:, None]

        nlp = _NLP(sym)
        lbn, ubn = np.repeat(zlb, N + 1, 1), np.repeat(zub, N + 1, 1)
        for i, val in ((0, st.x / sc.L), (1, st.y / sc.L), (2, st.yaw), (3, st.speed / sc.Vs),
                       (5, 0.0)):
            lbn[i, 0] = ubn[i, 0] = val
        lbn[0, N] = ubn[0, N] = gl.x / sc.L
        lbn[1, N] = ubn[1, N] = gl.y / sc.L
        if gl.speed is not None:
            lbn[3, N] = ubn[3, N] = gl.speed / sc.Vs
        yaw_g = np.unwrap(states["yaw"])
        if gl.yaw is not None:
            yend = float(yaw_g[-1]) - float(yaw_g[0]) + st.yaw
            lbn[2, N] = ubn[2, N] = gl.yaw + 2 * math.pi * round((yend - gl.yaw) / (2 * math.pi))
        # Radau: the last collocation point of an interval is its end (D = [0 .. 0 1])
        shared = (not self.node_variables and np.abs(D[:-1]).max() < 1e-12
                  and abs(D[-1] - 1.0) < 1e-12)
        if shared:
            # the interval ends ARE the last collocation points: only the start node is its own
            # variable, the other nodes are the collocation points (their bounds, the goal's)
            X0 = nlp.variable(8, 1, lbn[:, :1], ubn[:, :1])
            lbc, ubc = np.repeat(zlb, N * d, 1), np.repeat(zub, N * d, 1)
            lbc[:, d - 1::d], ubc[:, d - 1::d] = lbn[:, 1:], ubn[:, 1:]
            Xc = nlp.variable(8, N * d, lbc, ubc)
            Xn = ca.horzcat(X0, Xc[:, d - 1::d])
        else:
            Xn = nlp.variable(8, N + 1, lbn, ubn)
            Xc = nlp.variable(8, N * d, np.repeat(zlb, N * d, 1), np.repeat(zub, N * d, 1))
        U = nlp.variable(2, N, -1.0, 1.0)
        tT = nlp.variable(1, 1, 0.02, 50.0)
        T = T0 * tT
        h = T / N

        Uc = ca.kron(U, ca.DM.ones(1, d))
        n_pts = self.map_points(problem, N, d)
        fmap = mapped_point(point, n_pts, custom_jacobian=self.custom_jacobian,
                            mode=self.map_mode, threads=self.map_threads, jacobian=jpt,
                            compiled=fpt, maps=maps if self.custom_jacobian else None)
        # the collocation points, then the start node (and, with ``node_points``, the other
        # interval start nodes: Radau's last point of each interval is the next one's start
        # node, so their rows repeat those of the collocation points)
        Zin = ca.horzcat(Xc, Xn[:, :n_pts - N * d])
        Win = ca.horzcat(Uc, U[:, :n_pts - N * d])
        # the NLP is written over a placeholder P of the mapped point outputs (the outer graph
        # that the exact Hessian differentiates on its own, ``hessian``), then P = F(Zin, Win)
        ny = point.size1_out(0) + point.size1_out(1) + point.size1_out(2)
        P = ca.MX.sym("P", ny, n_pts)
        n_dz, n_g = point.size1_out(0), point.size1_out(1)
        dz_all, g_all, p_all = P[:n_dz, :], P[n_dz:n_dz + n_g, :], P[n_dz + n_g:, :]
        dz_c = dz_all[:, :N * d]
        if shared:     # the collocation rows only: continuity holds by construction
            for r in range(1, d + 1):
                lhs = C[0, r] * Xn[:, :N]
                for j in range(1, d + 1):
                    lhs = lhs + C[j, r] * Xc[:, j - 1::d]
                nlp.subject_to(lhs - h * dz_c[:, r - 1::d])
        else:
            add_collocation_equations(nlp, Xn, Xc, dz_c, C, D, h, N, d)
        nlp.subject_to(g_all, 0.0, np.inf)
        # a steady start: zero body accelerations at t = 0 (the start node is column N*d of the map)
        nlp.subject_to(dz_all[3:6, N * d])
        if lim.max_heading_step is not None:     # optional, and grid-dependent (``Limits``)
            nlp.subject_to(Xn[2, 1:] - Xn[2, :N], -lim.max_heading_step, lim.max_heading_step)
        allx = ca.horzcat(Xn[:, :1], Xc) if shared else ca.horzcat(Xn, Xc)
        for o in lim.obstacles:
            dx = allx[0, :] - o.x / sc.L
            dy = allx[1, :] - o.y / sc.L
            nlp.subject_to((dx * dx + dy * dy) / (o.radius / sc.L) ** 2,
                           (1.0 + OBSTACLE_INFLATION) ** 2, np.inf)
        add_obstacle_steps(nlp, lim, Xn, N, sc.L)
        S, energy_s = add_energy_slacks(nlp, obj, p_all[:, :N * d], B, N, d, h, sc.Vs / sc.L, sym)
        dU = U[:, 1:] - U[:, :-1]
        smooth = problem.solver.smoothness * ca.sumsqr(dU)
        energy_scale = sc.G * sc.L
        J = objective_expression(problem, energy_s, tT, T, energy_scale) + smooth

        # initial values from the guess states
        tn = np.arange(N + 1) / N * T0
        tc = (np.arange(N)[:, None] + tau[None, 1:]).ravel() / N * T0
        shift = 2 * math.pi * round((float(yaw_g[0]) - st.yaw) / (2 * math.pi))
        guess = dict(states, yaw=yaw_g - shift)

        def zs(tq):
            g = _sample(guess, tq)
            return np.vstack([g["x"] / sc.L, g["y"] / sc.L, g["yaw"], np.clip(g["u"] / sc.Vs, 0, 1),
                              g["v"] / sc.Vs, g["omega"] / sc.Ws, sc.r * g["omega_sL"] / sc.Vs,
                              sc.r * g["omega_sR"] / sc.Vs])

        Z0n, Z0c = zs(tn), zs(tc)
        rim_n = Z0n[6:8] * sc.Vs
        U0 = np.clip(np.diff(rim_n, axis=1) / (T0 / N) / sc.ac, -1.0, 1.0)
        nlp.set_initial(X0 if shared else Xn, Z0n[:, :1] if shared else Z0n)
        nlp.set_initial(Xc, Z0c)
        nlp.set_initial(U, U0)
        nlp.set_initial(tT, 1.0)
        if S is not None:
            pv = np.array(fpt.map(N * d)(Z0c, np.repeat(U0, d, axis=1))[2])
            s0 = np.maximum(pv.sum(0, keepdims=True) if obj.power_sharing else pv, 0.0) + 1e-3
            nlp.set_initial(S, s0)
        Fw = ca.vertcat(*fmap(Zin, Win))
        g_p = ca.vertcat(*nlp.g)
        real = ca.substitute([J, *nlp.g], [P], [Fw])
        nlp.g = list(real[1:])
        parts = dict(Xn=Xn, Xc=Xc, U=U, tT=tT, T=T, J=real[0], J_p=J, g_p=g_p, P=P, Zin=Zin,
                     Win=Win)
        return nlp, parts, sc, point, names

    # --------------------------------------------------------------------------------------
    def _solve(self, problem, states, note, N, d, built=None):
        ipopt_extra = dict(self.ipopt)
        if built is None:
            point, names = point_function(problem)
            built = (point, names, self._compile(problem, point, N * (d + 1)))
        point, names, build = built
        t_build = time.perf_counter()
        functions, hess_map, hess_part, maps = self._functions(build,
                                                               self.map_points(problem, N, d))
        nlp, parts, sc, point, names = self.transcribe(problem, states, N, d, point=(point, names),
                                                       functions=functions, maps=maps)
        arrays = nlp.arrays()
        w, g = arrays[0], arrays[4]
        keys = {k.split(".")[-1] for k in ipopt_extra}
        kind = self.hessian_for(problem)
        hess = str(ipopt_extra.get("hessian_approximation",
                                   ipopt_extra.get("ipopt.hessian_approximation", kind)))
        base = {"expand": self.expand, "ipopt.hessian_approximation": kind,
                "ipopt.mumps_pivot_order": (LBFGS_PIVOT_ORDER if hess == "limited-memory"
                                            else MUMPS_PIVOT_ORDER)}
        if "obj_scaling_factor" not in keys:
            base["ipopt.obj_scaling_factor"] = objective_scaling(parts["J"], w, arrays[3])
        cap = int(ipopt_extra.get("max_iter", ipopt_extra.get("ipopt.max_iter",
                                                              problem.solver.max_iter)))
        fallback = kind == "limited-memory" and "hessian_approximation" not in keys \
            and cap > self.lbfgs_iterations
        first = ipopt_extra
        if fallback:
            first = {k: v for k, v in ipopt_extra.items() if k not in ("max_iter", "ipopt.max_iter")}
            first["max_iter"] = self.lbfgs_iterations
        exact = dict(base, **{"ipopt.hessian_approximation": "exact",
                              "ipopt.mumps_pivot_order": MUMPS_PIVOT_ORDER})
        if self.custom_hessian and not self.expand:
            hess_lag = None

            def exact_options():
                nonlocal hess_lag
                if hess_lag is None:
                    comp = functions if len(functions) >= 2 else None
                    hess_lag = lagrangian_hessian(w, parts["J_p"], parts["g_p"], parts["P"],
                                                  parts["Zin"], parts["Win"], point, comp,
                                                  hess_map)
                return dict(exact, hess_lag=hess_lag)
        else:
            def exact_options():
                return exact
        wopt, stats, build_time, solve_time = run_ipopt(
            "transient_traverse", arrays, parts["J"], problem, first, t_build,
            exact_options() if hess == "exact" else base)
        iterations = int(stats.get("iter_count", -1))
        solve_cpu = float(stats.get("solve_cpu", 0.0))
        hessian = hess
        timing = {k: float(v) for k, v in stats.items() if k.startswith("t_wall_")}
        if fallback and str(stats.get("return_status")) in FALLBACK_STATUSES:
            # L-BFGS stalled: the exact Hessian, from the same warm start
            first_status = str(stats.get("return_status"))
            t1 = time.perf_counter()
            rest = {k: v for k, v in ipopt_extra.items()
                    if k not in ("max_iter", "ipopt.max_iter", "hessian_approximation",
                                 "ipopt.hessian_approximation")}
            rest["max_iter"] = max(cap - iterations, 1)
            wopt, stats, b2, s2 = run_ipopt(
                "transient_traverse_exact", arrays, parts["J"], problem, rest, t1,
                exact_options())
            solve_time += b2 + s2
            solve_cpu += float(stats.get("solve_cpu", 0.0))
            iterations += int(stats.get("iter_count", -1))
            hessian = (f"limited-memory ({self.lbfgs_iterations} iterations, {first_status}), "
                       f"then exact")
            for k, v in stats.items():
                if k.startswith("t_wall_"):
                    timing[k] = timing.get(k, 0.0) + float(v)
        ev = ca.Function("ev", [w], [parts["Xn"], parts["Xc"], parts["U"], parts["T"], parts["J"]])
        Xn_v, Xc_v, U_v, T_v, J_v = (np.array(a) for a in ev(wopt))
        solver_stats = dict(
            return_status=str(stats.get("return_status", "unknown")),
            success=bool(stats.get("success", False)),
            iterations=iterations, hessian=hessian,
            obj_scaling=float(base.get("ipopt.obj_scaling_factor", ipopt_extra.get(
                "obj_scaling_factor", ipopt_extra.get("ipopt.obj_scaling_factor", 1.0)))),
            build_time=build_time, solve_time=solve_time, solve_cpu=solve_cpu, intervals=N,
            degree=d,
            variables=int(w.shape[0]), constraints=int(g.shape[0]), initial_guess=note,
            model="transient", quadrature=tuple(model_nodes(problem)),
            objective=float(J_v.ravel()[0]), timing=timing,
            compiled=self._compiled_stats(build, hess_map, hess_part),
        )
        return build_transient_result(problem, dict(N=N, degree=d, T=float(T_v.ravel()[0]),
                                                    nodes=Xn_v, colloc=Xc_v, controls=U_v),
                                      solver_stats, sc, point, names)


__all__ = ["TransientCollocation", "objective_scaling", "FALLBACK_STATUSES", "MUMPS_PIVOT_ORDER",
           "LBFGS_PIVOT_ORDER"]
