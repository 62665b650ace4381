"""Scenario files (TOML, schema in docs/design.md): parameters, scale, initial state, excitation, run settings.

::

    name = "lateral-sawtooth"
    description = "..."              # optional
    [params]                         # dimensionless (paper eqs. 12-13), or [physical] in SI
    beta = 1.0
    ...
    [scale]                          # optional: M [kg], L [m], g [m/s^2] (not with [physical])
    [initial]
    x = [0.0, 0.0]                   # x1, x2
    v = [0.1, 0.0]                   # dx/dt_bar
    orbit = { branch = "in", detuning = 0.001 }   # optional: a periodic orbit (for `sttt`)
    # forced: the excitation fixes Omega0; root = "largest" | "smallest" | index picks the
    # forced root; start = "sttt" (default) | "exact" is where the other engines start
    [excitation]                     # one table, or [[excitation]] entries that add up
    kind = "sawtooth"
    ...
    [run]
    t_end = 100.0
    dt_out = 0.05
    engines = ["mujoco", "scipy"]
    mujoco_timestep = 0.001          # s

A scenario file is data and runs no code: an ``[excitation]`` of kind ``python`` (which imports
its target) is refused, before anything is imported, unless the caller passes
``allow_python=True`` (the command line's ``--allow-python``).

Unknown keys are errors that name the key. Relative paths (``table.path``, a file
``python.target``) resolve against the scenario file's folder. The excitation is bound to
the rig (``Excitation.bind``) before the scenario is handed to engines, so engines only
ever call ``force(t_bar)``.
"""

from __future__ import annotations

import dataclasses
import os
import tomllib
from dataclasses import dataclass, field

from sloshval.core.checks import pair, positive, refuse_unknown
from sloshval.core.errors import InputError
from sloshval.core.options import ENGINE_NAMES, RUN_OPTION_DOCS, RunOptions, check_engine_name
from sloshval.core.textfile import MiB, read_text
from sloshval.inputs.excitation.base import Excitation, NoExcitation
from sloshval.inputs.excitation.kinds import as_excitation
from sloshval.inputs.excitation.spec import check_no_python, excitation_from_spec, parse_excitation
from sloshval.inputs.limits import check_samples
from sloshval.inputs.liquid import LiquidSettings, liquid_settings
from sloshval.inputs.orbit import OrbitSpec
from sloshval.model.params import DEFAULT_SCALE, DimensionlessParams, PhysicalParams, Scale
from sloshval.tank.geometry import tank_tables  # [tank] + [rig]: the pendulum from a tank's geometry (docs/tank.md)

__all__ = ["Scenario", "load_scenario", "read_scenario_toml", "scenario_from_dict", "ENGINE_NAMES", "RUN_OPTIONS"]

#: [run] options beside t_end, dt_out, engines (the fields of RunOptions): name -> doc
RUN_OPTIONS = RUN_OPTION_DOCS

#: a scenario is a few short tables (the shipped ones are under 2 KiB); a bigger file is a mistake
MAX_SCENARIO_BYTES = MiB

_TOP_KEYS = ("name", "description", "params", "physical", "scale", "tank", "rig", "liquid", "initial", "excitation",
             "run")
_PARAM_KEYS = tuple(f.name for f in dataclasses.fields(DimensionlessParams))
_PHYSICAL_KEYS = tuple(f.name for f in dataclasses.fields(PhysicalParams) if f.name not in ("J_rod", "J_bob"))
_SCALE_KEYS = ("M", "L", "g")
_INITIAL_KEYS = ("x", "v", "orbit")
_RUN_KEYS = ("t_end", "dt_out", "engines", *RUN_OPTIONS)


def _table(where: str, value) -> dict:
    if not isinstance(value, dict):
        raise InputError(f"{where} must be a table, got {value!r} ({type(value).__name__})")
    return value


