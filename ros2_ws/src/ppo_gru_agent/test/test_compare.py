import json

import pytest

from ppo_gru_agent.compare import main as compare_main
from ppo_gru_agent.train import main as train_main


@pytest.mark.slow
def test_compare_trains_evaluates_and_writes_the_table(tmp_path):
    runs, out = tmp_path / "runs", tmp_path / "results"
    assert train_main(["--variant", "gru", "--seed", "0", "--total-steps", "512", "--num-envs", "2",
                       "--workers", "1", "--rollout-steps", "256", "--out", str(runs / "gru_s0"),
                       "--eval-every", "1000000000", "--no-progress"]) == 0
    assert compare_main(["--variants", "gru", "--seeds", "0", "--total-steps", "512", "--skip-train",
                         "--episodes", "1", "--runs-dir", str(runs), "--out", str(out)]) == 0
    rec = json.loads((out / "gru_s0.json").read_text())
    for key in ("variant", "seed", "training_time_min", "env_steps", "param_count", "machine", "eval"):
        assert key in rec
    assert set(rec["eval"]) == {"corridor", "tunnel"}
    md = (out / "comparison.md").read_text()
    assert "PPO-GRU" in md and "follow-the-gap" in md and "success rate %" in md
    assert (out / "trajectories_gru_corridor.png").exists() and (out / "baseline.json").exists()
