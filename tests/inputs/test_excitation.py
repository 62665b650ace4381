"""Excitation profiles: the saw-tooth functions, each kind against its closed form, specs, bad input."""

import dataclasses
import math
import os

import numpy as np
import pytest

from sloshval.inputs.excitation.analytic import Chirp, Harmonic, Pulse, Random, Sawtooth
from sloshval.inputs.excitation.base import Excitation, NoExcitation, Sum, physical_force
from sloshval.inputs.excitation.kinds import KINDS, as_excitation, force_array
from sloshval.inputs.excitation.python import Python
from sloshval.inputs.excitation.spec import excitation_from_spec, kind_fields, parse_excitation
from sloshval.inputs.excitation.table import Table
from sloshval.model import sawtooth
from sloshval.model.params import DimensionlessParams

DATA = os.path.join(os.path.dirname(os.path.dirname(__file__)), "data")
FUNCS = os.path.join(DATA, "excitation_functions.py")


def write_csv(path, text):
    path.write_text(text)
    return str(path)


# ---------------------------------------------------------------- tau and e (Fig. 5)
def test_tau_matches_the_paper_definition():
    xi = np.array([-1.0, -0.5, 0.0, 0.3, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, -3.0, -2.0])
    expected = np.array([-1.0, -0.5, 0.0, 0.3, 1.0, 0.5, 0.0, -0.5, -1.0, 0.0, 1.0, 1.0, 0.0])
    # exact: on [-1, 1] tau returns xi itself; elsewhere one subtraction of small integers
    np.testing.assert_array_equal(sawtooth.tau(xi), expected)
    assert sawtooth.tau(0.3) == 0.3 and isinstance(sawtooth.tau(0.3), float)


def test_tau_is_odd_periodic_and_bounded_and_e_is_its_derivative():
    xi = np.linspace(-9.7, 9.7, 4001)
    tau = sawtooth.tau(xi)
    # period 4 and oddness hold to the rounding of xi + 4 (a few ulps of 10)
    np.testing.assert_allclose(sawtooth.tau(xi + 4.0), tau, rtol=0, atol=1e-14)
    np.testing.assert_allclose(sawtooth.tau(-xi), -tau, rtol=0, atol=1e-15)
    assert np.all(np.abs(tau) <= 1.0)
    e = sawtooth.e(xi)
    np.testing.assert_array_equal(e * e, 1.0)
    h = 1e-6
    away = np.abs(sawtooth.tau(xi)) < 1.0 - 10 * h  # not within 10 h of a corner
    fd = (sawtooth.tau(xi + h) - sawtooth.tau(xi - h)) / (2 * h)
    # tau is linear between corners: the central difference is exact up to rounding/h ~ 1e-10
    np.testing.assert_allclose(fd[away], e[away], rtol=0, atol=1e-8)
    assert sawtooth.e(1.0) == -1.0 and sawtooth.e(-1.0) == 1.0


# ---------------------------------------------------------------- each kind
T = np.linspace(-3.0, 40.0, 2001)


