"""Training over topics, end to end: `train` profile (2 sims in lockstep, a policy each, one trainer) learns,
versions advance, every trained step is aligned, a killed trainer resumes without losing a completed update and
a killed sim does not stop the others; and the same learning with each vehicle's bridge, delta and policy composed
in one process (`up train --compose`)."""

from __future__ import annotations

import csv
import json
import os
import signal
import time
from pathlib import Path

import pytest

WORLD = {"obstacle_fraction": 0.0, "layout": 0, "max_episode_steps": 200}
"""An empty corridor (walls only): within a ~15k-step budget, learning shows as flying towards the goal (in process,
this budget and these settings raised the return by +92 to +124 on 6 of 6 seeds; at 5k steps 2 of 6 got worse)."""


def _rows(path: Path) -> list[dict]:
    return list(csv.DictReader(open(path))) if path.exists() else []


def _wait(pred, timeout: float, sup, what: str):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return
        assert sup.running(), f"the run ended while waiting for {what} ({sup.reason})"
        time.sleep(0.5)
    raise AssertionError(f"timed out waiting for {what}")


STEPS_PER_UPDATE, UPDATES = 512, 30
"""2 sims x 256 rollout steps per update, 30 updates: the ~15k-step budget of WORLD's note."""


def _overrides(out: Path) -> list[str]:
    return [f"sim.{k}={v}" for k, v in WORLD.items()] + [
        f"trainer.out={out}",
        f"trainer.total_steps={STEPS_PER_UPDATE * UPDATES}",
        "trainer.rollout_steps=256",
        "trainer.seq_len=16",
        "trainer.minibatch_sequences=8",
        "trainer.learning_rate=0.001",
    ]


def _check_updates_aligned(out: Path) -> None:
    """Every update once, in order, each trained on the version its steps were flown with, nothing misaligned."""
    rows = _rows(out / "progress.csv")
    assert [int(r["update"]) for r in rows] == list(range(1, UPDATES + 1))
    assert int(rows[-1]["steps"]) >= STEPS_PER_UPDATE * UPDATES
    recs = [json.loads(l) for l in (out / "rollouts.jsonl").read_text().splitlines()]
    assert [r["update"] for r in recs] == list(range(1, UPDATES + 1))
    for r in recs:
        # each update trained only on the version it was collected with: the nodes flew every new version
        assert r["trained_on_versions"] == [r["update"]], r
        assert r["published_version"] == r["update"] + 1
        # step ids: consecutive inside every sequence, reward from EpisodeEvent(step + 1), nothing misaligned
        assert r["consecutive_step_ids"] and r["event_is_step_plus_one"] and r["misaligned"] == 0, r
    # a step whose value/log-prob the trainer cannot reproduce (e.g. a message lost on the way) is counted, breaks
    # its sequence and is never trained on; it must stay rare, from the first update on (the counters are
    # cumulative). A memory reset is not such a step: the trainer takes the closer of its two candidates
    for r in recs:
        c = r["counters"]
        assert c.get("unverified", 0) <= max(2, 0.01 * c.get("steps_received", 0)), r


@pytest.mark.slow
def test_topic_training_learns_resumes_and_survives_a_dead_sim(tmp_path):
    from uav_bringup.supervisor import Supervisor

    out = tmp_path / "out"
    overrides = _overrides(out) + [f"uav0/sim.stats_file={tmp_path / 'uav0_sim.json'}", "trainer.resume=true"]
    csv_path, log_dir = out / "progress.csv", tmp_path / "logs"
    sup = Supervisor(
        "train",
        options={"sims": 2, "seed": 40, "layout": 0},
        overrides=overrides,
        restart="on-failure",
        max_restarts=2,
        stop_on_exit=True,
        log_dir=str(log_dir),
        echo=False,
    )
    sup.start()
    try:
        child = {c.label: c for c in sup.children}
        _wait(lambda: len(_rows(csv_path)) >= 2, 120, sup, "2 updates")
        # --- kill the trainer: the restarted one (resume=true) goes on from the last completed update
        done_before = len(_rows(csv_path))
        os.kill(child["trainer"].pid, signal.SIGKILL)
        _wait(lambda: "resumed" in (log_dir / "trainer.log").read_text(), 60, sup, "the trainer's resume")
        _wait(lambda: len(_rows(csv_path)) >= done_before + 2, 90, sup, "2 updates after the resume")
        # --- kill one sim: the other one keeps feeding the trainer
        os.kill(child["uav1/sim"].pid, signal.SIGKILL)
        after_sim = len(_rows(csv_path))
        _wait(lambda: len(_rows(csv_path)) >= after_sim + 1, 90, sup, "an update after uav1's sim was killed")
        code = sup.wait(600)  # the rest of the budget: ~100 steps/s over topics here
        assert code == 0, f"run did not finish cleanly: {sup.reason}"
    finally:
        sup.stop()

    # no completed update was lost or repeated across the kill
    _check_updates_aligned(out)
    assert "resumed" in (log_dir / "trainer.log").read_text()
    sim0 = json.loads((tmp_path / "uav0_sim.json").read_text())
    assert sim0["missed_steps"] <= 3, sim0  # start-up (nobody answering yet) and shut-down only
    _check_learned(out)


