"""`simulate_shallow_water`: the liquid engine's door (registry name `shallow-water`).

It reads from the scenario only what the liquid, the tank and the rods are: the [tank] table
(rectangular: length a along the excitation, width W, height, fill depth h, density) and the rig's
M_empty = M - m_liquid, L, k, c and g. The pendulum of the tank (m, l, theta0) enters only to express
the result in the paper's coordinates, after the run:

* t_bar = t sqrt(g/l);  x2 = phi/theta0 (on a shake table phi = asin(X/L), the rods' angle that would
  put the tank at X);
* x1 = theta_eq/theta0 with m_liq x_cm = m l sin(theta_eq) (x_cm: the liquid's centre of mass from
  the tank's centre) and v1 from the liquid's relative momentum m_liq x_cm'.

An initial x1, v1 (the pendulum's state) becomes the liquid's first shallow-water mode, eta ~ -cos(pi
x/a) and u ~ sin(pi x/a), scaled to that centre of mass and momentum.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sloshval.core.errors import EngineError, InputError
from sloshval.engines.liquid.coupled import LiquidTank, Rods, ShakeTable, integrate
from sloshval.engines.liquid.record import LiquidRecord
from sloshval.inputs.excitation.base import physical_force
from sloshval.inputs.liquid import DEPTH_LIMIT, LiquidSettings
from sloshval.inputs.shake_table import table_motion
from sloshval.model.trajectory import Trajectory, output_grid

__all__ = ["simulate_shallow_water", "liquid_tank_of", "estimate_steps", "MAX_LIQUID_STEPS", "LiquidTankSpec",
           "LiquidState"]

#: the step budget of one run: at about 150 us per step at 400 cells (docs/liquid.md) some 8 minutes
MAX_LIQUID_STEPS = 3_000_000


@dataclass(frozen=True, eq=False)
class LiquidState:
    """Where a run ended: every cell's depth h and discharge h u (relative to the tank), and the rods' angle
    and rate: a later run on the same tank and grid may start from it (a stepped-sine sweep's next point)."""

    h: np.ndarray
    hu: np.ndarray
    phi: float
    phi_dot: float


class LiquidTankSpec:
    """The rectangular tank of a scenario's [tank] table, checked for the shallow-water engine."""

    def __init__(self, tank_summary: dict | None):
        if tank_summary is None:
            raise InputError("engine `shallow-water` needs a [tank] table (shape = \"rectangular\", length, width, "
                             "height, fill) with [rig]: it solves the liquid in a tank, not the pendulum's parameters")
        t = tank_summary["tables"]["tank"]
        model = tank_summary["model"]
        if t["shape"] != "rectangular":
            raise InputError("engine `shallow-water` solves a rectangular tank only (1-D shallow water along its "
                             f"length), got [tank] shape = {t['shape']!r}")
        self.length = float(t["length"])
        self.width = float(t["width"])
        self.height = float(t["height"])
        self.depth = float(model["fill_depth"])
        self.density = float(t.get("density", 1000.0))
        self.m_liquid = float(model["m_liquid"])
        ratio = self.depth / self.length
        if ratio > DEPTH_LIMIT:
            raise InputError(f"engine `shallow-water`: fill depth over tank length h/a = {ratio:.4g} is above its "
                             f"limit {DEPTH_LIMIT:g}: shallow water has no dispersion, and there its first sloshing "
                             f"period "
                             f"errs by more than 3.5 % against linear potential theory (docs/liquid.md)")


def liquid_tank_of(spec: LiquidTankSpec, settings: LiquidSettings, g: float) -> LiquidTank:
    return LiquidTank(spec.length, spec.width, spec.depth, spec.density, settings.cells, settings.riemann,
                      settings.limiter, g)


def estimate_steps(spec: LiquidTankSpec, settings: LiquidSettings, t_end_s: float, g: float) -> int:
    """Steps of a run of ``t_end_s`` seconds at rest-state wave speed sqrt(g h) (a lower bound: waves
    of finite height run faster)."""
    dx = spec.length / settings.cells
    return int(math.ceil(t_end_s * math.sqrt(g * spec.depth) / (settings.cfl * dx)))


def _initial_mode(tank: LiquidTank, target_x_cm: float, target_v_cm: float) -> None:
    """The liquid in its first shallow-water mode with the centre of mass and relative momentum asked."""
    shape = -np.cos(math.pi * tank.x / tank.length)  # eta of mode 1: up at the right wall for a positive shift
    h0 = tank.depth
    if target_x_cm != 0.0:
        per_unit = float(np.dot(shape, tank.xi) / (h0 * tank.cells))  # x_cm per unit amplitude (first order)
        amp = target_x_cm / per_unit
        h = h0 + amp * shape
        # the centre of mass is sum(h xi)/sum(h); sum(shape) = 0 keeps sum(h), so this is exact
        if np.min(h) <= 1e-3 * h0:
            raise InputError(f"[initial] x1 asks the liquid's centre of mass to move {target_x_cm:.4g} m: the first "
                             f"mode "
                             f"of that size bares the bed (amplitude {abs(amp):.4g} m >= depth {h0:g} m)")
        tank.state.q[0] = h
    if target_v_cm != 0.0:
        vshape = np.sin(math.pi * tank.x / tank.length)
        h = tank.state.q[0]
        tank.state.q[1] = h * vshape * (target_v_cm * np.sum(h) / float(np.dot(h, vshape)))


def simulate_shallow_water(physical, dim, tank_summary: dict | None, settings: LiquidSettings | None, x0, v0,
                           t_end: float, dt_out: float = 0.05, excitation=None,
                           initial_liquid: LiquidState | None = None) -> Trajectory:
    """Run the liquid engine. ``physical``/``dim``: the scenario's PhysicalParams and DimensionlessParams (the
    rig's M, L, k, c, g; the tank's pendulum only for the output's coordinates); ``tank_summary`` the scenario's
    ``tank`` (tables and model); ``settings`` the [liquid] table (None: defaults); x0, v0 in the paper's
    coordinates; ``excitation`` bound to the rig, or None. ``initial_liquid``: start from a `LiquidState` of an
    earlier run instead of x0, v0 (used when it has this run's cells and liquid mass; otherwise x0, v0 are used and
    ``meta["start"]`` says so). Returns a `Trajectory` with ``meta["liquid"]``, a `LiquidRecord`, and
    ``meta["final_state"]``, the `LiquidState` it ended in."""
    settings = LiquidSettings() if settings is None else settings
    spec = LiquidTankSpec(tank_summary)
    settings.check_tank(spec.length)
    g = physical.g
    ts = physical.time_scale  # sqrt(g/l) of the tank's pendulum: t_bar = ts t (output coordinates only)
    t_bar = output_grid(t_end, dt_out)
    t_s = t_bar / ts
    steps = estimate_steps(spec, settings, float(t_s[-1]), g)
    if steps > MAX_LIQUID_STEPS:
        raise InputError(f"engine `shallow-water`: {float(t_s[-1]):.4g} s at {settings.cells} cells needs about "
                         f"{steps:.3g} steps, above the budget of {MAX_LIQUID_STEPS:.3g} (some minutes): shorten "
                         f"[run] t_end or use fewer [liquid] cells")
    theta0, m, l, L = physical.theta0, physical.m, physical.l, physical.L
    x0 = (0.0, 0.0) if x0 is None else x0
    v0 = (0.0, 0.0) if v0 is None else v0
    m_liq = spec.m_liquid
    tank = liquid_tank_of(spec, settings, g)
    if settings.mounting == "rods":
        field = None
        if excitation is not None:
            def field(t, _e=excitation, _p=physical):
                return physical_force(_e, _p, t)
        mounting = Rods(M_empty=physical.M - m_liq, L=L, k=physical.k, c=physical.c, g=g, field=field)
        phi0, phi_dot0 = x0[1] * theta0, v0[1] * theta0 * ts
    else:
        resumed = initial_liquid is not None and initial_liquid.h.shape == (settings.cells,)
        if not resumed and (x0[1] != 0.0 or v0[1] != 0.0):
            raise InputError(f"the shake table prescribes the tank's motion: [initial] x2 and v2 must be 0, got "
                             f"x2 = {float(x0[1])!r}, v2 = {float(v0[1])!r}")
        motion = table_motion(excitation, physical, smooth=False)  # X' alone: a kink is a velocity jump, exact
        mounting = ShakeTable(motion.position, motion.velocity)
        phi0 = phi_dot0 = 0.0
    start = "paper coordinates"
    if initial_liquid is not None and initial_liquid.h.shape == (settings.cells,) and \
            abs(float(np.sum(initial_liquid.h)) * tank.dx * tank.rhoW - m_liq) <= 1e-9 * m_liq:
        tank.state.q[0] = initial_liquid.h
        tank.state.q[1] = initial_liquid.hu
        if settings.mounting == "rods":
            phi0, phi_dot0 = initial_liquid.phi, initial_liquid.phi_dot
        start = "liquid state"
    else:
        # the pendulum's initial angle and rate as the liquid's first mode (output coordinates, inverted)
        s1 = math.sin(x0[0] * theta0)
        _initial_mode(tank, m * l * s1 / m_liq, m * l * math.cos(x0[0] * theta0) * v0[0] * theta0 * ts / m_liq)
    samples = integrate(tank, mounting, t_s, phi0=phi0, phi_dot0=phi_dot0, cfl=settings.cfl,
                        coupling=settings.coupling, height=spec.height, probes=settings.probes,
                        max_steps=4 * max(steps, 1000))
    c = samples.columns
    sin_eq = m_liq * c["x_cm"] / (m * l)
    if np.max(np.abs(sin_eq)) >= 1.0:
        k = int(np.argmax(np.abs(sin_eq)))
        raise EngineError(f"shallow-water: at t = {c['t'][k]:.6g} s the liquid's centre of mass is "
                          f"{c['x_cm'][k]:.4g} m "
                          f"off centre, beyond what the tank's pendulum (m l = {m * l:.4g} kg m) can express: no "
                          f"equivalent angle")
    theta_eq = np.arcsin(sin_eq)
    theta_dot = m_liq * c["v_cm"] / (m * l * np.cos(theta_eq))
    if settings.mounting == "rods":
        phi, phi_dot = c["phi"], c["phi_dot"]
    else:
        ratio = c["X"] / L
        if np.max(np.abs(ratio)) >= 1.0:
            raise EngineError(f"shallow-water: the shake table moves the tank {np.max(np.abs(c['X'])):.4g} m, beyond "
                              f"the "
                              f"rods' length L = {L:g} m that expresses it as x2")
        phi = np.arcsin(ratio)
        phi_dot = c["X_dot"] / (L * np.cos(phi))
    x = np.column_stack([theta_eq / theta0, phi / theta0])
    v = np.column_stack([theta_dot / (theta0 * ts), phi_dot / (theta0 * ts)])
    record = LiquidRecord(
        columns=c, x=tank.x.copy(), surface=samples.surface, velocity=samples.velocity, probes=settings.probes,
        probe_elevation=samples.probes, depth=spec.depth,
        info={"mounting": settings.mounting, "length": spec.length, "width": spec.width, "height": spec.height,
              "depth": spec.depth, "m_liquid": m_liq, "settings": settings.as_dict(), "steps": samples.steps,
              "max_cfl": samples.max_cfl, "solver": "clawpack.pyclaw.ClawSolver1D"})
    meta = {"liquid": record, "steps": samples.steps, "cells": settings.cells, "riemann": settings.riemann,
            "limiter": settings.limiter, "coupling": settings.coupling, "cfl": settings.cfl,
            "max_cfl": samples.max_cfl, "mounting": settings.mounting, "start": start,
            "final_state": LiquidState(h=tank.state.q[0].copy(), hu=tank.state.q[1].copy(),
                                       phi=float(c["phi"][-1]), phi_dot=float(c["phi_dot"][-1]))}
    return Trajectory(t=t_bar, x=x, v=v, source="shallow-water", params=dim, physical=physical,
                      excitation=excitation, message=f"{samples.steps} steps, max Courant {samples.max_cfl:.3f}",
                      meta=meta)
