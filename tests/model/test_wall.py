"""The wall law against the paper directly: eq. (2) is dPi/dtheta of eq. (1), and the wall alone
oscillates with the closed-form period."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from sloshval.model.wall import WallLaw, unit_wall_period, wall_only_period


@pytest.mark.parametrize("n", [1, 2, 6, 10])
def test_force_is_derivative_of_potential(n):
    law = WallLaw(b=1.7, n=n, theta0=0.12)
    theta = np.linspace(-0.15, 0.15, 41)
    h = 1e-6
    numeric = (law.potential(theta + h) - law.potential(theta - h)) / (2 * h)
    # central difference: truncation ~ h^2 F''' / 6, below 1e-7 of the largest force here
    assert np.max(np.abs(numeric - law.force(theta))) <= 1e-7 * np.max(np.abs(law.force(theta)))
    slope = (law.force(theta + h) - law.force(theta - h)) / (2 * h)
    assert np.max(np.abs(slope - law.force_slope(theta))) <= 1e-6 * np.max(np.abs(law.force_slope(theta)))


def test_force_at_the_wall_is_b():
    law = WallLaw(b=2.5, n=6, theta0=0.1)
    assert law.force(0.1) == pytest.approx(2.5, rel=1e-15)  # (theta0/theta0)^(2n-1) = 1 exactly up to rounding
    assert law.force(-0.1) == pytest.approx(-2.5, rel=1e-15)


def test_damping_eq3():
    law = WallLaw(b=1.0, n=6, theta0=0.1, d=0.3, p=2)
    assert law.damping(0.05, 2.0) == pytest.approx(0.3 * 0.5**4 * 2.0, rel=1e-15)
    assert WallLaw(b=1.0, n=6, theta0=0.1).damping(0.05, 2.0) == 0.0


def test_unit_period_n1_is_linear():
    assert unit_wall_period(1, 0.7) == pytest.approx(2 * math.pi, rel=1e-14)  # gamma identities, rounding only


@pytest.mark.parametrize("n, amplitude", [(2, 1.0), (6, 1.0), (6, 0.8), (12, 1.1)])
def test_wall_period_against_integration(n, amplitude):
    law = WallLaw(b=0.9, n=n, theta0=0.1)
    inertia = 0.25
    theta_a = amplitude * law.theta0

    def rhs(t, y):
        return [y[1], -law.force(y[0]) / inertia]

    # theta' crosses 0 upward first at theta = -theta_a: half a period
    def back(t, y):
        return y[1]
    back.direction = 1.0
    T = wall_only_period(law, inertia, theta_a)
    sol = solve_ivp(rhs, (0, 1.2 * T), [theta_a, 0.0], method="DOP853", rtol=1e-12, atol=1e-14,
                    events=back, dense_output=True)
    T_num = sol.t_events[0][0] * 2  # theta' = 0 upward is at half the period (theta = -theta_a)
    # DOP853 at rtol 1e-12 and event location to rounding: 1e-9 relative
    assert T_num == pytest.approx(T, rel=1e-9)
