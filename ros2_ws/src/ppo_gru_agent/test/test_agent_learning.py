"""Learning smoke test on a task that needs memory (ppo_gru_agent.toy_envs.CueMemoryEnv)."""
import functools

import numpy as np

from ppo_gru_agent.checkpoint import LearnedPolicy
from ppo_gru_agent.model import ModelConfig
from ppo_gru_agent.ppo import PPOConfig, RecurrentPPO
from ppo_gru_agent.train import evaluate
from ppo_gru_agent.vec_env import make_env

CUE = "ppo_gru_agent.toy_envs:ppo_gru_agent/CueMemory-v0"


def test_gru_learns_to_remember_the_cue():
    # 4 query steps per episode: a memoryless policy cannot beat an expected return of 0, memory gives up to 4
    cfg = PPOConfig(total_steps=20_000, num_envs=8, num_workers=0, rollout_steps=64, seq_len=16,
                    minibatch_sequences=8, reward_scale=1.0, learning_rate=1e-3, ent_coef=0.0, anneal_lr=False)
    fns = [functools.partial(make_env, CUE, {}) for _ in range(cfg.num_envs)]
    ag = RecurrentPPO(cfg, ModelConfig(rnn_type="gru", mlp_hidden=(64, 64), rnn_hidden=32), fns, seed=1)
    try:
        def score():
            pol = LearnedPolicy(ag.model, ag.obs_norm, {"variant": "toy"})
            s = evaluate(pol, CUE, {}, episodes=20)["ep_reward_mean"]
            ag.model.train()
            return s

        before = score()
        returns = []
        while ag.global_step < cfg.total_steps:
            returns += [e["return"] for e in ag.collect_rollout()["episodes"]]
            ag.update()
        after = score()
    finally:
        ag.close()
    assert abs(before) < 1.0
    assert np.mean(returns[-100:]) > 2.5, np.mean(returns[-100:])
    assert after > 3.0, (before, after)
