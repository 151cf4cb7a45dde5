"""Topic rollouts (no ROS): streams of AgentStep / EpisodeEvent -> exact recurrent-PPO sequences."""

import numpy as np
import torch

from ppo_gru_agent.checkpoint import LearnedPolicy
from ppo_gru_agent.model import ModelConfig, RecurrentActorCritic
from ppo_gru_agent.normalizer import RunningNormalizer
from ppo_gru_agent.ppo import PPOConfig, RecurrentPPO
from ppo_gru_agent.topic_rollouts import EventMsg, StepMsg, TopicRolloutBuilder, decode_message

OBS, ACT = 6, 2


def make_policy(seed):
    torch.manual_seed(seed)
    m = RecurrentActorCritic(ModelConfig(obs_dim=OBS, action_dim=ACT, mlp_hidden=(16,), rnn_hidden=8))
    return LearnedPolicy(m, RunningNormalizer(OBS), {"seed": seed}, deterministic=False)


class FakeVehicle:
    """A policy node + sim in lockstep: AgentStep(k) answers observation k, EpisodeEvent(k+1) rewards it."""

    def __init__(self, policy, version, rng, ep_len=23):
        self.policy, self.version, self.rng, self.ep_len = policy, version, rng, ep_len
        self.k, self.t_ep, self.episode, self.reset_pending = 0, 0, 0, True

    def swap(self, policy, version):  # hot swap keeps the memory, as policy_node does
        state = self.policy._state
        self.policy, self.version = policy, version
        self.policy._state = state

    def step(self, late_reset=False):
        obs = self.rng.normal(size=OBS).astype(np.float32)
        if self.reset_pending and not late_reset:
            self.policy.reset()
            self.reset_pending = False
        a, v, lp, sample = self.policy.step_sample(obs)
        st = StepMsg(self.k, self.version, obs, sample, np.float32(lp).item(), np.float32(v).item(), True)
        self.k += 1
        self.t_ep += 1
        done = self.t_ep >= self.ep_len
        ev = EventMsg(self.k, self.episode, float(sample[0]), False, done)
        if done:
            self.t_ep, self.episode, self.reset_pending = 0, self.episode + 1, True
        return st, ev


def fly(builder, vehicle, steps, lane="a"):
    for _ in range(steps):
        st, ev = vehicle.step()
        builder.add_step(lane, st)
        builder.add_event(lane, ev)


def replayed(policy, batch):
    """Log-probs and values of the batch recomputed from its stored initial states and start flags."""
    with torch.no_grad():
        mean, value, _ = policy.model.forward_sequence(batch["obs"], batch["init_states"], batch["starts"])
        return policy.model.distribution(mean).log_prob(batch["actions"]).sum(-1), value


def test_streams_become_exact_sequences_with_gaps_stale_versions_and_late_resets():
    rng = np.random.default_rng(0)
    b = TopicRolloutBuilder(seq_len=8, gamma=0.99, gae_lambda=0.95, reward_scale=1.0)
    p1, p2 = make_policy(1), make_policy(2)
    b.set_policy(1, p1)
    bank_p1 = LearnedPolicy.from_bytes  # noqa: F841 (the node would load the same bytes)
    vehicles = {"/uav0": FakeVehicle(make_policy(1), 1, rng), "/uav1": FakeVehicle(make_policy(1), 1, rng, ep_len=31)}
    for v in vehicles.values():
        v.policy.model.load_state_dict(p1.model.state_dict())
    for t in range(200):
        for name, v in vehicles.items():
            st, ev = v.step(late_reset=(name == "/uav1" and t == 31))  # one late memory reset
            if name == "/uav0" and t == 57:
                continue  # a lost AgentStep: uav0 must resync at its next memory reset, never misalign
            if t % 2:  # either arrival order of the two topics
                b.add_event(name, ev)
                b.add_step(name, st)
            else:
                b.add_step(name, st)
                b.add_event(name, ev)
    assert b.counters["step_gaps"] == 1 and b.counters["unverified"] >= 1
    # a new version: older transitions are stale from now on (dropped), their steps still track the memory
    b.set_policy(2, p2)
    for t in range(5):
        for name, v in vehicles.items():
            st, ev = v.step()
            b.add_step(name, st)
            b.add_event(name, ev)
    assert b.counters["dropped_stale"] >= 2
    batch = b.build()
    assert batch is not None and batch["num_sequences"] > 20
    assert (np.diff(batch["step_ids"], axis=0) == 1).all()
    assert (batch["event_ids"] == batch["step_ids"] + 1).all()
    assert b.misaligned == 0 and batch["versions"] == [1]
    # the stored initial states + start flags reproduce the behaviour log-probs exactly (ratio 1 at epoch 0)
    logp, value = replayed(p1, batch)
    assert torch.allclose(logp, batch["logprobs"], atol=1e-4)
    assert torch.allclose(value, batch["values"], atol=1e-4)
    assert batch["starts"].sum() > 5

    # the in-process update runs unchanged on it
    cfg = PPOConfig(num_envs=2, rollout_steps=64, seq_len=8, minibatch_sequences=8, total_steps=10_000)
    agent = RecurrentPPO(cfg, p1.model.cfg, None, seed=0)
    agent.model.load_state_dict(p1.model.state_dict())
    agent.global_step = batch["num_steps"]
    out = agent.update(batch)
    assert np.isfinite(out["policy_loss"]) and out["approx_kl"] < 0.1


