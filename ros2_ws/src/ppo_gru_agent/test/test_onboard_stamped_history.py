"""StampedHistory: what policy_node acts on depends on stamps, not on arrival order (replay parity)."""

import itertools

from ppo_gru_agent.onboard import StampedHistory


def test_same_answers_whatever_the_arrival_order():
    items = [(10.0, 'a'), (10.05, 'b'), (10.1, 'c'), (10.15, 'd')]
    answers = set()
    for order in itertools.permutations(items):
        h = StampedHistory()
        for t, v in order:
            h.add(t, v)
        answers.add((h.first_from(10.02), h.first_from(10.05), h.in_force(10.07), h.in_force(10.1), h.newest))
    assert answers == {('b', 'b', 'b', 'c', 'd')}


def test_none_before_the_first_and_after_the_last():
    h = StampedHistory()
    assert h.first_from(1.0) is None and h.in_force(1.0) is None and h.newest is None
    h.add(5.0, 'x')
    assert h.in_force(4.0) is None and h.first_from(6.0) is None and h.in_force(6.0) == 'x'


def test_clock_reset_starts_over_and_time_base_mismatch_falls_back_to_newest():
    h = StampedHistory(clock_jump_back=1.0, max_skew=5.0)
    h.add(100.0, 'old')
    h.add(3.0, 'new')  # 97 s back: a reset, not out of order
    assert len(h) == 1 and h.newest == 'new'
    h2 = StampedHistory(max_skew=5.0)
    h2.add(1e9, 'wall-stamped')
    assert h2.in_force(50.0) == 'wall-stamped'  # scans on another clock: never "no state" forever


def test_bounded():
    h = StampedHistory(maxlen=4)
    for i in range(10):
        h.add(float(i), i)
    assert len(h) == 4 and h.first_from(0.0) == 6
