"""`sloshval` command line. Each sub-command lives in ``sloshval/commands/<name>.py`` with
``register(subparsers)`` (which sets ``func`` on its parser) and is discovered here."""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import signal
import sys

from sloshval import __version__, commands
from sloshval.commands import _common

ORDER = ("validate", "run", "modes", "nnm", "forced", "excitations", "view", "bench")


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is a ``UsageError`` (one line, and a JSON object with --json)."""

    def error(self, message):
        raise _common.UsageError(message)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="sloshval",
        description="Cross-validation of a MuJoCo sloshing-impact model against scipy and the paper's STTT solutions. "
                    "Relative paths given on the command line are relative to the current folder; those inside a "
                    "scenario file (table.path, a file python.target) to the scenario file's folder.",
    )
    parser.add_argument("--version", action="version", version=f"sloshval {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    names = [m.name for m in pkgutil.iter_modules(commands.__path__) if not m.name.startswith("_")]
    names.sort(key=lambda n: (ORDER.index(n) if n in ORDER else len(ORDER), n))
    for name in names:
        importlib.import_module(f"{commands.__name__}.{name}").register(sub)
    return parser


def _command_name(argv) -> str:
    for arg in argv:
        if not arg.startswith("-"):
            return arg
    return ""


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser()
    json_errors = "--json" in argv
    try:
        args = parser.parse_args(argv)
    except _common.UsageError as exc:
        return _common.report_error(_command_name(argv), exc, json_errors)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    json_errors = bool(getattr(args, "json", False))
    try:
        return int(args.func(args) or 0)
    except (ValueError, OSError, ArithmeticError, MemoryError, _common.CommandError) as exc:
        return _common.report_error(args.command, exc, json_errors)
    except KeyboardInterrupt as exc:
        signum = getattr(exc, "signum", signal.SIGINT)
        print(f"sloshval {args.command}: interrupted ({signal.Signals(signum).name})", file=sys.stderr)
        return 128 + int(signum)


if __name__ == "__main__":
    sys.exit(main())
