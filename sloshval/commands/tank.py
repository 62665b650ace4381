"""`sloshval tank`: a tank's shape, size and fill level to the paper's pendulum (m, l, theta0)."""

from __future__ import annotations

import re

from sloshval.commands import _common
from sloshval.core.errors import InputError
from sloshval.tank.geometry import SHAPES, THETA0_APPROXIMATION, Tank, tank_model


def register(sub) -> None:
    p = sub.add_parser(
        "tank", help="the pendulum (m, l, theta0) of a tank's first lateral sloshing mode",
        description="The first lateral sloshing mode of linear potential theory as the paper's pendulum: liquid "
                    "mass, sloshing mass m, the rigidly moving rest, omega1, l = g/omega1^2 and theta0 (SI units). "
                    "Closed forms for rectangular and upright-cylinder tanks; finite elements for the horizontal "
                    f"cylinder's circular segment. theta0: {THETA0_APPROXIMATION}. Method: docs/tank.md.")
    p.add_argument("--shape", required=True, choices=SHAPES)
    p.add_argument("--length", type=float, help="[m] rectangular: along the excitation; horizontal cylinder: its axis")
    p.add_argument("--width", type=float, help="[m] rectangular: across the excitation")
    p.add_argument("--height", type=float, help="[m] rectangular, upright cylinder")
    p.add_argument("--radius", type=float, help="[m] cylinders")
    fill = p.add_mutually_exclusive_group(required=True)
    fill.add_argument("--fill-depth", type=float, help="[m] liquid depth")
    fill.add_argument("--fill-ratio", type=float, help="depth over the height (over the diameter for the "
                                                        "horizontal cylinder)")
    p.add_argument("--density", type=float, default=1000.0, help="[kg/m^3] of the liquid (default water, 1000)")
    p.add_argument("--g", type=float, default=9.81, help="[m/s^2] gravitational acceleration (default 9.81)")
    _common.add_json_option(p)
    p.set_defaults(func=run)


_FIELDS = re.compile(r"`(length|width|height|radius|fill_ratio|fill_depth|density|g)`")


def _as_options(exc: InputError) -> _common.CommandError:
    """The model's error, naming the options the user wrote (``--fill-ratio``), not the fields (``fill_ratio``)."""
    text = _FIELDS.sub(lambda m: "--" + m.group(1).replace("_", "-"), str(exc))
    field = None if exc.field is None else "--" + exc.field.replace("_", "-")
    return _common.CommandError(text, field=field, value=exc.value)


def run(args) -> int:
    error = None
    try:
        tank = Tank(shape=args.shape, length=args.length, width=args.width, height=args.height, radius=args.radius,
                    fill_ratio=args.fill_ratio, fill_depth=args.fill_depth, density=args.density)
        model = tank_model(tank, g=args.g)
    except InputError as exc:
        error = _as_options(exc)
    if error is not None:  # raised outside the handler: the option, not the field, is what --json names
        raise error
    obj = model.as_dict()
    lines = [
        f"{tank.shape} tank, fill ratio {tank.fill_ratio:.6g} (depth {tank.fill_depth:.6g} m), "
        f"density {tank.density:g} kg/m^3",
        f"  m_liquid = {model.m_liquid:.10g} kg",
        f"  m        = {model.m:.10g} kg   (sloshing mass, {model.m / model.m_liquid:.4f} of the liquid)",
        f"  m_rigid  = {model.m_rigid:.10g} kg   (moves rigidly with the tank)",
        f"  omega1   = {model.omega1:.10g} rad/s",
        f"  l        = {model.l:.10g} m   (g/omega1^2)",
        f"  theta0   = {model.theta0:.10g} rad" + ("" if model.theta0_usable else
                                                   "   (>= pi/2: no wall contact below pi/2 in this approximation)"),
        f"  theta0 from: {obj['theta0_approximation']}",
        f"  method: {model.method}",
    ]
    if model.details:
        lines.append("  " + ", ".join(f"{k} = {v:.6g}" for k, v in model.details.items()))
    _common.emit(args, obj, "\n".join(lines))
    return 0
