import json

import numpy as np
import pytest
import torch

from ppo_gru_agent.checkpoint import (
    CheckpointError,
    LearnedPolicy,
    build_model,
    load_checkpoint,
    load_optimizer_state,
    save_checkpoint,
    to_bytes,
)
from ppo_gru_agent.model import ModelConfig, RecurrentActorCritic
from ppo_gru_agent.normalizer import RunningNormalizer

META = {
    "variant": "gru_delta",
    "name": "gru_delta",
    "policy_env_kwargs": {"delta_lidar": True},
    "steps": 123,
    "seed": 7,
    "policy_version": 3,
    "observation_layout": [["lidar", 5], ["delta", 5]],
}


def _make(tmp_path, rnn="gru", optimizer=False):
    torch.manual_seed(0)
    m = RecurrentActorCritic(ModelConfig(obs_dim=10, rnn_type=rnn, mlp_hidden=(16, 8), rnn_hidden=6))
    norm = RunningNormalizer(10)
    norm.update(np.random.default_rng(0).normal(0.3, 2.0, (100, 10)))
    opt = None
    if optimizer:
        opt = torch.optim.Adam(m.parameters(), lr=1e-3)
        loss = m.step(torch.randn(4, 10), m.initial_state(4))[0].sum()
        loss.backward()
        opt.step()
    path = tmp_path / "p.safetensors"
    save_checkpoint(path, m, norm, META, opt)
    return path, m, norm, opt


@pytest.mark.parametrize("rnn", ["gru", "lstm"])
def test_round_trip_and_policy(tmp_path, rnn):
    path, m, norm, _ = _make(tmp_path, rnn)
    assert not list(tmp_path.glob("*.tmp-*"))  # atomic write leaves no temp file
    assert json.loads((tmp_path / "p.json").read_text())["variant"] == "gru_delta"
    pol = LearnedPolicy.from_checkpoint(path)
    assert pol.variant == "gru_delta" and pol.env_kwargs == {"delta_lidar": True} and pol.obs_dim == 10
    assert pol.policy_version == 3 and pol.rnn_type == rnn
    np.testing.assert_allclose(pol.obs_norm.mean, norm.mean)
    obs = np.random.default_rng(1).normal(size=(6, 10)).astype(np.float32)
    state = m.initial_state(1)
    for o in obs:
        with torch.no_grad():
            mean, _, state = m.step(torch.as_tensor(norm(o))[None], state)
        np.testing.assert_allclose(pol.act(o), mean[0].clamp(-1, 1).numpy(), atol=1e-6)
    # reset() really clears the memory: the same first observation gives the same first action
    pol.reset()
    a1 = pol.act(obs[0])
    pol.act(obs[1])
    pol.reset()
    np.testing.assert_allclose(pol.act(obs[0]), a1)
    assert np.all(np.abs(a1) <= 1.0)
    with pytest.raises(ValueError, match="expects 10"):
        pol.act(np.zeros(9, np.float32))
    # from_bytes (PolicyWeights.data) gives the same policy
    pol2 = LearnedPolicy.from_bytes(path.read_bytes())
    np.testing.assert_allclose(pol2.act(obs[0]), a1)


def test_refuses_truncated(tmp_path):
    path, *_ = _make(tmp_path)
    data = path.read_bytes()
    for cut in (0, 4, 8, 100, len(data) // 2, len(data) - 1):
        bad = tmp_path / f"cut{cut}.safetensors"
        bad.write_bytes(data[:cut])
        with pytest.raises(CheckpointError):
            LearnedPolicy.from_checkpoint(bad)
    with pytest.raises(CheckpointError):
        LearnedPolicy.from_checkpoint(tmp_path / "missing.safetensors")


def test_refuses_corrupt(tmp_path):
    path, *_ = _make(tmp_path)
    data = bytearray(path.read_bytes())
    data[-10] ^= 0xFF  # flip bits in the tensor data
    bad = tmp_path / "flip.safetensors"
    bad.write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match="checksum"):
        LearnedPolicy.from_checkpoint(bad)
    junk = tmp_path / "junk.safetensors"
    junk.write_bytes(b"\x10\x00\x00\x00\x00\x00\x00\x00not json at all!" + b"x" * 50)
    with pytest.raises(CheckpointError):
        LearnedPolicy.from_checkpoint(junk)


def test_refuses_wrong_shape(tmp_path):
    path, m, norm, _ = _make(tmp_path)
    tensors, meta = load_checkpoint(path)
    tensors["model.actor_mean.weight"] = torch.zeros(5, 6)  # action_dim 5 instead of 4
    bad = tmp_path / "shape.safetensors"
    bad.write_bytes(to_bytes(tensors, meta))  # valid file, valid checksum, wrong shape
    with pytest.raises(CheckpointError, match="wrong shape"):
        LearnedPolicy.from_checkpoint(bad)
    tensors, meta = load_checkpoint(path)
    meta["model"]["obs_dim"] = 11  # metadata says 11 inputs, tensors have 10
    bad.write_bytes(to_bytes(tensors, meta))
    with pytest.raises(CheckpointError):
        LearnedPolicy.from_checkpoint(bad)
    tensors, meta = load_checkpoint(path)
    del tensors["model.critic.bias"]
    bad.write_bytes(to_bytes(tensors, meta))
    with pytest.raises(CheckpointError, match="missing"):
        LearnedPolicy.from_checkpoint(bad)
    tensors, meta = load_checkpoint(path)
    tensors["obs_norm.mean"] = torch.zeros(3, dtype=torch.float64)
    bad.write_bytes(to_bytes(tensors, meta))
    with pytest.raises(CheckpointError, match="normaliser"):
        LearnedPolicy.from_checkpoint(bad)


def test_optimizer_state_round_trip(tmp_path):
    path, m, norm, opt = _make(tmp_path, optimizer=True)
    tensors, meta = load_checkpoint(path)
    m2, _ = build_model(tensors, meta)
    opt2 = torch.optim.Adam(m2.parameters(), lr=1e-3)
    load_optimizer_state(opt2, tensors, meta)
    s1, s2 = opt.state_dict()["state"], opt2.state_dict()["state"]
    assert s1.keys() == s2.keys()
    for k in s1:
        for name in ("exp_avg", "exp_avg_sq", "step"):
            torch.testing.assert_close(torch.as_tensor(s1[k][name]).float(), torch.as_tensor(s2[k][name]).float())


def test_next_save_removes_the_temporary_of_a_killed_writer(tmp_path):
    import os
    import subprocess
    import sys

    from ppo_gru_agent.checkpoint import atomic_write

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()  # its pid no longer runs: what a SIGKILLed trainer leaves is a temporary named after it
    target = tmp_path / "last.safetensors"
    stale = tmp_path / f"last.safetensors.tmp-{dead.pid}"
    alive = tmp_path / f"last.safetensors.tmp-{os.getppid()}"  # a writer that still runs keeps its file
    other = tmp_path / f"best.safetensors.tmp-{dead.pid}"  # another file's temporaries are left to its saves
    for f in (stale, alive, other):
        f.write_bytes(b"partial")
    atomic_write(target, b"new")
    assert target.read_bytes() == b"new"
    assert not stale.exists() and alive.exists() and other.exists()
