"""The README's numbers, measured: ``make docs-numbers`` (``python -m sloshval.bench.readme``).

Runs the README's shell commands as written (the validation suite, the sweep demo, the fit
example on scipy and on MuJoCo, Pinocchio against scipy, the engine timings, the precision
study) and the default test run (one worker per CPU, as ``make test`` runs it), each as a
fresh process from the repository root, and prints the table the README shows, with the
machine, the load and the date. A benchmark, never a test: on a shared machine the figures
move with the load, which is printed beside each one.

It writes two blocks of README.md itself, between their markers (``SAMPLE_MARKERS``,
``TIMINGS_MARKERS``): the sample of the validation table, cut from the suite's own output, and
(when every command ran) the run-time table. Then it runs every other shell command of
README.md and docs/*.md (``doc_commands``) that the default tests do not (``QUICK_DOC_COMMANDS``,
run by tests/test_docs.py), each as written, and reports its exit status.
"""

from __future__ import annotations

import argparse
import datetime
import glob
import os
import platform
import re
import shlex
import subprocess
import sys
import tempfile
import time

__all__ = ["COMMANDS", "measure", "main", "doc_commands", "QUICK_DOC_COMMANDS", "SAME_AS", "run_doc_command",
           "SAMPLE_CASES", "sample_block", "replace_block", "normal"]

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, os.pardir))

#: (what, the command as the README writes it); ``{out}`` is a fresh temporary folder
COMMANDS = (
    ("validation suite", "sloshval validate"),
    ("sweep demo (72 points + continuation)",
     "sloshval sweep models/scenarios/sweep-lateral-harmonic.toml --vary excitation.omega=1.8:2.5:0.02 --tol 1e-3 "
     "--out {out}/sweep-out"),
    ("fit example", "sloshval fit models/scenarios/fit-free-decay.toml --data models/data/fit-free-decay.csv "
                    "--fit beta,delta1,delta2,n --n-range 5:7 --starts 2 --report {out}/fit-report"),
    ("fit example on MuJoCo's tree rig", "sloshval fit models/scenarios/fit-free-decay.toml --data "
                                         "models/data/fit-free-decay.csv --fit beta,delta1,delta2,n --n-range 5:7 "
                                         "--starts 2 --engine mujoco-tree"),
    ("Pinocchio against scipy", "sloshval run models/scenarios/precision-free-impact.toml --engine pinocchio-tree "
                                "--engine scipy"),
    ("engine timings", "sloshval bench engines"),
    ("precision study (shipped scenario)",
     "sloshval precision models/scenarios/precision-free-impact.toml --out {out}/precision-out"),
    ("default tests", "python -m pytest -q -m 'not slow' -n auto"),
)


#: the cases the README's sample of the validation table shows (its rows, their references and notes)
SAMPLE_CASES = ("mujoco-tree-vs-scipy", "mujoco-parallelogram-vs-scipy", "mujoco-wall-period-n6",
                "fig4.mujoco-linear-frequencies", "cross.engine-matrix", "fig9a.out-phase-time-history",
                "fig10.omega-p", "fig11.parametric-histories", "integrator-mujoco-default-impacting-orbit")
#: the README's generated blocks: (opening, closing) marker lines
SAMPLE_MARKERS = ("<!-- make docs-numbers: the validation table's sample -->", "<!-- end of the sample -->")
TIMINGS_MARKERS = ("<!-- make docs-numbers: the run times -->", "<!-- end of the run times -->")

#: the shell commands of README.md and docs/*.md that tests/test_docs.py runs in the default test run
#: (seconds each); every other command of the docs runs in ``make docs-numbers``
QUICK_DOC_COMMANDS = (
    "sloshval tank --shape horizontal-cylinder --radius 1 --length 10 --fill-ratio 0.5 --json",
    "sloshval tank --shape rectangular --length 2 --width 1 --height 1.5 --fill-depth 0.9",
    "sloshval tank --shape upright-cylinder --radius 0.5 --height 2 --fill-ratio 0.4 --density 850",
    "sloshval run models/scenarios/road-tanker.toml",
    "sloshval modes models/scenarios/road-tanker.toml",
    "sloshval run models/scenarios/precision-free-impact.toml --engine pinocchio-tree --engine scipy",
)
#: make targets that run one of ``COMMANDS`` and nothing else (the Makefile's recipe; tests/test_docs.py
#: reads it): docs-numbers runs that command once, not twice
SAME_AS = {"make validate": "sloshval validate",
           "make test": "python -m pytest -q -m 'not slow' -n auto"}
