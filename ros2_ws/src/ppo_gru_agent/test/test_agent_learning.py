"""Learning smoke test on a task that needs memory (tests/toy_envs.py, CueMemoryEnv)."""

import functools

import numpy as np

from ppo_gru_agent.checkpoint import LearnedPolicy
from ppo_gru_agent.model import ModelConfig
from ppo_gru_agent.ppo import PPOConfig, RecurrentPPO
from ppo_gru_agent.train import evaluate
from ppo_gru_agent.vec_env import make_env

CUE = "toy_envs:ppo_gru_agent/CueMemory-v0"
CUE_PPO = dict(
    rollout_steps=64,
    seq_len=16,
    minibatch_sequences=8,
    reward_scale=1.0,
    learning_rate=1e-3,
    ent_coef=0.0,
    anneal_lr=False,
)
"""The PPO settings of both tests: short sequences, the raw reward, a constant learning rate, no entropy bonus."""


def test_gru_learns_to_remember_the_cue():
    # 4 query steps per episode: a memoryless policy cannot beat an expected return of 0, memory gives up to 4
    cfg = PPOConfig(total_steps=20_000, num_envs=8, num_workers=0, **CUE_PPO)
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


class ConstantGuide:
    """A guide that always says the same thing (picklable, as worker processes need)."""

    def __init__(self, action: float = 0.7):
        self.action = np.array([action], np.float32)

    def act(self, obs):
        return self.action


def test_guide_pulls_the_actor_mean_and_decays_to_plain_ppo():
    cfg = PPOConfig(
        total_steps=6_144, num_envs=4, num_workers=1, **CUE_PPO, guide="baseline", guide_coef=5.0, guide_steps=4_096
    )
    assert cfg.guide_coef_at(0) == 5.0 and cfg.guide_coef_at(2_048) == 2.5 and cfg.guide_coef_at(10_000) == 0.0
    fns = [functools.partial(make_env, CUE, {}) for _ in range(cfg.num_envs)]
    ag = RecurrentPPO(
        cfg,
        ModelConfig(rnn_type="gru", mlp_hidden=(32,), rnn_hidden=16),
        fns,
        seed=0,
        guide_fn=functools.partial(ConstantGuide, 0.7),
    )
    try:
        import torch

        logs, means = [], []
        while ag.global_step < cfg.total_steps:
            ag.collect_rollout()
            roll = ag.rollout_sequences()
            if cfg.guide_coef_at(ag.global_step - cfg.steps_per_update()) > 0.0:
                assert np.allclose(roll["guide"].numpy(), 0.7)  # every step labelled by the worker
            else:  # decayed: the workers stopped labelling
                assert "guide" not in roll and not ag.envs.labelling
            logs.append(ag.update())
            # on-policy: what was executed is the policy's own sample, not the guide's action
            assert not np.allclose(ag.buf_actions.numpy(), 0.7)
            with torch.no_grad():
                means.append(ag.model.step(ag.next_obs, ag.state, ag.next_start)[0].numpy())
    finally:
        ag.close()
    coefs = [x["guide_coef"] for x in logs]
    assert coefs[0] == 5.0 and coefs[-1] == 0.0 and coefs == sorted(coefs, reverse=True)
    strong = [i for i, c in enumerate(coefs) if c >= 2.5]  # while the guide still dominates the loss
    assert logs[strong[-1]]["imitation_loss"] < 0.5 * logs[0]["imitation_loss"], [x["imitation_loss"] for x in logs]
    assert np.all(np.abs(means[strong[-1]] - 0.7) < 0.3), means[strong[-1]]


def test_guide_needs_a_factory():
    import pytest

    cfg = PPOConfig(total_steps=64, num_envs=1, num_workers=0, rollout_steps=16, seq_len=16, guide="baseline")
    with pytest.raises(ValueError, match="guide_fn"):
        RecurrentPPO(cfg, ModelConfig(), [functools.partial(make_env, CUE, {})])
    with pytest.raises(ValueError, match="guide must be"):
        PPOConfig(guide="oracle").validate()
