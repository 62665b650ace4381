"""Property-based, beyond the scenario file (tests/inputs/test_scenario_fuzz.py): generated sweeps (PATHs,
ranges, the state of --out), fits (records, options) and tanks (dimensions), each through the command line
in this process. Every example ends either with exit 0 and the complete outputs, or with exit 2, one message
line and nothing written (the --out folder as it was); never a traceback, never another status.

Examples are kept cheap: the eq. (14) engine, one period settled and one measured, three values at most, a
fit of two seconds of record with a few iterations. `make test-slow` draws many more (the "slow" profile).
"""

import json
import math
import os
import textwrap
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sloshval.cli import main
from sloshval.sweeps.output import LOCK_NAME

COMMON = dict(deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
QUICK = settings(max_examples=8, **COMMON)
SLOW = settings(max_examples=150, **COMMON)

SWEEP = """
    name = "fuzz-sweep"
    [params]
    delta1 = 0.05
    delta2 = 0.05
    [excitation]
    kind = "harmonic"
    axis = "x"
    amplitude = 0.3
    omega = 2.0
    [run]
    t_end = 10.0
    dt_out = 0.1
"""


def _snapshot(folder):
    if not os.path.exists(folder):
        return None
    if not os.path.isdir(folder):
        return ("file", open(folder, "rb").read())
    return {n: open(os.path.join(folder, n), "rb").read() for n in sorted(os.listdir(folder))}


def _one_line(code, err, command):
    assert code == 2, err
    assert err.startswith(f"sloshval {command}: error: ") and err.count("\n") == 1 and "Traceback" not in err, err


# ------------------------------------------------------------------ sweep: paths, ranges, --out states
PATHS = ["excitation.omega", "excitation[0].omega", "excitation.amplitude", "params.delta1", "params.n",
         "excitation[1].omega", "excitation.omgea", "params.", "tank.fill_ratio", "", "excitation.axis"]
#: values each PATH takes cheaply when valid (omega in [1, 3]: a period of 2 to 6 t_bar) and values it refuses
GOOD = {"omega": st.floats(1.0, 3.0), "amplitude": st.floats(0.0, 0.4), "delta1": st.floats(0.0, 0.2),
        "n": st.integers(1, 6)}
BAD = st.sampled_from(["-1", "0", "nan", "inf", "1e400", "x", "1_0", "", "2.5.1", "1e-400", "-0"])


@st.composite
def good_vary(draw, path):
    name = path.rsplit(".", 1)[-1]
    if draw(st.booleans()):
        return f"{path}={','.join(repr(v) for v in draw(st.lists(GOOD[name], min_size=1, max_size=3, unique=True)))}"
    start = draw(GOOD[name])
    step = 1 if name == "n" else draw(st.sampled_from([0.1, 0.25]))
    stop = start + draw(st.integers(0, 2)) * step
    if name == "n":
        stop = min(stop, 6)
    return f"{path}={start!r}:{stop!r}:{step!r}"


@st.composite
def bad_vary(draw, path):
    form = draw(st.sampled_from(["path", "value", "range", "text"]))
    if form == "path":
        return f"{draw(st.sampled_from(PATHS[5:]))}=1,2"
    if form == "value":
        return f"{path}={draw(GOOD[path.rsplit('.', 1)[-1]])!r},{draw(BAD)}"
    if form == "range":
        return f"{path}={draw(BAD)}:{draw(BAD)}:{draw(st.sampled_from(['0', '-0.5', '1e-9', 'x']))}"
    return draw(st.sampled_from(["", "=", "omega", path, f"{path}==1", f"{path}=1:2", f"{path}=1:2:3:4"]))


OUT_STATES = ["absent", "empty", "user-file", "corrupt-chain", "empty-chain", "old-outputs"]
BAD_OUT = ["a-file"]


@st.composite
def sweeps(draw):
    """One or two axes over distinct values, a direction and a state of --out; or one thing wrong: a PATH, a
    value, a range, the same value under two spellings, the direction, --out a file, no --vary."""
    broken = draw(st.sampled_from([None, None, "vary", "spelling", "direction", "out", "none"]))
    paths = draw(st.lists(st.sampled_from(PATHS[2:5] + ["excitation.omega"]), min_size=1, max_size=2, unique=True))
    varies = [draw(good_vary(p)) for p in paths]
    if broken == "vary":
        varies[-1] = draw(bad_vary(paths[-1]))
    elif broken == "spelling":
        varies = [draw(good_vary("excitation.omega")), draw(good_vary("excitation[0].omega"))]
    elif broken == "none":
        varies = []
    direction = "sideways" if broken == "direction" else draw(st.sampled_from(["up", "down", "both"]))
    state = draw(st.sampled_from(BAD_OUT if broken == "out" else OUT_STATES))
    return varies, state, direction


def _make_out(out, state):
    if state == "absent":
        return
    if state == "a-file":
        out.write_text("not a folder")
        return
    out.mkdir()
    if state == "user-file":
        (out / "notes.txt").write_text("the user's")
    elif state == "corrupt-chain":
        (out / "chain-0123456789abcdef0123.json").write_text("[]")
    elif state == "empty-chain":
        (out / "chain-0123456789abcdef0123.json").write_text("")
    elif state == "old-outputs":
        (out / "points.parquet").write_bytes(b"PAR1 old")
        (out / "sweep.json").write_text("null")


def _chain_data(path):
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError:
        return None


def _sweep_example(tmp_path, capsys, varies, state, direction):
    folder = tmp_path / f"ex{time.perf_counter_ns()}"
    folder.mkdir()
    sc = folder / "s.toml"
    sc.write_text(textwrap.dedent(SWEEP))
    out = folder / "out"
    _make_out(out, state)
    before = _snapshot(out)
    argv = ["sweep", str(sc), *[a for v in varies for a in ("--vary", v)], "--engine", "scipy-eq14", "--settle", "1",
            "--measure", "1", "--workers", "1", "--direction", direction, "--no-continuation", "--quiet", "--json",
            "--out", str(out)]
    t0 = time.perf_counter()
    code = main(argv)
    text, err = capsys.readouterr()
    assert time.perf_counter() - t0 < 60
    if code == 0:
        s = json.loads(text)
        files = set(os.listdir(out))
        assert {"points.parquet", "sweep.json", "sweep.png"} <= files and LOCK_NAME not in files
        # a user's unreadable chain file of the same name stays where it was (nothing of the user's is deleted)
        assert len([f for f in files if f.startswith("chain-") and f.endswith(".json")
                    and _chain_data(out / f) not in ([], None, "")]) >= s["chains"]
        assert len(s["points"]) == s["point_count"] and all(math.isfinite(p["x1_max"]) or p["diverged"]
                                                            for p in s["points"])
        assert not [f for f in files if ".tmp" in f]
    else:
        _one_line(code, err, "sweep")
        assert _snapshot(out) == before  # nothing written


@QUICK
@given(example=sweeps())
def test_generated_sweeps_run_whole_or_fail_in_one_line(tmp_path, capsys, example):
    _sweep_example(tmp_path, capsys, *example)


@pytest.mark.slow
@SLOW
@given(example=sweeps())
def test_many_generated_sweeps(tmp_path, capsys, example):
    _sweep_example(tmp_path, capsys, *example)


# ------------------------------------------------------------------ fit: records and options
FIT = """
    name = "fuzz-fit"
    [params]
    beta = 1.5
    delta1 = 0.05
    delta2 = 0.02
    n = 6
    [initial]
    x = [1.2, 0.0]
    v = [0.0, 0.0]
    [run]
    t_end = 10.0
    dt_out = 0.2
    engines = ["scipy-eq14"]
    [fit]
    engine = "scipy-eq14"
    max_iter = 3
    starts = 1
"""

cell = st.one_of(st.floats(-2.0, 2.0).map(repr), st.sampled_from(["nan", "inf", "", "x", "1_0", "1e400", "-0"]))


BROKEN = ["header", "cell", "time", "row", "length"]


@st.composite
def records(draw):
    """A record of x1 and x2 near a decay from x1 = 1.2 over 9.6 t_bar (longer than the slowest linear
    period, 8.2 t_bar), or one with one thing broken: the header, a cell, a time, a row's length, the span."""
    broken = draw(st.sampled_from([None] * 5 + BROKEN))
    header = draw(st.sampled_from(["t,x1", "x1,x2", "t,x1,x1", "t,x1,x9", "", "t;x1;x2"])) if broken == "header" \
        else draw(st.sampled_from(["t,x1,x2", "t,x1"]))
    cols = max(1, len(header.split(",")))
    n = draw(st.integers(0, 12)) if broken == "length" else 49
    bad = draw(st.integers(0, max(n - 1, 0)))
    rows = []
    for i in range(n):
        t = 0.2 * i if broken != "time" or i != bad else draw(st.floats(-1.0, 3.0))
        vals = [repr(1.2 * math.cos(1.3 * t) * math.exp(-0.1 * t) + 0.01 * math.sin(7.0 * i + k))
                for k in range(cols - 1)]
        if broken == "cell" and i == bad and vals:
            vals[0] = draw(cell)
        row = [repr(t), *vals]
        if broken == "row" and i == bad:
            row = row[:-1] if draw(st.booleans()) else [*row, "0.0"]
        rows.append(",".join(row))
    return "\n".join([header, *rows]) + "\n"


GOOD_FIT = {"--fit": ["beta", "delta1", "beta,delta1"], "--starts": [None, "1", "2"], "--seed": [None, "0", "7"],
            "--bounds": [None], "--engine": [None, "scipy-eq14"], "--units": [None, "dimensionless"]}
BAD_FIT = {"--fit": ["x1_0,betta", "", "beta,beta", "q"], "--starts": ["0", "-3", "100000", "x"], "--seed": ["-1"],
           "--bounds": ["beta=3:0.5", "beta=nan:1", "beta"], "--engine": ["sttt", "nope"], "--units": ["furlongs"]}


@st.composite
def fit_options(draw):
    """Good options, or good ones with one option bad."""
    broken = draw(st.sampled_from([None] * 6 + list(GOOD_FIT)))
    return {k: draw(st.sampled_from(BAD_FIT[k] if k == broken else GOOD_FIT[k])) for k in GOOD_FIT}


def _fit_example(tmp_path, capsys, record, options):
    folder = tmp_path / f"ex{time.perf_counter_ns()}"
    folder.mkdir()
    sc = folder / "s.toml"
    sc.write_text(textwrap.dedent(FIT))
    data = folder / "rec.csv"
    data.write_text(record)
    report = folder / "report"
    argv = ["fit", str(sc), "--data", str(data), "--report", str(report), "--json"]
    for k, v in options.items():
        if v is not None:
            argv += [f"{k}={v}"]
    t0 = time.perf_counter()
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse refuses an option's type (--starts x) the same way: status 2, one line
        code = exc.code
    text, err = capsys.readouterr()
    assert time.perf_counter() - t0 < 60
    if code == 0:
        res = json.loads(text)
        assert res["estimates"] if "estimates" in res else res
        assert {"fit.json", "fit.md"} <= set(os.listdir(report))
    else:
        assert code == 2, err
        assert err.count("\n") == 1 and "Traceback" not in err and "error: " in err, err
        assert not report.exists()
    assert sorted(os.listdir(folder)) in (["rec.csv", "report", "s.toml"], ["rec.csv", "s.toml"])


@QUICK
@given(record=records(), options=fit_options())
def test_generated_fits_finish_or_fail_in_one_line(tmp_path, capsys, record, options):
    _fit_example(tmp_path, capsys, record, options)


@pytest.mark.slow
@SLOW
@given(record=records(), options=fit_options())
def test_many_generated_fits(tmp_path, capsys, record, options):
    _fit_example(tmp_path, capsys, record, options)


# ------------------------------------------------------------------ tank: dimensions
size = st.floats(0.05, 20.0)
bad_size = st.sampled_from([0.0, -1.0, 1e-300, 1e300, math.inf, math.nan])
fill = st.floats(0.02, 0.98)
bad_fill = st.sampled_from([0.0, 1.0, -0.1, 1.5, math.nan, 1e-12])
DIMS = {"rectangular": ["--length", "--width", "--height"], "upright-cylinder": ["--radius", "--height"],
        "horizontal-cylinder": ["--radius", "--length"]}


@st.composite
def tanks(draw):
    """A tank of sizes 5 cm to 20 m filled 2 to 98 %, or one with one thing wrong: a size bad or left out, the
    fill bad, the density bad, an unknown shape."""
    shape = draw(st.sampled_from(sorted(DIMS)))
    broken = draw(st.sampled_from([None, None, "shape", "fill", "density", *DIMS[shape], "missing"]))
    argv = ["tank", "--shape", "sphere" if broken == "shape" else shape]
    missing = draw(st.sampled_from(DIMS[shape])) if broken == "missing" else None
    sizes = {d: draw(bad_size if broken == d else size) for d in DIMS[shape] if d != missing}
    for d, v in sizes.items():
        argv += [f"{d}={v!r}"]
    if draw(st.booleans()):
        argv += [f"--fill-ratio={draw(bad_fill if broken == 'fill' else fill)!r}"]
    else:  # a depth of 2 to 98 % of the tank's height (its diameter for the horizontal cylinder)
        full = 2.0 * sizes.get("--radius", 1.0) if shape == "horizontal-cylinder" else sizes.get("--height", 1.0)
        depth = draw(bad_size) if broken == "fill" else draw(fill) * full
        argv += [f"--fill-depth={depth!r}"]
    if broken == "density":
        argv += [f"--density={draw(bad_size)!r}"]
    return argv


def _tank_example(tmp_path, capsys, monkeypatch, argv):
    monkeypatch.chdir(tmp_path)
    try:
        code = main([*argv, "--json"])
    except SystemExit as exc:  # argparse (a missing choice): status 2, its usage line and one error line
        code = exc.code
        text, err = capsys.readouterr()
        assert code == 2 and "Traceback" not in err and err.strip().splitlines()[-1].startswith("sloshval tank: "), err
        return
    text, err = capsys.readouterr()
    if code == 0:
        res = json.loads(text)
        for k in ("m_liquid", "m", "m_rigid", "omega1", "l"):
            assert math.isfinite(res[k]) and res[k] > 0, (k, res[k])
        assert res["theta0"] > 0 and (res["theta0"] <= math.pi / 2 + 1e-12 or not res["theta0_usable"])
        assert res["m"] <= res["m_liquid"] * (1 + 1e-9)
    else:
        _one_line(code, err, "tank")
    assert os.listdir(tmp_path) == []


@QUICK
@given(argv=tanks())
def test_generated_tanks_give_a_pendulum_or_one_line(tmp_path, capsys, monkeypatch, argv):
    _tank_example(tmp_path, capsys, monkeypatch, argv)


@pytest.mark.slow
@SLOW
@given(argv=tanks())
def test_many_generated_tanks(tmp_path, capsys, monkeypatch, argv):
    _tank_example(tmp_path, capsys, monkeypatch, argv)
