"""Free STTT series (paper eqs. 29-48): vector form against the component formulas (42)-(44),
the boundary conditions, the normalisation (40), validity detection and the near-linear bias."""

import math

import numpy as np
import pytest

from sloshval import DimensionlessParams
from sloshval.engines.sttt import sttt_trajectory
from sloshval.model.equations import matrix_B, matrix_K, vector_N
from sloshval.model.modes import linear_modes
from sloshval.theory.sttt.free import branch_interval, component_first_order, free_sttt

FIG = DimensionlessParams(nu=0.5)  # Figs. 7-9: beta=1, lam=0.5, mu=0.5, nu=0.5, n=6
OTHER = DimensionlessParams(beta=2.3, lam=0.8, mu=0.3, nu=1.4, n=2)


def _points(p):
    lo_in, hi_in = branch_interval(p, "in")
    lo_out, _ = branch_interval(p, "out")
    return ([("in", lo_in + s * (hi_in - lo_in)) for s in (1e-4, 0.01, 0.3, 0.9)]
            + [("out", lo_out * f) for f in (1.0001, 1.05, 2.0, 30.0)])


@pytest.mark.parametrize("p", [FIG, OTHER, DimensionlessParams(n=3, nu=2.0)], ids=["fig", "other", "n3"])
def test_vector_form_equals_component_formulas(p):
    for branch, W in _points(p):
        c = component_first_order(p, W)
        s1 = free_sttt(p, branch, Omega0=math.sqrt(W), order=1)
        s2 = free_sttt(p, branch, Omega0=math.sqrt(W), order=2)
        # the same algebra in two arrangements: rounding (docs/errata.md items 6 and 7 applied)
        assert s1.A0 == pytest.approx([c["A01"], c["A02"]], rel=1e-12)
        assert s1.amplitude == pytest.approx([c["x1hat"], c["x2hat"]], rel=1e-11, abs=1e-13)
        assert s2.gamma1 == pytest.approx(c["gamma1"], rel=1e-10, abs=1e-14)
        # docs/errata.md item 8: A02/A01 > 0 in phase, < 0 out of phase
        assert (s1.A0[1] / s1.A0[0] > 0) == (branch == "in")


@pytest.mark.parametrize("branch,D", [("in", 0.001), ("out", 0.02), ("out", 30.0)])
def test_eigenproblem_boundary_conditions_and_normalisation(branch, D):
    p = FIG
    s = free_sttt(p, branch, detuning=D, order=2)
    assert s.valid
    B, K = matrix_B(p), matrix_K(p)
    res = (K - s.Omega0**2 * B) @ s.A0 + p.beta / p.n * vector_N(p, s.A0)  # eq. (36)
    assert np.max(np.abs(res)) < 1e-12 * (1 + np.max(np.abs(s.Omega0**2 * B @ s.A0)))
    # X'(1) = 0 at both orders (eq. 33), to rounding of a sum of ~10 terms
    s1 = free_sttt(p, branch, detuning=D, order=1)
    for sol in (s1, s):
        assert np.max(np.abs(sol.dX(1.0))) < 1e-12 * np.max(np.abs(sol.A0)) * 10
    # normalisation (40): A0^T B A2 = 0
    A2 = s.corrections["A2"]
    assert abs(s.A0 @ B @ A2) < 1e-12 * abs(s.A0 @ B @ s.A0)
    assert s.period == pytest.approx(4 * math.sqrt(2 / s.Omega0**2 * (1 + s.gamma1)), rel=1e-14)
    assert s1.period == pytest.approx(4 * math.sqrt(2) / s.Omega0, rel=1e-14)


def test_amplitude_solves_for_its_own_omega0():
    for order in (1, 2):
        s = free_sttt(FIG, "out", amplitude=0.9, order=order)
        assert s.valid and s.amplitude[0] == pytest.approx(0.9, rel=1e-12)
    s1 = free_sttt(FIG, "out", amplitude=0.9, order=1)
    s2 = free_sttt(FIG, "out", amplitude=0.9, order=2)
    assert s1.Omega0 != s2.Omega0


def test_near_linear_bias_from_the_series_alone():
    # A linear oscillator written in tau: first order a = sqrt(2)/w, second a = sqrt(7/3)/w,
    # against the exact quarter period pi/(2w): ratios 2 sqrt(2)/pi and 2 sqrt(7/3)/pi. The
    # nonlinear correction at detuning 1e-9 is O(1e-9).
    for branch in ("in", "out"):
        w = linear_modes(FIG).omega(branch)
        exact = 2 * math.pi / w
        s1 = free_sttt(FIG, branch, detuning=1e-9, order=1)
        s2 = free_sttt(FIG, branch, detuning=1e-9, order=2)
        assert s1.period / exact == pytest.approx(2 * math.sqrt(2) / math.pi, rel=1e-7)
        assert s2.period / exact == pytest.approx(2 * math.sqrt(7 / 3) / math.pi, rel=1e-7)
        assert s2.gamma1 == pytest.approx(1 / 6, rel=1e-7)


