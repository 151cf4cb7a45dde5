"""SIGTERM stops a node whose executor has nothing to wake it: a bridge_node with no FCU on its link, stopped
several at a time at staggered moments, exits 0 every time. rclpy's own SIGTERM handling wakes the executors before
it shuts the context down, and a woken executor that still saw a valid context went back to waiting for good
(uav_common.node.stop_on_sigterm_as_on_sigint)."""

from __future__ import annotations

import os
import signal
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from graph_helpers import exit_code_within, start_process
from kinematic_sitl import free_udp_port

pytestmark = pytest.mark.slow

BRIDGE = Path(__file__).resolve().parent.parent / "ros2_ws/install/offboard_bridge/lib/offboard_bridge/bridge_node"
AT_ONCE = 4
ROUNDS = 3


def _start_and_stop(delay_s: float) -> tuple[float, int | None, str]:
    url = f"udp://127.0.0.1:{free_udp_port()}@127.0.0.1:{free_udp_port()}"
    proc = start_process(
        [str(BRIDGE), "--ros-args", "-p", f"fcu_url:={url}"], env=dict(os.environ, PYTHONUNBUFFERED="1")
    )
    line = proc.stdout.readline()  # the bridge's first log line: rclpy is up, the node is being built
    time.sleep(delay_s)
    os.killpg(proc.pid, signal.SIGTERM)
    rc = exit_code_within(proc, 15)
    return delay_s, rc, line + proc.stdout.read()


def test_sigterm_stops_an_idle_bridge_every_time():
    delays = [0.1 + 0.45 * i for i in range(AT_ONCE * ROUNDS)]
    with ThreadPoolExecutor(AT_ONCE) as pool:
        results = list(pool.map(_start_and_stop, delays))
    bad = [(d, rc, out[-800:]) for d, rc, out in results if rc != 0 or "Traceback" in out]
    assert not bad, f"{len(bad)} of {len(results)} did not exit 0 on SIGTERM (None: still running after 15 s): {bad}"
