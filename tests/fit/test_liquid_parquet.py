"""`sloshval fit --data FILE.parquet`: a liquid engine's record (or a plain record) in Parquet reads as its CSV
does, recognised by its content, with the CSV's checks and one-line refusals."""

import json
import os

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from sloshval.core.errors import InputError
from sloshval.fitting import data as record_data
from sloshval.fitting import load_fit_scenario
from sloshval.fitting.data import is_parquet, read_record
from sloshval.fitting.liquid import is_liquid_record, read_liquid_record
from tests.conftest import ROOT, SCENARIOS

DATA = os.path.join(ROOT, "models", "data")
DECAY = os.path.join(SCENARIOS, "liquid-fit-rods-decay.toml")
DECAY_CSV = os.path.join(DATA, "liquid-rods-decay.csv")
TABLE = os.path.join(SCENARIOS, "liquid-fit-table.toml")
TABLE_CSV = os.path.join(DATA, "liquid-table-force.csv")
PLAIN = os.path.join(SCENARIOS, "fit-free-decay.toml")
PLAIN_CSV = os.path.join(DATA, "fit-free-decay.csv")


def _parquet(csv_path, path, edit=None, index=False):
    """The CSV record at ``csv_path`` written as Parquet at ``path`` (``edit`` changes the frame first)."""
    frame = pd.read_csv(csv_path, comment="#", dtype=float)
    if edit is not None:
        frame = edit(frame)
    frame.to_parquet(path, index=index)
    return str(path)


def _same(a, b):
    assert a.names == b.names and a.units == b.units
    np.testing.assert_array_equal(a.t, b.t)  # float64 both ways: the same numbers, bit for bit
    for name in a.names:
        np.testing.assert_array_equal(a.signals[name], b.signals[name])


@pytest.mark.parametrize("scenario, csv_path, signals", [
    (DECAY, DECAY_CSV, ("x_tank", "phi", "theta")),
    (TABLE, TABLE_CSV, ("force", "theta")),
])
def test_the_parquet_of_a_liquid_record_reads_as_its_csv(tmp_path, scenario, csv_path, signals):
    sc = load_fit_scenario(scenario)[0]
    path = _parquet(csv_path, tmp_path / "record.parquet")
    assert is_parquet(path) and not is_parquet(csv_path)
    assert is_liquid_record(path)
    a, b = read_liquid_record(csv_path, sc, signals), read_liquid_record(path, sc, signals)
    _same(a, b)
    assert b.meta == a.meta and b.path == path and b.rows is None


def test_the_content_decides_not_the_name(tmp_path):
    sc = load_fit_scenario(DECAY)[0]
    named_csv = _parquet(DECAY_CSV, tmp_path / "record.csv")  # Parquet bytes under a .csv name
    named_parquet = tmp_path / "record.parquet"  # CSV text under a .parquet name
    named_parquet.write_bytes(open(DECAY_CSV, "rb").read())
    assert is_parquet(named_csv) and not is_parquet(named_parquet)
    want = read_liquid_record(DECAY_CSV, sc)
    _same(read_liquid_record(named_csv, sc), want)
    _same(read_liquid_record(named_parquet, sc), want)


def test_fit_on_the_parquet_gives_the_csv_estimates(cli, tmp_path):
    # one parameter, one start, n fixed (4 s each): the command end to end on the shipped record and its Parquet
    path = _parquet(DECAY_CSV, tmp_path / "shallow-water.liquid.parquet")
    args = ("--fit", "delta1", "--starts", "1", "--bounds", "delta1=0.0001:0.5", "--json")
    results = []
    for data in (DECAY_CSV, path):
        code, out, err = cli("fit", DECAY, "--data", data, *args)
        assert code == 0, err
        results.append(json.loads(out))
    a, b = results
    assert b["record"]["liquid"] is True and b["units"] == "physical" and b["samples"] == a["samples"] == 661
    # the same Record, the same deterministic fit: the same numbers exactly
    assert b["estimates"] == a["estimates"] and b["stderr"] == a["stderr"]
    assert b["residual_rms"] == a["residual_rms"] and b["noise"] == a["noise"]


def test_a_plain_record_in_parquet_reads_as_its_csv(tmp_path):
    path = _parquet(PLAIN_CSV, tmp_path / "decay.parquet")
    assert is_parquet(path) and not is_liquid_record(path)
    for units in ("dimensionless", "physical"):
        _same(read_record(path, units=units), read_record(PLAIN_CSV, units=units))
    # pandas' own index, stored as a column when it is not a plain range, is not a signal
    indexed = _parquet(PLAIN_CSV, tmp_path / "indexed.parquet", lambda f: f.set_index(f.index + 7), index=True)
    assert "__index_level_0__" in pq.read_schema(indexed).names
    _same(read_record(indexed), read_record(PLAIN_CSV))
    # integer columns are numbers too
    ints = tmp_path / "ints.parquet"
    pq.write_table(pa.table({"t": pa.array([0, 1, 2, 3], pa.int64()), "x2": pa.array([0.1, 0.2, 0.3, 0.4])}), ints)
    np.testing.assert_array_equal(read_record(ints).t, [0.0, 1.0, 2.0, 3.0])


