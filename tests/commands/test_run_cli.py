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
    assert code == 0 and err == ""  # no progress off a terminal for a run under PROGRESS_LOG_AFTER_S (10 s)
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


# ---------------------------------------------------------------- what a run ran, its model, its cost
def test_run_says_what_it_ran_in_text_and_json(scenario, cli):
    code, out, err = cli("run", scenario, "--engine", "scipy", "--engine", "mujoco-tree", "--json")
    assert code == 0
    ran = json.loads(out)["ran"]
    tree = ran["mujoco-tree"]
    assert tree["integrator"] == "RK4" and tree["timestep_rule"] == "wall" and tree["passive"] in ("native", "python")
    # the timestep divides the output interval: steps per sample times the step is dt_out in seconds
    sc = load_scenario(scenario)
    dt_s = sc.dt_out / sc.params.to_physical(sc.scale).time_scale
    assert tree["steps_per_sample"] * tree["timestep"] == pytest.approx(dt_s, rel=1e-12)  # rounding of one product
    assert tree["wall_s"] > 0 and tree["error_estimate"] is not None
    assert ran["scipy"]["integrator"] == "DOP853" and ran["scipy"]["evaluations"] > 0
    code, out, err = cli("run", scenario, "--engine", "scipy", "--engine", "mujoco-tree")
    line = next(x for x in out.splitlines() if x.startswith("mujoco-tree: "))
    assert f"RK4 at {tree['timestep']:.3g} s (the wall rule), {tree['steps_per_sample']} steps per output sample" in line
    assert next(x for x in out.splitlines() if x.startswith("scipy: ")).startswith("scipy: DOP853 (adaptive step)")


def test_a_tank_scenario_shows_its_model_and_how_to_pass_it_on(cli):
    tanker = os.path.join(ROOT, "models", "scenarios", "road-tanker.toml")
    code, out, err = cli("run", tanker, "--engine", "scipy", "--json")
    assert code == 0
    model = json.loads(out)["model"]
    sc = load_scenario(tanker)
    # the tank's finite elements (eigsh, shift-invert) differ between two loads in the last digits: 1e-12 relative
    assert model["tank"]["l"] == pytest.approx(sc.tank["model"]["l"], rel=1e-12)
    assert model["tank"]["theta0"] == pytest.approx(sc.params.theta0, rel=1e-12)
    assert model["params"]["lam"] == pytest.approx(sc.params.lam, rel=1e-12)
    assert model["params"]["mu"] == pytest.approx(sc.params.mu, rel=1e-12)
    # the printed command lines give the same linear modes as the scenario (6 digits passed on: 1e-5 relative)
    code, by_file, _ = cli(*model["modes_command"].split()[1:], "--json")
    code2, by_options, _ = cli(*model["modes_options"].split()[1:], "--json")
    assert code == code2 == 0
    a, b = json.loads(by_file), json.loads(by_options)
    assert a["omega1"] == pytest.approx(b["omega1"], rel=1e-5) and a["omega2"] == pytest.approx(b["omega2"], rel=1e-5)
    # the text shows them too, and the pendulum's swing of 0.378 rad leaves the small-angle range
    code, out, err = cli("run", tanker, "--engine", "scipy")
    assert "tank (horizontal-cylinder): pendulum m = 6747.58 kg, l = 0.53094 m" in out
    assert "sloshval modes" in out and "--lam 0.53094 --mu 0.241115 --nu 2.19258" in out
    assert "pendulum angle theta reached 0.378 rad" in err and "small-angle range" in err


def test_modes_refuses_a_scenario_beside_model_options(cli):
    tanker = os.path.join(ROOT, "models", "scenarios", "road-tanker.toml")
    code, out, err = cli("modes", tanker, "--lam", "0.5")
    assert code == 2 and "--lam: give the model options or a SCENARIO, not both" in err


def test_angle_warnings_name_each_range():
    from sloshval.commands._run_report import PHYSICAL_ANGLE, SMALL_ANGLE, angle_warnings

    sc = load_scenario(os.path.join(ROOT, "models", "scenarios", "precision-free-impact.toml"))  # theta0 = 0.1
    def traj(x1, x2):
        return types.SimpleNamespace(x=np.array([[0.0, 0.0], [x1, x2]]))
    th0 = sc.params.theta0
    assert angle_warnings({"a": traj(0.99 * SMALL_ANGLE / th0, 0.0)}, sc) == []
    small = angle_warnings({"a": traj(1.01 * SMALL_ANGLE / th0, 0.0)}, sc)
    assert len(small) == 1 and small[0].startswith("pendulum angle theta") and "small-angle" in small[0]
    flat = angle_warnings({"a": traj(0.0, 1.4 / th0), "b": traj(0.0, 1.01 * PHYSICAL_ANGLE / th0)}, sc)
    assert len(flat) == 1 and flat[0].startswith("rod angle phi reached 1.59 rad") and "(91 deg, b)" in flat[0]
    assert "physical range" in flat[0]


def test_a_run_of_minutes_is_announced_with_the_step_for_its_tolerance():
    """The Euler default on the impacting scenario: the wall rule's 4.7e-7 s step is announced (its cost
    estimated from the step count, not run here), with the RK4 step that meets the tolerance."""
    from sloshval.commands._run_report import COST_WARNING_S, cost_warning
    from sloshval.core.options import RunOptions
    from sloshval.engines.registry import plan_run

    sc = load_scenario(os.path.join(ROOT, "models", "scenarios", "precision-free-impact.toml"))
    euler = sc.replace(options=RunOptions.from_mapping({**sc.options.as_dict(), "mujoco_integrator": "Euler"}, "t"))
    plan = plan_run("mujoco-tree", euler)
    assert plan["steps_per_sample"] == 23879 and plan["timestep"] == pytest.approx(4.727e-7, rel=1e-3)
    assert plan["seconds"] > COST_WARNING_S
    text = cost_warning(plan)
    assert text.startswith("engine `mujoco-tree` will take at least") and "Euler at the wall rule's timestep 4.73e-07 s" in text
    assert f"RK4 at {plan['for_tol']['RK4']['timestep']:.3g} s" in text and "--integrator RK4" in text
    assert cost_warning(plan_run("mujoco-tree", sc)) is None  # RK4's default: under a second
    assert plan_run("scipy", sc) is None


def test_ran_names_each_kind_of_engine():
    """The liquid engine's finite volumes and the series get a line of their own (the meta each engine writes)."""
    from sloshval.commands._run_report import ran, ran_line

    liquid = types.SimpleNamespace(meta={"riemann": "roe", "limiter": "mc", "cells": 400, "cfl": 0.9, "max_cfl": 0.901,
                                         "steps": 17302, "wall_s": 11.9})
    line = ran_line(ran("shallow-water", liquid))
    assert line == ("shallow-water: PyClaw finite volumes (roe solver, limiter mc), 400 cells, adaptive step at "
                    "Courant 0.9 (largest 0.901), 17302 steps, 11.9 s")
    series = types.SimpleNamespace(meta={"wall_s": 0.5})
    assert ran_line(ran("sttt", series)) == "sttt: the STTT series (evaluated, not integrated), 0.5 s"
