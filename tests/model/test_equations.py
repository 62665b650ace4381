"""Equations of motion: matrix form equals the right-hand side, analytic Jacobians equal finite
differences, and the energy-drift measure sees a wrong integration. Energy conservation and the
full model's theta0^2 approach to eq. (14) are the validation cases `energy.*` and
`cross.full-vs-eq14.theta0-order`."""

import numpy as np

from sloshval import DimensionlessParams
from sloshval.engines.scipy import simulate_scipy
from sloshval.model.equations import (
    Eq14,
    FullModel,
    PaperFull,
    energy_drift,
    jacobian_N,
    matrix_B,
    matrix_D,
    matrix_K,
    matrix_P,
    vector_N,
    vector_Q,
)


class Shake:
    """A smooth lateral and vertical excitation for the equations' tests."""

    def force(self, t):
        return 0.3 * np.cos(1.1 * t), 0.2 * np.sin(0.7 * t)


DAMPED = DimensionlessParams(beta=1.3, lam=0.7, mu=0.3, nu=0.8, n=3, p=2, delta1=0.05, delta2=0.02, theta0=0.2)


def test_matrices_eq15():
    p = DimensionlessParams()
    assert np.array_equal(matrix_B(p), [[0.5, 1.0], [1.0, 4.0]])
    assert np.array_equal(matrix_K(p), [[0.5, 0.0], [0.0, 4.0]])
    assert np.allclose(matrix_P(p, 2.0), [[-1.0, 0.0], [0.0, 4.0]], rtol=0, atol=0)
    assert np.allclose(vector_Q(p, 2.0), [1.0, 4.0], rtol=0, atol=0)
    assert np.array_equal(vector_N(p, [2.0, 5.0]), [2.0**11, 0.0])
    assert np.array_equal(jacobian_N(p, [2.0, 5.0]), [[11 * 2.0**10, 0.0], [0.0, 0.0]])


def test_rhs_is_eq14_in_matrix_form():
    p = DAMPED
    eq = Eq14(p, Shake())
    rng = np.random.default_rng(1)
    for _ in range(5):
        y = rng.normal(size=4)
        t = rng.uniform(0, 10)
        x, v = y[:2], y[2:]
        fx, fy = Shake().force(t)
        lhs_rest = 2 * matrix_D(p, x) @ v + (matrix_K(p) + matrix_P(p, fy)) @ x + p.beta * vector_N(p, x)
        acc = eq.rhs(t, y)[2:]
        # B x'' = Q - rest, evaluated two ways: rounding of a 2x2 solve
        assert np.allclose(matrix_B(p) @ acc, vector_Q(p, fx) - lhs_rest, rtol=1e-12, atol=1e-12)


def _fd_jac(f, t, y, h=1e-7):
    return np.column_stack([(f(t, y + h * e) - f(t, y - h * e)) / (2 * h) for e in np.eye(4)])


def test_eq14_jacobian():
    eq = Eq14(DAMPED, Shake())
    y = np.array([0.9, -0.4, 0.3, 0.2])
    # central differences with h = 1e-7: truncation h^2 |f'''| and rounding eps/h, both ~1e-8 here
    assert np.allclose(eq.jac(1.3, y), _fd_jac(eq.rhs, 1.3, y), rtol=1e-6, atol=1e-7)


def test_full_jacobian():
    phys = DAMPED.to_physical().replace(J_rod=1e-3, J_bob=2e-4)
    fm = FullModel(phys, Shake())
    y = np.array([0.15, -0.08, 0.4, -0.2])
    J, Jn = fm.jac(0.7, y), _fd_jac(fm.rhs, 0.7, y)
    # same finite-difference error budget, relative to the largest entry
    assert np.max(np.abs(J - Jn)) <= 1e-7 * np.max(np.abs(J))


