"""Normal-pressure distributions (Tang et al. (2017), eqs. 20-21, 26, 28): normalisation,
centroids, limits."""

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
                                  DualTrapezoid(0.15), DualTrapezoid(-4 / L**2),
                                  DualTrapezoid(4 / L**2), DualTrapezoid(-0.4, allow_negative=True)],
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


@pytest.mark.parametrize("k", [0.15, -0.1, -0.4])
def test_dual_trapezoid_is_eq26_as_printed(k):
    """Tang et al. (2017) eq. 26 as the OCR prints it: s = k L x + 1 - k L^2/4 for x >= 0, mirrored
    for x < 0 (slope k L, k in 1/m^2)."""
    d = DualTrapezoid(k, allow_negative=True)
    x = np.linspace(0.0, L / 2, 7)
    assert np.allclose(d.density(x, L), k * L * x + 1 - k * L**2 / 4, rtol=0, atol=1e-14)
    assert np.allclose(d.density(-x, L), d.density(x, L), rtol=0, atol=1e-14)
    assert d.density(L / 2, L) == pytest.approx(1 + k * L**2 / 4)      # ends
    assert d.density(0.0, L) == pytest.approx(1 - k * L**2 / 4)        # middle
    assert d.breakpoints(L) == (0.0,)


def test_dual_trapezoid_admissible_range_is_4_over_L_squared():
    lim = 4 / L**2                                                      # 0.197 1/m^2 for L = 4.51 m
    for k in (lim, -lim):
        x = np.linspace(-L / 2, L / 2, 201)
        assert np.min(DualTrapezoid(k).density(x, L)) == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(ValueError, match=r"DualTrapezoid.k = 1 1/m\^2 is out of range"):
        DualTrapezoid(1.0).density(0.0, L)


def test_the_papers_k_values_lie_outside_the_admissible_range():
    """k = -0.4, -0.2 and +0.2 (Tang et al. (2017), Fig. 10) need negative pressure under eq. 26 as
    printed, at the ends (s = -1.03, -0.017) or in the middle (s = -0.017); only allow_negative
    runs them."""
    for k in (-0.4, -0.2, 0.2):
        with pytest.raises(ValueError, match="out of range"):
            DualTrapezoid(k).density(0.0, L)
    assert DualTrapezoid(-0.4, allow_negative=True).density(L / 2, L) == pytest.approx(-1.034, abs=1e-3)
    assert DualTrapezoid(0.2, allow_negative=True).density(0.0, L) == pytest.approx(-0.017, abs=1e-3)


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
                                           ("dual:-0.15", DualTrapezoid(-0.15)),
                                           ("dual:-0.4:allow_negative",
                                            DualTrapezoid(-0.4, allow_negative=True))])
def test_pressure_from_spec(spec, expected):
    assert pressure_from_spec(spec) == expected


@pytest.mark.parametrize("spec,msg", [("triangle", "is not known"), ("dual:x", "is not a number"),
                                      ("dual:0.1:clip", "'clip' is not known"),
                                      ("trapezoid:3", "out of range"), (3.0, "not a pressure")])
def test_pressure_from_spec_rejects_bad_specs(spec, msg):
    with pytest.raises(ValueError, match=msg):
        pressure_from_spec(spec)
