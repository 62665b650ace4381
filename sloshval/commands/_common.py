"""Shared pieces of the command line: model options, JSON output, errors."""

from __future__ import annotations

import argparse
import json
import math
import re
import sys

from sloshval.core import atomic
from sloshval.core.errors import SloshvalError
from sloshval.core.jsonable import to_jsonable
from sloshval.core.options import MUJOCO_INTEGRATORS, RunOptions
from sloshval.model.params import DimensionlessParams

__all__ = ["add_model_options", "params_from_args", "add_json_option", "emit", "to_jsonable", "CommandError",
           "UsageError", "report_error", "error_object", "positive_int", "add_allow_python_option",
           "add_integrator_options", "with_run_options", "add_force_option", "check_rrd", "printable", "say",
           "write_result", "result_stream", "set_result_stream", "StdoutError"]

MODEL_OPTIONS = (
    ("beta", float, 1.0, "wall-force coefficient beta = b/(L m g theta0)"),
    ("lam", float, 0.5, "length ratio lam = l/L"),
    ("mu", float, 0.5, "mass ratio mu = m/M, in (0, 1)"),
    ("nu", float, 1.0, "partial frequency ratio nu = omega_L/omega_l"),
    ("n", int, 6, "wall exponent: force ~ x1^(2n-1)"),
    ("p", int, 0, "damping exponent: damping ~ x1^(2p) x1'"),
    ("delta1", float, 0.0, "localised pendulum damping delta1"),
    ("delta2", float, 0.0, "rod damping delta2"),
    ("theta0", float, 0.1, "wall angle theta0 [rad], full model only"),
)


class CommandError(SloshvalError):
    """A user error on the command line: printed as one line, exit status 2.

    ``field`` and ``value`` (optional) name the input for ``--json`` errors."""

    def __init__(self, message: str, field: str | None = None, value=None):
        super().__init__(message)
        self.field = field
        self.value = value


class UsageError(CommandError):
    """A command line argparse does not accept."""


def positive_int(option: str):
    """An argparse type: an integer >= 1 (``--jobs``)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{option} must be an integer >= 1, got {text!r}") from None
        if value < 1:
            raise argparse.ArgumentTypeError(f"{option} must be an integer >= 1, got {value}")
        return value

    return parse


_FIELD = re.compile(r"(`[^`]+`|--[a-z][a-z0-9-]*)")
_GOT = re.compile(r"\bgot ([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*$")


def numeric_failure(exc: BaseException) -> str:
    """What an ArithmeticError or MemoryError means to a user, without Python's names for it."""
    if isinstance(exc, MemoryError):  # an input that asks for more memory than there is
        return ("not enough memory for this computation: an input asks for more than the machine has "
                "(a count, a length or a range too large)")
    return ("a computation left the range of floating-point numbers (an overflow or a division by zero): "
            "an input is too extreme for the model (a value, a range or a size far outside the usual)")


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, (ArithmeticError, MemoryError)):
        text = numeric_failure(exc)
    elif isinstance(exc, OSError) and not isinstance(exc, FileNotFoundError) and exc.strerror:
        text = f"{exc.filename + ': ' if exc.filename else ''}{exc.strerror}"
    else:
        text = str(exc) or type(exc).__name__
    return " ".join(text.split())


def _json_value(value):
    value = to_jsonable(value)
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    if isinstance(value, (str, int, float, bool, list, dict)) or value is None:
        return value
    return repr(value)


def error_object(exc: BaseException) -> dict:
    """{"error": {"message", "field", "value"}}: the field and value of the innermost check that named them."""
    message = _one_line(exc)
    field = value = None
    seen = set()
    e = exc
    while e is not None and id(e) not in seen:
        seen.add(id(e))
        if getattr(e, "field", None) is not None:
            field, value = e.field, getattr(e, "value", None)
        e = e.__cause__ or e.__context__
    if field is None:
        m = _FIELD.search(message)
        field = m.group(1).strip("`") if m else None
        if value is None and field is not None:  # the checks end with "got <value>": a number is kept as one
            g = _GOT.search(message)
            if g:
                value = float(g.group(1))
    try:
        json.dumps(_json_value(value), allow_nan=False)
        value = _json_value(value)
    except (TypeError, ValueError):
        value = repr(value)
    return {"error": {"message": message, "field": field, "value": value}}


#: where the result goes: the real stdout. With --json the command line points sys.stdout (and the process's
#: fd 1) at stderr while a command runs, so that nothing but the one JSON document reaches stdout (a python
#: excitation's print, a library's message, a worker process's output); ``set_result_stream`` keeps the real one
_RESULT = None


def set_result_stream(stream) -> None:
    global _RESULT
    _RESULT = stream


def result_stream():
    """The stream a command's result is written to (stdout, also while --json points sys.stdout at stderr)."""
    return _RESULT if _RESULT is not None else sys.stdout


