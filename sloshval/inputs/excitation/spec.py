"""Excitation specs: scenario tables and one-line command-line strings to excitation profiles.

The profiles themselves (one frozen dataclass per kind, in the ``KINDS`` registry of
``sloshval.inputs.excitation.kinds``) live beside it; this module only reads specs::

    [excitation]                       # scenario table, or [[excitation]] entries that add up
    kind = "harmonic"
    axis = "x"
    amplitude = 0.1
    omega = 1.5

    --excitation "harmonic(axis=x, amplitude=0.1, omega=1.5) + sawtooth(p0=0.07, a=2.5)"

Relative ``table.path`` and file ``python.target`` resolve against the given base folder (the
scenario file's folder, or the current directory on the command line).

A spec is data (people send each other scenario files): a ``python`` excitation, which imports
and runs its target, is refused unless the caller opts in with ``allow_python=True`` (the
command line's ``--allow-python``). The refusal comes before anything is imported. A
``Python(...)`` built in code is its author's own opt-in and needs none.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
from dataclasses import dataclass
from typing import Any

from sloshval.core.checks import did_you_mean
from sloshval.core.errors import InputError
from sloshval.core.textfile import shorten
from sloshval.inputs.excitation.base import MISSING, NUMBER_RE, Excitation, Sum
from sloshval.inputs.excitation.kinds import KINDS
from sloshval.inputs.excitation.physical import UNITS, Physical, units_of

__all__ = ["FieldInfo", "kind_fields", "excitation_from_spec", "parse_excitation", "PYTHON_OPT_IN", "refuse_python",
           "check_no_python"]

#: how a user opts in to a `python` excitation read from a spec (named by every refusal)
PYTHON_OPT_IN = "--allow-python on the command line, allow_python=True in the Python API"


@dataclass(frozen=True)
class FieldInfo:
    name: str
    check: str
    default: Any
    required: bool
    doc: str
    choices: tuple


def kind_fields(kind: str) -> list[FieldInfo]:
    """The fields a scenario or the command line may give for ``kind``."""
    cls = _kind_class(kind)
    out = []
    for f in dataclasses.fields(cls):
        if not f.metadata.get("spec"):
            continue
        required = f.default is MISSING
        out.append(FieldInfo(f.name, f.metadata["check"], None if required else f.default, required,
                             f.metadata["doc"], f.metadata["choices"]))
    return out


def _kind_class(kind) -> type[Excitation]:
    if not isinstance(kind, str):
        raise InputError(f"excitation `kind` must be a string, got {kind!r} ({type(kind).__name__})")
    if kind not in KINDS:
        hint = did_you_mean(kind, KINDS, value=True, cutoff=0.5)
        raise InputError(f"unknown excitation kind {kind!r}{hint} (known: {', '.join(KINDS)})")
    return KINDS[kind]


def _resolve(path: str, base_dir) -> str:
    if base_dir is None or os.path.isabs(path):
        return path
    return os.path.normpath(os.path.join(os.fspath(base_dir), path))


def refuse_python(target) -> None:
    """Raise the one refusal of a `python` excitation read without the opt-in (imports nothing)."""
    shown = f" {shorten(target)!r}" if isinstance(target, str) else ""
    raise InputError(f"`python.target`{shown}: a `python` excitation imports and runs code, which a scenario or "
                     f"an excitation spec may do only when the user allows it: {PYTHON_OPT_IN}",
                     "python.target", target if isinstance(target, str) else None)


def _python_terms(spec) -> list:
    """The targets of the `python` entries of a spec (a table or a list of tables), in order."""
    if isinstance(spec, (list, tuple)):
        return [t for s in spec for t in _python_terms(s)]
    if isinstance(spec, dict) and spec.get("kind") == "python":
        return [spec.get("target")]
    return []


def check_no_python(spec) -> None:
    """Refuse ``spec`` (a table or a list of them) if it holds a `python` entry; imports nothing."""
    targets = _python_terms(spec)
    if targets:
        refuse_python(targets[0])


def excitation_from_spec(spec, base_dir=None, *, allow_python: bool = False) -> Excitation:
    """An excitation from a scenario table ({"kind": ..., fields}) or a list of them (added up).

    Relative ``table.path`` and file ``python.target`` resolve against ``base_dir``. A `python`
    entry anywhere in ``spec`` is refused, before any entry is built, unless ``allow_python``.
    """
    if not allow_python:
        check_no_python(spec)
    if isinstance(spec, (list, tuple)):
        if not spec:
            raise InputError("an excitation list must have at least one entry")
        terms = [excitation_from_spec(s, base_dir, allow_python=allow_python) for s in spec]
        out = terms[0] if len(terms) == 1 else Sum(tuple(terms))
        units_of(out)  # one unit system for every term: a sum of SI and dimensionless terms is refused
        return out
    if not isinstance(spec, dict):
        raise InputError(f"an excitation must be a table with a `kind`, got {spec!r} ({type(spec).__name__})")
    if "kind" not in spec:
        raise InputError(f"an excitation table needs a `kind` (one of {', '.join(KINDS)}), got keys {sorted(spec)}")
    kind = spec["kind"]
    if kind != "table" and "units" in spec:  # any kind in SI units (sloshval.inputs.excitation.physical)
        units = spec["units"]
        if units not in UNITS:
            raise InputError(f"`{kind}` field `units` must be one of {', '.join(map(repr, UNITS))}, got {units!r}")
        inner = excitation_from_spec({k: v for k, v in spec.items() if k != "units"}, base_dir,
                                     allow_python=allow_python)
        if units == "dimensionless" or inner.kind == "none":
            return inner
        return Physical(inner)
    fields = kind_fields(kind)
    allowed = {f.name for f in fields}
    given = {k: v for k, v in spec.items() if k != "kind"}
    extra = sorted(set(given) - allowed)
    if extra:
        hint = did_you_mean(extra[0], sorted(allowed))
        raise InputError(f"`{kind}` has no field `{extra[0]}`{hint}; its fields are: "
                         f"{', '.join(f.name for f in fields) or '(none)'}")
    missing = [f.name for f in fields if f.required and f.name not in given]
    if missing:
        raise InputError(f"`{kind}` needs field `{missing[0]}` ({_field_doc(kind, missing[0])}); "
                         f"required: {', '.join(f.name for f in fields if f.required)}")
    if kind == "table" and isinstance(given.get("path"), str):
        given["path"] = _resolve(given["path"], base_dir)
    if kind == "python" and isinstance(given.get("target"), str):
        mod, sep, attr = given["target"].rpartition(":")
        if sep and mod.endswith(".py"):
            given["target"] = f"{_resolve(mod, base_dir)}:{attr}"
    return KINDS[kind](**given)


def _field_doc(kind: str, name: str) -> str:
    for f in kind_fields(kind):
        if f.name == name:
            return f.doc
    return ""


# ---------------------------------------------------------------- one-line spec
_INT_RE = re.compile(r"[+-]?\d+")
_TOKEN_RE = re.compile(
    r"""\s*(?:(?P<str>"(?:[^"\\]|\\.)*"|'(?:[^'\\]|\\.)*')"""
    r"""|(?P<num>-?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)(?![A-Za-z0-9_./:\\~-])"""
    r"""|(?P<punct>[()=,+])|(?P<word>[A-Za-z0-9_./:\\~-]+))""")
