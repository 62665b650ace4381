"""`sloshval fit` on the liquid engine's SI record: reading it through the tank, the refusals, the residual's
structure, the shipped records' reproducibility and the prediction's error measure."""

import json
import math
import os

import numpy as np
import pytest

from sloshval.core.errors import InputError
from sloshval.engines.liquid.record import LiquidRecord
from sloshval.fitting import load_fit_scenario
from sloshval.fitting.data import Record
from sloshval.fitting.liquid import is_liquid_record, liquid_csv, measured_columns, read_liquid_record
from sloshval.fitting.predict import prediction_errors
from sloshval.fitting.verdict import residual_structure
from tests.conftest import ROOT, SCENARIOS

DATA = os.path.join(ROOT, "models", "data")
DECAY = os.path.join(SCENARIOS, "liquid-fit-rods-decay.toml")
DECAY_CSV = os.path.join(DATA, "liquid-rods-decay.csv")


def _scenario():
    return load_fit_scenario(DECAY)[0]


def test_the_shipped_record_reads_through_the_tank():
    sc = _scenario()
    assert is_liquid_record(DECAY_CSV)
    rec = read_liquid_record(DECAY_CSV, sc, ("x_tank", "phi", "theta"))
    assert rec.units == "physical" and rec.names == ("x_tank", "phi", "theta")
    # the record starts at X = L sin(phi(0)) = sin(0.04) m plus the 0.5 mm sensor noise (4 sigma)
    assert abs(rec.signals["x_tank"][0] - math.sin(0.04)) < 4 * 0.0005
    np.testing.assert_allclose(rec.signals["phi"], np.arcsin(rec.signals["x_tank"]), rtol=1e-9)  # 10 digits written
    # theta_eq from the centre of mass through the tank's m l: the engine's own x1 definition
    m = sc.tank["model"]
    assert np.max(np.abs(rec.signals["theta"])) < 0.05  # the liquid's equivalent angle stays small (docs: 0.03 rad)
    assert rec.meta["m_liquid"] == pytest.approx(m["m_liquid"], rel=1e-12)


def test_a_csv_written_from_a_liquid_record_reads_back(tmp_path):
    sc = _scenario()
    n = 50
    t = np.linspace(0.0, 10.0, n)
    X = 0.01 * np.cos(2.0 * t)
    cols = {"t": t, "X": X, "X_dot": -0.02 * np.sin(2 * t), "phi": np.arcsin(X), "force": 0 * t,
            "x_cm": 0.001 * np.sin(t), "mass": np.full(n, 50.0)}
    rec = LiquidRecord(columns=cols, x=np.linspace(0, 1, 4), surface=np.zeros((n, 4)), velocity=np.zeros((n, 4)))
    measured = measured_columns(rec, 0.0, 0, sc.physical.L)
    path = tmp_path / "liq.csv"
    path.write_text(liquid_csv(measured, comment="a test"))
    back = read_liquid_record(path, sc)
    np.testing.assert_allclose(back.signals["x_tank"], X, rtol=1e-9, atol=1e-15)  # 10 significant digits
    # the engine's own CSV (17 digits, every column) reads the same way
    full = tmp_path / "engine.csv"
    rec.to_csv(full)
    np.testing.assert_allclose(read_liquid_record(full, sc).signals["x_tank"], X, rtol=1e-15)


def test_the_shipped_records_are_what_the_script_makes():
    # the script's first record, remade: the liquid engine and the seeded noise reproduce the shipped file
    from sloshval.engines.registry import run_engine

    sc = _scenario()
    tr = run_engine("shallow-water", sc)
    cols = measured_columns(tr.meta["liquid"], 0.0005, 21, sc.physical.L)
    shipped = read_liquid_record(DECAY_CSV, sc, ("x_tank",))
    # 10 digits written: 1e-9 relative of 40 mm, far under the 0.5 mm noise
    np.testing.assert_allclose(shipped.signals["x_tank"], cols["X"], rtol=0, atol=1e-10)
    assert os.path.getsize(DECAY_CSV) < 200_000  # the project's bound on a shipped record


