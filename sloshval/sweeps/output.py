"""What a sweep leaves in ``--out DIR``: points.parquet (one row per point, pandas reads it),
sweep.json (the summary: axes, jumps, folds, meta) and sweep.png (the response curves), beside the
chain files (``chain-<key>.json``, ``continuation-<key>.json``: the sweep's own store, reused by key).
Each file is written under a temporary name and renamed into place. --out is the sweep's store: running
the sweep again reuses its chains and replaces the summary files of the earlier sweep there (known by
its sweep.json, and said); summary files of those names that are not an earlier sweep's (the user's)
are replaced only with ``--force``."""

from __future__ import annotations

import contextlib
import fcntl
import io
import json
import math
import os
import warnings

import numpy as np

from sloshval.core import atomic
from sloshval.core.errors import InputError
from sloshval.core.jsonable import to_jsonable

__all__ = ["prepare_dir", "lock_dir", "write_outputs", "plot_sweep", "atomic_write", "LOCK_NAME", "SUMMARY_FILES",
           "earlier_sweep"]

#: the files a sweep writes into --out besides its chain store
SUMMARY_FILES = ("points.parquet", "sweep.json", "sweep.png")

#: the lock file a sweep holds in its --out folder while it runs (an flock, with the holder's pid in it)
LOCK_NAME = ".sloshval-sweep.lock"

COLOURS = {"up": "tab:red", "down": "tab:blue", "none": "tab:green"}
#: what each chain direction means, as the figure's legend says it
DIRECTION_LABELS = {"up": "up sweep (each point starts from the one before)",
                    "down": "down sweep (each point starts from the one before)",
                    "none": "each point from the scenario's initial state"}
#: markers of the points that are not period-1 motions: period k >= 2 (one entry per k) and irregular
PERIOD_MARKERS = {2: ("o", "tab:purple"), 3: ("s", "tab:olive"), 4: ("D", "tab:cyan")}
IRREGULAR_MARKER = ("*", "tab:orange")
UNSTABLE_NOTE = ("dashed: the exact period-T orbit where it is unstable (Floquet): no sweep settles on it, and the "
                 "points near it are other motions, circled by their period")


#: the keys by which a sweep.json is known as a sweep's summary (``earlier_sweep``)
_SUMMARY_KEYS = ("scenario", "engine", "axes", "chains", "point_count")


def earlier_sweep(out_dir: str) -> bool:
    """Whether ``out_dir`` holds an earlier sweep's summary: a sweep.json (at most 64 MiB) whose content is a
    sweep summary. Its points.parquet, sweep.json and sweep.png are then the sweep's to replace."""
    path = os.path.join(out_dir, "sweep.json")
    try:
        if not os.path.isfile(path) or os.path.getsize(path) > 64 << 20:
            return False
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except (OSError, ValueError):
        return False
    return isinstance(data, dict) and all(k in data for k in _SUMMARY_KEYS)


def prepare_dir(out_dir: str) -> None:
    """Create ``out_dir`` (or accept an existing folder); one-line ValueError otherwise."""
    if os.path.exists(out_dir) and not os.path.isdir(out_dir):
        raise InputError(f"--out {out_dir!r}: exists and is not a folder")
    try:
        os.makedirs(out_dir, exist_ok=True)
    except OSError as exc:
        raise InputError(f"--out {out_dir!r}: cannot create the folder: {exc.strerror or exc}") from None
    if not os.access(out_dir, os.W_OK):
        raise InputError(f"--out {out_dir!r}: the folder is not writable")


@contextlib.contextmanager
def lock_dir(out_dir: str):
    """Hold ``out_dir`` for one sweep: an exclusive flock on LOCK_NAME inside it, taken at once or refused
    in one line naming the holder's pid (two sweeps on one folder would both claim its points.parquet).
    The lock goes with the process (a killed sweep holds nothing); the file is removed at the end."""
    path = os.path.join(out_dir, LOCK_NAME)
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
        except OSError as exc:
            raise InputError(f"--out {out_dir!r}: cannot create its lock file {LOCK_NAME}: "
                             f"{exc.strerror or exc}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.read(fd, 32).decode("ascii", "replace").strip()
            os.close(fd)
            who = f"pid {holder}" if holder.isdigit() else "another process"
            raise InputError(f"--out {out_dir!r}: another sweep ({who}) is writing into this folder; wait for it "
                             f"to end or give another --out") from None
        # the holder may have removed the file between our open and our lock: then take the new one
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(path))
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        with contextlib.suppress(OSError):
            os.unlink(path)
        os.close(fd)


def atomic_write(path: str, data: bytes, force: bool = True, announce: bool = False) -> None:
    """Write ``data`` to ``path`` whole or not at all (sloshval.core.atomic: a temporary name beside it, synced,
    the normal mode, renamed; removed on any error or signal); a failed write names ``--out``. ``announce``: a
    replaced file is said (the summary files; a chain file of the store is replaced silently, by its key)."""
    atomic.write_bytes(path, data, option="--out", force=force, announce=announce)


