"""`sloshval validate`: every validation case, one verdict each (the main job)."""

from __future__ import annotations

import fnmatch
import os
import platform
import sys
import textwrap
import time
from concurrent.futures import as_completed

import numpy

from sloshval import __version__
from sloshval.commands import _common
from sloshval.core import atomic
from sloshval.core.errors import InputError
from sloshval.core.processes import process_pool
from sloshval.validation import report as report_mod
from sloshval.validation.cases import all_cases, run_case

STATUS_ORDER = ("pass", "discrepancy", "skipped", "fail")


def register(sub) -> None:
    p = sub.add_parser("validate", help="run the validation suite (the main job)",
                       description="Run every validation case: measured against expected, with tolerance and verdict. "
                                   "Exit status 0 only when no case fails.")
    p.add_argument("--quick", action="store_true", help="a representative subset (about a minute)")
    p.add_argument("--extended", action="store_true",
                   help="also the extended cases (minutes each: identification over noise seeds, the stepped-sine "
                        "hysteresis sweep); --case selects among all cases")
    p.add_argument("--case", metavar="PATTERN", action="append",
                   help="run only the cases whose id matches this glob (repeatable)")
    p.add_argument("--list", action="store_true", help="list the cases and exit")
    p.add_argument("--report", metavar="DIR", help="write report.json, report.md and figures/ into DIR (written "
                                                   "beside it, then moved in; other files of DIR are left alone)")
    p.add_argument("--rrd", metavar="FILE", help="write a rerun recording of the cases (FILE must end in .rrd, its "
                                                 "folder must exist)")
    p.add_argument("--jobs", type=_common.positive_int("--jobs"), default=None,
                   help="worker processes, >= 1 (default: the CPU count)")
    _common.add_force_option(p)
    _common.add_json_option(p)
    p.set_defaults(func=run)


def versions() -> dict:
    import mujoco  # noqa: PLC0415  (defers mujoco)
    import scipy  # noqa: PLC0415  (defers scipy)


    return {"sloshval": __version__, "mujoco": mujoco.__version__, "numpy": numpy.__version__,
            "scipy": scipy.__version__, "python": platform.python_version()}


def select_cases(patterns, quick: bool, extended: bool = False):
    cases = all_cases()
    if patterns:
        chosen = [c for c in cases if any(fnmatch.fnmatchcase(c.id, pat) for pat in patterns)]
        if not chosen:
            ids = ", ".join(c.id for c in cases)
            raise _common.CommandError(f"--case {' '.join(patterns)!r} matches no case; the cases are: {ids}")
        return chosen
    if quick:
        return [c for c in cases if c.quick]
    return [c for c in cases if extended or not c.extended]


def _worker(case_id: str, quick: bool, keep_data: bool):
    """Runs in a child process: MuJoCo's passive callback is global to a process."""

    result = run_case(case_id, quick)
    m = result.measurement
    trajs = dict(m.trajectories) if keep_data else {}
    data = {"curves": m.curves if keep_data else {}, "trajectories": trajs, "axes": m.axes}
    return case_id, _common.to_jsonable(result.as_dict()), data


class _Progress:
    def __init__(self, total: int, enabled: bool):
        self.total, self.done, self.enabled = total, 0, enabled
        self.start = time.perf_counter()

    def step(self, label: str, status: str) -> None:
        self.done += 1
        if not self.enabled:
            return
        width = 28
        filled = int(width * self.done / max(self.total, 1))
        bar = "#" * filled + "-" * (width - filled)
        el = time.perf_counter() - self.start
        sys.stderr.write(f"\r[{bar}] {self.done}/{self.total} {el:5.1f}s {status:<11} {label[:40]:<40}")
        sys.stderr.flush()
        if self.done == self.total:
            sys.stderr.write("\n")


def submission_order(cases) -> list:
    """The cases longest first (by their measured ``seconds``; registry order among equals), so that
    the longest case does not start last and leave the other workers idle while it runs. Cases whose
    time is not measured yet (``seconds`` None) go first: one of them may be the longest."""
    def key(ic):
        i, c = ic
        return (c.seconds is not None, -(c.seconds or 0.0), i)
    return [c for _, c in sorted(enumerate(cases), key=key)]