@pytest.mark.parametrize("edit, match", [
    (lambda s: s.replace("\n0.1", "\nfoo", 1), r"row \d+, column 't': 'foo\d*' is not a number"),
    (lambda s: s.replace(",50\n", ",nan\n", 1), r"column 'mass': value is"),
])
def test_bad_cells_name_row_and_column(tmp_path, edit, match):
    text = open(DECAY_CSV).read()
    bad = tmp_path / "bad.csv"
    bad.write_text(edit(text))
    with pytest.raises(InputError, match=match):
        read_liquid_record(bad, _scenario())


def test_refusals_are_one_line(tmp_path, cli):
    sc = _scenario()
    other = os.path.join(SCENARIOS, "fit-free-decay.toml")
    cases = [
        ((other, "--data", DECAY_CSV, "--fit", "beta"), "needs a scenario with a [tank]"),
        ((DECAY, "--data", DECAY_CSV, "--fit", "beta", "--units", "dimensionless"), "a liquid engine's record, in SI"),
        ((DECAY, "--data", DECAY_CSV, "--fit", "lam"), "--fit lam: with a [tank]"),
        ((DECAY, "--data", DECAY_CSV, "--fit", "nu"), "--fit nu: with a [tank]"),
        ((DECAY, "--data", DECAY_CSV, "--fit", "beta", "--signals", "eta"), "--signals: 'eta' is not a signal"),
        ((DECAY, "--data", DECAY_CSV, "--fit", "beta", "--signals", "force"), "--signals force: the liquid's force"),
        ((DECAY, "--data", os.path.join(DATA, "fit-free-decay.csv"), "--fit", "beta", "--signals", "x_tank"),
         "--signals 'x_tank': it chooses the signals of a liquid engine's record"),
    ]
    for argv, want in cases:
        code, out, err = cli("fit", *argv)
        assert code != 0 and want in err, (argv, err)
        assert len(err.strip().splitlines()) == 1, err
    # a shake-table record: phi = 0 throughout while X moves
    text = open(DECAY_CSV).read().splitlines()
    rows = [text[1]] + [",".join(r.split(",")[:2] + ["0"] + r.split(",")[3:]) for r in text[2:]]
    table = tmp_path / "table.csv"
    table.write_text("\n".join(rows) + "\n")
    with pytest.raises(InputError, match="a shake-table record"):
        read_liquid_record(table, sc)


def test_residual_structure_finds_where_the_misfit_is():
    # a model that misses only near its positive maximum (phase 0, as a bore at the turn would): the 0-30 and
    # 330-360 degree bins carry it, the bins half a cycle away see the noise alone
    t = np.linspace(0, 60, 3000)
    fitted = np.cos(t)
    rng = np.random.default_rng(0)
    miss = np.where(np.cos(t) > 0.97, 0.5, 0.0)
    data = fitted - miss + rng.normal(0, 0.05, t.size)
    rec = Record(t=t, signals={"x2": data})
    st = residual_structure(rec, {"x2": fitted}, {"x2": 0.05}, np.abs(fitted))["x2"]
    chi = [b["chi2"] for b in st["phase"]]
    assert min(chi[0], chi[-1]) > 10  # (0.5/0.05)^2 = 100 on the share of the bin past cos > 0.97
    assert max(chi[4:8]) < 1.5  # noise alone: chi2 of ~250 samples is 1 +- 0.09
    assert st["worst"]["phase"]["bin"] in ([0.0, 30.0], [330.0, 360.0])
    # the same misfit by |x1|: all of it at |x1| >= 0.95
    by_x1 = {tuple(b["abs_x1"]): b["chi2"] for b in st["abs_x1"]}
    assert by_x1[(0.95, 1.05)] > 10 and by_x1[(0.0, 0.5)] < 1.5


def test_prediction_errors_are_measured_as_stated():
    t = np.linspace(0, 30, 301)
    liq = np.sin(t)
    e = prediction_errors(liq, 1.1 * liq)
    assert e["rms"] == pytest.approx(0.1, rel=1e-12) and e["amplitude"] == pytest.approx(0.1, rel=1e-12)
    assert prediction_errors(liq, liq)["rms"] == 0.0


