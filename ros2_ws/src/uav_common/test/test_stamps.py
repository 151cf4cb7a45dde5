"""Seconds <-> builtin_interfaces/Time, as every node stamps and matches messages."""

import math

import numpy as np
import pytest
from uav_common.node import stamp_from_seconds, stamp_seconds


@pytest.mark.parametrize(
    "seconds, sec, nanosec",
    [
        (0.0, 0, 0),
        (2.9999999999, 3, 0),  # the fraction rounds up to a whole second: carried, not wrapped to 2 s
        (1001.9999999999, 1002, 0),
        (2.95, 2, 950_000_000),
        (1797583773.4, 1797583773, 400_000_000),
        (0.0000000004, 0, 0),
        (0.0000000006, 0, 1),
    ],
)
def test_stamp_from_seconds_rounds_to_the_nearest_nanosecond(seconds, sec, nanosec):
    t = stamp_from_seconds(seconds)
    assert (t.sec, t.nanosec) == (sec, nanosec)


def test_stamps_round_trip_and_keep_their_order():
    rng = np.random.default_rng(5)
    values = np.sort(np.concatenate([rng.uniform(0, 2e5, 2000), np.arange(1, 2000) - 1e-10, np.arange(1, 2000) * 0.05]))
    back = [stamp_seconds(stamp_from_seconds(float(v))) for v in values]
    assert all(0 <= stamp_from_seconds(float(v)).nanosec < 1_000_000_000 for v in values)
    assert max(abs(b - v) for b, v in zip(back, values)) < 1e-6
    assert all(b2 >= b1 for b1, b2 in zip(back, back[1:]))
    # a test clock that adds 0.05 s per step never steps back by a second
    t, last = 1000.0, -math.inf
    for _ in range(5000):
        t += 0.05
        s = stamp_seconds(stamp_from_seconds(t))
        assert s > last
        last = s
