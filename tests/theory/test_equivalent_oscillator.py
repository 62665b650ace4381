"""The NSD equivalent oscillator (sloshval.theory.equivalent_oscillator): its coefficients, its closed-form steady
response on the rods, its amplitude fixed point and its refusals."""

import math

import numpy as np
import pytest

from sloshval.core.errors import InputError
from sloshval.theory import equivalent_oscillator as eo

# the tank of the validity scenario at h = 0.05 m on its rods
RIG = eo.TankOnRods(M_empty=50.0, m_liquid=50.0, k=1465.1, c=40.0, L=1.0, g=9.81, length=1.0, depth=0.05)


def test_the_literature_coefficients_at_known_amplitudes():
    # eq. N3 evaluated by hand: 1.075 * 0.01^0.007 = 1.075 exp(0.007 ln 0.01), 2.52 * 0.1^0.25, 0.5 * 0.01^0.35
    # (rel 1e-15: x**p and exp(p ln x) differ by the rounding of one power)
    c = eo.YU_1999
    assert c.kappa(0.01) == pytest.approx(1.075 * math.exp(0.007 * math.log(0.01)), rel=1e-15)
    assert c.kappa(0.1) == pytest.approx(2.52 * 0.1**0.25, rel=1e-15)
    assert c.zeta_d(0.01) == pytest.approx(0.5 * math.exp(0.35 * math.log(0.01)), rel=1e-15)
    assert c.kappa(0.03) == pytest.approx(1.075 * 0.03**0.007, rel=1e-15)  # the break belongs to the low branch


def test_the_two_kappa_branches_meet_at_the_break():
    # the coefficients are quoted to 3-4 significant figures (2.52: a rounding of up to 0.005/2.52 = 2e-3), so
    # the branches can meet only to that; measured -1.55e-4 (the high branch below the low one)
    mismatch = eo.YU_1999.break_mismatch()
    assert abs(mismatch) < 2e-3
    below, above = eo.YU_1999.kappa(0.03), eo.YU_1999.kappa(0.03 * (1 + 1e-12))
    assert abs(above / below - 1.0) == pytest.approx(abs(mismatch), rel=1e-6)


def test_sloshing_frequency_is_potential_theory():
    w = eo.sloshing_frequency(1.0, 0.05, 9.81)
    # rel 1e-15: squaring the square root rounds once
    assert w**2 == pytest.approx(math.pi * 9.81 * math.tanh(math.pi * 0.05), rel=1e-15)


def test_the_harmonic_response_solves_its_equations():
    w, F, kappa, zeta, md = 1.8, 0.03 + 0.01j, 1.04, 0.07, 35.0
    X, z, force = eo.harmonic_response(RIG, w, F, kappa, zeta, md)
    wd = kappa * eo.sloshing_frequency(RIG.length, RIG.depth, RIG.g)
    M = RIG.M_empty + RIG.m_liquid
    # eq. N4 with X'' = -w^2 X and z' = i w z: residuals at rounding of the 2x2 solve
    r1 = -w * w * (M * X + md * z) + 1j * w * RIG.c / RIG.L**2 * X + RIG.K_x * X - M * F
    r2 = -w * w * md * (X + z) + 2j * zeta * md * wd * w * z + md * wd**2 * z - md * F
    assert abs(r1) < 1e-12 * abs(M * F) and abs(r2) < 1e-12 * abs(md * F)
    # eq. N5: the oscillator's spring and dashpot plus the rigid liquid's field force less its inertia
    spring = md * (wd**2 + 2j * zeta * wd * w) * z
    rigid = (RIG.m_liquid - md) * (F + w * w * X)
    assert force == pytest.approx(spring + rigid, rel=1e-12)  # the same sums in another order: rounding only


