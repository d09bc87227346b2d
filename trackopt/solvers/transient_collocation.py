"""Direct collocation of the traverse OCP with the transient 3-DOF dynamics (docs/physics.md, docs/optimal-control.md).

``TransientCollocation(intervals=..., degree=...)`` is the transcription ``trackopt.solve`` picks
for a problem whose ``[model]`` table says ``type = "transient"``. The problem is the same
``Problem`` as for the quasi-steady OCP; only the dynamics and the traversability limits change.

States (8): x, y (m, planar), yaw (rad, planar), body velocities u, v (m/s, on the surface), yaw
rate omega (rad/s, about the surface normal) and the two sprocket speeds omega_sL, omega_sR
(rad/s), handled as rim speeds r omega_s. Controls: the rim accelerations r omega_s' (m/s^2),
constant over each of N intervals, bounded by ``limits.max_accel``. Free final time T. The right
-hand side is the one of ``trackopt.models.transient`` (``transient_outputs_function`` with
``sprocket_states=True``, track forces by Gauss-Legendre quadrature of the shear stress over each
patch with ``model.quadrature`` nodes per panel, default ``OCP_NODES``), one SX Function mapped
over every collocation point and interval start.

Radau collocation of degree d with the tables, the NLP builder and the position scale of the
quasi-steady transcription (``trackopt.solvers.collocation``, imported, not copied). Every limit
holds at every collocation point and at each interval's start node; the yaw change per interval
is bounded by ``limits.max_heading_step``; the result is re-checked on a 5x finer grid (the state
polynomials between the points).

Traversability from the contact-patch forces (named margins, per vehicle weight unless said):

* ``traction_left/right``: |thrust| <= traction_margin * Fmax(W) of each track, thrust the
  longitudinal shear force of the patch, Fmax = (A c + W tan(phi))(1 - K/l (1 - exp(-l/K)))
  at that track's own normal load W (docs/physics.md);
* ``slip_left/right``: |1 - u_t/(r omega_s)| <= model.max_slip, written without the division as
  max_slip^2 (r omega_s)^2 - (r omega_s - u_t)^2 >= 0 (per speed cap squared): smooth, and a
  locked or spinning track is infeasible however small the speeds;
* ``rollover_left/right``: W >= rollover_margin G;
* ``curvature``: omega^2 <= max_curvature^2 (u^2 + v^2) (the problem's turn-radius bound);
* ``power``: P_left + P_right <= max_power when a power cap is set;
* speed 0 <= u <= speed cap, a box on the state; corridor and obstacles as in the quasi-steady
  transcription.

The start is a steady state: (x, y, yaw), u = start.speed and omega = 0; v and the sprocket
speeds free but the accelerations u', v', omega' zero there (the vehicle was driving straight at that
speed: the sprocket speeds and the crab angle v that hold it come out of the NLP). At the goal,
(x, y) and, when given, yaw and u = goal.speed.

Objectives as in the quasi-steady OCP: energy of the sprocket powers P = thrust * r omega_s with
the exact slacks S >= P, S >= 0 at every collocation point, integrated with the Radau quadrature
of the dynamics (never sampled at nodes only, docs/optimal-control.md); time; weighted. The same small
``time_regularisation`` and ``smoothness`` (on the rim accelerations) terms.

Warm start (``warm_start=True``): the quasi-steady OCP of the same problem is solved first (from
the guess handed in: the OMPL seed or the default guess) and its trajectory is turned into the
8 states: u = V, omega = V kappa, and v and the sprocket speeds of the transient model's own
quasi-equilibrium at those (u, omega, accel) (``steady_states``, a vectorised damped Newton;
where it does not converge, v = 0 and rim speeds V_side / (1 - i_side) from the quasi-steady
slips; for minimum time only the latter, see ``STEADY_WARM_START``). When that solve fails, the
guess itself is used the same way.

Derivatives: the point function is mapped with its own SX Jacobian (``mapped_point``; CasADi's
default AD of the map sweeps it once per colour of the whole NLP Jacobian, ~40 for degree 3:
3.3x slower). IPOPT runs with L-BFGS (``HESSIAN``); a solve that has not converged after
``LBFGS_ITERATIONS`` restarts from the warm start with the exact Hessian, which converges on
the near-nonsmooth problems where L-BFGS stalls (brake-steer optima, heavy clay) but costs
~10x more per iteration (``Result.stats['hessian']`` says what ran).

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

import casadi as ca
import numpy as np

from ..limits import TRANSIENT_LIMIT_TEXT as LIMIT_TEXT
from ..limits import evaluate_states, geometry_margins
from ..limits import transient_limit_terms as limit_terms
from ..models.terramechanics import max_tractive_effort
from ..models.transient import OUTPUT_NAMES, pose_rates, transient_outputs_function
from .collocation import (LENGTH_SCALE, OBSTACLE_INFLATION, _NLP, add_collocation_equations,
                          add_energy_slacks, add_obstacle_steps, run_ipopt)
from .postprocess import Wording, collocation_result
from .radau import radau_tables

#: Gauss-Legendre nodes per patch panel (along, across the track) used by the OCP unless the
#: problem's ``model.quadrature`` says otherwise: chosen by the accuracy/speed trade-off measured
#: in ``benchmarks/bench_transient_ocp.py`` (table 1, U-turn at 30 intervals): the optimal sprocket
#: history re-simulated with the (10, 3) model ends 4 mm / 0.02 deg from the plan and the optimal
#: time is within 0.02 % of (10, 3)'s, at a third of (10, 3)'s solve time; (3, 2) is 10-25 %
#: cheaper but lands 27 mm / 0.13 deg off, (2, 1) 36 mm / 0.5 deg. The accelerations themselves
#: are less accurate (v' within 7 % of its largest value against (24, 6) on the U-turn, 24 % on
#: heavy clay, where (10, 3) reaches 2 %): set ``model.quadrature`` for soils with a small K.
OCP_NODES = (4, 2)

#: IPOPT's Hessian: "limited-memory" (L-BFGS). Measured on the U-turn at 20 intervals: the same
#: 52-54 iterations as the exact Hessian, whose evaluation (forward-over-reverse through the
#: quadrature of both patches at every point) took 60 % of the solve time; override with
#: ``TransientCollocation(ipopt=(("hessian_approximation", "exact"),))``.
HESSIAN = "limited-memory"
#: L-BFGS iterations after which a solve that has not converged (``FALLBACK_STATUSES``) is
#: restarted from the warm start with the exact Hessian (for the rest of the iteration cap).
#: Measured: the U-turn converges in 48-57 L-BFGS iterations, the fall-line lane change in 73;
#: the flat lane change (brake-steer optimum) and the firm-clay turn never do (> 1000), and
#: converge with the exact Hessian in 70 and 215 iterations (20 and 30 intervals).
LBFGS_ITERATIONS = 250
FALLBACK_STATUSES = ("Maximum_Iterations_Exceeded", "Restoration_Failed",
                     "Error_In_Step_Computation")
#: Limits re-checked on the 5x finer grid (the soil's and the geometry's; the curvature bound is a
#: bound on the path enforced at the collocation points, where the polynomial of omega / speed
#: may overshoot it in between by a fraction of a per cent).
FINE_CHECKED = ("traction_left", "traction_right", "slip_left", "slip_right", "rollover_left",
                "rollover_right", "power", "corridor", "obstacle")
_O = {n: i for i, n in enumerate(OUTPUT_NAMES)}


@dataclass(frozen=True)
class _Scales:
    L: float      # m, positions
    Vs: float     # m/s, speeds and rim speeds
    Ws: float     # rad/s, yaw rate (speed cap * curvature cap)
    ac: float     # m/s^2, rim acceleration cap
    r: float      # m, sprocket radius
    G: float      # N


def _scales(problem) -> _Scales:
    veh, lim = problem.vehicle, problem.limits
    Vs = lim.speed_cap(veh)
    return _Scales(LENGTH_SCALE, Vs, Vs * lim.curvature_cap(veh), lim.max_accel,
                   veh.sprocket_radius, veh.weight)


def model_nodes(problem) -> tuple:
    """The quadrature nodes per panel the OCP uses for this problem."""
    return problem.model.quadrature or OCP_NODES


def _outputs(problem):
    veh, mo = problem.vehicle, problem.model
    return transient_outputs_function(veh, problem.soil, problem.terrain, pressure=mo.pressure,
                                      nodes=model_nodes(problem), load_iterations=mo.load_iterations,
                                      sprocket_states=True)


def _physical(sc: _Scales, z):
    """Physical 8-state (sprocket speeds in rad/s) from the scaled one."""
    return ca.vertcat(sc.L * z[0], sc.L * z[1], z[2], sc.Vs * z[3], sc.Vs * z[4], sc.Ws * z[5],
                      sc.Vs * z[6] / sc.r, sc.Vs * z[7] / sc.r)


def point_function(problem):
    """SX Function of one point: (scaled state [8], scaled control [2]) -> (scaled state
    derivative per second [8], limit terms >= 0 [m], sprocket powers per G * speed cap [2]);
    and the names of the limit terms."""
    sc = _scales(problem)
    z = ca.SX.sym("z", 8)
    w = ca.SX.sym("w", 2)
    X = _physical(sc, z)
    fout = _outputs(problem)
    res = fout(X, ca.DM.zeros(2))
    out = {n: res[i] for n, i in _O.items()}
    x, y, yaw, u, v, om = (X[i] for i in range(6))
    rimL, rimR = sc.r * X[6], sc.r * X[7]
    xd, yd, yawd, _, _ = pose_rates(problem.terrain, x, y, yaw, u, v, om)
    dz = ca.vertcat(xd / sc.L, yd / sc.L, yawd, out["u_dot"] / sc.Vs, out["v_dot"] / sc.Vs,
                    out["omega_dot"] / sc.Ws, sc.ac * w[0] / sc.Vs, sc.ac * w[1] / sc.Vs)
    terms = limit_terms(problem, out, u, v, om, rimL, rimR)
    g = ca.vertcat(*[e for _, e in terms])
    p = ca.vertcat(out["power_left"], out["power_right"]) / (sc.G * sc.Vs)
    f = ca.Function("transient_point", [z, w], [dz, g, p], ["z", "w"], ["dz", "g", "p"])
    return f, [n for n, _ in terms]


#: Parallel evaluation of the mapped point function and of its Jacobian: CasADi map
#: parallelisation ("serial" or "thread") and the thread count (measured in
#: ``benchmarks/bench_transient_ocp.py``).
MAP_MODE, MAP_THREADS = "serial", 1
#: The mapped point function carries its own SX Jacobian (``mapped_point``); False: CasADi's
#: default AD of the map (kept as the benchmark's baseline).
CUSTOM_JACOBIAN = True


def mapped_point(point, n, mode=None, threads=None):
    """``point`` mapped over ``n`` points as an MX Function whose Jacobian is the point's own SX
    Jacobian, mapped (block diagonal), instead of CasADi's default: forward sweeps of the map with
    one direction per colour of the whole NLP Jacobian (~40 for Radau degree 3: every state of
    every point of an interval meets in that interval's collocation rows), which evaluated the
    quadrature ~4x more often than its 10 inputs require. Exact (the same derivatives), measured
    in ``benchmarks/bench_transient_ocp.py``."""
    mode = MAP_MODE if mode is None else mode
    threads = MAP_THREADS if threads is None else threads
    if not CUSTOM_JACOBIAN:
        return point.map(n, mode, threads) if mode != "serial" and threads > 1 else point.map(n)
    ins = [ca.SX.sym(point.name_in(i), point.sparsity_in(i)) for i in range(point.n_in())]
    outs = point(*ins)
    outs = outs if isinstance(outs, (list, tuple)) else [outs]
    # one Jacobian of all outputs w.r.t. all inputs (one sweep, shared subexpressions: half the
    # instructions of one Jacobian per block), cut into the blocks CasADi's signature wants
    jall = ca.jacobian(ca.vertcat(*outs), ca.vertcat(*ins))
    jac_names, jac_exprs = [], []
    r0 = 0
    for o, on in zip(outs, point.name_out()):
        c0 = 0
        for i, iname in zip(ins, point.name_in()):
            jac_names.append(f"jac_{on}_{iname}")
            jac_exprs.append(jall[r0:r0 + o.numel(), c0:c0 + i.numel()])
            c0 += i.numel()
        r0 += o.numel()
    jp = ca.Function("jac_point", ins, jac_exprs)

    def par(f):
        return f.map(n, mode, threads) if mode != "serial" and threads > 1 else f.map(n)

    fmap, jmap = par(point), par(jp)
    Ins = [ca.MX.sym(point.name_in(i), point.size1_in(i), n) for i in range(point.n_in())]
    Outs = [ca.MX.sym(f"out_{point.name_out(k)}", point.size1_out(k), n)
            for k in range(point.n_out())]
    blocks = jmap(*Ins)
    blocks = blocks if isinstance(blocks, (list, tuple)) else [blocks]
    jacs = []
    for blk, sp in zip(blocks, (jp.sparsity_out(k) for k in range(jp.n_out()))):
        sp_all = ca.diagcat(*[ca.DM(sp, 1.0)] * n).sparsity()
        jacs.append(ca.MX(sp_all, blk.nz[:]) if sp.nnz() else ca.MX(sp_all.size1(), sp_all.size2()))
    name = f"{point.name()}_map{n}"
    jf = ca.Function(f"jac_{name}", Ins + Outs, jacs,
                     list(point.name_in()) + [f"out_{m}" for m in point.name_out()], jac_names)
    res = fmap(*Ins)
    res = res if isinstance(res, (list, tuple)) else [res]
    return ca.Function(name, Ins, list(res), list(point.name_in()), list(point.name_out()),
                       {"custom_jacobian": jf, "jac_penalty": 0})


# ------------------------------------------------------------------------------------------
# initial guesses: quasi-steady trajectories -> the 8 states
# ------------------------------------------------------------------------------------------
def states_from_quasi_steady(problem, t, x, y, yaw, speed, curvature, accel):
    """The 8 transient states (dict of arrays, SI; sprocket speeds in rad/s) of a quasi-steady
    trajectory: u = V, v = 0, omega = V kappa (kappa per surface metre), sprocket speeds from the
    quasi-steady slips, V_side / (1 - i_side) / r."""
    res, _, _, _ = evaluate_states(problem, x, y, yaw, speed, curvature, accel)
    V = np.maximum(np.asarray(speed, float), 0.0)
    kap = np.asarray(curvature, float) + 0.0 * V
    return dict(t=np.asarray(t, float), x=np.asarray(x, float), y=np.asarray(y, float),
                yaw=np.unwrap(np.asarray(yaw, float)), u=V, v=0.0 * V, omega=V * kap,
                omega_sL=np.asarray(res.sprocket_speed_left, float) + 0.0 * V,
                omega_sR=np.asarray(res.sprocket_speed_right, float) + 0.0 * V)


#: Damped Newton of ``steady_states``: iterations, residual tolerance (per g), largest step per
#: iteration of the side velocity and of the rim speeds (per speed cap).
STEADY_ITERATIONS, STEADY_TOL, STEADY_STEP = 40, 1e-8, (0.02, 0.05)


def _steady_residual_function(problem):
    """SX Functions of (8 states, unknowns q = (v, rim_left, rim_right) per speed cap, targets
    (u', omega')): the residual [3] per g, and (residual, its Jacobian in q [3x3])."""
    from ..constants import GRAVITY

    veh = problem.vehicle
    Vs = problem.limits.speed_cap(veh)
    fout = _outputs(problem)
    X = ca.SX.sym("X", 8)
    q = ca.SX.sym("q", 3)
    a = ca.SX.sym("a", 2)
    Xf = ca.vertcat(X[0], X[1], X[2], X[3], Vs * q[0], X[5], Vs * q[1] / veh.sprocket_radius,
                    Vs * q[2] / veh.sprocket_radius)
    res = fout(Xf, ca.DM.zeros(2))
    F = ca.vertcat(res[_O["u_dot"]] - a[0], res[_O["v_dot"]],
                   (res[_O["omega_dot"]] - a[1]) * 0.5 * veh.contact_length) / GRAVITY
    return (ca.Function("steady_residual", [X, q, a], [F]),
            ca.Function("steady_residual_jac", [X, q, a], [F, ca.jacobian(F, q)]))


def steady_states(problem, states, accel=None):
    """The transient model's own quasi-equilibrium along a trajectory: at each sample, the side
    velocity v and the two sprocket speeds for which u' = accel (default 0), v' = 0 and
    omega' = 0, at the sample's pose, u and omega (damped Newton with a
    backtracking line search from the given v and sprocket speeds, vectorised over the samples
    still iterating). ``states`` as returned by ``states_from_quasi_steady``; returns (new
    states dict, residual per g at each sample). Samples where Newton does not reach
    ``STEADY_TOL`` keep the smallest residual it reached (the OCP only needs a good start)."""
    veh = problem.vehicle
    Vs = problem.limits.speed_cap(veh)
    r = veh.sprocket_radius
    t = np.asarray(states["t"], float)
    n = t.size
    X = np.vstack([np.asarray(states[k], float) + 0.0 * t for k in
                   ("x", "y", "yaw", "u", "v", "omega", "omega_sL", "omega_sR")])
    # omega' = 0: the quasi-steady model holds each turn's yaw moment in balance (its curvature is
    # piecewise constant; d(omega)/dt of its samples is infinite at the steps of a bang-bang turn)
    A = np.vstack([np.zeros(n) if accel is None else np.asarray(accel, float) + 0.0 * t,
                   np.zeros(n)])
    Q = np.vstack([X[4], r * X[6], r * X[7]]) / Vs
    f_res, f_jac = _steady_residual_function(problem)
    maps: dict = {}
    step = np.array([STEADY_STEP[0], STEADY_STEP[1], STEADY_STEP[1]])[:, None]

    def call(f, idx, Qv):
        key = (f.name(), idx.size)
        if key not in maps:
            maps[key] = f.map(idx.size)
        return maps[key](X[:, idx], Qv, A[:, idx])

    nrm = np.linalg.norm(np.array(call(f_res, np.arange(n), Q)), axis=0)
    active = np.flatnonzero(nrm >= STEADY_TOL)
    for _ in range(STEADY_ITERATIONS):
        if active.size == 0:
            break
        Qa = Q[:, active]
        F, J = (np.array(a) for a in call(f_jac, active, Qa))
        k = active.size
        Jb = J.reshape(3, 3, k, order="F").transpose(2, 0, 1) + 1e-12 * np.eye(3)
        try:
            dq = -np.linalg.solve(Jb, F.T[:, :, None])[:, :, 0].T
        except np.linalg.LinAlgError:
            dq = -np.einsum("nij,jn->in", np.linalg.pinv(Jb), F)
        dq *= np.minimum(1.0, 1.0 / np.maximum(np.max(np.abs(dq) / step, axis=0), 1e-300))
        lam = np.ones(k)
        n0 = nrm[active]
        new_q, new_n = Qa.copy(), n0.copy()
        todo = np.ones(k, bool)
        for _ in range(8):   # backtracking, per sample
            Qt = Qa + lam * dq
            nt = np.linalg.norm(np.array(call(f_res, active, Qt)), axis=0)
            ok = todo & (nt < (1.0 - 1e-4 * lam) * n0)
            new_q[:, ok], new_n[ok] = Qt[:, ok], nt[ok]
            todo &= ~ok
            if not todo.any():
                break
            lam = np.where(todo, 0.5 * lam, lam)
        Q[:, active], nrm[active] = new_q, new_n
        # keep iterating the samples that moved and have not converged
        active = active[(~todo) & (new_n >= STEADY_TOL)]
    out = dict(states, v=Vs * Q[0], omega_sL=Vs * Q[1] / r, omega_sR=Vs * Q[2] / r)
    return out, nrm


#: Warm start of energy (and weighted) objectives: replace the quasi-steady trajectory's v = 0 and
#: sprocket speeds (from the quasi-steady slips) by the transient model's own quasi-equilibrium
#: (``steady_states``). Measured (L-BFGS iterations, 20 intervals): flat lane change 48 instead
#: of 105, fall-line lane change 69 instead of 130. Not for minimum time, whose optimum is far
#: from equilibrium (bang-bang sprocket accelerations): the U-turn took 79 / 61 iterations at
#: 50 / 100 intervals with it, 44 / 54 without.
STEADY_WARM_START = True


def _projected(problem, st, accel):
    """``steady_states`` kept only where Newton converged to a plausible state (|v| below half
    the speed cap, rim speeds inside the NLP's bounds); elsewhere the given states."""
    Vs = problem.limits.speed_cap(problem.vehicle)
    r = problem.vehicle.sprocket_radius
    new, nrm = steady_states(problem, st, accel)
    ok = (nrm < 1e-6) & (np.abs(new["v"]) < 0.5 * Vs)
    for k in ("omega_sL", "omega_sR"):
        ok &= (r * new[k] > -Vs) & (r * new[k] < 2 * Vs)
    out = dict(st)
    for k in ("v", "omega_sL", "omega_sR"):
        out[k] = np.where(ok, new[k], np.asarray(st[k], float) + 0.0 * new[k])
    return out, np.where(ok, nrm, np.inf)


def _warm_start(problem, guess, N, d, warm_intervals):
    """(states dict, note, quasi-steady Result or None)."""
    from ..problem import ModelOptions
    from .collocation import Collocation

    qs_problem = problem.replace(model=ModelOptions())
    t0 = time.perf_counter()
    # the quasi-steady NLP is small (no patch quadrature): expanded to SX it solves 3x faster
    # (measured on the U-turn at 100 intervals: 4.2 s instead of 13.6 s)
    qs = Collocation(intervals=warm_intervals or N, degree=d,
                     ipopt=(("expand", True),)).solve(qs_problem, guess)
    wall = time.perf_counter() - t0
    if qs.status == "optimal":
        tr = qs.trajectory
        st = states_from_quasi_steady(problem, tr["t"], tr["x"], tr["y"], tr["yaw"], tr["speed"],
                                      tr["curvature"], tr["accel"])
        note = ""
        if STEADY_WARM_START and problem.objective.type != "time":
            st, nrm = _projected(problem, st, tr["accel"])
            note = f", side velocity and sprocket speeds from the transient model's quasi-" \
                   f"equilibrium at {100 * np.mean(nrm < 1e-6):.0f} % of the points"
        return st, f"quasi-steady optimum ({qs.stats.get('intervals')} intervals, {wall:.2f} s) " \
                   f"from {guess.note or 'the guess'}{note}", qs
    st = states_from_quasi_steady(problem, guess.t, guess.x, guess.y, guess.yaw, guess.speed,
                                  guess.curvature, guess.accel)
    return st, f"{guess.note or 'guess'} (the quasi-steady warm start ended {qs.status})", qs


# ------------------------------------------------------------------------------------------
# the transcription
# ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TransientCollocation:
    """Radau direct collocation of the transient OCP (module docstring). ``intervals`` and
    ``degree`` default to the problem's solver options; ``ipopt`` adds/overrides IPOPT options;
    ``warm_start`` solves the quasi-steady OCP first (on ``warm_intervals`` intervals, default
    the same N) and starts from it; ``expand`` builds the NLP as one SX graph (4x faster Jacobians but
    1.5 GB and 23 s of build at 20 intervals: off by default; the MX graph maps the one SX model
    Function over the points)."""

    intervals: int | None = None
    degree: int | None = None
    ipopt: tuple = ()
    warm_start: bool = True
    warm_intervals: int | None = None
    expand: bool = False

    def __post_init__(self):
        for name, lo, hi in (("intervals", 2, 5000), ("warm_intervals", 2, 5000), ("degree", 1, 5)):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi):
                raise ValueError(f"TransientCollocation.{name} = {v!r}; accepted: an integer in "
                                 f"[{lo}, {hi}]")
        if not isinstance(self.warm_start, bool):
            raise ValueError(f"TransientCollocation.warm_start must be True or False, got "
                             f"{self.warm_start!r}")

    def solve(self, problem, guess=None):
        """Transcribe and solve; returns a ``trackopt.Result`` (``Result.stats['warm_start']``
        holds the quasi-steady solve's statistics)."""
        from .guess import default_guess

        if problem.model.type != "transient":
            problem = problem.replace(model=dataclasses.replace(problem.model, type="transient"))
        if guess is None:
            guess = default_guess(problem)
        N = self.intervals or problem.solver.intervals
        d = self.degree or problem.solver.degree
        if self.warm_start:
            states, note, qs = _warm_start(problem, guess, N, d, self.warm_intervals)
        else:
            states = states_from_quasi_steady(problem, guess.t, guess.x, guess.y, guess.yaw,
                                              guess.speed, guess.curvature, guess.accel)
            note, qs = guess.note, None
        result = _solve(problem, states, note, N, d, dict(self.ipopt), self.expand)
        if qs is not None:
            result.stats["warm_start"] = dict(status=qs.status, energy=qs.energy,
                                              duration=qs.duration,
                                              iterations=qs.stats.get("iterations"),
                                              solve_time=qs.stats.get("solve_time"),
                                              build_time=qs.stats.get("build_time"))
            result.stats["quasi_steady"] = qs
        return result


def _sample(states, tq):
    """Linear interpolation of the guess states at physical times tq."""
    t = states["t"]
    return {k: np.interp(tq, t, np.asarray(v, float) + 0.0 * t) for k, v in states.items() if k != "t"}


def transcribe(problem, states, N, d, sym=ca.MX):
    """Build the NLP from a guess ``states`` (dict of arrays over t, SI): returns (nlp builder,
    symbolic parts, scales, point function, limit names)."""
    lim, obj = problem.limits, problem.objective
    sc = _scales(problem)
    tau, C, D, B, _ = radau_tables(d)
    point, names = point_function(problem)
    T0 = max(float(states["t"][-1]), 1e-3)
    st, gl = problem.start, problem.goal
    c = lim.corridor
    xlo, xhi = ((c.x_min, c.x_max) if c is not None else (-np.inf, np.inf))
    ylo, yhi = ((c.y_min, c.y_max) if c is not None else (-np.inf, np.inf))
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
    Xn = nlp.variable(8, N + 1, lbn, ubn)
    Xc = nlp.variable(8, N * d, np.repeat(zlb, N * d, 1), np.repeat(zub, N * d, 1))
    U = nlp.variable(2, N, -1.0, 1.0)
    tT = nlp.variable(1, 1, 0.02, 50.0)
    T = T0 * tT
    h = T / N

    Uc = ca.kron(U, ca.DM.ones(1, d))
    fmap = mapped_point(point, N * d + N)
    dz_all, g_all, p_all = fmap(ca.horzcat(Xc, Xn[:, :N]), ca.horzcat(Uc, U))
    dz_c = dz_all[:, :N * d]
    add_collocation_equations(nlp, Xn, Xc, dz_c, C, D, h, N, d)
    nlp.subject_to(g_all, 0.0, np.inf)
    # a steady start: zero body accelerations at t = 0 (the start node is column N*d of the map)
    nlp.subject_to(dz_all[3:6, N * d])
    nlp.subject_to(Xn[2, 1:] - Xn[2, :N], -lim.max_heading_step, lim.max_heading_step)
    allx = ca.horzcat(Xn, Xc)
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
    if obj.type == "energy":
        J = energy_s + problem.solver.time_regularisation * tT + smooth
    elif obj.type == "time":
        J = tT + smooth
    else:
        J = energy_s + obj.time_weight * T / energy_scale + smooth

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
    nlp.set_initial(Xn, Z0n)
    nlp.set_initial(Xc, Z0c)
    nlp.set_initial(U, U0)
    nlp.set_initial(tT, 1.0)
    if S is not None:
        pv = np.array(point.map(N * d)(Z0c, np.repeat(U0, d, axis=1))[2])
        s0 = np.maximum(pv.sum(0, keepdims=True) if obj.power_sharing else pv, 0.0) + 1e-3
        nlp.set_initial(S, s0)
    parts = dict(Xn=Xn, Xc=Xc, U=U, tT=tT, T=T, energy_s=energy_s, J=J)
    return nlp, parts, sc, point, names


#: Range of IPOPT's objective scaling factor (``objective_scaling``).
OBJ_SCALING_RANGE = (1e-2, 1e4)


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


def _solve(problem, states, note, N, d, ipopt_extra, expand):
    t_build = time.perf_counter()
    nlp, parts, sc, point, names = transcribe(problem, states, N, d)
    arrays = nlp.arrays()
    w, g = arrays[0], arrays[4]
    keys = {k.split(".")[-1] for k in ipopt_extra}
    base = {"expand": expand, "ipopt.hessian_approximation": HESSIAN}
    if "obj_scaling_factor" not in keys:
        base["ipopt.obj_scaling_factor"] = objective_scaling(parts["J"], w, arrays[3])
    cap = int(ipopt_extra.get("max_iter", ipopt_extra.get("ipopt.max_iter",
                                                          problem.solver.max_iter)))
    fallback = HESSIAN == "limited-memory" and "hessian_approximation" not in keys \
        and cap > LBFGS_ITERATIONS
    first = dict(ipopt_extra, max_iter=LBFGS_ITERATIONS) if fallback else ipopt_extra
    first = {k: v for k, v in first.items() if k != "ipopt.max_iter"} if fallback else first
    wopt, stats, build_time, solve_time = run_ipopt(
        "transient_traverse", arrays, parts["J"], problem, first, t_build, base)
    iterations = int(stats.get("iter_count", -1))
    hessian = str(ipopt_extra.get("hessian_approximation",
                                  ipopt_extra.get("ipopt.hessian_approximation", HESSIAN)))
    timing = {k: float(v) for k, v in stats.items() if k.startswith("t_wall_")}
    if fallback and str(stats.get("return_status")) in FALLBACK_STATUSES:
        # L-BFGS stalled: the exact Hessian, from the same warm start (module docstring)
        first_status = str(stats.get("return_status"))
        t1 = time.perf_counter()
        rest = {k: v for k, v in ipopt_extra.items() if k not in ("max_iter", "ipopt.max_iter")}
        rest["max_iter"] = max(cap - iterations, 1)
        wopt, stats, b2, s2 = run_ipopt(
            "transient_traverse_exact", arrays, parts["J"], problem, rest, t1,
            dict(base, **{"ipopt.hessian_approximation": "exact"}))
        solve_time += b2 + s2
        iterations += int(stats.get("iter_count", -1))
        hessian = f"limited-memory ({LBFGS_ITERATIONS} iterations, {first_status}), then exact"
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
        build_time=build_time, solve_time=solve_time, intervals=N, degree=d,
        variables=int(w.shape[0]), constraints=int(g.shape[0]), initial_guess=note,
        model="transient", quadrature=tuple(model_nodes(problem)), objective=float(J_v.ravel()[0]),
        timing=timing,
    )
    return build_transient_result(problem, dict(N=N, degree=d, T=float(T_v.ravel()[0]),
                                                nodes=Xn_v, colloc=Xc_v, controls=U_v),
                                  solver_stats, sc, point, names)


