"""The exact Hessian of an NLP's Lagrangian whose every nonlinearity sits in point functions.

The quasi-steady traverse NLP is an outer graph Phi(w, P_1, ..., P_m) (collocation equations,
slack rows, quadrature, regularisation: linear in the point outputs P_k, at most quadratic in
w) over the outputs P_k = F_k(A_k w) of a few point functions F_k, each mapped over its points,
A_k the constant selection of each point's inputs from the NLP variables w. Then, with the
multipliers (lam_f, lam_g) and mu_k = dPhi/dP_k (constant in w, since Phi is linear in P_k),

    d2L/dw2 = d2Phi/dw2 + sum_k A_k' blockdiag_i( d2(mu_k,i' F_k)/dx2 (x_i) ) A_k,

so each point function is differentiated twice once, as one small SX Function of one point
(common subexpressions shared), mapped over its points: the build does not differentiate the
whole expanded graph and the evaluation is one mapped call per point function. Exact (the same
Hessian CasADi builds), checked in tests/test_engine.py.
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def _inputs(point, fixed):
    """(SX symbols of all inputs of ``point``, x: all but the last ``fixed`` stacked, q: those
    stacked)."""
    ins = [ca.SX.sym(point.name_in(i), point.sparsity_in(i)) for i in range(point.n_in())]
    nv = point.n_in() - fixed
    return (ins, ca.vertcat(*[ca.vec(v) for v in ins[:nv]]),
            ca.vertcat(*[ca.vec(v) for v in ins[nv:]]))


def point_hessian(point, fixed=0):
    """SX Function (x, mu, q) -> d2(mu' F(x, q)) / dx2 of one point, x the inputs of ``point``
    stacked (column vectors) but its last ``fixed`` ones, q those stacked (constants of the
    point, e.g. a DEM cell's polynomial, not differentiated), F all its outputs stacked."""
    ins, x, q = _inputs(point, fixed)
    F = ca.vertcat(*[ca.vec(o) for o in point.call(ins)])
    mu = ca.SX.sym("mu", F.shape[0])
    H, _ = ca.hessian(ca.dot(mu, F), x)
    return ca.Function(f"hess_{point.name()}", [x, mu, q], [H], ["x", "mu", "q"], ["hess"],
                       {"cse": True})


def point_jacobian(point, fixed=0):
    """SX Function of one point with the same inputs as ``point`` -> the Jacobian of each output
    w.r.t. each input (``jac_<out>_<in>``), all in one sweep, common subexpressions shared. The
    last ``fixed`` inputs get a structurally zero Jacobian: constants of each point whose own
    derivative is zero (a DEM cell's polynomial, from a parametric lookup)."""
    ins, x, _ = _inputs(point, fixed)
    nv = point.n_in() - fixed
    outs = point.call(ins)
    jall = ca.jacobian(ca.vertcat(*[ca.vec(o) for o in outs]), x)
    exprs, names, r0 = [], [], 0
    for o, on in zip(outs, point.name_out()):
        c0 = 0
        for k, (i, iname) in enumerate(zip(ins, point.name_in())):
            names.append(f"jac_{on}_{iname}")
            if k >= nv:
                exprs.append(ca.SX(o.numel(), i.numel()))
                continue
            exprs.append(jall[r0:r0 + o.numel(), c0:c0 + i.numel()])
            c0 += i.numel()
        r0 += o.numel()
    return ca.Function(f"jac_{point.name()}", ins, exprs, list(point.name_in()), names,
                       {"cse": True})


def mapped_with_jacobian(point, n, compiled=None, fixed=0, mapped=None):
    """``point`` mapped over ``n`` points as an MX Function whose Jacobian is the point's own
    SX Jacobian (``point_jacobian``, its last ``fixed`` inputs constants of the point), mapped
    and laid out block-diagonally: CasADi's default Jacobian of a map sweeps the whole map
    forward once per colour of the NLP's Jacobian. ``compiled``: (point, its
    ``point_jacobian``) as compiled Functions, evaluated instead; ``mapped``: (Functions standing
    for the point function and its Jacobian mapped over the n points, e.g.
    ``compiled.DeferredMap``; None for either: its map), called instead of their maps."""
    fpt, jp = compiled or (point, point_jacobian(point, fixed))
    fmap, jmap = fpt.map(n), jp.map(n)
    if mapped is not None:
        fmap, jmap = (m if m is not None else d for m, d in zip(mapped, (fmap, jmap)))
    Ins = [ca.MX.sym(point.name_in(i), point.size1_in(i), n) for i in range(point.n_in())]
    Outs = [ca.MX.sym(f"out_{point.name_out(k)}", point.size1_out(k), n)
            for k in range(point.n_out())]
    jacs = []
    for k, blk in enumerate(jmap.call(Ins)):
        sp = jp.sparsity_out(k)
        sp_all = ca.diagcat(*[sp] * n)
        jacs.append(ca.MX(sp_all, ca.vec(blk.nz[:])) if sp.nnz() else ca.MX(sp_all.size1(),
                                                                            sp_all.size2()))
    jf = ca.Function(f"jac_{point.name()}_map{n}", Ins + Outs, jacs,
                     list(point.name_in()) + [f"out_{m}" for m in point.name_out()],
                     list(jp.name_out()))
    return ca.Function(f"{point.name()}_map{n}", Ins, fmap.call(Ins), list(point.name_in()),
                       list(point.name_out()), {"custom_jacobian": jf, "jac_penalty": 0})


def lift_constants(f):
    """(``f`` with its numbers as one more input, last, ``c``; their values): an SX Function of
    the inputs of ``f`` and ``c`` that performs the operations of ``f``, in its order, each
    constant of ``f``'s algorithm read from ``c`` instead. At ``c`` = the values it gives the
    numbers of ``f`` to the last bit (the same operations on the same operands), and its C source
    depends on the structure of ``f`` only: two problems that differ only in the numbers of a
    vehicle, a soil, a slope or a limit (folded into constants when their graphs were built) have
    one source, hence one compiled library (``compiled``). Which structure a number gives (a
    zero that removes a term, ``x * 1`` simplified away, a branch taken in Python) stays in the
    structure, hence in the source and the cache key."""
    ins = [ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(f.n_in())]
    n = f.n_instructions()
    ops = [f.instruction_id(k) for k in range(n)]
    values = [f.instruction_constant(k) for k in range(n) if ops[k] == ca.OP_CONST]
    c = ca.SX.sym("c", len(values))
    outs = [[None] * f.sparsity_out(i).nnz() for i in range(f.n_out())]
    work, nc = {}, 0
    for k, op in enumerate(ops):
        i, o = f.instruction_input(k), f.instruction_output(k)
        if op == ca.OP_INPUT:
            work[o[0]] = ins[i[0]].nz[i[1]]
        elif op == ca.OP_OUTPUT:
            outs[o[0]][o[1]] = work[i[0]]
        elif op == ca.OP_CONST:
            work[o[0]] = c[nc]
            nc += 1
        elif len(i) == 1:
            work[o[0]] = ca.SX.unary(op, work[i[0]])
        elif len(i) == 2:
            work[o[0]] = ca.SX.binary(op, work[i[0]], work[i[1]])
        else:
            raise ValueError(f"lift_constants: operation {op} of {f.name()} not supported")
    res = []
    for k, nz in enumerate(outs):
        sp = f.sparsity_out(k)
        if any(v is None for v in nz):
            raise ValueError(f"lift_constants: output {k} of {f.name()} not fully assigned")
        res.append(ca.SX(sp, ca.vertcat(*nz)) if nz else ca.SX(sp))
    # (named "lifted_<name>": a compiled "<name>" would take a "jac_<name>" of its library for
    # its Jacobian)
    g = ca.Function(f"lifted_{f.name()}", ins + [c], res, list(f.name_in()) + ["c"],
                    list(f.name_out()))
    return g, np.array(values, dtype=float)


def jacobian_pattern(lifted, jac):
    """For a compiled ``lifted`` point function (``lift_constants``): the Function CasADi takes
    for its Jacobian from the same library (``jac_<name>``: its inputs and outputs in, each
    output's Jacobian in each input out), here with the pattern of ``jac`` (the point's
    ``point_jacobian``) and NaN values: it gives the NLP's Jacobian its sparsity (CasADi
    propagates sparsity through the External with it; without, every output of a point
    depends on every input), and is never evaluated (``mapped_with_jacobian`` gives the maps
    their own Jacobian; a NaN says so if it were)."""
    ins = [ca.SX.sym(lifted.name_in(i), lifted.sparsity_in(i)) for i in range(lifted.n_in())]
    outs = [ca.SX.sym(f"out_{lifted.name_out(k)}", lifted.sparsity_out(k))
            for k in range(lifted.n_out())]
    blocks, names = [], []
    for k in range(lifted.n_out()):
        for i in range(lifted.n_in()):
            nm = f"jac_{lifted.name_out(k)}_{lifted.name_in(i)}"
            names.append(nm)
            if i < lifted.n_in() - 1 and nm in jac.name_out():
                sp = jac.sparsity_out(jac.name_out().index(nm))
                blocks.append(ca.SX(ca.DM(sp, float("nan"))))
            else:
                blocks.append(ca.SX(lifted.size1_out(k) * lifted.size2_out(k),
                                    lifted.size1_in(i) * lifted.size2_in(i)))
    return ca.Function(f"jac_{lifted.name()}", ins + outs, blocks,
                       list(lifted.name_in()) + [f"out_{n}" for n in lifted.name_out()], names)


def broadcast_map(f, values, n, like):
    """The MX Function of ``like``'s inputs and outputs mapped over ``n`` points that evaluates
    ``f`` (``like`` with one more input, last, the same ``values`` at every point; e.g.
    ``lift_constants``) mapped: what stands for ``like.map(n)``."""
    Ins = [ca.MX.sym(like.name_in(i), like.size1_in(i), like.size2_in(i) * n)
           for i in range(like.n_in())]
    outs = f.map(n)(*Ins, ca.DM(np.repeat(np.asarray(values, float)[:, None], n, 1)))
    outs = list(outs) if isinstance(outs, (list, tuple)) else [outs]
    return ca.Function(f"{like.name()}_map{n}", Ins, outs, list(like.name_in()),
                       list(like.name_out()))


def broadcast(f, values, like):
    """``like`` evaluated by ``f`` (``broadcast_map`` at one point): the same inputs and outputs."""
    Ins = [ca.MX.sym(like.name_in(i), like.sparsity_in(i)) for i in range(like.n_in())]
    outs = f(*Ins, ca.DM(np.asarray(values, float)))
    outs = list(outs) if isinstance(outs, (list, tuple)) else [outs]
    return ca.Function(like.name(), Ins, outs, list(like.name_in()), list(like.name_out()))


def _selection(Xin, w):
    """(rows, cols) of the constant 0/1 selection A with vec(Xin) = A w (each point input one
    variable of w); raises if Xin is not such a selection."""
    A = ca.evalf(ca.substitute(ca.jacobian(ca.vec(Xin), w), w, ca.DM.zeros(w.shape)))
    A = ca.DM(A)
    sp = A.sparsity()
    rows, cols = np.array(sp.get_triplet()[0]), np.array(sp.get_triplet()[1])
    if len(rows) != Xin.numel() or not np.allclose(np.array(A.nonzeros()), 1.0) or \
            len(set(rows.tolist())) != len(rows):
        raise ValueError("point inputs must each be one NLP variable")
    sel = np.empty(Xin.numel(), dtype=int)
    sel[rows] = cols
    return sel


def normalised_maps(maps):
    """``maps`` as (point Function, Xin, P, Q) each (Q None where a map has no constants)."""
    return [(m[0], m[1], m[2], m[3] if len(m) > 3 else None) for m in maps]


def fixed_inputs(point, Q) -> int:
    """How many of ``point``'s last inputs the stacked constants ``Q`` (rows) are; 0 for None."""
    fixed = rows_q = 0
    if Q is not None:
        while rows_q < Q.shape[0]:
            fixed += 1
            rows_q += point.size1_in(point.n_in() - fixed)
    return fixed


def _constants(Q, n):
    return Q if Q is not None else ca.MX(0, n)


_CALLBACKS = []          # the convexifying callbacks, alive as long as the process (CasADi holds no
                         # reference to a Python Callback)


class _Convexified(ca.Callback):
    """n point Hessians (the nonzeros of ``sparsity``, a symmetric k x k pattern, block after
    block) -> each projected onto the positive semidefinite cone (eigenvalues below zero set to
    zero) on the dense square of its support (the rows with a nonzero), column-major, block after
    block: numpy's batched ``eigh``."""

    def __init__(self, name, sparsity, n):
        ca.Callback.__init__(self)
        br, bc = (np.array(v, dtype=int) for v in sparsity.get_triplet())
        self.n, self.k = n, sparsity.size1()
        self.support = np.unique(br)
        m = len(self.support)
        where = np.full(self.k, -1)
        where[self.support] = np.arange(m)
        self.r, self.c = where[br], where[bc]
        self.m, self.nnz = m, len(br)
        self.construct(name, {"enable_fd": False})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.n * self.nnz, 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(self.n * self.m * self.m, 1)

    def eval(self, arg):
        v = np.array(arg[0]).reshape(self.n, self.nnz)
        H = np.zeros((self.n, self.m, self.m))
        H[:, self.r, self.c] = v
        lam, Q = np.linalg.eigh(H)
        P = (Q * np.maximum(lam, 0.0)[:, None, :]) @ Q.transpose(0, 2, 1)
        return [P.transpose(0, 2, 1).reshape(-1, 1)]        # column-major per block

    def pattern(self):
        """(rows, cols) of the output's block: the dense support, column-major."""
        cols, rows = np.meshgrid(self.support, self.support, indexing="ij")
        return rows.ravel(), cols.ravel()


def _convexified_rows(point, convexify):
    """The rows of ``point``'s stacked outputs whose Hessian terms ``lagrangian_hessian``
    projects: all for True, none for False/None, else those of the outputs named in it."""
    names = [point.name_out(i) for i in range(point.n_out())]
    sizes = [point.size1_out(i) for i in range(point.n_out())]
    off = np.cumsum([0] + sizes)
    if convexify is True:
        return np.arange(off[-1])
    if not convexify:
        return np.arange(0)
    return np.concatenate([np.arange(off[i], off[i + 1]) for i, nm in enumerate(names)
                           if nm in convexify] + [np.arange(0)]).astype(int)


def lagrangian_hessian(w, f, g, maps, hessians=None, mapped=None, convexify=False):
    """``nlpsol``'s ``hess_lag`` Function (x, p, lam_f, lam_g) -> upper triangle of d2L/dx2 for
    min f s.t. g, where f and g are MX expressions of w and of placeholders P_k; ``maps`` is a
    list of (point Function, Xin, P) or (point Function, Xin, P, Q): Xin the stacked inputs of
    the point at every column (MX, each entry one variable of w), P the placeholder (outputs
    stacked x points) that f and g use in place of the point's outputs there, Q (optional) the
    stacked values of the point's last inputs, constants of each point whose derivative in w is
    zero (MX of w: a DEM's parametric cell lookup), which the Hessian does not differentiate.
    ``hessians``: each map's ``point_hessian`` (compiled), evaluated instead of the SX one;
    ``mapped``: for each map None or a Function standing for that Hessian mapped over its points
    (the same inputs and outputs, e.g. ``compiled.Deferred``), called instead of its map.
    ``convexify``: each point's block projected onto the positive semidefinite cone
    (``_Convexified``, numerically at each evaluation): not the exact Hessian then; True for
    the whole block, a collection of output names for the terms of those outputs only (the
    others' exact and added)."""
    maps = normalised_maps(maps)
    nw = w.shape[0]
    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", g.shape[0])
    vP = ca.vertcat(*[ca.vec(P) for _, _, P, _ in maps])
    phi = lam_f * f + ca.dot(lam_g, g)
    grad_P = ca.gradient(phi, vP)
    if ca.jacobian(grad_P, ca.vertcat(w, vP)).nnz():
        raise ValueError("the outer graph must be linear in the point outputs")
    Hww = ca.triu(ca.hessian(phi, w)[0])     # the outer graph's own (quadratic) part
    # the pointwise part sum_k A_k' blockdiag(H_k,i) A_k, assembled on nonzero indices: entry
    # (r, c) of block i lands on (sel_i[r], sel_i[c]) of the NLP's Hessian
    rows, cols, vals = [], [], []
    off = 0
    for k, (point, Xin, P, Q) in enumerate(maps):
        ny, n = P.shape
        mu = ca.reshape(grad_P[off:off + ny * n], ny, n)
        off += ny * n
        hp = hessians[k] if hessians else point_hessian(point, fixed_inputs(point, Q))
        sel = _selection(Xin, w).reshape(n, hp.size1_in(0))      # point-major, like vec(Xin)
        br, bc = (np.array(v, dtype=int) for v in hp.sparsity_out(0).get_triplet())
        # the blocks side by side: nonzeros block by block
        Hmap = (mapped[k] if mapped and mapped[k] is not None else hp.map(n))(
            Xin, mu, _constants(Q, n))
        parts = [(br, bc, Hmap.nz[:])]
        cvx = _convexified_rows(point, convexify)
        if cvx.size:
            # the Hessian of the selected outputs' terms projected, the others' exact
            mask = np.zeros((ny, 1))
            mask[cvx] = 1.0
            hmap = mapped[k] if mapped and mapped[k] is not None else hp.map(n)
            cb = _Convexified(f"convex_{point.name()}_{len(_CALLBACKS)}", hp.sparsity_out(0), n)
            _CALLBACKS.append(cb)
            parts = [(*cb.pattern(), cb(hmap(Xin, mu * ca.repmat(ca.DM(mask), 1, n),
                                             _constants(Q, n)).nz[:]))]
            if cvx.size < ny:
                parts.append((br, bc, hmap(Xin, mu * ca.repmat(ca.DM(1.0 - mask), 1, n),
                                           _constants(Q, n)).nz[:]))
        for pr, pc, nz in parts:
            r, c = sel[:, pr].ravel(), sel[:, pc].ravel()
            keep = np.flatnonzero(r <= c)
            rows.append(r[keep])
            cols.append(c[keep])
            vals.append(nz[keep.tolist()])
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    sp = ca.Sparsity.triplet(nw, nw, rows.tolist(), cols.tolist())
    # entries on one nonzero (a variable shared by several points) add up: a 0/1 matrix
    keys = cols * nw + rows                               # column-major, the nonzero order
    uniq, where = np.unique(keys, return_inverse=True)
    assert len(uniq) == sp.nnz()
    M = ca.DM(ca.Sparsity.triplet(sp.nnz(), len(keys), where.tolist(), list(range(len(keys)))), 1.0)
    H = Hww + ca.MX(sp, ca.mtimes(M, ca.vertcat(*vals)))
    sigma_p = ca.MX.sym("p", 0, 1)
    return ca.Function("nlp_hess_l", [w, sigma_p, lam_f, lam_g], [H],
                       ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])


def objective_rows(w, f, maps):
    """For an objective f (MX expression of w, affine in the placeholders P_k of ``maps``):
    (each map's rows of its point outputs that f reads, as an int array, empty for none;
    mu_k = df/dP_k, a constant ny x n array per map). Raises if f is not affine in the P_k."""
    Ps = [m[2] for m in maps]
    vP = ca.vertcat(*[ca.vec(P) for P in Ps])
    mu_all = ca.gradient(f, vP)
    if ca.jacobian(mu_all, ca.vertcat(w, vP)).nnz():
        raise ValueError("the objective must be affine in the point outputs")
    zeros = [ca.DM.zeros(P.shape) for P in Ps]
    mu_all = np.array(ca.evalf(ca.substitute([mu_all], [w] + Ps,
                                             [ca.DM.zeros(w.shape)] + zeros)[0])).ravel()
    rows, mus, off = [], [], 0
    for P in Ps:
        ny, n = P.shape
        mu = mu_all[off:off + ny * n].reshape(n, ny).T        # vec(P) is column-major
        off += ny * n
        rows.append(np.flatnonzero(np.any(mu != 0.0, axis=1)))
        mus.append(mu)
    return rows, mus


def point_gradient(point, rows, fixed=0):
    """SX Function of one point (x, mu, q) -> (mu' F_rows(x, q), its gradient in x), x the
    inputs of ``point`` stacked but its last ``fixed`` ones (q, constants of the point), F_rows
    the ``rows`` of its stacked outputs (one reverse sweep of them)."""
    ins, xs, q = _inputs(point, fixed)
    F = ca.vertcat(*[ca.vec(o) for o in point.call(ins)])[[int(r) for r in rows]]
    m = ca.SX.sym("mu", len(rows))
    val = ca.dot(m, F)
    return ca.Function(f"grad_{point.name()}", [xs, m, q], [val, ca.gradient(val, xs)],
                       ["x", "mu", "q"], ["value", "grad"], {"cse": True})


def objective_gradient(w, f, maps, gradients=None, mapped=None):
    """``nlpsol``'s ``grad_f`` Function (x, p) -> (f, df/dx) for an objective f that is an MX
    expression of w and affine in the placeholders P_k of ``maps`` (as in
    ``lagrangian_hessian``): f = f(w, 0) + sum_k mu_k' P_k with mu_k = df/dP_k constant. Each
    point function enters through the outputs the objective reads (``objective_rows``, e.g. the
    energy rate of a collocation point) as one small SX Function of one point
    (``point_gradient``: the value and its gradient in one reverse sweep), mapped over its
    points; the gradients are scattered onto w. CasADi's own ``grad_f`` differentiates the MX
    graph instead, a reverse sweep through the whole mapped point function (every output) at
    each call. ``gradients``: each map's ``point_gradient`` (compiled, None where the objective
    reads none of its outputs), evaluated instead of the SX ones; ``mapped``: for each map None or
    a Function standing for that gradient mapped over its points (``broadcast_map``), called
    instead of its map. None when the objective reads no point output (nothing to gain)."""
    maps = normalised_maps(maps)
    rows, mus = objective_rows(w, f, maps)
    if not any(r.size for r in rows):
        return None
    p = ca.MX.sym("p", 0, 1)
    f0 = ca.substitute([f], [P for _, _, P, _ in maps],
                       [ca.DM.zeros(P.shape) for _, _, P, _ in maps])[0]   # the outer part
    value, grad = f0, ca.gradient(f0, w)
    for k, ((point, Xin, P, Q), r, mu) in enumerate(zip(maps, rows, mus)):
        if r.size == 0:
            continue
        n = P.shape[1]
        pg = gradients[k] if gradients else point_gradient(point, r, fixed_inputs(point, Q))
        nx = pg.size1_in(0)
        sel = _selection(Xin, w).reshape(n, nx)
        gmap = mapped[k] if mapped and mapped[k] is not None else pg.map(n)
        v_pts, g_pts = gmap(Xin, ca.DM(mu[r, :]), _constants(Q, n))
        # the gradient of point i, input j lands on w[sel[i, j]] (a shared variable adds up)
        M = ca.DM(ca.Sparsity.triplet(w.shape[0], sel.size, sel.ravel().tolist(),
                                      list(range(sel.size))), 1.0)
        value = value + ca.sum2(v_pts)
        grad = grad + ca.mtimes(M, ca.vec(g_pts))
    return ca.Function("nlp_grad_f", [w, p], [value, grad], ["x", "p"], ["f", "grad_f_x"])


__all__ = ["broadcast", "broadcast_map", "fixed_inputs", "jacobian_pattern", "lagrangian_hessian",
           "lift_constants",
           "mapped_with_jacobian", "normalised_maps",
           "objective_gradient", "objective_rows", "point_gradient", "point_hessian",
           "point_jacobian"]
