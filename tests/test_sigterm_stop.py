"""SIGTERM stops a node whose executor has nothing to wake it: a bridge_node with no FCU on its link, stopped
several at a time at staggered moments, exits 0 every time. rclpy's own SIGTERM handling wakes the executors before
it shuts the context down, and a woken executor that still saw a valid context went back to waiting for good
(uav_common.node.stop_on_sigterm_as_on_sigint). And a container whose bridge has an FCU streaming telemetry stops
cleanly: the FCU reader ends with the spin, so nothing is published into the context the signal shut down."""

from __future__ import annotations

import os
import signal
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from graph_helpers import exit_code_within, start_process
from kinematic_sitl import KinematicSitl, free_udp_port, wait_for

pytestmark = pytest.mark.slow

INSTALL = Path(__file__).resolve().parent.parent / "ros2_ws/install"
BRIDGE = INSTALL / "offboard_bridge/lib/offboard_bridge/bridge_node"
CONTAINER = INSTALL / "uav_bringup/lib/uav_bringup/container"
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


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_container_stops_cleanly_while_its_fcu_streams(sig):
    bridge_port, fcu_port = free_udp_port(), free_udp_port()
    url = f"udp://127.0.0.1:{bridge_port}@127.0.0.1:{fcu_port}"
    with KinematicSitl(local_port=fcu_port, remote_port=bridge_port, rate=200.0):
        proc = start_process(
            [
                str(CONTAINER),
                "--node",
                f"offboard_bridge bridge_node --ros-args -r __node:=bridge -p fcu_url:={url}",
                "--node",
                "lidar_delta delta_node --ros-args -r __node:=delta",
                "--node",  # destroyed first, and slowest: the window in which a running reader failed
                "ppo_gru_agent policy_node --ros-args -r __node:=policy -p policy:=baseline",
            ],
            env=dict(os.environ, PYTHONUNBUFFERED="1"),
        )
        lines: list[str] = []
        reader = threading.Thread(target=lambda: lines.extend(iter(proc.stdout.readline, "")), daemon=True)
        reader.start()
        connected = wait_for(lambda: any("FCU connected" in line for line in lines), 60.0)
        time.sleep(2.0)  # telemetry at 200 Hz into the bridge's publishers
        os.killpg(proc.pid, sig)
        rc = exit_code_within(proc, 15)
        reader.join(5.0)
        out = "".join(lines)
    assert connected, out[-2000:]
    assert rc == 0, out[-2000:]
    assert "callback error" not in out and "Traceback" not in out, out[-3000:]