def test_the_fixed_point_converges_to_a_consistent_amplitude():
    pt = eo.steady_response(RIG, 2.0, 0.04)
    assert pt.converged and pt.iterations > 1
    assert pt.lam == pytest.approx(pt.X / RIG.length, rel=1e-9)  # TOL 1e-10 on ln Lambda, one undamped step
    X, _, _ = eo.harmonic_response(RIG, 2.0, 0.04, eo.YU_1999.kappa(pt.lam), eo.YU_1999.zeta_d(pt.lam))
    assert abs(X) == pytest.approx(pt.X, rel=1e-15)  # the same solve at the same Lambda
    assert (pt.kappa, pt.zeta) == (eo.YU_1999.kappa(pt.lam), eo.YU_1999.zeta_d(pt.lam))


def test_a_point_that_does_not_converge_is_reported_not_returned():
    pt = eo.steady_response(RIG, 2.0, 0.04, max_iter=2)
    assert not pt.converged
    assert all(math.isnan(v) for v in (pt.X, pt.force, pt.phase, pt.lam))


def test_up_and_down_sweeps_land_on_different_branches_where_the_hardening_gives_several():
    # a steep hardening (kappa ~ Lambda^0.1 above Lambda = 0.001) and a light damper: the response bends over and
    # the up sweep stays on the upper branch past the point where the down sweep is on the lower one
    steep = eo.NSDCoefficients(kappa_low=(1.0, 0.0), kappa_high=(0.001**-0.1, 0.1), kappa_break=0.001,
                               zeta=(0.01, 0.0))
    om = np.linspace(1.5, 4.0, 51)
    up = eo.sweep_response(RIG, om, 0.01, steep, m_d=10.0)
    down = eo.sweep_response(RIG, om[::-1], 0.01, steep, m_d=10.0)[::-1]
    assert all(p.converged for p in up + down)
    diff = max(abs(a.X - b.X) / max(a.X, b.X) for a, b in zip(up, down))
    assert diff > 0.5  # measured 0.92: two branches, not a rounding
    # with the literature's set (damping growing with the amplitude) this rig has one solution: up = down
    up = eo.sweep_response(RIG, om, 0.04)
    down = eo.sweep_response(RIG, om[::-1], 0.04)[::-1]
    assert max(abs(a.X - b.X) / a.X for a, b in zip(up, down)) < 1e-8  # the fixed point's TOL, 1e-10, amplified


@pytest.mark.parametrize("make, match", [
    (lambda: eo.TankOnRods(-1.0, 50.0, 1465.1, 40.0, 1.0, 9.81, 1.0, 0.05), r"`M_empty` must be > 0, got -1\.0"),
    (lambda: eo.TankOnRods(50.0, 50.0, 100.0, 40.0, 1.0, 9.81, 1.0, 0.05), r"`k` = 100\.0 N m/rad must exceed"),
    (lambda: eo.TankOnRods(50.0, 50.0, 1465.1, -1.0, 1.0, 9.81, 1.0, 0.05), r"`c` must be >= 0, got -1\.0"),
    (lambda: eo.NSDCoefficients(zeta=(0.5,)), r"`zeta` must be \(coefficient, exponent\), got \(0\.5,\)"),
    (lambda: eo.NSDCoefficients(kappa_high=(-2.52, 0.25)), r"`kappa_high\[0\]` must be > 0, got -2\.52"),
    (lambda: eo.NSDCoefficients(kappa_break="x"), r"`kappa_break` must be a number, got 'x'"),
    (lambda: eo.harmonic_response(RIG, 2.0, 0.04, 1.0, 0.1, m_d=60.0), r"`m_d` = 60\.0 kg must be at most"),
    (lambda: eo.steady_response(RIG, -2.0, 0.04), r"`omega` must be > 0, got -2\.0"),
    (lambda: eo.steady_response(RIG, 2.0, 0.04, relax=2.0), r"`relax` must be in \(0, 1\], got 2\.0"),
    (lambda: eo.steady_response(RIG, 2.0, 0.04, max_iter=0), r"`max_iter` must be a whole number >= 1, got 0"),
])
def test_bad_input_is_one_line_naming_the_field(make, match):
    with pytest.raises(InputError, match=match) as info:
        make()
    assert "\n" not in str(info.value)
