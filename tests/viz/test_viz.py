"""Recordings read back with rerun's own reader and its CLI; rig kinematics; the view command."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

from sloshval import DimensionlessParams, simulate
from sloshval.viz import recording, rig
from sloshval.viz.recording import record_run, record_validation

VENV_BIN = Path(sys.executable).parent
PARAMS = DimensionlessParams()


@pytest.fixture(scope="module")
def engines():
    """Two real engines on one grid: the full eqs. 8-9 and the linearised eq. 14."""
    full = simulate(PARAMS, [0.0, 0.0], [0.6, 0.0], 20.0, dt_out=0.05)
    lin = simulate(PARAMS, [0.0, 0.0], [0.6, 0.0], 20.0, dt_out=0.05, engine="scipy-eq14")
    return {"scipy": full, "scipy-eq14": lin}


@pytest.fixture(scope="module")
def run_file(engines, tmp_path_factory):
    path = tmp_path_factory.mktemp("rrd") / "run.rrd"

    class Scenario:
        name = "free-vibration"

    record_run(path, Scenario(), engines, extra_text="a note for the reader")
    return path


def chunks(path, blueprint=False):
    reader = RrdReader(str(path))
    store = reader.blueprints()[0] if blueprint else None
    out = {}
    for c in reader.stream(store=store).to_chunks():
        out.setdefault(c.entity_path, []).append(c.to_record_batch())
    return out


def column(batches, name):
    """All values of one component over an entity's chunks (temporal chunks only, in time order)."""
    parts = [b for b in batches if name in b.schema.names and "t_bar" in b.schema.names]
    times = np.concatenate([b.column("t_bar").cast("int64").to_numpy() for b in parts])
    values = [v for b in parts for v in b.column(name).to_pylist()]
    order = np.argsort(times, kind="stable")
    return times[order], [values[k] for k in order]


def static_value(batches, name):
    for b in batches:
        if name in b.schema.names and "t_bar" not in b.schema.names:
            return b.column(name).to_pylist()[0]
    raise KeyError(name)


def blueprint_views(path, prefix=""):
    views = {}
    for batches in chunks(path, blueprint=True).values():
        for b in batches:
            if "ViewBlueprint:space_origin" in b.schema.names:
                origin = b.column("ViewBlueprint:space_origin").to_pylist()[0]
                origin = origin[0] if isinstance(origin, list) else origin
                kind = b.column("ViewBlueprint:class_identifier").to_pylist()[0]
                views[origin] = kind[0] if isinstance(kind, list) else kind
    return views


# ------------------------------------------------------------------ record_run
def test_run_recording_has_every_engine_series_with_all_samples(run_file, engines):
    data = chunks(run_file)
    for name, tr in engines.items():
        for series, expected in (("x1", tr.x1), ("x2", tr.x2), ("theta_deg", np.degrees(tr.theta)),
                                 ("phi_deg", np.degrees(tr.phi))):
            times, values = column(data[f"/series/{series}/{name}"], "Scalars:scalars")
            assert len(values) == len(tr), f"{series}/{name}"
            # scalars are stored as float64: exact round trip
            np.testing.assert_array_equal(np.array(values).reshape(-1), expected)
            # durations are stored in integer nanoseconds: t_bar round trips to 1 ns
            np.testing.assert_allclose(times * 1e-9, tr.t, rtol=0, atol=1e-9)
        assert static_value(data[f"/series/x1/{name}"], "SeriesLines:names") == [name]


def test_run_recording_differences_are_against_the_first_engine(run_file, engines):
    data = chunks(run_file)
    assert "/diff/x1/scipy" not in data  # the reference has no difference with itself
    _, values = column(data["/diff/x1/scipy-eq14"], "Scalars:scalars")
    ref, other = engines["scipy"], engines["scipy-eq14"]
    assert len(values) == len(ref)
    np.testing.assert_array_equal(np.array(values).reshape(-1), other.x1 - ref.x1)
    assert static_value(data["/diff/x2/scipy-eq14"], "SeriesLines:names") == ["scipy-eq14 - scipy"]


