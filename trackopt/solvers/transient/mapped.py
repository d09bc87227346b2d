"""The point function mapped over the NLP's points with its own derivatives.

CasADi's default AD of a mapped Function sweeps the map once per colour of the whole NLP
Jacobian (~40 for Radau degree 3: every state of every point of an interval meets in that
interval's collocation rows), which evaluates the patch quadrature ~4x more often than the
point's 10 inputs require. ``mapped_point`` gives the map the point's own SX Jacobian (all
outputs w.r.t. all inputs in one sweep, the same block the exact Hessian needs), mapped (block
diagonal) and cut into the map's blocks: the same derivatives, measured in
``benchmarks/bench_transient_ocp.py``.
"""

from __future__ import annotations

import casadi as ca


def _par(f, n, mode, threads):
    return f.map(n, mode, threads) if mode != "serial" and threads > 1 else f.map(n)


def _symbols(point):
    return [ca.SX.sym(point.name_in(i), point.sparsity_in(i)) for i in range(point.n_in())]


def point_jacobian(point):
    """SX Function (inputs) -> the Jacobian of all outputs (each vectorised, stacked) w.r.t. all
    inputs (each vectorised, stacked) of ``point``, one sweep with shared subexpressions
    (``ny x nin`` for one point, ny and nin the outputs' and inputs' numbers of entries)."""
    ins = _symbols(point)
    outs = point.call(ins)
    jall = ca.jacobian(ca.vertcat(*[ca.vec(o) for o in outs]), ca.vertcat(*[ca.vec(i) for i in ins]))
    return ca.Function("jac_point", ins, [jall], list(point.name_in()), ["jac"], {"cse": True})


def blockdiag(mapped_out, block_sparsity, n):
    """The output of a mapped block-valued Function (horizontally concatenated blocks) as one
    block-diagonal sparse MX."""
    sp_all = ca.diagcat(*[ca.DM(block_sparsity, 1.0)] * n).sparsity()
    return ca.MX(sp_all, mapped_out.nz[:])


def mapped_point(point, n, *, custom_jacobian=True, mode="serial", threads=1, jacobian=None,
                 compiled=None, maps=None):
    """``point`` mapped over ``n`` points as an MX Function; with ``custom_jacobian`` its
    Jacobian is the point's own SX Jacobian, mapped (module docstring), else CasADi's default.
    ``compiled`` / ``jacobian``: the same point function / ``point_jacobian`` compiled
    (``compiled.start``), evaluated instead of the SX ones; ``maps``: (the point function, its
    Jacobian) already mapped over the ``n`` points (e.g. ``compiled.Swappable``), used as the
    maps of those two (``jacobian`` still gives the block's sparsity)."""
    f = compiled or point
    if not custom_jacobian:
        return maps[0] if maps is not None else _par(f, n, mode, threads)
    jp = jacobian or point_jacobian(point)
    fmap, jmap = maps if maps is not None else (_par(f, n, mode, threads),
                                                _par(jp, n, mode, threads))
    # a block of any shape: the map puts the points' blocks side by side, so entry e of point j
    # is entry j * numel + e of the mapped block, vectorised (the order of CasADi's Jacobians)
    Ins = [ca.MX.sym(point.name_in(i), point.size1_in(i), point.size2_in(i) * n)
           for i in range(point.n_in())]
    Outs = [ca.MX.sym(f"out_{point.name_out(k)}", point.size1_out(k), point.size2_out(k) * n)
            for k in range(point.n_out())]
    JB = blockdiag(jmap(*Ins), jp.sparsity_out(0), n)
    ny, nin = jp.size1_out(0), jp.size2_out(0)
    jacs, names = [], []
    r0 = 0
    for k in range(point.n_out()):
        nk = point.numel_out(k)
        rows = [j * ny + r0 + r for j in range(n) for r in range(nk)]
        c0 = 0
        for i in range(point.n_in()):
            ni = point.numel_in(i)
            cols = [j * nin + c0 + c for j in range(n) for c in range(ni)]
            jacs.append(JB[rows, cols])
            names.append(f"jac_{point.name_out(k)}_{point.name_in(i)}")
            c0 += ni
        r0 += nk
    name = f"{point.name()}_map{n}"
    jf = ca.Function(f"jac_{name}", Ins + Outs, jacs,
                     list(point.name_in()) + [f"out_{m}" for m in point.name_out()], names)
    res = fmap(*Ins)
    res = res if isinstance(res, (list, tuple)) else [res]
    return ca.Function(name, Ins, list(res), list(point.name_in()), list(point.name_out()),
                       {"custom_jacobian": jf, "jac_penalty": 0})


__all__ = ["mapped_point", "point_jacobian", "blockdiag"]
