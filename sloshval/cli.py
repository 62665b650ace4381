"""`sloshval` command line. Each sub-command lives in ``sloshval/commands/<name>.py`` with
``register(subparsers)`` (which sets ``func`` on its parser) and is discovered here.

Warnings: the one formatter of the command line. The warnings a command raises are kept while it
runs and printed when it succeeds, one line each, ``sloshval CMD: warning: ...`` (the same text
once), never as Python shows them (file, line number, source line). When the command fails, its
one error line is all that is printed. A numpy ``RuntimeWarning`` (overflow, invalid value) is
no message for a user: it is shown as what it means, with where it arose.

Streams: with --json stdout holds exactly one JSON document (the result, or the error object), whatever
else prints while the command runs (``_stdout_for_json``); a closed stdout is refused before anything
runs, a full one ends in one error line (exit 2), a closed or full stderr leaves the exit status to tell;
text is written with control characters escaped and what the stream's encoding cannot show escaped too.

Only the command asked for is imported: ``sloshval --help`` lists the commands from ``SUMMARY``
(held equal to each module's own help line by a test) and loads no numerics, and ``sloshval run
...`` imports ``commands/run.py`` alone."""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import pkgutil
import re
import signal
import sys
import threading
import warnings

from sloshval import __version__, commands
from sloshval.core.atomic import Interrupted
from sloshval.core.errors import SloshvalError

ORDER = ("validate", "run", "modes", "nnm", "forced", "excitations", "view", "bench")

#: the one-line help of each command, as its module registers it (tests/commands/test_cli.py holds them equal)
SUMMARY = {
    "validate": "run the validation suite (the main job)",
    "run": "run engines on a scenario file",
    "modes": "linear modes: omega1, omega2 and mode shapes h2/h1",
    "nnm": "free nonlinear normal modes: STTT orders 1-2 against the exact periodic orbit",
    "forced": "forced responses: STTT roots and exact periodic orbits with stability",
    "excitations": "list the excitation kinds and their fields",
    "view": "open a recording (.rrd) in rerun",
    "bench": "speed and accuracy of the MuJoCo engine",
    "fit": "identify parameters from a measured record, with intervals and identifiability",
    "sweep": "stepped-sine sweeps up/down and 2-D response maps over any scenario value",
    "tank": "the pendulum (m, l, theta0) of a tank's first lateral sloshing mode",
    "precision": "work-precision study: every MuJoCo integrator and scipy method, error against cost",
    "validity": "where the pendulum model stands in for the liquid: a map over fill, amplitude and frequency",
    "identify": "the pendulum model identified from the liquid per fill, on a shake table",
}


def _common():
    # the command line's shared pieces load numpy: only once a command runs or an error is printed
    from sloshval.commands import _common as common  # noqa: PLC0415  (defers numpy: --help loads no numerics)

    return common


