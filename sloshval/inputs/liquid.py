"""The ``[liquid]`` scenario table: the settings of the shallow-water engine (docs/liquid.md).

::

    [liquid]
    mounting = "rods"          # "rods" (the rig of [rig]) or "shake-table" (the excitation is the
                               # tank's displacement X(t) [m] at t [s], units = "physical")
    cells = 400                # finite volumes along the tank's length
    riemann = "roe"            # "roe" (Roe with entropy fix) or "hlle" (Harten-Lax-van Leer-Einfeldt)
    limiter = "mc"             # "mc", "vanleer", "superbee", "minmod" or "none" (unlimited Lax-Wendroff)
    cfl = 0.9                  # Courant number of each step, in (0, 1]
    coupling = "strang"        # "strang" (second order) or "godunov" (first order) splitting
    probes = [0.25, 0.5]       # m from the left wall: free-surface elevation recorded there

The numbers are checked here, where they are read; what they do is in
``sloshval.engines.liquid``. The defaults meet the liquid validation cases (``sloshval validate
--case liquid``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from sloshval.core.checks import refuse_unknown
from sloshval.core.errors import InputError

__all__ = ["LiquidSettings", "liquid_settings", "MOUNTINGS", "RIEMANN_SOLVERS", "LIMITERS", "COUPLINGS",
           "DEPTH_LIMIT", "MAX_CELLS"]

MOUNTINGS = ("rods", "shake-table")
#: name -> the PyClaw (clawpack.riemann) Fortran kernel it selects
RIEMANN_SOLVERS = {"roe": "shallow_roe_with_efix_1D", "hlle": "shallow_hlle_1D"}
LIMITERS = ("mc", "vanleer", "superbee", "minmod", "none")
COUPLINGS = ("strang", "godunov")
#: the largest fill depth over tank length h/a the engine accepts. Shallow water has no dispersion: its
#: first sloshing period is 2a/sqrt(g h), where linear potential theory gives 2 pi/sqrt(g k tanh(k h)),
#: k = pi/a. The ratio sqrt(tanh(kh)/kh) is 0.996 at h/a = 0.05, 0.984 at 0.1 and 0.965 at 0.15: above
#: 0.15 the shallow-water period errs by more than 3.5 % at small amplitude, and more in a bore.
DEPTH_LIMIT = 0.15
#: cells above this make a single run of minutes per simulated second (measured in docs/liquid.md)
MAX_CELLS = 20000


@dataclass(frozen=True)
class LiquidSettings:
    """The shallow-water engine's settings (one ``[liquid]`` table); every field checked on construction."""

    mounting: str = "rods"  #: "rods" or "shake-table"
    cells: int = 400  #: finite volumes along the tank's length
    riemann: str = "roe"  #: a key of RIEMANN_SOLVERS
    limiter: str = "mc"  #: one of LIMITERS
    cfl: float = 0.9  #: Courant number, (0, 1]
    coupling: str = "strang"  #: one of COUPLINGS
    probes: tuple[float, ...] = ()  #: [m] from the left wall, inside the tank

    def __post_init__(self):
        s = object.__setattr__
        for name, allowed in (("mounting", MOUNTINGS), ("riemann", tuple(RIEMANN_SOLVERS)), ("limiter", LIMITERS),
                              ("coupling", COUPLINGS)):
            value = getattr(self, name)
            if value not in allowed:
                raise InputError(f"[liquid] `{name}` must be one of {', '.join(map(repr, allowed))}, got {value!r}")
        cells = self.cells
        if isinstance(cells, bool) or not isinstance(cells, int) or not 4 <= cells <= MAX_CELLS:
            raise InputError(f"[liquid] `cells` must be a whole number in [4, {MAX_CELLS}] (finite volumes along the "
                             f"tank), got {cells!r}")
        cfl = self.cfl
        if isinstance(cfl, bool) or not isinstance(cfl, (int, float)) or not (math.isfinite(cfl) and 0 < cfl <= 1):
            raise InputError(f"[liquid] `cfl` must be a number in (0, 1] (the Courant number of each step), "
                             f"got {cfl!r}")
        s(self, "cfl", float(cfl))
        probes = self.probes
        if isinstance(probes, (str, bytes)) or not isinstance(probes, (list, tuple)):
            raise InputError(f"[liquid] `probes` must be a list of positions [m] from the left wall, got {probes!r}")
        out = []
        for p in probes:
            if isinstance(p, bool) or not isinstance(p, (int, float)) or not math.isfinite(p):
                raise InputError(f"[liquid] `probes` must hold finite numbers [m], got {p!r} in {list(probes)!r}")
            out.append(float(p))
        s(self, "probes", tuple(out))

    def check_tank(self, length: float) -> None:
        """Refuse a probe outside the tank of ``length`` [m] (the walls at 0 and ``length``)."""
        for p in self.probes:
            if not 0.0 <= p <= length:
                raise InputError(f"[liquid] probe at {p!r} m lies outside the tank: positions are measured from the "
                                 f"left wall and must lie in [0, {length:g}] m (the tank's length)")

    def as_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["probes"] = list(self.probes)
        return d

    def replace(self, **changes) -> LiquidSettings:
        return dataclasses.replace(self, **changes)


def liquid_settings(table) -> LiquidSettings:
    """The settings of a scenario's ``[liquid]`` table (a dict); unknown keys are refused by name."""
    if not isinstance(table, dict):
        raise InputError(f"[liquid] must be a table, got {table!r}")
    refuse_unknown("[liquid]", table, tuple(f.name for f in dataclasses.fields(LiquidSettings)))
    return LiquidSettings(**table)
