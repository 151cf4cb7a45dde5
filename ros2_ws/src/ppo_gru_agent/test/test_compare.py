"""``compare``: its statistics, and a plan killed in the middle of a run that finishes on ``--resume``."""

import csv
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from ppo_gru_agent.compare import RUN_SETS, SETS_BY_NAME, main as compare_main, plan, update_readme
from ppo_gru_agent.statistics import bootstrap_mean, paired_bootstrap_difference, wilson_interval

TINY = [
    "--total-steps",
    "2048",
    "--test-episodes",
    "2",
    *[
        f"--train-arg={a}"
        for a in (
            "--num-envs",
            "2",
            "--workers",
            "0",
            "--rollout-steps",
            "64",
            "--seq-len",
            "16",
            "--minibatch-sequences",
            "2",
            "--eval-every",
            "1024",
            "--eval-episodes",
            "1",
            "--no-tensorboard",
        )
    ],
]


def test_wilson_interval_matches_the_closed_form():
    lo, hi = wilson_interval(81, 100)  # textbook value: 0.7222 .. 0.8748
    assert lo == pytest.approx(0.7222, abs=1e-4) and hi == pytest.approx(0.8748, abs=1e-4)
    assert wilson_interval(0, 200)[0] == 0.0 and 0.0 < wilson_interval(0, 200)[1] < 0.02
    assert wilson_interval(200, 200)[1] == 1.0
    assert all(np.isnan(wilson_interval(0, 0)))


def test_bootstrap_intervals_cover_the_pooled_mean_and_shrink_with_episodes():
    rng = np.random.default_rng(1)
    small = [rng.random(20) < 0.8 for _ in range(3)]
    large = [rng.random(400) < 0.8 for _ in range(3)]
    for data in (small, large):
        m, lo, hi = bootstrap_mean(data)
        assert lo <= m <= hi and m == pytest.approx(np.mean(data))
    assert (bootstrap_mean(large)[2] - bootstrap_mean(large)[1]) < (bootstrap_mean(small)[2] - bootstrap_mean(small)[1])
    with pytest.raises(ValueError):
        bootstrap_mean([[1.0, 0.0], [1.0]])


def test_paired_difference_uses_the_pairing():
    # b fails exactly where a fails, plus 10 more episodes: paired, the difference is +10 points and its interval
    # excludes 0 even though each policy's own interval is wide
    rng = np.random.default_rng(2)
    a = rng.random(200) < 0.7
    b = a.copy()
    b[np.flatnonzero(a)[:20]] = False
    d, lo, hi = paired_bootstrap_difference([a], [b])
    assert d == pytest.approx(0.1) and 0.05 < lo <= d <= hi < 0.15
    d0, lo0, hi0 = paired_bootstrap_difference([a], [a])
    assert d0 == lo0 == hi0 == 0.0
    with pytest.raises(ValueError):
        paired_bootstrap_difference([a], [b[:100]])


def test_the_plan_trains_every_variant_seed_before_the_next_seed_and_ablations_last():
    runs = plan(list(RUN_SETS), 3, 2)
    assert len(runs) == 13
    assert [r.name for r in runs[:4]] == ["gru_delta_s0", "gru_s0", "lstm_s0", "gru_delta_s1"]
    assert all(r.run_set.ablation for r in runs[9:]) and not any(r.run_set.ablation for r in runs[:9])
    noguide, raw = SETS_BY_NAME["gru_delta_noguide"], SETS_BY_NAME["gru_delta_raw"]
    assert "--guide" not in noguide.train_args and "0.01" in noguide.train_args
    assert "delta_registration=False" in raw.train_args


def _progress_steps(run_dir):
    with open(run_dir / "progress.csv") as f:
        return [int(float(r["steps"])) for r in csv.DictReader(f)]


@pytest.mark.slow
def test_compare_killed_in_a_run_resumes_it_and_redoes_nothing(tmp_path):
    runs, out = tmp_path / "runs", tmp_path / "out"
    no_figures = [
        "--sets",
        "gru",
        "--variant-seeds",
        "2",
        *TINY,
        "--runs-dir",
        str(runs),
        "--out",
        str(out),
        "--stages",
        "train",
        "test",
        "report",
    ]
    args = [*no_figures, "figures"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "ppo_gru_agent.compare", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    second = runs / "gru_s1"
    deadline = time.time() + 240
    try:  # kill -9 while the second run is part way: the first is trained and tested by then
        while time.time() < deadline and proc.poll() is None:
            if (second / "progress.csv").exists() and len(_progress_steps(second)) >= 3:
                break
            time.sleep(0.05)
        assert proc.poll() is None, proc.stdout.read().decode()[-3000:]
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    time.sleep(1.0)  # the training child gets SIGTERM from its parent's death
    steps_at_kill = _progress_steps(second)
    assert 0 < steps_at_kill[-1] < 2048
    first_files = [
        runs / "gru_s0" / "summary.json",
        out / "test" / "gru_s0.best.tunnel.json",
        out / "test" / "baseline.corridor.json",
    ]
    mtimes = [f.stat().st_mtime_ns for f in first_files]

    assert compare_main([*args, "--resume"]) == 0
    assert [f.stat().st_mtime_ns for f in first_files] == mtimes  # not retrained, not retested
    log = (second / "train.log").read_text()
    assert "resumed" in log and "at step 0 " not in log
    steps = _progress_steps(second)
    assert steps == sorted(set(steps)) and steps[-1] == 2048 and steps[0] == 128
    report = json.loads((out / "summary.json").read_text())
    gru = report["sets"]["gru"]
    assert gru["seeds"] == [0, 1] and gru["env_steps"] == [2048, 2048] and gru["complete"]
    for world in ("corridor", "tunnel"):
        w = gru[world]
        assert w["episodes"] == 4 and w["test_seed_start"] == 7_000_000
        assert w["success_ci95"][0] <= w["success_rate"] <= w["success_ci95"][1]
        assert "avg_collisions" in w and "last" in w
        assert "gru - baseline" in report["paired"]["best"][world]
    assert (out / "runs" / "gru_s1" / "best.safetensors").exists()
    for fig in ("learning_curves_steps.png", "trajectories_tunnel.png", "delta_lidar.png"):
        assert (out / "figures" / fig).stat().st_size > 10_000
    assert "PPO-GRU" in (out / "comparison.md").read_text()

    readme = tmp_path / "README.md"
    readme.write_text("intro\n<!-- paper-comparison-table -->\nold table\n<!-- /paper-comparison-table -->\nrest\n")
    update_readme(readme, report)
    text = readme.read_text()
    assert "old table" not in text and "| PPO-GRU | 2 x 2 |" in text
    assert text.startswith("intro\n") and text.endswith("<!-- /paper-comparison-table -->\nrest\n")

    # a fresh clone has the results but no runs folder: nothing is retrained or retested
    import shutil

    shutil.rmtree(runs)
    record = out / "runs" / "gru_s1" / "summary.json"
    before = [record.stat().st_mtime_ns, (out / "test" / "gru_s1.last.corridor.json").stat().st_mtime_ns]
    assert compare_main(no_figures) == 0
    assert not runs.exists() or not any(runs.iterdir())
    assert [record.stat().st_mtime_ns, (out / "test" / "gru_s1.last.corridor.json").stat().st_mtime_ns] == before
    assert json.loads((out / "summary.json").read_text())["sets"]["gru"]["seeds"] == [0, 1]
    shutil.copytree(out / "runs", runs)

    # without --resume, a runs folder with runs in it is refused rather than mixed into a new comparison
    assert compare_main(args) == 2
