"""Pseudo-arclength continuation: folds passed and located, closed loops, bounds, bad input."""

import math

import numpy as np
import pytest

from sloshval.theory.orbits.continuation import continue_branch, fd_jacobian, tangent


def cubic(u):
    x, lam = u
    return np.array([x**3 - x + lam])


def test_cubic_passes_both_folds_and_locates_them():
    b = continue_branch(cubic, [-1.5, -2.0], ds=0.1, param_index=1, bounds={1: (-3.0, 3.0)})
    assert b.converged, b.message
    assert b.turning_points.shape == (2, 2)
    x_f = 1 / math.sqrt(3)
    lam_f = 2 / (3 * math.sqrt(3))
    got = sorted(b.turning_points.tolist())
    # folds are bisected until |t_lam| < 1e-10, and central differences give the Jacobian to ~1e-10;
    # x at a fold moves like sqrt of the lam error: 1e-6 in x, 1e-10 in lam
    # lam = x - x^3 is extremal at x = -+1/sqrt(3): lam = -+2/(3 sqrt(3))
    np.testing.assert_allclose(got[0], [-x_f, -lam_f], atol=1e-6)
    np.testing.assert_allclose(got[1], [x_f, lam_f], atol=1e-6)
    assert abs(got[1][1] - lam_f) < 1e-10
    # the branch is the S curve: lam goes up, back down between the folds, up again
    lam = b.param
    assert lam.max() > lam_f and lam.min() < -lam_f
    assert np.all(np.abs(np.array([cubic(u)[0] for u in b.u])) < 1e-9)  # corrector tol 1e-10 on the step
    # the last point sits on the bound it left through
    assert abs(lam[-1] - 3.0) < 1e-12 or abs(lam[-1] + 3.0) < 1e-12


def test_cubic_branch_covers_all_three_roots_in_the_fold_interval():
    b = continue_branch(cubic, [-1.5, -2.0], ds=0.05, param_index=1, bounds={1: (-3.0, 3.0)})
    lam0 = 0.1
    roots = np.sort(np.real([r for r in np.roots([1, 0, -1, lam0]) if abs(r.imag) < 1e-12]))
    assert roots.size == 3
    # crossings of lam = lam0 along the branch, refined by linear interpolation of neighbours
    lam, x = b.param, b.u[:, 0]
    idx = np.nonzero(np.diff(np.sign(lam - lam0)))[0]
    xs = np.sort([x[k] + (lam0 - lam[k]) * (x[k + 1] - x[k]) / (lam[k + 1] - lam[k]) for k in idx])
    # linear interpolation on chords of <= 0.5: a loose 0.05 suffices to tell the three roots apart
    np.testing.assert_allclose(xs, roots, atol=0.05)


def test_circle_is_a_closed_loop_through_two_folds():
    b = continue_branch(lambda u: np.array([u[0] ** 2 + u[1] ** 2 - 1.0]), [0.1, 0.99], ds=0.1, param_index=0)
    assert b.closed, b.message
    assert b.turning_points.shape == (2, 2)
    np.testing.assert_allclose(sorted(b.turning_points[:, 0]), [-1.0, 1.0], atol=1e-12)
    # the chord sum of a polygon inscribed in the unit circle is a little below 2 pi
    assert 2 * math.pi * 0.99 < b.s[-1] <= 2 * math.pi + 0.2


def duffing_hb(zeta=0.05, gam=1.0, f=0.3):
    """One-harmonic balance of x'' + 2 zeta x' + x + gam x^3 = f cos(W t): amplitude A against W."""
    def F(u):
        A, W = u
        return np.array([((1 - W * W) * A + 0.75 * gam * A**3) ** 2 + (2 * zeta * W * A) ** 2 - f * f])
    return F


def test_duffing_forced_response_curve_bends_over():
    F = duffing_hb()
    b = continue_branch(F, [0.3, 0.3], ds=0.02, ds_max=0.05, param_index=1, bounds={1: (0.3, 3.0)})
    assert b.converged, b.message
    W = b.param
    assert b.turning_points.shape == (2, 2), b.turning_points
    W_up, W_down = sorted(b.turning_points[:, 1])[::-1]
    assert W_up > W_down
    # inside the fold interval the cubic in A^2 has three positive roots, outside one
    def count(Wq):
        c2 = (0.75) ** 2
        # expand ((1-W^2) A + 0.75 A^3)^2 + (0.1 W A)^2 - 0.09 in z = A^2
        k = 1 - Wq * Wq
        coeffs = [c2, 2 * 0.75 * k, k * k + (0.1 * Wq) ** 2, -0.09]
        return sum(1 for r in np.roots(coeffs) if abs(r.imag) < 1e-9 and r.real > 0)
    assert count(0.5 * (W_up + W_down)) == 3
    assert count(W_up + 0.05) == 1 and count(W_down - 0.05) == 1
    # the branch ends on the upper bound, past both folds
    assert abs(W[-1] - 3.0) < 1e-12


def test_analytic_jacobian_gives_the_same_branch():
    J = lambda u: np.array([[3 * u[0] ** 2 - 1.0, 1.0]])
    a = continue_branch(cubic, [-1.5, -2.0], jac=J, ds=0.1, param_index=1, bounds={1: (-3.0, 3.0)})
    b = continue_branch(cubic, [-1.5, -2.0], ds=0.1, param_index=1, bounds={1: (-3.0, 3.0)})
    # same steps and corrector: central differences differ from the exact Jacobian by ~1e-11
    assert len(a) == len(b)
    np.testing.assert_allclose(a.u, b.u, atol=1e-8)


def test_tangent_orientation_and_fd_jacobian():
    J = fd_jacobian(cubic, np.array([0.5, 0.1]))
    np.testing.assert_allclose(J, [[3 * 0.25 - 1.0, 1.0]], atol=1e-9)
    t = tangent(J, previous=np.array([0.0, -1.0]))
    assert t[1] < 0 and abs(np.linalg.norm(t) - 1.0) < 1e-14


@pytest.mark.parametrize("kwargs, match", [
    ({"ds": -0.1}, "`ds`"),
    ({"ds": 1.0, "ds_max": 0.5}, "ds_min <= ds <= ds_max"),
    ({"max_steps": 0}, "`max_steps`"),
    ({"bounds": {1: (2.0, 1.0)}}, "bounds"),
    ({"u0": [float("nan"), 0.0]}, "`u0`"),
])
def test_bad_input(kwargs, match):
    args = {"u0": [-1.5, -2.0]}
    args.update(kwargs)
    u0 = args.pop("u0")
    with pytest.raises(ValueError, match=match):
        continue_branch(cubic, u0, param_index=1, **args)


def test_start_far_from_any_solution_is_reported():
    with pytest.raises(RuntimeError, match="start point"):
        continue_branch(lambda u: np.array([u[0] ** 2 + 1.0]), [0.0, 0.0], param_index=1)
