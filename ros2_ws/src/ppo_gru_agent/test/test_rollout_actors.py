"""Rollout actors in worker processes collect exactly what the same actors collect in this process: the
weights and the normaliser reach them with every rollout, their envs and recurrent states carry over, and their
buffers reach the learner through shared memory."""

import functools

import numpy as np
import torch

from ppo_gru_agent.model import ModelConfig, RecurrentActorCritic
from ppo_gru_agent.normalizer import RunningNormalizer
from ppo_gru_agent.rollout_actors import ROLLOUT_KEYS, RolloutActor, RolloutActors, RolloutRequest
from ppo_gru_agent.vec_env import make_env

CUE = "toy_envs:ppo_gru_agent/CueMemory-v0"


def test_actor_processes_match_in_process_actors():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # as in the actor processes: the same kernels, the same bits
    fns = [functools.partial(make_env, CUE, {}) for _ in range(4)]
    seeds = [5, 6, 7, 8]
    cfg = ModelConfig(obs_dim=3, action_dim=1, mlp_hidden=(16,), rnn_hidden=8)
    model = RecurrentActorCritic(cfg)
    norm = RunningNormalizer(3)
    norm.merge(np.array([0.1, 0.2, 0.3]), np.array([0.5, 0.2, 0.9]), 100)
    remote = RolloutActors(fns, 2, seeds, sample_seed=3)
    streams = np.random.SeedSequence(3).generate_state(2)
    local = [RolloutActor(fns[a:b], seeds[a:b], int(s)) for (a, b), s in zip(remote.slices, streams)]
    try:
        assert remote.slices == [(0, 2), (2, 4)]
        remote.set_model(model, cfg)
        remote.reset(seeds)
        for actor, (a, b) in zip(local, remote.slices):
            actor.set_model(model)
            actor.reset(seeds[a:b])
        req = RolloutRequest(steps=20, reward_scale=0.5, gamma=0.9, normalizer=norm)
        for _ in range(2):  # the second rollout goes on from the first one's envs and states
            got = remote.collect(req, model)
            parts = [actor.collect(req) for actor in local]
            assert all(np.shares_memory(got[k], remote._shared[k]) for k in ROLLOUT_KEYS if k in got)
            for k in ROLLOUT_KEYS:
                if k in parts[0]:
                    np.testing.assert_array_equal(got[k], np.concatenate([p[k] for p in parts], axis=1), err_msg=k)
            for k in ("next_obs", "state", "next_start", "last_value"):
                np.testing.assert_array_equal(got[k], np.concatenate([p[k] for p in parts]), err_msg=k)
            assert got["episodes"] == [e for p in parts for e in p["episodes"]] and len(got["episodes"]) >= 8
            for m_got, m_want in zip(got["obs_moments"], [p["obs_moments"] for p in parts]):
                np.testing.assert_array_equal(m_got[0], m_want[0])
                assert m_got[2] == m_want[2] == 40
            assert got["starts"].sum() > 0 and not np.all(got["actions"] == got["actions"][0])
            with torch.no_grad():  # new weights: the processes must act with them in the next rollout
                model.actor_mean.weight.add_(0.5)
            norm.merge(np.ones(3), np.ones(3), 50)
    finally:
        remote.close()
        for actor in local:
            actor.close()
        torch.set_num_threads(threads)
