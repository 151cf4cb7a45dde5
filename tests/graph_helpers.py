"""Helpers for end-to-end tests: real node processes started with ``./deltanav run``, and a probe node."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


class Graph:
    """A set of node processes, each with its own log, all stopped (SIGINT, then SIGKILL) on exit."""

    def __init__(self, log_dir: Path):
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.procs: dict[str, subprocess.Popen] = {}

    def start(self, name: str, pkg: str, exe: str, *args: str) -> subprocess.Popen:
        log = open(self.log_dir / f"{name}.log", "wb")
        p = subprocess.Popen([str(ROOT / "deltanav"), "run", pkg, exe, *args], stdout=log, stderr=subprocess.STDOUT,
                             env=dict(os.environ, DELTANAV_NO_SETUP="1", PYTHONUNBUFFERED="1"),
                             start_new_session=True)
        self.procs[name] = p
        return p

    def kill(self, name: str, sig=signal.SIGKILL) -> None:
        p = self.procs[name]
        os.killpg(p.pid, sig)
        p.wait(10)

    def log(self, name: str) -> str:
        return (self.log_dir / f"{name}.log").read_text(errors="replace")

    def stop(self) -> None:
        for p in self.procs.values():
            if p.poll() is None:
                try:
                    os.killpg(p.pid, signal.SIGINT)
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + 8
        for p in self.procs.values():
            try:
                p.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(5)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()


def interrupt(proc: subprocess.Popen, timeout: float = 30.0) -> None:
    """Ctrl-C for ``proc``'s process group (started with ``start_new_session``), SIGKILL if it outlasts ``timeout``."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(5)


def spin_until(node, predicate, timeout: float) -> bool:
    import rclpy

    end = time.monotonic() + timeout
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
        if predicate():
            return True
    return False


def mavlink_args(instance: int) -> tuple[list[str], list[str]]:
    """ROS parameter arguments for a sim_node on PX4 SITL instance N and a bridge pointed at it.

    Each test uses its own instance so that test runs in parallel do not share UDP ports.
    """
    sim = ["-p", f"mavlink_instance:={instance}"]
    bridge = ["-p", f"fcu_url:=udp://127.0.0.1:{14540 + instance}@127.0.0.1:{14557 + instance}"]
    return sim, bridge
