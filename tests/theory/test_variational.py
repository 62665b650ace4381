"""The plain-float variational integrations of the exact orbits (sloshval.theory.orbits.variational) against
the numpy forms of the same equations, and the shared damped-Newton shooting step."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from sloshval.core.errors import EngineError
from sloshval.inputs.excitation.analytic import Harmonic
from sloshval.model.params import DimensionlessParams
from sloshval.theory.orbits.forced_periodic import orbit_equations
from sloshval.theory.orbits.shooting import damped_newton
from sloshval.theory.orbits.stability import monodromy
from sloshval.theory.orbits.variational import augmented_rhs, plain_rhs, variational_period

P = DimensionlessParams(beta=1.0, lam=0.5, mu=0.5, nu=1.0, n=6, delta1=0.01, delta2=0.01, theta0=0.1)


def _eq(model, omega):
    return orbit_equations(model, P, Harmonic(axis="x", amplitude=0.5, omega=omega))


@pytest.mark.parametrize("model", ["eq14", "full"])
def test_augmented_rhs_is_the_variational_equation_of_the_model(model):
    # y' = f and Phi' = J Phi with the model's numpy rhs/jac: equal to rounding (a few ulps of |J| |Phi|)
    eq = _eq(model, 2.0)
    rng = np.random.default_rng(5)
    aug, plain = augmented_rhs(eq), plain_rhs(eq)
    for _ in range(10):
        t, z = float(rng.uniform(0, 3)), rng.normal(scale=0.5, size=20)
        y, Phi = z[:4], z[4:].reshape(4, 4)
        want = np.concatenate([eq.rhs(t, y), (eq.jac(t, y) @ Phi).ravel()])
        scale = max(1.0, float(np.max(np.abs(eq.jac(t, y)))) * float(np.max(np.abs(Phi))))
        assert np.max(np.abs(aug(t, z) - want)) <= 1e-15 * scale
        assert np.max(np.abs(plain(t, y) - eq.rhs(t, y))) <= 1e-15 * scale


@pytest.mark.parametrize("model", ["eq14", "full"])
def test_variational_period_is_the_monodromy_and_its_column_the_derivative_in_omega(model):
    omega, y0, rtol = 2.0, np.array([0.3, -0.1, 0.2, 0.05]), 1e-10
    eq = _eq(model, omega)
    T = 2 * math.pi / omega
    yT, Phi, _ = variational_period(eq, y0, T, rtol, rtol * 0.1)
    yT_ref, Phi_ref = monodromy(eq.rhs, eq.jac, y0, T, rtol=rtol, atol=rtol * 0.1)
    # two integrations of the same equations at rtol 1e-10 (one carries 4 more components): ~1e-9 apart
    assert np.allclose(yT, yT_ref, rtol=0, atol=1e-8) and np.allclose(Phi, Phi_ref, rtol=0, atol=1e-8)
    h = 1e-6
    exc = {k: Harmonic(axis="x", amplitude=0.5, omega=omega + k * h) for k in (-1, 1)}
    _, _, q_exc = variational_period(eq, y0, T, rtol, rtol * 0.1, h=h, column=True, exc_minus=exc[-1],
                                     exc_plus=exc[1])
    _, _, q_eq = variational_period(eq, y0, T, rtol, rtol * 0.1, h=h, column=True, eq_minus=_eq(model, omega - h),
                                    eq_plus=_eq(model, omega + h))
    # the two ways to df/ds: the same derivative, each to ~1e-10, integrated at rtol 1e-10
    assert np.allclose(q_exc, q_eq, rtol=0, atol=1e-8)

    def end(w):
        sol = solve_ivp(_eq(model, w).rhs, (0.0, T), y0, method="DOP853", rtol=1e-12, atol=1e-13)
        return sol.y[:, -1]

    fd = (end(omega + 1e-4) - end(omega - 1e-4)) / 2e-4
    # central differences of integrations at rtol 1e-12 with h = 1e-4: truncation h^2 |y'''| and
    # noise 1e-12/h, both below 1e-6 of the column (|q| ~ 1-10)
    assert np.allclose(q_exc, fd, rtol=0, atol=1e-6 * max(1.0, float(np.max(np.abs(fd)))))


def test_damped_newton_converges_and_damps_long_steps():
    def residual(u):
        return np.array([u[0] ** 3 - 8.0]), np.array([[3.0 * u[0] ** 2]])

    u, res, it = damped_newton(residual, [0.1], tol=1e-12, max_iter=60, what="cube root")
    assert u[0] == pytest.approx(2.0, abs=1e-12) and it > 5  # the first steps (~260) are shortened to 0.5


def test_damped_newton_names_a_singular_jacobian_and_a_failure():
    with pytest.raises(EngineError, match=r"^periodic orbit: singular shooting Jacobian at y0="):
        damped_newton(lambda u: (u, np.zeros((1, 1))), [1.0], tol=1e-10, max_iter=5, what="periodic orbit",
                      name="y0")
    with pytest.raises(EngineError, match=r"did not converge in 3 iterations"):
        damped_newton(lambda u: (np.exp(u), np.diag(np.exp(u))), [1.0], tol=1e-10, max_iter=3, what="exp(u)")
