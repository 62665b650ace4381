"""``apart``: an estimate and its tolerance never print alike (a warning of 1.04e-3 against 1e-3)."""

import pytest

from sloshval.core.checks import apart


@pytest.mark.parametrize("value, bound, shown", [
    (0.00104, 0.001, ("0.00104", "0.001")),  # "0.001 exceeds 0.001" at 2 digits
    (0.0010004, 0.001, ("0.0010004", "0.001")),
    (0.0011, 0.001, ("0.0011", "0.001")),
    (0.5, 0.1, ("0.5", "0.1")),
    (0.001, 0.001, ("0.001", "0.001")),  # equal values may read alike
])
def test_apart(value, bound, shown):
    assert apart(value, bound) == shown