def command_names() -> list[str]:
    """The sub-commands, in the order the help lists them."""
    names = [m.name for m in pkgutil.iter_modules(commands.__path__) if not m.name.startswith("_")]
    return sorted(names, key=lambda n: (ORDER.index(n) if n in ORDER else len(ORDER), n))


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is a ``UsageError`` (one line, and a JSON object with --json)."""

    def error(self, message):
        raise _common().UsageError(message)


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser of every command; with ``only``, that command's in full and the others by their help line."""
    parser = _Parser(
        prog="sloshval",
        description="Cross-validation of a MuJoCo sloshing-impact model against scipy and the paper's STTT solutions. "
                    "Relative paths given on the command line are relative to the current folder; those inside a "
                    "scenario file (table.path, a file python.target) to the scenario file's folder.",
    )
    parser.add_argument("--version", action="version", version=f"sloshval {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in command_names():
        if (only is None or name == only) or name not in SUMMARY:
            importlib.import_module(f"{commands.__name__}.{name}").register(sub)
        else:
            sub.add_parser(name, help=SUMMARY[name])
    return parser


def _command_name(argv) -> str:
    for arg in argv:
        if not arg.startswith("-"):
            return arg
    return ""


_NUMPY_WARNING = re.compile(r"(overflow|invalid value|divide by zero|underflow) encountered in (\w+)")
_NUMPY_MEANING = {"overflow": "a number overflowed (grew past 1e308)",
                  "invalid value": "a value was not a number (NaN: an overflow or 0/0 before it)",
                  "divide by zero": "a division by zero", "underflow": "a number underflowed to zero"}
#: the most warning lines one command prints (the rest are counted)
MAX_WARNING_LINES = 5


def warning_line(command: str, message: warnings.WarningMessage) -> str:
    """One warning as the command line prints it (see the module docstring)."""
    text = " ".join(str(message.message).split())
    m = _NUMPY_WARNING.search(text) if issubclass(message.category, RuntimeWarning) else None
    if m is not None:
        where = os.path.splitext(os.path.basename(message.filename or "?"))[0]
        text = (f"{_NUMPY_MEANING[m.group(1)]} in an intermediate result (in {where}): the input lies at the "
                f"edge of what the model covers; check the values reported")
    text = text.removeprefix("sloshval: ")
    return f"sloshval {command}: warning: {text}" if command else f"sloshval: warning: {text}"


def _print_warnings(command: str, caught: list) -> None:
    say = _common().say
    lines = list(dict.fromkeys(warning_line(command, w) for w in caught))
    for line in lines[:MAX_WARNING_LINES]:
        say(line)
    if len(lines) > MAX_WARNING_LINES:
        say(f"sloshval {command}: warning: {len(lines) - MAX_WARNING_LINES} more different warnings")


def _standard_streams() -> bool:
    """Before anything is opened: a closed stdin, stdout or stderr (``>&-``) gets /dev/null on its file
    descriptor, so that no file the command opens takes its number (an error line written into an output
    file); a closed stderr then swallows the messages, the exit status still tells. Returns whether
    stdout was closed. Both streams escape what their encoding cannot show (``PYTHONIOENCODING=ascii``)."""
    closed = set()
    for fd in (0, 1, 2):
        try:
            os.fstat(fd)
        except OSError:
            closed.add(fd)
            os.open(os.devnull, os.O_RDWR)  # the lowest free number: this one
    if sys.stderr is None or 2 in closed:
        sys.stderr = open(os.devnull, "w")
    if sys.stdout is None or 1 in closed:
        sys.stdout = open(os.devnull, "w")
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.reconfigure(errors="backslashreplace")
        except (AttributeError, ValueError, OSError):
            pass
    return 1 in closed


def _quiet_stdout() -> None:
    """After stdout failed (a reader gone, a full device): /dev/null on it, so that Python's own flush at
    exit neither fails nor prints."""
    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        sys.stdout = open(os.devnull, "w")


@contextlib.contextmanager
def _stdout_for_json():
    """With --json, stdout holds exactly one JSON document: while the command runs, sys.stdout and the
    process's fd 1 (which worker processes and C libraries inherit) point at stderr, and the result is
    written to the real stdout through ``_common.result_stream``. A user's python excitation that prints,
    a library's message, a worker's output: on stderr."""
    common = _common()
    real = sys.stdout
    try:
        fd, err_fd = real.fileno(), sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):
        fd = err_fd = None
    saved = None
    result = real
    try:
        if fd is not None and err_fd is not None and fd != err_fd:
            real.flush()
            saved = os.dup(fd)
            result = open(saved, "w", encoding=real.encoding or "utf-8", errors="backslashreplace",
                          closefd=False)
            os.dup2(err_fd, fd)
    except OSError:
        saved, result = None, real
    common.set_result_stream(result)
    sys.stdout = sys.stderr
    try:
        yield
    finally:
        sys.stdout = real
        common.set_result_stream(None)
        if saved is not None:
            with contextlib.suppress(Exception):
                result.close()  # flushed after each write already; a failed one is not tried again
            os.dup2(saved, fd)
            os.close(saved)


