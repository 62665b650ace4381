"""`sloshval nnm`: free nonlinear normal modes, STTT series (orders 1 and 2) against the exact orbit."""

from __future__ import annotations

import math

import numpy as np

from sloshval.commands import _common
from sloshval.core.errors import EngineError

#: samples per exact period for the time-history errors
SAMPLES = 2000


def register(sub) -> None:
    p = sub.add_parser("nnm", help="free nonlinear normal modes: STTT orders 1-2 against the exact periodic orbit",
                       description="STTT solution of one branch at first and second order and the exact odd periodic "
                                   "orbit (shooting, Floquet multipliers). --detuning is Omega0^2 - omega_i^2 of the "
                                   "branch (the exact orbit is the one with x1(T/4) equal to the first-order x1hat); "
                                   "--amplitude is the pendulum amplitude x1hat each method is evaluated at.")
    p.add_argument("--branch", choices=("in", "out"), required=True, help="in-phase or out-of-phase family")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--detuning", type=float, help="Omega0^2 - omega_i^2 of the branch's linear mode")
    g.add_argument("--amplitude", type=float, help="pendulum amplitude x1hat (= x1 at T/4 for the exact orbit)")
    _common.add_model_options(p)
    _common.add_json_option(p)
    p.set_defaults(func=run)


def _errors(sol, orbit) -> dict:
    """period_rel and max |x_sttt - x_exact| per component over one exact period, at equal t_bar."""
    if not sol.valid:
        return {"valid": False, "reason": f"the STTT order {sol.order} has no solution here: {sol.reason}"}
    if orbit is None:
        return {"valid": False, "reason": "the exact orbit was not found"}
    dt = orbit.period / SAMPLES
    ex = orbit.trajectory(orbit.period, dt)
    st = sol.trajectory(orbit.period, dt)
    n = min(len(ex), len(st))
    return {"period_rel": (sol.period - orbit.period) / orbit.period,
            "max_abs": np.max(np.abs(st.x[:n] - ex.x[:n]), axis=0), "valid": True}


def compute(params, branch: str, detuning: float | None = None, amplitude: float | None = None) -> dict:
    # start-up: scipy loads only when this command runs (sloshval --help stays light)
    from sloshval.theory.orbits.periodic import free_orbit  # noqa: PLC0415  (defers scipy: sloshval.theory.orbits.periodic loads it)
    from sloshval.theory.sttt.free import free_sttt  # noqa: PLC0415  (defers scipy: sloshval.theory.sttt.free loads it)

    if params.delta1 != 0.0 or params.delta2 != 0.0:
        raise _common.CommandError(f"nnm is for the free undamped system: --delta1 and --delta2 must be 0, got "
                                   f"{params.delta1!r}, {params.delta2!r}")
    spec = {"detuning": detuning} if detuning is not None else {"amplitude": amplitude}
    s1 = free_sttt(params, branch, order=1, **spec)
    s2 = free_sttt(params, branch, order=2, **spec)
    target = amplitude if amplitude is not None else (float(s1.amplitude[0]) if s1.valid else math.nan)
    orbit, exact = None, {}
    if not math.isfinite(target):
        exact = {"valid": False, "reason": f"no amplitude to match: the first-order STTT has no solution ({s1.reason})"}
    else:
        try:
            orbit = free_orbit(params, branch, amplitude=target)
            exact = {"period": orbit.period, "amplitude": orbit.amplitude,
                     "floquet": [[float(z.real), float(z.imag)] for z in orbit.floquet], "stable": orbit.stable,
                     "margin": orbit.margin, "robust": orbit.robust, "valid": True}
        except EngineError as exc:
            exact = {"valid": False, "reason": str(exc)}
    return {
        "branch": branch, "params": params.as_dict(),
        "sttt": {"order1": s1.as_dict(), "order2": s2.as_dict()},
        "exact": exact,
        "error": {"order1": _errors(s1, orbit), "order2": _errors(s2, orbit)},
    }


def _fmt(v):
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, float):
        return f"{v:.10g}"
    return str(v)


def run(args) -> int:
    params = _common.params_from_args(args)
    obj = compute(params, args.branch, detuning=args.detuning, amplitude=args.amplitude)
    lines = [f"{args.branch}-phase nonlinear normal mode"]
    for key in ("order1", "order2"):
        e = obj["sttt"][key]
        lines.append(f"  STTT {key}: " + ", ".join(f"{k}={_fmt(v)}" for k, v in e.items()))
    lines.append("  exact: " + ", ".join(f"{k}={_fmt(v)}" for k, v in obj["exact"].items()))
    for key in ("order1", "order2"):
        lines.append(f"  error {key}: " + ", ".join(f"{k}={_fmt(v)}" for k, v in obj["error"][key].items()))
    _common.emit(args, obj, "\n".join(lines))
    return 0
