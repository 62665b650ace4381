"""Rerun recordings (.rrd) of runs and of validation reports: every engine side by side.

Layout of one run's subtree (``P`` is "" for ``record_run``, "/cases/<id>" in ``record_validation``)::

    P/rig/<engine>                      the Fig. 2 rig of one engine, placed beside the others
        base, rods/{left,right}/arm, tank, tank/walls, tank/pendulum/arm, tank/pendulum/arm/bob
    P/series/{x1,x2,theta_deg,phi_deg}/<engine>   scalars on the timeline t_bar
    P/diff/{x1,x2}/<engine>             engine minus the first engine, on the first engine's times
    P/plane/config/<engine>             configuration plane (x1, x2): a 2-D line strip, and /now
    P/plane/phase/{x1,x2}/<engine>      phase portraits (x, x'): line strips, and /now
    P/info                              parameters, excitation, engines, versions (markdown, static)

Whole arrays go in with ``send_columns`` (one chunk per series), what does not change is
logged ``static``; the default blueprint (``viz.blueprint``) travels in the file. Files are
written to a temporary name beside the target and renamed into place only when complete.
"""

from __future__ import annotations

import atexit
import contextlib
import dataclasses
import errno
import importlib.metadata
import math
import os
import platform
import signal
import sys
import threading
import time
import uuid
from pathlib import Path

import numpy as np
import rerun as rr

from sloshval.core import atomic
from sloshval.core.errors import InputError
from sloshval.model.trajectory import Trajectory
from sloshval.viz import blueprint as bp
from sloshval.viz.rig import axis_angle_quaternions, physical_of, rig_geometry, rig_motion

__all__ = ["AtomicRecording", "record_run",
           "record_validation", "engine_colour", "normalise_trajectories", "APPLICATION_ID"]

APPLICATION_ID = "sloshval"

#: Fixed colours for the known engines, so an engine looks the same in every recording.
ENGINE_COLOURS = {
    "mujoco": (31, 119, 180),
    "mujoco-tree": (23, 190, 207),
    "scipy": (255, 127, 14),
    "scipy-eq14": (214, 39, 40),
    "sttt": (44, 160, 44),
    "exact": (148, 103, 189),
    "analytic": (140, 86, 75),
    "shallow-water": (0, 128, 160),
}
_FALLBACK_COLOURS = ((227, 119, 194), (188, 189, 34), (127, 127, 127), (255, 187, 120), (152, 223, 138))

_GREY = (150, 150, 150)
_WALL = (60, 60, 75)  # dark slate: no engine colour is near it


def engine_colour(name: str, index: int = 0) -> tuple[int, int, int]:
    """The engine's colour (a fixed one for known engines, else one of a fallback cycle)."""
    if name in ENGINE_COLOURS:
        return ENGINE_COLOURS[name]
    return _FALLBACK_COLOURS[index % len(_FALLBACK_COLOURS)]


def _distinct_colours(names) -> dict[str, tuple[int, int, int]]:
    out, used, k = {}, set(), 0
    for name in names:
        c = ENGINE_COLOURS.get(name)
        if c is None or c in used:
            while _FALLBACK_COLOURS[k % len(_FALLBACK_COLOURS)] in used and k < 2 * len(_FALLBACK_COLOURS):
                k += 1
            c = _FALLBACK_COLOURS[k % len(_FALLBACK_COLOURS)]
            k += 1
        used.add(c)
        out[name] = c
    return out


def normalise_trajectories(trajectories, what: str = "trajectories") -> dict[str, Trajectory]:
    """A dict engine name -> Trajectory from a dict or a list (named by ``source``; repeats get -2, -3 ...)."""
    if isinstance(trajectories, dict):
        items = list(trajectories.items())
    elif isinstance(trajectories, (list, tuple)):
        items, seen = [], {}
        for tr in trajectories:
            if not isinstance(tr, Trajectory):
                raise TypeError(f"`{what}` must hold Trajectory objects, got {type(tr).__name__}: {tr!r:.80}")
            seen[tr.source] = seen.get(tr.source, 0) + 1
            items.append((tr.source if seen[tr.source] == 1 else f"{tr.source}-{seen[tr.source]}", tr))
    else:
        raise TypeError(f"`{what}` must be a dict engine -> Trajectory or a list of Trajectory, "
                        f"got {type(trajectories).__name__}")
    out = {}
    for name, tr in items:
        if not isinstance(name, str) or not name.strip():
            raise InputError(f"`{what}`: engine names must be non-empty strings, got {name!r}")
        if not isinstance(tr, Trajectory):
            raise TypeError(f"`{what}[{name!r}]` must be a Trajectory, got {type(tr).__name__}")
        out[name] = tr
    return out


