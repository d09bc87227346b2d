"""The point function mapped over the NLP's points with its own derivatives.

CasADi's default AD of a mapped Function sweeps the map once per colour of the whole NLP
Jacobian (~40 for Radau degree 3: every state of every point of an interval meets in that
interval's collocation rows), which evaluates the patch quadrature ~4x more often than the
point's 10 inputs require. ``mapped_point`` gives the map the point's own SX Jacobian, mapped
(block diagonal): the same derivatives, measured in ``benchmarks/bench_transient_ocp.py``.
"""

from __future__ import annotations

import casadi as ca


def _par(f, n, mode, threads):
    return f.map(n, mode, threads) if mode != "serial" and threads > 1 else f.map(n)


def _symbols(point):
    return [ca.SX.sym(point.name_in(i), point.sparsity_in(i)) for i in range(point.n_in())]


def point_jacobian(point):
    """SX Function (inputs) -> every block d output / d input of ``point`` (one Jacobian of all
    outputs w.r.t. all inputs: one sweep, shared subexpressions), with CasADi's names."""
    ins = _symbols(point)
    outs = point(*ins)
    outs = outs if isinstance(outs, (list, tuple)) else [outs]
    jall = ca.jacobian(ca.vertcat(*outs), ca.vertcat(*ins))
    names, exprs = [], []
    r0 = 0
    for o, on in zip(outs, point.name_out()):
        c0 = 0
        for i, iname in zip(ins, point.name_in()):
            names.append(f"jac_{on}_{iname}")
            exprs.append(jall[r0:r0 + o.numel(), c0:c0 + i.numel()])
            c0 += i.numel()
        r0 += o.numel()
    return ca.Function("jac_point", ins, exprs, list(point.name_in()), names, {"cse": True})


def mapped_point(point, n, *, custom_jacobian=True, mode="serial", threads=1):
    """``point`` mapped over ``n`` points as an MX Function; with ``custom_jacobian`` its
    Jacobian is the point's own SX Jacobian, mapped (module docstring), else CasADi's default."""
    if not custom_jacobian:
        return _par(point, n, mode, threads)
    jp = point_jacobian(point)
    fmap, jmap = _par(point, n, mode, threads), _par(jp, n, mode, threads)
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
                     list(point.name_in()) + [f"out_{m}" for m in point.name_out()],
                     list(jp.name_out()))
    res = fmap(*Ins)
    res = res if isinstance(res, (list, tuple)) else [res]
    return ca.Function(name, Ins, list(res), list(point.name_in()), list(point.name_out()),
                       {"custom_jacobian": jf, "jac_penalty": 0})


__all__ = ["mapped_point", "point_jacobian"]
