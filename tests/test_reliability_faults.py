"""Faults in flight, under the supervisor (``./deltanav up fly --restart on-failure``): kill -9 the policy node ->
the sim's PX4 rules hold the vehicle (POSCTL) once COM_OF_LOSS_T (1 s) passes without a setpoint, the restarted
policy re-requests OFFBOARD and flies on; kill -9 the bridge -> the policy node's view of the FCU link goes
to ``connected: false``, the restarted bridge reports connected again and the flight goes on."""

import math
import os
import signal
import time

import pytest

from graph_helpers import interrupt, spin_until
from reliability_helpers import note, start_up_fly, started_pids

pytestmark = pytest.mark.slow  # about 70 s

INSTANCE = 27  # the sim binds 14607 and sends to 14567: clear of the other tests' instances


def test_kill_policy_and_bridge_in_flight(tmp_path):
    import rclpy
    from mavros_msgs.msg import State
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data
    from uav_interfaces.msg import EpisodeEvent

    console_path = tmp_path / "up.console"
    logs = tmp_path / "logs"
    console = open(console_path, "wb")
    up = start_up_fly(INSTANCE, logs, console, "--restart", "on-failure")
    rclpy.init()
    node = Node("probe_faults")
    states: list[tuple[float, State]] = []
    odom: list[tuple[float, Odometry]] = []
    events: list[EpisodeEvent] = []
    node.create_subscription(
        State,
        "mavros/state",
        lambda m: states.append((time.monotonic(), m)),
        QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL),
    )
    node.create_subscription(
        Odometry, "sim/ground_truth/odom", lambda m: odom.append((time.monotonic(), m)), qos_profile_sensor_data
    )
    node.create_subscription(EpisodeEvent, "sim/episode", events.append, 100)

    def text():
        return console_path.read_text(errors="replace")

    def policy_log():
        return (logs / "policy.log").read_text(errors="replace")

    def flying():
        return bool(states) and states[-1][1].connected and states[-1][1].mode == "OFFBOARD" and states[-1][1].armed

    def speed(m):
        v = m.twist.twist.linear
        return math.sqrt(v.x**2 + v.y**2 + v.z**2)

    try:
        assert spin_until(node, flying, 90), "never OFFBOARD+armed:\n" + text()[-3000:]
        spin_until(node, lambda: False, 2.0)
        assert events, "no episode event before the kill"
        v_before = max(speed(m) for _, m in odom[-20:])
        assert v_before > 0.3, "not flying before the kill"

        # ---- kill -9 the policy node in flight
        pid = started_pids(text(), "policy")[-1]
        t_kill = time.monotonic()
        os.killpg(pid, signal.SIGKILL)
        v_kill = speed(odom[-1][1])  # on the policy's last setpoint, which the vehicle keeps tracking

        def posctl_since_kill():
            return next((t for t, m in states if t > t_kill and m.mode == "POSCTL"), None)

        assert spin_until(node, lambda: posctl_since_kill() is not None, 5.0), (
            "no fallback to POSCTL; states after the kill: "
            + str([(round(t - t_kill, 2), m.mode, m.armed) for t, m in states if t >= t_kill - 0.5][:12])
            + f"; cmd_vel publishers now: {node.count_publishers('mavros/setpoint_velocity/cmd_vel')}"
            + "\n"
            + text()[-2500:]
        )
        t_pos = posctl_since_kill() - t_kill
        assert spin_until(node, lambda: odom and odom[-1][0] > t_kill + 1.0 and speed(odom[-1][1]) < 0.1, 6.0), (
            "the vehicle did not come to a hold"
        )
        t_still = odom[-1][0] - t_kill
        # moving on the last setpoint until COM_OF_LOSS_T (1 s), braking after it. A hold brakes at the 3 m/s^2
        # acceleration limit, so even from the 2 m/s speed limit it would stop by 0.67 s, inside this window; on the
        # last setpoint the speed may dip while the vehicle turns onto it (for example 1.10 m/s at the kill, 0.54 at
        # 0.3 s, then rising), but it does not stop.
        fast_until = [speed(m) for t, m in odom if t_kill + 0.3 < t < t_kill + 0.8]
        around = [(round(t - t_kill, 2), round(speed(m), 2)) for t, m in odom if t_kill - 0.2 < t < t_kill + 1.2]
        assert fast_until and min(fast_until) > 0.3, (
            f"it slowed down before COM_OF_LOSS_T ({v_kill:.2f} m/s at the kill); ground-truth odometry received "
            f"around the kill (s after it, m/s): {around}"
        )
        # the mode shows on the next heartbeat (1 Hz): 1 s + a control period + up to one heartbeat period
        assert t_pos <= 1.0 + 0.05 + 1.0 + 0.4, f"POSCTL seen {t_pos:.2f} s after the kill"
        note(
            "faults",
            "fault",
            "kill -9 policy_node in flight",
            1,
            f"POSCTL (hold) seen in mavros/state after {t_pos:.2f} s, speed < 0.1 m/s after {t_still:.2f} s",
        )

        # ---- the supervisor restarts it: OFFBOARD again, armed, and it flies on
        assert spin_until(node, lambda: len(started_pids(text(), "policy")) >= 2, 10), text()[-2000:]
        t_restart = time.monotonic()
        assert spin_until(node, flying, 45), "the restarted policy did not get OFFBOARD back:\n" + policy_log()[-2000:]
        t_back = time.monotonic() - t_restart
        d1 = events[-1].distance_to_goal
        spin_until(node, lambda: events[-1].distance_to_goal < d1 - 1.0 or events[-1].terminated, 15)
        assert events[-1].distance_to_goal < d1 - 1.0 or events[-1].goal_reached, "did not fly on after the restart"
        note(
            "faults",
            "fault",
            "policy_node restarted by up --restart on-failure",
            1,
            f"OFFBOARD + armed again {t_back:.1f} s after the restart, flew on",
        )

        # ---- kill -9 the bridge: the policy node's view goes to connected: false; a new bridge reconnects
        pid = started_pids(text(), "bridge")[-1]
        n_log = len(policy_log())
        os.killpg(pid, signal.SIGKILL)
        t_kill = time.monotonic()

        # connected goes false one of two ways, whichever comes first: the policy node's own timeout (no
        # mavros/state for state_timeout, 3 s), or the restarted bridge (0.5 s backoff + start-up) publishing
        # connected: false before it has heard the FCU
        def link_down():
            return "FCU link considered lost" in policy_log()[n_log:] or any(
                not m.connected for t, m in states if t > t_kill
            )

        assert spin_until(node, link_down, 10), policy_log()[-2000:]
        t_lost = time.monotonic() - t_kill
        timed_out = "FCU link considered lost" in policy_log()[n_log:]
        assert spin_until(node, lambda: len(started_pids(text(), "bridge")) >= 2, 15), text()[-2000:]
        assert spin_until(node, lambda: states[-1][1].connected and states[-1][0] > t_kill, 30), "bridge not back"
        if timed_out:
            assert spin_until(node, lambda: "mavros/state back" in policy_log()[n_log:], 10)
        assert spin_until(node, flying, 30), "no OFFBOARD after the bridge came back:\n" + policy_log()[-2000:]
        t_fly = time.monotonic() - t_kill
        note(
            "faults",
            "fault",
            "kill -9 bridge_node in flight",
            1,
            f"policy: connected false after {t_lost:.1f} s ("
            f"{'its state_timeout, 3 s' if timed_out else 'from the restarted bridge'}); vehicle held (POSCTL); "
            f"restarted bridge connected, OFFBOARD again {t_fly:.1f} s after the kill",
        )
        assert up.poll() is None, "the supervisor gave up:\n" + text()[-2000:]
    finally:
        node.destroy_node()
        rclpy.shutdown()
        interrupt(up)
        console.close()
