"""Exact free periodic orbits: conditions, tolerance sweeps of the period and of the Floquet
verdict, an independent rollout, backbone continuation through a fold, and the STTT period
against the exact one from the near-linear limit to the vibro-impact limit."""

import math

import numpy as np
import pytest

from sloshval import DimensionlessParams
from sloshval.engines.scipy import simulate_scipy
from sloshval.model.equations import matrix_B
from sloshval.model.modes import linear_modes
from sloshval.theory.orbits.periodic import amplitude_fold, backbone, free_orbit
from sloshval.theory.sttt.free import free_sttt

FIG = DimensionlessParams(nu=0.5)


@pytest.fixture(scope="module")
def out_orbit():
    return free_orbit(FIG, "out", amplitude=0.9)


def test_orbit_meets_the_quarter_period_conditions(out_orbit):
    o = out_orbit
    assert o.residual < 1e-12
    assert o.amplitude[0] == pytest.approx(0.9, abs=1e-12)
    assert o.amplitude[1] < 0  # out of phase
    tr = o.trajectory(o.period, o.period / 400)
    # odd about t = T/2 and symmetric about T/4: x(T/2) = 0, x(T/4 + s) = x(T/4 - s)
    assert np.max(np.abs(tr.x[200])) < 1e-9
    assert np.max(np.abs(tr.x[100 + 37] - tr.x[100 - 37])) < 1e-9


def test_period_tolerance_sweep_1e8(out_orbit):
    # the period must be fixed to 1e-8 relative: it moves by far less between rtol 1e-10 and 1e-13
    periods = {r: free_orbit(FIG, "out", amplitude=0.9, rtol=r, stability=False).period
               for r in (1e-10, 1e-11, 1e-12, 1e-13)}
    ref = periods[1e-13]
    assert abs(periods[1e-12] / ref - 1) < 1e-10
    assert abs(periods[1e-11] / ref - 1) < 1e-9
    assert abs(periods[1e-10] / ref - 1) < 1e-8


def test_independent_rollout_returns_to_the_start(out_orbit):
    # reference.simulate_scipy (its own solve_ivp call, t_eval grid) from (x0, v0) over one period
    o = out_orbit
    tr = simulate_scipy(FIG, o.x0, o.v0, o.period, dt_out=o.period / 200, model="eq14", rtol=1e-12, atol=1e-13)
    assert np.max(np.abs(tr.state[-1] - np.concatenate([o.x0, o.v0]))) < 1e-8
    assert tr.max_state_error(o.trajectory(o.period, o.period / 200)) < 1e-8


def test_floquet_verdicts_robust_to_tolerance():
    # in-phase at the STTT amplitude of Fig. 8(b) is unstable (a real pair), out of phase stable
    # (a pair on the unit circle); the verdict must not depend on the integration tolerance
    x1 = float(free_sttt(FIG, "in", detuning=0.005, order=1).amplitude[0])
    for rtol in (1e-10, 1e-12):
        inp = free_orbit(FIG, "in", amplitude=x1, rtol=rtol)
        out = free_orbit(FIG, "out", amplitude=0.9, rtol=rtol)
        assert inp.robust and out.robust
        assert not inp.stable and inp.max_modulus > 1.5
        assert out.stable and abs(out.max_modulus - 1) < 1e-6
        # the trivial pair removed, the rest is a reciprocal pair (conservative system)
        assert abs(np.prod(inp.nontrivial) - 1) < 1e-6
        assert np.sum(np.abs(inp.floquet - 1) < 1e-3) == 2


@pytest.mark.parametrize("branch", ["in", "out"])
def test_near_linear_orbit_has_the_linear_period(branch):
    o = free_orbit(FIG, branch, amplitude=1e-3, stability=False)
    w = linear_modes(FIG).omega(branch)
    # the wall adds beta x1^10 ~ 1e-30 to the stiffness
    assert o.period == pytest.approx(2 * math.pi / w, rel=1e-10)
    assert o.amplitude[1] / o.amplitude[0] == pytest.approx(linear_modes(FIG).ratio(branch), rel=1e-9)


def test_period_and_energy_parametrisations_agree(out_orbit):
    by_period = free_orbit(FIG, "out", period=out_orbit.period, guess=[*out_orbit.v0 * 1.02, out_orbit.a],
                           stability=False)
    assert by_period.amplitude == pytest.approx(out_orbit.amplitude, abs=1e-9)
    E = 0.5 * out_orbit.v0 @ matrix_B(FIG) @ out_orbit.v0
    by_energy = free_orbit(FIG, "out", energy=E, stability=False)
    assert by_energy.period == pytest.approx(out_orbit.period, rel=1e-10)


