import json

import numpy as np
import pytest

import ppo_gru_agent.evaluate as ev
from ppo_gru_agent.checkpoint import CheckpointError, LearnedPolicy, save_checkpoint
from ppo_gru_agent.model import ModelConfig, RecurrentActorCritic
from ppo_gru_agent.normalizer import RunningNormalizer


@pytest.fixture
def ckpt(tmp_path):
    m = RecurrentActorCritic(ModelConfig(obs_dim=729))
    p = tmp_path / "gd.safetensors"
    save_checkpoint(
        p,
        m,
        RunningNormalizer(729),
        {"variant": "gru_delta", "name": "gru_delta", "policy_env_kwargs": {"delta_lidar": True}},
    )
    return p


def test_cli_calls_evaluation_with_contract_arguments(tmp_path, ckpt, monkeypatch, capsys):
    import ppo_gru_agent.evaluation as evaluation

    calls = {}

    def fake_evaluate_policy(policy, world, episodes, seed, env_kwargs, progress):
        calls.update(policy=policy, world=world, episodes=episodes, seed=seed, env_kwargs=env_kwargs)
        for i in range(episodes):  # the progress bar advances once per episode
            progress(i, {"success": i == 0})
        assert np.all(np.abs(policy.act(np.zeros(729, np.float32))) <= 1)
        return {
            "success_rate": 0.5,
            "avg_collisions": 1.0,
            "episodes": episodes,
            "seed": seed,
            "world": world,
            "per_episode": [],
        }

    def fake_plot(result, path):
        open(path, "wb").write(b"png")

    monkeypatch.setattr(evaluation, "evaluate_policy", fake_evaluate_policy)
    monkeypatch.setattr(evaluation, "plot_trajectories", fake_plot)
    out = tmp_path / "out.json"
    rc = ev.main(
        [
            "--policy",
            str(ckpt),
            "--world",
            "tunnel",
            "--episodes",
            "3",
            "--seed",
            "42",
            "--env-arg",
            "lidar_noise_std=0.03",
            "--env-arg",
            "layout=0",
            "--json",
            str(out),
            "--plot",
            str(tmp_path / "t.png"),
        ]
    )
    assert rc == 0
    assert isinstance(calls["policy"], LearnedPolicy)
    assert calls["world"] == "tunnel" and calls["episodes"] == 3 and calls["seed"] == 42
    assert calls["env_kwargs"] == {"delta_lidar": True, "lidar_noise_std": 0.03, "layout": 0}
    res = json.loads(out.read_text())
    assert res["success_rate"] == 0.5 and res["policy"] == "gru_delta"
    assert (tmp_path / "t.png").exists()
    err = capsys.readouterr().err  # the progress bar: episodes done, successes so far
    assert "3/3" in err and "1/3 reached the goal" in err


def test_policy_resolution(tmp_path, ckpt, monkeypatch):
    with pytest.raises(CheckpointError, match="no shipped checkpoint"):
        monkeypatch.setattr(ev, "SHIPPED_DIR", tmp_path / "nowhere")
        ev.load_policy("lstm")
    monkeypatch.undo()
    shipped = tmp_path / "ship"
    shipped.mkdir()
    (shipped / "gru_delta.safetensors").write_bytes(ckpt.read_bytes())
    monkeypatch.setattr(ev, "SHIPPED_DIR", shipped)
    assert ev.load_policy("gru_delta").variant == "gru_delta"
    base = ev.load_policy("baseline")
    assert hasattr(base, "act") and hasattr(base, "reset")
    bad = tmp_path / "bad.safetensors"
    bad.write_bytes(ckpt.read_bytes()[:200])
    assert ev.main(["--policy", str(bad), "--episodes", "1"]) == 2


def test_the_three_variants_are_shipped():
    from ppo_gru_agent import VARIANTS

    for name in VARIANTS:
        pol = LearnedPolicy.from_checkpoint(ev.shipped_checkpoint(name))
        assert pol.variant == name and pol.obs_dim == (729 if name == "gru_delta" else 369)
