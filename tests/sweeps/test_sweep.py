"""`sloshval sweep` and `sloshval.sweeps`: paths, ranges, stepped-sine chains, metrics, jumps,
outputs, resume, independence of the worker count, and bad input that writes nothing."""

import dataclasses
import json
import math
import os
import textwrap

import numpy as np
import pandas as pd
import pytest

import sloshval
from sloshval.engines.mujoco import steps as mujoco_steps
from sloshval.inputs.excitation.analytic import Harmonic, Sawtooth, excitation_period
from sloshval.inputs.scenario import load_scenario
from sloshval.sweeps import rules as sweep_rules
from sloshval.sweeps import run as sweep_run
from sloshval.sweeps.chains import run_chain
from sloshval.sweeps.core import sweep
from sloshval.sweeps.jumps import find_jumps
from sloshval.sweeps.paths import parse_vary, set_value, valid_paths
from sloshval.sweeps.plan import ChainSpec, plan_sweep
from sloshval.sweeps.points import PointJob, point_job, point_metrics, run_scipy_point, section_period
from sloshval.sweeps.rules import PERIOD_MAX

SCENARIO = """
    name = "sweep-small"
    [params]
    delta1 = 0.02
    delta2 = 0.02
    [initial]
    x = [0.0, 0.0]
    v = [0.0, 0.0]
    [excitation]
    kind = "harmonic"
    axis = "x"
    amplitude = 0.4
    omega = 1.9
    phase = 0.3
    [run]
    t_end = 10.0
    dt_out = 0.1
    scipy_rtol = 1e-9
    scipy_atol = 1e-10
"""

SUM = """
    name = "sweep-sum"
    [params]
    delta1 = 0.02
    [[excitation]]
    kind = "harmonic"
    axis = "x"
    amplitude = 0.2
    omega = 1.0
    [[excitation]]
    kind = "harmonic"
    axis = "x"
    amplitude = 0.1
    omega = 3.0
    [run]
    t_end = 10.0
"""

RANDOM = """
    name = "sweep-random"
    [params]
    delta1 = 0.02
    [excitation]
    kind = "random"
    axis = "x"
    rms = 0.2
    omega_min = 0.5
    omega_max = 2.5
    seed = 3
    count = 8
    [run]
    t_end = 10.0
    dt_out = 0.1
"""


