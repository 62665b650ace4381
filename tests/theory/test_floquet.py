"""Floquet multipliers and stability verdicts on systems with known answers."""

import math

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.special import gamma, mathieu_a, mathieu_b

from sloshval.theory.orbits.stability import decide_stability, floquet, monodromy, multipliers, remove_trivial_pair

EPS = 0.1  # Mathieu forcing depth: x'' + (delta + EPS cos t) x = 0, period 2 pi


def mathieu(delta, eps=EPS):
    def rhs(t, y):
        return np.array([y[1], -(delta + eps * math.cos(t)) * y[0]])

    def jac(t, y):
        return np.array([[0.0, 1.0], [-(delta + eps * math.cos(t)), 0.0]])

    return rhs, jac


def tongue(eps=EPS):
    """First instability tongue of x'' + (delta + eps cos t) x = 0.

    With t = 2z this is Mathieu's y'' + (a - 2q cos 2z) y = 0 with a = 4 delta, q = -2 eps;
    the tongue a in [b1(q), a1(q)] is symmetric in q, so delta in [b1(2eps)/4, a1(2eps)/4].
    """
    return mathieu_b(1, 2 * eps) / 4.0, mathieu_a(1, 2 * eps) / 4.0


def test_monodromy_of_linear_system_is_matrix_exponential():
    A = np.array([[0.0, 1.0], [-2.0, -0.3]])
    yT, Phi = monodromy(lambda t, y: A @ y, lambda t, y: A, [1.0, 0.0], 3.0)
    # DOP853 at rtol 1e-11 on an O(1) linear system: 1e-9 leaves two orders for the global error
    np.testing.assert_allclose(Phi, expm(3.0 * A), atol=1e-9)
    np.testing.assert_allclose(yT, expm(3.0 * A) @ [1.0, 0.0], atol=1e-9)


@pytest.mark.parametrize("where, expect_stable", [
    ("below", True), ("lower_edge_inside", False), ("middle", False), ("upper_edge_inside", False),
    ("above", True),
])
def test_mathieu_inside_and_outside_first_tongue(where, expect_stable):
    lo, hi = tongue()
    delta = {"below": lo - 1e-3, "lower_edge_inside": lo + 1e-3, "middle": 0.5 * (lo + hi),
             "upper_edge_inside": hi - 1e-3, "above": hi + 1e-3}[where]
    rhs, jac = mathieu(delta)
    res = floquet(rhs, jac, [1.0, 0.0], 2 * math.pi)
    assert res.stable is expect_stable
    assert res.robust, res.verdicts
    # Liouville: the trace-free Mathieu system has det Phi = 1, checked to integration accuracy
    assert abs(np.linalg.det(res.monodromy) - 1.0) < 1e-8
    if not expect_stable:
        # inside the tongue the pair is real, m and 1/m, clear of the margin by orders
        assert res.max_modulus - 1.0 > 1e3 * res.margin


def test_mathieu_tongue_edge_located_by_the_verdict():
    """Bisection on the stability verdict finds the tongue's lower edge of the Mathieu tables."""
    lo_ref, _ = tongue()
    a, b = lo_ref - 0.01, lo_ref + 0.01
    rhs, jac = mathieu(a)
    assert floquet(rhs, jac, [1.0, 0.0], 2 * math.pi).stable
    for _ in range(24):
        mid = 0.5 * (a + b)
        rhs, jac = mathieu(mid)
        if floquet(rhs, jac, [1.0, 0.0], 2 * math.pi, check_factors=(10.0,)).stable:
            a = mid
        else:
            b = mid
    # 24 halvings of 0.02 resolve 1.2e-9; near the edge |m| - 1 grows like sqrt(delta - edge), so a
    # margin of ~1e-10 shifts the located edge by ~1e-20: 1e-7 is left for the tables' own accuracy
    assert abs(0.5 * (a + b) - lo_ref) < 1e-7


