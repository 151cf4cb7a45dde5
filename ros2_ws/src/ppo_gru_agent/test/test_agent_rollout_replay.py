"""A rollout's buffer is what the envs and the policy really did: replayed action by action in fresh envs it gives
the same observations and rewards, and the policy gives the same states, values and log-probabilities. Held for
rollout actors in two worker processes and for the one in the learner's process."""

import functools

import numpy as np
import pytest
import torch

from ppo_gru_agent.model import ModelConfig
from ppo_gru_agent.ppo import PPOConfig, RecurrentPPO
from ppo_gru_agent.vec_env import make_env

ENV = "deltanav/Corridor-v0"


@pytest.mark.parametrize("workers", [2, 0])
def test_rollout_buffer_replays_exactly(workers):
    cfg = PPOConfig(num_envs=4, num_workers=workers, rollout_steps=48, seq_len=16, norm_obs=False, reward_scale=0.01)
    fns = [functools.partial(make_env, ENV, {"max_episode_steps": 20}) for _ in range(cfg.num_envs)]
    ag = RecurrentPPO(cfg, ModelConfig(mlp_hidden=(32,), rnn_hidden=16), fns, seed=0)
    try:
        ag.collect_rollout()
        T, truncations = cfg.rollout_steps, 0
        for i in range(cfg.num_envs):
            env = make_env(ENV, {"max_episode_steps": 20})
            obs, _ = env.reset(seed=ag.env_seeds[i])
            assert np.array_equal(obs, ag.buf_obs[0, i].numpy())
            for t in range(T):
                obs, r, term, trunc, _ = env.step(ag.buf_actions[t, i].clamp(-1, 1).numpy())
                done = term or trunc
                assert ag.buf_dones[t, i] == done
                expected = r * cfg.reward_scale
                if trunc and not term:  # time limit: V(final obs) with the state the episode reached
                    assert t + 1 < T, "the test's episodes end inside the rollout"
                    with torch.no_grad():
                        _, v, _ = ag.model.step(torch.as_tensor(obs)[None], ag.buf_states[t + 1, i][None])
                    expected += cfg.gamma * float(v[0])
                    truncations += 1
                assert ag.buf_rewards[t, i] == pytest.approx(expected, abs=1e-6)
                if done:
                    obs, _ = env.reset()
                if t + 1 < T:
                    assert np.array_equal(obs, ag.buf_obs[t + 1, i].numpy())
                    assert ag.buf_starts[t + 1, i] == float(done)
            env.close()
        assert truncations >= cfg.num_envs * 2  # episodes of 20 steps: every env ends and restarts
        with torch.no_grad():
            for t in range(T):
                mean, value, new_state = ag.model.step(ag.buf_obs[t], ag.buf_states[t], ag.buf_starts[t])
                logp = ag.model.distribution(mean).log_prob(ag.buf_actions[t]).sum(-1)
                torch.testing.assert_close(logp, ag.buf_logprobs[t])
                np.testing.assert_allclose(value.numpy(), ag.buf_values[t], rtol=0, atol=1e-6)
                if t + 1 < T:
                    torch.testing.assert_close(new_state, ag.buf_states[t + 1])
    finally:
        ag.close()
