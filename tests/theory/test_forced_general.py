"""forced_response_curve for any periodic excitation (a sum of commensurate harmonics, a vertical
harmonic, the paper's saw-tooth given as an excitation), continued by sloshval.theory.orbits.forced_periodic."""

import math

import numpy as np
import pytest

from sloshval.inputs.excitation.analytic import Harmonic, Random, Sawtooth
from sloshval.inputs.excitation.base import Sum
from sloshval.inputs.excitation.paper import forcing
from sloshval.model.equations import matrix_B, matrix_K
from sloshval.model.params import DimensionlessParams
from sloshval.theory.orbits.forced import forced_orbit, forced_response_curve, scale_frequency
from sloshval.theory.sttt.forced import parametric_sttt

P = DimensionlessParams(delta1=0.02, delta2=0.03)
FIG10 = DimensionlessParams(beta=1, lam=1, mu=0.5, nu=0.5, n=6)
FIG12_DAMPED = DimensionlessParams(beta=1.0, lam=0.5, mu=0.5, nu=0.5, n=6, p=0, delta1=0.01, delta2=0.01)
RTOL = 1e-10


def _linear(omega, amplitude, phase, t):
    """x(t) of B x'' + 2 D x' + K x = q A cos(omega t + phase) in steady state (lateral force)."""
    D = np.diag([P.delta1, P.delta2])
    q = np.array([P.lam, 1.0 / P.mu])
    X = np.linalg.solve(matrix_K(P) - omega**2 * matrix_B(P) + 2j * omega * D, q * amplitude)
    e = np.exp(1j * (omega * np.asarray(t) + phase))
    return np.concatenate([(X * e).real, (1j * omega * X * e).real])


def test_sum_of_commensurate_harmonics_is_the_superposed_linear_steady_state():
    # |x1| < 0.05: the wall force beta x1^11 is below 1e-14 of the linear spring, so the response to the sum is the
    # sum of the two linear responses, exact to the shooting and continuation tolerances (1e-9)
    exc = Sum((Harmonic(axis="x", amplitude=0.01, omega=1.2), Harmonic(axis="x", amplitude=0.004, omega=2.4,
                                                                         phase=0.3)))
    c = forced_response_curve(P, exc, None, (1.2, 1.3), ds=0.03, ds_max=0.05, rtol=RTOL)
    assert c.converged, c.message
    assert c.kind == "sum" and math.isnan(c.p0) and c.periods == 1 and c.excitation is exc
    assert c.Omega0[0] == pytest.approx(1.2) and c.Omega0[-1] == pytest.approx(1.3) and c.Omega0.size >= 3
    assert c.turning_points.size == 0 and all(c.stable)  # damped linear response: no fold, all stable
    for w, y0, amp, peak in zip(c.Omega0, c.state0, c.amplitude, c.peak):
        lin = lambda t, w=w: _linear(w, 0.01, 0.0, t) + _linear(2 * w, 0.004, 0.3, t)
        T = 2 * math.pi / w
        assert np.allclose(y0, lin(0.0), atol=1e-8, rtol=0)
        assert np.allclose(amp, lin(T / 4)[:2], atol=1e-8, rtol=0)  # x at a quarter of the response period
        ts = np.linspace(0.0, T, 2001)
        assert np.allclose(peak, np.max(np.abs(np.array([lin(t)[:2] for t in ts])), axis=0), atol=1e-8)
    assert np.max(np.abs(c.peak[:, 0])) < 0.05


