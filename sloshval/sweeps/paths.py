"""The PATHs a sweep varies (``params.delta1``, ``excitation.omega``, ``excitation[1].omega``,
``tank.fill_ratio``), a scenario with one replaced, and the ranges given for them (``--vary``)."""

from __future__ import annotations

import dataclasses
import math
import numbers
import re
from dataclasses import dataclass

from sloshval.core.checks import did_you_mean
from sloshval.core.errors import InputError
from sloshval.inputs.excitation.base import NoExcitation, Sum
from sloshval.inputs.excitation.physical import Physical
from sloshval.inputs.scenario import Scenario
from sloshval.model.params import DimensionlessParams
from sloshval.tank.geometry import tank_defined_param, tank_path_keys, with_tank_value

__all__ = ["valid_paths", "resolve_path", "canonical_path", "set_value", "Vary", "parse_vary", "as_vary", "MAX_POINTS"]

MAX_POINTS = 100_000  #: points in one sweep at most (a typo in a range should not run for a week)

_INTEGER_PARAMS = ("n", "p")
_PATH_RE = re.compile(r"^(params|excitation|tank)(?:\[(\d+)\])?\.([A-Za-z_][A-Za-z0-9_]*)$")


def _terms(scenario: Scenario):
    return scenario.excitation.terms()


def _numeric_fields(term) -> list[tuple[str, str]]:
    if isinstance(term, Physical):  # a profile in SI units: its own fields, read in SI
        term = term.profile
    out = []
    for f in dataclasses.fields(term):
        check = f.metadata.get("check")
        if f.metadata.get("spec") and check in ("number", "positive", "nonnegative", "count", "seed"):
            out.append((f.name, check))
    return out


def valid_paths(scenario: Scenario) -> list[str]:
    """Every PATH a sweep may vary on this scenario."""
    paths = [f"params.{f.name}" for f in dataclasses.fields(DimensionlessParams)
             if tank_defined_param(scenario, f.name) is None]
    terms = [t for t in _terms(scenario) if not isinstance(t, NoExcitation)]
    for i, term in enumerate(terms):
        for name, _check in _numeric_fields(term):
            if len(terms) == 1:
                paths.append(f"excitation.{name}")
            paths.append(f"excitation[{i}].{name}")
    if scenario.tank is not None:  # a [tank] scenario: the tank's values, the pendulum rebuilt (docs/tank.md)
        paths += [f"tank.{key}" for key in tank_path_keys(scenario)]
    return paths


def resolve_path(scenario: Scenario, path) -> tuple[str, int | None, str, str]:
    """(table, entry index, field, check) of a PATH, or ValueError listing the valid ones."""
    valid = valid_paths(scenario)
    m = _PATH_RE.match(path) if isinstance(path, str) else None
    how = tank_defined_param(scenario, m.group(3)) if m is not None and m.group(1) == "params" else None
    if how is not None:
        keys = ", ".join(f"tank.{k}" for k in tank_path_keys(scenario))
        raise InputError(f"--vary {path}: scenario {scenario.name!r} has a [tank], whose pendulum sets `{m.group(3)}` "
                         f"({how}); varying params.{m.group(3)} would override the [tank] silently: vary a [tank] "
                         f"value instead ({keys})")
    if m is None or path not in valid and not (m.group(1) == "excitation" and m.group(2) is None
                                                 and f"excitation[0].{m.group(3)}" in valid):
        hint = did_you_mean(path, valid)
        raise InputError(f"--vary: unknown PATH {path!r}{hint}; valid for scenario {scenario.name!r}: "
                         f"{', '.join(valid)}")
    table, index, name = m.group(1), m.group(2), m.group(3)
    if table == "params":
        return table, None, name, "integer" if name in _INTEGER_PARAMS else "number"
    if table == "tank":
        return table, None, name, "number"
    idx = int(index) if index is not None else 0
    term = [t for t in _terms(scenario) if not isinstance(t, NoExcitation)][idx]
    check = dict(_numeric_fields(term))[name]
    return table, idx, name, "integer" if check in ("count", "seed") else "number"


def canonical_path(scenario: Scenario, path: str) -> str:
    """The one spelling of the value a PATH names: ``excitation.omega`` of a one-entry excitation is
    ``excitation[0].omega`` (two spellings of one axis must not pass for two axes)."""
    table, idx, name, _check = resolve_path(scenario, path)
    return f"excitation[{idx}].{name}" if table == "excitation" else f"{table}.{name}"