@dataclass(frozen=True)
class Scenario:
    """One run of the model: what to simulate and how.

    ``x0``/``v0`` are the initial state in paper coordinates; ``orbit`` an optional periodic
    orbit spec (what the ``sttt`` engine needs). When only ``orbit`` is given, the initial
    state of the other engines is taken from the orbit (``sloshval.engines.registry.initial_state``). ``excitation``
    is bound to the rig already. ``options`` holds the [run] engine options (RUN_OPTIONS).
    """

    name: str
    params: DimensionlessParams
    scale: Scale = DEFAULT_SCALE
    x0: tuple[float, float] | None = (0.0, 0.0)
    v0: tuple[float, float] | None = (0.0, 0.0)
    orbit: OrbitSpec | None = None
    excitation: Excitation = field(default_factory=NoExcitation)
    t_end: float = 10.0
    dt_out: float = 0.05
    engines: tuple[str, ...] = ("scipy",)
    options: RunOptions = field(default_factory=RunOptions)
    description: str = ""
    path: str | None = None
    tank: dict | None = None  #: [tank] and [rig] as given and the model they give (sloshval.tank.geometry), or None
    liquid: LiquidSettings | None = None  #: the [liquid] table (the shallow-water engine's settings), or None

    def __post_init__(self):
        s = object.__setattr__
        if not isinstance(self.name, str) or not self.name.strip():
            raise InputError(f"`name` must be a non-empty string, got {self.name!r}")
        if not isinstance(self.params, DimensionlessParams):
            raise InputError(f"`params` must be a DimensionlessParams, got {type(self.params).__name__}")
        if not isinstance(self.scale, Scale):
            raise InputError(f"`scale` must be a Scale, got {type(self.scale).__name__}")
        if (self.x0 is None) != (self.v0 is None):
            raise InputError("`x0` and `v0` go together: give both or neither")
        if self.x0 is None and self.orbit is None:
            raise InputError("the initial state needs `x` and `v`, or an `orbit`")
        if self.x0 is not None:
            s(self, "x0", pair("[initial] x", self.x0))
            s(self, "v0", pair("[initial] v", self.v0))
        if self.orbit is not None:
            s(self, "orbit", OrbitSpec.coerce(self.orbit, "[initial] orbit"))
        s(self, "t_end", positive("[run] t_end", self.t_end))
        s(self, "dt_out", positive("[run] dt_out", self.dt_out))
        if self.dt_out > self.t_end:
            raise InputError(f"[run] dt_out must be <= t_end = {self.t_end!r}, got {self.dt_out!r}")
        check_samples(self.t_end, self.dt_out, "[run] ")
        engines = self.engines
        if isinstance(engines, str) or not isinstance(engines, (list, tuple)) or not engines:
            raise InputError(f"[run] engines must be a non-empty list of names ({', '.join(ENGINE_NAMES)}), "
                             f"got {engines!r}")
        for name in engines:
            check_engine_name(name)
        if len(set(engines)) != len(engines):
            raise InputError(f"[run] engines lists a name twice: {list(engines)!r}")
        s(self, "engines", tuple(engines))
        s(self, "options", RunOptions.from_mapping(self.options, "[run]"))
        if self.liquid is not None:
            if not isinstance(self.liquid, LiquidSettings):
                s(self, "liquid", liquid_settings(self.liquid))
            if self.tank is None:
                raise InputError("[liquid] goes with [tank]: the shallow-water engine solves the liquid of a tank")
            self.liquid.check_tank(self.tank["tables"]["tank"].get("length", float("inf")))
        exc = as_excitation(self.excitation).bind(self.physical)
        lo, hi = exc.span()
        if lo > 1e-12 or hi < self.t_end - 1e-9 * max(1.0, self.t_end):
            raise InputError(f"the excitation is defined on t_bar in [{lo!r}, {hi!r}] only; the run needs "
                             f"[0, {self.t_end!r}] (t_end)")
        s(self, "excitation", exc)

    @property
    def physical(self) -> PhysicalParams:
        """The rig in SI on this scenario's scale (paper limit: no rod or bob inertia)."""
        return self.params.to_physical(self.scale)

    @property
    def mujoco_timestep(self) -> float | None:
        return self.options.mujoco_timestep

    def option(self, name: str):
        return getattr(self.options, name)

    def replace(self, **changes) -> Scenario:
        return dataclasses.replace(self, **changes)

    def with_excitation(self, excitation, *, allow_python: bool = False) -> Scenario:
        """This scenario shaken by ``excitation`` (an Excitation, a one-line spec, or None); a spec
        naming a `python` excitation needs ``allow_python``."""
        if isinstance(excitation, str):
            base = os.path.dirname(self.path) if self.path else None
            excitation = parse_excitation(excitation, base_dir=base, allow_python=allow_python)
        return self.replace(excitation=as_excitation(excitation))

    def summary(self) -> dict:
        """Plain data describing the scenario (for JSON output and recordings)."""
        return {
            "name": self.name,
            "path": self.path,
            "params": self.params.as_dict(),
            "scale": dataclasses.asdict(self.scale),
            "x0": self.x0, "v0": self.v0, "orbit": None if self.orbit is None else self.orbit.as_dict(),
            "excitation": self.excitation.to_spec(),
            "t_end": self.t_end, "dt_out": self.dt_out, "engines": list(self.engines),
            "options": self.options.as_dict(),
            **({"tank": self.tank} if self.tank is not None else {}),
            **({"liquid": self.liquid.as_dict()} if self.liquid is not None else {}),
        }


def scenario_from_dict(data: dict, base_dir=None, where: str = "scenario", path: str | None = None, *,
                       allow_python: bool = False) -> Scenario:
    """A Scenario from the parsed TOML tables; ``where`` prefixes every error message. A `python`
    excitation is refused, before anything is imported, unless ``allow_python``."""
    try:
        return _from_dict(data, base_dir, path, allow_python)
    except ValueError as exc:
        raise InputError(f"{where}: {exc}") from None