# ------------------------------------------------------------------ text
def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for dist in ("sloshval", "numpy", "scipy", "mujoco", "rerun-sdk"):
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def _fmt(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.6g}"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_fmt(v)}" for k, v in value.items()) + "}"
    if isinstance(value, np.ndarray):
        if value.size > 8:
            return f"array{value.shape} [{_fmt(value.flat[0])} ... {_fmt(value.flat[-1])}]"
        return "[" + ", ".join(_fmt(v) for v in value.reshape(-1)) + "]"
    if isinstance(value, (list, tuple)):
        if len(value) > 8:
            return f"[{_fmt(value[0])}, ... {len(value)} values ..., {_fmt(value[-1])}]"
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    return str(value)


def _table(rows, header=("name", "value")) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        lines.append("| " + " | ".join(_fmt(c).replace("|", "\\|") for c in row) + " |")
    return "\n".join(lines)


def _excitation_text(excitation) -> str:
    if excitation is None:
        return "none (free vibration)"
    kind = getattr(excitation, "kind", "") or type(excitation).__name__
    if dataclasses.is_dataclass(excitation) and not isinstance(excitation, type):
        fields = ", ".join(f"{f.name}={_fmt(getattr(excitation, f.name))}" for f in dataclasses.fields(excitation))
        return f"`{kind}`" + (f": {fields}" if fields else "")
    return f"`{kind}`: {excitation!r}"


def _scalar_meta(meta: dict) -> dict:
    return {k: v for k, v in meta.items() if isinstance(v, (str, int, float, bool, np.integer, np.floating))}


def run_text(name: str, trajectories: dict[str, Trajectory], extra_text: str | None = None,
             notes: list[str] | None = None) -> str:
    """Markdown of a run: parameters, physical set, excitation, engines, versions."""
    first = next(iter(trajectories.values()))
    parts = [f"# {name}", ""]
    parts += ["## Dimensionless parameters (paper eqs. 12-13)", _table(first.params.as_dict().items()), ""]
    physical = next((t.physical for t in trajectories.values() if t.physical is not None), None)
    if physical is not None:
        parts += ["## Physical parameters (SI)", _table(physical.as_dict().items()), ""]
    excitations = {e: _excitation_text(t.excitation) for e, t in trajectories.items()}
    if len(set(excitations.values())) == 1:
        parts += ["## Excitation", next(iter(excitations.values())), ""]
    else:
        parts += ["## Excitation", _table(excitations.items(), header=("engine", "excitation")), ""]
    rows = []
    for e, t in trajectories.items():
        meta = ", ".join(f"{k}={_fmt(v)}" for k, v in _scalar_meta(t.meta).items())
        rows.append((e, t.source, len(t), f"{t.t[0]:.6g} .. {t.t[-1]:.6g}", t.message or "-", meta or "-"))
    parts += ["## Engines", _table(rows, header=("name", "source", "samples", "t_bar", "message", "settings")),
              ""]
    if len(trajectories) > 1:
        ref = next(iter(trajectories))
        parts += [f"Differences are each engine minus `{ref}` on `{ref}`'s times.", ""]
    for note in notes or []:
        parts += [f"- {note}"]
    parts += ["## Versions", _table(_versions().items(), header=("package", "version")), ""]
    if extra_text:
        parts += ["## Notes", extra_text.strip(), ""]
    return "\n".join(parts)


# ------------------------------------------------------------------ logging
def _time(t: np.ndarray) -> list:
    # t_bar is dimensionless; a duration timeline shows it with a plain number line
    return [rr.TimeColumn(bp.TIMELINE, duration=np.asarray(t, dtype=float))]