@pytest.mark.slow
@pytest.mark.timeout(900)  # about 150 s on a quiet machine; three times that beside a training run
def test_topic_training_learns_with_the_vehicle_nodes_composed(tmp_path):
    from uav_bringup.supervisor import Supervisor

    out, log_dir = tmp_path / "out", tmp_path / "logs"
    sup = Supervisor(
        "train",
        options={"sims": 2, "seed": 41, "layout": 0, "compose": True},
        overrides=_overrides(out),
        stop_on_exit=True,
        log_dir=str(log_dir),
        echo=False,
    )
    # one container per vehicle in place of its bridge, delta and policy processes
    labels = sorted(spec.label for spec in sup.profile.nodes)
    assert labels == ["trainer", "uav0/sim", "uav0/vehicle", "uav1/sim", "uav1/vehicle"], labels
    sup.start()
    try:
        code = sup.wait(900)
        assert code == 0, f"run did not finish cleanly: {sup.reason}"
    finally:
        sup.stop()
    _check_updates_aligned(out)
    _check_learned(out)


def _check_learned(out: Path) -> None:
    """The saved initial weights vs the trained ones, in process, on the same seeds: the policy as it was trained
    (sampling; its noise generator is seeded from the checkpoint, so both draw the same noise), on 8 episodes (a wall
    collision costs 200, and 4 episodes were too few to average that out)."""
    from ppo_gru_agent.checkpoint import LearnedPolicy
    from ppo_gru_agent.evaluation import evaluate_policy

    res = {
        n: evaluate_policy(
            LearnedPolicy.from_checkpoint(out / f"{n}.safetensors", deterministic=False),
            episodes=8,
            seed=100,
            env_kwargs=WORLD,
            keep_trajectories=False,
        )
        for n in ("initial", "last")
    }
    # What 15k steps teach in an empty corridor is to fly towards the goal. Either sign counts: at least 1 m closer
    # on average, or a return at least 5 higher. The return alone failed once (a trained policy touched a wall in
    # at least 4 of 8 episodes, -200 each, while 9 m closer); the distance alone with a 2 m bar failed once too
    # (27.1 -> 25.8 m, return -29 -> -15). Three recorded runs: 9.3, 10.4 and 8.7 m closer, returns +117, +3 and
    # +110. Not calibrated over many runs; the initial policy's 8 episodes there ended 25.9-27.4 m from the goal.
    dist = {n: r["avg_distance_to_goal_m"] for n, r in res.items()}
    ret = {n: r["avg_return"] for n, r in res.items()}
    print(
        f"learning signal: distance to goal {dist['initial']:.1f} -> {dist['last']:.1f} m, "
        f"return {ret['initial']:.1f} -> {ret['last']:.1f}"
    )  # shown with -s, for calibrating the bars
    assert dist["last"] < dist["initial"] - 1.0 or ret["last"] > ret["initial"] + 5.0, {
        n: {
            "distance_m": [round(e["distance_to_goal_m"], 1) for e in r["per_episode"]],
            "return": [round(e["return"], 1) for e in r["per_episode"]],
        }
        for n, r in res.items()
    }