#: a command's first word, for a line of a code block to be read as a command
COMMAND_WORDS = ("sloshval", "make", "python", ".venv/bin/sloshval", ".venv/bin/python", ".")
_PLACEHOLDER = re.compile(r"^(\[|.*\|)|^[A-Z][A-Z_:]*$|\.\.\.")


def normal(command: str) -> str:
    """A command as written, without its trailing comment and with single spaces (how two are compared)."""
    words = shlex.split(command.replace("{out}/", ""), comments=True)
    return " ".join(shlex.quote(w) for w in words)


def _blocks(text: str):
    """(info, lines) of each fenced code block and each 4-space indented block after a blank line."""
    out, lines, inside, i = [], text.splitlines(), None, 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("```"):
            if inside is None:
                inside = (line[3:].strip(), [])
            else:
                out.append(inside)
                inside = None
        elif inside is not None:
            inside[1].append(line)
        elif line.startswith("    ") and line.strip() and (i == 0 or not lines[i - 1].strip()):
            block = []
            while i < len(lines) and (lines[i].startswith("    ") or not lines[i].strip()):
                block.append(lines[i][4:])
                i += 1
            out.append(("indented", block))
            continue
        i += 1
    return out


def doc_commands(root: str = ROOT) -> list[tuple[str, str]]:
    """(file, command) of every shell command of README.md and docs/*.md, as written.

    A command is a line of a code block (fenced ``sh``, ``bash``, ``shell``, ``console`` or plain, or
    indented) that starts with a command word (``COMMAND_WORDS``); in a block with ``$`` prompts only the
    prompted lines are commands (the rest is their output); a line ending in a backslash goes on. An
    inline code span that is a whole `sloshval` command on a repository file (it names ``models/``) is one
    too. A usage synopsis (a placeholder word in capitals, [optional] parts, a|b choices) is not a command."""
    found = []
    for path in [os.path.join(root, "README.md"), *sorted(glob.glob(os.path.join(root, "docs", "*.md")))]:
        name = os.path.relpath(path, root)
        text = open(path, encoding="utf-8").read()
        commands = []
        for info, block in _blocks(text):
            if info not in ("", "sh", "bash", "shell", "console", "indented"):
                continue
            prompted = any(line.startswith("$ ") for line in block)
            current = None
            for line in block:
                if current is None:
                    if prompted and not line.startswith("$ "):
                        continue
                    line = line[2:] if line.startswith("$ ") else line
                    if line.split(" ")[0] not in COMMAND_WORDS:
                        continue
                    current = line.strip()
                else:
                    current += " " + line.strip()
                if current.endswith("\\"):
                    current = current[:-1].rstrip()
                    continue
                commands.append(current)
                current = None
        for span in re.findall(r"`(sloshval [^`]*models/[^`]*)`", text):
            commands.append(span)
        for command in commands:
            words = shlex.split(command, comments=True)
            if any(_PLACEHOLDER.search(w) for w in words[1:]):
                continue  # a synopsis
            if (name, normal(command)) not in [(f, normal(c)) for f, c in found]:
                found.append((name, command))
    return found