def write_outputs(result, out_dir: str, force: bool = True, earlier: bool = False, announce: bool = False) -> dict:
    """points.parquet, sweep.json and sweep.png in ``out_dir``; returns their paths. ``force`` (or ``earlier``:
    they are an earlier sweep's): files of those names there are replaced, and (``announce``: the command
    line) said in one warning."""
    import pyarrow as pa  # noqa: PLC0415  (defers pyarrow)
    import pyarrow.parquet as pq  # noqa: PLC0415  (defers pyarrow)

    df = result.points
    buf = io.BytesIO()
    pq.write_table(pa.Table.from_pandas(df, preserve_index=False), buf)
    paths = {"points": os.path.join(out_dir, "points.parquet"), "summary": os.path.join(out_dir, "sweep.json"),
             "plot": os.path.join(out_dir, "sweep.png")}
    there = [os.path.basename(p) for p in paths.values() if os.path.lexists(p)]
    atomic_write(paths["points"], buf.getvalue(), force or earlier)
    atomic_write(paths["summary"], json.dumps(to_jsonable(result.summary), indent=2).encode(), force or earlier)
    atomic_write(paths["plot"], plot_sweep(result), force or earlier)
    if there and announce:
        why = "of the earlier sweep there" if earlier else "that were there (--force)"
        warnings.warn(f"--out {out_dir!r}: replaced {', '.join(there)} {why}", atomic.ReplacedWarning, stacklevel=2)
    return paths


def plot_sweep(result, path=None) -> bytes:
    """The response curves x1_max over the swept value: up and down in two colours, one line
    style per outer value; the continuation under them (solid stable, dashed unstable, folds
    marked) where it was computed. Returns the PNG bytes (and writes ``path`` if given)."""
    import matplotlib  # noqa: PLC0415  (defers matplotlib)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415  (defers matplotlib)

    plan = result.plan
    swept = plan.vary[0].path
    fig, ax = plt.subplots(figsize=(7.5, 4.8), dpi=110)
    cont = result.continuation
    if cont and cont.get("branches"):
        drawn = set()
        for br in cont["branches"]:
            if not br.get("available"):
                continue
            x = np.asarray(br["values"], dtype=float)
            y = np.asarray(br["x1_max"], dtype=float)
            st = np.asarray(br["stable"], dtype=bool)
            for flag, style in ((True, "-"), (False, "--")):
                yy = np.where(st == flag, y, np.nan)
                # join each run to its neighbour so the curve has no gap at a change of stability
                for k in range(1, yy.size):
                    if st[k] != st[k - 1]:
                        if st[k] == flag:
                            yy[k - 1] = y[k - 1]
                label = None
                key = ("stable" if flag else "unstable")
                if key not in drawn and np.any(st == flag):
                    label = f"exact periodic orbit, {key}"
                    drawn.add(key)
                ax.plot(x, yy, style, color="0.35", lw=1.2, label=label, zorder=1)
        for k, f in enumerate(cont.get("folds", [])):
            ax.plot([f["value"]], [f["x1_max"]], "kx", ms=8, mew=1.8, zorder=3,
                    label="fold" if k == 0 else None)
    outer_styles = ["o", "s", "^", "v", "D", "P", "X", "*"]
    seen = {}
    periodic = plan.measure_time is None  # a non-periodic excitation is measured over --measure-time
    marked: dict = {}
    for c in result.chains:
        pts = c["points"]
        if not pts:
            continue
        key = tuple(tuple(o) for o in c["outer"])
        if key not in seen:
            seen[key] = outer_styles[len(seen) % len(outer_styles)]
        x = [p[swept] for p in pts]
        y = [p["x1_max"] if not p["diverged"] else math.nan for p in pts]
        outer = ", ".join(f"{p}={v:g}" for p, v in c["outer"])
        label = DIRECTION_LABELS.get(c["direction"], c["direction"]) + (f" ({outer})" if outer else "")
        ax.plot(x, y, marker=seen[key], ms=3.5, lw=0.9, color=COLOURS.get(c["direction"], "k"), label=label,
                alpha=0.9, zorder=2)
        bad = [p[swept] for p in pts if p["diverged"]]
        if bad:
            ax.plot(bad, [0.0] * len(bad), "kx", ms=6, zorder=3, label=None if "diverged" in marked else "diverged")
            marked["diverged"] = True
        if not periodic:
            continue  # a non-periodic excitation has no period to judge
        for p in pts:
            if p["diverged"] or p.get("period") == 1:
                continue
            k = p.get("period")
            what = f"period {k}" if k is not None else "irregular (no period up to 8)"
            marker, colour = PERIOD_MARKERS.get(k, ("h", "tab:pink")) if k is not None else IRREGULAR_MARKER
            ax.plot([p[swept]], [p["x1_max"]], ls="none", marker=marker, ms=9, mfc="none", mec=colour, mew=1.4,
                    zorder=4, label=None if what in marked else what)
            marked[what] = True
    unstable = bool(cont and any(br.get("available") and not all(br["stable"]) for br in cont.get("branches", [])))
    if unstable:
        fig.text(0.01, 0.01, UNSTABLE_NOTE, fontsize=7, ha="left", va="bottom", wrap=True)
    ax.set_xlabel(swept)
    ax.set_ylabel("x1_max = max |theta| / theta0 (measured periods)")
    ax.set_title(f"{plan.scenario.name}: {plan.engine}, settle {plan.settle}, measure {plan.measure}"
                 if plan.measure_time is None else f"{plan.scenario.name}: {plan.engine}")
    ax.axhline(1.0, color="0.7", lw=0.8, ls=":", zorder=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout(rect=(0, 0.05 if unstable else 0, 1, 1))
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    data = buf.getvalue()
    if path is not None:
        with open(path, "wb") as fh:
            fh.write(data)
    return data
