"""Bad input into a running delta_node over its real topics (a probe node publishes scan + odometry and reads
scan_delta): each is dropped and counted or read by the documented rule, logged at most once per 5 s per
kind, and the node goes on publishing correct output. The rules are in lidar_delta/stream.py."""

import math

import numpy as np

from graph_helpers import Graph, spin_until
from reliability_helpers import count_lines, note


N = 360


def test_delta_node_bad_scans_odometry_and_stamps(tmp_path):
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import LaserScan
    from uav_common.node import stamp_from_seconds
    from uav_interfaces.msg import ScanDelta

    with Graph(tmp_path) as g:
        proc = g.start("delta", "lidar_delta", "delta_node")
        rclpy.init()
        node = Node("probe_delta")
        out: dict[float, ScanDelta] = {}
        copies: dict[float, int] = {}

        def on_delta(m):
            s = round(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, 3)
            out[s] = m
            copies[s] = copies.get(s, 0) + 1

        node.create_subscription(ScanDelta, "scan_delta", on_delta, qos_profile_sensor_data)
        scan_pub = node.create_publisher(LaserScan, "scan", qos_profile_sensor_data)
        odom_pub = node.create_publisher(Odometry, "mavros/local_position/odom", qos_profile_sensor_data)
        clock = {"t": 1000.0, "x": 0.0}

        def odom(stamp, x, q=(0.0, 0.0, 0.0, 1.0)):
            m = Odometry()
            m.header.stamp, m.header.frame_id, m.child_frame_id = stamp_from_seconds(stamp), "map", "base_link"
            m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z = x, 0.0, 1.5
            o = m.pose.pose.orientation
            o.x, o.y, o.z, o.w = q
            odom_pub.publish(m)

        def scan(stamp, ranges=None, n=N, angle_min=-math.pi, inc=2 * math.pi / N):
            m = LaserScan()
            m.header.stamp, m.header.frame_id = stamp_from_seconds(stamp), "base_scan"
            m.angle_min, m.angle_increment = angle_min, inc
            m.angle_max = angle_min + inc * (n - 1)
            m.range_min, m.range_max = 0.06, 5.0
            m.ranges = (np.full(n, 3.0, np.float32) if ranges is None else np.asarray(ranges, np.float32)).tolist()
            scan_pub.publish(m)
            return round(stamp, 3)

        def good(k=1):
            stamps = []
            for _ in range(k):
                clock["t"] += 0.05
                clock["x"] += 0.02
                odom(clock["t"], clock["x"])
                stamps.append(scan(clock["t"]))
                spin_until(node, lambda: False, 0.05)
            return stamps

        try:
            # wait for discovery: good scans until outputs flow
            ok = spin_until(node, lambda: bool(good()) and len(out) >= 3, 30)
            assert ok, "delta_node published nothing:\n" + g.log("delta")[-3000:]
            bad: dict[str, list[float]] = {}

            def inject(kind, fn, times=1):
                for _ in range(times):
                    clock["t"] += 0.05
                    bad.setdefault(kind, []).append(fn(clock["t"]))
                    spin_until(node, lambda: False, 0.05)
                good(3)

            inject("too few ranges (359)", lambda t: (odom(t, clock["x"]), scan(t, n=359))[1], times=20)
            inject("too many ranges (361)", lambda t: (odom(t, clock["x"]), scan(t, n=361))[1])
            inject("wrong angle_min", lambda t: (odom(t, clock["x"]), scan(t, angle_min=0.0))[1])
            inject("wrong angle_increment", lambda t: (odom(t, clock["x"]), scan(t, inc=0.02))[1])
            last = max(out)
            inject("out-of-order stamp", lambda t: scan(last - 0.02))
            scan(last)  # a repeated stamp: must not give a second output
            spin_until(node, lambda: False, 0.05)
            good(3)
            # a scan whose odometry never comes (odometry stream stale for 0.5 s): no pose -> dropped
            stale = []
            for _ in range(3):  # three of them, 0.3 s apart: best-effort delivery may lose one on a loaded machine
                clock["t"] += 0.3
                stale.append(scan(clock["t"]))
                spin_until(node, lambda: False, 0.3)
            bad["stale (no odometry of its instant)"] = stale
            good(3)
            # NaN / negative beams: kept, read as no return (clipped to range_max), delta finite
            r = np.full(N, 3.0)
            r[:10], r[10:20] = np.nan, -1.0
            nan_stamps = []
            for _ in range(3):  # (several of each single-shot case: best-effort delivery may lose one)
                clock["t"] += 0.05
                odom(clock["t"], clock["x"])
                nan_stamps.append(scan(clock["t"], r))
                good(2)
            # odometry with NaN / a non-unit quaternion: dropped, the scan uses the last good pose (0.05 s old)
            odom_nan, odom_q = [], []
            for _ in range(3):
                clock["t"] += 0.05
                odom(clock["t"], float("nan"))
                odom_nan.append(scan(clock["t"]))
                spin_until(node, lambda: False, 0.1)
                good(2)
                clock["t"] += 0.05
                odom(clock["t"], clock["x"], q=(0.0, 0.0, 0.0, 2.0))
                odom_q.append(scan(clock["t"]))
                spin_until(node, lambda: False, 0.1)
                good(2)
            # the clock jumps back 10 s (a looped bag, a restarted sim): a new stream, no delta across the jump
            clock["t"] -= 10.0
            clock["t"] += 0.05
            odom(clock["t"], clock["x"])
            spin_until(node, lambda: False, 0.1)  # odometry first: topics are not ordered with each other
            jump = scan(clock["t"])
            spin_until(node, lambda: False, 0.05)
            after = good(5)
            spin_until(node, lambda: all(s in out for s in after[-2:]), 3.0)

            for kind, stamps in bad.items():
                leaked = [s for s in stamps if s in out]
                assert not leaked, f"{kind}: output published for dropped scans {leaked}"
                note("delta_node", "LaserScan", kind, len(stamps), "dropped and counted, warning logged")
            assert copies[last] == 1, "a repeated scan stamp gave a second output"
            note("delta_node", "stamps", "repeated stamp", 1, "dropped and counted, warning logged")
            kept = [out[s] for s in nan_stamps if s in out]
            assert kept, "the scans with NaN / negative beams should be kept"
            for m in kept:
                rr = np.asarray(m.ranges)
                assert np.all(np.isfinite(rr)) and np.allclose(rr[:20], 5.0) and np.all(np.isfinite(m.delta))
            note(
                "delta_node",
                "LaserScan",
                "NaN ranges",
                10 * len(nan_stamps),
                "beams read as no return (range_max), scan kept",
            )
            note(
                "delta_node",
                "LaserScan",
                "negative ranges",
                10 * len(nan_stamps),
                "beams read as no return (range_max), scan kept",
            )
            for stamps, what in ((odom_nan, "odometry with NaN"), (odom_q, "odometry, quaternion norm 2")):
                ms = [out[s] for s in stamps if s in out]
                assert ms, f"{what}: the scans after it were not published"
                for m in ms:
                    assert all(math.isfinite(v) for v in (m.ego_motion.x, m.ego_motion.y, m.ego_motion.theta))
                    assert abs(m.ego_motion.x) < 0.1
                note(
                    "delta_node",
                    "Odometry",
                    what,
                    len(stamps),
                    "dropped; the scan used the last good pose (within 0.1 s)",
                )
            if jump in out:
                assert out[jump].dt == 0.0 and not np.any(np.asarray(out[jump].delta)), (
                    "after a clock jump back the first delta must be zeros (new stream)"
                )
            for s in [jump] + after:  # never a delta formed across the jump
                if s in out:
                    assert 0.0 <= out[s].dt < 5.0, (s, out[s].dt)  # across the 10 s jump it would be negative
            note(
                "delta_node",
                "stamps",
                "scan clock jumps back 10 s",
                1,
                "stream restarted, zero delta, no delta across the jump",
            )
            got_after = [s for s in after if s in out]
            assert len(got_after) >= 3 and all(out[s].dt > 0 for s in got_after[1:])
            assert proc.poll() is None, "delta_node died"
            log = g.log("delta")
            assert count_lines(log, "expected 360") == 1, "20 short scans in 1 s: one warning, rate-limited"
            for needle in (
                "differ from the expected",
                "not after the previous one",
                "no odometry within",
                "NaN/negative ranges read as no return",
                "dropped odometry",
            ):
                assert needle in log, f"no log line for {needle!r}:\n{log[-3000:]}"
        finally:
            node.destroy_node()
            rclpy.shutdown()
