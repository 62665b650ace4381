"""Hostile and careless input, one table per class: each case asserts the exit status, one message line
naming the input, no traceback, no file written (or the whole set), no temporary file left.

Classes: silent wrong results; partial, mixed or stray output; crashes and hangs; messages and
conventions. The fault injection (two commands interleaved on one --out, a signal at each stage of
writing) is in tests/commands/test_faults.py, the property-based scenario test in tests/inputs/test_scenario_fuzz.py.
"""

import json
import math
import os
import re
import signal
import socket
import stat
import subprocess
import sys
import textwrap
import time

import pytest

import sloshval as sv
import sloshval.engines.scipy as scipy_engine
import sloshval.theory.orbits.forced as forced_orbits
from sloshval.cli import main
from sloshval.core import atomic
from sloshval.core.errors import AccuracyWarning, InputError

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DATA = os.path.join(ROOT, "tests", "data")
FUNCS = os.path.join(DATA, "excitation_functions.py")
VENV_BIN = os.path.dirname(sys.executable)

BASE = """
    name = "base"
    [initial]
    x = [1.1, 0.0]
    v = [0.0, 0.0]
    [run]
    t_end = 2.0
    dt_out = 0.1
    engines = ["scipy-eq14"]
"""


def scenario_text(run_extra: str = "", params: str = "", initial: str = "x = [1.1, 0.0]\nv = [0.0, 0.0]",
                  excitation: str = "") -> str:
    return (f'name = "case"\n[params]\n{params}\n[initial]\n{initial}\n{excitation}\n'
            f'[run]\nt_end = 2.0\ndt_out = 0.1\nengines = ["scipy-eq14"]\n{run_extra}\n')


def stray(folder) -> list[str]:
    """Temporary entries left anywhere under ``folder``."""
    out = []
    for root, dirs, files in os.walk(folder):
        out += [os.path.join(root, n) for n in dirs + files if atomic.is_temporary(n) or ".tmp" in n]
    return out



def assert_one_line_error(code, out, err, match, status=2, command="run"):
    assert code == status, err
    assert err.startswith(f"sloshval {command}: error: "), err
    assert err.count("\n") == 1, err  # one line
    assert "Traceback" not in err
    assert re.search(match, err), err


# ------------------------------------------------------------------ silent wrong results
SILENT = [
    ("systemexit-at-import", f'[excitation]\nkind = "python"\ntarget = "{DATA}/exits_on_import.py:force"\n',
     r"does not import: it called sys.exit\(0\)"),
    ("systemexit-mid-run", f'[excitation]\nkind = "python"\ntarget = "{FUNCS}:exits_late"\n',
     r"scenario 'case': engine `scipy-eq14`: .*exits_late.* failed at t_bar=1\.\d+: it called sys\.exit\(0\)"),
    ("loose-rtol", "", r"`scipy_rtol` must lie in \(0, 0\.001\]"),
]


@pytest.mark.parametrize("name,excitation,match", SILENT, ids=[s[0] for s in SILENT])
def test_silent_wrong_results_become_errors(tmp_path, cli, name, excitation, match):
    extra = "scipy_rtol = 0.5\n" if name == "loose-rtol" else ""
    path = tmp_path / "s.toml"
    path.write_text(scenario_text(run_extra=extra, excitation=excitation))
    out_dir = tmp_path / "out"
    code, out, err = cli(["run", str(path), "--allow-python", "--out", str(out_dir)])
    assert_one_line_error(code, out, err, match)
    assert not out_dir.exists() and not stray(tmp_path)


def test_engines_disagreeing_warn_and_fail_under_strict(tmp_path, cli):
    path = tmp_path / "s.toml"
    path.write_text(scenario_text().replace('engines = ["scipy-eq14"]', 'engines = ["scipy", "mujoco-tree"]')
                    .replace("t_end = 2.0", "t_end = 0.5"))
    out_dir = tmp_path / "out"
    # the two solve the same equations; at the default tolerance they agree (no warning)
    code, out, err = cli(["run", str(path), "--json"])
    assert code == 0 and err == "" and json.loads(out)["disagreements"] == []
    # at a tolerance far below MuJoCo's RK4 error they disagree: a warning, exit 0, files written
    code, out, err = cli(["run", str(path), "--tolerance", "1e-15", "--out", str(out_dir)])
    assert code == 0 and "warning: engines scipy and mujoco-tree disagree: max |dx|" in err
    assert sorted(os.listdir(out_dir)) == ["mujoco-tree.csv", "scipy.csv"]
    # --strict: exit status 1, one error line, nothing written
    strict_dir = tmp_path / "strict"
    code, out, err = cli(["run", str(path), "--tolerance", "1e-15", "--strict", "--out", str(strict_dir),
                                      "--json"])
    assert code == 1 and "sloshval run: error: --strict: 1 engine pair(s) disagree" in err
    assert json.loads(out)["error"]["field"] == "--tolerance"
    assert not strict_dir.exists() and not stray(tmp_path)


# ------------------------------------------------------------------ partial, mixed or stray output
def _targets(tmp_path):
    (tmp_path / "out_with_dir").mkdir()
    (tmp_path / "out_with_dir" / "scipy.csv").mkdir()  # the second engine's file is a folder
    (tmp_path / "a_dir.rrd").mkdir()
    (tmp_path / "plain_file").write_text("x")
    os.mkfifo(tmp_path / "fifo.rrd")


OUTPUTS = [
    (["--engine", "scipy-eq14", "--engine", "scipy", "--out", "out_with_dir"],
     r"--out '.*out_with_dir': '.*scipy.csv' is a folder, where sloshval writes a file"),
    (["--out", "plain_file"], r"--out '.*plain_file' is not a folder"),
    (["--rrd", "a_dir.rrd"], r"--rrd '.*a_dir.rrd' is a folder"),
    (["--rrd", "fifo.rrd"], r"--rrd '.*fifo.rrd' is not a regular file"),
    (["--rrd", "missing/run.rrd"], r"--rrd '.*missing/run.rrd': the folder '.*missing' does not exist"),
    (["--rrd", "run.txt"], r"--rrd '.*run.txt': the file name must end in \.rrd"),
    (["--rrd", "/proc/sloshval-test.rrd"], r"--rrd '/proc/sloshval-test.rrd': cannot write into the folder '/proc'"),
    (["--out", "/proc/sloshval-test"], r"--out '/proc/sloshval-test': cannot write into the folder '/proc'"),
]