def run_doc_command(command: str, timeout: float | None = None) -> subprocess.CompletedProcess:
    """Run one docs command as written, as a fresh process: a `make` target and a `.` (source) from the
    repository root; anything else in a fresh folder that holds ``models`` (a link to the repository's),
    so that the files a command writes (``--out sweep-out``) land there, not in the clone."""
    words = shlex.split(command, comments=True)
    if words[0] in ("make", "."):
        argv = ["make", *words[1:]] if words[0] == "make" else ["bash", "-c", shlex.join(words)]
        return subprocess.run(argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              timeout=timeout)
    with tempfile.TemporaryDirectory(prefix="sloshval-docs-") as here:
        os.symlink(os.path.join(ROOT, "models"), os.path.join(here, "models"))
        argv = [_bin(words[0]), *words[1:]]
        env = dict(os.environ, PATH=os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", ""))
        return subprocess.run(argv, cwd=here, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              timeout=timeout, env=env)


def sample_block(output: str, cases=SAMPLE_CASES) -> str:
    """The README's sample of the validation table, cut from ``sloshval validate``'s own output: the
    header, the rows of ``cases`` (in the table's order), the legend and the references they use, the
    summary line and their notes."""
    lines = output.splitlines()
    head = lines[:2]
    rows = [line for line in lines[2:] if line.split(" ")[0] in cases]
    refs = set(re.findall(r"\[(\d+)\]", " ".join(rows)))
    out = head + rows
    if any("*" in row for row in rows):
        out += [line for line in lines if line.startswith("* ")]
    keep = False
    for line in lines:
        m = re.match(r"\[(\d+)\] ", line)
        if m:
            keep = m.group(1) in refs
        elif not line.startswith("    "):
            keep = False
        if keep:
            out.append(line)
    summary = [line for line in lines if re.match(r"\d+ cases in ", line)]
    out += ["", *summary] if summary else []
    note = False
    for line in lines:
        if re.match(r"  \S", line):
            note = any(f" {c}: " in line for c in cases)
        elif not line.startswith("      "):
            note = False
        if note:
            out.append(line)
    return "\n".join(out)


def replace_block(text: str, markers: tuple[str, str], body: str) -> str:
    """``text`` with the lines between the two marker lines replaced by ``body``; ValueError if the markers
    are missing."""
    start, end = text.find(markers[0]), text.find(markers[1])
    if start < 0 or end < start:
        raise ValueError(f"README.md has no block between {markers[0]!r} and {markers[1]!r}")
    return text[:start + len(markers[0])] + "\n" + body.rstrip("\n") + "\n" + text[end:]


def _bin(word: str) -> str:
    # the command names resolve in this environment (the project's .venv), as after `make install`
    if word == "python":
        return sys.executable
    here = os.path.join(os.path.dirname(sys.executable), word)
    return here if os.path.exists(here) else word


def measure(command: str) -> dict:
    """One run of ``command`` from the repository root: wall time, exit status, load before and after."""
    with tempfile.TemporaryDirectory(prefix="sloshval-docs-") as out:
        argv = shlex.split(command.format(out=out))
        argv[0] = _bin(argv[0])
        load0 = os.getloadavg()[0]
        start = time.perf_counter()
        proc = subprocess.run(argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        wall = time.perf_counter() - start
        return {"command": command.replace("{out}/", ""), "wall_s": wall, "status": proc.returncode,
                "load": (load0, os.getloadavg()[0]), "tail": proc.stdout.strip().splitlines()[-1:] or [""],
                "stdout": proc.stdout}


def table(rows) -> str:
    lines = ["| what | command | wall time | exit | load (1-min, before/after) |", "|---|---|---|---|---|"]
    for what, r in rows:
        lines.append(f"| {what} | `{r['command']}` | {r['wall_s']:.1f} s | {r['status']} | "
                     f"{r['load'][0]:.1f} / {r['load'][1]:.1f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sloshval.bench.readme", description=__doc__.splitlines()[0])
    ap.add_argument("--only", help="run only the commands whose description (or, for the docs' commands, whose "
                                   "text) contains this word")
    args = ap.parse_args(argv)
    rows = []
    for what, command in COMMANDS:
        if args.only and args.only not in what:
            continue
        print(f"running: {what} ...", file=sys.stderr, flush=True)
        rows.append((what, measure(command)))
    stamp = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    cpu = platform.processor() or platform.machine()
    machine = (f"Measured {stamp} on {platform.node() or 'this machine'}: {cpu}, {os.cpu_count()} cores, "
               f"Python {platform.python_version()}.")
    print(machine + "\n")
    print(table(rows))
    readme = os.path.join(ROOT, "README.md")
    text = open(readme, encoding="utf-8").read()
    suite = next((r for what, r in rows if what == "validation suite"), None)
    if suite is not None and suite["status"] in (0, 1):  # 1: a case failed; the table is whole all the same
        text = replace_block(text, SAMPLE_MARKERS, "```\n" + sample_block(suite["stdout"]) + "\n```")
    if len(rows) == len(COMMANDS):
        text = replace_block(text, TIMINGS_MARKERS, machine + "\n\n" + table(rows))
    with open(readme, "w", encoding="utf-8") as fh:
        fh.write(text)
    timed = {normal(c) for _, c in COMMANDS}
    quick = {normal(c) for c in QUICK_DOC_COMMANDS}
    failed, done = [], set()
    for name, command in doc_commands():
        key = normal(SAME_AS.get(normal(command), command))
        if key in timed or key in quick or key in done or (args.only and args.only not in command):
            continue
        done.add(key)  # a command two pages show runs once
        print(f"running ({name}): {command}", file=sys.stderr, flush=True)
        proc = run_doc_command(command)
        print(f"  exit {proc.returncode}: {command}")
        if proc.returncode != 0:
            failed.append(command)
            print("    " + "\n    ".join(proc.stdout.strip().splitlines()[-5:]))
    return 0 if all(r["status"] == 0 for _, r in rows) and not failed else 1


if __name__ == "__main__":
    sys.exit(main())
