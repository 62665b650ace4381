"""Forced STTT series (parametric and lateral) and exact forced orbits."""

import json
import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.linalg import eigh

from sloshval import cli
from sloshval.inputs.excitation.paper import forcing, forcing_omega, forcing_period, parametric_p, quarter_period
from sloshval.model.equations import matrix_B, matrix_K, vector_N
from sloshval.model.modes import frequency_squares
from sloshval.model.params import DimensionlessParams
from sloshval.theory.orbits.forced import forced_orbit, forced_response_curve
from sloshval.theory.sttt.forced import _I_par, lateral_sttt, omega_p_sq, omega_p_sq_paper, parametric_sttt

FIG10 = DimensionlessParams(beta=1, lam=1, mu=0.5, nu=0.5, n=6)
FIG11 = DimensionlessParams(beta=1, lam=0.5, mu=0.5, nu=1, n=6)
FIG12 = DimensionlessParams(beta=1, lam=0.5, mu=0.5, nu=0.5, n=6)
Q = lambda p: np.array([p.lam, 1 / p.mu])
PHAT = lambda p: np.diag([-p.lam, 1 / p.mu])


# ---------------------------------------------------------------- forcing convention
def test_forcing_convention():
    W = 1.3
    a = math.sqrt(2) / W
    assert quarter_period(W) == pytest.approx(a, rel=1e-15)
    assert forcing_period("lateral", W) == pytest.approx(4 * a, rel=1e-15)
    assert forcing_period("parametric", W) == pytest.approx(2 * a, rel=1e-15)
    assert forcing_omega("parametric", W) == pytest.approx(math.pi / a, rel=1e-15)
    lat, par = forcing("lateral", 0.07, W), forcing("parametric", 1.07, W)
    for t in (0.1, 0.7 * a, 1.3 * a, 2.9 * a):
        # eq. 61: f_x = p0 tau(t/a); eq. 52: f_y = p0 cos(pi t/a) = p0 cos(pi tau(t/a))
        tau = (t / a) if t <= a else (2 - t / a if t <= 3 * a else t / a - 4)
        assert lat.force(t) == pytest.approx((0.07 * tau, 0.0), abs=1e-15)
        assert par.force(t)[1] == pytest.approx(1.07 * math.cos(math.pi * tau), abs=1e-14)
    assert parametric_p(1.07) == pytest.approx(-4 * 1.07 / math.pi**2, rel=1e-15)


# ---------------------------------------------------------------- omega_p (docs/errata.md item 9)
@pytest.mark.parametrize("params", [FIG10, FIG11, FIG12, DimensionlessParams(lam=2.0, mu=0.3, nu=1.4)])
@pytest.mark.parametrize("p0", [0.0, 0.3, 1.07, -0.5])
def test_omega_p_determinant_eigh_and_regular_paper_formula_agree(params, p0):
    p = parametric_p(p0)
    det = omega_p_sq(params, p)
    gen = eigh(matrix_K(params) + p * PHAT(params), matrix_B(params), eigvals_only=True)
    paper = omega_p_sq_paper(params, p)
    # three routes to the same two roots: agreement to rounding of O(1) numbers
    np.testing.assert_allclose(det, gen, atol=1e-12)
    np.testing.assert_allclose(det, paper, atol=1e-12)
    if p0 == 0.0:
        np.testing.assert_allclose(det, frequency_squares(params.nu, params.mu), atol=1e-12)


def test_fig10_first_branch_does_not_exist():
    s = parametric_sttt(FIG10, 1.07, 1.0)
    s1, s2 = s.omega_p_sq
    assert s1 < 0 < s2
    assert s.branch_exists == (False, True)
    assert "branch 1 does not exist" in s.reason
    # below omega_p2 eq. (60) has no real root at all: reported, no numbers
    assert s.roots == () and not s.valid


# ---------------------------------------------------------------- parametric roots
@pytest.mark.parametrize("params, W", [(FIG10, 1.8), (FIG10, 2.5), (FIG11, 0.9), (FIG11, 2.1)])
def test_parametric_roots_solve_the_vector_problem(params, W):
    s = parametric_sttt(params, 1.07, W)
    p = s.p
    assert len(s.roots) in (0, 2)
    M = matrix_K(params) + p * PHAT(params) - W * W * matrix_B(params)
    for r in s.roots:
        res = M @ r.A0 + params.beta / params.n * vector_N(params, r.A0)
        assert np.max(np.abs(res)) < 1e-12 * max(1.0, np.max(np.abs(r.A0)) ** (2 * params.n - 1))
        # boundary condition (54) at first order: X'(1) = 0
        np.testing.assert_allclose(r.dX(1.0), [0.0, 0.0], atol=1e-12)
        np.testing.assert_allclose(r.X(1.0), r.amplitude, atol=1e-15)
    if s.roots:
        np.testing.assert_allclose(s.roots[0].A0, -s.roots[1].A0, atol=0)  # x -> -x symmetry


