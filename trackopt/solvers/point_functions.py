"""The SX functions of one point of the quasi-steady traverse NLP (``transcription.transcribe``):
every nonlinearity of the NLP sits in them (docs/optimal-control.md).

``_point_function``: the model, the limits and the surface kinematics at a point (scaled state,
controls and thrust-law slips in; state derivative, limit terms, sprocket powers and thrust-law
residuals out); ``limit_rows`` merges the limit pairs of constant sum; ``_stage_function`` and
``_node_function``: the collocation points' and start nodes' functions over it; ``_mapped``:
their maps with their own mapped Jacobians; ``point_derivatives``: their Jacobians, Hessians and
objective gradients, compiled to C when it pays (``COMPILE_POINTS``; with
``COMPILE_CONSTANTS_AS_INPUTS`` the problem's constants an input of the library,
``_lifted_derivatives``, one library per model structure). On a DEM the terrain is an input
(``_terrain_inputs``, ``_with_cells``). ``traction_slip`` and ``_thrust_slips``: the
thrust-law slips of the traction bounds and of the initial guess. Positions are scaled by
``LENGTH_SCALE`` (m), speeds by the speed cap, controls by their caps, forces by the weight G.
Split out of collocation.py (round 8).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .._sym import smooth_pos
from ..limits import LimitSet, evaluate_states, limit_terms, slack_energy_rate
from ..models.steady_state import IMPLICIT_OUTPUTS, steady_state_expressions, steady_state_function
from ..models.terramechanics import max_tractive_effort, slip_for_thrust, sprocket_rim_speed
from ..terrain import (geodesic_yaw_rate, heading_from_gradient, slope_from_gradient,
                       stretch_from_gradient)
from . import compiled as compiled_mod
from .parametric import Parameters, constant_gradient
from .pointwise import (broadcast, broadcast_map, fixed_inputs, jacobian_pattern, lift_constants,
                        mapped_with_jacobian, normalised_maps, objective_rows, point_gradient,
                        point_hessian, point_jacobian)

#: Length scale of positions in the NLP, m (docs/optimal-control.md: positions in hundreds of metres).
LENGTH_SCALE = 100.0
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
#: Slip above which the objective's sprocket power is capped (see ``_point_function``).
SLIP_CAP = 0.9
#: The mapped point functions carry their own (mapped SX) Jacobian (``_mapped``).
CUSTOM_JACOBIAN = True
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


#: Terrain values a DEM hands the point function (gradient and second derivatives, SI).
TERRAIN_INPUTS = ("z_x", "z_y", "z_xx", "z_xy", "z_yy")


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