def test_fit_on_the_liquid_record_reports_its_structure(cli, tmp_path):
    # two parameters, one start, n fixed: the command end to end on the shipped record
    code, out, err = cli("fit", DECAY, "--data", DECAY_CSV, "--fit", "delta1,mu", "--starts", "1",
                         "--bounds", "delta1=0.0001:0.5", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["units"] == "physical" and d["record"]["liquid"] is True
    st = d["residual_structure"]["x_tank"]
    assert len(st["phase"]) == 12 and sum(b["samples"] for b in st["phase"]) == d["samples"]
    assert d["estimates"]["mu"] == pytest.approx(0.4, abs=0.05)  # the tank's first mode holds 0.80 of 50 kg of 100


TABLE = os.path.join(SCENARIOS, "liquid-fit-table.toml")
TABLE_CSV = os.path.join(DATA, "liquid-table-force.csv")


def test_a_shake_table_record_gives_the_force():
    sc = load_fit_scenario(TABLE)[0]
    rec = read_liquid_record(TABLE_CSV, sc)
    assert rec.names == ("force",)  # the table's default: the liquid's force on the tank
    assert 5.0 < np.max(np.abs(rec.signals["force"])) < 12.0  # the bore's force: 8.4 N at 400 cells (docs/liquid.md)
    with pytest.raises(InputError, match="the tank's motion is prescribed"):
        read_liquid_record(TABLE_CSV, sc, ("x_tank",))
    with pytest.raises(InputError, match="has \\[liquid\\] mounting = 'rods'"):
        read_liquid_record(TABLE_CSV, _scenario())
    with pytest.raises(InputError, match="a record of the tank on the rods"):
        read_liquid_record(DECAY_CSV, sc)


def test_the_table_model_reproduces_its_own_force():
    # the fit's table path against the registry's run at the same parameters: the residual at the truth is 0
    from sloshval.engines.registry import simulate
    from sloshval.fitting.core import _resolve

    sc = load_fit_scenario(TABLE)[0]
    rec = read_liquid_record(TABLE_CSV, sc)
    setup = _resolve(TABLE, TABLE_CSV, ["delta1"], None, None, {"delta1": (1e-4, 0.5)}, 1, 0, None, None, None,
                     None)
    from sloshval.fitting.model import Model

    tbar = rec.t * sc.physical.time_scale
    model = Model(setup.space, setup.record, tbar, "scipy", 1e-10)
    assert model.table
    (sig,) = model.evaluate([np.array([0.02])], tbar.size, 6)
    tr = simulate(sc.params, sc.x0, sc.v0, sc.t_end, engine="scipy", excitation=sc.excitation, dt_out=sc.dt_out,
                  scale=sc.scale, tank=sc.tank, liquid=sc.liquid, scipy_rtol=1e-10, scipy_atol=1e-11)
    want = tr.meta["shake_table"].columns["force"]
    # both integrate eq. (8t) at rtol 1e-10: they agree to the tolerance times the force's size
    np.testing.assert_allclose(sig["force"], want[:tbar.size], atol=1e-6 * np.max(np.abs(want)))


def test_table_refusals(cli):
    code, out, err = cli("fit", TABLE, "--data", TABLE_CSV, "--fit", "delta1", "--engine", "mujoco-tree",
                         "--bounds", "delta1=0.0001:0.5")
    assert code != 0 and "runs the scipy engines' table mounting" in err and len(err.strip().splitlines()) == 1


def test_prediction_without_a_record_needs_the_scenarios_records(capsys):
    from sloshval.fitting.predict import identify_and_predict, main

    target = os.path.join(SCENARIOS, "liquid-predict-rods.toml")
    # the decay scenario has no [fit] records: refused before any fit runs
    with pytest.raises(InputError, match=r"no identification record is given and the scenario has no \[fit\] records"):
        identify_and_predict(DECAY, None, target)
    assert main([DECAY]) == 2
    assert "give ID_SCENARIO [ID_RECORD] TARGET_SCENARIO, got 1 arguments" in capsys.readouterr().err
