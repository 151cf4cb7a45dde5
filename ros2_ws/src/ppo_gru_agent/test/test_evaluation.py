import json
import math

import numpy as np
import pytest

from ppo_gru_agent.baseline import FollowTheGapPolicy
from ppo_gru_agent.evaluation import METRIC_KEYS, evaluate_policy, path_curvature, plot_trajectories


def test_straight_path_has_zero_curvature():
    xy = np.stack([np.linspace(0, 10, 200), np.full(200, 1.0)], axis=1)
    total, kappa = path_curvature(xy)
    assert total == pytest.approx(0.0, abs=1e-9) and np.all(kappa < 1e-9)


def test_circle_turns_two_pi_with_kappa_one_over_r():
    r = 2.0
    t = np.linspace(0, 2 * math.pi, 2000)
    total, kappa = path_curvature(np.stack([r * np.cos(t), r * np.sin(t)], axis=1))
    assert total == pytest.approx(2 * math.pi, rel=0.02)
    assert np.median(kappa) == pytest.approx(1 / r, rel=0.02)


def test_hovering_jitter_adds_no_curvature():
    rng = np.random.default_rng(0)
    xy = np.cumsum(rng.normal(0, 1e-4, size=(300, 2)), axis=0)  # 300 samples of hovering noise
    total, _ = path_curvature(xy)
    assert total == 0.0


class Straight:
    name = "straight"
    env_kwargs = {"delta_lidar": False}

    def reset(self):
        pass

    def act(self, obs):
        return np.array([1.0, 0, 0, 0], dtype=np.float32)


def test_metrics_have_the_contract_keys_and_per_episode(tmp_path):
    r = evaluate_policy(Straight(), world="corridor", episodes=2, seed=5, env_kwargs={"max_episode_steps": 60})
    for k in METRIC_KEYS:
        assert k in r and f"{k}_std" in r
    for k in ("episodes", "seed", "world", "policy", "per_episode"):
        assert k in r
    assert len(r["per_episode"]) == 2 and r["episodes"] == 2 and r["world"] == "corridor"
    ep = r["per_episode"][0]
    assert ep["trajectory_length_m"] > 3.0 and ep["success"] is False
    json.dumps({k: v for k, v in r.items()})  # serialisable
    plot_trajectories(r, str(tmp_path / "t.png"))
    assert (tmp_path / "t.png").stat().st_size > 10_000


def test_same_seed_gives_same_evaluation():
    a = evaluate_policy(FollowTheGapPolicy(), episodes=1, seed=3, env_kwargs={"max_episode_steps": 80})
    b = evaluate_policy(FollowTheGapPolicy(), episodes=1, seed=3, env_kwargs={"max_episode_steps": 80})
    assert a["per_episode"] == b["per_episode"]


@pytest.mark.slow
def test_baseline_reaches_the_goal_in_some_corridor_episodes():
    r = evaluate_policy(FollowTheGapPolicy(), world="corridor", episodes=4, seed=1000, keep_trajectories=False)
    assert r["success_rate"] >= 0.25


def test_follow_the_gap_climbs_towards_a_goal_above_and_descends_to_one_below():
    """The action's vz is up (ENU); the goal part of the observation is the goal minus the position."""
    import gymnasium as gym
    import uav_sim  # noqa: F401

    from ppo_gru_agent.baseline import FollowTheGapPolicy

    env = gym.make("deltanav/Corridor-v0", delta_lidar=False)
    obs, _ = env.reset(seed=1_000_000)
    env.close()
    pol = FollowTheGapPolicy(delta_lidar=False)
    for dz, sign in ((0.6, 1.0), (-0.6, -1.0)):
        o = obs.copy()
        o[-1] = dz / 3.0  # goal_scale z
        assert np.sign(pol.act(o)[2]) == sign, (dz, pol.act(o))
