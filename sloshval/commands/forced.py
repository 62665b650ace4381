"""`sloshval forced`: forced responses, the STTT roots and the exact periodic orbit found from each.

W = --omega0 is the paper's Omega0 (Omega0^2 = 2/h0), not the drive frequency: it fixes the
first-order quarter period a = sqrt(2)/Omega0 and through it the forcing (lateral: f_x = p0
tau(t/a), period 4a; parametric: f_y = p0 cos(pi t/a), period 2a); the response period is 4a.
"""

from __future__ import annotations

from sloshval.commands import _common
from sloshval.core.errors import EngineError
from sloshval.inputs.excitation.paper import forcing_omega, forcing_period


def register(sub) -> None:
    p = sub.add_parser("forced", help="forced responses: STTT roots and exact periodic orbits with stability",
                       description="Every nontrivial real STTT root of the forced amplitude-frequency relation "
                                   "(lateral: eqs. 61-66; parametric: eqs. 52-60) at Omega0, each with the exact "
                                   "periodic response found from it (shooting) and its Floquet stability.")
    p.add_argument("--kind", required=True, choices=("lateral", "parametric"),
                   help="lateral saw-tooth f_x = p0 tau(t/a) or parametric f_y = p0 cos(pi t/a)")
    p.add_argument("--p0", type=float, required=True, help="forcing amplitude p0 (dimensionless)")
    p.add_argument("--omega0", type=float, required=True,
                   help="the paper's Omega0 (Omega0^2 = 2/h0), NOT the drive frequency: a = sqrt(2)/Omega0")
    _common.add_model_options(p)
    _common.add_json_option(p)
    p.set_defaults(func=run)


def run(args) -> int:
    # start-up: scipy loads only when this command runs (sloshval --help stays light)
    from sloshval.theory.orbits.forced import forced_orbit  # noqa: PLC0415  (defers scipy: sloshval.theory.orbits.forced loads it)
    from sloshval.theory.sttt.forced import forced_sttt  # noqa: PLC0415  (defers scipy: sloshval.theory.sttt.forced loads it)

    params = _common.params_from_args(args)
    sttt = forced_sttt(params, args.kind, args.p0, args.omega0)
    roots = []
    for r in sttt.roots:
        entry = r.as_dict()
        try:
            o = forced_orbit(params, args.kind, args.p0, args.omega0, guess=r)
            entry["exact"] = {"amplitude": o.amplitude.tolist(), "floquet": o.floquet.as_pairs(), "stable": o.stable,
                              "valid": True, "period": o.period, "method": o.method, "peak": o.peak.tolist(),
                              "floquet_margin": o.floquet.margin, "floquet_robust": o.floquet.robust,
                              "v0": o.v0.tolist(), "x0": o.x0.tolist()}
        except EngineError as exc:
            entry["exact"] = {"valid": False, "reason": str(exc)}
        roots.append(entry)
    obj = {"kind": args.kind, "p0": args.p0, "Omega0": args.omega0, "a": 2**0.5 / args.omega0,
           "forcing_period": forcing_period(args.kind, args.omega0),
           "forcing_omega": forcing_omega(args.kind, args.omega0),
           "response_period": 4 * 2**0.5 / args.omega0,
           "roots": roots,
           "sttt": {"valid": sttt.valid, "reason": sttt.reason, "note": sttt.note}}
    if args.kind == "parametric":
        obj["omega_p_sq"] = list(sttt.omega_p_sq)
        obj["p"] = sttt.p
    lines = [f"forced {args.kind}: p0={args.p0:g}, Omega0={args.omega0:g} (a = {obj['a']:.6g}), forcing period "
             f"{obj['forcing_period']:.6g}, response period {obj['response_period']:.6g}"]
    if args.kind == "parametric":
        lines.append(f"  omega_p^2 = {sttt.omega_p_sq[0]:.8g}, {sttt.omega_p_sq[1]:.8g}  (p = {sttt.p:.8g})")
    if sttt.note:
        lines.append(f"  note: {sttt.note}")
    if not roots:
        lines.append(f"  no STTT root: {sttt.reason}")
    for e in roots:
        ex = e["exact"]
        exact = (f"exact x(a) = [{ex['amplitude'][0]:.6g}, {ex['amplitude'][1]:.6g}] "
                 f"{'stable' if ex['stable'] else 'unstable'}" if ex["valid"] else f"exact: {ex['reason']}")
        lines.append(f"  A0 = [{e['A01']:.6g}, {e['A02']:.6g}]  x^ = [{e['amplitude'][0]:.6g}, {e['amplitude'][1]:.6g}]"
                     f"  {exact}")
    _common.emit(args, obj, "\n".join(lines))
    return 0
