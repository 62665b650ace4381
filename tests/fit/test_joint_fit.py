"""A joint fit: one parameter set fitted to several records, each made under its own excitation (the designer's
shake-table protocol), its per-record report, its refusals, [fit] records and the command line with several
--data."""

import json
import os

import numpy as np
import pytest

from sloshval.core.errors import InputError
from sloshval.fitting import fit, load_fit_scenario
from sloshval.fitting.core import _resolve
from sloshval.fitting.data import Record, write_record
from sloshval.fitting.synth import synthetic_record
from sloshval.inputs.scenario import scenario_from_dict
from tests.conftest import ROOT, SCENARIOS

DATA = os.path.join(ROOT, "models", "data")
JOINT = os.path.join(SCENARIOS, "liquid-fit-table-joint.toml")

TRUTH = {"beta": 1.0, "lam": 0.5, "mu": 0.5, "nu": 0.5, "n": 6, "delta1": 0.05, "delta2": 0.02, "theta0": 0.1}
#: the two records' lateral saw-tooth forcing (near the first mode, as the fit case forced-sawtooth): two amplitudes
AMPLITUDES = (0.35, 0.25)


def _spec(p0: float) -> str:
    return f"sawtooth(axis=x, p0={p0}, a=3.5)"


def _scenario(p0: float, **params):
    return scenario_from_dict({"name": "joint", "params": {**TRUTH, **params},
                               "initial": {"x": [0.0, 0.0], "v": [0.1, 0.0]},
                               "excitation": {"kind": "sawtooth", "axis": "x", "p0": p0, "a": 3.5},
                               "run": {"t_end": 25.0, "dt_out": 0.05, "scipy_inertia": "parallelogram"}})


_RECORDS = {}


def _records():
    """Two records of the truth at the two amplitudes, made by the parallelogram MuJoCo rig at a 0.1 ms timestep
    (its connect constraint and RK4: not the scipy equations that fit them), sampled irregularly, with seeded
    noise of 0.02 on x1 and x2."""
    if AMPLITUDES[0] not in _RECORDS:
        for k, p0 in enumerate(AMPLITUDES):
            _RECORDS[p0] = synthetic_record(_scenario(p0), {"x1": 0.02, "x2": 0.02}, seed=11 + k, t_end=25.0,
                                            dt=0.1, engine="mujoco", timestep=1e-4, jitter=0.5)
    return [_RECORDS[p0] for p0 in AMPLITUDES]


def test_a_joint_fit_of_two_amplitudes_recovers_the_parameters():
    recs = _records()
    start = _scenario(AMPLITUDES[0], beta=1.3, delta1=0.06)
    # rtol 1e-7: the engine's error moves the estimates by 3e-4 of their standard errors (the fit's accuracy
    # check), and a Jacobian column by ~1e-3 relative (rtol over the 1e-4 finite-difference step)
    res = fit(start, [(recs[0], None), (recs[1], _spec(AMPLITUDES[1]))], ["beta", "delta1"], engine="scipy",
              starts=1, rtol=1e-7)
    for name in ("beta", "delta1"):
        # the estimate of a model that fits is unbiased to first order with the reported standard error (the
        # record's engine error, ~1e-7, is far under its 0.02 noise): a Gaussian estimate lies within 3 of its
        # standard errors of the truth but for 0.27 % of the noise seeds
        assert abs(res.estimates[name] - TRUTH[name]) < 3 * res.stderr[name], (name, res.estimates, res.stderr)
    assert res.info["fits"], res.info["goodness_of_fit"]["reason"]
    assert res.info["residuals"] == sum(2 * len(r) for r in recs)  # the residuals of both records, both signals
    d = json.loads(json.dumps(res.to_dict()))
    assert [r["excitation"] for r in d["records"]] == [f"sawtooth(axis=x, p0={p0}, a=3.5)" for p0 in AMPLITUDES]
    for rec in d["records"]:
        # each record's chi2 is 1 within its sampling scatter (sqrt(2/250) = 0.09 for 250 samples): 0.6-1.6
        assert set(rec["chi2"]) == {"x1", "x2"} and all(0.6 < v < 1.6 for v in rec["chi2"].values())
        assert set(rec["residual_structure"]) == {"x1", "x2"}
    # the pooled chi2 is the records' chi2 counted by their samples, and the pooled structure's chi2 is the same
    # (rel 1e-12: the same sums of squares added in another order)
    n = [len(r) for r in recs]
    for s in ("x1", "x2"):
        want = sum(k * r["chi2"][s] for k, r in zip(n, d["records"])) / sum(n)
        assert d["goodness_of_fit"]["chi2"][s] == pytest.approx(want, rel=1e-12)
        assert d["residual_structure"][s]["chi2"] == pytest.approx(want, rel=1e-12)
        assert sum(b["samples"] for b in d["residual_structure"][s]["phase"]) == sum(n)