@pytest.mark.parametrize("branch,Omega0sq", [("in", 0.1), ("in", 0.3), ("out", 2.0), ("in", 2.5)])
def test_no_root_outside_the_branch_is_reported(branch, Omega0sq):
    # nu = 0.5: w1^2 = 0.219, nu^2 = 0.25, w2^2 = 2.281
    s = free_sttt(FIG, branch, Omega0=math.sqrt(Omega0sq), order=2)
    assert not s.valid and "no real root" in s.reason
    assert math.isnan(s.period) and np.all(np.isnan(s.amplitude))
    with pytest.raises(ValueError, match="not meaningful"):
        s.trajectory(1.0, 0.1)


def test_second_order_divergence_is_reported():
    # in-phase, Omega0^2 - w1^2 = 0.005 (Fig. 8b): |X2(1)| = 4.97 against |X1(1)| = 0.80
    s = free_sttt(FIG, "in", detuning=0.005, order=2)
    assert not s.valid and "diverge" in s.reason
    assert free_sttt(FIG, "in", detuning=0.005, order=1).valid


def test_unreachable_amplitude_is_reported():
    # the first-order out-of-phase x1hat starts at 0 and grows without bound; order 2 as well,
    # but x1hat = 1e-12 needs a detuning below the scanned 1e-13 w2^2
    s = free_sttt(FIG, "out", amplitude=1e-12, order=2)
    assert not s.valid and "no out-phase order-2" in s.reason


def test_beta_zero_leaves_length_undetermined():
    s = free_sttt(DimensionlessParams(beta=0.0, nu=0.5), "out", detuning=0.1)
    assert not s.valid and "beta = 0" in s.reason


def test_trajectory_is_the_series_in_saw_tooth_time():
    s = free_sttt(FIG, "out", detuning=0.02, order=2)
    tr = s.trajectory(3 * s.period, 0.001)
    assert tr.source == "sttt"
    k = np.argmin(np.abs(tr.t - s.a))
    assert tr.t[k] == pytest.approx(s.a, abs=1e-3)
    # periodic with 4a, odd in time, amplitude at a (one sample spacing of slope ~0)
    assert np.max(np.abs(tr.x)) == pytest.approx(np.max(np.abs(s.amplitude)), rel=1e-5)
    half = s.trajectory(s.period, 0.5 * s.period / 1000)
    # sample 500 is t = a (the turning point), sample 1000 is t = 2a (x = 0, to rounding of t/a)
    assert np.allclose(half.x[500], s.amplitude, rtol=1e-12, atol=0)
    assert np.allclose(half.x[1000], [0, 0], atol=1e-12)
    # velocity is dx/dt: central differences (h = 1e-3, error h^2 x''' ~ 1e-5)
    dxdt = (tr.x[2:] - tr.x[:-2]) / (tr.t[2:] - tr.t[:-2])[:, None]
    assert np.max(np.abs(dxdt - tr.v[1:-1])) < 2e-4


def test_sttt_trajectory_spec_and_refusals():
    tr = sttt_trajectory(FIG, {"branch": "out", "amplitude": 0.9}, 5.0, 0.05)
    assert tr.meta["order"] == 2
    assert sttt_trajectory(FIG, {"branch": "in", "detuning": 0.001, "order": 1}, 5.0, 0.05,
                           excitation=None).meta["order"] == 1

    class Shake:
        kind = "harmonic"

        def force(self, t):
            return 0.1, 0.0

    with pytest.raises(ValueError, match="unforced runs only.*sloshval.theory.sttt.forced"):
        sttt_trajectory(FIG, {"branch": "in", "detuning": 0.001}, 5.0, 0.05, excitation=Shake())
    with pytest.raises(ValueError, match="unknown key `detune`"):
        sttt_trajectory(FIG, {"branch": "in", "detune": 0.001}, 5.0, 0.05)
    with pytest.raises(ValueError, match="needs `branch`"):
        sttt_trajectory(FIG, {"detuning": 0.001}, 5.0, 0.05)


@pytest.mark.parametrize("kwargs,match", [
    ({"branch": "up", "detuning": 0.1}, "`branch` must be"),
    ({"branch": "in", "detuning": 0.1, "order": 3}, "`order` must be 1 or 2"),
    ({"branch": "in", "detuning": 0.1, "order": True}, "`order` must be 1 or 2"),
    ({"branch": "in"}, "exactly one of"),
    ({"branch": "in", "detuning": 0.1, "amplitude": 0.5}, "exactly one of"),
    ({"branch": "in", "amplitude": -0.5}, "`amplitude`.*> 0"),
    ({"branch": "in", "Omega0": 0.0}, "`Omega0` must be > 0"),
    ({"branch": "in", "detuning": float("nan")}, "`detuning` must be a finite number"),
    ({"branch": "in", "detuning": "0.1"}, "`detuning` must be a finite number"),
])
def test_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        free_sttt(FIG, **kwargs)