@pytest.mark.slow  # 31 s on 2 cores
def test_backbone_continuation_passes_the_in_phase_fold():
    # along the in-phase family x1(T/4) rises to a maximum near 0.73 and falls again while
    # x2 keeps growing: pseudo-arclength continuation must pass that turning point
    bb = backbone(FIG, "in", amplitude_range=(0.3, 1.2), ds=0.15, max_steps=60)
    x1, x2 = bb.amplitude[:, 0], bb.amplitude[:, 1]
    k = int(np.argmax(x1))
    assert 0 < k < len(bb) - 1 and 0.6 < x1[k] < 0.8
    assert x1[-1] < x1[k] - 0.1 and x2[-1] > x2[k]
    assert np.all(np.diff(x2) > 0)


def test_backbone_natural_continuation_matches_single_orbits():
    amps = [0.3, 0.6, 0.9]
    bb = backbone(FIG, "out", amps)
    for A, T in zip(amps, bb.period):
        assert T == pytest.approx(free_orbit(FIG, "out", amplitude=A, stability=False).period, rel=1e-9)


def _power_ratio(n):
    # the pure power oscillator x'' = -x^(2n-1) at equal energy: first-order STTT quarter
    # period over the exact one is 2^(1/(2n)) / I_n, I_n = integral_0^1 (1 - u^(2n))^(-1/2) du
    m = 2 * n
    I = math.gamma(1 / m) * math.sqrt(math.pi) / (m * math.gamma(1 / m + 0.5))
    return 2 ** (1 / m) / I


@pytest.mark.parametrize("n", [2, 6])
def test_sttt_period_bias_near_linear_and_vibro_impact(n):
    p = DimensionlessParams(nu=0.5, n=n)
    B = matrix_B(p)
    ratios = []
    for D in (1e-4, 1e6):
        s = free_sttt(p, "out", detuning=D, order=1)
        v = s.dX(0.0) / s.a
        o = free_orbit(p, "out", energy=0.5 * v @ B @ v, stability=False)
        ratios.append(s.period / o.period)
    # near-linear: 2 sqrt(2)/pi (relative O(detuning)); impact-dominated: the pure power
    # oscillator's ratio (linear stiffness ~ 1/Omega0^2 ~ 1e-6 of the wall's)
    assert ratios[0] == pytest.approx(2 * math.sqrt(2) / math.pi, rel=1e-3)
    assert ratios[1] == pytest.approx(_power_ratio(n), rel=1e-3)


@pytest.mark.slow
def test_sttt_period_tends_to_exact_in_the_vibro_impact_limit():
    # at equal (high) energy the first-order STTT period error falls like ln(2)/(2n) as n grows
    errs = []
    for n in (6, 12, 24, 48):
        p = DimensionlessParams(nu=0.5, n=n)
        s = free_sttt(p, "out", detuning=1e3, order=1)
        v = s.dX(0.0) / s.a
        o = free_orbit(p, "out", energy=0.5 * v @ matrix_B(p) @ v, stability=False)
        errs.append(abs(s.period / o.period - 1))
    assert all(b < a for a, b in zip(errs, errs[1:]))
    assert errs[-1] < 0.01


@pytest.mark.parametrize("kwargs,match", [
    ({"branch": "x", "amplitude": 0.5}, "`branch` must be"),
    ({"branch": "in"}, "exactly one of"),
    ({"branch": "in", "amplitude": 0.5, "period": 3.0}, "exactly one of"),
    ({"branch": "in", "amplitude": -1.0}, "`amplitude` must be a finite number > 0"),
    ({"branch": "in", "period": float("inf")}, "`period` must be a finite number > 0"),
    ({"branch": "in", "amplitude": 0.5, "rtol": 1e-3}, "`rtol` must be"),
    ({"branch": "in", "amplitude": 0.5, "guess": [1.0, 2.0]}, "`guess` must be"),
])
def test_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        free_orbit(FIG, **kwargs)


def test_damped_system_refused():
    with pytest.raises(ValueError, match="undamped.*delta1=0.1"):
        free_orbit(FIG.replace(delta1=0.1), "out", amplitude=0.5)


@pytest.mark.slow  # 48 s on 2 cores
def test_amplitude_fold_of_the_in_phase_family():
    # the in-phase family's x1(T/4) turns near 0.73 (see the backbone test); the located fold is an
    # orbit (quarter-period conditions to shooting accuracy) at or above the sampled maximum
    fold = amplitude_fold(FIG, "in", stability=False)
    bb = backbone(FIG, "in", amplitude_range=(0.3, 1.2), ds=0.15, max_steps=60)
    assert fold is not None and fold.residual < 1e-10
    assert fold.amplitude[0] >= bb.amplitude[:, 0].max() - 1e-9
    assert 0.6 < fold.amplitude[0] < 0.8 and fold.amplitude[1] > 0
