"""`sloshval identify`: the pendulum identified from the liquid on a shake table, per fill; its files and refusals."""

import json
import math
import os
import re

import pandas as pd
import pytest

from sloshval.core.errors import InputError
from sloshval.fitting.liquid import read_liquid_record
from sloshval.inputs.scenario import load_scenario
from sloshval.validity.core import load_identification
from sloshval.validity.identify import first_frequency, identify_fills, shake_table_scenario, wall_angle
from tests.conftest import SCENARIOS
from tests.validity.conftest import SCENARIO


def test_wall_angle_is_where_the_wall_stiffness_equals_the_pendulums():
    # beta x1^(2n-1) = x1 at x1 = beta^(-1/(2n-2)): beta = 1 puts it at theta0, beta = 2^(2n-2) at theta0/2
    # (rel 1e-15 / 1e-14: the rounding of one power of a float)
    assert wall_angle(0.1, 1.0, 6) == pytest.approx(0.1, rel=1e-15)
    assert wall_angle(0.1, 2.0 ** 10, 6) == pytest.approx(0.05, rel=1e-14)
    assert wall_angle(0.1, 0.0, 6) == math.inf


def test_the_table_runs_the_tank_at_the_fill_from_rest():
    sc = shake_table_scenario(load_scenario(SCENARIO), 0.03, 0.004, 1.7, duration=10.0, dt_out=0.1)
    assert sc.liquid.mounting == "shake-table"
    assert sc.tank["model"]["fill_depth"] == 0.03
    assert sc.t_end == pytest.approx(10.0 * sc.physical.time_scale, rel=1e-15)  # one product of floats
    # omega_1 = pi sqrt(g h)/a: the liquid's own first shallow-water frequency (rel 1e-12: the same closed form)
    assert first_frequency(sc) == pytest.approx(math.pi * math.sqrt(9.81 * 0.03), rel=1e-12)
    # X = A sin(omega t): the table starts at rest at its middle
    assert sc.excitation.describe().startswith("harmonic(")


def test_identify_writes_a_file_validity_reads_and_records_fit_reads(cli, small, tmp_path):
    out = tmp_path / "id"
    code, stdout, stderr = cli(["identify", small, "--fill-depths", "0.05", "--amplitudes", "0.005", "--duration",
                                "6", "--starts", "1", "--n-range", "5:5", "--no-joint", "--out", str(out), "--json"])
    assert code == 0, stderr
    doc = json.loads(stdout)
    assert sorted(os.listdir(out)) == ["identification.json", "identification.parquet", "identification.png",
                                       "record-fill-0.05-0.csv"]
    df = pd.read_parquet(out / "identification.parquet")
    assert len(df) == 1 and df["kind"].tolist() == ["record"]
    row = df.iloc[0]
    assert row["theta0"] > 0 and row["delta1"] > 0 and 4 <= row["n"] <= 7
    # the column is wall_angle of the row's own estimates (rel 1e-12: the same float operations, through Parquet)
    assert row["theta_w"] == pytest.approx(wall_angle(row["theta0"], row["beta"], int(row["n"])), rel=1e-12)
    # the liquid's equivalent angle on the record is what theta0 started from: a bore-free 6 s at 5 mm stays small
    assert 0 < row["max_theta_eq"] < 0.1
    # the identification file is the one `sloshval validity --identification` reads, for this tank
    ident = load_identification(out / "identification.json", load_scenario(small))
    assert ident[0.05] == {k: doc["fills"][0][k] for k in ("theta0", "beta", "n", "delta1")}
    # the record is a liquid engine's shake-table record that `sloshval fit` reads through the same table
    sc = shake_table_scenario(load_scenario(small), 0.05, 0.005, first_frequency(shake_table_scenario(
        load_scenario(small), 0.05, 0.005, 1.0, duration=6.0, dt_out=0.1)), duration=6.0, dt_out=0.1)
    rec = read_liquid_record(out / "record-fill-0.05-0.csv", sc)
    assert rec.names == ("force",) and len(rec) == row["samples"]