def test_a_record_under_the_wrong_excitation_is_a_misfit_of_that_record():
    # the second record paired with the first's excitation: the model cannot fit it, and the verdict says which
    recs = _records()
    res = fit(_scenario(AMPLITUDES[0]), recs, ["delta1"], engine="scipy", starts=1, excitations=[None, None],
              rtol=1e-7)
    first, second = res.records
    assert second.goodness_of_fit["chi2"]["x1"] > 2.0 and not res.info["fits"]
    assert "record 2 (x1" in res.info["goodness_of_fit"]["reason"]
    assert first.goodness_of_fit["chi2"]["x1"] < second.goodness_of_fit["chi2"]["x1"]
    assert all(v == "not identifiable" for v in res.identifiability.values())


SHORT = {"name": "short", "params": {"beta": 1.0, "lam": 0.5, "mu": 0.5, "nu": 1.0, "n": 6, "delta1": 0.05,
                                     "delta2": 0.02, "theta0": 0.1},
         "initial": {"x": [1.3, 0.0], "v": [0.0, 0.0]}, "run": {"t_end": 20.0, "dt_out": 0.05}}


def _short():
    sc = scenario_from_dict(SHORT)
    if "short" not in _RECORDS:
        _RECORDS["short"] = synthetic_record(sc, {"x1": 0.02, "x2": 0.01}, t_end=20.0, dt=0.1, seed=3,
                                             engine="scipy-eq14")
    return sc, _RECORDS["short"]


def test_a_joint_fit_of_one_record_is_the_single_fit():
    sc, rec = _short()
    start = sc.replace(params=sc.params.replace(delta1=0.08))
    one = fit(start, rec, ["delta1"], engine="scipy-eq14", starts=1, rtol=1e-6)
    joint = fit(start, [(rec, sc.excitation)], ["delta1"], engine="scipy-eq14", starts=1, rtol=1e-6)
    assert joint.estimates == one.estimates and joint.stderr == one.stderr  # the same numbers, exactly
    assert joint.info["engine_runs"] == one.info["engine_runs"]
    assert joint.info["goodness_of_fit"] == one.info["goodness_of_fit"]
    d = one.to_dict()
    assert len(d["records"]) == 1 and d["records"][0]["chi2"] == d["goodness_of_fit"]["chi2"]
    assert d["records"][0]["residual_structure"] == d["residual_structure"]


def test_refusals_are_one_line():
    sc, rec = _short()
    liquid_sc = load_fit_scenario(JOINT)[0]
    phys = Record(t=rec.t, signals={"x1": rec.signals["x1"]}, units="physical")
    cases = [
        (lambda: fit(sc, [], ["beta"]), r"--data: the list of records is empty"),
        (lambda: fit(sc, [rec, phys], ["beta"]), r"record 2: a plain record in physical units, but record 1 is a "
                                                 r"plain record in dimensionless units; the records of one fit must"),
        (lambda: fit(liquid_sc, [os.path.join(DATA, "liquid-table-force.csv"), os.path.join(DATA, "fit-free-decay.csv")],
                     ["delta1"]), r"fit-free-decay\.csv: a plain record in dimensionless units, but .*"
                                  r"liquid-table-force\.csv is a liquid engine's record"),
        (lambda: fit(sc, [(rec, "harmonic(axis=x, amplitud=0.1, omega=1)")], ["beta"]),
         r"the excitation of record 1 \(harmonic\(axis=x, amplitud=0\.1, omega=1\)\): `harmonic` has no field "
         r"`amplitud`"),
        (lambda: fit(sc, [(rec, None, None)], ["beta"]), r"data\[0\]: an item of a list of records is a record or a pair"),
        (lambda: fit(sc, None, ["beta"]), r"--data: no record is given"),
        (lambda: fit(sc, [rec, rec], ["beta"], excitations=[None]), r"`excitations` has 1 entries and `data` 2 "
                                                                    r"records"),
    ]
    for call, message in cases:
        with pytest.raises(InputError, match=message) as info:
            call()
        assert "\n" not in str(info.value)


