"""Parametric point functions (``collocation.COMPILE_PARAMETRIC``, ``solvers.parametric``): the
problem's numbers are an input of the compiled functions, so that problems of one model
structure share one library, with the values of the numeric graph."""

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest

import trackopt
from _problems import curved_traverse as _traverse
from trackopt.solvers import collocation as co
from trackopt.solvers import compiled
from trackopt.solvers.guess import default_guess
from trackopt.solvers.parametric import Parameters


def _other(p, slope_deg=22.0, **soil):
    """``p`` on another plane and a soil of the same structure (firm: no Bekker terms)."""
    soil = p.soil.replace(**(soil or dict(cohesion=2500.0, friction_angle=math.radians(31.0),
                                           shear_modulus=0.04)))
    return dataclasses.replace(p, soil=soil, terrain=trackopt.Plane(math.radians(slope_deg)))


def _libraries(p, N=4):
    _, parts, _ = co.transcribe(p, default_guess(p), N, 3, sym=ca.MX, pointwise=True)
    return parts["compiled"]["kind"], sorted(parts["compiled"]["libraries"])


def test_stand_ins_read_numbers_as_parameters_and_keep_the_structure():
    """A stand-in's numeric fields are parameters (one symbol per field), its properties the
    class's own on them; None stays None; a zero stays 0.0 (``ZERO_IS_STRUCTURE``)."""
    veh, soil = trackopt.vehicles["tang2017"], trackopt.soils["dry_sand"]
    P = Parameters()
    v, s = P.of(veh, "vehicle"), P.of(soil, "soil")
    weight = v.weight
    w = ca.Function("w", [P.vector()], [weight])(P.numbers())
    assert float(w) == pytest.approx(veh.weight, rel=1e-15)
    assert v.mass is v.mass and "vehicle.mass" in P.names
    assert s.n is None and not s.deformable          # firm ground: structure
    assert s.unit_weight == 0.0 and "soil.unit_weight" in P.zeros
    mu_max = s.lateral_coefficient_max(v)
    mu = ca.Function("mu", [P.vector()], [mu_max])(P.numbers())
    assert float(mu) == pytest.approx(soil.lateral_coefficient_max(veh), rel=1e-14)


@pytest.mark.parametrize("case", ["energy", "time", "power_cap", "bekker"])
def test_parametric_point_function_gives_the_numeric_one_values(case):
    """At its parameters' numbers the parametric point function is the numeric one (to 1e-12
    relative: the same formulas, only CasADi's folding of constants differs), with the same
    merged limit rows and bounds."""
    p = _traverse(8)
    if case == "time":
        p = dataclasses.replace(p, objective=trackopt.Objective(type="time"))
    if case == "power_cap":
        p = dataclasses.replace(p, limits=dataclasses.replace(p.limits, max_power=150e3))
    if case == "bekker":
        p = dataclasses.replace(p, soil=trackopt.soils["sandy_loam"])
    for implicit in (True, False):
        fn, rows = co._point_function(p, implicit_slip=implicit)
        fp, rows_p, q = co._point_function(p, implicit_slip=implicit, parametric=True)
        assert [r[0] for r in rows] == [r[0] for r in rows_p]
        np.testing.assert_allclose([r[2] for r in rows], [r[2] for r in rows_p], rtol=1e-13)
        rng = np.random.default_rng(4)
        for _ in range(20):
            args = [rng.uniform(0.05, 0.95, fn.sparsity_in(i).shape) for i in range(fn.n_in())]
            for a, b in zip(fn.call(args), fp.call(args + [q])):
                a, b = np.array(a).ravel(), np.array(b).ravel()
                np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-13 * max([1.0, *np.abs(a)]))


def test_problems_differing_in_soil_and_slope_share_one_library(tmp_path, monkeypatch):
    """Two problems that differ only in the soil's numbers and the plane's slope have the same
    C source: the second finds the first's libraries in the cache, and solves to what a fresh
    compile of its own gives (the same library, hence the same iterations and objective); a
    soil of another structure (Bekker terms) compiles its own."""
    if compiled.compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setattr(co, "COMPILE_POINTS", 0)
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path / "a"))
    p = _traverse(12)
    q = _other(p)
    kind, libs = _libraries(p)
    assert kind == "compiled"
    kind_q, libs_q = _libraries(q)
    assert kind_q == "cached" and libs_q == libs
    shared = trackopt.solve(q)
    assert shared.status == "optimal" and shared.stats["compiled"]["kind"] == "cached"
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path / "b"))
    fresh = trackopt.solve(q)
    assert "compiled" in fresh.stats["compiled"]["kind"].split(", ")
    assert fresh.stats["iterations"] == shared.stats["iterations"]
    assert fresh.energy == pytest.approx(shared.energy, rel=1e-12)
    # and the numeric graph (its own library): the same optimum
    monkeypatch.setattr(co, "COMPILE_PARAMETRIC", False)
    numeric = trackopt.solve(q)
    assert numeric.status == "optimal"
    assert numeric.energy == pytest.approx(shared.energy, rel=1e-6)
    monkeypatch.setattr(co, "COMPILE_PARAMETRIC", True)
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path / "a"))
    kind_b, libs_b = _libraries(dataclasses.replace(p, soil=trackopt.soils["sandy_loam"]))
    assert kind_b == "compiled" and not set(libs_b) & set(libs)
