"""`sloshval view FILE [--web [--port P]]`: open a recording in rerun.

The native viewer where a display exists (DISPLAY or WAYLAND_DISPLAY), else (or with
--web) the web viewer served on 127.0.0.1 only; the address to open is printed on stdout.
Ctrl-C stops the viewer (its child process included). rerun is loaded only here, when
asked for.
"""

from __future__ import annotations

import os

from sloshval.commands._common import CommandError
from sloshval.core.errors import InputError
from sloshval.viz.viewer import has_display, view

__all__ = ["register", "handler", "DEFAULT_PORT"]

DEFAULT_PORT = 9090


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise InputError(f"`--port` must be an integer in [0, 65535], got {text!r}") from None
    if not 0 <= value <= 65535:
        raise InputError(f"`--port` must be an integer in [0, 65535] (0: any free port), got {text!r}")
    return value


def register(subparsers) -> None:
    p = subparsers.add_parser("view", help="open a recording (.rrd) in rerun",
                              description=__doc__.split("\n\n")[1].replace("\n", " "))
    p.add_argument("file", metavar="FILE", help="a .rrd recording (from `run --rrd` or `validate --rrd`)")
    p.add_argument("--web", action="store_true",
                   help="serve the web viewer on 127.0.0.1 even where a display exists")
    p.add_argument("--port", type=str, default=None,
                   help="HTTP port of the web viewer (default 9090; 0 picks a free one)")
    p.set_defaults(func=handler)


def handler(args) -> int:
    path = args.file
    if not os.path.exists(path):
        raise CommandError(f"recording {path!r} does not exist")
    if not os.path.isfile(path):
        raise CommandError(f"recording {path!r} is not a file")
    port = DEFAULT_PORT if args.port is None else _port(args.port)
    if args.port is not None and not args.web:

        if has_display():
            raise CommandError(f"`--port {args.port}` applies to the web viewer only: add --web")

    try:
        return view(path, web=True if args.web else None, port=port)
    except RuntimeError as exc:
        raise CommandError(str(exc)) from None