def test_full_model_linearises_to_eq14_matrices():
    """At small angles, M(q) -> L m g theta0^2 B-scaled, and the stiffness -> K (eqs. 10-11)."""
    p = DimensionlessParams(theta0=1e-4)
    phys = p.to_physical()
    fm = FullModel(phys)
    Mq = fm.mass_matrix(np.zeros(4))
    w2 = phys.g / phys.l
    # eq. (14) is eqs. (10)-(11) divided by L m g theta0, with d^2/dt^2 = (g/l) d^2/dtbar^2
    B = Mq * w2 / (phys.L * phys.m * phys.g)
    assert np.allclose(B, matrix_B(p), rtol=1e-14)
    K = -fm.jac(0.0, np.zeros(4))[2:, :2]
    K = (Mq @ K) / (phys.L * phys.m * phys.g)
    # the wall term vanishes at x = 0 for n > 1; what is left is K
    assert np.allclose(K, matrix_K(p), rtol=1e-12)


ORBIT = dict(x0=[1.2, 0.0], v0=[0.0, 0.0], t_end=50.0)  # starts on the wall at x1 = 1.2, at rest


def test_energy_drift_is_not_zero_by_construction():
    """The drift measure sees a wrong integration: a loose tolerance drifts visibly."""
    p = DimensionlessParams()
    tr = simulate_scipy(p, **ORBIT, model="eq14", method="RK45", rtol=1e-4, atol=1e-6)
    assert energy_drift(tr, "eq14") > 1e-6


class _Constant:
    def __init__(self, fx, fy):
        self.f = (fx, fy)

    def force(self, t):
        return self.f


def _models(excitation):
    phys = DAMPED.to_physical().replace(J_rod=1e-3, J_bob=2e-4)
    return Eq14(DAMPED, excitation), PaperFull(FullModel(phys, excitation))


def test_scalar_forms_are_the_right_hand_side_and_jacobian():
    # the plain-float forms the exact orbits integrate: the same law as rhs/jac, to rounding (a few ulps of the
    # largest term: the paper-coordinate scaling is applied in another order)
    rng = np.random.default_rng(3)
    for eq in _models(Shake()):
        for _ in range(20):
            t, y = float(rng.uniform(0, 10)), rng.normal(scale=0.5, size=4)
            f, J = eq.rhs(t, y), eq.jac(t, y)
            a1, a2, row2, row3, gain = eq.accel_jacobian(t, *y.tolist(), gain=True)
            scale = max(1.0, float(np.max(np.abs(J))))
            assert np.max(np.abs(np.array([a1, a2]) - f[2:])) <= 4e-16 * scale
            assert np.max(np.abs(np.array(eq.accelerations(t, *y.tolist())) - f[2:])) <= 4e-16 * scale
            assert np.max(np.abs(np.array([row2, row3]) - J[2:])) <= 4e-16 * scale
            assert gain == eq.force_gain(t, *y.tolist())


def test_force_gain_is_the_slope_of_the_accelerations_in_the_forces():
    # the models are affine in (f_x, f_y) at a fixed state: a central difference of step 1 is exact up to
    # rounding of the accelerations (~1e-15 of the largest term)
    rng = np.random.default_rng(4)
    for k in range(2):
        for _ in range(10):
            t, y, (fx, fy) = 0.4, rng.normal(scale=0.5, size=4).tolist(), rng.normal(size=2)
            gain = _models(_Constant(fx, fy))[k].force_gain(t, *y)
            acc = {(dx, dy): np.array(_models(_Constant(fx + dx, fy + dy))[k].accelerations(t, *y))
                   for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1))}
            dfx, dfy = (acc[1, 0] - acc[-1, 0]) / 2, (acc[0, 1] - acc[0, -1]) / 2
            big = max(1.0, float(np.max(np.abs(list(acc.values())))))
            assert np.allclose(gain, (dfx[0], dfy[0], dfx[1], dfy[1]), rtol=0, atol=1e-14 * big)
