"""The fit's report: ``fit.json`` (``FitResult.to_dict``), ``fit.md`` and PNG figures (matplotlib).

Figures: ``fit.png`` data and fitted model overlaid per signal, with the residuals below;
``n_profile.png`` BIC against n (when n was profiled); ``correlation.png`` the correlation
matrix. Everything is written to a temporary folder first and moved into place: on an error
no half-written report is left, and other files of the folder are never touched.
"""

from __future__ import annotations

import json
import os

import numpy as np

from sloshval.core import atomic
from sloshval.core.jsonable import to_jsonable

__all__ = ["write_report", "plot_fit", "markdown", "format_table", "REPORT_FILES"]


def plot_fit(result, path: str) -> None:
    """Data and fitted model overlaid per signal, residuals underneath: one panel (and its residuals) per signal
    of each record, each record of a joint fit titled with its file and excitation."""
    import matplotlib  # noqa: PLC0415  (defers matplotlib)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415  (defers matplotlib)

    fits = list(result.records) or [None]
    panels = []  # (record, fitted, noise, signal, title or None)
    for k, rf in enumerate(fits):
        rec, fitted, noise = (result.record, result.fitted, result.noise) if rf is None else \
            (rf.record, rf.fitted, rf.noise)
        title = None if len(fits) == 1 else \
            f"record {k + 1}: {os.path.basename(rec.path or rf.where)}\n{rf.excitation.describe()}"
        panels += [(rec, fitted, noise, s, title if j == 0 else None) for j, s in enumerate(rec.signals)]
    fig, axes = plt.subplots(2 * len(panels), 1, figsize=(7.5, 2.0 + 2.6 * len(panels)), sharex=True,
                             gridspec_kw={"height_ratios": [3, 1] * len(panels)}, squeeze=False)
    axes = axes[:, 0]
    rec0 = panels[0][0]
    unit = "s" if rec0.units == "physical" else r"$\bar t$"
    for k, (rec, fitted, noise, s, title) in enumerate(panels):
        ax, axr = axes[2 * k], axes[2 * k + 1]
        ax.plot(rec.t, rec.signals[s], ".", ms=2.5, color="0.45", label=f"data {s}")
        ax.plot(rec.t, fitted[s], "-", lw=1.1, color="tab:red", label=f"fit ({result.engine})")
        ax.set_ylabel(s)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
        if title is not None:
            ax.set_title(title, fontsize=6, loc="left")
        res = rec.signals[s] - fitted[s]
        axr.plot(rec.t, res, ".", ms=2, color="tab:blue")
        sd = noise[s]
        axr.axhline(2 * sd, color="k", lw=0.6, ls="--")
        axr.axhline(-2 * sd, color="k", lw=0.6, ls="--")
        axr.set_ylabel("resid.", fontsize=8)
        axr.grid(alpha=0.3)
    axes[-1].set_xlabel(f"t [{unit}]" if rec0.units == "physical" else unit)
    est = ", ".join(f"{k} = {v:.4g}" for k, v in result.estimates.items())
    if len(fits) == 1:
        axes[0].set_title(est, fontsize=8)
    else:
        fig.suptitle(est, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _plot_profile(result, path: str) -> bool:
    if len(result.n_profile) < 2:
        return False
    import matplotlib  # noqa: PLC0415  (defers matplotlib)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415  (defers matplotlib)

    ns = [e["n"] for e in result.n_profile]
    db = [e["delta_bic"] for e in result.n_profile]
    fig, ax = plt.subplots(figsize=(5, 3))
    ax.plot(ns, db, "o-")
    ax.set_xlabel("n (wall exponent 2n - 1)")
    ax.set_ylabel(r"$\Delta$BIC")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.grid(alpha=0.3)
    ax.set_title(f"n profile: chosen n = {result.n}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def _plot_correlation(result, path: str) -> bool:
    names = list(result.correlation)
    if len(names) < 2:
        return False
    import matplotlib  # noqa: PLC0415  (defers matplotlib)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415  (defers matplotlib)

    C = np.array([[result.correlation[a][b] for b in names] for a in names], float)
    fig, ax = plt.subplots(figsize=(1.2 + 0.8 * len(names), 1.0 + 0.8 * len(names)))
    im = ax.imshow(C, vmin=-1, vmax=1, cmap="RdBu_r")
    ax.set_xticks(range(len(names)), names, rotation=45, ha="right", fontsize=8)
    ax.set_yticks(range(len(names)), names, fontsize=8)
    for i in range(len(names)):
        for j in range(len(names)):
            ax.text(j, i, f"{C[i, j]:.2f}" if np.isfinite(C[i, j]) else "-", ha="center", va="center", fontsize=7)
    fig.colorbar(im, ax=ax, shrink=0.8)
    ax.set_title("correlation", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def format_table(result) -> str:
    """The estimates, intervals and verdicts as a plain-text table (the command's output)."""
    rows = [("name", "estimate", "stderr", "95 % interval", "verdict")]
    for name in result.names:
        if name == "n":
            rows.append(("n", str(result.n), "", "profiled: " + ", ".join(
                f"{e['n']}:{e['delta_bic']:.3g}" for e in result.n_profile) + " (dBIC)",
                result.identifiability.get("n", "")))
            continue
        lo, hi = result.intervals[name]
        rows.append((name, f"{result.estimates[name]:.6g}", f"{result.stderr[name]:.3g}",
                     f"[{lo:.6g}, {hi:.6g}]", result.identifiability[name]))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def markdown(result, figures: dict) -> str:
    d = result.to_dict()
    data = d.get("data")
    data = ", ".join(data) if isinstance(data, list) else data
    out = [f"# Fit of {d.get('scenario')} to {data}", "",
           f"Engine `{result.engine}`, units {d.get('units')}, {d.get('samples')} samples, "
           f"{d.get('residuals')} weighted residuals, chosen n = {result.n}, "
           f"reduced chi-square s^2 = {d.get('chi2_reduced', float('nan')):.4g}, wall time {d.get('wall_s', 0):.1f} s.",
           "", f"Goodness of fit: {d['goodness_of_fit']['reason']}." if "goodness_of_fit" in d else "",
           "", f"Engine accuracy: {d['accuracy']['reason']}." if "accuracy" in d else "",
           "", "```", format_table(result), "```", "",
           f"Intervals: {d.get('interval_formula')}. `weakly identified`: 95 % half-width above "
           f"{d.get('weak_fraction')} of the estimate; `not identifiable`: above the estimate itself.", "",
           "## Reasons", ""]
    for name, why in result.reasons.items():
        out.append(f"- **{name}**: {why}")
    if d.get("combinations"):
        out += ["", "## Combinations the data determine", ""]
        for label, c in d["combinations"].items():
            out.append(f"- `{label}` = {c['estimate']:.6g}, 95 % [{c['interval'][0]:.6g}, {c['interval'][1]:.6g}] "
                       f"(relative singular value {c['relative_singular_value']:.2g})")
    if len(d["records"]) > 1:
        out += ["", "## Records", "", "Each record's residual against its own noise estimate; the model fits the "
                "records only when it fits each.", "",
                "| # | record | excitation | samples | signal | residual RMS | noise estimate | chi2 | worst phase bin "
                "(chi2) |", "|---|---|---|---|---|---|---|---|---|"]
        for k, rec in enumerate(d["records"]):
            for s, v in rec["residual_rms"].items():
                worst = rec["residual_structure"][s]["worst"].get("phase")
                shown = "-" if worst is None else f"{worst['bin'][0]:g}–{worst['bin'][1]:g}° ({worst['chi2']:.3g})"
                out.append(f"| {k + 1} | {rec['data']} | `{rec['excitation']}` | {rec['samples']} | {s} | {v:.4g} | "
                           f"{rec['noise'][s]:.4g} | {rec['chi2'][s]:.3g} | {shown} |")
        for k, rec in enumerate(d["records"]):
            out += _structure_tables(rec["residual_structure"], f"record {k + 1} ({rec['data']})")
    else:
        out += ["", "## Residuals", "", "| signal | residual RMS | noise estimate |", "|---|---|---|"]
        for s, v in result.residual_rms.items():
            out.append(f"| {s} | {v:.4g} | {result.noise[s]:.4g} |")
        if d.get("residual_structure"):
            out += _structure_tables(d["residual_structure"], None)
    out += ["", "## Singular values of the scaled Jacobian", "",
            ", ".join(f"{v:.4g}" for v in result.singular_values), ""]
    if len(result.n_profile) > 1:
        out += ["## n profile", "", "| n | BIC | dBIC | " + " | ".join(n for n in result.names if n != "n") + " |",
                "|---|---|---|" + "---|" * len([n for n in result.names if n != "n"])]
        for e in result.n_profile:
            vals = " | ".join(f"{e['estimates'][k]:.5g}" for k in result.names if k != "n")
            out.append(f"| {e['n']} | {e['bic']:.6g} | {e['delta_bic']:.4g} | {vals} |")
        out.append("")
    for label, fname in figures.items():
        out += [f"![{label}]({fname})", ""]
    return "\n".join(out)


def _structure_tables(structure: dict, label) -> list[str]:
    """The residual's structure (``verdict.residual_structure``) as two markdown tables (of one record)."""
    from sloshval.fitting.verdict import PHASE_BINS  # noqa: PLC0415

    out = ["", "## Where the model misses" + (f": {label}" if label else ""), "",
           "chi2 (mean squared weighted residual) by phase of the cycle (the fitted signal's analytic phase, "
           "0 at its positive maximum) and by the model's |x1| (the walls at 1).", "",
           "| signal | " + " | ".join(f"{int(b * 360 / PHASE_BINS)}°" for b in range(PHASE_BINS)) + " |",
           "|---|" + "---|" * PHASE_BINS]
    for s, st in structure.items():
        out.append(f"| {s} | " + " | ".join("-" if b["chi2"] is None else f"{b['chi2']:.3g}"
                                             for b in st["phase"]) + " |")
    out += ["", "| signal | |x1| bin | samples | chi2 |", "|---|---|---|---|"]
    for s, st in structure.items():
        for b in st["abs_x1"]:
            if b["samples"]:
                out.append(f"| {s} | [{b['abs_x1'][0]:g}, {b['abs_x1'][1]:g}) | {b['samples']} | "
                           + ("-" if b["chi2"] is None else f"{b['chi2']:.3g}") + " |")
    return out


#: the files a fit report may hold (the profile and correlation figures when they apply)
REPORT_FILES = ("fit.json", "fit.md", "fit.png", "n_profile.png", "correlation.png")


def write_report(result, out_dir: str, force: bool = True, option: str | None = None) -> list[str]:
    """Write fit.json, fit.md and the figures into ``out_dir`` (created): all files or none, committed as
    a set (sloshval.core.atomic.OutputFolder); a file already there is replaced only with ``force``."""
    out_dir = os.fspath(out_dir)
    with atomic.OutputFolder(out_dir, option=option, force=force) as out:
        figures = {}
        plot_fit(result, out.path("fit.png"))
        figures["data and fit"] = "fit.png"
        if _plot_profile(result, out.path("n_profile.png")):
            figures["n profile"] = "n_profile.png"
        if _plot_correlation(result, out.path("correlation.png")):
            figures["correlation"] = "correlation.png"
        out.write_text("fit.json", json.dumps(to_jsonable(result.to_dict()), indent=2, allow_nan=False) + "\n")
        out.write_text("fit.md", markdown(result, figures))
        names = sorted(os.listdir(out.temp))
    return [os.path.join(out_dir, name) for name in names]
