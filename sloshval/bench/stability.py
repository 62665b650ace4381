"""`sloshval bench stability`: the stability edge of the explicit wall (a study, never a test).

The wall force b (theta/theta0)^(2n-1) is stiff: met at amplitude A (x1 = theta/theta0), its local
stiffness is dF/dtheta = b (2n - 1) A^(2n-2) / theta0, so on the pendulum (inertia I = m l^2 +
J_bob) its frequency is omega_wall = sqrt(b (2n - 1) A^(2n-2) / (I theta0)). MuJoCo never
differentiates a passive force injected by a callback or a plugin, so for every integrator the
wall stays explicit, and for semi-implicit Euler the linear bound on a spring of that
frequency is h omega_wall = 2. ``implicitfast`` differs from Euler only through the joint
damping and actuators MuJoCo knows of: on the wall alone it is Euler, step for step.

The study runs the wall-only oscillator of the engine (``simulate_wall_only``: the tree rig's
pendulum against the walls, gravity off, tank fixed; the Python callback or the native plugin
as the engine picks) from x1 = A at rest, at a timestep h, for ``STEPS`` steps (hundreds of
wall periods), and calls the run unstable when MuJoCo stops it (non-finite or huge
accelerations: ``EngineError``) or when |x1| ever exceeds ``BLOWUP`` A (a bounded run keeps
within a few per cent of A, well inside: the oscillator conserves a modified energy). The
steps are scanned upwards to the first unstable one, and the edge bisected between it and the
last stable one to ``REL_TOL`` (``stability_edge`` says why not a plain bisection); it is
reported beside the linear bound 2 / omega_wall and as their ratio.
"""

from __future__ import annotations

import math
import time
import warnings

import numpy as np

from sloshval.core.errors import EngineError
from sloshval.model.params import DEFAULT_SCALE, DimensionlessParams

__all__ = ["STEPS", "BLOWUP", "REL_TOL", "linear_bound", "is_stable", "stability_edge", "stability_table",
           "stability_text", "SCAN_START", "SCAN_GROWTH", "STUDY_NS", "STUDY_AMPLITUDES"]

#: steps of each trial run: at the edge a wall period is a few steps, so thousands of periods (2000
#: steps missed an instability that 20000 found, n = 6, A = 1.1, at 0.64 of the linear bound)
STEPS = 20000
#: |x1| beyond this many times the start amplitude is a blow-up (a stable run stays near A)
BLOWUP = 3.0
#: the bisection stops when the bracket [stable, unstable] is narrower than this, relative
REL_TOL = 0.005
#: the upward scan: from this fraction of the linear bound, in steps of this ratio
SCAN_START = 0.3
SCAN_GROWTH = 1.03
#: the table of the docs: wall exponents and start amplitudes
STUDY_NS = (2, 4, 6, 12)
STUDY_AMPLITUDES = (1.0, 1.1, 1.3)


def _pendulum_inertia(physical) -> float:
    from sloshval.engines.mujoco.model import DEFAULT_BOB_INERTIA  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.model loads it)

    j_bob = physical.J_bob if physical.J_bob > 0 else DEFAULT_BOB_INERTIA
    return physical.m * physical.l ** 2 + j_bob


def linear_bound(params: DimensionlessParams, amplitude: float, scale=DEFAULT_SCALE) -> float:
    """2 / omega_wall [s]: semi-implicit Euler's stability bound on a linear spring of the wall's
    local stiffness at x1 = amplitude."""
    P = params.to_physical(scale)
    k = P.b * (2 * P.n - 1) * amplitude ** (2 * P.n - 2) / P.theta0
    return 2.0 / math.sqrt(k / _pendulum_inertia(P))


