"""Deferred compilation of the quasi-steady point functions (``compiled.Deferred``): the virtual
machine until the evaluations have cost the compiler's expected CPU, then the compiled library,
with the same values (hence the same IPOPT iterates)."""


import casadi as ca
import numpy as np
import pytest

import trackopt
from _problems import curved_traverse as _traverse
from trackopt.solvers import compiled


def _square_map():
    x = ca.SX.sym("x", 2)
    return ca.Function("sq_point", [x], [ca.vertcat(x[0] * x[1], ca.sin(x[0]) + x[1] ** 2)])


def test_deferred_map_switches_to_the_compiled_library_with_the_same_values(tmp_path, monkeypatch):
    """Budget zero: the compiler starts at the first evaluation, and once its library is ready
    the map evaluates it, with the virtual machine's values; a budget never reached never starts
    the compiler. The map keeps the SX map's Jacobian pattern (not dense)."""
    if compiled.compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path))
    f = _square_map()
    n = 5
    X = ca.DM(np.random.default_rng(0).uniform(-1, 1, (2, n)))
    ref = np.array(f.map(n)(X))
    d = compiled.Deferred([f], 0.0)
    m = d.mapped(0, n)
    assert m.jac_sparsity(0, 0).nnz() == f.map(n).jac_sparsity(0, 0).nnz() == 4 * n
    vals = [np.array(m(X))]
    d._part._process.wait()          # the compiler's process (started by that evaluation)
    vals += [np.array(m(X)) for _ in range(2)]
    assert d.started == 1 and m.calls_before == 1 and m.calls == 3
    for v in vals:
        np.testing.assert_array_equal(v, ref)
    assert "compiled" in d.describe()
    never = compiled.Deferred([f], 1e9)
    mm = never.mapped(0, n)
    np.testing.assert_array_equal(np.array(mm(X)), ref)
    assert never.started is None and mm.calls_before is None
    assert never.describe().startswith("sq_point: virtual machine (1 evaluations")


def test_deferred_compile_keeps_the_iterates_of_the_virtual_machine(tmp_path, monkeypatch):
    """A solve whose libraries are compiled as soon as possible (no budget) takes the iterations
    of the pure virtual machine and finds the same objective (to 1e-9); its stats say which
    libraries were compiled."""
    from trackopt.solvers import point_functions

    if compiled.compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path))
    out = {}
    for deferred, per in ((False, 1.0), (True, 0.0)):
        monkeypatch.setattr(point_functions, "DEFERRED_COMPILE", deferred)
        monkeypatch.setattr(point_functions, "COMPILE_CPU_PER_INSTRUCTION", per)
        r = trackopt.solve(_traverse(12))
        assert r.status == "optimal"
        out[deferred] = (r.stats["iterations"], r.stats["homotopy"]["iterations"], r.energy,
                         r.stats["compiled"])
    assert out[True][:2] == out[False][:2]
    assert out[True][2] == pytest.approx(out[False][2], rel=1e-9)
    assert "deferred" not in out[False][3]
    notes = out[True][3]["deferred"]
    assert len(notes) == 3 and any("compiled" in s or "cached" in s for s in notes)