def test_run_recording_rig_follows_the_trajectory(run_file, engines):
    data = chunks(run_file)
    for name, tr in engines.items():
        g = rig.rig_geometry(rig.physical_of(tr))
        _, translation = column(data[f"/rig/{name}/tank"], "Transform3D:translation")
        tank = np.array([v[0] for v in translation])
        assert tank.shape == (len(tr), 3)
        # translations are stored as float32: about 1e-7 relative on a metre-sized rig
        np.testing.assert_allclose(tank[:, 0], g.L * np.sin(tr.phi), rtol=0, atol=1e-6)
        np.testing.assert_allclose(tank[:, 2], g.L * np.cos(tr.phi), rtol=0, atol=1e-6)
        for part in ("rods/left/arm", "rods/right/arm", "tank/pendulum/arm"):
            _, q = column(data[f"/rig/{name}/{part}"], "Transform3D:quaternion")
            assert len(q) == len(tr), part
        for part in ("base", "tank/walls", "tank/pendulum/arm/bob", "rods/left/arm"):
            assert f"/rig/{name}/{part}" in data, part


def test_run_recording_planes_are_2d_strips_of_the_whole_run(run_file, engines):
    data = chunks(run_file)
    for name, tr in engines.items():
        strips = static_value(data[f"/plane/config/{name}"], "LineStrips2D:strips")
        assert len(strips) == 1 and len(strips[0]) == len(tr)
        # strip points are float32: 1e-6 on values of order 1
        np.testing.assert_allclose(np.array(strips[0]), tr.x, rtol=0, atol=1e-6)
        phase = static_value(data[f"/plane/phase/x2/{name}"], "LineStrips2D:strips")
        np.testing.assert_allclose(np.array(phase[0]), np.column_stack([tr.x2, tr.v[:, 1]]), rtol=0, atol=1e-6)
        times, now = column(data[f"/plane/config/{name}/now"], "Points2D:positions")
        assert len(now) == len(tr)
    walls = static_value(data["/plane/config/walls"], "LineStrips2D:strips")
    assert sorted(s[0][0] for s in walls) == [-1.0, 1.0]


def test_run_recording_static_document(run_file, engines):
    data = chunks(run_file)
    batches = data["/info"]
    assert all("t_bar" not in b.schema.names for b in batches)  # static: no timeline
    text = static_value(batches, "TextDocument:text")
    text = text[0] if isinstance(text, list) else text
    assert text.startswith("# free-vibration")
    for needle in ("| beta | 1 |", f"| mu | {PARAMS.mu:.6g} |", "Physical parameters", "none (free vibration)",
                   "| scipy-eq14 |", "| rerun-sdk | 0.41", "| mujoco |", "a note for the reader",
                   f"| {len(engines['scipy'])} |"):
        assert needle in text, needle


def test_run_recording_blueprint(run_file):
    reader = RrdReader(str(run_file))
    assert len(reader.recordings()) == 1 and len(reader.blueprints()) == 1
    views = blueprint_views(run_file)
    expected = {"/rig": "3D", "/series/x1": "TimeSeries", "/series/x2": "TimeSeries", "/diff/x1": "TimeSeries",
                "/series/theta_deg": "TimeSeries", "/plane/config": "2D", "/plane/phase/x1": "2D",
                "/info": "TextDocument"}
    for origin, kind in expected.items():
        assert views.get(origin) == kind, origin


def test_run_blueprint_axes_show_all_the_data(run_file, engines):
    bp_chunks = chunks(run_file, blueprint=True)
    origin_of = {}
    for entity, batches in bp_chunks.items():
        for b in batches:
            if "ViewBlueprint:space_origin" in b.schema.names:
                origin = b.column("ViewBlueprint:space_origin").to_pylist()[0]
                origin_of[entity] = origin[0] if isinstance(origin, list) else origin
    axes = {origin_of[e.rsplit("/", 1)[0]]: static_value(b, "ScalarAxis:range")
            for e, b in bp_chunks.items() if e.endswith("/ScalarAxis")}
    for origin, values in (("/series/x1", [t.x1 for t in engines.values()]),
                           ("/series/phi_deg", [np.degrees(t.phi) for t in engines.values()]),
                           ("/diff/x2", [engines["scipy-eq14"].x2 - engines["scipy"].x2])):
        rng = axes[origin]
        rng = rng[0] if isinstance(rng, list) and isinstance(rng[0], (list, dict)) else rng
        lo, hi = (rng["min"], rng["max"]) if isinstance(rng, dict) else rng
        data = np.concatenate(values)
        assert lo < data.min() and data.max() < hi, origin