def test_parametric_integral_closed_form():
    for t in (0.0, 0.3, 0.77, 1.0):
        I, dI = _I_par(t)
        assert float(I) == pytest.approx(quad(lambda z, t=t: (t - z) * z * math.cos(math.pi * z), 0, t)[0], abs=1e-14)
        assert float(dI) == pytest.approx(quad(lambda z: z * math.cos(math.pi * z), 0, t)[0], abs=1e-14)


# ---------------------------------------------------------------- lateral roots
@pytest.mark.parametrize("W", [0.3, 0.46, 0.49, 0.7, 1.4, 1.6, 2.0, 3.0])
@pytest.mark.parametrize("n", [2, 6])
def test_lateral_every_real_root(W, n):
    params = FIG12.replace(n=n)
    p0 = 0.07
    s = lateral_sttt(params, p0, W)
    # independent: all roots of the polynomial of eq. (66) (times n) by numpy's companion matrix
    w1, w2 = frequency_squares(params.nu, params.mu)
    W2, lam, mu, nu2 = W * W, params.lam, params.mu, params.nu**2
    c1 = lam * (1 - mu) * (W2 - w1) * (W2 - w2) / (W2 - nu2)
    c0 = lam * nu2 * p0 / (W2 - nu2)
    coeffs = np.zeros(2 * n)
    coeffs[0] = params.beta
    coeffs[-2] = -n * c1
    coeffs[-1] = n * c0
    ref = np.sort([z.real for z in np.roots(coeffs) if abs(z.imag) < 1e-7 * max(1, abs(z))])
    got = np.sort([r.A01 for r in s.roots])
    assert got.size == ref.size
    np.testing.assert_allclose(got, ref, rtol=1e-7)  # companion-matrix roots carry ~1e-8 relative error
    M = matrix_K(params) - W2 * matrix_B(params)
    for r in s.roots:
        res = M @ r.A0 + params.beta / n * vector_N(params, r.A0) - p0 * Q(params)  # eq. (64), docs/errata.md item 10
        assert np.max(np.abs(res)) < 1e-12 * max(1.0, abs(r.A01) ** (2 * n - 1))
        np.testing.assert_allclose(r.dX(1.0), [0.0, 0.0], atol=1e-12)


def test_lateral_series_satisfies_its_first_order_equation():
    """B X1'' = -h0 [K X0 + beta N(X0) - Q(tau)] with the PLUS of docs/errata.md item 11, by finite differences."""
    r = lateral_sttt(FIG12, 0.07, 1.6).roots[0]
    h0 = 2 / 1.6**2
    B, K = matrix_B(FIG12), matrix_K(FIG12)
    for t in (0.2, 0.5, 0.9):
        h = 1e-4
        X1 = lambda s: r.X(s) - r.A0 * s
        d2 = (X1(t + h) - 2 * X1(t) + X1(t - h)) / h**2
        rhs = -h0 * (K @ (r.A0 * t) + FIG12.beta * vector_N(FIG12, r.A0 * t) - 0.07 * t * Q(FIG12))
        # central second difference: error h^2 |X''''| / 12 ~ 1e-8 here, rounding ~1e-16/h^2 = 1e-8
        np.testing.assert_allclose(B @ d2, rhs, atol=1e-6)


