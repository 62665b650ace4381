"""The inputs of a fit: the names that can be fitted, the engines that can fit, the [fit] table
of a scenario file (``FitSpec``, ``load_fit_scenario``; its ``records`` list: several records, each
under its own excitation, fitted jointly) and the parsing of ``--fit``, ``--bounds`` and ``--n-range``."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

from sloshval.core.checks import did_you_mean, show
from sloshval.core.errors import InputError
from sloshval.core.options import MAX_RTOL
from sloshval.inputs.excitation.spec import excitation_from_spec, parse_excitation
from sloshval.inputs.limits import MAX_FIT_ITER, MAX_FIT_STARTS, check_size
from sloshval.inputs.scenario import Scenario, read_scenario_toml, scenario_from_dict

__all__ = ["FitSpec", "load_fit_scenario", "check_fit_values", "fit_records", "MIN_FIT_RTOL", "FIT_ENGINES",
           "DIMENSIONLESS_NAMES", "PHYSICAL_NAMES", "INITIAL_NAMES",
           "check_names", "parse_bounds", "parse_n_range", "pair_bounds"]

DIMENSIONLESS_NAMES = ("beta", "delta1", "delta2", "theta0", "nu", "lam", "mu")
PHYSICAL_NAMES = ("b", "c", "d", "k", "theta0")
INITIAL_NAMES = ("x1_0", "x2_0", "v1_0", "v2_0")
FIT_ENGINES = ("scipy", "scipy-eq14", "mujoco-tree", "mujoco")
_FIT_KEYS = ("fit", "bounds", "starts", "seed", "n_range", "units", "engine", "rtol", "max_iter", "fit_initial",
             "signals", "records")
#: the keys of one entry of [fit] records
_RECORD_KEYS = ("data", "excitation")


#: the tightest rtol a fit may ask: scipy's solve_ivp raises any rtol below 100 machine epsilons (2.2e-14) to
#: that, with a warning, so a tighter one would not be the tolerance used
MIN_FIT_RTOL = 1e-13


def check_fit_values(prefix: str = "--", **values) -> dict:
    """The sizes and tolerances of a fit checked (``starts``, ``seed``, ``rtol``, ``max_iter``, those given):
    one InputError naming the field (``prefix`` + name: ``--starts`` or ``path: [fit] starts``)."""
    out = {}
    for name, value in values.items():
        field_ = f"{prefix}{name.replace('_', '-') if prefix == '--' else name}"
        if name == "starts":
            out[name] = check_size(field_, value, MAX_FIT_STARTS, why="each start is a whole fit")
        elif name == "max_iter":
            # max_iter = 0 would report the start as the estimate, "identified" or not: one at least
            out[name] = check_size(field_, value, MAX_FIT_ITER, minimum=1, why="iterations of one fit")
        elif name == "seed":
            out[name] = check_size(field_, value, 2**63 - 1, minimum=0, why="a seed of numpy's generator")
        elif name == "rtol":
            ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
            if not ok or not MIN_FIT_RTOL <= value <= MAX_RTOL:
                raise InputError(f"{field_} must be a number in [{MIN_FIT_RTOL:g}, {MAX_RTOL:g}] (scipy does not "
                                 f"integrate tighter than 100 machine epsilons; looser steps do not follow the wall), "
                                 f"got {show(value)}", field_, value)
            out[name] = float(value)
    return out


@dataclass(frozen=True)
class FitSpec:
    """The [fit] table of a scenario file: defaults that the command line overrides."""

    fit: tuple = ()
    bounds: dict = field(default_factory=dict)
    starts: int = 3
    seed: int = 0
    n_range: tuple | None = None
    units: str = "dimensionless"
    engine: str = "scipy"
    rtol: float = 1e-8
    max_iter: int = 40
    fit_initial: bool = False
    #: the signals taken from a liquid engine's record (sloshval.fitting.liquid); None: its mounting's default
    signals: tuple | None = None
    #: the records fitted jointly when no record is given (``[fit] records``): (path, Excitation or None), the
    #: path resolved against the scenario file's folder, None: the scenario's own excitation
    records: tuple = ()


def load_fit_scenario(path, *, allow_python: bool = False) -> tuple[Scenario, FitSpec]:
    """A scenario file with an optional [fit] table (keys ``_FIT_KEYS``); the rest is an ordinary
    scenario (``sloshval.inputs.scenario``), read by the same bounded reader, and a `python`
    excitation in it needs ``allow_python``."""
    path = os.fspath(path)
    data = read_scenario_toml(path)
    table = data.pop("fit", {})
    if not isinstance(table, dict):
        raise InputError(f"{path}: [fit] must be a table, got {table!r}")
    for key in table:
        if key not in _FIT_KEYS:
            raise InputError(f"{path}: [fit]: unknown key `{key}`; allowed: {', '.join(_FIT_KEYS)}")
    scenario = scenario_from_dict(data, base_dir=os.path.dirname(os.path.abspath(path)), where=path, path=path,
                                  allow_python=allow_python)
    kw = dict(table)
    if "fit" in kw:
        names = kw["fit"]
        if isinstance(names, str):
            names = [s.strip() for s in names.split(",") if s.strip()]
        kw["fit"] = tuple(names)
    if "signals" in kw:
        sig = kw["signals"]
        kw["signals"] = tuple(s.strip() for s in sig.split(",") if s.strip()) if isinstance(sig, str) else tuple(sig)
    if "bounds" in kw:
        b = kw["bounds"]
        if not isinstance(b, dict):
            raise InputError(f"{path}: [fit] bounds must be a table NAME = [LO, HI], got {b!r}")
        kw["bounds"] = {k: pair_bounds(f"{path}: [fit] bounds.{k}", v) for k, v in b.items()}
    if "n_range" in kw:
        kw["n_range"] = parse_n_range(kw["n_range"], f"{path}: [fit] n_range")
    if "records" in kw:
        kw["records"] = fit_records(kw["records"], path, allow_python=allow_python)
    kw.update(check_fit_values(f"{path}: [fit] ", **{k: kw[k] for k in ("starts", "seed", "rtol", "max_iter")
                                                     if k in kw}))
    try:
        return scenario, FitSpec(**kw)
    except TypeError as exc:
        raise InputError(f"{path}: [fit]: {exc}") from None


def fit_records(value, path: str, *, allow_python: bool = False) -> tuple:
    """``[fit] records = [{data = "FILE", excitation = "SPEC"}, ...]`` of the scenario file ``path`` checked:
    ((file, Excitation or None), ...). FILE is relative to the scenario file's folder (as a ``table``
    excitation's path is); SPEC is the one-line spec of ``sloshval run --excitation`` (or a table like
    [excitation]), read against the same folder; without it the record was made under the scenario's own
    [excitation]. Each refusal names the entry's key."""
    where = f"{path}: [fit] records"
    if not isinstance(value, list) or not value:
        raise InputError(f"{where} must be a non-empty list of tables {{data = \"FILE\", excitation = \"SPEC\"}}, "
                         f"got {show(value)}", "[fit] records", value)
    base = os.path.dirname(os.path.abspath(path))
    out = []
    for k, entry in enumerate(value):
        at = f"{where}[{k}]"
        if not isinstance(entry, dict):
            raise InputError(f"{at} must be a table {{data = \"FILE\", excitation = \"SPEC\"}}, got {show(entry)}",
                             f"[fit] records[{k}]", entry)
        for key in entry:
            if key not in _RECORD_KEYS:
                raise InputError(f"{at}: unknown key `{key}`; allowed: {', '.join(_RECORD_KEYS)}",
                                 f"[fit] records[{k}].{key}", entry[key])
        data = entry.get("data")
        if not isinstance(data, str) or not data.strip():
            raise InputError(f"{at}.data must be the record's file (a path relative to the scenario file's folder), "
                             f"got {show(data)}", f"[fit] records[{k}].data", data)
        # beside the scenario file, as the scenario's path is given (relative to the working folder when it is)
        file = data if os.path.isabs(data) else os.path.normpath(os.path.join(os.path.dirname(path), data))
        if not os.path.isfile(file):
            raise InputError(f"{at}.data = {data!r}: no such file ({file}; a relative path is read from the "
                             f"scenario file's folder)", f"[fit] records[{k}].data", data)
        spec = entry.get("excitation")
        excitation = None
        if spec is not None:
            try:
                if isinstance(spec, str):
                    excitation = parse_excitation(spec, base_dir=base, allow_python=allow_python)
                elif isinstance(spec, dict):
                    excitation = excitation_from_spec(spec, base_dir=base, allow_python=allow_python)
                else:
                    raise InputError(f"must be a one-line excitation spec (as `sloshval run --excitation` takes) or "
                                     f"a table, got {show(spec)}")
            except InputError as exc:
                raise InputError(f"{at}.excitation: {exc}", f"[fit] records[{k}].excitation", spec) from None
        out.append((file, excitation))
    return tuple(out)


