"""The stability study's pieces (the study itself is `sloshval bench stability`, never a test)."""

from __future__ import annotations

import math

from sloshval.bench.stability import is_stable, linear_bound
from sloshval.model.params import DimensionlessParams


def test_linear_bound_is_two_over_the_wall_frequency():
    p = DimensionlessParams()  # n = 6, beta = 1, theta0 = 0.1 on M = 2 kg, L = 1 m: b = 0.981, l = 0.5, m = 1
    P = p.to_physical()
    inertia = P.m * P.l ** 2 + 1e-8  # the rig's bob inertia
    omega = math.sqrt(P.b * 11 * 1.1 ** 10 / P.theta0 / inertia)
    assert math.isclose(linear_bound(p, 1.1), 2.0 / omega, rel_tol=1e-12)
    # the stiffness grows as A^(2n-2): the bound falls as A^(n-1)
    assert math.isclose(linear_bound(p, 1.0) / linear_bound(p, 1.1), 1.1 ** 5, rel_tol=1e-12)


def test_stable_well_below_and_unstable_well_above_the_bound():
    p = DimensionlessParams()
    h = linear_bound(p, 1.1)
    ok, peak = is_stable(p, 1.1, 0.3 * h, "Euler", steps=2000)
    assert ok and abs(peak - 1.0) < 0.05  # a bounded run keeps near its start amplitude
    assert not is_stable(p, 1.1, 1.5 * h, "Euler", steps=2000)[0]
