"""Hostile runs, one table per class, each row an example of the second audit: hangs and unbounded work,
orphaned processes, silent stale or wrong results, tracebacks. Each row asserts its class's rule:

- hangs and unbounded work: refused in one line, exit 2, within seconds, nothing written; or, where the
  work is legitimate (a sweep whose values diverge), finished with a stated note;
- orphans: a sweep killed with SIGKILL leaves none of its pool workers alive;
- stale or wrong results: a changed input is computed again, never reused; an ambiguous or contended
  request is refused in one line naming what collides; a corrupt file in --out is computed again.

The classes of argument and file input (code execution, echoes, float spellings, [tank] overrides,
engine logs, fit quality) are in test_hostile.py.
"""

import dataclasses
import http.server
import json
import os
import re
import signal
import socket
import subprocess
import sys
import textwrap
import threading
import time
import warnings

import pytest

from sloshval.sweeps import run as sweep_run
from sloshval.sweeps import theory as sweep_theory
from sloshval.sweeps.output import LOCK_NAME, lock_dir
from sloshval.sweeps.plan import plan_sweep
from sloshval.theory.orbits import forced_periodic

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FIT_SCENARIO = os.path.join(ROOT, "models", "scenarios", "fit-free-decay.toml")
FIT_DATA = os.path.join(ROOT, "models", "data", "fit-free-decay.csv")

SWEEP = """
    name = "hostile-sweep"
    [params]
    delta1 = 0.02
    delta2 = 0.02
    [excitation]
    kind = "harmonic"
    axis = "x"
    amplitude = 0.4
    omega = 1.9
    [run]
    t_end = 10.0
    dt_out = 0.1
"""

TABLE_SWEEP = """
    name = "hostile-table"
    [excitation]
    kind = "table"
    path = "force.csv"
    [run]
    t_end = 4.0
    dt_out = 0.1
"""

#: a cheap sweep: the eq. (14) engine, two periods settled and two measured, one process
QUICK = ["--engine", "scipy-eq14", "--settle", "2", "--measure", "2", "--workers", "1", "--no-continuation",
         "--quiet"]


