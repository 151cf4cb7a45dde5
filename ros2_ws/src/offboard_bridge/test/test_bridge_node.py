"""The bridge node over real DDS: a client node does the MAVROS OFFBOARD handshake against the kinematic
SITL stand-in (state, set_mode, arming, cmd_vel, odom)."""

import sys
import threading
import time

import pytest

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("mavros_msgs.msg")
ks = pytest.importorskip("kinematic_sitl")  # needs uav_sim

from geometry_msgs.msg import TwistStamped  # noqa: E402
from mavros_msgs.msg import State  # noqa: E402
from mavros_msgs.srv import CommandBool, SetMode  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.executors import MultiThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402

from offboard_bridge.bridge_node import GIL_SWITCH_INTERVAL_S, STATE_QOS, BridgeNode  # noqa: E402


@pytest.fixture
def bridge_switch_interval():
    """The switch interval bridge_node's main sets: this process hosts the SITL, the bridge and the client, and
    their threads take turns on the GIL (with CPython's 5 ms the odometry lagged the SITL by seconds here)."""
    old = sys.getswitchinterval()
    sys.setswitchinterval(GIL_SWITCH_INTERVAL_S)
    yield
    sys.setswitchinterval(old)


def test_bridge_node_offboard_handshake(bridge_switch_interval):
    port = ks.free_udp_port()
    sitl = ks.KinematicSitl(local_port=0, remote_port=port).start()
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    ns = f"/bridge_test_{port}"
    bridge = BridgeNode(
        context=ctx, namespace=ns, parameter_overrides=[Parameter("fcu_url", value=f"udp://:{port}@127.0.0.1:14557")]
    )
    client = rclpy.create_node("client", namespace=ns, context=ctx)
    ex = MultiThreadedExecutor(num_threads=4, context=ctx)
    ex.add_node(bridge)
    for plugin in bridge.plugin_nodes.values():  # the services' nodes (bridge_node's main spins them apart)
        ex.add_node(plugin)
    ex.add_node(client)
    spinning = threading.Event()
    spinning.set()

    def spin():
        while spinning.is_set():
            ex.spin_once(timeout_sec=0.2)

    th = threading.Thread(target=spin, daemon=True)
    th.start()
    got = {"state": None, "odom": None}
    client.create_subscription(State, "mavros/state", lambda m: got.__setitem__("state", m), STATE_QOS)
    client.create_subscription(
        Odometry, "mavros/local_position/odom", lambda m: got.__setitem__("odom", m), qos_profile_sensor_data
    )
    pub = client.create_publisher(TwistStamped, "mavros/setpoint_velocity/cmd_vel", qos_profile_sensor_data)
    arming = client.create_client(CommandBool, "mavros/cmd/arming")
    set_mode = client.create_client(SetMode, "mavros/set_mode")
    stop = threading.Event()
    vel = [0.0, 0.0, 0.0]

    def stream():
        while not stop.is_set():
            m = TwistStamped()
            m.header.stamp = client.get_clock().now().to_msg()
            m.twist.linear.x, m.twist.linear.y, m.twist.linear.z = vel
            pub.publish(m)
            time.sleep(0.05)

    st = threading.Thread(target=stream, daemon=True)
    try:
        assert ks.wait_for(lambda: got["state"] is not None and got["state"].connected, 8.0)
        assert got["state"].mode == "MANUAL" and not got["state"].armed
        st.start()
        time.sleep(0.5)
        assert arming.wait_for_service(timeout_sec=5.0) and set_mode.wait_for_service(timeout_sec=5.0)

        def offboard_then_arm():
            r = set_mode.call_async(SetMode.Request(custom_mode="OFFBOARD"))
            assert ks.wait_for(lambda: r.done(), 5.0) and r.result().mode_sent
            assert ks.wait_for(lambda: got["state"].mode == "OFFBOARD", 3.0)
            r = arming.call_async(CommandBool.Request(value=True))
            assert ks.wait_for(lambda: r.done(), 6.0)
            return r.result()

        res = offboard_then_arm()
        if not res.success:
            # PX4 denies arming when the offboard stream has paused for more than COM_OF_LOSS_T, and on a loaded
            # machine this test's own 50 ms stream thread can stall that long. A client
            # retries then (the policy node's OffboardHandshake does), so the test retries once, for that reason only
            said = [text for _, text in list(sitl.commander.statustext)]
            assert said and "no offboard signal" in said[-1], f"arming denied: {res.result}, FCU said {said[-3:]}"
            res = offboard_then_arm()
        assert res.success and res.result == 0
        assert ks.wait_for(lambda: got["state"].armed, 3.0)
        assert ks.wait_for(lambda: got["odom"] is not None, 3.0)
        x0 = got["odom"].pose.pose.position.x
        vel[0] = 1.0
        # conditions, not sleeps: with the bridge and this client in one process the odometry can lag the SITL
        # by up to a second on a loaded machine, so it is compared with the truth once the vehicle stands still
        assert ks.wait_for(lambda: got["odom"].pose.pose.position.x - x0 > 1.0, 8.0), "did not move east"
        assert ks.wait_for(lambda: abs(got["odom"].twist.twist.linear.x - 1.0) < 0.15, 4.0), "not at the setpoint"
        vel[0] = 0.0
        assert ks.wait_for(lambda: abs(got["odom"].twist.twist.linear.x) < 0.02, 6.0), "did not stop"
        time.sleep(0.3)
        o = got["odom"]
        assert o.header.frame_id == "map" and o.child_frame_id == "base_link"
        truth = sitl.snapshot()
        assert o.pose.pose.position.x - x0 > 1.0
        assert o.pose.pose.position.x == pytest.approx(truth.position[0], abs=0.05)  # ENU, map frame
        assert o.pose.pose.position.y == pytest.approx(truth.position[1], abs=0.05)
        assert o.pose.pose.position.z == pytest.approx(1.5, abs=0.05)
        stop.set()
        assert ks.wait_for(lambda: got["state"].mode == "POSCTL", 4.0)
    finally:
        stop.set()
        spinning.clear()  # out of the executor before its shutdown destroys what the wait uses, and its nodes go
        ex.wake()
        th.join(timeout=5.0)
        ex.shutdown()
        bridge.destroy_node()
        client.destroy_node()
        rclpy.try_shutdown(context=ctx)
        sitl.stop()
