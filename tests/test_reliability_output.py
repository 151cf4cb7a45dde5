"""Output faults: a trainer killed with -9 mid-update resumes with nothing lost; a read-only or full output
folder stops ``train`` and ``record`` with a clear error before any work, leaving no half-written checkpoint or
bag. "Full" is a 1 MiB tmpfs where this runs as root with mount rights, else a 1 MiB file-size limit
(``ulimit -f``) on the subprocess; read-only is a read-only tmpfs (root ignores file modes), else mode 0555."""

import contextlib
import csv
import json
import os
import resource
import signal
import subprocess
import time
from pathlib import Path

import pytest

from graph_helpers import ROOT
from reliability_helpers import note
from toy_envs import cue_train_args

TRAIN = [*cue_train_args(eval_every=100000, eval_episodes=2, seed=5), "--workers", "0"]
ENV = dict(os.environ, DELTANAV_NO_SETUP="1", PYTHONUNBUFFERED="1")


def _run(pkg, exe, *args, preexec=None, timeout=120):
    return subprocess.run(
        [str(ROOT / "deltanav"), "run", pkg, exe, *args],
        env=ENV,
        capture_output=True,
        text=True,
        timeout=timeout,
        preexec_fn=preexec,
    )


def _mount(path: Path, opts: str) -> bool:
    path.mkdir(parents=True, exist_ok=True)
    if os.geteuid() != 0:
        return False
    return subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(path)], capture_output=True).returncode == 0


@contextlib.contextmanager
def bad_folder(tmp_path: Path, kind: str):
    """-> (folder, preexec_fn or None, how) for kind 'read-only' or 'full'."""
    d = tmp_path / kind
    mounted = _mount(d, "ro,size=1m" if kind == "read-only" else "size=1m")
    try:
        if mounted:
            yield d, None, f"tmpfs ({'ro' if kind == 'read-only' else 'size=1m'})"
        elif kind == "read-only":
            d.chmod(0o555)
            yield d, None, "mode 0555"
        else:
            yield d, lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (1 << 20, 1 << 20)), "ulimit -f 1 MiB"
    finally:
        if mounted:
            subprocess.run(["umount", str(d)], capture_output=True)
        else:
            d.chmod(0o755)


@pytest.mark.parametrize("kind", ["read-only", "full"])
def test_train_and_record_refuse_a_bad_output_folder_before_work(tmp_path, kind):
    with bad_folder(tmp_path, kind) as (d, preexec, how):
        t0 = time.monotonic()
        r = _run("ppo_gru_agent", "train", *TRAIN, "--total-steps", "512", "--out", str(d / "run"), preexec=preexec)
        assert r.returncode == 2, r.stdout + r.stderr
        # a folder that cannot be written is refused with the command line (argparse), a full one by the probe
        # write before the run starts; either way one clear line naming the folder
        refused_early = "argument --out" in r.stderr and str(d / "run") in r.stderr
        assert refused_early or ("cannot take" in r.stderr and "nothing was started" in r.stderr), r.stderr
        assert "Traceback" not in r.stderr
        left = [p.name for p in d.rglob("*") if p.is_file()]
        assert not left, f"train left files behind: {left}"
        note(
            "output",
            "fault",
            f"train --out on a {kind} folder ({how})",
            1,
            f"exit 2 after {time.monotonic() - t0:.1f} s with a clear error, no file written",
        )
        r = _run("uav_bringup", "record", "-o", str(d / "bag"), "scan", preexec=preexec, timeout=60)
        assert r.returncode == 2, r.stdout + r.stderr
        refused_early = "argument -o/--output" in r.stderr and str(d / "bag") in r.stderr
        assert refused_early or ("cannot record to" in r.stderr and "not recording" in r.stderr), r.stderr
        assert not (d / "bag").exists() or not any((d / "bag").iterdir())
        note("output", "fault", f"record -o on a {kind} folder ({how})", 1, "exit 2 with a clear error, no bag started")


@pytest.mark.slow
def test_trainer_killed_mid_update_resumes_with_nothing_lost(tmp_path):
    out = tmp_path / "run"
    cmd = [str(ROOT / "deltanav"), "run", "ppo_gru_agent", "train", *TRAIN, "--total-steps", "4096", "--out", str(out)]
    p = subprocess.Popen(cmd, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    side = out / "last.json"
    try:
        end = time.monotonic() + 120
        while time.monotonic() < end:
            try:
                if json.loads(side.read_text()).get("steps", 0) >= 768:
                    break
            except (OSError, ValueError):
                pass
            time.sleep(0.05)
        else:
            pytest.fail("no checkpoint at 768 steps")
        time.sleep(0.15)  # somewhere inside the next update (or its checkpoint write)
        os.killpg(p.pid, signal.SIGKILL)
        p.wait(10)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    from ppo_gru_agent.checkpoint import load_checkpoint

    _, meta = load_checkpoint(out / "last.safetensors")  # loads: never half-written
    killed_at = meta["steps"]
    r = _run(
        "ppo_gru_agent",
        "train",
        "--out",
        str(out),
        "--resume",
        "--no-progress",
        "--no-tensorboard",
        "--workers",
        "0",
        timeout=240,
    )
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert f"resumed {out / 'last.safetensors'} at step {killed_at}" in r.stdout
    _, meta2 = load_checkpoint(out / "last.safetensors")
    assert meta2["steps"] == 4096 and meta2["num_updates"] == 16
    steps = [int(float(row["steps"])) for row in csv.DictReader(open(out / "progress.csv"))]
    assert steps == [256 * i for i in range(1, 17)], steps  # every update once: none lost, none twice
    assert not list(out.glob("*.tmp-*")), "a partial checkpoint file was left behind"
    note(
        "output",
        "fault",
        "kill -9 the trainer mid-update",
        1,
        f"checkpoint at step {killed_at} intact; --resume went on to 4096 with every update logged once",
    )