_MUJOCO_GL = ("", "enable", "enabled", "on", "true", "1", "glfw", "glx", "egl", "osmesa", "disable", "disabled",
              "off", "false", "0")


def _check_environment() -> None:
    """The environment MuJoCo reads at import: a value it refuses is one line now, not a traceback later."""
    value = os.environ.get("MUJOCO_GL")
    if value is not None and value.lower().strip() not in _MUJOCO_GL and sys.platform.startswith("linux"):
        raise _common().CommandError(
            f"the environment variable MUJOCO_GL={value!r} is not one MuJoCo accepts (egl, osmesa, glfw, glx, "
            f"disable, or unset): MuJoCo would not import", field="MUJOCO_GL", value=value)


def main(argv=None) -> int:
    stdout_closed = _standard_streams()
    argv = sys.argv[1:] if argv is None else list(argv)
    chosen = _command_name(argv)
    parser = build_parser(chosen if chosen in command_names() else "")
    json_errors = "--json" in argv
    try:
        args = parser.parse_args(argv)
    except SloshvalError as exc:  # a UsageError (not named here: its module loads numpy, and --help exits through here)
        return _common().report_error(_command_name(argv), exc, json_errors)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    json_errors = bool(getattr(args, "json", False))
    if stdout_closed:
        return _common().report_error(args.command, _common().CommandError(
            "stdout is closed (>&-): the result would be lost; send it to a file or to /dev/null"), False)
    common = _common()
    previous = _stop_on_signals()
    try:
        with _stdout_for_json() if json_errors else contextlib.nullcontext():
            try:
                _check_environment()
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always")
                    code = int(args.func(args) or 0)
                _print_warnings(args.command, caught)
                return code
            except BrokenPipeError:  # the reader went away (`| head`): stop quietly, as a Unix filter does
                _quiet_stdout()
                return 141
            except common.StdoutError as exc:
                code = common.report_error(args.command, exc, json_errors)
                _quiet_stdout()
                return code
            except (ValueError, OSError, ArithmeticError, MemoryError, common.CommandError) as exc:
                return common.report_error(args.command, exc, json_errors)
            except KeyboardInterrupt as exc:
                signum = getattr(exc, "signum", signal.SIGINT)
                text = f"interrupted ({signal.Signals(signum).name})"
                if json_errors:
                    return common.report_error(args.command, common.CommandError(text), True, status=128 + int(signum))
                common.say(f"sloshval {args.command}: {text}")
                return 128 + int(signum)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


#: the signals that end a command as Ctrl-C does (SIGINT keeps Python's own KeyboardInterrupt)
STOP_SIGNALS = tuple(getattr(signal, n) for n in ("SIGTERM", "SIGHUP") if hasattr(signal, n))


def _stop_on_signals() -> dict:
    """While a command runs, SIGTERM and SIGHUP raise ``Interrupted`` (a KeyboardInterrupt with the signal's
    number) in the main thread, as SIGINT raises KeyboardInterrupt: a user's Python excitation in an endless
    loop ends, the process pools end their workers (``sloshval.core.processes``), temporary files are removed,
    and the command exits 128 + the signal's number with one line. Returns the handlers it replaced (none
    off the main thread, where Python allows no handler)."""
    if threading.current_thread() is not threading.main_thread():
        return {}

    def handler(signum, frame):
        raise Interrupted(signum)

    previous = {}
    for sig in STOP_SIGNALS:
        if signal.getsignal(sig) is signal.SIG_IGN:  # nohup: the user asked for this signal to be ignored
            continue
        previous[sig] = signal.signal(sig, handler)
    return previous


if __name__ == "__main__":
    sys.exit(main())