def pair_bounds(where, value) -> tuple[float, float]:
    if (not isinstance(value, (list, tuple)) or len(value) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)):
        raise InputError(f"{where} must be two finite numbers [LO, HI], got {value!r}")
    lo, hi = float(value[0]), float(value[1])
    if not lo < hi:
        raise InputError(f"{where} must have LO < HI, got [{lo!r}, {hi!r}]")
    return lo, hi


def parse_n_range(value, where) -> tuple[int, int]:
    if isinstance(value, str):
        parts = value.split(":")
        try:
            value = [int(p) for p in parts]
        except ValueError:
            raise InputError(f"{where} must be LO:HI (integers >= 1), got {value!r}") from None
    if (not isinstance(value, (list, tuple)) or len(value) != 2
            or not all(isinstance(v, int) and not isinstance(v, bool) for v in value)
            or not 1 <= value[0] <= value[1] <= 30):
        raise InputError(f"{where} must be LO:HI with 1 <= LO <= HI <= 30, got {value!r}")
    return int(value[0]), int(value[1])

def check_names(names, fit_initial: bool) -> tuple[tuple, bool]:
    if isinstance(names, str):
        names = [s.strip() for s in names.split(",") if s.strip()]
    names = list(names)
    if not names:
        raise InputError("--fit needs at least one parameter name")
    allowed = ("n", *DIMENSIONLESS_NAMES, *[p for p in PHYSICAL_NAMES if p not in DIMENSIONLESS_NAMES],
               *INITIAL_NAMES)
    for name in names:
        if name not in allowed:
            hint = did_you_mean(name, allowed)
            raise InputError(f"--fit: {name!r} is not a parameter that can be fitted{hint}; allowed: "
                             f"{', '.join(allowed)} (n is profiled over --n-range)")
        if names.count(name) > 1:
            raise InputError(f"--fit: {name!r} is given twice")
    profile_n = "n" in names
    names = [n for n in names if n != "n"]
    if fit_initial:
        names += [k for k in INITIAL_NAMES if k not in names]
    if not names and not profile_n:
        raise InputError("--fit needs at least one parameter name")
    if not names:  # the profile fits the others at each n: with none there is no fit, no interval, no verdict
        raise InputError("--fit n alone: n is profiled, each n of --n-range fitted with the continuous parameters "
                         "named beside it, and none is; name at least one more (as in --fit beta,n or --fit "
                         "delta1,n)", "--fit", "n")
    return tuple(names), profile_n

def parse_bounds(bounds) -> dict:
    """{name: (lo, hi)} from a dict or from 'NAME=LO:HI' strings."""
    out = {}
    if isinstance(bounds, dict):
        for k, v in bounds.items():
            out[k] = pair_bounds(f"--bounds {k}", v)
        return out
    for item in bounds or ():
        if "=" not in item or ":" not in item.split("=", 1)[1]:
            raise InputError(f"--bounds must be NAME=LO:HI, got {item!r}")
        name, rng = item.split("=", 1)
        lo, hi = rng.split(":", 1)
        try:
            out[name.strip()] = pair_bounds(f"--bounds {item}", [float(lo), float(hi)])
        except ValueError as exc:
            if "must" in str(exc):
                raise
            raise InputError(f"--bounds {item!r}: LO and HI must be numbers") from None
    return out