@pytest.mark.parametrize("extra,match", OUTPUTS, ids=[m for _, m in OUTPUTS])
def test_output_targets_are_checked_before_computing(tmp_path, cli, monkeypatch, extra, match):
    _targets(tmp_path)
    path = tmp_path / "s.toml"
    path.write_text(scenario_text())
    extra = [str(tmp_path / a) if k and extra[k - 1] in ("--out", "--rrd") and not a.startswith("/") else a
             for k, a in enumerate(extra)]
    before = sorted(os.listdir(tmp_path))
    calls = []
    monkeypatch.setattr("sloshval.commands.run.run_engine", lambda *a: calls.append(a))
    code, out, err = cli(["run", str(path), *extra])
    assert_one_line_error(code, out, err, match)
    assert calls == []  # refused before any engine ran
    assert sorted(os.listdir(tmp_path)) == before and os.listdir(tmp_path / "out_with_dir") == ["scipy.csv"]
    assert not stray(tmp_path)


@pytest.mark.parametrize("argv,match,command", [
    (["validate", "--case", "energy.scipy", "--report", "PLAIN"], r"--report '.*plain_file' is not a folder",
     "validate"),
    (["validate", "--case", "energy.scipy", "--report", "/proc/sloshval-report"],
     r"--report '/proc/sloshval-report': cannot write into the folder '/proc'", "validate"),
    (["validate", "--case", "energy.scipy", "--rrd", "DIR"], r"--rrd '.*a_dir.rrd' is a folder", "validate"),
    (["validate", "--case", "energy.scipy", "--rrd", "v.txt"], r"--rrd 'v.txt': the file name must end in \.rrd",
     "validate"),
    (["validate", "--jobs", "0"], r"--jobs must be an integer >= 1, got 0", None),
    (["validate", "--jobs", "-3"], r"--jobs must be an integer >= 1, got -3", None),
])
def test_validate_outputs_and_jobs_are_refused_up_front(tmp_path, cli, monkeypatch, argv, match, command):
    _targets(tmp_path)
    monkeypatch.chdir(tmp_path)
    argv = [{"PLAIN": str(tmp_path / "plain_file"), "DIR": str(tmp_path / "a_dir.rrd")}.get(a, a) for a in argv]
    monkeypatch.setattr("sloshval.commands.validate.run_cases", lambda *a, **k: pytest.fail("cases ran"))
    code, out, err = cli(argv)
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err and re.search(match, err), err
    assert not stray(tmp_path)


def test_report_files_get_the_normal_mode_and_appear_as_a_set(tmp_path):
    from sloshval.validation.report import write_report

    old = os.umask(0o022)
    try:
        report = {"summary": {"total": 0, "pass": 0, "discrepancy": 0, "skipped": 0, "fail": 0}, "wall_s": 0.0,
                  "versions": {"sloshval": "x"}, "cases": []}
        write_report(str(tmp_path / "rep"), report, {})
        write_report(str(tmp_path / "rep"), report, {})  # into an existing report: replaced whole
    finally:
        os.umask(old)
    names = sorted(os.listdir(tmp_path / "rep"))
    assert names == ["figures", "report.json", "report.md"]
    for name in ("report.json", "report.md"):
        assert stat.S_IMODE(os.stat(tmp_path / "rep" / name).st_mode) == 0o644
    assert stat.S_IMODE(os.stat(tmp_path / "rep").st_mode) == 0o755
    assert not stray(tmp_path)


def test_atomic_helpers_modes_and_no_temporary_on_error(tmp_path):
    old = os.umask(0o027)
    try:
        atomic.write_text(tmp_path / "a.txt", "hello")
        assert stat.S_IMODE(os.stat(tmp_path / "a.txt").st_mode) == 0o640 and atomic.file_mode() == 0o640
        with pytest.raises(RuntimeError, match="boom"):
            with atomic.OutputFolder(tmp_path / "set", owned=["*.csv"]) as out:
                out.write_text("one.csv", "1")
                raise RuntimeError("boom")
        assert not (tmp_path / "set").exists()
        with pytest.raises(RuntimeError, match="boom"):
            with atomic.temp_path(tmp_path / "a.txt") as tmp:
                open(tmp, "w").write("half")
                raise RuntimeError("boom")
        assert (tmp_path / "a.txt").read_text() == "hello"
        # an existing folder: the set replaces the owned entries of the earlier set, others are kept
        (tmp_path / "set").mkdir()
        for name in ("old.csv", "keep.txt"):
            (tmp_path / "set" / name).write_text("earlier")
        with atomic.OutputFolder(tmp_path / "set", owned=["*.csv"]) as out:
            out.write_text("new.csv", "2")
        assert sorted(os.listdir(tmp_path / "set")) == ["keep.txt", "new.csv"]
    finally:
        os.umask(old)
    assert sorted(os.listdir(tmp_path)) == ["a.txt", "set"] and not stray(tmp_path)


# ------------------------------------------------------------------ crashes and hangs
def _files(tmp_path):
    (tmp_path / "huge.toml").write_bytes(b"# " + b"x" * (2 << 20))
    (tmp_path / "folder.toml").mkdir()
    os.mkfifo(tmp_path / "fifo.toml")
    os.mkfifo(tmp_path / "fifo.csv")
    (tmp_path / "wide.csv").write_text("t,fx,fy\n0,0,0\n" + "1," + "7" * (129 << 10) + ",0\n")
    (tmp_path / "latin1.toml").write_bytes('name = "caf\xe9"\n[run]\nt_end = 1.0\n'.encode("latin-1"))
    (tmp_path / "bom.toml").write_bytes(b"\xef\xbb\xbf" + BASE.encode())
    (tmp_path / "bom.csv").write_bytes(b"\xef\xbb\xbft,fx,fy\n0,0,0\n5,0,0\n")
    (tmp_path / "latin1.csv").write_bytes(b"t,fx,fy\n0,0,0\n5,0,0\n# caf\xe9\n")


def _exc(spec: str) -> str:
    return f'[excitation]\n{spec}\n'