def test_registry_holds_every_kind_and_each_is_frozen():
    assert set(KINDS) == {"none", "harmonic", "sawtooth", "chirp", "pulse", "random", "table", "python"}
    h = Harmonic(axis="x", amplitude=1.0, omega=2.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        h.amplitude = 3.0
    for cls in KINDS.values():
        assert issubclass(cls, Excitation) and getattr(cls, "__final__", False)


def test_none():
    assert NoExcitation().force(3.0) == (0.0, 0.0)
    np.testing.assert_array_equal(NoExcitation().force_array(T), 0.0)
    assert NoExcitation().is_zero and as_excitation(None) == NoExcitation()


@pytest.mark.parametrize("axis", ["x", "y"])
def test_harmonic_closed_form(axis):
    h = Harmonic(axis=axis, amplitude=0.07, omega=1.3, phase=0.4)
    value = 0.07 * np.cos(1.3 * T + 0.4)
    got = h.force_array(T)
    col = 0 if axis == "x" else 1
    # same formula evaluated by numpy: equal to rounding
    np.testing.assert_allclose(got[:, col], value, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(got[:, 1 - col], 0.0)
    np.testing.assert_allclose([h.force(t) for t in T], got, rtol=0, atol=1e-15)


def test_sawtooth_is_p0_tau_of_t_over_a_with_period_4a():
    s = Sawtooth(axis="x", p0=0.07, a=2.5)
    got = s.force_array(T)[:, 0]
    np.testing.assert_allclose(got, 0.07 * sawtooth.tau(T / 2.5), rtol=0, atol=1e-16)
    # scalar fast path against the module function: rounding only
    np.testing.assert_allclose([s.force(t)[0] for t in T], got, rtol=0, atol=1e-16)
    np.testing.assert_allclose(s.force_array(T + 10.0)[:, 0], got, rtol=0, atol=1e-15)
    assert s.force(2.5) == (0.07, 0.0) and s.force(5.0)[0] == 0.0


def test_chirp_with_equal_frequencies_is_harmonic_and_sweeps_linearly():
    c = Chirp(axis="y", amplitude=0.3, omega_start=1.1, omega_end=1.1, duration=10.0, t_start=2.0, phase=0.2)
    h = Harmonic(axis="y", amplitude=0.3, omega=1.1, phase=0.2 - 1.1 * 2.0)
    # same phase written two ways: rounding of omega t at t ~ 40
    np.testing.assert_allclose(c.force_array(T), h.force_array(T), rtol=0, atol=1e-13)
    up = Chirp(axis="x", amplitude=1.0, omega_start=0.5, omega_end=2.0, duration=20.0, t_start=3.0)
    hstep = 1e-5
    psi = np.vectorize(up.psi)
    fd = (psi(T + hstep) - psi(T - hstep)) / (2 * hstep)
    near_break = (np.abs(T - 3.0) < 2 * hstep) | (np.abs(T - 23.0) < 2 * hstep)
    # psi is quadratic between the breaks: the central difference is exact up to rounding/h ~ 1e-10
    np.testing.assert_allclose(fd[~near_break], up.frequency(T)[~near_break], rtol=0, atol=1e-8)
    assert up.frequency(0.0) == 0.5 and up.frequency(13.0) == pytest.approx(1.25) and up.frequency(30.0) == 2.0
    for tb in (3.0, 23.0):  # no jump where the sweep starts and ends: |f(t+e) - f(t-e)| <= 2 e max|f'|
        eps = 1e-9
        assert abs(up.force(tb + eps)[0] - up.force(tb - eps)[0]) <= 2 * eps * 2.0 * 1.01
    np.testing.assert_allclose([up.force(t) for t in T], up.force_array(T), rtol=0, atol=1e-12)


def test_pulse_single_and_lane_change():
    p = Pulse(amplitude=2.0, duration=4.0, t_start=1.0)
    assert p.force(0.99) == (0.0, 0.0) and p.force(5.01) == (0.0, 0.0)
    assert p.force(3.0) == (pytest.approx(2.0, abs=1e-15), 0.0)  # peak at the middle
    t = np.linspace(0.0, 12.0, 120001)
    fx = p.force_array(t)[:, 0]
    # integral of sin^4(pi s) over [0, 1] is 3/8; the trapezoid rule on a periodic smooth
    # integrand is exact far beyond 1e-9
    assert np.trapezoid(fx, t) == pytest.approx(2.0 * 4.0 * 3 / 8, abs=1e-9)
    lc = Pulse(amplitude=2.0, duration=4.0, t_start=1.0, form="lane-change", gap=1.0)
    fl = lc.force_array(t)[:, 0]
    assert np.trapezoid(fl, t) == pytest.approx(0.0, abs=1e-9)  # opposite pulses: no net velocity change
    assert fl[np.searchsorted(t, 3.0)] == pytest.approx(2.0) and fl[np.searchsorted(t, 8.0)] == pytest.approx(-2.0)
    assert np.all(fl[(t > 5.0) & (t < 6.0)] == 0.0)  # the gap
    # smooth at the ends: slope of sin^4 vanishes, so |f(t0 + e)| <= amplitude (pi e/d)^4
    eps = 1e-3
    assert abs(p.force(1.0 + eps)[0]) <= 2.0 * (math.pi * eps / 4.0) ** 4 * 1.0001
    np.testing.assert_allclose([lc.force(x) for x in t[::997]], lc.force_array(t[::997]), rtol=0, atol=1e-15)


def test_random_is_reproducible_band_limited_and_has_its_rms():
    r = Random(axis="x", rms=0.05, omega_min=0.5, omega_max=2.0, seed=7)
    again = Random(axis="x", rms=0.05, omega_min=0.5, omega_max=2.0, seed=7)
    other = Random(axis="x", rms=0.05, omega_min=0.5, omega_max=2.0, seed=8)
    np.testing.assert_array_equal(r.force_array(T), again.force_array(T))
    assert np.max(np.abs(r.force_array(T) - other.force_array(T))) > 1e-3
    assert np.all((r.omegas >= 0.5) & (r.omegas <= 2.0))
    t = np.arange(0.0, 20000.0, 0.1)
    f = r.force_array(t)[:, 0]
    # mean square = rms^2 in the infinite-time limit; over [0, T] the cross terms of w_i, w_j
    # leave at most a^2 (1/|w_i - w_j| + 1/(w_i + w_j))/T each and the squares a^2/(2 w_i T):
    # for this seed that bound is about 4 % of rms^2, tight enough to catch a wrong amplitude
    a2 = 2 * 0.05**2 / r.count
    off = 1 - np.eye(r.count)
    dw = np.abs(r.omegas[:, None] - r.omegas[None, :]) + np.eye(r.count)
    sw = r.omegas[:, None] + r.omegas[None, :]
    T_len = t[-1]
    bound = (a2 * off * (1 / dw + 1 / sw)).sum() / T_len + a2 * np.sum(1 / (2 * r.omegas)) / T_len
    assert bound < 0.1 * 0.05**2
    assert abs(np.mean(f**2) - 0.05**2) <= bound
    np.testing.assert_allclose([r.force(x)[0] for x in T[::50]], r.force_array(T[::50])[:, 0], rtol=0, atol=1e-15)


def test_table_of_a_smooth_function_matches_the_same_function_given_as_python(tmp_path):
    h = 0.05
    t = np.arange(0.0, 30.0 + h / 2, h)
    rows = "\n".join(f"{x:.17g},{0.3 * math.sin(0.7 * x):.17g},{0.2 * math.cos(1.1 * x):.17g}" for x in t)
    path = write_csv(tmp_path / "rec.csv", "t,fx,fy\n" + rows + "\n")
    table = Table(path=path)
    py = Python(target=f"{FUNCS}:smooth")
    fine = np.linspace(0.0, 30.0, 30001)
    err = np.abs(table.force_array(fine) - py.force_array(fine))
    # linear interpolation error bound h^2/8 max|f''|: |f_x''| <= 0.3*0.7^2, |f_y''| <= 0.2*1.1^2
    assert np.max(err[:, 0]) <= h**2 / 8 * 0.3 * 0.7**2
    assert np.max(err[:, 1]) <= h**2 / 8 * 0.2 * 1.1**2
    assert table.span() == (0.0, pytest.approx(30.0))
    np.testing.assert_allclose([table.force(x) for x in fine[::37]], table.force_array(fine[::37]), rtol=0, atol=1e-15)


def test_table_in_physical_units_binds_to_the_rig(tmp_path):
    path = write_csv(tmp_path / "phys.csv", "t,fx,fy\n0,0,0\n1.0,0.981,-0.981\n2.0,0,0\n")
    table = Table(path=path, units="physical")
    assert not table.is_bound
    with pytest.raises(ValueError, match="physical units: bind it"):
        table.force(0.1)
    P = DimensionlessParams(theta0=0.1).to_physical()  # l = 0.5 m, g = 9.81
    bound = table.bind(P)
    w = math.sqrt(9.81 / 0.5)
    fx, fy = bound.force(1.0 * w)  # t = 1 s is t_bar = sqrt(g/l)
    # F_x/(g theta0) = 0.981/0.981 and F_y/g = -0.1, to rounding
    assert fx == pytest.approx(1.0, abs=1e-15) and fy == pytest.approx(-0.1, abs=1e-15)
    assert bound.span() == (0.0, pytest.approx(2.0 * w))
    assert Table(path=path).bind(P) == Table(path=path)  # dimensionless: bind is the identity
    with pytest.raises(ValueError, match="outside the recorded span"):
        bound.force(2.0 * w + 1e-3)


def test_python_kind_and_user_callables():
    py = Python(target=f"{FUNCS}:smooth")
    assert py.force(1.0) == (0.3 * math.sin(0.7), 0.2 * math.cos(1.1))
    user = as_excitation(lambda t: (t, 2 * t))
    assert user.kind == "python" and user.force(1.5) == (1.5, 3.0)


def test_sums_add_up_and_flatten():
    a = Harmonic(axis="x", amplitude=0.07, omega=1.3)
    b = Sawtooth(axis="x", p0=0.07, a=2.5)
    c = Harmonic(axis="y", amplitude=0.5, omega=2.0)
    s = a + b + c
    assert isinstance(s, Sum) and s.terms() == (a, b, c)
    np.testing.assert_allclose(s.force_array(T), a.force_array(T) + b.force_array(T) + c.force_array(T),
                               rtol=0, atol=1e-16)
    assert s.force(1.7) == pytest.approx(tuple(np.sum([e.force(1.7) for e in (a, b, c)], axis=0)), abs=1e-16)
    assert excitation_from_spec([a.to_spec(), b.to_spec(), c.to_spec()]) == s


def test_physical_force_and_force_array_helpers():
    P = DimensionlessParams(theta0=0.1).to_physical()
    h = Harmonic(axis="x", amplitude=0.5, omega=1.0)
    w = P.time_scale
    Fx, Fy = physical_force(h, P, 0.3)
    # F_x = g theta0 f_x(t sqrt(g/l)), rounding only
    assert Fx == pytest.approx(9.81 * 0.1 * 0.5 * math.cos(0.3 * w), abs=1e-15) and Fy == 0.0
    assert physical_force(None, P, 1.0) == (0.0, 0.0)
    np.testing.assert_array_equal(force_array(None, [0.0, 1.0]), 0.0)


# ---------------------------------------------------------------- specs
ROUND_TRIP = [
    NoExcitation(),
    Harmonic(axis="x", amplitude=0.07, omega=1.3, phase=-0.5),
    Sawtooth(axis="y", p0=-1e-3, a=2.5),
    Chirp(axis="x", amplitude=0.1, omega_start=2.0, omega_end=0.5, duration=30.0, t_start=1e3),
    Pulse(amplitude=-1.5, duration=8.0, t_start=2.0, form="lane-change", gap=1.0),
    Random(axis="y", rms=0.1, omega_min=0.0, omega_max=3.0, seed=11, count=16),
]


@pytest.mark.parametrize("exc", ROUND_TRIP, ids=lambda e: e.kind)
def test_one_line_spec_round_trips(exc):
    assert parse_excitation(exc.describe()) == exc
    assert excitation_from_spec(exc.to_spec()) == exc


def test_parse_excitation_grammar(tmp_path):
    s = parse_excitation("harmonic(axis=x, amplitude=0.07, omega=1.3) + sawtooth(axis=x, p0=0.07, a=2.5)")
    assert s == Harmonic("x", 0.07, 1.3) + Sawtooth("x", 0.07, 2.5)
    assert parse_excitation("  none ") == NoExcitation() and parse_excitation("none()") == NoExcitation()
    assert parse_excitation("harmonic(axis='y', amplitude=1e+2, omega=.5)") == Harmonic("y", 100.0, 0.5)
    folder = tmp_path / "a dir, with commas"
    folder.mkdir()
    path = write_csv(folder / "r.csv", "t,fx,fy\n0,1,2\n10,1,2\n")
    assert parse_excitation(f'table(path="{path}")').force(5.0) == (1.0, 2.0)
    # relative paths resolve against base_dir
    assert parse_excitation("table(path=r.csv)", base_dir=folder).path == str(folder / "r.csv")
    assert parse_excitation("python(target=excitation_functions.py:smooth)", base_dir=DATA,
                            allow_python=True).force(0.0) == (0.0, 0.2)


def test_kind_fields_lists_defaults():
    fields = {f.name: f for f in kind_fields("harmonic")}
    assert fields["phase"].default == 0.0 and not fields["phase"].required and fields["omega"].required
    assert [f.name for f in kind_fields("none")] == []


# ---------------------------------------------------------------- bad input
BAD_SPECS = [
    ("harmonik(axis=x, amplitude=1, omega=1)", r"unknown excitation kind 'harmonik'; did you mean 'harmonic'"),
    ("sawtoth(axis=x, p0=1, a=1)", r"did you mean 'sawtooth'"),
    ("harmonic(axis=x, amplitude=1)", r"`harmonic` needs field `omega`"),
    ("harmonic(axis=x, amplitude=1, omega=1, omga=2)", r"`harmonic` has no field `omga` \(did you mean `omega`\?\)"),
    ('harmonic(axis=x, amplitude="big", omega=1)', r"`harmonic.amplitude` must be a finite number, got 'big' \(str\)"),
    ("harmonic(axis=x, amplitude=nan, omega=1)", r"`harmonic.amplitude` must be a finite number, got nan"),
    ("harmonic(axis=x, amplitude=1, omega=inf)", r"`harmonic.omega` must be a finite number, got inf"),
    ("harmonic(axis=z, amplitude=1, omega=1)", r"`harmonic.axis` must be one of 'x', 'y', got 'z'"),
    ("harmonic(axis=1, amplitude=1, omega=1)", r"`harmonic.axis` must be a string, got 1 \(int\)"),
    ("harmonic(axis=x, amplitude=1, omega=-1)", r"`harmonic.omega` must be >= 0, got -1"),
    ("sawtooth(axis=x, p0=0.07, a=0)", r"`sawtooth.a` must be > 0, got 0"),
    ("chirp(axis=x, amplitude=1, omega_start=1, omega_end=2, duration=-5)", r"`chirp.duration` must be > 0"),
    ("pulse(amplitude=1, duration=2, form=swerve)", r"`pulse.form` must be one of 'single', 'lane-change'"),
    ("random(axis=x, rms=1, omega_min=2, omega_max=1, seed=0)", r"`random.omega_max` must be > `random.omega_min`"),
    ("random(axis=x, rms=1, omega_min=0, omega_max=1, seed=1.5)", r"`random.seed` must be an integer >= 0, got 1.5"),
    ("random(axis=x, rms=1, omega_min=0, omega_max=1, seed=0, count=0)", r"`random.count` must be an integer >= 1"),
    ("python(target=no_such_module_xyz:f)", r"module 'no_such_module_xyz' does not import"),
    ("python(target=math)", r"must read 'package.module:function'"),
    ("python(target=math:no_such_function)", r"module 'math' has no attribute 'no_such_function'"),
    (f"python(target={FUNCS}:one_number)", r"must return two numbers \(fx, fy\), got 0.0"),
    (f"python(target={FUNCS}:words)", r"must return two numbers \(fx, fy\), got \('a', 'b'\)"),
    (f"python(target={FUNCS}:raises)", r"failed at t_bar=0.0: RuntimeError: sensor offline"),
    (f"python(target={FUNCS}:not_finite)", r"returned non-finite \(inf, 0.0\)"),
    (f"python(target={FUNCS}:NOT_CALLABLE)", r"is not callable \(float\)"),
    ("table(path=/no/such/file.csv)", r"`table.path`: /no/such/file.csv: no such table"),
    ("table(path=x.csv, units=si)", r"`table.units` must be one of 'dimensionless', 'physical'"),
    ("harmonic(axis=x amplitude=1)", r"expected ',' or '\)' at column 17"),
    ("harmonic(axis=x, axis=y)", r"field `axis` given twice"),
    ("harmonic(axis=x, amplitude=1, omega=1) sawtooth", r"expected '\+' or the end at column 40"),
    ("harmonic(axis=", r"expected a value for `axis` at the end"),
    ("harmonic(axis=x) + ", r"expected an excitation kind at the end"),
    ("harmonic(axis=x, amplitude=1, omega=1)!", r"unexpected character '!' at column 39"),
    ("", r"excitation spec must be a non-empty string"),
]


@pytest.mark.parametrize("spec,match", BAD_SPECS)
def test_bad_excitation_specs(spec, match):
    with pytest.raises(ValueError, match=match):
        parse_excitation(spec, allow_python=True)


@pytest.mark.parametrize("spec", ["python(target=math:sqrt)", "harmonic(axis=x, amplitude=1, omega=1) + python(target=this:s)"])
def test_python_specs_need_the_opt_in(spec):
    with pytest.raises(ValueError, match=r"a `python` excitation imports and runs code.*--allow-python"):
        parse_excitation(spec)


BAD_TABLE_SPECS = [
    ({"axis": "x"}, r"an excitation table needs a `kind`"),
    ({"kind": 3}, r"excitation `kind` must be a string, got 3 \(int\)"),
    ({"kind": "harmonic", "axis": "x", "amplitude": True, "omega": 1.0}, r"must be a finite number, got True \(bool\)"),
    ([], r"an excitation list must have at least one entry"),
    ("harmonic", r"an excitation must be a table with a `kind`"),
]


@pytest.mark.parametrize("spec,match", BAD_TABLE_SPECS)
def test_bad_excitation_tables(spec, match):
    with pytest.raises(ValueError, match=match):
        excitation_from_spec(spec)


BAD_CSV = [
    ("time,fx,fy\n0,0,0\n1,0,0\n", r"bad.csv:1: the header must be `t,fx,fy`, got `time,fx,fy`"),
    ("t,fx\n0,0\n1,0\n", r"bad.csv:1: the header must be `t,fx,fy`"),
    ("t,fx,fy\n0,0,0\n1,0,0\n1,0,0\n", r"bad.csv:4: times must increase strictly, got t=1 after t=1.0"),
    ("t,fx,fy\n0,0,0\n2,0,0\n1,0,0\n", r"bad.csv:4: times must increase strictly"),
    ("t,fx,fy\n0,0,0\n1,abc,0\n", r"bad.csv:3: `fx` is not a number: 'abc'"),
    ("t,fx,fy\n0,0,0\n1,0,\n", r"bad.csv:3: `fy` is not a number: ''"),
    ("t,fx,fy\n0,0,0\n1,0,nan\n", r"bad.csv:3: `fy` must be finite, got 'nan'"),
    ("t,fx,fy\n0,0,0\n1,0,0,5\n", r"bad.csv:3: expected 3 cells \(t, fx, fy\), got 4"),
    ("t,fx,fy\n0,0,0\n", r"bad.csv: at least two data rows are needed"),
    ("", r"bad.csv:1: the file is empty"),
]


@pytest.mark.parametrize("text,match", BAD_CSV)
def test_bad_table_files_name_the_file_and_line(tmp_path, text, match):
    path = write_csv(tmp_path / "bad.csv", text)
    with pytest.raises(ValueError, match=match):
        Table(path=path)


def test_table_refuses_times_outside_its_span(tmp_path):
    table = Table(path=write_csv(tmp_path / "r.csv", "# a comment\nt,fx,fy\n\n0,0,0\n5,1,0\n"))
    assert table.force(2.5) == (0.5, 0.0)  # comments and blank lines are skipped
    with pytest.raises(ValueError, match=r"t_bar=5.5 lies outside the recorded span \[0.0, 5.0\]"):
        table.force(5.5)
    with pytest.raises(ValueError, match=r"outside the recorded span"):
        table.force_array([1.0, -0.5])