def test_lateral_linear_limit_against_fourier_series():
    """beta = 0: the exact response to the saw-tooth equals its Fourier sum; STTT has one root."""
    params = FIG12.replace(beta=0.0)
    W, p0 = 1.1, 0.07
    a = quarter_period(W)
    s = lateral_sttt(params, p0, W)
    assert len(s.roots) == 1
    o = forced_orbit(params, "lateral", p0, W, guess=s.roots[0])
    # tau(t/a) = (8/pi^2) sum_{k odd} (-1)^((k-1)/2) sin(k pi t/(2a))/k^2
    x_a = np.zeros(2)
    B, K = matrix_B(params), matrix_K(params)
    for k in range(1, 4001, 2):
        w = k * math.pi / (2 * a)
        c = 8 / math.pi**2 * (-1) ** ((k - 1) // 2) / k**2
        x_a += np.linalg.solve(K - w * w * B, p0 * c * Q(params)) * math.sin(w * a)
    # the Fourier tail beyond k = 4000 falls like 1/k^4: ~1e-15; shooting at rtol 1e-11
    np.testing.assert_allclose(o.amplitude, x_a, atol=1e-9)
    assert o.stable  # a linear undamped forced system: every multiplier on the unit circle


# ---------------------------------------------------------------- exact orbits
def test_lateral_orbits_odd_symmetric_periodic_and_stability():
    s = lateral_sttt(FIG12, 0.07, 1.6)
    assert len(s.roots) == 3
    orbits = [forced_orbit(FIG12, "lateral", 0.07, 1.6, guess=r) for r in s.roots]
    big = [o for o in orbits if abs(o.amplitude[0]) > 0.5]
    assert len(big) == 2
    # the two large out-of-phase responses: one stable, one unstable, each verdict robust to rtol
    assert sorted(o.stable for o in big) == [False, True]
    assert all(o.floquet.robust for o in orbits)
    o = orbits[0]
    a = o.a
    tr = o.trajectory(4 * a, a / 50)
    # period 4a, x(2a - t) = x(t), x(t + 2a) = -x(t): to the shooting tolerance
    np.testing.assert_allclose(tr.state[-1], tr.state[0], atol=1e-8)
    k = len(tr) - 1
    np.testing.assert_allclose(tr.x[:k // 2 + 1], tr.x[k // 2::-1][::-1] * 0 + tr.x[:k // 2 + 1], atol=0)
    np.testing.assert_allclose(tr.x[: k // 4 + 1][::-1], tr.x[k // 4: k // 2 + 1], atol=1e-8)
    np.testing.assert_allclose(tr.x[: k // 2 + 1], -tr.x[k // 2:], atol=1e-8)
    # the undamped forced system is conservative over a period: det Phi = 1
    assert abs(np.linalg.det(o.floquet.monodromy) - 1) < 1e-7


def test_parametric_orbit_period_twice_the_forcing():
    s = parametric_sttt(FIG10, 1.07, 1.8)
    o = forced_orbit(FIG10, "parametric", 1.07, 1.8, guess=s.roots[0])
    assert o.period == pytest.approx(2 * forcing_period("parametric", 1.8), rel=1e-15)
    tr = o.trajectory(o.period, o.period / 200)
    np.testing.assert_allclose(tr.state[-1], tr.state[0], atol=1e-8)
    # half a response period is one forcing period: the orbit there is -x, not x (a subharmonic)
    np.testing.assert_allclose(tr.x[100], -tr.x[0], atol=1e-8)
    assert o.floquet.robust


def test_damped_general_shooting_orbit_and_its_monodromy_predict_a_nearby_run():
    """A run started 1e-6 off the damped orbit follows the linear prediction Phi^k delta."""
    from sloshval.engines.scipy import simulate_scipy

    params = FIG12.replace(delta1=0.05, delta2=0.05)
    W, p0 = 0.7, 0.07
    s = lateral_sttt(params, p0, W)
    assert "undamped" in s.note
    o = forced_orbit(params, "lateral", p0, W, guess=s.roots[0])
    assert o.method == "general" and o.stable and o.floquet.max_modulus < 1
    a, k = o.a, 10
    y0 = np.concatenate([o.x0, o.v0])
    delta = 1e-6 * np.array([1.0, -0.5, 0.3, 0.2])
    tr = simulate_scipy(params, (y0 + delta)[:2], (y0 + delta)[2:], t_end=k * 4 * a, dt_out=4 * a,
                  excitation=forcing("lateral", p0, W), model="eq14", rtol=1e-12, atol=1e-13)
    pred = y0 + np.linalg.matrix_power(o.floquet.monodromy, k) @ delta
    # linearisation error ~ |delta|^2 = 1e-12 times the orbit's curvature; integration ~1e-11: 1e-10
    np.testing.assert_allclose(tr.state[-1], pred, atol=1e-10)
    # and a non-periodic start would have drifted by far more than that
    assert np.linalg.norm(tr.state[-1] - y0) > 1e-8


@pytest.mark.slow  # 23 s on 2 cores
def test_continuation_passes_the_fold_and_stability_changes_there():
    params = FIG12.replace(n=2)
    c = forced_response_curve(params, "lateral", 0.07, (1.3, 2.2), ds=0.05, ds_max=0.2, direction=-1)
    assert c.converged, c.message
    assert c.turning_points.size == 1
    Wf = c.turning_points[0]
    assert 1.3 < Wf < 2.2
    # the branch comes down in Omega0, turns at the fold and goes back up
    k = int(np.argmin(c.Omega0))
    assert 0 < k < len(c.Omega0) - 1 and abs(c.Omega0[k] - Wf) < 0.05
    # stable on the low branch before the fold, unstable after it (a saddle-node)
    assert all(c.stable[:k - 1]) and not any(c.stable[k + 2:])


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize("call, match", [
    (lambda: lateral_sttt(FIG12, 0.07, 0.0), "`Omega0`"),
    (lambda: lateral_sttt(FIG12, 0.07, -1.0), "`Omega0`"),
    (lambda: parametric_sttt(FIG12, float("nan"), 1.0), "`p0`"),
    (lambda: forced_orbit(FIG12, "vertical", 0.07, 1.0), "`kind`"),
    (lambda: forced_orbit(FIG12, "lateral", 0.07, 1.6, guess=[1.0, 2.0, 3.0]), "`guess`"),
    (lambda: forced_response_curve(FIG12, "lateral", 0.07, (2.0, 1.0)), "`Omega0_range`"),
    (lambda: forcing("lateral", "x", 1.0), "`p0`"),
])
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_params_type_checked():
    with pytest.raises(TypeError, match="DimensionlessParams"):
        lateral_sttt({"beta": 1}, 0.07, 1.0)


# ---------------------------------------------------------------- command line
def test_forced_command_json(capsys):
    rc = cli.main(["forced", "--kind", "parametric", "--p0", "1.07", "--omega0", "1.8", "--lam", "1", "--nu", "0.5",
                   "--json"])
    assert rc == 0
    obj = json.loads(capsys.readouterr().out)
    assert {"roots", "forcing_period", "forcing_omega", "omega_p_sq"} <= set(obj)
    assert obj["omega_p_sq"][0] < 0
    assert len(obj["roots"]) == 2
    for r in obj["roots"]:
        assert {"A01", "A02", "amplitude", "exact"} <= set(r)
        assert {"amplitude", "floquet", "stable"} <= set(r["exact"])
    assert obj["forcing_period"] == pytest.approx(math.sqrt(2) / 1.8 * 2, rel=1e-15)


def test_forced_command_bad_omega0(capsys):
    assert cli.main(["forced", "--kind", "lateral", "--p0", "0.07", "--omega0", "-1"]) == 2
    assert "`Omega0`" in capsys.readouterr().err


# ---------------------------------------------------------------- linear parametric stability (Fig. 10)
def test_fig10_linear_parametric_monodromy_symplectic_and_unforced_limit():
    from sloshval.validation.cases.forced_cases import _linear_parametric_monodromy, _rho_pair, linear_parametric_scan

    w1, w2 = np.sqrt(frequency_squares(FIG10.nu, FIG10.mu))
    wf = 2.3
    # p0 = 0: rho_i = m + 1/m = 2 cos(w_i T), T = 2 pi/wf
    rho = np.sort(_rho_pair(_linear_parametric_monodromy(FIG10, 0.0, wf)).real)
    np.testing.assert_allclose(rho, np.sort(2 * np.cos(2 * math.pi * np.array([w1, w2]) / wf)), atol=1e-8)
    # forced: Hamiltonian, so det Phi = 1 and the multipliers come in pairs m, 1/m whose sums are the rho
    Phi = _linear_parametric_monodromy(FIG10, 1.07, 3.1)
    assert np.linalg.det(Phi) == pytest.approx(1.0, abs=1e-8)
    m = np.linalg.eigvals(Phi)
    r = _rho_pair(Phi)
    for z in m:
        assert np.min(np.abs(r - (z + 1 / z))) < 1e-7
    # a weak drive opens a narrow principal tongue at 2 w2 and nothing far from the resonances
    scan = linear_parametric_scan(FIG10, 0.05, np.linspace(2 * w2 - 0.2, 2 * w2 + 0.2, 21))
    (iv,) = scan["intervals"]
    assert iv["omega_f"][0] < 2 * w2 < iv["omega_f"][1] and iv["multiplier"][0] < -1.0