def _strips(xy: np.ndarray) -> list[np.ndarray]:
    """Split a polyline at non-finite points (a diverged stretch must not draw a line to infinity)."""
    ok = np.all(np.isfinite(xy), axis=1)
    if ok.all():
        return [xy]
    out, start = [], None
    for k, good in enumerate(np.append(ok, False)):
        if good and start is None:
            start = k
        elif not good and start is not None:
            if k - start >= 2:
                out.append(xy[start:k])
            start = None
    return out


def _span(values, margin=0.1, include=()) -> tuple[float, float]:
    v = np.concatenate([np.asarray(a, float).reshape(-1) for a in values] + [np.asarray(include, float)])
    v = v[np.isfinite(v)]
    if v.size == 0:
        return -1.0, 1.0
    lo, hi = float(v.min()), float(v.max())
    pad = margin * max(hi - lo, 1e-9) if hi > lo else max(abs(lo), 1.0) * margin
    return lo - pad, hi + pad


class _Layout:
    """Placement of the engines' rigs side by side along x, and the camera that sees them all."""

    def __init__(self, trajectories: dict[str, Trajectory]):
        first = next(iter(trajectories.values()))
        self.geometry = rig_geometry(physical_of(first))
        g = self.geometry
        sway = max(float(np.nanmax(np.abs(np.sin(t.phi)), initial=0.0)) for t in trajectories.values())
        self.spacing = 2.0 * g.base_half_size[0] + 2.0 * g.L * sway + 0.3 * g.L
        n = len(trajectories)
        self.offsets = {e: (k - 0.5 * (n - 1)) * self.spacing for k, e in enumerate(trajectories)}
        width = (n - 1) * self.spacing + 2.0 * g.base_half_size[0]
        target = [0.0, 0.0, 0.55 * g.L]
        distance = max(2.6 * g.L, 1.25 * width)
        self.eye = ([0.35 * distance, -distance, 0.55 * g.L + 0.35 * distance], target)


def _log_rig(rec: rr.RecordingStream, root: str, name: str, tr: Trajectory, layout: _Layout, colour) -> None:
    g = layout.geometry
    P = f"{root}/{rr.escape_entity_path_part(name)}"
    motion = rig_motion(tr, g)
    ok = np.all(np.isfinite(tr.x), axis=1)
    t = tr.t[ok]
    rgb = list(colour)
    rec.log(P, rr.Transform3D(translation=[layout.offsets[name], 0.0, 0.0]), static=True)
    hx, hy, hz = g.base_half_size
    rec.log(f"{P}/base", rr.Boxes3D(half_sizes=[[hx, hy, hz]], centers=[[0.0, 0.0, -hz]], colors=[_GREY],
                                    fill_mode=rr.components.FillMode.Solid), static=True)
    rod_q = axis_angle_quaternions([0.0, 1.0, 0.0], motion.rod_angle[ok])
    # the two rods on one hinge line (parallel to y) turn together: one transform per pair
    for side, (x_hinge, ys) in g.rod_pairs.items():
        rec.log(f"{P}/rods/{side}", rr.Transform3D(translation=[x_hinge, 0.0, 0.0]), static=True)
        rec.log(f"{P}/rods/{side}/arm",
                rr.Cylinders3D(lengths=[g.L, g.L], radii=[g.rod_radius] * 2,
                               centers=[[0.0, y, 0.5 * g.L] for y in ys], colors=[_GREY],
                               fill_mode=rr.components.FillMode.Solid), static=True)
        rec.send_columns(f"{P}/rods/{side}/arm", indexes=_time(t), columns=rr.Transform3D.columns(quaternion=rod_q))
    z_mid = 0.5 * (g.tank_top + g.tank_bottom)
    half_height = 0.5 * (g.tank_top - g.tank_bottom)
    rec.log(f"{P}/tank", rr.Boxes3D(half_sizes=[[g.tank_half_width, g.tank_half_depth, half_height]],
                                    centers=[[0.0, 0.0, z_mid]], colors=[rgb + [60]], labels=[name], show_labels=True,
                                    fill_mode=rr.components.FillMode.TransparentFillMajorWireframe), static=True)
    rec.send_columns(f"{P}/tank", indexes=_time(t), columns=rr.Transform3D.columns(translation=motion.tank[ok]))
    slab = [0.1 * g.bob_radius, 0.35 * g.tank_half_depth, 1.2 * g.bob_radius]
    # inner faces exactly where the bob's surface is at theta = +-theta0
    walls = g.wall_contact + np.array([[-slab[0], 0.0, 0.0], [slab[0], 0.0, 0.0]])
    rec.log(f"{P}/tank/walls", rr.Boxes3D(half_sizes=[slab, slab], centers=walls, colors=[_WALL],
                                          fill_mode=rr.components.FillMode.Solid), static=True)
    rec.log(f"{P}/tank/pendulum", rr.Transform3D(translation=[0.0, 0.0, g.H]), static=True)
    # -y axis: a positive theta swings the bob towards +x (paper Fig. 2)
    pend_q = axis_angle_quaternions([0.0, -1.0, 0.0], motion.pendulum_angle[ok])
    rec.log(f"{P}/tank/pendulum/arm", rr.Cylinders3D(lengths=[g.l], radii=[0.3 * g.rod_radius],
                                                     centers=[[0.0, 0.0, -0.5 * g.l]], colors=[rgb],
                                                     fill_mode=rr.components.FillMode.Solid), static=True)
    rec.send_columns(f"{P}/tank/pendulum/arm", indexes=_time(t), columns=rr.Transform3D.columns(quaternion=pend_q))
    rec.log(f"{P}/tank/pendulum/arm/bob", rr.Ellipsoids3D(half_sizes=[[g.bob_radius] * 3], centers=[[0.0, 0.0, -g.l]],
                                                          colors=[rgb], fill_mode=rr.components.FillMode.Solid),
            static=True)


