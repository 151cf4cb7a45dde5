from types import SimpleNamespace

import numpy as np
from hypothesis import given, settings, strategies as st

from uav_sim.reward import REWARD_TERMS, RewardConfig, RewardFunction


def test_terms_and_total():
    rf = RewardFunction()
    rf.reset(np.zeros(3), 10.0)
    r, t = rf(
        velocity=np.array([1.0, 0, 0]),
        roll=0.1,
        pitch=-0.2,
        distance_to_goal=9.5,
        collision_onset=True,
        goal_reached=False,
    )
    assert set(t) == set(REWARD_TERMS)
    assert t["collision"] == -200 and t["goal"] == 0
    assert abs(t["stability"] + 0.3) < 1e-12
    assert abs(t["progress"] - 5.0) < 1e-12
    assert abs(t["smoothness"] + 1.0 / 5) < 1e-12  # one velocity change of 1 m/s, K = 5
    assert abs(r - sum(t.values())) < 1e-12


def test_of_step_scores_the_state_and_outcome_as_the_keyword_call():
    state = SimpleNamespace(velocity=np.array([1.0, 0.5, 0.0]), roll=0.1, pitch=-0.2)
    outcome = SimpleNamespace(distance_to_goal=9.5, collision_onset=True, goal_reached=False)
    by_step, by_keywords = RewardFunction(), RewardFunction()
    for rf in (by_step, by_keywords):
        rf.reset(np.zeros(3), 10.0)
    assert by_step.of_step(state, outcome) == by_keywords(
        velocity=state.velocity, roll=0.1, pitch=-0.2, distance_to_goal=9.5, collision_onset=True, goal_reached=False
    )


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.floats(-1, 1)), min_size=2, max_size=20))
def test_smoothness_is_a_penalty_on_measured_velocity_changes(vels):
    rf = RewardFunction(RewardConfig())
    rf.reset(np.array(vels[0]), 5.0)
    for v in vels[1:]:
        _, t = rf(
            velocity=np.array(v), roll=0.0, pitch=0.0, distance_to_goal=5.0, collision_onset=False, goal_reached=False
        )
        assert t["smoothness"] <= 0.0
        assert t["progress"] == 0.0 and t["stability"] == 0.0
    # constant velocity -> no smoothness penalty once the window holds only it
    for _ in range(6):
        _, t = rf(
            velocity=np.array(vels[-1]),
            roll=0.0,
            pitch=0.0,
            distance_to_goal=5.0,
            collision_onset=False,
            goal_reached=False,
        )
    assert t["smoothness"] == 0.0
