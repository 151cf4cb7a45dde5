"""A plain ``./deltanav up fly`` (no restart policy): kill -9 the policy node in flight. The autopilot (sim) and
the bridge keep running, so PX4's offboard-loss failsafe acts: ``mavros/state`` leaves OFFBOARD within
COM_OF_LOSS_T plus one heartbeat period; ``up`` names the dead node and its exit status and keeps going."""

import os
import re
import signal
import time

import pytest

from graph_helpers import interrupt, spin_until
from reliability_helpers import alive, start_up_fly, started_pids

pytestmark = pytest.mark.slow  # about 30 s

INSTANCE = 28  # the sim binds 14608 and sends to 14568: clear of the other tests' instances
HEARTBEAT_PERIOD = 1.0  # s: the sim's HEARTBEAT stream, which carries the mode to the bridge
SLACK = 0.45  # s: a control period, the bridge's publish and DDS on a loaded 2-core machine


def test_policy_killed_under_plain_up_fly_meets_the_offboard_failsafe(tmp_path):
    import rclpy
    from mavros_msgs.msg import State
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from uav_sim.px4_commander import Px4Params

    loss_timeout = Px4Params().COM_OF_LOSS_T
    console_path, logs = tmp_path / "up.console", tmp_path / "logs"
    console = open(console_path, "wb")
    up = start_up_fly(INSTANCE, logs, console)
    rclpy.init()
    node = Node("probe_node_down")
    states: list[tuple[float, State]] = []
    node.create_subscription(
        State,
        "mavros/state",
        lambda m: states.append((time.monotonic(), m)),
        QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL),
    )

    def text():
        return console_path.read_text(errors="replace")

    def flying():
        return bool(states) and states[-1][1].connected and states[-1][1].mode == "OFFBOARD" and states[-1][1].armed

    try:
        assert spin_until(node, flying, 90), "never OFFBOARD+armed:\n" + text()[-3000:]
        spin_until(node, lambda: False, 1.0)
        sim, bridge, policy = (started_pids(text(), n)[-1] for n in ("sim", "bridge", "policy"))
        t_kill = time.monotonic()
        os.killpg(policy, signal.SIGKILL)

        def left_offboard():
            return next((t for t, m in states if t > t_kill and m.mode != "OFFBOARD"), None)

        assert spin_until(node, lambda: left_offboard() is not None, loss_timeout + HEARTBEAT_PERIOD + 3.0), (
            "still OFFBOARD after the kill: "
            + str([(round(t - t_kill, 2), m.mode, m.armed) for t, m in states if t >= t_kill - 0.5][:12])
            + "\n"
            + text()[-2500:]
        )
        t_left = left_offboard() - t_kill
        assert t_left <= loss_timeout + HEARTBEAT_PERIOD + SLACK, f"left OFFBOARD {t_left:.2f} s after the kill"
        mode = next(m.mode for t, m in states if t > t_kill and m.mode != "OFFBOARD")
        assert mode == "POSCTL", mode  # COM_OBL_RC_ACT 0: position hold

        # the autopilot and the bridge stay up, the bridge still hears the FCU, up keeps running and says why
        n = len(states)
        spin_until(node, lambda: False, 2.5)
        assert alive(sim) and alive(bridge) and up.poll() is None, text()[-2000:]
        assert len(states) > n and states[-1][1].connected and states[-1][1].armed
        out = text()
        assert "node policy (ppo_gru_agent policy_node" in out and "killed by SIGKILL (exit code -9)" in out
        assert "policy is DOWN" in out and "still running: sim, bridge, delta" in out
        assert len(re.findall(r"started policy ", out)) == 1  # restart never: not started again
    finally:
        node.destroy_node()
        rclpy.shutdown()
        interrupt(up)
        console.close()
    out = text()
    assert up.returncode == 1, out[-2000:]  # a node had failed
    assert "down before the stop: policy (was killed by SIGKILL (exit code -9))" in out
