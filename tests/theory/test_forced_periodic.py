"""Exact period-T orbits under any periodic excitation (sloshval.theory.orbits.forced_periodic), held against
the closed-form linear steady state where the wall force is negligible."""

import math

import numpy as np
import pytest

from sloshval.inputs.excitation.analytic import Harmonic
from sloshval.model.equations import matrix_B, matrix_K
from sloshval.model.params import DimensionlessParams
from sloshval.theory.orbits.forced_periodic import continue_periodic, periodic_orbit

P = DimensionlessParams(delta1=0.02, delta2=0.03)


def _linear(omega, amplitude):
    """Steady state of B x'' + 2 D x' + K x = q A cos(omega t): X = (K - omega^2 B + 2 i omega D)^-1 q A."""
    D = np.diag([P.delta1, P.delta2])
    q = np.array([P.lam, 1.0 / P.mu])
    X = np.linalg.solve(matrix_K(P) - omega**2 * matrix_B(P) + 2j * omega * D, q * amplitude)
    return np.concatenate([X.real, (1j * omega * X).real])


def test_small_orbit_is_the_linear_steady_state():
    # |x1| < 0.05: the wall force beta x1^11 is below 1e-14 of the linear spring: the linear
    # solution is exact to the shooting tolerance (1e-10)
    omega, A = 1.5, 0.01
    exc = Harmonic(axis="x", amplitude=A, omega=omega)
    lin = _linear(omega, A)
    y0, res = periodic_orbit(P, exc, 2 * math.pi / omega, guess=0.8 * lin, model="eq14")
    assert np.max(np.abs(lin[:2])) < 0.05
    assert np.allclose(y0, lin, atol=1e-9, rtol=0)
    assert res < 1e-8


@pytest.mark.slow
def test_continuation_over_omega_follows_the_linear_curve_and_is_stable():
    A = 0.01

    def system_at(w):
        return P, Harmonic(axis="x", amplitude=A, omega=w), 2 * math.pi / w, None

    br = continue_periodic(system_at, (1.4, 1.6), 1.4, samples_at=lambda w: 400, model="eq14", ds=0.02,
                           ds_max=0.05)
    assert br.values[0] == pytest.approx(1.4) and br.values[-1] == pytest.approx(1.6)
    assert br.folds == [] and bool(np.all(br.stable))  # damped linear response: no fold, all stable
    for w, y in zip(br.values, br.state0):
        assert np.allclose(y, _linear(w, A), atol=1e-7)  # continuation corrector tol 1e-9, rtol 1e-9


def test_phase_grid_ends_exactly_on_the_period():
    # the saw-tooth of a = 0.468213192462 sampled 94 times a period (dt_out 0.02): k * (T/K) overshoots T by one
    # rounding at k = K, which solve_ivp refuses as t_eval (the continuation beside such a sweep failed on it)
    from sloshval.theory.orbits.forced_periodic import phase_grid

    T, K = 4 * 0.468213192462, 94
    assert (np.arange(K + 1) * (T / K))[-1] > T
    t = phase_grid(T, K)
    assert t.size == K + 1 and t[0] == 0.0 and t[-1] == T and np.all(np.diff(t) > 0)
    assert np.allclose(t, np.arange(K + 1) * (T / K), rtol=1e-15, atol=0)