def _from_dict(data: dict, base_dir, path, allow_python: bool) -> Scenario:
    data = _table("the scenario", data)
    if not allow_python and "excitation" in data:  # first: no other check of the file may come before it
        try:
            check_no_python(data["excitation"])
        except ValueError as exc:
            raise InputError(f"[excitation]: {exc}") from None
    refuse_unknown("top level", data, _TOP_KEYS)
    name = data.get("name")
    if name is None:
        raise InputError("`name` is missing (a short name for the scenario)")
    if not isinstance(name, str) or not name.strip():
        raise InputError(f"`name` must be a non-empty string, got {name!r}")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise InputError(f"`description` must be a string, got {description!r}")


    tank = tank_tables(data)
    if tank is not None:
        params, scale = tank.params, tank.scale
    elif "params" in data and "physical" in data:
        raise InputError("give [params] (dimensionless) or [physical] (SI), not both")
    elif "physical" in data:
        if "scale" in data:
            raise InputError("[scale] goes with [params] only: [physical] fixes M, L and g itself")
        table = _table("[physical]", data["physical"])
        refuse_unknown("[physical]", table, _PHYSICAL_KEYS)
        try:
            physical = PhysicalParams(**table)
        except ValueError as exc:
            raise InputError(f"[physical]: {exc}") from None
        params = physical.to_dimensionless()
        scale = physical.scale
    else:
        table = _table("[params]", data.get("params", {}))
        refuse_unknown("[params]", table, _PARAM_KEYS)
        try:
            params = DimensionlessParams(**table)
        except ValueError as exc:
            raise InputError(f"[params]: {exc}") from None
        scale_table = _table("[scale]", data.get("scale", {}))
        refuse_unknown("[scale]", scale_table, _SCALE_KEYS)
        try:
            scale = Scale(**scale_table)
        except ValueError as exc:
            raise InputError(f"[scale]: {exc}") from None

    initial = _table("[initial]", data.get("initial", {}))
    refuse_unknown("[initial]", initial, _INITIAL_KEYS)
    orbit = initial.get("orbit")
    if orbit is not None:
        orbit = OrbitSpec.coerce(orbit, "[initial] orbit")
    if orbit is not None and "start" in initial["orbit"] and ("x" in initial or "v" in initial):
        raise InputError("[initial]: orbit.start chooses the initial state; give it or `x` and `v`, not both")
    if orbit is not None and "x" not in initial and "v" not in initial:
        x0 = v0 = None
    else:
        x0 = pair("[initial] x", initial.get("x", [0.0, 0.0]))
        v0 = pair("[initial] v", initial.get("v", [0.0, 0.0]))

    if "excitation" in data:
        spec = data["excitation"]
        try:
            excitation = excitation_from_spec(spec, base_dir=base_dir, allow_python=allow_python)
        except ValueError as exc:
            raise InputError(f"[excitation]: {exc}") from None
    else:
        excitation = NoExcitation()

    run = _table("[run]", data.get("run", {}))
    refuse_unknown("[run]", run, _RUN_KEYS)
    if "t_end" not in run:
        raise InputError("[run] t_end is missing (the run's length in t_bar)")
    options = {k: v for k, v in run.items() if k in RUN_OPTIONS}
    return Scenario(
        name=name, params=params, scale=scale, x0=x0, v0=v0, orbit=orbit, excitation=excitation,
        t_end=run["t_end"], dt_out=run.get("dt_out", 0.05), engines=run.get("engines", ["scipy"]),
        options=options, description=description, path=path, tank=None if tank is None else tank.summary(),
        liquid=None if "liquid" not in data else liquid_settings(data["liquid"]),
    )


def read_scenario_toml(path) -> dict:
    """The tables of a scenario file, read by the bounded reader; an error names the file."""
    path = os.fspath(path)
    text = read_text(path, "scenario file", MAX_SCENARIO_BYTES)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML: {exc}") from None
    except RecursionError:  # tomllib recurses once per nested array or inline table
        raise InputError(f"{path}: not valid TOML: arrays or tables nested too deep") from None


def load_scenario(path, *, allow_python: bool = False) -> Scenario:
    """Read a scenario TOML file; every error names the file. A `python` excitation (it imports and
    runs its target) is refused unless ``allow_python``. A [fit] table is `sloshval fit`'s (its defaults and
    records, ``sloshval.fitting.spec.load_fit_scenario``) and is not read here."""
    path = os.fspath(path)
    data = read_scenario_toml(path)
    data.pop("fit", None)  # `sloshval fit`'s table, read and checked there (sloshval.fitting.spec): a run leaves it
    return scenario_from_dict(data, base_dir=os.path.dirname(os.path.abspath(path)), where=path,
                              path=path, allow_python=allow_python)
