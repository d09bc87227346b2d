"""Direct collocation of the traverse OCP on CasADi + IPOPT (docs/optimal-control.md).

The transcription is a strategy object (rockit style): ``Collocation(intervals=100, degree=3)``
is handed to ``trackopt.solve(problem, transcription=...)``; the problem says what, this says how.

States (x, y, yaw, V) on the plane of the map, controls (kappa, a) constant over each of N
intervals (or linear in time on each, or at the collocation points, ``CONTROLS``), free final
time T. Kinematics on the surface (exact on a plane):

    x' = V cos(yaw) / stretch,  y' = V sin(yaw) / stretch,  V' = a,
    yaw' = V (kappa / (d psi / d yaw) - g),

with ``stretch`` = surface / planar length along yaw and psi = terrain.heading(x, y, yaw): the
vehicle turns at kappa per surface metre *on the slope* (kappa is the path's geodesic
curvature, what the tracks steer), which the map yaw sees scaled by d psi / d yaw (from CasADi's
exact derivative of ``Terrain.heading``); g = ``trackopt.terrain.geodesic_yaw_rate`` is the
planar turning of a path that does not steer on curved ground (zero on a plane; from the
terrain's second derivatives).

Radau collocation of degree d: the state polynomial through the node and d Radau points per
interval; the model (``steady_state_function``, an SX ``casadi.Function``, docs/optimal-control.md)
is evaluated at every collocation point and at every interval's start node with that interval's
control, and every limit holds at each of them. Every nonlinearity of the NLP sits in two SX
point functions (``_stage_function``, ``_node_function``) mapped over their points; on analytic
terrain the NLP is MX over those maps, with their own mapped Jacobians and the exact Lagrangian
Hessian assembled from per-point Hessians (``pointwise``). ``Result`` re-checks the answer on a
5x finer grid, so a turn that jumps across infeasible headings between samples is re-solved on
more intervals; a bound on the yaw change per interval (``Limits.max_heading_step``) is optional
and off by default, since it makes the optimum depend on the grid.

Scaling: positions in hundreds of metres, speed per speed cap, controls per their caps, time per
the guess's duration, forces per vehicle weight G, powers per G * speed cap, energy per G * 100 m.

Energy (docs/optimal-control.md): sum_sides max(P, 0) / eta_drive - eta_regen max(-P, 0), exactly as
(1/eta_drive - eta_regen) S + eta_regen P with slacks S >= P, S >= 0 at every collocation
point, integrated with the Radau quadrature of the dynamics (not sampled at nodes, which the
solver exploits by speeding up between samples, docs/optimal-control.md). With ``power_sharing`` one slack
per point bounds P_left + P_right.

Regularisation (documented, small): ``time_regularisation`` * T / T_guess is added to an energy
objective (a climb at constant heading costs the same at any speed, so the optimum is not unique
and IPOPT wanders; this picks the fastest of the equal-energy profiles and is worth about
time_regularisation * G * 100 m / T_guess watts, e.g. 20 W for a 20 t vehicle and T = 100 s;
on a DEM ``time_regularisation`` * T / 10 s, 200 W for that vehicle whatever the guess, see
``time_term``), and the control-rate regularisation ``rate_regularisation`` (see ``rate_regularisation``: the
curvature's rate and the speed's second derivative over normalised time) to every objective.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .. import progress
from .._sym import smooth_pos
from ..limits import LimitSet, evaluate_states, limit_terms, slack_energy_rate
from ..models.steady_state import (IMPLICIT_OUTPUTS, steady_state_expressions,
                                   steady_state_function)
from ..models.terramechanics import max_tractive_effort, slip_for_thrust, sprocket_rim_speed
from ..result import Refinement
from ..terrain import (geodesic_yaw_rate, heading_from_gradient, slope_from_gradient,
                       stretch_from_gradient)
from . import compiled as compiled_mod
from .iterations import account as iterations_account
from .iterations import iterations
from .parametric import Parameters, constant_gradient
from .pointwise import (broadcast, broadcast_map, fixed_inputs, jacobian_pattern,
                        lagrangian_hessian, lift_constants, mapped_with_jacobian, normalised_maps,
                        objective_gradient, objective_rows, point_gradient, point_hessian,
                        point_jacobian)
from .postprocess import CONVERGED, collocation_result, controls_at, evaluate_trajectory
from .radau import lagrange_matrix, radau_tables

#: Length scale of positions in the NLP, m (docs/optimal-control.md: positions in hundreds of metres).
LENGTH_SCALE = 100.0

VMIN = 0.0
#: Pairs of limit terms with a constant sum as one two-sided row each (``limit_rows``): on a
#: plane 50 -> 42 rows per interval (energy problems), 5-10 % less CPU per iteration. IPOPT
#: iterations (minimum-time stage + energy solve) of twelve plane cases (the six shipped, the
#: switchback at 60 and 100 intervals, the U-turn at 50 and 100, the side slope at 100,
#: obstacles with rrt seed 2), separate rows -> merged, with ``TIME_IPOPT``: 2767 -> 2339 in
#: all, CPU 31.4 -> 24.4 s; worse on three (steep_climb_min_time 84 -> 103, the side slope
#: 61 -> 63, the switchback at 100 intervals 270 -> 296); the U-turn's energy moves between
#: local optima (53.9 -> 51.6 kJ at 60 intervals, 47.5 -> 61.4 at 100). Without ``TIME_IPOPT``
#: the shipped U-turn's minimum-time stage went from 127 to 1226 iterations.
MERGE_PAIRS = True
#: The controls (curvature, acceleration) of the transcription (``transcribe``): "constant", one
#: pair per interval; "linear", variables at the N + 1 nodes, linear in time on each interval
#: (continuous), with every limit also at ``CHECK_POINTS``. Why linear was tried (issue 13):
#: along a boundary arc (a traction limit binding over a stretch, the switchback's turns) a
#: control constant over an interval holds the limit at one of its d points while the state
#: moves, so each interval gives away O(h), an objective error of first order in h.
#: Measured (``benchmarks/bench_convergence.py --before . --sections grid --only ...
#: --variant 'CONTROLS="constant"'``), the objective at 50/100/200/400 intervals, 100 against
#: 400, and CPU 400 / 100 intervals, linear | constant:
#: switchback 15.33/15.13/15.04/15.01 MJ, +0.83 %, 2.7 | 16.02/15.80/15.42/15.23 MJ, +3.75 %, 4.6;
#: minimum-time climb 337.7/333.9/332.6/324.6 s, +2.9 %, 2.2 | 389.1/358.4/342.1/333.5 s, +7.5 %,
#: 2.1; U-turn 79.8/70.9/60.5/57.3 kJ, +23.7 %, 5.5 | 71.0/63.2/64.5/63.5 kJ, -0.5 %, 1.8; side
#: slope 2.2090/2.2089/2.2084/2.2078 MJ, +0.05 %, 4.8 | 2.2096/2.2079/2.2079/2.2077, +0.01 %, 3.8.
#: At the shipped intervals (whole-call CPU, constant -> linear, ``--sections shipped --before .
#: --before-variant 'CONTROLS="constant"'``): 28.2 -> 28.4 s for the six, the minimum-time climb
#: 2.4 -> 4.4 s (142 -> 189 iterations, CPU per iteration +40 %: the check points' rows),
#: the switchback 15.89 -> 15.16 MJ, the U-turn 58.2 -> 88.0 kJ (its optima turn in pulses of
#: one interval at the curvature cap, which a linear control turns into two ramps; its 8 starts,
#: ``multistart(p, 8)``, 60.8-88.0 kJ against 43.2-60.2 kJ, measured before ``TIME_STAGE_IPOPT``;
#: with it the constant controls' best of 8 is 45.4 kJ, benchmarks/results/bench_starts.md). Held out
#: (``benchmarks/bench_heldout.py --seed 1 --n 10 --variant 'CONTROLS="constant"'``): the same
#: statuses (7 optimal), CPU 80.4 -> 172.8 s in all (median 2.46 -> 3.32 s; one energy case 7.7 -> 29.8 s),
#: the objective lower on 4 (by 0.02-1.8 %), higher on 2 (by 3.7 and 9.8 %); ``--seed 2``: the
#: same statuses (9 optimal), CPU 178.6 -> 303.2 s (median 9.2 -> 25.1 s), lower on 5 (by
#: 0.02-0.8 %), higher on 4 (by 0.02-3.7 %). The NLP grows (switchback, 100 intervals: 3104 ->
#: 5106 variables, 4099 -> 5905 rows, mostly the check points). And where the
#: optimal control jumps inside an interval (the switchback's turn end: the curvature from the
#: cap to zero), the ramp breaks traction between the points: the 16-interval switchback's
#: refinement to 32 intervals still broke it by 0.0014 G (constant: optimal). Better on the
#: climbs' grid consistency, worse on the U-turn's and on held-out CPU: not adopted, "linear"
#: kept as an option.
#: "points" (round 7): one pair at each of the d Radau points of every interval, on a polynomial
#: of degree ``POINT_DEGREE`` per interval, discontinuous at the nodes (the usual
#: direct-collocation choice is degree d - 1), the node's control that polynomial at tau = 0,
#: every limit at the nodes, the points and ``CHECK_POINTS`` (``POINT_CHECKS``), the
#: regularisation on consecutive points (``rate_regularisation``). Why: the 100- against
#: 400-interval gap is discretisation, not another local optimum (ad hoc, the default solve's
#: optimum of one grid as the warm guess of the other, ``WARM_OPTIONS``, the problem's own
#: regularisation scales): the switchback 100 from the 400 optimum 15.849 MJ (its own 15.793,
#: 400: 15.218; 400 from the 100 optimum 15.217), the minimum-time climb 358.38 s (358.38;
#: 400: 333.47; 400 from 100: 334.83), the U-turn 46.2 kJ (46.8; 400: 44.0; 400 from 100:
#: 43.2). Measured (``benchmarks/bench_convergence.py --before <bb6b2e7> --sections grid
#: --only steep_climb_switchback uturn_20deg steep_climb_min_time side_slope_traverse --variant
#: 'CONTROLS="points"'``, load 5-8), 50/100/200/400 intervals, 100 against 400, CPU 400/100,
#: points | constant: switchback 15.34/15.26/timeout (600 s)/15.00 MJ, +1.76 %, 2.5 |
#: 16.13/15.79/15.41/15.22, +3.78 %, 13.0; minimum-time climb failed/339.2/331.1/330.0 s,
#: +2.80 %, 2.1 | 389.1/358.4/342.1/333.5, +7.47 %, 2.4; U-turn 71.4/59.3/57.7/55.7 kJ,
#: +6.59 %, 6.3 | 60.1/46.8/45.7/44.0, +6.31 %, 2.3; side slope 2.2039/2.2032/2.2030/2.2030
#: MJ, +0.01 %, 4.2 | 2.2085/2.2083/2.2083/2.2083, -0.00 %; CPU at 100 intervals 2-7x on three
#: (switchback 2.1 -> 14.7 s), the U-turn 11.3 -> 5.6 s. The optimum on the points rides a binding limit at all d points
#: and the state polynomial bulges past it between them: the 100-interval switchback converges
#: at 15.10 MJ (0.7 % above its 400) but breaks traction by 0.0017 G between the points (the
#: re-check tolerance 1e-3), so it is refined to 200 intervals with ``REFINE_MARGIN`` on every
#: limit, which costs the 15.26 (likewise the climb: 333.7 s unrefined, 339.2 refined). With
#: the full degree d - 1 (``POINT_DEGREE = None``) the polynomials swing between the caps
#: within an interval (the curvature +cap -> -cap from one point to the next, the speed's
#: derivative extrapolated on [0, tau_1]): the re-check broke traction by 0.0016 G (switchback,
#: 100 intervals, 15.03 MJ unrefined; failed after refinements to 400) and 0.0088 G (the climb,
#: 359.1 s; 365.2 s after refinement to 200), without check points by 0.17 G (the climb at 50);
#: with the node control held at the first point's value instead of the polynomial's by
#: 0.11-0.22 G. Closer to the 1 % goal on the climbs, lower optima on every grid of the climbs
#: and the side slope, but the U-turn's optima worse (as with "linear": its turns are one-interval pulses), a
#: timeout and a failure on the grid and 2-7x the CPU elsewhere. At the shipped intervals
#: (``--sections shipped --before . --before-variant 'CONTROLS="points"'``) the six 13.4 ->
#: 30.7 s of CPU (both climbs refined, 6x), the switchback 15.83 -> 15.28 MJ, the U-turn 55.6
#: -> 80.1 kJ; held out (``bench_heldout.py --seed 1 --n 10 --variant 'CONTROLS="points"'``):
#: the same statuses but case 3 (failed -> a 300 s timeout), the objective 0.03-3.7 % lower on
#: all six comparable cases, CPU 1.6-7.9x (the seven optimal 18.2 -> 67.1 s). Not adopted,
#: kept as an option (benchmarks/results/bench_convergence.md, run 6).
CONTROLS = "constant"
#: Radau points per interval when neither ``Collocation.degree`` nor the problem's
#: ``solver.degree`` says. Why degree 2 was tried (issue 13, round 8): degree 5 changed no
#: optimum (the error is the constant controls'), and 2 (points 1/3, 1) cuts each interval's
#: block by a quarter (the switchback's KKT 7197 -> 5437 at 80 intervals). Measured
#: (benchmarks/results/bench_convergence.md, run 7), 3 -> 2: IPOPT CPU per iteration of the
#: shipped six's final solves 12-35 % less (the switchback 10.9 -> 8.2 ms), but 1173 -> 1923
#: iterations (the minimum-time climb 109 -> 397), the six's IPOPT CPU 10.8 -> 13.4 s, whole
#: calls 15.2 -> 17.6 s (``bench_convergence.py --sections shipped``: 16.6 -> 22.6 s), and
#: worse optima at the shipped intervals: the minimum-time climb 366.5 -> 376.7 s (+2.8 %),
#: the switchback 15.83 -> 16.00 MJ (+1.1 %; the U-turn 57.6 -> 55.3 kJ, after a refinement
#: to 120 intervals); on the grid the climb 356.1 -> 384.2 s at 100
#: intervals (+7.9 %), the same at 400 (332.4 / 332.9), the switchback within 0.2 % at
#: 100-400 and failed at 50. Held out (``bench_heldout.py --variant DEFAULT_DEGREE=2``): seed 1
#: the same statuses, CPU 83.2 -> 58.1 s, the objective +5.5 % on one energy case, -1.5 to 0 %
#: elsewhere; seed 2 one optimal case failed (27 -> 46 s), one minimum-time case +1.95 %, CPU
#: 145.1 -> 136.8 s. Degree 1 failed the 5x re-check after its refinements on two of the six
#: (the minimum-time climb, the switchback). The worse optima are other local optima, not
#: degree 2's discretisation: degree 2 from degree 3's optimum (``WARM_OPTIONS``) stays there,
#: the climb 366.51 s, the switchback 15.82 MJ, in 28 and 39 iterations (and degree 3 from
#: degree 2's stays at 376.5 s, 16.03 MJ): the lower degree reaches a worse basin from the
#: default guess. Not adopted; ``DEFAULT_DEGREE = 2`` or ``[solver] degree = 2`` remain for a
#: user who measures it on their problem.
DEFAULT_DEGREE = 3
#: With linear controls: local times (in (0, 1)) of each interval where every limit holds too,
#: besides the collocation points (the middles of the two long gaps between the Radau points
#: 0, 0.155, 0.645, 1 of degree 3). Why: where the control bends (the switchback's turn: the
#: curvature rising ever faster, then dropping at the turn's end) the linear interpolant of the
#: control lies on one side of it between the nodes, so the optimum holds a limit at the Radau
#: points and breaks it between them. Measured on the shipped switchback (80 intervals, 5x finer
#: re-check): with no check point traction broken by 0.0032 G between the points at 15.12 MJ
#: (failed; after refinements to 160 and 320 intervals still 0.0020 and 0.0011 G), with 0.4
#: by 0.0011 G (failed, at tau = 0.8 at the end of the turn), with 0.4 and 0.82 by 0.0003 G
#: (optimal within tolerance, 15.17 MJ).
CHECK_POINTS = (0.4, 0.82)
#: With controls at the collocation points (``CONTROLS`` = "points"): every limit also at
#: ``CHECK_POINTS``, the controls there from each interval's polynomial (``controls_at``).
#: Measured at 100 intervals (``POINT_DEGREE`` 1): without them the minimum-time climb still
#: broke traction between the points by 0.0019 G after refinements to 400 (failed); with them
#: by 0.0017 G unrefined (switchback 0.0018 G) and optimal after one refinement; with three,
#: (0.32, 0.48, 0.82), still 0.0017 G unrefined (switchback 0.0033 G): the bulge moves to the
#: next gap.
POINT_CHECKS = True
#: With controls at the collocation points: the degree of each interval's control polynomial
#: (at most d - 1, the polynomial through the d points; lower: the points' values held on a
#: polynomial of that degree by linear equalities, ``transcribe``). None: d - 1. 1: linear on
#: each interval, discontinuous at the nodes (a superset of "constant" and of "linear"), within
#: the caps wherever its ends are; measured against d - 1 in the ``CONTROLS`` comment.
POINT_DEGREE = 1
#: Relative inflation of obstacle radii in the NLP (see ``transcribe``).
OBSTACLE_INFLATION = 0.01
#: Slip above which the objective's sprocket power is capped (see ``_point_function``).
SLIP_CAP = 0.9
#: Slip of each track as NLP variables with the thrust law as an equality (``_point_function``).
IMPLICIT_SLIP = True
#: Bounds of the slip variables: |i| <= 1 holds wherever |F| <= Fmax (the law is monotone and
#: Fmax is its value at i = 1), so the bound cuts off nothing a feasible point needs.
SLIP_BOUND = 1.0
#: Symbol type of the NLP on analytic terrain: SX (the mapped point functions inlined, one
#: expanded graph whose derivatives CasADi builds by coloring) or MX (calls of the mapped SX
#: functions, with ``POINTWISE_HESSIAN``). DEM problems always use MX (see ``_solve``).
#: Measured on the switchback (80 intervals): the same time per iteration (14 against 12-14 ms of
#: CPU), the build 1.4 s (SX) against 0.08 s (MX).
NLP_SYM = ca.MX
#: On a DEM the speed bounds only at the nodes, not at the collocation points (``transcribe``):
#: the speed is linear on each interval (constant acceleration), so the node bounds bound it at
#: every point, and the last point of each interval is the next node (continuity), whose equal
#: bound made the active set degenerate where a route drives at the speed cap. Measured on the
#: Jacksboro benchmark pairs 9, 10, 16 (the 120-interval refinement from the 60-interval
#: solution, margin 1e-3): IPOPT cycled at mu = 1e-11 to the 600-iteration cap (full steps
#: alternating, objective steady to 1e-7) on all three, and the restart on two; with the bounds
#: at the nodes only: 97, 71 and 198 iterations (the first solves 231, 42, 170 against 326, 64, 81).
NODE_SPEED_BOUNDS_ONLY = True
#: The state at each node after the first as the last Radau point (tau = 1) of the interval
#: before, one NLP variable (``transcribe``), instead of a variable of its own tied to that point
#: by the continuity equality: 4 variables and 4 equality rows fewer per interval, and no
#: obstacle row twice on one point. Measured, not adopted (``benchmarks/bench_iteration.py
#: steep_climb_switchback uturn_20deg plane_obstacles --variant SHARED_NODES=true``, all stages
#: of each solve): the KKT system of the switchback's energy solve 7197 -> 6557 rows, but the
#: CPU per iteration within this loaded machine's noise (17.3 -> 17.7, 14.5 -> 12.7, 22.6 ->
#: 24.0 ms) and more iterations on all three (266 -> 307, 621 -> 739, 221 -> 292), the
#: switchback 15.8948 -> 15.8773 MJ, the U-turn 58.2 -> 62.9 kJ, the obstacles 3.1997 -> 3.1998
#: MJ. (With the continuity rows each node's state is a copy whose bounds IPOPT's barrier counts
#: twice; without them the iterates differ from the first step on.)
SHARED_NODES = False
#: One duration variable per interval (linked by equalities) instead of one for all (``transcribe``).
STAGEWISE_TIME = True
#: Traction limits as bounds on the slip variables where there are slip variables (``traction_slip``).
SLIP_TRACTION_BOUNDS = True
#: On analytic terrain with an MX NLP: the exact Hessian from per-point SX Hessians
#: (``pointwise.lagrangian_hessian``) instead of CasADi's Hessian of the whole graph.
POINTWISE_HESSIAN = True
#: With ``POINTWISE_HESSIAN``: each point's block of the Lagrangian Hessian projected onto the
#: positive semidefinite cone (``pointwise.lagrangian_hessian(convexify=...)``: True the whole
#: block, or the names of the stage's outputs whose terms are projected, e.g. ("sp", "hrate")),
#: so that the KKT matrix has the right inertia at the first factorisation. Why: the shipped
#: problems factorise 1.8 times an iteration (``bench_iteration.py --factorisations``), every
#: regularised iteration first at delta_w = 0 with one negative eigenvalue too many (the
#: U-turn's release: always exactly one, delta_w 0.01-1 needed). That direction (the reduced
#: Hessian's eigenvectors at iterates of the U-turn at 20 and 60 intervals, 90 % on the
#: curvature controls of one or two adjacent intervals, the rest their yaw and speed) carries
#: the curvature of the track forces in kappa: the lateral resistance coefficient saturates in
#: |kappa| (``lateral_resistance_coefficient``), so the driving track's power (the energy
#: slacks' rows ``sp``), its thrust-law residual (``r``) and traction margin (``g``) are
#: concave in kappa there. Measured, not adopted (round 7, ``bench_iteration.py --variant
#: POINTWISE_CONVEX=...``): True: 1.00 factorisations an iteration and the linear solves a third
#: cheaper, but the switchback 312 -> 6473 iterations (three solves at their caps, 16.23 MJ
#: against 15.83), the U-turn 300 -> 490; only ("sp", "hrate"): the gentle climb 41 -> 2692
#: iterations; only ("r",): the six shipped 1173 -> 3515 iterations (the U-turn 2398) at 1.38
#: factorisations an iteration. The energy's curvature is what the Newton steps need.
POINTWISE_CONVEX = False
#: The mapped point functions carry their own (mapped SX) Jacobian (``_mapped``).
CUSTOM_JACOBIAN = True
#: With ``POINTWISE_HESSIAN``: the objective's gradient from per-point SX gradients of the outputs
#: it reads (``pointwise.objective_gradient``) instead of CasADi's reverse sweep through the whole
#: mapped point function. The same numbers (to the last bit on the shipped problems), so the
#: same iterations; measured on the switchback (80 intervals, energy solve, 152 iterations):
#: ``grad_f`` 0.25 -> 0.025 s of CPU in 308 calls (solve 2.3 -> 2.0 s).
POINTWISE_GRADIENT = True
#: With ``POINTWISE_HESSIAN``: the point functions and their Jacobians, Hessians and objective
#: gradients compiled to C (``point_derivatives``) when the NLP has at least ``COMPILE_POINTS``
#: collocation points and nodes, N (d + 1), or when their libraries are in the cache already.
#: The compiler is paid on the first solve of every problem (its soil, vehicle, slope and limits
#: are constants of the point function: each case of a study is a new one) and the compiled
#: functions give the virtual machine's values, so the same iterates. Measured (round 6, this
#: machine, load 8-11, ``benchmarks/bench_iteration.py --cold CASES --variant
#: COMPILE_POINTS=0`` against 600, gcc's CPU counted, ``COMPILE_FLAGS``): the same iterations,
#: statuses and objectives everywhere; CPU per iteration the six shipped plane problems 14.9 ->
#: 9.8 ms (1346 iterations; the switchback's Hessian 5.7 -> 0.5 ms, Jacobian 2.9 -> 0.8 ms),
#: held-out ``--heldout 1 10`` 25.4 -> 15.8 ms (3175 iterations), ``--heldout 2 10`` 24.8 ->
#: 18.9 ms (6307 iterations); gcc 0.5-1.6 s a problem; whole calls + gcc: the six 23.8 -> 23.1 s
#: (the gentle climb 0.87 -> 0.66 + 1.12 s, the side slope 1.20 -> 0.88 + 1.16 s, the U-turn
#: 7.74 -> 5.36 + 1.06 s), seed 1 83.8 -> 63.9 s, seed 2 163.9 -> 140.2 s. (Before, with
#: ``compiled.FLAGS`` and on a faster machine, a compiled iteration saved about 2 ms and the
#: threshold was 600.) Hence 240 points: every problem from 60 intervals at degree 3 (the
#: shipped ones and the held-out draws of 60-100 intervals) compiles, the small grids of the
#: tests and quick looks (the compiler dearer than their few iterations) do not.
COMPILE = True
COMPILE_POINTS = 240
#: With ``POINTWISE_HESSIAN`` on analytic terrain: the vehicle, the soil, the limits, a plane's
#: gradient and the objective's efficiencies are parameters of the point functions (an input
#: fed with the case's numbers, ``parametric``) rather than numbers folded into their graphs, so
#: that every case of one model structure (terrain type, set of limits, objective type) has
#: the same C source and shares one compiled library: a study over soils and slopes compiles
#: once per soil model. Measured, not adopted (round 8, benchmarks/results/bench_sweep.md): the
#: shipped study 46 -> 14 libraries, gcc 13.3 -> 5.8 s, but other iterates everywhere (CasADi
#: folds products of constants, c1 * (c2 * x) -> (c1 c2) * x, which symbols do not: values differ
#: by 1e-16 relative, and the nonconvex solves follow other paths: the switchback 107 -> 63
#: iterations and another optimum, 15.8325 -> 15.8101 MJ; the U-turn 259 -> 968 iterations),
#: and evaluations 5-35 % dearer (the virtual machine's Jacobian 0.8 -> 1.2 ms an iteration on
#: the side slope at 30 intervals). ``COMPILE_CONSTANTS_AS_INPUTS`` shares the libraries with
#: the folded graph's values.
COMPILE_PARAMETRIC = False
#: With ``POINTWISE_HESSIAN``: each library of ``point_derivatives`` compiled from its SX
#: Functions with their constants as an input (``pointwise.lift_constants``): the numbers the
#: vehicle, soil, slope and limits put in the graph are fed at evaluation, the C source is the
#: structure's, and one library serves every case of that structure (same terrain type, set of
#: limits, objective, soil model; numbers that change the structure, a zero, an exponent 1/n = 2,
#: two constants equal by chance that CSE merges, compile their own). The same operations on
#: the same numbers: the values, hence the iterates, of the folded graph to the last bit.
#: (Measured: benchmarks/results/bench_sweep.md, round 8.)
COMPILE_CONSTANTS_AS_INPUTS = True
#: With ``COMPILE_PARAMETRIC``: the parts of a point function that read only parameters
#: (``casadi.extract_parametric``) are computed once per problem and fed as more parameters.
HOIST_PARAMETRIC = True
#: Below ``COMPILE_POINTS`` (and not cached): the point functions and their derivatives start in
#: the virtual machine, and each library (each Hessian, the rest together) is compiled in the
#: background once its evaluations have cost as much CPU as its compiler is expected to
#: (``COMPILE_CPU_PER_INSTRUCTION`` times its instructions; ``compiled.Deferred``, the
#: ski-rental rule), then evaluated compiled: the same values, so the same iterates. Measured,
#: not adopted (``bench_iteration.py --cold``, load 9-11, the same 1346 iterations): the six
#: shipped plane problems IPOPT CPU 21.7 s and whole calls 26.2 s + 3.2 s of gcc, against 20.1
#: and 23.8 s in the virtual machine and 13.2 and 17.0 + 6.1 s compiled up front
#: (``COMPILE_POINTS = 0``); held-out seed 1 case 1 6.8 s of IPOPT CPU against 6.6 (virtual
#: machine) and 3.9 (up front). Each library runs its budget in the virtual machine before its
#: compiler starts, in each stage of the staged solve, and the evaluations go through Python
#: callbacks (``compiled.DeferredMap``).
DEFERRED_COMPILE = False
#: gcc CPU per instruction of a quasi-steady library at ``COMPILE_FLAGS``, s: the switchback's
#: stage Hessian 0.36 s for 2,757 instructions, the rest (point functions, Jacobians) 0.63 s for
#: ~3,000.
COMPILE_CPU_PER_INSTRUCTION = 1.6e-4
#: Compiler flags of every library of ``point_derivatives``. Measured on the switchback's (80
#: intervals) libraries, gcc CPU and the mapped evaluation over its 240 collocation points: the
#: stage Hessian (2,757 instructions a point) -O0 0.20 s, 1.15 ms; -Og 0.36 s, 0.33 ms; -O1
#: 0.56 s, 0.47 ms; -O2 0.86 s, 0.33 ms (the virtual machine 5.2 ms); the other library (point
#: functions, Jacobians, objective gradient) -O0 0.26 s, Jacobian 0.96 ms; -Og 0.63 s, 0.50 ms;
#: -O1 0.77 s, 0.49 ms (virtual machine 2.5 ms). (The transient engine's much larger functions
#: keep ``compiled.FLAGS``.)
COMPILE_FLAGS = ("-Og", "-fPIC", "-shared")
#: The control-rate regularisation's weight is relative to the objective at the initial guess
#: (``rate_regularisation``), so that it costs the same fraction of a small objective as of a
#: large one. Analytic terrain only: on a DEM the weight stays absolute, as the route benchmark
#: was measured (held-out Jacksboro pair 5 of ``benchmarks/bench_planner.py --held-out``: no
#: answer in 120 s of CPU with the relative weight, optimal in 8 s with the absolute one).
REGULARISATION_RELATIVE = True
#: IPOPT's objective scaled to about one at the initial guess (``obj_scaling_factor`` = 1 / |J0|
#: within ``OBJECTIVE_SCALING_RANGE``; an ``ipopt`` option of the caller wins). The energy per
#: G * 100 m is 4e-3 on the 20-degree U-turn: IPOPT's barrier parameter starts at 0.1 and its
#: gradient-based scaling only ever scales an objective down, so the barrier dominated the
#: objective for the first 400 iterations (the scaled objective rose from 0.013 to 6.2 at
#: mu = 0.1, the Hessian regularised by up to 5e4). The transient transcription does the same.
#: Analytic terrain only: on a DEM (with the adaptive barrier, ``DEM_IPOPT``) the scaled
#: objective made the quick route of examples/dem_route.py (a 60-interval Jacksboro route, energy
#: + 2 kW x T, J = 63.9 MJ) stop at 600 iterations twice, where it converges in 26 unscaled.
OBJECTIVE_SCALING = True
OBJECTIVE_SCALING_RANGE = (1e-2, 1e4)


@dataclass(frozen=True)
class Collocation:
    """Radau direct collocation with ``intervals`` intervals of ``degree`` points (None: take the
    problem's solver options). ``ipopt`` adds/overrides IPOPT options."""

    intervals: int | None = None
    degree: int | None = None
    ipopt: tuple = ()

    def __post_init__(self):
        if self.intervals is not None and (isinstance(self.intervals, bool) or
                                           not isinstance(self.intervals, int) or
                                           not 2 <= self.intervals <= 5000):
            raise ValueError(f"Collocation.intervals = {self.intervals!r}; accepted: an integer in "
                             "[2, 5000]")
        if self.degree is not None and (not isinstance(self.degree, int) or not 1 <= self.degree <= 5):
            raise ValueError(f"Collocation.degree = {self.degree!r}; accepted: an integer in [1, 5]")

    def solve(self, problem, guess):
        """Transcribe and solve; returns a ``trackopt.Result``.

        Minimum time first (``wants_homotopy``): an energy or weighted problem is first solved
        for minimum time from ``guess`` on the first grid, and starts from that solution
        (``WARM_OPTIONS``); ``stats["homotopy"]`` records that stage, whose time the solve time
        includes. When it does not converge the energy problem starts from ``guess``. With
        ``STAGE_FRACTION`` (off by default, measured) both stages run on a coarser grid and the
        problem's grid starts from their solution re-sampled. Fallback (``STAGE_FALLBACK``): when
        the solve started from coarse or re-timed stages does not converge, the default stages
        (on the problem's grid, not re-timed) are solved and the problem again from theirs;
        ``stats["fallback"]`` says what was tried first and ``Result.refinements`` lists both
        attempts (the first's last ``then="fallback"``); the solve time covers both.

        Grid sequence: above ``SEQUENCE_ABOVE`` intervals the problem is first solved on half
        the intervals (recursively, ``grid_sequence``) and each finer grid starts from the
        coarser solution with ``WARM_OPTIONS`` and ``SEQUENCE_IPOPT`` (or from its variables
        and multipliers resampled: ``SEQUENCE_WARM``); ``Result.refinements`` lists the coarse solves
        (``then="refined"``). A coarse solve that does not converge leaves the finer grids to
        start from the last converged one (or the given guess).

        Restart: a solve that stops at ``max_iter`` is restarted on the same NLP from its last
        iterate, variables and multipliers (IPOPT's warm start, ``RESTART_OPTIONS``),
        ``problem.solver.restart`` times at most.

        Mesh refinement: when IPOPT converges but the re-check on the 5x finer grid finds a limit
        broken between the collocation points (terrain that changes faster than the grid, e.g.
        a DEM's cells), the problem is solved again on twice the intervals, warm-started from
        that solution (``problem.solver.refine`` times at most), keeping ``REFINE_MARGIN`` on
        every limit at the points (a Jacksboro benchmark pair broke side slide between points by
        0.0038 G at 60 intervals and still by 0.0011 G at 240: where a limit binds along a
        stretch the overshoot between points shrinks slowly with h); ````Result.refinements`` lists
        each attempt (intervals, status, iterations, solve time, worst fine-grid margin) and the
        solve time covers all of them.

        Turns (``TURN_PLAIN``, off by default, measured): an energy or weighted turn is also
        solved without the homotopy and the better optimum kept (``stats["plain"]``).
        """
        if not wants_plain(problem):
            return self._staged(problem, guess)
        if TURN_PLAIN == "instead":
            plain = self._plain(problem, guess, problem.solver.max_iter, restarts=None)
            if str(plain.status) == "optimal":
                return plain
            return self._with_plain(problem, guess, self._staged(problem, guess), plain)
        return self._with_plain(problem, guess, self._staged(problem, guess))

    def _plain(self, problem, guess, cap, restarts=0):
        """The solve of ``problem`` without the homotopy from ``guess``, at most ``cap``
        iterations and ``restarts`` restarts (None: the problem's) (``TURN_PLAIN``)."""
        N = self.intervals or problem.solver.intervals
        d = self.degree or problem.solver.degree or DEFAULT_DEGREE
        progress.current().stage("plain start", f"{N} intervals from the guess, without the "
                                                f"homotopy (a turn), at most {cap} iterations")
        plain = self._pipeline(problem.with_options(homotopy="none"), guess, N, d, False,
                               restarts=restarts, max_iter=cap).replace(problem=problem)
        plain.stats["plain_max_iter"] = int(cap)
        return plain

    def _with_plain(self, problem, guess, result, plain=None):
        """``result`` (the staged solve of a turn) or the solve of the problem without the
        homotopy from ``guess`` (``TURN_PLAIN``; ``plain``: that solve when it is done), whichever
        is optimal at the lower objective; ``stats["plain"]`` records the solve without the
        homotopy (status, objective, iterations, its cap, solve time, ``kept``: it is the Result;
        when kept, ``staged``: the staged solve's), and the solve time covers both."""
        budget = iterations(result)
        if plain is None:
            plain = self._plain(problem, guess, int(min(
                problem.solver.max_iter, max(TURN_PLAIN_MIN_ITER, TURN_PLAIN_ITER_FACTOR * budget))))
        cap = plain.stats.pop("plain_max_iter", None)
        record = dict(status=str(plain.status), return_status=plain.stats.get("return_status"),
                      objective=_objective_of(problem, plain), iterations=iterations(plain),
                      max_iter=cap, solve_time=float(plain.stats.get("solve_time", 0.0)))
        staged = dict(status=str(result.status), objective=_objective_of(problem, result),
                      iterations=budget, solve_time=float(result.stats.get("solve_time", 0.0)))
        better = (str(plain.status) == "optimal"
                  and (str(result.status) != "optimal"
                       or record["objective"] < staged["objective"]))
        total = record["solve_time"] + staged["solve_time"]
        if better:
            plain.stats["plain"] = dict(record, kept=True, staged=staged)
            plain.stats["solve_time"] = total
            return plain
        result.stats["plain"] = dict(record, kept=False)
        result.stats["solve_time"] = total
        return result

    def _staged(self, problem, guess):
        """The solve of ``solve`` but the plain start of a turn (``TURN_PLAIN``)."""
        N = self.intervals or problem.solver.intervals
        d = self.degree or problem.solver.degree or DEFAULT_DEGREE
        first = grid_sequence(N)[0]
        staged = wants_homotopy(problem) and (stage_intervals(first) != first or TIME_STAGE_RETIME)
        if not (staged and STAGE_FALLBACK):
            return self._pipeline(problem, guess, N, d, staged)
        tried = self._pipeline(problem, guess, N, d, True, restarts=STAGE_FALLBACK_RESTARTS,
                               max_iter=STAGE_FALLBACK_MAX_ITER)
        if tried.stats.get("return_status") in CONVERGED:
            return tried
        # the coarse / re-timed stages led the problem's grid astray: the default pipeline
        progress.current().stage("fallback", f"the stages on {first} intervals, not re-timed")
        h0 = tried.stats.get("homotopy") or {}
        before = list(tried.refinements or (_alone(tried),))
        cap = min(STAGE_FALLBACK_MAX_ITER or math.inf, problem.solver.max_iter)
        # the first try's minimum-time stage failed, so its solves started from the guess, and
        # none stopped at its cap: a fallback whose stage fails too would repeat them
        repeats = (FALLBACK_SKIP_REPEAT and h0.get("objective") == "time"
                   and not h0.get("converged") and all((a.iterations or 0) < cap for a in before))
        if repeats and h0.get("intervals") == first:
            # the fallback's minimum-time stage is the first try's (same grid, same guess)
            return self._repeated(problem, tried, before, None, first)
        result = self._pipeline(problem, guess, N, d, False,
                                refine=None if FALLBACK_REFINE else 0, stage_only=repeats)
        what = (f"first the stages on {h0.get('intervals')} intervals"
                + (" with the re-timed minimum-time path" if TIME_STAGE_RETIME else "")
                + f" ({tried.status}: {tried.stats.get('return_status')}), then the default stages")
        before[-1] = dataclasses.replace(before[-1], then="fallback")
        if isinstance(result, dict):        # (``stage_only``: the fallback's stage failed too)
            return self._repeated(problem, tried, before, result, first, what)
        after = list(result.refinements or (_alone(result),))
        result.stats["fallback"] = dict(tried=what, status=str(tried.status),
                                        return_status=tried.stats.get("return_status"),
                                        iterations=sum(h.iterations or 0 for h in before),
                                        solve_time=float(tried.stats.get("solve_time", 0.0)),
                                        homotopy=h0)
        result.stats["solve_time"] = (float(result.stats.get("solve_time", 0.0))
                                      + float(tried.stats.get("solve_time", 0.0)))
        result = result.replace(refinements=tuple(before + after))
        if str(result.status) != "optimal":
            its, stages = iterations_account(result)
            skipped = ("; not refined: the fallback failed the 5x finer re-check too"
                       if result.stats.get("fine_grid_failed") and not FALLBACK_REFINE
                       and problem.solver.refine else "")
            result = result.replace(message=f"{result.message} (tried {what}; IPOPT iterations "
                                            f"{its} in all: {stages}{skipped})")
        return result

    def _repeated(self, problem, tried, before, homotopy, first, what=""):
        """The answer of a fallback that would repeat the first try's solves
        (``FALLBACK_SKIP_REPEAT``): the first try's Result, and a message that says so. With
        ``homotopy`` the fallback's minimum-time stage on ``first`` intervals ran and did not
        converge (recorded, the first try's attempts ``before`` then in ``stats["fallback"]``);
        without, that stage would be the first try's own (the same grid) and nothing ran."""
        if homotopy is None:
            result = tried
            why = (f"the fallback (the default stages) was not run: its minimum-time stage on "
                   f"{first} intervals is the first try's, which did not converge, and the rest "
                   f"would repeat the first try's solves from the same guess")
        else:
            stats = dict(tried.stats, homotopy=homotopy,
                         fallback=dict(tried=what, status=str(tried.status),
                                       return_status=tried.stats.get("return_status"),
                                       iterations=sum(h.iterations or 0 for h in before),
                                       solve_time=float(tried.stats.get("solve_time", 0.0)),
                                       homotopy=tried.stats.get("homotopy") or {}, repeated=True))
            stats["solve_time"] = (float(tried.stats.get("solve_time", 0.0))
                                   + homotopy["solve_time"])
            result = tried.replace(stats=stats, refinements=tuple(before))
            why = (f"tried {what}: their minimum-time stage on {first} intervals did not converge "
                   f"either, so the rest would repeat the first try's solves from the same guess")
        its, stages = iterations_account(result)
        return result.replace(message=f"{tried.message} ({why}; IPOPT iterations {its} in all: "
                                      f"{stages})")

    def _pipeline(self, problem, guess, N, d, staged, restarts=None, max_iter=None, refine=None,
                  stage_only=False):
        """The solve of ``solve`` (its docstring): with ``staged`` the homotopy's stages on
        ``stage_intervals`` and the minimum-time path re-timed (``TIME_STAGE_RETIME``), else on
        the first grid and not re-timed; ``restarts``: the restarts at the iteration cap of the
        solves after the stages (None: ``problem.solver.restart``; mesh refinement keeps its
        own); ``max_iter``: their iteration cap (None: the problem's); ``refine``: the mesh
        refinements at most (None: ``problem.solver.refine``); ``stage_only``: when the
        minimum-time stage does not converge, return its record (a dict) instead of solving on."""
        cap = ({} if max_iter is None
               else {"max_iter": int(min(max_iter, problem.solver.max_iter))})
        history = []
        opts = dict(self.ipopt)
        levels = grid_sequence(N)
        homotopy = None
        reg = None          # the regularisation's scales of the first solve, kept by the others
        warm = None         # (guess, x0 and multipliers) of a warm release (``RELEASE_WARM``)
        if wants_homotopy(problem):
            # the stages' grid (coarser: ``STAGE_FRACTION``)
            ns = stage_intervals(levels[0]) if staged else levels[0]
            guided = guided_problem(problem, levels[0] / ns)
            if TIME_STAGE:
                guess, homotopy = self._time_first(guided or _per_interval(problem, levels[0] / ns),
                                                   guess, ns, d,
                                                   retime=staged and TIME_STAGE_RETIME)
            if not STAGE_GUIDED_COARSE:     # only the minimum-time stage on the coarse grid
                ns = levels[0]
                guided = guided_problem(problem)
            if not TIME_STAGE:
                homotopy = dict(objective=None, intervals=ns, status="skipped",
                                converged=True, duration=None, iterations=0, solve_time=0.0)
            if stage_only and not homotopy["converged"]:
                return homotopy
            if homotopy["converged"]:
                # (the guided stage from the guess itself starts cold)
                opts = {**WARM_OPTIONS, **dict(self.ipopt)} if TIME_STAGE else dict(self.ipopt)
                if guided is not None:
                    guess, reg, kept, warm = self._guided(guided, guess, ns, d,
                                                    {**opts, **GUIDED_IPOPT, **dict(self.ipopt)},
                                                    homotopy, final_grid=ns == levels[0])
                    if ns != levels[0]:
                        # a coarse guided stage: its solution is a guess of the problem's grid
                        # (the release always runs, warm: ``WARM_OPTIONS``)
                        opts = {**WARM_OPTIONS, **STAGE_RELEASE_IPOPT, **dict(self.ipopt)}
                    if kept is not None and len(levels) == 1:
                        r, attempts = kept
                        return self._finish(r.replace(problem=problem), attempts, homotopy,
                                            levels[0])
        seq = None          # IPOPT's warm start of a sequence stage (``SEQUENCE_WARM``)
        for i, n in enumerate(levels[:-1]):     # the coarse grids of a fine solve
            progress.current().stage("grid sequence", f"{n} intervals, then twice as many")
            coarse = self._restarted(*self._release(problem, guess, warm), n, d,
                                     {**self._release_opts(opts, warm)[0], **cap}, history,
                                     reg_scale=reg,
                                     warm=warm[1] if warm else seq, restarts=restarts)
            warm = None
            history.append(_attempt(coarse, n, then="refined"))
            reg = reg or coarse.stats.get("regularisation_scale")
            if coarse.stats.get("return_status") not in CONVERGED:
                if seq is not None:     # (no multipliers from the last converged one)
                    seq, opts = None, {**WARM_OPTIONS, **SEQUENCE_IPOPT, **dict(self.ipopt)}
                break           # the finer grids from the last converged one (or the guess)
            guess = _guess_from_result(coarse)
            seq, opts = _sequence_start(coarse, levels[i + 1], guess, dict(self.ipopt))
        result = self._restarted(*self._release(problem, guess, warm), N, d,
                                 {**self._release_opts(opts, warm)[0], **cap}, history,
                                 reg_scale=reg,
                                 warm=warm[1] if warm else seq, restarts=restarts)
        reg = reg or result.stats.get("regularisation_scale")
        refined = 0
        refine = problem.solver.refine if refine is None else refine
        while (result.stats.get("fine_grid_failed") and refined < refine and 2 * N <= 5000):
            history.append(_attempt(result, N, then="refined"))
            refined += 1
            N *= 2
            progress.current().stage("refinement", f"{N} intervals (the 5x finer re-check broke "
                                                   f"a limit)")
            warm = _guess_from_result(result)
            # a refined solve that stops at the cap is restarted like any other (Jacksboro
            # benchmark pair 9: the 120-interval refinement stopped at 600 iterations)
            result = self._restarted(problem, warm, N, d,
                                     {**WARM_OPTIONS, **(DEM_REFINE_IPOPT if _external_terrain(
                                         problem.terrain) else {}), **dict(self.ipopt)},
                                     history, margin=REFINE_MARGIN, reg_scale=reg,
                                     stall_from=DEM_REFINE_STALL_FROM,
                                     stall_iter=DEM_REFINE_STALL_ITER)
        return self._finish(result, history, homotopy, N)

    @staticmethod
    def _release(problem, guess, warm):
        """(problem, guess) of the solve after the guided stage: with a warm release the guess
        the guided NLP was built from (so that its solution's variables fit the new NLP)."""
        return (problem, guess if warm is None else warm[0])

    def _release_opts(self, opts, warm):
        """(IPOPT options,) of the solve after the guided stage: IPOPT's warm start
        (``RELEASE_IPOPT``) with a warm release."""
        return (opts if warm is None else {**RESTART_OPTIONS, **RELEASE_IPOPT, **dict(self.ipopt)},)

    @staticmethod
    def _finish(result, history, homotopy, N=None):
        """The Result with its attempts (``history``) and homotopy record, solve times summed."""
        if history:
            history.append(_attempt(result, N))
            result.stats["solve_time"] = sum(h.solve_time for h in history)
            result = result.replace(refinements=tuple(history))
        if homotopy is not None:
            result.stats["homotopy"] = homotopy
            result.stats["solve_time"] = result.stats.get("solve_time", 0.0) + homotopy["solve_time"]
        for k in _WARM_KEYS:          # the warm-start arrays stay out of the Result
            result.stats.pop(k, None)
        return result

    def _guided(self, guided, guess, N, d, opts, homotopy, final_grid=True):
        """The guided stage of the homotopy (``guided_problem``): the problem with a yaw bound
        per interval on ``N`` intervals from ``guess``; recorded in ``homotopy["guided"]`` (its
        iterations and time added to the homotopy's). Returns (the guess for the solve without
        the bound: that solution when IPOPT converged, else ``guess``; that solve's
        regularisation scales or None; (that solution, its capped attempts) when it is optimal
        and the bound is active at no interval, else None).

        A solution on which the bound is nowhere active (every yaw step below
        ``1 - GUIDE_SLACK`` of it) is a local optimum of the problem without it too (an inactive
        inequality has a zero multiplier), so the solve without the bound would stop where it
        starts: ``Collocation.solve`` keeps it (``homotopy["guided"]["released"]`` False) when
        ``final_grid`` (the stage ran on the problem's own first grid; a coarse stage's solution
        is always released)."""
        progress.current().stage("homotopy", f"{N} intervals with a yaw bound per interval")
        guided = _with_rate(guided, GUIDED_RATE_REGULARISATION)
        attempts = []
        if GUIDED_MAX_ITER:
            # a capped stage: its last iterate is the guess of the release (no restart)
            r = self._restarted(guided, guess, N, d, {**opts, "max_iter": GUIDED_MAX_ITER},
                                attempts, restarts=0)
        else:
            r = self._restarted(guided, guess, N, d, opts, attempts)
        converged = (r.stats.get("return_status") in CONVERGED
                     or bool(GUIDED_MAX_ITER) and r.stats.get("return_status")
                     == "Maximum_Iterations_Exceeded" and "yaw" in r.trajectory)
        its = sum(h.iterations or 0 for h in attempts) + r.stats["iterations"]
        t = sum(h.solve_time for h in attempts) + r.stats["solve_time"]
        homotopy["guided"] = dict(intervals=N, status=str(r.status), converged=converged,
                                  iterations=its, solve_time=t,
                                  max_heading_step=float(guided.limits.max_heading_step))
        homotopy["iterations"] += its
        homotopy["solve_time"] += t
        if not converged:
            return guess, None, None, None
        step = float(guided.limits.max_heading_step)
        d_yaw = np.abs(np.diff(np.asarray(r.trajectory["yaw"], float)[::d]))
        active = bool(d_yaw.size and d_yaw.max() >= (1.0 - GUIDE_SLACK) * step)
        homotopy["guided"].update(largest_yaw_step=float(d_yaw.max()) if d_yaw.size else 0.0,
                                  released=active or str(r.status) != "optimal"
                                  or not final_grid or GUIDED_RATE_REGULARISATION is not None)
        kept = None
        if not homotopy["guided"]["released"]:
            # that solve is the answer: its iterations and time are the Result's own, not the
            # homotopy's
            kept = (r, attempts)
            homotopy["iterations"] -= its
            homotopy["solve_time"] -= t
        note = (f"the {N}-interval solution with a yaw bound per interval, from "
                f"{guess.note or 'the guess'}")
        warm = None
        if RELEASE_WARM and final_grid and homotopy["guided"]["released"]:
            # the same NLP (built from the same guess, so the same scaling) without the yaw
            # rows, from that solution's variables and multipliers
            a, b = r.stats["heading_rows"]
            lam_g = np.asarray(r.stats["lam_g"], float)
            warm = (dataclasses.replace(guess, note=note),
                    dict(x0=r.stats["w"], lam_x0=r.stats["lam_x"],
                         lam_g0=np.concatenate([lam_g[:a], lam_g[b:]])))
        return (_guess_from_result(r, note=note), r.stats.get("regularisation_scale"), kept, warm)

    def _time_first(self, problem, guess, N, d, retime=False):
        """The homotopy's first stage (``wants_homotopy``): the same problem for minimum time on
        ``N`` intervals from ``guess``. Returns (the guess for the energy solve: that solution
        when IPOPT converged, else ``guess``; a record for ``stats["homotopy"]``)."""
        progress.current().stage("homotopy", f"minimum time first, {N} intervals")
        tp = _with_rate(problem.replace(objective=dataclasses.replace(problem.objective,
                                                                     type="time")),
                        TIME_STAGE_RATE_REGULARISATION)
        attempts = []
        if TIME_STAGE_MAX_ITER:
            # capped, then once more from the guess with ``TIME_STAGE_RETRY_IPOPT``
            r = self._restarted(tp, guess, N, d, {**TIME_STAGE_IPOPT, **dict(self.ipopt),
                                                  "max_iter": int(TIME_STAGE_MAX_ITER)},
                                attempts, restarts=0)
            if r.stats.get("return_status") == "Maximum_Iterations_Exceeded":
                attempts.append(_attempt(r, N, then="retried"))
                progress.current().stage("homotopy", f"minimum time again, {N} intervals, "
                                                     f"with {TIME_STAGE_RETRY_IPOPT}")
                r = self._restarted(tp, guess, N, d, {**TIME_STAGE_IPOPT,
                                                      **TIME_STAGE_RETRY_IPOPT,
                                                      **dict(self.ipopt)}, attempts)
        else:
            r = self._restarted(tp, guess, N, d, {**TIME_STAGE_IPOPT, **dict(self.ipopt)},
                                attempts)
        converged = r.stats.get("return_status") in CONVERGED
        record = dict(objective="time", intervals=N, status=str(r.status), converged=converged,
                      duration=float(r.duration) if converged else None,
                      iterations=sum(h.iterations or 0 for h in attempts) + r.stats["iterations"],
                      solve_time=sum(h.solve_time for h in attempts) + r.stats["solve_time"])
        if not converged or not all(k in r.trajectory for k in ("t", "x", "curvature", "accel")):
            return guess, record
        g = _guess_from_result(r, note=f"the {N}-interval minimum-time solution from "
                                      f"{guess.note or 'the guess'}")
        if retime:
            from .guess import retimed
            g = retimed(problem, g, note=g.note + ", re-timed at the guess's speed")
        return g, record

    def _restarted(self, problem, guess, N, d, opts, history, margin=0.0, reg_scale=None,
                   warm=None, restarts=None, stall_from=None, stall_iter=None):
        """Solve on ``N`` intervals; a solve that stops at ``max_iter`` is restarted on the same
        NLP from its last iterate's variables and multipliers (``problem.solver.restart``
        times at most), each capped attempt appended to ``history``. ``warm``: keyword
        arguments ``x0``, ``lam_x0``, ``lam_g0`` of the first solve (``_solve``). On a DEM the
        first solve stops at ``DEM_STALL_ITER`` and is solved again with ``DEM_STALL_IPOPT``
        (from the guess or the last iterate: ``stall_from``, None: ``DEM_STALL_FROM``;
        ``stats["stalled"]``) before the restarts (``stall_iter``: that cap, None: the
        constant's)."""
        stall = _stall_cap(problem, opts, stall_iter)
        result = _solve(problem, guess, N, d, opts if stall is None else {**opts, "max_iter": stall},
                        margin=margin, reg_scale=reg_scale, **(warm or {}))
        if stall is not None and result.stats.get("return_status") == "Maximum_Iterations_Exceeded":
            # a DEM solve that has not converged in ``DEM_STALL_ITER`` iterations is solved on
            # with IPOPT's second-order corrections (``DEM_STALL_IPOPT``); not one of the restarts
            history.append(_attempt(result, N, then="restarted"))
            progress.current().stage("restart", f"{N} intervals, stalled after {stall} iterations:"
                                                f" with {DEM_STALL_IPOPT}")
            last = result.stats
            rest = {k: v for k, v in opts.items() if k.split(".")[-1] == "max_iter"}
            start = stall_from or DEM_STALL_FROM
            if start == "last":
                result = _solve(problem, guess, N, d, {**RESTART_OPTIONS, **DEM_STALL_IPOPT,
                                                       **dict(self.ipopt), **rest},
                                margin=margin, x0=last.get("w"), lam_x0=last.get("lam_x"),
                                lam_g0=last.get("lam_g"), reg_scale=reg_scale)
            else:
                result = _solve(problem, guess, N, d, {**opts, **DEM_STALL_IPOPT}, margin=margin,
                                reg_scale=reg_scale, **(warm or {}))
            result.stats["stalled"] = dict(iterations=last.get("iterations"),
                                           options=DEM_STALL_IPOPT, start=start)
        cap = problem.solver.restart if restarts is None else restarts
        restarts = 0
        while (result.stats.get("return_status") == "Maximum_Iterations_Exceeded"
               and restarts < cap):
            # IPOPT can cycle at a fixed barrier parameter near the optimum when a limit binds
            # along a stretch (Jacksboro benchmark pair 9: 600 iterations at mu = 2e-6, the
            # objective steady to 1e-4, the constraint violation swinging between 1e-9 and 4e-2);
            # a fresh IPOPT from the last iterate converges. The same NLP (same guess, hence the
            # same scaling) from the last iterate's variables AND multipliers (``RESTART_OPTIONS``):
            # measured on the U-turn (60 intervals), the restart took 51 iterations where a
            # restart from the re-sampled trajectory with a margin on every limit took 550
            history.append(_attempt(result, N, then="restarted"))
            restarts += 1
            progress.current().stage("restart", f"from the last iterate, {N} intervals")
            last = result.stats
            result = _solve(problem, guess, N, d, {**RESTART_OPTIONS, **dict(self.ipopt)},
                            margin=margin, x0=last.get("w"), lam_x0=last.get("lam_x"),
                            lam_g0=last.get("lam_g"), reg_scale=reg_scale)
            result.stats["restarted"] = restarts
        return result


#: IPOPT options of the homotopy's minimum-time stage (``Collocation._time_first``; not of a
#: minimum-time problem, whose answer that solve is): that stage only shapes the guess of the
#: energy stages, so it stops where its duration changes by less than 1e-4 (relative) over 5
#: iterations at an error below 1e-3 and constraints within 1e-6 (IPOPT's acceptable point).
#: On held-out plane problems it crept for hundreds of iterations at a fixed barrier parameter
#: with full steps, the duration falling by 1e-4 every 25 (heldout_s2_1: 754 iterations, 65
#: with these options). Measured, IPOPT iterations of the whole solve (``python
#: benchmarks/bench_heldout.py --seed 2 --n 10 --variant 'TIME_STAGE_IPOPT=...'``): 712 -> 461,
#: 1207 -> 630, 893 -> 469, 497 -> 305 on four of seed 2 (CPU of the ten 162.1 -> 127.5 s), the
#: same on the other six, on the ten of seed 1 and on the shipped plane problems (their
#: minimum-time stages converge before), the objectives within 0.11 %.
#: Measured, not adopted (round 6): with ``"mu_init": 1e-2`` (the stage spends its first 30
#: iterations at mu = 0.1 with the duration rising from 1 to 5 guess durations on the
#: switchback) the shipped switchback's guided stage took 1101 iterations (CPU 6.1 -> 21.0 s),
#: the U-turn 58.2 -> 70.9 kJ. Round 7 (coarse stages), for every minimum-time stage
#: (bench_staged.md, "Round 7"): ``"mu_strategy": "adaptive"`` or ``"mu_init": 1e-2`` cut the
#: U-turn's stage at 100 intervals from 1030 iterations to 89 / 90 (it spent 360 iterations at
#: mu = 0.1, 600 more at 10^-1.7 and 10^-2.5), but the five held-out and shipped sets took 227.5
#: -> 286.9 / 246.1 s of CPU (2.2-2.8x on heldout_s2_0, s2_2, s2_5, s2_8) and turns 11 ended
#: higher on 5 of 8: not adopted for every stage (see ``TIME_STAGE_MAX_ITER``).
TIME_STAGE_IPOPT = {"acceptable_tol": 1e-3, "acceptable_iter": 5,
                    "acceptable_obj_change_tol": 1e-4, "acceptable_constr_viol_tol": 1e-6}
#: Iteration cap of the homotopy's minimum-time stage (None: the problem's ``max_iter``, with its
#: restarts); a stage that reaches it is solved once more from the guess with
#: ``TIME_STAGE_RETRY_IPOPT`` over ``TIME_STAGE_IPOPT`` (``Collocation._time_first``), whose
#: iterations the stage's record sums. Why tried: the U-turn's stage at 100 intervals ran 1030
#: iterations (see ``TIME_STAGE_IPOPT``), 89 with adaptive mu. Measured with 300, not adopted
#: (bench_staged.md, "Round 7"): no other stage of the shipped problems (at their intervals),
#: the U-turn at 40-80 intervals, the switchback and side slope at 100, or ``--turns 7`` runs
#: that long (the same solves); the U-turn at 100 intervals 13.3 -> 7.5 s of CPU and at 200
#: 15.3 -> 12.8 s, but 46.8 -> 57.2 and 45.7 -> 56.0 kJ (the long stage happened to lead to the
#: better optimum); turn_s11_3 1.14x the CPU and +0.37 %; heldout_s1_3, which fails either way,
#: 52.1 -> 92.6 s, heldout_s2_4 34.8 -> 40.2 s.
TIME_STAGE_MAX_ITER = None
TIME_STAGE_RETRY_IPOPT = {"mu_strategy": "adaptive"}
#: IPOPT options of the guided stage (``Collocation._guided``) over ``WARM_OPTIONS``. Measured,
#: not adopted: mu_init 1e-3 or 1e-5 instead of 1e-4 moved the iterations both ways on the
#: shipped problems (obstacles 196 -> 122 / 195, side slope 56 -> 89 / 50) and on two held-out
#: ones (heldout_s2_5 683 -> 638 / -, mu_init 1e-2 395; heldout_s2_1 184 -> 224, 1e-2 313).
GUIDED_IPOPT: dict = {}
#: IPOPT iteration cap of the guided stage (None: the problem's ``max_iter``, with restarts);
#: a capped stage hands its last iterate on as the release's guess. Why tried: on a coarse grid
#: the obstacles' guided stage cycled at mu = 1e-4 for 180 iterations (full steps, objective
#: swinging by 2 %). Measured, not adopted, with ``STAGE_FRACTION`` 0.5 and a cap of 80 (40):
#: obstacles 7.96 -> 6.52 s (7.20), the switchback 3.86 -> 3.24 s (2.49) at 15.848 (15.914) MJ
#: against 15.833; held out ``--seed 2`` and ``--turns 7``: the same objectives, CPU within
#: the noise but for heldout_s2_1 (5.6 -> 3.6 s) and heldout_s2_2 (6.9 -> 10.4 s).
GUIDED_MAX_ITER = None
#: The solve that releases the guided stage's yaw bound starts from that solution's variables and
#: multipliers on the same NLP (the same guess, hence scaling) without the yaw rows, with
#: IPOPT's warm start (``RESTART_OPTIONS``, then ``RELEASE_IPOPT``), instead of a new NLP built
#: from that solution. Measured, not adopted: the shipped switchback's release 66 -> 47
#: iterations (the same 15.895 MJ; with mu_init 1e-6 44 and 15.904 MJ), but on held-out
#: problems with ``TIME_STAGE_IPOPT`` (``bench_heldout.py --seed K --n 10 --variant
#: "TIME_STAGE_IPOPT=... & RELEASE_WARM=true"``) CPU of the ten 101.0 -> 99.3 s (seed 1) and
#: 127.5 -> 146.3 s (seed 2; heldout_s2_1 630 -> 998 iterations), objectives within 2 % either
#: way; the 12-interval traverse of tests/test_staged.py 30 -> 45.
RELEASE_WARM = False
RELEASE_IPOPT: dict = {}
#: The homotopy's minimum-time stage is solved (False: the guided stage from the guess itself,
#: cold). Measured, not adopted: on the U-turn it is the stage that leads to the worse optima
#: (energies at 40/50/70/80/100 intervals with it 78.7/71.0/75.3/71.9/63.2 kJ, without it
#: 58.2/57.2/49.1/47.5/57.8; at the shipped 60 intervals 58.2 against 62.3). Without it and the
#: guided stage warm from the guess (``WARM_OPTIONS``), before ``TIME_STAGE_IPOPT``: held-out
#: CPU of the ten 98.2 -> 61.4 s (seed 1), 141.4 -> 107.6 s (seed 2), iterations of the shipped
#: switchback 271 -> 241, obstacles 267 -> 179, but the U-turn 58.2 -> 70.5 kJ, heldout_s1_6
#: +1.1 %, heldout_s2_3 +3.8 %, and heldout_s2_0 stopped at the iteration cap (then restarted);
#: cold (as now) and with ``RELEASE_WARM``: 96.2 -> 117.6 s (seed 1), 162.1 -> 178.8 s (seed 2;
#: heldout_s2_8 642 -> 1567 iterations), the objectives moving either way by up to 7 %.
TIME_STAGE = True
#: The minimum-time stage's path handed on re-timed at the default guess's speed (``retimed``):
#: that solution drives at the speed cap, where the energy optimum is slower. Measured, not
#: adopted: the U-turn's energy lower on every grid (40/50/60/70/80/100 intervals: 78.7 -> 67.9,
#: 71.0 -> 64.6, 58.2 -> 54.5, 75.3 -> 56.9, 71.9 -> 66.5, 63.2 -> 52.2 kJ) and the switchback's
#: 15.895 -> 15.885 MJ; on the random turns of ``bench_heldout.py --turns 7 --n 8`` lower on 6 of
#: 8 (by up to 6.1 %) but 8.2 % higher on one; on the held-out traverses more iterations (seed 1:
#: more on all six solved, one 7.1 % higher; seed 2 CPU 132.1 -> 140.5 s, heldout_s2_0 461 ->
#: 1175 iterations). Adopted in round 6 together with ``STAGE_FRACTION`` 0.5 and
#: ``STAGE_FALLBACK`` (see there).
TIME_STAGE_RETIME = True

#: The homotopy's stages (minimum time, guided) on ``ceil(STAGE_FRACTION * N)`` intervals
#: (``stage_intervals``, at least ``STAGE_MIN_INTERVALS``), N the first grid of the solve, the
#: guided stage's yaw bound per interval scaled by N over that (the same bound per unit time);
#: the release on N starts from that solution re-sampled (``_guess_from_result``) with
#: ``WARM_OPTIONS`` and ``STAGE_RELEASE_IPOPT``. None: the stages on N.
#: Measured, not adopted (benchmarks/results/bench_staged.md, round 6; CPU of the whole call): with
#: 0.5 the shipped switchback 6.1 -> 3.9 s (15.895 -> 15.833 MJ), the U-turn 9.4 -> 3.9 s but 58.2
#: -> 67.9 kJ, obstacles 10.0 -> 8.0 s, the gentle climb and side slope the same; held out
#: (``bench_heldout.py``), CPU and the objectives that moved by more than 0.1 %: ``--seed 1 --n
#: 10`` 86.2 -> 74.1 s, worse on 2 (+2.1, +1.8 %); ``--seed 2 --n 10`` 72.1 -> 41.8 s on the eight
#: both solved, worse on 1 (+0.8 %), better on 1 (-0.1 %); ``--turns 7 --n 8`` 30.7 -> 18.5 s,
#: worse on 5 (+0.8 to +7.4 %), better on 1 (-2.6 %); ``--turns 11 --n 8`` 44.7 -> 28.0 s, better
#: on 4 (-0.4 to -6.6 %), worse on 2 (+0.4, +0.8 %). With ``STAGE_MIN_INTERVALS`` = 20 the turns of
#: 40 intervals staged on 20. 0.34: the obstacles' minimum-time stage on 28 intervals did not
#: converge, the U-turn 75.5 kJ, heldout_s1_4 +4 % and 2.9x the CPU, heldout_s1_3 a timeout. Only
#: the minimum-time stage coarse (``STAGE_GUIDED_COARSE`` False): ``--turns 11`` 44.7 -> 23.6 s,
#: objectives within 0.8 % either way; the switchback 5.6 s and 15.905 MJ, the U-turn 4.2 s and
#: 65.7 kJ. Faster, but the coarse grid picks other local optima, worse more often than better (11
#: against 7 over the shipped and held-out sets) and the U-turn, the problem whose optimum was to
#: improve, 17 % worse. A lead, with ``TIME_STAGE_RETIME``: every shipped objective the same or
#: lower (the U-turn 55.6 kJ, 3.1 s), held-out objectives lower on 14 and higher on 4 (turns 7:
#: 31.5 -> 21.4 s, seed 2 168.1 -> 112.5 s), but turn_s11_3 failed (2721 iterations) where the
#: default is optimal; with ``STAGE_FALLBACK`` it solves, at a cost (see there). Adopted in round 6
#: as that combination (0.5, ``TIME_STAGE_RETIME``, ``STAGE_FALLBACK``): see ``STAGE_FALLBACK``.
STAGE_FRACTION = 0.5
STAGE_MIN_INTERVALS = 20
#: IPOPT options of the release after coarse stages (over ``WARM_OPTIONS``). Measured, not
#: adopted (round 8, benchmarks/results/bench_staged.md): the release starts from a converged
#: coarse solution, which IPOPT's default bound_push / bound_frac (and slack_) of 1e-2 push inside
#: its active bounds; with 1e-5 the shipped six 1173 -> 1119 iterations (the switchback 15.833 ->
#: 15.819 MJ), but ``bench_heldout.py --turns 7`` 2069 -> 2205, ``--seed 1 --n 10`` 4835 ->
#: 5033, ``--seed 2 --n 10`` 5915 -> 6563; with 1e-3 1115, 2028, 4609 (heldout_s1_4 +12.8 %),
#: 6760.
STAGE_RELEASE_IPOPT: dict = {}
#: With ``STAGE_FRACTION``: the guided stage on the coarse grid too (False: on the problem's;
#: measured with ``STAGE_FRACTION``, see there).
STAGE_GUIDED_COARSE = True
#: When the solve started from coarse or re-timed stages (``STAGE_FRACTION``,
#: ``TIME_STAGE_RETIME``) does not converge on the problem's grid, the default pipeline (the
#: stages on the problem's grid, not re-timed) solves it again (``Collocation.solve``); both
#: attempts are in ``Result.refinements`` (the first's last ``then="fallback"``) and
#: ``stats["fallback"]`` says what was tried first. Why: turn_s11_3 (``bench_heldout.py --turns
#: 11 --n 8``, lete_sand 20.2 deg, 80 intervals): both stages converged on 40 intervals (the
#: guided stage's yaw bound inactive), but the release on 80 from that solution re-sampled
#: stopped at the 1000-iteration cap, and again after its restart (traction_left broken on the
#: fine grid), where the default pipeline is optimal (1284 iterations). Measured with
#: ``STAGE_FRACTION`` 0.5 and ``TIME_STAGE_RETIME`` (bench_staged.md, last section): no failure
#: where the default solves (turn_s11_3 optimal at the default's optimum, 29.7 s against 15.6
#: s of CPU); CPU totals against main's default ``--turns 11`` 29.3 -> 40.9 s, ``--turns 7`` 21.8
#: -> 14.2 s, ``--seed 1`` 59.4 -> 78.6 s, ``--seed 2`` 127.5 -> 95.5 s, the six shipped plane
#: problems 19.6 -> 14.6 s; a problem that fails either way pays for both pipelines
#: (heldout_s1_3 36.7 -> 59.6 s, heldout_s2_4 32.8 -> 48.6 s); objectives lower on 19, higher on
#: 5 (turn_s7_7 +8.3 %, the others below 1 %); the median CPU per problem lower in every set.
#: Adopted as the default (round 6): every set's median and the five sets' total (257.6
#: -> 243.8 s) lower, the objectives better on balance, no new failure; the price is that a
#: problem that fails either way takes longer to fail (both pipelines), and a release that
#: needs the fallback pays the first try (turn_s11_3 1.9x).
STAGE_FALLBACK = True
#: Restarts at the iteration cap of the solves after coarse / re-timed stages when the fallback
#: follows (None: ``problem.solver.restart``): a release that reaches the cap is handed to the
#: fallback at once (turn_s11_3: the restart was 1000 more iterations, 22 s, to the same failure).
STAGE_FALLBACK_RESTARTS = 0
#: Iteration cap of those solves when the fallback follows (None: the problem's ``max_iter``;
#: never above it): a
#: release from converged stages that needs more is handed to the fallback. Why 600: the whole
#: staged solve (stages included) took at most 553 iterations on every held-out and shipped
#: problem it solved (bench_staged.md, round 6), and a problem that fails either way
#: (heldout_s1_3, heldout_s2_4) then costs 600 iterations more instead of 2000.
STAGE_FALLBACK_MAX_ITER = 600
#: Mesh refinements of the fallback pipeline (``Collocation._staged``): True, as many as any
#: solve (``SolverOptions.refine``); False, none: a fallback whose converged solve breaks a
#: limit on the 5x finer re-check is answered "failed" at once (its message says what was
#: tried, with the iterations of every stage), not refined to 2N and 4N. Why: the first try
#: had failed already, and the refinements from such a point failed again at the largest
#: cost of the whole solve (the shipped study's dry sand 20 deg from its neighbour's warm start,
#: round 7: 3303 iterations, 63.5 s, then the cold solve found the optimum in 318).
#: Measured (benchmarks/results/bench_fails.md, round 8): no case of the held-out seeds 1-3 or the
#: shipped plane problems changes; the study: see there.
FALLBACK_REFINE = False
#: The fallback stops after its minimum-time stage when that does not converge and the first
#: try's did not either, none of the first try's solves having stopped at its cap
#: (``Collocation._staged``): both then solve the problem from the guess itself, the fallback
#: repeating the first try's iterates, so the first try's answer is the fallback's. Why:
#: heldout_s2_4 (round 7) repeated 503 + 195 iterations to the same failure.
FALLBACK_SKIP_REPEAT = True

#: Yaw bound per interval of the guided first solve (``guided_problem``), rad; None: no guided
#: solve.
GUIDE_HEADING_STEP = math.radians(15.0)
#: The guided solution is kept without the solve that releases the bound when every yaw step is
#: below (1 - GUIDE_SLACK) of it (``Collocation._guided``). Measured (CPU of the whole call, load
#: ~2): the bound was active on neither the gentle climb nor the side slope nor the U-turn, where
#: that solve re-solved the same optimum.
GUIDE_SLACK = 1e-3
#: Weight of the control-rate regularisation (``rate_regularisation``) of the guided stage
#: (``Collocation._guided``), at least the problem's ``solver.rate_regularisation`` (None: the
#: problem's); a guided solution on another weight is always released (it is the optimum of
#: another objective). Measured, not adopted (round 8, one solve each, iterations of the shipped
#: obstacles / switchback / U-turn against 363 / 306 / 259): 1e-4 343 / 266 / 447 at 3.19965 MJ /
#: 15.883 MJ (+0.3 %) / 61.9 kJ (+7.6 %). (The same weight on both homotopy stages: 265 / 247
#: / 263, the switchback +1.8 %; 1e-3: the switchback +2.4 %.)
GUIDED_RATE_REGULARISATION = None
#: Weight of the control-rate regularisation of the homotopy's minimum-time stage
#: (``Collocation._time_first``), at least the problem's; None: the problem's. Why tried: the
#: energy stages start from that path, and the obstacles' guided stage cycled on the curvature
#: controls (bench_staged.md, round 8); a smoother start. Measured with 1e-4, not adopted:
#: the shipped six 1173 -> 1039 iterations (the obstacles 363 -> 227, its guided stage 205 ->
#: 96; the U-turn 57.6 -> 48.0 kJ, the switchback +0.10 %), ``--turns 7`` 2069 -> 1894 (lower
#: on 4 of 12 by 0.4-6.4 %, turn_s7_8 +2.1 %), but ``--seed 1 --n 10`` 4835 -> 5586
#: (heldout_s1_4 +21.3 %), ``--seed 2 --n 10`` 5915 -> 6875. The U-turn at 100 intervals 355 ->
#: 228 iterations, 51.8 -> 49.4 kJ. Single solves with 1e-5 / 1e-3: the U-turn 59.6 kJ / 1386
#: iterations.
TIME_STAGE_RATE_REGULARISATION = None


def stage_intervals(N: int) -> int:
    """Intervals of the homotopy's stages (minimum time, guided) of a solve whose first grid has
    ``N``: ``ceil(STAGE_FRACTION * N)``, at least ``STAGE_MIN_INTERVALS`` (and at most N)."""
    if STAGE_FRACTION is None or STAGE_FRACTION >= 1.0:
        return int(N)
    return int(min(N, max(STAGE_MIN_INTERVALS, math.ceil(STAGE_FRACTION * N))))


def guided_problem(problem, scale=1.0):
    """The problem of the guided homotopy stage, or None: when an energy solve goes through
    minimum time first (``wants_homotopy``) and the problem sets no yaw bound per interval
    (``Limits.max_heading_step``, off by default since it makes the optimum depend on the
    grid), ``Collocation.solve`` solves the minimum-time stage and then the problem itself with
    the bound ``GUIDE_HEADING_STEP`` on its first grid, then releases the bound and solves
    again from that solution (``stats["homotopy"]["guided"]``): the answer is an optimum of the
    problem as stated, on the grid-independent feasible set; the guided stage only chooses
    where IPOPT starts.

    Why: the bound spreads every turn over several intervals, and the optimum IPOPT finds from
    there was the better one. Measured on the shipped switchback (80 intervals): without the
    bound, every one of 8 starts ended at 16.28-25.8 MJ; with it 15.94 MJ, and released from
    that 15.87 MJ (64 more iterations, 1.1 s of CPU). The U-turn's minimum-time first stage took
    731 iterations without it, 268 with it; its whole solve 6.7 s of CPU against 3.7 s."""
    if GUIDE_HEADING_STEP is None or problem.limits.max_heading_step is not None:
        return None
    return problem.replace(limits=dataclasses.replace(
        problem.limits, max_heading_step=GUIDE_HEADING_STEP * float(scale)))


def _with_rate(problem, weight):
    """``problem`` with a control-rate regularisation weight of at least ``weight`` (None: as it
    is)."""
    if weight is None or float(weight) <= problem.solver.rate_regularisation:
        return problem
    return problem.replace(solver=dataclasses.replace(problem.solver,
                                                      rate_regularisation=float(weight)))


def _per_interval(problem, scale):
    """``problem`` with its own yaw bound per interval (``Limits.max_heading_step``, if any)
    times ``scale``: the same bound per unit time on a grid of 1 / ``scale`` the intervals."""
    step = problem.limits.max_heading_step
    if step is None or scale == 1.0:
        return problem
    return problem.replace(limits=dataclasses.replace(problem.limits,
                                                      max_heading_step=step * float(scale)))


def grid_sequence(N: int) -> list[int]:
    """The grids of an ``N``-interval solve: N halved (rounded up) while above
    ``SEQUENCE_ABOVE``, coarsest first, each solved warm from the one before (``Collocation.solve``);
    ``[N]`` for ``N <= SEQUENCE_ABOVE``."""
    out = [int(N)]
    while out[0] > SEQUENCE_ABOVE:
        out.insert(0, (out[0] + 1) // 2)
    return out if SEQUENCE_HALVING or len(out) < 3 else [out[0], out[-1]]


def _attempt(result, N, then=None):
    """One solve of ``stats["refinements"]``; ``then``: "restarted" (from its last iterate, on
    the same grid) or "refined" (on twice the intervals), None for the final one."""
    fw = result.stats.get("fine_grid_worst") or {}
    return Refinement(intervals=N, status=str(result.status), iterations=result.stats.get("iterations"),
                      solve_time=float(result.stats.get("solve_time", 0.0)),
                      fine_grid_margin=fw.get("margin"), fine_grid_limit=fw.get("limit"), then=then)


def _alone(result):
    """``_attempt`` of a Result without refinements, its solve time without its homotopy's."""
    a = _attempt(result, result.stats.get("intervals"))
    h = (result.stats.get("homotopy") or {}).get("solve_time") or 0.0
    return dataclasses.replace(a, solve_time=a.solve_time - h)


def wants_homotopy(problem) -> bool:
    """True when an energy (or weighted) solve first solves the same problem for minimum time
    and starts from that solution (``SolverOptions.homotopy``; "auto": on analytic terrain).

    Why: the minimum-time problem is the better conditioned one (its objective is the duration,
    where the energy objective is flat along every braked profile, braking power being free),
    and its solution is a trajectory that already respects every limit. Measured on the plane
    problems (``benchmarks/bench_convergence.py``, homotopy section): IPOPT iterations of both
    stages against the energy solve from the guess: the U-turn 326 against 1051, the
    obstacles 232 against 647 (and 0.8 % less energy), the side slope 36 against 89 (+0.08 %
    energy), the switchback 289 against 214, the gentle climb 28 against 19; 911 against 2020
    in all. Not measured on DEM routes, hence "none" there under "auto"."""
    if problem.objective.type not in ("energy", "weighted"):
        return False
    mode = getattr(problem.solver, "homotopy", "auto")
    return mode == "time" or (mode == "auto" and not _external_terrain(problem.terrain))


#: An energy or weighted turn (``manoeuvre.turning_share`` at least
#: ``manoeuvre.AUTO_TURN_SHARE``) solved through the homotopy (``wants_homotopy``) is also solved
#: without it from the same guess, at most ``TURN_PLAIN_ITER_FACTOR`` times the staged solve's
#: iterations (at least ``TURN_PLAIN_MIN_ITER``, never above the problem's ``max_iter``; no
#: restart), and the optimal one of lower objective is the answer (``Collocation._with_plain``):
#: ``"better"``. ``"instead"``: a turn is solved without the homotopy (the problem's cap), the
#: staged solve only when that is not optimal. False: the staged solve alone.
#: Why tried: the shipped U-turn's default lands on 55.6 kJ, the solve without the homotopy on
#: 48.0, the best of 8 starts 45.4 (bench_starts.md). Measured, not adopted ("better",
#: bench_staged.md, "Round 7"): the U-turn 55.6 -> 48.0 kJ at 2.35x the CPU (2.64 -> 6.20 s),
#: the other shipped problems untouched (no turns); ``--turns 7 --n 8`` CPU 15.2 -> 32.0 s,
#: lower on 4 of 8 (-0.7, -1.5, -2.0, -7.4 %); ``--turns 11 --n 8`` 41.3 -> 69.0 s, lower on 1 of
#: 8 (-0.7 %); held-out seed 1 (with ``TIME_STAGE_MAX_ITER``): the same optima at 2.65x and 3.98x
#: (heldout_s1_6, s1_8), heldout_s1_3 (fails either way) past the 250 s timeout; seed 2 74.4 ->
#: 178.1 s (heldout_s2_8 7.7x), lower on 2 of 7 turns (-0.58, -0.22 %). Never higher
#: (the better is kept), but 1.5-4x the CPU of every turn, against the
#: engine's speed goals; ``SolverOptions.starts = "auto"`` is the way to buy that quality.
TURN_PLAIN = False
TURN_PLAIN_ITER_FACTOR = 2.0
TURN_PLAIN_MIN_ITER = 200


def wants_plain(problem) -> bool:
    """True when ``Collocation.solve`` also solves ``problem`` without the homotopy
    (``TURN_PLAIN``): an energy or weighted turn on analytic terrain."""
    if not TURN_PLAIN or not wants_homotopy(problem):
        return False
    from .manoeuvre import AUTO_TURN_SHARE, turning_share

    return turning_share(problem) >= AUTO_TURN_SHARE


def _objective_of(problem, result) -> float:
    """The problem's objective of a Result (J, s or J + w s); inf when it is not optimal."""
    if str(result.status) != "optimal":
        return math.inf
    return problem.objective.value(result.energy, result.duration)


def _guess_from_result(result, note=None):
    from .guess import InitialGuess

    tr = result.trajectory
    return InitialGuess(t=tr["t"], x=tr["x"], y=tr["y"], yaw=tr["yaw"], speed=tr["speed"],
                        curvature=tr["curvature"], accel=tr["accel"],
                        note=note or f"refined from the {result.stats.get('intervals')}-interval "
                                     "solution")


def _column_kind(cols, N, d):
    """What the columns of an NLP block of ``cols`` columns on ``N`` intervals of degree ``d``
    are (``_warm_arrays``): "points" (the N d collocation points, interval-major), "nodes"
    (N + 1), "intervals" (N), "chain" (N - 1: between consecutive intervals), "all" (the
    nodes, then the points); None for another count."""
    for kind, n in (("points", N * d), ("nodes", N + 1), ("intervals", N), ("chain", N - 1),
                    ("all", N + 1 + N * d)):
        if cols == n:
            return kind
    return None


def _kind_columns(kind, N, d):
    return {"points": N * d, "nodes": N + 1, "intervals": N, "chain": N - 1,
            "all": N + 1 + N * d}[kind]


def _resampled(a, kind, Nc, Nf, d, tau):
    """The block ``a`` (rows x columns of ``kind`` on ``Nc`` intervals) on ``Nf`` intervals,
    each row linear in time between its coarse columns (held at the ends); the points' values
    as d series, one per Radau point (multipliers at the points are not smooth across an
    interval: a limit binds at its end point, a quadrature weight B_j scales another)."""
    def lin(tf, tc, v):
        return np.vstack([np.interp(tf, tc, row) for row in v]) if v.shape[0] else v[:, :0]
    if kind == "nodes":
        return lin(np.arange(Nf + 1) / Nf, np.arange(Nc + 1) / Nc, a).reshape(a.shape[0], -1)
    if kind == "intervals":
        return lin((np.arange(Nf) + 0.5) / Nf, (np.arange(Nc) + 0.5) / Nc, a).reshape(a.shape[0], -1)
    if kind == "chain":
        return lin(np.arange(1, Nf) / Nf, np.arange(1, Nc) / Nc, a).reshape(a.shape[0], -1)
    if kind == "all":
        return np.hstack([_resampled(a[:, :Nc + 1], "nodes", Nc, Nf, d, tau),
                          _resampled(a[:, Nc + 1:], "points", Nc, Nf, d, tau)])
    rows = a.shape[0]
    v = a.reshape(rows, Nc, d)
    out = np.empty((rows, Nf, d))
    for j in range(d):
        out[:, :, j] = lin((np.arange(Nf) + tau[j + 1]) / Nf, (np.arange(Nc) + tau[j + 1]) / Nc,
                           v[:, :, j]).reshape(rows, Nf)
    return out.reshape(rows, Nf * d)


def _state_polynomials(Zn, Zc, Nc, Nf, d, tau):
    """The state variables (nodes ``Zn`` n x Nc+1, points ``Zc`` n x Nc d) on ``Nf`` intervals:
    each coarse interval's collocation polynomial at the fine nodes and points."""
    tn = np.arange(Nf + 1) / Nf
    tp = ((np.arange(Nf)[:, None] + tau[None, 1:]) / Nf).ravel()

    def at(t):
        k = np.minimum((t * Nc).astype(int), Nc - 1)
        L = lagrange_matrix(tau, t * Nc - k)             # len(t) x d+1, row e at its own tau
        Z = np.concatenate([Zn[:, :Nc, None], Zc.reshape(Zn.shape[0], Nc, d)], axis=2)
        return np.einsum("nke,ke->nk", Z[:, k, :], L)
    return at(tn), at(tp)


def _warm_arrays(stats, N, T0, lam_scale=True, primal=True):
    """IPOPT's warm start of the ``N``-interval NLP from the solution of the same problem on
    another grid (``stats``: its ``_solve`` stats, with ``w``, ``lam_x``, ``lam_g`` and
    ``layout``), built from a guess of duration ``T0`` (s): dict(x0, lam_x0, lam_g0) of
    ``_solve`` (x0 only with ``primal``), or None when a block's columns are not known
    (``_column_kind``).

    Every block resampled in time (``_resampled``), the state variables on each interval's
    collocation polynomial (``_state_polynomials``), the duration per T0. The multipliers of
    the dynamics (the collocation and continuity equations, the duration chain: the NLP's
    ``costate`` blocks) are the costate, the same on any grid; every other multiplier (the
    limits, the thrust law, the energy slacks, the bounds) is the step times a density and
    is scaled by Nc / N (``lam_scale``). Measured on the switchback's optima at 100 and 200
    intervals: the RMS of the dynamics' multipliers 100 / 200 = 0.74-1.08, the others' 2.0-2.36."""
    L = (stats or {}).get("layout")
    if not L or any(stats.get(k) is None for k in ("w", "lam_x", "lam_g")):
        return None
    Nc, d = L["N"], L["d"]
    tau = radau_tables(d)[0]
    ratio = Nc / N if lam_scale else 1.0

    def blocks(a, shapes):
        out, i = [], 0
        for r, c in shapes:
            out.append(np.asarray(a[i:i + r * c], float).reshape(c, r).T)
            i += r * c
        return out
    kinds = [[_column_kind(c, Nc, d) for _, c in L[w]] for w in ("x", "g")]
    if any(k is None for ks in kinds for k in ks):
        return None
    xs, lxs, lgs = (blocks(stats[k], L[w]) for k, w in (("w", "x"), ("lam_x", "x"),
                                                           ("lam_g", "g")))
    lam_x = [_resampled(b, k, Nc, N, d, tau) * ratio for b, k in zip(lxs, kinds[0])]
    lam_g = []
    for i, (b, k) in enumerate(zip(lgs, kinds[1])):
        f = 1.0 if i in L["costate"] else ratio
        if k == "chain":
            f *= T0 / L["T0"]           # the chain's rows are durations per T0
        lam_g.append(_resampled(b, k, Nc, N, d, tau) * f)
    out = dict(lam_x0=np.concatenate([b.T.ravel() for b in lam_x]),
               lam_g0=np.concatenate([b.T.ravel() for b in lam_g]))
    if primal:
        x = [_resampled(b, k, Nc, N, d, tau) for b, k in zip(xs, kinds[0])]
        if L.get("state_blocks") == 2:
            x[0], x[1] = _state_polynomials(xs[0], xs[1], Nc, N, d, tau)
        if L.get("time_block") is not None:
            x[L["time_block"]] = x[L["time_block"]] * (L["T0"] / T0)
        out["x0"] = np.concatenate([b.T.ravel() for b in x])
    return out


def _sequence_start(coarse, N, guess, ipopt=None):
    """(IPOPT's warm start or None, IPOPT options) of the ``N``-interval stage of a grid
    sequence from the ``coarse`` solution and its ``guess`` (``SEQUENCE_WARM``,
    ``SEQUENCE_IPOPT``; ``ipopt``: the transcription's options, over them)."""
    seq = None
    if SEQUENCE_WARM == "multipliers":
        seq = _warm_arrays(coarse.stats, N, max(guess.duration, 1e-3), primal=SEQUENCE_PRIMAL)
    base = WARM_OPTIONS if seq is None else {**RESTART_OPTIONS, **SEQUENCE_RESTART_IPOPT}
    return seq, {**base, **SEQUENCE_IPOPT, **dict(ipopt or {})}


#: IPOPT options of a warm re-solve (mesh refinement, restart): start near the previous point
#: (mu_init) and accept one whose error stays below 1e-5 (constraints to 1e-6) for 5 iterations:
#: measured on the Jacksboro steep-face route, the 160-interval refinement sat within the
#: fine-grid tolerance at 67.9 MJ but crept to the 1000-iteration cap without reaching tol = 1e-7.
WARM_OPTIONS = {"mu_init": 1e-4, "acceptable_tol": 1e-5, "acceptable_iter": 5,
                "acceptable_constr_viol_tol": 1e-6}

#: IPOPT options of a restart on the same NLP from the last iterate's variables and multipliers:
#: IPOPT's warm start (the given multipliers, the point pushed at most 1e-6 inside its bounds)
#: at the barrier parameter of ``WARM_OPTIONS``.
RESTART_OPTIONS = {**WARM_OPTIONS, "warm_start_init_point": "yes", "warm_start_bound_push": 1e-6,
                   "warm_start_bound_frac": 1e-6, "warm_start_slack_bound_push": 1e-6,
                   "warm_start_slack_bound_frac": 1e-6, "warm_start_mult_bound_push": 1e-6}

#: Intervals above which a solve starts on a coarser grid (``grid_sequence``): measured on the
#: 25-degree switchback, 400 intervals from the default guess did not converge in 400 s, and
#: 100 -> 200 -> 400, each warm from the last, converged in 655 iterations (29 s of CPU).
SEQUENCE_ABOVE = 150
#: True: every grid of the halving (400: 100, 200, 400); False: the coarsest and N (100, 400).
#: Measured, not adopted (round 8, the whole 400-interval solve, IPOPT iterations of the last
#: stages and CPU, ad hoc; benchmarks/results/bench_convergence.md "Run 8"): the
#: switchback 100 -> 400 160 iterations, 23.1 s against 85 + 125, 22.1 s (primal, mu_init 1e-6);
#: with the multiplier warm start 143, 18.5 s against 70 + 105, 18.0 s.
SEQUENCE_HALVING = True
#: IPOPT options of a grid sequence's finer stages (``_sequence_start``) over ``WARM_OPTIONS``
#: (over ``RESTART_OPTIONS`` and ``SEQUENCE_RESTART_IPOPT`` with the multiplier warm start).
#: AMD ordering (``mumps_pivot_order`` 0): MUMPS's automatic choice gives AMD's fill at 100
#: intervals (the switchback's factor 0.20M doubles either way) but not at 400 (1.23M against
#: 0.82M with AMD; 30 iterations of the 400-interval stage 3.3 -> 2.4 s of CPU). Whole solves
#: with | without it, the same iterations (``bench_convergence.py --sections grid --variant
#: 'SEQUENCE_IPOPT={}'``, round 8, load 5-6), 400 intervals: switchback 11.7 | 19.3 s of CPU,
#: U-turn 15.4 | 18.5, side slope 8.2 | 8.0, minimum-time climb 7.7 | 9.8; 200: 5.4 | 8.5,
#: 9.2 | 9.0, 2.6 | 2.9, 4.0 | 6.2 (with ``SEQUENCE_WARM`` "multipliers"). With the default
#: primal start, against the engine before (9d7eeb7), 400 intervals: switchback 43.2
#: -> 35.0 s (15.2398 -> 15.2171 MJ), side slope 23.6 -> 10.7 (256 -> 221 iterations), U-turn
#: 20.0 -> 18.0 and climb 10.7 -> 7.7 (the same iterations and optima); held out at 400
#: (``bench_heldout.py --seed 1 --n 10 --intervals 400 --only heldout_s1_1 heldout_s1_2
#: heldout_s1_4``) 166.0 -> 132.6 s, the same optima (s1_4 0.11 % lower).
SEQUENCE_IPOPT: dict = {"mumps_pivot_order": 0}
#: IPOPT options of a sequence stage with IPOPT's warm start (``SEQUENCE_WARM``
#: "multipliers") over ``RESTART_OPTIONS``. The barrier parameter decides how far the stage
#: moves from the coarse optimum; measured (the whole 400-interval solve, iterations of the
#: 200- and 400-interval stages, CPU of the whole solve, load 5-6; * with AMD), switchback |
#: side slope: mu_init 1e-5*: 91 + 156, 19.2 s | -; 1e-6: 70 + 105, 18.0 s | 145 + 85, 22.8 s;
#: 1e-7*: 87 + 92, 12.9 s | 29 + 40, 6.9 s; 1e-8: 95 + 129, 31.1 s | 35 + 23, 8.6 s; 1e-9: 100 +
#: 196, 35.4 s | 22 + 23, 6.9 s (4.8 s*); ``"mu_strategy": "adaptive"``: - | 140 + 102, 35.1 s. The
#: side slope's optimum stays put (2.2083 MJ on every grid), the switchback's and the U-turn's
#: move (15.41 -> 15.21 MJ, 200 -> 400): 1e-8 in the grid section (run 8) side slope CPU
#: 400/100 3.8 (1e-7: 6.1) but the U-turn 6.9 (2.8) on other optima (48.3 against 49.4 kJ at
#: 400, 856 against 519 iterations). 1e-7: the compromise of these four problems.
SEQUENCE_RESTART_IPOPT = {"mu_init": 1e-7}
#: How a grid sequence's finer stage starts from the coarser solution: "primal" (its
#: trajectory re-sampled, ``_guess_from_result``, with ``WARM_OPTIONS``: before round 8) or
#: "multipliers" (IPOPT's warm start, ``_warm_arrays``: the multipliers resampled, and with
#: ``SEQUENCE_PRIMAL`` the variables too, the states on the coarse collocation polynomials; a
#: layout it does not know falls back to "primal"). Why: from the trajectory alone with
#: mu_init 1e-4 the switchback's 400-interval stage (from 200) spent 97 iterations at mu =
#: 1e-4 pushed into the interior (objective 0.805 -> 1.040, the optimum 0.761), 281 in all;
#: the side slope's, whose optimum does not move, 132. CPU 400/100 (``bench_convergence.py
#: --sections grid``, run 8), before -> after: switchback 15.5 -> 5.0, side slope 14.4 -> 6.1,
#: U-turn 3.6 -> 2.8, minimum-time climb 2.7 -> 2.5. Primal with mu_init 1e-6 (and AMD): the
#: switchback 85 + 119 iterations, 16.2 s (1e-7 multipliers: 12.9 s), the side slope 30 + 147,
#: 22.7 s (6.9 s). ``SEQUENCE_PRIMAL`` False (the variables from the guess, multipliers
#: resampled; mu_init 1e-6): switchback 400-interval stage 123 against 102 iterations.
#: Not adopted: held out at 400 intervals (``benchmarks/bench_heldout.py --seed 1 --n 10
#: --intervals 400 --ref <9d7eeb7>``, the first five cases), "multipliers" | "primal"
#: (9d7eeb7): heldout_s1_1 3.404 | 3.3698 MJ (+1.0 %), 40.0 | 48.8 s of CPU; s1_2 0.23428 |
#: 0.23287 (+0.6 %), 28.8 | 26.9 s; s1_4 0.16463 | 0.16426 (+0.22 %), 76.7 | 91.4 s; s1_0
#: infeasible and s1_3 no answer in 240 s either way: the warm start stays by the coarse
#: grid's local optimum, where the primal start at mu_init 1e-4 finds a lower one (on the
#: shipped four lower or equal but the minimum-time climb at 200 intervals, 341.28 against
#: 340.20 s). A lead for the goal (CPU 400/100 <= 5): it needs a way out of the coarse optimum.
SEQUENCE_WARM = "primal"
SEQUENCE_PRIMAL = True

#: Keys of ``_solve``'s stats that carry the solution's arrays to a warm re-solve.
_WARM_KEYS = ("w", "lam_x", "lam_g", "heading_rows", "layout")

#: Margin (per weight) every limit keeps at the points in a mesh-refinement solve: the re-check
#: tolerance, so an overshoot between points up to twice the tolerance still passes.
REFINE_MARGIN = 1e-3


#: Terrain values a DEM hands the point function (gradient and second derivatives, SI).
TERRAIN_INPUTS = ("z_x", "z_y", "z_xx", "z_xy", "z_yy")
#: IPOPT options of a solve on a DEM (``_solve``; the transcription's ``ipopt`` overrides them).
#: The monotone barrier stalled for hundreds of iterations at mu ~ 2e-6 on the Jacksboro
#: routes (short steps, second-order corrections, a restoration phase); the adaptive barrier
#: update, measured on two benchmark pairs at 60 intervals from the same lattice seeds, needed
#: 111 against 250 and 126 against 406 iterations (5.4 against 11.5 s and 5.6 against 17.3 s of
#: CPU) to the same optima (objectives equal to 2e-6).
#: Second-order corrections off (``max_soc`` 0): on the round-6 engine the Jacksboro routes' 60-interval
#: solves cycled with full steps, a period-4 cycle with one SOC-accepted step each period
#: (benchmark pair 9, weighted: 300 iterations at objective 6.9557, mu ~ 1e-7, the constraint
#: violation cycling 3e-3 -> 1.7e-2), or ran to the iteration cap. Measured, CPU of plan + solve,
#: (``python benchmarks/bench_planner.py --starts solve --cpu-limit 120 --variant
#: 'DEM_IPOPT={"mu_strategy": "adaptive", "max_soc": 0}'``, results in
#: ``benchmarks/results/bench_planner.md``, section "Round 6"): held-out energy pair 1 no answer
#: in 120 s -> 17.6 s, held-out weighted pair 3 33.9 -> 10.2 s (same optimum), benchmark weighted
#: pairs 9 and 4 27.8 -> 18.7 s and 38.9 -> 2.7 s, energy pair 0 45.5 -> 36.9 s. It costs one:
#: held-out energy pair 12, optimal in 8.9 s with the corrections, no answer in 120 s without
#: (and pair 16 47.4 -> 75.6 s); held-out energy pairs 0-9 6/8 (0-7) -> 10/10, 0-19 19/20 now.
DEM_IPOPT = {"mu_strategy": "adaptive", "max_soc": 0}
#: A DEM solve (every ``Collocation._restarted`` one: the first grid, a refinement) stops after
#: ``DEM_STALL_ITER`` iterations and is solved again with ``DEM_STALL_IPOPT`` over its options
#: (IPOPT's second-order corrections back on), from its guess (``DEM_STALL_FROM`` "guess": on
#: the first grid the seed) or from its last iterate and multipliers ("last", IPOPT's warm start
#: ``RESTART_OPTIONS``; ``DEM_REFINE_STALL_FROM`` of a refinement, whose guess is the coarser
#: solution); that second solve is not one of ``problem.solver.restart``. None: no such cap.
#: Why: ``max_soc = 0`` (``DEM_IPOPT``) fixed the cycling of some routes and broke others.
#: Held-out energy pair 12 (``python benchmarks/bench_planner.py --held-out --time-weight 0
#: --only 12``, IPOPT logs of ``trackopt.solve``, load 5-6): without corrections the lattice
#: seed's 60-interval solve wandered at mu ~ 1e-4 (objective 4.4-4.5, constraint violation
#: 1e-3..1e-1 with full steps) for 400 iterations, then fell to another optimum (562 iterations)
#: that broke traction between the points; its refinements (120: 478, 240: 600 + 325
#: iterations) still broke it (by 0.033), then the RRT* seed: 95.06 MJ after 251 s of CPU
#: (round 6: no answer in 120 s). With corrections from the start: 241 iterations, 85.19 MJ,
#: 8.3 s. Stopped at 300 and solved again with corrections: from the seed 300 + 241, 85.19 MJ,
#: 16.6 s; from the last iterate 300 + 42 to the same grid-exploiting optimum (200.6 s). Pair
#: 16 (the stall in its 120-interval refinement, which on round 6's engine ran to the 600 cap at
#: mu = 1e-11 with its objective steady to 8 digits from iteration 180, then a 6-iteration
#: restart: 65.5 s): 300 + 228 iterations from the last iterate with corrections (53.6 s), 300 +
#: 261 from the coarse solution (56.3 s), 300 + 370 from the last iterate without them (68.7 s),
#: a cap of 120 then 363 (54.1 s). The four benchmark sets (``bench_planner.md``, "Round 7") with
#: 300 for both: held-out energy 19/20 -> 20/20, but three routes that converge without
#: corrections in 308-409 iterations paid for the second solve (held-out energy pair 10 409
#: iterations, 29.9 -> 34.0 s and another optimum, 79.77 -> 91.69 MJ; held-out weighted pair 3
#: 319, 11.3 -> 34.0 s; energy pair 6 308, 9.9 -> 17.4 s), hence 450 on the first grid
#: (``DEM_STALL_ITER``; pair 12 then 450 + 241 iterations, 21.6 s; pairs 10, 3, 6 as without the
#: cap: 29.3 s at 79.77 MJ, 11.0 s, 9.9 s) and 300 in a refinement (``DEM_REFINE_STALL_ITER``,
#: whose iterations cost two to four times as much; pair 16). With 450 / 300 (CPU of plan +
#: solve, round 6 -> 7): held-out energy 19/20 -> 20/20, median 10.5 -> 9.0 s, largest 75.6 ->
#: 52.0 s; energy pairs 0-19, weighted held-out 0-19 and pairs 0-9 every objective as before.
#: Chosen on these routes, held-out ones among them: check on others.
DEM_STALL_ITER = 450
DEM_STALL_IPOPT = {"max_soc": 4}
DEM_STALL_FROM = "guess"
DEM_REFINE_STALL_FROM = "last"
#: ``DEM_STALL_ITER`` of a mesh-refinement solve (None: the same).
DEM_REFINE_STALL_ITER = 300
#: IPOPT options of a mesh-refinement solve on a DEM over ``WARM_OPTIONS`` (and ``DEM_IPOPT``).
#: Measured, not adopted (round 7, with the stall cap above): ``{"mu_strategy": "monotone"}``
#: (the adaptive update drove mu to its floor 1e-11 while the point was still infeasible, pair 16
#: above): held-out energy pair 16 68.0 -> 29.1 s of CPU (120 intervals in 192 iterations, the
#: same 6.255 MJ), pair 19 39.8 -> 16.0 s, pair 5 30.0 -> 38.7 s, but pair 10 optimal in 34.0 s
#: -> no answer in 120 s (its 120-interval refinement converged to a point that broke the re-check,
#: then 240 intervals). A lead, for a refinement that falls back to the adaptive update.
DEM_REFINE_IPOPT: dict = {}
#: IPOPT options of a minimum-time solve on analytic terrain (the shipped minimum-time problem
#: and the first stage of every energy solve, ``wants_homotopy``; the transcription's ``ipopt``
#: overrides them). With the monotone barrier update the objective (the duration per the
#: guess's) rose from 1 to 12 at mu = 0.1 (steep_climb_min_time: the barrier of ~4000
#: inequalities outweighs an objective of one, the trajectory slows down to stay off its
#: limits) and came back down over 80 iterations, and the U-turn's stalled at mu = 3e-3 for up
#: to 800 iterations with multipliers of 1e5. Measured, IPOPT iterations monotone -> adaptive:
#: U-turn (time) at 50, 60, 100 intervals 758 -> 130, 127 -> 133, 821 -> 401,
#: steep_climb_min_time 128 -> 84, and on twelve more (the U-turn at 40, 70, 80; the steep
#: climb at 50, 100, 120; the switchback, side slope, gentle climb and obstacles (two seeds) for
#: minimum time) 1728 -> 976 in all (CPU 17.4 -> 11.6 s), worse on two (the steep climb at 50
#: and 100 intervals: 49 -> 85, 97 -> 137), the same minimum times to 0.01 s. Whole energy
#: solves (both stages) of twelve plane cases (the six shipped, the switchback at 60 and 100,
#: the U-turn at 50 and 100, the side slope at 100, obstacles with rrt seed 2): 4149 -> 2767
#: iterations, CPU 40.1 -> 31.4 s; worse on obstacles seed 2 (210 -> 330); the U-turn's energy
#: optimum moves between local optima (55.0 -> 53.9 kJ at 60 intervals, 59.7 -> 62.9 at 50,
#: 41.3 -> 47.5 at 100), the switchback's +0.2 %.
#: Those cases are all variants of the shipped problems. On 30 random plane problems none of
#: them was tuned on (``python benchmarks/bench_heldout.py --seed K --n 10 --variant
#: 'TIME_IPOPT={"mu_strategy": "adaptive"}'``, K = 1, 2, 3; CPU of the whole solve):
#: adaptive -> monotone, 24 -> 25 optimal
#: (seed 2 case 8 failed with the adaptive update), total CPU 241.5 -> 180.6 s, median 3.29 ->
#: 3.26 s, the objective lower on 4 and higher on 2 (by more than 0.1 %); on the six shipped
#: plane problems 13.6 -> 17.3 s (the U-turn 2.7 -> 5.4 s) with the minimum-time climb 377 ->
#: 366 s and the U-turn 65.8 -> 63.6 kJ. Hence empty: IPOPT's monotone update, as before;
#: ``Collocation(ipopt={"mu_strategy": "adaptive"})`` restores it for one solve.
TIME_IPOPT: dict = {}
#: IPOPT options of every solve on analytic terrain (``_solve``; the stage's own options and
#: the transcription's ``ipopt`` override them). MUMPS without its permutation and scaling
#: (ICNTL(6) = 0: no maximum-weight matching before the ordering; ICNTL(8) = 0: no scaling of
#: each factorisation; IPOPT's defaults 7 and 77 choose both automatically): the linear solves
#: are 65-75 % of an iteration and 1.8 factorisations an iteration (inertia corrections, see
#: ``POINTWISE_CONVEX``). Measured (round 7, load 5-7, ``benchmarks/bench_iteration.py`` and
#: ``bench_heldout.py --variant 'PLANE_IPOPT={"mumps_permuting_scaling": 0, "mumps_scaling":
#: 0}'``, CPU): the six shipped plane problems IPOPT CPU 10.15 -> 8.11 s (the switchback's
#: release 7.5 -> 6.0 ms of linear solves an iteration at 306 against 312 iterations, the same
#: 15.8325 MJ; the U-turn 1.82 -> 1.39 s, 300 -> 259 iterations, 55.6 -> 57.6 kJ; the obstacles
#: 283 -> 363 iterations, 3.55 -> 3.29 s; a second pair 10.66 -> 9.22 s); held-out
#: (``bench_heldout.py --seed K --n 10 --variant 'PLANE_IPOPT={}'``, whole calls, every case's
#: libraries in the cache for both: a case's first, cold run pays the C code generation, 0.3-0.7
#: s, which biased a first pair) seed 1 71.4 -> 62.4 s (median 2.12 -> 1.99 s; 17.0 -> 17.1 s
#: without the one case that fails either way), seed 2 85.5 -> 80.7 s (median 5.11 -> 3.58 s;
#: slower on 3 of 10, e.g. 250 -> 595 and 445 -> 591 iterations), seed 3 23.6 -> 21.8 s (median
#: 1.91 -> 1.71 s), the objectives the same or lower (seed 2: -2.3 % and -0.2 % on two). Either
#: alone did not do: without the scaling only, the U-turn 621 iterations; without the
#: permutation only, 830 (its fallback) and the obstacles 502.
PLANE_IPOPT: dict = {"mumps_permuting_scaling": 0, "mumps_scaling": 0}
#: On a DEM too, the pointwise Hessian (``POINTWISE_HESSIAN``): each point's cell polynomial is
#: an input of its point function (``_with_cells``) instead of terrain values computed outside.
DEM_POINTWISE = True


def _stall_cap(problem, opts, at=None):
    """Iterations after which a DEM solve goes on with ``DEM_STALL_IPOPT`` (``DEM_STALL_ITER``),
    or None: analytic terrain, no such cap, or a solve whose own cap is no larger. ``at``:
    the cap (None: ``DEM_STALL_ITER``)."""
    at = DEM_STALL_ITER if at is None else at
    if at is None or not _external_terrain(problem.terrain):
        return None
    own = min([int(v) for k, v in opts.items() if k.split(".")[-1] == "max_iter"]
              + [int(problem.solver.max_iter)])
    return int(at) if at < own else None


def _external_terrain(terrain) -> bool:
    """True when the terrain's gradient is a lookup (a DEM's B-spline) rather than SX algebra."""
    return getattr(terrain, "gradient_function", None) is not None


def needs_slip(problem) -> bool:
    """True when the NLP needs the sprocket powers (hence the slips): an energy objective or a
    power cap. A minimum-time problem without a power cap never evaluates a slip."""
    lim, veh = problem.limits, problem.vehicle
    return problem.objective.type in ("energy", "weighted") or lim.power_cap(veh) is not None


def _point_function(problem, implicit_slip=True, traction_rows=True, parametric=False):
    """SX Function of one point: (state scaled [4], control scaled [2], thrust-law slips [2])
    -> (scaled state derivative per second [4], limit terms >= 0 [m], sprocket powers per
    G * speed cap [2], thrust-law residuals per G [2]).

    With ``implicit_slip`` (the default) each track's slip is an input that the NLP carries as
    a variable, and the thrust law of the model (``terramechanics.thrust``) is an equality
    ``r = 0`` the NLP imposes (``steady_state_function(..., implicit_slip=True)``); without it
    the model solves for the slips itself (Newton steps of the inverse law inside the graph,
    which the exact Hessian differentiates through), the slip input is absent and ``r`` is
    empty. ``traction_rows`` False leaves the traction limits out of ``g`` (``transcribe``
    enforces them as bounds on the slip variables instead, see ``traction_slip``). Measured on
    the 26-degree switchback (80 intervals, exact Hessian, expanded): the
    implicit form costs a third of the time per iteration (see ``benchmarks/bench_engine.py``).

    On a DEM (``_external_terrain``) the function takes more inputs, the terrain gradient and
    second derivatives at the point (``TERRAIN_INPUTS``), which ``transcribe`` evaluates outside
    it, on the spline's polynomial pieces (``_terrain_inputs``: a parametric cell lookup, then
    one polynomial per point): inside this SX function each point's spline would be a call node,
    and the Hessian of the Lagrangian multiplied them to 26-52 calls per point (measured: Hessian
    8x and constraint Jacobian 11x dearer than on a plane, at the same size).

    ``parametric`` (analytic terrain): the vehicle, soil, limits and a plane's gradient are
    parameters of the function instead of numbers in its graph (``parametric.Parameters``): one
    more input, last, ``q``, and then returns (function, rows, the numbers of q); every problem
    of the same structure gives the same function (``COMPILE_PARAMETRIC``)."""
    veh, ter, lim, soil = problem.vehicle, problem.terrain, problem.limits, problem.soil
    params = grad = None
    if parametric:
        params = Parameters()
        veh = params.of(veh, "vehicle")
        soil = params.of(soil, "soil")
        real_veh, real_lim = problem.vehicle, problem.limits
        pcap = real_lim.power_cap(real_veh)
        # the caps the limits choose in Python: their numbers as parameters
        lim = params.of(lim, "limits", dict(
            speed_cap=lambda v: params.symbol("limits.speed_cap", real_lim.speed_cap(real_veh)),
            curvature_cap=lambda v: params.symbol("limits.curvature_cap",
                                                  real_lim.curvature_cap(real_veh)),
            power_cap=lambda v: None if pcap is None else params.symbol("limits.power_cap", pcap)))
        grad = constant_gradient(ter, params)
    G = veh.weight
    Vs = lim.speed_cap(veh)
    kc, ac = lim.curvature_cap(veh), lim.max_accel
    z = ca.SX.sym("z", 4)
    u = ca.SX.sym("u", 2)
    sig = ca.SX.sym("i", 2) if implicit_slip else ca.SX(0, 1)
    x, y, yaw, V = LENGTH_SCALE * z[0], LENGTH_SCALE * z[1], z[2], Vs * z[3]
    kappa, a = kc * u[0], ac * u[1]
    extra = []
    if _external_terrain(ter):
        extra = [ca.SX.sym(n) for n in TERRAIN_INPUTS]
        zx, zy, zxx, zxy, zyy = extra
    else:                                              # one terrain evaluation per point
        zx, zy = ter.gradient(x, y) if grad is None else grad
        zxx, zxy, zyy = ter.hessian(x, y)
    slope, psi, stretch = (slope_from_gradient(zx, zy), heading_from_gradient(zx, zy, yaw),
                           stretch_from_gradient(zx, zy, yaw))
    dpsi = ca.jacobian(psi, yaw)
    geo = geodesic_yaw_rate(zx, zy, zxx, zxy, zyy, yaw)
    if params is None:
        model = steady_state_function(veh, soil, implicit_slip=implicit_slip)
        res = model(slope, psi, V, kappa, a, *([sig[0], sig[1]] if implicit_slip else []))
        out = dict(zip(model.name_out(), res))
        terms = limit_terms(problem, out, slope)
    else:       # the model's expressions on the stand-ins (a Function would fold nothing more)
        out = steady_state_expressions(veh, soil, slope, psi, V, kappa, a,
                                       thrust_slip=(sig[0], sig[1]) if implicit_slip else None)
        terms = limit_terms(LimitSet(veh, soil, lim), out, slope)
    if not traction_rows:
        terms = [(n, e) for n, e in terms if not n.startswith("traction_")]
    dz = ca.vertcat(V * ca.cos(yaw) / stretch / LENGTH_SCALE, V * ca.sin(yaw) / stretch / LENGTH_SCALE,
                    V * (kappa / dpsi - geo), a / Vs)
    fixed = None if params is None else (params.vector(), params.numbers())
    rows = limit_rows(terms, [z, u, sig, *extra], fixed=fixed) if MERGE_PAIRS else \
        [(n, e, 0.0, np.inf) for n, e in terms]
    g = ca.vertcat(*[e for _, e, _, _ in rows])
    # sprocket power for the objective: the model's F * r omega with the slip capped (smoothly) at
    # SLIP_CAP, so iterates that break traction see a bounded power instead of the 1e6-fold
    # plateau of slip -> 100 % (the model clips 1 - i at 1e-6); inactive at feasible points when
    # traction_margin < 1 (slips of a few per cent), and the Result reports the model's own power
    pw = []
    for side in ("left", "right"):
        slip = out[f"slip_{side}"]
        slip_c = slip - smooth_pos(slip - SLIP_CAP, 1e-2)
        pw.append(out[f"F_{side}"] * sprocket_rim_speed(out[f"speed_{side}"], slip_c))
    p = ca.vertcat(*pw) / (G * Vs)
    r = ca.vertcat(*[out[n] for n in IMPLICIT_OUTPUTS]) if implicit_slip else ca.SX(0, 1)
    if params is not None:
        # the parts that read only parameters (the plane's slope, its sines and cosines, the
        # soil's tan(phi), ...) computed once per problem, not at every point
        # (``HOIST_PARAMETRIC``): more parameters, of the numbers those parts give
        q, qv = params.vector(), params.numbers()
        outs = [dz, g, p, r]
        if HOIST_PARAMETRIC:
            outs, hs, hexprs = ca.extract_parametric(outs, q)
            if hs:
                hv = ca.Function("hoisted", [q], [ca.vertcat(*hexprs)])(qv)
                q, qv = ca.vertcat(q, *hs), np.concatenate([qv, np.array(hv, float).ravel()])
        f = ca.Function("point", [z, u, sig, *extra, q], list(outs),
                        ["z", "u", "i"] + (list(TERRAIN_INPUTS) if extra else []) + ["q"],
                        ["dz", "g", "p", "r"])
        return f, [(n, lo, hi) for n, _, lo, hi in rows], qv
    f = ca.Function("point", [z, u, sig, *extra], [dz, g, p, r],
                    ["z", "u", "i"] + (list(TERRAIN_INPUTS) if extra else []), ["dz", "g", "p", "r"])
    return f, [(n, lo, hi) for n, _, lo, hi in rows]


def limit_rows(terms, inputs, samples=4, fixed=None):
    """The NLP rows of the limit terms ``terms`` ((name, SX expression >= 0), ``limits.limit_terms``)
    of the point inputs ``inputs``: a list of (name, expression, lower, upper). Two terms whose
    sum is a constant c become the one row e_1 in [0, c] (e_2 = c - e_1 >= 0 is then the upper
    bound): on a plane the two sides of the side-slide limit (cap -/+ lateral demand, cap fixed by
    the slope) and the two roll-over terms (the track loads sum to G cos(slope)); the set of
    feasible points is the same, with fewer rows (each two-sided row is one row of IPOPT's KKT
    system where the pair was two). The sum is taken as constant when its gradient vanishes and
    its value is the same at ``samples`` points drawn inside the scaled input box (the terms are
    analytic, so a sum that is not constant does not pass); on curved ground or a DEM the
    slope varies and no pair merges. The names of a merged row are joined by "|".

    ``fixed``: (SX symbols, their numbers) of the parameters the terms also read (a
    parametric point function): the test and the constant are those of these numbers, so which
    pairs merge is structure of the point function (its C source, its cache key) and the
    constant sum a number of the NLP's bounds."""
    if len(terms) < 2:
        return [(n, e, 0.0, np.inf) for n, e in terms]
    x = ca.vertcat(*[ca.vec(v) for v in inputs])
    E = ca.vertcat(*[e for _, e in terms])
    qs, qv = fixed if fixed is not None else (ca.SX(0, 1), np.zeros(0))
    fn = ca.Function("terms", [x, qs], [E, ca.jacobian(E, x)])
    rng = np.random.default_rng(0)
    vals, jacs = [], []
    for _ in range(samples):
        v, J = fn(rng.uniform(0.05, 0.95, x.shape[0]), qv)
        vals.append(np.array(v).ravel())
        jacs.append(np.array(ca.densify(J)))
    vals, jacs = np.array(vals), np.array(jacs)          # samples x m, samples x m x nx
    rows, used = [], set()
    for a in range(len(terms)):
        if a in used:
            continue
        for b in range(a + 1, len(terms)):
            if b in used:
                continue
            tot, dtot = vals[:, a] + vals[:, b], jacs[:, a, :] + jacs[:, b, :]
            scale = 1.0 + np.abs(jacs[:, a, :]).max() + np.abs(jacs[:, b, :]).max()
            if (np.all(np.isfinite(tot)) and np.all(np.isfinite(dtot))
                    and np.abs(dtot).max() <= 1e-12 * scale
                    and np.ptp(tot) <= 1e-12 * (1.0 + np.abs(tot).max()) and tot[0] > 0.0):
                used.update((a, b))
                rows.append((f"{terms[a][0]}|{terms[b][0]}", terms[a][1], 0.0, float(tot[0])))
                break
        else:
            rows.append((terms[a][0], terms[a][1], 0.0, np.inf))
    return rows


def _stage_function(point, objective, ns, parametric=False):
    """SX Function of one collocation point with every nonlinearity of the NLP there:
    (z, u, i, t, s, *terrain) -> (t dz [4], g [m], r [2 or 0], s - p [ns], t rate [1 if ns]),
    ``point`` the physical point function (``_point_function``), t the interval's scaled duration
    (the step is h = T0 t / N), s the energy slacks (2 per side, 1 when the sides share power, 0
    without an energy objective) and rate = ``slack_energy_rate`` of the slacks and powers. The
    collocation equations and the energy quadrature are then linear in its outputs, which the
    pointwise Hessian needs (``pointwise.lagrangian_hessian``).

    ``parametric`` (``point`` a parametric point function): the objective's efficiencies are
    parameters too, one more input after ``q``, ``qo`` (``parametric.Parameters``); returns
    (function, the numbers of qo)."""
    ins = [ca.SX.sym(point.name_in(k), point.sparsity_in(k)) for k in range(point.n_in())]
    t = ca.SX.sym("t")
    sl = ca.SX.sym("s", ns)
    dz, g, p, r = point.call(ins)
    outs, names = [t * dz, g, r], ["hdz", "g", "r"]
    params = Parameters() if parametric else None
    if ns:
        ptot = p[0] + p[1]
        obj = objective if params is None else params.of(objective, "objective")
        outs += [sl - (ptot if ns == 1 else p), t * slack_energy_rate(obj, ca.sum1(sl), ptot)]
        names += ["sp", "hrate"]
    extra_in, extra_names = ([params.vector()], ["qo"]) if params is not None else ([], [])
    f = ca.Function("stage", ins[:3] + [t, sl] + ins[3:] + extra_in, outs,
                    list(point.name_in())[:3] + ["t", "s"] + list(point.name_in())[3:] + extra_names,
                    names)
    return f if params is None else (f, params.numbers())


def _node_function(point, with_slip, name="node"):
    """SX Function of one interval's start node: (z, u, [i,] *terrain) -> (g, [r]): the limits,
    and the thrust law where the node carries slip variables (``with_slip``, a power cap);
    without them the slips are zero (no limit at the node reads them then). ``name``: the
    Function's (the check points' is another, so that compiled libraries do not clash)."""
    ins = [ca.SX.sym(point.name_in(k), point.sparsity_in(k)) for k in range(point.n_in())]
    call = list(ins)
    if not with_slip:
        call[2] = ca.DM.zeros(point.sparsity_in(2).shape)
    _, g, _, r = point.call(call)
    keep = ins if with_slip else ins[:2] + ins[3:]
    names = [n for k, n in enumerate(point.name_in()) if with_slip or k != 2]
    return ca.Function(name, keep, [g, r] if with_slip else [g], names,
                       ["g", "r"] if with_slip else ["g"])


def _outputs(res):
    """A Function call's outputs as a list (one output comes back bare)."""
    return list(res) if isinstance(res, (list, tuple)) else [res]


def _mapped(fn, n, compiled=None, fixed=0, mapped=None):
    """``fn`` mapped over ``n`` points as an MX Function whose Jacobian is the point's own SX
    Jacobian, mapped (``pointwise.mapped_with_jacobian``; its last ``fixed`` inputs constants of
    the point), when ``CUSTOM_JACOBIAN``; ``compiled``: (fn, its Jacobian) compiled
    (``point_derivatives``), evaluated instead; ``mapped``: (point map, Jacobian map) standing
    for their maps (``compiled.DeferredMap``, None for either: its map)."""
    if not CUSTOM_JACOBIAN:
        if mapped is not None and mapped[0] is not None:
            return mapped[0]
        return (compiled[0] if compiled else fn).map(n)
    return mapped_with_jacobian(fn, n, compiled, fixed, mapped)


def point_derivatives(maps, J_p, w, points, allow_compile=True):
    """The per-point Functions of a pointwise NLP (``transcribe``), one dict per map of
    ``maps``: ``point`` (the point function), ``jac`` (``pointwise.point_jacobian``), ``hess``
    (``point_hessian``), ``grad`` (``point_gradient`` of the outputs the objective ``J_p``
    reads, None if none); compiled to C when ``COMPILE`` and the NLP has at least
    ``COMPILE_POINTS`` points or the libraries are cached (the transient engine's
    ``compiled``: a cached shared library per group, compiled side by side; the SX Functions
    without a compiler). Returns (the dicts, the compiler's stats: kind "compiled", "cached"
    or "virtual machine (why)", wait s). ``allow_compile`` False (a DEM): the SX Functions."""
    maps = normalised_maps(maps)
    rows, _ = objective_rows(w, J_p, maps)
    sx = []
    for (fn, _, _, Q), r in zip(maps, rows):
        k = fixed_inputs(fn, Q)
        sx.append(dict(point=fn, jac=point_jacobian(fn, k), hess=point_hessian(fn, k),
                       grad=point_gradient(fn, r, k) if r.size else None))
    if not COMPILE or not allow_compile:
        return sx, dict(kind="virtual machine (" + ("COMPILE = False" if not COMPILE else
                                                    "not on a DEM: not measured there") + ")")
    # each Hessian in its own library (the largest), the rest together: compiled side by side
    keys = [(k, name) for k, dv in enumerate(sx) for name in ("point", "jac", "grad")
            if dv[name] is not None]
    groups = [[dv["hess"]] for dv in sx] + [[sx[k][name] for k, name in keys]]
    flags = [COMPILE_FLAGS] * len(groups)
    lifted = (_lifted_derivatives(maps, sx, keys, groups, flags, points)
              if COMPILE_CONSTANTS_AS_INPUTS else None)
    if lifted is not None:
        return lifted
    if points < COMPILE_POINTS and not compiled_mod.cached(groups, flags):
        if not DEFERRED_COMPILE:
            return sx, dict(kind=f"virtual machine ({points} points < COMPILE_POINTS = "
                                 f"{COMPILE_POINTS}, not cached)")
        # compiled once their evaluations have cost what their compiler would
        # (``DEFERRED_COMPILE``): each Hessian its own library, the rest one
        deferred = []
        for (_, _, P, _), dv, group in zip(maps, sx, groups):
            deferred.append(_deferred(group, flags[0]))
            dv["hess_mapped"] = deferred[-1].mapped(0, P.shape[1])
        deferred.append(_deferred(groups[-1], flags[-1]))
        for idx, (k, name) in enumerate(keys):
            if name in ("point", "jac"):
                sx[k][name + "_mapped"] = deferred[-1].mapped(idx, maps[k][2].shape[1])
        return sx, dict(kind=f"virtual machine ({points} points < COMPILE_POINTS = "
                             f"{COMPILE_POINTS}, not cached), compiled when they have cost "
                             "their compiler", deferred=deferred)
    group = compiled_mod.start_group(groups, flags=flags)
    fns = group.functions()
    out = [dict(dv) for dv in sx]
    for k, f in enumerate(fns[:len(sx)]):
        out[k]["hess"] = f
    for (k, name), f in zip(keys, fns[len(sx):]):
        out[k][name] = f
    return out, dict(group.stats)


def _lifted_derivatives(maps, sx, keys, groups, flags, points):
    """``point_derivatives`` with ``COMPILE_CONSTANTS_AS_INPUTS``: each library compiled from
    the SX Functions with their constants as an input (``pointwise.lift_constants``), so that
    its C source, hence its cache entry, is that of the structure; each compiled Function is fed
    its problem's constants (``broadcast``, and ``*_mapped``: ``broadcast_map`` over each map's
    points), the SX Functions' values to the last bit. Below ``COMPILE_POINTS`` and not cached:
    the SX Functions, or None with ``DEFERRED_COMPILE`` (whose libraries keep their constants)."""
    lifted = [[_lifted(f) for f in g] for g in groups[:-1]] + [
        [_lifted(f, sx[k]["jac"] if name == "point" else None)
         for (k, name), f in zip(keys, groups[-1])]]
    lgroups = [[fc for fc, _, _ in g] for g in lifted]
    # each point function's Jacobian pattern in its library (``pointwise.jacobian_pattern``),
    # last: CasADi's sparsity of the NLP's Jacobian
    lgroups[-1] += [pattern for (_, name), (_, _, pattern) in zip(keys, lifted[-1])
                    if name == "point"]
    # cached by a key that determines the library (the lifted Functions serialised: no
    # numbers in them), so that a cached library needs no C source
    recipes = [(_lifted_key(g), [f.name() for f in g]) for g in lgroups]
    if points < COMPILE_POINTS and not (compiled_mod.compiler() is not None and all(
            compiled_mod.library_path(None, fl, key).exists()
            for (key, _), fl in zip(recipes, flags))):
        if DEFERRED_COMPILE:
            return None
        return sx, dict(kind=f"virtual machine ({points} points < COMPILE_POINTS = "
                             f"{COMPILE_POINTS}, not cached)")
    group = compiled_mod.start_group([(lambda g=g: g) for g in lgroups], flags=flags,
                                     recipes=recipes)
    fns = group.functions()
    values = [v for g in lifted for _, v, _ in g]
    slots = [(k, "hess") for k in range(len(sx))] + list(keys)
    out = [dict(dv) for dv in sx]
    for (k, name), f, v in zip(slots, fns, values):
        like = sx[k][name]
        out[k][name] = broadcast(f, v, like)
        out[k][name + "_mapped"] = broadcast_map(f, v, maps[k][2].shape[1], like)
    return out, dict(group.stats)


_LIFTED: dict = {}      # serialised SX Function -> (lifted, constants, Jacobian pattern or None)
#: Lifted Functions kept (``_lifted``): the stages, refinements and restarts of one problem
#: transcribe the same point functions again (lifting the switchback's seven: 0.05 s).
LIFTED_MEMO = 64


def _lifted(f, jac=None):
    """(``pointwise.lift_constants`` of ``f``, its constants, and for a point function with
    its Jacobian ``jac`` the lifted function's ``jacobian_pattern``, else None); memoised by
    ``f``'s serialisation (``LIFTED_MEMO``)."""
    key = f.serialize() + ("" if jac is None else "\njac")
    hit = _LIFTED.get(key)
    if hit is None:
        fc, values = lift_constants(f)
        hit = (fc, values, None if jac is None else jacobian_pattern(fc, jac))
        if len(_LIFTED) >= LIFTED_MEMO:
            _LIFTED.pop(next(iter(_LIFTED)))
        _LIFTED[key] = hit
    return hit


def _lifted_key(functions) -> str:
    """The cache key of a library of lifted Functions: their serialisations (structure only)."""
    return "lifted " + "\n".join(f.serialize() for f in functions)


def _deferred(functions, flags):
    """``compiled.Deferred`` of ``functions`` (one library): its budget the expected compiler
    CPU (``COMPILE_CPU_PER_INSTRUCTION``), zero when the library is in the cache already."""
    budget = (0.0 if compiled_mod.cached([functions], [flags]) else
              COMPILE_CPU_PER_INSTRUCTION * sum(f.n_instructions() for f in functions))
    return compiled_mod.Deferred(functions, budget, flags)


def _with_cells(fn, terrain):
    """A DEM point function ``fn`` (trailing inputs ``TERRAIN_INPUTS``) with those replaced by
    the point's cell and its polynomial's coefficients (``ElevationGrid.cells``): the terrain
    derivatives are then SX polynomials of the point's position inside it, so that its SX
    Hessian (``pointwise.point_hessian``) includes the terrain's, the cell being a constant of
    the point (its lookup has no derivative)."""
    k = fn.n_in() - len(TERRAIN_INPUTS)
    ins = [ca.SX.sym(fn.name_in(i), fn.sparsity_in(i)) for i in range(k)]
    cell, coef = ca.SX.sym("cell", 2), ca.SX.sym("c", (terrain.degree + 1) ** 2)
    ter = terrain.cell_derivatives(LENGTH_SCALE * ins[0][0], LENGTH_SCALE * ins[0][1], cell, coef)
    out = fn.call(ins + list(ter[1:]))
    return ca.Function(fn.name(), ins + [cell, coef], out,
                       [fn.name_in(i) for i in range(k)] + ["cell", "c"],
                       [fn.name_out(i) for i in range(fn.n_out())])


def traction_slip(problem) -> float:
    """The thrust-law slip at which a track develops ``traction_margin`` times its maximum
    tractive effort, -. The law F(i) = capacity * shape(i l / K) (``terramechanics.thrust``) is
    monotone in i with Fmax = F(1), so |F| <= margin * Fmax holds exactly when |i| <= this slip,
    whatever the load (the capacity cancels): with slips as NLP variables the two traction rows
    of a track become one bound on its slip variable. Computed with the model's own inverse."""
    veh, soil = problem.vehicle, problem.soil
    W = 0.5 * veh.weight
    Fmax = max_tractive_effort(soil, W, veh.contact_length, veh.track_width)
    i = slip_for_thrust(soil, problem.limits.traction_margin * Fmax, W, veh.contact_length,
                        veh.track_width)
    return float(min(i, 1.0))


def _thrust_slips(problem, Z, U):
    """Numbers: the thrust-law slip of each track (2 x n) at scaled states ``Z`` (4 x n) and
    controls ``U`` (2 x n), from the model's own inverse (``terramechanics.slip_for_thrust``):
    the initial values of the slip variables."""
    veh = problem.vehicle
    Vs = problem.limits.speed_cap(veh)
    kc, ac = problem.limits.curvature_cap(veh), problem.limits.max_accel
    res, *_ = evaluate_states(problem, LENGTH_SCALE * Z[0], LENGTH_SCALE * Z[1], Z[2],
                              np.maximum(Vs * Z[3], 0.0), kc * U[0], ac * U[1])
    return np.vstack([slip_for_thrust(problem.soil, getattr(res, f"F_{side}"),
                                      getattr(res, f"W_{side}"), veh.contact_length,
                                      veh.track_width) for side in ("left", "right")])


def _terrain_inputs(terrain, Z, numeric=False):
    """The extra point-function inputs for the scaled states ``Z`` (4 x n): [] on analytic
    terrain, else the ``TERRAIN_INPUTS`` (1 x n each) of all n points at once from the DEM's
    polynomial pieces (``ElevationGrid.derivatives``: a parametric lookup of each point's cell,
    whose derivative is zero, then one mapped SX polynomial; numbers when ``numeric``). Measured
    on the Jacksboro ridge route (80 intervals, MX NLP): the Hessian of the Lagrangian 119 ms
    and the constraint Jacobian 26 ms per evaluation with the B-spline's call nodes mapped over
    the points, 41 and 9 ms on the pieces, at the same values to 1e-11."""
    if not _external_terrain(terrain):
        return []
    if numeric:
        Z = np.atleast_2d(np.asarray(Z, float))
    return list(terrain.derivatives(LENGTH_SCALE * Z[0, :], LENGTH_SCALE * Z[1, :])[1:])


class _NLP:
    """A minimal SX NLP builder: variables with bounds and initial values, constraints with
    bounds, then one ``nlpsol`` (pure SX, so derivatives are built on the expanded graph)."""

    def __init__(self, sym=ca.SX):
        self.sym = sym
        self.x, self.lbx, self.ubx, self.x0 = [], [], [], []
        self.g, self.lbg, self.ubg = [], [], []
        self.shapes = ([], [])      # (rows, columns) of each variable and constraint block
        self.costate = []           # the constraint blocks of the dynamics (``_warm_arrays``)
        self.time_block = None      # the variable block of the duration

    def variable(self, rows, cols=1, lb=-np.inf, ub=np.inf):
        v = self.sym.sym(f"v{len(self.x)}", rows, cols)
        n = rows * cols
        self.shapes[0].append((rows, cols))
        self.x.append(ca.vec(v))
        self.lbx.append(np.broadcast_to(np.asarray(lb, float).ravel(order="F") if np.ndim(lb) else lb, n))
        self.ubx.append(np.broadcast_to(np.asarray(ub, float).ravel(order="F") if np.ndim(ub) else ub, n))
        self.x0.append(np.zeros(n))
        return v

    def set_initial(self, v, value):
        for k, xv in enumerate(self.x):
            if xv.shape == ca.vec(v).shape and ca.is_equal(xv, ca.vec(v), 1):
                self.x0[k] = np.broadcast_to(np.asarray(value, float).ravel(order="F"),
                                             xv.shape[0]).copy()
                return
        raise KeyError("unknown variable")  # pragma: no cover

    def subject_to(self, expr, lb=0.0, ub=0.0):
        e = ca.vec(expr)
        n = e.shape[0]
        self.shapes[1].append(tuple(expr.shape))
        self.g.append(e)
        self.lbg.append(np.broadcast_to(lb, n))
        self.ubg.append(np.broadcast_to(ub, n))

    def w(self):
        """All variables, stacked (the order of ``arrays``)."""
        return ca.vertcat(*self.x)

    def arrays(self):
        return (ca.vertcat(*self.x), np.concatenate(self.lbx), np.concatenate(self.ubx),
                np.concatenate(self.x0), ca.vertcat(*self.g), np.concatenate(self.lbg),
                np.concatenate(self.ubg))


def run_ipopt(name, arrays, objective, problem, ipopt_extra, t_build, base_options=None,
              lam_x0=None, lam_g0=None):
    """Create IPOPT for an NLP given as ``_NLP.arrays()`` and solve it from its initial values.

    ``problem.solver`` gives verbosity, iteration cap and tolerance; ``base_options`` (plain
    nlpsol/IPOPT options) and ``ipopt_extra`` (keys without the ``ipopt.`` prefix allowed) are
    added. An evaluation error inside IPOPT keeps the initial point for diagnosis and puts the
    error in ``return_status``. Returns (optimal w, IPOPT stats, build time, solve time); the
    build time counts from ``t_build``; ``stats["solve_cpu"]`` is the solve's CPU time (s, this
    process), steadier than the wall time on a shared machine. ``lam_x0``, ``lam_g0``: initial
    multipliers (a warm start); the final ones are returned in ``stats["lam_x"]``, ``["lam_g"]``.
    """
    w, lbx, ubx, x0, g, lbg, ubg = arrays
    opts = {"print_time": False,
            "ipopt.print_level": 5 if problem.solver.verbose else 0,
            "ipopt.sb": "yes", "ipopt.max_iter": problem.solver.max_iter,
            "ipopt.tol": problem.solver.tol}
    opts.update(base_options or {})
    opts.update({(k if k.startswith("ipopt.") or k in ("print_time", "expand") else f"ipopt.{k}"): v
                 for k, v in ipopt_extra.items()})
    report = progress.ipopt_options(w.shape[0], lbg, ubg, problem.solver.max_iter)  # {} when silent
    opts.update(report)
    solver = ca.nlpsol(name, "ipopt", {"x": w, "f": objective, "g": g}, opts)
    build_time = time.perf_counter() - t_build
    progress.current().stage("solve", f"IPOPT on {w.shape[0]} variables, {g.shape[0]} constraints "
                                      f"(built in {build_time:.2g} s)")
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        lam = {k: v for k, v in (("lam_x0", lam_x0), ("lam_g0", lam_g0)) if v is not None}
        sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, **lam)
        wopt = np.array(sol["x"]).ravel()
        stats = dict(solver.stats(), lam_x=np.array(sol["lam_x"]).ravel(),
                     lam_g=np.array(sol["lam_g"]).ravel())
    except RuntimeError as exc:   # an evaluation error: keep the initial point for diagnosis
        wopt = x0
        stats = dict(solver.stats())
        stats["return_status"] = f"error: {str(exc).splitlines()[-1][:200]}"
    stats["solve_cpu"] = time.process_time() - c0
    progress.current().close_bar(f"{stats.get('return_status')} after {stats.get('iter_count')} "
                                 f"iterations")
    return wopt, stats, build_time, time.perf_counter() - t0


def add_collocation_equations(nlp, Xn, Xc, dz_c, C, D, h, N, d, continuity=True):
    """Radau collocation of the dynamics: at each of the d points of every interval the state
    polynomial's derivative (``C``) equals h times the state derivative ``dz_c`` there, and each
    interval ends (``D``) on the next node. ``Xn`` nodes (n x N+1), ``Xc`` and ``dz_c`` the
    collocation points (n x N*d, interval-major); ``h`` the step, one for all intervals or a row
    of N (one per interval). ``continuity`` False: no end-of-interval rows (the nodes after the
    first are the intervals' last points themselves, ``SHARED_NODES``)."""
    hr = ca.repmat(h, Xn.shape[0], 1) if h.shape[1] == N > 1 else h
    for r in range(1, d + 1):
        lhs = C[0, r] * Xn[:, :N]
        for j in range(1, d + 1):
            lhs = lhs + C[j, r] * Xc[:, j - 1::d]
        nlp.subject_to(lhs - hr * dz_c[:, r - 1::d])
    if not continuity:
        return
    end = D[0] * Xn[:, :N]
    for j in range(1, d + 1):
        end = end + D[j] * Xc[:, j - 1::d]
    nlp.subject_to(Xn[:, 1:] - end)


def obstacle_rows(x, y, obstacle, length_scale):
    """The obstacle rows of the NLP at scaled positions ``x``, ``y``: the distance from the
    obstacle's centre per its radius, ``>= 1 + OBSTACLE_INFLATION`` outside it (smoothed at the
    centre by 1e-3 of the radius, where no feasible point lies, so that an iterate there has a
    gradient).

    Why the distance and not its square: the square grows with the distance squared (to 70 at
    100 m from a 12 m obstacle, where the barrier reads it), and its curvature 2 / r^2 is the
    same in every direction, so at an active row (negative multiplier) it makes the Lagrangian
    Hessian concave in both position directions; the distance has a unit gradient everywhere and
    curvature only across the radius, 1 / (d r). Measured (energy solve + minimum-time first
    stage, IPOPT iterations): the shipped plane_obstacles 465 -> 312, and on six variants (60,
    100, 120 intervals, seeds 2-5) 408 -> 153, 416 -> 240, 285 -> 210, 414 -> 294, 228 -> 171,
    272 -> 187 (CPU 51 -> 33 s over the six), the energies within 0.03 %."""
    rs = obstacle.radius / length_scale
    dx = x - obstacle.x / length_scale
    dy = y - obstacle.y / length_scale
    return ca.sqrt(dx * dx + dy * dy + (1e-3 * rs) ** 2) / rs


def add_obstacle_steps(nlp, lim, Xn, N, length_scale):
    """No interval may be longer than half the smallest obstacle radius, so the path cannot jump an
    obstacle between collocation points; with the radius inflated by 1 % the chord between points
    hugging a circle stays outside it (sag < 0.5 % of r). ``Xn`` holds scaled positions."""
    if not lim.obstacles:
        return
    rmin = 0.5 * min(o.radius for o in lim.obstacles) / length_scale
    step_xy = Xn[:2, 1:] - Xn[:2, :N]
    nlp.subject_to(ca.sum1(step_xy * step_xy) / rmin**2, -np.inf, 1.0)


def add_energy_slacks(nlp, obj, p_c, B, N, d, h, rate_scale, sym):
    """The energy objective with exact slacks (docs/optimal-control.md): S >= P, S >= 0 at every collocation
    point (per side, or of P_left + P_right when the sides share power), integrated over each
    interval with the collocation quadrature weights B. ``p_c`` are the scaled sprocket powers at
    the N*d collocation points, ``rate_scale`` turns h * sum(rate) into E / (G L); ``h`` one step
    or a row of N. Returns (slack variable or None, scaled energy expression)."""
    if obj.type not in ("energy", "weighted"):
        return None, sym(0)
    Bw = ca.DM(np.kron(np.ones(N), B[1:]))
    ptot = p_c[0, :] + p_c[1, :]
    if obj.power_sharing:
        S = nlp.variable(1, N * d, 0.0, np.inf)
        nlp.subject_to(S - ptot, 0.0, np.inf)
        rate = slack_energy_rate(obj, S, ptot)
    else:
        S = nlp.variable(2, N * d, 0.0, np.inf)
        nlp.subject_to(S - p_c, 0.0, np.inf)
        rate = slack_energy_rate(obj, S[0, :] + S[1, :], ptot)
    if h.shape[1] == N > 1:
        return S, ca.mtimes(rate, ca.vec(ca.kron(h, ca.DM(B[1:]).T))) * rate_scale
    return S, h * ca.mtimes(rate, Bw) * rate_scale


def objective_expression(problem, energy_s, tT, T, energy_scale):
    """The scaled objective of either transcription, without its smoothing term: the scaled
    energy ``energy_s`` (plus ``time_regularisation`` times the scaled duration ``tT``) for
    ``energy``, ``tT`` for ``time``, the energy plus ``time_weight * T`` (W times s, per
    ``energy_scale`` J) for ``weighted``."""
    obj = problem.objective
    if obj.type == "energy":
        return energy_s + time_term(problem, tT, T)
    if obj.type == "time":
        return tT
    return energy_s + obj.time_weight * T / energy_scale


#: On a DEM the duration term of an ``energy`` objective counts T in units of this many seconds
#: instead of T_guess (``time_regularisation``), s.
DEM_TIME_UNIT = 10.0


def time_term(problem, tT, T):
    """The duration term of an ``energy`` objective, in the objective's units G * 100 m:
    ``solver.time_regularisation`` times the scaled duration ``tT`` = T / T_guess; on a DEM
    ``solver.time_regularisation * T / DEM_TIME_UNIT`` (``T`` in s), i.e. T counted in units of
    10 s, a cost of time_regularisation * G * 10 m/s whatever the guess (the default 1e-4:
    200 W for a 20 t vehicle, 0.2-0.3 % of the drive power of a Jacksboro route).

    Why on a DEM: minimum energy at free final time is nearly flat in the speed, and on a coarse
    grid over a DEM a crawl exploits the collocation quadrature: Jacksboro benchmark pair 1 at
    60 intervals drove 2.9 km in 10,984 s with 93.4 MJ at the collocation points and 112.4 MJ on
    the 5x finer re-check (traction broken between points), after 507 iterations; the 120-interval
    refinement then found 111.3 MJ in 1,420-1,760 s. With a weight of about 140 W the 60-interval
    solve converged in 146 iterations to 111.3 MJ in 1,423 s, passing the re-check (14 W still
    crawled, to 10,983 s). On T / T_guess the weight would depend on the guess (a slow RRT*
    seed of pair 9 crawled again at 10,502 s)."""
    w = problem.solver.time_regularisation
    return w * T / DEM_TIME_UNIT if _external_terrain(problem.terrain) else w * tT


#: Time scale of the control-rate regularisation, s (``rate_regularisation``): its integrals run
#: over t / max(T0, RATE_TIME_SCALE); None: over the normalised time t / T0.
RATE_TIME_SCALE = 100.0


def rate_regularisation(weight, U, Vn, N, duration=None, time_scale=None, Vc=None, tau=None,
                        points=False):
    """The control-rate regularisation of the objective (dimensionless, like the scaled energy):

        w * [ int |d u_kappa / ds|^2 ds + int |d^2 (V / V_cap) / ds^2|^2 ds ],

    s = t / t_r, t_r = max(``duration``, ``time_scale``) (``duration`` the guess's T0; with no
    ``time_scale`` t_r = T0 and s is the normalised time, 0 to 1), r = t_r / T0 >= 1, u_kappa
    the curvature per cap, ``U`` the scaled controls (2 x N+1 at the nodes with linear controls,
    2 x N one per interval, ``CONTROLS``), ``Vn`` the node speeds per cap (1 x N+1), ``Vc`` the
    collocation points' (1 x N*d) and ``tau`` the Radau points with 0 first (linear controls).

    * The curvature term: r N * sum (u_kappa,k+1 - u_kappa,k)^2, the integral exactly for
      linear controls (d u / ds = N r (u_k+1 - u_k) on interval k), for constant ones the same
      sum of the jumps between consecutive intervals.
    * The speed term with linear controls: r^3 N^3 * sum_k (d^2 V_k / d tau^2)^2, V_k the speed
      polynomial of interval k (node and collocation points, local time tau in [0, 1]), its
      second derivative at tau = 1/2: V' = a is linear on the interval and collocation makes V
      exactly quadratic (degree >= 2), so d^2 V / d tau^2 = h (a_k+1 - a_k) is constant and the
      sum the integral exactly. (The node speeds' second differences do not do: they are
      h (a_k+2 - a_k) / 2 there, blind to accelerations that alternate from node to node.) With
      constant controls (and at degree 1, where the speed polynomial is linear): the second
      differences of the node speeds, r^3 N^3 * sum (V_k+2 - 2 V_k+1 + V_k)^2, the change of
      the intervals' speed steps a_k h. Either way a convex quadratic of the state variables (on
      a h it was bilinear, and tripled the iterations of the side-slope traverse).
    * With controls at the collocation points (``points``, ``U`` 2 x N d): both terms on the
      differences of consecutive points (across the nodes too) over their local time steps
      dtau: r N * sum (u_kappa,j+1 - u_kappa,j)^2 / dtau_j and r^3 N^3 * sum (q_j+1 - q_j)^2 /
      dtau_j, q_j = dV/dtau = h a at point j from the interval's speed polynomial (linear in the
      state variables, as above); for a smooth profile the integrals of the same two squares.

    Both terms are grid-independent integrals for a smooth profile (the weight does not depend on
    N: a consistent discretisation) and grow like N^2 for a chattering one.

    Why: where the energy objective is flat (a descent braked by both tracks costs nothing, since
    braking power is free), the optimum's accelerations alternated sign on consecutive intervals
    (the 26-degree switchback: 13-17 alternations at 80 intervals, speeds jumping 0 <-> 1 m/s).
    The speed term picks the smooth profile among those; it is written on the speed, not on the
    acceleration per cap, because a penalty on a itself is cheaper the slower the vehicle drives
    (a ~ 1/T^2 along a given path) and stretched the switchback's duration 2.5-5 fold. A cost on
    braking power (eps * max(-P, 0), eps = 0.02-0.2) did not remove the U-turn's alternations
    (18-20 in 60 intervals): its braking is set by the descent, not free to move.

    Why the time scale: over the normalised time, a speed pulse of a given size and length costs
    (T / t)^3 less in a short manoeuvre than in a long one, so the weight that kept the 10-minute
    switchback smooth (1e-9) left the 30-second U-turn chattering (20 alternations in 60
    intervals, 6 in a row), and 1e-7, which smooths the U-turn, cost the switchback 1.45 %. With
    time in units of max(T0, 100 s), manoeuvres longer than 100 s keep the normalised form, and
    in a shorter one a pulse costs what it would in a 100-second one. Measured at the shipped
    intervals with constant controls (``benchmarks/bench_regularisation.py``): the U-turn with
    t_r = 50, 100, 200 s: longest run of alternations 3, 1, 1 at 50.5, 57.4, 93.0 kJ (51.9 kJ
    unregularised, chattering). What weight 1e-9 costs against 0 at the shipped intervals
    (``bench_regularisation.py --weights 0 1e-9 --controls linear|constant``), linear | constant,
    the objective and the longest run of alternations 0 -> 1e-9: switchback -0.81 %, 5 -> 2 |
    +0.75 %, 15 -> 2; U-turn +32 % (66.5 -> 88.0 kJ), 3 -> 2 | +15 % (50.8 -> 58.2 kJ), 4 -> 1;
    side slope +0.02 %, 6 -> 1 | +0.02 %, 2 -> 1; obstacles +0.01 %, 4 -> 1 | +0.00 %, 1 -> 2;
    minimum-time climb -0.30 %, 2 -> 0 | +0.13 %, 3 -> 0.

    ``transcribe`` passes ``weight`` = ``solver.rate_regularisation`` times |objective at the
    initial guess| (``REGULARISATION_RELATIVE``): the objective is energy per G * 100 m, so an
    absolute weight is a hundred times dearer, relative to the energy, on a 50 kJ U-turn than on
    a 16 MJ climb. Measured on the 20-degree U-turn (60 intervals): with the absolute weight its
    bang-bang optimum (49.5 kJ, the energy of the f4805a4 engine) paid 45 kJ of regularisation, and
    the solve settled at 60 kJ; with the relative weight at 51.4 kJ (the switchback, whose guess
    objective is 0.5, keeps at most 3 alternations). At 1e-8 a Jacksboro route of the dem_route
    example (benchmark pair 5) stopped at 600 iterations; at 1e-9 and at 0 it converged in 41
    and 40 (routes last far longer than 100 s, so the time scale leaves them as they were)."""
    if weight == 0.0:
        return 0.0
    dk = U[0, 1:] - U[0, :-1]
    r = max(1.0, time_scale / duration) if time_scale is not None and duration else 1.0
    d = 0 if tau is None else len(tau) - 1
    if points and d >= 2:
        # controls at the collocation points: the differences of consecutive points (across the
        # nodes too) over their local time steps dtau (tau_j+1 - tau_j, tau_1 across a node)
        dtau = np.diff(np.concatenate([tau[1:], [1.0 + tau[1]]]))
        inv = ca.DM(np.tile(1.0 / dtau, N)[:-1]).T          # 1 x (N d - 1)
        # the speed's slope per interval dV/dtau = h a at each point, from the speed polynomial
        # (``radau_tables``: C[j, r] = dL_j / dtau at point r), linear in the state variables
        _, Cd, _, _, _ = radau_tables(d)
        q = [Cd[0, j] * Vn[:N] for j in range(1, d + 1)]
        for j in range(1, d + 1):
            for i in range(1, d + 1):
                q[j - 1] = q[j - 1] + Cd[i, j] * Vc[i - 1::d]
        qv = ca.vec(ca.vertcat(*q)).T                      # 1 x N d, interval-major
        dq = qv[1:] - qv[:-1]
        return (weight * r * N * ca.sum2(dk ** 2 * inv)
                + weight * r ** 3 * N ** 3 * ca.sum2(dq ** 2 * inv))
    if U.shape[1] == N + 1 and Vc is not None and d >= 2:
        # the second derivative at tau = 1/2 of the Lagrange basis on [0, tau_1 .. tau_d]
        w2 = np.array([np.polyder(np.poly1d(np.poly(np.delete(tau, j)))
                                  / np.prod(tau[j] - np.delete(tau, j)), 2)(0.5)
                       for j in range(d + 1)])
        d2v = w2[0] * Vn[:N]
        for j in range(1, d + 1):
            d2v = d2v + w2[j] * Vc[j - 1::d]
    else:
        d2v = Vn[2:] - 2 * Vn[1:-1] + Vn[:-2]
    return weight * r * N * ca.sumsqr(dk) + weight * r ** 3 * N ** 3 * ca.sumsqr(d2v)


def position_box(problem):
    """(x_min, x_max, y_min, y_max) in m for every point of the path: the corridor, intersected
    with the terrain's extent (a DEM's B-spline extrapolates its edge cells outside it, so a
    path may not leave it; docs/optimal-control.md "terrain bounds")."""
    c = problem.limits.corridor
    box = [c.x_min, c.x_max, c.y_min, c.y_max] if c is not None else [-np.inf, np.inf] * 2
    tb = getattr(problem.terrain, "bounds", None)
    if tb is not None:
        box = [max(box[0], tb[0]), min(box[1], tb[1]), max(box[2], tb[2]), min(box[3], tb[3])]
    return tuple(float(v) for v in box)


def transcribe(problem, guess, N, d, sym=ca.MX, margin=0.0, pointwise=False, reg_scale=None):
    """Build the NLP: returns (nlp builder, objective, dict of symbolic pieces, scales).
    ``margin`` (per weight, >= 0) is kept on every limit at every point but the start node
    (mesh-refinement solves use it, see ``Collocation.solve``). ``pointwise`` (MX, analytic
    terrain): the outer graph is written on placeholders of the point outputs, kept in
    ``parts`` ("J_p", "g_p", "maps") for ``pointwise.lagrangian_hessian``. ``reg_scale``: the
    (objective, duration) scales of the control-rate regularisation (``rate_regularisation``),
    by default this guess's; ``Collocation.solve`` passes those of its first solve to the later
    ones, so that every stage of one solve minimises the same objective (``parts["reg_scale"]``
    returns those used)."""
    veh, lim, obj = problem.vehicle, problem.limits, problem.objective
    Vs = lim.speed_cap(veh)
    kc, ac = lim.curvature_cap(veh), lim.max_accel
    tau, C, D, B, _ = radau_tables(d)
    implicit = IMPLICIT_SLIP and needs_slip(problem)
    power_at_nodes = implicit and lim.power_cap(veh) is not None
    T0 = max(guess.duration, 1e-3)
    st, gl = problem.start, problem.goal
    xlo, xhi, ylo, yhi = position_box(problem)
    zlb = np.array([xlo / LENGTH_SCALE, ylo / LENGTH_SCALE, -np.inf, VMIN / Vs])[:, None]
    zub = np.array([xhi / LENGTH_SCALE, yhi / LENGTH_SCALE, np.inf, 1.0])[:, None]

    nlp = _NLP(sym)
    lbn, ubn = np.repeat(zlb, N + 1, 1), np.repeat(zub, N + 1, 1)
    z0 = [st.x / LENGTH_SCALE, st.y / LENGTH_SCALE, st.yaw, st.speed / Vs]
    lbn[:, 0] = ubn[:, 0] = z0
    lbn[0, N] = ubn[0, N] = gl.x / LENGTH_SCALE
    lbn[1, N] = ubn[1, N] = gl.y / LENGTH_SCALE
    if gl.speed is not None:
        lbn[3, N] = ubn[3, N] = gl.speed / Vs
    if gl.yaw is not None:
        # the goal yaw modulo 2 pi: fixed to the branch nearest the guess's final yaw
        yend = float(np.unwrap(guess.yaw)[-1]) - float(np.unwrap(guess.yaw)[0]) + st.yaw
        lbn[2, N] = ubn[2, N] = gl.yaw + 2 * math.pi * round((yend - gl.yaw) / (2 * math.pi))
    linear, points = CONTROLS == "linear", CONTROLS == "points" and d > 1
    pts = tau[1:] if points else None       # the controls' local times (``controls_at``)
    clb, cub = np.repeat(zlb, N * d, 1), np.repeat(zub, N * d, 1)
    if NODE_SPEED_BOUNDS_ONLY and _external_terrain(problem.terrain):
        # each speed bound on one variable only (``NODE_SPEED_BOUNDS_ONLY``)
        if linear or points:    # the speed is not linear on an interval: bounded at every point
            free = slice(1, N + 1) if gl.speed is None else slice(1, N)
            lbn[3, free], ubn[3, free] = -np.inf, np.inf
        else:               # linear on each interval: its node bounds bound every point
            clb[3, :], cub[3, :] = -np.inf, np.inf
    if SHARED_NODES:
        # the node after each interval is its last Radau point (tau = 1): one variable, with
        # the bounds of both (``SHARED_NODES``)
        clb[:, d - 1::d] = np.maximum(clb[:, d - 1::d], lbn[:, 1:])
        cub[:, d - 1::d] = np.minimum(cub[:, d - 1::d], ubn[:, 1:])
        X0 = nlp.variable(4, 1, lbn[:, :1], ubn[:, :1])
        Xc = nlp.variable(4, N * d, clb, cub)
        Xn = ca.horzcat(X0, Xc[:, d - 1::d])
    else:
        Xn = X0 = nlp.variable(4, N + 1, lbn, ubn)
        Xc = nlp.variable(4, N * d, clb, cub)
    # the controls (``CONTROLS``): at the N + 1 nodes, linear in time on each interval, at the
    # N d collocation points, or one per interval
    U = nlp.variable(2, N + 1 if linear else N * d if points else N, -1.0, 1.0)
    if STAGEWISE_TIME:
        # the duration as one variable per interval, all equal: each interval's equations then
        # involve only its own time, so the KKT matrix stays banded (one shared T couples every
        # collocation equation and the Hessian gets a dense row and column)
        tTk = nlp.variable(1, N, 0.02, 50.0)
        nlp.time_block = len(nlp.x) - 1
        nlp.subject_to(tTk[1:] - tTk[:-1])
        nlp.costate.append(len(nlp.g) - 1)
        tT = tTk[0]
    else:
        tTk = tT = nlp.variable(1, 1, 0.02, 50.0)
        nlp.time_block = len(nlp.x) - 1
    T = T0 * tT

    if linear and d > 1:
        # the controls at the d - 1 inner points of each interval as variables, linear in time
        # between the nodes by equalities: every point input is then one NLP variable, which
        # the pointwise Hessian needs (``pointwise.lagrangian_hessian``); the last point
        # (tau = 1) takes the next node's controls themselves
        Ui = nlp.variable(2, N * (d - 1), -1.0, 1.0)
        inner = [k * d + j for k in range(N) for j in range(d - 1)]
        nlp.subject_to(Ui - controls_at(U, N, tau[1:])[:, inner])
        cols = np.empty(N * d, dtype=int)
        cols[inner] = N + 1 + np.arange(N * (d - 1))
        cols[d - 1::d] = np.arange(1, N + 1)
        Uc = ca.horzcat(U, Ui)[:, cols.tolist()]  # each interval's controls at its d points
    else:
        # (degree 1 with linear controls: the one point, tau = 1, takes the next node's)
        Ui = None
        Uc = U[:, 1:] if linear else U if points else controls_at(U, N, tau[1:])
    # the limits at the start node; with linear controls every other node is the last point of
    # the interval before (same state, same controls), so the start node only, since the same
    # limit twice on one point made the active set degenerate (``NODE_SPEED_BOUNDS_ONLY``)
    nn = 1 if linear else N
    # the controls at the nodes: the interval's own (constant); with ``points`` the interval's
    # control polynomial at tau = 0 (``controls_at``), as variables within the caps tied to the
    # points' by equalities (every point input one NLP variable, for the pointwise Hessian)
    Un = U[:, :nn]
    if points:
        Un = nlp.variable(2, N, -1.0, 1.0)
        nlp.subject_to(Un - controls_at(U, N, [0.0], pts))
        pd = d - 1 if POINT_DEGREE is None else min(int(POINT_DEGREE), d - 1)
        if pd < d - 1:
            # the coefficients of degree > pd of each interval's polynomial through its points
            M = np.linalg.inv(np.vander(pts, d, increasing=True))[pd + 1:]   # (d-1-pd) x d
            nlp.subject_to(ca.vec(ca.mtimes(U, ca.kron(ca.DM.eye(N), ca.DM(M.T)))))
    tc = ca.kron(tTk, ca.DM.ones(1, d)) if STAGEWISE_TIME else ca.repmat(tT, 1, N * d)
    # thrust-law slips: variables where a power is needed (every collocation point; the start
    # nodes too when a power cap is in force); the node function has no slip input elsewhere
    # (no limit there depends on them). Where they are variables, the traction limits are
    # bounds on them (``traction_slip``), except in a solve that keeps a margin on every limit
    # (refinement), which keeps the rows
    bounds = implicit and SLIP_TRACTION_BOUNDS and margin == 0.0
    ib = traction_slip(problem) if bounds else SLIP_BOUND
    # the problem's numbers as parameters of the point functions (``COMPILE_PARAMETRIC``):
    # q_c, q_n their numbers, constants of every point
    param = pointwise and COMPILE_PARAMETRIC and not _external_terrain(problem.terrain)
    point_c, rows_c, *q_c = _point_function(problem, implicit_slip=implicit,
                                            traction_rows=not bounds, parametric=param)
    ns = 0 if obj.type not in ("energy", "weighted") else (1 if obj.power_sharing else 2)
    stage_c = _stage_function(point_c, obj, ns, parametric=param)
    if param:
        stage_c, q_o = stage_c
        q_s = np.concatenate([q_c[0], q_o])
    Ic = nlp.variable(2, N * d, -ib, ib) if implicit else ca.DM.zeros(0, N * d)
    S = nlp.variable(ns, N * d, 0.0, np.inf) if ns else None
    rows_n, q_n = rows_c, q_c
    if power_at_nodes:
        node = _node_function(point_c, with_slip=True)
        In = nlp.variable(2, nn, -ib, ib)
        node_in = [Xn[:, :nn], Un, In]
    else:
        point_n, rows_n, *q_n = _point_function(problem, implicit_slip=implicit,
                                                traction_rows=True, parametric=param)
        node = _node_function(point_n, with_slip=False)
        In = None
        node_in = [Xn[:, :nn], Un]
    stage_in = [Xc, Uc, Ic, tc, S if ns else ca.DM.zeros(0, N * d)]
    # (point function, its inputs, the numbers of its parameters or None)
    groups = [(stage_c, stage_in, q_s if param else None), (node, node_in, (q_n or [None])[0])]
    tm = np.asarray(CHECK_POINTS if linear or (points and POINT_CHECKS) else (), float)
    nm = len(tm)
    if nm:
        # the limits also at the check points (``CHECK_POINTS``): their states, controls and slips
        # as variables tied by linear equalities to the interval's state polynomial and controls
        # (the pointwise Hessian needs every point input to be one variable), the thrust law there
        Lm = lagrange_matrix(tau, tm)
        Xm = nlp.variable(4, N * nm, np.repeat(zlb, N * nm, 1), np.repeat(zub, N * nm, 1))
        for j in range(nm):
            poly = Lm[j, 0] * Xn[:, :N]
            for i in range(1, d + 1):
                poly = poly + Lm[j, i] * Xc[:, i - 1::d]
            nlp.subject_to(Xm[:, j::nm] - poly)
        Um = nlp.variable(2, N * nm, -1.0, 1.0)
        nlp.subject_to(Um - controls_at(U, N, tm, pts))
        if implicit:
            Im = nlp.variable(2, N * nm, -ib, ib)
            groups.append((_node_function(point_c, with_slip=True, name="check"), [Xm, Um, Im],
                           (q_c or [None])[0]))
        else:               # (no slips: no power cap, hence ``point_n``)
            groups.append((_node_function(point_n, with_slip=False, name="check"), [Xm, Um],
                           (q_n or [None])[0]))
    maps = []           # (point function, stacked inputs, placeholder, constants) of a pointwise Hessian
    if pointwise:
        # placeholders for the mapped point outputs: the outer graph is linear in them
        # (``pointwise.lagrangian_hessian``); replaced by the maps below. On a DEM each point's
        # cell and polynomial are constants of the point (``_with_cells``)
        outs = []
        dem = _external_terrain(problem.terrain)
        for fn, ins, qv in groups:
            n = ins[0].shape[1]
            Q = None if qv is None else ca.DM(np.repeat(qv[:, None], n, 1))
            if dem:
                fn = _with_cells(fn, problem.terrain)
                Q = ca.vertcat(*problem.terrain.cells(LENGTH_SCALE * ins[0][0, :],
                                                      LENGTH_SCALE * ins[0][1, :]))
            P = ca.MX.sym(f"P_{fn.name()}", sum(fn.size1_out(k) for k in range(fn.n_out())), n)
            maps.append((fn, ca.vertcat(*ins), P, Q))
            outs.append(ca.vertsplit(P, np.cumsum([0] + [fn.size1_out(k)
                                                         for k in range(fn.n_out())]).tolist()))
    else:
        outs = [_outputs(fn.map(ins[0].shape[1])(*ins, *_terrain_inputs(problem.terrain, ins[0])))
                for fn, ins, _ in groups]
    hdz_c, g_c, r_c = outs[0][:3]
    # the dynamics: h dz = (T0 / N) (tT dz), the point function gives tT dz
    dyn0 = len(nlp.g)
    add_collocation_equations(nlp, Xn, Xc, hdz_c, C, D, ca.DM(T0 / N), N, d,
                              continuity=not SHARED_NODES)
    nlp.costate.extend(range(dyn0, len(nlp.g)))
    if implicit:         # the thrust law at every point that carries slip variables
        nlp.subject_to(r_c)
        if power_at_nodes:
            nlp.subject_to(outs[1][1])
    # every limit at every point (``margin`` kept at all but the start node)
    # (a merged pair's row e in [0, c] keeps the margin at both ends, ``limit_rows``)
    lo_c, hi_c = (np.array([r[k] for r in rows_c])[:, None] for k in (1, 2))
    nlp.subject_to(g_c, np.repeat(lo_c + margin, N * d, 1).ravel(order="F"),
                   np.repeat(hi_c - margin, N * d, 1).ravel(order="F"))
    g_n = outs[1][0]
    lo_n, hi_n = (np.repeat(np.array([r[k] for r in rows_n])[:, None], nn, 1) for k in (1, 2))
    if margin > 0.0:
        # the start node: the given state may sit on a limit
        lo_n[:, 1:] += margin
        hi_n[:, 1:] -= margin
    nlp.subject_to(g_n, lo_n.ravel(order="F"), hi_n.ravel(order="F"))
    if nm:
        rows_m = rows_c if implicit else rows_n
        lo_m, hi_m = (np.array([r[k] for r in rows_m])[:, None] for k in (1, 2))
        nlp.subject_to(outs[2][0], np.repeat(lo_m + margin, N * nm, 1).ravel(order="F"),
                       np.repeat(hi_m - margin, N * nm, 1).ravel(order="F"))
        if implicit:
            nlp.subject_to(outs[2][1])
    heading_rows = None
    if lim.max_heading_step is not None:     # optional, and grid-dependent (``Limits``)
        step = lim.max_heading_step
        first = sum(e.shape[0] for e in nlp.g)
        heading_rows = (first, first + N)    # their rows in g (a warm release drops them)
        nlp.subject_to(Xn[2, 1:] - Xn[2, :N], -step, step)
    allx = ca.horzcat(Xn[:, :1] if SHARED_NODES else Xn, Xc)   # every point once
    for o in lim.obstacles:
        nlp.subject_to(obstacle_rows(allx[0, :], allx[1, :], o, LENGTH_SCALE),
                       1.0 + OBSTACLE_INFLATION, np.inf)
    add_obstacle_steps(nlp, lim, Xn, N, LENGTH_SCALE)
    if ns:
        # the slacks S >= P (per side, or of P_left + P_right when the sides share power), and
        # the energy by the collocation quadrature of tT * rate (``_stage_function``)
        nlp.subject_to(outs[0][3], 0.0, np.inf)
        Bw = ca.DM(np.kron(np.ones(N), B[1:]))
        energy_s = (T0 / N) * ca.mtimes(outs[0][4], Bw) * (Vs / LENGTH_SCALE)
    else:
        energy_s = sym(0)
    energy_scale = veh.weight * LENGTH_SCALE
    J = objective_expression(problem, energy_s, tT, T, energy_scale)
    if pointwise:
        J_p, g_p = J, ca.vertcat(*nlp.g)
        derivs, compile_stats = point_derivatives(maps, J_p, nlp.w(), N * (d + nm) + nn,
                                                  allow_compile=not _external_terrain(problem.terrain))
        real = []
        for (fn, Xin, _, Q), dv in zip(normalised_maps(maps), derivs):
            XQ = Xin if Q is None else ca.vertcat(Xin, Q)
            real.append(ca.vertcat(*_outputs(_mapped(
                fn, Xin.shape[1], (dv["point"], dv["jac"]), fixed_inputs(fn, Q),
                (dv.get("point_mapped"), dv.get("jac_mapped")))(*ca.vertsplit(
                    XQ, np.cumsum([0] + [fn.size1_in(k) for k in range(fn.n_in())]).tolist())))))
        P_all = [m[2] for m in maps]
        sub = ca.substitute([J, energy_s, *nlp.g], P_all, real)
        J, energy_s = sub[0], sub[1]
        nlp.g = list(sub[2:])

    # initial guess on the grid
    tgrid = (np.arange(N)[:, None] + tau[None, 1:]).ravel() / N
    gn, gc = guess.sample(np.arange(N + 1) / N), guess.sample(tgrid)
    # the controls at the nodes (linear), the collocation points or the middle of each interval
    um = gn if linear else gc if points else guess.sample((np.arange(N) + 0.5) / N)
    shift = 2 * math.pi * round((gn["yaw"][0] - st.yaw) / (2 * math.pi))

    def zs(gv):
        return np.vstack([gv["x"] / LENGTH_SCALE, gv["y"] / LENGTH_SCALE, gv["yaw"] - shift,
                          np.clip(gv["speed"] / Vs, 0.0, 1.0)])

    Z0n, Z0c = zs(gn), zs(gc)
    U0 = np.vstack([np.clip(um["curvature"] / kc, -1, 1), np.clip(um["accel"] / ac, -1, 1)])
    nlp.set_initial(X0, Z0n[:, :X0.shape[1]])
    nlp.set_initial(Xc, Z0c)
    U0c = controls_at(U0, N, tau[1:], pts)
    nlp.set_initial(U, U0)
    if points:
        nlp.set_initial(Un, np.clip(controls_at(U0, N, [0.0], pts), -1.0, 1.0))
    if Ui is not None:
        nlp.set_initial(Ui, U0c[:, inner])
    nlp.set_initial(tTk, np.ones(tTk.shape[1]))
    I0c = np.zeros((0, N * d))
    if implicit:
        I0c = np.clip(_thrust_slips(problem, Z0c, U0c), -ib, ib)
        nlp.set_initial(Ic, I0c)
        if power_at_nodes:
            U0n = np.clip(controls_at(U0, N, [0.0], pts), -1.0, 1.0) if points else U0[:, :nn]
            nlp.set_initial(In, np.clip(_thrust_slips(problem, Z0n[:, :nn], U0n), -ib, ib))
    if nm:
        Lm0 = np.concatenate([Z0n[:, :N, None], Z0c.reshape(4, N, d)], axis=2) @ Lm.T  # 4 x N x nm
        Z0m, U0m = Lm0.reshape(4, N * nm), controls_at(U0, N, tm, pts)
        nlp.set_initial(Xm, Z0m)
        nlp.set_initial(Um, U0m)
        if implicit:
            nlp.set_initial(Im, np.clip(_thrust_slips(problem, Z0m, U0m), -ib, ib))
    if S is not None:
        pv = np.array(point_c.map(N * d)(Z0c, U0c, I0c,
                                       *_terrain_inputs(problem.terrain, Z0c, numeric=True),
                                       *q_c)[2])
        s0 = np.maximum(pv.sum(0, keepdims=True) if obj.power_sharing else pv, 0.0) + 1e-3
        nlp.set_initial(S, s0)
    # the objective at the initial guess: the scale of the control-rate regularisation's weight
    # and of IPOPT's objective (``OBJECTIVE_SCALING``)
    J0 = abs(float(ca.Function("J0", [nlp.w()], [J])(np.concatenate(nlp.x0))))
    J0 = J0 if math.isfinite(J0) and J0 > 0.0 else 1.0
    scale = J0 if REGULARISATION_RELATIVE and not _external_terrain(problem.terrain) else 1.0
    reg_scale = tuple(reg_scale) if reg_scale is not None else (scale, T0)
    smooth = rate_regularisation(problem.solver.rate_regularisation * reg_scale[0], U, Xn[3, :],
                                 N, duration=reg_scale[1], time_scale=RATE_TIME_SCALE,
                                 Vc=Xc[3, :], tau=tau, points=points)
    J = J + smooth
    if pointwise:
        J_p = J_p + smooth
    parts = dict(Xn=Xn, Xc=Xc, U=U, control_points=pts, tT=tT, T=T, energy_s=energy_s, J=J,
                 objective_scale=J0,
                 heading_rows=heading_rows,
                 reg_scale=reg_scale)
    if pointwise:
        parts.update(J_p=J_p, g_p=g_p, maps=maps, derivatives=derivs, compiled=compile_stats)
    scales = dict(Vs=Vs, kc=kc, ac=ac, T0=T0, energy_scale=energy_scale)
    return nlp, parts, scales


def _solve(problem, guess, N, d, ipopt_extra, margin=0.0, lam_x0=None, lam_g0=None, x0=None,
           reg_scale=None):
    t_build = time.perf_counter()
    # on a DEM the spline's cell lookup is an MX parametric index (``_terrain_inputs``): there
    # the NLP stays MX, the mapped point function one call, with CasADi's own Hessian and the
    # DEM's IPOPT options; on analytic terrain the Hessian is assembled per point
    dem = _external_terrain(problem.terrain)
    sym, ipopt_extra = ((ca.MX, {**DEM_IPOPT, **ipopt_extra}) if dem else
                        (NLP_SYM, {**PLANE_IPOPT, **ipopt_extra}))
    if not dem and problem.objective.type == "time":
        ipopt_extra = {**TIME_IPOPT, **ipopt_extra}
    pointwise = sym is ca.MX and POINTWISE_HESSIAN and (DEM_POINTWISE or not dem)
    nlp, parts, sc = transcribe(problem, guess, N, d, sym=sym, margin=margin, pointwise=pointwise,
                                reg_scale=reg_scale)
    arrays = nlp.arrays()
    if any(v is not None and np.size(v) != np.size(a) for v, a in
           ((x0, arrays[3]), (lam_x0, arrays[3]), (lam_g0, arrays[5]))):
        x0 = lam_x0 = lam_g0 = None     # a warm start of another NLP's shape: from the guess
    if x0 is not None:
        arrays = (*arrays[:3], np.asarray(x0, float), *arrays[4:])
    w, g = arrays[0], arrays[4]
    base = {}
    keys = {k.split(".")[-1] for k in ipopt_extra}
    if OBJECTIVE_SCALING and not dem and "obj_scaling_factor" not in keys:
        lo, hi = OBJECTIVE_SCALING_RANGE
        base["ipopt.obj_scaling_factor"] = float(min(max(1.0 / parts["objective_scale"], lo), hi))
    if pointwise:
        dv = parts["derivatives"]
        base["hess_lag"] = lagrangian_hessian(w, parts["J_p"], parts["g_p"], parts["maps"],
                                              hessians=[v["hess"] for v in dv],
                                              mapped=[v.get("hess_mapped") for v in dv],
                                              convexify=POINTWISE_CONVEX)
        parts["deferred"] = parts["compiled"].pop("deferred", None)
        grad_f = (objective_gradient(w, parts["J_p"], parts["maps"],
                                     gradients=[v["grad"] for v in dv],
                                     mapped=[v.get("grad_mapped") for v in dv])
                  if POINTWISE_GRADIENT else None)
        if grad_f is not None:
            base["grad_f"] = grad_f
    wopt, stats, build_time, solve_time = run_ipopt("traverse", arrays, parts["J"], problem,
                                                    ipopt_extra, t_build, base, lam_x0=lam_x0,
                                                    lam_g0=lam_g0)
    ev = ca.Function("ev", [w], [parts["Xn"], parts["Xc"], parts["U"], parts["T"], parts["J"],
                                 parts["energy_s"]])
    Xn_v, Xc_v, U_v, T_v, J_v, E_v = (np.array(a) for a in ev(wopt))
    Vs, kc, ac = sc["Vs"], sc["kc"], sc["ac"]
    raw = dict(
        N=N, degree=d, T=float(T_v.ravel()[0]),
        nodes=np.vstack([Xn_v[0] * LENGTH_SCALE, Xn_v[1] * LENGTH_SCALE, Xn_v[2], Xn_v[3] * Vs]),
        colloc=np.vstack([Xc_v[0] * LENGTH_SCALE, Xc_v[1] * LENGTH_SCALE, Xc_v[2], Xc_v[3] * Vs]),
        controls=np.vstack([U_v[0] * kc, U_v[1] * ac]), control_points=parts["control_points"],
        objective=float(J_v.ravel()[0]), energy_nlp=float(E_v.ravel()[0]) * sc["energy_scale"],
    )
    solver_stats = dict(
        return_status=str(stats.get("return_status", "unknown")),
        success=bool(stats.get("success", False)),
        iterations=int(stats.get("iter_count", -1)),
        build_time=build_time, solve_time=solve_time, solve_cpu=float(stats.get("solve_cpu", 0.0)),
        intervals=N, degree=d, variables=int(w.shape[0]), constraints=int(g.shape[0]),
        initial_guess=guess.note, lam_x=stats.get("lam_x"), lam_g=stats.get("lam_g"), w=wopt,
        regularisation_scale=tuple(float(v) for v in parts["reg_scale"]),
        heading_rows=parts["heading_rows"],
        layout=dict(x=nlp.shapes[0], g=nlp.shapes[1], costate=list(nlp.costate), N=N, d=d,
                    T0=sc["T0"], state_blocks=0 if SHARED_NODES else 2,
                    time_block=nlp.time_block),
    )
    if parts.get("compiled"):
        solver_stats["compiled"] = dict(parts["compiled"])
        if parts.get("deferred"):
            solver_stats["compiled"]["deferred"] = [d.describe() for d in parts["deferred"]]
    return collocation_result(problem, raw, solver_stats, lambda t, Z, U: evaluate_trajectory(
        problem, t, Z[0], Z[1], Z[2], Z[3], U[0], U[1]))
