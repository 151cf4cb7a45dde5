"""The learner behind trainer_node (no ROS): an update from verified streams writes TensorBoard as train does, and
the console line carries trained steps, rate, stale share and version."""

import numpy as np

from ppo_gru_agent.checkpoint import LearnedPolicy
from ppo_gru_agent.topic_rollouts import EventMsg, StepMsg
from ppo_gru_agent.topic_trainer import TopicTrainer, observation_dim, progress_line


def feed(trainer, lane, policy, version, rng, first_step, n, ep_len=12):
    dim = observation_dim(trainer.variant)
    policy.reset()
    for k in range(first_step, first_step + n):
        obs = rng.normal(size=dim).astype(np.float32)
        if (k - first_step) % ep_len == 0:
            policy.reset()
        _, v, lp, sample = policy.step_sample(obs)
        trainer.builder.add_step(
            lane, StepMsg(k, version, obs, sample, np.float32(lp).item(), np.float32(v).item(), True)
        )
        done = (k - first_step + 1) % ep_len == 0
        trainer.builder.add_event(lane, EventMsg(k + 1, (k - first_step) // ep_len, 0.1, False, done))


def test_update_writes_tensorboard_and_a_progress_line(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    ppo = {"rollout_steps": 32, "seq_len": 8, "minibatch_sequences": 2, "num_epochs": 1, "total_steps": 128}
    trainer = TopicTrainer("gru", 0, tmp_path, ["/a"], ppo, log=lambda _: None, tensorboard=True)
    rng = np.random.default_rng(0)
    version, data, _ = trainer.weights()
    feed(trainer, "/a", LearnedPolicy.from_bytes(data, deterministic=False), version, rng, 0, 40)
    # steps of a version the trainer no longer trains on: received, dropped as stale
    trainer.builder.current_version = version + 1
    trainer.builder.bank.add(version + 1, trainer.builder.bank.get(version))
    feed(trainer, "/a", LearnedPolicy.from_bytes(data, deterministic=False), version, rng, 40, 8)
    trainer.builder.current_version = version
    assert trainer.ready()
    row = trainer.train_once()
    trainer.write_summary()
    assert row["trained_steps"] == 40 and row["policy_version"] == 2
    assert 0 < row["stale_share"] < 1  # 8 of the 48 steps received
    line = progress_line(row, 128)
    assert line.startswith("update 1: 40/128 steps trained (+40)") and "stale 16.7 %" in line, line
    assert "steps/s" in line and "published version 2" in line
    events = EventAccumulator(str(tmp_path / "tb"))
    events.Reload()
    tags = set(events.Tags()["scalars"])
    assert {
        "train/ep_reward_mean",
        "train/value_loss",
        "train/sps",
        "train/policy_version",
        "topics/stale_share",
    } <= tags, tags
    assert [e.step for e in events.Scalars("train/value_loss")] == [40]
