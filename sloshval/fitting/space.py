"""The parameter space of a fit: the fitted names, their family (dimensionless or physical),
start, bounds, and the map from a parameter vector to the model's (params, x0, v0)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sloshval.core.errors import InputError
from sloshval.engines.registry import initial_state
from sloshval.fitting.spec import DIMENSIONLESS_NAMES, INITIAL_NAMES, PHYSICAL_NAMES
from sloshval.inputs.scenario import Scenario

__all__ = ["Space", "make_space"]


@dataclass(frozen=True)
class Space:
    """The fitted names, their family and the map from a vector to (params, x0, v0)."""

    scenario: Scenario
    names: tuple
    family: str  #: "dimensionless" or "physical"
    start: np.ndarray
    lo: np.ndarray
    hi: np.ndarray

    def build(self, values, n: int):
        vals = dict(zip(self.names, (float(v) for v in values)))
        sc = self.scenario
        x0, v0 = (np.array(a, float) for a in initial_state(sc))
        for j, key in enumerate(INITIAL_NAMES):
            if key in vals:
                (x0 if j < 2 else v0)[j % 2] = vals[key]
        model_vals = {k: v for k, v in vals.items() if k not in INITIAL_NAMES}
        if self.family == "physical":
            phys = sc.physical.replace(n=n, **model_vals)
            params = phys.to_dimensionless()
            # the physical initial angles stay what the scenario says while theta0 moves
            ratio = sc.params.theta0 / params.theta0
            x0, v0 = x0 * ratio, v0 * ratio
        else:
            params = sc.params.replace(n=n, **model_vals)
            if sc.tank is not None:
                # a tank's record starts from physical angles (the liquid engine read [initial] through the
                # tank's theta0): they stay while theta0 moves
                ratio = sc.params.theta0 / params.theta0
                x0, v0 = x0 * ratio, v0 * ratio
        return params, tuple(x0), tuple(v0)


def _family(names) -> str:
    phys = [n for n in names if n in PHYSICAL_NAMES and n not in DIMENSIONLESS_NAMES]
    dim = [n for n in names if n in DIMENSIONLESS_NAMES and n not in PHYSICAL_NAMES]
    if phys and dim:
        raise InputError(f"--fit mixes physical ({', '.join(phys)}) and dimensionless ({', '.join(dim)}) "
                         f"parameters; give names of one set")
    return "physical" if phys else "dimensionless"


def _value(scenario: Scenario, family: str, name: str) -> float:
    if name in INITIAL_NAMES:
        x0, v0 = initial_state(scenario)
        j = INITIAL_NAMES.index(name)
        return float((x0 if j < 2 else v0)[j % 2])
    src = scenario.physical if family == "physical" else scenario.params
    return float(getattr(src, name))


def _default_bounds(name: str, start: float, scenario: Scenario) -> tuple[float, float]:
    if name in INITIAL_NAMES:
        return start - max(2.0, 2 * abs(start)), start + max(2.0, 2 * abs(start))
    if name == "theta0":
        return start / 3.0, min(3.0 * start, 1.5)
    if name == "mu":
        return start / 3.0, min(1.0 - (1.0 - start) / 3.0, 3 * start)
    if name == "k":
        mlg = scenario.physical.M * scenario.physical.L * scenario.physical.g
        return mlg + (start - mlg) / 10.0, mlg + (start - mlg) * 10.0
    if start > 0:
        return start / 10.0, start * 10.0
    return 0.0, 1.0


def make_space(scenario, names, bounds, n_values) -> Space:
    family = _family(names)
    start = np.array([_value(scenario, family, k) for k in names])
    lo, hi = np.empty(len(names)), np.empty(len(names))
    for j, name in enumerate(names):
        lo[j], hi[j] = _default_bounds(name, start[j], scenario)
    for name, (blo, bhi) in bounds.items():
        if name not in names:
            raise InputError(f"--bounds {name}={blo:g}:{bhi:g}: {name!r} is not among the fitted parameters "
                             f"({', '.join(names)})")
        j = names.index(name)
        if not blo <= start[j] <= bhi:
            raise InputError(f"--bounds {name}={blo:g}:{bhi:g} excludes the start {name} = {float(start[j])!r} "
                             f"(from the scenario); widen the bounds or change the scenario's value")
        lo[j], hi[j] = blo, bhi
    space = Space(scenario, tuple(names), family, start, lo, hi)
    # every corner parameter of the box must be a valid model (positive, mu < 1, k > M L g ...)
    for j, name in enumerate(names):
        for edge in (lo[j], hi[j]):
            vals = start.copy()
            vals[j] = edge
            for n in n_values:
                try:
                    space.build(vals, n)
                except ValueError as exc:
                    raise InputError(f"bounds of {name} = [{lo[j]:g}, {hi[j]:g}] leave the model's domain at "
                                     f"{name} = {edge:g}: {exc}; give --bounds {name}=LO:HI inside it") from None
    return space