def printable(text: str) -> str:
    """``text`` with every control or format character (ESC, BEL, CR, bidi overrides) written as its escape
    (``\\x1b``), line breaks kept: text from a data file (a scenario's name) never drives the terminal."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() or c in "\n\t" else c.encode("unicode_escape").decode("ascii")
                   for c in text)


def say(line: str) -> None:
    """One line on stderr; a closed or full stderr is no error of the command (its exit status says it)."""
    try:
        print(printable(line), file=sys.stderr, flush=True)
    except (OSError, ValueError, AttributeError):
        pass


class StdoutError(SloshvalError):
    """The result could not be written to stdout (closed, full)."""


def write_result(text: str) -> None:
    """Write ``text`` (the command's result) to the result stream; a failed write is a ``StdoutError`` (a
    ``BrokenPipeError``, the reader gone, passes through: the command line ends quietly on it)."""
    stream = result_stream()
    try:
        stream.write(text)
        stream.flush()
    except BrokenPipeError:
        raise
    except (OSError, ValueError, AttributeError) as exc:
        why = getattr(exc, "strerror", None) or ("it is closed" if not isinstance(exc, OSError) else str(exc))
        raise StdoutError(f"stdout: cannot write the result: {why}") from None


def report_error(command: str, exc: BaseException, as_json: bool, status: int = 2) -> int:
    """Print one error line on stderr (and with --json one JSON object on stdout); returns ``status``."""
    obj = error_object(exc)
    obj["error"]["message"] = printable(obj["error"]["message"])
    prefix = f"sloshval {command}: error: " if command else "sloshval: error: "
    say(prefix + obj["error"]["message"])
    if as_json and not isinstance(exc, StdoutError):
        try:
            write_result(json.dumps(obj) + "\n")
        except (StdoutError, BrokenPipeError):
            pass
    return status


def check_rrd(option: str, path, force: bool = False) -> str:
    """The one rule for a recording's name (``run --rrd``, ``validate --rrd``; ``view`` reads one): a file
    name ending in .rrd in a folder that exists and is writable, not already there unless ``--force``;
    checked before anything is computed."""

    return atomic.check_file(option, path, suffix=".rrd", force=force)


def add_force_option(parser: argparse.ArgumentParser) -> None:
    """``--force``: the one consent to replace files that are already there (the policy of docs/design.md)."""
    parser.add_argument("--force", action="store_true",
                        help="replace the files of the names this command writes that are already there (the "
                             "user's or an earlier run's; each replaced file is said); without it such a target is "
                             "refused before anything runs. Other files are never touched")


def add_model_options(parser: argparse.ArgumentParser, defaults: dict | None = None, unset: bool = False) -> None:
    """The model's options (``MODEL_OPTIONS``); ``unset``: each parses to None when not given (its default then
    comes from ``params_from_args``), so that a command can tell the options given from those left out."""
    g = parser.add_argument_group("model parameters (paper eqs. 12-13)")
    defaults = defaults or {}
    for name, typ, default, help_ in MODEL_OPTIONS:
        g.add_argument(f"--{name}", type=typ, default=None if unset else defaults.get(name, default),
                       help=f"{help_} (default {defaults.get(name, default)})")


def model_options_given(args) -> list[str]:
    """The model options given on a command line whose options were added with ``unset=True``."""
    return [f"--{name}" for name, *_ in MODEL_OPTIONS if getattr(args, name, None) is not None]


def params_from_args(args) -> DimensionlessParams:
    return DimensionlessParams(**{name: default if getattr(args, name) is None else getattr(args, name)
                                  for name, _typ, default, _help in MODEL_OPTIONS})


def add_allow_python_option(parser: argparse.ArgumentParser) -> None:
    """``--allow-python``: the one opt-in to a `python` excitation, which imports and runs its target
    (a scenario file is data and runs no code without it)."""
    parser.add_argument("--allow-python", action="store_true",
                        help="allow a `python` excitation (in the scenario or --excitation) to import and run its "
                             "target; without it such a scenario is refused before anything is imported")


def add_json_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def emit(args, obj, text: str | None = None) -> None:
    """Print ``obj`` as one JSON document with --json, else ``text`` (or indented JSON); text has its control
    characters escaped (``printable``)."""
    if getattr(args, "json", False) or text is None:
        write_result(json.dumps(to_jsonable(obj), indent=None if getattr(args, "json", False) else 2) + "\n")
    else:
        write_result(printable(text.rstrip("\n")) + "\n")


def add_integrator_options(parser: argparse.ArgumentParser, timestep: bool = True) -> None:
    """``--integrator`` (and ``--timestep``): the MuJoCo engine options that replace the scenario's."""
    parser.add_argument("--integrator", default=None, metavar="NAME",
                        help=f"MuJoCo integrator: {', '.join(MUJOCO_INTEGRATORS)} (default: the scenario's "
                             f"mujoco_integrator, else RK4)")
    if timestep:
        parser.add_argument("--timestep", default=None, metavar="H",
                            help="MuJoCo timestep [s] (default: the scenario's mujoco_timestep, else the wall rule "
                                 "of the integrator); lowered to the nearest divisor of the output interval, so that "
                                 "samples fall on steps")


def with_run_options(scenario, args, timestep: bool = True):
    """The scenario with ``--integrator`` (and ``--timestep``) replacing its [run] options; a bad value
    is refused in one line naming the option."""
    changes = run_option_changes(args, timestep)
    if not changes:
        return scenario
    return scenario.replace(options=_merged_options(scenario.options, changes, args))


def run_option_changes(args, timestep: bool = True) -> dict:
    """The [run] options that ``--integrator`` and ``--timestep`` set (empty when neither is given)."""
    changes = {}
    if getattr(args, "integrator", None) is not None:
        changes["mujoco_integrator"] = args.integrator
    if timestep and getattr(args, "timestep", None) is not None:
        try:
            changes["mujoco_timestep"] = float(args.timestep)
        except ValueError:
            raise CommandError(f"--timestep must be a number of seconds > 0, got {args.timestep!r}",
                               field="--timestep", value=args.timestep) from None
    if changes:
        _merged_options(RunOptions(), changes, args)  # checked here, named after the flag
    return changes


def _merged_options(options, changes: dict, args):
    merged = dict(options.as_dict(), **changes)
    try:
        options = RunOptions.from_mapping(merged, "options")
    except ValueError as exc:
        flag = "--integrator" if "mujoco_integrator" in str(exc) else "--timestep"
        text = str(exc).removeprefix("options: ")
        raise CommandError(f"{flag}: {text}", field=flag,
                           value=args.integrator if flag == "--integrator" else args.timestep) from None
    return options
