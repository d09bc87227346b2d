"""The cost of one quasi-steady IPOPT iteration: the compiled point derivatives (their compiler
flags, the same iterates as the virtual machine) and the shared-node transcription option."""


import numpy as np
import pytest

import trackopt
from _problems import curved_traverse as _traverse


def test_compiled_libraries_use_the_quasi_steady_flags(tmp_path, monkeypatch):
    """Every library of ``point_derivatives`` is compiled with ``COMPILE_FLAGS`` (its cache
    key), and a second transcription of the same problem finds them in the cache."""
    import casadi as ca

    from trackopt.solvers import point_functions
    from trackopt.solvers import transcription
    from trackopt.solvers import compiled
    from trackopt.solvers.guess import default_guess

    if compiled.compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path))
    monkeypatch.setattr(point_functions, "COMPILE_POINTS", 0)
    p = _traverse(4)
    nlp, parts, _ = transcription.transcribe(p, default_guess(p), 4, 3, sym=ca.MX, pointwise=True)
    assert parts["compiled"]["kind"] == "compiled"
    libs = sorted(parts["compiled"]["libraries"])
    assert libs and all(lib.endswith(".so") for lib in libs)
    hessians = [dv["hess"] for dv in point_functions.point_derivatives(
        parts["maps"], parts["J_p"], nlp.arrays()[0], 0, allow_compile=False)[0]]
    # the Hessians' libraries are keyed by their C source and COMPILE_FLAGS (their constants
    # an input, ``COMPILE_CONSTANTS_AS_INPUTS``: by the lifted Functions' serialisation)
    for h in hessians:
        path = (compiled.library_path(None, point_functions.COMPILE_FLAGS,
                                      point_functions._lifted_key([point_functions._lifted(h)[0]]))
                if point_functions.COMPILE_CONSTANTS_AS_INPUTS else
                compiled.library_path(compiled.c_source([h]), point_functions.COMPILE_FLAGS))
        assert str(path) in libs
    monkeypatch.setattr(point_functions, "COMPILE_POINTS", 10**9)
    _, again, _ = transcription.transcribe(p, default_guess(p), 4, 3, sym=ca.MX, pointwise=True)
    assert again["compiled"]["kind"] == "cached"


def test_a_compiled_solve_takes_the_virtual_machines_iterations(tmp_path, monkeypatch):
    """The compiled point derivatives change the time of an iteration, not the iterates: the
    same IPOPT iterations and the same objective (to 1e-9) as the virtual machine."""
    from trackopt.solvers import point_functions
    from trackopt.solvers import compiled

    if compiled.compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path))
    out = {}
    for points in (10**9, 0):
        monkeypatch.setattr(point_functions, "COMPILE_POINTS", points)
        r = trackopt.solve(_traverse(12))
        assert r.status == "optimal"
        out[points] = (r.stats["iterations"], r.stats["homotopy"]["iterations"], r.energy,
                       (r.stats.get("compiled") or {}).get("kind", ""))
    assert "compiled" in out[0][3] and out[10**9][3].startswith("virtual machine")
    assert out[0][:2] == out[10**9][:2]
    assert out[0][2] == pytest.approx(out[10**9][2], rel=1e-9)


def test_shared_nodes_drop_the_continuity_rows_and_keep_the_optimum(monkeypatch):
    """With ``SHARED_NODES`` the node after each interval is that interval's last Radau point:
    4 N variables and 4 N equality rows fewer, the nodes equal to the last points, and the
    same optimum (within 1e-4) as with the continuity rows."""
    import casadi as ca

    from trackopt.solvers import collocation as co
    from trackopt.solvers import transcription
    from trackopt.solvers.guess import default_guess

    N, d = 12, 3
    p = _traverse(N)
    sizes, energy = {}, {}
    # the stages on the problem's grid, not re-timed: with the re-timed minimum-time path the two
    # transcriptions' iterates part on the way and end 0.04 % apart (1151.5 vs 1151.0 kJ)
    monkeypatch.setattr(co, "TIME_STAGE_RETIME", False)
    monkeypatch.setattr(co, "STAGE_FRACTION", None)
    for shared in (False, True):
        monkeypatch.setattr(transcription, "SHARED_NODES", shared)
        nlp, parts, _ = transcription.transcribe(p, default_guess(p), N, d, sym=ca.MX, pointwise=True)
        w, g = nlp.arrays()[0], nlp.arrays()[4]
        sizes[shared] = (w.shape[0], g.shape[0])
        if shared:
            Xn, Xc = parts["Xn"], parts["Xc"]
            diff = ca.Function("d", [w], [Xn[:, 1:] - Xc[:, d - 1::d]])(np.ones(w.shape[0]))
            assert np.abs(np.array(diff)).max() == 0.0
        r = trackopt.solve(p)
        assert r.status == "optimal"
        energy[shared] = r.energy
    assert sizes[False][0] - sizes[True][0] == 4 * N
    assert sizes[False][1] - sizes[True][1] == 4 * N
    assert energy[True] == pytest.approx(energy[False], rel=1e-4)


def test_a_convexified_hessian_has_positive_semidefinite_point_blocks():
    """``lagrangian_hessian(convexify=True)``: the pointwise part (all but the outer graph's own
    Hessian) is positive semidefinite at any point and multipliers; with a selection of outputs
    the others' terms stay exact; False is the exact Hessian."""
    import casadi as ca

    from trackopt.solvers import transcription
    from trackopt.solvers import pointwise as pw
    from trackopt.solvers.guess import default_guess

    p = _traverse(4)
    nlp, parts, _ = transcription.transcribe(p, default_guess(p), 4, 3, sym=ca.MX, pointwise=True)
    w, x0 = nlp.arrays()[0], nlp.arrays()[3]
    J, g, maps = parts["J_p"], parts["g_p"], parts["maps"]
    rng = np.random.default_rng(3)
    lam = rng.normal(size=g.shape[0])
    x = x0 + 1e-2 * rng.normal(size=x0.shape)

    def full(h):
        H = np.array(ca.DM(h(x, [], 1.0, lam)).full())
        return np.triu(H) + np.triu(H, 1).T

    # the outer graph's own Hessian (the objective's regularisation), linear in the placeholders
    P = [m[2] for m in maps]
    lf, lg = ca.MX.sym("lf"), ca.MX.sym("lg", g.shape[0])
    phi = ca.substitute([lf * J + ca.dot(lg, g)], P, [ca.DM.zeros(q.shape) for q in P])[0]
    Hww = np.array(ca.DM(ca.Function("h", [w, lf, lg], [ca.hessian(phi, w)[0]])(x, 1.0, lam)).full())
    exact = full(pw.lagrangian_hessian(w, J, g, maps))
    assert np.linalg.eigvalsh(exact - Hww).min() < -1e-6          # indefinite there
    convex = full(pw.lagrangian_hessian(w, J, g, maps, convexify=True))
    scale = np.abs(exact).max()
    assert np.linalg.eigvalsh(convex - Hww).min() >= -1e-10 * scale
    assert np.allclose(full(pw.lagrangian_hessian(w, J, g, maps, convexify=False)), exact)
    # the dynamics' terms exact, the rest projected: the difference from the exact Hessian is
    # the projection of the rest only, positive semidefinite
    part = full(pw.lagrangian_hessian(w, J, g, maps, convexify=("g", "r", "sp", "hrate")))
    assert np.linalg.eigvalsh(part - exact).min() >= -1e-10 * scale
    assert not np.allclose(part, exact)