def is_stable(params: DimensionlessParams, amplitude: float, timestep: float, integrator: str,
              scale=DEFAULT_SCALE, steps: int = STEPS) -> tuple[bool, float]:
    """(stable, max |x1| / amplitude) of a wall-only run from x1 = amplitude at rest at this timestep:
    one output sample per step, so the timestep is the one asked (it divides the output interval)."""
    from sloshval.engines.mujoco.engine import simulate_wall_only  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.engine loads it)

    P = params.to_physical(scale)
    dt_out = timestep * P.time_scale  # t_bar per step: one sample per step
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            tr = simulate_wall_only(params, amplitude, steps * dt_out, dt_out=dt_out, timestep=timestep, scale=scale,
                                    tol=None, integrator=integrator)
    except EngineError:
        return False, math.inf
    peak = float(np.max(np.abs(tr.x[:, 0]))) / amplitude
    return bool(np.isfinite(peak) and peak <= BLOWUP), peak


def stability_edge(params: DimensionlessParams, amplitude: float, integrator: str, scale=DEFAULT_SCALE) -> dict:
    """The largest stable timestep below which every step tried is stable, beside the linear bound.

    Above the first unstable step the nonlinear wall has islands of stability (measured, n = 6,
    A = 1.1: unstable from 0.64 of the linear bound, stable again at 0.665 and 0.672 over 20000
    steps), so a bisection over [small, large] can land on an island: the steps are scanned
    upwards in ratios of ``SCAN_GROWTH`` from ``SCAN_START`` of the bound to the first unstable
    one, and the edge bisected between it and the last stable one."""
    bound = linear_bound(params, amplitude, scale)
    lo, runs = SCAN_START * bound, 1
    while not is_stable(params, amplitude, lo, integrator, scale)[0]:
        lo, runs = lo / 2, runs + 1
        if lo < 1e-4 * bound:
            raise RuntimeError(f"no stable timestep found down to {lo:.3g} s (n {params.n}, A {amplitude})")
    while is_stable(params, amplitude, lo * SCAN_GROWTH, integrator, scale)[0]:
        lo, runs = lo * SCAN_GROWTH, runs + 1
        if lo > 1e2 * bound:
            raise RuntimeError(f"no unstable timestep found up to {lo:.3g} s (n {params.n}, A {amplitude})")
    hi = lo * SCAN_GROWTH
    runs += 1
    while hi - lo > REL_TOL * lo:
        mid = 0.5 * (lo + hi)
        if is_stable(params, amplitude, mid, integrator, scale)[0]:
            lo = mid
        else:
            hi = mid
        runs += 1
    return {"n": int(params.n), "amplitude": float(amplitude), "integrator": integrator, "edge": lo,
            "unstable": hi, "linear_bound": bound, "ratio": lo / bound, "runs": runs}


def stability_table(params: DimensionlessParams | None = None, ns=STUDY_NS, amplitudes=STUDY_AMPLITUDES,
                    integrators=("Euler", "implicitfast"), scale=DEFAULT_SCALE) -> dict:
    """The edge for each n, amplitude and integrator (``params``: the paper's default set but n)."""
    base = params if params is not None else DimensionlessParams()
    start = time.perf_counter()
    rows = []
    for n in ns:
        for a in amplitudes:
            for integ in integrators:
                rows.append(stability_edge(base.replace(n=int(n)), float(a), integ, scale))
    return {"params": base.as_dict(), "scale": {"M": scale.M, "L": scale.L, "g": scale.g}, "steps": STEPS,
            "blowup": BLOWUP, "rel_tol": REL_TOL, "rows": rows, "wall_s": time.perf_counter() - start}


def stability_text(res: dict) -> str:
    lines = [f"stability edge of the explicit wall (wall-only run from x1 = A at rest, {res['steps']} steps; "
             f"unstable: MuJoCo stops it or |x1| > {res['blowup']:g} A; bisection to {res['rel_tol']:.1%})",
             f"{'n':>3}{'A':>6}{'integrator':>14}{'edge ms':>11}{'2/omega ms':>12}{'ratio':>8}"]
    for r in res["rows"]:
        lines.append(f"{r['n']:>3}{r['amplitude']:>6.2f}{r['integrator']:>14}{r['edge'] * 1e3:>11.4g}"
                     f"{r['linear_bound'] * 1e3:>12.4g}{r['ratio']:>8.3f}")
    lines.append(f"{res['wall_s']:.1f} s")
    return "\n".join(lines)
