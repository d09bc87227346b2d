"""The NLP of the traverse OCP on one grid: Radau direct collocation on CasADi +
IPOPT (docs/optimal-control.md).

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

``transcribe`` builds the NLP of one grid, ``_solve`` solves it (IPOPT options per terrain and
objective, the pointwise Hessian) and returns a ``Result``; ``collocation.Collocation`` stages
those solves. Split out of collocation.py (round 8).
"""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np

from ..limits import slack_energy_rate
from . import ipopt_run, point_functions
from .ipopt_run import _NLP
from .point_functions import (_external_terrain, _mapped, _node_function, _outputs,
                              _point_function, _stage_function, _terrain_inputs, _thrust_slips,
                              _with_cells, needs_slip, point_derivatives, traction_slip)
from .pointwise import fixed_inputs, lagrangian_hessian, normalised_maps, objective_gradient
from .postprocess import collocation_result, controls_at, evaluate_trajectory
from .radau import lagrange_matrix, radau_tables

VMIN = 0.0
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
#: With ``POINTWISE_HESSIAN``: the objective's gradient from per-point SX gradients of the outputs
#: it reads (``pointwise.objective_gradient``) instead of CasADi's reverse sweep through the whole
#: mapped point function. The same numbers (to the last bit on the shipped problems), so the
#: same iterations; measured on the switchback (80 intervals, energy solve, 152 iterations):
#: ``grad_f`` 0.25 -> 0.025 s of CPU in 308 calls (solve 2.3 -> 2.0 s).
POINTWISE_GRADIENT = True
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
    zlb = np.array([xlo / point_functions.LENGTH_SCALE, ylo / point_functions.LENGTH_SCALE, -np.inf,
                    VMIN / Vs])[:, None]
    zub = np.array([xhi / point_functions.LENGTH_SCALE, yhi / point_functions.LENGTH_SCALE, np.inf,
                    1.0])[:, None]

    nlp = _NLP(sym)
    lbn, ubn = np.repeat(zlb, N + 1, 1), np.repeat(zub, N + 1, 1)
    z0 = [st.x / point_functions.LENGTH_SCALE, st.y / point_functions.LENGTH_SCALE, st.yaw, st.speed / Vs]
    lbn[:, 0] = ubn[:, 0] = z0
    lbn[0, N] = ubn[0, N] = gl.x / point_functions.LENGTH_SCALE
    lbn[1, N] = ubn[1, N] = gl.y / point_functions.LENGTH_SCALE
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
                Q = ca.vertcat(*problem.terrain.cells(point_functions.LENGTH_SCALE * ins[0][0, :],
                                                      point_functions.LENGTH_SCALE * ins[0][1, :]))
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
        nlp.subject_to(obstacle_rows(allx[0, :], allx[1, :], o, point_functions.LENGTH_SCALE),
                       1.0 + OBSTACLE_INFLATION, np.inf)
    add_obstacle_steps(nlp, lim, Xn, N, point_functions.LENGTH_SCALE)
    if ns:
        # the slacks S >= P (per side, or of P_left + P_right when the sides share power), and
        # the energy by the collocation quadrature of tT * rate (``_stage_function``)
        nlp.subject_to(outs[0][3], 0.0, np.inf)
        Bw = ca.DM(np.kron(np.ones(N), B[1:]))
        energy_s = (T0 / N) * ca.mtimes(outs[0][4], Bw) * (Vs / point_functions.LENGTH_SCALE)
    else:
        energy_s = sym(0)
    energy_scale = veh.weight * point_functions.LENGTH_SCALE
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
        return np.vstack([gv["x"] / point_functions.LENGTH_SCALE,
                          gv["y"] / point_functions.LENGTH_SCALE, gv["yaw"] - shift,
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
    wopt, stats, build_time, solve_time = ipopt_run.run_ipopt("traverse", arrays, parts["J"], problem,
                                                              ipopt_extra, t_build, base, lam_x0=lam_x0,
                                                              lam_g0=lam_g0)
    ev = ca.Function("ev", [w], [parts["Xn"], parts["Xc"], parts["U"], parts["T"], parts["J"],
                                 parts["energy_s"]])
    Xn_v, Xc_v, U_v, T_v, J_v, E_v = (np.array(a) for a in ev(wopt))
    Vs, kc, ac = sc["Vs"], sc["kc"], sc["ac"]
    raw = dict(
        N=N, degree=d, T=float(T_v.ravel()[0]),
        nodes=np.vstack([Xn_v[0] * point_functions.LENGTH_SCALE,
                         Xn_v[1] * point_functions.LENGTH_SCALE, Xn_v[2], Xn_v[3] * Vs]),
        colloc=np.vstack([Xc_v[0] * point_functions.LENGTH_SCALE,
                          Xc_v[1] * point_functions.LENGTH_SCALE, Xc_v[2], Xc_v[3] * Vs]),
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
