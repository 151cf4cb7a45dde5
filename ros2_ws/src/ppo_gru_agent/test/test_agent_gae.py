import functools

import numpy as np
import torch

from ppo_gru_agent.model import ModelConfig
from ppo_gru_agent.ppo import PPOConfig, RecurrentPPO, compute_gae
from ppo_gru_agent.vec_env import make_env, path_curvature

CUE = "toy_envs:ppo_gru_agent/CueMemory-v0"


def test_gae_hand_computed_with_truncation_bootstrap():
    gamma, lam = 0.9, 0.8
    v_final = 1.0  # V(final obs) of the episode truncated at t=1, bootstrapped into its reward
    rewards = np.array([[1.0], [2.0 + gamma * v_final], [3.0]])
    values = np.array([[0.5], [0.4], [0.3]])
    dones = np.array([[0.0], [1.0], [0.0]])
    adv, ret = compute_gae(rewards, values, dones, np.array([0.2]), gamma, lam)
    # t=2: 3 + .9*.2 - .3 = 2.88 ; t=1 (done): 2.9 - .4 = 2.5 ; t=0: (1 + .9*.4 - .5) + .9*.8*2.5 = 2.66
    np.testing.assert_allclose(adv[:, 0], [2.66, 2.5, 2.88], atol=1e-12)
    np.testing.assert_allclose(ret[:, 0], [3.16, 2.9, 3.18], atol=1e-12)


def test_gae_lambda_one_is_discounted_return():
    r = np.array([[1.0], [1.0], [1.0]])
    v = np.zeros((3, 1))
    adv, _ = compute_gae(r, v, np.zeros((3, 1)), np.array([0.0]), 0.5, 1.0)
    np.testing.assert_allclose(adv[:, 0], [1.75, 1.5, 1.0])


def test_rollout_bootstraps_value_at_truncation():
    cfg = PPOConfig(num_envs=2, num_workers=0, rollout_steps=16, seq_len=8, norm_obs=False, reward_scale=0.5, gamma=0.9)
    fns = [functools.partial(make_env, CUE, {}) for _ in range(2)]
    ag = RecurrentPPO(cfg, ModelConfig(mlp_hidden=(8,), rnn_hidden=4), fns, seed=0)
    try:
        ag.collect_rollout()
        # CueMemory truncates after 8 steps: steps 7 and 15 end episodes; the final obs is [0, 1, 1]
        assert ag.buf_dones[:, 0].tolist() == [0] * 7 + [1] + [0] * 7 + [1]
        assert ag.buf_starts[:, 0].tolist() == [1] + [0] * 7 + [1] + [0] * 7
        final_obs = torch.tensor([[0.0, 1.0, 1.0]])
        t = 7
        with torch.no_grad():
            _, v_final, _ = ag.model.step(final_obs, ag.buf_states[t + 1, :1])  # state the episode reached
        # env reward at the query step: 1 - |a - cue|, with a the clipped action and cue shown at step 0
        a = float(ag.buf_actions[t, 0, 0].clamp(-1, 1))
        cue = float(ag.buf_obs[0, 0, 0])
        assert cue in (-1.0, 1.0)
        expected = 0.5 * (1 - abs(a - cue)) + 0.9 * float(v_final[0])
        assert abs(ag.buf_rewards[t, 0] - expected) < 1e-5
    finally:
        ag.close()


def test_path_curvature():
    line = np.stack([np.linspace(0, 5, 50), np.zeros(50)], 1)
    assert path_curvature(line) < 1e-9
    # a square's corners: three 90-degree turns
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]], float)
    assert abs(path_curvature(sq) - 3 * np.pi / 2) < 1e-9