def test_rerun_cli_verifies_the_recording(run_file):
    res = subprocess.run([str(VENV_BIN / "rerun"), "rrd", "verify", str(run_file)], capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 0, res.stderr
    assert "verified without error" in res.stdout + res.stderr


def test_list_input_is_named_by_source(engines, tmp_path):
    a = engines["scipy"]
    path = tmp_path / "list.rrd"
    record_run(path, None, [a, a.replace(source="scipy")])
    data = chunks(path)
    assert "/series/x1/scipy" in data and "/series/x1/scipy-2" in data
    text = static_value(data["/info"], "TextDocument:text")
    assert (text[0] if isinstance(text, list) else text).startswith("# run")


def test_engines_on_different_grids_get_resampled_differences(engines, tmp_path):
    ref = engines["scipy"]
    coarse = simulate(PARAMS, [0.0, 0.0], [0.6, 0.0], 10.0, dt_out=0.13, engine="scipy-eq14")
    path = tmp_path / "grids.rrd"
    record_run(path, None, {"scipy": ref, "coarse": coarse})
    _, values = column(chunks(path)["/diff/x1/coarse"], "Scalars:scalars")
    # the difference lives on the reference's samples inside the common span [0, 9.88]
    assert len(values) == int(np.sum(ref.t <= coarse.t[-1] + 1e-12))


# ------------------------------------------------------------------ atomic writes and bad input
def test_failed_recording_leaves_no_file_and_keeps_the_old_one(engines, tmp_path, monkeypatch):
    path = tmp_path / "kept.rrd"
    record_run(path, None, engines)
    before = path.read_bytes()

    def broken(*args, **kwargs):
        raise RuntimeError("text failed")

    monkeypatch.setattr(recording, "run_text", broken)
    with pytest.raises(RuntimeError, match="text failed"):
        record_run(path, None, engines)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept.rrd"]


@pytest.mark.parametrize("args, error, match", [
    (("out.txt", None, "E"), ValueError, r"`path` must name a \.rrd file, got 'out\.txt'"),
    (("missing/dir/out.rrd", None, "E"), FileNotFoundError, r"folder 'missing/dir' does not exist"),
    (("out.rrd", None, {}), ValueError, "`trajectories` is empty"),
    (("out.rrd", None, [1.5]), TypeError, "must hold Trajectory objects, got float"),
    (("out.rrd", None, {"a": "b"}), TypeError, r"`trajectories\['a'\]` must be a Trajectory, got str"),
    (("out.rrd", None, 3), TypeError, "must be a dict engine -> Trajectory or a list of Trajectory, got int"),
])
def test_record_run_bad_input(args, error, match, engines, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path, scenario, trajs = args
    trajs = engines if trajs == "E" else trajs
    with pytest.raises(error, match=match):
        record_run(path, scenario, trajs)
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ record_validation
def _report(engines):
    ref, other = engines["scipy"], engines["scipy-eq14"]
    err = float(ref.max_error(other).max())
    return {
        "quick": True,
        "cases": [
            {"id": "eq14-vs-full", "figure": "cross-check", "title": "linearised against full equations",
             "engines": ["scipy", "scipy-eq14"], "measured": float(other.amplitude()), "expected": float(ref.amplitude()),
             "error": err, "tolerance": 0.05, "reason": "theta0 = 0.1: the linearisation errs by O(theta0^2)",
             "status": "pass" if err <= 0.05 else "fail", "note": f"error {err:.3g}"},
            {"id": "backbone", "figure": "Fig. 6", "engines": ["sttt"], "measured": None, "expected": None,
             "error": float("nan"), "tolerance": 0.01, "reason": "series truncation", "status": "skipped",
             "skipped": "no STTT engine in this test"},
        ],
    }


@pytest.fixture(scope="module")
def validation_file(engines, tmp_path_factory):
    path = tmp_path_factory.mktemp("val") / "validation.rrd"
    amp = np.linspace(0.1, 2.0, 50)
    report = _report(engines)
    record_validation(path, report, {"eq14-vs-full": engines},
                      {"eq14-vs-full": {"amplitude": (engines["scipy"].t, np.abs(engines["scipy"].x1))},
                       "backbone": {"order 1": (amp, 1.0 + 0.1 * amp**2), "order 2": (amp, 1.0 + 0.1 * amp**2 - 0.01 * amp**4)}})
    return path, report


def test_validation_recording_one_subtree_per_case(validation_file, engines):
    path, report = validation_file
    data = chunks(path)
    for name, tr in engines.items():
        _, values = column(data[f"/cases/eq14-vs-full/series/x1/{name}"], "Scalars:scalars")
        assert len(values) == len(tr)
        assert f"/cases/eq14-vs-full/rig/{name}/tank" in data
        assert f"/cases/eq14-vs-full/plane/config/{name}" in data
    strips = static_value(data[r"/cases/backbone/curves/order\ 1"], "LineStrips2D:strips")
    assert len(strips[0]) == 50
    assert "/cases/backbone/series/x1/scipy" not in data  # no trajectories: no run subtree
    verdict = static_value(data["/cases/eq14-vs-full/verdict"], "TextDocument:text")
    verdict = verdict[0] if isinstance(verdict, list) else verdict
    case = report["cases"][0]
    assert verdict.startswith(f"# eq14-vs-full: {case['status'].upper()}")
    assert case["reason"] in verdict and f"{case['error']:.6g}" in verdict
    skipped = static_value(data["/cases/backbone/verdict"], "TextDocument:text")
    assert "no STTT engine in this test" in (skipped[0] if isinstance(skipped, list) else skipped)
    summary = static_value(data["/summary"], "TextDocument:text")
    assert "1 skipped" in (summary[0] if isinstance(summary, list) else summary)


def test_validation_blueprint_shows_rig_series_and_plane(validation_file):
    path, _ = validation_file
    views = blueprint_views(path)
    for origin, kind in {"/cases/eq14-vs-full/rig": "3D", "/cases/eq14-vs-full/series/x1": "TimeSeries",
                         "/cases/eq14-vs-full/series/x2": "TimeSeries", "/cases/eq14-vs-full/plane/config": "2D",
                         "/cases/eq14-vs-full/verdict": "TextDocument", "/cases/backbone/curves": "2D",
                         "/summary": "TextDocument"}.items():
        assert views.get(origin) == kind, origin
    res = subprocess.run([str(VENV_BIN / "rerun"), "rrd", "verify", str(path)], capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 0, res.stderr


@pytest.mark.parametrize("report, trajs, curves, error, match", [
    ({"x": 1}, {}, {}, ValueError, r"`report` must be a dict with a list under 'cases'.*\['x'\]"),
    ({"cases": [{"figure": "Fig. 6"}]}, {}, {}, ValueError, r"`report\['cases'\]\[0\]` must be a dict with a non-empty 'id'"),
    ({"cases": [{"id": "a"}, {"id": "a"}]}, {}, {}, ValueError, r"repeats case ids \['a'\]"),
    ({"cases": [{"id": "a"}]}, {"b": {}}, {}, ValueError, r"`trajectories_by_case` names cases \['b'\]"),
    ({"cases": [{"id": "a"}]}, {}, {"a": {"c": ([1, 2], [1])}}, ValueError,
     r"curves_by_case\['a'\]\['c'\]: x and y must be equally long .* got 2 and 1"),
    ({"cases": [{"id": "a"}]}, {}, {"a": {"c": 5}}, ValueError, r"must be a pair \(x, y\) of arrays, got int"),
])
def test_record_validation_bad_input(report, trajs, curves, error, match, tmp_path):
    with pytest.raises(error, match=match):
        record_validation(tmp_path / "v.rrd", report, trajs, curves)
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ rig kinematics
def _rotate(q, v):
    """Rotate v by unit quaternions q = (x, y, z, w) (one per row)."""
    u, w = q[:, :3], q[:, 3:4]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def test_rig_drawing_matches_paper_eq5(engines):
    tr = engines["scipy"]
    g = rig.rig_geometry(tr.physical)
    m = rig.rig_motion(tr, g)
    # paper eq. 5, with the paper's y drawn as z: x_p = L sin phi + l sin theta, y_p = L cos phi - l cos theta + H
    np.testing.assert_allclose(m.bob[:, 0], g.L * np.sin(tr.phi) + g.l * np.sin(tr.theta), rtol=0, atol=1e-15)
    np.testing.assert_allclose(m.bob[:, 2], g.L * np.cos(tr.phi) - g.l * np.cos(tr.theta) + g.H, rtol=0, atol=1e-15)
    # the drawn transforms reproduce the same points: pendulum arm (0, 0, -l) turned by the logged quaternion
    q = rig.axis_angle_quaternions([0.0, -1.0, 0.0], m.pendulum_angle)
    bob = m.tank + np.array([0.0, 0.0, g.H]) + _rotate(q, np.array([0.0, 0.0, -g.l]))
    # float64 rotation of a metre-sized vector: rounding only
    np.testing.assert_allclose(bob, m.bob, rtol=0, atol=1e-14)
    q = rig.axis_angle_quaternions([0.0, 1.0, 0.0], m.rod_angle)
    for x_hinge, ys in g.rod_pairs.values():
        tip = np.array([x_hinge, ys[0], 0.0]) + _rotate(q, np.array([0.0, 0.0, g.L]))
        np.testing.assert_allclose(tip, m.tank + np.array([x_hinge, ys[0], 0.0]), rtol=0, atol=1e-14)


def test_bob_meets_the_drawn_wall_at_theta0():
    g = rig.rig_geometry(PARAMS.to_physical())
    bob_x = g.l * np.sin(g.theta0)
    assert bob_x + g.bob_radius == pytest.approx(g.tank_half_width, rel=1e-12)  # rounding only
    contact = g.wall_contact
    assert contact[1, 2] == pytest.approx(g.H - g.l * np.cos(g.theta0), rel=1e-12)
    assert g.tank_bottom < contact[1, 2] - g.bob_radius and g.H < g.tank_top


@pytest.mark.parametrize("H, match", [(0.0, r"`H` must lie in \(0, l\)"), (5.0, r"got 5\.0")])
def test_rig_geometry_bad_input(H, match):
    with pytest.raises(ValueError, match=match):
        rig.rig_geometry(PARAMS.to_physical(), H=H)


def test_axis_angle_quaternions_bad_axis():
    with pytest.raises(ValueError, match=r"`axis` must be a non-zero finite 3-vector, got \[0\.0, 0\.0, 0\.0\]"):
        rig.axis_angle_quaternions([0, 0, 0], [0.1])


# ------------------------------------------------------------------ boundaries and the view command
def test_numerics_and_cli_do_not_load_rerun():
    code = ("import sys, sloshval, sloshval.cli; sloshval.cli.build_parser(); "
            "import sloshval.commands.view; "
            "bad = [m for m in sys.modules if m == 'rerun' or m.startswith(('rerun.', 'viz'))]; "
            "print(bad); sys.exit(1 if bad else 0)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stdout + res.stderr


@pytest.mark.parametrize("argv, match", [
    (["view", "no-such-file.rrd"], "recording 'no-such-file.rrd' does not exist"),
    (["view", "RUN", "--web", "--port", "70000"], r"`--port` must be an integer in \[0, 65535\].*got '70000'"),
    (["view", "RUN", "--web", "--port", "abc"], r"`--port` must be an integer .* got 'abc'"),
])
def test_view_bad_input(argv, match, run_file, capsys):
    from sloshval.cli import main

    argv = [str(run_file) if a == "RUN" else a for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("sloshval view: error: ") and re.search(match, err), err


def _listeners(port: int) -> list[str]:
    """Local addresses (hex, as in /proc/net/tcp) listening on ``port``."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not os.path.exists(table):
            continue
        with open(table) as fh:
            next(fh)
            for line in fh:
                local, state = line.split()[1], line.split()[3]
                addr, p = local.rsplit(":", 1)
                if state == "0A" and int(p, 16) == port:
                    found.append(addr)
    return found


@pytest.mark.skipif(not os.path.exists("/proc/net/tcp"), reason="reads listening sockets from Linux /proc")
def test_view_web_stops_on_every_ctrl_c(run_file):
    """Ctrl-C right after the address is printed, twenty times: a signal taken by the output-relay thread,
    or an exception raised inside subprocess's waiting, once left `sloshval view` hanging (measured:
    2 of 12 such starts before the fix)."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    for i in range(20):  # (a hang came in about 1 of 20 starts: the test catches it often, not always)
        proc = subprocess.Popen([str(VENV_BIN / "sloshval"), "view", str(run_file), "--port", "0", "--web"],
                                stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env)
        try:
            assert "open http://127.0.0.1:" in proc.stdout.readline()
            proc.send_signal(signal.SIGINT)
            assert proc.wait(timeout=20) == 0, i
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()


def test_view_web_serves_on_loopback_and_stops_on_ctrl_c(run_file):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.Popen([str(VENV_BIN / "sloshval"), "view", str(run_file), "--port", "0", "--web"],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env)
    try:
        line = proc.stdout.readline()
        m = re.search(r"open (http://127\.0\.0\.1:(\d+)/\?url=rerun%2Bhttp%3A%2F%2F127\.0\.0\.1%3A(\d+)%2Fproxy)", line)
        assert m, line
        web, grpc = int(m.group(2)), int(m.group(3))
        with urllib.request.urlopen(f"http://127.0.0.1:{web}/", timeout=10) as resp:
            assert resp.status == 200 and b"<html" in resp.read().lower()
        for port in (web, grpc):
            assert _listeners(port) == ["0100007F"], port  # 127.0.0.1 only, not 0.0.0.0
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0
        deadline = time.monotonic() + 5
        while (_listeners(web) or _listeners(grpc)) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _listeners(web) and not _listeners(grpc), "the viewer child outlived `sloshval view`"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


# ------------------------------------------------------------------ the liquid engine in a recording
def test_liquid_run_draws_the_free_surface_and_its_series(tmp_path):
    import sloshval as sv
    from sloshval.inputs.scenario import scenario_from_dict

    sc = scenario_from_dict({
        "name": "liquid", "tank": {"shape": "rectangular", "length": 1.0, "width": 1.0, "height": 0.2,
                                   "fill_depth": 0.05},
        "rig": {"M_empty": 50.0, "L": 1.0, "k": 1465.1}, "liquid": {"cells": 40, "probes": [0.3]},
        "initial": {"x": [0.3, 0.0], "v": [0.0, 0.0]}, "run": {"t_end": 1.0}})
    trajs = {"shallow-water": sv.run_engine("shallow-water", sc), "scipy": sv.run_engine("scipy", sc)}
    path = tmp_path / "liquid.rrd"
    record_run(path, sc, trajs)
    ch = chunks(path)
    rec = trajs["shallow-water"].meta["liquid"]
    times, strips = column(ch["/rig/shallow-water/tank/liquid"], "LineStrips3D:strips")
    assert len(times) == len(trajs["shallow-water"])  # one free-surface line per output time
    first = np.array(strips[0][0])
    # drawn from wall to wall, its height following the depth (the first mode tilts it: right side up)
    assert first[0, 0] < 0 < first[-1, 0] and first[-1, 2] > first[0, 2]
    assert first.shape[0] == rec.x.size + 2
    for series in ("force", "elevation"):
        assert any(p.startswith(f"/series/liquid/{series}/shallow-water") for p in ch), series
    assert "/series/liquid/elevation/shallow-water/probe_0" in ch
    assert "/series/liquid/force" in blueprint_views(path)