def test_a_record_on_a_shake_table_takes_its_excitation_in_the_scenarios_units():
    # the spec grammar says units=physical (X in m at t in s, as the scenario's [excitation]); without it the
    # shake table refuses the excitation, naming the record
    table = os.path.join(DATA, "liquid-table-force-3mm.csv")
    spec = "harmonic(axis=x, amplitude=0.003, omega=2.2003, phase=-1.5707963267948966, units=physical)"
    bounds = {"delta1": (1e-4, 0.5)}
    setup = _resolve(JOINT, [(table, spec)], ["delta1"], None, None, bounds, None, None, None, None, None, None)
    (part,) = setup.parts
    sc = load_fit_scenario(JOINT)[0]
    want = sc.with_excitation(spec).excitation
    assert part.scenario.excitation == want and part.scenario.excitation.is_bound
    t = np.linspace(0.0, 5.0, 11) * sc.physical.time_scale
    # the same table motion as the scenario's own at 3/5 of its amplitude
    np.testing.assert_allclose(want.force_array(t), sc.excitation.force_array(t) * 0.6, rtol=1e-12, atol=1e-15)
    with pytest.raises(InputError, match=r"the excitation of .*liquid-table-force-3mm\.csv \(harmonic\(axis=x, "
                                         r"amplitude=0\.003, omega=2\.2003\)\): \[excitation\] on a shake table is "
                                         r"the table's displacement X\(t\) in metres") as info:
        _resolve(JOINT, [(table, "harmonic(axis=x, amplitude=0.003, omega=2.2003)")], ["delta1"], None, None,
                 bounds, None, None, None, None, None, None)
    assert "\n" not in str(info.value)


def test_the_shipped_joint_scenario_lists_its_four_records():
    sc, spec = load_fit_scenario(JOINT)
    assert [os.path.basename(path) for path, _ in spec.records] == [
        "liquid-table-force-3mm.csv", "liquid-table-force.csv", "liquid-table-force-8mm.csv",
        "liquid-table-force-0.9w.csv"]
    amp = [e.profile.amplitude for _, e in spec.records]
    omega = [e.profile.omega for _, e in spec.records]
    assert amp == [0.003, 0.005, 0.008, 0.005] and omega == [2.2003, 2.2003, 2.2003, 1.98027]
    assert "mu" not in spec.fit and set(spec.fit) == {"theta0", "beta", "delta1", "n"}
    # the record made under the scenario's own excitation is the single-record protocol's, byte for byte
    assert spec.records[1][1].bind(sc.physical) == sc.excitation
    # the records' prescribed X is the table motion of each excitation: 10 significant digits written of t (up to
    # 30 s: 5e-9 s, which moves X by up to A omega 5e-9) and of X (5e-10 A)
    for path, exc in spec.records:
        t, X = np.loadtxt(path, delimiter=",", skiprows=2, usecols=(0, 1), unpack=True)  # a comment, the header
        A, omega = exc.profile.amplitude, exc.profile.omega
        np.testing.assert_allclose(X, A * np.sin(omega * t), rtol=0, atol=A * (omega * 5e-9 + 5e-10))


