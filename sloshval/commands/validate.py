"""`sloshval validate`: every validation case, one verdict each (the main job)."""

from __future__ import annotations

import fnmatch
import json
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
from sloshval.validation.report import REPORT_ENTRIES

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
    p.add_argument("--report", metavar="DIR", help="write report.json, report.md and figures into DIR (written "
                                                   "beside it, then moved in as a whole)")
    p.add_argument("--rrd", metavar="FILE", help="write a rerun recording of the cases (FILE must end in .rrd, its "
                                                 "folder must exist)")
    p.add_argument("--jobs", type=_common.positive_int("--jobs"), default=None,
                   help="worker processes, >= 1 (default: the CPU count)")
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
    data = {"curves": m.curves if keep_data else {}, "trajectories": trajs}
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
#: widest a column may be (id, measured, expected, error, tolerance, checks, verdict); longer values end in "~"
_MAX = (34, 18, 18, 10, 10, 6, 11)


def _cut(text: str, width: int) -> str:
    return text if len(text) <= width else text[:width - 1] + "~"


def _checks_cell(r) -> str:
    checks = r.get("checks") or []
    if not checks:
        return "-"
    return f"{sum(1 for c in checks if c.get('holds'))}/{len(checks)}"


def table(rows, width: int = TABLE_WIDTH) -> str:
    """The verdicts as a fixed-width table of at most ``width`` columns. A value too long for its
    column is not cut: its cell shows a reference ``[k]`` and the whole value follows the table on
    the lines ``[k] <case> <column>: <value>`` (wrapped, never shortened). Only the case id, when it
    is too long, ends in "~" (the id is whole in the lines below and in the JSON)."""
    head = ("id", "measured", "expected", "error", "tolerance", "checks", "verdict")
    body = [[r["id"], *(format_value(r[k]) for k in ("measured", "expected", "error", "tolerance")), _checks_cell(r),
             r["status"].upper() if r["status"] in ("fail", "discrepancy") else r["status"]]
            for r in rows]
    widths = [min(cap, max([len(h)] + [len(b[i]) for b in body])) for i, (h, cap) in enumerate(zip(head, _MAX))]
    gap = 2
    over = sum(widths) + gap * (len(widths) - 1) - width
    for i in (0, 1, 2):  # the id and the measured/expected values give way first
        if over <= 0:
            break
        take = min(over, widths[i] - len(head[i]))
        widths[i] -= take
        over -= take
    below = []
    for b in body:
        for i in range(1, 5):  # measured, expected, error, tolerance: referenced, never cut
            if len(b[i]) > widths[i]:
                below.append(f"[{len(below) + 1}] {b[0]} {head[i]}: {b[i]}")
                b[i] = f"[{len(below)}]"
    lines = [(" " * gap).join(h.ljust(w) for h, w in zip(head, widths)).rstrip()]
    lines.append((" " * gap).join("-" * w for w in widths))
    for b in body:
        lines.append((" " * gap).join(_cut(c, w).ljust(w) for c, w in zip(b, widths)).rstrip())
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
        for c in cases:
            flags = ",".join(f for f, on in (("quick", c.quick), ("slow", c.slow), ("extended", c.extended)) if on)
            print("\n".join(textwrap.wrap(f"{c.id:<42} {c.figure:<14} {flags:<10} {c.title}", TABLE_WIDTH,
                                           subsequent_indent=" " * 69, break_on_hyphens=False)))
        return 0
    if args.report:  # every output target is checked before the cases run

        atomic.check_folder("--report", args.report, REPORT_ENTRIES)
    if args.rrd:
        _common.check_rrd("--rrd", args.rrd)
    keep = bool(args.report or args.rrd)
    start = time.perf_counter()
    rows, data = run_cases(cases, args.quick, args.jobs, keep, progress=sys.stderr.isatty())
    wall = time.perf_counter() - start
    report = {"versions": versions(), "cases": rows, "summary": summarize(rows), "wall_s": wall,
              "quick": bool(args.quick)}
    if args.report:

        report_mod.write_report(args.report, report, data)
    if args.rrd:
        from sloshval.viz.recording import record_validation  # noqa: PLC0415  (defers rerun, pyarrow: sloshval.viz.recording loads it)

        record_validation(args.rrd, report,
                          {cid: d["trajectories"] for cid, d in data.items()},
                          {cid: d["curves"] for cid, d in data.items()})
    if args.json:
        json.dump(_common.to_jsonable(report), sys.stdout)
        sys.stdout.write("\n")
    else:
        print(table(rows))
        s = report["summary"]
        print(f"\n{s['total']} cases in {wall:.1f} s: {s['pass']} pass, {s['discrepancy']} discrepancy, "
              f"{s['skipped']} skipped, {s['fail']} fail")
        for line in notes(rows):
            print(line)
    return 1 if report["summary"]["fail"] else 0
