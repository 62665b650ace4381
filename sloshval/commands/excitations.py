"""`sloshval excitations`: the excitation kinds with their fields and defaults."""

from __future__ import annotations

import inspect

from sloshval.commands._common import add_json_option, emit
from sloshval.inputs.excitation.kinds import KINDS
from sloshval.inputs.excitation.spec import kind_fields

_CHECKS = {
    "number": "number", "positive": "number > 0", "nonnegative": "number >= 0", "count": "integer >= 1",
    "seed": "integer >= 0", "string": "string", "choice": "one of",
}


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "excitations", help="list the excitation kinds and their fields",
        description="The excitation kinds a scenario's [excitation] table or `run --excitation SPEC` can name, "
                    "with their fields and defaults. A one-line spec reads "
                    "'kind(field=value, ...) + kind(...)'.",
    )
    p.add_argument("kind", nargs="?", help="show one kind only")
    add_json_option(p)
    p.set_defaults(func=handle)


def _type(f) -> str:
    if f.check == "choice":
        return "one of " + "|".join(f.choices)
    return _CHECKS[f.check]


def handle(args) -> int:
    if args.kind is not None:
        kind_fields(args.kind)  # unknown kind: ValueError with the closest name
        kinds = [args.kind]
    else:
        kinds = list(KINDS)
    obj = {}
    lines = []
    for kind in kinds:
        doc = inspect.getdoc(KINDS[kind]) or ""
        summary = doc.splitlines()[0] if doc else ""
        fields = kind_fields(kind)
        obj[kind] = {
            "doc": summary,
            "fields": {f.name: {"type": _type(f), "required": f.required, "default": f.default, "doc": f.doc}
                       for f in fields},
        }
        lines.append(f"{kind}: {summary}")
        for f in fields:
            default = "required" if f.required else f"default {f.default!r}"
            lines.append(f"    {f.name:<12} {_type(f):<30} {default:<22} {f.doc}")
        if not fields:
            lines.append("    (no fields)")
    lines.append("")
    lines.append("Several profiles add up: [[excitation]] entries in a scenario, or 'a(...) + b(...)' on the "
                 "command line.")
    emit(args, {"kinds": obj}, "\n".join(lines))
    return 0
