"""The exact Hessian of the transient NLP's Lagrangian from per-point second derivatives.

The NLP is an outer graph Phi(w, P) (collocation equations, bounds, slacks, objective: a few
cheap operations) over the outputs P = F(A w) of the one point function F mapped over every
point, A the (constant) selection of each point's 10 inputs from the NLP variables w. With
y = (w, P) and the multipliers (lam_f, lam_g), L = lam_f f + lam_g' g and

    d2L/dw2 = Jy' (d2Phi/dy2) Jy + A' blockdiag_i( d2(mu_i' F)/dx_i2 ) A,
    Jy = [I; blockdiag_i(dF/dx_i) A],   mu = dPhi/dP,

so the patch quadrature is differentiated twice per point only, contracted with that point's
multipliers mu_i, in ONE SX Function (its common subexpressions shared: the shear-stress panels
of both patches repeat the same structure at every node) mapped over the points. CasADi's own
Hessian of the MX graph differentiates the map forward once per colour of the Lagrangian Hessian
(the same ~40 sweeps as the Jacobian). Exact (the same Hessian), checked in
tests/test_transient_ocp.py; measured in ``benchmarks/bench_transient_ocp.py``.
"""

from __future__ import annotations

import casadi as ca

from .mapped import blockdiag, point_jacobian


def point_hessian(point):
    """SX Function (z, w, mu) -> d2(mu' [dz; g; p]) / d(z, w)2 [10 x 10] of one point."""
    z = ca.SX.sym("z", point.sparsity_in(0))
    w = ca.SX.sym("w", point.sparsity_in(1))
    outs = point(z, w)
    F = ca.vertcat(*outs)
    mu = ca.SX.sym("mu", F.shape[0])
    H, _ = ca.hessian(ca.dot(mu, F), ca.vertcat(z, w))
    return ca.Function("hess_point", [z, w, mu], [H], ["z", "w", "mu"], ["hess"], {"cse": True})


def lagrangian_hessian(w, f, g, P, Zin, Win, point, compiled=None, hess_map=None):
    """The Hessian function for IPOPT (``nlpsol`` option ``hess_lag``: (x, p, lam_f, lam_g) ->
    upper triangle of d2L/dx2) of the NLP min f(w) s.t. g(w), where f and g are MX expressions
    of w and of the placeholder ``P`` [ny x n] standing for the mapped point outputs
    F(Zin, Win) (``Zin`` [8 x n], ``Win`` [2 x n] MX expressions of w, linear). ``compiled``:
    (point, ``point_jacobian``, ``point_hessian``) compiled, evaluated instead of the SX ones;
    ``hess_map``: (a Function of ``point_hessian`` mapped over the n points, the sparsity of
    one point's block), used instead of ``point_hessian`` (e.g. ``compiled.Swappable``)."""
    n = P.shape[1]
    ny = P.shape[0]
    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", g.shape[0])
    vP = ca.vec(P)
    y = ca.vertcat(w, vP)
    phi = lam_f * f + ca.dot(lam_g, g)
    # the outer graph: cheap, no map in it
    Hyy, grad = ca.hessian(phi, y)
    nw = w.shape[0]
    mu = ca.reshape(grad[nw:], ny, n)
    # A: the (constant) selection of the points' inputs from w, point-major (10 rows per point)
    Xin = ca.vertcat(Zin, Win)
    A = ca.evalf(ca.substitute(ca.jacobian(ca.vec(Xin), w), w, ca.DM.zeros(w.shape)))
    # one block dF/dx per point (all outputs w.r.t. z and w), one d2(mu' F)/dx2 per point
    if compiled is None:
        compiled = (point, point_jacobian(point))
    fpt, jblock = compiled[:2]
    if hess_map is None:
        hp = compiled[2] if len(compiled) > 2 else point_hessian(point)
        hess_map = (hp.map(n), hp.sparsity_out(0))
    JF = blockdiag(jblock.map(n)(Zin, Win), jblock.sparsity_out(0), n)
    H2 = blockdiag(hess_map[0](Zin, Win, mu), hess_map[1], n)
    Jy = ca.vertcat(ca.MX.eye(nw), ca.mtimes(JF, A))
    H = ca.mtimes([Jy.T, Hyy, Jy]) + ca.mtimes([A.T, H2, A])
    # at P = F(w): the outer graph is at most bilinear in (w, P) here, but stay exact in general
    Fw = ca.vertcat(*fpt.map(n)(Zin, Win))
    H = ca.substitute(ca.triu(H), P, Fw)
    sigma_p = ca.MX.sym("p", 0, 1)
    return ca.Function("nlp_hess_l", [w, sigma_p, lam_f, lam_g], [H],
                       ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])


__all__ = ["lagrangian_hessian", "point_hessian"]