# ------------------------------------------------------------------------------------------
# the result
# ------------------------------------------------------------------------------------------
def _margins(problem, point, names, Z, W):
    gv = np.array(point.map(Z.shape[1])(Z, W)[1])
    out = {}
    for i, n in enumerate(names):
        out[n] = np.minimum(out[n], gv[i]) if n in out else gv[i].copy()
    return out


def evaluate_transient(problem, sc, point, names, t, Z, W) -> dict:
    """Trajectory arrays at scaled states Z [8, n] and scaled controls W [2, n]: the 8 states
    (SI), every output of the transient model, Fmax per track, speed, side slip, curvature,
    and ``limit_<name>`` margins (< 0: violated)."""
    fout = _outputs(problem)
    X = np.vstack([sc.L * Z[0], sc.L * Z[1], Z[2], sc.Vs * Z[3], sc.Vs * Z[4], sc.Ws * Z[5],
                   sc.Vs * Z[6] / sc.r, sc.Vs * Z[7] / sc.r])
    res = fout.map(X.shape[1])(X, np.zeros((2, X.shape[1])))
    tr = dict(t=np.asarray(t, float))
    for i, n in enumerate(("x", "y", "yaw", "u", "v", "omega", "omega_sL", "omega_sR")):
        tr[n] = X[i]
    for n, a in zip(OUTPUT_NAMES, res):
        tr[n] = np.asarray(a, float).ravel()
    veh = problem.vehicle
    for side in ("left", "right"):
        tr[f"Fmax_{side}"] = np.asarray(max_tractive_effort(
            problem.soil, np.maximum(tr[f"W_{side}"], 0.0), veh.contact_length, veh.track_width),
            float)
        tr[f"F_{side}"] = tr[f"thrust_{side}"]
    tr["rim_accel_left"], tr["rim_accel_right"] = sc.ac * W[0], sc.ac * W[1]
    tr["speed"] = np.hypot(tr["u"], tr["v"])
    tr["side_slip"] = np.arctan2(tr["v"], np.maximum(tr["u"], 1e-9))
    tr["curvature"] = tr["omega"] * tr["speed"] / (tr["speed"] ** 2 + 1e-6)
    tr["accel"] = tr["a_x"]
    for n, v in _margins(problem, point, names, Z, W).items():
        tr[f"limit_{n}"] = v
    for n, v in geometry_margins(problem, tr["x"], tr["y"]).items():
        tr[f"limit_{n}"] = v
    return tr