#: at most this many points of the free surface are drawn per frame (the record keeps every cell)
SURFACE_POINTS = 120


def _log_liquid(rec: rr.RecordingStream, root: str, series: str, name: str, tr: Trajectory, layout: _Layout,
                colour) -> bool:
    """The liquid engine's free surface inside its drawn tank (moving with it), and its wall force, wall
    elevations and probes as time series. False when ``tr`` carries no liquid record."""
    record = tr.meta.get("liquid")
    if record is None:
        return False
    g = layout.geometry
    P = f"{root}/{rr.escape_entity_path_part(name)}/tank/liquid"
    part = rr.escape_entity_path_part(name)
    info = record.info
    step = max(1, int(math.ceil(record.x.size / SURFACE_POINTS)))
    idx = np.unique(np.r_[np.arange(0, record.x.size, step), record.x.size - 1])
    # the real tank (length a, height H_t) drawn into the rig's tank box: x across its inner width, depth up
    xs = -g.tank_half_width + 2.0 * g.tank_half_width * np.r_[0.0, record.x[idx] / info["length"], 1.0]
    z_scale = (g.tank_top - g.tank_bottom) / info["height"]
    h = record.surface[:, idx]
    depth = np.column_stack([h[:, 0], h, h[:, -1]])  # drawn out to both walls
    strips = [np.column_stack([xs, np.zeros_like(xs), g.tank_bottom + z_scale * row]) for row in depth]
    rec.log(P, rr.LineStrips3D.from_fields(colors=[list(colour)], radii=[rr.Radius.ui_points(2.0)]), static=True)
    rec.send_columns(P, indexes=_time(tr.t),
                     columns=rr.LineStrips3D.columns(strips=strips).partition(np.ones(len(strips), dtype=int)))
    still = g.tank_bottom + z_scale * record.depth
    rec.log(f"{P}/still", rr.LineStrips3D([[[-g.tank_half_width, 0.0, still], [g.tank_half_width, 0.0, still]]],
                                          colors=[_GREY], radii=[rr.Radius.ui_points(0.5)], labels=["still level"]),
            static=True)
    c = record.columns
    _log_series(rec, f"{series}/liquid/force/{part}", tr.t, c["force"], colour, f"{name}: force on the tank [N]")
    for key, label in (("eta_left", "left wall"), ("eta_right", "right wall")):
        _log_series(rec, f"{series}/liquid/elevation/{part}/{key}", tr.t, c[key], colour, f"{name}: {label} [m]")
    for j, x in enumerate(record.probes):
        _log_series(rec, f"{series}/liquid/elevation/{part}/probe_{j}", tr.t, record.probe_elevation[:, j], colour,
                    f"{name}: probe at {x:g} m [m]")
    return True


