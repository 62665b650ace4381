"""The tank's sloshing solver (sloshval.tank.fem) against closed forms, a published value and its limits."""

from __future__ import annotations

import math

import numpy as np

from sloshval.tank.fem import first_lateral_mode, rectangle_mesh, rectangle_mode, segment_mesh, segment_mode
from sloshval.validation.cases import Case, Measurement, register

#: lowest antisymmetric sloshing eigenvalue omega^2 R/g of a half-full horizontal circular cylinder
#: (2-D), as published to five significant figures: McIver (1989), J. Fluid Mech. 201, 243-257, and
#: Evans & Linton (1993), Q. J. Mech. Appl. Math. 46, 71-87 (the semicircular cross-section)
HALF_FULL_PUBLISHED = 1.3557

# the rectangle of the closed-form checks: width a = 2, depth h = 1 (h/a = 0.5, neither shallow nor deep)
_A, _H = 2.0, 1.0
_K = math.pi / _A
_KAPPA_RECT = _K * math.tanh(_K * _H)  # omega1^2/g
_MASS_RECT = 8.0 * _A * _A * math.tanh(_K * _H) / math.pi**3  # m1/rho per unit length


def _segment_kappa(fill: float, n: int) -> tuple[float, int]:
    half_width = math.sin(math.acos(1.0 - 2.0 * fill))
    mode = first_lateral_mode(segment_mesh(fill, min(2.0 * fill, half_width) / n))
    return mode.kappa, mode.nodes


#: the finite elements' error against their mesh size
_ORDER_AXES = ("mesh size h (h/R, or h/H for the rectangle)", "relative error of kappa", "loglog")


def _fit_order(h, err) -> float:
    return float(np.polyfit(np.log(h), np.log(err), 1)[0])


def _rectangle_order(quick: bool) -> Measurement:
    ns = (4, 8, 16, 32)
    modes = [first_lateral_mode(rectangle_mesh(_A, _H, n)) for n in ns]
    h = np.array([_H / n for n in ns])
    err = np.array([abs(m.kappa - _KAPPA_RECT) / _KAPPA_RECT for m in modes])
    order = _fit_order(h, err)
    return Measurement(measured=order, expected=2.0, error=abs(order - 2.0),
                       details={"h": h.tolist(), "kappa": [m.kappa for m in modes], "closed_form": _KAPPA_RECT,
                                "rel_error": err.tolist(), "nodes": [m.nodes for m in modes]},
                       curves={"kappa_error_vs_h": (h, err)}, axes=_ORDER_AXES)


register(Case(
    id="tank.fem.rectangle.order", figure="tank: rectangle closed form",
    title="sloshing FEM on a rectangle: convergence order of omega1^2 against (g pi/a) tanh(pi h/a)",
    engines=("tank-fem", "analytic"),
    quantity="fitted slope of log |kappa_h - kappa|/kappa against log h, h = depth/4 ... depth/32, a = 2, h = 1",
    tolerance=0.05,
    reason="P1 eigenvalue error is O(h^2) for the smooth mode cos/cosh of a rectangle, and the structured meshes "
           "are nested, so the slope is within a few hundredths of 2 (the next term is O(h^4))",
    run=_rectangle_order, quick=True,
))


def _rectangle_values(quick: bool) -> Measurement:
    res = rectangle_mode(_A, _H, n=16)
    e_kappa = abs(res.kappa - _KAPPA_RECT) / _KAPPA_RECT
    e_mass = abs(res.mass_per_rho - _MASS_RECT) / _MASS_RECT
    return Measurement(measured=[res.kappa, res.mass_per_rho], expected=[_KAPPA_RECT, _MASS_RECT],
                       error=max(e_kappa, e_mass),
                       details={"kappa_rel_error": e_kappa, "mass_rel_error": e_mass,
                                "fine_mesh_kappa_rel_error": abs(res.fine.kappa - _KAPPA_RECT) / _KAPPA_RECT,
                                "nodes_fine": res.nodes})


register(Case(
    id="tank.fem.rectangle.closed-form", figure="tank: rectangle closed form",
    title="sloshing FEM on a rectangle: omega1^2 and the sloshing mass against the closed forms",
    engines=("tank-fem", "analytic"),
    quantity="max relative error of kappa = omega1^2/g and of m1/rho (Richardson from h = depth/16, depth/32) "
             "against (pi/a) tanh(pi h/a) and 8 a^2 tanh(pi h/a)/pi^3",
    tolerance=1e-6,
    reason="the fine mesh alone is off by 5e-4 (O(h^2)); on these nested meshes Richardson extrapolation with the "
           "measured order 2 removes that term, leaving the O(h^4) remainder (measured 2e-8)",
    run=_rectangle_values, quick=True,
))


def _half_full(quick: bool) -> Measurement:
    res = segment_mode(0.5, n=16)
    err = abs(res.kappa - HALF_FULL_PUBLISHED) / HALF_FULL_PUBLISHED
    return Measurement(measured=res.kappa, expected=HALF_FULL_PUBLISHED, error=err,
                       details={"fine_mesh_kappa": res.fine.kappa, "coarse_mesh_kappa": res.coarse.kappa,
                                "extrapolation_error_estimate": res.kappa_error, "nodes_fine": res.nodes,
                                "sloshing_mass_over_liquid": res.mass_per_rho / (math.pi / 2.0)})


