"""The STTT engine under forcing: routing to the forced series, root choice, refusals, accuracy
against the exact forced orbits, and the exact-orbit start of the other engines."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

from sloshval.cli import main
from sloshval.engines.registry import initial_state, run_engine
from sloshval.engines.scipy import simulate_scipy
from sloshval.engines.sttt import (
    forced_root,
    forced_route,
    orbit_initial_state,
    sttt_trajectory,
)
from sloshval.inputs.excitation.analytic import Chirp, Harmonic, Pulse, Sawtooth
from sloshval.inputs.excitation.base import NoExcitation
from sloshval.inputs.orbit import OrbitSpec
from sloshval.inputs.scenario import load_scenario, scenario_from_dict
from sloshval.model.params import DimensionlessParams
from sloshval.theory.orbits.forced import forced_orbit
from sloshval.theory.sttt.forced import lateral_sttt, parametric_sttt

FIG12 = DimensionlessParams(beta=1.0, lam=0.5, mu=0.5, nu=0.5, n=6)
FIG10 = DimensionlessParams(beta=1.0, lam=1.0, mu=0.5, nu=0.5, n=6)
SAW = Sawtooth(axis="x", p0=0.07, a=0.8)  # Omega0 = sqrt(2)/0.8: three out-of-phase roots
SCENARIOS = os.path.join(os.path.dirname(__file__), "..", "..", "models", "scenarios")


def _vertical(p0, Omega0):
    a = math.sqrt(2.0) / Omega0
    return Harmonic(axis="y", amplitude=p0, omega=math.pi / a)


# ---------------------------------------------------------------- routing
def test_lateral_sawtooth_routes_to_the_lateral_series():
    W = math.sqrt(2.0) / SAW.a
    assert forced_route(SAW) == ("lateral", 0.07, W)
    roots = sorted(lateral_sttt(FIG12, 0.07, W).roots, key=lambda r: r.A01)
    assert len(roots) == 3 and all(r.A01 * r.A02 < 0 for r in roots)
    for spec, want in (({"root": "largest"}, roots[0]), ({"root": "smallest"}, roots[1]), ({"root": 2}, roots[2])):
        tr = sttt_trajectory(FIG12, {"branch": "out", **spec}, 6.4, 0.05, excitation=SAW)
        ref = want.trajectory(6.4, 0.05)
        np.testing.assert_array_equal(tr.state, ref.state)  # the same series, evaluated the same way
        assert tr.excitation is SAW and tr.source == "sttt" and tr.meta["kind"] == "lateral"
    # a `none` term beside the forcing changes nothing
    tr = sttt_trajectory(FIG12, {"branch": "out", "root": "largest"}, 3.2, 0.05, excitation=SAW + NoExcitation())
    np.testing.assert_array_equal(tr.state, roots[0].trajectory(3.2, 0.05).state)


def test_vertical_cosine_routes_to_the_parametric_series():
    W = 2.0
    exc = _vertical(1.07, W)
    kind, p0, W_got = forced_route(exc)
    assert (kind, p0) == ("parametric", 1.07) and W_got == pytest.approx(W, rel=1e-15)
    s = parametric_sttt(FIG10, 1.07, W_got)
    pos = max(s.roots, key=lambda r: r.A01)
    tr = sttt_trajectory(FIG10, {"branch": "out", "root": 1}, 4 * math.sqrt(2) / W, 0.02, excitation=exc)
    np.testing.assert_array_equal(tr.state, pos.trajectory(4 * math.sqrt(2) / W, 0.02).state)
    # the series' quarter period is the forcing's: f_y = p0 cos(pi t/a) with a = pi/omega
    assert tr.meta["a"] == pytest.approx(math.pi / exc.omega, rel=1e-15)


def test_free_behaviour_is_unchanged():
    a = sttt_trajectory(FIG12, {"branch": "out", "amplitude": 0.9}, 5.0, 0.05)
    b = sttt_trajectory(FIG12, {"branch": "out", "amplitude": 0.9}, 5.0, 0.05, excitation=NoExcitation())
    np.testing.assert_array_equal(a.state, b.state)
    assert a.meta["order"] == 2 and forced_route(None) is None and forced_route("none") is None


# ---------------------------------------------------------------- refusals
class _Shake:
    kind = "sawtooth"

    def force(self, t):
        return 0.1, 0.0


COVERED = r"covers no excitation.*sawtooth\(axis=x.*harmonic\(axis=y"


@pytest.mark.parametrize("exc,match", [
    (Harmonic(axis="x", amplitude=0.07, omega=1.3), r"lateral cosine has no STTT theory.*" + COVERED),
    (Sawtooth(axis="y", p0=0.07, a=0.8), r"vertical saw-tooth has no STTT theory.*" + COVERED),
    (Harmonic(axis="y", amplitude=1.07, omega=2.0, phase=0.5), r"phase 0, got phase=0\.5"),
    (Harmonic(axis="y", amplitude=1.07, omega=0.0), r"omega=0\.0: a constant vertical force"),
    (SAW + Harmonic(axis="y", amplitude=1.07, omega=2.0), r"adds 2 forcings.*" + COVERED),
    (Chirp(axis="x", amplitude=0.1, omega_start=1.0, omega_end=2.0, duration=10.0), r"kind `chirp` has no STTT"),
    (Pulse(amplitude=0.1, duration=1.0), r"kind `pulse` has no STTT"),
    (_Shake(), r"_Shake, not a sloshval Excitation.*unforced runs only.*sloshval\.theory\.sttt\.forced"),
])
def test_uncovered_excitations_are_refused(exc, match):
    with pytest.raises(ValueError, match=match):
        sttt_trajectory(FIG12, {"branch": "out", "root": "largest"}, 3.2, 0.05, excitation=exc)


@pytest.mark.parametrize("params,spec,match", [
    (FIG12.replace(delta1=0.01), {"branch": "out", "root": "largest"},
     r"damping \(delta1=0\.01, delta2=0\.0\).*undamped theory"),
    (FIG12, {"branch": "out"}, r"needs 'root'.*\[0\] A0 = \(-1\.0264.*\[1\].*\[2\] A0 = \(1\.02355"),
    (FIG12, {"branch": "in", "root": "largest"}, r"no in-phase root.*A02/A01 > 0.*\[0\] A0 = \(-1\.0264"),
    (FIG12, {"branch": "out", "root": 3}, r"'root'\]` must be 'largest', 'smallest' or an index 0\.\.2, got 3"),
    (FIG12, {"branch": "out", "root": True}, r"got True"),
    (FIG12, {"branch": "out", "root": "biggest"}, r"got 'biggest'"),
    (FIG12, {"branch": "out", "root": 0, "order": 2}, r"first order only"),
    (FIG12, {"branch": "out", "root": 0, "detuning": 0.1}, r"'detuning'\]` = 0\.1 does not apply"),
    (FIG12, {"branch": "out", "root": 0, "amplitude": 0.9}, r"'amplitude'\]` = 0\.9 does not apply"),
    (FIG12, {"branch": "out", "root": 0, "Omega0": 1.8}, r"'Omega0'\]` = 1\.8 disagrees.*1\.76776"),
    (FIG12, {"branch": "out", "root": 0, "start": "guess"}, r"`start` must be \"sttt\".*got 'guess'"),
    (FIG12, {"root": 0}, r"needs `branch`"),
    (FIG12, {"branch": "out", "roots": 0}, r"unknown key `roots`"),
])
def test_bad_forced_specs_are_refused(params, spec, match):
    with pytest.raises(ValueError, match=match):
        sttt_trajectory(params, spec, 3.2, 0.05, excitation=SAW)


def test_parametric_pair_needs_an_index():
    # +-A0 are one orbit shifted by half its period: "largest" cannot tell them apart
    with pytest.raises(ValueError, match=r"'largest' is ambiguous: roots \[0, 1\] have the same \|A01\|"):
        sttt_trajectory(FIG10, {"branch": "out", "root": "largest"}, 3.0, 0.05, excitation=_vertical(1.07, 2.0))


def test_root_key_is_refused_for_the_free_series():
    with pytest.raises(ValueError, match=r"'root'\]` = 0 chooses among forced roots"):
        sttt_trajectory(FIG12, {"branch": "out", "amplitude": 0.9, "root": 0}, 3.0, 0.05)


# ---------------------------------------------------------------- accuracy
def _relative_error(params, exc, spec):
    root = forced_root(params, spec, exc)
    kind, p0, W = forced_route(exc)
    orbit = forced_orbit(params, kind, p0, W, guess=root, stability=False)
    assert np.all(np.sign(orbit.amplitude) == np.sign(root.A0))  # the orbit of this root
    T = orbit.period
    exact = orbit.trajectory(T, T / 400)
    series = sttt_trajectory(params, spec, T, T / 400, excitation=exc)
    err = np.max(np.abs(series.x - exact.x), axis=0) / np.max(np.abs(exact.x), axis=0)
    return float(np.max(err)), root.coefficients["correction_ratio"]


@pytest.mark.parametrize("kind", ["lateral", "parametric"])
def test_forced_series_against_exact_orbits_first_order_truncation(kind):
    # first-order truncation: the series keeps X0 + X1 with a^2 = h0, leaving out X2 and the
    # frequency correction gamma1, each of relative size O(eps), eps = |X1(1)|/|A0| (the
    # correction ratio); so the relative error of the time history over one period is O(eps):
    # bounded by 1.5 eps (the O(1) constant of that estimate, measured 0.6-1.1) and falling at
    # least like eps as the response goes toward the wall-dominated regime (larger Omega0).
    if kind == "lateral":
        cases = [(FIG12, Sawtooth(axis="x", p0=0.07, a=math.sqrt(2) / W), {"branch": "out", "root": "largest"})
                 for W in (math.sqrt(2) / 0.8, 4.0, 10.0)]
    else:
        cases = [(FIG10, _vertical(1.07, W), {"branch": "out", "root": 1}) for W in (1.75, 2.5, 8.0)]
    errs, eps = np.array([_relative_error(*c) for c in cases]).T
    assert np.all(np.diff(eps) < 0)
    assert np.all(errs <= 1.5 * eps), (errs, eps)
    slope = np.polyfit(np.log(eps), np.log(errs), 1)[0]
    assert slope >= 0.9, slope  # order >= 1 in eps, less 0.1 for a fit where O(eps^2) terms still count


# ---------------------------------------------------------------- starts of the other engines
def test_exact_start_is_the_forced_orbit_and_is_periodic():
    spec = {"branch": "out", "root": "largest", "start": "exact"}
    root = forced_root(FIG12, spec, SAW)
    o = forced_orbit(FIG12, "lateral", 0.07, math.sqrt(2) / SAW.a, guess=root, stability=False)
    x0, v0 = orbit_initial_state(FIG12, spec, SAW)
    assert x0 == tuple(o.x0) and v0 == tuple(o.v0) and x0 == (0.0, 0.0)
    tr = simulate_scipy(FIG12, x0, v0, o.period, dt_out=o.period / 64, excitation=SAW, model="eq14", rtol=1e-12,
                  atol=1e-13)
    # one response period returns to the start: shooting tolerance 1e-11 times the orbit's
    # sensitivity (the stable orbit contracts nothing undamped: |Floquet| = 1)
    np.testing.assert_allclose(tr.state[-1], tr.state[0], atol=1e-8)
    # the series' own start is x = X(0) = 0, v = A0/a
    x_s, v_s = orbit_initial_state(FIG12, {**spec, "start": "sttt"}, SAW)
    np.testing.assert_allclose(v_s, root.A0 / root.a, rtol=1e-15)


def test_exact_start_with_damping_uses_general_shooting():
    # the near-linear root: light damping keeps a response of that size (the impact roots at this
    # Omega0 need more forcing than p0 = 0.07 to survive delta = 0.005: runs decay from them)
    damped = FIG12.replace(delta1=0.005, delta2=0.005)
    x0, v0 = orbit_initial_state(damped, {"branch": "out", "root": "smallest", "start": "exact"}, SAW)
    assert abs(x0[0]) + abs(x0[1]) > 1e-6  # a damped response is not odd: x(0) != 0
    period = 4 * SAW.a
    tr = simulate_scipy(damped, x0, v0, period, dt_out=period / 64, excitation=SAW, model="eq14", rtol=1e-12,
                        atol=1e-13)
    np.testing.assert_allclose(tr.state[-1], tr.state[0], atol=1e-8)  # y(4a) = y(0) to the shooting tolerance


def test_free_exact_start_is_the_free_orbit():
    from sloshval.theory.orbits.periodic import free_orbit
    from sloshval.theory.sttt.free import free_sttt

    spec = {"branch": "out", "amplitude": 0.9, "start": "exact"}
    x0, v0 = orbit_initial_state(FIG12, spec)
    s = free_sttt(FIG12, "out", amplitude=0.9, order=2)
    o = free_orbit(FIG12, "out", amplitude=float(s.amplitude[0]), stability=False)
    assert x0 == tuple(o.x0) and v0 == tuple(o.v0)


# ---------------------------------------------------------------- scenarios and the command line
@pytest.mark.parametrize("name", ["fig12a-lateral-sawtooth.toml", "fig12b-lateral-sawtooth.toml"])
def test_fig12_scenarios_run_the_sttt_engine(name):
    sc = load_scenario(os.path.join(SCENARIOS, name))
    assert sc.orbit == OrbitSpec(branch="out", root="largest", start="exact") and sc.x0 is None
    series = run_engine("sttt", sc)
    root = forced_root(sc.params, sc.orbit, sc.excitation)
    np.testing.assert_array_equal(series.state, root.trajectory(sc.t_end, sc.dt_out).state)
    x0, v0 = initial_state(sc)
    o = forced_orbit(sc.params, "lateral", 0.07, math.sqrt(2) / 0.8, guess=root, stability=False)
    assert x0 == tuple(o.x0) and v0 == tuple(o.v0)


def test_cli_run_fig12_with_the_sttt_engine(capsys):
    path = os.path.join(SCENARIOS, "fig12a-lateral-sawtooth.toml")
    assert main(["run", path, "--engine", "sttt", "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    root = forced_root(DimensionlessParams(beta=1.0, lam=0.5, mu=0.5, nu=0.5, n=2), {"branch": "out",
                       "root": "largest"}, SAW)
    # the first-order series peaks at tau = +-1: |x1hat| of the root
    assert obj["engines"]["sttt"]["max_abs_x1"] == pytest.approx(abs(root.amplitude[0]), rel=1e-12)


SCENARIO = {"name": "t", "params": {"nu": 0.5}, "excitation": {"kind": "sawtooth", "axis": "x", "p0": 0.07, "a": 0.8},
            "run": {"t_end": 1.0}}


@pytest.mark.parametrize("initial,match", [
    ({"orbit": {"branch": "out", "root": "big"}}, r"orbit: `root` must be \"largest\", \"smallest\".*got 'big'"),
    ({"orbit": {"branch": "out", "root": -1}}, r"orbit: `root` must be.*got -1"),
    ({"orbit": {"branch": "out", "start": "here"}}, r"orbit: `start` must be \"sttt\".*got 'here'"),
    ({"orbit": {"branch": "out", "start": "exact"}, "x": [0.0, 0.0], "v": [0.1, 0.0]},
     r"orbit\.start chooses the initial state; give it or `x` and `v`, not both"),
])
def test_scenario_orbit_keys_are_checked(initial, match):
    with pytest.raises(ValueError, match=match):
        scenario_from_dict({**SCENARIO, "initial": initial})
