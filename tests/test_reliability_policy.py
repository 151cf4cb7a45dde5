"""Bad input into a running policy_node (baseline policy, raw-scan input, use_sim_time) over its real topics:
a probe plays sim + bridge (``/clock``, ``scan``, ``mavros/local_position/odom``, ``mavros/state``,
``sim/goal``) and reads ``mavros/setpoint_velocity/cmd_vel`` and ``agent/step``. Every setpoint that comes out
is finite and within the action limits; each bad input gets its documented answer (ppo_gru_agent/onboard.py)."""

import math

import numpy as np
import pytest

from graph_helpers import Graph, spin_until
from reliability_helpers import note

pytestmark = pytest.mark.slow  # about 25 s

N = 360


def _sec(stamp) -> float:
    return round(stamp.sec + stamp.nanosec * 1e-9, 3)


def test_policy_node_bad_input_clock_jump_and_silent_state(tmp_path):
    import rclpy
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from mavros_msgs.msg import State
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import LaserScan
    from uav_common.node import stamp_from_seconds
    from uav_interfaces.msg import AgentStep

    with Graph(tmp_path) as g:
        proc = g.start(
            "policy",
            "ppo_gru_agent",
            "policy_node",
            "--ros-args",
            "-p",
            "policy:=baseline",
            "-p",
            "use_sim_time:=true",
            "-p",
            "state_timeout:=2.0",
        )
        rclpy.init()
        node = Node("probe_policy")
        cmds: list[tuple[float, TwistStamped]] = []
        steps: list[AgentStep] = []
        node.create_subscription(
            TwistStamped,
            "mavros/setpoint_velocity/cmd_vel",
            lambda m: cmds.append((_sec(m.header.stamp), m)),
            qos_profile_sensor_data,
        )
        node.create_subscription(AgentStep, "agent/step", steps.append, 100)
        clock_pub = node.create_publisher(Clock, "/clock", 10)
        scan_pub = node.create_publisher(LaserScan, "scan", qos_profile_sensor_data)
        odom_pub = node.create_publisher(Odometry, "mavros/local_position/odom", qos_profile_sensor_data)
        state_pub = node.create_publisher(
            State, "mavros/state", QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        )
        goal_pub = node.create_publisher(
            PoseStamped, "sim/goal", QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        )
        sim = {"t": 500.0, "x": 1.5, "state": True}

        def state():
            if sim["state"]:
                state_pub.publish(State(connected=True, armed=True, guided=True, mode="OFFBOARD"))

        def odom(stamp, x=None, q=(0.0, 0.0, 0.0, 1.0)):
            m = Odometry()
            m.header.stamp, m.header.frame_id, m.child_frame_id = stamp_from_seconds(stamp), "map", "base_link"
            p = m.pose.pose.position
            p.x, p.y, p.z = sim["x"] if x is None else x, 0.0, 1.5
            o = m.pose.pose.orientation
            o.x, o.y, o.z, o.w = q
            m.twist.twist.linear.x = 0.5
            odom_pub.publish(m)

        def scan(stamp, ranges=None, n=N):
            m = LaserScan()
            m.header.stamp, m.header.frame_id = stamp_from_seconds(stamp), "base_scan"
            m.angle_min, m.angle_increment = -math.pi, 2 * math.pi / N
            m.range_min, m.range_max = 0.06, 5.0
            m.ranges = (np.full(n, 4.0, np.float32) if ranges is None else np.asarray(ranges, np.float32)).tolist()
            scan_pub.publish(m)
            return round(stamp, 3)

        def tick(with_scan=True, dt=0.05):
            sim["t"] += dt
            clock_pub.publish(Clock(clock=stamp_from_seconds(sim["t"])))
            if int(sim["t"] * 20) % 20 == 0:
                state()
            if not with_scan:
                spin_until(node, lambda: False, dt)
                return None
            sim["x"] += 0.02
            odom(sim["t"])
            s = scan(sim["t"])
            spin_until(node, lambda: False, dt)
            return s

        def answered(s):
            return [m for t, m in cmds if t == s]

        try:
            goal = PoseStamped()
            goal.header.frame_id = "map"
            goal.pose.position.x, goal.pose.position.z = 28.5, 1.5
            goal_pub.publish(goal)
            state()
            ok = spin_until(node, lambda: tick() is not None and any(s.active for s in steps), 40)
            assert ok, "policy_node never flew:\n" + g.log("policy")[-3000:]

            # NaN / negative beams: answered with a finite action (read as no return)
            r = np.full(N, 4.0)
            r[:30], r[30:60] = np.nan, -2.0
            sim["t"] += 0.05
            odom(sim["t"])
            nan_s = scan(sim["t"], r)
            [tick() for _ in range(3)]
            assert answered(nan_s), "no answer to the scan with NaN/negative beams"
            note("policy_node", "LaserScan", "NaN ranges", 30, "read as no return; finite setpoint")
            note("policy_node", "LaserScan", "negative ranges", 30, "read as no return; finite setpoint")
            # wrong beam count: hold (zero velocity)
            sim["t"] += 0.05
            odom(sim["t"])
            short = scan(sim["t"], n=100)
            [tick() for _ in range(3)]
            a = answered(short)
            assert a and all(m.twist.linear.x == m.twist.linear.y == m.twist.linear.z == 0.0 for m in a)
            note("policy_node", "LaserScan", "too few ranges (100)", 1, "hold: zero-velocity setpoint")
            # out of order: dropped (no answer stamped with it)
            last = max(t for t, _ in cmds)
            scan(last - 0.02)
            [tick() for _ in range(3)]
            assert not answered(round(last - 0.02, 3)), "an out-of-order scan was answered"
            note("policy_node", "stamps", "out-of-order scan", 1, "dropped and counted")
            # odometry with NaN / a non-unit quaternion: dropped, the last good one is used
            for what, kw in (
                ("odometry with NaN", dict(x=float("nan"))),
                ("odometry, quaternion norm 3", dict(q=(0, 0, 0, 3.0))),
            ):
                sim["t"] += 0.05
                odom(sim["t"] - 0.04)
                odom(sim["t"], **kw)
                s = scan(sim["t"])
                spin_until(node, lambda: False, 0.2)  # the node waits up to max_wait for odometry of the scan's instant
                [tick() for _ in range(3)]
                assert answered(s), f"{what}: scan not answered"
                note("policy_node", "Odometry", what, 1, "dropped; last good odometry used")
            # stale: a scan 0.5 s older than the odometry (but after the last scan): hold
            sim["t"] += 0.6
            odom(sim["t"])
            stale = scan(sim["t"] - 0.5)
            [tick() for _ in range(3)]
            a = answered(stale)
            assert a and all(m.twist.linear.x == 0.0 for m in a), "a stale scan must get a hold"
            note("policy_node", "stamps", "stale scan (0.5 s older than odometry)", 1, "hold: zero-velocity setpoint")

            # /clock jumps back 30 s and no scan comes: the keep-alive must go on (PX4 needs >= 2 Hz)
            sim["t"] -= 30.0
            n0 = len(cmds)
            [tick(with_scan=False) for _ in range(30)]  # 1.5 s of sim time
            keep = len(cmds) - n0
            assert keep >= 4, f"keep-alive stalled after /clock jumped back ({keep} setpoints in 1.5 s)"
            note(
                "policy_node", "stamps", "/clock jumps back 30 s", 1, f"keep-alive went on ({keep} setpoints in 1.5 s)"
            )
            # and after the jump, scans on the new clock are answered again (a clock reset, not out of order)
            ss = [tick() for _ in range(6)]
            assert any(answered(s) for s in ss), "no answer after the clock jump"

            # mavros/state goes silent (the bridge died): link lost after 2 s, not flying; back when it returns
            sim["state"] = False
            [tick() for _ in range(60)]
            assert "FCU link considered lost" in g.log("policy"), g.log("policy")[-2000:]
            n_steps = len(steps)
            [tick() for _ in range(6)]
            assert steps[n_steps:] and not any(s.active for s in steps[n_steps:]), "still flying with a silent FCU link"
            sim["state"] = True
            state()
            ok = spin_until(node, lambda: tick() is not None and steps[-1].active, 10)
            assert ok and "mavros/state back" in g.log("policy")
            note(
                "policy_node",
                "fault",
                "mavros/state silent (state_timeout 2 s here, 3 s by default)",
                1,
                "connected: false, hold, no requests; resumes when back",
            )

            for _, m in cmds:
                v = m.twist.linear
                assert all(math.isfinite(x) for x in (v.x, v.y, v.z, m.twist.angular.z)), "NaN setpoint out"
                assert math.hypot(v.x, v.y) <= 2.0 * math.sqrt(2) + 1e-6 and abs(v.z) <= 0.5 + 1e-6
            assert proc.poll() is None, "policy_node died"
            log = g.log("policy")
            assert log.count("bad observation, holding") == 1
            assert "dropped a scan stamped" in log and "dropped odometry" in log
        finally:
            node.destroy_node()
            rclpy.shutdown()
