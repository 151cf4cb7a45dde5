import numpy as np
import pytest
import torch

from ppo_gru_agent.model import ModelConfig, RecurrentActorCritic, count_parameters, parameter_table


@pytest.mark.parametrize("rnn", ["gru", "lstm"])
def test_shapes(rnn):
    m = RecurrentActorCritic(ModelConfig(obs_dim=729, rnn_type=rnn))
    s = m.initial_state(5)
    assert s.shape == (5, 128 * (2 if rnn == "lstm" else 1))
    mean, v, s2 = m.step(torch.randn(5, 729), s)
    assert mean.shape == (5, 4) and v.shape == (5,) and s2.shape == s.shape
    mean, v, s3 = m.forward_sequence(torch.randn(7, 5, 729), s, torch.zeros(7, 5))
    assert mean.shape == (7, 5, 4) and v.shape == (7, 5) and s3.shape == s.shape
    std = m.log_std().exp()
    assert torch.all(std <= 1.0) and torch.all(std >= 0.049)
    # actor gain 0.01: initial means are tiny
    assert mean.abs().max() < 0.2


def test_parameter_counts():
    t = parameter_table()
    # MLP 256-128 + GRU 128 + heads on the 729-d delta observation: ~0.32 M
    assert (
        t["gru_delta"]["total"] == 729 * 256 + 256 + 256 * 128 + 128 + 3 * (2 * 128 * 128 + 2 * 128) + 4 * 129 + 4 + 129
    )
    assert t["gru_delta"]["total"] == 319_497
    assert t["gru"]["total"] == 227_337
    assert t["lstm"]["total"] == 260_361
    m = RecurrentActorCritic(ModelConfig(obs_dim=729))
    assert count_parameters(m)["total"] == sum(p.numel() for p in m.parameters())


@pytest.mark.parametrize("rnn", ["gru", "lstm"])
def test_reset_inside_sequence_equals_separate_runs(rnn):
    torch.manual_seed(0)
    m = RecurrentActorCritic(ModelConfig(obs_dim=6, rnn_type=rnn, mlp_hidden=(16, 16), rnn_hidden=8))
    T, B = 12, 3
    obs = torch.randn(T, B, 6)
    starts = torch.zeros(T, B)
    starts[5, 0] = 1  # env 0: new episode at step 5
    starts[9, 2] = 1  # env 2: new episode at step 9
    s0 = torch.randn(B, m.state_size)  # state carried in from an earlier chunk
    mean, val, final = m.forward_sequence(obs, s0, starts)

    # reference: each episode separately, from zero state after a start
    for b, cut in ((0, 5), (1, None), (2, 9)):
        segs = [(0, cut, s0[b : b + 1]), (cut, T, m.initial_state(1))] if cut else [(0, T, s0[b : b + 1])]
        for a, e, st in segs:
            mm, vv, fin = m.forward_sequence(obs[a:e, b : b + 1], st, torch.zeros(e - a, 1))
            torch.testing.assert_close(mean[a:e, b : b + 1], mm, atol=1e-6, rtol=1e-5)
            torch.testing.assert_close(val[a:e, b : b + 1], vv, atol=1e-6, rtol=1e-5)
        torch.testing.assert_close(final[b : b + 1], fin, atol=1e-6, rtol=1e-5)

    # and the stepwise API gives the same numbers
    st = s0.clone()
    for t in range(T):
        mt, vt, st = m.step(obs[t], st, starts[t])
        torch.testing.assert_close(mt, mean[t], atol=1e-6, rtol=1e-5)
        torch.testing.assert_close(vt, val[t], atol=1e-6, rtol=1e-5)


def test_log_std_projection():
    m = RecurrentActorCritic(ModelConfig(obs_dim=4))
    with torch.no_grad():
        m.actor_logstd.fill_(3.0)
    assert torch.allclose(m.log_std(), torch.zeros(4))
    m.project_log_std()
    assert torch.all(m.actor_logstd == 0.0)