@pytest.mark.parametrize("args, match", [
    (["--fill-depths", "0.2", "--amplitudes", "0.005"], r"--fill-depths: 0\.2 m is h/a = 0\.2 .* beyond the liquid "
                                                         r"engine's limit 0\.15"),
    (["--fill-depths", "0.05", "--amplitudes", ""], r"--amplitudes is empty"),
    (["--fill-depths", "0.05", "--amplitudes", "-0.005"], r"--amplitudes: -0\.005 is not a number > 0"),
    (["--fill-depths", "0.05", "--amplitudes", "0.002,abc"], r"--amplitudes '0\.002,abc': 'abc' is not a number"),
    (["--fill-depths", "0.05", "--amplitudes", "0.002,0.002"], r"--amplitudes '0\.002,0\.002': a value is given "
                                                                r"twice"),
    (["--fill-depths", "0.05,x", "--amplitudes", "0.002"], r"--fill-depths '0\.05,x': 'x' is not a number"),
    (["--fill-depths", "0.05", "--amplitudes", "0.005", "--omega-ratios", "0"], r"--omega-ratios: 0\.0 is not a "
                                                                                  r"number > 0"),
    (["--fill-depths", "0.05", "--amplitudes", "0.005", "--noise-force", "0"], r"--noise-force: 0\.0 is not a "
                                                                                 r"number of newtons > 0"),
    (["--fill-depths", "0.05", "--amplitudes", "0.005", "--duration", "nan"], r"--duration: nan is not a number"),
    (["--fill-depths", "0.05", "--amplitudes", "0.005", "--seed", "-1"], r"--seed must be a whole number >= 0"),
    (["--fill-depths", "0.05", "--amplitudes", "0.005", "--starts", "0"], r"--starts must be a whole number >= 1"),
    (["--fill-depths", "0.05", "--amplitudes", "0.005", "--workers", "0"], r"--workers"),
    (["--fill-depths", "0.05", "--amplitudes", "0.005", "--n-range", "7:5"], r"--n-range must be LO:HI"),
])
def test_bad_input_is_one_line_and_writes_nothing(cli, args, match, tmp_path):
    out = tmp_path / "id"
    code, _, stderr = cli(["identify", SCENARIO, *args, "--out", str(out)])
    assert code == 2
    lines = stderr.strip().splitlines()
    assert len(lines) == 1
    assert re.search(match, lines[0]), lines[0]
    assert not out.exists()  # checked before the folder is made: nothing of it is left


def test_a_scenario_without_a_tank_is_refused():
    with pytest.raises(InputError, match=r"identification needs a rectangular \[tank\]"):
        identify_fills(os.path.join(SCENARIOS, "precision-free-impact.toml"), [0.05], [0.005])


def test_a_users_file_of_an_identification_name_is_kept_unless_force(cli, tmp_path):
    out = tmp_path / "id"
    out.mkdir()
    (out / "identification.json").write_text("mine")
    code, _, stderr = cli(["identify", SCENARIO, "--fill-depths", "0.05", "--amplitudes", "0.005", "--out", str(out)])
    assert code != 0 and "identification.json" in stderr
    assert (out / "identification.json").read_text() == "mine"


def test_a_fill_of_several_records_gets_a_joint_fit_that_the_file_takes(small):
    # two amplitudes at resonance: two record fits and one joint fit of both, which the identification file holds
    res = identify_fills(small, [0.05], [0.004, 0.008], duration=6.0, starts=1, n_range=(5, 5))
    df = res.rows
    assert df["kind"].tolist() == ["record", "record", "joint"]
    joint = df.iloc[2]
    assert joint["samples"] == df.iloc[0]["samples"] + df.iloc[1]["samples"]  # every sample of both records
    assert res.fills[0]["theta0"] == joint["theta0"] and res.fills[0]["delta1"] == joint["delta1"]
    assert "joint" in res.fills[0]["note"]
    # the joint misfit is no better than the best single record's: one parameter set for both (1e-9: rounding of
    # the sums of squares)
    assert joint["misfit"] >= min(df.iloc[0]["misfit"], df.iloc[1]["misfit"]) * (1 - 1e-9)


def test_fills_on_two_processes_give_what_one_gives(small):
    one = identify_fills(small, [0.04, 0.05], [0.005], duration=6.0, starts=1, n_range=(5, 5), workers=1)
    two = identify_fills(small, [0.04, 0.05], [0.005], duration=6.0, starts=1, n_range=(5, 5), workers=2)
    cols = ["fill_depth", "theta0", "beta", "n", "delta1", "chi2", "misfit"]
    pd.testing.assert_frame_equal(one.rows[cols], two.rows[cols])
    assert one.fills == two.fills
    assert one.records == two.records