CRASHES = [
    # (id, scenario file or None for the generated one, scenario pieces, extra argv, message)
    ("amplitude-1e200", None, dict(excitation=_exc('kind = "harmonic"\naxis = "x"\namplitude = 1e200\nomega = 1.0')),
     [], r"engine `scipy-eq14`: this run needs at least .* integration steps .*excitation of size 1e\+200"),
    ("t_end-1e12", None, dict(run_extra=""), ["T_END=1e12"], r"\[run\] t_end / dt_out = 1000000000000.0 / 0.1 asks "
                                                             r"for 1e\+13 output samples; at most 5e\+06"),
    ("dt_out-1e-9", None, dict(), ["DT_OUT=1e-9"], r"\[run\] t_end / dt_out = 2.0 / 1e-09 asks for 2e\+09 output"),
    ("random-count-1e11", None,
     dict(excitation=_exc('kind = "random"\naxis = "x"\nrms = 0.1\nomega_min = 0.0\nomega_max = 2.0\nseed = 1\n'
                          'count = 100000000000')),
     [], r"`random.count` must be an integer in \[1, 10000\] .*got 100000000000"),
    ("omega-1e300-harmonic", None, dict(excitation=_exc('kind = "harmonic"\naxis = "x"\namplitude = 0.1\n'
                                                        'omega = 1e300')),
     [], r"needs at least .* steps \(20 a cycle of the forcing harmonic\(axis=x, amplitude=0.1, omega=1e\+300"),
    ("omega-1e300-random", None,
     dict(excitation=_exc('kind = "random"\naxis = "y"\nrms = 0.1\nomega_min = 0.0\nomega_max = 1e300\nseed = 1')),
     [], r"needs at least .* steps \(20 a cycle of the forcing random\(.*omega_max=1e\+300"),
    ("x5-n24-scipy", None, dict(params="n = 24", initial="x = [5.0, 0.0]\nv = [0.0, 0.0]"),
     [], r"the wall at amplitude \|x1\| ~ 5 \(n = 24, beta = 1\)"),
    ("x1e300-n200", None, dict(params="n = 200", initial="x = [1e300, 0.0]\nv = [0.0, 0.0]"),
     [], r"the initial x1 = 1e\+300 puts the wall force beta x1\^\(2n-1\) at 1e119700 \(n = 200\)"),
    ("scenario-dev-zero", "/dev/zero", None, [], r"/dev/zero: is not a regular file \(a device, FIFO or socket\)"),
    ("scenario-fifo", "fifo.toml", None, [], r"fifo.toml: is not a regular file"),
    ("scenario-huge", "huge.toml", None, [], r"huge.toml: the scenario file is 2 MiB, more than the 1 MiB allowed"),
    ("scenario-folder", "folder.toml", None, [], r"folder.toml: is a folder, not a scenario file"),
    ("table-dev-zero", None, dict(excitation=_exc('kind = "table"\npath = "/dev/zero"')), [],
     r"`table.path`: /dev/zero: is not a regular file"),
    ("table-fifo", None, dict(excitation=_exc('kind = "table"\npath = "fifo.csv"')), [], r"fifo.csv: is not a regular"),
    ("table-cell-129KiB", None, dict(excitation=_exc('kind = "table"\npath = "wide.csv"')), [],
     r"wide.csv:3: not a CSV row: field larger than field limit \(131072\)"),
]


@pytest.mark.parametrize("name,file,pieces,extra,match", CRASHES, ids=[c[0] for c in CRASHES])
def test_crashes_and_hangs_become_one_line_errors(tmp_path, cli, name, file, pieces, extra, match):
    _files(tmp_path)
    if file is None:
        text = scenario_text(**pieces)
        for item in extra:
            key, value = item.split("=")
            text = re.sub(rf"^{key.lower()} = .*$", f"{key.lower()} = {value}", text, flags=re.M)
        path = tmp_path / "s.toml"
        path.write_text(text)
    else:
        path = file if os.path.isabs(file) else tmp_path / file
    out_dir = tmp_path / "out"
    start = time.perf_counter()
    code, out, err = cli(["run", str(path), "--out", str(out_dir)])
    assert time.perf_counter() - start < 60  # refused up front, never a hang
    assert_one_line_error(code, out, err, match)
    assert not out_dir.exists() and not stray(tmp_path)


@pytest.mark.parametrize("argv,match", [
    (["modes", "--nu", "1e-300"], r"`nu` must lie in \[0.0001, 10000\] .*got 1e-300"),
    (["modes", "--mu", "1e-320"], r"`mu` must lie in \(0, 1\) and within \[1e-09, 1 - 1e-09\] .*got 1e-320"),
    (["modes", "--mu", "0.9999999999999"], r"`mu` must lie .* got 0.9999999999999"),
])
def test_modes_degenerate_parameters(cli, argv, match):
    code, out, err = cli(argv)
    assert_one_line_error(code, out, err, match, command="modes")


def test_forced_shooting_work_is_bounded(cli, monkeypatch):
    # the real budget (MAX_SHOOT_EVALUATIONS) takes about a minute of shooting at p0 = 1e6
    # (test_forced_huge_p0_finishes in the slow run); a small one shows the same path quickly
    monkeypatch.setattr("sloshval.theory.orbits.forced.MAX_SHOOT_EVALUATIONS", 3000)
    code, out, err = cli(["forced", "--kind", "lateral", "--p0", "1e6", "--omega0", "1.5", "--json"])
    assert code == 0 and err == ""
    exact = json.loads(out)["roots"][0]["exact"]
    assert exact["valid"] is False and "the shooting spent 3000 evaluations" in exact["reason"]
    assert "p0=1000000.0" in exact["reason"]


@pytest.mark.slow
def test_forced_huge_p0_finishes(cli):
    # the real budget: the shooting stops at MAX_SHOOT_EVALUATIONS and the command ends with the orbit invalid
    code, out, err = cli(["forced", "--kind", "lateral", "--p0", "1e6", "--omega0", "1.5", "--json"])
    assert code == 0 and err == ""
    exact = json.loads(out)["roots"][0]["exact"]
    assert exact["valid"] is False
    assert f"the shooting spent {forced_orbits.MAX_SHOOT_EVALUATIONS} evaluations" in exact["reason"]


#: from x1 = 1.5 with n = 24 over 20 t_bar the cost estimate says at least 4.9e6 steps (the wall's rate 7.7e4 per
#: t_bar); run past the estimate, the engine took 630 s (measured once, on a loaded machine)
STEEP = dict(params=sv.DimensionlessParams(n=24), x0=(1.5, 0.0), v0=(0.0, 0.0))


def test_scipy_run_too_costly_for_its_wall_is_refused_up_front():
    with pytest.raises(InputError, match=r"this run needs at least 4.9e\+06 integration steps .* at most 2e\+06 are "
                                            r"allowed for an engine that integrates in Python"):
        sv.simulate(STEEP["params"], STEEP["x0"], STEEP["v0"], 20.0, engine="scipy")


def test_scipy_run_too_slow_for_its_budget_is_stopped_at_its_first_check(monkeypatch):
    # the engine's own guard (for a motion the estimate does not foresee), its budget made small: the run is
    # stopped at the first check, after _PACE_AFTER evaluations, whatever the machine's speed
    monkeypatch.setattr(scipy_engine, "_PACE_AFTER", 8192)
    monkeypatch.setattr(scipy_engine, "MAX_SCIPY_EVALUATIONS", 100_000)
    with pytest.raises(sv.EngineError, match=r"^scipy: at its pace so far \(t_bar=[\d.e-]+ of 20 after 8192 "
                                             r"evaluations, .* more than the 1e\+05 allowed"):
        scipy_engine.simulate_scipy(STEEP["params"], STEEP["x0"], STEEP["v0"], 20.0)


