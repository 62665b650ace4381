"""`sloshval run` and `sloshval excitations`: files, JSON summary, bad input leaves nothing behind."""

import json
import os
import sys
import textwrap
import types

import numpy as np
import pytest

from sloshval.engines.registry import run_engine
from sloshval.engines.scipy import output_grid
from sloshval.inputs.scenario import load_scenario
from sloshval.model.trajectory import CSV_HEADER

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FUNCS = os.path.join(ROOT, "tests", "data", "excitation_functions.py")

SCENARIO = """
    name = "short"
    [params]
    nu = 0.5
    delta1 = 0.01
    [initial]
    x = [0.0, 0.0]
    v = [0.6, 0.0]
    [excitation]
    kind = "sawtooth"
    axis = "x"
    p0 = 0.07
    a = 2.5
    [run]
    t_end = 3.0
    dt_out = 0.1
    engines = ["scipy", "scipy-eq14"]
"""


@pytest.fixture
def scenario(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text(textwrap.dedent(SCENARIO))
    return str(path)



def test_run_writes_every_engine_and_a_json_summary(tmp_path, scenario, cli):
    out_dir = tmp_path / "out"
    code, out, err = cli("run", scenario, "--out", str(out_dir), "--json")
    assert code == 0 and err == ""  # no progress bar off a terminal or with --json
    summary = json.loads(out)
    assert sorted(os.listdir(out_dir)) == ["scipy-eq14.csv", "scipy.csv"]
    sc = load_scenario(scenario)
    grid = output_grid(3.0, 0.1)
    trajs = {}
    for name in ("scipy", "scipy-eq14"):
        lines = (out_dir / f"{name}.csv").read_text().splitlines()
        assert lines[0] == ",".join(CSV_HEADER) and len(lines) == grid.size + 1
        data = np.loadtxt(out_dir / f"{name}.csv", delimiter=",", skiprows=1)
        trajs[name] = ref = run_engine(name, sc)
        # 17 significant digits: the file reads back to the same doubles
        np.testing.assert_array_equal(data[:, 0], ref.t)
        np.testing.assert_array_equal(data[:, 1:], ref.state)
        np.testing.assert_allclose(data[:, 0], grid, rtol=0, atol=1e-12)  # t_bar = k dt_out
        row = summary["engines"][name]
        assert row["samples"] == grid.size and row["wall_s"] > 0
        assert row["max_abs_x1"] == np.max(np.abs(ref.x1)) and row["max_abs_x2"] == np.max(np.abs(ref.x2))
    pair = summary["pairs"]["scipy|scipy-eq14"]
    diff = np.abs(trajs["scipy"].x - trajs["scipy-eq14"].x)
    assert pair["max_abs"] == np.max(diff) and pair["rms"] == pytest.approx(np.sqrt(np.mean(diff**2)), rel=1e-12)
    assert pair["max_abs"] > 0  # full and linearised equations differ at O(theta0^2)
    assert summary["scenario"] == "short" and summary["excitation"] == "sawtooth(axis=x, p0=0.07, a=2.5)"


def test_engine_option_and_text_output(scenario, cli):
    code, out, err = cli("run", scenario, "--engine", "scipy-eq14")
    assert code == 0 and err == ""
    assert "scipy-eq14" in out and "scipy " not in out and "max |dx|" not in out


def test_excitation_option_replaces_the_scenarios(scenario, cli):
    code, out, _ = cli("run", scenario, "--engine", "scipy", "--json",
                           "--excitation", "harmonic(axis=x, amplitude=0.07, omega=1.3) + pulse(amplitude=1, duration=1)")
    assert code == 0
    summary = json.loads(out)
    assert summary["excitation"].startswith("harmonic(axis=x, amplitude=0.07, omega=1.3, phase=0.0) + pulse(")
    code, out2, _ = cli("run", scenario, "--engine", "scipy", "--json")
    assert json.loads(out2)["engines"]["scipy"]["max_abs_x1"] != summary["engines"]["scipy"]["max_abs_x1"]


def test_rrd_calls_the_recording_with_all_trajectories(tmp_path, scenario, cli, monkeypatch):
    calls = []

    def record_run(path, sc, trajectories, option=None, force=True):
        calls.append((sc.name, sorted(trajectories), option, force))
        with open(path, "w") as fh:
            fh.write("rrd")

    fake = types.ModuleType("sloshval.viz.recording")
    fake.record_run = record_run
    monkeypatch.setitem(sys.modules, "sloshval.viz.recording", fake)
    rrd = tmp_path / "run.rrd"
    code, _, _ = cli("run", scenario, "--rrd", str(rrd), "--json")
    assert code == 0 and calls == [("short", ["scipy", "scipy-eq14"], "--rrd", False)]
    assert rrd.read_text() == "rrd" and sorted(os.listdir(tmp_path)) == ["run.rrd", "short.toml"]


BAD_RUNS = [
    (["--excitation", "harmonik(axis=x, amplitude=1, omega=1)"], r"did you mean 'harmonic'"),
    (["--excitation", "harmonic(axis=x, amplitude=1)"], r"`harmonic` needs field `omega`"),
    (["--excitation", "harmonic(axis=x, amplitude=1, omega=1, speed=2)"], r"`harmonic` has no field `speed`"),
    (["--excitation", "harmonic(axis=x, amplitude=big, omega=1)"], r"must be a finite number, got 'big' \(str\)"),
    (["--excitation", "harmonic(axis=x, amplitude=inf, omega=1)"], r"must be a finite number, got inf"),
    (["--excitation", "table(path=bad_header.csv)"], r"bad_header.csv:1: the header must be `t,fx,fy`"),
    (["--excitation", "table(path=backwards.csv)"], r"backwards.csv:4: times must increase strictly"),
    (["--excitation", "table(path=words.csv)"], r"words.csv:3: `fx` is not a number: 'fast'"),
    (["--excitation", "table(path=short.csv)"], r"defined on t_bar in \[0.0, 1.0\] only"),
    (["--allow-python", "--excitation", "python(target=no_such_module_xyz:f)"], r"module 'no_such_module_xyz' does not import"),
    (["--excitation", f"python(target={FUNCS}:one_number)"], r"--allow-python"),
    (["--allow-python", "--excitation", f"python(target={FUNCS}:one_number)"], r"must return two numbers"),
    (["--engine", "mujoko"], r"unknown engine 'mujoko'; did you mean 'mujoco'"),
    (["--engine", "scipy", "--engine", "scipy"], r"--engine lists a name twice"),
    # scipy runs first and succeeds, then sttt refuses: still nothing may be written
    (["--engine", "scipy", "--engine", "sttt"], r"engine `sttt` needs a periodic orbit"),
]


@pytest.mark.parametrize("extra,match", BAD_RUNS, ids=[m for _, m in BAD_RUNS])
def test_bad_runs_exit_non_zero_and_leave_no_file(tmp_path, scenario, cli, extra, match):
    import re

    (tmp_path / "bad_header.csv").write_text("time,fx,fy\n0,0,0\n5,0,0\n")
    (tmp_path / "backwards.csv").write_text("t,fx,fy\n0,0,0\n5,0,0\n4,0,0\n")
    (tmp_path / "words.csv").write_text("t,fx,fy\n0,0,0\n5,fast,0\n")
    (tmp_path / "short.csv").write_text("t,fx,fy\n0,0,0\n1,0,0\n")
    out_dir = tmp_path / "out"
    rrd = tmp_path / "run.rrd"
    before = sorted(os.listdir(tmp_path))
    code, out, err = cli("run", scenario, "--out", str(out_dir), "--rrd", str(rrd), "--json", *extra)
    assert code == 2
    error = json.loads(out)["error"]  # --json: one JSON object on stdout, the message on stderr
    assert err.startswith("sloshval run: error: ") and re.search(match, err) and err.count("\n") == 1
    assert error["message"] == err.removeprefix("sloshval run: error: ").rstrip("\n")
    assert sorted(os.listdir(tmp_path)) == before  # no out folder, no csv, no recording


BAD_SCENARIO_FILES = [
    ("[params]\nmu = 1.2\n", r"\[params\]: `mu` must lie in \(0, 1\)"),
    ("[params]\nnu = -1.0\n", r"\[params\]: `nu` must be > 0"),
    ("[run]\nt_end = 1.0\nspeed = 3\n", r"\[run\]: unknown key `speed`"),
]


@pytest.mark.parametrize("fragment,match", BAD_SCENARIO_FILES)
def test_bad_scenario_file_exits_non_zero(tmp_path, cli, fragment, match):
    import re

    text = 'name = "bad"\n' + fragment + ("" if "[run]" in fragment else "[run]\nt_end = 1.0\n")
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out_dir = tmp_path / "out"
    code, out, err = cli("run", str(path), "--out", str(out_dir))
    assert code == 2 and out == "" and re.search(match, err) and str(path) in err
    assert not out_dir.exists()


def test_missing_scenario_file(tmp_path, cli):
    code, out, err = cli("run", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o"))
    assert code == 2 and "no such scenario file" in err and not (tmp_path / "o").exists()


def test_excitations_lists_every_kind(cli):
    code, out, _ = cli("excitations", "--json")
    assert code == 0
    kinds = json.loads(out)["kinds"]
    assert set(kinds) == {"none", "harmonic", "sawtooth", "chirp", "pulse", "random", "table", "python"}
    assert kinds["harmonic"]["fields"]["phase"] == {"type": "number", "required": False, "default": 0.0,
                                                    "doc": "phase [rad]"}
    assert kinds["harmonic"]["fields"]["axis"]["required"] is True
    code, text, _ = cli("excitations")
    assert code == 0 and all(f"{k}:" in text for k in kinds) and "default 64" in text
    code, _, err = cli("excitations", "sawtoth")
    assert code == 2 and "did you mean 'sawtooth'" in err