@pytest.fixture
def scenario(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(textwrap.dedent(SCENARIO))
    return str(path)


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return str(path)


# ---------------------------------------------------------------- paths and ranges
def test_range_includes_stop_on_the_grid_and_lists_keep_their_values():
    assert parse_vary("excitation.omega=1.6:1.8:0.05").values == (1.6, 1.65, 1.7, 1.75, 1.8)
    assert parse_vary("excitation.omega=1.6:1.79:0.05").values == (1.6, 1.65, 1.7, 1.75)
    assert parse_vary("excitation.omega=2:1.8:-0.1").values == (2.0, 1.9, 1.8)
    assert parse_vary("params.delta1=0.01,0.03").values == (0.01, 0.03)


@pytest.mark.parametrize("text, match", [
    ("excitation.omega", "PATH=START:STOP:STEP"),
    ("excitation.omega=", "PATH=START:STOP:STEP"),
    ("excitation.omega=1:2", "three numbers"),
    ("excitation.omega=1:2:0", "STEP must be nonzero"),
    ("excitation.omega=1:2:-0.1", "point from START to STOP"),
    ("excitation.omega=1:x:0.1", "'x' is not a number"),
    ("excitation.omega=1,nan", "must be finite"),
    ("excitation.omega=1,1", "given twice"),
    ("excitation.omega=0:1e9:1e-3", "at most 100000"),
])
def test_bad_ranges_are_refused(text, match):
    with pytest.raises(ValueError, match=match):
        parse_vary(text)


def test_bad_path_lists_the_valid_ones(scenario):
    sc = load_scenario(scenario)
    with pytest.raises(ValueError, match=r"unknown PATH 'excitation.omeg' \(did you mean `excitation.omega`\?\).*"
                                         r"params.delta1.*excitation.amplitude"):
        plan_sweep(sc, "excitation.omeg=1:2:0.5")
    for bad in ("params.gamma=1,2", "excitation[1].omega=1,2", "excitation.axis=1,2", "omega=1,2"):
        with pytest.raises(ValueError, match="unknown PATH"):
            plan_sweep(sc, bad)


def test_paths_of_a_sum_name_each_entry(tmp_path):
    sc = load_scenario(_write(tmp_path, "sum.toml", SUM))
    paths = valid_paths(sc)
    assert "excitation[1].omega" in paths and "excitation[0].amplitude" in paths
    changed = set_value(sc, "excitation[1].omega", 4.0)
    assert [t.omega for t in changed.excitation.terms()] == [1.0, 4.0]
    assert [t.omega for t in set_value(sc, "excitation.omega", 2.0).excitation.terms()] == [2.0, 3.0]
    assert set_value(sc, "params.n", 4.0).params.n == 4
    with pytest.raises(ValueError, match=r"params.n: values must be integers, got 4.5"):
        set_value(sc, "params.n", 4.5)
    with pytest.raises(ValueError, match=r"--vary params.mu=1.5: `mu` must lie in \(0, 1\)"):
        plan_sweep(sc, "params.mu=0.5,1.5")


def test_excitation_period_of_periodic_kinds_only():
    assert excitation_period(Harmonic(axis="x", amplitude=1.0, omega=2.0)) == pytest.approx(math.pi)
    assert excitation_period(Sawtooth(axis="x", p0=1.0, a=0.8)) == pytest.approx(3.2)
    two = Harmonic(axis="x", amplitude=1.0, omega=1.0) + Harmonic(axis="x", amplitude=1.0, omega=1.5)
    assert excitation_period(two) == pytest.approx(4 * math.pi)  # 2 pi and 4 pi / 3: common period 4 pi
    odd = Harmonic(axis="x", amplitude=1.0, omega=1.0) + Harmonic(axis="x", amplitude=1.0, omega=math.sqrt(2))
    assert excitation_period(odd) is None


def test_non_periodic_excitation_needs_start_scenario_and_times(tmp_path):
    path = _write(tmp_path, "random.toml", RANDOM)
    with pytest.raises(ValueError, match="needs a periodic excitation .*random.*--start scenario"):
        plan_sweep(path, "excitation.rms=0.1,0.2", engine="scipy-eq14")
    with pytest.raises(ValueError, match="give --measure-time"):
        plan_sweep(path, "excitation.rms=0.1,0.2", engine="scipy-eq14", start="scenario")
    res = sweep(path, "excitation.rms=0.1,0.2", engine="scipy-eq14", start="scenario", settle_time=2.0,
                   measure_time=3.0, workers=1)
    assert res.summary["continuation"]["available"] is False and "not periodic" in res.summary["continuation"]["reason"]
    pts = res.points
    assert list(pts["direction"]) == ["none", "none"] and list(pts["start"]) == ["scenario", "scenario"]
    assert pts["period"].isna().all() and all(len(p) == 0 for p in pts["poincare"])
    # nearly linear (|x1| < 0.35: the wall force beta x1^11 is below 2e-5 of the pendulum's linear restoring
    # force lam x1): the response doubles with the force to that relative accuracy
    assert pts["x1_max"][1] < 0.35
    assert pts["x1_max"][1] == pytest.approx(2 * pts["x1_max"][0], rel=1e-4)


# ---------------------------------------------------------------- the chains
def test_stepped_sine_continues_state_and_forcing_phase(scenario):
    plan = plan_sweep(scenario, "excitation.omega=1.8,2.0,2.2", direction="up", engine="scipy-eq14",
                         settle=3, measure=2)
    (spec,) = plan.chains
    res = run_chain(spec)
    assert [p["start"] for p in res["points"]] == ["scenario", "previous", "previous"]
    # the second point started from the first one's final state: rerun it by hand from there
    x_end = res["states"][0]
    job = point_job(spec, 1, x_end[:2], x_end[2:], "previous")
    x, final = run_scipy_point(spec, job)
    assert np.array_equal([*final[0], *final[1]], res["states"][1])
    # every point lasts whole forcing periods: the force at its end is the force the next point starts with
    for i in range(3):
        j = point_job(spec, i, (0, 0), (0, 0), "scenario")
        f = j.scenario.excitation
        assert f.force(j.t_end)[0] == pytest.approx(f.force(0.0)[0], abs=1e-12)
        assert j.t_end == pytest.approx(5 * 2 * math.pi / spec.values[i], rel=1e-14)
    assert [p["excitation.omega"] for p in res["points"]] == [1.8, 2.0, 2.2]
    down = plan_sweep(scenario, "excitation.omega=1.8,2.0,2.2", direction="down", engine="scipy-eq14").chains
    assert down[0].values == (2.2, 2.0, 1.8)


def test_point_metrics_from_a_known_window():
    spec = ChainSpec(scenario=None, engine="scipy", swept="s", values=(1.0,), outer=(), direction="up",
                        start="previous", settle=0, measure=4, settle_time=None, measure_time=None, timestep=None,
                        bound=100.0)
    job = PointJob(scenario=None, x0=(0, 0), v0=(0, 0), start="scenario", dt=0.25, n_settle=0, n_measure=16,
                       per_period=4)
    t = np.arange(17) * 0.25
    x1 = 1.5 * np.sin(2 * np.pi * t + 0.2)
    x = np.column_stack([x1, -0.5 * x1])
    m = point_metrics(spec, job, x, None)
    assert m["x1_max"] == pytest.approx(np.max(np.abs(x1))) and m["x2_max"] == pytest.approx(0.5 * m["x1_max"])
    assert m["impacts"] == 8  # |x1| leaves (-1, 1) twice per period, four periods
    assert m["period"] == 1 and len(m["poincare"]) == 5 and not m["diverged"]
    x2 = x.copy()
    x2[::8, 0] += 0.5  # every other section point moves: period 2
    assert point_metrics(spec, job, x2, None)["period"] == 2
    x3 = x.copy()
    x3[-1, 0] = 150.0
    m3 = point_metrics(spec, job, x3, None)
    assert m3["diverged"] and "bound" in m3["error"] and math.isnan(m3["x1_max"])


def test_jumps_stand_out_against_the_local_trend():
    ys = [0.6, 0.7, 0.8, 0.9, 1.0, 0.25, 0.13, 0.09, 0.07, 0.06]
    pts = [{"direction": "up", "s": 1.0 + 0.1 * i, "x1_max": y} for i, y in enumerate(ys)]
    (j,) = find_jumps(pts, "s")
    assert j["from"] == pytest.approx(1.4) and j["to"] == pytest.approx(1.5) and j["kind"] == "down"
    smooth = [{"direction": "up", "s": float(i), "x1_max": 0.5 + 0.02 * i} for i in range(10)]
    assert find_jumps(smooth, "s") == []


def test_results_do_not_depend_on_thread_or_process_count(scenario):
    """MuJoCo lockstep on 1 and 2 threads and each chain alone; scipy in 1 and 2 processes: bit for bit."""
    kw = dict(settle=2, measure=2, direction="both", continuation=False)
    vary = ["excitation.omega=1.9,2.1", "excitation.amplitude=0.3,0.4"]
    a = sweep(scenario, vary, engine="mujoco-tree", workers=1, **kw)
    b = sweep(scenario, vary, engine="mujoco-tree", workers=2, **kw)
    alone = [run_chain(spec) for spec in a.plan.chains]
    cols = ["x1_max", "x2_max", "x1_rms", "x2_rms", "impacts"]
    assert len(a.points) == 8
    assert a.points[cols].equals(b.points[cols])
    assert [c["states"] for c in a.chains] == [c["states"] for c in b.chains] == [c["states"] for c in alone]
    c = sweep(scenario, vary, engine="scipy-eq14", workers=1, **kw)
    d = sweep(scenario, vary, engine="scipy-eq14", workers=2, **kw)
    assert c.points[cols].equals(d.points[cols]) and [x["states"] for x in c.chains] == [x["states"] for x in d.chains]


def test_tol_chooses_each_chains_timestep_by_step_doubling(scenario, monkeypatch):
    """--tol: the first point of each chain at h and 2h; the chosen h meets the tolerance asked, is
    coarser than the default, and its x1_max agrees with a run at a quarter of it within tol; an
    impossible-looking tol makes the chooser shrink h (more tries); thread counts do not matter."""
    kw = dict(settle=6, measure=3, direction="both", continuation=False)
    vary = ["excitation.omega=1.9,2.1", "excitation.amplitude=0.4"]
    default = sweep(scenario, vary, engine="mujoco-tree", workers=1, **kw)
    tol = 1e-3  # an engineering tolerance in x1_max (wall angles): the one the sweep benchmark asks for
    a = sweep(scenario, vary, engine="mujoco-tree", workers=1, tol=tol, **kw)
    b = sweep(scenario, vary, engine="mujoco-tree", workers=2, tol=tol, **kw)
    ts = a.summary["timestep"]
    assert ts["tol"] == tol and len(ts["chains"]) == 2
    for chain, choice in zip(a.chains, ts["chains"]):
        assert choice["met"] and choice["error_estimate"] <= tol
        assert choice["timestep"] > 2 * default.chains[0]["meta"]["timestep"][1]
        # every point keeps it: each point's sampling (K samples a period) is fitted to the step, so a
        # point runs on T / (K nsub), below h by at most a factor K / (K + 1) (K >= T / dt_out: here
        # T = 2 pi / 2.1 over dt_out 0.1, K >= 29; plus rounding)
        lo, hi = chain["meta"]["timestep"]
        assert choice["ran"] == [lo, hi]
        assert choice["timestep"] * 29 / 30 < lo <= hi <= choice["timestep"] * (1 + 1e-12)
    assert [c["states"] for c in a.chains] == [c["states"] for c in b.chains]
    # the truth at a quarter of the chosen step: within tol (RK4's error at h/4 is 1/256 of that at h)
    fine = sweep(scenario, vary, engine="mujoco-tree", workers=1, timestep=ts["chains"][0]["timestep"] / 4, **kw)
    err = (a.points["x1_max"] - fine.points["x1_max"]).abs().max()
    assert err <= tol, err
    # a first guess far too coarse (half the sampling interval) is refined until the estimate meets tol
    monkeypatch.setattr(mujoco_steps, "accuracy_timestep", lambda *a, **k: 1.0)
    tight = sweep(scenario, ["excitation.omega=1.9", "excitation.amplitude=0.4"], engine="mujoco-tree",
                     workers=1, tol=1e-7, direction="up", **{k: v for k, v in kw.items() if k != "direction"})
    (choice,) = tight.summary["timestep"]["chains"]
    first = tight.chains[0]["timestep_choice"]["tries"][0]
    assert choice["tries"] > 1 and choice["met"] and choice["error_estimate"] <= 1e-7 < first["estimate"]
    assert choice["timestep"] < first["timestep"]


def test_python_api_returns_points_jumps_and_a_plot(scenario, tmp_path):
    res = sloshval.sweep(scenario, vary="excitation.omega=1.9,2.1", direction="up", engine="scipy-eq14",
                         settle=2, measure=2, workers=1, continuation=False)
    assert isinstance(res.points, pd.DataFrame) and list(res.points["excitation.omega"]) == [1.9, 2.1]
    assert res.jumps == [] or all("from" in j for j in res.jumps)
    png = res.plot(tmp_path / "a.png")
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and os.path.getsize(tmp_path / "a.png") == len(png)


# ---------------------------------------------------------------- the command

def test_cli_writes_parquet_json_png_and_resumes(scenario, tmp_path, cli):
    out = tmp_path / "out"
    argv = ["sweep", scenario, "--vary", "excitation.omega=1.9:2.0:0.1", "--vary", "excitation.amplitude=0.3,0.4",
            "--engine", "scipy-eq14", "--settle", "2", "--measure", "2", "--out", str(out), "--workers", "1",
            "--no-continuation"]
    code, text, err = cli(*argv, "--json")
    assert code == 0, err
    s = json.loads(text)
    assert s["chains"] == 4 and s["point_count"] == 8 and s["reused_chains"] == 0 and len(s["points"]) == 8
    assert {"excitation.omega", "excitation.amplitude", "x1_max", "poincare", "period"} <= set(s["points"][0])
    files = sorted(os.listdir(out))
    chains = [f for f in files if f.startswith("chain-")]
    assert len(chains) == 4 and {"points.parquet", "sweep.json", "sweep.png"} <= set(files)
    assert not [f for f in files if ".tmp" in f]
    df = pd.read_parquet(out / "points.parquet")
    assert len(df) == 8 and {"direction", "index", "excitation.omega", "excitation.amplitude", "x1_max", "x2_max",
                              "x1_rms", "x2_rms", "impacts", "poincare", "period", "diverged"} <= set(df.columns)
    assert sorted(set(df["direction"])) == ["down", "up"]
    summary = json.loads((out / "sweep.json").read_text())
    assert [a["path"] for a in summary["axes"]] == ["excitation.omega", "excitation.amplitude"]
    # rerun: everything reused, the same table
    code, text, err = cli(*argv, "--json")
    assert code == 0 and json.loads(text)["reused_chains"] == 4
    # one chain lost: only it is computed again, the result is identical
    os.remove(out / chains[1])
    code, text, err = cli(*argv)
    assert code == 0 and "(3 chains reused, 1 computed)" in text
    assert pd.read_parquet(out / "points.parquet").equals(df)
    # a different settle is a different chain: nothing reused
    other = [a if a != "2" or argv[i - 1] != "--settle" else "3" for i, a in enumerate(argv)]
    assert other != argv
    code, text, err = cli(*other, "--json")
    assert code == 0 and json.loads(text)["reused_chains"] == 0


@pytest.mark.parametrize("extra, match", [
    (["--vary", "excitation.omeg=1:2:0.5"], "unknown PATH 'excitation.omeg'"),
    (["--vary", "excitation.omega=1:2:0"], "STEP must be nonzero"),
    (["--vary", "excitation.omega=1,2", "--vary", "excitation.omega=3,4"], "names a PATH twice"),
    (["--vary", "excitation.omega=1,2", "--settle", "x"], "--settle must be an integer, got 'x'"),
    (["--vary", "excitation.omega=1,2", "--settle", "-1"], "--settle must be an integer >= 0, got -1"),
    (["--vary", "excitation.omega=1,2", "--measure", "0"], "--measure must be an integer >= 1, got 0"),
    (["--vary", "excitation.omega=1,2", "--engine", "mujoco-tre"],
     "--engine must be one of .*did you mean 'mujoco-tree'"),
    (["--vary", "excitation.omega=1,2", "--engine", "sttt"], "--engine must be one of"),
    (["--vary", "excitation.omega=1,2", "--direction", "sideways"], "--direction must be one of up, down, both"),
    (["--vary", "excitation.omega=1,2", "--start", "zero"], "--start must be 'previous'"),
    (["--vary", "excitation.omega=1,2", "--timestep", "0"], "--timestep must be a finite number > 0"),
    (["--vary", "excitation.omega=1,2", "--tol", "nan"], "--tol must be a finite number > 0, got 'nan'"),
    (["--vary", "excitation.omega=1,2", "--tol", "1e-3", "--engine", "scipy"],
     "--tol chooses the MuJoCo timestep .* got --tol 0.001 with --engine scipy"),
    (["--vary", "excitation.omega=1,2", "--tol", "1e-3", "--timestep", "1e-3"], "give it or --timestep, not both"),
    (["--vary", "excitation.omega=1,2", "--bound", "inf"], "--bound must be a finite number > 0"),
    (["--vary", "excitation.omega=1,2", "--workers", "0"], "--workers must be an integer >= 1, got 0"),
    (["--vary", "excitation.omega=1,2", "--workers", "two"], "--workers must be an integer >= 1, got 'two'"),
    (["--vary", "excitation.omega=1,2", "--settle-time", "3"], "are for non-periodic excitations"),
    (["--vary", "excitation.omega=1,2", "--scheduler", "nowhere"], "--scheduler must be 'local' or a Dask"),
    (["--vary", "excitation.omega=1,2", "--scheduler", "tcp://127.0.0.1:99999"], "--scheduler must be 'local'"),
    (["--vary", "excitation.omega=-1,2"], r"--vary excitation.omega=-1.0: `harmonic.omega` must be >= 0"),
    (["--vary", "excitation.omega=1,2", "--rrd", "x.txt"], r"--rrd 'x.txt': the file name must end in .rrd"),
    (["--vary", "excitation.omega=1,2", "--rrd", "/nonexistent-folder/x.rrd"], r"--rrd '/nonexistent-folder/x.rrd': the folder '/nonexistent-folder' does not exist"),
    ([], "--vary is needed"),
])
def test_bad_input_is_one_line_and_writes_nothing(scenario, tmp_path, cli, extra, match):
    out = tmp_path / "out"
    code, text, err = cli("sweep", scenario, *extra, "--out", str(out), "--quiet")
    assert code == 2 and text == ""
    assert len(err.strip().splitlines()) == 1 and err.startswith("sloshval sweep: error: ")
    import re

    assert re.search(match, err), err
    assert not out.exists()


def test_unreachable_scheduler_is_one_line_and_writes_nothing(scenario, tmp_path, cli):
    import socket

    with socket.socket() as s:  # a free port with nobody listening
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = tmp_path / "out"
    code, text, err = cli("sweep", scenario, "--vary", "excitation.omega=1,2", "--scheduler",
                              f"127.0.0.1:{port}", "--out", str(out), "--quiet")
    assert code == 2 and "cannot connect to a Dask scheduler" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_out_that_is_a_file_is_refused(scenario, tmp_path, cli):
    f = tmp_path / "file"
    f.write_text("x")
    code, text, err = cli("sweep", scenario, "--vary", "excitation.omega=1,2", "--out", str(f), "--quiet")
    assert code == 2 and "is not a folder" in err and f.read_text() == "x"


def test_rrd_holds_the_curves_and_each_points_orbit(scenario, tmp_path, cli):
    from rerun.chunk import RrdReader

    rrd = tmp_path / "sweep.rrd"
    code, text, err = cli("sweep", scenario, "--vary", "excitation.omega=1.9,2.1", "--engine",
                              "scipy-eq14", "--settle", "2", "--measure", "2", "--workers", "1", "--no-continuation",
                              "--rrd", str(rrd), "--quiet")
    assert code == 0, err
    paths = {c.entity_path for c in RrdReader(str(rrd)).stream().to_chunks()}
    assert {"/sweep/curves/up", "/sweep/curves/down", "/sweep/orbits/up/0000", "/sweep/orbits/down/0001"} <= paths


def _old_absolute_period(section, tol=2e-3):
    """The former rule: absolute 2e-3 in x1, whatever the response's size."""
    for k in range(1, PERIOD_MAX + 1):
        if section.size - 1 < 2 * k:
            break
        if np.max(np.abs(section[k:] - section[:-k])) <= tol:
            return k
    return None


def test_period_is_relative_to_the_response_scale():
    j = np.arange(31)
    # a small period-1 orbit (x1_max 0.079, its section near 0.05) with a decaying transient of 2.8e-3 beating with
    # a free mode at a third of the forcing frequency, as measured at omega = 2.42 just after the up jump of the demo:
    # every 3rd section point is close, so the absolute rule called it period 3
    transient = 2.8e-3 * 0.97 ** j * np.cos(2 * np.pi * j / 3 + 0.4) + 1e-4 * np.sin(0.2 * j)
    section = 0.05 + transient
    assert _old_absolute_period(section) == 3
    assert section_period(section, 0.079) is None  # 3.5 % of its amplitude: a transient, not period 3
    # a small genuine period-2 orbit (x1_max 0.01): the absolute rule calls it period 1
    small2 = 5e-3 + 8e-4 * (-1.0) ** j
    assert _old_absolute_period(small2) == 1
    assert section_period(small2, 0.01) == 2
    # the verdict does not depend on the units of x1: the same sections scaled up or down
    for f in (1e-3, 1.0, 1e3):
        assert section_period(f * small2, f * 0.01) == 2
        assert section_period(f * section, f * 0.079) is None
        assert section_period(f * (0.05 + 1e-5 * np.sin(0.3 * j)), f * 0.079) == 1
    # a response at rest is period 1 (the floor keeps the tolerance from vanishing with the scale)
    assert section_period(np.zeros(31), 0.0) == 1


def test_chain_key_follows_the_metric_rules_and_the_default_timestep_rule(scenario, monkeypatch):
    # a chain file holds metrics (period) and a trajectory made under the rules of its day: a rerun under other rules
    # must compute the chain again, not reuse it
    from sloshval.engines.mujoco import steps as mujoco_steps

    def key(engine):
        return plan_sweep(scenario, "excitation.omega=1.8,2.0", direction="up", engine=engine).chains[0].key

    base_scipy, base_mujoco = key("scipy-eq14"), key("mujoco-tree")
    monkeypatch.setattr(sweep_rules, "PERIOD_TOL", 1e-3)
    assert key("scipy-eq14") != base_scipy
    monkeypatch.undo()
    assert key("scipy-eq14") == base_scipy and key("mujoco-tree") == base_mujoco
    # the RK4 rule as the default timestep reads it (``wall_timestep``: WALL_RULES, WALL_STEP_COEF's value)
    coef, fitted, largest = mujoco_steps.WALL_RULES["RK4"]
    monkeypatch.setitem(mujoco_steps.WALL_RULES, "RK4", (coef * 1.5, fitted, largest))
    assert key("mujoco-tree") != base_mujoco and key("scipy-eq14") == base_scipy


def _chain_key(path, integrator, engine="mujoco-tree"):
    sc = load_scenario(path)
    sc = sc.replace(options=dataclasses.replace(sc.options, mujoco_integrator=integrator))
    return plan_sweep(sc, "excitation.omega=1.8,2.0", direction="up", engine=engine).chains[0].key


def test_chain_key_covers_the_integrator_and_its_own_timestep_rule(scenario, monkeypatch):
    # a chain run with Euler steps by Euler's wall rule, not RK4's: its key must change with that rule (and with
    # the integrator), or a rerun of the sweep in the same --out would reuse a chain stepped by a stale rule
    keys = {name: _chain_key(scenario, name) for name in ("RK4", "Euler", "implicitfast")}
    assert len(set(keys.values())) == 3  # keys that differ only by the integrator differ
    assert _chain_key(scenario, "Euler", "mujoco") != _chain_key(scenario, "RK4", "mujoco")
    physical = load_scenario(scenario).params.to_physical()
    before = mujoco_steps.wall_timestep(physical.n, 1.0, 1.1, "tree", physical.time_scale, "Euler")
    coef, fitted, largest = mujoco_steps.WALL_RULES["Euler"]
    monkeypatch.setitem(mujoco_steps.WALL_RULES, "Euler", (coef * 2.0, fitted, largest))
    # (the patched constant is the one Euler's default timestep is computed from: the key follows the computation)
    assert mujoco_steps.wall_timestep(physical.n, 1.0, 1.1, "tree", physical.time_scale, "Euler") == 2.0 * before
    assert _chain_key(scenario, "Euler") != keys["Euler"]
    assert _chain_key(scenario, "RK4") == keys["RK4"]
    monkeypatch.setitem(mujoco_steps.WALL_RULES, "Euler", (coef, fitted * 10.0, largest))  # the error it was fit to
    assert _chain_key(scenario, "Euler") != keys["Euler"] and _chain_key(scenario, "RK4") == keys["RK4"]
    monkeypatch.undo()
    monkeypatch.setitem(mujoco_steps.INTEGRATOR_ORDER, "Euler", 2)  # the order --tol's search uses
    assert _chain_key(scenario, "Euler") != keys["Euler"] and _chain_key(scenario, "RK4") == keys["RK4"]
    monkeypatch.undo()
    assert {name: _chain_key(scenario, name) for name in keys} == keys


def test_a_failed_continuation_is_not_kept_and_a_kept_one_says_what_it_cost(scenario, tmp_path, monkeypatch):
    calls = []

    def failing(plan, chains=None):
        calls.append("failed")
        return {"available": False, "model": "eq14", "folds": [],
                "branches": [{"available": False, "reason": "shooting failed"}]}

    kw = dict(engine="scipy-eq14", direction="up", settle=2, measure=2, workers=1, out=str(tmp_path / "out"))
    monkeypatch.setattr(sweep_run, "continue_theory", failing)
    sweep(scenario, "excitation.omega=1.8,1.9", **kw)
    sweep(scenario, "excitation.omega=1.8,1.9", **kw)
    assert calls == ["failed", "failed"]  # computed again, not reused
    assert not list((tmp_path / "out").glob("continuation-*.json"))

    def ok(plan, chains=None):  # a continuation that succeeded (its content does not matter to the store)
        calls.append("ok")
        return {"available": True, "model": "eq14", "folds": [], "branches": [{"available": True, "values": [1.8, 1.9], "x1_max": [0.1, 0.1], "x2_max": [0.1, 0.1], "max_modulus": [0.5, 0.5], "stable": [True, True], "folds": [], "message": "", "converged": True, "model": "eq14"}]}

    monkeypatch.setattr(sweep_run, "continue_theory", ok)
    first = sweep(scenario, "excitation.omega=1.8,1.9", **kw).continuation
    again = sweep(scenario, "excitation.omega=1.8,1.9", **kw).continuation
    assert calls[2:] == ["ok"] and first["available"] and len(list((tmp_path / "out").glob("continuation-*.json"))) == 1
    assert again["compute_wall_s"] == first["compute_wall_s"] >= 0  # the cost of computing it, kept with it


def test_the_plot_says_what_each_direction_and_point_is(scenario, tmp_path, monkeypatch):
    """The legend names the chains by what they do, and the points that are not period-1 motions are marked
    as period k or irregular (``period`` None on a periodic excitation)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sloshval.sweeps.output import DIRECTION_LABELS

    res = sloshval.sweep(scenario, vary="excitation.omega=1.9,2.0,2.1", direction="up", engine="scipy-eq14",
                         settle=2, measure=2, workers=1, continuation=False)
    pts = res.chains[0]["points"]
    pts[0]["period"], pts[1]["period"], pts[2]["period"] = 1, 2, None
    labels = []
    real = plt.Figure.savefig

    def keep(fig, *args, **kwargs):
        labels.extend(t.get_text() for t in fig.axes[0].get_legend().get_texts())
        return real(fig, *args, **kwargs)

    monkeypatch.setattr(plt.Figure, "savefig", keep)
    res.plot(tmp_path / "a.png")
    assert labels == [DIRECTION_LABELS["up"], "period 2", "irregular (no period up to 8)"]
