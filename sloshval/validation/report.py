"""The validation report: report.json, report.md and PNG figures (matplotlib, no rerun).

Each case with trajectories or curves gets one figure in the manner of the paper's plots:
time histories x1, x2 of every engine overlaid (STTT, exact orbits, scipy, MuJoCo), and the
case's analytic curves (backbones, amplitude-frequency, parametric curves) in a second panel.
"""

from __future__ import annotations

import json
import os
import re

import numpy as np

from sloshval.core import atomic
from sloshval.core.jsonable import to_jsonable

__all__ = ["write_report", "report_files", "figure_for_case", "matrix_figure", "matrix_table", "REPORT_ENTRIES"]

#: what a report folder holds (figures/ holds one or two figures per case: ``report_files``); other files of the
#: folder, in figures/ too, are left alone
REPORT_ENTRIES = ("report.json", "report.md", "figures/")

STYLE = {
    "sttt": dict(color="k", ls="-", lw=1.6),
    "exact": dict(color="tab:orange", ls="--", lw=1.4),
    "scipy": dict(color="tab:blue", ls="-.", lw=1.2),
    "scipy-eq14": dict(color="tab:cyan", ls=":", lw=1.4),
    "mujoco": dict(color="tab:red", ls="--", lw=1.0),
    "mujoco-tree": dict(color="tab:green", ls=":", lw=1.2),
    "pinocchio": dict(color="tab:purple", ls="-", lw=0.9),
    "pinocchio-tree": dict(color="tab:brown", ls="--", lw=0.9),
}


