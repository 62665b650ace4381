"""Linear modal analysis (paper section 3.1): the corrected eq. (20) against eigh(K, B), eq. (22), eq. (23)."""

import math

import numpy as np
import pytest

from sloshval import DimensionlessParams
from sloshval.model.equations import matrix_B, matrix_K
from sloshval.model.modes import eigh_check, frequency_squares, linear_modes

SETS = [DimensionlessParams(nu=nu, mu=mu, lam=lam)
        for nu in (0.2, 0.5, 1.0, 1.7, 4.0) for mu in (0.05, 0.5, 0.95) for lam in (0.3, 0.5, 2.5)]


@pytest.mark.parametrize("p", SETS, ids=lambda p: f"nu{p.nu}-mu{p.mu}-lam{p.lam}")
def test_closed_form_equals_eigh(p):
    m, e = linear_modes(p), eigh_check(p)
    # two routes to the roots of a quadratic: rounding, amplified by at most the condition of B
    assert m.omega1 == pytest.approx(e.omega1, rel=1e-11)
    assert m.omega2 == pytest.approx(e.omega2, rel=1e-11)
    assert m.ratio_in_phase == pytest.approx(e.ratio_in_phase, rel=1e-9)
    assert m.ratio_out_of_phase == pytest.approx(e.ratio_out_of_phase, rel=1e-9)


@pytest.mark.parametrize("p", SETS, ids=lambda p: f"nu{p.nu}-mu{p.mu}-lam{p.lam}")
def test_modes_solve_eq18_and_eq22_eq23(p):
    m = linear_modes(p)
    B, K = matrix_B(p), matrix_K(p)
    for w, h in ((m.omega1, m.H[:, 0]), (m.omega2, m.H[:, 1])):
        # (K - w^2 B) H = 0 to rounding of the entries (largest entry ~ max(|K|, w^2 |B|))
        scale = np.abs(K).max() + w * w * np.abs(B).max()
        assert np.max(np.abs((K - w * w * B) @ h)) < 1e-12 * scale * np.abs(h).max()
        # frequency equation (19)
        assert abs(w**4 - (1 + p.nu**2) / (1 - p.mu) * w**2 + p.nu**2 / (1 - p.mu)) < 1e-11 * (1 + w**4)
    assert m.omega1 < p.nu < m.omega2  # eq. (22), strict for mu > 0
    assert m.ratio_in_phase > 0 > m.ratio_out_of_phase  # the low mode is in phase (docs/errata.md item 8)
    assert m.orthogonality() < 1e-12  # eq. (23)


def test_printed_eq20_would_merge_the_frequencies():
    # docs/errata.md item 5: with the printed plus sign omega1 = omega2; the corrected minus separates them
    nu, mu = 1.0, 0.5
    printed = (1 + nu**2 + math.sqrt((1 - nu**2) ** 2 + 4 * mu * nu**2)) / (2 * (1 - mu))
    w1sq, w2sq = frequency_squares(nu, mu)
    assert w2sq == pytest.approx(printed, rel=1e-15)
    assert w1sq == pytest.approx((1 + nu**2 - math.sqrt((1 - nu**2) ** 2 + 4 * mu * nu**2)) / (2 * (1 - mu)), rel=1e-14)
    assert w1sq < w2sq


def test_paper_default_numbers():
    # nu = 1, mu = 0.5: w^2 = 2 -+ sqrt(2) (eq. 19 with these values), independent of lam
    m = linear_modes(DimensionlessParams())
    assert m.omega1**2 == pytest.approx(2 - math.sqrt(2), rel=1e-14)
    assert m.omega2**2 == pytest.approx(2 + math.sqrt(2), rel=1e-14)


@pytest.mark.parametrize("branch", ["In", "both", None, 1])
def test_bad_branch(branch):
    with pytest.raises(ValueError, match="`branch` must be 'in'"):
        linear_modes(DimensionlessParams()).omega(branch)


def test_bad_params_type():
    with pytest.raises(TypeError, match="DimensionlessParams"):
        linear_modes({"nu": 1.0})
