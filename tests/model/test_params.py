"""Parameters: round trips exact to rounding, and a table of bad inputs with their messages."""

import math

import pytest

import sloshval
from sloshval import DimensionlessParams, PhysicalParams, Scale


def test_public_names_listed():
    for name in ("DimensionlessParams", "PhysicalParams", "Scale", "simulate", "Trajectory", "WallLaw"):
        assert name in sloshval.__all__
        assert hasattr(sloshval, name)


@pytest.mark.parametrize("dim", [
    DimensionlessParams(),
    DimensionlessParams(beta=0.3, lam=1.7, mu=0.21, nu=0.5, n=2, p=3, delta1=0.01, delta2=0.02, theta0=0.35),
    DimensionlessParams(lam=1.0, mu=0.5, nu=0.5, theta0=1.2),
])
@pytest.mark.parametrize("scale", [Scale(), Scale(M=7.5, L=0.3, g=1.62)])
def test_dimensionless_physical_round_trip(dim, scale):
    back = dim.to_physical(scale).to_dimensionless()
    for field in ("beta", "lam", "mu", "nu", "delta1", "delta2", "theta0"):
        # a few multiplications and one square root each way: a few ulps
        assert math.isclose(getattr(back, field), getattr(dim, field), rel_tol=4e-16 * 8, abs_tol=1e-300), field
    assert (back.n, back.p) == (dim.n, dim.p)


def test_physical_dimensionless_round_trip():
    phys = PhysicalParams(M=3.0, m=0.7, L=1.3, l=0.4, k=80.0, b=0.5, c=0.02, d=0.03, theta0=0.2, g=9.81, n=4, p=1)
    back = phys.to_dimensionless().to_physical(phys.scale)
    for field in ("M", "m", "L", "l", "k", "b", "c", "d", "theta0", "g"):
        # same few operations as above
        assert math.isclose(getattr(back, field), getattr(phys, field), rel_tol=4e-16 * 8), field


def test_paper_default_set():
    p = DimensionlessParams()
    assert (p.beta, p.lam, p.mu, p.nu, p.n, p.p, p.delta1, p.delta2, p.theta0) == (1, 0.5, 0.5, 1, 6, 0, 0, 0, 0.1)
    phys = p.to_physical()
    assert (phys.M, phys.L, phys.g) == (2.0, 1.0, 9.81)  # docs/design.md scale
    assert phys.m == 1.0 and phys.l == 0.5


BAD_DIMENSIONLESS = [
    ({"mu": 1.2}, r"`mu` must lie in \(0, 1\).*got 1.2"),
    ({"mu": 0.0}, r"`mu` must lie in \(0, 1\).*got 0.0"),
    ({"lam": -1.0}, r"`lam` must be > 0, got -1.0"),
    ({"nu": 0.0}, r"`nu` must be > 0 .*unstable inverted pendulum.*got 0.0"),
    ({"n": 0}, r"`n` must be an integer in \[1, 1073741824\], got 0"),
    ({"n": 2.5}, r"`n` must be an integer in \[1, 1073741824\], got 2.5"),
    ({"p": -1}, r"`p` must be an integer in \[0, 1073741824\], got -1"),
    ({"theta0": 2.0}, r"`theta0` must lie in \(0, pi/2\) rad, got 2.0"),
    ({"theta0": 0.0}, r"`theta0` must lie in \(0, pi/2\) rad, got 0.0"),
    ({"beta": float("nan")}, r"`beta` must be a finite real number, got nan"),
    ({"delta1": -0.1}, r"`delta1` must be >= 0, got -0.1"),
    ({"delta2": "x"}, r"`delta2` must be a finite real number, got 'x' \(str\)"),
]


@pytest.mark.parametrize("kwargs, message", BAD_DIMENSIONLESS)
def test_bad_dimensionless(kwargs, message):
    with pytest.raises(ValueError, match=message):
        DimensionlessParams(**kwargs)


BAD_PHYSICAL = [
    ({"k": 10.0}, r"`k` must be > M L g = 19.62 N m/rad .*unstable inverted pendulum.*got 10.0"),
    ({"m": 2.5}, r"`m` must be < `M`.*got m=2.5, M=2.0"),
    ({"M": -1.0}, r"`M` must be > 0, got -1.0"),
    ({"g": float("inf")}, r"`g` must be a finite real number, got inf"),
    ({"J_rod": -1e-6}, r"`J_rod` must be >= 0, got -1e-06"),
]


@pytest.mark.parametrize("kwargs, message", BAD_PHYSICAL)
def test_bad_physical(kwargs, message):
    with pytest.raises(ValueError, match=message):
        PhysicalParams(**kwargs)


def test_bad_scale():
    with pytest.raises(ValueError, match=r"`L` must be > 0, got 0"):
        Scale(L=0)


def test_det_B_is_positive_even_when_ml_equals_ML():
    """The paper's condition m l != M L (after eq. 35) comes from det B = 1/(lam mu) - 1; for the B of
    eq. (15) the determinant is 1/mu - 1, so m l = M L (lam mu = 1) is a regular rig."""
    import numpy as np

    from sloshval import simulate
    from sloshval.model.equations import matrix_B

    p = DimensionlessParams(lam=2.0, mu=0.5)  # m l = M L
    assert np.linalg.det(matrix_B(p)) == pytest.approx(1 / p.mu - 1, rel=1e-14)  # 2x2 determinant, rounding
    assert np.linalg.det(matrix_B(p)) != pytest.approx(1 / (p.lam * p.mu) - 1, abs=0.5)  # the paper's value, 0
    full = simulate(p, [0.8, 0.0], [0.0, 0.0], 10.0, engine="scipy")
    lin = simulate(p, [0.8, 0.0], [0.0, 0.0], 10.0, engine="scipy-eq14")
    # both models are regular there and agree to the theta0^2 geometric correction (theta0 = 0.1)
    assert full.max_error(lin).max() < 0.1