@pytest.fixture
def sweep_file(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text(textwrap.dedent(SWEEP))
    return str(path)



def assert_one_line(code, err, command, match):
    assert code == 2, err
    assert err.startswith(f"sloshval {command}: error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err and re.search(match, err), err


# ------------------------------------------------------------------ hangs and unbounded work
def _silent_listener():
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen()
    return sock, sock.getsockname()[1], sock.close


def _http_server():
    srv = http.server.HTTPServer(("127.0.0.1", 0), http.server.SimpleHTTPRequestHandler)
    threading.Thread(target=srv.serve_forever, daemon=True).start()

    def stop():
        srv.shutdown()
        srv.server_close()
    return srv, srv.server_port, stop


def _chatty_listener():
    """Answers every connection at once with an HTTP error (read as a Dask frame length: exabytes)."""
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen()

    def serve():
        while True:
            try:
                conn, _ = sock.accept()
            except OSError:
                return
            conn.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")
            time.sleep(0.5)
            conn.close()
    threading.Thread(target=serve, daemon=True).start()
    return sock, sock.getsockname()[1], sock.close


#: (id, listener, what the line says); the handshake's bound is made 1 s here (HANDSHAKE_TIMEOUT, 5 s by default)
SCHEDULERS = [
    ("silent-listener", _silent_listener, r"sent no Dask handshake within 1 s: not a Dask scheduler"),
    ("http-server", _http_server, r"sent no Dask handshake within 1 s: not a Dask scheduler"),
    ("http-reply", _chatty_listener, r"what listens there is not a Dask scheduler"),
]


@pytest.mark.parametrize("listener,match", [s[1:] for s in SCHEDULERS], ids=[s[0] for s in SCHEDULERS])
def test_hang_a_scheduler_that_is_no_dask_scheduler_is_refused_in_seconds(sweep_file, tmp_path, cli, monkeypatch,
                                                                          listener, match):
    monkeypatch.setattr(sweep_run, "HANDSHAKE_TIMEOUT", 1.0)
    _, port, stop = listener()
    out = tmp_path / "out"
    try:
        t0 = time.monotonic()
        code, text, err = cli(["sweep", sweep_file, "--vary", "excitation.omega=1.9,2.0", *QUICK,
                                           "--scheduler", f"tcp://127.0.0.1:{port}", "--out", str(out)])
        wall = time.monotonic() - t0
    finally:
        stop()
    assert_one_line(code, err, "sweep", match)
    assert wall < 10.0, wall  # the handshake's bound, not the 120 s the audit waited
    assert not out.exists()


def _diverging_sweep(cli, sweep_file, out):
    code, text, err = cli(["sweep", sweep_file, "--vary", "excitation.amplitude=0.4,0.5,1e6",
                           "--engine", "mujoco-tree", "--settle", "2", "--measure", "2", "--workers", "1",
                           "--quiet", "--out", str(out), "--json"])
    assert code == 0, err
    return json.loads(text)


NOTE = "continuation over excitation.amplitude = 0.4..0.5 only: the sweep's points diverged at 1e+06"


def test_hang_a_diverging_swept_value_is_left_out_of_the_continuation(sweep_file, tmp_path, cli, monkeypatch):
    # the MuJoCo chains finish (the 1e6 points diverge); the continuation is asked only over the bounded values.
    # Its cost is not this test's business (the slow test below runs it): what it is asked is
    asked = []

    def asked_only(system_at, value_range, *a, **k):
        asked.append(tuple(value_range))
        raise sweep_theory.Budget("stopped here by the test")

    monkeypatch.setattr(forced_periodic, "continue_periodic", asked_only)
    s = _diverging_sweep(cli, sweep_file, tmp_path / "out")
    assert s["diverged"] >= 1 and asked == [(0.4, 0.5)]
    assert NOTE in s["continuation"]["notes"]
    assert {"points.parquet", "sweep.json", "sweep.png"} <= set(os.listdir(tmp_path / "out"))


@pytest.mark.slow
def test_hang_a_diverging_swept_value_ends_with_a_note(sweep_file, tmp_path, cli, monkeypatch):
    # the real continuation, its budget made small so that the test ends in a minute (the rule is the same)
    monkeypatch.setattr(sweep_theory, "MAX_SHOOTS", 40)
    t0 = time.monotonic()
    s = _diverging_sweep(cli, sweep_file, tmp_path / "out")
    assert time.monotonic() - t0 < 300.0  # the audit's run never ended
    assert NOTE in s["continuation"]["notes"]


@pytest.mark.parametrize("engine", ["scipy-eq14", "scipy"])
def test_hang_a_swept_value_too_costly_for_a_python_engine_is_refused_before_any_point(sweep_file, tmp_path, cli,
                                                                                     engine):
    # at amplitude 1e6 each point of 150 + 30 periods needs about 3.2e6 DOP853 steps (measured 6.4e4 evaluations
    # per t_bar at t_bar 20, 565 t_bar a point: some 11 minutes a point of eq. 14), and the sweep never checked
    # a point's cost: the command ran for tens of minutes; it is refused in one line before anything runs
    out = tmp_path / "out"
    code, text, err = cli(["sweep", sweep_file, "--vary", "excitation.amplitude=0.4,0.5,1e6", "--engine", engine,
                           "--workers", "1", "--out", str(out), "--json"])
    assert_one_line(code, err, "sweep", rf"--vary excitation.amplitude=1000000.0: engine `{engine}`: this run needs "
                                        r"at least 3.\d+e\+06 integration steps .* at most 2e\+06 are allowed for an "
                                        r"engine that integrates in Python")
    assert json.loads(text)["error"]["field"] == "--vary excitation.amplitude"
    assert json.loads(text)["error"]["value"] == 1e6
    assert not out.exists()


def test_hang_a_costly_swept_value_is_allowed_where_the_points_are_short(sweep_file):
    # the same point over 2 + 2 periods is 7e4 steps: the estimate is per point, of its own span
    plan = plan_sweep(sweep_file, "excitation.amplitude=0.4,1e6", engine="scipy-eq14", settle=2, measure=2)
    assert len(plan.chains) == 2


def test_hang_a_continuation_over_its_budget_is_cut_off(sweep_file, monkeypatch):
    # a continuation that never ends on its own (it asks for the model at one value after another)
    def endless(system_at, value_range, start, **k):
        while True:
            system_at(start)

    monkeypatch.setattr(forced_periodic, "continue_periodic", endless)
    monkeypatch.setattr(sweep_theory, "MAX_SHOOTS", 50)
    plan = plan_sweep(sweep_file, "excitation.omega=1.9,2.0", engine="scipy-eq14", direction="up")
    res = sweep_theory.continue_theory(plan, [])
    reason = "the continuation was stopped after 50 shooting integrations (its budget)"
    assert not res["available"] and res["branches"][0]["reason"] == reason
    assert res["notes"] == [f"no continuation: {reason}"]
    monkeypatch.setattr(sweep_theory, "MAX_SHOOTS", 10**9)
    monkeypatch.setattr(sweep_theory, "MAX_WALL_S", 0.2)
    t0 = time.monotonic()
    res = sweep_theory.continue_theory(plan, [])
    assert time.monotonic() - t0 < 5.0
    assert res["branches"][0]["reason"] == "the continuation was stopped after 0.2 s (its budget)"


def test_hang_bounded_stretch_keeps_the_longest_run_of_bounded_values():
    assert sweep_theory.bounded_stretch([0.4, 0.5, 1e6], {1e6}) == (0.4, 0.5)
    assert sweep_theory.bounded_stretch([1, 2, 3, 4, 5, 6], {3}) == (4, 6)
    assert sweep_theory.bounded_stretch([1, 2, 3], {2}) is None
    assert sweep_theory.bounded_stretch([3, 1, 2], set()) == (1, 3)


SIZES = [
    ("fit-starts", ["fit", FIT_SCENARIO, "--data", FIT_DATA, "--fit", "beta", "--starts", "100000"],
     "fit", r"--starts must be an integer in \[1, 1000\] \(each start is a whole fit\), got 100000"),
    ("fit-starts-huge", ["fit", FIT_SCENARIO, "--data", FIT_DATA, "--fit", "beta", "--starts", "9" * 300],
     "fit", r"--starts must be an integer in \[1, 1000\] .*got 1e\+300$"),
    ("bench-nroll", ["bench", "--nroll", "100000000"], "bench",
     r"--nroll must be an integer in \[1, 4096\] \(rollouts in one timed batch\), got 100000000"),
    ("bench-steps", ["bench", "--nroll", "4000", "--nstep", "1000000"], "bench",
     r"--nroll x --nstep x \(--repeats \+ 1\) x 6 variants asks for 1\.44e\+11 integration steps; at most 1e\+08"),
]


@pytest.mark.parametrize("argv,command,match", [s[1:] for s in SIZES], ids=[s[0] for s in SIZES])
def test_hang_user_sized_work_is_capped_before_it_starts(tmp_path, cli, monkeypatch, argv, command, match):
    monkeypatch.chdir(tmp_path)
    t0 = time.monotonic()
    code, text, err = cli(argv)
    assert_one_line(code, err, command, match.rstrip("$"))
    assert time.monotonic() - t0 < 30.0 and os.listdir(tmp_path) == []



def _scenario(tmp_path, params: str = "", velocity: str = "[0.0, 0.0]", t_end: float = 20.0) -> str:
    path = tmp_path / "bound.toml"
    path.write_text(f'name = "bound"\n[params]\n{params}\n[initial]\nx = [1.1, 0.0]\nv = {velocity}\n'
                    f'[run]\nt_end = {t_end}\ndt_out = 0.1\n')
    return str(path)


PRECISION = os.path.join(ROOT, "models", "scenarios", "precision-free-impact.toml")

#: the third audit's runs without a bound, each refused in one line before anything runs: (id, the scenario's
#: [params], its initial velocity, the command after the scenario path (None: no scenario file), the command
#: name, what the line says)
UNBOUNDED = [
    # the initial energy of v0 = [1e6, 0] sends x1 to ~11, where the n = 6 wall's rate is 5.2e5 per t_bar
    ("fast-start-scipy", "", "[1e6, 0.0]", ["--engine", "scipy"], "run",
     r"engine `scipy`: this run needs at least 3.34e\+07 integration steps \(20 a cycle of the wall at amplitude "
     r"\|x1\| ~ 11 .*where the wall holds the initial energy of v0 = \[1000000.0, 0.0\]\).* at most 2e\+06"),
    ("fast-start-pinocchio", "", "[1e6, 0.0]", ["--engine", "pinocchio"], "run",
     r"engine `pinocchio`: this run needs at least 3.34e\+07 integration steps .*initial energy of v0"),
    # delta1 = 1e6: the damping rate of B^-1 2D is 8e6 per t_bar, DOP853 stable for h c <= 6.39
    ("stiff-damping-scipy", "delta1 = 1e6", "[0.0, 0.0]", ["--engine", "scipy"], "run",
     r"engine `scipy`: this run needs at least 2.5e\+07 integration steps \(the damping's stiffness: .*c = 8e\+06 "
     r".*take an implicit method: scipy_method = \"Radau\"\)"),
    ("stiff-damping-pinocchio", "delta1 = 1e6", "[0.0, 0.0]", ["--engine", "pinocchio-tree"], "run",
     r"engine `pinocchio-tree`: this run needs at least 2.5e\+07 integration steps \(the damping's stiffness"),
    ("stiff-rod-damping-scipy", "delta2 = 1e6", "[0.0, 0.0]", ["--engine", "scipy"], "run",
     r"this run needs at least 3.13e\+06 integration steps \(the damping's stiffness: .*delta2 = 1e\+06"),
    # 1.12880910246433e-08 s over the study's 40 t_bar is 8e8 steps: held to run --timestep's budget
    ("precision-timesteps", None, None, ["precision", PRECISION, "--timesteps", "1.12880910246433e-08"], "precision",
     r"`timesteps`: 1.12880910246\d+e-08 s over t_end = 40 t_bar \(9.03 s\) is 8e\+08 steps in one run; at most "
     r"1e\+08"),
    # 6.8e7 steps a run at 1e-7 s: the fit's fewest runs (4 for each of 2 starts, 1 window, 2 other n) are 1.1e9
    ("fit-timestep", None, None, ["fit", FIT_SCENARIO, "--data", FIT_DATA, "--fit", "beta,delta1,delta2,n",
                                  "--n-range", "5:7", "--starts", "2", "--engine", "mujoco-tree", "--timestep",
                                  "1e-7"], "fit",
     r"this fit needs at least 1.11e\+09 integration steps .*a run over the whole record being 6.77e\+07 steps on "
     r"`mujoco-tree`\); at most 1e\+09 are allowed for a fit as a whole \(raise --timestep"),
]


@pytest.mark.parametrize("params,velocity,argv,command,match", [u[1:] for u in UNBOUNDED], ids=[u[0] for u in UNBOUNDED])
def test_hang_every_run_is_bounded_before_it_starts(tmp_path, cli, monkeypatch, params, velocity, argv, command,
                                                    match):
    monkeypatch.chdir(tmp_path)
    if params is None:
        full = argv
    else:
        full = ["run", _scenario(tmp_path, params, velocity), *argv]
    before = sorted(os.listdir(tmp_path))
    t0 = time.monotonic()
    code, text, err = cli(full)
    assert_one_line(code, err, command, match)
    assert time.monotonic() - t0 < 60.0  # refused before any run (the audit's runs never ended)
    assert sorted(os.listdir(tmp_path)) == before


def test_hang_a_fit_is_stopped_when_its_runs_exceed_the_fits_budget(tmp_path, cli, monkeypatch):
    # the budget of a fit as a whole, held while it runs: made small here (its fewest runs fit, its runs do not)
    from sloshval.fitting import core as fit_core

    monkeypatch.setattr(fit_core, "MAX_FIT_PYTHON_STEPS", 60_000.0)
    code, text, err = cli(["fit", FIT_SCENARIO, "--data", FIT_DATA, "--fit", "beta", "--starts", "1",
                           "--engine", "scipy-eq14"])
    assert_one_line(code, err, "fit", r"the fit has spent [\d.e+]+ integration steps in \d+ engine runs and is not "
                                      r"done; at most 6e\+04 are allowed for a fit as a whole")


def _wait_for(predicate, timeout: float, proc=None) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        if proc is not None and proc.poll() is not None:
            return False
        time.sleep(0.05)
    return predicate()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="POSIX signals")
@pytest.mark.parametrize("sig", ["SIGTERM", "SIGHUP", "SIGINT"])
def test_hang_a_python_excitation_in_an_endless_loop_ends_on_a_signal(tmp_path, sig):
    marker = tmp_path / "looping"
    path = tmp_path / "endless.toml"
    path.write_text(textwrap.dedent(f"""
        name = "endless"
        [initial]
        x = [1.1, 0.0]
        v = [0.0, 0.0]
        [excitation]
        kind = "python"
        target = "{os.path.join(ROOT, 'tests', 'data', 'excitation_functions.py')}:endless"
        [run]
        t_end = 2.0
        dt_out = 0.1
        engines = ["scipy-eq14"]
    """))
    env = {**os.environ, "ENDLESS_MARKER": str(marker)}
    # SIGINT: a child of this test would inherit an ignored SIGINT from a background shell; the default restored
    proc = subprocess.Popen([sys.executable, "-m", "sloshval", "run", str(path), "--allow-python"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        assert _wait_for(marker.exists, 120, proc), proc.communicate()
        proc.send_signal(getattr(signal, sig))
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 128 + getattr(signal, sig), err
    assert err == f"sloshval run: interrupted ({sig})\n"


def test_hang_a_recording_write_that_does_not_end_is_given_up(monkeypatch, tmp_path):
    # rerun's writer onto a full disk never returns: the wait for it is bounded (WRITE_TIMEOUT_S, made short here)
    # and the process is then ended at exit without rerun's shutdown (recorded here, not done: it would end pytest)
    recording = pytest.importorskip("sloshval.viz.recording")
    given_up = []
    monkeypatch.setattr(recording, "WRITE_TIMEOUT_S", 0.5)
    monkeypatch.setattr(recording, "_exit_without_rerun", given_up.append)
    release = threading.Event()
    with pytest.raises(OSError, match=r"the recording was not written within 0.5 s \(is the disk full or stalled\?\)"):
        recording._bounded(lambda: release.wait(60), tmp_path / "r.rrd")
    release.set()
    assert len(given_up) == 1 and isinstance(given_up[0], OSError)


@pytest.fixture
def full_disk(tmp_path):
    """A 200 KiB tmpfs (root only): a recording of a 40 t_bar run does not fit."""
    folder = tmp_path / "full"
    folder.mkdir()
    if os.geteuid() != 0:
        pytest.skip("mounting a small tmpfs needs root")
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=200k", "tmpfs", str(folder)], capture_output=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.decode(errors='replace').strip()}")
    try:
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], capture_output=True)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="POSIX signals, a tmpfs")
def test_hang_a_recording_onto_a_full_disk_ends_at_once(tmp_path, full_disk):
    # the audit: `--rrd` onto a full disk never exited and ignored SIGTERM (rerun's file writer blocked in native
    # code); the recording is now built in memory and written by the atomic writer, whose failed write ends the
    # command with one line, well before any signal is needed
    path = tmp_path / "s.toml"
    path.write_text('name = "s"\n[initial]\nx = [1.1, 0.0]\nv = [0.0, 0.0]\n[run]\nt_end = 40.0\ndt_out = 0.01\n'
                    'engines = ["scipy-eq14"]\n')
    proc = subprocess.run([sys.executable, "-m", "sloshval", "run", str(path), "--rrd", str(full_disk / "r.rrd")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "No space left on device" in proc.stderr and "nothing was written there" in proc.stderr
    assert os.listdir(full_disk) == []  # no partial recording, no temporary file


# ------------------------------------------------------------------ orphans
def _children(pid: int) -> list[int]:
    out = []
    for name in os.listdir("/proc"):
        if name.isdigit():
            try:
                with open(f"/proc/{name}/stat") as fh:
                    fields = fh.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(name))
    return out


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"  # a zombie has ended (its parent reaps it)
    except OSError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc to find the pool's workers")
def test_orphans_a_process_pool_sweep_killed_with_sigkill_leaves_no_worker(sweep_file, tmp_path):
    # a 2-D map on the scipy engine: one process per chain; long chains, so the workers are busy when killed
    argv = [sys.executable, "-m", "sloshval", "sweep", sweep_file, "--vary", "excitation.omega=1.8,1.9,2.0",
            "--vary", "excitation.amplitude=0.3,0.4", "--engine", "scipy", "--settle", "400", "--measure", "2",
            "--workers", "2", "--no-continuation", "--quiet", "--out", str(tmp_path / "out")]
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        workers = []
        while len(workers) < 2 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
            workers = _children(proc.pid)
        assert len(workers) >= 2, "the sweep never started its pool"
        time.sleep(0.5)  # the workers have taken their chains
        workers = _children(proc.pid)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        # the kernel's parent-death signal is immediate; the watchdog fallback looks every WATCH_PERIOD_S (1 s)
        deadline = time.monotonic() + 10
        while any(_alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.05)
        survivors = [w for w in workers if _alive(w)]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    for w in survivors:  # never leave them running, whatever the assertion says
        os.kill(w, signal.SIGKILL)
    assert survivors == []


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc to find the pool's workers")
@pytest.mark.parametrize("sig", ["SIGTERM", "SIGHUP", "SIGINT"])
def test_orphans_validate_jobs_2_ended_by_a_signal_leaves_no_worker(sig):
    # two cases on two workers (the engine matrix alone runs 24 s): the signal arrives while both work. Before,
    # SIGTERM and SIGHUP killed the command and left both workers running, reparented to init
    argv = [sys.executable, "-m", "sloshval", "validate", "--jobs", "2", "--case", "cross.engine-matrix", "--case",
            "wall.period.n12.scipy"]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    workers = []
    try:
        assert _wait_for(lambda: len(_children(proc.pid)) >= 2, 120, proc), "the pool never started"
        time.sleep(0.5)  # the workers have taken their cases
        workers = _children(proc.pid)
        proc.send_signal(getattr(signal, sig))
        out, err = proc.communicate(timeout=60)
        # the command ends its workers before it exits; the parent-death signal would end them at once too
        assert _wait_for(lambda: not any(_alive(w) for w in workers), 10)
        survivors = [w for w in workers if _alive(w)]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for w in workers:  # never leave them running, whatever the assertions say
            if _alive(w):
                os.kill(w, signal.SIGKILL)
    assert survivors == []
    assert proc.returncode == 128 + getattr(signal, sig), err
    assert err.endswith(f"sloshval validate: interrupted ({sig})\n"), err


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc to see the pool's workers end")
def test_orphans_a_pool_left_by_an_exception_ends_its_workers_at_once():
    from sloshval.core.processes import process_pool

    with pytest.raises(KeyboardInterrupt):
        with process_pool(2) as pool:
            futures = [pool.submit(time.sleep, 600) for _ in range(2)]
            assert _wait_for(lambda: all(f.running() for f in futures), 60)
            procs = list(pool._processes.values())
            raise KeyboardInterrupt
    # ended, not waited for (each had 600 s to sleep). Read from /proc, not Process.is_alive(): the executor's
    # own thread may reap a worker first, and is_alive() then stays True for a process that has ended
    assert not any(_alive(p.pid) for p in procs)


# ------------------------------------------------------------------ messages
def test_a_warning_raised_in_a_pool_worker_is_printed_once_by_the_command_line(tmp_path, cli):
    # a python excitation that warns mid-run (t_bar > 1, never at the check at t_bar = 0 in this process),
    # two chains in two worker processes: each worker's warnings came back to no one (a forked worker recorded
    # them in its copy of the command's list); now one line as the command line prints every warning
    path = tmp_path / "warns.toml"
    path.write_text(textwrap.dedent(f"""
        name = "warns"
        [excitation]
        kind = "python"
        target = "{os.path.join(ROOT, 'tests', 'data', 'excitation_functions.py')}:extrapolated"
        [run]
        t_end = 4.0
        dt_out = 0.1
    """))
    code, text, err = cli(["sweep", "--allow-python", str(path), "--vary", "params.delta1=0.01,0.02", "--vary",
                           "params.delta2=0.01,0.02", "--engine", "scipy-eq14", "--start", "scenario", "--settle-time",
                           "1", "--measure-time", "2", "--workers", "2", "--no-continuation", "--quiet", "--json"])
    assert code == 0, err
    assert json.loads(text)["computed_chains"] == 2
    assert err == "sloshval sweep: warning: extrapolated: the record ends at t_bar = 1, its last value held\n"


def test_pool_warnings_are_raised_again_in_the_plans_order_once_each(monkeypatch):
    from sloshval.sweeps.run import reemit

    w = (UserWarning, "a", "f.py", 1), (RuntimeWarning, "b", "g.py", 2)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        reemit({3: [w[1], w[0]], 0: [w[0]], 1: []})  # chain 3 finished first
    assert [(c.category, str(c.message), c.filename, c.lineno) for c in caught] == [w[0], w[1]]


# ------------------------------------------------------------------ silent stale or wrong results
def _table_sweep(tmp_path, rows):
    (tmp_path / "force.csv").write_text("t,fx,fy\n" + "".join(f"{t},{fx},0\n" for t, fx in rows))
    path = tmp_path / "table.toml"
    path.write_text(textwrap.dedent(TABLE_SWEEP))
    return str(path)


def test_stale_a_changed_table_file_is_computed_again(tmp_path, cli):
    sc = _table_sweep(tmp_path, [(0, 0.0), (2, 0.3), (4, 0.0)])
    argv = ["sweep", sc, "--vary", "params.delta1=0.01,0.02", "--start", "scenario", "--settle-time", "0.5",
            "--measure-time", "1.0", *QUICK, "--out", str(tmp_path / "out"), "--json"]
    code, text, err = cli(argv)
    assert code == 0, err
    first = json.loads(text)
    code, text, err = cli(argv)
    assert code == 0 and json.loads(text)["reused_chains"] == 1  # unchanged: reused
    _table_sweep(tmp_path, [(0, 0.0), (2, 0.6), (4, 0.0)])  # the same scenario file, another record
    code, text, err = cli(argv)
    again = json.loads(text)
    assert code == 0 and again["reused_chains"] == 0, err
    assert [p["x1_max"] for p in again["points"]] != [p["x1_max"] for p in first["points"]]


def test_stale_a_changed_python_source_changes_the_chain_key(sweep_file, tmp_path):
    import importlib.util

    from sloshval.inputs.excitation.python import Python

    src = tmp_path / "force_law.py"

    def key_with(body):
        src.write_text(f"def force(t):\n    return ({body}, 0.0)\n")
        spec = importlib.util.spec_from_file_location("hostile_force_law", src)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        plan = plan_sweep(sweep_file, "params.delta1=0.01,0.02", engine="scipy-eq14", direction="up")
        sc = plan.scenario.replace(excitation=Python.from_callable(module.force))
        return dataclasses.replace(plan.chains[0], scenario=sc).key

    assert key_with("0.1") == key_with("0.1")
    assert key_with("0.1") != key_with("0.2")  # the same target, another function body: another chain


def test_wrong_one_axis_under_two_spellings_is_refused(sweep_file, tmp_path, cli):
    out = tmp_path / "out"
    code, text, err = cli(["sweep", sweep_file, "--vary", "excitation.omega=1.9,2.0", "--vary",
                                       "excitation[0].omega=1.8,2.1", *QUICK, "--out", str(out)])
    assert_one_line(code, err, "sweep", r"--vary names a PATH twice: 'excitation.omega' and 'excitation\[0\]\.omega' "
                                        r"\(one value, two spellings\)")
    assert not out.exists()


def test_wrong_two_sweeps_on_one_out_the_second_is_refused_naming_the_holder(sweep_file, tmp_path, cli):
    out = tmp_path / "out"
    out.mkdir()
    with lock_dir(str(out)):  # a sweep in progress on out/ (this process holds its lock)
        before = sorted(os.listdir(out))
        t0 = time.monotonic()
        code, text, err = cli(["sweep", sweep_file, "--vary", "excitation.omega=1.9,2.0", *QUICK,
                                           "--out", str(out)])
        assert time.monotonic() - t0 < 10.0  # at once, not after computing
        assert_one_line(code, err, "sweep", rf"--out '.*out': another sweep \(pid {os.getpid()}\) is writing into "
                                            r"this folder")
        assert sorted(os.listdir(out)) == before == [LOCK_NAME]
    assert os.listdir(out) == []  # the lock goes with its holder
    code, text, err = cli(["sweep", sweep_file, "--vary", "excitation.omega=1.9,2.0", *QUICK,
                                       "--out", str(out)])
    assert code == 0, err and LOCK_NAME not in os.listdir(out)


@pytest.mark.slow  # two real processes (20 s); the rule is the row above's
def test_wrong_two_sweep_processes_on_one_out(sweep_file, tmp_path):
    out = tmp_path / "out"
    argv = [sys.executable, "-m", "sloshval", "sweep", sweep_file, "--vary", "excitation.omega=1.8,1.9,2.0",
            "--engine", "scipy-eq14", "--settle", "60", "--measure", "2", "--workers", "1", "--no-continuation",
            "--quiet", "--out", str(out)]
    first = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while not (out / LOCK_NAME).exists() and time.monotonic() < deadline:
            time.sleep(0.02)
        second = subprocess.run(argv, capture_output=True, text=True, timeout=120)
        assert first.wait(timeout=300) == 0, first.stderr.read()
    finally:
        if first.poll() is None:
            first.kill()
            first.wait()
    assert second.returncode == 2 and second.stderr.count("\n") == 1, second.stderr
    assert f"another sweep (pid {first.pid}) is writing into this folder" in second.stderr


CORRUPT = ["[]", "null"]  # the audit's two; other forms: test_runs_fuzz.py ("[]" and an empty file)


@pytest.mark.parametrize("content", CORRUPT)
def test_wrong_a_corrupt_chain_file_is_computed_again(sweep_file, tmp_path, cli, content):
    out = tmp_path / "out"
    argv = ["sweep", sweep_file, "--vary", "excitation.omega=1.9,2.0", *QUICK, "--direction", "up", "--out", str(out),
            "--json"]
    code, text, err = cli(argv)
    assert code == 0, err
    good = json.loads(text)["points"]
    (chain,) = [f for f in os.listdir(out) if f.startswith("chain-")]
    key = chain[len("chain-"):-len(".json")]
    (out / chain).write_text(content.replace("KEY", key))
    code, text, err = cli(argv)
    assert code == 0 and "Traceback" not in err, err
    s = json.loads(text)
    assert s["reused_chains"] == 0 and s["points"] == good
    assert json.loads((out / chain).read_text())["key"] == key  # rewritten whole


@pytest.mark.parametrize("content", ["[]"])
def test_wrong_a_corrupt_continuation_file_is_computed_again(sweep_file, tmp_path, monkeypatch, content):
    from sloshval.sweeps.core import sweep

    done = {"available": True, "model": "eq14", "folds": [], "notes": [], "branches": [
        {"available": True, "values": [1.9, 2.0], "x1_max": [0.1, 0.1], "x2_max": [0.1, 0.1],
         "max_modulus": [0.5, 0.5], "stable": [True, True], "folds": [], "message": "", "converged": True,
         "model": "eq14"}]}
    calls = []
    monkeypatch.setattr(sweep_run, "continue_theory", lambda plan, chains=None: calls.append(1) or dict(done))
    kw = dict(engine="scipy-eq14", direction="up", settle=2, measure=2, workers=1, out=str(tmp_path / "out"))
    sweep(sweep_file, "excitation.omega=1.9,2.0", **kw)
    (kept,) = (tmp_path / "out").glob("continuation-*.json")
    kept.write_text(content)
    res = sweep(sweep_file, "excitation.omega=1.9,2.0", **kw)
    assert calls == [1, 1] and res.continuation["available"]


@pytest.mark.parametrize("line,match", [
    ("rtol = 1e-300", r"\[fit\] rtol must be a number in \[1e-13, 0\.001\] .*got 1e-300"),
    ("rtol = \"tight\"", r"\[fit\] rtol must be a number in \[1e-13, 0\.001\] .*got 'tight'"),
    ("starts = 100000", r"\[fit\] starts must be an integer in \[1, 1000\] .*got 100000"),
    ("max_iter = 1.5", r"\[fit\] max_iter must be an integer in \[1, 1000\], got 1\.5"),
    ("seed = -1", r"\[fit\] seed must be an integer in \[0, "),
])
def test_wrong_a_fit_table_value_is_one_line_naming_the_field(tmp_path, cli, line, match):
    text = open(FIT_SCENARIO).read() + f"\n[fit]\n{line}\n"
    path = tmp_path / "fit.toml"
    path.write_text(text)
    code, out, err = cli(["fit", str(path), "--data", FIT_DATA, "--fit", "beta"])
    assert_one_line(code, err, "fit", match)