def test_then_new_version_steps_verify_and_train():
    rng = np.random.default_rng(1)
    b = TopicRolloutBuilder(seq_len=4, gamma=0.99, gae_lambda=0.95, reward_scale=1.0)
    p1, p2 = make_policy(1), make_policy(2)
    b.set_policy(1, p1)
    v = FakeVehicle(make_policy(1), 1, rng, ep_len=10)
    v.policy.model.load_state_dict(p1.model.state_dict())
    fly(b, v, 15)
    b.build()
    b.set_policy(2, p2)
    v2 = make_policy(2)
    v2.model.load_state_dict(p2.model.state_dict())
    v.swap(v2, 2)  # mid-episode: the memory made by version 1 carries on under version 2
    fly(b, v, 20)
    batch = b.build()
    assert batch["versions"] == [2] and b.counters["unverified"] == 0
    logp, _ = replayed(p2, batch)
    assert torch.allclose(logp, batch["logprobs"], atol=1e-4)


def test_sample_is_unclipped_and_step_is_unchanged():
    p = make_policy(3)
    p.model.actor_mean.bias.data[:] = 5.0  # push the mean far outside [-1, 1]
    a, v, lp, sample = p.step_sample(np.zeros(OBS, np.float32))
    assert (np.abs(a) <= 1).all() and (sample > 1).all()
    assert np.allclose(np.clip(sample, -1, 1), a)
    assert len(p.step(np.zeros(OBS, np.float32))) == 3


def test_decode_message_takes_each_field_of_the_ros_message_as_its_annotated_type():
    from uav_interfaces.msg import AgentStep, EpisodeEvent

    step = AgentStep(step=12, policy_version=3, observation=[0.5, -1.0], action=[0.25], log_prob=-1.5, value=2.0)
    step.active = True
    got = decode_message(StepMsg, step)
    assert (got.step, got.policy_version, got.log_prob, got.value, got.active) == (12, 3, -1.5, 2.0, True)
    assert got.observation.dtype == np.float32 and got.observation.tolist() == [0.5, -1.0]
    assert got.action.dtype == np.float32 and got.action.tolist() == [0.25]
    event = EpisodeEvent(step=13, episode=2, reward=1.5, truncated=True, collisions=4, distance_to_goal=7.5)
    event.reward_smoothness = -0.25
    assert decode_message(EventMsg, event) == EventMsg(13, 2, 1.5, False, True, False, 4, 7.5, -0.25)
    assert type(decode_message(EventMsg, event).collisions) is int


def test_a_memory_reset_is_seen_though_the_tracked_state_also_fits():
    """At a reset both candidates can come within the tolerance (here a loose one; in a real run, weights whose
    outputs barely depend on the memory): zeros reproduce the node exactly, so zeros must win, or the steps after it
    are tracked from the wrong memory (unverified a step later, or trained on from the wrong initial state)."""
    rng = np.random.default_rng(3)
    b = TopicRolloutBuilder(seq_len=4, gamma=0.99, gae_lambda=0.95, reward_scale=1.0, atol=0.5)
    p1 = make_policy(1)
    b.set_policy(1, p1)
    v = FakeVehicle(make_policy(1), 1, rng, ep_len=9)
    v.policy.model.load_state_dict(p1.model.state_dict())
    fly(b, v, 40)
    assert b.counters["synced"] == 1 and b.counters["memory_resets"] == 4  # the node reset at steps 9, 18, 27, 36
    batch = b.build()
    logp, value = replayed(p1, batch)
    assert torch.allclose(logp, batch["logprobs"], atol=1e-5) and torch.allclose(value, batch["values"], atol=1e-5)