register(Case(
    id="tank.fem.half-full-cylinder.published", figure="tank: McIver 1989",
    title="horizontal cylinder, half full: omega1^2 R/g against the published 1.3557",
    engines=("tank-fem", "published"),
    quantity="relative difference of kappa R (Richardson from h = R/16, R/32; the default of `sloshval tank`) "
             "from 1.3557 (McIver 1989; Evans & Linton 1993)",
    tolerance=1e-4,
    reason="the published value has five significant figures (rounding up to 3.7e-5 relative); the extrapolated "
           "FEM value is within ~3e-5 of the one from meshes four times finer",
    run=_half_full, quick=True,
))


def _half_full_order(quick: bool) -> Measurement:
    ns = (4, 8, 16, 32)
    vals = [_segment_kappa(0.5, n) for n in ns]
    h = np.array([1.0 / n for n in ns])
    err = np.array([abs(k - HALF_FULL_PUBLISHED) / HALF_FULL_PUBLISHED for k, _ in vals])
    order = _fit_order(h, err)
    return Measurement(measured=order, expected=2.0, error=abs(order - 2.0),
                       details={"h_over_R": h.tolist(), "kappa_R": [k for k, _ in vals], "rel_error": err.tolist(),
                                "nodes": [n for _, n in vals]},
                       curves={"kappa_error_vs_h": (h, err)}, axes=_ORDER_AXES)


register(Case(
    id="tank.fem.half-full-cylinder.order", figure="tank: McIver 1989",
    title="horizontal cylinder, half full: convergence order of the circular-segment FEM",
    engines=("tank-fem", "published"),
    quantity="fitted slope of log |kappa_h R - 1.3557|/1.3557 against log h, h = R/4 ... R/32",
    tolerance=0.3,
    reason="P1 elements with the arc cut into chords are O(h^2); the Delaunay meshes are not nested, so the "
           "slope scatters by a few tenths (measured 2.1-2.2), and the published value's rounding is a tenth of "
           "the finest error",
    run=_half_full_order, quick=False,
))


def _shallow(quick: bool) -> Measurement:
    fills = np.array([0.05, 0.1, 0.2])
    kappa = np.array([_segment_kappa(float(r), 12)[0] for r in fills])
    # shallow water over a parabolic bottom (Lamb, Hydrodynamics, art. 193): omega^2 = 2 g h/w^2 with w^2 =
    # 2 R h - h^2 the free surface's half-width squared, i.e. kappa R = 1/(1 - r)
    shallow = 1.0 / (1.0 - fills)
    dev = np.abs(kappa - shallow) / shallow
    order = _fit_order(fills, dev)
    return Measurement(measured=order, expected=1.0, error=abs(order - 1.0),
                       details={"fill_ratio": fills.tolist(), "kappa_R": kappa.tolist(),
                                "shallow_water": shallow.tolist(),
                                "rel_deviation": dev.tolist()},
                       curves={"deviation_vs_fill": (fills, dev)},
                       axes=("fill ratio (depth / diameter)", "|kappa R - 1/(1 - r)| / (1/(1 - r))", "loglog"))


register(Case(
    id="tank.fem.shallow-limit", figure="tank: shallow-water limit",
    title="horizontal cylinder, shallow fill: omega1 tends to the shallow-water result (l -> R)",
    engines=("tank-fem", "analytic"),
    quantity="fitted slope of log |kappa R - 1/(1-r)|(1-r) against log r, r = 0.05, 0.1, 0.2 "
             "(1/(1-r): Lamb's parabolic canal with the segment's depth and width)",
    tolerance=0.1,
    reason="shallow-water theory drops the vertical acceleration, an O((h/w)^2) = O(r) relative term, and the "
           "parabola matches the circle to O(r): the deviation is first order in r (the FEM's own error at h = "
           "depth/12, ~1e-4, is far below the smallest deviation, 3e-2)",
    run=_shallow, quick=False,
))


def _nearly_full(quick: bool) -> Measurement:
    fills = (0.95, 0.975)
    vals = [_segment_kappa(r, 12)[0] for r in fills]
    w = [math.sin(math.acos(1.0 - 2.0 * r)) for r in fills]
    exponent = math.log(vals[1] / vals[0]) / math.log(w[1] / w[0])
    return Measurement(measured=exponent, expected=-1.0, error=abs(exponent + 1.0),
                       details={"fill_ratio": list(fills), "kappa_R": vals, "half_width_over_R": w,
                                "kappa_times_half_width": [k * x for k, x in zip(vals, w)]})


register(Case(
    id="tank.fem.nearly-full-limit", figure="tank: nearly-full limit",
    title="horizontal cylinder, nearly full: omega1^2 grows as 1/(free-surface width)",
    engines=("tank-fem", "analytic"),
    quantity="local exponent d ln kappa / d ln w between fill 0.95 and 0.975 (w the free surface's half-width), "
             "against -1 (a narrow opening in a rigid roof over deep liquid: kappa w -> constant)",
    tolerance=0.1,
    reason="the limit holds as w/R -> 0; its correction is O(w/R) (measured exponents -1.22, -1.12, -1.07 at "
           "w/R = 0.69, 0.52, 0.37), so at w/R ~ 0.37 the exponent is within 0.1 of -1",
    run=_nearly_full, quick=False,
))
