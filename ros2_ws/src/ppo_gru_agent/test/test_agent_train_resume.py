import csv
import json

import pytest
import torch

from ppo_gru_agent.checkpoint import LearnedPolicy, load_checkpoint
from ppo_gru_agent.train import main as train_main
from toy_envs import cue_train_args

COMMON = cue_train_args(eval_every=512, eval_episodes=3, seed=3)


def train_in_process(out, total_steps: int, *extra: str) -> int:
    """``train`` on the cue env with its envs in this process: the exit code."""
    return train_main(COMMON + ["--total-steps", str(total_steps), "--workers", "0", "--out", str(out), *extra])


def _steps(path):
    return [int(r["steps"]) for r in csv.DictReader(open(path))]


def test_train_then_resume_continues_counters(tmp_path):
    out = tmp_path / "run"
    # first run: 4 updates of 256 steps, env workers in 2 subprocesses
    assert train_main(COMMON + ["--total-steps", "1024", "--workers", "2", "--out", str(out)]) == 0
    _, meta1 = load_checkpoint(out / "last.safetensors")
    assert meta1["steps"] == 1024 and meta1["num_updates"] == 4
    assert (out / "best.safetensors").exists() and (out / "summary.json").exists()
    assert _steps(out / "progress.csv") == [256, 512, 768, 1024]

    # a kill after the CSV row but before the checkpoint: the stale row must go on resume
    with open(out / "progress.csv", "a") as f:
        f.write("5,1280" + "," * 21 + "\n")

    # second run: --resume to a larger budget (in-process envs), the step counter continues
    assert (
        train_main(
            [
                "--out",
                str(out),
                "--resume",
                "--total-steps",
                "2048",
                "--workers",
                "0",
                "--no-progress",
                "--no-tensorboard",
            ]
        )
        == 0
    )
    tensors, meta2 = load_checkpoint(out / "last.safetensors")
    assert meta2["steps"] == 2048 and meta2["num_updates"] == 8 and meta2["policy_version"] == 8
    assert meta2["config"]["rollout_steps"] == 64 and meta2["config"]["num_envs"] == 4  # stored config kept
    assert meta2["config"]["total_steps"] == 2048  # override applied
    assert meta2["wall_time_s"] > meta1["wall_time_s"]
    assert any(k.startswith("optim.") for k in tensors)
    assert _steps(out / "progress.csv") == [256 * i for i in range(1, 9)]
    assert _steps(out / "eval.csv") == [512, 1024, 1536, 2048]  # no extra evaluation right after the resume
    summary = json.loads((out / "summary.json").read_text())
    assert summary["env_steps"] == 2048 and summary["variant"] == "gru" and summary["param_count"] > 0
    pol = LearnedPolicy.from_checkpoint(out / "best.safetensors")
    assert pol.variant == "gru" and pol.obs_dim == 3

    # resuming a finished run is a no-op that keeps the counters
    assert train_main(["--out", str(out), "--resume", "--no-progress", "--no-tensorboard", "--workers", "0"]) == 0
    assert load_checkpoint(out / "last.safetensors")[1]["steps"] == 2048


def test_init_from_starts_a_new_run_from_a_checkpoints_weights(tmp_path):
    src = tmp_path / "src"
    assert train_in_process(src, 512) == 0
    src_tensors, _ = load_checkpoint(src / "last.safetensors")

    # learning rate 0: the new run's weights can only be the source's if they were loaded
    out = tmp_path / "ft"
    assert train_in_process(out, 256, "--learning-rate", "0", "--init-from", str(src / "last.safetensors")) == 0
    tensors, meta = load_checkpoint(out / "last.safetensors")
    assert meta["steps"] == 256 and meta["num_updates"] == 1  # counters start from 0
    assert meta["init_from"]["path"] == str(src / "last.safetensors") and meta["init_from"]["steps"] == 512
    weights = [k for k in tensors if k.startswith("model.")]
    assert weights and all(torch.equal(tensors[k], src_tensors[k]) for k in weights)

    # a checkpoint of another model is refused with a message, not loaded halfway
    bad = tmp_path / "bad"
    assert train_in_process(bad, 256, "--rnn-hidden", "32", "--init-from", str(src / "last.safetensors")) == 2
    with pytest.raises(SystemExit) as refused:  # a missing file is a usage error of the command line
        train_in_process(bad, 256, "--init-from", str(tmp_path / "missing.safetensors"))
    assert refused.value.code == 2
    not_a_checkpoint = tmp_path / "notes.safetensors"
    not_a_checkpoint.write_text("not a checkpoint")
    assert train_in_process(bad, 256, "--init-from", str(not_a_checkpoint)) == 2