@pytest.mark.slow
def test_scipy_run_too_slow_for_its_wall_is_stopped():
    # the real budget: from x1 = 2 with n = 24 the run projects 2.5e10 evaluations at its first check (measured);
    # below the cost estimate, the engine's own guard stops it there, after _PACE_AFTER evaluations
    with pytest.raises(sv.EngineError, match=rf"^scipy: at its pace so far \(t_bar=[\d.e-]+ of 20 after "
                                             rf"{scipy_engine._PACE_AFTER} evaluations, .* more than the 1.5e\+08 "
                                             r"allowed \(about an hour\)"):
        scipy_engine.simulate_scipy(STEEP["params"], (2.0, 0.0), STEEP["v0"], 20.0)


API_MISUSE = [
    (lambda: sv.simulate(sv.DimensionlessParams(), (0.1, 0), (0, 0), 1.0, excitation=5),
     r"an excitation must be an Excitation, a callable of t_bar or None, got 5 \(int\)"),
    (lambda: __import__("sloshval.engines.scipy", fromlist=["x"]).simulate_scipy(
        sv.DimensionlessParams(), (0.1, 0), (0, 0), 1.0, t_eval=[]), r"`t_eval` must be a non-empty"),
    (lambda: sv.simulate(sv.DimensionlessParams(), (0.1, 0), (0, 0), 1e9, dt_out=1.0),
     r"t_end / dt_out = 1000000000.0 / 1.0 asks for 1e\+09 output samples"),
    (lambda: sv.simulate(sv.DimensionlessParams(), (0.1, 0), (0, 0), 1e7, dt_out=10.0, engine="mujoco-tree",
                         mujoco_timestep=1e-5),
     r"t_end = 10000000.0 at mujoco_timestep = 1e-05 s is .* steps; at most 1e\+08"),
]