def test_fit_on_a_plain_parquet_gives_the_csv_estimates(cli, tmp_path):
    path = _parquet(PLAIN_CSV, tmp_path / "decay.parquet")
    results = []
    for data in (PLAIN_CSV, path):
        code, out, err = cli("fit", PLAIN, "--data", data, "--fit", "beta", "--starts", "1", "--json")
        assert code == 0, err
        results.append(json.loads(out))
    assert results[1]["estimates"] == results[0]["estimates"] and results[1]["stderr"] == results[0]["stderr"]


def _write_table(path, columns):
    pq.write_table(pa.table(columns), path)
    return str(path)


def _bad_cases(tmp_path):
    """(path, what the one line says) of Parquet files a fit refuses."""
    cases = []
    no_mass = _parquet(DECAY_CSV, tmp_path / "no-mass.parquet", lambda f: f.drop(columns=["mass"]))
    cases.append((no_mass, "a liquid engine's record without column(s) 'mass'"))

    def nan_at(k, column):
        def edit(f):
            f.loc[k, column] = np.nan
            return f
        return edit

    # pandas writes a NaN as a null
    cases.append((_parquet(DECAY_CSV, tmp_path / "pandas-nan.parquet", nan_at(5, "mass")),
                  "row index 5, column 'mass': value is null (missing, or a NaN as pandas writes it); every "
                  "sample must be a finite number"))
    frame = pd.read_csv(DECAY_CSV, comment="#", dtype=float)
    mass = frame["mass"].to_numpy().copy()
    mass[7] = np.nan
    cases.append((_write_table(tmp_path / "nan.parquet", {**{c: frame[c].to_numpy() for c in frame}, "mass": mass}),
                  "row index 7, column 'mass': value is nan; every sample must be a finite number"))
    cases.append((_parquet(DECAY_CSV, tmp_path / "inf.parquet", lambda f: f.replace({"X": {f["X"][40]: np.inf}})),
                  "row index 40, column 'X': value is inf"))
    nulls = pd.read_csv(DECAY_CSV, comment="#")
    table = pa.Table.from_pandas(nulls, preserve_index=False)
    force = pa.array([None if k == 3 else v for k, v in enumerate(nulls["force"])], pa.float64())
    table = table.set_column(table.schema.get_field_index("force"), "force", force)
    pq.write_table(table, tmp_path / "null.parquet")
    cases.append((str(tmp_path / "null.parquet"), "row index 3, column 'force': value is null"))
    cases.append((_write_table(tmp_path / "other.parquet", {"a": [1.0, 2.0, 3.0], "b": [4.0, 5.0, 6.0]}),
                  "a Parquet table that does not look like a record"))
    cases.append((_write_table(tmp_path / "strings.parquet", {"t": ["0", "1", "2"], "x2": [0.1, 0.2, 0.3]}),
                  "column 't' holds string, not numbers"))
    cases.append((_write_table(tmp_path / "unknown.parquet", {"t": [0.0, 1.0, 2.0], "psi": [0.1, 0.2, 0.3]}),
                  "column 2: unknown column 'psi'"))
    cases.append((_write_table(tmp_path / "no-t.parquet", {"x2": [0.0, 1.0, 2.0]}), "no `t` column"))
    cases.append((_parquet(DECAY_CSV, tmp_path / "back.parquet", lambda f: f.replace({"t": {f["t"][9]: f["t"][8]}})),
                  "row index 9, column 't': t = 0.3650869937 does not increase (previous t = 0.3650869937)"))
    whole = open(_parquet(DECAY_CSV, tmp_path / "whole.parquet"), "rb").read()
    (tmp_path / "cut.parquet").write_bytes(whole[: len(whole) // 2])
    cases.append((str(tmp_path / "cut.parquet"), "starts as a Parquet file (bytes PAR1) but does not end as one"))
    (tmp_path / "garbled.parquet").write_bytes(b"PAR1" + b"\x07" * 200 + b"PAR1")
    cases.append((str(tmp_path / "garbled.parquet"), "not a readable Parquet file"))
    return cases


def test_bad_parquet_is_refused_in_one_line(cli, tmp_path):
    for path, want in _bad_cases(tmp_path):
        code, out, err = cli("fit", DECAY, "--data", path, "--fit", "delta1", "--starts", "1")
        assert code != 0 and want in err, (path, err)
        assert len(err.strip().splitlines()) == 1, err
        assert path in err  # the file is named


def test_a_liquid_parquet_read_directly_names_what_is_missing(tmp_path):
    sc = load_fit_scenario(DECAY)[0]
    path = _parquet(DECAY_CSV, tmp_path / "r.parquet", lambda f: f.drop(columns=["x_cm", "phi"]))
    with pytest.raises(InputError, match=r"without column\(s\) 'phi', 'x_cm'"):
        read_liquid_record(path, sc)
    short = _parquet(DECAY_CSV, tmp_path / "short.parquet", lambda f: f.iloc[:2])
    with pytest.raises(InputError, match="the record has 2 samples; at least 3 are needed"):
        read_liquid_record(short, sc)
    # the CSV's reader names a missing column the same way
    csv = tmp_path / "r.csv"
    pd.read_csv(DECAY_CSV, comment="#").drop(columns=["mass"]).to_csv(csv, index=False)
    with pytest.raises(InputError, match=r"row 1: a liquid engine's record without column\(s\) 'mass'"):
        read_liquid_record(csv, sc)
    with pytest.raises(InputError, match=r"without column\(s\) 'mass'"):
        read_record(csv, units="physical")  # where `fit` sends a header that lacks a liquid mark


def test_a_shake_table_parquet_keeps_the_mounting_checks(tmp_path):
    path = _parquet(TABLE_CSV, tmp_path / "table.parquet")
    with pytest.raises(InputError, match="has \\[liquid\\] mounting = 'rods'"):
        read_liquid_record(path, load_fit_scenario(DECAY)[0])
    with pytest.raises(InputError, match="the tank's motion is prescribed"):
        read_liquid_record(path, load_fit_scenario(TABLE)[0], ("x_tank",))


def test_the_byte_bounds_hold_for_parquet(tmp_path, monkeypatch):
    path = _parquet(DECAY_CSV, tmp_path / "r.parquet")
    size = os.path.getsize(path)
    sc = load_fit_scenario(DECAY)[0]
    monkeypatch.setattr(record_data, "MAX_RECORD_BYTES", size - 1)
    with pytest.raises(InputError, match=r"r\.parquet: the data file is .* more than the .* allowed"):
        read_liquid_record(path, sc)
    # a small file whose columns decode to more than the bound: 200000 rows of constants compress to a few KB
    # (the bound is checked before the values: t need not increase here)
    n = 200_000
    big = _write_table(tmp_path / "big.parquet", {"t": np.zeros(n), "X": np.zeros(n),
                                                   "phi": np.zeros(n), "force": np.zeros(n), "x_cm": np.zeros(n),
                                                   "mass": np.full(n, 50.0)})
    assert os.path.getsize(big) < 1 << 20
    monkeypatch.setattr(record_data, "MAX_RECORD_BYTES", 1 << 20)
    with pytest.raises(InputError, match=r"holds 200000 rows of 6 columns, 9.16 MiB as numbers, more than the 1 MiB"):
        read_liquid_record(big, sc)
    with pytest.raises(InputError, match="as numbers, more than the"):
        read_record(_write_table(tmp_path / "big2.parquet", {"t": np.zeros(n), "x2": np.zeros(n)}))


def test_a_fifo_or_folder_is_not_taken_for_parquet(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    assert not is_parquet(fifo) and not is_parquet(tmp_path) and not is_parquet(tmp_path / "missing")
    with pytest.raises(InputError, match="is not a regular file"):
        read_record(fifo)


def test_the_engines_own_parquet_reads_as_its_csv(cli, tmp_path):
    # what `run --out` writes (full precision both ways), read by the fit: the same Record
    text = open(os.path.join(SCENARIOS, "shallow-tank-shake-table.toml")).read()
    scenario = tmp_path / "short.toml"  # 40 cells over 2 t_bar: a fraction of a second
    scenario.write_text(text.replace("cells = 400", "cells = 40").replace("t_end = 120.0", "t_end = 2.0"))
    out = tmp_path / "out"
    code, _, err = cli("run", str(scenario), "--out", str(out))
    assert code == 0, err
    sc = load_fit_scenario(TABLE)[0]
    csv, parquet = out / "shallow-water.liquid.csv", out / "shallow-water.liquid.parquet"
    assert is_liquid_record(parquet) and is_parquet(parquet)
    _same(read_liquid_record(parquet, sc, ("force", "theta")), read_liquid_record(csv, sc, ("force", "theta")))