def set_value(scenario: Scenario, path: str, value) -> Scenario:
    """``scenario`` with the value at PATH replaced (checked where the value is made)."""
    table, idx, name, check = resolve_path(scenario, path)
    if check == "integer":
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise InputError(f"--vary {path}: values must be integers, got {value!r}")
    try:
        if table == "params":
            return scenario.replace(params=scenario.params.replace(**{name: value}))
        if table == "tank":
            return with_tank_value(scenario, name, value)
        terms = list(_terms(scenario))
        live = [i for i, t in enumerate(terms) if not isinstance(t, NoExcitation)]
        k = live[idx]
        if isinstance(terms[k], Physical):
            terms[k] = dataclasses.replace(terms[k], profile=dataclasses.replace(terms[k].profile, **{name: value}))
        else:
            terms[k] = dataclasses.replace(terms[k], **{name: value})
        return scenario.replace(excitation=terms[0] if len(terms) == 1 else Sum(tuple(terms)))
    except ValueError as exc:
        raise InputError(f"--vary {path}={value!r}: {exc}") from None


# ---------------------------------------------------------------- ranges
@dataclass(frozen=True)
class Vary:
    """One varied PATH with its values (the grid as given)."""

    path: str
    values: tuple

    def __post_init__(self):
        if not self.values:
            raise InputError(f"--vary {self.path}: needs at least one value")
        if len(set(self.values)) != len(self.values):
            raise InputError(f"--vary {self.path}: a value is given twice: {list(self.values)!r}")


def _float(text: str, where: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise InputError(f"{where}: {text!r} is not a number") from None
    if not math.isfinite(v):
        raise InputError(f"{where}: {text!r} must be finite")
    return v


def parse_vary(text) -> Vary:
    """``PATH=START:STOP:STEP`` (STOP included when it lies on the grid) or ``PATH=v1,v2,...``."""
    if not isinstance(text, str) or "=" not in text:
        raise InputError(f"--vary must read PATH=START:STOP:STEP or PATH=v1,v2,..., got {text!r}")
    path, _, spec = text.partition("=")
    path, spec = path.strip(), spec.strip()
    where = f"--vary {text}"
    if not path or not spec:
        raise InputError(f"--vary must read PATH=START:STOP:STEP or PATH=v1,v2,..., got {text!r}")
    if ":" in spec:
        parts = spec.split(":")
        if len(parts) != 3:
            raise InputError(f"{where}: a range is START:STOP:STEP (three numbers), got {spec!r}")
        start, stop, step = (_float(p, where) for p in parts)
        if step == 0 or (stop - start) * step < 0:
            raise InputError(f"{where}: STEP must be nonzero and point from START to STOP, got {step!r}")
        span = (stop - start) / step  # inf when the range overflows (1e300:2e300:1e-10)
        if not span + 1 <= MAX_POINTS:
            shown = f"about {span + 1:.3g}" if math.isfinite(span) else "more than 1e308"
            raise InputError(f"{where}: {shown} values; at most {MAX_POINTS} are allowed")
        count = int(math.floor(span + 1e-9)) + 1
        # 12 significant digits: 1.6 + 3*0.05 is 1.75, not 1.7500000000000002
        values = tuple(float(f"{start + i * step:.12g}") for i in range(count))
    else:
        values = tuple(_float(p.strip(), where) for p in spec.split(","))
    return Vary(path, values)


def as_vary(item) -> Vary:
    if isinstance(item, Vary):
        return item
    if isinstance(item, str):
        return parse_vary(item)
    if isinstance(item, tuple) and len(item) == 2 and isinstance(item[0], str):
        values = item[1]
        if isinstance(values, str):
            return parse_vary(f"{item[0]}={values}")
        try:
            values = tuple(float(v) for v in values)
        except (TypeError, ValueError):
            raise InputError(f"`vary` {item[0]}: values must be numbers, got {values!r}") from None
        return Vary(item[0], values)
    raise InputError(f"`vary` entries must be 'PATH=START:STOP:STEP', 'PATH=v1,v2' or (PATH, values), got {item!r}")