def run_cases(cases, quick: bool, jobs: int | None, keep_data: bool, progress: bool, order: str = "longest"):
    """Run the cases (``order``: "longest" first, or "registry" order); rows come back in registry order."""
    ids = [c.id for c in cases]
    if order not in ("longest", "registry"):
        raise InputError(f"`order` must be 'longest' or 'registry', got {order!r}")
    submit = [c.id for c in submission_order(cases)] if order == "longest" else ids
    results: dict[str, dict] = {}
    data: dict[str, dict] = {}
    bar = _Progress(len(ids), progress)
    jobs = jobs or os.cpu_count() or 1
    if jobs <= 1 or len(ids) <= 1:
        for cid in submit:
            _, res, d = _worker(cid, quick, keep_data)
            results[cid], data[cid] = res, d
            bar.step(cid, res["status"])
    else:
        with process_pool(jobs) as pool:  # its workers end with the command, on any signal (sloshval.core.processes)
            futures = [pool.submit(_worker, cid, quick, keep_data) for cid in submit]
            for fut in as_completed(futures):
                cid, res, d = fut.result()
                results[cid], data[cid] = res, d
                bar.step(cid, res["status"])
    return [results[c] for c in ids], data


def summarize(rows) -> dict:
    counts = {s: 0 for s in STATUS_ORDER}
    for r in rows:
        counts[r["status"]] += 1
    counts["total"] = len(rows)
    return counts


def format_value(v) -> str:
    """A verdict value as the table shows it: numbers to 6 significant digits, dicts as key=value."""
    if v is None:
        return "-"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, (int, float)):
        return f"{v:.6g}"
    if isinstance(v, dict):
        return " ".join(f"{k}={format_value(x)}" for k, x in v.items())
    if isinstance(v, list):
        if len(v) > 3:
            return "[" + ", ".join(format_value(x) for x in v[:3]) + ", ...]"
        return "[" + ", ".join(format_value(x) for x in v) + "]"
    return str(v)


TABLE_WIDTH = 120  #: columns of the terminal table; the report and the JSON keep every value whole
#: widest the value columns may be (measured, expected, error, tolerance); the id column is as wide as the longest id
_MAX = (16, 16, 9, 9)
#: the legend of a starred error and tolerance: the case holds each engine pair to a tolerance of its own
STAR = "* the engine pair closest to its own tolerance (every pair: --json, or --report's report.md)"


def _short(v, digits: int) -> str:
    """A value in few characters: numbers to ``digits`` significant digits, lists and dicts element-wise."""
    if isinstance(v, bool) or v is None:
        return format_value(v)
    if isinstance(v, (int, float)):
        return f"{v:.{digits}g}"
    if isinstance(v, dict):
        return " ".join(f"{k}={_short(x, digits)}" for k, x in v.items())
    if isinstance(v, list):
        return "[" + ", ".join(_short(x, digits) for x in v) + "]"
    return str(v)


def _list_cell(v: list, width: int) -> str | None:
    """A list as its leading elements that fit ``width`` ("[0.4682, 1.51, ...]"), or None."""
    for digits in (6, 4):
        for k in range(len(v), 0, -1):
            text = "[" + ", ".join(_short(x, digits) for x in v[:k]) + (", ...]" if k < len(v) else "]")
            if len(text) <= width:
                return text
    return None


def _worst_pair(r):
    """(error, tolerance) of the pair closest to its tolerance when both are per-pair dicts, else None."""
    err, tol = r.get("error"), r.get("tolerance")
    if isinstance(err, dict) and isinstance(tol, (int, float)) and not isinstance(tol, bool):
        tol = dict.fromkeys(err, tol)
    if not (isinstance(err, dict) and isinstance(tol, dict) and err and set(err) <= set(tol)):
        return None
    def ratio(k):
        e, t = err[k], tol[k]
        if not isinstance(e, (int, float)) or not isinstance(t, (int, float)):
            return -1.0
        return e / t if t > 0 else (0.0 if e == 0 else float("inf"))
    k = max(err, key=ratio)
    return err[k], tol[k]


def _checks_cell(r) -> str:
    checks = r.get("checks") or []
    if not checks:
        return "-"
    return f"{sum(1 for c in checks if c.get('holds'))}/{len(checks)}"


