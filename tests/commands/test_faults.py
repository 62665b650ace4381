"""Fault injection into the writing of outputs (sloshval.core.atomic): two commands forced to interleave on
one --out, and a signal at each stage of writing. A folder holds one command's whole set of files,
or nothing; no temporary file is ever left behind; without --force no command replaces another's file.

The commands run as real processes (tests/hold_stage.py runs the command line with a hook at one
stage of atomic's writing: ``temp`` (temporary made), ``written`` (files complete, not committed),
``commit`` (lock held, nothing moved), ``moved`` (inside the commit, after one entry moved), ``done``).
"""

import os
import signal
import subprocess
import sys
import time

import pytest

from sloshval.core import atomic

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
HOLD = os.path.join(ROOT, "tests", "hold_stage.py")

SCENARIO = """name = "{name}"
[initial]
x = [{x1}, 0.0]
v = [0.0, 0.0]
[run]
t_end = 1.0
dt_out = 0.1
engines = {engines}
"""


def _scenario(tmp_path, name, x1, engines):
    path = tmp_path / f"{name}.toml"
    path.write_text(SCENARIO.format(name=name, x1=x1, engines=str(list(engines)).replace("'", '"')))
    return str(path)


def _start(stage, action, flag, *args):
    return subprocess.Popen([sys.executable, HOLD, stage, action, str(flag), "--", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for(path, proc, timeout=120):
    deadline = time.monotonic() + timeout
    while not os.path.exists(path):
        if proc.poll() is not None:
            out, err = proc.communicate()
            pytest.fail(f"the command ended before its stage (status {proc.returncode}): {err}")
        if time.monotonic() > deadline:
            pytest.fail("the command never reached its stage")
        time.sleep(0.02)


def _stray(folder):
    return [os.path.join(r, n) for r, ds, fs in os.walk(folder) for n in ds + fs if atomic.is_temporary(n)]


def _contents(folder):
    return {n: (folder / n).read_text() for n in sorted(os.listdir(folder))}


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """Scenario A (two engines, x1 = 1.1) and B (one engine, x1 = 0.5), each run alone for reference."""
    tmp_path = tmp_path_factory.mktemp("scenarios")
    a = _scenario(tmp_path, "a", 1.1, ["scipy", "scipy-eq14"])
    b = _scenario(tmp_path, "b", 0.5, ["scipy-eq14"])
    ref = {}
    for name, sc in (("a", a), ("b", b)):
        folder = tmp_path / f"ref_{name}"
        res = subprocess.run([sys.executable, "-m", "sloshval", "run", sc, "--out", str(folder)], capture_output=True,
                             text=True, timeout=300)
        assert res.returncode == 0, res.stderr
        ref[name] = _contents(folder)
    assert set(ref["a"]) == {"scipy.csv", "scipy-eq14.csv"} and set(ref["b"]) == {"scipy-eq14.csv"}
    assert ref["a"]["scipy-eq14.csv"] != ref["b"]["scipy-eq14.csv"]
    return a, b, ref


@pytest.mark.parametrize("existing", [False, True], ids=["new-folder", "existing-folder"])
def test_a_command_held_before_its_commit_does_not_mix_with_another(tmp_path, two_runs, existing):
    a, b, ref = two_runs
    out = tmp_path / "out"
    if existing:
        out.mkdir()
        (out / "notes.txt").write_text("the user's")
    flag = tmp_path / "flagA"
    pa = _start("written", "hold", flag, "run", a, "--out", str(out), "--force")
    _wait_for(f"{flag}.reached", pa)  # A has written its whole set beside out/, not committed
    res = subprocess.run([sys.executable, "-m", "sloshval", "run", b, "--out", str(out)], capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    expect_b = {**ref["b"], **({"notes.txt": "the user's"} if existing else {})}
    assert _contents(out) == expect_b  # B committed alone
    open(f"{flag}.go", "w").close()
    assert pa.wait(timeout=120) == 0, pa.stderr.read()
    # A committed last: its whole set, nothing of B's (B's scipy-eq14.csv replaced); the user's file kept
    assert _contents(out) == {**ref["a"], **({"notes.txt": "the user's"} if existing else {})}
    assert "replaced 1 file that was there (--force): scipy-eq14.csv" in pa.stderr.read()
    assert not _stray(tmp_path)


def test_without_force_a_file_made_meanwhile_is_refused_at_the_commit(tmp_path, two_runs):
    a, b, ref = two_runs
    out = tmp_path / "out"
    flag = tmp_path / "flagA"
    pa = _start("written", "hold", flag, "run", a, "--out", str(out))
    _wait_for(f"{flag}.reached", pa)  # A passed its check (nothing there) and holds before its commit
    res = subprocess.run([sys.executable, "-m", "sloshval", "run", b, "--out", str(out)], capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    open(f"{flag}.go", "w").close()
    assert pa.wait(timeout=120) == 2
    err = pa.stderr.read()
    assert err.count("\n") == 1 and "scipy-eq14.csv' already there; sloshval replaces no file unasked" in err, err
    assert _contents(out) == ref["b"]  # B's file kept, nothing of A's moved in
    assert not _stray(tmp_path)


def test_a_commit_in_progress_holds_the_other_command_off(tmp_path, two_runs):
    a, b, ref = two_runs
    out = tmp_path / "out"
    out.mkdir()
    (out / "scipy-eq14.csv").write_text("an earlier run")
    flag = tmp_path / "flagA"
    pa = _start("moved", "hold", flag, "run", a, "--out", str(out), "--force")
    _wait_for(f"{flag}.reached", pa)  # A holds the lock, one of its two files moved in
    pb = subprocess.Popen([sys.executable, "-m", "sloshval", "run", b, "--out", str(out), "--force"],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(3.0)  # B has long finished computing and waits for the lock
        assert pb.poll() is None, "B committed while A's commit was in progress"
        open(f"{flag}.go", "w").close()
        assert pa.wait(timeout=120) == 0
        assert pb.wait(timeout=120) == 0, pb.stderr.read()
    finally:
        for p in (pa, pb):
            if p.poll() is None:
                p.kill()
                p.wait()
    # B's whole set after A's; A's scipy.csv, which B does not write, stays (a command removes no file)
    assert _contents(out) == {**ref["b"], "scipy.csv": ref["a"]["scipy.csv"]}
    assert not _stray(tmp_path)


STAGES = ["temp", "written", "commit", "moved", "done"]


#: the default run keeps one signal per kind of stage (before the commit, at its start with the lock held,
#: inside its renames); `make test-slow` runs every stage, both folders, three signals
QUICK = {("written", "SIGTERM", False), ("commit", "SIGTERM", True), ("moved", "SIGTERM", True)}
CASES = [pytest.param(*c, marks=() if c in QUICK else pytest.mark.slow)
         for c in ([(stage, "SIGTERM", existing) for stage in STAGES for existing in (False, True)]
                   + [("written", "SIGINT", False), ("written", "SIGHUP", True), ("moved", "SIGINT", True)])]


@pytest.mark.parametrize("stage,sig,existing", CASES,
                         ids=[f"{c.values[0]}-{c.values[1]}-{'existing' if c.values[2] else 'new'}" for c in CASES])
def test_a_signal_at_each_stage_leaves_the_whole_set_or_nothing(tmp_path, two_runs, stage, sig, existing):
    a, _, ref = two_runs
    out = tmp_path / "out"
    before = None
    if existing:
        out.mkdir()
        (out / "scipy.csv").write_text("an earlier run")
        before = _contents(out)
    proc = _start(stage, sig, tmp_path / "flag", "run", a, "--out", str(out), "--force")
    _, err = proc.communicate(timeout=300)
    signum = getattr(signal, sig)
    assert proc.returncode == 128 + signum, err
    assert f"interrupted ({sig})" in err and "Traceback" not in err
    committed = stage in ("moved", "done")  # a commit once begun is finished: signals wait for its renames
    if committed:
        assert _contents(out) == ref["a"]
    elif existing:
        assert _contents(out) == before
    else:
        assert not out.exists()
    assert not _stray(tmp_path)


@pytest.mark.parametrize("stage", ["written", pytest.param("temp", marks=pytest.mark.slow),
                                   pytest.param("done", marks=pytest.mark.slow)])
def test_a_signal_while_a_recording_is_written(tmp_path, two_runs, stage):
    a, _, _ = two_runs
    rrd = tmp_path / "run.rrd"
    proc = _start(stage, "SIGTERM", tmp_path / "flag", "run", a, "--rrd", str(rrd))
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 128 + signal.SIGTERM, err
    if stage == "done":
        assert rrd.read_bytes()[:4] == b"RRF2"
    else:
        assert not rrd.exists()
    assert not _stray(tmp_path)