def test_vertical_harmonic_reproduces_the_paper_parametric_orbits():
    # the paper's parametric forcing IS a vertical harmonic, f_y = p0 cos(pi t/a); its orbit has period 4a, two
    # forcing periods: the general path (shooting y(2T) = y0, frequency scaled along the range) must give the
    # orbits of the paper's odd quarter-period shooting at every Omega0 (both to the shooting tolerance)
    p0, W0, W1 = 1.07, 1.8, 1.83
    root = parametric_sttt(FIG10, p0, W0).roots[0]
    o0 = forced_orbit(FIG10, "parametric", p0, W0, guess=root)
    vertical = forcing("parametric", p0, W0)
    assert isinstance(vertical, Harmonic) and vertical.axis == "y"
    w = lambda W: math.pi * W / math.sqrt(2)
    c = forced_response_curve(FIG10, vertical, None, (w(W0), w(W1)), start=np.concatenate([o0.x0, o0.v0]),
                              periods=2, ds=0.02, ds_max=0.05, rtol=RTOL)
    assert c.converged, c.message
    assert c.periods == 2 and c.kind == "harmonic"
    assert c.Omega0[0] == pytest.approx(w(W0)) and c.Omega0[-1] == pytest.approx(w(W1))
    for i in (0, -1):
        W = math.sqrt(2) * c.Omega0[i] / math.pi
        paper = forced_orbit(FIG10, "parametric", p0, W, guess=c.state0[i][2:] if i else root)
        assert np.allclose(c.state0[i], np.concatenate([paper.x0, paper.v0]), atol=1e-7)
        assert np.allclose(c.amplitude[i], paper.amplitude, atol=1e-7)  # x(a): a quarter of the period 4a
        assert np.allclose(c.peak[i], paper.peak, atol=1e-7)
        assert c.stable[i] == paper.stable
    assert abs(c.amplitude[0][0]) > 0.5  # a large orbit, not the rest state the vertical force leaves alone


@pytest.mark.slow  # ~60 s on 2 cores: the saw-tooth's kinks make every shooting integration slow
def test_sawtooth_excitation_gives_the_paper_lateral_curve():
    # the paper's lateral forcing given as an excitation: Omega0 of the paper is 2 sqrt 2 omega/pi of the general
    # path; both curves, continued over the same range, end on the same orbits
    p0, W0, W1 = 0.07, 1.32, 1.36
    w = lambda W: math.pi * W / (2 * math.sqrt(2))
    c = forced_response_curve(FIG12_DAMPED, Sawtooth(axis="x", p0=p0, a=math.sqrt(2) / W0), None, (w(W0), w(W1)),
                              ds=0.02, ds_max=0.05, rtol=RTOL)
    assert c.converged, c.message
    # Newton to 1e-9: the saw-tooth's kinks keep the rtol-1e-11 shooting residual at ~3e-11, above the default 1e-11
    start = forced_orbit(FIG12_DAMPED, "lateral", p0, W0, guess=c.state0[0], tol=1e-9)
    paper = forced_response_curve(FIG12_DAMPED, "lateral", p0, (W0, W1), start=start, ds=0.02, ds_max=0.05)
    assert paper.converged and paper.excitation is None and paper.kind == "lateral" and paper.p0 == p0
    assert 2 * math.sqrt(2) * c.Omega0[-1] / math.pi == pytest.approx(paper.Omega0[-1], rel=1e-12)
    for i in (0, -1):
        assert np.allclose(c.state0[i], paper.state0[i], atol=1e-7)
        assert np.allclose(c.peak[i], paper.peak[i], atol=1e-7) and c.stable[i] == paper.stable[i]
    assert c.turning_points.size == paper.turning_points.size == 0


def test_scale_frequency_runs_the_excitation_faster():
    exc = Sum((Harmonic(axis="x", amplitude=0.5, omega=1.0, phase=0.2), Sawtooth(axis="y", p0=0.3, a=0.7)))
    fast = scale_frequency(exc, 1.5)
    for t in (0.0, 0.37, 2.9):
        assert fast.force(t) == pytest.approx(exc.force(1.5 * t), abs=1e-14)


def test_bad_general_input_is_refused():
    h = Harmonic(axis="x", amplitude=0.01, omega=1.2)
    with pytest.raises(ValueError, match=r"`p0` must be None with an excitation as `kind`.*got 0.07"):
        forced_response_curve(P, h, 0.07, (1.2, 1.3))
    with pytest.raises(ValueError, match=r"`periods` must be an integer >= 1.*got 0"):
        forced_response_curve(P, h, None, (1.2, 1.3), periods=0)
    with pytest.raises(ValueError, match=r"`periods` is for an excitation as `kind`.*got 2"):
        forced_response_curve(P, "lateral", 0.07, (1.2, 1.3), periods=2)
    with pytest.raises(ValueError, match=r"`kind`: the excitation .*random.* is not periodic"):
        forced_response_curve(P, Random(axis="x", rms=0.1, omega_min=1.0, omega_max=2.0, seed=1), None, (1.2, 1.3))
    with pytest.raises(ValueError, match=r"`Omega0_range` must be \(lo, hi\)"):
        forced_response_curve(P, h, None, (1.3, 1.2))
    with pytest.raises(ValueError, match=r"`start` must be a state y0"):
        forced_response_curve(P, h, None, (1.2, 1.3), start=[1.0, 2.0])
