"""Normal-pressure distributions (Tang et al. 2017, eqs. 20-21, 26, 28): normalisation, centroids, limits."""

import casadi as ca
import numpy as np
import pytest

from trackopt.models.pressure import (DualTrapezoid, Trapezoid, Uniform, pressure_from_spec)

L = 4.51
X = np.polynomial.legendre.leggauss(200)


def mean_and_centroid(dist, centroid=0.0, length=L):
    # split at 0 for the dual trapezoid's kink; Gauss-Legendre on each half
    xi, wi = X
    tot = mom = 0.0
    for a, b in ((-length / 2, 0.0), (0.0, length / 2)):
        x = 0.5 * (a + b) + 0.5 * (b - a) * xi
        sx = dist.density(x, length, centroid)
        tot += np.sum(0.5 * (b - a) * wi * sx)
        mom += np.sum(0.5 * (b - a) * wi * sx * x)
    return tot / length, mom / tot


@pytest.mark.parametrize("dist", [Uniform(), Trapezoid(0.6), Trapezoid(-1.0), Trapezoid(),
                                  DualTrapezoid(0.2), DualTrapezoid(-0.4), DualTrapezoid(4 / L)],
                         ids=lambda d: d.describe())
def test_mean_density_is_one_so_the_patch_carries_its_load(dist):
    mean, _ = mean_and_centroid(dist, centroid=0.3)
    assert mean == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("k2", [-1.0, -0.6, 0.0, 0.3, 1.0])
def test_trapezoid_centroid_is_k2_L_over_6(k2):
    _, xc = mean_and_centroid(Trapezoid(k2))
    assert xc == pytest.approx(k2 * L / 6, abs=1e-12)


@pytest.mark.parametrize("target", [-0.5, -0.1, 0.0, 0.2, 0.6])
def test_automatic_trapezoid_puts_the_centroid_where_asked(target):
    _, xc = mean_and_centroid(Trapezoid(), centroid=target)
    assert xc == pytest.approx(target, abs=1e-6)   # the smooth clip is 1e-3 wide in k2


def test_automatic_trapezoid_saturates_at_a_triangle_not_negative_pressure():
    d = Trapezoid()
    x = np.linspace(-L / 2, L / 2, 101)
    s = d.density(x, L, centroid=2.0)        # far beyond L/6
    assert np.all(s >= -1e-9)
    assert s[0] == pytest.approx(0.0, abs=1e-3) and s[-1] == pytest.approx(2.0, abs=1e-3)


@pytest.mark.parametrize("k,ends,middle", [(0.2, 1 + 0.2 * L / 4, 1 - 0.2 * L / 4),
                                           (-0.4, 1 - 0.4 * L / 4, 1 + 0.4 * L / 4)])
def test_dual_trapezoid_shape_as_printed_eq26(k, ends, middle):
    d = DualTrapezoid(k)
    assert d.density(L / 2, L) == pytest.approx(ends)
    assert d.density(-L / 2, L) == pytest.approx(ends)
    assert d.density(0.0, L) == pytest.approx(middle)
    assert d.breakpoints(L) == (0.0,)


def test_dual_trapezoid_rejects_negative_pressure():
    with pytest.raises(ValueError, match=r"DualTrapezoid.k = 1 1/m is out of range"):
        DualTrapezoid(1.0).density(0.0, L)


def test_trapezoid_rejects_k2_outside_unit_range():
    with pytest.raises(ValueError, match=r"Trapezoid.k2 = 1.5 is out of range"):
        Trapezoid(1.5)


def test_densities_are_casadi_expressions():
    x, c = ca.SX.sym("x"), ca.SX.sym("c")
    for d in (Uniform(), Trapezoid(), DualTrapezoid(0.1)):
        f = ca.Function("f", [x, c], [d.density(x, L, c)])
        assert float(f(0.3, 0.1)) == pytest.approx(float(d.density(0.3, L, 0.1)))


@pytest.mark.parametrize("spec,expected", [("uniform", Uniform()), ("trapezoid", Trapezoid()),
                                           ("trapezoid:0.4", Trapezoid(0.4)),
                                           ("dual:-0.2", DualTrapezoid(-0.2))])
def test_pressure_from_spec(spec, expected):
    assert pressure_from_spec(spec) == expected


@pytest.mark.parametrize("spec,msg", [("triangle", "is not known"), ("dual:x", "is not a number"),
                                      ("trapezoid:3", "out of range"), (3.0, "not a pressure")])
def test_pressure_from_spec_rejects_bad_specs(spec, msg):
    with pytest.raises(ValueError, match=msg):
        pressure_from_spec(spec)
