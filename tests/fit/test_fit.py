"""`sloshval fit`: the record reader's refusals, the fit's statistics and verdicts, the command line."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from sloshval.fitting import fit, load_fit_scenario, read_record
from sloshval.fitting import model as fit_model
from sloshval.fitting.data import Record, noise_level, write_record
from sloshval.fitting.synth import synthetic_record
from sloshval.inputs.scenario import scenario_from_dict

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCENARIO = os.path.join(ROOT, "models", "scenarios", "fit-free-decay.toml")
RECORD = os.path.join(ROOT, "models", "data", "fit-free-decay.csv")


def _write(tmp_path, text, name="rec.csv"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


GOOD = "t,x1,x2\n0,1,0\n0.1,0.9,0.1\n0.2,0.8,0.2\n"

BAD_RECORDS = [
    ("t,x1,x2\n0,1,0\n0.1,0.9,0.1\n0.1,0.8,0.2\n", r"rec\.csv: row 4, column 't': t = 0\.1 does not increase"),
    ("t,x1,x2\n0,1,0\n0.1,nan,0.1\n0.2,0.8,0.2\n", r"rec\.csv: row 3, column 'x1': value is 'nan'"),
    ("t,x1,x2\n0,1,0\n0.1,0.9,\n0.2,0.8,0.2\n", r"rec\.csv: row 3, column 'x2': '' is not a number"),
    ("t,x1,psi\n0,1,0\n0.1,0.9,0.1\n0.2,0.8,0.2\n", r"rec\.csv: row 1, column 3: unknown column 'psi'"),
    ("x1,x2\n1,0\n0.9,0.1\n0.8,0.2\n", r"rec\.csv: row 1: no `t` column"),
    ("t,x1,x1\n0,1,0\n0.1,0.9,0.1\n0.2,0.8,0.2\n", r"rec\.csv: row 1, column 3: column 'x1' appears twice"),
    ("t,x1\n0,1\n0.1,0.9,3\n0.2,0.8\n", r"rec\.csv: row 3: 3 fields, the header has 2"),
    ("t,x1\n0,1\n0.1,abc\n0.2,0.8\n", r"rec\.csv: row 3, column 'x1': 'abc' is not a number"),
    ("t\n0\n0.1\n0.2\n", r"rec\.csv: the record has no observed signal"),
    ("", r"rec\.csv: the file is empty"),
]


@pytest.mark.parametrize("text, message", BAD_RECORDS)
def test_bad_records_are_refused_naming_file_row_and_column(tmp_path, text, message):
    with pytest.raises(ValueError, match=message):
        read_record(_write(tmp_path, text))


def test_reader_keeps_columns_rows_and_units(tmp_path):
    rec = read_record(_write(tmp_path, "# a comment\n" + GOOD), units="physical")
    assert rec.names == ("x1", "x2") and rec.units == "physical"
    np.testing.assert_array_equal(rec.t, [0, 0.1, 0.2])
    np.testing.assert_array_equal(rec.rows, [3, 4, 5])  # file lines: the comment is line 1
    with pytest.raises(ValueError, match=r"--units must be one of dimensionless, physical, got 'si'"):
        read_record(_write(tmp_path, GOOD), units="si")
    with pytest.raises(ValueError, match="no such data file"):
        read_record(str(tmp_path / "missing.csv"))


def test_write_then_read_is_exact(tmp_path):
    rec = Record(t=[0.0, 0.1, 0.25], signals={"x_tank": [1e-3, 2.5e-3, -1 / 3]}, units="physical")
    path = str(tmp_path / "r.csv")
    write_record(rec, path)
    back = read_record(path, units="physical")
    np.testing.assert_array_equal(back.signals["x_tank"], rec.signals["x_tank"])


def test_noise_level_of_white_noise_on_a_smooth_irregular_signal():
    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0, 30, 3000))
    y = np.sin(t) + rng.normal(0, 0.01, t.size)
    # the estimator's own scatter for 3000 samples is ~2 % (median of |d|), the sine's curvature
    # adds (dt^2/8)|y''| ~ 1e-5: 5 % covers both
    assert noise_level(t, y) == pytest.approx(0.01, rel=0.05)


SHORT = {"name": "short", "params": {"beta": 1.0, "lam": 0.5, "mu": 0.5, "nu": 1.0, "n": 6, "delta1": 0.05,
                                     "delta2": 0.02, "theta0": 0.1},
         "initial": {"x": [1.3, 0.0], "v": [0.0, 0.0]}, "run": {"t_end": 20.0, "dt_out": 0.05}}


_RECORDS = {}


def _short_record(seed=0, t_end=20.0, engine="scipy-eq14", signals=None, **kw):
    sc = scenario_from_dict(SHORT)
    signals = signals or {"x1": 0.02, "x2": 0.01}
    key = (seed, t_end, engine, tuple(signals.items()), tuple(sorted(kw.items())))
    if key not in _RECORDS:
        _RECORDS[key] = synthetic_record(sc, signals, t_end=t_end, dt=0.1, seed=seed, engine=engine, **kw)
    return sc, _RECORDS[key]


def test_a_record_shorter_than_the_slowest_period_is_refused(tmp_path):
    sc, rec = _short_record(t_end=5.0)
    path = str(tmp_path / "short.csv")
    write_record(rec, path)
    with pytest.raises(ValueError, match=r"short\.csv: row 52, column 't': the record spans 5 t_bar, shorter than "
                                         r"one period of the slowest linear mode \(8\.2\d+ t_bar\)"):
        fit(sc, path, ["beta"])


BAD_CALLS = [
    (dict(fit=["gamma"]), r"--fit: 'gamma' is not a parameter that can be fitted; allowed: n, beta"),
    (dict(fit=["betta"]), r"did you mean `beta`"),
    (dict(fit=["beta", "b"]), r"--fit mixes physical \(b\) and dimensionless \(beta\)"),
    (dict(fit=["beta"], bounds=["beta=2:3"]), r"--bounds beta=2:3 excludes the start beta = 1\.0"),
    (dict(fit=["beta"], bounds=["delta1=0:1"]), r"'delta1' is not among the fitted parameters"),
    (dict(fit=["beta"], bounds=["beta=1"]), r"--bounds must be NAME=LO:HI, got 'beta=1'"),
    (dict(fit=["mu"], bounds=["mu=0.1:1.5"]), r"bounds of mu = \[0\.1, 1\.5\] leave the model's domain at mu = 1\.5"),
    (dict(fit=["beta"], engine="sttt"), r"--engine 'sttt' cannot fit a record \(engines that can: scipy, "
                                        r"scipy-eq14, mujoco-tree, mujoco"),
    (dict(fit=["beta"], n_range="5:7"), r"--n-range is given but `n` is not among --fit"),
    (dict(fit=["beta", "n"], n_range="7:5"), r"--n-range must be LO:HI with 1 <= LO <= HI <= 30"),
    (dict(fit=["beta"], starts=0), r"--starts must be an integer in \[1, 1000\] \(each start is a whole fit\), got 0"),
]


@pytest.mark.parametrize("kwargs, message", BAD_CALLS)
def test_bad_fit_calls_get_a_one_line_error(kwargs, message):
    sc, rec = _short_record()
    with pytest.raises(ValueError, match=message) as info:
        fit(sc, rec, **kwargs)
    assert "\n" not in str(info.value)


def test_fit_recovers_parameters_inside_intervals_and_reports_everything():
    # a record of the linearised eq. (14) (scipy-eq14, DOP853 at rtol 1e-11) fitted with the same
    # equations: this checks the machinery (statistics, verdicts), the cases check it without the
    # inverse crime
    sc, rec = _short_record(seed=4)
    start = sc.replace(params=sc.params.replace(beta=1.5, delta1=0.08))
    res = fit(start, rec, ["beta", "delta1"], engine="scipy-eq14", starts=2, seed=1)
    for name, truth in (("beta", 1.0), ("delta1", 0.05)):
        lo, hi = res.intervals[name]
        assert lo < truth < hi, (name, res.intervals[name])
        assert res.identifiability[name] == "identified"
        # the interval is the t quantile times the standard error (t(0.975, ~400) = 1.966)
        assert (hi - lo) / 2 == pytest.approx(1.966 * res.stderr[name], rel=1e-3)
    assert set(res.correlation) == {"beta", "delta1"}
    assert res.correlation["beta"]["beta"] == pytest.approx(1.0)
    assert len(res.singular_values) == 2 and res.singular_values[0] >= res.singular_values[1] > 0
    # the residual RMS agrees with the injected noise (0.02, 0.01) to its sampling scatter (~1/sqrt(200))
    assert res.residual_rms["x1"] == pytest.approx(0.02, rel=0.15)
    assert res.residual_rms["x2"] == pytest.approx(0.01, rel=0.15)
    d = json.loads(json.dumps(res.to_dict()))
    for key in ("estimates", "stderr", "intervals", "identifiability", "n", "n_profile", "correlation",
                "singular_values", "residual_rms", "engine"):
        assert key in d, key
    assert d["engine"] == "scipy-eq14" and d["n"] == 6
    assert res.trajectory.t[-1] == pytest.approx(rec.t[-1], abs=0.05)
    # the fit's own accuracy check: the optimum again at a hundredth of the rtol
    acc = d["accuracy"]
    assert acc["check_rtol"] == pytest.approx(acc["rtol"] / 100) and acc["met"]
    assert set(acc["shift_over_stderr"]) == {"beta", "delta1"}


def test_b_and_theta0_are_seen_only_through_b_over_theta0_to_the_2n_minus_1():
    # with p = 0 the wall force b (theta/theta0)^(2n-1) depends on b and theta0 only through
    # b/theta0^(2n-1): asked for both, the fit must say so and give that combination
    sc, rec = _short_record(seed=2, signals={"theta": 0.002, "x_tank": 0.001}, units="physical")
    res = fit(sc, rec, ["b", "theta0"], engine="scipy-eq14", starts=1, growing=False)
    assert res.identifiability == {"b": "not identifiable", "theta0": "not identifiable"}
    assert abs(res.correlation["b"]["theta0"]) > 0.999
    sv = res.singular_values
    assert sv[1] / sv[0] < 1e-3  # NULL_RATIO: far below what any resolved direction shows
    (label, combo), = res.info["combinations"].items()
    # exponent measured from the Jacobian's null direction: 2n - 1 = 11 to the finite-difference accuracy
    assert combo["exponent_measured"] == pytest.approx(-11.0, rel=1e-3), label
    assert combo["exponent"] == -11.0 and label == "b*theta0^(-11)"
    true = sc.physical.b / sc.physical.theta0 ** 11
    lo, hi = combo["interval"]
    assert lo < true < hi and (hi - lo) / true < 0.1
    assert "only together with theta0" in res.reasons["b"] and "combination" in res.reasons["b"]


def test_shipped_scenario_and_record_read(tmp_path):
    sc, spec = load_fit_scenario(SCENARIO)
    assert spec.fit == () and sc.params.beta == 2.0  # an ordinary scenario: `sloshval run` takes it too
    # a [fit] table gives the defaults that the command line overrides
    path = tmp_path / "with-fit.toml"
    path.write_text(open(SCENARIO).read() + '\n[fit]\nfit = ["beta", "n"]\nn_range = [5, 7]\nstarts = 2\n')
    _, spec = load_fit_scenario(str(path))
    assert spec.fit == ("beta", "n") and spec.n_range == (5, 7) and spec.starts == 2
    path.write_text(open(SCENARIO).read() + '\n[fit]\nfits = ["beta"]\n')
    with pytest.raises(ValueError, match=r"\[fit\]: unknown key `fits`"):
        load_fit_scenario(str(path))
    rec = read_record(RECORD)
    assert rec.names == ("x1", "x2") and len(rec) > 200
    assert np.all(np.diff(np.diff(rec.t)) != 0)  # irregular sampling


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "sloshval", "fit", *args], capture_output=True, text=True,
                          cwd=ROOT)


def test_cli_errors_are_one_line():
    r = _cli(SCENARIO, "--data", RECORD, "--fit", "beta,gamma")
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.strip().count("\n") == 0
    assert "sloshval fit: error: --fit: 'gamma' is not a parameter that can be fitted" in r.stderr
    r = _cli(SCENARIO, "--data", RECORD, "--fit", "beta", "--engine", "sttt")
    assert r.returncode == 2 and "cannot fit a record" in r.stderr and r.stderr.strip().count("\n") == 0


def test_cli_json_and_report(tmp_path):
    out = tmp_path / "rep"
    r = _cli(SCENARIO, "--data", RECORD, "--fit", "beta,delta1", "--starts", "1", "--json", "--report", str(out))
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert set(d["estimates"]) == {"beta", "delta1"} and d["engine"] == "scipy"
    for name in ("beta", "delta1"):
        lo, hi = d["intervals"][name]
        assert lo <= d["estimates"][name] <= hi
    assert sorted(os.listdir(out)) == ["correlation.png", "fit.json", "fit.md", "fit.png"]
    assert json.loads((out / "fit.json").read_text())["estimates"] == d["estimates"]
    assert "| x1 |" in (out / "fit.md").read_text()


def test_fit_cases_hold_verdicts_and_coverage_as_named_checks():
    # the validation cases' checks fail on a wrong verdict or a short share of seeds, and every
    # regime's tolerance is the joint ellipsoid or the binomial coverage bound it states
    from sloshval.validation.cases import fit_cases as fc
    from sloshval.validation.cases import get_case

    ok = fc._verdict_check("c", "identified", "identified", "why")
    weak = fc._verdict_check("c", "weakly identified", "identified", "why")
    none = fc._verdict_check("beta", "not identifiable", "not identifiable", "why")
    wrong = fc._verdict_check("beta", "identified", "not identifiable", "why")
    assert ok.holds() and not weak.holds() and none.holds() and not wrong.holds()
    assert not fc._verdict_check("c", None, "identified", "why").holds()  # a missing verdict never holds
    assert fc._verdict_check("c", None, "identified", "why", share=1.0).holds()
    assert not fc._verdict_check("c", None, "identified", "why", share=0.95).holds()
    assert fc.COVERAGE_MIN == 0.8  # 16 of 20 seeds: P(< 16 covered at a true 95 %) = 0.3 %
    assert get_case("fit.impacting-free-decay").tolerance == pytest.approx(11.3449, abs=1e-4)  # chi2_3(0.99)
    assert get_case("fit.non-impacting").tolerance == pytest.approx(6.6349, abs=1e-4)  # chi2_1(0.99)
    assert get_case("fit.physical-x-tank.coverage").tolerance == pytest.approx(0.15)


def test_residual_cache_keeps_a_cached_column_its_batch_evicts(monkeypatch):
    """A column already cached is not run again; storing the batch's new columns may evict it (the
    cache holds RECENT vectors) before it is copied into the result: the result must still hold
    it, and every column must equal the model's value (here a cache of 2 and a batch of 3)."""
    class Counting:
        tbar = np.arange(3.0)
        runs = 0

        def evaluate(self, vectors, m, n):
            self.runs += len(vectors)
            return [{"x1": np.full(m, float(v[0])) * n} for v in vectors]

    class Rec:
        names = ("x1",)

    monkeypatch.setattr(fit_model, "RECENT", 2)
    model = Counting()
    res = fit_model.Residuals(model, Rec(), {"x1": 1.0}, np.zeros(3), np.ones(1))
    resid = res.at(3, 2)
    first = resid(np.array([[1.0]]))
    assert model.runs == 1 and np.array_equal(first[:, 0], np.full(3, 2.0))
    out = resid(np.array([[1.0, 2.0, 3.0]]))  # 1.0 cached; 2.0 and 3.0 new: storing them evicts 1.0
    assert model.runs == 3  # the cached column was not run again
    assert np.array_equal(out, np.array([[2.0, 4.0, 6.0]] * 3))
    again = resid(np.array([[5.0, 5.0]]))  # one column twice: run once
    assert model.runs == 4 and np.array_equal(again, np.full((3, 2), 10.0))