_FLOAT_WORDS = {"inf": math.inf, "+inf": math.inf, "-inf": -math.inf, "nan": math.nan}


def _tokens(text: str):
    pos = 0
    out = []
    while pos < len(text):
        if text[pos:].strip() == "":
            break
        m = _TOKEN_RE.match(text, pos)
        if not m or m.end() == pos:
            col = pos + len(text[pos:]) - len(text[pos:].lstrip()) + 1
            raise InputError(f"excitation spec {text!r}: unexpected character {text[col - 1]!r} at column {col}")
        col = m.start(m.lastgroup) + 1
        if m.group("str") is not None:
            raw = m.group("str")[1:-1]
            out.append(("str", re.sub(r"\\(.)", r"\1", raw), col))
        elif m.group("punct") is not None:
            out.append((m.group("punct"), m.group("punct"), col))
        else:  # a number or a bare word: both are words to the parser
            out.append(("word", m.group(m.lastgroup), col))
        pos = m.end()
    return out


def _word_value(word: str):
    if _INT_RE.fullmatch(word):
        return int(word)
    if NUMBER_RE.fullmatch(word):
        return float(word)
    if word.lower() in _FLOAT_WORDS:
        return _FLOAT_WORDS[word.lower()]
    return word


def parse_excitation(text: str, base_dir=None, *, allow_python: bool = False) -> Excitation:
    """Read a one-line spec: ``kind(field=value, ...) + kind(...)``; a bare ``kind`` needs no parentheses.

    Values are numbers, bare words (x, lane-change, data/rec.csv) or quoted strings. A `python`
    term is refused unless ``allow_python`` (see the module docstring).
    """
    if not isinstance(text, str) or not text.strip():
        raise InputError(f"excitation spec must be a non-empty string like 'harmonic(axis=x, amplitude=0.07, "
                         f"omega=1.3)', got {text!r}")
    toks = _tokens(text)
    i = 0
    specs = []

    def expect(kind_, what):
        nonlocal i
        if i >= len(toks):
            raise InputError(f"excitation spec {text!r}: expected {what} at the end")
        tok = toks[i]
        if tok[0] != kind_:
            raise InputError(f"excitation spec {text!r}: expected {what} at column {tok[2]}, got {tok[1]!r}")
        i += 1
        return tok

    while True:
        name = expect("word", "an excitation kind")
        spec: dict = {"kind": name[1]}
        if i < len(toks) and toks[i][0] == "(":
            i += 1
            if i < len(toks) and toks[i][0] == ")":
                i += 1
            else:
                while True:
                    key = expect("word", "a field name")
                    expect("=", f"'=' after `{key[1]}`")
                    if i >= len(toks):
                        raise InputError(f"excitation spec {text!r}: expected a value for `{key[1]}` at the end")
                    tok = toks[i]
                    if tok[0] == "str":
                        value = tok[1]
                    elif tok[0] == "word":
                        value = _word_value(tok[1])
                    else:
                        raise InputError(f"excitation spec {text!r}: expected a value for `{key[1]}` at column "
                                         f"{tok[2]}, got {tok[1]!r}")
                    i += 1
                    if key[1] in spec:
                        raise InputError(f"excitation spec {text!r}: field `{key[1]}` given twice")
                    spec[key[1]] = value
                    if i < len(toks) and toks[i][0] == ",":
                        i += 1
                        continue
                    expect(")", "',' or ')'")
                    break
        specs.append(spec)
        if i < len(toks) and toks[i][0] == "+":
            i += 1
            continue
        if i < len(toks):
            raise InputError(f"excitation spec {text!r}: expected '+' or the end at column {toks[i][2]}, "
                             f"got {toks[i][1]!r}")
        break
    return excitation_from_spec(specs if len(specs) > 1 else specs[0], base_dir, allow_python=allow_python)