BAD_RECORDS = [
    ('records = "a.csv"', r"\[fit\] records must be a non-empty list of tables"),
    ("records = []", r"\[fit\] records must be a non-empty list of tables"),
    ('records = [{file = "a.csv"}]', r"\[fit\] records\[0\]: unknown key `file`; allowed: data, excitation"),
    ("records = [{excitation = 'harmonic(amplitude=1, omega=1)'}]", r"\[fit\] records\[0\]\.data must be the "
                                                                   r"record's file"),
    ('records = [{data = "a.csv"}, {data = "nowhere.csv"}]', r"\[fit\] records\[1\]\.data = 'nowhere\.csv': no "
                                                              r"such file"),
    ('records = [{data = "a.csv", excitation = "harmonic(amplitude=1"}]', r"\[fit\] records\[0\]\.excitation: "
                                                                          r"excitation spec"),
    ('records = [{data = "a.csv", excitation = 3}]', r"\[fit\] records\[0\]\.excitation: must be a one-line "
                                                     r"excitation spec"),
]


def _toml(tmp_path, fit_lines: str) -> str:
    sc, rec = _short()
    write_record(rec, str(tmp_path / "a.csv"))
    text = ('name = "short"\n[params]\nbeta = 1.0\nlam = 0.5\nmu = 0.5\nnu = 1.0\nn = 6\ndelta1 = 0.05\n'
            'delta2 = 0.02\ntheta0 = 0.1\n[initial]\nx = [1.3, 0.0]\nv = [0.0, 0.0]\n[run]\nt_end = 20.0\n'
            f'dt_out = 0.05\n[fit]\nfit = ["delta1"]\n{fit_lines}\n')
    path = tmp_path / "s.toml"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("line, message", BAD_RECORDS)
def test_bad_fit_records_name_the_key(tmp_path, line, message):
    path = _toml(tmp_path, line)
    with pytest.raises(InputError, match=message) as info:
        load_fit_scenario(path)
    assert "\n" not in str(info.value) and str(info.value).startswith(path)


def test_the_cli_fits_two_records_paired_with_their_excitations(cli, tmp_path):
    recs = _records()
    paths = []
    for k, rec in enumerate(recs):
        paths.append(str(tmp_path / f"r{k}.csv"))
        write_record(rec, paths[-1])
    scen = tmp_path / "joint.toml"
    scen.write_text('name = "joint"\n[params]\n' + "".join(f"{k} = {v}\n" for k, v in TRUTH.items())
                    + '[initial]\nx = [0.0, 0.0]\nv = [0.1, 0.0]\n[excitation]\nkind = "none"\n'
                    '[run]\nt_end = 25.0\ndt_out = 0.05\nscipy_inertia = "parallelogram"\n[fit]\nrtol = 1e-7\n')
    args = ["fit", str(scen), "--data", paths[0], "--data", paths[1], "--excitation", _spec(AMPLITUDES[0]),
            "--excitation", _spec(AMPLITUDES[1]), "--fit", "delta1", "--starts", "1"]
    code, out, err = cli(*args, "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["data"] == paths and [r["data"] for r in d["records"]] == paths
    assert d["fits"] and abs(d["estimates"]["delta1"] - TRUTH["delta1"]) < 3 * d["stderr"]["delta1"]  # as above
    # the count of --excitation must match --data's: one line naming both counts, nothing fitted
    code, out, err = cli(*args[:-4], "--excitation", _spec(0.3), "--json")
    assert code != 0 and "--excitation is given 3 time(s) and --data 2 time(s)" in err
    code, out, err = cli("fit", str(scen), "--excitation", _spec(0.3), "--fit", "delta1")
    assert code != 0 and "without --data" in err and len(err.strip().splitlines()) == 1
    # the same records from [fit] records, relative to the scenario file's folder
    with open(scen, "a") as fh:
        entries = ", ".join(f'{{data = "r{k}.csv", excitation = "{_spec(p0)}"}}' for k, p0 in enumerate(AMPLITUDES))
        fh.write(f"records = [{entries}]\n")  # into the [fit] table, the file's last
    code, out2, err = cli("fit", str(scen), "--fit", "delta1", "--starts", "1", "--json", "--report",
                          str(tmp_path / "rep"))
    assert code == 0, err
    assert json.loads(out2)["estimates"] == d["estimates"]
    text = (tmp_path / "rep" / "fit.md").read_text()
    assert "## Records" in text and text.count("## Where the model misses: record") == 2
    assert (tmp_path / "rep" / "fit.png").is_file()