def table(rows, width: int = TABLE_WIDTH) -> str:
    """The verdicts as a fixed-width table of at most ``width`` columns, each case id whole.

    Values stand in their cells: numbers to 6 significant digits (errors and tolerances to 3), a
    list as its leading elements that fit. A case that holds each engine pair to a tolerance of its
    own shows the pair closest to its tolerance, starred (``STAR``). A value that fits in no cell
    (a dict of many entries) shows ``[k]`` and follows the table whole on the line
    ``[k] <case> <column>: <value>`` (wrapped, never shortened). When the ids leave too little room,
    each id stands on a line of its own above its row."""
    head = ("id", "measured", "expected", "error", "tolerance", "checks", "verdict")
    gap = 2
    idw = max([len(head[0])] + [len(r["id"]) for r in rows])
    tail_w = len("DISCREPANCY") + len("checks") + 2 * gap
    room = width - idw - gap - tail_w - 3 * gap
    own_line = room < 40  # measured and expected would get fewer than 12 columns each
    if own_line:
        idw = 0
        room = width - tail_w - 3 * gap - 2
    caps = list(_MAX)
    spare = room - sum(caps)
    if spare > 0:  # measured and expected share what the ids leave
        caps[0] += spare - spare // 2
        caps[1] += spare // 2
    while sum(caps) > room and any(c > len(h) for c, h in zip(caps, head[1:5])):
        i = max(range(4), key=lambda j: caps[j] - len(head[1 + j]))
        caps[i] -= 1
    body, below, starred = [], [], False
    for r in rows:
        cells = []
        worst = _worst_pair(r)
        for j, key in enumerate(("measured", "expected", "error", "tolerance")):
            v, digits = r[key], (6 if j < 2 else 3)
            if worst is not None and key in ("error", "tolerance"):
                text = _short(worst[j - 2], 3) + "*"
                starred = True
            else:
                text = _short(v, digits)
                if len(text) > caps[j] and isinstance(v, list):
                    text = _list_cell(v, caps[j]) or text
                if len(text) > caps[j] and isinstance(v, dict):
                    text = _short(v, 4)
            if len(text) > caps[j]:
                below.append(f"[{len(below) + 1}] {r['id']} {key}: {format_value(v)}")
                text = f"[{len(below)}]"
            cells.append(text)
        status = r["status"].upper() if r["status"] in ("fail", "discrepancy") else r["status"]
        body.append([r["id"], *cells, _checks_cell(r), status])
    widths = [idw] + [max([len(head[1 + j])] + [len(b[1 + j]) for b in body]) for j in range(4)] + \
        [len("checks"), max([len("verdict")] + [len(b[6]) for b in body])]
    sep = " " * gap

    def line(cells):
        if own_line:
            return "  " + sep.join(c.ljust(w) for c, w in zip(cells[1:], widths[1:])).rstrip()
        return sep.join(c.ljust(w) for c, w in zip(cells, widths)).rstrip()

    lines = [line(list(head)), line(["-" * w for w in widths])]
    for b in body:
        if own_line:
            lines.append(b[0])
        lines.append(line(b))
    if starred:
        lines.append(STAR)
    for text in below:
        lines += textwrap.wrap(text, width, subsequent_indent="    ", break_on_hyphens=False)
    return "\n".join(lines)


def notes(rows, width: int = TABLE_WIDTH) -> list[str]:
    """The note of each case that did not pass, wrapped to ``width`` columns (never shortened)."""
    out = []
    for r in rows:
        if r["status"] in ("fail", "discrepancy", "skipped"):
            out += textwrap.wrap(f"  {r['status']:<11} {r['id']}: {r['note']}", width, subsequent_indent=" " * 14,
                                 break_on_hyphens=False)
    return out


def run(args) -> int:
    cases = select_cases(args.case, args.quick, args.extended)
    if args.list:
        listed, lines = [], []
        for c in cases:
            flags = [f for f, on in (("quick", c.quick), ("slow", c.slow), ("extended", c.extended)) if on]
            listed.append({"id": c.id, "figure": c.figure, "flags": flags, "title": c.title})
            lines += textwrap.wrap(f"{c.id:<42} {c.figure:<14} {','.join(flags):<10} {c.title}", TABLE_WIDTH,
                                   subsequent_indent=" " * 69, break_on_hyphens=False)
        _common.emit(args, {"cases": listed}, "\n".join(lines))
        return 0
    if args.report is not None:  # every output target is checked before the cases run
        atomic.check_folder("--report", args.report, report_mod.report_files(c.id for c in cases), force=args.force)
    if args.rrd is not None:
        _common.check_rrd("--rrd", args.rrd, force=args.force)
    keep = args.report is not None or args.rrd is not None
    start = time.perf_counter()
    rows, data = run_cases(cases, args.quick, args.jobs, keep, progress=sys.stderr.isatty())
    wall = time.perf_counter() - start
    report = {"versions": versions(), "cases": rows, "summary": summarize(rows), "wall_s": wall,
              "quick": bool(args.quick)}
    if args.report is not None:
        report_mod.write_report(args.report, report, data, force=args.force, option="--report")
    if args.rrd is not None:
        from sloshval.viz.recording import record_validation  # noqa: PLC0415  (defers rerun, pyarrow: sloshval.viz.recording loads it)

        record_validation(args.rrd, report,
                          {cid: d["trajectories"] for cid, d in data.items()},
                          {cid: d["curves"] for cid, d in data.items()}, option="--rrd", force=args.force)
    s = report["summary"]
    text = [table(rows), "", f"{s['total']} cases in {wall:.1f} s: {s['pass']} pass, {s['discrepancy']} discrepancy, "
                             f"{s['skipped']} skipped, {s['fail']} fail", *notes(rows)]
    _common.emit(args, report, "\n".join(text))
    return 1 if report["summary"]["fail"] else 0
