"""What ``sloshval validity --out DIR`` leaves: validity.parquet (one row per fill, direction, frequency and
amplitude), validity.json (the summary), per fill a heat map of the model's error (``map-fill-<h>.png``: amplitude
against frequency, up and down sweeps side by side, the regimes marked) and the frequency-response curves of
liquid and model overlaid (``curves-fill-<h>.png``). Every file is written whole (a temporary file renamed)."""

from __future__ import annotations

import io
import json
import math
import os

import numpy as np

from sloshval.core import atomic

__all__ = ["write_validity", "map_figure", "curves_figure", "validity_files", "earlier_map"]

_MARKERS = {"linear": "", "nonlinear": "n", "bore": "b", "roof": "R", "failed": "x"}


def validity_files(fills) -> list[str]:
    names = ["validity.parquet", "validity.json"]
    for d in fills:
        names += [f"map-fill-{d:g}.png", f"curves-fill-{d:g}.png"]
    return names


def _png(fig) -> bytes:
    import matplotlib.pyplot as plt  # noqa: PLC0415  (defers matplotlib: only the figures need it)

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=85)
    plt.close(fig)
    return buf.getvalue()


def map_figure(df, depth: float) -> bytes:
    """Heat map of max(amplitude error, force error) over (frequency, amplitude), one panel per direction."""
    import matplotlib  # noqa: PLC0415  (defers matplotlib)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415  (defers matplotlib: only the figures need it)
    from matplotlib.colors import BoundaryNorm, ListedColormap  # noqa: PLC0415  (with it)

    sub = df[df["fill_depth"] == depth]
    dirs = [d for d in ("up", "down") if d in set(sub["direction"])] or sorted(set(sub["direction"]))
    fig, axes = plt.subplots(1, len(dirs), figsize=(5.5 * len(dirs), 4.8), squeeze=False,
                             constrained_layout=True)
    cmap = ListedColormap(["#1a9850", "#91cf60", "#fee08b", "#fc8d59", "#d73027"])
    norm = BoundaryNorm([0, 0.05, 0.10, 0.25, 0.5, 1e9], cmap.N)
    oms = np.sort(sub["omega"].unique())
    amps = np.sort(sub["amplitude"].unique())
    for ax, d in zip(axes[0], dirs):
        grid = np.full((amps.size, oms.size), np.nan)
        marks = {}
        for _, r in sub[sub["direction"] == d].iterrows():
            i, j = int(np.searchsorted(amps, r["amplitude"])), int(np.searchsorted(oms, r["omega"]))
            grid[i, j] = max(r["amplitude_error"], r["force_error"])
            marks[(i, j)] = _MARKERS.get(r["regime"], "?")
        im = ax.pcolormesh(np.arange(oms.size + 1) - 0.5, np.arange(amps.size + 1) - 0.5, grid, cmap=cmap, norm=norm)
        for (i, j), m in marks.items():
            if m:
                ax.text(j, i, m, ha="center", va="center", fontsize=8)
        ax.set_xticks(range(oms.size), [f"{w:.3g}" for w in oms], rotation=90, fontsize=7)
        ax.set_yticks(range(amps.size), [f"{a:.3g}" for a in amps], fontsize=7)
        ax.set_xlabel("excitation omega [rad/s]")
        ax.set_ylabel("excitation amplitude")
        ax.set_title(f"h = {depth:g} m, sweep {d}")
    cb = fig.colorbar(im, ax=list(axes[0]), ticks=[0, 0.05, 0.10, 0.25, 0.5])
    cb.set_label("model error: max(amplitude, force) relative")
    fig.suptitle("pendulum model against the liquid (n: nonlinear, b: bore, R: roof refused, x: failed)",
                 fontsize=9)
    return _png(fig)


def curves_figure(df, depth: float) -> bytes:
    """The tank's steady amplitude against frequency, liquid (solid), model (dashed), the linear equivalent model
    (dotted) and the NSD oscillator (dash-dotted), per amplitude and direction (up: circles, down: triangles)."""
    import matplotlib  # noqa: PLC0415  (defers matplotlib)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415  (defers matplotlib: only the figures need it)

    sub = df[df["fill_depth"] == depth]
    fig, ax = plt.subplots(figsize=(8, 5))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, amp in enumerate(np.sort(sub["amplitude"].unique())):
        c = colours[k % len(colours)]
        for d, marker in (("up", "o"), ("down", "v")):
            s = sub[(sub["amplitude"] == amp) & (sub["direction"] == d)].sort_values("omega")
            if s.empty:
                continue
            ax.plot(s["omega"], s["X_liquid_m"] * 1e3, "-" + marker, color=c, ms=3,
                    label=f"liquid, amplitude {amp:g}" if d == "up" else None)
            ax.plot(s["omega"], s["X_model_m"] * 1e3, "--" + marker, color=c, ms=3, mfc="none",
                    label=f"model, amplitude {amp:g}" if d == "up" else None)
            if "X_linear_m" in s:
                ax.plot(s["omega"], s["X_linear_m"] * 1e3, ":", color=c, lw=1.0,
                        label=f"linear model, amplitude {amp:g}" if d == "up" else None)
            if "X_nsd_m" in s:
                ax.plot(s["omega"], s["X_nsd_m"] * 1e3, "-.", color=c, lw=1.0,
                        label=f"NSD oscillator, amplitude {amp:g}" if d == "up" else None)
    ax.set_xlabel("excitation omega [rad/s]")
    ax.set_ylabel("tank's steady amplitude max |X| [mm]")
    ax.set_title(f"h = {depth:g} m: liquid (solid), pendulum model (dashed), without walls (dotted), NSD oscillator "
                 "(dash-dot); up o, down v", fontsize=9)
    ax.legend(fontsize=7, ncol=2)
    return _png(fig)


def _clean(obj):
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return None if not math.isfinite(float(obj)) else float(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def earlier_map(out_dir: str) -> bool:
    """True when ``out_dir`` holds an earlier map (its validity.json): its files are the map's to replace."""
    return os.path.isfile(os.path.join(out_dir, "validity.json"))


def write_validity(result, out_dir: str, force: bool = True, announce: bool = False) -> list[str]:
    """Write the map's files into ``out_dir`` (beside the sweeps' folders); returns their paths. ``force`` (or an
    earlier map there): files of those names are replaced, and (``announce``) said in one warning; otherwise one
    that is there is refused."""
    import warnings  # noqa: PLC0415  (only for the one replacement notice)

    replace = force or earlier_map(out_dir)
    df = result.points
    buf = io.BytesIO()
    df.to_parquet(buf, index=False)
    written = []
    files = {"validity.parquet": buf.getvalue(),
             "validity.json": json.dumps(_clean(result.summary), indent=1, allow_nan=False).encode()}
    for f in result.fills:
        d = f["fill_depth"]
        files[f"map-fill-{d:g}.png"] = map_figure(df, d)
        files[f"curves-fill-{d:g}.png"] = curves_figure(df, d)
    there = [name for name in files if os.path.lexists(os.path.join(out_dir, name))]
    for name, data in files.items():
        path = os.path.join(out_dir, name)
        atomic.write_bytes(path, data, option="--out", force=replace, announce=False)
        written.append(path)
    if there and announce:
        why = "of the earlier map there" if earlier_map(out_dir) and not force else "that were there (--force)"
        warnings.warn(f"--out {out_dir!r}: replaced {', '.join(there)} {why}", atomic.ReplacedWarning, stacklevel=2)
    return written
