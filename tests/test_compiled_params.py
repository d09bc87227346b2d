"""One compiled library per model structure: the point derivatives compiled with their constants
as an input (``point_functions.COMPILE_CONSTANTS_AS_INPUTS``, ``pointwise.lift_constants``: the
folded graph's values to the last bit), and the symbolic parametric point functions
(``COMPILE_PARAMETRIC``, ``solvers.parametric``, an option: the same values to rounding)."""

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest

import trackopt
from _problems import curved_traverse as _traverse
from trackopt.solvers import point_functions
from trackopt.solvers import transcription
from trackopt.solvers import compiled
from trackopt.solvers.guess import default_guess
from trackopt.solvers.parametric import Parameters
from trackopt.solvers.pointwise import lift_constants


def _other(p, slope_deg=22.0, **soil):
    """``p`` on another plane and a soil of the same structure (firm: no Bekker terms)."""
    soil = p.soil.replace(**(soil or dict(cohesion=2500.0, friction_angle=math.radians(31.0),
                                           shear_modulus=0.04)))
    return dataclasses.replace(p, soil=soil, terrain=trackopt.Plane(math.radians(slope_deg)))


def _libraries(p, N=4):
    _, parts, _ = transcription.transcribe(p, default_guess(p), N, 3, sym=ca.MX, pointwise=True)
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
        fn, rows = point_functions._point_function(p, implicit_slip=implicit)
        fp, rows_p, q = point_functions._point_function(p, implicit_slip=implicit, parametric=True)
        assert [r[0] for r in rows] == [r[0] for r in rows_p]
        np.testing.assert_allclose([r[2] for r in rows], [r[2] for r in rows_p], rtol=1e-13)
        rng = np.random.default_rng(4)
        for _ in range(20):
            args = [rng.uniform(0.05, 0.95, fn.sparsity_in(i).shape) for i in range(fn.n_in())]
            for a, b in zip(fn.call(args), fp.call(args + [q])):
                a, b = np.array(a).ravel(), np.array(b).ravel()
                np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-13 * max([1.0, *np.abs(a)]))


def test_lifted_constants_give_the_folded_graphs_values_to_the_last_bit():
    """Every point function and derivative of a transcription, its constants an input: the same
    instructions and, at the constants, the same numbers bit for bit; two problems that differ
    in the soil's numbers and the slope have one C source for each."""
    co_compile = point_functions.COMPILE
    sources = []
    try:
        point_functions.COMPILE = False
        for q in (_traverse(4), _other(_traverse(4))):
            _, parts, _ = transcription.transcribe(q, default_guess(q), 4, 3, sym=ca.MX, pointwise=True)
            rng = np.random.default_rng(2)
            src = []
            for dv in parts["derivatives"]:
                for f in (dv[k] for k in ("point", "jac", "hess", "grad") if dv[k] is not None):
                    g, c = lift_constants(f)
                    assert g.n_instructions() == f.n_instructions() and c.size
                    args = [rng.uniform(-1, 1, f.sparsity_in(i).shape) for i in range(f.n_in())]
                    for a, b in zip(f.call(args), g.call(args + [c])):
                        np.testing.assert_array_equal(np.array(ca.densify(b)),
                                                      np.array(ca.densify(a)))
                    src.append(compiled.c_source([g]))
            sources.append(src)
    finally:
        point_functions.COMPILE = co_compile
    assert sources[0] == sources[1]


def test_problems_differing_in_soil_and_slope_share_one_library(tmp_path, monkeypatch):
    """Two problems that differ only in the soil's numbers and the plane's slope have the same
    C sources: the second finds the first's libraries in the cache, and solves to what a fresh
    compile of its own gives, and to what the folded libraries give (the same iterations, the
    same energy to the last bit); a soil of another structure (Bekker terms) compiles its own."""
    if compiled.compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setattr(point_functions, "COMPILE_POINTS", 0)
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
    monkeypatch.setattr(point_functions, "COMPILE_CONSTANTS_AS_INPUTS", False)
    folded = trackopt.solve(q)
    for r in (fresh, folded):
        assert r.stats["iterations"] == shared.stats["iterations"]
        assert r.energy == shared.energy
    monkeypatch.setattr(point_functions, "COMPILE_CONSTANTS_AS_INPUTS", True)
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path / "a"))
    kind_b, libs_b = _libraries(dataclasses.replace(p, soil=trackopt.soils["sandy_loam"]))
    assert "compiled" in kind_b and not set(libs_b) & set(libs)


def test_parametric_point_functions_share_one_library_across_soils(tmp_path, monkeypatch):
    """The option ``COMPILE_PARAMETRIC``: the same sharing, the numbers an input of the point
    function itself; solves to the folded graph's optimum (rounding differs: 1e-6)."""
    if compiled.compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setattr(point_functions, "COMPILE_POINTS", 0)
    monkeypatch.setattr(transcription, "COMPILE_PARAMETRIC", True)
    monkeypatch.setattr(point_functions, "COMPILE_CONSTANTS_AS_INPUTS", False)
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path))
    p = _traverse(12)
    q = _other(p)
    kind, libs = _libraries(p)
    kind_q, libs_q = _libraries(q)
    assert kind == "compiled" and kind_q == "cached" and libs_q == libs
    shared = trackopt.solve(q)
    monkeypatch.setattr(transcription, "COMPILE_PARAMETRIC", False)
    numeric = trackopt.solve(q)
    assert shared.status == numeric.status == "optimal"
    assert numeric.energy == pytest.approx(shared.energy, rel=1e-6)