def _safe(case_id: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", case_id)


#: colour, line style and marker of the curves of one panel, in turn: distinct even where two curves lie on
#: each other (a model and its reference), and markers on curves of few points (a 3-point order fit)
CURVE_STYLES = (("tab:blue", "-", "o"), ("tab:orange", "--", "s"), ("tab:green", ":", "^"),
                ("tab:red", "-.", "v"), ("tab:purple", "-", "D"), ("tab:brown", "--", "P"),
                ("tab:pink", ":", "X"), ("tab:gray", "-.", "*"))
#: a curve of at most this many points is drawn with its markers
MARKED_POINTS = 24
TRAJECTORY_LABELS = (r"$x_1 = \theta/\theta_0$", r"$x_2 = \varphi/\theta_0$")
TIME_LABEL = r"$\bar t = t\,\sqrt{g/l}$"


def figure_for_case(case: dict, data: dict, path: str) -> bool:
    """Draw the figure of one case into ``path``; False when the case has nothing to draw.

    Trajectories: x1 and x2 against t_bar, one panel each. Curves: one panel with the case's own axes
    (``Measurement.axes``: labels with units, log-log for an error against a step)."""
    trajs = data.get("trajectories") or {}
    curves = data.get("curves") or {}
    if not trajs and not curves:
        return False
    import matplotlib  # noqa: PLC0415  (defers matplotlib)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415  (defers matplotlib)

    panels = (2 if trajs else 0) + (1 if curves else 0)
    fig, axes = plt.subplots(panels, 1, figsize=(7.0, 2.6 * panels + 0.6), squeeze=False)
    axes = axes[:, 0]
    k = 0
    if trajs:
        for comp, label in ((0, TRAJECTORY_LABELS[0]), (1, TRAJECTORY_LABELS[1])):
            ax = axes[k]
            for name, tr in trajs.items():
                st = STYLE.get(name.split(":")[0], {})
                ax.plot(tr.t, tr.x[:, comp], label=name, **st)
            ax.set_ylabel(label)
            ax.set_xlabel(TIME_LABEL)
            ax.grid(alpha=0.3)
            k += 1
        axes[0].legend(fontsize=7, loc="upper right")
    if curves:
        ax = axes[k]
        spec = tuple(data.get("axes") or ())
        scale = spec[2] if len(spec) > 2 else ""
        for i, (name, (x, y)) in enumerate(curves.items()):
            x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
            if scale in ("loglog", "logy"):
                y = np.where(y > 0, y, np.nan)  # a zero error has no place on a log axis
            colour, ls, marker = CURVE_STYLES[i % len(CURVE_STYLES)]
            ax.plot(x, y, label=name, color=colour, ls=ls, lw=1.3, marker=marker if x.size <= MARKED_POINTS else None,
                    ms=4, alpha=0.9)
        if scale == "loglog":
            ax.set_xscale("log")
        if scale in ("loglog", "logy"):
            ax.set_yscale("log")
        if spec:
            ax.set_xlabel(spec[0])
            ax.set_ylabel(spec[1], fontsize=8)
        ax.grid(alpha=0.3, which="both" if scale else "major")
        ax.legend(fontsize=7)
    fig.suptitle(f"{case['id']} ({case['figure']}): {case['status']}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def matrix_figure(matrix: dict, path: str, title: str = "") -> None:
    """A heat map of an engine matrix (``details["matrix"]``: engines, max_error, tolerance): the colour is
    log10 of the max state error of each pair, each cell gives the error and its ratio to the pair's
    tolerance (a ratio above 1 is a failed pair, framed in red)."""
    import matplotlib  # noqa: PLC0415  (defers matplotlib)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415  (defers matplotlib)

    names = list(matrix["engines"])
    err = np.array(matrix["max_error"], dtype=float)
    tol = np.array(matrix["tolerance"], dtype=float)
    k = len(names)
    shown = np.where(np.eye(k, dtype=bool), np.nan, np.log10(np.maximum(err, 1e-16)))
    fig, ax = plt.subplots(figsize=(1.25 * k + 2.2, 1.0 * k + 1.4))
    im = ax.imshow(shown, cmap="viridis", vmin=-16, vmax=max(-1.0, float(np.nanmax(shown))))
    for i in range(k):
        for j in range(k):
            if i == j:
                continue
            ratio = err[i, j] / tol[i, j] if tol[i, j] > 0 else np.inf
            ax.text(j, i, f"{err[i, j]:.1e}\n{ratio:.2f} tol", ha="center", va="center", fontsize=6.5,
                    color="w" if shown[i, j] < -8 else "k")
            if ratio > 1:
                ax.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, ec="red", lw=2))
    ax.set_xticks(range(k), names, rotation=35, ha="right", fontsize=7)
    ax.set_yticks(range(k), names, fontsize=7)
    fig.colorbar(im, ax=ax, label="log10 max |state difference|", shrink=0.8)
    ax.set_title(title or "engine against engine: max state error (and its ratio to the pair's tolerance)",
                 fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def matrix_table(matrix: dict) -> list[str]:
    """Markdown lines: the engine matrix, each cell the max state error / the pair's tolerance."""
    names = list(matrix["engines"])
    lines = ["| max error / tolerance | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|"]
    for i, a in enumerate(names):
        cells = ["-" if i == j else f"{matrix['max_error'][i][j]:.2e} / {matrix['tolerance'][i][j]:.1e}"
                 for j in range(len(names))]
        lines.append(f"| {a} | " + " | ".join(cells) + " |")
    return lines


def _md_value(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list):
        return "[" + ", ".join(_md_value(x) for x in v[:4]) + (", ..." if len(v) > 4 else "") + "]"
    if isinstance(v, dict):
        return "; ".join(f"{k}: {_md_value(x)}" for k, x in v.items())
    return str(v)


def _check_line(ch: dict) -> str:
    mark = "holds" if ch.get("holds") else "FAILS"
    return (f"  - {ch['name']}: {_md_value(ch.get('value'))} {ch.get('relation', '<=')} {_md_value(ch.get('bound'))}"
            f" ({mark}): {ch.get('reason', '')}")


def markdown(report: dict, figures: dict) -> str:
    s = report["summary"]
    v = report["versions"]
    lines = [
        "# sloshval validation report",
        "",
        f"{s['total']} cases in {report['wall_s']:.1f} s: **{s['pass']} pass, {s['discrepancy']} discrepancy, "
        f"{s['skipped']} skipped, {s['fail']} fail**.",
        "",
        "Versions: " + ", ".join(f"{k} {val}" for k, val in v.items()),
        "",
        "| id | figure | measured | expected | error | tolerance | checks | verdict |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c in report["cases"]:
        checks = c.get("checks") or []
        held = f"{sum(1 for ch in checks if ch.get('holds'))}/{len(checks)}" if checks else "-"
        lines.append(f"| {c['id']} | {c['figure']} | {_md_value(c['measured'])} | {_md_value(c['expected'])} | "
                     f"{_md_value(c['error'])} | {_md_value(c['tolerance'])} | {held} | {c['status']} |")
    without = [c["id"] for c in report["cases"] if c["id"] not in figures]
    if without:
        lines += ["", f"No figure ({len(without)} cases: their result is one number or a few, with nothing "
                      f"measured along a time, a step or a parameter): " + ", ".join(without) + "."]
    lines += ["", "## Cases", ""]
    for c in report["cases"]:
        lines += [f"### {c['id']}: {c['status']}", "",
                  f"{c['title']} ({c['figure']}); engines: {', '.join(c['engines'])}.", "",
                  f"- measured quantity: {c['quantity']}", f"- tolerance {_md_value(c['tolerance'])}: {c['reason']}",
                  f"- verdict: {c['note']}"]
        if c.get("checks"):
            lines.append("- checks:")
            lines += [_check_line(ch) for ch in c["checks"]]
        for pair, why in (c.get("not_measured") or {}).items():
            lines.append(f"- not measured: {pair}: {why}")
        if "claim" in c:
            cl = c["claim"]
            source = cl.get("source") or "paper's claim"
            lines.append(f"- {source}: {cl['text']} -> {cl.get('stated') or cl['interval']} ({cl['wording']}); "
                         f"measured {cl['values']}")
        matrix = (c.get("details") or {}).get("matrix")
        if matrix:
            lines += ["", *matrix_table(matrix)]
            if f"{c['id']}:matrix" in figures:
                lines += ["", f"![{c['id']} matrix]({figures[c['id'] + ':matrix']})"]
        if c["id"] in figures:
            lines += ["", f"![{c['id']}]({figures[c['id']]})"]
        lines.append("")
    return "\n".join(lines)


def report_files(case_ids) -> list[str]:
    """Every file a report of these cases may write (checked before the cases run: ``--force``)."""
    return ["report.json", "report.md", "figures/",
            *(f"figures/{_safe(c)}{kind}.png" for c in case_ids for kind in ("", ".matrix"))]


def write_report(directory: str, report: dict, data: dict, force: bool = True, option: str | None = None) -> None:
    """Write report.json, report.md and figures/ into ``directory``: the set is written beside it and
    committed as a whole (sloshval.core.atomic.OutputFolder), each file with the normal mode; a file
    of the set already there is replaced only with ``force`` (and said), other files are left alone."""
    with atomic.OutputFolder(directory, option=option, force=force) as out:
        os.makedirs(out.path("figures"), exist_ok=True)
        figures = {}
        for c in report["cases"]:
            d = data.get(c["id"]) or {}
            name = f"{_safe(c['id'])}.png"
            if figure_for_case(c, d, out.path(f"figures/{name}")):
                figures[c["id"]] = f"figures/{name}"
            matrix = (c.get("details") or {}).get("matrix")
            if matrix:
                name = f"{_safe(c['id'])}.matrix.png"
                matrix_figure(matrix, out.path(f"figures/{name}"), f"{c['id']}: {c['status']}")
                figures[f"{c['id']}:matrix"] = f"figures/{name}"
        out.write_text("report.json", json.dumps(to_jsonable(report), indent=1))
        out.write_text("report.md", markdown(report, figures))