def _log_series(rec, path: str, t, y, colour, label: str) -> None:
    rec.log(path, rr.SeriesLines(colors=[list(colour)], names=[label], widths=[1.5]), static=True)
    rec.send_columns(path, indexes=_time(t), columns=rr.Scalars.columns(scalars=np.asarray(y, dtype=float)))


def _log_path_2d(rec, path: str, t, xy: np.ndarray, colour, label: str) -> None:
    rec.log(path, rr.LineStrips2D(_strips(xy), colors=[list(colour)], radii=[rr.Radius.ui_points(1.2)],
                                  labels=[label]), static=True)
    ok = np.all(np.isfinite(xy), axis=1)
    if ok.any():
        cols = rr.Points2D.columns(positions=xy[ok]).partition(np.ones(int(ok.sum()), dtype=int))
        rec.send_columns(f"{path}/now", indexes=_time(np.asarray(t)[ok]), columns=cols)
        rec.log(f"{path}/now", rr.Points2D.from_fields(colors=[list(colour)], radii=[rr.Radius.ui_points(5.0)]),
                static=True)


def _differences(ref: Trajectory, other: Trajectory):
    """(t, dx) of other - ref on ref's times inside the common span, or None if they share none."""
    if other.t.shape == ref.t.shape and np.allclose(other.t, ref.t, rtol=0.0, atol=1e-9):
        return ref.t, other.x - ref.x
    lo, hi = max(ref.t[0], other.t[0]), min(ref.t[-1], other.t[-1])
    mask = (ref.t >= lo) & (ref.t <= hi)
    if not mask.any() or len(other) < 2:
        return None
    grid = ref.t[mask]
    return grid, other.resample(grid).x - ref.x[mask]