@pytest.mark.parametrize("call,match", API_MISUSE, ids=[m for _, m in API_MISUSE])
def test_api_misuse_is_a_value_error(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_plain_function_as_scenario_excitation_runs():
    sc = sv.Scenario(name="f", params=sv.DimensionlessParams(), x0=(0.5, 0.0), v0=(0.0, 0.0), t_end=1.0,
                     dt_out=0.5, excitation=lambda t: (0.01 * t, 0.0), engines=("scipy-eq14",))
    tr = sv.run_engine("scipy-eq14", sc)
    assert len(tr) == 3 and sc.excitation.kind == "python" and "python(target=" in sc.excitation.describe()
    json.dumps(sc.summary())


# ------------------------------------------------------------------ messages and conventions
MESSAGES = [
    ("latin1.toml", r"latin1.toml:1:12: the scenario file is not UTF-8 text \(bytes E9\)"),
    ("bom.toml", r"bom.toml: the scenario file starts with a UTF-8 byte-order mark \(BOM, bytes EF BB BF\)"),
    ("TABLE:bom.csv", r"bom.csv: the table starts with a UTF-8 byte-order mark"),
    ("TABLE:latin1.csv", r"latin1.csv:4:6: the table is not UTF-8 text \(bytes E9\)"),
    ("PY:raises", r"failed at t_bar=0.0: RuntimeError: sensor offline"),
]


@pytest.mark.parametrize("what,match", MESSAGES, ids=[m[0] for m in MESSAGES])
def test_messages_name_the_file_and_show_numbers_as_numbers(tmp_path, cli, what, match):
    _files(tmp_path)
    if what.startswith("TABLE:"):
        path = tmp_path / "s.toml"
        path.write_text(scenario_text(excitation=_exc(f'kind = "table"\npath = "{what[6:]}"')))
    elif what.startswith("PY:"):
        path = tmp_path / "s.toml"
        path.write_text(scenario_text(excitation=_exc(f'kind = "python"\ntarget = "{FUNCS}:{what[3:]}"')))
    else:
        path = tmp_path / what
    code, out, err = cli(["run", str(path), "--allow-python", "--out", str(tmp_path / "out")])
    assert_one_line_error(code, out, err, match)
    assert "np.float64" not in err and len(err) < 600  # short excerpts only
    assert not (tmp_path / "out").exists()


def test_mid_run_numbers_are_numbers(tmp_path, cli):
    path = tmp_path / "s.toml"
    path.write_text(scenario_text(excitation=_exc(f'kind = "python"\ntarget = "{FUNCS}:exits_late"\n')))
    code, out, err = cli(["run", str(path), "--allow-python"])
    assert code == 2 and "np.float64" not in err and re.search(r"t_bar=1\.\d+:", err)


@pytest.mark.parametrize("argv,field,value", [
    (["modes", "--mu", "1.2", "--json"], "mu", 1.2),
    (["run", "NOFILE", "--json"], None, None),
    (["validate", "--jobs", "0", "--json"], "--jobs", 0.0),
    (["modes", "--beta", "abc", "--json"], "--beta", None),
])
def test_json_errors_are_one_object_on_stdout(cli, argv, field, value):
    argv = ["/no/such/scenario.toml" if a == "NOFILE" else a for a in argv]
    code, out, err = cli(argv)
    assert code == 2 and err.count("\n") == 1
    obj = json.loads(out)
    assert set(obj) == {"error"} and set(obj["error"]) == {"message", "field", "value"}
    assert obj["error"]["message"] in err and obj["error"]["field"] == field and obj["error"]["value"] == value


def test_relative_paths_are_documented_in_help(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "relative to the current folder" in text and "to the scenario file's folder" in text


def test_scenario_relative_table_path_resolves_against_its_folder(tmp_path, monkeypatch, cli):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "force.csv").write_text("t,fx,fy\n0,0,0\n5,0.01,0\n")
    path = tmp_path / "sub" / "s.toml"
    path.write_text(scenario_text(excitation=_exc('kind = "table"\npath = "force.csv"')))
    monkeypatch.chdir(tmp_path)  # the current folder holds no force.csv
    code, out, err = cli(["run", "sub/s.toml", "--out", "o"])
    assert code == 0, err
    assert sorted(os.listdir(tmp_path / "o")) == ["scipy-eq14.csv"]


# ------------------------------------------------------------------ the viewer
@pytest.fixture
def recording(tmp_path):
    path = tmp_path / "r.rrd"
    sc = tmp_path / "s.toml"
    sc.write_text(scenario_text())
    assert main(["run", str(sc), "--rrd", str(path)]) == 0
    return path


def test_view_refuses_a_file_that_is_not_a_recording(tmp_path, cli):
    fake = tmp_path / "fake.rrd"
    fake.write_text("hello")
    code, out, err = cli(["view", str(fake), "--web"])
    assert_one_line_error(code, out, err, r"fake.rrd' is not a rerun recording", command="view")
    code, out, err = cli(["view", str(tmp_path / "notes.txt")])
    assert code == 2 and "does not exist" in err
    (tmp_path / "notes.txt").write_text("x")
    code, out, err = cli(["view", str(tmp_path / "notes.txt"), "--web"])
    assert_one_line_error(code, out, err, r"the file name must end in \.rrd", command="view")


def test_view_reports_a_taken_port_at_once(recording, cli):
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        start = time.perf_counter()
        code, out, err = cli(["view", str(recording), "--web", "--port", str(port)])
        assert time.perf_counter() - start < 5
    assert_one_line_error(code, out, err, rf"`--port {port}`: 127.0.0.1:{port} is in use", command="view")


def _children(pid: int) -> list[int]:
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as fh:
            return [int(p) for p in fh.read().split()]
    except OSError:
        return []


@pytest.mark.skipif(not os.path.exists("/proc/self/task"), reason="reads child processes from Linux /proc")
def test_viewer_child_dies_with_a_killed_parent(recording):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.Popen([str(os.path.join(VENV_BIN, "sloshval")), "view", str(recording), "--web", "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env)
    child = None
    try:
        line = proc.stdout.readline()
        assert "open http://127.0.0.1:" in line, line
        kids = _children(proc.pid)
        assert kids, "no viewer child"
        child = kids[0]
        proc.send_signal(signal.SIGKILL)  # no clean-up code of the parent runs
        proc.wait(timeout=10)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            try:
                with open(f"/proc/{child}/stat") as fh:
                    state = fh.read().rsplit(")", 1)[1].split()[0]
            except OSError:
                break
            if state == "Z":
                break
            time.sleep(0.1)
        else:
            pytest.fail(f"the viewer child {child} outlived its killed parent")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        if child is not None:
            try:
                os.kill(child, signal.SIGKILL)
            except ProcessLookupError:
                pass


def test_rrd_names_follow_one_rule(tmp_path, cli):
    sc = tmp_path / "s.toml"
    sc.write_text(textwrap.dedent(BASE))
    messages = []
    for argv in (["run", str(sc), "--rrd", "x.txt"], ["validate", "--case", "energy.scipy", "--rrd", "x.txt"],
                 ["view", "x.txt"]):
        (tmp_path / "x.txt").write_text("x") if argv[0] == "view" else None
        cwd = os.getcwd()
        os.chdir(tmp_path)
        try:
            code, out, err = cli(argv)
        finally:
            os.chdir(cwd)
        assert code == 2, err
        messages.append(re.sub(r"^sloshval \w+: error: ", "", err).strip())
    assert messages[0] == messages[1] == "--rrd 'x.txt': the file name must end in .rrd"
    assert messages[2] == "recording 'x.txt': the file name must end in .rrd (a rerun recording)"


# ================================================================== issue 22: trust in the inputs
# Classes and their rules (each row below asserts its class's rule):
#   CODE      a scenario or spec runs no code without --allow-python / allow_python=True: exit 2, one line
#             naming the opt-in, nothing imported (a marker file the target writes on import stays absent),
#             nothing on stdout, nothing written
#   ECHO      an error about a file names the file and what was expected, and quotes none of its content
#             beyond a short printable-ASCII excerpt
#   READER    every user-named file goes through one bounded reader: devices, FIFOs, folders refused at once
#   NUMBERS   what float() accepts but a data file should not is refused with file, line and column
#   TANK      a swept parameter that the [tank] fixes is refused naming both
#   INTERNALS no traceback, no raw internals (exception class names, 300-digit counts, np.float64, MuJoCo's
#             own lines and log file), the right field blamed, warnings in one format
#   FIT       the model that does not fit the record identifies nothing; an estimate on a bound says so
EVIL = """
import os
open(os.environ.get("SLOSHVAL_MARKER", "/nonexistent/marker"), "w").write("ran")


def f(t):
    return 0.0, 0.0
"""
SECRET = "SLOSHVAL-SECRET-correct-horse-battery-staple"


def assert_clean_error(code, out, err, command, match=None, json_out=False):
    """The error rule of every row: exit 2, one line on stderr, no traceback, printable ASCII only."""
    assert code == 2, err
    assert err.startswith(f"sloshval {command}: error: "), err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert all(" " <= c <= "~" for c in err.rstrip("\n")), err
    if not json_out:
        assert out == "", out
    if match:
        assert re.search(match, err), err


@pytest.fixture
def evil(tmp_path, monkeypatch):
    """A folder with evil.py (writes the marker when imported), a scenario folder beside it and a record."""
    marker = tmp_path / "MARKER"
    monkeypatch.setenv("SLOSHVAL_MARKER", str(marker))
    (tmp_path / "evil.py").write_text(EVIL)
    (tmp_path / "sc").mkdir()
    (tmp_path / "sc" / "evil.py").write_text(EVIL)
    rows = "\n".join(f"{0.1 * k:.2f},{math.cos(0.5 * k):.6f}" for k in range(150))
    (tmp_path / "rec.csv").write_text("t,x1\n" + rows + "\n")
    monkeypatch.chdir(tmp_path)
    return tmp_path, marker


def _python_scenario(folder, target: str, listed: bool = False) -> str:
    exc = (f'[[excitation]]\nkind = "harmonic"\naxis = "x"\namplitude = 0.1\nomega = 1.0\n'
           f'[[excitation]]\nkind = "python"\ntarget = "{target}"\n') if listed else \
        f'[excitation]\nkind = "python"\ntarget = "{target}"\n'
    path = folder / "sc" / "s.toml"
    path.write_text(scenario_text(excitation=exc))
    return str(path)


CODE = [
    # (id, target in the scenario (ABS: the absolute path), [[excitation]] list, argv after the scenario)
    ("run-file", "evil.py:f", False, ["run"]),
    ("run-absolute", "ABS:f", False, ["run"]),
    ("run-parent", "../evil.py:f", False, ["run"]),
    ("run-stdlib-this", "this:s", False, ["run"]),
    ("run-in-a-list", "evil.py:f", True, ["run"]),
    ("sweep-bad-vary", "evil.py:f", False, ["sweep", "--vary", "no.such=1:2:0.5"]),
    ("sweep-stdlib-this", "this:s", False, ["sweep", "--vary", "params.delta1=0.01,0.02"]),
    ("fit-missing-data", "evil.py:f", False, ["fit", "--data", "no-such.csv", "--fit", "delta1"]),
    ("fit-stdlib-this", "this:s", False, ["fit", "--data", "rec.csv", "--fit", "delta1"]),
]


@pytest.mark.parametrize("name,target,listed,argv", CODE, ids=[c[0] for c in CODE])
def test_code_a_scenario_runs_no_code_without_the_opt_in(evil, capfd, name, target, listed, argv):
    folder, marker = evil
    target = target.replace("ABS", str(folder / "evil.py"))
    path = _python_scenario(folder, target, listed)
    before = sorted(os.listdir(folder))
    code = main([argv[0], path, *argv[1:]])
    out, err = capfd.readouterr()
    assert_clean_error(code, out, err, argv[0], r"`python\.target`.*imports and runs code.*--allow-python on the "
                                                r"command line, allow_python=True")
    assert not marker.exists() and sorted(os.listdir(folder)) == before


def test_code_excitation_option_and_api_need_the_opt_in_too(evil, capfd):
    folder, marker = evil
    path = folder / "sc" / "plain.toml"
    path.write_text(scenario_text())
    code = main(["run", str(path), "--excitation", "python(target=evil.py:f)"])
    out, err = capfd.readouterr()
    assert_clean_error(code, out, err, "run", r"--excitation: `python\.target`.*--allow-python")
    for call in (lambda: sv.load_scenario(_python_scenario(folder, "evil.py:f")),
                 lambda: sv.parse_excitation("python(target=this:s)"),
                 lambda: sv.fit(_python_scenario(folder, "evil.py:f"), "rec.csv", ["delta1"])):
        with pytest.raises(ValueError, match="allow_python=True"):
            call()
    assert not marker.exists() and capfd.readouterr().out == ""
    # the opt-in runs the target: the marker shows that the check above could see an import
    sc = sv.load_scenario(_python_scenario(folder, "evil.py:f"), allow_python=True)
    assert marker.exists() and sc.excitation.kind == "python"
    marker.unlink()
    assert main(["run", _python_scenario(folder, "evil.py:f"), "--allow-python"]) == 0 and marker.exists()


def _record_with(tmp_path, cell: str, column: str = "x1") -> str:
    rows = [f"{0.1 * k:.2f},{math.cos(0.5 * k):.6f}" for k in range(150)]
    rows[3] = f"0.30,{cell}" if column == "x1" else f"{cell},0.5"
    path = tmp_path / "cell.csv"
    path.write_text("t,x1\n" + "\n".join(rows) + "\n")
    return str(path)


def _fit_scenario(tmp_path) -> str:
    path = tmp_path / "fit.toml"
    path.write_text(scenario_text().replace("t_end = 2.0", "t_end = 15.0"))
    return str(path)


ECHO = [
    # (id, what --data gets: a path, or a callable (tmp_path) -> path; the lines that must not appear)
    ("etc-passwd", "/etc/passwd", None),
    ("proc-self-environ", "/proc/self/environ", None),
    # a file that is no record: nothing of it is quoted
    ("secret-header", lambda p: _write(p / "h.csv", f"{SECRET}\n1,2\n"), [SECRET[:12]]),
    # a record with one bad cell or column: at most EXCERPT_CHARS of it, never the whole
    ("secret-column", lambda p: _write(p / "c.csv", f"t,{SECRET}\n1,2\n"), [SECRET[:25]]),
    ("secret-cell", lambda p: _record_with(p, SECRET), [SECRET[:25]]),
    ("control-bytes-cell", lambda p: _record_with(p, "\x1b[2J\x07evil"), ["\x1b", "\x07"]),
]


def _write(path, text) -> str:
    path.write_text(text)
    return str(path)


def _lines_of(path) -> list[str]:
    try:
        with open(path, "rb") as fh:
            raw = fh.read(1 << 16)
    except OSError:
        return []
    return [s for s in re.split(rb"[\n\0]", raw) if len(s) >= 12]


@pytest.mark.parametrize("name,data,secrets", ECHO, ids=[e[0] for e in ECHO])
def test_echo_errors_quote_nothing_they_read(tmp_path, cli, name, data, secrets):
    data = data(tmp_path) if callable(data) else data
    if not os.path.exists(data):
        pytest.skip(f"{data} does not exist here")
    code, out, err = cli(["fit", _fit_scenario(tmp_path), "--data", data, "--fit", "delta1"])
    assert_clean_error(code, out, err, "fit", re.escape(data))
    for piece in secrets or [s.decode("latin-1")[:12] for s in _lines_of(data)]:
        assert piece not in err, err
    assert len(err) < 400


def test_echo_table_path_quotes_no_unrelated_file(tmp_path, cli):
    secret = tmp_path / "notes.txt"
    secret.write_text(f"{SECRET}:x:0:0\n")
    path = tmp_path / "s.toml"
    for target in ("/etc/passwd", str(secret)):
        if not os.path.exists(target):
            continue
        path.write_text(scenario_text(excitation=_exc(f'kind = "table"\npath = "{target}"')))
        code, out, err = cli(["run", str(path)])
        assert_clean_error(code, out, err, "run", r"the header must be `t,fx,fy`; this does not look like a table")
        assert "root:x" not in err and SECRET[:12] not in err


READER = [
    ("data-dev-zero", "/dev/zero", r"/dev/zero: is not a regular file"),
    ("data-fifo", "FIFO", r"fifo.csv: is not a regular file"),
    ("data-folder", "DIR", r"a_folder: is a folder, not a data file"),
    ("data-missing", "missing.csv", r"missing.csv: no such data file"),
    ("scenario-dev-zero", "SCENARIO:/dev/zero", r"/dev/zero: is not a regular file"),
]


@pytest.mark.parametrize("name,data,match", READER, ids=[r[0] for r in READER])
def test_reader_every_user_file_is_bounded_and_regular(tmp_path, cli, name, data, match):
    os.mkfifo(tmp_path / "fifo.csv")
    (tmp_path / "a_folder").mkdir()
    scenario = _fit_scenario(tmp_path)
    if data.startswith("SCENARIO:"):
        scenario, data = data[9:], str(tmp_path / "rec.csv")
    data = {"FIFO": str(tmp_path / "fifo.csv"), "DIR": str(tmp_path / "a_folder")}.get(data, data)
    if not os.path.isabs(data):
        data = str(tmp_path / data)
    start = time.perf_counter()
    code, out, err = cli(["fit", scenario, "--data", data, "--fit", "delta1"])
    assert time.perf_counter() - start < 30  # refused at once: nothing blocks on the FIFO or reads /dev/zero
    assert_clean_error(code, out, err, "fit", match)


def test_reader_record_size_is_bounded(tmp_path, cli, monkeypatch):
    monkeypatch.setattr("sloshval.fitting.data.MAX_RECORD_BYTES", 1000)
    code, out, err = cli(["fit", _fit_scenario(tmp_path), "--data", _record_with(tmp_path, "0.5"),
                                      "--fit", "delta1"])
    assert_clean_error(code, out, err, "fit", r"cell.csv: the data file is \d+ bytes, more than the 1000 bytes")


NUMBERS = [
    # (id, the cell, which file, message)
    ("underscore", "1_0", "data", r"cell.csv: row 5, column 'x1': '1_0' is not a number"),
    ("leading-space", " 1", "data", r"row 5, column 'x1': ' 1' is not a number \(it has spaces around it"),
    ("nan", "nan", "data", r"row 5, column 'x1': value is 'nan'; every sample must be a finite number"),
    ("infinity", "infinity", "data", r"row 5, column 'x1': value is 'infinity'; every sample must be a finite"),
    ("hex-float", "0x1p3", "data", r"row 5, column 'x1': '0x1p3' is not a number"),
    ("overflow", "1e400", "data", r"row 5, column 'x1': value is '1e400'; every sample must be a finite number"),
    ("t-underscore", "0_3", "data-t", r"row 5, column 't': '0_3' is not a number"),
    ("table-underscore", "1_0", "table", r"num.csv:3: `fx` is not a number: '1_0' \(column 2"),
    ("table-space", " 1", "table", r"num.csv:3: `fx` is not a number: ' 1' \(it has spaces around it; column 2"),
    ("table-infinity", "infinity", "table", r"num.csv:3: `fx` must be finite, got 'infinity' \(column 2\)"),
]


@pytest.mark.parametrize("name,cell,where,match", NUMBERS, ids=[n[0] for n in NUMBERS])
def test_numbers_a_data_file_takes_one_syntax(tmp_path, cli, name, cell, where, match):
    if where == "table":
        (tmp_path / "num.csv").write_text(f"t,fx,fy\n0,0,0\n5,{cell},0\n")
        path = tmp_path / "s.toml"
        path.write_text(scenario_text(excitation=_exc('kind = "table"\npath = "num.csv"')))
        code, out, err = cli(["run", str(path), "--out", str(tmp_path / "out")])
        command = "run"
    else:
        data = _record_with(tmp_path, cell, "t" if where == "data-t" else "x1")
        code, out, err = cli(["fit", _fit_scenario(tmp_path), "--data", data, "--fit", "delta1"])
        command = "fit"
    assert_clean_error(code, out, err, command, match)
    assert not (tmp_path / "out").exists()


TANKER = os.path.join(ROOT, "models", "scenarios", "road-tanker.toml")
TANK = [
    ("vary-mu", ["sweep", TANKER, "--vary", "params.mu=0.2,0.3"],
     r"--vary params.mu: scenario 'road-tanker' has a \[tank\], whose pendulum sets `mu` .*tank.fill_ratio"),
    ("vary-lam", ["sweep", TANKER, "--vary", "params.lam=0.2,0.3"], r"--vary params.lam: .*\[tank\].*sets `lam`"),
    ("vary-nu", ["sweep", TANKER, "--vary", "params.nu=0.5,1.0"], r"--vary params.nu: .*\[tank\].*sets `nu`"),
    ("vary-theta0", ["sweep", TANKER, "--vary", "params.theta0=0.2,0.3"],
     r"--vary params.theta0: .*\[tank\].*sets `theta0`"),
    ("tank-theta0-blamed-on-tank", ["run", "THETA0"], r"\[tank\] theta0 must lie in \(0, pi/2\) rad .*got 5.0"),
]


@pytest.mark.parametrize("name,argv,match", TANK, ids=[t[0] for t in TANK])
def test_tank_values_the_tank_fixes_are_not_overridden(tmp_path, cli, name, argv, match):
    if "THETA0" in argv:
        with open(TANKER) as fh:
            text = fh.read().replace("[tank]\n", "[tank]\ntheta0 = 5.0\n", 1)
        (tmp_path / "t.toml").write_text(text)
        argv = [argv[0], str(tmp_path / "t.toml")]
    code, out, err = cli([*argv, "--out", str(tmp_path / "out")])
    assert_clean_error(code, out, err, argv[0], match)
    assert not (tmp_path / "out").exists()


def _diverging(tmp_path) -> str:
    path = tmp_path / "div.toml"
    path.write_text(scenario_text(params="n = 12\nbeta = 50.0", initial="x = [3.0, 0.0]\nv = [0.0, 0.0]",
                                  run_extra="mujoco_timestep = 0.05").replace('"scipy-eq14"', '"mujoco-tree"'))
    return str(path)


INTERNALS = [
    # (id, argv (S: a plain scenario, DIV: a MuJoCo run that diverges), message, what must not appear)
    ("tol-1e-300", ["sweep", "S", "--vary", "params.delta1=0.01,0.02", "--tol", "1e-300"],
     r"--tol must lie in \[1e-10, 1\]", "`timestep`"),
    ("vary-1e300-points", ["sweep", "S", "--vary", "params.delta1=0.01:0.02:1e-300"],
     r"about 1e\+298 values; at most 100000", "0000000000"),
    ("vary-overflowing-range", ["sweep", "S", "--vary", "params.delta1=1e300:2e300:1e-10"],
     r"more than 1e308 values", "OverflowError"),
    ("mujoco-diverges", ["run", "DIV"], r"engine `mujoco-tree`: MuJoCo .* diverged", "WARNING"),
]


@pytest.mark.parametrize("name,argv,match,absent", INTERNALS, ids=[i[0] for i in INTERNALS])
def test_internals_stay_inside(tmp_path, capfd, monkeypatch, name, argv, match, absent):
    monkeypatch.chdir(tmp_path)
    plain = tmp_path / "s.toml"
    plain.write_text(scenario_text())
    argv = [{"S": str(plain), "DIV": _diverging(tmp_path)}.get(a, a) for a in argv]
    code = main(argv)
    out, err = capfd.readouterr()  # capfd: MuJoCo's own lines would go to the process's stdout
    assert_clean_error(code, out, err, argv[0], match)
    assert absent not in err and "np.float64" not in err and "Error:" not in err
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


@pytest.mark.parametrize("exc,absent", [(OverflowError("math range error"), "OverflowError"),
                                        (ZeroDivisionError("float division by zero"), "ZeroDivisionError"),
                                        (MemoryError("Unable to allocate 45.8 TiB"), "MemoryError")])
def test_internals_exception_names_are_not_messages(tmp_path, cli, monkeypatch, exc, absent):
    def boom(*a):
        raise exc

    monkeypatch.setattr("sloshval.commands.run.run_engine", boom)
    path = tmp_path / "s.toml"
    path.write_text(scenario_text())
    code, out, err = cli(["run", str(path)])
    assert_clean_error(code, out, err, "run")
    assert absent not in err and "numeric failure" not in err


def test_internals_warnings_print_as_one_line_each_only_when_the_command_succeeds(tmp_path, capfd, monkeypatch):
    import warnings

    import numpy as np

    from sloshval.engines.registry import run_engine as real

    def warn_then_run(*a):
        warnings.warn("estimated error 0.1 exceeds the tolerance", AccuracyWarning, stacklevel=2)
        warnings.warn("estimated error 0.1 exceeds the tolerance", AccuracyWarning, stacklevel=2)  # the same: printed once
        np.float64(1e308) * np.float64(10.0)  # a raw numpy overflow warning
        return real(*a)

    monkeypatch.setattr("sloshval.commands.run.run_engine", warn_then_run)
    path = tmp_path / "s.toml"
    path.write_text(scenario_text())
    assert main(["run", str(path)]) == 0
    err = capfd.readouterr().err.splitlines()
    assert err == ["sloshval run: warning: estimated error 0.1 exceeds the tolerance",
                   "sloshval run: warning: a number overflowed (grew past 1e308) in an intermediate result (in "
                   "test_hostile): the input lies at the edge of what the model covers; check the values reported"]

    def warn_then_fail(*a):
        warnings.warn("estimated error 0.1 exceeds the tolerance", AccuracyWarning, stacklevel=2)
        raise sv.EngineError("diverged")

    monkeypatch.setattr("sloshval.commands.run.run_engine", warn_then_fail)
    assert main(["run", str(path)]) == 2
    err = capfd.readouterr().err
    assert err.count("\n") == 1 and "warning" not in err  # a failed command prints its one error line only


def test_internals_mujoco_warning_is_one_python_warning_and_no_log_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.warns(RuntimeWarning, match=r"^MuJoCo: Nan, Inf or huge value in QACC at DOF \d+\. The simulation "
                                            r"is unstable$"):
        with pytest.raises(sv.EngineError, match="diverged"):
            sv.simulate(sv.DimensionlessParams(n=12, beta=50.0), (3.0, 0.0), (0.0, 0.0), 5.0, engine="mujoco-tree",
                        mujoco_timestep=0.05)
    assert os.listdir(tmp_path) == []


FIT_TRUTH = {"beta": 1.0, "delta1": 0.05, "delta2": 0.02}


@pytest.fixture(scope="module")
def fit_record(tmp_path_factory):
    """A noisy free-decay record that reaches the walls (x1 from 1.3), and its scenario written at the truth."""
    from sloshval.fitting.data import write_record
    from sloshval.fitting.synth import synthetic_record
    from sloshval.inputs.scenario import scenario_from_dict

    folder = tmp_path_factory.mktemp("fit")
    truth = scenario_from_dict({"name": "decay", "params": FIT_TRUTH, "initial": {"x": [1.3, 0.0], "v": [0.0, 0.0]},
                                "run": {"t_end": 9.0, "dt_out": 0.05, "engines": ["scipy-eq14"]}})
    record = synthetic_record(truth, {"x1": 0.02, "x2": 0.01}, t_end=9.0, dt=0.1, engine="scipy-eq14")
    write_record(record, folder / "rec.csv")
    return folder


def _decay_scenario(folder, beta: float, extra: str = "") -> str:
    path = folder / f"decay-{beta:g}.toml"
    path.write_text(f'name = "decay"\n[params]\nbeta = {beta}\ndelta1 = 0.07\ndelta2 = 0.02\n[initial]\n'
                    f'x = [1.3, 0.0]\nv = [0.0, 0.0]\n[run]\nt_end = 9.0\ndt_out = 0.05\nengines = ["scipy-eq14"]\n'
                    f'{extra}')
    return str(path)


FIT = [
    # (id, beta of the scenario (truth 1), extra argv, verdict of delta1, model fits, words in delta1's reason)
    ("truth-control", 1.0, [], "identified", True, "half-width"),
    ("beta-left-wrong", 1.5, [], "not identifiable", False, "the model does not fit the record"),
    ("pinned-at-bound", 1.0, ["--bounds", "delta1=0.06:0.2"], "not identifiable", None, "on its lower bound 0.06"),
]


@pytest.mark.parametrize("name,beta,extra,verdict,fits,words", FIT, ids=[f[0] for f in FIT])
def test_fit_a_model_that_does_not_fit_identifies_nothing(fit_record, cli, name, beta, extra, verdict, fits, words):
    code, out, err = cli(["fit", _decay_scenario(fit_record, beta), "--data", str(fit_record / "rec.csv"),
                                      "--fit", "delta1", "--engine", "scipy-eq14", "--starts", "1", *extra, "--json"])
    assert code == 0, err
    d = json.loads(out)
    assert d["identifiability"]["delta1"] == verdict and words in d["reasons"]["delta1"], d["reasons"]
    gof = d["goodness_of_fit"]
    assert gof["threshold"] == 2.0 and d["fits"] == all(v <= 2.0 for v in gof["chi2"].values())
    if fits is not None:
        assert d["fits"] is fits, gof
    if name == "beta-left-wrong":  # the example of the issue: the interval misses the truth, chi2 far above 1
        lo, hi = d["intervals"]["delta1"]
        assert not lo <= FIT_TRUTH["delta1"] <= hi and max(gof["chi2"].values()) > 10
    if name == "pinned-at-bound":
        assert d["at_bound"] == {"delta1": {"side": "lower", "bound": 0.06}}


FIT_REFUSED = [
    ("all-zero-record", "0", [], r"column 'x1': the signal is constant or piecewise exactly linear"),
    ("constant-record", "0.5", [], r"column 'x1': the signal is constant or piecewise exactly linear"),
    ("max-iter-0", None, ["[fit]\nmax_iter = 0\n"], r"\[fit\] max_iter must be an integer in \[1, 1000\] .*got 0"),
]


@pytest.mark.parametrize("name,value,extra,match", FIT_REFUSED, ids=[f[0] for f in FIT_REFUSED])
def test_fit_records_and_options_that_cannot_give_a_fit_are_refused(fit_record, tmp_path, cli, name, value, extra,
                                                                    match):
    data = str(fit_record / "rec.csv")
    if value is not None:
        data = _write(tmp_path / "flat.csv", "t,x1\n" + "".join(f"{0.1 * k:.1f},{value}\n" for k in range(121)))
    scenario = _decay_scenario(tmp_path, 1.0, "".join(extra))
    code, out, err = cli(["fit", scenario, "--data", data, "--fit", "delta1", "--engine", "scipy-eq14"])
    assert_clean_error(code, out, err, "fit", match)