def test_trivial_pair_removed_and_nontrivial_pair_exact():
    """Free Duffing x'' + x^3 = 0 (a family: trivial pair) beside a decoupled y'' + w^2 y = 0."""
    w = 0.7
    T = math.sqrt(2.0) * gamma(0.25) * math.sqrt(math.pi) / gamma(0.75)  # period of x'' + x^3 = 0 at x(0) = 1

    def rhs(t, y):
        return np.array([y[2], y[3], -y[0] ** 3, -w * w * y[1]])

    def jac(t, y):
        J = np.zeros((4, 4))
        J[0, 2] = J[1, 3] = 1.0
        J[2, 0] = -3.0 * y[0] ** 2
        J[3, 1] = -w * w
        return J

    res = floquet(rhs, jac, [1.0, 0.3, 0.0, 0.0], T, autonomous_conservative=True)
    assert res.trivial_removed == 2 and res.nontrivial.size == 2
    exact = np.exp(1j * w * T)
    got = sorted(res.nontrivial, key=lambda z: z.imag)
    # the nontrivial pair is simple: its error is of the order of Phi's (rtol 1e-11 times growth ~ T)
    want = sorted([exact, np.conj(exact)], key=lambda z: z.imag)
    np.testing.assert_allclose(got, want, atol=1e-8)
    assert res.stable and res.robust
    # the orbit closes: the period is exact for the Duffing part
    np.testing.assert_allclose(res.y_end[[0, 2]], [1.0, 0.0], atol=1e-9)


def test_trivial_pair_removed_unstable_partner():
    w = 0.4
    T = math.sqrt(2.0) * gamma(0.25) * math.sqrt(math.pi) / gamma(0.75)

    def rhs(t, y):
        return np.array([y[2], y[3], -y[0] ** 3, w * w * y[1]])

    def jac(t, y):
        J = np.zeros((4, 4))
        J[0, 2] = J[1, 3] = 1.0
        J[2, 0] = -3.0 * y[0] ** 2
        J[3, 1] = w * w
        return J

    res = floquet(rhs, jac, [1.0, 0.0, 0.0, 0.0], T, autonomous_conservative=True)
    assert not res.stable and res.robust
    # relative accuracy of a simple multiplier of size e^{wT} ~ 19: 1e-8 for rtol 1e-11
    assert abs(res.max_modulus - math.exp(w * T)) < 1e-8 * math.exp(w * T)


def test_remove_trivial_pair_on_a_split_jordan_block():
    # a Jordan block at 1 perturbed by 1e-12 splits into 1 +- 1e-6: the polynomial division does not
    J = np.array([[1.0, 1.0, 0.0, 0.0], [1e-12, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0], [0.0, 0.0, -1.0, 0.0]])
    raw = multipliers(J)
    assert np.max(np.abs(raw)) > 1.0 + 5e-7
    rest = remove_trivial_pair(J)
    np.testing.assert_allclose(np.abs(rest), [1.0, 1.0], atol=1e-10)


def test_decide_stability_margin():
    assert decide_stability([1.0 + 1e-9, 0.5], margin=1e-8)
    assert not decide_stability([1.0 + 1e-7, 0.5], margin=1e-8)
    assert decide_stability([], margin=0.0)


@pytest.mark.parametrize("kwargs, match", [
    ({"T": -1.0}, "`T`"),
    ({"T": float("nan")}, "`T`"),
    ({"rtol": 0.0}, "`rtol`"),
    ({"rtol": 2.0}, "`rtol`"),
    ({"y0": [float("inf"), 0.0]}, "`y0`"),
])
def test_monodromy_bad_input(kwargs, match):
    rhs, jac = mathieu(0.1)
    args = {"y0": [1.0, 0.0], "T": 1.0}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        monodromy(rhs, jac, **args)


def test_floquet_bad_check_factors():
    rhs, jac = mathieu(0.1)
    with pytest.raises(ValueError, match="check_factors"):
        floquet(rhs, jac, [1.0, 0.0], 1.0, check_factors=(0.5,))
