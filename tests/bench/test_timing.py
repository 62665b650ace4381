"""Timing helpers of the benchmarks: calls sized against their own overhead, the load reported."""

import os

from sloshval.bench.timing import OVERHEAD_MAX, load, sized_nstep


def test_calls_are_sized_so_their_overhead_is_below_the_limit():
    """A timer with a fixed cost c per call and s per step: the size found keeps c below
    OVERHEAD_MAX of the call (half of it, against scatter), and is no larger than that needs."""
    c, s = 2e-3, 1e-6

    def call(n):
        return c + n * s

    n, share = sized_nstep(call, nstep_min=2000)
    assert share <= OVERHEAD_MAX / 2 + 1e-12
    assert abs(share - c / (c + n * s)) < 1e-12
    assert c / (c + (n - 2) * s) > OVERHEAD_MAX / 2  # two steps fewer would not meet it: not oversized
    # a call whose overhead is already negligible keeps the smallest size asked
    assert sized_nstep(lambda n: 1e-9 + n * s, nstep_min=2000)[0] == 2000
    # the cap: the share returned says what the overhead still is
    n, share = sized_nstep(call, nstep_min=2000, nstep_max=5000)
    assert n == 5000 and share > OVERHEAD_MAX


def test_load_is_the_one_minute_load_average():
    assert load() >= 0.0 and abs(load() - os.getloadavg()[0]) < 1.0  # (the two reads are ms apart)