def log_run(rec: rr.RecordingStream, prefix: str, name: str, trajectories: dict[str, Trajectory],
            extra_text: str | None = None) -> dict:
    """Log one run's subtree under ``prefix`` (see the module docstring); returns the blueprint hints."""
    p = bp.paths(prefix)
    colours = _distinct_colours(trajectories)
    layout = _Layout(trajectories)
    rec.log(p.rig, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    liquid = False
    for e, tr in trajectories.items():
        _log_rig(rec, p.rig, e, tr, layout, colours[e])
        liquid = _log_liquid(rec, p.rig, p.series, e, tr, layout, colours[e]) or liquid
    notes = []
    ranges: dict[str, list] = {}
    names = list(trajectories)
    ref_name = names[0]
    ref = trajectories[ref_name]
    for e, tr in trajectories.items():
        part = rr.escape_entity_path_part(e)
        c = colours[e]
        for key, y in (("x1", tr.x[:, 0]), ("x2", tr.x[:, 1]), ("theta_deg", np.degrees(tr.theta)),
                       ("phi_deg", np.degrees(tr.phi))):
            _log_series(rec, f"{p.series}/{key}/{part}", tr.t, y, c, e)
            ranges.setdefault(key, []).append(y)
        if e != ref_name:
            d = _differences(ref, tr)
            if d is None:
                notes.append(f"`{e}` shares no time span with `{ref_name}`: no difference series")
            else:
                label = f"{e} - {ref_name}"
                for k, key in enumerate(("x1", "x2")):
                    _log_series(rec, f"{p.diff}/{key}/{part}", d[0], d[1][:, k], c, label)
                    ranges.setdefault(f"diff_{key}", []).append(d[1][:, k])
        _log_path_2d(rec, f"{p.plane}/{part}", tr.t, tr.x, c, e)
        _log_path_2d(rec, f"{p.phase}/x1/{part}", tr.t, np.column_stack([tr.x[:, 0], tr.v[:, 0]]), c, e)
        _log_path_2d(rec, f"{p.phase}/x2/{part}", tr.t, np.column_stack([tr.x[:, 1], tr.v[:, 1]]), c, e)
    # the walls theta = +-theta0 are the lines x1 = +-1 of the configuration plane
    xr = _span([t.x[:, 0] for t in trajectories.values()], include=(-1.0, 1.0))
    yr = _span([t.x[:, 1] for t in trajectories.values()])
    rec.log(f"{p.plane}/walls", rr.LineStrips2D([[[-1.0, yr[0]], [-1.0, yr[1]]], [[1.0, yr[0]], [1.0, yr[1]]]],
                                                colors=[_WALL], radii=[rr.Radius.ui_points(1.0)],
                                                labels=["wall x1 = -1", "wall x1 = +1"]), static=True)
    rec.log(f"{p.plane}/axes", rr.LineStrips2D([[[xr[0], 0.0], [xr[1], 0.0]], [[0.0, yr[0]], [0.0, yr[1]]]],
                                               colors=[_GREY], radii=[rr.Radius.ui_points(0.5)],
                                               labels=["x1", "x2"]), static=True)
    rec.log(p.info, rr.TextDocument(run_text(name, trajectories, extra_text, notes), media_type=rr.MediaType.MARKDOWN),
            static=True)
    return {"rig_eye": layout.eye, "plane_bounds": (xr, yr),
            "series_ranges": {key: _span(values, margin=0.05) for key, values in ranges.items()}, "liquid": liquid}


# ------------------------------------------------------------------ files
#: how long writing a recording may take before it is given up (a full or stalled disk: rerun's writer then
#: never returns); a validation recording of every case is some megabytes, written in about a second
WRITE_TIMEOUT_S = 60.0


def _exit_without_rerun(exc) -> None:
    """rerun's exit handlers flush every stream, and a writer stuck on a full disk never returns (measured: the
    command returned its status, then the process waited at exit until killed): after the command's own exit
    handlers, the process ends at once, flushing Python's streams, with the status the command line gives
    ``exc`` (128 + the signal's number for an interruption, 2 for an error)."""
    rr.unregister_shutdown()
    status = 128 + int(getattr(exc, "signum", signal.SIGINT)) if isinstance(exc, KeyboardInterrupt) else 2

    def now():
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        os._exit(status)

    atexit.register(now)


def _bounded(write, path) -> None:
    """Run ``write`` (rerun's save and flush) on a helper thread while this thread waits in short slices:
    rerun's writer blocks inside native code, where a signal's Python handler cannot run and a full disk
    never lets it return. Waiting here keeps SIGINT, SIGTERM and SIGHUP effective, and a write that has not
    ended after ``WRITE_TIMEOUT_S`` is an OSError naming the file (the temporary file is then removed). A
    write given up so ends the process at its exit without rerun's own shutdown (``_exit_without_rerun``)."""
    failed, done = [], threading.Event()

    def run():
        try:
            write()
        except BaseException as exc:  # handed to the waiting thread, which raises it
            failed.append(exc)
        finally:
            done.set()

    threading.Thread(target=run, name="sloshval-rrd-write", daemon=True).start()
    deadline = time.monotonic() + WRITE_TIMEOUT_S
    try:  # an Event, not Thread.is_alive: an interrupted join marks the thread as ended (Python 3.11)
        while not done.wait(0.1):
            if time.monotonic() > deadline:
                raise OSError(errno.ETIMEDOUT, f"the recording was not written within {WRITE_TIMEOUT_S:g} s (is the "
                                               f"disk full or stalled?)", os.fspath(path))
    finally:
        if not done.is_set():  # given up (timeout or signal): the process must not wait for the stuck writer
            _exit_without_rerun(sys.exc_info()[1])
    if failed:
        raise failed[0]


class AtomicRecording:
    """A recording stream kept in memory (rerun's memory sink) and written by sloshval.core.atomic once
    complete: a temporary file beside ``path``, renamed into place only after every byte was written
    and synced; on any error or signal nothing is left. rerun's own file sink writes from a thread of its
    own whose errors (a full disk) never reach the caller: it is not used.

    ``option`` names the target in errors (``--rrd``): a write that fails is one ``OutputError`` line;
    ``force=False`` refuses an existing ``path`` instead of replacing it."""

    def __init__(self, path, blueprint_factory, option: str | None = None, force: bool = True):
        self.path = Path(os.fspath(path))
        if self.path.suffix != ".rrd":
            raise InputError(f"`path` must name a .rrd file, got {os.fspath(path)!r}")
        if not self.path.parent.is_dir():
            raise FileNotFoundError(f"`path`: the folder {str(self.path.parent)!r} does not exist "
                                    f"(for {os.fspath(path)!r})")
        self.blueprint_factory = blueprint_factory
        self.option = option
        self.force = force
        self.rec = None
        self.memory = None

    def __enter__(self) -> rr.RecordingStream:
        self.rec = rr.RecordingStream(APPLICATION_ID, recording_id=uuid.uuid4())
        self.memory = self.rec.memory_recording()
        return self.rec

    def __exit__(self, exc_type, exc, tb):
        try:
            if exc_type is None:
                blueprint = self.blueprint_factory()
                drained = []

                def drain():  # rerun's flush may block in native code: waited for in slices (``_bounded``)
                    if blueprint is not None:
                        self.rec.send_blueprint(blueprint, make_active=False, make_default=True)
                    self.rec.flush()
                    drained.append(self.memory.drain_as_bytes())

                _bounded(drain, self.path)
                atomic.write_bytes(self.path, drained[0], option=self.option, force=self.force)
        finally:
            self.rec.disconnect()
            self.memory = None
        return False


def record_run(path, scenario, trajectories, extra_text: str | None = None, option: str | None = None,
               force: bool = True) -> None:
    """Write one .rrd file of a run: every engine's rig, series, differences, planes, text.

    ``scenario``: any object (or None); its ``name`` titles the recording. ``trajectories``:
    dict engine -> Trajectory, or a list of Trajectory named by their ``source``. The first
    engine is the reference of the difference series.
    """
    trajs = normalise_trajectories(trajectories)
    if not trajs:
        raise InputError("`trajectories` is empty: a recording needs at least one engine's trajectory")
    name = str(getattr(scenario, "name", None) or "run")
    hints = {}
    holder = AtomicRecording(path, lambda: bp.run_blueprint(**hints), option=option, force=force)
    with holder as rec:
        rec.send_recording_name(name)
        hints.update(log_run(rec, "", name, trajs, extra_text))


def _case_text(case: dict) -> str:
    status = str(case.get("status", "?"))
    lines = [f"# {case.get('id')}: {status.upper()}", ""]
    if case.get("title"):
        lines += [str(case["title"]), ""]
    rows = [("reproduces", case.get("figure")), ("engines", ", ".join(map(str, case.get("engines") or [])) or "-"),
            ("quantity", case.get("quantity")), ("measured", case.get("measured")),
            ("expected", case.get("expected")), ("error", case.get("error")), ("tolerance", case.get("tolerance")),
            ("reason for the tolerance", case.get("reason")), ("note", case.get("note"))]
    if case.get("skipped"):
        rows.append(("skipped", case["skipped"]))
    lines += [_table([r for r in rows if r[1] is not None])]
    claim = case.get("claim")
    if isinstance(claim, dict):
        lines += ["", "## Paper's claim", str(claim.get("text", "")), "",
                  _table([("interval", claim.get("interval")), ("wording", claim.get("wording")),
                          ("values", claim.get("values"))])]
    checks = case.get("checks")
    if isinstance(checks, list) and checks:
        lines += ["", "## Checks", _table([(c.get("name"), c.get("value"), c.get("relation"), c.get("bound"),
                                            c.get("holds"), c.get("reason")) for c in checks],
                                          header=("check", "value", "relation", "bound", "holds", "reason"))]
    details = case.get("details")
    if isinstance(details, dict) and details:
        shown = {k: v for k, v in details.items() if k != "traceback"}
        if shown:
            lines += ["", "## Details", _table(shown.items())]
        if "traceback" in details:
            lines += ["", "## Traceback", "```", str(details["traceback"]), "```"]
    return "\n".join(lines)


def _summary_text(report: dict, cases: list[dict]) -> str:
    counts = {}
    for c in cases:
        counts[str(c.get("status"))] = counts.get(str(c.get("status")), 0) + 1
    head = ", ".join(f"{v} {k}" for k, v in counts.items())
    rows = [(c.get("id"), c.get("figure"), c.get("status"), c.get("error"), c.get("tolerance")) for c in cases]
    extra = {k: v for k, v in report.items() if k != "cases" and isinstance(v, (str, int, float, bool))}
    text = ["# Validation", "", head, "", _table(rows, header=("case", "reproduces", "verdict", "error", "tolerance"))]
    if extra:
        text += ["", _table(extra.items())]
    text += ["", "## Versions", _table(_versions().items(), header=("package", "version"))]
    return "\n".join(text)


def _check_curve(case_id: str, name: str, curve) -> tuple[np.ndarray, np.ndarray]:
    try:
        x, y = curve
    except (TypeError, ValueError):
        raise InputError(f"curves_by_case[{case_id!r}][{name!r}] must be a pair (x, y) of arrays, "
                         f"got {type(curve).__name__}") from None
    x = np.asarray(x, dtype=float).reshape(-1)
    y = np.asarray(y, dtype=float).reshape(-1)
    if x.shape != y.shape or x.size < 2:
        raise InputError(f"curves_by_case[{case_id!r}][{name!r}]: x and y must be equally long with at least two "
                         f"points, got {x.size} and {y.size}")
    return x, y


def record_validation(path, report: dict, trajectories_by_case: dict, curves_by_case: dict,
                      option: str | None = None, force: bool = True) -> None:
    """Write one .rrd file of a validation report: a subtree /cases/<id>/ per case.

    Each case gets its verdict as a text document (``/cases/<id>/verdict``), its trajectories
    logged as by ``record_run`` under ``/cases/<id>/``, and its analytic curves as 2-D line
    strips (``/cases/<id>/curves/<name>``). ``/summary`` holds the table of all verdicts.
    """
    if not isinstance(report, dict) or not isinstance(report.get("cases"), list):
        raise InputError(f"`report` must be a dict with a list under 'cases', got {type(report).__name__}"
                         + (f" with keys {sorted(report)!r}" if isinstance(report, dict) else ""))
    cases = report["cases"]
    ids = []
    for k, c in enumerate(cases):
        if not isinstance(c, dict) or not str(c.get("id", "")).strip():
            raise InputError(f"`report['cases'][{k}]` must be a dict with a non-empty 'id', got {c!r:.120}")
        ids.append(str(c["id"]))
    if len(set(ids)) != len(ids):
        dup = sorted({i for i in ids if ids.count(i) > 1})
        raise InputError(f"`report['cases']` repeats case ids {dup!r}")
    for what, table in (("trajectories_by_case", trajectories_by_case), ("curves_by_case", curves_by_case)):
        if not isinstance(table, dict):
            raise TypeError(f"`{what}` must be a dict case id -> ..., got {type(table).__name__}")
        unknown = sorted(set(map(str, table)) - set(ids))
        if unknown:
            raise InputError(f"`{what}` names cases {unknown!r} that are not in report['cases'] ({ids!r})")
    runs = {cid: normalise_trajectories(trajectories_by_case.get(cid) or {}, f"trajectories_by_case[{cid!r}]")
            for cid in ids}
    curves = {cid: {str(n): _check_curve(cid, str(n), c) for n, c in (curves_by_case.get(cid) or {}).items()}
              for cid in ids}

    layout_cases = []
    holder = AtomicRecording(path, lambda: bp.validation_blueprint(layout_cases), option=option, force=force)
    with holder as rec:
        rec.send_recording_name("validation")
        rec.log("/summary", rr.TextDocument(_summary_text(report, cases), media_type=rr.MediaType.MARKDOWN),
                static=True)
        for c, cid in zip(cases, ids):
            prefix = f"/cases/{rr.escape_entity_path_part(cid)}"
            p = bp.paths(prefix)
            rec.log(p.verdict, rr.TextDocument(_case_text(c), media_type=rr.MediaType.MARKDOWN), static=True)
            entry = {"id": rr.escape_entity_path_part(cid), "has_run": bool(runs[cid]), "has_curves": bool(curves[cid])}
            if runs[cid]:
                entry.update(log_run(rec, prefix, f"{cid} ({c.get('figure', '')})", runs[cid]))
            for k, (name, (x, y)) in enumerate(curves[cid].items()):
                colour = ENGINE_COLOURS.get(name, _FALLBACK_COLOURS[k % len(_FALLBACK_COLOURS)])
                rec.log(f"{p.curves}/{rr.escape_entity_path_part(name)}",
                        rr.LineStrips2D(_strips(np.column_stack([x, y])), colors=[list(colour)],
                                        radii=[rr.Radius.ui_points(1.5)], labels=[name]), static=True)
            if curves[cid]:
                entry["curve_bounds"] = (_span([x for x, _ in curves[cid].values()]),
                                         _span([y for _, y in curves[cid].values()]))
            layout_cases.append(entry)