#: How the transient result's messages differ from the quasi-steady one's.
WORDING = Wording(LIMIT_TEXT, model=" with the transient model",
                  bounds="heading step, speed or sprocket acceleration bounds",
                  refine_hint="use more intervals", with_speed=True, fine_checked=FINE_CHECKED)


def build_transient_result(problem, raw, stats, sc, point, names):
    """A ``trackopt.Result`` of the transient OCP (``postprocess.collocation_result``): the
    trajectory over the start node and every collocation point (``evaluate_transient``); the
    node values (sprocket speeds are piecewise linear there: what ``trackopt.simulate`` takes) in
    ``stats["nodes"]``."""
    nodes = raw["nodes"]
    tr_nodes = dict(t=np.arange(raw["N"] + 1) * (raw["T"] / raw["N"]))
    for i, n in enumerate(("x", "y", "yaw", "u", "v", "omega")):
        tr_nodes[n] = nodes[i] * (sc.L if i < 2 else 1.0) * (sc.Vs if i in (3, 4) else 1.0) \
            * (sc.Ws if i == 5 else 1.0)
    tr_nodes["omega_sL"] = sc.Vs * nodes[6] / sc.r
    tr_nodes["omega_sR"] = sc.Vs * nodes[7] / sc.r
    return collocation_result(problem, raw, dict(stats, nodes=tr_nodes),
                              lambda t, Z, W: evaluate_transient(problem, sc, point, names, t, Z, W),
                              WORDING)


__all__ = ["TransientCollocation", "OCP_NODES", "LIMIT_TEXT", "point_function", "limit_terms",
           "states_from_quasi_steady", "evaluate_transient", "build_transient_result", "model_nodes"]
