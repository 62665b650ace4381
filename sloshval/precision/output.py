"""What a precision study leaves in ``--out DIR``: precision.parquet (one row per column and rung, pandas
reads it), precision.json (the summary: reference, orders, the steps meeting tol, the rows),
work-precision.png (error against cost, log-log, one line per method) and error-step.png (the
MuJoCo error against the step, with the fitted slopes). The set is written whole or not at all
(``sloshval.core.atomic.OutputFolder``)."""

from __future__ import annotations

import io
import json

import numpy as np

from sloshval.core import atomic
from sloshval.core.jsonable import to_jsonable

__all__ = ["OUTPUT_FILES", "check_out", "write_outputs", "plot_work_precision", "plot_error_step"]

OUTPUT_FILES = ("precision.parquet", "precision.json", "work-precision.png", "error-step.png")

_STYLE = {"mujoco RK4": ("tab:red", "o"), "mujoco Euler": ("tab:blue", "s"), "mujoco implicitfast": ("tab:cyan", "^"),
          "mujoco implicit": ("tab:purple", "v"), "scipy RK45": ("tab:olive", "D"), "scipy DOP853": ("tab:green", "P"),
          "scipy Radau": ("tab:brown", "X"), "scipy LSODA": ("tab:gray", "*"), "sttt": ("k", "h")}
#: the Pinocchio columns ("pinocchio-tree DOP853", ...), by engine: colours no other column has
_PREFIX_STYLE = (("pinocchio-tree", ("tab:pink", "d")), ("pinocchio", ("magenta", "d")), ("sttt", ("k", "h")))
#: for any other column: colours none of the above uses
_SPARE = ("gold", "navy", "teal", "maroon", "lime", "darkorange")


def check_out(folder: str, force: bool = False) -> str:
    """Refuse, before anything runs, an ``--out`` that cannot take the files (or holds one of them, without
    ``force``)."""
    return atomic.check_folder("--out", folder, list(OUTPUT_FILES), force=force)


def _style(label: str, i: int):
    """Colour and marker of a column: each named column its own, distinct from every other's."""
    if label in _STYLE:
        return _STYLE[label]
    for prefix, style in _PREFIX_STYLE:
        if label.startswith(prefix):
            return style
    return (_SPARE[i % len(_SPARE)], "o")


def _plt():
    import matplotlib  # noqa: PLC0415  (matplotlib only when a figure is drawn)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415  (matplotlib)

    return plt


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    _plt().close(fig)
    return buf.getvalue()


def _columns(result):
    out: dict = {}
    for r in result.rows:
        if r["status"] == "ok":
            out.setdefault(r["column"], []).append(r)
    return out


def plot_work_precision(result, error: str = "err_state") -> bytes:
    """Error (max state error) against cost (median wall time per t_bar), log-log, one line per column;
    the tolerance as a dotted line. Returns PNG bytes."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.8, 5.2), dpi=110)
    for i, (label, rows) in enumerate(_columns(result).items()):
        c, m = _style(label, i)
        cost = np.array([r["wall_median"] for r in rows])
        err = np.array([max(r[error], 1e-16) for r in rows])
        order = np.argsort(cost)
        ax.loglog(cost[order], err[order], marker=m, color=c, lw=1.1, ms=4.5, label=label)
    ax.axhline(result.tol, color="0.5", ls=":", lw=1, label=f"tol {result.tol:g}")
    ax.set_xlabel(f"wall time per simulated t_bar [s] (median of {result.repeats} interleaved repeats)")
    ax.set_ylabel("max state error against the reference (paper coordinates)")
    ax.set_title(f"{result.scenario}: work-precision, {result.rig} rig, {result.t_end:g} t_bar\n"
                 f"reference scipy DOP853 rtol {result.reference['rtol']:g}, the rig's inertias", fontsize=9)
    ax.grid(which="both", alpha=0.25)
    ax.legend(fontsize=7.5, ncol=2)
    fig.tight_layout()
    return _png(fig)


def plot_error_step(result) -> bytes:
    """MuJoCo max |dx1| against the timestep h_bar, log-log, with each fitted slope over its stretch."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.2, 5.0), dpi=110)
    for i, (label, rows) in enumerate(_columns(result).items()):
        if rows[0]["family"] != "mujoco":
            continue
        c, m = _style(label, i)
        h = np.array([r["h_bar"] for r in rows])
        e = np.array([max(r["err_x1"], 1e-16) for r in rows])
        fit = result.orders.get(label, {})
        text = f"{label}: slope {fit['order']:.2f}" if fit.get("order") is not None else f"{label}: no fit"
        ax.loglog(h, e, marker=m, color=c, lw=0, ms=5, label=text)
        ax.loglog(h, e, color=c, lw=0.6, alpha=0.5)
        if fit.get("order") is not None:
            hs = np.geomspace(*fit["stretch"], 20)
            ax.loglog(hs, np.exp(fit["intercept"]) * hs ** fit["order"], color=c, lw=2.2, alpha=0.45)
    ax.set_xlabel("timestep h_bar (t_bar; each divides the output interval)")
    ax.set_ylabel("max |dx1| against the reference")
    ax.set_title(f"{result.scenario}: error against step, fitted slopes (thick: the stretch fitted)", fontsize=9)
    ax.grid(which="both", alpha=0.25)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _png(fig)


def write_outputs(result, out_dir: str, force: bool = False) -> dict:
    """The four files of ``OUTPUT_FILES`` in ``out_dir``, committed together; returns their paths."""
    import pyarrow as pa  # noqa: PLC0415  (pyarrow only when a table is written)
    import pyarrow.parquet as pq  # noqa: PLC0415  (pyarrow)

    buf = io.BytesIO()
    pq.write_table(pa.Table.from_pandas(result.to_frame(), preserve_index=False), buf)
    files = {"precision.parquet": buf.getvalue(),
             "precision.json": json.dumps(to_jsonable(result.to_dict()), indent=2).encode(),
             "work-precision.png": plot_work_precision(result),
             "error-step.png": plot_error_step(result)}
    with atomic.OutputFolder(out_dir, option="--out", force=force) as out:
        for name, data in files.items():
            out.write_bytes(name, data)
    return {name: f"{out_dir}/{name}" for name in files}
