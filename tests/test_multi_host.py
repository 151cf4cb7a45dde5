"""Training over topics across hosts: two Linux network namespaces joined by one veth pair stand for two machines
(no traffic leaves this one). Host A runs the trainer and vehicle uav0 (``up train --sims 1 --total-sims 2``), host
B vehicle uav1 (``up train --sims 1 --sim-offset 1 --no-trainer``); DDS finds its peers over the link only (each
namespace has nothing but ``lo`` and its end of the pair; ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``, UDPv4 only, so
no shared memory crosses the namespaces). B's link is cut (``ip link set down``): the trainer goes on training on
uav0 alone; when the link is back, uav1's steps are trained on again (its policy node gets the current weights, the
trainer re-syncs its recurrent state at its next memory reset). The namespaces and every process in them are
removed however the test ends."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from graph_helpers import ROOT

pytestmark = pytest.mark.slow

SUBNET = "10.231.{}.{}"


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check, timeout=30)


class Hosts:
    """Two network namespaces ``a`` and ``b`` joined by a veth pair (10.231.N.1 and .2/24)."""

    def __init__(self):
        tag = os.getpid() % 10_000
        self.ns = {"a": f"dn{tag}a", "b": f"dn{tag}b"}
        self.dev = {"a": f"dn{tag}va", "b": f"dn{tag}vb"}
        self.addr = {"a": SUBNET.format(tag % 250, 1), "b": SUBNET.format(tag % 250, 2)}
        self.procs: list[subprocess.Popen] = []

    def create(self) -> None:
        for h in ("a", "b"):
            _ip("netns", "add", self.ns[h])
        _ip("link", "add", self.dev["a"], "type", "veth", "peer", "name", self.dev["b"])
        for h in ("a", "b"):
            _ip("link", "set", self.dev[h], "netns", self.ns[h])
            _ip("-n", self.ns[h], "addr", "add", f"{self.addr[h]}/24", "dev", self.dev[h])
            _ip("-n", self.ns[h], "link", "set", "lo", "up")
            _ip("-n", self.ns[h], "link", "set", self.dev[h], "up")

    def link(self, host: str, up: bool) -> None:
        _ip("-n", self.ns[host], "link", "set", self.dev[host], "up" if up else "down")

    def run(self, host: str, args: list[str], log: Path) -> subprocess.Popen:
        env = dict(
            os.environ,
            DELTANAV_NO_SETUP="1",
            PYTHONUNBUFFERED="1",
            ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET",
            FASTDDS_BUILTIN_TRANSPORTS="UDPv4",
        )
        env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
        p = subprocess.Popen(
            ["ip", "netns", "exec", self.ns[host], str(ROOT / "deltanav"), *args],
            stdout=open(log, "wb"),
            stderr=subprocess.STDOUT,
            env=env,
            start_new_session=True,
        )
        self.procs.append(p)
        return p

    def destroy(self) -> None:
        for p in self.procs:  # the supervisors: SIGINT stops their nodes in order
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGINT)
        for p in self.procs:
            try:
                p.wait(20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(5)
        for h in ("a", "b"):  # whatever is still in a namespace, then the namespace (the veth pair goes with it)
            pids = _ip("netns", "pids", self.ns[h], check=False).stdout.split()
            for pid in pids:
                try:
                    os.kill(int(pid), signal.SIGKILL)
                except (ProcessLookupError, ValueError):
                    pass
            _ip("netns", "del", self.ns[h], check=False)
        _ip("link", "del", self.dev["a"], check=False)  # still here only if create() failed before moving it


def _can_make_namespaces() -> str | None:
    """None when network namespaces and veth pairs can be made here, else why not."""
    if os.geteuid() != 0:
        return "needs root (ip netns add)"
    probe = f"dnprobe{os.getpid()}"
    try:
        made = _ip("netns", "add", probe, check=False)
    except (OSError, subprocess.TimeoutExpired) as e:
        return f"no iproute2 ({e})"
    if made.returncode != 0:
        return f"ip netns add failed: {made.stderr.strip()}"
    try:
        veth = _ip("-n", probe, "link", "add", "dnp0", "type", "veth", "peer", "name", "dnp1", check=False)
        if veth.returncode != 0:
            return f"no veth pairs: {veth.stderr.strip()}"
    finally:
        _ip("netns", "del", probe, check=False)
    return None


def _records(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []


def test_training_goes_on_through_a_cut_link_and_the_cut_lane_resyncs(tmp_path):
    why = _can_make_namespaces()
    if why:
        pytest.skip(f"network namespaces cannot be made here: {why}")
    out, rollouts = tmp_path / "out", tmp_path / "out" / "rollouts.jsonl"
    common = [
        "--layout",
        "0",
        "--seed",
        "40",
        "--set",
        "sim.obstacle_fraction=0.0",
        "--set",
        "sim.max_episode_steps=100",
    ]
    hosts = Hosts()
    try:
        hosts.create()
        a = hosts.run(
            "a",
            [
                "up",
                "train",
                "--sims",
                "1",
                "--total-sims",
                "2",
                *common,
                "--log-dir",
                str(tmp_path / "a"),
                "--set",
                f"trainer.out={out}",
                "--set",
                "trainer.total_steps=100000000",
                "--set",
                "trainer.rollout_steps=64",
                "--set",
                "trainer.seq_len=16",
                "--set",
                "trainer.minibatch_sequences=4",
                "--set",
                "trainer.tensorboard=false",
            ],
            tmp_path / "a.log",
        )
        b = hosts.run(
            "b",
            [
                "up",
                "train",
                "--sims",
                "1",
                "--sim-offset",
                "1",
                "--no-trainer",
                *common,
                "--log-dir",
                str(tmp_path / "b"),
            ],
            tmp_path / "b.log",
        )

        def wait(pred, timeout, what):
            end = time.monotonic() + timeout
            while time.monotonic() < end:
                if pred():
                    return
                assert a.poll() is None and b.poll() is None, (
                    f"a host's run ended while waiting for {what}:\n"
                    + (tmp_path / "a.log").read_text(errors="replace")[-3000:]
                )
                time.sleep(1.0)
            raise AssertionError(
                f"timed out waiting for {what}:\n"
                + (tmp_path / "a.log").read_text(errors="replace")[-2000:]
                + (tmp_path / "b.log").read_text(errors="replace")[-2000:]
            )

        def trained_on(lane):
            return [r for r in _records(rollouts) if r["lane_steps"].get(lane, 0) > 0]

        # both hosts' vehicles train, over the link
        wait(lambda: trained_on("/uav1") and trained_on("/uav0"), 300, "updates with steps of both vehicles")
        # --- cut host B off: the trainer goes on with uav0 alone
        hosts.link("b", up=False)
        cut_at = len(_records(rollouts))
        wait(
            lambda: (
                sum(
                    1
                    for r in _records(rollouts)[cut_at + 1 :]
                    if r["lane_steps"].get("/uav1", 0) == 0 and r["lane_steps"].get("/uav0", 0) > 0
                )
                >= 2
            ),
            240,
            "2 updates on uav0 alone after the cut",
        )
        # --- the link is back: uav1 is trained on again
        hosts.link("b", up=True)
        back_at = len(_records(rollouts))
        wait(
            lambda: any(r["lane_steps"].get("/uav1", 0) > 0 for r in _records(rollouts)[back_at:]),
            300,
            "an update with uav1's steps after the link came back",
        )
        recs = _records(rollouts)
        assert all(r["misaligned"] == 0 and r["consecutive_step_ids"] and r["event_is_step_plus_one"] for r in recs)
        assert [r["update"] for r in recs] == list(range(1, len(recs) + 1))
        print(
            f"multi-host: {len(recs)} updates; cut after update {cut_at}, link back after update {back_at}; "
            f"steps per vehicle: {[r['lane_steps'] for r in recs]}"
        )
    finally:
        hosts.destroy()
    assert not any(h in _ip("netns", "list").stdout for h in hosts.ns.values())
