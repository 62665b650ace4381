"""The README's timings, measured: ``make docs-numbers`` (``python -m sloshval.bench.readme``).

Runs the README's shell commands as written (the validation suite, the sweep demo, the fit
example on scipy and on MuJoCo, Pinocchio against scipy, the engine timings, the precision
study) and the default test run (one worker per CPU, as ``make test`` runs it), each as a
fresh process from the repository root, and prints the table the README shows, with the
machine, the load and the date. A benchmark, never a test: on a shared machine the figures
move with the load, which is printed beside each one.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import shlex
import subprocess
import sys
import tempfile
import time

__all__ = ["COMMANDS", "measure", "main"]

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
    ("default tests", "python -m pytest -q -m 'not slow' -n auto -p no:cacheprovider"),
)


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
                "load": (load0, os.getloadavg()[0]), "tail": proc.stdout.strip().splitlines()[-1:] or [""]}


def table(rows) -> str:
    lines = ["| what | command | wall time | exit | load (1-min, before/after) |", "|---|---|---|---|---|"]
    for what, r in rows:
        lines.append(f"| {what} | `{r['command']}` | {r['wall_s']:.1f} s | {r['status']} | "
                     f"{r['load'][0]:.1f} / {r['load'][1]:.1f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sloshval.bench.readme", description=__doc__.splitlines()[0])
    ap.add_argument("--only", help="run only the commands whose description contains this word")
    args = ap.parse_args(argv)
    rows = []
    for what, command in COMMANDS:
        if args.only and args.only not in what:
            continue
        print(f"running: {what} ...", file=sys.stderr, flush=True)
        rows.append((what, measure(command)))
    stamp = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    print(f"Measured {stamp} on {platform.node() or 'this machine'}: {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores, Python {platform.python_version()}.\n")
    print(table(rows))
    return 0 if all(r["status"] == 0 for _, r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
