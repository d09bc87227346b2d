"""The transient OCP's model: scales, the limits as smooth terms and the point function (one SX
Function of one collocation point) that the transcription maps over every point.

States (8): x, y (m, planar), yaw (rad, planar), body velocities u, v (m/s, on the surface), yaw
rate omega (rad/s, about the surface normal) and the two sprocket speeds omega_sL, omega_sR
(rad/s), handled as rim speeds r omega_s. Controls: the rim accelerations r omega_s' (m/s^2),
bounded by ``limits.max_accel``. The right-hand side is the one of ``trackopt.models.transient``
(``transient_outputs_function`` with ``sprocket_states=True``, track forces by Gauss-Legendre
quadrature of the shear stress over each patch with ``model.quadrature`` nodes per panel,
default ``OCP_NODES``).

Traversability from the contact-patch forces (``trackopt.limits.transient_limit_terms``; named
margins, per vehicle weight unless said):

* ``traction_left/right``: |thrust| <= traction_margin * Fmax(W) of each track, thrust the
  longitudinal shear force of the patch, Fmax = (A c + W tan(phi))(1 - K/l (1 - exp(-l/K)))
  at that track's own normal load W (``trackopt.models.terramechanics.max_tractive_effort``);
* ``slip_left/right``: |1 - u_t/(r omega_s)| <= model.max_slip, written without the division as
  max_slip^2 (r omega_s)^2 - (r omega_s - u_t)^2 >= 0 (per speed cap squared): smooth, and a
  locked or spinning track is infeasible however small the speeds;
* ``rollover_left/right``: W >= rollover_margin G;
* ``curvature``: omega^2 <= max_curvature^2 (u^2 + v^2) (the problem's turn-radius bound);
* ``power``: P_left + P_right <= max_power when a power cap is set;
* speed 0 <= u <= speed cap, a box on the state; corridor and obstacles in the transcription.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from ...limits import TRANSIENT_LIMIT_TEXT as LIMIT_TEXT
from ...limits import transient_limit_terms as limit_terms
from ...models.transient import OUTPUT_NAMES, pose_rates, transient_outputs_function
from ..point_functions import LENGTH_SCALE

#: Gauss-Legendre nodes per patch panel (along, across the track) used by the OCP unless the
#: problem's ``model.quadrature`` says otherwise: chosen by the accuracy/speed trade-off measured
#: in ``benchmarks/bench_transient_ocp.py`` (table 1, U-turn at 30 intervals): the optimal sprocket
#: history re-simulated with the (10, 3) model ends 4 mm / 0.02 deg from the plan and the optimal
#: time is within 0.02 % of (10, 3)'s, at a third of (10, 3)'s solve time; (3, 2) is 10-25 %
#: cheaper but lands 27 mm / 0.13 deg off, (2, 1) 36 mm / 0.5 deg. The accelerations themselves
#: are less accurate (v' within 7 % of its largest value against (24, 6) on the U-turn, 24 % on
#: heavy clay, where (10, 3) reaches 2 %): set ``model.quadrature`` for soils with a small K.
OCP_NODES = (4, 2)

#: Index of each model output in ``OUTPUT_NAMES``.
O = {n: i for i, n in enumerate(OUTPUT_NAMES)}
#: The 8 states, in order.
STATES = ("x", "y", "yaw", "u", "v", "omega", "omega_sL", "omega_sR")


@dataclass(frozen=True)
class Scales:
    """Scales of the NLP variables (the scaled state is near one at the speed cap)."""

    L: float      # m, positions
    Vs: float     # m/s, speeds and rim speeds
    Ws: float     # rad/s, yaw rate (speed cap * curvature cap)
    ac: float     # m/s^2, rim acceleration cap
    r: float      # m, sprocket radius
    G: float      # N


def scales(problem) -> Scales:
    veh, lim = problem.vehicle, problem.limits
    Vs = lim.speed_cap(veh)
    return Scales(LENGTH_SCALE, Vs, Vs * lim.curvature_cap(veh), lim.max_accel,
                  veh.sprocket_radius, veh.weight)


def model_nodes(problem) -> tuple:
    """The quadrature nodes per panel the OCP uses for this problem."""
    return problem.model.quadrature or OCP_NODES


#: The outputs Functions with their common subexpressions shared, by the plain Function's id (the
#: plain one kept alive beside it, so its id is not reused; ``transient_outputs_function`` caches it).
_COMPACT: dict = {}


def outputs(problem):
    """The transient model's outputs Function (8 states with the sprocket speeds) of the problem,
    its common subexpressions shared (``cse``, built once per model): the patch quadrature's
    panels repeat the same terms, so the U-turn's model is 5 400 instructions instead of 25 600,
    27 instead of 97 us per point in CasADi's virtual machine, and the steady-turn Newton's
    residual Jacobian (``warm_start``) 123 instead of 374 us, for 0.14 s of CSE once (the same
    values: the same operations, each computed once)."""
    veh, mo = problem.vehicle, problem.model
    plain = transient_outputs_function(veh, problem.soil, problem.terrain, pressure=mo.pressure,
                                       nodes=model_nodes(problem),
                                       load_iterations=mo.load_iterations, sprocket_states=True)
    hit = _COMPACT.get(id(plain))
    if hit is None or hit[0] is not plain:
        x, u = (ca.SX.sym(plain.name_in(i), plain.sparsity_in(i)) for i in range(2))
        compact = ca.Function(plain.name(), [x, u], plain.call([x, u]), plain.name_in(),
                              plain.name_out(), {"cse": True})
        if len(_COMPACT) > 64:
            _COMPACT.clear()
        hit = _COMPACT[id(plain)] = (plain, compact)
    return hit[1]


def physical(sc: Scales, z):
    """Physical 8-state (sprocket speeds in rad/s) from the scaled one (CasADi or numpy rows)."""
    return [sc.L * z[0], sc.L * z[1], z[2], sc.Vs * z[3], sc.Vs * z[4], sc.Ws * z[5],
            sc.Vs * z[6] / sc.r, sc.Vs * z[7] / sc.r]


def point_function(problem):
    """SX Function of one point: (scaled state [8], scaled control [2]) -> (scaled state
    derivative per second [8], limit terms >= 0 [m], sprocket powers per G * speed cap [2]);
    and the names of the limit terms."""
    sc = scales(problem)
    z = ca.SX.sym("z", 8)
    w = ca.SX.sym("w", 2)
    X = ca.vertcat(*physical(sc, z))
    res = outputs(problem)(X, ca.DM.zeros(2))
    out = {n: res[i] for n, i in O.items()}
    x, y, yaw, u, v, om = (X[i] for i in range(6))
    rimL, rimR = sc.r * X[6], sc.r * X[7]
    xd, yd, yawd, _, _ = pose_rates(problem.terrain, x, y, yaw, u, v, om)
    dz = ca.vertcat(xd / sc.L, yd / sc.L, yawd, out["u_dot"] / sc.Vs, out["v_dot"] / sc.Vs,
                    out["omega_dot"] / sc.Ws, sc.ac * w[0] / sc.Vs, sc.ac * w[1] / sc.Vs)
    terms = limit_terms(problem, out, u, v, om, rimL, rimR)
    g = ca.vertcat(*[e for _, e in terms])
    p = ca.vertcat(out["power_left"], out["power_right"]) / (sc.G * sc.Vs)
    f = ca.Function("transient_point", [z, w], [dz, g, p], ["z", "w"], ["dz", "g", "p"],
                    {"cse": True})
    return f, [n for n, _ in terms]


__all__ = ["OCP_NODES", "LIMIT_TEXT", "STATES", "Scales", "scales", "model_nodes", "outputs",
           "physical", "limit_terms", "point_function"]