def test_diag_gaussian_is_torch_normal_bit_for_bit():
    """The policy's light Gaussian gives torch.distributions.Normal's samples (same seed), log-probabilities,
    entropy and gradients exactly, so switching to it changed no training run."""
    from ppo_gru_agent.model import DiagGaussian

    mean = torch.randn(6, 4, requires_grad=True)
    log_std = torch.tensor([-3.0, -1.6, -0.5, 0.0], requires_grad=True)
    std = log_std.exp().expand_as(mean)
    ours, ref = DiagGaussian(mean, std), torch.distributions.Normal(mean, std)
    torch.manual_seed(5)
    a = ours.sample()
    torch.manual_seed(5)
    assert torch.equal(a, ref.sample()) and not a.requires_grad
    x = a + torch.linspace(-2, 2, 4)
    assert torch.equal(ours.log_prob(x), ref.log_prob(x))
    assert torch.equal(ours.entropy(), ref.entropy())
    g1 = torch.autograd.grad((ours.log_prob(x).sum() + ours.entropy().sum()), (mean, log_std), retain_graph=True)
    g2 = torch.autograd.grad((ref.log_prob(x).sum() + ref.entropy().sum()), (mean, log_std))
    for u, v in zip(g1, g2):
        assert torch.equal(u, v)


@pytest.mark.parametrize("batch,action_dim", [(8, 4), (3, 4), (1, 4), (5, 1)])
def test_rollout_sampler_is_diag_gaussian_bit_for_bit(batch, action_dim):
    """The rollout actors' numpy sampler draws the actions DiagGaussian.sample draws from the same generator state
    and gives the log-probabilities DiagGaussian.log_prob(...).sum(-1) gives (below and above 16 draws, where
    ATen's normal sampler switches path)."""
    from ppo_gru_agent.model import RolloutSampler

    torch.manual_seed(3)
    m = RecurrentActorCritic(ModelConfig(obs_dim=5, action_dim=action_dim, mlp_hidden=(8,), rnn_hidden=4))
    with torch.no_grad():
        m.actor_logstd.copy_(torch.linspace(-2.9, -0.1, action_dim))
    ours = RolloutSampler(m, torch.Generator().manual_seed(11))
    reference = torch.Generator().manual_seed(11)
    for _ in range(5):
        mean = torch.randn(batch, action_dim) * 2
        action, log_prob = ours.sample(mean.numpy())
        dist = m.distribution(mean)
        want = dist.sample(reference)
        assert action.dtype == np.float32 and log_prob.dtype == np.float32
        np.testing.assert_array_equal(action, want.numpy())
        np.testing.assert_array_equal(log_prob, dist.log_prob(want).sum(-1).detach().numpy())


def test_a_policy_over_a_training_model_follows_its_log_std():
    """LearnedPolicy keeps its sampler while the model's log-std stays as it is, and builds it again after an
    in-place change (an optimiser step on a training model, as train.py's evaluation policy wraps one)."""
    from ppo_gru_agent.checkpoint import LearnedPolicy
    from ppo_gru_agent.normalizer import RunningNormalizer

    m = RecurrentActorCritic(ModelConfig(obs_dim=5, mlp_hidden=(8,), rnn_hidden=4))
    policy = LearnedPolicy(m, RunningNormalizer(5), {"seed": 2}, deterministic=True)
    obs = np.linspace(-1, 1, 5).astype(np.float32)
    first = policy.sampler()
    assert policy.sampler() is first
    logp = policy.step_sample(obs)[2]
    with torch.no_grad():
        m.actor_logstd.add_(-0.5)
    assert policy.sampler() is not first
    policy.reset()
    fresh = LearnedPolicy(m, RunningNormalizer(5), {"seed": 2}, deterministic=True)
    assert policy.step_sample(obs)[2] == fresh.step_sample(obs)[2] != logp
