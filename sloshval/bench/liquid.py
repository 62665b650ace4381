"""`sloshval bench liquid`: speed of the liquid engine against PyClaw's bare kernel on the same grid.

Two variants on the tank of ``models/scenarios/shallow-tank-rods.toml`` (a = 1 m, h = 0.05 m), both
from the liquid in its first mode (1 cm), both at Courant number 0.9:

* ``bare``: PyClaw's own driver, ``ClawSolver1D.evolve_to_time``, on the fixed tank: its kernel, wall
  conditions and step-size control, no coupling and no source term;
* ``coupled``: the engine's ``integrate`` on the rods (S H K S splitting, the tank's ODE, the wall
  impulse, the predicted kick), recording every output sample (0.02 s) as a run does.

Each is timed over ``span`` simulated seconds, interleaved (bare coupled bare coupled ...), ``repeats``
rounds; the figure is cells x steps per wall second, reported by min and median; the ratio is the
coupled engine's median throughput over the bare kernel's (target 0.75 or better). Also reported: the wall
time of a coupled run of 60 s at 400 cells (the issue's yardstick), measured once.
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np

from sloshval.core.errors import InputError

__all__ = ["bench_liquid", "liquid_text", "TARGET_RATIO"]

TARGET_RATIO = 0.75
_A, _W, _H, _RHO, _G = 1.0, 1.0, 0.05, 1000.0, 9.81
_M_EMPTY, _L = 50.0, 1.0
_K = 484.0 + (_M_EMPTY + _RHO * _A * _W * _H) * _G * _L


def _tank(cells: int):
    from sloshval.engines.liquid.coupled import LiquidTank  # noqa: PLC0415  (defers Clawpack: the bench loads it)

    tank = LiquidTank(_A, _W, _H, _RHO, cells, "roe", "mc", _G)
    tank.state.q[0] = _H + 0.01 * np.cos(math.pi * tank.x / _A)
    return tank


def _bare(cells: int, span: float) -> tuple[float, int]:
    tank = _tank(cells)
    solver = tank.solver
    solver.cfl_desired, solver.cfl_max = 0.9, 1.0
    solver.dt = 0.9 * tank.dx / tank.max_speed(_G)
    solver.max_steps = 10**9
    start = time.perf_counter()
    status = solver.evolve_to_time(tank.solution, span)
    wall = time.perf_counter() - start
    return wall, int(status["numsteps"])


def _coupled(cells: int, span: float) -> tuple[float, int]:
    from sloshval.engines.liquid.coupled import Rods, integrate  # noqa: PLC0415  (defers Clawpack)

    tank = _tank(cells)
    t_out = np.arange(0.0, span + 1e-9, 0.02)
    start = time.perf_counter()
    s = integrate(tank, Rods(_M_EMPTY, _L, _K, 0.0, _G), t_out, cfl=0.9)
    return time.perf_counter() - start, s.steps


def bench_liquid(cells: int = 400, span: float = 10.0, repeats: int = 5, log=None) -> dict:
    """Interleaved timings of the bare kernel and the coupled engine (module docstring)."""
    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
        raise InputError(f"`--repeats` must be an integer >= 1, got {repeats!r}")
    if isinstance(cells, bool) or not isinstance(cells, int) or not 10 <= cells <= 20000:
        raise InputError(f"`--cells` must be an integer in [10, 20000], got {cells!r}")
    if not (isinstance(span, (int, float)) and math.isfinite(span) and 0 < span <= 600):
        raise InputError(f"`span` must be in (0, 600] s, got {span!r}")
    variants = {"bare": _bare, "coupled": _coupled}
    for fn in variants.values():  # warm: imports, PyClaw's Fortran module, caches
        fn(cells, min(span, 1.0))
    rates = {k: [] for k in variants}
    steps = {}
    for r in range(repeats):
        for name, fn in variants.items():
            wall, n = fn(cells, span)
            rates[name].append(cells * n / wall)
            steps[name] = n
            if log is not None:
                log(f"bench liquid: round {r + 1}/{repeats} {name}: {n} steps in {wall:.3f} s")
    summary = {k: {"min": min(v), "median": statistics.median(v), "samples": v, "steps": steps[k]}
               for k, v in rates.items()}
    ratio = summary["coupled"]["median"] / summary["bare"]["median"]
    ratios = [c / b for c, b in zip(rates["coupled"], rates["bare"])]
    wall60, steps60 = _coupled(400, 60.0)
    return {"cells": cells, "span_s": span, "repeats": repeats, "cells_steps_per_s": summary,
            "ratio_median": ratio, "ratio_per_round": {"min": min(ratios), "median": statistics.median(ratios)},
            "target_ratio": TARGET_RATIO, "meets_target": ratio >= TARGET_RATIO,
            "wall_60s_400_cells_s": wall60, "steps_60s_400_cells": steps60}


def liquid_text(res: dict) -> str:
    s = res["cells_steps_per_s"]
    lines = [f"liquid engine, {res['cells']} cells, {res['span_s']:g} s simulated, {res['repeats']} interleaved rounds "
             "(cells x steps per wall second)",
             f"{'variant':<10} {'min':>12} {'median':>12} {'steps':>8}"]
    for name in ("bare", "coupled"):
        lines.append(f"{name:<10} {s[name]['min']:>12.4g} {s[name]['median']:>12.4g} {s[name]['steps']:>8d}")
    rr = res["ratio_per_round"]
    lines.append(f"coupled / bare: {res['ratio_median']:.3f} (medians; per round min {rr['min']:.3f}, median "
                 f"{rr['median']:.3f}); target {res['target_ratio']:g}: {'met' if res['meets_target'] else 'missed'}")
    lines.append(f"60 s simulated at 400 cells (coupled, rods): {res['wall_60s_400_cells_s']:.2f} s wall, "
                 f"{res['steps_60s_400_cells']} steps")
    return "\n".join(lines)
