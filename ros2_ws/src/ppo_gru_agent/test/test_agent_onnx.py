import numpy as np
import onnx
import pytest
import torch

from ppo_gru_agent.checkpoint import LearnedPolicy, save_checkpoint
from ppo_gru_agent.export_onnx import check_parity, export
from ppo_gru_agent.model import ModelConfig, RecurrentActorCritic
from ppo_gru_agent.normalizer import RunningNormalizer


@pytest.mark.parametrize("rnn", ["gru", "lstm"])
def test_onnx_parity_50_steps(tmp_path, rnn):
    torch.manual_seed(1)
    m = RecurrentActorCritic(ModelConfig(obs_dim=369, rnn_type=rnn))
    with torch.no_grad():  # non-trivial heads so the check is meaningful
        m.actor_mean.weight.mul_(100.0)
    norm = RunningNormalizer(369)
    norm.update(np.random.default_rng(0).uniform(-1, 1, (500, 369)) * np.linspace(0.01, 1, 369))
    ck = tmp_path / "p.safetensors"
    save_checkpoint(ck, m, norm, {"variant": rnn, "policy_env_kwargs": {"delta_lidar": False}})
    pol = LearnedPolicy.from_checkpoint(ck)
    path = export(pol, tmp_path / "p.onnx")
    model = onnx.load(str(path))
    names_in = [i.name for i in model.graph.input]
    names_out = [o.name for o in model.graph.output]
    if rnn == "lstm":
        assert names_in == ["obs", "h_in", "c_in"] and names_out == ["action_mean", "value", "h_out", "c_out"]
    else:
        assert names_in == ["obs", "h_in"] and names_out == ["action_mean", "value", "h_out"]
    assert any(p.key == "deltanav_meta" for p in model.metadata_props)
    obs = np.random.default_rng(2).uniform(-1, 1, (50, 369)).astype(np.float32)
    assert check_parity(pol, path, steps=50, observations=obs) < 1e-4
